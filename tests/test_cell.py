"""The cell of a plan (setup ``cell`` section, camtip.robot.cell): every stop checked, and replaced when it fails.

On examples/robot (its cell: intrinsics, part points, tighter wrist limits, a wall, the
URDF's collision cylinders) and copies of it. The checks are re-derived here independently
where they can be: the pixel box by a plain pinhole projection of the part points, the
limits from the setup's numbers, the obstacle by the stop's own end-effector position.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from camtip import se3
from camtip.api import load_setup, plan_poses
from camtip.errors import SetupError
from camtip.io.setup_yaml import read_setup
from camtip.model import Obstacle
from camtip.robot.cell import load_cell, with_joint_limits
from camtip.robot.inverse_kinematics import load_chain

pytestmark = pytest.mark.unit

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "robot"
ALL_LIMITS = ("{" + ", ".join(f"{j}: [-2.5, 2.5]" for j in ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                                                            "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")) + "}")


def _copy(tmp_path: Path, edit=None, urdf_edit=None) -> Path:
    folder = tmp_path / "cell"
    shutil.copytree(EXAMPLE, folder)
    setup = folder / "setup.yaml"
    if edit is not None:
        setup.write_text(edit(setup.read_text()))
    if urdf_edit is not None:
        (folder / "cell.urdf").write_text(urdf_edit((folder / "cell.urdf").read_text()))
    return setup


@pytest.fixture(scope="module")
def example_plan():
    return plan_poses(EXAMPLE / "setup.yaml", 4)


def _cell_of(setup_path: Path):
    setup = load_setup(setup_path)
    chain = with_joint_limits(load_chain(setup.robot.spec.urdf, setup.robot.spec.end_effector_frame), setup)
    return setup, chain, load_cell(setup, chain, setup.robot.spec.urdf, setup.plan_poses.bMo)


def test_the_cell_section_is_read():
    cell = read_setup(EXAMPLE / "setup.yaml").cell
    assert cell.intrinsics.width == 640 and cell.optical_frame == "camera_color_optical_frame"
    assert cell.part_points.shape == (3, 3) and cell.image_margin_px == 20 and cell.depth_range_m == (0.15, 1.5)
    assert cell.joint_limits["wrist_3_joint"] == (-2.5, 2.5)
    assert cell.obstacles[0].name == "wall" and np.allclose(cell.obstacles[0].bMx[:3, 3], [-0.6, 0, 1.0])


@pytest.mark.parametrize("line, message", [
    ("  image_margin: 20", "unknown key 'cell.image_margin'"),
    ("  depth_range_m: [1.5, 0.15]", "cell.depth_range_m has the wrong form"),
    ("  obstacles: [{name: box, centre_m: [0, 0, 0], size_m: [0, 1, 1]}]", r"cell.obstacles\[0\].size_m"),
    ("  part_points: [[0, 0]]", "cell.part_points has the wrong form"),
])
def test_bad_cell_keys_are_refused_with_their_line(tmp_path, line, message):
    key = line.split(":")[0].strip()
    setup = _copy(tmp_path, lambda t: re.sub(rf"\n  {key}:[^\n]*(\n    [^\n]*)*", "", t) + line + "\n")
    with pytest.raises(SetupError, match=message) as info:
        read_setup(setup)
    assert info.value.line == setup.read_text().splitlines().index(line) + 1


def test_a_joint_limit_on_no_joint_is_refused(tmp_path):
    setup = _copy(tmp_path, lambda t: t.replace("    wrist_3_joint: [-2.5, 2.5]", "    wrist3_joint: [-2.5, 2.5]"))
    with pytest.raises(SetupError, match="did you mean 'wrist_3_joint'"):
        plan_poses(setup, 2)


@pytest.mark.end_to_end
def test_each_stop_passes_and_its_checks_are_reported(example_plan):
    setup = example_plan.setup
    cell = setup.cell
    K = cell.intrinsics.K
    for q, bMe, check in zip(example_plan.configurations, example_plan.bMe, example_plan.checks):
        assert check.passed
        for name, value in zip(example_plan.joint_names, q):
            if name in cell.joint_limits:
                lo, hi = cell.joint_limits[name]
                assert lo <= value <= hi
        # the pixel box by a plain pinhole (no distortion in the example), through the optical frame of the URDF
        kMo = se3.inverse(bMe @ example_plan.cell.eMk) @ setup.plan_poses.bMo
        points = se3.transform_points(kMo, cell.part_points)
        pixels = (points @ K.T)[:, :2] / points[:, 2:]
        assert np.allclose(check.pixel_box, [*pixels.min(0), *pixels.max(0)], atol=1e-6)
        assert np.all(pixels >= cell.image_margin_px - 0.5) and np.all(pixels <= [619.5, 459.5])
        assert check.depth_m[0] >= cell.depth_range_m[0] and check.clearance_m >= cell.min_clearance_m
    moves = np.abs(np.diff(example_plan.configurations, axis=0)).max(axis=1)
    assert np.allclose([c.largest_move_rad for c in example_plan.checks[1:]], moves)


@pytest.mark.end_to_end
def test_a_failing_stop_is_named(example_plan):
    cell = example_plan.cell
    q = example_plan.configurations[0]
    outside = q.copy()
    outside[5] = 2.6
    assert cell.check(outside).reason.startswith("joint limits: wrist_3_joint = 2.6")
    looking_away = cell.check(q, bMp=example_plan.setup.plan_poses.bMo @ se3.make_pose(np.eye(3), [2.0, 0, 0]))
    assert looking_away.reason.startswith("camera view")
    cell.cell.obstacles.append(Obstacle("box", se3.make_pose(np.eye(3), example_plan.bMe[0][:3, 3]), np.full(3, 0.05)))
    try:
        assert "obstacle box" in cell.check(q, view=False).reason
    finally:
        cell.cell.obstacles.pop()
    folded = q.copy()
    folded[2] = 3.1  # the elbow folds the forearm onto the upper arm
    assert cell.check(folded, view=False).reason.startswith("collision with")


def test_without_collision_geometry_one_warning_and_the_boxes_still_checked(tmp_path):
    setup = _copy(tmp_path, urdf_edit=lambda t: re.sub(r"\s*<collision>.*?</collision>", "", t, flags=re.S))
    _, _, cell = _cell_of(setup)
    assert cell.geometry is None and len(cell.warnings) == 1 and "only the part's plane" in cell.warnings[0]
    q = np.array([3.14159, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
    cell.chain.forward(q)
    arm, _ = cell.skeleton(q)
    cell.cell.obstacles[0].bMx = se3.make_pose(np.eye(3), arm[len(arm) // 2])
    assert "obstacle wall" in cell.check(q, view=False).reason


@pytest.mark.end_to_end
def test_with_all_limits_at_2_5_rad_the_arm_keeps_its_branch(tmp_path):
    """The issue's cell: +-2.5 rad limits; no elbow or wrist flip between consecutive stops, warnings name joints."""
    def edit(text):
        text = re.sub(r"  joint_limits:.*?\n  obstacles:", f"  joint_limits: {ALL_LIMITS}\n  obstacles:", text, flags=re.S)
        return re.sub(r"\n  start_configuration:.*", "", text)
    plan = plan_poses(_copy(tmp_path, edit), 6)
    q = plan.configurations
    assert np.all(np.abs(q) <= 2.5)
    names = plan.joint_names
    for joint in ("elbow_joint", "wrist_2_joint"):  # the UR's elbow-up/down and wrist-flip branches
        assert len(set(np.sign(q[:, names.index(joint)]))) == 1, joint
    arm = [names.index(j) for j in names if j != "wrist_3_joint"]
    assert np.abs(np.diff(q[:, arm], axis=0)).max() <= plan.setup.cell.max_joint_step_rad
    steps = [w for w in plan.warnings if " rad from " in w]
    for warning in steps:
        assert re.match(r"wrist_3_joint moves \d\.\d\d rad from (stop \d|the start)", warning)


@pytest.mark.end_to_end
def test_a_hole_inside_the_robot_base_exits_2(tmp_path):
    # the hole (0.1075, 0, 1.32 in the part) put 5 cm above the base link's origin: inside its collision cylinder
    setup = _copy(tmp_path, lambda t: t.replace("translation_m: [0.7, 0.1, -0.4]", "translation_m: [-0.1075, 0.0, -0.47]")
                  .replace("quaternion_xyzw: [0.0, 0.0, 0.149438, 0.988771]", "quaternion_xyzw: [0, 0, 0, 1]"))
    process = subprocess.run([sys.executable, "-m", "camtip", "plan", "--setup", str(setup), "--poses", "4"],
                             capture_output=True, text=True, timeout=120)
    assert process.returncode == 2, process.stderr
    assert "lies inside the robot's base_link" in process.stderr and "Traceback" not in process.stderr


def test_when_no_candidate_passes_the_message_counts_why(tmp_path):
    setup = _copy(tmp_path, lambda t: t.replace("depth_range_m: [0.15, 1.5]", "depth_range_m: [2.0, 3.0]"))
    with pytest.raises(SetupError, match=r"no candidate pose passes the cell's checks \(204 tried: 204 camera view\)"):
        plan_poses(setup, 2)
