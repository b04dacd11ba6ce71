"""camtip extract: ROS 1 and ROS 2 bags (written here with rosbags) in, hand-eye files out.

The recordings (tests/bag_fixtures.py) hold 10 stops with motion between them, a
localiser that is exact while the robot is still and wild while it moves, and images
whose sharpest frames are taken while moving. Tolerances: the issue asks for 1e-6 on the
poses; the pipeline only interpolates between equal samples and averages equal messages,
so the true error is ~1e-15 and 1e-6 leaves room for nothing but a real fault.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import bag_fixtures as bags
from camtip import se3
from camtip.api import extract, handeye
from camtip.cli import main
from camtip.errors import MissingDependencyError, RecordingError
from camtip.io.handeye_folder import read_handeye_folder
from camtip.io.visp_yaml import write_pose_vector
from camtip.recording import StopCriteria

pytestmark = pytest.mark.end_to_end

POSE_TOL = 1e-6  # the tolerance (m and rotation-matrix entries)
MARGIN = StopCriteria().margin

RECORDINGS = {  # name: (writer, keyword arguments)
    "ros2-sqlite3-PoseStamped": (bags.write_ros2_bag, {"storage": "sqlite3"}),
    "ros2-mcap-TransformStamped": (bags.write_ros2_bag, {"storage": "mcap", "compressed": True,
                                                         "pose_type": "geometry_msgs/msg/TransformStamped"}),
    "ros1-PoseWithCovarianceStamped": (bags.write_ros1_bag, {}),
}


@pytest.fixture(scope="module")
def truth():
    return bags.make_truth(np.random.default_rng(14))


@pytest.fixture(scope="module")
def recordings(tmp_path_factory, truth):
    folder = tmp_path_factory.mktemp("bags")
    written = {}
    for name, (writer, options) in RECORDINGS.items():
        path = folder / (name + (".bag" if name.startswith("ros1") else ""))
        written[name] = writer(path, truth, np.random.default_rng(7), **options)
    return written


@pytest.fixture(scope="module")
def extractions(recordings, tmp_path_factory):
    """Each recording extracted once with its pose and image topics: name -> (result, folder)."""
    done = {}
    for name, bag in recordings.items():
        out = tmp_path_factory.mktemp("extracted") / name
        done[name] = (extract(bag, base="/base_link", end_effector="tool0", pose_topic=bags.POSE_TOPIC,
                              image_topic=_image_topic(name), out=out), out)
    return done


def _image_topic(name: str) -> str:
    return bags.COMPRESSED_TOPIC if "mcap" in name else bags.IMAGE_TOPIC


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "camtip", *map(str, args)], capture_output=True, text=True,
                          timeout=120)


def _cli(capsys, *args) -> tuple[int, str, str]:
    """``camtip ARGS`` in this process (the error paths; one test runs the real command)."""
    status = main([str(a) for a in args])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def _assert_pose(actual: np.ndarray, expected: np.ndarray) -> None:
    assert np.abs(actual - expected).max() < POSE_TOL


@pytest.mark.parametrize("name", list(RECORDINGS))
def test_ten_stops_give_ten_pairs_equal_to_the_still_poses(extractions, truth, name):
    result, out = extractions[name]
    assert [stop.number for stop in result.stops] == list(range(1, 11))
    assert result.skipped == []
    assert result.chain.frames == ["base_link", "link0", "link1", "tool0"]
    assert [stop.messages for stop in result.stops] == bags.expected_messages(truth, MARGIN)
    for stop, (start, end) in zip(result.stops, truth.stops):
        # the detected stop holds the true one up to one tf period (20 ms), and never more
        assert start - 0.021 <= stop.start and stop.end <= end + 0.021 and stop.window[0] > start
    data = read_handeye_folder(out)
    assert data.indices == list(range(1, 11))
    for k in range(10):  # the files, read back, are the robot's and the localiser's still poses
        _assert_pose(data.bMe[k], truth.bMe[k])
        _assert_pose(data.cMo[k], truth.cMo[k])
    lines = (out / "robot_poses.csv").read_text().splitlines()
    assert lines[0] == "tx,ty,tz,qx,qy,qz,qw" and len(lines) == 11
    values = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    robot = se3.pose_from_translation_quaternion(values[:, :3], values[:, 3:])
    _assert_pose(robot, truth.bMe)


@pytest.mark.parametrize("name", list(RECORDINGS))
def test_handeye_on_the_extraction_equals_handeye_on_the_poses_written_directly(extractions, truth, tmp_path, name,
                                                                                 capsys):
    extracted, direct = extractions[name][1], tmp_path / "direct"
    direct.mkdir()
    for k in range(10):
        write_pose_vector(direct / f"pose_fPe_{k + 1}.yaml", truth.bMe[k])
        write_pose_vector(direct / f"pose_cPo_{k + 1}.yaml", truth.cMo[k])
    from_bag, from_poses = handeye(extracted), handeye(direct)
    # same inputs to 1e-15: the solver's answers agree to far better than its 1e-6 input tolerance
    assert np.abs(from_bag.camera.aMb - from_poses.camera.aMb).max() < 1e-9
    assert np.abs(from_bag.target.aMb - from_poses.target.aMb).max() < 1e-9
    _assert_pose(from_bag.camera.aMb, truth.eMc)
    command = [_cli(capsys, "handeye", folder)[1].replace(str(folder), "DIR") for folder in (extracted, direct)]
    assert command[0] == command[1] and "10 poses" in command[0]


@pytest.mark.parametrize("name", list(RECORDINGS))
def test_the_sharpest_still_frame_and_the_intrinsics_are_written(extractions, truth, name):
    import cv2

    result, out = extractions[name]
    assert result.camera_info_topic == bags.INFO_TOPIC  # image_transport's namespace, compressed or not
    for k, grey in enumerate(truth.sharp_images, start=1):
        written = cv2.imread(str(out / f"image-{k}.png"), cv2.IMREAD_UNCHANGED)
        # colour frames were recorded rgb8 and are written in OpenCV's BGR order
        assert np.array_equal(written, grey if name.startswith("ros1") else bags.colour_of(grey)[:, :, ::-1])
    text = (out / "camera_info.yaml").read_text()
    info = yaml.safe_load(text)
    assert list(info) == ["image_width", "image_height", "camera_name", "camera_matrix", "distortion_model",
                          "distortion_coefficients", "rectification_matrix", "projection_matrix"]
    assert (info["image_width"], info["image_height"]) == (bags.IMAGE_SIZE[1], bags.IMAGE_SIZE[0])
    assert info["camera_name"] == bags.CAMERA_FRAME and info["distortion_model"] == "plumb_bob"
    assert info["camera_matrix"] == {"rows": 3, "cols": 3, "data": bags.INTRINSICS.reshape(-1).tolist()}
    assert info["distortion_coefficients"] == {"rows": 1, "cols": 5, "data": [0.1, -0.05, 0.001, 0.002, 0.0]}
    assert info["rectification_matrix"]["data"] == np.eye(3).reshape(-1).tolist()
    assert info["projection_matrix"]["rows"] == 3 and info["projection_matrix"]["cols"] == 4


def test_images_alone_give_robot_poses_and_images_but_no_target_poses(recordings, truth, tmp_path):
    out = tmp_path / "out"
    result = extract(recordings["ros1-PoseWithCovarianceStamped"], base="base_link", end_effector="tool0",
                     image_topic=bags.IMAGE_TOPIC, out=out)
    names = {path.name for path in result.files}
    assert {f"image-{k}.png" for k in range(1, 11)} <= names and {f"pose_fPe_{k}.yaml" for k in range(1, 11)} <= names
    assert not any(name.startswith("pose_cPo") for name in names)
    assert all(stop.cMo is None for stop in result.stops)


def test_a_message_without_a_stamp_is_placed_at_the_time_the_bag_recorded_it(tmp_path, truth):
    bag = bags.write_ros2_bag(tmp_path / "unstamped", truth, np.random.default_rng(5), images=False,
                              zero_pose_stamps=True)
    result = extract(bag, base="base_link", end_effector="tool0", pose_topic=bags.POSE_TOPIC)
    assert [stop.messages for stop in result.stops] == bags.expected_messages(truth, MARGIN)
    for stop, cMo in zip(result.stops, truth.cMo):
        _assert_pose(stop.cMo, cMo)


def test_the_command_prints_the_stops_the_chain_and_the_files(recordings, tmp_path):
    out = tmp_path / "out"
    process = _run("extract", recordings["ros1-PoseWithCovarianceStamped"], "--base", "base_link",
                   "--end-effector", "/tool0", "--pose-topic", "localiser/pose", "--out", out)
    assert process.returncode == 0, process.stderr
    text = process.stdout
    assert "10 stops" in text and "(ROS 1)" in text
    assert "base_link -> link0 (static) -> link1 -> tool0" in text
    assert "Skipped still intervals: 0" in text and f"camtip handeye {out}" in text
    assert len([line for line in text.splitlines() if re.match(r"^ +\d+ +\d+\.\d{3} ", line)]) == 10


def test_stops_without_a_pose_message_are_skipped_and_the_rest_numbered_in_order(tmp_path, truth, capsys):
    bag = bags.write_ros2_bag(tmp_path / "blind", truth, np.random.default_rng(3), images=False,
                              blind=frozenset({2, 5}))
    out = tmp_path / "out"
    status, text, err = _cli(capsys, "extract", bag, "--base", "base_link", "--end-effector", "tool0",
                             "--pose-topic", bags.POSE_TOPIC, "--out", out)
    assert status == 0, err
    assert text.count("no pose message") == 2 and "Skipped still intervals: 2" in text
    data = read_handeye_folder(out)
    kept = [k for k in range(10) if k not in (2, 5)]
    assert data.indices == list(range(1, 9))
    for k, truth_index in enumerate(kept):
        _assert_pose(data.bMe[k], truth.bMe[truth_index])
        _assert_pose(data.cMo[k], truth.cMo[truth_index])


def _error(capsys, *args) -> str:
    """The one error line of ``camtip ARGS``, checked to exit with status 2 and no traceback."""
    status, out, err = _cli(capsys, *args)
    assert status == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("camtip: error: ") and "Traceback" not in err
    return lines[0]


def test_an_unknown_frame_is_named_with_the_frames_of_the_bag_closest_first(recordings, tmp_path, capsys):
    out = tmp_path / "out"
    line = _error(capsys, "extract", recordings["ros2-sqlite3-PoseStamped"], "--base", "base_link",
                       "--end-effector", "tool_0", "--pose-topic", bags.POSE_TOPIC, "--out", out)
    assert "unknown frame 'tool_0'" in line
    listed = line.split("closest first): ")[1].split(", ")
    assert listed[0] == "tool0" and set(listed) == {"base_link", "link0", "link1", "tool0", "camera_link", "map",
                                                    "odom"}
    assert not out.exists()


def test_an_unknown_topic_is_named_with_the_usable_topics_of_the_bag(recordings, tmp_path, capsys):
    bag = recordings["ros2-mcap-TransformStamped"]
    line = _error(capsys, "extract", bag, "--base", "base_link", "--end-effector", "tool0", "--pose-topic",
                       "/localizer/pose", "--out", tmp_path / "out")
    assert "'/localizer/pose'" in line and "/localiser/pose (geometry_msgs/msg/TransformStamped)" in line
    line = _error(capsys, "extract", bag, "--base", "base_link", "--end-effector", "tool0", "--pose-topic",
                       bags.POSE_TOPIC, "--image-topic", "/camera/image", "--out", tmp_path / "out")
    assert "'/camera/image'" in line and bags.COMPRESSED_TOPIC in line
    line = _error(capsys, "extract", bag, "--base", "base_link", "--end-effector", "tool0", "--pose-topic", "/tf",
                       "--out", tmp_path / "out")
    assert "tf2_msgs/msg/TFMessage" in line and "/localiser/pose" in line
    assert not (tmp_path / "out").exists()


def test_a_broken_chain_names_both_frames_and_where_the_trees_end(recordings, tmp_path, capsys):
    line = _error(capsys, "extract", recordings["ros1-PoseWithCovarianceStamped"], "--base", "odom",
                       "--end-effector", "tool0", "--pose-topic", bags.POSE_TOPIC, "--out", tmp_path / "out")
    assert "no tf chain from 'odom' to 'tool0'" in line and "map -> odom" in line
    assert "base_link -> link0 -> link1 -> tool0" in line


@pytest.mark.parametrize("make", ["missing", "garbage.bag", "empty_folder", "garbage_folder", "truncated.bag"])
def test_a_bag_that_cannot_be_read_is_one_line_and_exit_2(recordings, tmp_path, make, capsys):
    bag = tmp_path / make
    if make == "garbage.bag":
        bag.write_bytes(b"not a bag at all\n" * 10)
    elif make == "empty_folder":
        bag.mkdir()
    elif make == "garbage_folder":
        bag.mkdir()
        (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [\n")
    elif make == "truncated.bag":
        data = Path(recordings["ros1-PoseWithCovarianceStamped"]).read_bytes()
        bag.write_bytes(data[: len(data) // 2])
    line = _error(capsys, "extract", bag, "--base", "base_link", "--end-effector", "tool0", "--pose-topic",
                       bags.POSE_TOPIC, "--out", tmp_path / "out")
    assert str(bag) in line
    assert not (tmp_path / "out").exists()


def test_an_output_folder_with_extracted_files_is_refused_and_left_alone(recordings, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "pose_fPe_11.yaml").write_text("stale\n")
    line = _error(capsys, "extract", recordings["ros2-sqlite3-PoseStamped"], "--base", "base_link",
                       "--end-effector", "tool0", "--pose-topic", bags.POSE_TOPIC, "--out", out)
    assert "already holds extracted files" in line and "pose_fPe_11.yaml" in line
    assert [p.name for p in out.iterdir()] == ["pose_fPe_11.yaml"]


def test_a_failed_write_leaves_nothing_behind(recordings, tmp_path, monkeypatch):
    from camtip.io import extract_files
    from camtip.errors import InputError

    calls = []

    def failing(path, data):
        calls.append(path)
        if len(calls) == 5:
            raise InputError("cannot write (disk full)", path=str(path))
        Path(path).write_bytes(data)

    monkeypatch.setattr(extract_files, "atomic_write_bytes", failing)
    out = tmp_path / "new" / "out"
    with pytest.raises(InputError, match="disk full"):
        extract(recordings["ros2-sqlite3-PoseStamped"], base="base_link", end_effector="tool0",
                pose_topic=bags.POSE_TOPIC, image_topic=bags.IMAGE_TOPIC, out=out)
    assert len(calls) == 5 and not out.exists()


def test_without_rosbags_the_message_says_how_to_install_it(recordings, monkeypatch, capsys, tmp_path):
    for module in [m for m in sys.modules if m == "rosbags" or m.startswith("rosbags.")]:
        monkeypatch.delitem(sys.modules, module)
    monkeypatch.setitem(sys.modules, "rosbags", None)  # import rosbags... raises ImportError
    with pytest.raises(MissingDependencyError, match=r"pip install 'camtip\[bags\]'"):
        extract(recordings["ros2-sqlite3-PoseStamped"], base="base_link", end_effector="tool0",
                pose_topic=bags.POSE_TOPIC)
    status = main(["extract", str(recordings["ros2-sqlite3-PoseStamped"]), "--base", "base_link",
                   "--end-effector", "tool0", "--pose-topic", bags.POSE_TOPIC, "--out", str(tmp_path / "out")])
    assert status == 2 and "camtip[bags]" in capsys.readouterr().err


def test_no_usable_stop_is_an_error_saying_why(recordings, tmp_path, capsys):
    line = _error(capsys, "extract", recordings["ros2-sqlite3-PoseStamped"], "--base", "base_link",
                       "--end-effector", "tool0", "--pose-topic", bags.POSE_TOPIC, "--min-stop", "5",
                       "--out", tmp_path / "out")
    assert "no usable stop" in line and "10 too short" in line


def test_bad_criteria_and_no_topic_are_refused(recordings, tmp_path, capsys):
    bag = recordings["ros2-sqlite3-PoseStamped"]
    line = _error(capsys, "extract", bag, "--base", "base_link", "--end-effector", "tool0", "--pose-topic",
                       bags.POSE_TOPIC, "--margin", "0.3", "--out", tmp_path / "out")
    assert "margin" in line
    line = _error(capsys, "extract", bag, "--base", "base_link", "--end-effector", "tool0", "--out", tmp_path / "out")
    assert "nothing to extract" in line
    with pytest.raises(RecordingError, match="same frame"):
        extract(bag, base="tool0", end_effector="/tool0", pose_topic=bags.POSE_TOPIC)


def test_a_bag_file_copied_under_another_name_of_its_storage_is_read(recordings, tmp_path):
    """A ROS 2 storage file alone (no metadata.yaml), as some tools hand them out."""
    storage = next(Path(recordings["ros2-mcap-TransformStamped"]).glob("*.mcap"))
    alone = tmp_path / "alone.mcap"
    shutil.copy(storage, alone)
    result = extract(alone, base="base_link", end_effector="tool0", pose_topic=bags.POSE_TOPIC)
    assert len(result.stops) == 10 and result.ros_version == 2


def _image_message(encoding: str, pixels: np.ndarray, *, big_endian: bool = False, pad: int = 0):
    from types import SimpleNamespace

    height, width = pixels.shape[:2]
    rows = pixels.astype(pixels.dtype.newbyteorder(">" if big_endian else "<")).reshape(height, -1).view(np.uint8)
    rows = np.hstack([rows, np.zeros((height, pad), np.uint8)])
    return SimpleNamespace(encoding=encoding, height=height, width=width, step=rows.shape[1],
                           is_bigendian=int(big_endian), data=rows.reshape(-1))


@pytest.mark.parametrize("encoding, channels, order", [
    ("rgb8", 3, [2, 1, 0]), ("bgr8", 3, [0, 1, 2]), ("rgba8", 4, [2, 1, 0]), ("bgra8", 4, [0, 1, 2]),
    ("mono8", 1, None), ("8UC3", 3, [0, 1, 2]),
])
def test_image_encodings_become_opencv_pixels(rng, encoding, channels, order):
    from camtip.io.rosbag import image_array

    pixels = rng.integers(0, 256, (5, 7, channels)).astype(np.uint8)
    got = image_array(_image_message(encoding, pixels if channels > 1 else pixels[:, :, 0], pad=3),
                      "sensor_msgs/msg/Image")
    assert np.array_equal(got, pixels[:, :, 0] if order is None else pixels[:, :, order])


@pytest.mark.parametrize("big_endian", [False, True])
def test_sixteen_bit_images_keep_their_values_in_either_byte_order(rng, big_endian):
    from camtip.io.rosbag import image_array

    pixels = rng.integers(0, 65536, (4, 6)).astype(np.uint16)
    got = image_array(_image_message("mono16", pixels, big_endian=big_endian), "sensor_msgs/msg/Image")
    assert got.dtype == np.uint16 and np.array_equal(got, pixels)


def test_images_that_cannot_be_read_are_refused(rng):
    from camtip.io.rosbag import image_array

    message = _image_message("mono8", rng.integers(0, 256, (4, 6)).astype(np.uint8))
    message.data = message.data[:-1]
    with pytest.raises(RecordingError, match="fewer bytes"):
        image_array(message, "sensor_msgs/msg/Image")
    message.encoding = "bayer_rggb8"
    with pytest.raises(RecordingError, match="'bayer_rggb8' is not supported.*mono8"):
        image_array(message, "sensor_msgs/msg/Image")


@pytest.mark.parametrize("topic, kind, expected", [
    ("/camera/color/image_raw", "sensor_msgs/msg/Image", "/camera/color/camera_info"),
    ("camera/color/image_raw/compressed", "sensor_msgs/msg/CompressedImage", "/camera/color/camera_info"),
    ("/image", "sensor_msgs/msg/Image", "/camera_info"),
])
def test_the_camera_info_topic_is_image_transports(topic, kind, expected):
    from camtip.io.rosbag import default_camera_info_topic

    assert default_camera_info_topic(topic, kind) == expected


def test_camera_info_without_distortion_is_written_as_plumb_bob_zeros():
    from camtip.commands.extract import _camera_info_to_write
    from camtip.io.extract_files import camera_info_yaml
    from camtip.io.rosbag import CameraInfo

    info = CameraInfo(640, 480, "camera", "", bags.INTRINSICS, np.zeros(0), np.eye(3), np.zeros((3, 4)))
    warnings: list[str] = []
    written = yaml.safe_load(camera_info_yaml(_camera_info_to_write(info, [], warnings)))
    assert written["distortion_model"] == "plumb_bob"
    assert written["distortion_coefficients"] == {"rows": 1, "cols": 5, "data": [0.0] * 5}
    assert len(warnings) == 1 and "no distortion" in warnings[0]
