"""The one calibration entry: measurements and setup in, a :class:`CalibrationResult` out.

>>> from camtip.api import solve
>>> result = solve(["examples/ur10e/measurements.csv"], "examples/ur10e/setup.yaml")  # doctest: +SKIP
>>> result.camera.aMb         # eMc: the camera in the end-effector frame, 4x4, metres
>>> result.camera.covariance  # of xi, eMc_true = eMc @ exp(xi), 6x6, [v, w], m and rad

:func:`calibrate` picks the measurement model from the data, and every model runs over the
one robust solver of :mod:`camtip.estimation.solver`:

- offsets and part poses only: the holes in the camera frame (:mod:`camtip.estimation.points`);
- with robot poses ``bMe_i``: the fused estimate, part pose and hole rows
  (:mod:`camtip.estimation.fused`);
- robot and target poses without offsets (chessboard data): hand-eye, the part-pose rows alone.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from . import se3
from .errors import EstimationError
from .estimation.consistency import FitTest, score_test, whole_fit_test
from .estimation.observability import (describe_direction, format_vector, undetermined_point_axes,
                                       unobservable_directions)
from .estimation.points import HoleInCamera
from .estimation.solver import (DEFAULT_ALPHA, NoiseEstimate, Prior, RobustFit, gauss_newton, mahalanobis2,
                                robust_solve, robust_solve_estimating_noise)
from .estimation.stats import chi2_quantile, chi2_survival
from .estimation.tooltip import TooltipEstimate, estimate_tooltip
from .estimation.unknowns import (CAMERA, CAMERA_IN_BASE, HOLE, SETUP_POINTS, TARGET, TARGET_ON_END_EFFECTOR, TOOLTIP,
                                  SetupPoints)
from .model import (DEFAULT_LOCALIZATION_NOISE, DEFAULT_PRIOR_ROTATION_RAD, DEFAULT_PRIOR_TRANSLATION_M,
                    DEFAULT_REPEATABILITY_ROTATION_RAD, DEFAULT_REPEATABILITY_TRANSLATION_M, DEFAULT_TARGET_NOISE,
                    Measurements, RobotPoseNoise, Setup)
from .noise import hole_covariances, isotropic_covariances, localization_covariances
from .result import (CalibrationResult, CalibrationWarning, CameraShift, Diagnostics, PointEstimate, PoseEstimate,
                     as_warnings, camera_shift)

if TYPE_CHECKING:  # the robot-pose blocks are imported where they are used: not on the points path
    from .estimation.fused import FusedNoise

__all__ = ["calibrate", "CalibrationResult", "camera_shift", "CameraShift"]

SHIFT_WARNING_SIGMAS = 4.0
"""A camera further than this many prior sigmas from camera_nominal is warned about (p < 0.001)."""
REJECT_SHIFT_SIGMAS = 6.0
"""A camera further than this many prior sigmas from camera_nominal, with the whole-fit test
failing, cannot be right: NOT DETERMINED, exit 3, nothing written to the robot model. A right
answer lies that far out with probability below 1e-8 per axis; with residuals the noise model
cannot explain too, the fit has found some other minimum (wrong robot poses, wrong setup)."""
TOOLTIP_SPREAD_WARNING_M = 0.005
"""Offsets spread more than this (RMS) average several points: the tooltip is then warned about."""
TOOLTIP_CHECK_PROBABILITY = 0.999
"""Above this chi-square quantile, the two tooltip estimates are said to disagree."""
MAX_OUTLIER_SHARE = 0.3
"""Rejecting more than this share of the measurements points at the noise model or the setup."""
CAMERA_UNCERTAIN_DEG = 1.0
"""A hand-eye camera rotation more uncertain than this (1 sigma, worst axis) is warned about."""
FEW_POSES_FOR_NOISE = 20
"""Below this many poses the noise_estimated warning says the robot's share is poorly separated from the board's
and the ± widened to cover it: on bench/handeye.py's held-out generator (robot error 4 x the default) the mean
NEES was 25 at 5 poses, 14 at 10, 7.9 at 20 before the widening (docs/accuracy.md for after)."""
ISOTROPIC_START_M = 0.003
"""Start of the isotropic noise estimated when the setup gives no localization_noise (an RGB-D depth sigma)."""
IMPLAUSIBLE_NOISE_FACTOR = 20.0
"""With the noise estimated, a sigma this many times its starting value (60 mm isotropic, 10 mm of
robot pose) fails the whole-fit test: no camera or robot of such a cell is that noisy."""
SCORE_TEST_P = 1e-3
"""A setup point explains a failed whole-fit test when its score test has a p-value below this."""


def calibrate(measurements: Measurements, setup: Setup | None, *, alpha: float = DEFAULT_ALPHA,
              configuration: str = "eye_in_hand") -> CalibrationResult:
    """Calibrate the camera pose in the end-effector frame (and the tooltip, given offsets).

    Parameters
    ----------
    measurements : Measurements
        Offsets ``Delta_i`` (end-effector frame) and part poses ``cMo_i`` (camera frame); with
        robot poses ``bMe_i`` (end effector in the robot base) the fused estimate; with robot
        poses and no offsets (``offsets is None``), hand-eye.
    setup : Setup or None
        Hole ``o_h`` in the part, nominal tooltip ``e_t``, nominal ``eMc`` with its prior,
        noise model. Hand-eye only may go without (no prior, the noise estimated).
    alpha : float
        False-alarm probability per good measurement of the gross-error test.
    configuration : str
        Robot and target poses without offsets only: ``"eye_in_hand"`` (the camera on the end
        effector, unknowns ``eMc`` and ``bMo``) or ``"eye_to_hand"`` (the camera fixed in the
        cell, the board on the end effector: unknowns ``bMc`` and ``eMo``; the result's
        ``camera`` is then ``bMc``, parent ``"base"``, and its ``target`` ``eMo``).

    Returns
    -------
    CalibrationResult
        ``eMc`` is the pose of the camera in the end-effector frame; every covariance is of
        the right perturbation ``xi = [v, w]`` (m, rad).

    Raises
    ------
    EstimationError
        When there is no measurement, or the estimation breaks down numerically (absurd
        magnitudes that the readers let through, or a setup built in code).
    """
    if len(measurements) == 0:
        raise EstimationError("no measurement to calibrate from")
    if configuration not in CONFIGURATIONS:
        raise ValueError(f"expected configuration among {sorted(CONFIGURATIONS)}, got {configuration!r}")
    if configuration != "eye_in_hand" and measurements.offsets is not None:
        raise EstimationError(f"the {configuration} configuration takes robot and board poses only, no offsets")
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            if measurements.offsets is None:
                return _calibrate_hand_eye(measurements, setup, alpha, CONFIGURATIONS[configuration])
            if measurements.bMe is not None:
                return _calibrate_fused(measurements, setup, alpha)
            return _calibrate_points(measurements, setup, alpha)
    except np.linalg.LinAlgError as exc:
        raise EstimationError(f"the estimation failed numerically ({exc}): check the units and magnitudes "
                              "of the measurements and of the setup's noise and tolerances") from exc


def _input_warnings(measurements: Measurements, setup: Setup | None) -> list[CalibrationWarning]:
    return as_warnings("setup", setup.warnings if setup else []) + as_warnings("input", measurements.warnings)


def _check_finite(robust: RobustFit) -> None:
    fit = robust.fit
    if not all(np.all(np.isfinite(value)) for value in fit.values.values()) \
            or not np.all(np.isfinite(fit.full_covariance)):
        raise EstimationError("the fit did not give a finite answer: check the units and magnitudes "
                              "of the measurements and the setup")


def _outlier_text(measurements: Measurements, index: int, residual: str) -> str:
    """``pose 8, FILE: RESIDUAL`` where the measurements are numbered by their files (hand-eye: a position in
    the list would read as a file number); ``6 (FILE, line 7: RESIDUAL)`` for the widget's lines (``#6``)."""
    if measurements.numbers is not None:
        return f"{measurements.describe(index)}: {residual}"
    return f"{index} ({measurements.describe(index)}: {residual})"


