"""`camtip plan --poses`: robot poses in front of the hole (camtip.planning.pose_plan, camtip.api.plan_poses).

On the example cell (examples/robot: a UR10e with the camera mount and tooltip, the part
placed by ``plan_poses``), a copy of it with tight wrist limits, and one with the part out of
reach. The checks are those a user relies on: limits, forward kinematics, the tooltip at the
hole, the tilt limit, and -- by a seeded Monte Carlo of camtip's own fused calibration --
that the plan is better than random orientations and that its predicted ± is honest.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from camtip import se3
from camtip.api import load_setup, plan_poses
from camtip.errors import InputError, SetupError
from camtip.planning import poses as pd
from camtip.estimation.solver import DEFAULT_ALPHA
from evaluation import robot_pose_spread
from camtip.io.robot_poses import read_robot_poses
from camtip.robot.inverse_kinematics import load_chain, reach
from camtip.planning.pose_plan import _nothing_reached, geometry_of
from camtip.robot.kinematics import end_effector_poses

pytestmark = pytest.mark.end_to_end

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "robot"


def _copy_example(tmp_path: Path, *, wrist_limit: float | None = None, translation: str | None = None) -> Path:
    """A copy of examples/robot: wrist_3 limited to +-wrist_limit rad, or the part moved."""
    folder = tmp_path / "cell"
    shutil.copytree(EXAMPLE, folder)
    if wrist_limit is not None:
        urdf = folder / "cell.urdf"
        text = urdf.read_text()
        start = text.index('<joint name="wrist_3_joint"')
        end = text.index("</joint>", start)
        block = re.sub(r'lower="[^"]*" upper="[^"]*"', f'lower="{-wrist_limit}" upper="{wrist_limit}"',
                       text[start:end])
        urdf.write_text(text[:start] + block + text[end:])
    setup = folder / "setup.yaml"
    text = setup.read_text()
    text = re.sub(r"\n  start_configuration:.*", "", text)  # the tight cell cannot start there
    if wrist_limit is not None:  # the URDF's limit, not the cell's
        text = re.sub(r"\n    wrist_3_joint: .*", "", text)
    if translation is not None:
        text = text.replace("translation_m: [0.7, 0.1, -0.4]", f"translation_m: {translation}")
    setup.write_text(text)
    return setup


@pytest.fixture(scope="module")
def plan4():
    return plan_poses(EXAMPLE / "setup.yaml", 4)


def _limits(urdf: Path) -> tuple[np.ndarray, np.ndarray]:
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(urdf))
    return model.lowerPositionLimit, model.upperPositionLimit


def _check_plan_json(document: dict, setup_path: Path, count: int) -> None:
    """The checks of the issue, from the JSON alone plus the setup's URDF (independent of the planner)."""
    setup = load_setup(setup_path)
    urdf, frame = setup.robot.spec.urdf, setup.robot.spec.end_effector_frame
    q = np.array(document["configurations"])
    assert q.shape == (count, 6) and len(document["joint_names"]) == 6
    lower, upper = _limits(urdf)
    assert np.all(q >= lower) and np.all(q <= upper)
    fk = end_effector_poses(urdf, frame, q)
    poses = np.array([se3.pose_from_translation_quaternion(np.array(p["translation"]), np.array(p["quaternion_xyzw"]))
                      for p in document["end_effector_in_base"]])
    assert np.abs(poses - fk).max() <= 1e-6
    plan = setup.plan_poses
    hole = se3.transform_points(plan.bMo, setup.hole_in_part)
    offsets = np.array(document["offsets"])
    tips = se3.transform_points(fk, setup.tooltip_nominal + offsets)
    assert np.linalg.norm(tips - hole, axis=1).max() <= 1e-3  # the issue's 1 mm; in fact 1e-9
    axis = setup.tooltip_nominal / np.linalg.norm(setup.tooltip_nominal)
    approach = plan.bMo[:3, :3] @ plan.approach_in_part
    tilt = np.degrees(np.arccos(np.clip(np.einsum("nij,j->ni", fk[:, :3, :3], axis) @ approach, -1, 1)))
    assert np.all(tilt <= np.degrees(plan.max_tilt_rad))
    for key in ("camera_rotation_rad", "camera_translation_m", "tooltip_m"):
        assert len(document["predicted_std"][key]) == 3
        assert len(document["random_orientations"]["predicted_std"][key]) == 3


