"""Forward kinematics inside a factor: the interface, its two implementations, and the pose-pair block set
whose robot poses are computed from joint values."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import arm, se3
from camtip.estimation.forward_kinematics import (ConfigurationPoseModel, ForwardKinematics,
                                                  robot_pose_covariances)
from camtip.estimation.fused import FusedData, FusedNoise, RobotPoseModel
from camtip.estimation.solver import gauss_newton
from camtip.estimation.unknowns import CAMERA, TARGET
from camtip.model import RobotPoseNoise
from camtip.robot.arm_urdf import urdf_text

pytestmark = pytest.mark.unit

EMC = se3.make_pose(se3.exp_so3(np.array([0.1, -0.2, 0.3])), [0.03, 0.11, -0.01])
BMO = se3.make_pose(se3.exp_so3(np.array([0.0, 3.0, 0.1])), [0.9, 0.1, 0.0])


def _views(count: int, seed: int):
    """Joint values near a pose of the UR10e that looks down, and the board poses they see (exact)."""
    chain = arm.ur10e()
    rng = np.random.default_rng(seed)
    q = np.array([0.0, -1.6, 1.6, -1.6, -1.57, 0.0]) + rng.uniform(-0.3, 0.3, size=(count, 6))
    cMo = se3.inverse(chain.forward(q) @ EMC) @ BMO
    return chain, q, cMo


def test_the_numpy_chain_and_the_pinocchio_adapter_are_one_interface(tmp_path):
    """Both are a ForwardKinematics and agree on bMe and on its right-twist Jacobian (LOCAL frame, [v, w])."""
    pytest.importorskip("pinocchio")
    from camtip.robot.kinematics import PinocchioChain

    chain = arm.perturbed(arm.ur10e(), arm.draw_kinematic_errors(6, np.random.default_rng(3), translation_m=0.01,
                                                                 rotation_rad=0.05, zero_offset_rad=0.05))
    path = tmp_path / "arm.urdf"
    path.write_text(urdf_text(chain))
    adapter = PinocchioChain(path, chain.end_effector_frame)
    assert isinstance(chain, ForwardKinematics) and isinstance(adapter, ForwardKinematics)
    assert adapter.dof == chain.dof == 6
    q = np.random.default_rng(4).uniform(-np.pi, np.pi, size=(7, 6))
    assert np.abs(adapter.forward(q) - chain.forward(q)).max() < 1e-12
    assert np.abs(adapter.joint_jacobian(q) - chain.joint_jacobian(q)).max() < 1e-9
    assert adapter.joint_jacobian(q[0]).shape == (6, 6) and adapter.forward(q[0]).shape == (4, 4)


def test_without_joint_noise_the_block_set_is_the_pose_pair_of_the_forward_kinematics():
    """Same residuals, Jacobians, covariances and fit (1e-12) as RobotPoseModel on bMe_i = forward(q_i)."""
    chain, q, cMo = _views(8, 5)
    cMo = cMo @ se3.exp_se3(np.random.default_rng(6).normal(scale=1e-3, size=(8, 6)))
    noise = FusedNoise(None, RobotPoseNoise(5e-4, 5e-4), target_covariances=np.broadcast_to(1e-6 * np.eye(6),
                                                                                            (8, 6, 6)).copy())
    joints = ConfigurationPoseModel(chain, q, cMo, noise)
    poses = RobotPoseModel(FusedData(chain.forward(q), cMo), noise, closed_form_start=False)
    values = {CAMERA: EMC, TARGET: BMO}
    r = joints.residuals(values)
    assert np.abs(r - poses.residuals(values)).max() < 1e-12
    assert np.abs(joints.jacobians(values, r) - poses.jacobians(values, r)).max() < 1e-12
    assert np.abs(joints.covariances(values) - poses.covariances(values)).max() < 1e-18
    weights = np.linalg.inv(poses.covariances(values))
    a = gauss_newton(joints, weights, joints.start({CAMERA: EMC})).values
    b = gauss_newton(poses, weights, poses.start({CAMERA: EMC})).values
    assert np.abs(a[CAMERA] - b[CAMERA]).max() < 1e-12 and len(joints.subset(np.arange(3))) == 3


@pytest.mark.statistical
def test_the_joint_noise_in_the_covariance_is_what_noisy_joints_do_to_the_residual():
    """Seeded Monte Carlo: joint values drawn with 1 mrad noise, the pose-pair residual at the true camera and
    board; its sample covariance against the model's joint term (2000 draws: a variance's relative standard
    error is sqrt(2/2000) = 3 %, so 15 % on the diagonal is 5 sigma; the first-order model's own error at
    1 mrad is below 0.1 %)."""
    chain, q, cMo = _views(3, 7)
    sigma = 1e-3
    noise = FusedNoise(None, RobotPoseNoise(0.0, 0.0), target_covariances=np.zeros((3, 6, 6)))
    model = ConfigurationPoseModel(chain, q, cMo, noise, joint_sigma=sigma)
    expected = model.covariances({CAMERA: EMC, TARGET: BMO})
    rng = np.random.default_rng(8)
    draws = 2000
    samples = np.empty((draws, 3, 6))
    for k in range(draws):
        noisy = ConfigurationPoseModel(chain, q + rng.normal(scale=sigma, size=q.shape), cMo, noise)
        samples[k] = noisy.residuals({CAMERA: EMC, TARGET: BMO})
    for i in range(3):
        sample = np.cov(samples[:, i].T)
        ratio = np.diag(sample) / np.diag(expected[i])
        assert np.all(np.abs(ratio - 1.0) < 0.15), ratio


def test_robot_pose_covariance_is_the_jacobian_propagation():
    chain, q, _ = _views(2, 9)
    sigmas = np.array([1e-3, 2e-3, 3e-3, 4e-3, 5e-3, 6e-3])
    J = chain.joint_jacobian(q)
    expected = J @ np.diag(sigmas**2) @ np.swapaxes(J, 1, 2)
    assert np.abs(robot_pose_covariances(chain, q, sigmas) - expected).max() < 1e-18
