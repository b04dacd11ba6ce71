"""The library call behind ``camtip solve``: measurements and setup in, a result out.

>>> import camtip
>>> result = camtip.solve(["examples/measurements.csv"], "examples/setup.yaml")  # doctest: +SKIP
>>> result.eMc          # pose of the camera in the end-effector frame, 4x4, metres
>>> result.covariance   # of xi, eMc_true = eMc @ exp(xi), 6x6, [v, w], m and rad
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import se3
from .errors import EstimationError
from .estimation.camera import Prior
from .estimation.observability import Direction, unobservable_directions
from .estimation.robust import DEFAULT_ALPHA, RobustFit, robust_fit_camera
from .estimation.stats import chi2_quantile
from .estimation.tooltip import TooltipEstimate, estimate_tooltip
from .model import Measurements, Setup
from .noise import hole_covariances, isotropic_covariances, slider_variance

TOOLTIP_CHECK_PROBABILITY = 0.999
"""Above this chi-square quantile, the two tooltip estimates are said to disagree."""
MAX_OUTLIER_SHARE = 0.3


@dataclass
class CalibrationResult:
    """What a calibration found, with its uncertainty and what it could not determine.

    Attributes
    ----------
    eMc : ndarray, shape (4, 4)
        Pose of the camera in the end-effector frame (camera frame ``c`` expressed in ``e``).
    covariance : ndarray, shape (6, 6)
        Covariance of ``xi = [v, w]`` in ``eMc_true = eMc @ exp(xi)`` (camera frame, m, rad).
    tooltip : TooltipEstimate
        The tooltip in the end-effector frame, both estimates and their combination.
    residuals : ndarray, shape (N, 3)
        ``inverse(eMc) @ (e_t + Delta_i) - cMo_i @ o_h`` per measurement in file order,
        camera frame, m.
    mahalanobis2 : ndarray, shape (N,)
        Leave-one-out squared Mahalanobis residual of each measurement.
    outliers : list of int
        Indices of the measurements the estimate did not trust.
    unobservable : list of Direction
    warnings : list of str
    noise_sigma_m : float or None
        The isotropic noise estimated from the residuals when the setup gave none.
    measurements, setup : Measurements, Setup
        The inputs.
    """

    eMc: np.ndarray
    covariance: np.ndarray
    tooltip: TooltipEstimate
    residuals: np.ndarray
    mahalanobis2: np.ndarray
    outliers: list[int]
    unobservable: list[Direction]
    warnings: list[str]
    noise_sigma_m: float | None
    measurements: Measurements
    setup: Setup
    iterations: int = 0
    outlier_threshold: float = 0.0
    data_information: np.ndarray = field(default_factory=lambda: np.zeros((6, 6)))
    prior_information: np.ndarray = field(default_factory=lambda: np.zeros((6, 6)))

    @property
    def std(self) -> np.ndarray:
        """1-sigma of ``xi`` (6,): translation (m) then rotation (rad), camera frame."""
        return np.sqrt(np.diag(self.covariance))

    @property
    def inliers(self) -> np.ndarray:
        """Boolean mask (N,) of the measurements kept."""
        mask = np.ones(len(self.measurements), dtype=bool)
        mask[self.outliers] = False
        return mask

    @property
    def residual_rms_m(self) -> float:
        """RMS norm of the residuals of the measurements kept, m."""
        return float(np.sqrt(np.mean(np.sum(self.residuals[self.inliers] ** 2, axis=1))))

    @property
    def tooltip_in_camera(self) -> np.ndarray:
        """The note's mean of the measured holes, camera frame, m."""
        return self.tooltip.in_camera


def _noise_covariances(measurements: Measurements, setup: Setup) -> np.ndarray:
    return hole_covariances(measurements.cMo, setup.hole_in_part, setup.localization_noise,
                            setup.offset_resolution_m)


def _estimate_isotropic_sigma(measurements, setup, points_e, holes_c, prior, warnings) -> tuple[float, RobustFit]:
    """With no noise model: one isotropic sigma from the residuals, robustly, refined twice."""
    sigma = 0.003
    for _ in range(3):
        fit = robust_fit_camera(points_e, holes_c, isotropic_covariances(len(points_e), sigma),
                                setup.eMc_nominal, prior=prior)
        kept = fit.residuals[fit.inliers]
        dof = max(3 * len(kept) - 6, 1)
        sigma = max(float(np.sqrt(np.sum(kept**2) / dof)), 1e-9)
    fit = robust_fit_camera(points_e, holes_c, isotropic_covariances(len(points_e), sigma),
                            setup.eMc_nominal, prior=prior)
    warnings.append(
        f"the setup gives no localization_noise: one isotropic sigma of {1e3 * sigma:.2f} mm was "
        "estimated from the residuals; give the camera's noise for a weighted, better-founded result")
    return sigma, fit