def _fit_warnings(robust: RobustFit, measurements: Measurements, alpha: float, describe_residual) -> list:
    warnings = []
    if not robust.fit.converged:
        warnings.append(CalibrationWarning("iteration_cap", f"the fit stopped at its iteration cap "
                                                            f"({robust.fit.iterations}) before converging"))
    outliers = [int(i) for i in np.flatnonzero(~robust.inliers)]
    count = len(measurements)
    if outliers:
        listed = ", ".join(_outlier_text(measurements, i, describe_residual(i)) for i in outliers)
        warnings.append(CalibrationWarning(
            "gross_errors", f"{len(outliers)} of {count} measurements rejected as gross errors (leave-one-out "
                            f"chi-square test, {robust.residuals.shape[1]} dof, at {alpha:g}): {listed}"))
    if len(outliers) > MAX_OUTLIER_SHARE * count:
        warnings.append(CalibrationWarning(
            "outlier_share", "more than 30% of the measurements were rejected: the noise model is probably "
                             "too optimistic or the setup (hole, nominal camera) is wrong"))
    if count < 3:
        warnings.append(CalibrationWarning("few_measurements",
                                           f"only {count} measurement(s): no gross error can be detected"))
    return warnings


def _diagnostics(robust: RobustFit, residuals: dict, unobservable, warnings, noise: dict,
                 reference_information: np.ndarray, fit_rejected: str | None,
                 residual_covariances: dict | None = None, key: str = CAMERA) -> Diagnostics:
    fit = robust.fit
    return Diagnostics(residuals=residuals, mahalanobis2=robust.mahalanobis2, outlier_threshold=robust.threshold,
                       outlier_dof=robust.residuals.shape[1],
                       outliers=[int(i) for i in np.flatnonzero(~robust.inliers)], unobservable=unobservable,
                       warnings=warnings, iterations=fit.iterations, converged=fit.converged,
                       data_information=fit.data_information_on(key), prior_information=reference_information,
                       noise=noise, fit_rejected=fit_rejected, residual_covariances=residual_covariances or {})


def _camera(robust: RobustFit) -> PoseEstimate:
    return PoseEstimate(robust.fit.values[CAMERA], robust.fit.covariance(CAMERA), "end_effector", "camera")


def _target(robust: RobustFit, child: str) -> PoseEstimate:
    return PoseEstimate(robust.fit.values[TARGET], robust.fit.covariance(TARGET), "base", child)


# --- the setup's drawing tolerances: the hole and the tooltip as unknowns -----------------


_POINT_FRAMES = {HOLE: ("hole_in_part", "part"), TOOLTIP: ("tooltip_nominal", "end_effector")}


def _tolerances(setup: Setup) -> dict[str, float]:
    """The setup points given a drawing tolerance, by key: ``{o_h: std, e_t: std}``."""
    stds = {HOLE: setup.hole_in_part_std_m, TOOLTIP: setup.tooltip_nominal_std_m}
    return {key: std for key, std in stds.items() if std is not None}


def _priors(setup: Setup) -> list[Prior]:
    """The camera's mounting tolerance and the drawing tolerances the setup states."""
    nominal = {HOLE: setup.hole_in_part, TOOLTIP: setup.tooltip_nominal}
    return [Prior(CAMERA, setup.eMc_nominal, setup.prior_information),
            *(Prior(key, nominal[key], np.eye(3) / std**2) for key, std in _tolerances(setup).items())]


def _setup_points(robust: RobustFit, setup: Setup) -> tuple[list[PointEstimate], list[CalibrationWarning]]:
    """The estimates of the free setup points and the directions of them the data leave to the drawing."""
    estimates, warnings = [], []
    for key, std in _tolerances(setup).items():
        name, frame = _POINT_FRAMES[key]
        fit = robust.fit
        estimates.append(PointEstimate(name, frame, np.asarray(getattr(setup, name), dtype=float).copy(),
                                       fit.values[key].copy(), fit.covariance(key), std))
        for axis, ratio in undetermined_point_axes(fit.data_information_on(key), std):
            warnings.append(CalibrationWarning(
                "unobservable", f"{name} along {format_vector(axis)} in the {frame} frame is "
                                f"not determined (the data carry {ratio:.0%} of its tolerance's information along "
                                f"it): its estimate there is the drawing value"))
    return estimates, warnings


# --- the whole-fit test and the setup value that best explains a failure ------------------


def _too_many_outliers(robust: RobustFit) -> bool:
    return int((~robust.inliers).sum()) > MAX_OUTLIER_SHARE * len(robust.inliers)


def _whole_fit(noise: NoiseEstimate, estimated: list[str], bounds: dict[str, float] | None = None) -> FitTest:
    """The chi-square of the used residuals; with the noise estimated, the estimated scale against its start.

    When the gating rejected more than :data:`MAX_OUTLIER_SHARE` of the measurements the few kept
    say little: the test is then of every measurement's residual at the fit (and fails). A group
    stopped at its bound (``bounds``) no longer makes the chi-square fit by construction: the
    chi-square test is then required to pass as well.
    """
    robust = noise.robust
    if _too_many_outliers(robust):
        cost = float(mahalanobis2(robust.residuals, np.linalg.inv(robust.covariances)).sum())
        dof = max(1, robust.residuals.size - robust.fit.layout.size)
        return FitTest(cost, dof, chi2_survival(cost, dof), False)
    test = whole_fit_test(robust.fit)
    if not estimated:
        return test
    worst = max(noise.scales[group] for group in estimated)
    bounded = any(noise.scales[g] >= b * (1.0 - 1e-9) for g, b in (bounds or {}).items())
    return replace(test, passed=worst <= IMPLAUSIBLE_NOISE_FACTOR**2 and (test.passed or not bounded),
                   noise_scale=None if bounded and not test.passed else worst)


def _mismatch_warning(test: FitTest, noise: NoiseEstimate, priors: list[Prior], extend, free: tuple[str, ...],
                      estimated: list[str]) -> list[CalibrationWarning]:
    """``model_mismatch``: the whole-fit test failed; name the setup value that best explains it.

    ``extend(keys)`` builds the block set with the setup points ``keys`` free (None: no setup points);
    each point not in ``free`` is score-tested, with the block sets built only now the test has failed.
    """
    if test.passed:
        return []
    robust = noise.robust
    kept = np.arange(len(robust.inliers)) if _too_many_outliers(robust) else np.flatnonzero(robust.inliers)
    weights = np.linalg.inv(robust.covariances[kept])
    best = None
    candidates = [] if extend is None else [(key, extend(free + (key,))) for key in SETUP_POINTS if key not in free]
    for key, extended in candidates:
        values = {**extended.points.nominal(), **robust.fit.values}
        result = score_test(extended.subset(kept), values, weights, priors, (key,))
        if best is None or result.p_value < best[1].p_value:
            best = (key, result)
    if test.noise_scale is not None:
        head = (f"the noise estimated from the residuals is {np.sqrt(test.noise_scale):.0f} times its starting value "
                "(larger than any camera or robot of such a cell)")
    else:
        head = (f"the residuals do not fit the noise model (chi-square {test.statistic:.1f} for {test.dof} dof, "
                f"p = {test.p_value:.1g})")
    if best is not None and best[1].p_value < SCORE_TEST_P:
        key, result = best
        name, frame = _POINT_FRAMES[key]
        shift = 1e3 * result.step
        tolerance = max(2.0 * float(np.max(np.abs(result.step))), 1e-3)
        return [CalibrationWarning(
            "model_mismatch",
            f"{head}: {name} explains them best (score test chi-square {result.statistic:.1f}, {result.dof} dof; it "
            f"would move by ({', '.join(f'{v:+.1f}' for v in shift)}) mm in the {frame} frame) — check it, or "
            f"state its drawing tolerance in the setup as {name}_std_m: {tolerance:.3g}")]
    return [CalibrationWarning(
        "model_mismatch",
        f"{head}: no setup point explains them (hole_in_part, tooltip_nominal): the noise model is too optimistic "
        f"by a factor {np.sqrt(test.noise_scale or test.scale):.1f} in sigma — state the measured localization_noise "
        "(and robot_pose_noise) in the setup, or check the pairing of the data")]


