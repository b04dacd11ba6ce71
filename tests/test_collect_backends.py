"""camtip collect's backends and checks without a robot or a camera: the UR, OpenCV, RealSense and folder
adapters against stand-ins of exactly the calls their libraries document, the live checks, the atomic
stop writer and the --robot/--camera values."""

from __future__ import annotations

import os
import sys
import types

import numpy as np
import pytest

from camtip import se3
from camtip.collect import checks
from camtip.collect.backends import Camera, CameraError, Robot, RobotError, parse_camera, parse_robot
from camtip.collect.stop_files import complete_stops, configuration_text, stop_names, write_stop
from camtip.errors import InputError, MissingDependencyError
from camtip.vision.detect import Detection

pytestmark = pytest.mark.unit


# ------------------------------------------------------------------------------------ --robot, --camera
@pytest.mark.parametrize("text, kind, argument", [("sim", "sim", ""), ("ur:10.0.0.5", "ur", "10.0.0.5")])
def test_robot_values(text, kind, argument):
    choice = parse_robot(text)
    assert (choice.kind, choice.argument) == (kind, argument)


@pytest.mark.parametrize("text, kind, argument", [
    ("sim", "sim", ""), ("opencv:2", "opencv", "2"), ("realsense", "realsense", ""),
    ("realsense:0123", "realsense", "0123"), ("folder:/tmp/x", "folder", "/tmp/x")])
def test_camera_values(text, kind, argument):
    choice = parse_camera(text)
    assert (choice.kind, choice.argument) == (kind, argument)


@pytest.mark.parametrize("text", ["ur", "ur:", "sim:1", "kuka:1"])
def test_bad_robot_values_name_the_choices(text):
    with pytest.raises(InputError, match=r"expected sim or ur:HOST"):
        parse_robot(text)


@pytest.mark.parametrize("text", ["opencv", "opencv:a", "folder:", "sim:2", "webcam"])
def test_bad_camera_values_name_the_choices(text):
    with pytest.raises(InputError, match=r"expected sim, opencv:N"):
        parse_camera(text)


# ---------------------------------------------------------------------------------------- the UR arm
class _Control:
    """Stand-in of ur_rtde's ``rtde_control.RTDEControlInterface(host)``: records moveJ / stopJ / stopScript."""

    def __init__(self, host):
        self.host, self.calls, self.answer = host, [], True

    def moveJ(self, q, speed, acceleration):  # noqa: N802 - ur_rtde's name
        self.calls.append(("moveJ", list(q), speed, acceleration))
        return self.answer

    def stopJ(self, acceleration):  # noqa: N802
        self.calls.append(("stopJ", acceleration))

    def stopScript(self):  # noqa: N802
        self.calls.append(("stopScript",))


class _Receive:
    """Stand-in of ``rtde_receive.RTDEReceiveInterface(host)``."""

    def __init__(self, host):
        self.host = host

    def getActualQ(self):  # noqa: N802
        return [0.1, -1.2, 1.3, -1.4, -1.5, 0.6]

    def getActualTCPPose(self):  # noqa: N802
        return [0.4, -0.2, 0.3, 0.0, 0.0, np.pi / 2]


@pytest.fixture
def rtde(monkeypatch):
    control = types.ModuleType("rtde_control")
    control.RTDEControlInterface = _Control
    receive = types.ModuleType("rtde_receive")
    receive.RTDEReceiveInterface = _Receive
    monkeypatch.setitem(sys.modules, "rtde_control", control)
    monkeypatch.setitem(sys.modules, "rtde_receive", receive)


def test_the_ur_arm_moves_with_the_scaled_speed_and_reads_joints_and_tcp(rtde):
    from camtip.collect.robot_ur import ACCELERATION_RAD_S2, URRobot

    robot = URRobot("192.0.2.1", joint_speed_rad_s=0.5)
    assert isinstance(robot, Robot) and robot.real and robot.control.host == "192.0.2.1"
    robot.move_to(np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]), 0.25, stop=3)
    assert robot.control.calls == [("moveJ", [0.1, 0.2, 0.3, 0.4, 0.5, 0.6], 0.125, 0.25 * ACCELERATION_RAD_S2)]
    np.testing.assert_allclose(robot.configuration(), [0.1, -1.2, 1.3, -1.4, -1.5, 0.6])
    # [x, y, z, rx, ry, rz]: a rotation vector of pi/2 about z turns x onto y
    pose = robot.controller_pose()
    np.testing.assert_allclose(pose[:3, 3], [0.4, -0.2, 0.3])
    np.testing.assert_allclose(pose[:3, :3] @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)
    robot.stop()
    robot.close()
    assert robot.control.calls[-2:] == [("stopJ", 2.0), ("stopScript",)]


