"""The one ROS camera_info writer (camtip.io.camera_model.camera_info_text) and the one PNG writer
(camtip.io.image_files.write_png), shared by camtip intrinsics, handeye --out-intrinsics, extract and simulate."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from camtip.errors import InputError
from camtip.io.camera_model import CameraIntrinsics, camera_info_text, read_intrinsics, write_ros_camera_info
from camtip.io.extract_files import camera_info_yaml
from camtip.io.rosbag import CameraInfo

pytestmark = pytest.mark.unit

K = np.array([[606.6, 0.0, 320.6], [0.0, 605.5, 243.5], [0.0, 0.0, 1.0]])
D = np.array([0.1, -0.05, 0.001, 0.002, 0.0])


def test_both_camera_info_outputs_are_the_one_writers_text(tmp_path):
    """write_ros_camera_info (rectification I, projection [K | 0]) and extract's camera_info_yaml (as recorded)
    write the same text for the same camera: one writer."""
    write_ros_camera_info(tmp_path / "camera_info.yaml", CameraIntrinsics(K, D, 640, 480), name="d435")
    recorded = CameraInfo(640, 480, "d435", "plumb_bob", K, D, np.eye(3), np.hstack([K, np.zeros((3, 1))]))
    assert (tmp_path / "camera_info.yaml").read_text() == camera_info_yaml(recorded)
    back = read_intrinsics(tmp_path / "camera_info.yaml")
    assert np.array_equal(back.K, K) and np.array_equal(back.distortion, D) and (back.width, back.height) == (640, 480)


@pytest.mark.parametrize("model, written", [("plumb_bob", "plumb_bob"), ("equidistant", "equidistant"),
                                            ("yes", "'yes'"), ("", "''"), ("Fish Eye", "'Fish Eye'")])
def test_a_distortion_model_is_written_plain_only_when_yaml_reads_it_back_as_that_string(model, written):
    rectification = np.diag([1.0, -1.0, -1.0])
    text = camera_info_text(0, 0, "cam: #1 it's", K, model, D[:4], rectification, np.zeros((3, 4)))
    document = yaml.safe_load(text)
    assert f"distortion_model: {written}\n" in text and document["distortion_model"] == model
    assert list(document) == ["image_width", "image_height", "camera_name", "camera_matrix", "distortion_model",
                              "distortion_coefficients", "rectification_matrix", "projection_matrix"]
    assert document["camera_name"] == "cam: #1 it's" and document["distortion_coefficients"]["cols"] == 4
    assert document["rectification_matrix"]["data"] == rectification.ravel().tolist()


def test_the_png_writer_round_trips_and_refuses_what_png_cannot_hold(tmp_path):
    pytest.importorskip("cv2")
    from camtip.io.image_files import read_grey_image, write_png

    image = (np.arange(12 * 16) % 256).astype(np.uint8).reshape(12, 16)
    write_png(tmp_path / "image-3.png", image)
    assert np.array_equal(read_grey_image(tmp_path / "image-3.png"), image)
    assert [p.name for p in tmp_path.iterdir()] == ["image-3.png"]  # no temporary file left
    with pytest.raises(InputError, match="image-4.png cannot be encoded as PNG") as info:
        write_png(tmp_path / "image-4.png", np.zeros((4, 4, 5), np.uint8))
    assert info.value.found == "uint8 of shape (4, 4, 5)" and isinstance(info.value.__cause__, Exception)
    assert not (tmp_path / "image-4.png").exists()
