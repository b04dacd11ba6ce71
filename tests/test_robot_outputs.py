"""Robot model out: the written URDF reloaded with pinocchio, the text diff, the snippets, the CLI."""

from __future__ import annotations

import difflib
import json
import shlex

import numpy as np
import pinocchio as pin
import pytest
import yaml

import robot_fixtures as fx
from robot_fixtures import write_cell
from camtip import api, se3
from camtip.cli import main
from camtip.robot.outputs import robot_outputs

pytestmark = pytest.mark.end_to_end

CAMERA_SUBTREE = {"ref_camera_link", "camera_link", "camera_color_optical_frame"}
TOOLTIP_SUBTREE = {"ur10e_tooltip_link"}
E = "ur10e_d435_mount_link"
EXACT = 1e-9  # the bound; double rounding through rpy text and pinocchio is ~1e-15
UNMOVED = 1e-12  # frames that must not move at all: the same text, the same arithmetic


def placements(text: str) -> dict[str, np.ndarray]:
    """wMf of every link at the neutral configuration, straight from pinocchio."""
    model = pin.buildModelFromXML(text)
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    return {f.name: data.oMf[i].homogeneous.copy() for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY}


def variant_urdf(variant: str) -> str:
    if variant == "plain":
        return fx.cell_urdf()
    if variant == "no_origin":  # both joints at identity, without an <origin> element to edit
        return fx.cell_urdf(camera_origin="", tooltip_origin="")
    # single quotes, another attribute order, a rotated tooltip joint, no rpy attribute, CRLF and a BOM
    text = fx.cell_urdf(camera_origin='<origin xyz="0.0023 0.1175 -0.0101" />',
                        tooltip_origin="<origin  rpy='0.1 0 0.3' xyz='0 0 0.25'/>")
    return "\ufeff" + text.replace("\n", "\r\n")


def calibrated(model, rng) -> tuple[np.ndarray, np.ndarray]:
    """A calibration a few mm and degrees away from the model's nominal values."""
    xi = np.concatenate([rng.normal(0, 0.01, 3), rng.normal(0, 0.035, 3)])
    return model.eMc_nominal @ se3.exp_se3(xi), model.tooltip_nominal + rng.normal(0, 0.005, 3)


def changed_lines(before: str, after: str) -> tuple[list[str], list[str]]:
    """(removed, added) lines of a line diff, line ends kept."""
    removed, added = [], []
    matcher = difflib.SequenceMatcher(a=before.splitlines(True), b=after.splitlines(True), autojunk=False)
    for tag, i1, i2, j1, j2 in matcher.get_opcodes():
        if tag != "equal":
            removed += matcher.a[i1:i2]
            added += matcher.b[j1:j2]
    return removed, added


@pytest.mark.parametrize("end_effector", [E, "wrist_3_link"])  # wrist_3: the joints' parents are not e
@pytest.mark.parametrize("variant", ["plain", "no_origin", "quirky"])
@pytest.mark.parametrize("camera_frame", ["ref_camera_link", "camera_color_optical_frame"])
def test_written_urdf_places_the_calibrated_frames_and_moves_nothing_else(tmp_path, camera_frame, variant,
                                                                           end_effector):
    text = variant_urdf(variant)
    setup_path = write_cell(tmp_path, camera_frame=camera_frame, end_effector_frame=end_effector)
    (tmp_path / "cell.urdf").write_bytes(text.encode())  # bytes: the BOM and CRLF as they are
    setup = api.load_setup(setup_path)
    model = setup.robot
    eMc, tooltip = calibrated(model, np.random.default_rng(len(variant) + len(camera_frame)))
    outputs = robot_outputs(model, eMc, tooltip)
    written = outputs.urdf_bytes().decode("utf-8")

    before, after = placements(text.lstrip("\ufeff")), placements(written.lstrip("\ufeff"))
    e = se3.inverse(after[end_effector])
    np.testing.assert_allclose(e @ after[camera_frame], eMc, atol=EXACT)
    np.testing.assert_allclose(se3.transform_points(e, after["ur10e_tooltip_link"][:3, 3]), tooltip, atol=EXACT)
    assert set(after) == set(before)
    for link in set(before) - CAMERA_SUBTREE - TOOLTIP_SUBTREE:
        np.testing.assert_allclose(after[link], before[link], atol=UNMOVED, err_msg=link)
    for link in CAMERA_SUBTREE:  # the camera's other frames move rigidly with the calibrated one
        np.testing.assert_allclose(se3.inverse(after[camera_frame]) @ after[link],
                                   se3.inverse(before[camera_frame]) @ before[link], atol=EXACT, err_msg=link)
    # the tooltip joint keeps its rotation
    np.testing.assert_allclose(after["ur10e_tooltip_link"][:3, :3], before["ur10e_tooltip_link"][:3, :3], atol=UNMOVED)

    removed, added = changed_lines(text, written)
    assert all("<origin" in row for row in removed + added)
    assert len(added) == 2 and len(removed) == (0 if variant == "no_origin" else 2)
    assert written.startswith("\ufeff") == text.startswith("\ufeff")
    assert written.count("\r\n") == text.count("\r\n") + (len(added) - len(removed)) * ("\r\n" in text)
    if variant == "quirky":  # the tooltip joint's rpy text and quoting stay as written
        assert any("rpy='0.1 0 0.3'" in row and "xyz='" in row for row in added)