def test_a_refused_ur_move_is_a_robot_error(rtde):
    from camtip.collect.robot_ur import URRobot

    robot = URRobot("192.0.2.1", joint_speed_rad_s=0.5)
    robot.control.answer = False
    with pytest.raises(RobotError, match="refused the move") as caught:
        robot.move_to(np.zeros(6), 1.0)
    assert caught.value.exit_status == 2


def test_the_ur_arm_without_ur_rtde_names_the_extra(monkeypatch):
    from camtip.collect.robot_ur import URRobot

    monkeypatch.setitem(sys.modules, "rtde_control", None)
    with pytest.raises(MissingDependencyError, match=r"needs ur_rtde: pip install 'camtip\[ur\]'"):
        URRobot("192.0.2.1", 0.5)


# ------------------------------------------------------------------------------------- the cameras
class _Capture:
    """Stand-in of ``cv2.VideoCapture(index)``: ``isOpened``, ``read`` -> (ok, frame), ``release``."""

    frames_left = 100
    opened = True

    def __init__(self, index):
        self.index, self.reads, self.released = index, 0, False

    def isOpened(self):  # noqa: N802
        return self.opened

    def read(self):
        self.reads += 1
        if self.reads > self.frames_left:
            return False, None
        return True, np.full((4, 5, 3), self.reads, dtype=np.uint8)

    def release(self):
        self.released = True


def test_the_opencv_camera_drops_the_queued_frames(monkeypatch):
    import cv2

    from camtip.collect.camera_opencv import FLUSH_FRAMES, OpenCVCamera

    monkeypatch.setattr(cv2, "VideoCapture", _Capture)
    camera = OpenCVCamera(2)
    assert isinstance(camera, Camera) and camera.capture.index == 2
    image = camera.grab()
    assert camera.capture.reads == FLUSH_FRAMES + 1 and image[0, 0, 0] == FLUSH_FRAMES + 1
    camera.close()
    assert camera.capture.released


def test_the_opencv_camera_says_when_it_cannot_open_or_read(monkeypatch):
    import cv2

    from camtip.collect.camera_opencv import OpenCVCamera

    monkeypatch.setattr(cv2, "VideoCapture", type("Closed", (_Capture,), {"opened": False}))
    with pytest.raises(CameraError, match=r"cannot open the camera 3"):
        OpenCVCamera(3)
    monkeypatch.setattr(cv2, "VideoCapture", type("Dry", (_Capture,), {"frames_left": 2}))
    with pytest.raises(CameraError, match=r"gave no image"):
        OpenCVCamera(0).grab()


class _Frame:
    def __init__(self, data):
        self.data = data

    def __bool__(self):
        return self.data is not None

    def get_data(self):
        return self.data


@pytest.fixture
def realsense(monkeypatch):
    """Stand-in of pyrealsense2: ``pipeline()`` (start, wait_for_frames, stop), ``config()`` (enable_device,
    enable_stream), ``stream.color``, ``format.bgr8``; records every call."""
    calls = []
    rs = types.ModuleType("pyrealsense2")
    rs.stream = types.SimpleNamespace(color="color")
    rs.format = types.SimpleNamespace(bgr8="bgr8")

    class Config:
        def enable_device(self, serial):
            calls.append(("enable_device", serial))

        def enable_stream(self, *args):
            calls.append(("enable_stream", *args))

    class Pipeline:
        count = 0

        def start(self, config):
            calls.append(("start",))

        def wait_for_frames(self, timeout_ms):
            Pipeline.count += 1
            frames = types.SimpleNamespace()
            frames.get_color_frame = lambda n=Pipeline.count: _Frame(np.full((480, 640, 3), n, dtype=np.uint8))
            return frames

        def stop(self):
            calls.append(("stop",))

    rs.pipeline, rs.config = Pipeline, Config
    monkeypatch.setitem(sys.modules, "pyrealsense2", rs)
    return calls


def test_the_realsense_camera_streams_colour_of_the_plan_size_from_the_serial_given(realsense):
    from camtip.collect.camera_realsense import FLUSH_FRAMES, FPS, RealSenseCamera

    camera = RealSenseCamera("0123", 640, 480)
    image = camera.grab()
    camera.close()
    assert realsense == [("enable_device", "0123"), ("enable_stream", "color", 640, 480, "bgr8", FPS), ("start",),
                         ("stop",)]
    assert image.shape == (480, 640, 3) and image[0, 0, 0] == FLUSH_FRAMES + 1