def _rejection(robust: RobustFit, test: FitTest, shift: CameraShift | None) -> str | None:
    """Why the fit cannot be right, or None: not converged, or far from the nominal with the fit test failing."""
    fit = robust.fit
    if not fit.converged:
        return f"the fit did not converge (stopped at its iteration cap, {fit.iterations} iterations)"
    if shift is None or test.passed:
        return None
    sigmas = max(shift.translation_sigmas, shift.rotation_sigmas)
    if sigmas <= REJECT_SHIFT_SIGMAS:
        return None
    return (f"the camera lies {sigmas:.0f} times the mounting tolerance from camera_nominal "
            f"({1e3 * shift.translation_m:.0f} mm, {np.rad2deg(shift.rotation_rad):.0f} deg) and the residuals do "
            f"not fit the noise model (whole-fit test): the data and the setup disagree — check the robot poses, "
            "the pairing of the files, hole_in_part and camera_nominal")


def _check_whole_fit(noise: NoiseEstimate, estimated, priors, setup: Setup | None, key: str = CAMERA, *,
                     extend=None, free: tuple[str, ...] = (), bounds: dict[str, float] | None = None):
    """The whole-fit test, its warning, and the rejection reason (None when the fit may be trusted).

    ``key`` is the camera's (``camera_nominal`` is its nominal value)."""
    test = _whole_fit(noise, estimated, bounds)
    warnings = _mismatch_warning(test, noise, priors, extend, free, estimated)
    has_nominal = setup is not None and np.all(np.isfinite(setup.eMc_nominal))
    shift = camera_shift(noise.robust.fit.values[key], setup) if has_nominal else None
    return test, warnings, _rejection(noise.robust, test, shift)


# --- offsets and part poses only -------------------------------------------------------


def _points_noise(measurements: Measurements, setup: Setup) -> tuple[dict[str, np.ndarray], list[str]]:
    """The residual covariance as groups, and those whose scale is estimated."""
    if setup.localization_noise is None:
        return {"isotropic": isotropic_covariances(len(measurements), ISOTROPIC_START_M)}, ["isotropic"]
    return {"localization": hole_covariances(measurements.cMo, setup.hole_in_part, setup.localization_noise,
                                             setup.offset_resolution_m)}, []


def _isotropic_text(scales: dict[str, float]) -> str:
    return f"isotropic sigma {1e3 * ISOTROPIC_START_M * np.sqrt(scales['isotropic']):.2f} mm"


def _hole_in_camera(measurements: Measurements, setup: Setup, groups, free) -> HoleInCamera:
    points = SetupPoints(setup.tooltip_nominal + measurements.offsets, setup.hole_in_part, setup.tooltip_nominal,
                         free)
    return HoleInCamera(points, measurements.cMo, groups)


def _calibrate_points(measurements: Measurements, setup: Setup, alpha: float) -> CalibrationResult:
    warnings = _input_warnings(measurements, setup)
    groups, estimated = _points_noise(measurements, setup)
    free = tuple(_tolerances(setup))
    priors = _priors(setup)
    noise = robust_solve_estimating_noise(_hole_in_camera(measurements, setup, groups, free), estimated,
                                          {CAMERA: setup.eMc_nominal}, priors, alpha=alpha)
    robust, blocks = noise.robust, noise.blocks
    _check_finite(robust)
    fit = robust.fit
    sigma = None
    if estimated:
        sigma = ISOTROPIC_START_M * float(np.sqrt(noise.scales["isotropic"]))
        warnings.append(CalibrationWarning(
            "noise_estimated",
            f"the setup gives no localization_noise: one isotropic sigma of {1e3 * sigma:.2f} mm was "
            "estimated from the residuals; give the camera's noise for a weighted, better-founded result"))
        hole_only = blocks.noise_groups["isotropic"]
        covariances = hole_only
        warnings += _rescue_warnings(noise, _isotropic_text)
    else:
        covariances = blocks.noise_groups["localization"]
        hole_only = localization_covariances(measurements.cMo, setup.hole_in_part, setup.localization_noise)
    warnings += _fit_warnings(robust, measurements, alpha,
                              lambda i: f"{1e3 * np.linalg.norm(robust.residuals[i]):.1f} mm")
    test, mismatch, rejected = _check_whole_fit(
        noise, estimated, priors, setup, free=free,
        extend=lambda keys: _hole_in_camera(measurements, setup, groups, keys))
    warnings += mismatch
    eMc = fit.values[CAMERA]
    tooltip = _tooltip(robust, blocks.holes_c(fit.values), hole_only, measurements, setup)
    warnings += _tooltip_warnings(tooltip, measurements.offsets) + _shift_warnings(eMc, setup)
    points_e = blocks.points.points(fit.values)
    unobservable = unobservable_directions(fit.data_information_on(CAMERA), fit.prior_information_on(CAMERA),
                                           eMc, points_e[robust.inliers])
    warnings += [CalibrationWarning("unobservable", d.description) for d in unobservable]
    setup_points, point_warnings = _setup_points(robust, setup)
    warnings += point_warnings
    noise_info = {"estimated": sigma is not None, "isotropic_sigma_m": sigma, **_test_dict(test)}
    diagnostics = _diagnostics(robust, {"hole_in_camera": robust.residuals}, unobservable, warnings, noise_info,
                               fit.prior_information_on(CAMERA), rejected, {"hole_in_camera": covariances})
    return CalibrationResult("points", _camera(robust), diagnostics, measurements, setup, tooltip=tooltip,
                             setup_points=setup_points)


def _test_dict(test: FitTest) -> dict:
    return {"fit_test": {"statistic": test.statistic, "dof": test.dof, "p_value": test.p_value,
                         "passed": test.passed, "noise_scale": test.noise_scale}}


def _tooltip(robust: RobustFit, holes_c: np.ndarray, hole_only: np.ndarray, measurements: Measurements,
             setup: Setup) -> TooltipEstimate:
    """Step 2 at the fit: the tooltip from the camera and from the offsets (at the estimated ``e_t`` when free)."""
    fit = robust.fit
    tooltip_nominal = fit.values.get(TOOLTIP, setup.tooltip_nominal)
    return estimate_tooltip(fit.values[CAMERA], fit.covariance(CAMERA), holes_c, hole_only, measurements.offsets,
                            robust.inliers, tooltip_nominal, setup.offset_resolution_m,
                            tooltip_covariance=fit.covariance(TOOLTIP) if TOOLTIP in fit.values else None)


def _tooltip_warnings(tooltip: TooltipEstimate, offsets: np.ndarray) -> list[CalibrationWarning]:
    """The two tooltip estimates disagree, or the offsets are too spread for a tooltip."""
    warnings = []
    if tooltip.disagreement2 > chi2_quantile(TOOLTIP_CHECK_PROBABILITY, 3):
        gap = 1e3 * np.linalg.norm(tooltip.from_camera - tooltip.from_offsets)
        warnings.append(CalibrationWarning(
            "tooltip_disagreement",
            f"the tooltip from the camera and from the offsets disagree by {gap:.1f} mm "
            f"(chi-square {tooltip.disagreement2:.1f}, 3 dof): check hole_in_part and tooltip_nominal"))
    spread = float(np.sqrt(np.mean(np.sum((offsets - offsets.mean(axis=0)) ** 2, axis=1))))
    if spread > TOOLTIP_SPREAD_WARNING_M:
        warnings.append(CalibrationWarning(
            "tooltip_spread",
            f"the offsets spread over {1e3 * spread:.1f} mm RMS: tooltip_in_end_effector is where the hole sat "
            "on average, the tooltip itself only if the tooltip was in the hole at that average; calibrate "
            "the tooltip from measurements in one hole (nearly equal offsets) before writing it into a model"))
    return warnings


