"""The kinematic block set (camtip.estimation.kinematics): Jacobians, priors, the identifiable parameters."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import arm, se3
from camtip.estimation import kinematics as kin
from camtip.estimation.solver import normal_equations, retract, layout_of
from camtip.estimation.unknowns import CAMERA, TARGET
from camtip.model import RobotPoseNoise
from kinematics_fixtures import simulated_cell

pytestmark = pytest.mark.unit


@pytest.fixture(scope="module")
def cell():
    return simulated_cell(18, seed=3)


def _values_away_from_the_start(blocks, rng):
    values = blocks.start({})
    values[CAMERA] = values[CAMERA] @ se3.exp_se3(rng.normal(size=6) * 0.01)
    values[TARGET] = values[TARGET] @ se3.exp_se3(rng.normal(size=6) * 0.01)
    values[kin.KINEMATICS] = rng.normal(size=len(blocks.free)) * 0.01
    return values


def test_jacobians_match_finite_differences(cell):
    blocks = kin.ArmPoseModel(cell.views.nominal, cell.views.configurations, cell.cMo, cell.covariances)
    values = _values_away_from_the_start(blocks, np.random.default_rng(1))
    residuals = blocks.residuals(values)
    analytic = blocks.jacobians(values, residuals)
    layout = layout_of(blocks)
    h = 1e-6
    numeric = np.empty_like(analytic)
    for k in range(layout.size):
        step = np.zeros(layout.size)
        step[k] = h
        numeric[:, :, k] = (blocks.residuals(retract(values, layout, step))
                            - blocks.residuals(retract(values, layout, -step))) / (2 * h)
    # central differences, h = 1e-6 on residuals of ~1e-2: truncation ~1e-12, rounding ~1e-10
    assert np.abs(analytic - numeric).max() < 1e-7
    assert analytic.shape == (18, 6, 12 + 36)


def test_a_subset_of_free_parameters_takes_their_columns(cell):
    everything = kin.ArmPoseModel(cell.views.nominal, cell.views.configurations, cell.cMo, cell.covariances)
    free = np.array([3, 7, 20, 35])
    some = everything.with_free(free)
    values = _values_away_from_the_start(everything, np.random.default_rng(2))
    values[kin.KINEMATICS][np.setdiff1d(np.arange(36), free)] = 0.0
    reduced = {**values, kin.KINEMATICS: values[kin.KINEMATICS][free]}
    assert np.allclose(some.residuals(reduced), everything.residuals(values), atol=1e-15)
    full = everything.jacobians(values, everything.residuals(values))
    assert np.allclose(some.jacobians(reduced, some.residuals(reduced)),
                       np.concatenate([full[:, :, :12], full[:, :, 12 + free]], axis=2), atol=1e-14)


def test_the_prior_is_the_prototypes_per_parameter():
    prior = kin.KinematicsPrior()
    assert (prior.translation_m, prior.rotation_rad, prior.joint_offset_rad) == (0.002, 0.005, 0.005)
    std = prior.std(2)
    assert np.allclose(std, [0.005, 0.002, 0.002, 0.002, 0.005, 0.005] * 2)
    block = prior.prior(2, np.array([0, 2]))
    assert np.allclose(block.information, np.diag([1 / 0.005**2, 1 / 0.002**2]))


def _identifiability(cell, order=None, information_noise=0.0):
    blocks = kin.ArmPoseModel(cell.views.nominal, cell.views.configurations, cell.cMo, cell.covariances)
    if order is not None:
        blocks = blocks.subset(order)
    values = blocks.start({})
    weights = np.linalg.inv(blocks.covariances(values))
    information = normal_equations(blocks, values, weights)[0]
    if information_noise:
        noise = np.random.default_rng(9).normal(size=information.shape) * information_noise
        information = information * (1.0 + noise + noise.T)
    return kin.identifiable_parameters(information, cell.views.nominal, values)


def test_the_ur10e_keeps_the_minimal_number_of_parameters(cell):
    # 4 per revolute joint + 6 (Everett, Driels and Mooring 1987: 4R + 2P + 6) for the whole
    # chain from the board to the camera, of which the board and the camera take 12
    assert len(_identifiability(cell).free) == 4 * 6 + 6 - 12


def test_the_undetermined_parameters_are_named_in_words(cell):
    descriptions = [u.description for u in _identifiability(cell).undetermined]
    assert "the zero of shoulder_pan_joint is confounded with the board's rotation about the base z" in descriptions
    assert ("the x translation of shoulder_pan_joint's placement is confounded with the board's translation "
            "along the base x") in descriptions  # the board's yaw on the table is random: words in the base frame
    assert "the zero of wrist_3_joint is confounded with the camera's rotation about the end-effector z" in descriptions
    assert ("the z translation of wrist_3_joint's placement is confounded with the camera's translation along "
            "the end-effector z") in descriptions
    assert ("the z translation of elbow_joint's placement is confounded with the z translation of "
            "shoulder_lift_joint's placement") in descriptions
    # every one of the base joint's six is the board's
    base = [u for u in _identifiability(cell).undetermined if u.key.startswith("shoulder_pan_joint.")]
    assert len(base) == 6 and all(u.confounded_with == ["board"] for u in base)


def test_the_answer_does_not_depend_on_the_view_order_or_rounding(cell):
    reference = _identifiability(cell)
    shuffled = _identifiability(cell, order=np.random.default_rng(4).permutation(18))
    rounded = _identifiability(cell, information_noise=1e-13)  # what another BLAS kernel's sums may differ by
    for other in (shuffled, rounded):
        assert np.array_equal(other.free, reference.free)
        assert [u.description for u in other.undetermined] == [u.description for u in reference.undetermined]


def test_a_generic_arm_keeps_four_per_joint_plus_six_minus_the_board_and_camera():
    rng = np.random.default_rng(5)
    joints = tuple(arm.RevoluteJoint(f"j{k}", se3.exp_se3(rng.normal(size=6) * [0.2, 0.2, 0.2, 1, 1, 1]),
                                     rng.normal(size=3)) for k in range(4))
    chain = arm.SerialArm(joints, se3.exp_se3(rng.normal(size=6) * 0.3))
    q = rng.uniform(-np.pi, np.pi, size=(30, 4))
    eMc, bMo = se3.exp_se3(rng.normal(size=6) * 0.1), se3.exp_se3(rng.normal(size=6) * 0.5)
    cMo = se3.inverse(chain.forward(q) @ eMc) @ bMo
    covariances = np.tile(np.diag([1e-8] * 3 + [1e-7] * 3), (30, 1, 1))
    blocks = kin.ArmPoseModel(chain, q, cMo, covariances, robot_noise=RobotPoseNoise(0.0, 0.0))
    values = blocks.start({CAMERA: eMc, TARGET: bMo})
    information = normal_equations(blocks, values, np.linalg.inv(blocks.covariances(values)))[0]
    found = kin.identifiable_parameters(information, chain, values)
    assert len(found.free) == 4 * 4 + 6 - 12
    assert len(found.undetermined) == 24 - len(found.free)


def test_parameter_names():
    ur = arm.ur10e()
    assert kin.parameter_name(ur, 0) == "the zero of shoulder_pan_joint"
    assert kin.parameter_name(ur, 6 + 3) == "the z translation of shoulder_lift_joint's placement"
    assert kin.parameter_name(ur, 12 + 4) == "the rotation of elbow_joint's placement about its x axis"
    assert kin.parameter_key(ur, 35) == "wrist_3_joint.rv"


def test_the_joint_fit_carries_the_kinematic_prior_and_leaves_the_undetermined_at_nominal(cell):
    blocks = kin.ArmPoseModel(cell.views.nominal, cell.views.configurations, cell.cMo, cell.covariances)
    prior = kin.KinematicsPrior(translation_m=0.003, rotation_rad=0.004, joint_offset_rad=0.006)
    fit = kin.fit_kinematics(blocks, cell.camera_prior, prior=prior)
    free = fit.identifiability.free
    assert np.allclose(fit.fit.prior_information_on(kin.KINEMATICS), np.diag(1.0 / prior.std(6)[free] ** 2))
    undetermined = [u.index for u in fit.identifiability.undetermined]
    assert np.all(fit.theta[undetermined] == 0.0) and np.any(fit.theta[free] != 0.0)
    assert np.abs(fit.arm.forward(cell.views.configurations)
                  - arm.corrected(cell.views.nominal, fit.theta).forward(cell.views.configurations)).max() < 1e-15


def test_the_solvers_gating_finds_a_gross_error_with_the_kinematics_free():
    from camtip.estimation.solver import robust_solve
    from kinematics_fixtures import simulated_cell

    cell = simulated_cell(20, seed=50)
    cMo = cell.cMo.copy()
    gross = se3.make_pose(se3.exp_so3(np.array([0.0, 0.0, 0.02])), np.array([0.01, 0.0, 0.0]))  # 1 cm, 20 mrad
    cMo[7] = cMo[7] @ gross
    blocks = kin.ArmPoseModel(cell.views.nominal, cell.views.configurations, cMo, cell.covariances,
                              robot_noise=RobotPoseNoise(0.0, 0.0))
    fit = kin.fit_kinematics(blocks, cell.camera_prior)
    priors = [cell.camera_prior, kin.KinematicsPrior().prior(6, fit.identifiability.free)]
    robust = robust_solve(fit.blocks, {}, priors, hypotheses=4)  # few hypotheses: one gross error in 20
    assert robust.fit.converged
    assert np.flatnonzero(~robust.inliers).tolist() == [7]
