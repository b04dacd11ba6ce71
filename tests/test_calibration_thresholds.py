"""Every documented threshold of calibrate(), tested on both sides.

Each test builds data just inside and just outside a threshold (a few percent either
side) and expects the verdict. The data are noise-free twins of simulated datasets (the
cell's geometry, true offsets on the slider grid, no localisation noise), so that the
statistic compared with the threshold is known exactly; where the verdict depends on the
estimate (the camera's shift), the estimate's own value is checked to lie on the
intended side first.

The documented values are pinned as well, each with where it is documented, so that a
change of a constant fails here and a change of its use fails the behaviour tests.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg
from scipy import stats

from camtip import calibrate, se3
from camtip.calibration import (DEFAULT_ALPHA, MAX_OUTLIER_SHARE, SHIFT_WARNING_SIGMAS, TOOLTIP_CHECK_PROBABILITY,
                                TOOLTIP_SPREAD_WARNING_M)
from camtip.model import LocalizationNoise, Measurements
from camtip.noise import hole_covariances
from camtip.simulate import Scenario, cell_setup, simulate

pytestmark = pytest.mark.unit

INSIDE, OUTSIDE = 0.97, 1.03
"""Data placed 3 % below / above a threshold."""


def _texts(result) -> list[str]:
    return [str(w) for w in result.diagnostics.warnings]


def _warns(result, fragment: str) -> bool:
    return any(fragment in w for w in _texts(result))


def _twin(sim, eMc_true: np.ndarray | None = None) -> Measurements:
    """Noise-free measurements of ``sim``'s geometry: true offsets, part poses seen by a camera at ``eMc_true``."""
    eMc_true = sim.eMc_true if eMc_true is None else eMc_true
    points_e = se3.transform_points(se3.inverse(sim.oMe), sim.setup.hole_in_part)
    return Measurements(points_e - sim.setup.tooltip_nominal, se3.inverse(sim.oMe @ eMc_true),
                        [("twin", i + 1) for i in range(len(sim.oMe))])


def _jacobians(points_c: np.ndarray) -> np.ndarray:
    """d(inverse(eMc exp(xi)) p_i)/d xi at 0: ``[-I, [q_i]x]`` with ``q_i`` the point in the camera frame."""
    jacobians = np.zeros((len(points_c), 3, 6))
    jacobians[:, :, :3] = -np.eye(3)
    jacobians[:, :, 3:] = se3.skew(points_c)
    return jacobians


def _information(measurements, setup, eMc) -> np.ndarray:
    """Data information on xi (6x6) at ``eMc``, from the setup's noise model."""
    points_c = se3.transform_points(se3.inverse(eMc), setup.tooltip_nominal + measurements.offsets)
    weights = np.linalg.inv(hole_covariances(measurements.cMo, setup.hole_in_part, setup.localization_noise,
                                             setup.offset_resolution_m))
    jacobians = _jacobians(points_c)
    return np.einsum("nji,njk,nkl->il", jacobians, weights, jacobians)


# --- documented values -------------------------------------------------------------------

@pytest.mark.parametrize("value, documented, where", [
    (DEFAULT_ALPHA, 0.005, "README, How it works: false-alarm probability 0.005 per good measurement"),
    (TOOLTIP_CHECK_PROBABILITY, 0.999, "README, The tooltip: warned about beyond its 0.999 quantile"),
    (TOOLTIP_SPREAD_WARNING_M, 0.005, "README, The tooltip: spread more than 5 mm RMS"),
    (MAX_OUTLIER_SHARE, 0.3, "the warning: more than 30% of the measurements were rejected"),
    (SHIFT_WARNING_SIGMAS, 4.0, "calibration.py: further than 4 prior sigmas (p < 0.001)"),
])
def test_the_thresholds_are_the_documented_values(value, documented, where):
    assert value == documented, where


# --- gross errors: leave-one-out chi-square, 3 dof, at DEFAULT_ALPHA ------------------------

