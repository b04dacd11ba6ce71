"""Eye-in-hand ``camtip handeye`` robot model out: the camera joint under the end effector, patched and reloaded
with pinocchio; the board fixed to the base as a snippet."""

from __future__ import annotations

import json

import numpy as np
import pytest

import robot_fixtures as fx
from camtip import se3
from camtip.cli import main
from camtip.io.visp_yaml import write_pose_vector
from camtip.simulate import simulate_hand_eye

pytestmark = pytest.mark.end_to_end

pin = pytest.importorskip("pinocchio")

END_EFFECTOR = "ur10e_d435_mount_link"
CAMERA_SUBTREE = {"ref_camera_link", "camera_link", "camera_color_optical_frame"}
EXACT = 1e-9


def _placements(text: str) -> dict[str, np.ndarray]:
    model = pin.buildModelFromXML(text)
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    return {f.name: data.oMf[i].homogeneous.copy() for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY}


def _pose(entry: dict) -> np.ndarray:
    return se3.pose_from_translation_quaternion(np.array(entry["translation"]), np.array(entry["quaternion_xyzw"]))


def _cell(tmp_path, frame: str, bMe=None, seed: int = 5, poses_in: str | None = None, **keys):
    """Eye-in-hand pose files with the board poses in ``poses_in`` (default ``frame``: ref_camera_link or the optical
    frame below it); the URDF's camera joint is the published nominal, the truth off it by the mounting tolerance."""
    (tmp_path / "cell.urdf").write_text(fx.cell_urdf())
    placements = _placements(fx.cell_urdf())
    rMk = se3.inverse(placements["ref_camera_link"]) @ placements[poses_in or frame]
    rng = np.random.default_rng(seed)
    simulation = simulate_hand_eye(12, rng)
    if bMe is None:
        bMe, cMo = simulation.bMe, simulation.cMo
    else:  # other robot poses, the board poses seen from them with 0.3 mm noise
        bMe = bMe(simulation)
        cMo = se3.inverse(bMe @ simulation.eMc_true) @ simulation.bMo_true
        cMo[:, :3, 3] += rng.normal(size=(len(bMe), 3)) * 3e-4
    folder = tmp_path / "data"
    folder.mkdir()
    for k in range(len(bMe)):
        write_pose_vector(folder / f"pose_fPe_{k}.yaml", bMe[k])
        write_pose_vector(folder / f"pose_cPo_{k}.yaml", se3.inverse(rMk) @ cMo[k])
    model = {"urdf": "cell.urdf", "end_effector_frame": END_EFFECTOR, "camera_frame": frame, "base_frame": "base_link",
             **keys}
    setup = tmp_path / "setup.yaml"
    setup.write_text("robot_model:\n" + "".join(f"  {k}: {v}\n" for k, v in model.items()))
    return folder, setup, simulation.eMc_true @ rMk, simulation.bMo_true


@pytest.mark.parametrize("frame, keys", [("ref_camera_link", {}),
                                         ("camera_color_optical_frame", {"camera_joint": "ref_camera_joint"})])
def test_the_patched_urdf_puts_the_camera_where_the_calibration_says(tmp_path, frame, keys, capsys):
    """The camera joint (named, or found above the camera frame: its parent is the end effector) is patched;
    pinocchio's forward kinematics of the written URDF gives the estimated eMc (1e-9), and nothing else moves."""
    folder, setup, eMk, _ = _cell(tmp_path, frame, **keys)
    out, result = tmp_path / "patched.urdf", tmp_path / "r.json"
    assert main(["handeye", str(folder), "--setup", str(setup), "--write-urdf", str(out), "--json", str(result)]) == 0
    printed = capsys.readouterr().out
    assert f"joint ref_camera_joint (ref_camera_link in {END_EFFECTOR})" in printed
    document = json.loads(result.read_text())
    assert not [w for w in document["warnings"] if "turned" in w]
    eMc = _pose(document["camera_in_end_effector"])
    after, before = _placements(out.read_text()), _placements((tmp_path / "cell.urdf").read_text())
    assert np.abs(se3.inverse(after[END_EFFECTOR]) @ after[frame] - eMc).max() < EXACT
    assert np.linalg.norm(eMc[:3, 3] - eMk[:3, 3]) < 3e-3  # the truth, not only the file, within mm
    assert se3.rotation_angle(eMc[:3, :3].T @ eMk[:3, :3]) < 0.01
    moved = {name for name in before if np.abs(before[name] - after[name]).max() > 1e-12}
    assert moved == CAMERA_SUBTREE
    assert document["robot_model"]["joints"].keys() == {"ref_camera_joint"}


