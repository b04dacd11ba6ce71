"""Camera intrinsics files: ViSP's XML, ROS camera_info YAML, OpenCV's FileStorage files."""

from __future__ import annotations

import numpy as np
import pytest

from camtip.io.camera_model import (CameraIntrinsics, CameraModelError, default_intrinsics_path, read_intrinsics,
                                    write_visp_camera_xml)

pytestmark = pytest.mark.unit

FX, FY, CX, CY = 606.6, 605.5, 320.6, 243.5

VISP_WITHOUT = """<?xml version="1.0"?>
<root>
  <!--This file stores intrinsic camera parameters used
   in the vpCameraParameters Class of ViSP available
   at https://visp.inria.fr/download/ .-->
  <camera>
    <!--Name of the camera-->
    <name>Camera</name>
    <!--Size of the image on which camera calibration was performed-->
    <image_width>640</image_width>
    <image_height>480</image_height>
    <!--Intrinsic camera parameters computed for each projection model-->
    <model>
      <!--Projection model type-->
      <type>perspectiveProjWithoutDistortion</type>
      <!--Pixel ratio-->
      <px>606.6</px>
      <py>605.5</py>
      <!--Principal point-->
      <u0>320.6</u0>
      <v0>243.5</v0>
    </model>
  </camera>
</root>
"""

WITH_MODEL = """    <model>
      <type>perspectiveProjWithDistortion</type>
      <px>600.1</px>
      <py>599.2</py>
      <u0>321.5</u0>
      <v0>240.25</v0>
      <kud>-0.125</kud>
      <kdu>0.130</kdu>
    </model>
"""


def _visp(models: str, *, cameras: int = 1) -> str:
    camera = ("  <camera>\n    <name>{name}</name>\n    <image_width>640</image_width>\n"
              "    <image_height>480</image_height>\n" + models + "  </camera>\n")
    body = "".join(camera.format(name=f"cam{k}") for k in range(cameras))
    return '<?xml version="1.0" encoding="UTF-8"?>\n<root>\n' + body + "</root>\n"


def _without_model() -> str:
    return VISP_WITHOUT.split("<model>")[1].split("</model>")[0].join(["    <model>", "</model>\n"])


def test_visp_without_distortion(tmp_path):
    path = tmp_path / "camera.xml"
    path.write_text(VISP_WITHOUT)
    camera = read_intrinsics(path)
    assert np.array_equal(camera.K, [[FX, 0, CX], [0, FY, CY], [0, 0, 1]])
    assert camera.distortion.size == 0 and not camera.has_distortion
    assert (camera.width, camera.height, camera.source) == (640, 480, str(path))
    assert "WithoutDistortion" in camera.model


@pytest.mark.parametrize("order", ["with first", "without first"])
def test_visp_with_both_models_uses_the_one_with_distortion_unless_asked(tmp_path, order):
    """Issue 27: the model without distortion put the real cell's camera 4.8 mm from camera_info.yaml's; the
    model with it is the closer camera, and the model read is named (order in the file must not matter)."""
    path = tmp_path / "camera.xml"
    models = WITH_MODEL + _without_model() if order == "with first" else _without_model() + WITH_MODEL
    path.write_text(_visp(models))
    distorted = read_intrinsics(path)
    assert np.array_equal(distorted.K, [[600.1, 0, 321.5], [0, 599.2, 240.25], [0, 0, 1]])
    assert np.array_equal(distorted.distortion, [-0.125, 0, 0, 0, 0])  # kud is OpenCV's k1
    assert distorted.model == "ViSP perspectiveProjWithDistortion"
    camera = read_intrinsics(path, visp_model="perspectiveProjWithoutDistortion")
    assert camera.K[0, 0] == FX and not camera.has_distortion


def test_visp_kud_is_opencv_k1(tmp_path):
    """ViSP's u = u0 + px x (1 + kud r^2) is what OpenCV projects with k1 = kud."""
    import cv2

    path = tmp_path / "camera.xml"
    path.write_text(_visp(WITH_MODEL))
    camera = read_intrinsics(path)
    point = np.array([[0.21, -0.13, 1.0]])
    pixels, _ = cv2.projectPoints(point, np.zeros(3), np.zeros(3), camera.K, camera.distortion)
    x, y = point[0, :2]
    visp = [321.5 + 600.1 * x * (1 - 0.125 * (x * x + y * y)), 240.25 + 599.2 * y * (1 - 0.125 * (x * x + y * y))]
    assert np.allclose(pixels.reshape(2), visp, atol=1e-9)