def test_cli_writes_a_plan_that_meets_the_issue(tmp_path):
    setup = EXAMPLE / "setup.yaml"
    out_json, out_csv = tmp_path / "plan.json", tmp_path / "configurations.csv"
    process = subprocess.run([sys.executable, "-m", "camtip", "plan", "--setup", str(setup), "--poses", "5",
                              "--json", str(out_json), "--out", str(out_csv)], capture_output=True, text=True,
                             timeout=120)
    assert process.returncode == 0, process.stderr
    document = json.loads(out_json.read_text())
    _check_plan_json(document, setup, 5)
    csv = read_robot_poses(out_csv)  # the CSV holds the same configurations, losslessly
    assert csv.joint_names == document["joint_names"]
    assert np.array_equal(csv.joints, np.array(document["configurations"]))
    assert "times more precise" in process.stdout and "--robot-poses" in process.stdout
    ratio = document["random_orientations"]["predicted_std"]["camera_rotation_rad"]
    assert np.linalg.norm(ratio) > np.linalg.norm(document["predicted_std"]["camera_rotation_rad"])


def test_plan_is_deterministic_and_starts_from_the_start_configuration(plan4):
    again = plan_poses(EXAMPLE / "setup.yaml", 4)
    assert np.array_equal(plan4.configurations, again.configurations)
    start = plan4.setup.plan_poses.start_configuration
    assert plan4.starts[0] == "the previous pose's configuration"  # the start configuration came first
    # whole turns are taken out: no joint moves more than half a turn from one pose to the next
    steps = np.abs(np.diff(np.vstack([start, plan4.configurations]), axis=0))
    assert steps.max() <= np.pi + 1e-9


@pytest.mark.statistical
def test_monte_carlo_along_the_plan(plan4):
    """Seeded fused calibrations (camtip.calibrate with bMe) along the planned poses and along
    random orientations, with the setup's noise and the true part within (3 mm, 3 mrad) of
    its nominal pose (so the offsets that align the tooltip are a few mm and rounded).

    The prediction is the covariance of the estimate from all the poses, so the RMS are taken
    over the trials in which the calibration kept every measurement; the others (the
    gross-error test rejects a good measurement with probability alpha per measurement)
    must be as rare as that rate allows (a binomial bound at 1e-4).

    1. Planned vs random: the camera rotation RMS along the plan is at most half that along
       random orientations (tilts at the limit about random axes, drawn afresh each trial),
       even with the ratio moved 3 of its standard errors against the claim (relative
       standard errors of the two RMS added in quadrature).
    2. Prediction: the predicted rotation ± (root of the three variances summed) matches the
       RMS within 25%.

    Statistics: the relative standard error of an RMS over T trials is
    std(e^2) / (2 mean(e^2) sqrt(T)), computed from the trials themselves; with 64 planned
    trials it is about 0.05, so the 25% tolerance is over 5 standard errors of chance and
    a prediction off by 25% would be caught; the test asserts that margin (se < 25%/3).
    About 3 s.
    """
    setup, geometry = plan4.setup, plan4.geometry
    rng = np.random.default_rng(7)
    planned = robot_pose_spread(plan4.bMe, setup, geometry.bMo, 64, rng, part_std=(0.003, 0.003))
    random = robot_pose_spread(
        lambda r: pd.poses_at_hole(geometry, pd.random_orientations(geometry, 4, r).bRe),
        setup, geometry.bMo, 20, rng, part_std=(0.003, 0.003))
    # one-sided binomial bound on the trials with a false rejection (p = 1 - (1 - alpha)^N)
    p, trials = 1 - (1 - DEFAULT_ALPHA) ** 4, len(planned.rejected)
    def tail(k):
        return sum(math.comb(trials, j) * p**j * (1 - p) ** (trials - j) for j in range(k, trials + 1))

    bound = next(k for k in range(trials + 1) if tail(k + 1) < 1e-4)
    assert planned.rejected.sum() <= bound and random.rejected.sum() <= bound

    rms_plan = planned.rms("rotation", kept_all=True)
    se_plan = planned.rms_relative_standard_error("rotation", kept_all=True)
    rms_random = random.rms("rotation", kept_all=True)
    se_random = random.rms_relative_standard_error("rotation", kept_all=True)
    ratio, ratio_se = rms_plan / rms_random, math.hypot(se_plan, se_random)  # delta method: relative errors add
    assert ratio * (1 + 3 * ratio_se) <= 0.5
    assert se_plan < 0.25 / 3
    assert rms_plan / plan4.predicted.rotation_total_rad == pytest.approx(1.0, abs=0.25)


def test_unreachable_poses_are_reported_and_replaced(tmp_path, capsys):
    """wrist_3 limited to +-0.5 rad: some candidates (turns about the tooltip axis) cannot be reached;
    the plan says so and uses others, all within the tight limit. (In this process: the tests around it
    run the real command.)"""
    from camtip.cli import main

    setup = _copy_example(tmp_path, wrist_limit=0.5)
    out_json = tmp_path / "plan.json"
    assert main(["plan", "--setup", str(setup), "--poses", "4", "--json", str(out_json)]) == 0
    printed = capsys.readouterr().out
    document = json.loads(out_json.read_text())
    _check_plan_json(document, setup, 4)
    assert document["unreachable"], "the tight wrists should make some candidates unreachable"
    assert np.abs(np.array(document["configurations"])[:, 5]).max() <= 0.5
    assert "could not be reached within the joint limits" in printed
    assert any("could not be reached" in w for w in document["warnings"])


