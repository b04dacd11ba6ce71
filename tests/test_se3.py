"""camtip.se3 against pinocchio, the reference implementation of the same conventions."""

import numpy as np
import pinocchio as pin
import pytest

from camtip import se3

pytestmark = pytest.mark.unit


def random_twists(rng, count, scale=1.0):
    return rng.normal(size=(count, 6)) * scale


def test_exp_and_log_match_pinocchio(rng):
    for xi in random_twists(rng, 200, 1.0):
        aMb = se3.exp_se3(xi)
        np.testing.assert_allclose(aMb, pin.exp6(pin.Motion(xi)).homogeneous, atol=1e-12)
        np.testing.assert_allclose(se3.log_se3(aMb), pin.log6(pin.SE3(aMb)).vector, atol=1e-9)


def test_small_and_near_pi_rotations_round_trip(rng):
    for angle in [0.0, 1e-9, 1e-7, 1e-3, np.pi - 1e-6, np.pi]:
        axis = rng.normal(size=3)
        w = axis / np.linalg.norm(axis) * angle
        rotation = se3.exp_so3(w)
        np.testing.assert_allclose(rotation, pin.exp3(w), atol=1e-12)
        np.testing.assert_allclose(se3.exp_so3(se3.log_so3(rotation)), rotation, atol=1e-9)


def test_batched_functions_equal_single_ones(rng):
    xis = random_twists(rng, 5)
    poses = se3.exp_se3(xis)
    for k in range(5):
        np.testing.assert_allclose(poses[k], se3.exp_se3(xis[k]))
    np.testing.assert_allclose(se3.log_se3(poses), np.array([se3.log_se3(p) for p in poses]), atol=1e-12)


