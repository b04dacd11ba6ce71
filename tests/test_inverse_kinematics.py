"""Inverse kinematics within the joint limits (camtip.robot.inverse_kinematics)."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import se3
from camtip.errors import RobotModelError
from camtip.robot import inverse_kinematics as ik
from camtip.robot.kinematics import end_effector_poses

from robot_fixtures import cell_urdf

pytestmark = pytest.mark.unit

FRAME = "ur10e_d435_mount_link"


@pytest.fixture()
def cell(tmp_path):
    path = tmp_path / "cell.urdf"
    path.write_text(cell_urdf())
    return path, ik.load_chain(path, FRAME)


def test_chain_names_limits_and_forward_kinematics(cell, rng):
    path, chain = cell
    assert chain.joint_names == ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
                                 "wrist_2_joint", "wrist_3_joint"]
    assert np.allclose(chain.lower, -6.28) and np.allclose(chain.upper, 6.28)
    assert chain.active.all() and chain.revolute.all()
    joints = rng.uniform(-3, 3, size=(4, 6))
    assert np.allclose([chain.forward(q) for q in joints], end_effector_poses(path, FRAME, joints), atol=1e-12)


def test_reaches_poses_of_random_configurations_within_the_limits(cell, rng):
    """Targets are the forward kinematics of random configurations: each is reached (1e-9 in the
    pose) by joint values within the limits, from the documented starts."""
    _, chain = cell
    for _ in range(6):
        target = chain.forward(rng.uniform(-3, 3, size=6))
        solution = ik.solve(chain, target, ik.default_starts(chain, rng))
        assert solution.reached, solution
        assert chain.within_limits(solution.joints)
        assert np.abs(chain.forward(solution.joints) - target).max() < 1e-9
        assert solution.error < ik.TOLERANCE


def _tight_wrists(limit: float) -> str:
    """The fixture cell with every wrist joint limited to +-limit rad."""
    out, wrist = [], False
    for line in cell_urdf().split("\n"):
        if '<joint name="wrist_' in line:
            wrist = True
        if wrist and "<limit" in line:
            line = line.replace('lower="-6.28" upper="6.28"', f'lower="{-limit}" upper="{limit}"')
            wrist = False
        out.append(line)
    return "\n".join(out)


def test_respects_tight_limits_and_reports_unreachable(tmp_path, rng):
    """With the wrists limited to +-0.3 rad, a pose of a configuration within them is reached within
    them; the same pose turned half a turn about the tool axis is reached by no start."""
    path = tmp_path / "tight.urdf"
    path.write_text(_tight_wrists(0.3))
    chain = ik.load_chain(path, FRAME)
    assert np.allclose(chain.upper[3:], 0.3) and np.allclose(chain.upper[:3], 6.28)
    q = np.array([0.3, -1.2, 1.5, -0.2, 0.25, 0.1])
    solution = ik.solve(chain, chain.forward(q), ik.default_starts(chain, rng))
    assert solution.reached and chain.within_limits(solution.joints)
    assert np.abs(chain.forward(solution.joints) - chain.forward(q)).max() < 1e-9
    turned = chain.forward(q) @ se3.make_pose(se3.exp_so3(np.array([0.0, 0.0, np.pi])), np.zeros(3))
    starts = ik.default_starts(chain, rng)
    failed = ik.solve(chain, turned, starts)
    assert not failed.reached and failed.attempts == len(starts) and failed.error > 1e-3
    assert failed.joints is None and failed.start == "none"


def test_starts_are_the_documented_ones(cell, rng):
    _, chain = cell
    previous = np.full(6, 0.5)
    starts = ik.default_starts(chain, rng, previous, random_starts=3)
    labels = [label for label, _ in starts]
    # the middle of +-6.28 is the neutral configuration: not tried twice
    assert labels == ["the previous pose's configuration", "the neutral configuration", "random start 1",
                      "random start 2", "random start 3"]
    assert np.array_equal(starts[0][1], previous) and not starts[1][1].any()
    randoms = np.array([x for _, x in starts[2:]])
    assert np.all(np.abs(randoms) <= ik.UNBOUNDED_RANGE_RAD)  # a range wider than a turn: within +-pi


def test_nearest_turns_and_reach(cell):
    _, chain = cell
    x = np.array([0.1, 2 * np.pi + 0.2, -0.3, 0.0, 0.0, 5.0])
    moved = ik.nearest_turns(chain, x, np.zeros(6))
    assert np.allclose(moved, [0.1, 0.2, -0.3, 0.0, 0.0, 5.0 - 2 * np.pi])
    assert np.allclose([chain.forward(moved)], [chain.forward(x)], atol=1e-12)
    centre, radius = ik.reach(chain)
    rng = np.random.default_rng(3)
    distances = [np.linalg.norm(chain.forward(q)[:3, 3] - centre) for q in rng.uniform(-3, 3, size=(200, 6))]
    assert max(distances) <= radius
    assert max(distances) > 0.8 * radius  # the bound is not vacuous (the arm stretches near it)


def test_refuses_joints_it_cannot_plan_for(tmp_path):
    urdf = """<?xml version="1.0"?>
<robot name="float"><link name="a"/><link name="b"/>
<joint name="j" type="floating"><parent link="a"/><child link="b"/></joint></robot>"""
    path = tmp_path / "float.urdf"
    path.write_text(urdf)
    with pytest.raises(RobotModelError, match="only revolute, continuous and prismatic"):
        ik.load_chain(path, "b")
    with pytest.raises(RobotModelError, match="did you mean"):
        ik.load_chain(tmp_path / "float.urdf", "bb")


def test_continuous_and_prismatic_joints(tmp_path, rng):
    """A continuous joint has no limit (and a cos/sin configuration); a prismatic one its stroke."""
    urdf = """<?xml version="1.0"?>
<robot name="arm"><link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="tool"/>
<joint name="c" type="continuous"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.2"/>
  <axis xyz="0 0 1"/></joint>
<joint name="r" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
  <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
<joint name="p" type="prismatic"><parent link="l2"/><child link="l3"/><origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
  <limit lower="0" upper="0.5" effort="1" velocity="1"/></joint>
<joint name="f" type="fixed"><parent link="l3"/><child link="tool"/><origin xyz="0.1 0 0"/></joint></robot>"""
    path = tmp_path / "arm.urdf"
    path.write_text(urdf)
    chain = ik.load_chain(path, "tool")
    assert np.isinf(chain.lower[0]) and chain.revolute.tolist() == [True, True, False]
    centre, radius = ik.reach(chain)
    assert radius == pytest.approx(0.3 + 0.2 + 0.1 + 0.5)
    q = np.array([2.5, 0.7, 0.3])
    target = chain.forward(q)
    position_only = ik.solve(chain, target, ik.default_starts(chain, rng))
    assert position_only.reached and chain.within_limits(position_only.joints)
    assert np.abs(chain.forward(position_only.joints) - target).max() < 1e-9
    fk = end_effector_poses(path, "tool", position_only.joints[None])[0]
    assert np.allclose(chain.forward(position_only.joints), fk)