@pytest.mark.parametrize("text, message", [
    (_visp("    <model><type>ProjWithKannalaBrandtDistortion</type><px>1</px></model>\n"), "no perspectiveProj"),
    (_visp(_without_model().replace("<px>606.6</px>", "")), "no <px>"),
    (_visp(_without_model().replace("<px>606.6</px>", "<px>six</px>")), "bad <px>"),
    (_visp(_without_model().replace("<px>606.6</px>", "<px>-606.6</px>")), "bad camera matrix"),
    (_visp(_without_model(), cameras=2), "several cameras"),
    (_visp(_without_model()).replace("<image_width>640", "<image_width>wide"), "bad image_width"),
    ("<root><camera><name>x</name>\n<model></camera></root>\n", "XML syntax error"),
    ("<calibration><fx>1</fx></calibration>\n", "unknown XML camera file"),
])
def test_bad_visp_files_are_refused_naming_the_file(tmp_path, text, message):
    path = tmp_path / "camera.xml"
    path.write_text(text)
    with pytest.raises(CameraModelError, match=message) as info:
        read_intrinsics(path)
    assert info.value.path == str(path)


def test_visp_camera_chosen_by_name(tmp_path):
    path = tmp_path / "camera.xml"
    path.write_text(_visp(_without_model(), cameras=2))
    assert read_intrinsics(path, camera_name="cam1").K[0, 0] == FX
    with pytest.raises(CameraModelError, match="no camera of that name"):
        read_intrinsics(path, camera_name="cam7")


def test_xml_syntax_error_names_the_line(tmp_path):
    path = tmp_path / "camera.xml"
    path.write_text("<root>\n<camera>\n<px>1</py>\n</camera></root>\n")
    with pytest.raises(CameraModelError) as info:
        read_intrinsics(path)
    assert info.value.line == 3


ROS_CALIBRATION = """image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [606.6, 0, 320.6, 0, 605.5, 243.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.1, 0.02, 0.001, -0.002, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
"""

ROSTOPIC_ECHO = """header:
  seq: 12
  stamp:
    secs: 1
    nsecs: 2
  frame_id: "camera_color_optical_frame"
height: 480
width: 640
distortion_model: "plumb_bob"
D: [0.0, 0.0, 0.0, 0.0, 0.0]
K: [606.6, 0.0, 320.6, 0.0, 605.5, 243.5, 0.0, 0.0, 1.0]
R: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
P: [606.6, 0.0, 320.6, 0.0, 0.0, 605.5, 243.5, 0.0, 0.0, 0.0, 1.0, 0.0]
binning_x: 0
binning_y: 0
---
"""

ROS2_ECHO = ROSTOPIC_ECHO.replace("\nD:", "\nd:").replace("\nK:", "\nk:").replace("D: [0.0, 0.0, 0.0, 0.0, 0.0]",
                                                                                 "d: []")


def test_ros_camera_info_yaml(tmp_path):
    path = tmp_path / "camera_info.yaml"
    path.write_text(ROS_CALIBRATION)
    camera = read_intrinsics(path)
    assert np.array_equal(camera.K, [[FX, 0, CX], [0, FY, CY], [0, 0, 1]])
    assert np.array_equal(camera.distortion, [-0.1, 0.02, 0.001, -0.002, 0.0])
    assert (camera.width, camera.height) == (640, 480)


@pytest.mark.parametrize("text", [ROSTOPIC_ECHO, ROS2_ECHO.replace("d: [0.0, 0.0, 0.0, 0.0, 0.0]", "d: []")])
def test_camera_info_message_as_topic_echo_prints_it(tmp_path, text):
    path = tmp_path / "info.yaml"
    path.write_text(text)
    camera = read_intrinsics(path)
    assert np.array_equal(camera.K, [[FX, 0, CX], [0, FY, CY], [0, 0, 1]])
    assert not camera.has_distortion
    assert (camera.width, camera.height) == (640, 480)


