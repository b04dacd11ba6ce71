"""Eye-to-hand robot model out: the camera joint from the base (or world) link, patched and reloaded with pinocchio."""

from __future__ import annotations

import json

import numpy as np
import pytest

import robot_fixtures as fx
from camtip import se3
from camtip.cli import main
from camtip.io.visp_yaml import write_pose_vector
from camtip.simulate import simulate_eye_to_hand

pytestmark = pytest.mark.end_to_end

pin = pytest.importorskip("pinocchio")

WORLD_M_BASE = se3.make_pose(se3.exp_so3(np.array([0.0, 0.0, 0.3])), np.array([0.5, -0.2, 0.8]))
"""world_joint of tests/robot_fixtures.py: base_link in world."""
OPTICAL = se3.pose_from_translation_quaternion(np.array(fx.OPTICAL_XYZ), np.array([-0.5, 0.5, -0.5, 0.5]))
EXACT = 1e-9


def _origin(aMb: np.ndarray) -> str:
    rpy = se3.matrix_to_rpy(aMb[:3, :3])
    return (f'<origin xyz="{" ".join(repr(float(v)) for v in aMb[:3, 3])}" '
            f'rpy="{" ".join(repr(float(v)) for v in rpy)}"/>')


def _fixed_camera(wMc: np.ndarray, parent: str = "world") -> str:
    """A camera on a stand: ``stand_camera_joint`` (parent ``parent``) -> stand_camera_link -> its optical frame."""
    return "\n".join([
        '  <link name="stand_camera_link"/>', '  <link name="stand_camera_optical_frame"/>',
        '  <joint name="stand_camera_joint" type="fixed">', f'    <parent link="{parent}"/>',
        '    <child link="stand_camera_link"/>', f"    {_origin(wMc)}", "  </joint>",
        '  <joint name="stand_camera_optical_joint" type="fixed">', '    <parent link="stand_camera_link"/>',
        '    <child link="stand_camera_optical_frame"/>', f"    {_origin(OPTICAL)}", "  </joint>"])


def _placements(text: str) -> dict[str, np.ndarray]:
    model = pin.buildModelFromXML(text)
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    return {f.name: data.oMf[i].homogeneous.copy() for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY}


def _cell(tmp_path, frame: str, seed: int = 8, **keys):
    """Eye-to-hand pose files of a camera ``frame`` (link or optical frame) whose URDF nominal is ~1 cm, 1 deg off."""
    simulation = simulate_eye_to_hand(12, np.random.default_rng(seed))
    rMk = OPTICAL if frame == "stand_camera_optical_frame" else np.eye(4)
    bMk = simulation.bMc_true @ rMk
    folder = tmp_path / "data"
    folder.mkdir()
    for k in range(12):
        write_pose_vector(folder / f"pose_fPe_{k}.yaml", simulation.bMe[k])
        write_pose_vector(folder / f"pose_cPo_{k}.yaml", se3.inverse(rMk) @ simulation.cMo[k])
    nominal = WORLD_M_BASE @ simulation.bMc_true @ se3.exp_se3(np.array([0.01, -0.005, 0.004, 0.01, -0.02, 0.015]))
    (tmp_path / "cell.urdf").write_text(fx.cell_urdf(extra=_fixed_camera(nominal, keys.pop("parent", "world"))))
    model = {"urdf": "cell.urdf", "end_effector_frame": "ur10e_d435_mount_link", "camera_frame": frame,
             "base_frame": "base_link", **keys}
    setup = tmp_path / "setup.yaml"
    setup.write_text("robot_model:\n" + "".join(f"  {k}: {v}\n" for k, v in model.items() if v is not None))
    return folder, setup, bMk, simulation.eMo_true


