"""The robot and the camera of ``camtip collect``: two small protocols and the ``--robot`` /
``--camera`` values that name a backend.

Frames: ``b`` the robot base (the URDF root), ``e`` the end effector of the plan. Joint values
in the order of the plan's ``joint_names`` (rad, m for a prismatic joint).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import CamtipError, InputError


class RobotError(CamtipError):
    """The robot refused a move, stopped, or lost its connection (exit status 2: the folder stays
    consistent, ``--resume`` continues)."""

    exit_status = 2


class CameraError(CamtipError):
    """The camera gave no image (exit status 2: the folder stays consistent, ``--resume`` continues)."""

    exit_status = 2


@runtime_checkable
class Robot(Protocol):
    """What ``camtip collect`` asks of a robot.

    Attributes
    ----------
    real : bool
        A real robot: the first move waits for the user's confirmation.
    """

    real: bool

    def move_to(self, joints: np.ndarray, speed: float, *, stop: int | None = None) -> None:
        """Move in joint space to ``joints`` (nv,) and return once the robot stands there.

        ``speed`` scales the cell's joint speed (0 < speed <= 1); ``stop`` is the plan's stop
        number (None for the start configuration), for a simulator's per-stop randomness.
        Raises :class:`RobotError` when the move fails."""

    def configuration(self) -> np.ndarray:
        """The measured joint values (nv,) now."""

    def controller_pose(self) -> np.ndarray | None:
        """``bMe`` (4, 4) as the controller reports it (its own base and tool frames), or None."""

    def stop(self) -> None:
        """Stop any motion now (Ctrl-C, an error)."""

    def close(self) -> None:
        """Release the connection."""


@runtime_checkable
class Camera(Protocol):
    """What ``camtip collect`` asks of a camera."""

    def grab(self) -> np.ndarray:
        """A new image (H, W) or (H, W, 3) BGR, uint8, taken after the call began.
        Raises :class:`CameraError` when none comes."""

    def close(self) -> None:
        """Release the device."""


ROBOTS = "sim or ur:HOST"
CAMERAS = "sim, opencv:N, realsense[:SERIAL] or folder:PATH"


@dataclass(frozen=True)
class BackendChoice:
    """A ``--robot`` or ``--camera`` value: its ``kind`` and what follows the colon (``""`` if nothing)."""

    kind: str
    argument: str

    @property
    def simulated(self) -> bool:
        return self.kind == "sim"


def parse_robot(text: str) -> BackendChoice:
    """``sim`` or ``ur:HOST``.

    Raises
    ------
    InputError
        For any other value.
    """
    kind, _, argument = text.partition(":")
    if (kind == "sim" and not argument) or (kind == "ur" and argument):
        return BackendChoice(kind, argument)
    raise InputError("unknown --robot", expected=ROBOTS, found=repr(text))


def parse_camera(text: str) -> BackendChoice:
    """``sim``, ``opencv:N`` (N an integer), ``realsense`` or ``realsense:SERIAL``, ``folder:PATH``.

    Raises
    ------
    InputError
        For any other value.
    """
    kind, _, argument = text.partition(":")
    valid = {"sim": not argument, "opencv": argument.isdigit(), "realsense": True, "folder": bool(argument)}
    if valid.get(kind, False):
        return BackendChoice(kind, argument)
    raise InputError("unknown --camera", expected=CAMERAS, found=repr(text))