def _shift_warnings(eMc: np.ndarray, setup: Setup) -> list[CalibrationWarning]:
    shift = camera_shift(eMc, setup)
    if max(shift.translation_sigmas, shift.rotation_sigmas) <= SHIFT_WARNING_SIGMAS:
        return []
    return [CalibrationWarning(
        "camera_shift",
        f"the camera moved {1e3 * shift.translation_m:.1f} mm and {np.rad2deg(shift.rotation_rad):.2f} deg "
        f"from camera_nominal, {max(shift.translation_sigmas, shift.rotation_sigmas):.1f} times the "
        "mounting tolerance (prior_std): check camera_nominal, tooltip_nominal and hole_in_part")]


# --- robot poses: the fused estimate ---------------------------------------------------


def _fused_description(direction, used: int) -> str:
    """A direction the fused data leave to the prior, and what to do about it."""
    return describe_direction(direction, f"with robot poses each orientation fixes the part pose and the camera "
                                         f"together; {used} measurement(s) are not enough along it — take at least "
                                         "3 orientations tilted about different axes")


def _noise_model_warning(robust: RobustFit, hint: str) -> list[CalibrationWarning]:
    median = float(np.median(robust.mahalanobis2))
    if median <= robust.threshold:
        return []
    dof = robust.residuals.shape[1]
    return [CalibrationWarning(
        "noise_model", f"most measurements disagree with the noise model (median chi-square {median:.0f}, {dof} "
                       f"dof, test at {robust.threshold:.1f}): {hint}")]


def _calibrate_fused(measurements: Measurements, setup: Setup, alpha: float) -> CalibrationResult:
    from .estimation.fused import FusedData, FusedNoise, RobotPoseModel

    warnings = _input_warnings(measurements, setup)
    localization = setup.localization_noise
    if localization is None:
        localization = DEFAULT_LOCALIZATION_NOISE
        warnings.append(CalibrationWarning(
            "noise_estimated", "the setup gives no localization_noise: the fused estimate uses 3, 1, 1 mm and "
                               "0.0035 rad (RGB-D figures); give the camera's noise for a better-founded result"))
    points_e = setup.tooltip_nominal + measurements.offsets
    data = FusedData(measurements.bMe, measurements.cMo, points_e, setup.hole_in_part, setup.tooltip_nominal)
    free = tuple(_tolerances(setup))
    priors = _priors(setup)
    fused_noise = FusedNoise(localization, setup.robot_pose_noise, setup.offset_resolution_m)
    noise = robust_solve_estimating_noise(RobotPoseModel(data, fused_noise, free=free), [],
                                          {CAMERA: setup.eMc_nominal}, priors, alpha=alpha)
    robust, model = noise.robust, noise.blocks
    _check_finite(robust)
    fit = robust.fit
    eMc = fit.values[CAMERA]
    holes_c = se3.transform_points(measurements.cMo, model.points.hole(fit.values))
    hole_residuals = se3.transform_points(se3.inverse(eMc), model.points.points(fit.values)) - holes_c
    warnings += _fit_warnings(robust, measurements, alpha,
                              lambda i: f"{1e3 * np.linalg.norm(hole_residuals[i]):.1f} mm")
    test, mismatch, rejected = _check_whole_fit(noise, [], priors, setup, free=free,
                                                extend=lambda keys: RobotPoseModel(data, fused_noise, free=keys))
    warnings += mismatch + _noise_model_warning(
        robust, "are the robot poses the end effector in the robot base (oMe), in the model's joint order? "
                "Check also hole_in_part, camera_nominal and the noise")
    hole_noise = hole_covariances(measurements.cMo, setup.hole_in_part, localization, setup.offset_resolution_m)
    hole_only = localization_covariances(measurements.cMo, setup.hole_in_part, localization)
    tooltip = _tooltip(robust, holes_c, hole_only, measurements, setup)
    warnings += _tooltip_warnings(tooltip, measurements.offsets)
    unobservable = unobservable_directions(fit.data_information_on(CAMERA), fit.prior_information_on(CAMERA), eMc,
                                           model.points.points(fit.values)[robust.inliers])
    for direction in unobservable:
        direction.description = _fused_description(direction, int(robust.inliers.sum()))
    warnings += [CalibrationWarning("unobservable", d.description) for d in unobservable]
    setup_points, point_warnings = _setup_points(robust, setup)
    warnings += point_warnings
    residuals = {"hole_in_camera": hole_residuals, "target_pose": robust.residuals[:, :6],
                 "hole_in_base": robust.residuals[:, 6:]}
    noise_info = {"estimated": False, **_noise_dict(model.noise), **_test_dict(test)}
    diagnostics = _diagnostics(robust, residuals, unobservable, warnings, noise_info,
                               fit.prior_information_on(CAMERA), rejected, {"hole_in_camera": hole_noise})
    from .estimation.handeye import spread

    return CalibrationResult("fused", _camera(robust), diagnostics, measurements, setup, tooltip=tooltip,
                             target=_target(robust, "part"), spread=spread(data.bMe, eMc, data.cMo, fit.values[TARGET]),
                             setup_points=setup_points)


def _noise_dict(noise: FusedNoise) -> dict:
    out = {"robot_translation_m": float(noise.robot.translation_m),
           "robot_rotation_rad": float(noise.robot.rotation_rad)}
    if noise.target_covariances is not None:
        out["target_covariance_scale"] = float(noise.target_scale)
    else:
        out["target_translation_m"] = np.asarray(noise.localization.translation_m, dtype=float).tolist()
        out["target_rotation_rad"] = float(noise.localization.rotation_rad)
    return out


# --- robot and target poses without offsets: hand-eye ----------------------------------


def _hand_eye_noise(measurements: Measurements, setup: Setup | None) -> tuple[FusedNoise, list[str]]:
    """The noise model of a hand-eye calibration and the groups whose scale is to be estimated.

    Board poses from images carry their own covariance (from the corner noise): its scale is
    estimated unless the setup gives ``localization_noise`` (then it is taken as it is).
    Pose files take the setup's ``localization_noise``, or :data:`DEFAULT_TARGET_NOISE`'s
    shape with both its scales estimated. The robot's noise is the setup's
    ``robot_pose_noise`` when given, else estimated from the default's shape.
    """
    from .estimation.fused import TARGET_TRANSLATION_AXES, FusedNoise

    estimated = []
    if measurements.cMo_covariance is not None:
        localization, target = None, measurements.cMo_covariance
        if not (setup and setup.localization_noise is not None):
            estimated.append("target")
    elif setup is not None and setup.localization_noise is not None:
        localization, target = setup.localization_noise, None
    else:
        localization, target = DEFAULT_TARGET_NOISE, None
        estimated += [*TARGET_TRANSLATION_AXES, "target_rotation"]
    if setup is not None and setup.robot_pose_noise_given:
        robot = setup.robot_pose_noise
    else:
        robot = RobotPoseNoise()
        estimated += ["robot_translation", "robot_rotation"]
    return FusedNoise(localization, robot, target_covariances=target), estimated