@pytest.mark.parametrize("frame", ["stand_camera_link", "stand_camera_optical_frame"])
def test_the_patched_urdf_puts_the_camera_where_the_calibration_says(tmp_path, frame, capsys):
    """The camera joint (found above the camera frame: its parent is the world link) is patched; pinocchio's forward
    kinematics of the written URDF gives the estimated bMc in base_link (1e-9), and nothing else moves."""
    folder, setup, bMk, _ = _cell(tmp_path, frame)
    out, result = tmp_path / "patched.urdf", tmp_path / "r.json"
    assert main(["handeye", str(folder), "--eye-to-hand", "--setup", str(setup), "--write-urdf", str(out),
                 "--json", str(result)]) == 0
    printed = capsys.readouterr().out
    assert "joint stand_camera_joint (stand_camera_link in world)" in printed
    document = json.loads(result.read_text())
    camera = document["camera_in_base"]
    bMc = se3.pose_from_translation_quaternion(np.array(camera["translation"]), np.array(camera["quaternion_xyzw"]))
    after, before = _placements(out.read_text()), _placements((tmp_path / "cell.urdf").read_text())
    assert np.abs(se3.inverse(after["base_link"]) @ after[frame] - bMc).max() < EXACT
    assert np.linalg.norm(bMc[:3, 3] - bMk[:3, 3]) < 3e-3  # the truth, not only the file, within mm
    moved = {name for name in before if np.abs(before[name] - after[name]).max() > 1e-12}
    assert moved == {"stand_camera_link", "stand_camera_optical_frame"}
    assert document["robot_model"]["joints"].keys() == {"stand_camera_joint"}


def test_the_snippets_the_tf_line_and_the_board_joint(tmp_path, capsys):
    folder, setup, _, eMo = _cell(tmp_path, "stand_camera_link")
    yaml_out, tf_out, board_out = tmp_path / "camera.yaml", tmp_path / "tf.sh", tmp_path / "board.urdf"
    assert main(["handeye", str(folder), "--eye-to-hand", "--setup", str(setup), "--write-camera-yaml", str(yaml_out),
                 "--write-tf-command", str(tf_out), "--write-board-snippet", str(board_out)]) == 0
    capsys.readouterr()
    words, flags, origin, from_yaml = fx.tf_line_and_camera_yaml(tf_out, yaml_out)
    assert words[:4] == ["ros2", "run", "tf2_ros", "static_transform_publisher"]
    assert flags["--frame-id"] == "world" and flags["--child-frame-id"] == "stand_camera_link"
    assert np.abs(from_yaml - origin).max() < 1e-9  # the YAML and the tf line carry the same joint origin
    board = board_out.read_text()
    assert '<parent link="ur10e_d435_mount_link"/>' in board
    text = board.split('<origin xyz="')[1]
    xyz = np.array([float(v) for v in text.split('"')[0].split()])
    assert np.linalg.norm(xyz - eMo[:3, 3]) < 3e-3


@pytest.mark.parametrize("keys, message", [
    ({"camera_joint": "ref_camera_joint", "camera_frame": "ref_camera_link"}, "moves with the robot"),
    ({"camera_joint": "stand_camera_optical_joint", "camera_frame": "stand_camera_optical_frame"},
     "not the base"),
])
def test_a_camera_joint_not_hanging_from_the_base_is_refused(tmp_path, keys, message, capsys):
    folder, setup, _, _ = _cell(tmp_path, keys.pop("camera_frame"), **keys)
    out = tmp_path / "patched.urdf"
    assert main(["handeye", str(folder), "--eye-to-hand", "--setup", str(setup), "--write-urdf", str(out)]) == 2
    error = capsys.readouterr().err
    assert message in error and "setup.yaml" in error and len(error.strip().splitlines()) == 1
    assert not out.exists()


def test_a_fixed_camera_without_eye_to_hand_is_refused_before_solving(tmp_path, capsys):
    """Eye-in-hand handeye writes the camera joint under the end effector: a camera on a stand is refused (exit 2)."""
    folder, setup, _, _ = _cell(tmp_path, "stand_camera_link")
    assert main(["handeye", str(folder), "--setup", str(setup), "--write-urdf", str(tmp_path / "x.urdf")]) == 2
    assert "--eye-to-hand" in capsys.readouterr().err
