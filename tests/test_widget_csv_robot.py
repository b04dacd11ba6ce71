"""Robot poses in the widget CSV (tags oMe and joints), robot_pose_noise in the setup, the CLI."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from camtip.cli import main
from camtip.errors import MeasurementError, SetupError
from camtip.io.setup_yaml import read_setup
from camtip.io.widget_csv import parse_line_tagged, read_measurements, write_measurements
from camtip.model import DEFAULT_ROBOT_ROTATION_RAD, DEFAULT_ROBOT_TRANSLATION_M, Measurements
from camtip.simulate import Scenario, simulate

pytestmark = pytest.mark.unit

LINE = "offsets,0.001,0,0,cMo,0.1,0.2,1.3,0,0,0,1,"
OME = "oMe,0.5,0.1,0.3,0.1,0.2,0.3,0.9273618495495703,"


def test_ome_tag_is_the_end_effector_in_the_base_and_agrees_with_pinocchio():
    offset, cMo, robot = parse_line_tagged(LINE + OME, "f.csv", 1, [])
    assert robot[0] == "oMe"
    quaternion = pin.Quaternion(0.9273618495495703, 0.1, 0.2, 0.3)  # pinocchio: (w, x, y, z)
    quaternion.normalize()
    expected = pin.SE3(quaternion.matrix(), np.array([0.5, 0.1, 0.3])).homogeneous
    assert np.allclose(robot[1], expected, atol=1e-12)
    assert parse_line_tagged(LINE, "f.csv", 1, [])[2] is None


def test_joints_tag():
    _, _, robot = parse_line_tagged(LINE + "joints,0.1,-1.2,1.5,0,0.3,3.1", "f.csv", 1, [])
    assert robot[0] == "joints" and np.allclose(robot[1], [0.1, -1.2, 1.5, 0, 0.3, 3.1])


@pytest.mark.parametrize("tail, message", [
    ("oMe,0.5,0.1,0.3,0,0,0,", "ends early"),
    ("oMe,0.5,0.1,0.3,0,0,0,2,", "not a rotation"),
    ("oMe,0.5,0.1,0.3,0,0,0,1,7,", "unexpected fields"),
    ("bMe,0.5,0.1,0.3,0,0,0,1,", "unexpected fields"),
    ("joints,", "no value"),
    ("joints,0.1,x,", "not a number"),
])
def test_bad_robot_fields_name_the_line(tail, message):
    with pytest.raises(MeasurementError, match=message) as info:
        parse_line_tagged(LINE + tail, "f.csv", 7, [])
    assert info.value.line == 7 and info.value.path == "f.csv"


@pytest.mark.parametrize("second", [LINE, LINE + "joints,0.1,0.2,"])
def test_mixing_kinds_is_refused_at_the_first_line_that_differs(tmp_path, second):
    first = tmp_path / "a.csv"
    first.write_text("# header\n" + LINE + OME + "\n" + LINE + OME + "\n")
    other = tmp_path / "b.csv"
    other.write_text("\n" + LINE + OME + "\n" + second + "\n")
    with pytest.raises(MeasurementError, match="cannot be mixed") as info:
        read_measurements([first, other])
    assert info.value.path == str(other) and info.value.line == 3
    assert "a.csv, line 2" in str(info.value)
    other.write_text(LINE + OME + "\n")
    assert read_measurements([first, other]).bMe.shape == (3, 4, 4)


def test_joint_counts_may_not_differ(tmp_path):
    path = tmp_path / "j.csv"
    path.write_text(LINE + "joints,0.1,0.2,0.3,\n" + LINE + "joints,0.1,0.2,\n")
    with pytest.raises(MeasurementError, match="3 joint values") as info:
        read_measurements(path)
    assert info.value.line == 2


def test_writer_round_trips_robot_poses_and_joints(tmp_path):
    sim = simulate(Scenario(measurements=5, robot_poses=True), np.random.default_rng(4))
    path = tmp_path / "m.csv"
    write_measurements(path, sim.measurements)
    back = read_measurements(path)
    assert np.allclose(back.bMe, sim.measurements.bMe, atol=1e-14)
    assert np.allclose(back.cMo, sim.measurements.cMo, atol=1e-14)
    assert back.subset([1, 3]).bMe.shape == (2, 4, 4)
    joints = Measurements(back.offsets, back.cMo, joints=[np.arange(6) * 0.1 + i for i in range(5)])
    write_measurements(path, joints)
    again = read_measurements(path)
    assert again.bMe is None and np.allclose(np.array(again.joints), np.array(joints.joints))


def test_setup_robot_pose_noise(tmp_path):
    base = "hole_in_part: [0.1, 0, 1.3]\ntooltip_nominal: [0, 0, 0.25]\ncamera_nominal: {translation: [0, 0, 0], rpy: [0, 0, 0]}\n"
    path = tmp_path / "s.yaml"
    path.write_text(base)
    default = read_setup(path).robot_pose_noise
    assert (default.translation_m, default.rotation_rad) == (DEFAULT_ROBOT_TRANSLATION_M, DEFAULT_ROBOT_ROTATION_RAD)
    path.write_text(base + "robot_pose_noise: {translation_m: 0.001, rotation_rad: 0.002}\n")
    noise = read_setup(path).robot_pose_noise
    assert (noise.translation_m, noise.rotation_rad) == (0.001, 0.002)
    path.write_text(base + "robot_pose_noise: {translation: 0.001}\n")
    with pytest.raises(SetupError, match="translation_m") as info:
        read_setup(path)
    assert info.value.line == 4


@pytest.mark.end_to_end
def test_cli_simulate_with_robot_poses_then_solve(tmp_path, capsys):
    out = tmp_path / "sim"
    assert main(["simulate", "--out", str(out), "--seed", "3", "--measurements", "6", "--robot-poses"]) == 0
    assert ",oMe," in (out / "measurements.csv").read_text()
    result_path = tmp_path / "r.json"
    assert main(["solve", str(out / "measurements.csv"), "--setup", str(out / "setup.yaml"),
                 "--json", str(result_path)]) == 0
    assert "Part pose in the robot base" in capsys.readouterr().out
    result, truth = json.loads(result_path.read_text()), json.loads((out / "truth.json").read_text())
    part = result["target_in_base"]
    assert np.linalg.norm(np.subtract(part["translation"], truth["part_in_base"]["translation"])) < 0.01
    assert np.array(part["covariance"]).shape == (6, 6)
    assert set(part) >= {"translation", "quaternion_xyzw", "rpy", "covariance"}


def test_cli_refuses_mixed_files_with_exit_2(tmp_path, capsys):
    out = tmp_path / "sim"
    main(["simulate", "--out", str(out), "--measurements", "3", "--robot-poses"])
    plain = tmp_path / "plain.csv"
    plain.write_text(LINE + "\n")
    result_path = tmp_path / "r.json"
    status = main(["solve", str(out / "measurements.csv"), str(plain), "--setup", str(out / "setup.yaml"),
                   "--json", str(result_path)])
    assert status == 2 and not result_path.exists()
    error = capsys.readouterr().err
    assert "plain.csv, line 1" in error and "cannot be mixed" in error and len(error.strip().splitlines()) == 1