def test_a_hole_out_of_reach_exits_2(tmp_path):
    setup = _copy_example(tmp_path, translation="[4.0, 0.1, -0.4]")
    out_json = tmp_path / "plan.json"
    process = subprocess.run([sys.executable, "-m", "camtip", "plan", "--setup", str(setup), "--poses", "4",
                              "--json", str(out_json)], capture_output=True, text=True, timeout=120)
    assert process.returncode == 2
    assert "no candidate pose can be reached" in process.stderr and "Traceback" not in process.stderr
    assert str(setup) in process.stderr and not out_json.exists()
    geometry = geometry_of(load_setup(setup))
    centre, radius = reach(load_chain(setup.parent / "cell.urdf", "ur10e_d435_mount_link"))
    distance = np.linalg.norm(geometry.hole_in_base - centre)
    assert f"{distance:.3f} m from the arm's first joint" in process.stderr
    assert f"farther than {radius:.3f} m" in process.stderr and f"found the hole {distance - radius:.3f} m beyond it" \
        in process.stderr


@pytest.mark.parametrize("robot_to_hole, way, side", [
    ([0.0, 0.0, 0.5], "toward the robot", "beyond the hole"),
    ([0.0, 0.0, -0.5], "away from the robot", "between the robot and the hole"),
    ([0.5, 0.0, 0.0], "across the direction to the robot", "beside the hole"),
])
def test_nothing_reached_says_which_way_the_approach_points(robot_to_hole, way, side):
    """The example's approach is straight down in the base; the robot's first joint put below, above or beside
    the hole: the message says which way the approach points, where the end effector must sit, the flip."""
    setup = load_setup(EXAMPLE / "setup.yaml")
    geometry = geometry_of(setup)
    centre = geometry.hole_in_base - np.array(robot_to_hole)
    error = _nothing_reached(setup, geometry, centre, 2.0, 204)
    end_effector = geometry.hole_in_base - np.linalg.norm(geometry.tooltip_nominal) * geometry.approach_in_base
    text = str(error)
    assert f"it points {way}, so the end effector has to sit {side}" in text
    assert f"{np.linalg.norm(end_effector - centre):.3f} m from the first joint" in text
    assert f"approach_in_part {setup.plan_poses.approach_in_part.round(3).tolist()}" in text
    assert f"write approach_in_part: {(-setup.plan_poses.approach_in_part + 0.0).round(3).tolist()}" in text
    assert error.path == str(EXAMPLE / "setup.yaml") and "204 tried" in text


def test_usage_errors(tmp_path, capsys):
    from camtip.cli import main

    setup = EXAMPLE / "setup.yaml"
    assert main(["plan", "--setup", str(setup), "--poses", "4", "--offsets", "x.csv"]) == 2
    assert "--offsets belong to the offset design" in capsys.readouterr().err
    assert main(["plan", "--setup", str(setup), "--out", str(tmp_path / "c.csv")]) == 2
    assert "--out without --poses" in capsys.readouterr().err
    assert main(["plan", "--setup", str(setup), "--poses", "0"]) == 2
    assert main(["plan", "--setup", str(setup), "--poses", "4", "--out", str(setup)]) == 2  # an input
    with pytest.raises(InputError, match="no plan_poses"):
        plan_poses(ROOT / "examples" / "ur10e" / "setup.yaml", 4)
    assert not (tmp_path / "c.csv").exists()


def test_bad_start_configuration(tmp_path):
    setup = _copy_example(tmp_path)
    setup.write_text(setup.read_text().replace("max_tilt_deg: 25", "max_tilt_deg: 25\n  start_configuration: [0, 0]"))
    with pytest.raises(SetupError, match="start_configuration does not match the robot model"):
        plan_poses(setup, 4)
    setup.write_text(setup.read_text().replace("[0, 0]", "[0, 0, 9, 0, 0, 0]"))
    with pytest.raises(SetupError, match="outside the joint limits") as info:
        plan_poses(setup, 4)
    chain = load_chain(setup.parent / "cell.urdf", "ur10e_d435_mount_link")
    k = chain.joint_names.index("elbow_joint")
    assert info.value.found == f"elbow_joint = 9 rad outside [{chain.lower[k]:.6g}, {chain.upper[k]:.6g}]"
    assert "cell.urdf" in info.value.expected and info.value.path == str(setup)


@pytest.mark.unit
def test_help_shows_the_whole_procedure(capsys):
    from camtip.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["plan", "--help"])
    assert exit_.value.code == 0
    printed = capsys.readouterr().out
    for step in ("--poses", "--out", "Run the configurations", "align the tooltip", "--robot-poses"):
        assert step in printed