@pytest.fixture
def solved(tmp_path):
    """A simulated cell dataset solved with the robot model (ref_camera_link), and its JSON."""
    files = api.simulate_to_directory(tmp_path, seed=3)
    setup = write_cell(tmp_path)
    json_path = tmp_path / "result.json"
    assert main(["solve", str(files.measurements), "--setup", str(setup), "--json", str(json_path)]) == 0
    return tmp_path, files, setup, json.loads(json_path.read_text())


def _result_pose(result: dict) -> tuple[np.ndarray, np.ndarray]:
    camera = result["camera_in_end_effector"]
    eMc = se3.pose_from_translation_quaternion(np.array(camera["translation"]), np.array(camera["quaternion_xyzw"]))
    return eMc, np.array(result["tooltip_in_end_effector"])


def test_cli_round_trip_model_in_calibrate_model_out(solved, capsys):
    folder, files, setup, result = solved
    out = folder / "calibrated.urdf"
    args = ["solve", str(files.measurements), "--setup", str(setup), "--write-urdf", str(out),
            "--write-camera-yaml", str(folder / "camera.yaml"), "--write-xacro-args", str(folder / "xacro.txt"),
            "--write-tf-command", str(folder / "tf.sh")]
    capsys.readouterr()
    assert main(args) == 0
    summary = capsys.readouterr().out
    assert "For the robot model cell.urdf" in summary and "static_transform_publisher" in summary
    eMc, tooltip = _result_pose(result)
    after = placements(out.read_text())
    e = se3.inverse(after[E])
    np.testing.assert_allclose(e @ after["ref_camera_link"], eMc, atol=EXACT)
    np.testing.assert_allclose(se3.transform_points(e, after["ur10e_tooltip_link"][:3, 3]), tooltip, atol=EXACT)
    joint_origin = se3.inverse(after[E]) @ after["ref_camera_link"]  # the joint's parent is the end effector
    from_json = json.loads((folder / "result.json").read_text())["robot_model"]["joints"]["ref_camera_joint"]
    np.testing.assert_allclose(se3.pose_from_translation_quaternion(
        np.array(from_json["translation"]), np.array(from_json["quaternion_xyzw"])), joint_origin, atol=EXACT)

    camera = yaml.safe_load((folder / "camera.yaml").read_text())["camera"]
    from_yaml = se3.make_pose(se3.rpy_to_matrix(np.array([camera[k] for k in ("roll", "pitch", "yaw")])),
                              np.array([camera[k] for k in "xyz"]))
    np.testing.assert_allclose(from_yaml, joint_origin, atol=EXACT)

    words = shlex.split((folder / "tf.sh").read_text())
    assert words[:4] == ["ros2", "run", "tf2_ros", "static_transform_publisher"]
    option = {words[i][2:]: words[i + 1] for i in range(4, len(words), 2)}
    assert option["frame-id"] == E and option["child-frame-id"] == "ref_camera_link"
    from_tf = se3.pose_from_translation_quaternion(np.array([float(option[k]) for k in "xyz"]),
                                                   np.array([float(option[k]) for k in ("qx", "qy", "qz", "qw")]))
    np.testing.assert_allclose(from_tf, joint_origin, atol=EXACT)

    args = dict(item.split(":=") for item in (folder / "xacro.txt").read_text().split())
    tip = [float(args[f"tip_offset_{a}"]) for a in "xyz"]
    # The cell's xacro (docs/formats.md) puts the tooltip at (tip_offset_x, tip_offset_y, 0.25 + tip_offset_z)
    np.testing.assert_allclose([tip[0], tip[1], fx.TOOLTIP_Z + tip[2]], tooltip, atol=EXACT)


