"""Robot poses from joint values (camtip.robot.kinematics), checked against a hand-built chain."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import se3
from camtip.calibration import calibrate
from camtip.errors import MeasurementError, RobotModelError, SetupError
from camtip.model import Measurements
from camtip.robot.kinematics import end_effector_poses, with_robot_poses
from camtip.simulate import Scenario, simulate

pytestmark = pytest.mark.unit

# A 3-joint arm: revolute z, revolute y (offset 0.4 up), prismatic x (offset 0.3 along x),
# then a fixed tool frame rotated about x.
URDF = """<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="l3"/><child link="tool"/>
    <origin xyz="0 0 -0.05" rpy="0.5 0 0"/></joint>
</robot>
"""


def _by_hand(q):
    """The same chain composed with camtip.se3 (independent of pinocchio)."""
    def pose(xyz=(0, 0, 0), rotvec=(0, 0, 0)):
        return se3.make_pose(se3.exp_so3(np.array(rotvec, float)), np.array(xyz, float))
    return (pose((0, 0, 0.1)) @ pose(rotvec=(0, 0, q[0])) @ pose((0, 0, 0.4)) @ pose(rotvec=(0, q[1], 0))
            @ pose((0.3, 0, 0)) @ pose((q[2], 0, 0)) @ pose((0, 0, -0.05), (0.5, 0, 0)))


@pytest.fixture()
def urdf(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(URDF)
    return path


def test_forward_kinematics_matches_the_chain(urdf):
    rng = np.random.default_rng(0)
    joints = rng.uniform(-1, 1, size=(5, 3))
    poses = end_effector_poses(urdf, "tool", joints)
    for q, pose in zip(joints, poses):
        assert np.allclose(pose, _by_hand(q), atol=1e-12)


def test_errors(urdf, tmp_path):
    with pytest.raises(RobotModelError, match="did you mean 'tool'"):
        end_effector_poses(urdf, "toool", np.zeros((1, 3)))
    with pytest.raises(RobotModelError, match="no such URDF"):
        end_effector_poses(tmp_path / "none.urdf", "tool", np.zeros((1, 3)))
    with pytest.raises(ValueError, match="3 joint values"):
        end_effector_poses(urdf, "tool", np.zeros((1, 2)))


def test_joints_feed_the_fused_estimate(urdf, tmp_path):
    """Joint values become bMe by forward kinematics of the setup's URDF (path relative to the
    setup file), and calibrate then takes the fused path. (The poses do not match the
    simulated cMo: this checks the plumbing and its errors, not the accuracy.)"""
    sim = simulate(Scenario(measurements=4, robot_poses=True), np.random.default_rng(1))
    joints = [np.array([0.1 * i, -0.2 + 0.1 * i, 0.05 * i]) for i in range(4)]
    setup = sim.setup
    setup.path = str(tmp_path / "setup.yaml")
    setup.robot_model = {"urdf": "arm.urdf", "end_effector_frame": "tool"}
    m = Measurements(sim.measurements.offsets, sim.measurements.cMo, sim.measurements.sources, joints=joints)
    resolved = with_robot_poses(m, setup)
    assert np.allclose(resolved.bMe, [_by_hand(q) for q in joints], atol=1e-12)
    assert calibrate(resolved, setup).target is not None

    with pytest.raises(MeasurementError, match="number of joint values") as info:
        with_robot_poses(Measurements(m.offsets, m.cMo, m.sources, joints=[q[:2] for q in joints]), setup)
    assert info.value.line == 1
    setup.robot_model = None
    with pytest.raises(SetupError, match="needs a robot model"):
        with_robot_poses(m, setup)
