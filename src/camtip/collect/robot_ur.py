"""``--robot ur:HOST``: a UR e-Series arm through ``ur-rtde`` (the extra ``camtip[ur]``).

The documented calls only (ur_rtde's Python API, sdurobotics.gitlab.io/ur_rtde, "API Reference"):
``rtde_control.RTDEControlInterface(host)`` with ``moveJ(q, speed, acceleration)`` (blocking; returns
False when the controller refuses the move) and ``stopJ(acceleration)``, ``stopScript()``;
``rtde_receive.RTDEReceiveInterface(host)`` with ``getActualQ()`` (the six joint values, rad) and
``getActualTCPPose()`` (``[x, y, z, rx, ry, rz]``: the TCP in the controller's base frame, m, with an
axis-angle rotation vector, rad).

The controller's TCP pose is in its own base and TCP frames (set on the teach pendant), which need
not be the URDF's; ``camtip collect`` records the URDF forward kinematics of ``getActualQ()`` as the
robot pose and keeps the TCP pose only in ``collect.json``.
"""

from __future__ import annotations

import numpy as np

from .. import se3
from .._extras import require
from .backends import RobotError

ACCELERATION_RAD_S2 = 1.0
"""Joint acceleration of a move at ``--speed 1``, rad/s^2 (scaled by ``--speed`` as the speed is)."""
STOP_DECELERATION_RAD_S2 = 2.0
"""Joint deceleration of ``stopJ``, rad/s^2 (ur_rtde's default)."""


def tcp_pose_matrix(pose) -> np.ndarray:
    """``bMt`` (4, 4) of a UR pose ``[x, y, z, rx, ry, rz]`` (m; axis-angle, rad)."""
    values = np.asarray(pose, dtype=float)
    return se3.make_pose(se3.exp_so3(values[3:6]), values[:3])


class URRobot:
    """A UR arm at ``host``; ``joint_speed_rad_s`` is the cell's joint speed at ``--speed 1``."""

    real = True

    def __init__(self, host: str, joint_speed_rad_s: float) -> None:
        use = "--robot ur:HOST (a UR arm through ur-rtde)"
        control = require("rtde_control", "ur", use)
        receive = require("rtde_receive", "ur", use)
        self.joint_speed_rad_s = float(joint_speed_rad_s)
        try:
            self.control = control.RTDEControlInterface(host)
            self.receive = receive.RTDEReceiveInterface(host)
        except RuntimeError as exc:
            raise RobotError(f"cannot connect to the UR controller at {host}: {exc}") from exc
        self.host = host

    def move_to(self, joints: np.ndarray, speed: float, *, stop: int | None = None) -> None:
        q = [float(v) for v in joints]
        try:
            done = self.control.moveJ(q, self.joint_speed_rad_s * speed, ACCELERATION_RAD_S2 * speed)
        except RuntimeError as exc:
            raise RobotError(f"the UR controller at {self.host} failed the move: {exc}") from exc
        if done is False:
            raise RobotError(f"the UR controller at {self.host} refused the move (protective stop, program "
                             "not running or a limit)")

    def configuration(self) -> np.ndarray:
        return np.array(self.receive.getActualQ(), dtype=float)

    def controller_pose(self) -> np.ndarray:
        return tcp_pose_matrix(self.receive.getActualTCPPose())

    def stop(self) -> None:
        self.control.stopJ(STOP_DECELERATION_RAD_S2)

    def close(self) -> None:
        self.control.stopScript()