def calibrate(measurements: Measurements, setup: Setup, *, alpha: float = DEFAULT_ALPHA) -> CalibrationResult:
    """Calibrate the camera pose and the tooltip in the end-effector frame.

    See :func:`_calibrate`; a numerical breakdown (absurd magnitudes that the readers let
    through, or a setup built in code) is reported as an :class:`EstimationError`.
    """
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return _calibrate(measurements, setup, alpha=alpha)
    except np.linalg.LinAlgError as exc:
        raise EstimationError(f"the estimation failed numerically ({exc}): check the units and magnitudes "
                              "of the measurements and of the setup's noise and tolerances") from exc


def _calibrate(measurements: Measurements, setup: Setup, *, alpha: float = DEFAULT_ALPHA) -> CalibrationResult:
    """Calibrate the camera pose and the tooltip in the end-effector frame.

    Parameters
    ----------
    measurements : Measurements
        Offsets ``Delta_i`` (end-effector frame) and part poses ``cMo_i`` (camera frame).
    setup : Setup
        Hole ``o_h`` in the part, nominal tooltip ``e_t``, nominal ``eMc`` with its prior,
        noise model.
    alpha : float
        False-alarm probability per good measurement of the gross-error test.

    Returns
    -------
    CalibrationResult
        ``eMc`` is the pose of the camera in the end-effector frame; every covariance is of
        the right perturbation ``xi = [v, w]`` (m, rad).

    Raises
    ------
    EstimationError
        When there is no measurement.
    """
    count = len(measurements)
    if count == 0:
        raise EstimationError("no measurement to calibrate from")
    warnings = list(setup.warnings) + list(measurements.warnings)
    points_e = setup.tooltip_nominal + measurements.offsets
    holes_c = se3.transform_points(measurements.cMo, setup.hole_in_part)
    prior = Prior(setup.eMc_nominal, setup.prior_information)

    sigma = None
    if setup.localization_noise is None:
        sigma, robust = _estimate_isotropic_sigma(measurements, setup, points_e, holes_c, prior, warnings)
        covariances = isotropic_covariances(count, sigma)
    else:
        covariances = _noise_covariances(measurements, setup)
        robust = robust_fit_camera(points_e, holes_c, covariances, setup.eMc_nominal, prior=prior, alpha=alpha)

    fit = robust.fit
    if not (np.all(np.isfinite(fit.eMc)) and np.all(np.isfinite(fit.covariance))):
        raise EstimationError("the camera fit did not give a finite answer: check the units and magnitudes "
                              "of the measurements and the setup")
    if not fit.converged:
        warnings.append(f"the camera fit stopped at its iteration cap ({fit.iterations}) before converging")
    outliers = [int(i) for i in np.flatnonzero(~robust.inliers)]
    if outliers:
        listed = ", ".join(f"{i} ({measurements.describe(i)}: {1e3 * np.linalg.norm(robust.residuals[i]):.1f} mm)"
                           for i in outliers)
        warnings.append(f"{len(outliers)} of {count} measurements rejected as gross errors "
                        f"(leave-one-out chi-square test at {alpha:g}): {listed}")
    if len(outliers) > MAX_OUTLIER_SHARE * count:
        warnings.append("more than 30% of the measurements were rejected: the noise model is probably "
                        "too optimistic or the setup (hole, nominal camera) is wrong")
    if count < 3:
        warnings.append(f"only {count} measurement(s): no gross error can be detected")

    hole_only = covariances - slider_variance(setup.offset_resolution_m) * np.eye(3) if sigma is None else covariances
    tooltip = estimate_tooltip(fit.eMc, fit.covariance, holes_c, hole_only, measurements.offsets,
                               robust.inliers, setup.tooltip_nominal, setup.offset_resolution_m)
    if tooltip.disagreement2 > chi2_quantile(TOOLTIP_CHECK_PROBABILITY, 3):
        gap = 1e3 * np.linalg.norm(tooltip.from_camera - tooltip.from_offsets)
        warnings.append(f"the tooltip from the camera and from the offsets disagree by {gap:.1f} mm "
                        f"(chi-square {tooltip.disagreement2:.1f}, 3 dof): check hole_in_part and tooltip_nominal")

    unobservable = unobservable_directions(fit.data_information, fit.prior_information, fit.eMc,
                                           points_e[robust.inliers])
    for direction in unobservable:
        warnings.append(direction.description)

    return CalibrationResult(
        eMc=fit.eMc, covariance=fit.covariance, tooltip=tooltip, residuals=robust.residuals,
        mahalanobis2=robust.mahalanobis2, outliers=outliers, unobservable=unobservable,
        warnings=warnings, noise_sigma_m=sigma, measurements=measurements, setup=setup,
        iterations=fit.iterations, outlier_threshold=robust.threshold,
        data_information=fit.data_information, prior_information=fit.prior_information)