def _hand_eye_ladder(estimated: list[str]) -> list[list[tuple[str, ...]]]:
    """How the hand-eye noise groups share scales, finest first: the robot's translation, its rotation, the
    target's translation (its camera axes tied) and its rotation; then one scale for the robot's groups and
    one for the target's; then one for all.

    The target's translation axes are nearly confounded with the robot's translation through the lever
    arms: estimated apart (six scales) they made worse weights on bench/handeye.py's held-out generator
    (1.48 x the best OpenCV rotation error at 20 poses, 1.00 x tied). Tying the robot's groups together
    too gave a worse camera with one misdetected board among 20 (error 1.42 x that without it, 1.17 x here).
    """
    from .estimation.fused import TARGET_TRANSLATION_AXES

    def tie(together: list[tuple[str, ...]]) -> list[tuple[str, ...]]:
        parts = [tuple(g for g in part if g in estimated) for part in together]
        rest = [(g,) for g in estimated if not any(g in part for part in together)]
        return [part for part in parts if part] + rest

    robot = ("robot_translation", "robot_rotation")
    target = (*TARGET_TRANSLATION_AXES, "target_rotation", "target")
    return [tie([TARGET_TRANSLATION_AXES]), tie([robot, target]), [tuple(estimated)]]


def _hand_eye_prior(setup: Setup | None, key: str = CAMERA) -> tuple[Prior | None, np.ndarray]:
    """The prior (from camera_nominal, on the camera ``key``) and the information the undetermined-direction test uses.

    Without a nominal camera there is no prior; the test then compares the data with the
    default mounting tolerance (1 cm, 2 deg): a direction the data leave more than twice as
    uncertain as that is called undetermined.
    """
    if setup is not None and np.all(np.isfinite(setup.eMc_nominal)):
        prior = Prior(key, setup.eMc_nominal, setup.prior_information)
        return prior, prior.information
    reference = np.diag([DEFAULT_PRIOR_TRANSLATION_M**-2] * 3 + [DEFAULT_PRIOR_ROTATION_RAD**-2] * 3)
    return None, reference


@dataclass(frozen=True)
class _PosePairs:
    """What differs between the two hand-eye configurations: the block set, its keys, frames and words.

    Attributes
    ----------
    kind : str
        The result's ``kind``.
    camera, target : tuple of str
        The key, parent and child frame of the camera and of the target.
    motion_frame : str
        The frame of the axes of the rotations that carry the information (the hint's words).
    flag : str
        The command-line flag that selects this configuration ("" for the default).
    """

    kind: str
    camera: tuple[str, str, str]
    target: tuple[str, str, str]
    motion_frame: str
    flag: str

    @property
    def eye_to_hand(self) -> bool:
        return self.kind == "eye_to_hand"

    def chain(self, bMe: np.ndarray) -> np.ndarray:
        """The poses that play ``bMe_i`` in the eye-in-hand equations (``eMb_i`` for eye-to-hand)."""
        return se3.inverse(bMe) if self.eye_to_hand else bMe

    def model(self, measurements: Measurements, noise: FusedNoise):
        from .estimation.eye_to_hand import EyeToHandModel
        from .estimation.fused import FusedData, RobotPoseModel

        if self.eye_to_hand:
            return EyeToHandModel(measurements.bMe, measurements.cMo, noise)
        return RobotPoseModel(FusedData(measurements.bMe, measurements.cMo), noise)

    def closed_form(self, measurements: Measurements) -> np.ndarray:
        from .estimation.handeye import closed_form

        return closed_form(self.chain(measurements.bMe), measurements.cMo)

    def estimate(self, robust: RobustFit, which: tuple[str, str, str], covariances: dict) -> PoseEstimate:
        """The pose under ``which``'s key, with its covariance from ``covariances`` (else the fit's)."""
        key, parent, child = which
        covariance = covariances[key] if key in covariances else robust.fit.covariance(key)
        return PoseEstimate(robust.fit.values[key], covariance, parent, child)


EYE_IN_HAND = _PosePairs("handeye", (CAMERA, "end_effector", "camera"), (TARGET, "base", "target"), "end-effector", "")
EYE_TO_HAND = _PosePairs("eye_to_hand", (CAMERA_IN_BASE, "base", "camera"),
                         (TARGET_ON_END_EFFECTOR, "end_effector", "target"), "robot base", "--eye-to-hand")
CONFIGURATIONS = {"eye_in_hand": EYE_IN_HAND, "eye_to_hand": EYE_TO_HAND}
"""``calibrate(configuration=...)``: the camera on the end effector (default) or fixed in the cell."""
CONFIGURATION_FACTOR = 10.0
"""The configuration mix-up warning fires when the other configuration's fit of the same poses, with
the same noise model, has a median chi-square (6 dof) this many times smaller than the one asked
for (about 3 times smaller residuals): a right configuration fits at the noise level, a wrong one
leaves residuals of the robot's motion (centimetres, degrees). A configuration whose own median is within
the factor of the noise model's (10 x 5.35) fits as expected and is not compared (the other fit is skipped)."""


def _calibrate_hand_eye(measurements: Measurements, setup: Setup | None, alpha: float,
                        pairs: _PosePairs = EYE_IN_HAND) -> CalibrationResult:
    from .estimation.handeye import MIN_POSES, describe_motion, spread

    count = len(measurements)
    if count < MIN_POSES:
        raise EstimationError(f"expected at least {MIN_POSES} poses (two motions about different axes), "
                              f"got {count}")
    warnings = _input_warnings(measurements, setup)
    key = pairs.camera[0]
    start_noise, estimated = _hand_eye_noise(measurements, setup)
    prior, reference = _hand_eye_prior(setup, key)
    priors = [prior] if prior else []
    start = pairs.closed_form(measurements)
    start_blocks = pairs.model(measurements, start_noise)
    bounds = _target_scale_bounds(measurements, estimated)
    noise = robust_solve_estimating_noise(start_blocks, estimated, {key: start}, priors, alpha=alpha,
                                          ladder=_hand_eye_ladder(estimated), scale_bounds=bounds)
    robust, model = noise.robust, noise.blocks
    _check_finite(robust)
    fit = robust.fit
    camera = fit.values[key]
    if estimated:
        few = int(robust.inliers.sum()) < FEW_POSES_FOR_NOISE and any(g.startswith("robot") for g in estimated)
        caveat = (f"; from {int(robust.inliers.sum())} poses the robot's share of the noise is poorly separated from "
                  "the board's: the ± is widened to cover it (Student-t factor on the noise scale, weight-robust "
                  "sandwich covariance; docs/how-it-works.md), give robot_pose_noise for a tighter one" if few else "")
        warnings.append(CalibrationWarning(
            "noise_estimated", f"no noise model given for {', '.join(estimated)}: estimated from the residuals "
                               f"({_noise_text(model.noise)}); give it in --setup for a better-founded result"
                               f"{caveat}"))
    describe = lambda scales: _noise_text(start_blocks.with_noise_scales(scales).noise)  # noqa: E731
    warnings += _rescue_warnings(noise, describe) + _board_bound_warning(noise, bounds)
    warnings += _fit_warnings(robust, measurements, alpha, lambda i: _pose_residual_text(robust.residuals[i]))
    test, mismatch, rejected = _check_whole_fit(noise, estimated, priors, setup, key, bounds=bounds)
    scales, scale_warnings, rejected = _scale_checks(noise, priors, estimated, alpha, rejected,
                                                      measurements.board_units)
    dofs = _scale_dof(noise, estimated)
    excess = _robot_excess(noise, dofs, _repeatability(setup))
    warnings += _robot_noise_excess(noise, excess, _repeatability(setup))
    warnings += mismatch + scale_warnings + _configuration_warning(measurements, start_noise, pairs)
    if not estimated:
        warnings += _noise_model_warning(robust, "check the noise model of the setup, the pairing of the files "
                                                 "and that the poses are bMe (end effector in the base) and cMo")
    unobservable = unobservable_directions(fit.data_information_on(key), reference, camera, np.zeros((1, 3)))
    hint = describe_motion(pairs.chain(measurements.bMe), pairs.motion_frame)  # the motions given, not the kept
    for direction in unobservable:
        direction.description = describe_direction(direction, _held_by_prior(prior, pairs) + hint,
                                                   reference="prior's" if prior else "reference",
                                                   frame=pairs.motion_frame)
    warnings += [CalibrationWarning("unobservable", d.description) for d in unobservable]
    covariances, widening = _estimated_noise_covariances(noise, estimated, (key, pairs.target[0]))
    warnings += _camera_warnings(covariances.get(key, fit.covariance(key)), se3.log_se3(se3.inverse(start) @ camera),
                                 bool(unobservable))
    noise_info = {"estimated": bool(estimated), "estimated_groups": estimated, **_noise_dict(model.noise),
                  **_test_dict(test), "rescued_gating": _rescue_dicts(noise, start_blocks),
                  "target_covariance_bound": bounds.get("target"),
                  "robot_noise_excess": excess, "scale_dof": dofs, **widening}
    diagnostics = _diagnostics(robust, {"target_pose": robust.residuals}, unobservable, warnings, noise_info,
                               reference, rejected, key=key)
    diagnostics.scale_tests = [check.as_dict() for check in scales]
    return CalibrationResult(pairs.kind, pairs.estimate(robust, pairs.camera, covariances), diagnostics, measurements,
                             setup, target=pairs.estimate(robust, pairs.target, covariances),
                             spread=spread(pairs.chain(measurements.bMe), camera, measurements.cMo,
                                           fit.values[pairs.target[0]]), start_eMc=start)


