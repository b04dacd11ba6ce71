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
from .model import LocalizationNoise, Measurements, Setup
from .noise import hole_covariances, isotropic_covariances, slider_variance

SHIFT_WARNING_SIGMAS = 4.0
"""A camera further than this many prior sigmas from camera_nominal is warned about (p < 0.001)."""
TOOLTIP_SPREAD_WARNING_M = 0.005
"""Offsets spread more than this (RMS) average several points: the tooltip is then warned about."""
TOOLTIP_CHECK_PROBABILITY = 0.999
"""Above this chi-square quantile, the two tooltip estimates are said to disagree."""
MAX_OUTLIER_SHARE = 0.3
"""Rejecting more than this share of the measurements points at the noise model or the setup."""

DEFAULT_FUSED_LOCALIZATION_NOISE = LocalizationNoise(np.array([0.003, 0.001, 0.001]), 0.0035)
"""The fused estimate needs a noise model; without one in the setup, the UR10e cell's RGB-D figures."""


@dataclass
class PartInBase:
    """The part pose in the robot base found by the fused estimate.

    Attributes
    ----------
    bMo : ndarray, shape (4, 4)
        Pose of the part frame ``o`` in the robot base ``b`` (tf's origin), m.
    covariance : ndarray, shape (6, 6)
        Of ``eta = [v, w]`` in ``bMo_true = bMo @ exp(eta)`` (part frame, m, rad).
    cross_covariance : ndarray, shape (6, 6)
        ``E[xi eta^T]`` with the camera's ``xi``.
    """

    bMo: np.ndarray
    covariance: np.ndarray
    cross_covariance: np.ndarray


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
    part_in_base : PartInBase or None
        With robot poses (``measurements.bMe``): the part in the robot base.
    outlier_dof : int
        Degrees of freedom of the gross-error test (3 for holes, 9 with robot poses).
    fused_residuals : ndarray, shape (N, 9), or None
        With robot poses: ``[log(inverse(bMo) bMe_i eMc cMo_i), bMe_i p_i - bMo o_h]``.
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
    part_in_base: PartInBase | None = None
    outlier_dof: int = 3
    fused_residuals: np.ndarray | None = None
    iterations: int = 0
    outlier_threshold: float = 0.0
    data_information: np.ndarray = field(default_factory=lambda: np.zeros((6, 6)))
    prior_information: np.ndarray = field(default_factory=lambda: np.zeros((6, 6)))
    cross_validation: object | None = None
    """:class:`camtip.validation.CrossValidation` when leave-one-out was asked for."""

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
        """The mean of the measured holes, camera frame, m."""
        return self.tooltip.in_camera


@dataclass
class CameraShift:
    """How far the estimate moved from ``camera_nominal``: norms, and in prior sigmas."""

    translation_m: float
    rotation_rad: float
    translation_sigmas: float
    rotation_sigmas: float


