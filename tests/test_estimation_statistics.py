"""Seeded Monte Carlo of the estimation against the Bayesian bound (bench/evaluation.py).

Tolerances: with K trials, the RMS of a 3-dof error has a relative standard error of
about sqrt(1/(6K)) (4% at K = 100); each test computes that standard error from its own
trials (``Evaluation.ratio_standard_error``) and allows the issue's limit plus two of them.
The same seeds run in bench/accuracy.py with 500 trials (closing note of issue 3).
"""

import numpy as np
import pytest

from evaluation import SCENARIOS, evaluate

pytestmark = pytest.mark.statistical

CLEAN = ["12 offsets +-60 mm (3D)", "4 offsets +-15 mm (original procedure)", "6 offsets on a line",
         "4 in the same hole"]
TRIALS = {"12 offsets +-60 mm (3D)": 100, "4 offsets +-15 mm (original procedure)": 200,
          "6 offsets on a line": 100, "4 in the same hole": 200, "12 with 2 gross errors": 100}


@pytest.fixture(scope="module")
def evaluations():
    return {name: evaluate(SCENARIOS[name], TRIALS[name], seed=7, methods=("camtip",)) for name in SCENARIOS}


@pytest.mark.parametrize("name", CLEAN)
def test_clean_scenarios_reach_the_bayesian_bound(evaluations, name):
    ev = evaluations[name]
    for quantity in ("rotation", "translation"):
        ratio = ev.rms("camtip", quantity) / ev.bound(quantity)
        slack = 2 * ev.ratio_standard_error("camtip", quantity)
        # below 0.8 would mean the bound is wrong (five standard errors under it)
        assert 0.8 < ratio < 1.10 + slack, (quantity, ratio, slack)


def test_gross_errors_are_found_and_do_not_spoil_the_estimate(evaluations):
    ev = evaluations["12 with 2 gross errors"]
    assert ev.recall >= 0.9 and ev.precision >= 0.8, (ev.recall, ev.precision)
    for quantity in ("rotation", "translation"):
        ratio = ev.rms("camtip", quantity) / ev.bound(quantity)
        assert ratio < 1.25 + 2 * ev.ratio_standard_error("camtip", quantity), (quantity, ratio)


def test_covariance_is_honest(evaluations):
    """NEES ~ chi-square(6): mean 6, standard error sqrt(12 / 100) = 0.35 over 100 trials."""
    nees = evaluations["12 offsets +-60 mm (3D)"].mean_nees
    assert 4.5 <= nees <= 8.0, nees
    assert abs(nees - 6.0) < 3 * np.sqrt(12 / 100), nees


def test_tooltip_reaches_the_slider_limit(evaluations):
    """12 measurements at 1 mm steps: RMS |mean rounding error| = sqrt(3 / 12 / 12) mm = 0.144 mm."""
    rms = evaluations["12 offsets +-60 mm (3D)"].rms("camtip", "tooltip")
    limit = np.sqrt(3 * (1e-3**2 / 12) / 12)
    assert rms <= 0.3e-3
    assert 0.8 * limit < rms < 1.2 * limit, (rms, limit)  # 100 trials of a 3-dof mean: SE 4%


def test_undetermined_directions_are_reported(evaluations):
    assert evaluations["12 offsets +-60 mm (3D)"].unobservable_share(1) <= 0.1
    assert evaluations["6 offsets on a line"].unobservable_share(1) == 1.0
    assert evaluations["4 in the same hole"].unobservable_share(3) == 1.0


def test_plain_gn_and_closed_form_fail_where_camtip_does_not():
    """The baselines really are as bad as the issue says on the original 4-offset procedure."""
    ev = evaluate(SCENARIOS["4 offsets +-15 mm (original procedure)"], 40, seed=3)
    bound = ev.bound("rotation")
    assert ev.rms("plain_gn", "rotation") > 3 * bound and ev.rms("kabsch", "rotation") > 3 * bound
    assert ev.rms("camtip", "rotation") < 1.3 * bound
