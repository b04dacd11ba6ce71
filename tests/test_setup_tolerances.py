"""Drawing tolerances in the setup, the whole-fit test and the setup value it names (issue 20, items 1-3).

Seeded Monte Carlo on the simulated UR10e cell. Tolerances: the camera's NEES (6 dof,
mean 6 when the covariance is honest) is bounded by 8, the issue's figure; with 40 trials
its mean has a standard error of about 0.6 (sd sqrt(12) / sqrt(40)), so 8 sits more than
3 standard errors above 6. "Within 3 sigma" of a point is a chi-square(3) below 14.16
(probability 0.9973): 40 honest trials stay below it all but once in 12 sets of 40.
"""

from __future__ import annotations

import numpy as np
import pytest

from camtip import calibrate, se3
from camtip.estimation.stats import chi2_quantile
from camtip.simulate import Scenario, simulate

pytestmark = pytest.mark.statistical

FOUR_ORIENTATIONS = Scenario(measurements=4, offset_spread_m=0.015, tilt_rad=np.deg2rad(25.0), robot_poses=True)
WITHIN_3_SIGMA = chi2_quantile(0.9973, 3)
TRIALS = 40


def _nees(result, eMc_true) -> float:
    xi = se3.log_se3(se3.inverse(result.camera.aMb) @ eMc_true)
    return float(xi @ np.linalg.solve(result.camera.covariance, xi))


def _off_by(rng, size_m: float) -> np.ndarray:
    direction = rng.normal(size=3)
    return size_m * direction / np.linalg.norm(direction)


def _hole_trials(seed: int, *, tolerance: float | None, scenario=FOUR_ORIENTATIONS, off_m: float = 0.008,
                 trials: int = TRIALS):
    rng = np.random.default_rng(seed)
    nees, hole2, codes = [], [], []
    for _ in range(trials):
        sim = simulate(scenario, rng)
        truth = sim.setup.hole_in_part.copy()
        sim.setup.hole_in_part = truth + _off_by(rng, off_m)
        sim.setup.hole_in_part_std_m = tolerance
        result = calibrate(sim.measurements, sim.setup)
        nees.append(_nees(result, sim.eMc_true))
        codes.append({w.code for w in result.diagnostics.warnings})
        if tolerance is not None:
            (hole,) = result.setup_points
            error = truth - hole.value
            hole2.append(float(error @ np.linalg.solve(hole.covariance, error)))
    return np.array(nees), np.array(hole2), codes


def test_a_hole_8_mm_off_with_its_tolerance_keeps_the_camera_honest():
    """Issue 20's done-when: four orientations with robot poses, hole_in_part 8 mm off, std 0.01."""
    nees, hole2, _ = _hole_trials(11, tolerance=0.01)
    assert nees.mean() <= 8.0, nees.mean()
    assert np.mean(hole2 < WITHIN_3_SIGMA) >= 0.95, np.sort(hole2)[-5:]


def test_without_the_tolerance_the_same_error_is_absorbed_into_the_camera():
    """The power of the test above: the same data without hole_in_part_std_m are overconfident."""
    nees, _, _ = _hole_trials(11, tolerance=None)
    assert nees.mean() > 12.0, nees.mean()


def test_the_estimated_hole_is_reported_in_the_part_frame():
    sim = simulate(FOUR_ORIENTATIONS, np.random.default_rng(4))
    nominal = sim.setup.hole_in_part.copy()
    sim.setup.hole_in_part_std_m = 0.002
    (hole,) = calibrate(sim.measurements, sim.setup).setup_points
    assert (hole.name, hole.frame, hole.prior_std_m) == ("hole_in_part", "part", 0.002)
    np.testing.assert_array_equal(hole.nominal, nominal)
    # the data shrink the tolerance: the estimate is better known than the drawing
    assert np.all(hole.std < 0.002) and np.all(hole.std > 0)


