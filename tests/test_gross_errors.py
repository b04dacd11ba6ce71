"""Gross errors that would drag a least-squares start: found by the robust start, in both estimates.

A quarter of the measurements 10-30 cm off (a mismatched or flipped localisation):
a fit on all of them lands far from the truth, and testing the residuals from there
rejects nothing or the wrong ones. The random-subset start (MSAC) must find them.
"""

from __future__ import annotations

import numpy as np
import pytest

from camtip import calibrate
from camtip.simulate import Scenario, simulate

pytestmark = pytest.mark.statistical


@pytest.mark.parametrize("robot_poses", [False, True])
def test_a_quarter_of_large_gross_errors_is_found(robot_poses):
    """Five seeded datasets of 12 measurements, 3 of them 10-30 cm off: exactly those are
    rejected (good ones are rejected with probability 0.005 each: none of 45 here)."""
    rng = np.random.default_rng(81)
    for _ in range(5):
        sim = simulate(Scenario(12, 0.06, "box", gross_errors=3, gross_error_m=(0.1, 0.3),
                                robot_poses=robot_poses), rng)
        result = calibrate(sim.measurements, sim.setup)
        assert result.diagnostics.outliers == sim.outliers.tolist()


def test_the_false_alarm_rate_on_good_data_is_near_alpha():
    """40 clean datasets of 12 (480 good measurements): the iterated leave-one-out test at alpha 0.005
    rejects about 0.9 % of them (the refits of the gating roughly double the per-test rate; measured
    0.0097 on 720). At most 12 of 480 (2.5 %): 12 or more has probability 0.003 at a rate of 1 %, and a
    test ten times looser (alpha 0.05, measured 5.7 %) rejects about 27."""
    rng = np.random.default_rng(7)
    rejected = sum(len(calibrate(sim.measurements, sim.setup).diagnostics.outliers)
                   for sim in (simulate(Scenario(12, 0.06, "box"), rng) for _ in range(40)))
    assert 0 < rejected <= 12, rejected


def test_a_gross_error_of_two_to_three_centimetres_is_found():
    """One hole 2-3 cm off among 12: found in at least 90 % of 30 datasets (measured 97 % on 60)."""
    rng = np.random.default_rng(8)
    found = 0
    for _ in range(30):
        sim = simulate(Scenario(12, 0.06, "box", gross_errors=1, gross_error_m=(0.02, 0.03)), rng)
        found += set(sim.outliers.tolist()) <= set(calibrate(sim.measurements, sim.setup).diagnostics.outliers)
    assert found >= 27, found