def _leave_one_out_unit(measurements, setup, eMc, index, direction) -> float:
    """``u^T S^-1 u`` of measurement ``index`` for a unit hole displacement ``u`` (camera frame),
    ``S = Sigma_i + J_i (H_others + Lambda)^-1 J_i^T``: the contract's leave-one-out statistic."""
    others = measurements.subset(np.delete(np.arange(len(measurements)), index))
    covariance = np.linalg.inv(_information(others, setup, eMc) + setup.prior_information)
    point_c = se3.transform_points(se3.inverse(eMc), setup.tooltip_nominal + measurements.offsets[index])
    jacobian = _jacobians(point_c[None])[0]
    noise = hole_covariances(measurements.cMo[index:index + 1], setup.hole_in_part, setup.localization_noise,
                             setup.offset_resolution_m)[0]
    return float(direction @ np.linalg.solve(noise + jacobian @ covariance @ jacobian.T, direction))


@pytest.mark.parametrize("side", [INSIDE, OUTSIDE])
def test_a_measurement_is_rejected_exactly_beyond_the_gross_error_level(side):
    """One hole of a noise-free dataset is displaced (in the camera frame, along a seeded
    random direction) to put its leave-one-out chi-square 3 % below / above the
    ``1 - DEFAULT_ALPHA`` quantile (12.84): kept / rejected, and only it. A tenfold change
    of alpha moves the quantile to 7.81 or 17.73."""
    rng = np.random.default_rng(41)
    sim = simulate(Scenario(12, 0.06, "box"), rng)
    setup = dataclasses.replace(sim.setup, eMc_nominal=sim.eMc_true)
    measurements, index = _twin(sim), 5
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    threshold = stats.chi2.isf(0.005, 3)
    size = np.sqrt(side * threshold / _leave_one_out_unit(measurements, setup, sim.eMc_true, index, direction))
    measurements.cMo[index, :3, 3] += size * direction
    result = calibrate(measurements, setup)
    assert result.diagnostics.outliers == ([index] if side > 1 else []), (size, result.diagnostics.outliers)
    assert _warns(result, "rejected as gross errors") == (side > 1)


# --- more than MAX_OUTLIER_SHARE rejected; fewer than 3 measurements -------------------------

@pytest.mark.parametrize("gross, warned", [(5, False), (6, True)])
def test_the_rejected_share_is_warned_about_above_thirty_percent(gross, warned):
    """17 noise-free measurements, 5 (29 %) or 6 (35 %) of them 5-6 cm off: all rejected,
    and only the second is more than 30 %."""
    noise_free = cell_setup(localization_noise=None)
    sim = simulate(Scenario(17, 0.06, "box", gross_errors=gross, gross_error_m=(0.05, 0.06)),
                   np.random.default_rng(42), noise_free)
    setup = dataclasses.replace(cell_setup(), eMc_nominal=sim.setup.eMc_nominal)
    result = calibrate(sim.measurements, setup)
    assert result.diagnostics.outliers == sim.outliers.tolist()
    assert _warns(result, "more than 30% of the measurements were rejected") == warned


@pytest.mark.parametrize("count, warned", [(2, True), (3, False)])
def test_too_few_measurements_to_detect_a_gross_error_are_said(count, warned):
    sim = simulate(Scenario(count, 0.06, "box"), np.random.default_rng(43))
    result = calibrate(sim.measurements, sim.setup)
    assert _warns(result, "no gross error can be detected") == warned


# --- the camera's shift from camera_nominal, in prior sigmas -------------------------------

def _shift_sigmas(eMc, setup) -> tuple[float, float]:
    xi = se3.log_se3(se3.inverse(setup.eMc_nominal) @ eMc)
    return (float(np.linalg.norm(xi[:3]) / setup.prior_std_translation_m),
            float(np.linalg.norm(xi[3:]) / setup.prior_std_rotation_rad))


