"""The keys of the unknowns that camtip's block sets share, and the setup points they may free.

A key is the name of the pose or point it holds (``aMb`` is the pose of ``b`` in ``a``,
``x_p`` the point ``p`` in frame ``x``):

- :data:`CAMERA` ``eMc``, the camera in the end-effector frame (pose);
- :data:`TARGET` ``bMo``, the part or chessboard in the robot base (pose);
- :data:`CAMERA_IN_BASE` ``bMc``, the camera fixed in the cell, in the robot base (eye-to-hand, pose);
- :data:`TARGET_ON_END_EFFECTOR` ``eMo``, the board on the end effector (eye-to-hand, pose);
- :data:`HOLE` ``o_h``, the hole in the part frame (point, m);
- :data:`TOOLTIP` ``e_t``, the nominal tooltip in the end-effector frame (point, m).

The hole and the tooltip are constants of the setup unless it states their drawing
tolerance (``hole_in_part_std_m``, ``tooltip_nominal_std_m``): then they are unknowns with
that prior, estimated with the camera.
"""

from __future__ import annotations

import numpy as np

from .solver import POINT, POSE, Values

CAMERA = "eMc"
TARGET = "bMo"
CAMERA_IN_BASE = "bMc"
TARGET_ON_END_EFFECTOR = "eMo"
HOLE = "o_h"
TOOLTIP = "e_t"
SETUP_POINTS = (HOLE, TOOLTIP)


def kinds_of(keys: tuple[str, ...]) -> tuple[str, ...]:
    """:data:`POSE` or :data:`POINT` for each of camtip's keys."""
    return tuple(POINT if key in SETUP_POINTS else POSE for key in keys)


class SetupPoints:
    """The hole ``o_h`` and the tooltip ``e_t`` of a block set, each a constant or an unknown.

    Parameters
    ----------
    points_e : ndarray, shape (N, 3)
        ``e_t + Delta_i`` at the nominal tooltip, end-effector frame, m.
    hole_in_part : ndarray, shape (3,)
        The nominal ``o_h``, part frame, m.
    tooltip_nominal : ndarray, shape (3,)
        The nominal ``e_t``, end-effector frame, m.
    free : tuple of str
        Which of :data:`HOLE` and :data:`TOOLTIP` are unknowns.
    """

    def __init__(self, points_e, hole_in_part, tooltip_nominal, free=()):
        unknown = [key for key in free if key not in SETUP_POINTS]
        if unknown:
            raise ValueError(f"expected setup points among {SETUP_POINTS}, got {unknown}")
        self.points_e = np.asarray(points_e, dtype=float)
        self.hole_in_part = np.asarray(hole_in_part, dtype=float)
        self.tooltip_nominal = np.zeros(3) if tooltip_nominal is None else np.asarray(tooltip_nominal, dtype=float)
        self.free = tuple(key for key in SETUP_POINTS if key in free)

    def __len__(self) -> int:
        return len(self.points_e)

    def subset(self, indices) -> "SetupPoints":
        return SetupPoints(self.points_e[indices], self.hole_in_part, self.tooltip_nominal, self.free)

    def nominal(self) -> Values:
        """The start values of the free points: their setup values."""
        return {key: (self.hole_in_part if key == HOLE else self.tooltip_nominal).copy() for key in self.free}

    def hole(self, values: Values) -> np.ndarray:
        """``o_h`` (3,): the unknown's value when free, the setup's otherwise."""
        return values[HOLE] if HOLE in self.free else self.hole_in_part

    def points(self, values: Values) -> np.ndarray:
        """``e_t + Delta_i`` (N, 3) at the tooltip's value."""
        if TOOLTIP in self.free:
            return self.points_e + (values[TOOLTIP] - self.tooltip_nominal)
        return self.points_e

    def columns(self, rotation_to_residual_e: np.ndarray, rotation_to_residual_o: np.ndarray) -> list[np.ndarray]:
        """The Jacobian columns (N, 3, 3) of a hole residual ``R_e p_i - R_o o_h + ...`` w.r.t. the free points.

        ``rotation_to_residual_e`` (N or 1, 3, 3) maps the end-effector frame, ``rotation_to_residual_o``
        the part frame, into the residual's frame.
        """
        count = len(self)
        columns = []
        for key in self.free:
            rotation = rotation_to_residual_o if key == HOLE else rotation_to_residual_e
            sign = -1.0 if key == HOLE else 1.0
            columns.append(np.broadcast_to(sign * rotation, (count, 3, 3)))
        return columns
