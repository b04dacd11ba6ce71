"""The noise model is used: a tolerance that the weighted estimate meets and an unweighted one fails.

A plausible wrong estimator is the same MAP fit with isotropic weights (the same
prior, the same gross-error machinery, the noise's RMS per axis as the sigma). With the
cell's noise the two differ by about 10 % (README's table), within the statistical
tolerance of tests/test_estimation_statistics.py; with a strongly anisotropic
localisation noise they separate clearly, and that is the scenario here.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from camtip import calibrate, se3
from evaluation import bayesian_bound
from camtip.model import LocalizationNoise
from camtip.simulate import Scenario, cell_setup, simulate

pytestmark = pytest.mark.statistical

TRIALS = 30
DEPTH_NOISE = LocalizationNoise(np.array([0.005, 0.001, 0.001]), 0.0)
"""5 mm along the depth axis (x of ref_camera_link), 1 mm across: the RGB-D's depth noise
at the top of its published 2-5 mm range, no rotation noise."""
TOLERANCE = 1.3
"""Largest RMS error over the Bayesian bound accepted, for rotation and for translation."""


def _squared_errors(eMc, truth) -> tuple[float, float]:
    rotation = se3.rotation_angle(eMc[:3, :3].T @ truth[:3, :3])
    return float(rotation**2), float(np.sum((eMc[:3, 3] - truth[:3, 3]) ** 2))


def test_the_weighted_estimate_meets_a_tolerance_that_isotropic_weights_fail():
    """30 seeded trials of 12 offsets +-60 mm, both estimators on the same data, RMS error
    of rotation and translation over the RMS Bayesian bound (bench/evaluation.py).

    Measured (seeds 0-19, 30 trials each), rotation / translation: weighted
    1.00 / 1.01 (sd 0.07 / 0.08, worst 1.23 / 1.26); isotropic weights 1.83 / 1.82
    (sd 0.15 / 0.16, best 1.59 / 1.54). The sd agree with theory: a 3-dof squared error
    has a relative spread sqrt(2/3), its RMS over 30 trials a relative standard error of
    sqrt(2/3) / (2 sqrt(30)) = 0.075. The tolerance 1.3 lies 3.6 of the weighted
    estimate's standard deviations above it and 3.3 of the isotropic one's below it.
    """
    rng = np.random.default_rng(61)
    isotropic = LocalizationNoise(np.full(3, np.sqrt(np.mean(DEPTH_NOISE.translation_m**2))), 0.0)
    weighted, unweighted, bound = [], [], []
    for _ in range(TRIALS):
        sim = simulate(Scenario(12, 0.06, "box"), rng, cell_setup(localization_noise=DEPTH_NOISE))
        weighted.append(_squared_errors(calibrate(sim.measurements, sim.setup).camera.aMb, sim.eMc_true))
        plain = dataclasses.replace(sim.setup, localization_noise=isotropic)
        unweighted.append(_squared_errors(calibrate(sim.measurements, plain).camera.aMb, sim.eMc_true))
        covariance = bayesian_bound(sim)
        bound.append((np.trace(covariance[3:, 3:]), np.trace(covariance[:3, :3])))
    weighted_ratio = np.sqrt(np.mean(weighted, axis=0) / np.mean(bound, axis=0))
    unweighted_ratio = np.sqrt(np.mean(unweighted, axis=0) / np.mean(bound, axis=0))
    assert np.all(weighted_ratio < TOLERANCE), weighted_ratio
    assert np.all(unweighted_ratio > TOLERANCE), unweighted_ratio  # the tolerance tells them apart


@pytest.mark.unit
def test_the_hole_covariance_is_the_camera_terms_plus_the_slider_term():
    """A hole 0.1 m along the camera axis: rotation noise spreads it across that axis only."""
    from camtip.noise import hole_covariances, localization_covariances

    cMo = se3.make_pose(np.eye(3), np.array([0.0, 0.0, 0.4]))[None]
    noise = LocalizationNoise(np.array([1e-3, 2e-3, 3e-3]), 0.01)
    camera = localization_covariances(cMo, np.array([0.0, 0.0, 0.1]), noise)
    expected = np.diag([1e-6 + (0.01 * 0.1) ** 2, 4e-6 + (0.01 * 0.1) ** 2, 9e-6])
    np.testing.assert_allclose(camera[0], expected, rtol=1e-12)
    with_slider = hole_covariances(cMo, np.array([0.0, 0.0, 0.1]), noise, 0.002)
    np.testing.assert_allclose(with_slider - camera, [0.002**2 / 12 * np.eye(3)], rtol=1e-9, atol=1e-18)