def _scale_checks(noise: NoiseEstimate, priors: list[Prior], estimated: list[str], alpha: float,
                  rejected: str | None, units):
    """The robot's test of the board poses' scale (square size, focal length): the checks, the
    ``board_scale`` warning and the rejection reason (a failed scale test makes the result NOT DETERMINED)."""
    from .estimation.board_scale import check_board_scales, scale_failure

    robust = noise.robust

    def refit(model, values):  # the noise estimated again, from the fit's, with the scale free
        return robust_solve_estimating_noise(model, estimated, values, priors, alpha=alpha,
                                             ladder=_hand_eye_ladder(estimated)).robust.fit

    checks = check_board_scales(noise.blocks, robust.fit, np.flatnonzero(robust.inliers), priors,
                                noise_estimated=bool(estimated), refit=refit if estimated else None)
    reason = scale_failure(checks, units)
    if reason is None:
        return checks, [], rejected
    return checks, [CalibrationWarning("board_scale", reason)], rejected or reason


DEFAULT_REPEATABILITY = RobotPoseNoise(DEFAULT_REPEATABILITY_TRANSLATION_M, DEFAULT_REPEATABILITY_ROTATION_RAD)
"""The robot_repeatability of a hand-eye run without a setup."""
ROBOT_EXCESS_PROBABILITY = 0.999
"""An estimated robot noise above the setup's robot_repeatability is warned about when the excess is beyond this
quantile of the estimate's own spread (a variance estimate of ``tr R_g`` dof, :func:`noise_redundancies`)."""


def _robot_excess(noise: NoiseEstimate, dofs: dict[str, float], repeatability: RobotPoseNoise) -> dict[str, float]:
    """The estimated robot groups whose sigma exceeds ``repeatability`` significantly: ``{group: sigma ratio}``.

    ``dofs``: each estimated group's degrees of freedom (:func:`_scale_dof`); its variance estimate is taken as
    ``s^2 chi2(dof) / dof``, so the excess is significant above ``chi2_quantile(ROBOT_EXCESS_PROBABILITY, dof) / dof``.
    """
    limits = {"robot_translation": repeatability.translation_m, "robot_rotation": repeatability.rotation_rad}
    robot = noise.blocks.noise.robot
    sigmas = {"robot_translation": robot.translation_m, "robot_rotation": robot.rotation_rad}
    excess = {}
    for group in (g for g in limits if g in dofs):
        ratio = sigmas[group] / limits[group]
        dof = max(1, int(round(dofs[group])))
        if ratio**2 > chi2_quantile(ROBOT_EXCESS_PROBABILITY, dof) / dof:
            excess[group] = ratio
    return excess


def _repeatability(setup: Setup | None) -> RobotPoseNoise:
    return setup.robot_repeatability if setup is not None else DEFAULT_REPEATABILITY


def _robot_noise_excess(noise: NoiseEstimate, excess: dict[str, float],
                        repeatability: RobotPoseNoise) -> list[CalibrationWarning]:
    """``robot_noise_excess``: the robot noise estimated significantly above the setup's robot_repeatability."""
    if not excess:
        return []
    robot = noise.blocks.noise.robot
    return [CalibrationWarning(
        "robot_noise_excess",
        f"the robot-pose noise estimated from the residuals ({1e3 * robot.translation_m:.2f} mm, "
        f"{1e3 * robot.rotation_rad:.2f} mrad) is "
        + " and ".join(f"{ratio:.1f} x the robot_repeatability in {group.split('_')[1]}"
                       for group, ratio in excess.items())
        + f" ({1e3 * repeatability.translation_m:.2f} mm, {1e3 * repeatability.rotation_rad:.2f} mrad; beyond the "
          f"estimate's own uncertainty, p < {1 - ROBOT_EXCESS_PROBABILITY:.0e}): no robot is that noisy, the model is "
          "wrong — check the board's square size, the intrinsics, the pairing of the images and the robot poses, "
          "and the arm's kinematics (joint offsets, link lengths: calibrate them with --kinematics); the camera's "
          "± is that of the noise estimated")]


def _estimated_noise_covariances(noise: NoiseEstimate, estimated: list[str],
                                 keys: tuple[str, ...]) -> tuple[dict[str, np.ndarray], dict]:
    """With the noise estimated, the covariance of each pose ``keys`` that carries the noise's own uncertainty.

    The model covariance times the Student-t factor of the fit's redundancy (the variance factor is estimated),
    widened where the weight-robust sandwich covariance is larger (the shares of the groups may be wrong,
    tied to one scale when the poses are few): :func:`camtip.estimation.solver.covering_covariance`. Also
    ``{"covariance_t_factor": ..}`` for the JSON. Empty when the noise is given (the setup's model is used).
    """
    from .estimation.solver import covering_covariance, sandwich_covariance, student_t_factor

    if not estimated:
        return {}, {}
    robust = noise.robust
    fit = robust.fit
    factor = student_t_factor(fit.redundancy)
    sandwich = sandwich_covariance(noise.blocks, robust)
    count = int(robust.inliers.sum())
    covariances = {}
    for key in keys:
        index = fit.layout.indices((key,))
        covariances[key] = covering_covariance(factor * fit.covariance(key), sandwich[np.ix_(index, index)], count)
    return covariances, {"covariance_t_factor": factor}


def _scale_dof(noise: NoiseEstimate, estimated: list[str]) -> dict[str, float]:
    """Each estimated group's share of the redundancy: the degrees of freedom of its variance estimate."""
    from .estimation.solver import noise_redundancies

    groups = noise.blocks.group_covariances(noise.robust.fit.values)
    return noise_redundancies(noise.blocks, noise.robust, {g: groups[g] for g in estimated})


def _target_scale_bounds(measurements: Measurements, estimated: list[str]) -> dict[str, float]:
    """``{"target": bound}``: board poses from images may not be inflated beyond what their corners allow.

    One scale is estimated for every board pose: it may not exceed the largest factor that any
    image's own corner residuals allow (:attr:`camtip.io.image_folder.BoardView.covariance_bound`).
    """
    bound = measurements.cMo_covariance_bound
    if "target" not in estimated or bound is None or not np.all(np.isfinite(bound)):
        return {}
    return {"target": float(np.max(bound))}