def test_a_tooltip_off_within_the_mounting_tolerance_is_found_with_robot_poses():
    """tooltip_nominal 5 mm off (half the camera's mounting tolerance): with tooltip_nominal_std_m the
    fused estimate finds the tooltip within 3 sigma and the camera stays honest."""
    rng = np.random.default_rng(21)
    tip2, nees = [], []
    for _ in range(TRIALS):
        sim = simulate(FOUR_ORIENTATIONS, rng)
        truth = sim.setup.tooltip_nominal.copy()
        # the hole sat at e_t + Delta_i with the true e_t; the setup's drawing value is off
        sim.setup.tooltip_nominal = truth + _off_by(rng, 0.005)
        sim.setup.tooltip_nominal_std_m = 0.01
        result = calibrate(sim.measurements, sim.setup)
        (tip,) = result.setup_points
        error = truth - tip.value
        tip2.append(float(error @ np.linalg.solve(tip.covariance, error)))
        nees.append(_nees(result, sim.eMc_true))
    assert np.mean(np.array(tip2) < WITHIN_3_SIGMA) >= 0.95
    assert np.mean(nees) <= 8.0


def test_without_robot_poses_the_tooltip_is_named_undetermined():
    """Offsets and part poses alone cannot tell the tooltip from the camera's translation."""
    sim = simulate(Scenario(), np.random.default_rng(2))
    sim.setup.tooltip_nominal_std_m = 0.002
    result = calibrate(sim.measurements, sim.setup)
    texts = [w for w in result.diagnostics.warnings if w.code == "unobservable" and w.startswith("tooltip_nominal")]
    assert len(texts) == 3, [str(w) for w in result.diagnostics.warnings]


@pytest.mark.parametrize("with_robot_poses", [True, False])
def test_the_whole_fit_test_rarely_fails_on_good_data(with_robot_poses):
    """False alarms: at most 2 of 40 good datasets (nominal rate 0.001 per fit; 2 of 40 has p < 1e-3)."""
    rng = np.random.default_rng(5)
    scenario = Scenario(measurements=8, robot_poses=with_robot_poses)
    failures = 0
    for _ in range(TRIALS):
        sim = simulate(scenario, rng)
        result = calibrate(sim.measurements, sim.setup)
        failures += any(w.code == "model_mismatch" for w in result.diagnostics.warnings)
        assert result.diagnostics.fit_rejected is None
    assert failures <= 2


def test_a_wrong_hole_without_tolerance_is_named_by_the_score_test():
    """Eight orientations with robot poses, hole 30 mm off, no tolerance stated: the whole-fit test fails
    in at least 90 % of 20 trials (measured 100 %) (at 8 mm the data of 8 orientations 25 deg apart barely reveal it: the part
    pose and the camera absorb most of it, which is why the tolerance belongs in the setup)."""
    scenario = Scenario(measurements=8, offset_spread_m=0.015, robot_poses=True)
    _, _, codes = _hole_trials(3, tolerance=None, scenario=scenario, off_m=0.03, trials=20)
    assert np.mean(["model_mismatch" in c for c in codes]) >= 0.9
    rng = np.random.default_rng(3)
    sim = simulate(scenario, rng)
    sim.setup.hole_in_part = sim.setup.hole_in_part + [0.03, 0.0, 0.0]
    result = calibrate(sim.measurements, sim.setup)
    (warning,) = [w for w in result.diagnostics.warnings if w.code == "model_mismatch"]
    assert "hole_in_part explains them best" in warning and "hole_in_part_std_m" in warning


@pytest.mark.unit
@pytest.mark.parametrize("converged, sigmas, test_passed, rejected", [
    (False, 0.0, True, True),      # not converged: never trusted
    (True, 7.0, False, True),      # far from the nominal and the residuals do not fit
    (True, 7.0, True, False),      # far, but the data fit: a camera_shift warning, not a rejection
    (True, 5.0, False, False),     # the fit test fails near the nominal: a model_mismatch warning only
])
def test_a_fit_is_rejected_only_when_it_cannot_be_right(converged, sigmas, test_passed, rejected):
    from types import SimpleNamespace

    from camtip.kinds.checks import REJECT_SHIFT_SIGMAS, rejection as _rejection
    from camtip.estimation.consistency import FitTest
    from camtip.result import CameraShift

    assert REJECT_SHIFT_SIGMAS == 6.0  # docs/how-it-works.md
    robust = SimpleNamespace(fit=SimpleNamespace(converged=converged, iterations=100))
    shift = CameraShift(0.01 * sigmas, 0.0, sigmas, 0.0)
    test = FitTest(100.0, 10, 0.5 if test_passed else 1e-9, test_passed)
    assert (_rejection(robust, test, shift) is not None) == rejected
