"""camtip.report.images: the worst image with its corners, the reprojection RMS per image."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.colors import to_hex

from camtip.io.camera_model import CameraIntrinsics
from camtip.report.figures import INLIER_COLOUR, NOMINAL_COLOUR, OUTLIER_COLOUR
from camtip.report.images import reprojection_rms_figure, worst_image_figure
from camtip.vision.boards import BoardSpec
from camtip.vision.detect import detect_board
from camtip.vision.pnp import project_points
from camtip.vision.render import look_at, render_board
from file_fixtures import png_size

pytestmark = pytest.mark.unit

CAMERA = CameraIntrinsics.from_values(303.3, 302.75, 160.3, 121.75, width=320, height=240)
BOARD = BoardSpec.chessboard(9, 6, 0.027)


@pytest.fixture(scope="module")
def view(tmp_path_factory):
    import cv2

    centre = np.array([4 * 0.027, 2.5 * 0.027, 0.0])
    cMo = look_at(centre, centre + np.array([0.05, -0.03, -0.5]), 0.3)
    image = render_board(BOARD, cMo, CAMERA, supersample=2)
    path = tmp_path_factory.mktemp("image") / "image-3.png"
    cv2.imwrite(str(path), image)
    detection = detect_board(image, BOARD)
    assert detection.found
    predicted = project_points(cMo, detection.object_points, CAMERA) + np.array([1.5, -0.5])  # a visible miss
    return path, detection.image_points, predicted


def test_worst_image_draws_both_corner_sets_and_names_the_error(view):
    path, detected, predicted = view
    figure = worst_image_figure(path, detected, predicted)
    ax = figure.axes[0]
    assert ax.images[0].get_array().shape == (240, 320)
    drawn = {line.get_label(): np.column_stack(line.get_data()) for line in ax.lines if line.get_label()[0] != "_"}
    assert np.allclose(drawn["detected corners"], detected)
    assert np.allclose(drawn["predicted by the calibration"], predicted)
    rms = np.sqrt(np.mean(np.sum((detected - predicted) ** 2, axis=1)))
    assert f"RMS {rms:.2f} px" in ax.get_title() and "image-3.png" in ax.get_title()


def test_worst_image_png_is_written_atomically(view, tmp_path):
    path, detected, predicted = view
    out = worst_image_figure(path, detected, predicted, path=tmp_path / "worst.png")
    width, height = png_size(out)
    assert width >= 600 and height >= 400
    assert [p.name for p in tmp_path.iterdir()] == ["worst.png"]
    with pytest.raises(ValueError, match="cannot be read"):
        worst_image_figure(tmp_path / "none.png", detected, predicted)


def test_rms_bars_follow_the_values_and_mark_skipped_and_untrusted(tmp_path):
    labels = ["1", "2", "4", "5", "7"]
    rms = [0.31, 0.28, None, 0.9, 0.35]
    figure = reprojection_rms_figure(labels, rms, outliers=["5"])
    bars = figure.axes[0].patches
    heights = [bar.get_height() for bar in bars]
    colours = [to_hex(bar.get_facecolor()) for bar in bars]
    assert np.allclose(heights[:4], [0.31, 0.28, 0.9, 0.35])  # the used images first, then the skipped one
    assert colours[:4] == [INLIER_COLOUR, INLIER_COLOUR, OUTLIER_COLOUR, INLIER_COLOUR]
    assert colours[4] == NOMINAL_COLOUR and heights[4] < 0.1
    assert png_size(reprojection_rms_figure(labels, rms, path=tmp_path / "rms.png"))[0] >= 600
    with pytest.raises(ValueError, match="5 labels for 4"):
        reprojection_rms_figure(labels, rms[:4])