def camera_shift(eMc: np.ndarray, setup: Setup) -> CameraShift:
    """The shift ``log(inverse(eMc_nominal) @ eMc)`` of the estimate, m and rad."""
    xi = se3.log_se3(se3.inverse(setup.eMc_nominal) @ eMc)
    translation, rotation = float(np.linalg.norm(xi[:3])), float(np.linalg.norm(xi[3:]))
    return CameraShift(translation, rotation, translation / setup.prior_std_translation_m,
                       rotation / setup.prior_std_rotation_rad)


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

    See :func:`_calibrate` (with robot poses, the fused estimate); a numerical breakdown (absurd magnitudes that the readers let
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

    With robot poses in the measurements (``measurements.bMe``) this is the fused
    estimate, :func:`calibrate_fused`.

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
    if measurements.bMe is not None:
        return calibrate_fused(measurements, setup, alpha=alpha)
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
    warnings += _gross_error_warnings(measurements, outliers, robust.residuals, alpha, 3)

    hole_only = covariances - slider_variance(setup.offset_resolution_m) * np.eye(3) if sigma is None else covariances
    tooltip = estimate_tooltip(fit.eMc, fit.covariance, holes_c, hole_only, measurements.offsets,
                               robust.inliers, setup.tooltip_nominal, setup.offset_resolution_m)
    warnings += _tooltip_warnings(tooltip, measurements.offsets)

    shift = camera_shift(fit.eMc, setup)
    if max(shift.translation_sigmas, shift.rotation_sigmas) > SHIFT_WARNING_SIGMAS:
        warnings.append(
            f"the camera moved {1e3 * shift.translation_m:.1f} mm and {np.rad2deg(shift.rotation_rad):.2f} deg "
            f"from camera_nominal, {max(shift.translation_sigmas, shift.rotation_sigmas):.1f} times the "
            "mounting tolerance (prior_std): check camera_nominal, tooltip_nominal and hole_in_part")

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


def _tooltip_warnings(tooltip: TooltipEstimate, offsets: np.ndarray) -> list[str]:
    """The two tooltip estimates disagree, or the offsets are too spread for a tooltip."""
    warnings = []
    if tooltip.disagreement2 > chi2_quantile(TOOLTIP_CHECK_PROBABILITY, 3):
        gap = 1e3 * np.linalg.norm(tooltip.from_camera - tooltip.from_offsets)
        warnings.append(f"the tooltip from the camera and from the offsets disagree by {gap:.1f} mm "
                        f"(chi-square {tooltip.disagreement2:.1f}, 3 dof): check hole_in_part and tooltip_nominal")
    spread = float(np.sqrt(np.mean(np.sum((offsets - offsets.mean(axis=0)) ** 2, axis=1))))
    if spread > TOOLTIP_SPREAD_WARNING_M:
        warnings.append(
            f"the offsets spread over {1e3 * spread:.1f} mm RMS: tooltip_in_end_effector is where the hole sat "
            "on average, the tooltip itself only if the tooltip was in the hole at that average; calibrate "
            "the tooltip from measurements in one hole (nearly equal offsets) before writing it into a model")
    return warnings


def _gross_error_warnings(measurements, outliers, residuals, alpha, dof) -> list[str]:
    count, warnings = len(measurements), []
    if outliers:
        listed = ", ".join(f"{i} ({measurements.describe(i)}: {1e3 * np.linalg.norm(residuals[i]):.1f} mm)"
                           for i in outliers)
        warnings.append(f"{len(outliers)} of {count} measurements rejected as gross errors "
                        f"(leave-one-out chi-square test, {dof} dof, at {alpha:g}): {listed}")
    if len(outliers) > MAX_OUTLIER_SHARE * count:
        warnings.append("more than 30% of the measurements were rejected: the noise model is probably "
                        "too optimistic or the setup (hole, nominal camera) is wrong")
    if count < 3:
        warnings.append(f"only {count} measurement(s): no gross error can be detected")
    return warnings


def _fused_description(direction, used: int) -> str:
    """What a technician reads about a direction the fused data leave to the prior."""
    fmt = lambda a: "(" + ", ".join(f"{x:+.4f}" for x in a) + ")"  # noqa: E731
    if direction.kind == "translation":
        what = f"translation of the camera along {fmt(direction.axis_direction_e)}"
    else:
        what = (f"rotation of the camera about the axis through {fmt(direction.axis_point_e)} m "
                f"along {fmt(direction.axis_direction_e)}")
    return (f"{what} in the end-effector frame is not determined (the data carry "
            f"{direction.information_ratio:.0%} of the prior's information along it): with robot poses "
            f"each orientation fixes the part pose and the camera together; {used} measurement(s) are not "
            "enough along it — take at least 3 orientations tilted about different axes")


def calibrate_fused(measurements: Measurements, setup: Setup, *, alpha: float = DEFAULT_ALPHA) -> CalibrationResult:
    """The fused estimate: camera pose, part pose in the base, tooltip, from the robot poses too.

    Uses ``measurements.bMe`` (end effector in the robot base), the full part poses
    ``cMo_i`` and the holes; see :mod:`camtip.estimation.fused`.

    Returns
    -------
    CalibrationResult
        As :func:`calibrate`, with ``part_in_base`` and ``fused_residuals``; ``residuals``
        are still the hole residuals in the camera frame (the result JSON's ``residuals_m``, docs/formats.md).
    """
    from .estimation.fused import FusedData, FusedNoise, robust_fit_fused

    warnings = list(setup.warnings) + list(measurements.warnings)
    noise = setup.localization_noise
    if noise is None:
        noise = DEFAULT_FUSED_LOCALIZATION_NOISE
        warnings.append("the setup gives no localization_noise: the fused estimate uses 3, 1, 1 mm and "
                        "0.0035 rad (RGB-D figures); give the camera's noise for a better-founded result")
    points_e = setup.tooltip_nominal + measurements.offsets
    data = FusedData(measurements.bMe, measurements.cMo, points_e, setup.hole_in_part)
    prior = Prior(setup.eMc_nominal, setup.prior_information)
    robust = robust_fit_fused(data, FusedNoise(noise, setup.robot_pose_noise, setup.offset_resolution_m),
                              prior, alpha=alpha)
    fit = robust.fit
    if not fit.converged:
        warnings.append(f"the fused fit stopped at its iteration cap ({fit.iterations}) before converging")
    outliers = [int(i) for i in np.flatnonzero(~robust.inliers)]
    holes_c = se3.transform_points(measurements.cMo, setup.hole_in_part)
    hole_residuals = se3.transform_points(se3.inverse(fit.eMc), points_e) - holes_c
    warnings += _gross_error_warnings(measurements, outliers, hole_residuals, alpha, 9)
    median = float(np.median(robust.mahalanobis2))
    if median > robust.threshold:
        warnings.append(
            f"most measurements disagree with the noise model (median chi-square {median:.0f}, 9 dof, test "
            f"at {robust.threshold:.1f}): are the robot poses the end effector in the robot base (oMe), "
            "in the model's joint order? Check also hole_in_part, camera_nominal and the noise")

    hole_only = hole_covariances(measurements.cMo, setup.hole_in_part, noise, setup.offset_resolution_m) \
        - slider_variance(setup.offset_resolution_m) * np.eye(3)
    covariance = fit.covariance
    tooltip = estimate_tooltip(fit.eMc, covariance, holes_c, hole_only, measurements.offsets,
                               robust.inliers, setup.tooltip_nominal, setup.offset_resolution_m)
    warnings += _tooltip_warnings(tooltip, measurements.offsets)
    data_information = fit.camera_data_information
    unobservable = unobservable_directions(data_information, fit.prior_information, fit.eMc,
                                           points_e[robust.inliers])
    for direction in unobservable:
        direction.description = _fused_description(direction, int(robust.inliers.sum()))
    warnings += [d.description for d in unobservable]
    full = fit.full_covariance
    return CalibrationResult(
        eMc=fit.eMc, covariance=covariance, tooltip=tooltip, residuals=hole_residuals,
        mahalanobis2=robust.mahalanobis2, outliers=outliers, unobservable=unobservable,
        warnings=warnings, noise_sigma_m=None, measurements=measurements, setup=setup,
        iterations=fit.iterations, outlier_threshold=robust.threshold,
        data_information=data_information, prior_information=fit.prior_information,
        part_in_base=PartInBase(fit.bMo, full[6:, 6:], full[:6, 6:]), outlier_dof=9,
        fused_residuals=robust.residuals)