@pytest.mark.parametrize("text, message", [
    (ROS_CALIBRATION.replace("plumb_bob", "equidistant"), "unsupported distortion model"),
    (ROS_CALIBRATION.replace("data: [606.6, 0, 320.6, 0, 605.5, 243.5, 0, 0, 1]", "data: [606.6, 0, 320.6]"),
     "does not have the size"),
    (ROS_CALIBRATION.replace("rows: 3\n  cols: 3\n  data: [606.6", "rows: 1\n  cols: 3\n  data: [606.6"),
     "does not have the size"),
    (ROS_CALIBRATION.replace("0.001, -0.002, 0.0]", "0.001]"), "does not have the size"),
    (ROS_CALIBRATION.replace("cols: 5", "cols: 3").replace("0.001, -0.002, 0.0]", "0.001]"), "bad distortion"),
    (ROS_CALIBRATION.replace("-0.1,", "oops,"), "bad distortion_coefficients"),
    (ROS_CALIBRATION.replace("camera_matrix", "matrix"), "no camera matrix"),
    (ROS_CALIBRATION.replace("0, 0, 1]\ndistortion", "0, 0, 2]\ndistortion"), "bad camera matrix"),
    ("- 1\n- 2\n", "not a camera file"),
    ("", "not a camera file"),
])
def test_bad_yaml_files_are_refused_naming_the_file(tmp_path, text, message):
    path = tmp_path / "camera_info.yaml"
    path.write_text(text)
    with pytest.raises(CameraModelError, match=message) as info:
        read_intrinsics(path)
    assert info.value.path == str(path)


def test_yaml_syntax_error_names_the_line(tmp_path):
    path = tmp_path / "camera_info.yaml"
    path.write_text("image_width: 640\ncamera_matrix: {rows: 3\n  cols: [\n")
    with pytest.raises(CameraModelError, match="YAML syntax") as info:
        read_intrinsics(path)
    assert info.value.line is not None


def test_missing_file_and_binary_file_are_refused(tmp_path):
    with pytest.raises(CameraModelError, match="no such file"):
        read_intrinsics(tmp_path / "nothing.xml")
    (tmp_path / "b.yaml").write_bytes(b"\x89PNG\x00\x01")
    with pytest.raises(CameraModelError, match="not a text file"):
        read_intrinsics(tmp_path / "b.yaml")


@pytest.mark.parametrize("suffix, names", [(".yaml", ("camera_matrix", "distortion_coefficients")),
                                           (".xml", ("camera_matrix", "distortion_coefficients")),
                                           (".yml", ("K", "D"))])
def test_opencv_filestorage_files(tmp_path, rng, suffix, names):
    """Files written by cv2.FileStorage itself (YAML with %YAML:1.0, or XML)."""
    import cv2

    K = np.array([[FX + rng.uniform(), 0, CX], [0, FY, CY + rng.uniform()], [0, 0, 1]])
    distortion = rng.normal(size=(1, 8)) * 0.01
    path = tmp_path / ("calibration" + suffix)
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    storage.write("image_width", 640)
    storage.write("image_height", 480)
    storage.write(names[0], K)
    storage.write(names[1], distortion)
    storage.release()
    if suffix != ".xml":
        assert path.read_text().startswith("%YAML")  # OpenCV 4 writes %YAML:1.0, OpenCV 5 %YAML 1.2
    camera = read_intrinsics(path)
    assert np.allclose(camera.K, K, rtol=1e-15) and np.allclose(camera.distortion, distortion.ravel(), rtol=1e-15)
    assert (camera.width, camera.height) == (640, 480)


OPENCV4_YAML = """%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 6.0660000000000002e+02, 0., 3.2060000000000002e+02, 0.,
       6.0550000000000000e+02, 2.4350000000000000e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -1.0000000000000001e-01, 1e-2, 0., 0., 0. ]
"""


def test_opencv4_yaml_with_its_directive_and_tags(tmp_path):
    path = tmp_path / "ost.yaml"
    path.write_text(OPENCV4_YAML)
    camera = read_intrinsics(path)
    assert np.allclose(camera.K, [[FX, 0, CX], [0, FY, CY], [0, 0, 1]], rtol=1e-15)
    assert np.array_equal(camera.distortion, [-0.1, 0.01, 0, 0, 0])  # "1e-2" is a string to YAML 1.1


def test_tilted_sensor_refused_and_distortion_lengths_checked():
    with pytest.raises(CameraModelError, match="tilted"):
        CameraIntrinsics.from_values(FX, FY, CX, CY, [0.0] * 12 + [0.01, 0.0])
    with pytest.raises(CameraModelError, match="bad distortion"):
        CameraIntrinsics.from_values(FX, FY, CX, CY, [0.1, 0.0, 0.0])
    with pytest.raises(CameraModelError, match="bad camera matrix"):
        CameraIntrinsics(np.array([[FX, 2.0, CX], [0, FY, CY], [0, 0, 1]]), np.zeros(5))


@pytest.mark.parametrize("distortion", [(), (-0.07, 0.0, 0.0, 0.0, 0.0)])
def test_visp_writer_round_trips(tmp_path, distortion):
    camera = CameraIntrinsics.from_values(FX + 0.123456789, FY, CX, CY - 1e-7, distortion, width=640, height=480)
    write_visp_camera_xml(tmp_path / "camera.xml", camera, name="D435 <colour>")
    back = read_intrinsics(tmp_path / "camera.xml")
    assert np.array_equal(back.K, camera.K) and (back.width, back.height) == (640, 480)
    assert np.array_equal(back.distortion, camera.distortion)


