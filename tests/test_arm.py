"""The numpy serial arm (camtip.arm): forward kinematics against pinocchio, Jacobians, corrections, IK."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import arm, se3
from camtip.robot.arm_urdf import urdf_text

pytestmark = pytest.mark.unit


def _tilted_arm() -> arm.SerialArm:
    """A 4-joint arm with general axes and origins: nothing of the UR's special structure."""
    rng = np.random.default_rng(5)
    joints = tuple(arm.RevoluteJoint(f"j{k}_joint", se3.exp_se3(rng.normal(size=6) * [0.2, 0.2, 0.2, 1, 1, 1]),
                                     rng.normal(size=3)) for k in range(4))
    return arm.SerialArm(joints, se3.exp_se3(rng.normal(size=6) * 0.3), zero_offsets=rng.normal(size=4) * 0.1,
                         base_frame="root", end_effector_frame="tool")


def _large_errors(dof: int, seed: int) -> arm.KinematicErrors:
    # centimetres and tens of milliradians: every term of the model visible at 1e-12
    return arm.draw_kinematic_errors(dof, np.random.default_rng(seed), translation_m=0.01, rotation_rad=0.05,
                                     zero_offset_rad=0.05)


@pytest.mark.parametrize("which", ["ur10e_perturbed", "tilted"])
def test_forward_kinematics_matches_pinocchio_on_the_urdf_text(tmp_path, which):
    pytest.importorskip("pinocchio")
    from camtip.robot.kinematics import end_effector_poses

    chain = arm.perturbed(arm.ur10e(), _large_errors(6, 1)) if which == "ur10e_perturbed" else _tilted_arm()
    path = tmp_path / "arm.urdf"
    path.write_text(urdf_text(chain))
    q = np.random.default_rng(2).uniform(-np.pi, np.pi, size=(25, chain.dof))
    expected = end_effector_poses(path, chain.end_effector_frame, q)
    assert np.abs(chain.forward(q) - expected).max() < 1e-12
    assert np.abs(chain.forward(q[3]) - expected[3]).max() < 1e-12  # one configuration, shape (4, 4)


def test_ur10e_nominal_reaches_the_published_zero_pose():
    # at q = 0 the UR arm lies along the base -x: x = a2 + a3, y = -(d4 + d6), z = d1 - d5 (wrist_3_link),
    # the mount link turned pi about z
    bMe = arm.ur10e().forward(np.zeros(6))
    assert np.allclose(bMe[:3, 3], [-0.6127 - 0.57155, -(0.17415 + 0.11655), 0.1807 - 0.11985], atol=1e-12)
    assert arm.ur10e().joint_names == list(arm.UR10E_JOINT_NAMES)


def _finite_difference(function, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences of a pose-valued ``function`` as right twists, (N, 6, len(x))."""
    base = function(x)
    columns = []
    for k in range(len(x)):
        step = np.zeros(len(x))
        step[k] = h
        plus = se3.log_se3(se3.inverse(base) @ function(x + step))
        minus = se3.log_se3(se3.inverse(base) @ function(x - step))
        columns.append((plus - minus) / (2 * h))
    return np.stack(columns, axis=-1)


@pytest.mark.parametrize("which", ["ur10e", "tilted"])
def test_correction_jacobian_matches_finite_differences_away_from_zero(which):
    chain = arm.ur10e() if which == "ur10e" else _tilted_arm()
    rng = np.random.default_rng(3)
    theta = rng.normal(size=chain.dof * arm.PARAMETERS_PER_JOINT) * 0.02  # away from 0: exact at any theta
    q = rng.uniform(-np.pi, np.pi, size=(4, chain.dof))
    analytic = arm.correction_jacobian(chain, theta, q)
    numeric = _finite_difference(lambda t: arm.corrected(chain, t).forward(q), theta)
    # central differences at h = 1e-6 on O(1) poses: truncation ~1e-12, rounding ~1e-10
    assert np.abs(analytic - numeric).max() < 1e-8
    assert analytic.shape == (4, 6, chain.dof * arm.PARAMETERS_PER_JOINT)


def test_joint_jacobian_matches_finite_differences():
    chain = _tilted_arm()
    q = np.random.default_rng(4).uniform(-np.pi, np.pi, size=chain.dof)
    numeric = _finite_difference(lambda x: chain.forward(x[None])[0][None], q)[0]
    assert np.abs(chain.joint_jacobian(q) - numeric).max() < 1e-8


@pytest.mark.parametrize("which", ["ur10e", "tilted"])
def test_the_correction_represents_any_placement_error_and_zero_offset(which):
    chain = arm.ur10e() if which == "ur10e" else _tilted_arm()
    errors = _large_errors(chain.dof, 6)
    q = np.random.default_rng(7).uniform(-np.pi, np.pi, size=(10, chain.dof))
    theta = arm.correction_of(chain, errors)
    assert np.abs(arm.corrected(chain, theta).forward(q) - arm.perturbed(chain, errors).forward(q)).max() < 1e-12


def test_corrected_by_zero_is_the_arm():
    chain = _tilted_arm()
    q = np.random.default_rng(8).uniform(-np.pi, np.pi, size=(5, chain.dof))
    assert np.abs(arm.corrected(chain, np.zeros(chain.dof * 6)).forward(q) - chain.forward(q)).max() < 1e-15


def test_perpendicular_axes_are_deterministic_and_right_handed():
    u, v = arm.perpendicular_axes(np.array([0.0, 0.0, 1.0]))
    assert np.allclose(u, [1, 0, 0]) and np.allclose(v, [0, 1, 0])
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    u, v = arm.perpendicular_axes(axis)
    assert np.allclose(np.column_stack([u, v, axis]).T @ np.column_stack([u, v, axis]), np.eye(3))
    assert np.isclose(np.linalg.det(np.column_stack([u, v, axis])), 1.0)


def test_inverse_kinematics_reaches_a_pose_of_the_arm():
    chain = arm.ur10e()
    q_true = arm.UR10E_HOME + np.array([0.3, 0.2, -0.3, 0.2, 0.4, -0.5])
    q = arm.inverse_kinematics(chain, chain.forward(q_true), arm.UR10E_HOME)
    assert q is not None
    assert np.abs(chain.forward(q) - chain.forward(q_true)).max() < 1e-10


def test_the_generator_records_the_nominal_arm_and_sees_with_the_true_one():
    views = arm.simulate_arm_views(12, np.random.default_rng(11))
    assert views.configurations.shape == (12, 6)
    assert np.abs(views.bMe_recorded - arm.ur10e().forward(views.configurations)).max() < 1e-15
    assert np.abs(views.bMe_true - views.true_arm.forward(views.configurations)).max() < 1e-15
    seen = views.bMe_true @ views.eMc_true @ views.cMo_true
    assert np.abs(seen - views.bMo_true).max() < 1e-12
    # every view looks at the board from 0.35-0.8 m along the camera's depth axis (x of ref_camera_link)
    board_in_camera = views.cMo_true[:, :3, 3]
    assert np.all((board_in_camera[:, 0] > 0.35) & (board_in_camera[:, 0] < 0.8))
    again = arm.simulate_arm_views(12, np.random.default_rng(11))
    assert np.array_equal(again.configurations, views.configurations)


def test_the_generator_stays_on_one_elbow_up_branch():
    views = arm.simulate_arm_views(20, np.random.default_rng(12))
    steps = (views.configurations[:, 1:4] - arm.UR10E_HOME[1:4] + np.pi) % (2 * np.pi) - np.pi
    assert np.all(np.abs(steps) < arm.BRANCH_RAD)
