"""The live checks of ``camtip collect`` at each stop: pure functions on detections and joint values.

- the board: found, with every corner at least :data:`EDGE_MARGIN_PX` inside the image (a corner
  at the border is badly located, and a cut board may be matched wrongly);
- the image still: two frames taken one after the other give the board's corners at the same
  place, their mean shift at most :data:`STILL_PX` (an arm still moving shifts every corner the same
  way; the mean of M corners averages the corner noise down by sqrt(M));
- the configuration reached: every measured joint within :data:`JOINT_TOLERANCE_RAD` of the
  commanded one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

EDGE_MARGIN_PX = 10.0
"""Corners must lie this far inside the image, pixels."""
STILL_PX = 0.2
"""Largest mean shift of the corners between two frames of a still arm, pixels: the mean of the 54
corners of a 9 x 6 chessboard with 0.25 px noise per corner and frame moves by about 0.05 px (0.03 to
0.11 px at the ten stops of docs/collect.md's simulated run)."""
STILL_TRIES = 5
"""Pairs of frames tried before a stop is skipped as "not still"."""
JOINT_TOLERANCE_RAD = 1e-3
"""Largest difference between a measured and a commanded joint value, rad (m for a prismatic joint):
about 1 mm at 1 m of reach."""


@dataclass
class BoardCheck:
    """The board in one image: ``passed``, ``reason`` (empty when passed) and the ``corners`` found."""

    passed: bool
    reason: str
    corners: int = 0


def check_board(detection, width: int, height: int, margin_px: float = EDGE_MARGIN_PX) -> BoardCheck:
    """The board of a :class:`camtip.vision.detect.Detection` found, every corner ``margin_px`` inside
    an image of ``width`` x ``height`` pixels."""
    if not detection.found:
        return BoardCheck(False, f"board not found ({detection.reason})" if detection.reason else "board not found")
    points = np.asarray(detection.image_points, dtype=float)
    inside = np.minimum.reduce([points[:, 0], points[:, 1], width - 1 - points[:, 0], height - 1 - points[:, 1]])
    worst = int(np.argmin(inside))
    if inside[worst] < margin_px:
        u, v = points[worst]
        return BoardCheck(False, f"corner {int(detection.ids[worst])} at ({u:.0f}, {v:.0f}) px is "
                                 f"{inside[worst]:.1f} px from the image edge (at least {margin_px:g} wanted)",
                          len(points))
    return BoardCheck(True, "", len(points))


def corner_shift_px(first, second) -> float:
    """The mean shift (pixels) of the corners common to two detections (``ids`` matched); inf when
    they share none."""
    common, i, j = np.intersect1d(first.ids, second.ids, return_indices=True)
    if len(common) == 0:
        return float("inf")
    shift = np.asarray(second.image_points)[j] - np.asarray(first.image_points)[i]
    return float(np.linalg.norm(shift.mean(axis=0)))


def joint_error(measured: np.ndarray, commanded: np.ndarray) -> tuple[float, int]:
    """The largest ``|measured - commanded|`` (rad, m) and the joint index where it is."""
    steps = np.abs(np.asarray(measured, dtype=float) - np.asarray(commanded, dtype=float))
    k = int(np.argmax(steps))
    return float(steps[k]), k