def test_visp_writer_refuses_what_visp_cannot_hold(tmp_path):
    camera = CameraIntrinsics.from_values(FX, FY, CX, CY, (-0.07, 0.01, 0.0, 0.0, 0.0))
    with pytest.raises(CameraModelError, match="one radial coefficient"):
        write_visp_camera_xml(tmp_path / "camera.xml", camera)
    assert not (tmp_path / "camera.xml").exists()


def test_default_intrinsics_path(tmp_path):
    with pytest.raises(CameraModelError, match="no camera intrinsics"):
        default_intrinsics_path(tmp_path)
    (tmp_path / "camera_info.yaml").write_text(ROS_CALIBRATION)
    assert default_intrinsics_path(tmp_path) == tmp_path / "camera_info.yaml"
    (tmp_path / "camera_info.yaml").unlink()
    (tmp_path / "camera.xml").write_text(VISP_WITHOUT)
    assert default_intrinsics_path(tmp_path) == tmp_path / "camera.xml"


def test_two_intrinsics_files_in_one_folder_are_refused_naming_both(tmp_path):
    """Issue 27: camera.xml was taken silently beside camera_info.yaml (7.5 mm off); now neither is chosen."""
    (tmp_path / "camera_info.yaml").write_text(ROS_CALIBRATION)
    (tmp_path / "camera.xml").write_text(VISP_WITHOUT)
    with pytest.raises(CameraModelError, match="several camera intrinsics files") as info:
        default_intrinsics_path(tmp_path)
    assert "camera.xml and camera_info.yaml" in str(info.value) and "--camera" in str(info.value)
    assert info.value.path == str(tmp_path)


def test_the_extractors_camera_info_is_read_back(tmp_path):
    """camtip extract writes camera_info.yaml; camtip handeye --board finds and reads it."""
    from camtip.io.extract_files import CAMERA_INFO_NAME, camera_info_yaml
    from camtip.io.rosbag import CameraInfo

    K = np.array([[606.6, 0.0, 320.6], [0.0, 605.5, 243.5], [0.0, 0.0, 1.0]])
    D = np.array([0.1, -0.05, 0.001, 0.002, 0.0])
    P = np.hstack([K, np.zeros((3, 1))])
    info = CameraInfo(640, 480, "camera_color_optical_frame", "plumb_bob", K, D, np.eye(3), P)
    (tmp_path / CAMERA_INFO_NAME).write_text(camera_info_yaml(info))
    path = default_intrinsics_path(tmp_path)
    assert path.name == CAMERA_INFO_NAME
    camera = read_intrinsics(path)
    np.testing.assert_allclose(camera.K, K, atol=1e-12)
    np.testing.assert_allclose(camera.distortion[:5], D, atol=1e-12)
    assert (camera.width, camera.height) == (640, 480)


def test_the_visp_kdu_written_undistorts_the_kud_model_better_than_minus_kud(tmp_path):
    """Issue 27: kdu is fitted to the kud model over the image, not written as -kud (mutant: -kud)."""
    from camtip.io.camera_model import visp_kdu

    camera = CameraIntrinsics.from_values(600.0, 600.0, 320.0, 240.0, (-0.25, 0, 0, 0, 0), width=640, height=480)
    path = tmp_path / "camera.xml"
    write_visp_camera_xml(path, camera)
    kdu = float(path.read_text().split("<kdu>")[1].split("</kdu>")[0])
    assert kdu == visp_kdu(camera.K, -0.25, 640, 480) and kdu != 0.25

    def miss_px(k: float) -> float:  # ViSP's undistortion with kdu = k against the exact inverse, worst pixel
        x_u = np.stack(np.meshgrid(np.linspace(-0.5, 0.5, 21), np.linspace(-0.38, 0.38, 17)), -1).reshape(-1, 2)
        x_d = x_u * (1 - 0.25 * np.sum(x_u**2, axis=1, keepdims=True))
        back = x_d * (1 + k * np.sum(x_d**2, axis=1, keepdims=True))
        return 600.0 * float(np.max(np.linalg.norm(back - x_u, axis=1)))

    assert miss_px(kdu) < 0.5 * miss_px(0.25)
    assert visp_kdu(camera.K, -0.25, None, None) == 0.25  # without the image size: the first-order inverse
