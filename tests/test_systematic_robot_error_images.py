"""The arm's systematic error from rendered images: the gating keeps every view and the camera agrees."""

import numpy as np
import pytest

from camtip import api
from camtip.io.camera_model import write_visp_camera_xml
from camtip.io.visp_yaml import write_pose_vector
from camtip.simulate_arm import CELL_BOARD, D435_COLOUR, render_images

from systematic_fixtures import systematic_hand_eye

pytestmark = pytest.mark.end_to_end


def test_rendered_views_of_an_arm_with_kinematic_errors_are_all_kept(tmp_path):
    cv2 = pytest.importorskip("cv2")
    data = systematic_hand_eye(13, 0)  # without the rescue: 5 of 13 rejected here, 6 from the board poses alone
    for k, image in enumerate(render_images(data.cell, np.random.default_rng(0)), start=1):
        cv2.imwrite(str(tmp_path / f"image-{k}.png"), image)
        write_pose_vector(tmp_path / f"pose_fPe_{k}.yaml", data.measurements.bMe[k - 1])
    write_visp_camera_xml(tmp_path / "camera.xml", D435_COLOUR)
    result = api.handeye(tmp_path, board=CELL_BOARD)
    assert result.determined and result.diagnostics.outliers == []
    assert result.diagnostics.noise["target_covariance_bound"] is not None
    # The arm's error is not noise: it biases the camera beyond any ± (NEES ~50 here), and the run says so.
    assert "robot_noise_excess" in [w.code for w in result.diagnostics.warnings]
