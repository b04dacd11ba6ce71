"""The false-alarm rate of the board-scale tests on correct data (seeded Monte Carlo)."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import calibrate
from camtip.estimation.stats import chi2_quantile
from camtip.model import Measurements, RobotPoseNoise
from camtip.simulate import simulate_eye_to_hand, simulate_hand_eye

pytestmark = pytest.mark.statistical

TRIALS = 80
"""Datasets per configuration: 160 in all, each tested for both scales (320 tests)."""
POSES = (5, 8, 12, 20)
ROBOT_NOISES = (RobotPoseNoise(), RobotPoseNoise(0.002, 0.002))
"""The default robot noise (board-dominated) and 4 x it (robot-dominated, bench/handeye.py's held-out case)."""
MAX_FALSE_ALARMS = 1
"""Of 160 correct datasets: were the rate 1 in 40 (the issue's bound), P(at most 1 of 160) = 0.09."""
MAX_MEAN_STATISTIC = 1.5
"""Mean score statistic (chi-square(1): mean 1, the mean of 320 has a sigma of 0.08). The rate is at most 1 in 40
while the statistic is at most c chi-square(1) with c = chi2(0.999) / chi2(0.975) = 2.16; 1.5 leaves 8 sigma to it."""


@pytest.fixture(scope="module")
def statistics() -> tuple[np.ndarray, int]:
    """Score statistics (2 * TRIALS, 2) and false alarms of the correct datasets, both configurations."""
    rows, alarms = [], 0
    for trial in range(2 * TRIALS):
        rng = np.random.default_rng(7000 + trial)
        count, robot = POSES[trial % len(POSES)], ROBOT_NOISES[(trial // len(POSES)) % 2]
        if trial % 2:
            sim, configuration = simulate_eye_to_hand(count, rng, robot_noise=robot), "eye_to_hand"
        else:
            sim, configuration = simulate_hand_eye(count, rng, robot_noise=robot), "eye_in_hand"
        result = calibrate(Measurements(None, sim.cMo, bMe=sim.bMe, numbers=list(range(count))), None,
                           configuration=configuration)
        tests = result.diagnostics.scale_tests
        rows.append([c["statistic"] for c in tests])
        alarms += any(c["failed"] for c in tests)
    return np.array(rows), alarms


def test_correct_boards_are_refused_at_most_once_in_160(statistics):
    _, alarms = statistics
    assert alarms <= MAX_FALSE_ALARMS


def test_the_score_statistic_is_a_chi_square_with_one_dof_on_correct_data(statistics):
    rows, _ = statistics
    assert rows.mean() < MAX_MEAN_STATISTIC
    assert MAX_MEAN_STATISTIC * chi2_quantile(0.975, 1) < chi2_quantile(0.999, 1)  # the bound above holds
