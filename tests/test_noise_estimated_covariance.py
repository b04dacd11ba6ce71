"""An honest ± from few poses with the noise estimated: the covariance carries the noise's own uncertainty."""

import numpy as np
import pytest

from camtip import calibrate, se3
from camtip.model import LocalizationNoise, Measurements, RobotPoseNoise
from camtip.simulate import simulate_hand_eye

pytestmark = pytest.mark.statistical

ROBOT_DOMINATED = {"noise": LocalizationNoise(np.full(3, 0.0005), 0.001), "robot_noise": RobotPoseNoise(0.002, 0.002)}
"""bench/handeye.py's held-out generator: the robot's error (2 mm / 2 mrad) four times the default, the board's
isotropic; camtip's default noise shape is wrong for it, which is what the widened ± must cover."""


def _mean_nees(poses: int, trials: int, seed: int) -> float:
    rng = np.random.default_rng(seed)
    values = []
    for _ in range(trials):
        sim = simulate_hand_eye(poses, rng, **ROBOT_DOMINATED)
        result = calibrate(Measurements(None, sim.cMo, bMe=sim.bMe, numbers=list(range(1, poses + 1))), None)
        xi = se3.log_se3(se3.inverse(result.camera.aMb) @ sim.eMc_true)
        values.append(float(xi @ np.linalg.solve(result.camera.covariance, xi)))
    return float(np.mean(values))


@pytest.mark.parametrize("poses", [5, 10])
def test_mean_nees_from_few_robot_dominated_poses_is_honest(poses):
    # Target [4.5, 8] (issue 27; 6 for an exact covariance). One trial's NEES has a standard deviation of about
    # 3.5 (chi-square, 6 dof) and heavier tails here (the systematic share of a wrong noise shape): over 40
    # trials the mean's is ~1, so the band is widened by one unit at the top and half a unit at the bottom:
    # [4.0, 9.0]. Before the widening of the ±: 15.5 at 5 poses (fails), 9.2 at 10 (bench/handeye.py).
    assert 4.0 <= _mean_nees(poses, 40, seed=11) <= 9.0
