"""The UR10e cell seen by an arm with kinematic errors (camtip.simulate_arm): frames, noise, images."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import arm, se3
from camtip.simulate_arm import CELL_BOARD, D435_COLOUR, arm_cell, board_pose_covariances, render_images

pytestmark = pytest.mark.unit


@pytest.fixture(scope="module")
def cell():
    return arm_cell(arm.simulate_arm_views(6, np.random.default_rng(0)), np.random.default_rng(1))


def test_the_cell_closes_through_the_true_arm(cell):
    seen = cell.views.true_arm.forward(cell.views.configurations) @ cell.eMk_true @ cell.cMo_true
    assert np.abs(seen - cell.bMo_true).max() < 1e-12
    # the detected poses differ from the true ones by the corner noise only: ~0.1 mm, ~1 mrad at most
    error = se3.log_se3(se3.inverse(cell.cMo_true) @ cell.cMo)
    assert np.abs(error[:, :3]).max() < 1e-3 and np.abs(error[:, 3:]).max() < 1e-2


def test_board_pose_covariances_are_the_corners_information(cell):
    from camtip.vision.pnp import projection_jacobian

    jacobian = projection_jacobian(cell.cMo_true[2], CELL_BOARD.object_points(), D435_COLOUR)
    expected = 0.3**2 * np.linalg.inv(jacobian.T @ jacobian)
    assert np.allclose(board_pose_covariances(cell.cMo_true[2:3])[0], expected, rtol=1e-10)
    assert np.allclose(cell.covariances[2], expected, rtol=1e-10)


def test_the_rendered_image_shows_the_board_at_its_true_pose(cell):
    pytest.importorskip("cv2")
    from camtip.vision.detect import detect_board
    from camtip.vision.pnp import board_pose

    image = render_images(cell, np.random.default_rng(3))[0]
    assert image.shape == (480, 640) and image.dtype == np.uint8
    pose = board_pose(detect_board(image, CELL_BOARD), D435_COLOUR)
    error = se3.log_se3(se3.inverse(cell.cMo_true[0]) @ pose.cMo)
    # PnP on a rendered image: well under a millimetre and 5 mrad of the true pattern pose
    assert np.linalg.norm(error[:3]) < 1e-3 and np.linalg.norm(error[3:]) < 5e-3
