"""Forward kinematics inside a factor: the robot pose of each view computed from its joint values.

Below estimation, a robot is a :class:`ForwardKinematics`: ``forward(q) -> bMe`` and its
right-twist Jacobian. :class:`camtip.arm.SerialArm` (numpy) implements it, and so does
:class:`camtip.robot.kinematics.PinocchioChain` (a URDF through pinocchio, imported lazily):
estimation never imports either.

:class:`ConfigurationPoseModel` is the eye-in-hand pose pair of :mod:`camtip.estimation.fused`
with the joint configurations ``q_i`` as the measurements of the robot, ``bMe_i = forward(q_i)``
evaluated inside the block set. The joints' noise ``dq ~ N(0, diag(s_q^2))`` enters the robot
pose as ``d_e = J(q_i) dq`` (first order), so it adds ``Ad(inverse(eMc cMo_i)) J S_q J^T Ad^T``
to the residual's covariance beside the robot's white pose noise and the board's.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .. import se3
from .fused import FusedData, FusedNoise, jacobians, residual_covariances, residuals, start_part_pose
from .handeye import closed_form
from .solver import POSE
from .unknowns import CAMERA, TARGET


@runtime_checkable
class ForwardKinematics(Protocol):
    """A robot's chain from its base ``b`` to its end effector ``e``."""

    @property
    def dof(self) -> int:
        """The number of joint values."""

    def forward(self, q: np.ndarray) -> np.ndarray:
        """``bMe`` at joint values ``q`` (rad; m for a prismatic joint): (n,) -> (4, 4), (N, n) -> (N, 4, 4)."""

    def joint_jacobian(self, q: np.ndarray) -> np.ndarray:
        """``J`` with ``bMe(q + dq) = bMe(q) @ exp(J dq)``, rows ``[v, w]`` in ``e``: (n,) -> (6, n),
        (N, n) -> (N, 6, n)."""


def robot_pose_covariances(chain: ForwardKinematics, configurations: np.ndarray, joint_sigma) -> np.ndarray:
    """Covariance (N, 6, 6) of the right twist of ``bMe_i`` from joint noise of 1-sigma ``joint_sigma`` (n,) or one."""
    jacobian = chain.joint_jacobian(np.atleast_2d(configurations))
    variances = np.broadcast_to(np.asarray(joint_sigma, dtype=float) ** 2, (chain.dof,))
    return np.einsum("nik,k,njk->nij", jacobian, variances, jacobian)


class ConfigurationPoseModel:
    """Eye-in-hand board views whose robot poses are the forward kinematics of their joint values.

    Keys ``eMc`` and ``bMo`` (module docstring). The residual and its Jacobians are those of
    :func:`camtip.estimation.fused.residuals` at ``bMe_i = chain.forward(q_i)``.

    Parameters
    ----------
    chain : ForwardKinematics
    configurations : ndarray, shape (N, n)
        The joint values of each view.
    cMo : ndarray, shape (N, 4, 4)
        The board in the camera per view.
    noise : camtip.estimation.fused.FusedNoise
        The board's noise and the robot's white pose noise.
    joint_sigma : float or ndarray, shape (n,)
        1-sigma of the joint values (rad, m).
    """

    residual_size = 6
    minimal_subset = 3
    subset_iterations = 5
    state_dependent_noise = True
    keys = (CAMERA, TARGET)
    kinds = (POSE, POSE)

    def __init__(self, chain: ForwardKinematics, configurations: np.ndarray, cMo: np.ndarray, noise: FusedNoise,
                 joint_sigma=0.0):
        self.chain, self.noise, self.joint_sigma = chain, noise, joint_sigma
        self.configurations = np.atleast_2d(np.asarray(configurations, dtype=float))
        self.data = FusedData(chain.forward(self.configurations), np.asarray(cMo, dtype=float))
        self.joint_covariances = robot_pose_covariances(chain, self.configurations, joint_sigma)

    def __len__(self) -> int:
        return len(self.data)

    def subset(self, indices) -> "ConfigurationPoseModel":
        return ConfigurationPoseModel(self.chain, self.configurations[indices], self.data.cMo[indices],
                                      self.noise.subset(indices), self.joint_sigma)

    def start(self, guess):
        eMc = guess[CAMERA] if CAMERA in guess else closed_form(self.data.bMe, self.data.cMo)
        return {CAMERA: eMc, TARGET: guess.get(TARGET, start_part_pose(self.data, eMc))}

    def closed_form_starts(self) -> list:
        return []

    def residuals(self, values) -> np.ndarray:
        return residuals(values[CAMERA], values[TARGET], self.data)

    def jacobians(self, values, r: np.ndarray) -> np.ndarray:
        return jacobians(values[CAMERA], values[TARGET], self.data, r)

    def covariances(self, values) -> np.ndarray:
        to_board = se3.adjoint(se3.inverse(values[CAMERA] @ self.data.cMo))
        joints = to_board @ self.joint_covariances @ np.swapaxes(to_board, 1, 2)
        return residual_covariances(values[CAMERA], self.data, self.noise) + joints