def test_quaternion_is_xyzw_like_ros_and_pinocchio(rng):
    for xi in random_twists(rng, 200, 2.0):
        rotation = se3.exp_so3(xi[3:])
        q = se3.matrix_to_quaternion(rotation)
        reference = pin.Quaternion(rotation).coeffs()  # pinocchio's coeffs() are x, y, z, w
        reference = reference if reference[3] >= 0 else -reference
        np.testing.assert_allclose(q, reference, atol=1e-12)
        np.testing.assert_allclose(se3.quaternion_to_matrix(q), rotation, atol=1e-12)
    # 90 degrees about z: (0, 0, sin 45, cos 45) in x, y, z, w order
    np.testing.assert_allclose(se3.matrix_to_quaternion(se3.exp_so3([0, 0, np.pi / 2])),
                               [0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)


def test_rpy_is_urdf_order_like_pinocchio(rng):
    for rpy in rng.uniform(-np.pi, np.pi, size=(200, 3)) * [1, 0.5, 1]:
        rotation = se3.rpy_to_matrix(rpy)
        np.testing.assert_allclose(rotation, pin.rpy.rpyToMatrix(*rpy), atol=1e-12)
        np.testing.assert_allclose(se3.matrix_to_rpy(rotation), pin.rpy.matrixToRpy(rotation), atol=1e-9)
    roll, pitch, yaw = 0.1, 0.2, 0.3
    expected = se3.exp_so3([0, 0, yaw]) @ se3.exp_so3([0, pitch, 0]) @ se3.exp_so3([roll, 0, 0])
    np.testing.assert_allclose(se3.rpy_to_matrix([roll, pitch, yaw]), expected, atol=1e-12)


def test_rpy_at_gimbal_lock_round_trips():
    rotation = se3.rpy_to_matrix([0.3, np.pi / 2, -0.2])
    np.testing.assert_allclose(se3.rpy_to_matrix(se3.matrix_to_rpy(rotation)), rotation, atol=1e-9)


def test_frames_cancel_and_inverse_matches_pinocchio(rng):
    aMb, bMc = se3.exp_se3(random_twists(rng, 2))
    p_c = rng.normal(size=3)
    np.testing.assert_allclose(se3.transform_points(aMb @ bMc, p_c),
                               se3.transform_points(aMb, se3.transform_points(bMc, p_c)), atol=1e-12)
    np.testing.assert_allclose(se3.inverse(aMb), pin.SE3(aMb).inverse().homogeneous, atol=1e-12)
    np.testing.assert_allclose(pin.SE3(aMb).act(p_c), se3.transform_points(aMb, p_c), atol=1e-12)


def test_check_quaternion_says_expected_and_found():
    np.testing.assert_allclose(se3.check_quaternion([0, 0, 0, 1.0000001]), [0, 0, 0, 1])
    with pytest.raises(ValueError, match=r"expected a unit quaternion.*got \|q\| = 2"):
        se3.check_quaternion([0, 0, 0, 2.0])
    with pytest.raises(ValueError, match="expected a quaternion of 4 values"):
        se3.check_quaternion([0, 0, 1])


def test_check_pose_rejects_reflections_and_non_rotations():
    with pytest.raises(ValueError, match="reflection"):
        se3.check_pose(np.diag([1.0, 1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="orthonormal"):
        se3.check_pose(np.diag([2.0, 1.0, 1.0, 1.0]))
    se3.check_pose(se3.exp_se3([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]))


def _numeric_twist_jacobian(function, delta=1e-6):
    """Central differences (3, 6) of ``function(xi)`` (3,) at ``xi = 0``."""
    columns = []
    for k in range(6):
        step = np.zeros(6)
        step[k] = delta
        columns.append((function(step) - function(-step)) / (2 * delta))
    return np.stack(columns, axis=1)


def test_point_jacobians_match_finite_differences(rng):
    aMb = se3.exp_se3(rng.normal(size=6))
    points = rng.normal(size=(4, 3))
    moved = se3.point_jacobian(aMb[:3, :3], points)
    seen = se3.inverse_point_jacobian(se3.transform_points(se3.inverse(aMb), points))
    for k, p in enumerate(points):
        np.testing.assert_allclose(moved[k], _numeric_twist_jacobian(
            lambda xi: se3.transform_points(aMb @ se3.exp_se3(xi), p)), atol=1e-8)
        np.testing.assert_allclose(seen[k], _numeric_twist_jacobian(
            lambda xi: se3.transform_points(se3.inverse(aMb @ se3.exp_se3(xi)), p)), atol=1e-8)


def test_point_jacobian_broadcasts_one_rotation_or_one_point(rng):
    rotations = se3.exp_so3(rng.normal(size=(3, 3)))
    points = rng.normal(size=(3, 3))
    each = se3.point_jacobian(rotations, points)
    np.testing.assert_allclose(se3.point_jacobian(rotations[0], points), [se3.point_jacobian(rotations[0], p) for p in points])
    np.testing.assert_allclose(se3.point_jacobian(rotations, points[0]), [se3.point_jacobian(r, points[0]) for r in rotations])
    np.testing.assert_allclose(each, [se3.point_jacobian(r, p) for r, p in zip(rotations, points)])


@pytest.mark.statistical
def test_point_covariance_is_the_spread_of_sampled_poses_and_points(rng):
    """Monte Carlo: ``aMb exp(xi) (p_b + n)`` with small ``xi`` and ``n`` spreads as ``J C J^T + R N R^T``."""
    aMb = se3.exp_se3(rng.normal(size=6))
    point = rng.normal(size=3)
    root_c, root_n = 1e-3 * rng.normal(size=(6, 6)), 1e-3 * rng.normal(size=(3, 3))
    covariance_xi, covariance_n = root_c @ root_c.T, root_n @ root_n.T
    xi = rng.multivariate_normal(np.zeros(6), covariance_xi, size=20000)
    noise = rng.multivariate_normal(np.zeros(3), covariance_n, size=20000)
    samples = (aMb @ se3.exp_se3(xi))[:, :3, :3] @ (point + noise)[:, :, None]
    samples = samples[:, :, 0] + (aMb @ se3.exp_se3(xi))[:, :3, 3]
    predicted = se3.point_covariance(aMb, covariance_xi, point, covariance_n)
    np.testing.assert_allclose(np.cov(samples.T), predicted, atol=0.05 * np.abs(predicted).max())
    batched = se3.point_covariance(aMb, covariance_xi, np.stack([point, point]), np.stack([covariance_n] * 2))
    np.testing.assert_allclose(batched, [predicted, predicted])


@pytest.mark.statistical
def test_covariances_in_parent_are_the_spread_of_sampled_poses(rng):
    aMb = se3.exp_se3(rng.normal(size=6))
    root = 1e-3 * rng.normal(size=(6, 6))
    covariance_xi = root @ root.T
    samples = aMb @ se3.exp_se3(rng.multivariate_normal(np.zeros(6), covariance_xi, size=20000))
    turns = se3.log_so3(samples[:, :3, :3] @ aMb[:3, :3].T)  # rotation errors about the axes of a
    translation, rotation = se3.covariances_in_parent(aMb, covariance_xi)
    np.testing.assert_allclose(np.cov(samples[:, :3, 3].T), translation, atol=0.05 * np.abs(translation).max())
    np.testing.assert_allclose(np.cov(turns.T), rotation, atol=0.05 * np.abs(rotation).max())


def test_batched_log_so3_matches_pinocchio_at_every_angle(rng):
    """The batch takes the axis form below ~172 deg and the quaternion form near pi: both against pinocchio's
    log3, in one batch, angles from 0 to pi (at pi the sign of the axis is a convention: compared as rotations)."""
    angles = np.concatenate([[0.0, 1e-9, 1e-4, 1.0, 2.9, 3.0, np.pi - 0.1, np.pi - 1e-6, np.pi], rng.uniform(0, np.pi, 40)])
    axes = rng.normal(size=(len(angles), 3))
    w = axes / np.linalg.norm(axes, axis=1, keepdims=True) * angles[:, None]
    rotations = se3.exp_so3(w)
    logs = se3.log_so3(rotations)
    for log, rotation, angle in zip(logs, rotations, angles):
        if angle < np.pi - 1e-3:
            np.testing.assert_allclose(log, pin.log3(rotation), atol=1e-9)
        np.testing.assert_allclose(se3.exp_so3(log), rotation, atol=1e-9)
