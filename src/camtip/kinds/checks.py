"""The checks every calibration kind runs after its solve: finiteness, outliers, the whole-fit test and the
setup value that best explains a failure, the setup points, undetermined directions, the noise words of the JSON."""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from ..errors import EstimationError
from ..estimation.consistency import FitTest, score_test, whole_fit_test
from ..estimation.observability import format_vector, undetermined_point_axes
from ..estimation.solver import NoiseEstimate, Prior, RobustFit, mahalanobis2
from ..estimation.stats import chi2_survival
from ..estimation.unknowns import CAMERA, HOLE, SETUP_POINTS, TARGET, TOOLTIP
from ..model import DEFAULT_PRIOR_ROTATION_RAD, DEFAULT_PRIOR_TRANSLATION_M, Measurements, Setup
from ..result import (CalibrationWarning, CameraShift, Diagnostics, PointEstimate, PoseEstimate, as_warnings,
                      camera_shift)

if TYPE_CHECKING:  # the robot-pose blocks are imported where they are used: not on the points path
    from ..estimation.fused import FusedNoise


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


def input_warnings(measurements: Measurements, setup: Setup | None) -> list[CalibrationWarning]:
    return as_warnings("setup", setup.warnings if setup else []) + as_warnings("input", measurements.warnings)


def check_finite(robust: RobustFit) -> None:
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


def fit_warnings(robust: RobustFit, measurements: Measurements, alpha: float, describe_residual) -> list:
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


def build_diagnostics(robust: RobustFit, residuals: dict, unobservable, warnings, noise: dict,
                 reference_information: np.ndarray, fit_rejected: str | None,
                 residual_covariances: dict | None = None, key: str = CAMERA) -> Diagnostics:
    fit = robust.fit
    return Diagnostics(residuals=residuals, mahalanobis2=robust.mahalanobis2, outlier_threshold=robust.threshold,
                       outlier_dof=robust.residuals.shape[1],
                       outliers=[int(i) for i in np.flatnonzero(~robust.inliers)], unobservable=unobservable,
                       warnings=warnings, iterations=fit.iterations, converged=fit.converged,
                       data_information=fit.data_information_on(key), prior_information=reference_information,
                       noise=noise, fit_rejected=fit_rejected, residual_covariances=residual_covariances or {})


def camera_estimate(robust: RobustFit) -> PoseEstimate:
    return PoseEstimate(robust.fit.values[CAMERA], robust.fit.covariance(CAMERA), "end_effector", "camera")


def target_estimate(robust: RobustFit, child: str) -> PoseEstimate:
    return PoseEstimate(robust.fit.values[TARGET], robust.fit.covariance(TARGET), "base", child)


# --- the setup's drawing tolerances: the hole and the tooltip as unknowns -----------------


POINT_FRAMES = {HOLE: ("hole_in_part", "part"), TOOLTIP: ("tooltip_nominal", "end_effector")}


def tolerances(setup: Setup) -> dict[str, float]:
    """The setup points given a drawing tolerance, by key: ``{o_h: std, e_t: std}``."""
    stds = {HOLE: setup.hole_in_part_std_m, TOOLTIP: setup.tooltip_nominal_std_m}
    return {key: std for key, std in stds.items() if std is not None}


def setup_priors(setup: Setup) -> list[Prior]:
    """The camera's mounting tolerance and the drawing tolerances the setup states."""
    nominal = {HOLE: setup.hole_in_part, TOOLTIP: setup.tooltip_nominal}
    return [Prior(CAMERA, setup.eMc_nominal, setup.prior_information),
            *(Prior(key, nominal[key], np.eye(3) / std**2) for key, std in tolerances(setup).items())]


def estimate_setup_points(robust: RobustFit, setup: Setup) -> tuple[list[PointEstimate], list[CalibrationWarning]]:
    """The estimates of the free setup points and the directions of them the data leave to the drawing."""
    estimates, warnings = [], []
    for key, std in tolerances(setup).items():
        name, frame = POINT_FRAMES[key]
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


def too_many_outliers(robust: RobustFit) -> bool:
    return int((~robust.inliers).sum()) > MAX_OUTLIER_SHARE * len(robust.inliers)


