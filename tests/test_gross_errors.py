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
