"""``--robot sim``: camtip's simulated arm for a rehearsal of ``camtip collect``.

The robot reaches the commanded configuration exactly and reports it as its measured
configuration; what it gets wrong is the pose the model gives for it: the true end effector is
``bMe_true = FK(q) @ exp(d)``, ``d ~ N(0, diag(sigma^2))`` with the setup's
``robot_pose_noise`` (a right twist, end-effector frame), so the recorded pose ``FK(q)`` (the
model's forward kinematics) carries the robot noise that the rehearsal's ``pose_fPe`` files carry
(:func:`camtip.simulate.simulate_board_views`). ``d`` is drawn from a generator seeded by
``(seed, ROBOT_STREAM, stop)``: a stop gives the same draw in a resumed run as in an uninterrupted one.

With ``kinematic_errors`` (``--sim-kinematic-errors``, the UR10e chain of :mod:`camtip.arm` only) the
arm also has the kinematic errors of a real one: ``bMe_true = FK(q) @ D(q) @ exp(d)`` with
``D(q) = inverse(arm(q)) @ arm_true(q)`` (:func:`camtip.arm.perturbed`: per joint a zero offset and a
placement error), a systematic error that depends on the configuration, drawn once per run from
``default_rng([seed, KINEMATICS_STREAM])`` (:func:`draw_arm_errors`).
"""

from __future__ import annotations

import numpy as np

from .. import se3

ROBOT_STREAM = 1
"""The second word of the seed of the robot's per-stop draws (the camera's is 2)."""
KINEMATICS_STREAM = 3
"""The second word of the seed of the arm's kinematic errors (one draw per run)."""


def draw_arm_errors(joint_names: list[str], seed: int):
    """The UR10e's nominal :class:`camtip.arm.SerialArm` and its drawn :class:`camtip.arm.KinematicErrors`
    (the defaults of :func:`camtip.arm.draw_kinematic_errors`), or None for another chain."""
    from .. import arm

    if tuple(joint_names) != arm.UR10E_JOINT_NAMES:
        return None
    nominal = arm.ur10e()
    return nominal, arm.draw_kinematic_errors(nominal.dof, np.random.default_rng([int(seed), KINEMATICS_STREAM]))


class SimRobot:
    """A simulated arm: the model's kinematics ``chain`` (:class:`camtip.robot.inverse_kinematics.Chain`)
    and the robot pose noise (:class:`camtip.model.RobotPoseNoise`)."""

    real = False

    def __init__(self, chain, robot_noise, seed: int, arm_errors=None) -> None:
        """``arm_errors``: ``(nominal arm, KinematicErrors)`` of :func:`draw_arm_errors`, or None."""
        from .. import arm

        self.chain = chain
        self.arm_errors = arm_errors
        self._arms = None if arm_errors is None else (arm_errors[0], arm.perturbed(*arm_errors))
        self.sigma = np.array([robot_noise.translation_m] * 3 + [robot_noise.rotation_rad] * 3)
        self.seed = int(seed)
        self.joints = np.zeros(chain.nv)
        self.error = np.zeros(6)
        self.stop_number: int | None = None
        self.moves: list[np.ndarray] = []

    def move_to(self, joints: np.ndarray, speed: float, *, stop: int | None = None) -> None:
        self.joints = np.array(joints, dtype=float)
        self.stop_number = stop
        self.moves.append(self.joints.copy())
        if stop is None:
            self.error = np.zeros(6)
            return
        rng = np.random.default_rng([self.seed, ROBOT_STREAM, int(stop)])
        self.error = rng.normal(size=6) * self.sigma

    def configuration(self) -> np.ndarray:
        return self.joints.copy()

    def controller_pose(self) -> np.ndarray:
        return self.chain.forward(self.joints)

    def kinematic_error(self) -> np.ndarray:
        """``D(q)`` (4, 4): the arm's kinematic error at the current joints (identity without)."""
        if self._arms is None:
            return np.eye(4)
        nominal, true = self._arms
        return se3.inverse(nominal.forward(self.joints)) @ true.forward(self.joints)

    def true_end_effector(self) -> np.ndarray:
        """``bMe_true`` (4, 4): where the end effector really is, m."""
        return self.chain.forward(self.joints) @ self.kinematic_error() @ se3.exp_se3(self.error)

    def stop(self) -> None:
        pass

    def close(self) -> None:
        pass
