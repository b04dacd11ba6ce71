"""Robot model in: nominal values by pinocchio's forward kinematics, and the checks on names."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import robot_fixtures as fx
from robot_fixtures import write_cell
from camtip import api, se3
from camtip.cli import main
from camtip.errors import RobotModelError, SetupError

pytestmark = pytest.mark.unit


def published_eMc(optical: bool = False) -> np.ndarray:
    """The demo's published ref_camera_joint origin, then the D435 optical frame's offset."""
    eMc = se3.make_pose(se3.rpy_to_matrix(np.array(fx.CAMERA_RPY)), np.array(fx.CAMERA_XYZ))
    if optical:  # camera_link at the reference link, optical frame at (0.011, 0.033, 0.013), q (-.5, .5, -.5, .5)
        eMc = eMc @ se3.pose_from_translation_quaternion(np.array(fx.OPTICAL_XYZ), np.array([-0.5, 0.5, -0.5, 0.5]))
    return eMc


@pytest.mark.parametrize("frame", ["ref_camera_link", "camera_color_optical_frame"])
def test_nominal_values_come_from_the_model(tmp_path, frame):
    setup = api.load_setup(write_cell(tmp_path, camera_frame=frame))
    # pinocchio's forward kinematics through a UR arm at zero versus the published numbers.
    np.testing.assert_allclose(setup.eMc_nominal, published_eMc(frame != "ref_camera_link"), atol=1e-12)
    np.testing.assert_allclose(setup.tooltip_nominal, [0.0, 0.0, fx.TOOLTIP_Z], atol=1e-12)
    assert setup.warnings == []
    assert setup.robot.spec.urdf == tmp_path / "cell.urdf"


def test_explicit_values_win_with_a_warning(tmp_path):
    extra = ("tooltip_nominal: [0.0, 0.0, 0.26]\n"
             "camera_nominal: {translation: [0.0, 0.12, -0.01], rpy: [0.0, -1.05, -1.55]}\n")
    setup = api.load_setup(write_cell(tmp_path, extra=extra))
    np.testing.assert_allclose(setup.tooltip_nominal, [0.0, 0.0, 0.26])
    np.testing.assert_allclose(setup.eMc_nominal[:3, 3], [0.0, 0.12, -0.01])
    assert len(setup.warnings) == 2
    assert any("tooltip_nominal given in the setup is used" in w and "10.00 mm apart" in w for w in setup.warnings)
    assert any(w.startswith("camera_nominal given in the setup is used") for w in setup.warnings)


def test_hole_from_an_srdf_handle_and_the_part_urdf(tmp_path):
    (tmp_path / "part.urdf").write_text(fx.part_urdf())
    (tmp_path / "part.srdf").write_text(fx.part_srdf())
    setup = api.load_setup(write_cell(tmp_path, hole=False, srdf="part.srdf", handle="part/hole",
                                      part_urdf="part.urdf"))
    expected = np.array(fx.HANDLE_XYZ) + [0.0, 0.0, fx.PLATE_Z]
    np.testing.assert_allclose(setup.hole_in_part, expected, atol=1e-12)
    np.testing.assert_allclose(expected, [0.1075, 0.0, 1.32], atol=1e-12)  # the demo's published hole


def test_srdf_with_several_handles_needs_a_name(tmp_path):
    (tmp_path / "part.srdf").write_text(fx.part_srdf())
    with pytest.raises(RobotModelError, match="2 handles; say which"):
        api.load_setup(write_cell(tmp_path, hole=False, srdf="part.srdf"))


def test_without_hole_nor_srdf_the_hole_is_missing(tmp_path):
    with pytest.raises(SetupError, match="missing key 'hole_in_part'"):
        api.load_setup(write_cell(tmp_path, hole=False))


def _error(tmp_path, capsys, setup) -> str:
    (tmp_path / "m.csv").write_text("offsets,0,0,0,cMo,0.3,0,0,0,0,0,1,\n")
    assert main(["solve", str(tmp_path / "m.csv"), "--setup", str(setup)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1
    return err


def _line_of(setup: Path, key: str) -> int:
    return next(i for i, row in enumerate(setup.read_text().splitlines(), 1) if row.strip().startswith(key + ":"))


def test_missing_frame_names_its_line_and_similar_links(tmp_path, capsys):
    setup = write_cell(tmp_path, camera_frame="ref_camra_link")
    err = _error(tmp_path, capsys, setup)
    assert f"setup.yaml, line {_line_of(setup, 'camera_frame')}: robot_model.camera_frame" in err
    assert "no link 'ref_camra_link' in cell.urdf" in err and "ref_camera_link" in err


def test_missing_joint_lists_similar_joints(tmp_path, capsys):
    err = _error(tmp_path, capsys, write_cell(tmp_path, tooltip_joint="tooltip_joint"))
    assert "no joint 'tooltip_joint'" in err and "ur10e_tooltip_joint" in err


def test_a_joint_named_as_a_frame_is_refused(tmp_path, capsys):
    err = _error(tmp_path, capsys, write_cell(tmp_path, camera_frame="ref_camera_joint"))
    assert "is a joint of cell.urdf; name a link" in err


def test_a_joint_that_is_not_fixed_is_refused(tmp_path, capsys):
    err = _error(tmp_path, capsys, write_cell(tmp_path, text=fx.cell_urdf(camera_joint_type="revolute")))
    assert "joint 'ref_camera_joint'" in err and "is 'revolute', not fixed" in err


def test_a_camera_frame_not_below_the_camera_joint_is_refused(tmp_path, capsys):
    err = _error(tmp_path, capsys, write_cell(tmp_path, camera_joint="camera_color_optical_joint"))
    assert "'ref_camera_link' is not below camera_joint 'camera_color_optical_joint'" in err


def test_a_joint_that_would_move_the_end_effector_is_refused(tmp_path, capsys):
    err = _error(tmp_path, capsys, write_cell(tmp_path, camera_joint="wrist_3_mount_joint"))
    assert "would also move end_effector_frame 'ur10e_d435_mount_link'" in err


def test_a_frame_across_a_moving_joint_is_refused(tmp_path, capsys):
    err = _error(tmp_path, capsys, write_cell(tmp_path, end_effector_frame="wrist_2_link"))
    assert "not rigidly attached" in err and "wrist_3_joint" in err


def test_a_tooltip_below_the_camera_joint_is_refused(tmp_path, capsys):
    err = _error(tmp_path, capsys, write_cell(tmp_path, tooltip_frame="camera_link", tooltip_joint="camera_joint"))
    assert "correcting 'ref_camera_joint' would also move tooltip_frame 'camera_link'" in err


def test_xacro_is_refused_with_the_command_that_expands_it(tmp_path, capsys):
    (tmp_path / "cell.urdf.xacro").write_text('<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="c"/>')
    err = _error(tmp_path, capsys, write_cell(tmp_path, urdf="cell.urdf.xacro"))
    assert "run `xacro cell.urdf.xacro > cell.urdf`" in err


def test_xacro_macros_in_a_urdf_named_file_are_refused(tmp_path, capsys):
    text = fx.cell_urdf().replace('<robot name="cell">', '<robot name="cell" xmlns:xacro="http://www.ros.org/wiki/xacro">')
    assert "is a xacro file" in _error(tmp_path, capsys, write_cell(tmp_path, text=text))


def test_malformed_xml_names_its_line(tmp_path, capsys):
    rows = fx.cell_urdf().splitlines()
    broken = next(i for i, row in enumerate(rows) if '<child link="ref_camera_link"/>' in row)
    rows[broken] = rows[broken].replace("ref_camera_link", "ref & camera")  # a bare '&' is not XML
    err = _error(tmp_path, capsys, write_cell(tmp_path, text="\n".join(rows)))
    assert f"cell.urdf, line {broken + 1}: malformed XML" in err


def test_unknown_robot_model_key_names_its_line(tmp_path, capsys):
    setup = write_cell(tmp_path, camera_fram="ref_camera_link")
    err = _error(tmp_path, capsys, setup)
    assert f"line {_line_of(setup, 'camera_fram')}" in err and "did you mean 'camera_frame'" in err


def test_robot_model_that_is_not_a_mapping_is_an_input_error(tmp_path, capsys):
    (tmp_path / "setup.yaml").write_text("hole_in_part: [0, 0, 1]\nrobot_model: cell.urdf\n")
    assert "should be a mapping" in _error(tmp_path, capsys, tmp_path / "setup.yaml")


@pytest.mark.end_to_end
def test_solve_without_robot_model_never_imports_pinocchio(tmp_path):
    files = api.simulate_to_directory(tmp_path, seed=1)
    code = ("import sys, camtip.api as a; a.solve([sys.argv[1]], sys.argv[2]); "
            "print('pinocchio' in sys.modules)")
    src = Path(__file__).resolve().parents[1] / "src"
    out = subprocess.run([sys.executable, "-c", code, str(files.measurements), str(files.setup)],
                         capture_output=True, text=True, env={"PYTHONPATH": str(src)}, check=True)
    assert out.stdout.strip() == "False"


def test_link_placements_match_pinocchio_directly():
    from camtip.robot.model import link_placements
    from camtip.robot.urdf_text import UrdfDocument

    text = fx.cell_urdf()
    placements = link_placements(UrdfDocument(Path("cell.urdf"), text.encode(), {}, {}))
    model = pin.buildModelFromXML(text)
    data = model.createData()
    q = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q)
    frame = model.getFrameId("ur10e_tooltip_link", pin.FrameType.BODY)
    np.testing.assert_allclose(placements["ur10e_tooltip_link"], data.oMf[frame].homogeneous, atol=1e-15)


@pytest.mark.parametrize("old, new, message", [
    ('<link name="ur10e_tool_link"/>', '<link name="ur10e_toolx_link"/>', "names link 'ur10e_tool_link', which is not declared"),
    ('<parent link="world"/>', '<parent link="ur10e_tooltip_link"/>', "the joints form a loop"),
    ('<child link="camera_link"/>', '<child link="camera_color_optical_frame"/>', "is the child of two joints"),
    ('<link name="world"/>', '<link name="world"/><link name="island"/>', "2 roots: world, island"),
])
def test_a_urdf_that_is_not_one_tree_is_refused_with_its_line(tmp_path, capsys, old, new, message):
    text = fx.cell_urdf()
    assert old in text
    err = _error(tmp_path, capsys, write_cell(tmp_path, text=text.replace(old, new, 1)))
    assert "cell.urdf" in err and message in err


def test_the_shipped_example_takes_everything_from_its_model():
    setup = api.load_setup(Path(__file__).resolve().parents[1] / "examples" / "robot" / "setup.yaml")
    np.testing.assert_allclose(setup.hole_in_part, [0.1075, 0.0, 1.32], atol=1e-12)  # the demo's published hole
    np.testing.assert_allclose(setup.eMc_nominal, published_eMc(), atol=1e-12)
    np.testing.assert_allclose(setup.tooltip_nominal, [0.0, 0.0, fx.TOOLTIP_Z], atol=1e-12)
    optical = setup.robot.pose("ref_camera_link", "camera_color_optical_frame")  # the D435 chain of the demo's model
    np.testing.assert_allclose(optical, se3.inverse(published_eMc()) @ published_eMc(optical=True), atol=1e-12)
    assert setup.warnings == []
