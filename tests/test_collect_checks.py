"""The live checks of ``camtip collect`` (camtip.collect.checks), on hand-made detections: no camera, no arm."""

from __future__ import annotations

import numpy as np
import pytest

from camtip.collect.checks import EDGE_MARGIN_PX, check_board, corner_shift_px, joint_error
from camtip.vision.detect import Detection

pytestmark = pytest.mark.unit

WIDTH, HEIGHT = 640, 480
"""The cell's colour stream (docs: FACTS, the chessboard hand-eye): the last pixel centres are 639, 479."""


def _detection(points) -> Detection:
    points = np.asarray(points, dtype=float)
    return Detection(True, image_points=points, ids=np.arange(10, 10 + len(points)))


CENTRE = [320.0, 240.0]


@pytest.mark.parametrize("corner, distance", [((15.0, 240.0), 15.0), ((320.0, 12.0), 12.0),
                                              ((639.0 - 11.0, 240.0), 11.0), ((320.0, 479.0 - 13.0), 13.0)])
def test_a_corner_near_each_edge_is_measured_from_that_edge(corner, distance):
    """Each edge by its own distance (the right and bottom ones from the last pixel centre, width - 1 and
    height - 1): a margin just above the distance refuses the corner and names it, just below passes."""
    detection = _detection([CENTRE, corner])
    refused = check_board(detection, WIDTH, HEIGHT, margin_px=distance + 0.5)
    assert not refused.passed and refused.corners == 2
    assert f"corner 11 at ({corner[0]:.0f}, {corner[1]:.0f}) px is {distance:.1f} px from the image edge" \
        in refused.reason
    assert check_board(detection, WIDTH, HEIGHT, margin_px=distance - 0.5).passed


def test_a_board_inside_the_margin_passes_and_one_not_found_says_why():
    assert check_board(_detection([CENTRE, [EDGE_MARGIN_PX, EDGE_MARGIN_PX]]), WIDTH, HEIGHT).passed
    missed = check_board(Detection.not_found("no chessboard of 9 x 6"), WIDTH, HEIGHT)
    assert not missed.passed and missed.reason == "board not found (no chessboard of 9 x 6)"


def test_the_corner_shift_is_the_mean_shift_of_the_corners_both_frames_share():
    first = Detection(True, image_points=np.array([[0.0, 0.0], [10.0, 0.0], [5.0, 5.0]]), ids=np.array([1, 2, 3]))
    second = Detection(True, image_points=np.array([[10.3, 0.4], [0.3, 0.4], [99.0, 99.0]]),
                       ids=np.array([2, 1, 7]))  # ids 1 and 2 moved by (0.3, 0.4); id 7 not in the first
    assert corner_shift_px(first, second) == pytest.approx(0.5)
    assert corner_shift_px(first, Detection(True, image_points=np.zeros((1, 2)), ids=np.array([9]))) == float("inf")


def test_the_joint_error_is_the_largest_difference_and_its_joint():
    error, joint = joint_error(np.array([0.1, -0.2, 0.3]), np.array([0.1, -0.1995, 0.2]))
    assert joint == 2 and error == pytest.approx(0.1)