def _board_bound_warning(noise: NoiseEstimate, bounds: dict[str, float]) -> list[CalibrationWarning]:
    """``board_noise_bounded``: the board-pose scale stopped at what the images' corner residuals allow."""
    if "target" not in bounds or noise.scales["target"] < bounds["target"] * (1.0 - 1e-9):
        return []
    return [CalibrationWarning(
        "board_noise_bounded", f"the residuals asked for the board poses' covariance inflated beyond what the "
                               f"images' own corner residuals allow (x {bounds['target']:.2f} in variance): it was "
                               "kept there and the rest of the misfit left to the robot poses (a misfit the "
                               "corners do not show: the robot poses, or the setup — square size, intrinsics, "
                               "pairing)")]


def _rescue_dicts(noise: NoiseEstimate, start) -> list[dict]:
    """The JSON of each gating pass that rejected too many while the noise was estimated: how many, under what noise."""
    return [{"rejected": rescue.rejected, "count": rescue.count,
             "noise": _noise_dict(start.with_noise_scales(rescue.scales).noise),
             "variance_factor": rescue.factor} for rescue in noise.rescues]


def _rescue_warnings(noise: NoiseEstimate, describe_noise) -> list[CalibrationWarning]:
    """``noise_rescaled``: a gating pass rejected more than a third under too small a noise; the scale re-estimated.

    ``describe_noise(scales)``: the words for the noise at the estimated groups' ``scales``."""
    if not noise.rescues:
        return []
    passes = "; ".join(f"{rescue.rejected} of {rescue.count} measurements rejected under the noise "
                       f"{describe_noise(rescue.scales)}, its variance then scaled by {rescue.factor:.3g} "
                       "(median residual)" for rescue in noise.rescues)
    return [CalibrationWarning(
        "noise_rescaled", f"the noise scale was too small, not the measurements gross errors: {passes}; then gated "
                          f"again ({int((~noise.robust.inliers).sum())} rejected under the noise finally estimated)")]


def _held_by_prior(prior: Prior | None, pairs: _PosePairs) -> str:
    """What holds an undetermined hand-eye direction: with a prior, camera_nominal (the MAP estimate stays there)."""
    if prior is None:
        return ""
    where = "in the robot base" if pairs.eye_to_hand else "in the end-effector frame"
    return f"the estimate there stays at the setup's camera_nominal (the camera {where}, its prior); "


def _camera_warnings(covariance: np.ndarray, gap: np.ndarray, undetermined: bool) -> list[CalibrationWarning]:
    """A determined hand-eye camera still too uncertain in rotation, or far from its closed-form start."""
    if undetermined:
        return []
    warnings = []
    rotation_std = np.degrees(np.sqrt(np.max(np.linalg.eigvalsh(covariance[3:, 3:]))))
    if rotation_std > CAMERA_UNCERTAIN_DEG:
        warnings.append(CalibrationWarning(
            "camera_uncertain", f"the camera rotation is uncertain by up to {rotation_std:.1f} deg (1 sigma)"))
    if np.linalg.norm(gap[3:]) > np.deg2rad(5.0) or np.linalg.norm(gap[:3]) > 0.05:
        warnings.append(CalibrationWarning(
            "start_far", f"the estimate moved far from the closed-form start ({np.degrees(np.linalg.norm(gap[3:])):.1f} "
                         f"deg, {1e3 * np.linalg.norm(gap[:3]):.1f} mm): check the data (wrong pairing, inverted poses?)"))
    return warnings


def configuration_misfit(measurements: Measurements, noise: FusedNoise, pairs: _PosePairs) -> float:
    """Median chi-square (6 dof) of every pose pair at the least-squares fit of ``pairs``' block set.

    From the closed-form start, with the weights of ``noise`` at the start, no gating and no
    prior: a figure to compare the two configurations on the same data, not an estimate.
    """
    model = pairs.model(measurements, noise)
    values = model.start({pairs.camera[0]: pairs.closed_form(measurements)})
    weights = np.linalg.inv(model.covariances(values))
    fit = gauss_newton(model, weights, values, max_iterations=10)  # a figure of misfit, not an estimate
    residuals = model.residuals(fit.values)
    return float(np.median(mahalanobis2(residuals, np.linalg.inv(model.covariances(fit.values)))))


def _configuration_warning(measurements: Measurements, noise: FusedNoise,
                           pairs: _PosePairs) -> list[CalibrationWarning]:
    """``configuration``: the other configuration fits these poses :data:`CONFIGURATION_FACTOR` times better."""
    other = EYE_IN_HAND if pairs.eye_to_hand else EYE_TO_HAND
    own = configuration_misfit(measurements, noise, pairs)
    if own <= CONFIGURATION_FACTOR * chi2_quantile(0.5, 6):
        return []  # the poses fit this configuration as the noise model expects (within the factor): no mix-up
    theirs = configuration_misfit(measurements, noise, other)
    if not own > CONFIGURATION_FACTOR * theirs:
        return []
    if pairs.eye_to_hand:
        advice = ("if the camera is on the end effector, run without --eye-to-hand; if it is fixed in the cell, "
                  "check that the robot poses are bMe (end effector in the base), not inverted")
    else:
        advice = ("if the camera is fixed in the cell, run with --eye-to-hand; if it is on the end effector, "
                  "check that the robot poses are bMe (end effector in the base), not inverted")
    name = "eye-to-hand (camera fixed in the cell)" if other.eye_to_hand else "eye-in-hand (camera on the end effector)"
    return [CalibrationWarning(
        "configuration", f"the poses fit {name} far better: median chi-square {theirs:.1f} against {own:.1f} "
                         f"(6 dof, same noise model) — {advice}")]


def _pose_residual_text(residual: np.ndarray) -> str:
    return f"{1e3 * np.linalg.norm(residual[:3]):.1f} mm, {np.degrees(np.linalg.norm(residual[3:])):.2f} deg"


def _noise_text(noise: FusedNoise) -> str:
    text = f"robot {1e3 * noise.robot.translation_m:.2f} mm, {1e3 * noise.robot.rotation_rad:.2f} mrad"
    if noise.target_covariances is not None:
        return text + f"; target covariance x {noise.target_scale:.2f}"
    t = ", ".join(f"{1e3 * v:.2f}" for v in noise.localization.translation_m)
    return text + f"; target {t} mm, {1e3 * noise.localization.rotation_rad:.2f} mrad"


# --- hand-eye with the intrinsics refined: every corner on the keyed core ------------------


def _joint_noise(plain: CalibrationResult, pixel_sigma: np.ndarray):
    """The start of the joint fit's noise (the board-pose fit's robot noise, the images' corner noise) and the
    groups to estimate: the corners' scale always (the corner noise comes from the residuals), the robot's
    when the board-pose fit estimated it (no robot_pose_noise in the setup)."""
    from .estimation.reprojection import CORNER_GROUP, CornerNoise

    noise = plain.diagnostics.noise
    groups = noise.get("estimated_groups", [])
    estimated = [CORNER_GROUP] + [g for g in groups if g.startswith("robot")]
    robot = RobotPoseNoise(noise["robot_translation_m"], noise["robot_rotation_rad"])
    return CornerNoise(np.asarray(pixel_sigma, dtype=float), robot), estimated


def _joint_ladder(estimated: list[str]) -> list[list[tuple[str, ...]]]:
    """Every group on its own, then the robot's tied, then one scale."""
    robot = tuple(g for g in estimated if g.startswith("robot"))
    rest = [(g,) for g in estimated if g not in robot]
    return [[(g,) for g in estimated], rest + ([robot] if robot else []), [tuple(estimated)]]