def test_the_realsense_camera_without_serial_takes_any_device(realsense):
    from camtip.collect.camera_realsense import RealSenseCamera

    RealSenseCamera("", 640, 480)
    assert not any(call[0] == "enable_device" for call in realsense)


def test_the_folder_camera_takes_only_an_image_written_after_the_grab_began(tmp_path):
    import cv2

    from camtip.collect.camera_folder import FolderCamera

    old = tmp_path / "old.png"
    cv2.imwrite(str(old), np.zeros((4, 4), dtype=np.uint8))
    os.utime(old, (1000.0, 1000.0))
    now = [2000.0]

    def sleep(seconds):  # the grabber writes a new image while the camera waits
        now[0] += seconds
        new = tmp_path / "new.png"
        if not new.exists():
            cv2.imwrite(str(new), np.full((4, 4), 7, dtype=np.uint8))
            os.utime(new, (now[0], now[0]))

    camera = FolderCamera(tmp_path, clock=lambda: now[0], sleep=sleep)
    assert camera.grab()[0, 0] == 7


def test_the_folder_camera_gives_up_when_no_new_image_comes(tmp_path):
    import cv2

    from camtip.collect.camera_folder import FolderCamera

    cv2.imwrite(str(tmp_path / "old.png"), np.zeros((4, 4), dtype=np.uint8))
    os.utime(tmp_path / "old.png", (1000.0, 1000.0))
    now = [2000.0]
    camera = FolderCamera(tmp_path, timeout_s=1.0, clock=lambda: now[0],
                          sleep=lambda s: now.__setitem__(0, now[0] + s))
    with pytest.raises(CameraError, match=r"no new image within 1 s"):
        camera.grab()


# -------------------------------------------------------------------------------------- the checks
def _detection(points) -> Detection:
    points = np.asarray(points, dtype=float)
    return Detection(True, points, np.zeros((len(points), 3)), np.arange(len(points)))


def test_a_corner_near_the_edge_fails_the_board_check_and_is_named():
    inside = _detection([[100, 100], [200, 150]])
    assert checks.check_board(inside, 640, 480).passed
    near = checks.check_board(_detection([[100, 100], [633, 150]]), 640, 480)
    assert not near.passed and "corner 1 at (633, 150) px is 6.0 px from the image edge" in near.reason
    missed = checks.check_board(Detection.not_found("no grid"), 640, 480)
    assert not missed.passed and missed.reason == "board not found (no grid)"


def test_the_corner_shift_is_the_mean_motion_of_the_common_corners():
    first = _detection([[100, 100], [200, 100], [300, 100]])
    moved = _detection([[100.3, 100.4], [200.3, 100.4], [300.3, 100.4]])
    assert checks.corner_shift_px(first, moved) == pytest.approx(0.5)
    noisy = _detection([[100.1, 100], [199.9, 100], [300, 100]])  # noise, no motion
    assert checks.corner_shift_px(first, noisy) == pytest.approx(0.0, abs=1e-12)


def test_the_joint_error_names_the_worst_joint():
    assert checks.joint_error(np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.002, 2.0])) == (pytest.approx(0.002), 1)


# ------------------------------------------------------------------------------------ the stop files
def test_a_stop_is_written_as_three_files_with_the_exact_joint_values(tmp_path):
    joints = np.array([0.1, -1.2345678901234567, 3.0])
    bMe = se3.make_pose(se3.exp_so3(np.array([0.1, 0.2, 0.3])), np.array([0.4, 0.5, 0.6]))
    write_stop(tmp_path, 7, np.zeros((8, 8), dtype=np.uint8), bMe, joints, "test")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(stop_names(7))
    line = (tmp_path / "configuration_7").read_text()
    assert line.count("\n") == 1 and np.array_equal(np.array(line.split(","), dtype=float), joints)
    assert configuration_text(joints) == line
    from camtip.io.visp_yaml import read_pose_vector

    np.testing.assert_allclose(read_pose_vector(tmp_path / "pose_fPe_7.yaml"), bMe, atol=1e-12)
    assert complete_stops(tmp_path, [6, 7]) == [7]


@pytest.mark.parametrize("failing", [1, 3])
def test_a_stop_interrupted_while_its_files_are_renamed_leaves_nothing(tmp_path, monkeypatch, failing):
    """Ctrl-C at the first or the last rename: no file of the stop, no temporary file."""
    real, count = os.replace, [0]

    def replace(a, b):
        count[0] += 1
        if count[0] == failing:
            raise KeyboardInterrupt
        real(a, b)

    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(KeyboardInterrupt):
        write_stop(tmp_path, 2, np.zeros((8, 8), dtype=np.uint8), np.eye(4), np.zeros(6), "test")
    assert list(tmp_path.iterdir()) == []
