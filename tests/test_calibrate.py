"""calibrate(): the noise model, the tooltip's two estimates, the warnings."""

import numpy as np
import pytest

from camtip import calibrate
from camtip.model import LocalizationNoise
from camtip.simulate import Scenario, cell_setup, simulate

pytestmark = pytest.mark.unit


def test_without_a_noise_model_one_sigma_is_estimated_and_said(rng):
    """Isotropic noise of 2 mm, no rotation noise: the estimate is within 25% (36 residual dof)."""
    setup = cell_setup(localization_noise=LocalizationNoise(np.full(3, 0.002), 0.0))
    sim = simulate(Scenario(16, 0.06, "box"), rng, setup)
    sim.setup.localization_noise = None
    result = calibrate(sim.measurements, sim.setup)
    expected = np.sqrt(0.002**2 + 1e-6 / 12)
    assert abs(result.isotropic_sigma_m - expected) < 0.25 * expected, result.isotropic_sigma_m
    assert any("no localization_noise" in w and "estimated" in w for w in result.diagnostics.warnings)


def test_tooltip_combination_is_the_weighted_mean(rng):
    sim = simulate(Scenario(12, 0.06, "box"), rng)
    tooltip = calibrate(sim.measurements, sim.setup).tooltip
    w1, w2 = np.linalg.inv(tooltip.from_camera_covariance), np.linalg.inv(tooltip.from_offsets_covariance)
    np.testing.assert_allclose(tooltip.in_end_effector,
                               np.linalg.solve(w1 + w2, w1 @ tooltip.from_camera + w2 @ tooltip.from_offsets))
    np.testing.assert_allclose(tooltip.from_offsets, sim.setup.tooltip_nominal + sim.measurements.offsets.mean(axis=0))
    # the offsets' estimate carries the slider's step^2 / 12 / N per axis
    np.testing.assert_allclose(np.diag(tooltip.from_offsets_covariance), 1e-6 / 12 / 12)


@pytest.mark.statistical
def test_the_tooltip_check_does_not_cry_wolf(rng):
    """Good data: the two tooltip estimates agree (chi-square under its 0.999 quantile, 16.3)
    in each of 30 datasets. They share the camera fit, so their difference is smaller than
    the independent-errors covariance says: the check is conservative by construction."""
    for _ in range(30):
        sim = simulate(Scenario(12, 0.06, "box"), rng)
        result = calibrate(sim.measurements, sim.setup)
        assert result.tooltip.disagreement2 < 16.27
        assert not any("tooltip from the camera" in w for w in result.diagnostics.warnings)


def test_a_slip_of_the_nominal_tooltip_is_warned_about(rng):
    """A 5 cm slip of e_t moves the camera by 5 prior sigmas: warned (threshold 4 sigmas)."""
    sim = simulate(Scenario(12, 0.06, "box"), rng)
    assert not any("from camera_nominal" in w for w in calibrate(sim.measurements, sim.setup).diagnostics.warnings)
    sim.setup.tooltip_nominal = sim.setup.tooltip_nominal + [0.0, 0.0, 0.05]
    result = calibrate(sim.measurements, sim.setup)
    assert any("from camera_nominal" in w and "check camera_nominal, tooltip_nominal" in w for w in result.diagnostics.warnings)


def test_outliers_are_listed_with_their_source_line(rng):
    sim = simulate(Scenario(12, 0.06, "box", gross_errors=2, gross_error_m=(0.05, 0.06)), rng)
    result = calibrate(sim.measurements, sim.setup)
    assert set(sim.outliers.tolist()) <= set(result.diagnostics.outliers)
    warning = next(w for w in result.diagnostics.warnings if "rejected as gross errors" in w)
    for index in sim.outliers:
        assert f"simulated, line {index + 1}" in warning
    assert not result.inliers[sim.outliers].any()
    # the rejected residuals are still reported, against the final estimate
    assert np.all(np.linalg.norm(result.diagnostics.residuals["hole_in_camera"][sim.outliers], axis=1) > 0.03)


def test_same_input_same_answer(rng):
    sim = simulate(Scenario(12, 0.06, "box", gross_errors=1), rng)
    first, second = calibrate(sim.measurements, sim.setup), calibrate(sim.measurements, sim.setup)
    np.testing.assert_array_equal(first.camera.aMb, second.camera.aMb)
    assert first.diagnostics.outliers == second.diagnostics.outliers


def test_spread_offsets_warn_that_the_tooltip_is_an_average(rng):
    spread = calibrate(*_data(simulate(Scenario(12, 0.06, "box"), rng)))
    one_hole = calibrate(*_data(simulate(Scenario(4, 0.015, "same"), rng)))
    assert any("where the hole sat on average" in w for w in spread.diagnostics.warnings)
    assert not any("where the hole sat on average" in w for w in one_hole.diagnostics.warnings)


def _data(sim):
    return sim.measurements, sim.setup
