"""camtip collect's simulated arm: the robot noise between the recorded and the true end effector is the
setup's, drawn per stop (seeded Monte Carlo)."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import se3
from camtip.collect.robot_sim import SimRobot
from camtip.model import RobotPoseNoise

pytestmark = pytest.mark.statistical

STOPS = 400


class _Chain:
    """A stand-in of the kinematics: the end effector at x = joint 0 (m), no rotation."""

    nv = 1

    def forward(self, joints):
        return se3.make_pose(np.eye(3), np.array([joints[0], 0.0, 0.0]))


def test_the_true_end_effector_is_the_recorded_one_with_the_setups_robot_noise():
    """d = log(FK(q)^-1 bMe_true) over 400 stops: each component's sample variance within the chi-square
    bounds of 400 draws at 1e-4 on each side (0.758 and 1.285), the six components uncorrelated (|r| < 0.2,
    4 sigma of a correlation of 400 draws), and a stop's draw the same when taken again (resume)."""
    noise = RobotPoseNoise(0.0005, 0.0007)
    robot = SimRobot(_Chain(), noise, seed=11)
    twists = []
    for stop in range(1, STOPS + 1):
        robot.move_to(np.array([0.1 * stop]), 1.0, stop=stop)
        twists.append(se3.log_se3(se3.inverse(robot.controller_pose()) @ robot.true_end_effector()))
    twists = np.array(twists)
    sigma = np.array([noise.translation_m] * 3 + [noise.rotation_rad] * 3)
    ratio = (twists ** 2).mean(axis=0) / sigma ** 2
    assert np.all((ratio > 0.758) & (ratio < 1.285)), ratio  # scipy.stats.chi2.ppf([1e-4, 1 - 1e-4], 400) / 400
    correlation = np.corrcoef(twists.T) - np.eye(6)
    assert np.abs(correlation).max() < 0.2
    robot.move_to(np.array([0.1 * 7]), 1.0, stop=7)
    again = se3.log_se3(se3.inverse(robot.controller_pose()) @ robot.true_end_effector())
    np.testing.assert_array_equal(again, twists[6])
