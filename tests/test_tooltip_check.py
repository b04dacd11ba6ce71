"""The agreement check of the two tooltip estimates (camera and offsets) in calibrate().

The statistic is ``d^T (C1 + C2)^-1 d`` with ``d = from_camera - from_offsets``; the
warning fires above its ``TOOLTIP_CHECK_PROBABILITY`` chi-square quantile (3 dof).

How large an error it can see is computed, not guessed: on the noise-free twin of a
dataset (same geometry, the prior centred on the truth) the statistic is the
noncentrality ``lambda`` of the error, and on noisy data it is then at least as likely
to exceed the threshold as a noncentral chi-square(3, lambda) (the check's covariance
overstates the variance of ``d``: both estimates share the camera fit).

What it can see depends on the prior. The camera pose absorbs a wrong ``tooltip_nominal``
or a wrong hole height almost entirely (the camera's translation along the line of
sight, its rotation across it: on the UR10e cell with the default 10 mm / 2 deg
tolerance a 10 cm error of ``tooltip_nominal`` gives a chi-square near 1); there the
camera-shift warning is the one that fires. The check sees such an error when the
camera mount is known well, as after an earlier calibration: 1 mm and 1 mrad here.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import stats

from camtip import calibrate, se3
from camtip.calibration import TOOLTIP_CHECK_PROBABILITY
from camtip.model import Measurements
from camtip.simulate import Scenario, cell_setup, simulate

pytestmark = pytest.mark.statistical

THRESHOLD = stats.chi2.ppf(TOOLTIP_CHECK_PROBABILITY, 3)
"""16.27 at 0.999: computed here with scipy, independently of camtip's quantile."""
REQUIRED_POWER = 0.999
"""Per dataset: the error is detected with at least this probability."""
KNOWN_MOUNT = dict(prior_std_translation_m=0.001, prior_std_rotation_rad=0.001)


def _texts(result) -> list[str]:
    return [str(w) for w in result.diagnostics.warnings]


def _disagrees(result) -> bool:
    return any("tooltip from the camera and from the offsets disagree" in w for w in _texts(result))


def _twin(sim) -> Measurements:
    """The noise-free measurements of the same geometry: true offsets, true part poses."""
    points_e = se3.transform_points(se3.inverse(sim.oMe), sim.setup.hole_in_part)
    return Measurements(points_e - sim.setup.tooltip_nominal, se3.inverse(sim.oMe @ sim.eMc_true))


def _on_twin(sim, **wrong):
    """calibrate() on the noise-free twin with the prior at the truth and ``wrong`` setup values."""
    return calibrate(_twin(sim), dataclasses.replace(sim.setup, eMc_nominal=sim.eMc_true, **wrong))


def _error_detectable(sim, key: str, direction: np.ndarray) -> np.ndarray:
    """An error of setup value ``key`` along ``direction`` whose noncentrality gives the required power.

    The size is scaled from a 1 cm probe (the statistic is quadratic in a small error)
    to a noncentrality of 70; the twin's own statistic at that size is then checked.
    """
    probe = _on_twin(sim, **{key: getattr(sim.setup, key) + 0.01 * direction}).tooltip.disagreement2
    error = 0.01 * np.sqrt(70.0 / probe) * direction
    twin = _on_twin(sim, **{key: getattr(sim.setup, key) + error})
    assert twin.diagnostics.outliers == [], "the twin must keep every measurement for lambda to be the noncentrality"
    power = stats.ncx2.sf(THRESHOLD, 3, twin.tooltip.disagreement2)
    assert power > REQUIRED_POWER, (twin.tooltip.disagreement2, power)
    return error


@pytest.mark.parametrize("key, scenario, direction", [
    # a wrong height of the hole on the part (the part frame's z), 12 offsets in 3D
    ("hole_in_part", Scenario(12, 0.06, "box"), np.array([0.0, 0.0, 1.0])),
    # a wrong tool length (along the tool axis, z of the end effector), the note's 4 offsets
    ("tooltip_nominal", Scenario(4, 0.015, "box"), np.array([0.0, 0.0, 1.0])),
])
def test_a_wrong_setup_value_is_caught_by_the_tooltip_check(key, scenario, direction):
    """Six seeded datasets with a known camera mount; the error sized per dataset to
    lambda = 70 (about 4 cm of hole height, 2.5 cm of tool length): each is detected with
    probability > 0.999, so all six warn (a miss anywhere has probability < 0.6 %)."""
    rng = np.random.default_rng(31)
    setup = cell_setup(**KNOWN_MOUNT)
    for _ in range(6):
        sim = simulate(scenario, rng, setup)
        error = _error_detectable(sim, key, direction)
        assert 0.015 < np.linalg.norm(error) < 0.06  # the sizes the docstring states
        result = calibrate(sim.measurements, dataclasses.replace(sim.setup, **{key: getattr(sim.setup, key) + error}))
        assert _disagrees(result), (key, error, result.tooltip.disagreement2)
        # the warning states the gap in mm and the statistic it tested
        gap_mm = 1e3 * np.linalg.norm(result.tooltip.from_camera - result.tooltip.from_offsets)
        message = next(w for w in result.diagnostics.warnings if w.code == "tooltip_disagreement")
        assert f"disagree by {gap_mm:.1f} mm (chi-square {result.tooltip.disagreement2:.1f}, 3 dof)" in message
        # and with the right value the same data raise no alarm
        assert not _disagrees(calibrate(sim.measurements, sim.setup))


@pytest.mark.parametrize("side", [0.95, 1.05])
def test_the_warning_fires_exactly_above_the_chi_square_quantile(side):
    """On a noise-free twin the statistic is deterministic: a tool-length error sized to
    put it 5 % below / above the 0.999 quantile (16.27) stays quiet / warns. A tenfold
    change of the tail probability moves the quantile to 11.3 or 21.1: outside 5 %."""
    sim = simulate(Scenario(4, 0.015, "box"), np.random.default_rng(32), cell_setup(**KNOWN_MOUNT))
    z = np.array([0.0, 0.0, 1.0])
    size = 0.01
    for _ in range(3):  # secant steps on a nearly quadratic statistic
        value = _on_twin(sim, tooltip_nominal=sim.setup.tooltip_nominal + size * z).tooltip.disagreement2
        size *= np.sqrt(side * THRESHOLD / value)
    result = _on_twin(sim, tooltip_nominal=sim.setup.tooltip_nominal + size * z)
    assert abs(result.tooltip.disagreement2 / THRESHOLD - side) < 0.01
    assert _disagrees(result) == (side > 1)


def test_good_data_with_rejected_gross_errors_raise_no_false_alarm():
    """30 seeded datasets of 12 offsets +-60 mm, 2 gross errors of 5-6 cm each (always
    rejected). The offsets' estimate averages all measurements, the camera's only those
    kept; without the correction of the camera's mean to all offsets the two refer to
    different points (several mm apart) and most of these datasets would warn. With it,
    false alarms have probability < 0.001 each (the check is conservative): none is allowed."""
    rng = np.random.default_rng(33)
    for _ in range(30):
        sim = simulate(Scenario(12, 0.06, "box", gross_errors=2, gross_error_m=(0.05, 0.06)), rng)
        result = calibrate(sim.measurements, sim.setup)
        assert set(sim.outliers.tolist()) <= set(result.diagnostics.outliers)  # the correction is exercised
        assert not _disagrees(result), result.tooltip.disagreement2
