"""Accuracy at the tooltip, in millimetres: held-out check lines and leave-one-out.

Library layer above :mod:`camtip.calibration` (no file access):

- :func:`verify_measurements`: lines of the widget taken after a calibration, each
  predicted from the camera's view of the hole and compared with the offset the operator
  recorded (the touch test, made a number), with the miss the calibration expected;
- :func:`cross_validate`: each measurement of a calibration predicted by a calibration
  without it (an explicit refit with :func:`camtip.calibration.calibrate`, gross-error
  rejection included), the honest accuracy figure without extra data.

The math and the treatment of the slider resolution are in :mod:`camtip.estimation.verify`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import se3
from .errors import InputError
from .estimation.stats import chi2_cdf
from .estimation.verify import (DEFAULT_LEVEL, ChiSquareVerdict, chi_square_verdict, miss_covariances,
                                normalised_squares, predicted_offsets)
from .model import Measurements, Setup
from .noise import hole_covariances, isotropic_covariances


@dataclass
class Verification:
    """The check lines, their misses and the verdict.

    Attributes
    ----------
    sources : list of (str, int)
        File and 1-based line of each check.
    predicted, recorded, misses : ndarray, shape (K, 3)
        Predicted offset ``eMc @ cMo_k @ o_h - e_t``, recorded offset and their
        difference (predicted minus recorded), end-effector frame, m.
    covariances : ndarray, shape (K, 3, 3)
        Covariance of each miss that the calibration expects, end-effector frame, m^2.
    verdict : ChiSquareVerdict
    noise_model : str
        Where the localisation noise came from (the setup, or the result's estimated sigma).
    warnings : list of str
    """

    sources: list[tuple[str, int]]
    predicted: np.ndarray
    recorded: np.ndarray
    misses: np.ndarray
    covariances: np.ndarray
    verdict: ChiSquareVerdict
    noise_model: str
    warnings: list[str] = field(default_factory=list)

    @property
    def consistent(self) -> bool:
        """The overall test: the sum of the per-line statistics within chi-square(3K) at the level."""
        return self.verdict.overall_consistent

    @property
    def failing_lines(self) -> list[tuple[str, int]]:
        """Sources of the lines beyond their own chi-square(3) threshold."""
        return [s for s, ok in zip(self.sources, self.verdict.consistent) if not ok]

    @property
    def rms_miss_m(self) -> float:
        """RMS norm of the misses, m."""
        return float(np.sqrt(np.mean(np.sum(self.misses**2, axis=1))))

    @property
    def expected_rms_miss_m(self) -> float:
        """RMS norm the calibration expects: ``sqrt(mean(trace(S_k)))``, m."""
        return float(np.sqrt(np.mean(np.trace(self.covariances, axis1=1, axis2=2))))


@dataclass
class CrossValidation:
    """Leave-one-out predictions of every measurement of a calibration.

    Attributes
    ----------
    misses : ndarray, shape (N, 3)
        Offset predicted by the calibration without measurement ``i`` minus the offset
        recorded, end-effector frame, m; every measurement, outliers included.
    covariances : ndarray, shape (N, 3, 3)
        Expected covariance of each miss (the fold's calibration covariance and noise), m^2.
    normalised : ndarray, shape (N,)
        ``miss_i^T S_i^-1 miss_i``: chi-square with 3 dof for a good measurement.
    inliers : ndarray of bool, shape (N,)
        The measurements the full calibration kept; only they enter the RMS and the mean.
    outlier_threshold : float
        The chi-square (3 dof) above which the calibration rejected a measurement; 0 if none.
    """

    misses: np.ndarray
    covariances: np.ndarray
    normalised: np.ndarray
    inliers: np.ndarray
    outlier_threshold: float = 0.0

    @property
    def rms_miss_m(self) -> float:
        """RMS norm of the leave-one-out misses of the inliers, m."""
        kept = self.misses[self.inliers]
        return float(np.sqrt(np.mean(np.sum(kept**2, axis=1)))) if len(kept) else float("nan")

    @property
    def mean_normalised(self) -> float:
        """Mean of ``normalised`` over the inliers (3 expected)."""
        return float(np.mean(self.normalised[self.inliers])) if self.inliers.any() else float("nan")

    @property
    def expected_mean_normalised(self) -> float:
        """What :attr:`mean_normalised` should be: 3, less the tail the outlier test cut off.

        The calibration keeps a measurement when its leave-one-out statistic (the same one,
        to first order) is below the threshold ``q``; the mean of a chi-square(3) truncated
        there is ``3 F_5(q) / F_3(q)`` (about 2.89 at the 0.99 quantile).
        """
        q = self.outlier_threshold
        return 3.0 * chi2_cdf(q, 5) / chi2_cdf(q, 3) if q > 0 else 3.0

    @property
    def expected_rms_miss_m(self) -> float:
        """``sqrt(mean(trace(S_i)))`` over the inliers, m."""
        kept = self.covariances[self.inliers]
        return float(np.sqrt(np.mean(np.trace(kept, axis1=1, axis2=2)))) if len(kept) else float("nan")


def hole_noise(cMo: np.ndarray, setup: Setup, noise_sigma_m: float | None) -> tuple[np.ndarray, str]:
    """Covariance (K, 3, 3) of each measured hole with the slider term, camera frame, m^2.

    The setup's ``localization_noise`` when it has one (plus ``step^2/12`` per axis), else
    the isotropic ``noise_sigma_m`` that the calibration estimated (which already covers the
    slider). Returns the covariances and a description of the model used.

    Raises
    ------
    InputError
        When neither is available.
    """
    if setup.localization_noise is not None:
        covariances = hole_covariances(cMo, setup.hole_in_part, setup.localization_noise,
                                       setup.offset_resolution_m)
        return covariances, "the setup's localization_noise and offset_resolution_m"
    if noise_sigma_m is None or not np.isfinite(noise_sigma_m) or noise_sigma_m <= 0:
        raise InputError("no noise model to predict the miss with", path=setup.path,
                         expected="localization_noise in the setup, or noise_sigma_m in the result",
                         found="neither")
    return (isotropic_covariances(len(cMo), noise_sigma_m),
            f"the isotropic sigma {1e3 * noise_sigma_m:.3f} mm estimated by the calibration")


def verify_measurements(checks: Measurements, setup: Setup, calibration, *,
                        level: float = DEFAULT_LEVEL) -> Verification:
    """Predict each check line from the calibration and test the misses.

    Parameters
    ----------
    checks : Measurements
        Lines taken after the calibration (offsets in the end-effector frame, ``cMo``).
    setup : Setup
        ``o_h``, ``e_t``, noise model and slider step.
    calibration : camtip.result.Calibration
        A :class:`CalibrationResult` or a :class:`camtip.io.result_reader.StoredCalibration`:
        ``camera`` (``aMb`` = eMc, 4x4, and ``covariance`` of ``xi``, 6x6) and
        ``isotropic_sigma_m`` (float or None).
    level : float
        Chi-square quantile of the tests.

    Returns
    -------
    Verification
    """
    holes_c = se3.transform_points(checks.cMo, setup.hole_in_part)
    noise_c, noise_model = hole_noise(checks.cMo, setup, calibration.isotropic_sigma_m)
    warnings = list(checks.warnings)
    if setup.localization_noise is not None and calibration.isotropic_sigma_m is not None:
        warnings.append("the calibration estimated an isotropic noise but this setup gives localization_noise: "
                        "the misses are judged with the setup's noise model")
    predicted = predicted_offsets(calibration.camera.aMb, holes_c, setup.tooltip_nominal)
    misses = predicted - checks.offsets
    covariances = miss_covariances(calibration.camera.aMb, calibration.camera.covariance, holes_c, noise_c)
    verdict = chi_square_verdict(normalised_squares(misses, covariances), level)
    sources = list(checks.sources) or [("", i + 1) for i in range(len(checks))]
    return Verification(sources, predicted, checks.offsets.copy(), misses, covariances, verdict,
                        noise_model, warnings)


def cross_validate(result, calibrate_function=None) -> CrossValidation:
    """Leave-one-out: each measurement predicted by a calibration on all the others.

    Parameters
    ----------
    result : CalibrationResult
        The calibration on every measurement (its ``measurements``, ``setup`` and
        ``outliers`` are used).
    calibrate_function : callable, optional
        ``f(measurements, setup) -> CalibrationResult``; :func:`camtip.calibration.calibrate`
        by default.

    Returns
    -------
    CrossValidation
        Every measurement is predicted, outliers too; the RMS and the mean normalised miss
        count only the measurements the full calibration kept. Each fold runs the whole
        calibration, gross-error rejection included, so an outlier among the others is
        rejected there as it was in the full calibration.

    Raises
    ------
    InputError
        With fewer than 2 measurements.
    """
    if calibrate_function is None:
        from .calibration import calibrate as calibrate_function
    measurements, setup = result.measurements, result.setup
    count = len(measurements)
    if count < 2:
        raise InputError("leave-one-out needs at least 2 measurements", found=str(count))
    misses, covariances = np.empty((count, 3)), np.empty((count, 3, 3))
    for index in range(count):
        fold = calibrate_function(measurements.subset(np.delete(np.arange(count), index)), setup)
        check = verify_measurements(measurements.subset([index]), setup, fold)
        misses[index], covariances[index] = check.misses[0], check.covariances[0]
    return CrossValidation(misses, covariances, normalised_squares(misses, covariances), result.inliers.copy(),
                           float(result.diagnostics.outlier_threshold))