def _joint_fit(corners, noise_start, estimated: list[str], start: dict, priors: list[Prior],
               alpha: float) -> NoiseEstimate:
    """The joint fit, the corner group's shape each image's own noise at the intrinsics found
    (:func:`camtip.estimation.reprojection.refit_board_poses`; module notes there).

    Those intrinsics come from a first robust fit with the noise given (not on the board-pose fit's inliers
    alone: with wrong intrinsics that fit rejects good images, up to 10 of 15 on bench/refine_intrinsics.py).
    """
    from .estimation.reprojection import INTRINSICS, ReprojectionModel, refit_board_poses

    size = start[INTRINSICS].size
    first = ReprojectionModel(corners, noise_start, size)
    values = robust_solve(first, start, priors, alpha=alpha).fit.values
    sigmas = refit_board_poses(corners, values[INTRINSICS], first.board_poses(values))[1]
    model = ReprojectionModel(corners, replace(noise_start, pixel_sigma=sigmas), size)
    return robust_solve_estimating_noise(model, estimated, values, priors, alpha=alpha,
                                         ladder=_joint_ladder(estimated))


def _corner_rms(residuals: np.ndarray) -> float:
    """RMS distance (px) between detected and reprojected corners of residual rows (..., 2M)."""
    return float(np.sqrt(2.0 * np.mean(residuals**2)))


def _joint_warnings(plain: CalibrationResult, robust: RobustFit, measurements: Measurements, alpha: float,
                    estimated: list[str], noise) -> list[CalibrationWarning]:
    """The board-pose fit's warnings on its input, the joint fit's on its images and its noise estimate."""
    warnings = [w for w in plain.diagnostics.warnings if w.code in ("input", "setup", "configuration")]
    warnings += _fit_warnings(robust, measurements, alpha,
                              lambda i: f"{_corner_rms(robust.residuals[i]):.2f} px RMS")
    if estimated:
        warnings.append(CalibrationWarning(
            "noise_estimated", f"no noise model given for {', '.join(estimated)}: estimated from the corners "
                               f"(corners {np.sqrt(np.mean(noise.pixel_sigma**2)):.3f} px RMS over the images, "
                               f"robot {1e3 * noise.robot.translation_m:.2f} mm, "
                               f"{1e3 * noise.robot.rotation_rad:.2f} mrad)"))
    return warnings


def _refined_intrinsics(robust: RobustFit, start: np.ndarray, prior: bool, corner_sigma: float, source: str):
    from .estimation.reprojection import INTRINSICS, parameter_names
    from .result import IntrinsicsEstimate

    fit = robust.fit
    return IntrinsicsEstimate(parameter_names(start.size), start, fit.values[INTRINSICS].copy(),
                              fit.covariance(INTRINSICS), prior, corner_sigma,
                              _corner_rms(robust.residuals[robust.inliers]), source)


def calibrate_hand_eye_with_intrinsics(measurements: Measurements, setup: Setup | None, corners, K: np.ndarray,
                                       distortion: np.ndarray, pixel_sigma: float, *,
                                       intrinsics_covariance: np.ndarray | None = None, source: str = "",
                                       alpha: float = DEFAULT_ALPHA) -> CalibrationResult:
    """Eye-in-hand calibration with the camera's intrinsics estimated jointly, from every image's corners.

    First the hand-eye of the board poses (:func:`calibrate`, the start and the noise's start);
    then :class:`camtip.estimation.reprojection.ReprojectionModel` over the robust solver:
    unknowns ``eMc``, ``bMo`` and ``[fx, fy, cx, cy, d_1 .. d_n]``, residuals the corners of every
    image reprojected through ``cMo_i = inverse(eMc) inverse(bMe_i) bMo``, the robot's noise in
    each image's covariance, each image's own corner noise (one scale estimated), the robot's noise
    estimated when the first fit estimated it.

    Parameters
    ----------
    measurements : Measurements
        The board poses ``cMo_i`` (computed with ``K``, ``distortion``) and robot poses ``bMe_i``.
    setup : Setup or None
    corners : camtip.estimation.reprojection.CornerData
        The same images' corners (pixels, and in the board frame, m) and ``bMe_i``, in the same order.
    K : ndarray, shape (3, 3)
        The intrinsics to start from, pixels.
    distortion : ndarray, shape (n,)
        Their distortion coefficients (OpenCV's order, all refined).
    pixel_sigma : float or ndarray, shape (N,)
        The corner noise to start from, pixels per coordinate (per image, or one for all).
    intrinsics_covariance : ndarray, shape (4 + n, 4 + n), optional
        Of ``[fx, fy, cx, cy, d]`` from an independent calibration: ``K, distortion`` then enter as a
        prior. None: the images alone decide (right when the intrinsics came from the same images,
        whose corners would otherwise count twice).
    source : str
        Where the start intrinsics came from (for the result).
    alpha : float

    Returns
    -------
    CalibrationResult
        As :func:`calibrate` for hand-eye, with ``intrinsics`` (an IntrinsicsEstimate), the
        camera and the board from the joint fit, its gross-error test (per image, 2M dof) and noise.
    """
    from .estimation.handeye import spread
    from .estimation.reprojection import INTRINSICS, intrinsics_vector, refit_board_poses

    plain = calibrate(measurements, setup, alpha=alpha)
    start_intrinsics = intrinsics_vector(K, distortion)
    noise_start, estimated = _joint_noise(plain, np.broadcast_to(pixel_sigma, (len(corners),)))
    prior, reference = _hand_eye_prior(setup, CAMERA)
    priors = [prior] if prior else []
    if intrinsics_covariance is not None:
        priors.append(Prior(INTRINSICS, start_intrinsics, np.linalg.inv(intrinsics_covariance)))
    start = {CAMERA: plain.camera.aMb, TARGET: plain.target.aMb, INTRINSICS: start_intrinsics}
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        noise = _joint_fit(corners, noise_start, estimated, start, priors, alpha)
    robust = noise.robust
    _check_finite(robust)
    fit, camera = robust.fit, robust.fit.values[CAMERA]
    joint_noise = noise.blocks.noise
    corner_sigma = float(np.sqrt(np.mean(joint_noise.pixel_sigma**2)))
    warnings = _joint_warnings(plain, robust, measurements, alpha, estimated, joint_noise)
    test, mismatch, rejected = _check_whole_fit(noise, estimated, priors, setup, CAMERA)
    unobservable = unobservable_directions(fit.data_information_on(CAMERA), reference, camera, np.zeros((1, 3)))
    warnings += mismatch + [CalibrationWarning("unobservable", d.description) for d in unobservable]
    warnings += _camera_warnings(fit.covariance(CAMERA), np.zeros(6), bool(unobservable))
    refined = _refined_intrinsics(robust, start_intrinsics, intrinsics_covariance is not None, corner_sigma, source)
    noise_info = {"estimated": bool(estimated), "estimated_groups": estimated,
                  "robot_translation_m": float(joint_noise.robot.translation_m),
                  "robot_rotation_rad": float(joint_noise.robot.rotation_rad),
                  "corner_sigma_px": corner_sigma, **_test_dict(test)}
    diagnostics = replace(plain.diagnostics, mahalanobis2=robust.mahalanobis2, outlier_threshold=robust.threshold,
                          outlier_dof=noise.blocks.residual_size,
                          outliers=[int(i) for i in np.flatnonzero(~robust.inliers)], unobservable=unobservable,
                          warnings=warnings, iterations=fit.iterations, converged=fit.converged,
                          data_information=fit.data_information_on(CAMERA), prior_information=reference,
                          noise=noise_info, fit_rejected=rejected, scale_tests=[])  # the focal length is free here
    bMo = fit.values[TARGET]
    cMo = refit_board_poses(corners, refined.value, noise.blocks.board_poses(fit.values))[0]  # at the intrinsics found
    return replace(plain, camera=PoseEstimate(camera, fit.covariance(CAMERA), "end_effector", "camera"),
                   target=PoseEstimate(bMo, fit.covariance(TARGET), "base", "target"), diagnostics=diagnostics,
                   spread=spread(measurements.bMe, camera, cMo, bMo), intrinsics=refined)

