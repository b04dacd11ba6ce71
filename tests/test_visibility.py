"""camtip.vision.visibility: points in the image with a margin and within a depth range."""

import numpy as np
import pytest

from camtip import se3
from camtip.io.camera_model import CameraIntrinsics
from camtip.vision.visibility import view_of

pytestmark = pytest.mark.unit

CAMERA = CameraIntrinsics.from_values(600.0, 600.0, 319.5, 239.5, width=640, height=480)


def _at_depth(z):
    return se3.make_pose(np.eye(3), np.array([0.0, 0.0, z]))


def test_a_point_on_the_axis_is_at_the_principal_point_and_seen():
    view = view_of(_at_depth(0.5), np.zeros((1, 3)), CAMERA, margin_px=20, depth_range_m=(0.2, 1.0))
    assert view.sees_all and view.reason is None
    np.testing.assert_allclose(view.pixels[0], [319.5, 239.5])
    assert view.depth_range == (0.5, 0.5)


@pytest.mark.parametrize("u_offset", [310.0, -310.0])
def test_the_margin_decides_at_the_border(u_offset):
    # u = 319.5 + 600 * x / z: x chosen to land 10 px inside the right (u = 629.5) or left (u = 9.5) border
    point = np.array([[u_offset / 600.0 * 0.5, 0.0, 0.0]])
    assert view_of(_at_depth(0.5), point, CAMERA, margin_px=5).sees_all
    view = view_of(_at_depth(0.5), point, CAMERA, margin_px=15)
    assert not view.sees_all and "outside the image" in view.reason


def test_behind_the_camera_and_outside_the_depth_range_are_named():
    behind = view_of(_at_depth(-0.5), np.zeros((2, 3)), CAMERA)
    assert "2 of 2 points behind the camera" == behind.reason and np.isnan(behind.pixels).all()
    far = view_of(_at_depth(1.5), np.zeros((1, 3)), CAMERA, depth_range_m=(0.2, 1.0))
    assert not far.inside[0] and "outside 0.2-1 m" in far.reason


def test_the_pixel_box_spans_the_points():
    points = np.array([[-0.05, -0.02, 0.0], [0.05, 0.03, 0.0]])
    box = view_of(_at_depth(0.5), points, CAMERA).pixel_box
    np.testing.assert_allclose(box, [319.5 - 60, 239.5 - 24, 319.5 + 60, 239.5 + 36])


def test_intrinsics_without_an_image_size_are_refused():
    with pytest.raises(ValueError, match="image size"):
        view_of(_at_depth(0.5), np.zeros((1, 3)), CameraIntrinsics.from_values(600, 600, 320, 240))