def test_in_place_keeps_a_backup_and_refuses_without_the_flag(solved, capsys):
    folder, files, setup, result = solved
    urdf = folder / "cell.urdf"
    original = urdf.read_bytes()
    solve = ["solve", str(files.measurements), "--setup", str(setup)]
    assert main(solve + ["--write-urdf", str(urdf)]) == 2
    assert "refusing to overwrite an input file with a result (--write-urdf)" in capsys.readouterr().err
    assert urdf.read_bytes() == original
    assert main(solve + ["--in-place"]) == 0
    assert (folder / "cell.urdf.bak").read_bytes() == original
    eMc, _ = _result_pose(result)
    after = placements(urdf.read_text())
    np.testing.assert_allclose(se3.inverse(after[E]) @ after["ref_camera_link"], eMc, atol=EXACT)


def test_library_call_writes_the_model(solved):
    folder, files, setup, result = solved
    calibration = api.solve([files.measurements], setup)
    path = api.write_robot_model(calibration, folder / "lib.urdf")
    after = placements(path.read_text())
    np.testing.assert_allclose(se3.inverse(after[E]) @ after["ref_camera_link"], calibration.camera.aMb, atol=EXACT)
    with pytest.raises(Exception, match="refusing to overwrite an input"):
        api.write_robot_snippets(calibration, camera_yaml=setup)


def test_robot_flags_without_a_robot_model_are_bad_input(tmp_path, capsys):
    files = api.simulate_to_directory(tmp_path, seed=2)
    json_path = tmp_path / "r.json"
    code = main(["solve", str(files.measurements), "--setup", str(files.setup), "--json", str(json_path),
                 "--write-urdf", str(tmp_path / "out.urdf")])
    assert code == 2 and "no robot_model" in capsys.readouterr().err
    assert not json_path.exists() and not (tmp_path / "out.urdf").exists()


def test_a_tooltip_frame_without_joint_writes_only_the_camera_joint(tmp_path):
    setup = api.load_setup(write_cell(tmp_path, tooltip_joint=None))
    eMc, tooltip = calibrated(setup.robot, np.random.default_rng(5))
    outputs = robot_outputs(setup.robot, eMc, tooltip)
    text = (tmp_path / "cell.urdf").read_text()
    removed, added = changed_lines(text, outputs.urdf_bytes().decode())
    assert len(removed) == len(added) == 1 and 'rpy="-0.0128 -1.0544 -1.5579"' in removed[0]
    np.testing.assert_allclose(list(outputs.tip_offsets.values()), tooltip - [0, 0, fx.TOOLTIP_Z], atol=1e-12)


def test_srdf_handle_in_the_older_text_form(tmp_path):
    from camtip.robot.srdf import read_handles

    path = tmp_path / "p.srdf"
    path.write_text('<robot name="p">\n<handle name="h">\n<position>0.1 -0.2 0.3 0 0 0 1</position>\n'
                    '<link name="base"/></handle>\n<handle name="bad"><position xyz="1 2"/><link name="base"/>'
                    '</handle></robot>\n')
    with pytest.raises(Exception, match=r"p.srdf, line 5: the position of handle 'bad' is not three numbers"):
        read_handles(path)
    path.write_text(path.read_text().split("<handle name=\"bad\"")[0] + "</robot>\n")
    (handle,) = read_handles(path)
    assert (handle.name, handle.link, handle.line) == ("h", "base", 2)
    np.testing.assert_allclose(handle.position, [0.1, -0.2, 0.3])