def test_the_snippets_the_tf_line_and_the_board_in_the_base(tmp_path, capsys):
    folder, setup, _, bMo = _cell(tmp_path, "ref_camera_link")
    yaml_out, tf_out, board_out = tmp_path / "camera.yaml", tmp_path / "tf.sh", tmp_path / "board.urdf"
    assert main(["handeye", str(folder), "--setup", str(setup), "--write-camera-yaml", str(yaml_out),
                 "--write-tf-command", str(tf_out), "--write-board-snippet", str(board_out)]) == 0
    capsys.readouterr()
    words, flags, origin, from_yaml = fx.tf_line_and_camera_yaml(tf_out, yaml_out)
    assert words[:4] == ["ros2", "run", "tf2_ros", "static_transform_publisher"]
    assert flags["--frame-id"] == END_EFFECTOR and flags["--child-frame-id"] == "ref_camera_link"
    assert np.abs(from_yaml - origin).max() < 1e-9  # the YAML and the tf line carry the same joint origin
    board = board_out.read_text()
    assert '<parent link="base_link"/>' in board
    attributes = board.split('<origin xyz="')[1].split('"')
    board_pose = se3.make_pose(se3.rpy_to_matrix(np.array([float(v) for v in attributes[2].split()])),
                               np.array([float(v) for v in attributes[0].split()]))
    assert np.linalg.norm(board_pose[:3, 3] - bMo[:3, 3]) < 3e-3
    assert se3.rotation_angle(board_pose[:3, :3].T @ bMo[:3, :3]) < 0.01


@pytest.mark.parametrize("keys, message", [
    ({"camera_joint": "camera_color_optical_joint"}, "not the end effector"),
    ({"end_effector_frame": "ur10e_tool_link"}, "has the end effector 'ur10e_tool_link' as its parent"),
])
def test_a_camera_joint_not_hanging_from_the_end_effector_is_refused(tmp_path, keys, message, capsys):
    """A named joint whose parent is not the end effector, or no joint above the camera frame with it as parent:
    exit 2 naming the setup's line, before solving, and nothing written."""
    folder, setup, _, _ = _cell(tmp_path, "camera_color_optical_frame", **keys)
    out, result = tmp_path / "patched.urdf", tmp_path / "r.json"
    assert main(["handeye", str(folder), "--setup", str(setup), "--write-urdf", str(out), "--json", str(result)]) == 2
    error = capsys.readouterr().err
    assert message in error and "setup.yaml" in error and len(error.strip().splitlines()) == 1
    assert not out.exists() and not result.exists()


def test_nothing_is_written_when_the_data_do_not_determine_the_camera(tmp_path, capsys):
    """Rotations about one axis only: exit 3, the URDF and the snippets are not written."""
    def one_axis(simulation):
        axis = np.array([0.2, -0.3, 0.93]) / np.linalg.norm([0.2, -0.3, 0.93])
        turns = se3.make_pose(se3.exp_so3(np.outer(np.linspace(0.0, 1.2, 8), axis)), np.zeros((8, 3)))
        return simulation.bMe[0] @ turns

    folder, setup, _, _ = _cell(tmp_path, "ref_camera_link", bMe=one_axis)
    outputs = [tmp_path / name for name in ("patched.urdf", "camera.yaml", "tf.sh", "board.urdf")]
    flags = [item for flag, path in zip(("--write-urdf", "--write-camera-yaml", "--write-tf-command",
                                         "--write-board-snippet"), outputs) for item in (flag, str(path))]
    assert main(["handeye", str(folder), "--setup", str(setup), *flags]) == 3
    printed = capsys.readouterr().out
    assert "not written" in printed and "<origin" not in printed
    assert not any(path.exists() for path in outputs)


def test_robot_outputs_without_a_setup_are_refused(tmp_path, capsys):
    folder, _, _, _ = _cell(tmp_path, "ref_camera_link")
    out = tmp_path / "board.urdf"
    assert main(["handeye", str(folder), "--write-board-snippet", str(out)]) == 2
    assert "robot_model" in capsys.readouterr().err and not out.exists()


def test_board_poses_in_another_frame_than_camera_frame_are_warned(tmp_path, capsys):
    """Board poses in the optical frame (as images give them) with camera_frame the camera link: the estimate is
    turned 120 deg from the model's camera frame, and the warning says which frame the poses must be in."""
    folder, setup, _, _ = _cell(tmp_path, "ref_camera_link", poses_in="camera_color_optical_frame")
    result = tmp_path / "r.json"
    assert main(["handeye", str(folder), "--setup", str(setup), "--json", str(result)]) == 0
    assert "turned 120." in capsys.readouterr().out
    [warning] = [w for w in json.loads(result.read_text())["warnings"] if "turned" in w]
    assert "'ref_camera_link'" in warning and "optical frame as camera_frame" in warning


def test_in_place_patches_the_urdf_and_keeps_a_backup(tmp_path, capsys):
    """Issue 28: ``handeye ... --in-place`` used to exit 0 and leave the URDF as it was."""
    folder, setup, eMk, _ = _cell(tmp_path, "ref_camera_link")
    urdf = tmp_path / "cell.urdf"
    original = urdf.read_bytes()
    assert main(["handeye", str(folder), "--setup", str(setup), "--in-place"]) == 0
    assert f"wrote {urdf}" in capsys.readouterr().out
    assert (tmp_path / "cell.urdf.bak").read_bytes() == original
    after = _placements(urdf.read_text())
    eMc = se3.inverse(after[END_EFFECTOR]) @ after["ref_camera_link"]
    assert np.linalg.norm(eMc[:3, 3] - eMk[:3, 3]) < 3e-3  # the calibrated camera, not the nominal one
