"""Factor sets that compose: one solve over block sets of different sizes and keys, each with its noise."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import arm, se3
from camtip.estimation.factors import FactorSet, solve_factors, union_layout
from camtip.estimation.fused import FusedData, FusedNoise, RobotPoseModel
from camtip.estimation.kinematics import KINEMATICS, ArmPoseModel, KinematicsPrior
from camtip.estimation.points import HoleInCamera
from camtip.estimation.solver import gauss_newton, normal_equations
from camtip.estimation.unknowns import CAMERA, TARGET, SetupPoints
from camtip.model import RobotPoseNoise

pytestmark = pytest.mark.unit

EMC = se3.make_pose(se3.exp_so3(np.array([0.1, -0.2, 0.3])), [0.03, 0.11, -0.01])
BMO = se3.make_pose(se3.exp_so3(np.array([0.0, 3.0, 0.1])), [0.9, 0.1, 0.0])
BOARD_COVARIANCE = np.diag([1e-6] * 3 + [1e-6] * 3)
NOISE = RobotPoseNoise(5e-4, 5e-4)


def _board_views(count: int, seed: int, *, noisy: bool = True):
    """Hand-eye pose pairs of the UR10e looking down, the board poses with board noise (or exact)."""
    rng = np.random.default_rng(seed)
    q = np.array([0.0, -1.6, 1.6, -1.6, -1.57, 0.0]) + rng.uniform(-0.3, 0.3, size=(count, 6))
    bMe = arm.ur10e().forward(q)
    cMo = se3.inverse(bMe @ EMC) @ BMO
    if noisy:
        cMo = cMo @ se3.exp_se3(rng.multivariate_normal(np.zeros(6), BOARD_COVARIANCE, size=count))
    noise = FusedNoise(None, NOISE, target_covariances=np.broadcast_to(BOARD_COVARIANCE, (count, 6, 6)).copy())
    return RobotPoseModel(FusedData(bMe, cMo), noise, closed_form_start=False)


def _touches(count: int, seed: int) -> HoleInCamera:
    """Exact widget touches of one hole: offsets in the end effector, the part seen by the camera at EMC."""
    rng = np.random.default_rng(seed)
    hole, tooltip = np.array([0.1, 0.0, 0.3]), np.array([0.0, 0.0, 0.25])
    points_e = tooltip + rng.uniform(-0.05, 0.05, size=(count, 3))
    cMo = np.empty((count, 4, 4))
    for i, p in enumerate(points_e):
        rotation = se3.exp_so3(rng.normal(scale=0.4, size=3))
        cMo[i] = se3.make_pose(rotation, se3.transform_points(se3.inverse(EMC), p) - rotation @ hole)
    return HoleInCamera(SetupPoints(points_e, hole, tooltip), cMo, {"localization": np.broadcast_to(
        1e-6 * np.eye(3), (count, 3, 3)).copy()})


def _start(model) -> dict:
    return {CAMERA: EMC @ se3.exp_se3(np.array([0.004, -0.003, 0.002, 0.01, -0.02, 0.015])),
            TARGET: BMO @ se3.exp_se3(np.array([0.002, 0.001, -0.003, 0.01, 0.0, -0.01]))}


def test_two_halves_compose_to_the_whole():
    """The same views as one block set or as two factor sets: the same fit and marginals (summation order only)."""
    whole = _board_views(10, 1)
    start = _start(whole)
    expected = gauss_newton(whole, np.linalg.inv(whole.covariances(start)), start)
    halves = [FactorSet(whole.subset(np.arange(5))), FactorSet(whole.subset(np.arange(5, 10)))]
    fit = solve_factors(halves, start)
    assert fit.converged and fit.layout.keys == (CAMERA, TARGET)
    for key in (CAMERA, TARGET):
        assert np.abs(fit.values[key] - expected.values[key]).max() < 1e-10
    relative = np.abs(fit.covariance(CAMERA) - expected.covariance(CAMERA)).max() / np.abs(
        expected.covariance(CAMERA)).max()
    assert relative < 1e-8
    assert abs(fit.data_cost - expected.data_cost) < 1e-8 * max(1.0, expected.data_cost)


def test_touches_and_board_views_of_different_sizes_share_the_camera():
    """3-row hole residuals and 6-row pose pairs in one solve: exact data give the camera back, and the
    information is the sum of each set's own (placed in the union of the keys; each set's noise held at the
    start, as gauss_newton holds its weights)."""
    touches, views = _touches(6, 2), _board_views(5, 3, noisy=False)
    sets = [FactorSet(touches), FactorSet(views)]
    assert union_layout(sets).keys == (CAMERA, TARGET)
    start = _start(views)
    fit = solve_factors(sets, start)
    gap = se3.log_se3(se3.inverse(fit.values[CAMERA]) @ EMC)
    assert np.abs(gap).max() < 1e-9
    own_touches = normal_equations(touches, fit.values, np.linalg.inv(touches.covariances(start)))[0]
    own_views = normal_equations(views, fit.values, np.linalg.inv(views.covariances(start)))[0]
    summed = own_views.copy()
    summed[:6, :6] += own_touches
    assert np.abs(fit.data_information - summed).max() < 1e-6 * np.abs(summed).max()


def test_a_factor_set_keeps_its_own_noise_model():
    """A noise model object beside the block set: doubling its sigmas halves that set's information."""
    views = _board_views(6, 4)
    start = _start(views)

    class Doubled:
        def covariances(self, values):
            return 4.0 * views.covariances(values)

    plain = solve_factors([FactorSet(views)], start)
    doubled = solve_factors([FactorSet(views, Doubled())], start)
    assert np.abs(doubled.data_information - plain.data_information / 4.0).max() < 1e-9 * np.abs(
        plain.data_information).max()


def test_the_kinematics_plug_in_as_one_more_factor_set():
    """Hand-eye + kinematics is a list: views through the arm's forward kinematics with its kinematic
    parameters (ArmPoseModel, their prior a block on their key) beside plain pose pairs; alone, the
    composed solve is the block set's own Gauss-Newton (1e-10)."""
    views = arm.simulate_arm_views(9, np.random.default_rng(5))
    covariances = np.broadcast_to(BOARD_COVARIANCE, (9, 6, 6)).copy()
    kinematic = ArmPoseModel(views.nominal, views.configurations[:6], views.cMo_true[:6], covariances[:6])
    pairs = RobotPoseModel(FusedData(views.bMe_true[6:], views.cMo_true[6:]),
                           FusedNoise(None, NOISE, target_covariances=covariances[6:]), closed_form_start=False)
    prior = KinematicsPrior().prior(views.nominal.dof, kinematic.free)
    start = kinematic.start({CAMERA: views.eMc_true})
    alone = solve_factors([FactorSet(kinematic)], start, [prior])
    expected = gauss_newton(kinematic, np.linalg.inv(kinematic.covariances(start)), start, [prior])
    assert np.abs(alone.values[KINEMATICS] - expected.values[KINEMATICS]).max() < 1e-10
    both = solve_factors([FactorSet(kinematic), FactorSet(pairs)], start, [prior])
    assert both.layout.keys == (CAMERA, TARGET, KINEMATICS) and both.converged
    gained = both.data_information_on(CAMERA) - alone.data_information_on(CAMERA)
    assert np.linalg.eigvalsh(gained).min() > -1e-6 * np.abs(gained).max()  # more views, no less information
    assert np.trace(gained) > 0.0