@pytest.mark.parametrize("part", ["translation", "rotation"])
@pytest.mark.parametrize("side", [INSIDE, OUTSIDE])
def test_a_camera_far_from_nominal_is_warned_about_beyond_four_prior_sigmas(part, side):
    """A noise-free dataset whose true camera sits ``s`` prior sigmas from nominal, in
    translation or in rotation; ``s`` is tuned until the *estimate* (pulled slightly
    towards the prior) sits 3 % inside / outside SHIFT_WARNING_SIGMAS."""
    rng = np.random.default_rng(44)
    sim = simulate(Scenario(12, 0.06, "box"), rng)
    setup = sim.setup
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    sigma = setup.prior_std_translation_m if part == "translation" else setup.prior_std_rotation_rad
    target, k = side * 4.0, 0 if part == "translation" else 1
    sigmas = target
    for _ in range(4):  # fixed-point steps: the prior's pull is nearly proportional
        xi = np.zeros(6)
        xi[3 * k:3 * k + 3] = sigmas * sigma * direction
        result = calibrate(_twin(sim, setup.eMc_nominal @ se3.exp_se3(xi)), setup)
        sigmas *= target / _shift_sigmas(result.camera.aMb, setup)[k]
    shift = _shift_sigmas(result.camera.aMb, setup)
    assert abs(shift[k] / 4.0 - side) < 0.005 and shift[1 - k] < 2.0, shift  # the other well inside
    assert _warns(result, "from camera_nominal") == (side > 1)


# --- the offsets' spread beyond which the tooltip is an average ----------------------------

@pytest.mark.parametrize("design, warned", [
    ([[7, 0, 0], [-7, 0, 0], [0, 0, 0], [0, 0, 0]], False),   # RMS sqrt(98 / 4) = 4.95 mm
    ([[7, 1, 1], [-7, -1, -1], [0, 0, 0], [0, 0, 0]], True),  # RMS sqrt(102 / 4) = 5.05 mm
])
def test_spread_offsets_are_warned_about_beyond_five_millimetres_rms(design, warned):
    """Offsets on the 1 mm slider grid with an RMS spread 1 % below / above 5 mm."""
    offsets = np.array(design, dtype=float) * 1e-3
    sim = simulate(Scenario(4, offsets=offsets), np.random.default_rng(45))
    spread = np.sqrt(np.mean(np.sum((sim.measurements.offsets - offsets.mean(axis=0)) ** 2, axis=1)))
    assert abs(spread / 0.005 - (1.01 if warned else 0.99)) < 0.001
    result = calibrate(sim.measurements, sim.setup)
    assert _warns(result, "tooltip_in_end_effector is where the hole sat on average") == warned


# --- undetermined directions: less than a quarter of the prior's information -----------------

def _scaled_noise(setup, scale: float):
    """The setup with every noise term (localisation and slider) scaled by ``scale``: information / scale^2."""
    noise = setup.localization_noise
    return dataclasses.replace(setup, localization_noise=LocalizationNoise(noise.translation_m * scale,
                                                                           noise.rotation_rad * scale),
                               offset_resolution_m=setup.offset_resolution_m * scale)


@pytest.mark.parametrize("side", [INSIDE, OUTSIDE])
def test_a_direction_is_undetermined_below_a_quarter_of_the_prior_information(side):
    """CONTRACT: a direction of xi is unobservable when the data carry less than a quarter
    of the prior's information along it. Six offsets in a plane leave one weak direction
    (data/prior 0.04, the next 0.58); the noise model is scaled so that the weakest ratio,
    computed here from the generalised eigenproblem ``H u = lambda Lambda u``, sits 3 %
    below / above 0.25: one direction reported (that one, one prior sigma long) / none."""
    sim = simulate(Scenario(6, 0.06, "plane"), np.random.default_rng(0))
    base = dataclasses.replace(sim.setup, eMc_nominal=sim.eMc_true)
    measurements = _twin(sim)
    ratios = scipy.linalg.eigh(_information(measurements, base, sim.eMc_true), base.prior_information,
                               eigvals_only=True)
    scale = np.sqrt(ratios[0] / (0.25 * side))
    setup = _scaled_noise(base, scale)
    ratios, vectors = scipy.linalg.eigh(_information(measurements, setup, sim.eMc_true), setup.prior_information)
    assert abs(ratios[0] / 0.25 - side) < 1e-6 and ratios[1] > 0.5, ratios
    result = calibrate(measurements, setup)
    assert len(result.diagnostics.unobservable) == (1 if side < 1 else 0), [str(d.description) for d in result.diagnostics.unobservable]
    if side < 1:
        twist = np.asarray(result.diagnostics.unobservable[0].twist)
        weakest = vectors[:, 0]  # scipy normalises u^T Lambda u = 1
        assert abs(abs(twist @ setup.prior_information @ weakest) - 1.0) < 1e-6
        assert abs(twist @ setup.prior_information @ twist - 1.0) < 1e-6