def whole_fit(noise: NoiseEstimate, estimated: list[str], bounds: dict[str, float] | None = None) -> FitTest:
    """The chi-square of the used residuals; with the noise estimated, the estimated scale against its start.

    When the gating rejected more than :data:`MAX_OUTLIER_SHARE` of the measurements the few kept
    say little: the test is then of every measurement's residual at the fit (and fails). A group
    stopped at its bound (``bounds``) no longer makes the chi-square fit by construction: the
    chi-square test is then required to pass as well.
    """
    robust = noise.robust
    if too_many_outliers(robust):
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
    kept = np.arange(len(robust.inliers)) if too_many_outliers(robust) else np.flatnonzero(robust.inliers)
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
        name, frame = POINT_FRAMES[key]
        shift = 1e3 * result.step
        tolerance = max(2.0 * float(np.max(np.abs(result.step))), 1e-3)
        return [CalibrationWarning(
            "model_mismatch",
            f"{head}: {name} explains them best (score test chi-square {result.statistic:.1f}, {result.dof} dof; it "
            f"would move by ({', '.join(f'{v:+.1f}' for v in shift)}) mm in the {frame} frame) — check it, or "
            f"state its drawing tolerance in the setup as {name}_std_m: {tolerance:.3g}")]
    factor = np.sqrt(test.noise_scale or test.scale)
    if extend is None:  # hand-eye: no setup point to test; the candidates are the setup's other values
        return [CalibrationWarning(
            "model_mismatch",
            f"{head}: the board poses and the robot poses disagree by {factor:.1f} times their noise in sigma — "
            "check the square size, the intrinsics, the pairing of the board and robot pose files and the arm's "
            "kinematics, or state the measured localization_noise and robot_pose_noise in the setup")]
    return [CalibrationWarning(
        "model_mismatch",
        f"{head}: no setup point explains them (hole_in_part, tooltip_nominal): the noise model is too optimistic "
        f"by a factor {factor:.1f} in sigma — state the measured localization_noise "
        "(and robot_pose_noise) in the setup, or check the pairing of the data")]


def rejection(robust: RobustFit, test: FitTest, shift: CameraShift | None) -> str | None:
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


def check_whole_fit(noise: NoiseEstimate, estimated, priors, setup: Setup | None, key: str = CAMERA, *,
                     extend=None, free: tuple[str, ...] = (), bounds: dict[str, float] | None = None):
    """The whole-fit test, its warning, and the rejection reason (None when the fit may be trusted).

    ``key`` is the camera's (``camera_nominal`` is its nominal value)."""
    test = whole_fit(noise, estimated, bounds)
    warnings = _mismatch_warning(test, noise, priors, extend, free, estimated)
    has_nominal = setup is not None and np.all(np.isfinite(setup.eMc_nominal))
    shift = camera_shift(noise.robust.fit.values[key], setup) if has_nominal else None
    return test, warnings, rejection(noise.robust, test, shift)


def fit_test_dict(test: FitTest) -> dict:
    return {"fit_test": {"statistic": test.statistic, "dof": test.dof, "p_value": test.p_value,
                         "passed": test.passed, "noise_scale": test.noise_scale}}


def noise_model_warning(robust: RobustFit, hint: str) -> list[CalibrationWarning]:
    median = float(np.median(robust.mahalanobis2))
    if median <= robust.threshold:
        return []
    dof = robust.residuals.shape[1]
    return [CalibrationWarning(
        "noise_model", f"most measurements disagree with the noise model (median chi-square {median:.0f}, {dof} "
                       f"dof, test at {robust.threshold:.1f}): {hint}")]


def noise_dict(noise: FusedNoise) -> dict:
    out = {"robot_translation_m": float(noise.robot.translation_m),
           "robot_rotation_rad": float(noise.robot.rotation_rad)}
    if noise.target_covariances is not None:
        out["target_covariance_scale"] = float(noise.target_scale)
    else:
        out["target_translation_m"] = np.asarray(noise.localization.translation_m, dtype=float).tolist()
        out["target_rotation_rad"] = float(noise.localization.rotation_rad)
    return out


# --- robot and target poses without offsets: hand-eye ----------------------------------


def hand_eye_prior(setup: Setup | None, key: str = CAMERA) -> tuple[Prior | None, np.ndarray]:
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


def rescue_dicts(noise: NoiseEstimate, start) -> list[dict]:
    """The JSON of each gating pass that rejected too many while the noise was estimated: how many, under what noise."""
    return [{"rejected": rescue.rejected, "count": rescue.count,
             "noise": noise_dict(start.with_noise_scales(rescue.scales).noise),
             "variance_factor": rescue.factor} for rescue in noise.rescues]


def rescue_warnings(noise: NoiseEstimate, describe_noise) -> list[CalibrationWarning]:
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


def camera_warnings(covariance: np.ndarray, gap: np.ndarray, undetermined: bool) -> list[CalibrationWarning]:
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


def require_measurements(measurements: Measurements) -> None:
    if len(measurements) == 0:
        raise EstimationError("no measurement to calibrate from")


def guarded(solve, *args):
    """``solve(*args)`` with numpy's floating-point warnings off, a breakdown of the linear algebra an
    :class:`~camtip.errors.EstimationError` naming the likely cause."""
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return solve(*args)
    except np.linalg.LinAlgError as exc:
        raise EstimationError(f"the estimation failed numerically ({exc}): check the units and magnitudes "
                              "of the measurements and of the setup's noise and tolerances") from exc
