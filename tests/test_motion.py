"""The motion of a touch plan (camtip.robot.motion) and its files (camtip.io.motion_files).

The files are parsed back here with plain readers (a regex for the URScript, PyYAML for the
trajectory, csv for the waypoints) and compared with the plan JSON: every waypoint present,
the joint names in the model's order, each stop where the JSON's configurations are, the
approach a standoff back along the tool axis (by the URDF's forward kinematics).
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from camtip import se3
from camtip.api import load_setup
from camtip.cli import main
from camtip.robot.kinematics import end_effector_poses

pytestmark = pytest.mark.end_to_end

ROOT = Path(__file__).resolve().parents[1]
SETUP = ROOT / "examples" / "robot" / "setup.yaml"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("motion")
    paths = {name: folder / name for name in ("plan.json", "plan.script", "trajectory.yaml", "waypoints.csv")}
    assert main(["plan", "--setup", str(SETUP), "--poses", "3", "--json", str(paths["plan.json"]),
                 "--urscript", str(paths["plan.script"]), "--trajectory", str(paths["trajectory.yaml"]),
                 "--waypoints", str(paths["waypoints.csv"])]) == 0
    return paths


def _waypoints(path: Path) -> list[dict]:
    rows = [line for line in path.read_text().splitlines() if not line.startswith("#")]
    return list(csv.DictReader(rows))


def test_every_file_carries_every_waypoint_in_the_joint_order(files):
    plan = json.loads(files["plan.json"].read_text())
    names, stops = plan["joint_names"], np.array(plan["configurations"])
    waypoints = plan["motion"]["waypoints"]
    kinds = [w["kind"] for w in waypoints]
    assert kinds == ["start"] + ["approach", "stop", "retreat"] * len(stops) + ["end"]
    positions = np.array([w["positions"] for w in waypoints])
    assert np.allclose(positions[[i for i, k in enumerate(kinds) if k == "stop"]], stops)

    trajectory = yaml.safe_load(files["trajectory.yaml"].read_text())
    assert trajectory["joint_names"] == names
    assert np.allclose([p["positions"] for p in trajectory["points"]], positions)
    times = [p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in trajectory["points"]]
    assert np.all(np.diff(times) > 0) and all(0 <= p["time_from_start"]["nanosec"] < 10**9
                                              for p in trajectory["points"])

    rows = _waypoints(files["waypoints.csv"])
    assert list(rows[0])[:len(names)] == names and [r["kind"] for r in rows] == kinds
    assert np.allclose([[float(r[n]) for n in names] for r in rows], positions, atol=1e-8)

    script = files["plan.script"].read_text()
    assert script.splitlines()[[i for i, l in enumerate(script.splitlines()) if not l.startswith("#")][0]] == \
        "def camtip_plan():" and script.rstrip().endswith("end")
    moves = re.findall(r"^  (movej|movel)\(\[([^\]]*)\], a=[\d.]+, v=[\d.]+\)", script, re.M)
    assert len(moves) == len(waypoints)
    assert [m for m, _ in moves] == ["movej" if w["move"] in ("joint", "none") else "movel" for w in waypoints]
    assert np.allclose([[float(v) for v in values.split(",")] for _, values in moves], positions, atol=1e-6)
    assert script.count("popup(") == len(stops) == script.count("blocking=True")


def test_the_approach_is_the_standoff_back_along_the_tool_axis(files):
    plan = json.loads(files["plan.json"].read_text())
    setup = load_setup(SETUP)
    waypoints = plan["motion"]["waypoints"]
    fk = end_effector_poses(setup.robot.spec.urdf, setup.robot.spec.end_effector_frame,
                            np.array([w["positions"] for w in waypoints]))
    axis = setup.tooltip_nominal / np.linalg.norm(setup.tooltip_nominal)
    for i, w in enumerate(waypoints):
        if w["kind"] == "stop":
            approach, stop = fk[i - 1], fk[i]
            assert np.allclose(se3.inverse(stop) @ approach, se3.make_pose(np.eye(3), -setup.cell.standoff_m * axis),
                               atol=1e-7)
    assert plan["motion"]["clearance_m"] >= setup.cell.min_clearance_m
    assert plan["motion"]["samples_checked"] > len(waypoints)


def test_the_motion_files_need_poses(tmp_path):
    assert main(["plan", "--setup", str(SETUP), "--urscript", str(tmp_path / "p.script")]) == 2


def test_simulate_plan_rehearses_a_touch_plan_end_to_end(files, tmp_path):
    """simulate --plan writes the lines at the plan's configurations; solve --robot-poses finds the truth."""
    out = tmp_path / "rehearsal"
    assert main(["simulate", "--plan", str(files["plan.json"]), "--out", str(out), "--seed", "4"]) == 0
    truth = json.loads((out / "truth.json").read_text())
    assert main(["solve", str(out / "measurements.csv"), "--setup", str(SETUP), "--robot-poses", str(files["plan.json"]),
                 "--json", str(tmp_path / "result.json")]) == 0
    result = json.loads((tmp_path / "result.json").read_text())["camera_in_end_effector"]
    error = np.array(result["translation"]) - np.array(truth["camera_in_end_effector"]["translation"])
    assert np.all(np.abs(error) <= 4 * np.sqrt(np.diag(result["covariance"]))[:3])
    lines = [line for line in (out / "measurements.csv").read_text().splitlines() if line.startswith("offsets,")]
    assert len(lines) == len(json.loads(files["plan.json"].read_text())["configurations"])


def test_simulate_plan_refuses_a_kind_it_does_not_know(files, tmp_path):
    document = json.loads(files["plan.json"].read_text())
    document["kind"] = "something_else"
    (tmp_path / "plan.json").write_text(json.dumps(document))
    assert main(["simulate", "--plan", str(tmp_path / "plan.json"), "--out", str(tmp_path / "out")]) == 2
