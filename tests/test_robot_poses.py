"""Robot poses beside the widget's lines: the reader (camtip.io.robot_poses) and `solve --robot-poses`.

The data are a fused calibration simulated at the poses of a plan of the example cell
(examples/robot), written as the widget's plain lines, as lines tagged with the joints or
the end-effector pose, and as the three robot-pose files. Whatever the form, the result
must be the one of the tagged lines.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from camtip import se3
from camtip.api import plan_poses, solve
from camtip.cli import main
from camtip.errors import MeasurementError
from camtip.io.result_json import result_to_dict
from camtip.io.robot_poses import format_configurations_csv, read_robot_poses
from camtip.io.widget_csv import write_measurements
from camtip.model import Measurements
from camtip.simulate import simulate_at_poses

pytestmark = pytest.mark.end_to_end

ROOT = Path(__file__).resolve().parents[1]
SETUP = ROOT / "examples" / "robot" / "setup.yaml"


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """A plan of 4 poses, its JSON and CSV, and a simulated calibration at those poses in every form."""
    folder = tmp_path_factory.mktemp("poses")
    plan = plan_poses(SETUP, 4, json_path=folder / "plan.json", out_path=folder / "configurations.csv")
    simulation = simulate_at_poses(plan.bMe, plan.setup, plan.geometry.bMo, np.random.default_rng(11))
    m = simulation.measurements
    write_measurements(folder / "plain.csv", Measurements(m.offsets, m.cMo))
    write_measurements(folder / "joints.csv", Measurements(m.offsets, m.cMo, joints=list(plan.configurations)))
    write_measurements(folder / "ome.csv", Measurements(m.offsets, m.cMo, bMe=m.bMe))
    rows = [",".join(repr(float(v)) for v in [*b[:3, 3], *se3.matrix_to_quaternion(b[:3, :3])]) for b in m.bMe]
    header = "# end effector in the robot base\ntx,ty,tz,qx,qy,qz,qw\n"
    (folder / "poses.csv").write_text(header + "\n".join(rows) + "\n")
    order = [3, 0, 5, 1, 4, 2]  # the columns in another order: read by name
    names = [plan.joint_names[i] for i in order]
    (folder / "shuffled.csv").write_text(format_configurations_csv(names, plan.configurations[:, order]))
    return folder, plan, simulation


def _comparable(document: dict) -> dict:
    """The result JSON without what names the input files (the sources of the lines, the warnings)."""
    return {k: v for k, v in document.items() if k not in ("measurements", "warnings")}


def _same(a, b) -> None:
    """Two results are the same calibration: every other key of the result JSON equal, bit for bit."""
    assert json.dumps(_comparable(result_to_dict(a)), sort_keys=True) == \
        json.dumps(_comparable(result_to_dict(b)), sort_keys=True)


def test_plan_json_and_configurations_csv_give_the_result_of_joints_tags(dataset):
    folder, plan, _ = dataset
    tagged = solve([folder / "joints.csv"], SETUP)
    assert tagged.target is not None  # the fused estimate ran
    for poses in ("plan.json", "configurations.csv", "shuffled.csv"):
        _same(solve([folder / "plain.csv"], SETUP, robot_poses_path=folder / poses), tagged)


def test_end_effector_pose_csv_gives_the_result_of_ome_tags(dataset):
    folder, _, _ = dataset
    _same(solve([folder / "plain.csv"], SETUP, robot_poses_path=folder / "poses.csv"),
          solve([folder / "ome.csv"], SETUP))


def test_lines_from_several_files_are_numbered_in_order(dataset, tmp_path):
    folder, _, _ = dataset
    lines = [line for line in (folder / "plain.csv").read_text().splitlines() if line and not line.startswith("#")]
    (tmp_path / "a.csv").write_text("\n".join(lines[:1]) + "\n")
    (tmp_path / "b.csv").write_text("\n".join(lines[1:]) + "\n")
    _same(solve([tmp_path / "a.csv", tmp_path / "b.csv"], SETUP, robot_poses_path=folder / "plan.json"),
          solve([folder / "joints.csv"], SETUP))


def test_cli_solve_with_robot_poses(dataset, tmp_path, capsys):
    """In this process (the next test runs the real command, for its exit status and message)."""
    folder, _, _ = dataset
    out = tmp_path / "result.json"
    assert main(["solve", str(folder / "plain.csv"), "--setup", str(SETUP), "--robot-poses", str(folder / "plan.json"),
                 "--json", str(out)]) == 0, capsys.readouterr().err
    reference = tmp_path / "tagged.json"
    assert main(["solve", str(folder / "joints.csv"), "--setup", str(SETUP), "--json", str(reference)]) == 0
    assert _comparable(json.loads(out.read_text())) == _comparable(json.loads(reference.read_text()))


def test_a_count_that_does_not_match_exits_2_with_both_counts(dataset, tmp_path):
    folder, _, _ = dataset
    short = tmp_path / "short.csv"
    short.write_text("\n".join((folder / "configurations.csv").read_text().splitlines()[:-1]) + "\n")
    out = tmp_path / "result.json"
    process = subprocess.run([sys.executable, "-m", "camtip", "solve", str(folder / "plain.csv"), "--setup",
                              str(SETUP), "--robot-poses", str(short), "--json", str(out)],
                             capture_output=True, text=True, timeout=120)
    assert process.returncode == 2
    assert "3 robot poses for 4 measurements" in process.stderr and str(short) in process.stderr
    assert "Traceback" not in process.stderr and not out.exists()


def test_tagged_lines_with_robot_poses_are_refused(dataset):
    folder, _, _ = dataset
    with pytest.raises(MeasurementError, match="already carry robot poses .joints tags.*not both"):
        solve([folder / "joints.csv"], SETUP, robot_poses_path=folder / "plan.json")
    with pytest.raises(MeasurementError, match="already carry robot poses .oMe tags"):
        solve([folder / "ome.csv"], SETUP, robot_poses_path=folder / "poses.csv")


def test_joint_names_must_be_the_models(dataset, tmp_path):
    folder, plan, _ = dataset
    wrong = tmp_path / "wrong.csv"
    names = list(plan.joint_names)
    names[2] = "elbow"
    wrong.write_text(format_configurations_csv(names, plan.configurations))
    with pytest.raises(MeasurementError, match="do not match the joints of cell.urdf") as info:
        solve([folder / "plain.csv"], SETUP, robot_poses_path=wrong)
    assert "missing elbow_joint" in str(info.value) and "unknown elbow" in str(info.value)
    assert info.value.path == str(wrong) and info.value.line == 1


def test_offsets_far_from_the_plan_are_warned_about(dataset, tmp_path):
    """The part 5 mm off its nominal pose: the offsets differ from the plan's (zero), so the robot
    may have moved to apply them; solve says so (and the estimate still runs)."""
    folder, plan, _ = dataset
    moved = plan.geometry.bMo @ se3.exp_se3(np.array([0.005, 0.0, 0.0, 0.0, 0.0, 0.0]))
    m = simulate_at_poses(plan.bMe, plan.setup, moved, np.random.default_rng(3)).measurements
    write_measurements(tmp_path / "lines.csv", Measurements(m.offsets, m.cMo))
    result = solve([tmp_path / "lines.csv"], SETUP, robot_poses_path=folder / "plan.json")
    assert any("from the plan's" in w and "record the pose at each save" in w for w in result.diagnostics.warnings)
    quiet = solve([folder / "plain.csv"], SETUP, robot_poses_path=folder / "plan.json")
    assert not any("from the plan's" in w for w in quiet.diagnostics.warnings)


def test_reader_forms(dataset):
    folder, plan, simulation = dataset
    from_json = read_robot_poses(folder / "plan.json")
    assert from_json.kind == "configurations" and from_json.joint_names == plan.joint_names
    assert np.array_equal(from_json.joints, plan.configurations) and np.array_equal(from_json.planned_offsets,
                                                                                  plan.offsets)
    poses = read_robot_poses(folder / "poses.csv")
    assert poses.kind == "end_effector" and poses.lines == [3, 4, 5, 6]
    assert np.allclose(poses.bMe, simulation.measurements.bMe, atol=1e-15)


@pytest.mark.parametrize("text, message, line", [
    ("", "no robot pose in the file", None),
    ("# only a comment\n", "no robot pose in the file", None),
    ("0.1,0.2,0.3\n", "has no header", 1),
    ("a,b\n", "no robot pose after the header", 1),
    ("a,b\n1,2\n3\n", "does not match the header", 3),
    ("a,b\n1,x\n", "column 2 .b. is not a number", 2),
    ("a,b\n1,nan\n", "not a finite", 2),
    ("a,a\n1,2\n", "names a column twice", 1),
    ("tx,ty,tz,qx,qy,qz,qw\n0,0,0,0,0,0,2\n", "quaternion is not a rotation", 2),
    ("tx,ty,tz,j1\n0,0,0,1\n", "mixes pose and joint columns", 1),
    ('{"joint_names": ["a"]}', "has no 'configurations'", None),
    ('{"joint_names": ["a"], "configurations": [[1, 2]]}', "configuration 0 of the plan JSON", None),
    ('{"joint_names": ["a"], "configurations": [[1e999]]}', "not finite", None),
    ('{"joint_names": ', "not valid JSON", 1),
    ("[1, 2]", "the JSON is not an object", None),
])
@pytest.mark.unit
def test_reader_errors_name_the_file_and_the_line(tmp_path, text, message, line):
    path = tmp_path / ("poses.json" if text.startswith(("{", "[")) else "poses.csv")
    path.write_text(text)
    with pytest.raises(MeasurementError, match=message) as info:
        read_robot_poses(path)
    assert info.value.path == str(path) and info.value.line == line


@pytest.mark.unit
def test_a_slightly_unnormalised_quaternion_is_warned_about(tmp_path):
    path = tmp_path / "poses.csv"
    path.write_text("tx,ty,tz,qx,qy,qz,qw,\n0.1,0.2,0.3,0,0,0,1.001,\n")
    poses = read_robot_poses(path)
    assert np.allclose(poses.bMe[0][:3, :3], np.eye(3)) and "normalised" in poses.warnings[0]


def test_the_example_of_the_docs(tmp_path):
    """docs/plan-poses.md: plan the example cell, and solve its simulated lines with its plan; the
    camera found agrees with the simulation's truth (squared Mahalanobis distance below the
    chi-square 6-dof quantile at 0.9999, 27.9)."""
    example = ROOT / "examples" / "robot"
    docs = (ROOT / "docs" / "plan-poses.md").read_text()
    assert docs.startswith("# camtip plan --poses\n")
    assert "--robot-poses examples/robot/plan.json" in docs
    process = subprocess.run([sys.executable, "-m", "camtip", "plan", "--setup", str(SETUP), "--poses", "4",
                              "--json", str(tmp_path / "plan.json"), "--out", str(tmp_path / "c.csv")],
                             capture_output=True, text=True, timeout=120)
    assert process.returncode == 0, process.stderr
    result = solve([example / "plan_lines.csv"], SETUP, robot_poses_path=example / "plan.json")
    truth = json.loads((example / "plan_truth.json").read_text())["camera_in_end_effector"]
    eMc = se3.pose_from_translation_quaternion(np.array(truth["translation"]), np.array(truth["quaternion_xyzw"]))
    xi = se3.log_se3(se3.inverse(result.camera.aMb) @ eMc)
    assert xi @ np.linalg.solve(result.camera.covariance, xi) < 27.9
    assert not result.diagnostics.outliers and not any("from the plan's" in w for w in result.diagnostics.warnings)
