"""The one calibration entry: measurements and setup in, a :class:`CalibrationResult` out.

>>> import camtip
>>> result = camtip.solve(["examples/ur10e/measurements.csv"], "examples/ur10e/setup.yaml")  # doctest: +SKIP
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

from typing import TYPE_CHECKING

import numpy as np

from . import se3
from .errors import EstimationError
from .estimation.observability import unobservable_directions
from .estimation.points import HoleInCamera
from .estimation.solver import DEFAULT_ALPHA, Prior, RobustFit, estimate_noise_scales, pinv_solve, robust_solve
from .estimation.stats import chi2_quantile
from .estimation.tooltip import TooltipEstimate, estimate_tooltip
from .model import (DEFAULT_LOCALIZATION_NOISE, DEFAULT_PRIOR_ROTATION_RAD, DEFAULT_PRIOR_TRANSLATION_M,
                    DEFAULT_TARGET_NOISE, Measurements, RobotPoseNoise, Setup)
from .noise import hole_covariances, isotropic_covariances, slider_variance
from .result import (CalibrationResult, CalibrationWarning, CameraShift, Diagnostics, PoseEstimate, as_warnings,
                     camera_shift)

if TYPE_CHECKING:  # the robot-pose blocks are imported where they are used: not on the points path
    from .estimation.fused import FusedNoise, RobotPoseModel

__all__ = ["calibrate", "CalibrationResult", "camera_shift", "CameraShift"]

SHIFT_WARNING_SIGMAS = 4.0
"""A camera further than this many prior sigmas from camera_nominal is warned about (p < 0.001)."""
TOOLTIP_SPREAD_WARNING_M = 0.005
"""Offsets spread more than this (RMS) average several points: the tooltip is then warned about."""
TOOLTIP_CHECK_PROBABILITY = 0.999
"""Above this chi-square quantile, the two tooltip estimates are said to disagree."""
MAX_OUTLIER_SHARE = 0.3
"""Rejecting more than this share of the measurements points at the noise model or the setup."""
NOISE_ROUNDS = 10
"""Cap on the estimate-the-noise, refit rounds."""
NOISE_SCALE_TOLERANCE = 0.1
"""The rounds stop when no variance changes by more than this (log) and the camera moves by less
than 0.03 sigma: the fixed-point iteration converges linearly, and the estimate settles first."""
REDUNDANCY_PER_NOISE_GROUP = 10
"""Fewer redundant residual rows than this per unknown noise group (6 N - 12 in all): one
common scale is estimated instead (bench/handeye.py: with 5 poses, 4 separate groups gave a
mean NEES of 9.7 and a worse camera)."""
NOISE_SCALE_RANGE = (1e-6, 1e6)
"""Bounds of an estimated noise variance relative to its starting value."""
CAMERA_UNCERTAIN_DEG = 1.0
"""A hand-eye camera rotation more uncertain than this (1 sigma, worst axis) is warned about."""



def calibrate(measurements: Measurements, setup: Setup | None, *, alpha: float = DEFAULT_ALPHA) -> CalibrationResult:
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
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            if measurements.offsets is None:
                return _calibrate_hand_eye(measurements, setup, alpha)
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
    if not all(np.all(np.isfinite(pose)) for pose in fit.poses) or not np.all(np.isfinite(fit.covariance)):
        raise EstimationError("the fit did not give a finite answer: check the units and magnitudes "
                              "of the measurements and the setup")


def _fit_warnings(robust: RobustFit, measurements: Measurements, alpha: float, describe_residual) -> list:
    warnings = []
    if not robust.fit.converged:
        warnings.append(CalibrationWarning("iteration_cap", f"the fit stopped at its iteration cap "
                                                            f"({robust.fit.iterations}) before converging"))
    outliers = [int(i) for i in np.flatnonzero(~robust.inliers)]
    count = len(measurements)
    if outliers:
        listed = ", ".join(f"{i} ({measurements.describe(i)}: {describe_residual(i)})" for i in outliers)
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


def _diagnostics(robust: RobustFit, residuals: dict, unobservable, warnings, data_information,
                 prior_information, noise: dict, residual_covariances: dict | None = None) -> Diagnostics:
    return Diagnostics(residuals=residuals, mahalanobis2=robust.mahalanobis2, outlier_threshold=robust.threshold,
                       outlier_dof=robust.residuals.shape[1],
                       outliers=[int(i) for i in np.flatnonzero(~robust.inliers)], unobservable=unobservable,
                       warnings=warnings, iterations=robust.fit.iterations, converged=robust.fit.converged,
                       data_information=data_information, prior_information=prior_information, noise=noise,
                       residual_covariances=residual_covariances or {})


def _camera(robust: RobustFit) -> PoseEstimate:
    return PoseEstimate(robust.fit.eMc, robust.fit.covariance, "end_effector", "camera")


def _target(robust: RobustFit, child: str) -> PoseEstimate:
    return PoseEstimate(robust.fit.poses[1], robust.fit.full_covariance[6:, 6:], "base", child)


# --- offsets and part poses only -------------------------------------------------------


def _estimate_isotropic_sigma(model_for, eMc_start, prior, alpha) -> tuple[float, RobustFit]:
    """With no noise model: one isotropic sigma from the inliers' residuals (variance components)."""
    sigma = 0.003
    for _ in range(3):
        model = model_for(sigma)
        robust = robust_solve(model, eMc_start, prior, alpha=alpha)
        unit = {"isotropic": isotropic_covariances(len(model), 1.0)}
        sigma = max(float(np.sqrt(estimate_noise_scales(model, robust, unit, {"isotropic": sigma**2})["isotropic"])),
                    1e-9)
    return sigma, robust_solve(model_for(sigma), eMc_start, prior, alpha=alpha)


def _calibrate_points(measurements: Measurements, setup: Setup, alpha: float) -> CalibrationResult:
    warnings = _input_warnings(measurements, setup)
    points_e = setup.tooltip_nominal + measurements.offsets
    holes_c = se3.transform_points(measurements.cMo, setup.hole_in_part)
    prior = Prior(setup.eMc_nominal, setup.prior_information)
    sigma = None
    if setup.localization_noise is None:
        sigma, robust = _estimate_isotropic_sigma(
            lambda s: HoleInCamera(points_e, holes_c, isotropic_covariances(len(points_e), s)),
            setup.eMc_nominal, prior, alpha)
        warnings.append(CalibrationWarning(
            "noise_estimated",
            f"the setup gives no localization_noise: one isotropic sigma of {1e3 * sigma:.2f} mm was "
            "estimated from the residuals; give the camera's noise for a weighted, better-founded result"))
        hole_only = isotropic_covariances(len(points_e), sigma)
        covariances = hole_only
    else:
        covariances = hole_covariances(measurements.cMo, setup.hole_in_part, setup.localization_noise,
                                       setup.offset_resolution_m)
        robust = robust_solve(HoleInCamera(points_e, holes_c, covariances), setup.eMc_nominal, prior, alpha=alpha)
        hole_only = covariances - slider_variance(setup.offset_resolution_m) * np.eye(3)
    _check_finite(robust)
    fit = robust.fit
    warnings += _fit_warnings(robust, measurements, alpha,
                              lambda i: f"{1e3 * np.linalg.norm(robust.residuals[i]):.1f} mm")
    tooltip = estimate_tooltip(fit.eMc, fit.covariance, holes_c, hole_only, measurements.offsets,
                               robust.inliers, setup.tooltip_nominal, setup.offset_resolution_m)
    warnings += _tooltip_warnings(tooltip, measurements.offsets) + _shift_warnings(fit.eMc, setup)
    unobservable = unobservable_directions(fit.data_information, fit.prior_information, fit.eMc,
                                           points_e[robust.inliers])
    warnings += [CalibrationWarning("unobservable", d.description) for d in unobservable]
    noise = {"estimated": sigma is not None, "isotropic_sigma_m": sigma}
    diagnostics = _diagnostics(robust, {"hole_in_camera": robust.residuals}, unobservable, warnings,
                               fit.data_information, fit.prior_information, noise, {"hole_in_camera": covariances})
    return CalibrationResult("points", _camera(robust), diagnostics, measurements, setup, tooltip=tooltip)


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


def _undetermined(direction, reference: str, hint: str) -> str:
    """What a technician reads about a direction the data leave to the prior (or the reference)."""
    return (f"{_direction_text(direction)} is not determined (the data carry "
            f"{direction.information_ratio:.0%} of the {reference} information along it): {hint}")


def _fused_description(direction, used: int) -> str:
    """A direction the fused data leave to the prior, and what to do about it."""
    return _undetermined(direction, "prior's", f"with robot poses each orientation fixes the part pose and the "
                                               f"camera together; {used} measurement(s) are not enough along it — "
                                               "take at least 3 orientations tilted about different axes")


def _direction_text(direction) -> str:
    fmt = lambda a: "(" + ", ".join(f"{x:+.4f}" for x in a) + ")"  # noqa: E731
    if direction.kind == "translation":
        return f"translation of the camera along {fmt(direction.axis_direction_e)} in the end-effector frame"
    return (f"rotation of the camera about the axis through {fmt(direction.axis_point_e)} m "
            f"along {fmt(direction.axis_direction_e)} in the end-effector frame")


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
    data = FusedData(measurements.bMe, measurements.cMo, points_e, setup.hole_in_part)
    prior = Prior(setup.eMc_nominal, setup.prior_information)
    model = RobotPoseModel(data, FusedNoise(localization, setup.robot_pose_noise, setup.offset_resolution_m))
    robust = robust_solve(model, setup.eMc_nominal, prior, alpha=alpha)
    _check_finite(robust)
    fit = robust.fit
    holes_c = se3.transform_points(measurements.cMo, setup.hole_in_part)
    hole_residuals = se3.transform_points(se3.inverse(fit.eMc), points_e) - holes_c
    warnings += _fit_warnings(robust, measurements, alpha,
                              lambda i: f"{1e3 * np.linalg.norm(hole_residuals[i]):.1f} mm")
    warnings += _noise_model_warning(
        robust, "are the robot poses the end effector in the robot base (oMe), in the model's joint order? "
                "Check also hole_in_part, camera_nominal and the noise")
    hole_noise = hole_covariances(measurements.cMo, setup.hole_in_part, localization, setup.offset_resolution_m)
    hole_only = hole_noise - slider_variance(setup.offset_resolution_m) * np.eye(3)
    tooltip = estimate_tooltip(fit.eMc, fit.covariance, holes_c, hole_only, measurements.offsets,
                               robust.inliers, setup.tooltip_nominal, setup.offset_resolution_m)
    warnings += _tooltip_warnings(tooltip, measurements.offsets)
    data_information = fit.camera_data_information
    unobservable = unobservable_directions(data_information, fit.prior_information, fit.eMc,
                                           points_e[robust.inliers])
    for direction in unobservable:
        direction.description = _fused_description(direction, int(robust.inliers.sum()))
    warnings += [CalibrationWarning("unobservable", d.description) for d in unobservable]
    residuals = {"hole_in_camera": hole_residuals, "target_pose": robust.residuals[:, :6],
                 "hole_in_base": robust.residuals[:, 6:]}
    noise = {"estimated": False, **_noise_dict(model.noise)}
    diagnostics = _diagnostics(robust, residuals, unobservable, warnings, data_information,
                               fit.prior_information, noise, {"hole_in_camera": hole_noise})
    from .estimation.handeye import spread

    return CalibrationResult("fused", _camera(robust), diagnostics, measurements, setup, tooltip=tooltip,
                             target=_target(robust, "part"), spread=spread(data.bMe, fit.eMc, data.cMo, fit.poses[1]))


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
    from .estimation.fused import FusedNoise

    estimated = []
    if measurements.cMo_covariance is not None:
        localization, target = None, measurements.cMo_covariance
        if not (setup and setup.localization_noise is not None):
            estimated.append("target")
    elif setup is not None and setup.localization_noise is not None:
        localization, target = setup.localization_noise, None
    else:
        localization, target = DEFAULT_TARGET_NOISE, None
        estimated += ["target_translation", "target_rotation"]
    if setup is not None and setup.robot_pose_noise_given:
        robot = setup.robot_pose_noise
    else:
        robot = RobotPoseNoise()
        estimated += ["robot_translation", "robot_rotation"]
    return FusedNoise(localization, robot, target_covariances=target), estimated


def _hand_eye_prior(setup: Setup | None) -> tuple[Prior | None, np.ndarray]:
    """The prior (from camera_nominal) and the information the undetermined-direction test uses.

    Without a nominal camera there is no prior; the test then compares the data with the
    default mounting tolerance (1 cm, 2 deg): a direction the data leave more than twice as
    uncertain as that is called undetermined.
    """
    if setup is not None and np.all(np.isfinite(setup.eMc_nominal)):
        prior = Prior(setup.eMc_nominal, setup.prior_information)
        return prior, prior.information
    reference = np.diag([DEFAULT_PRIOR_TRANSLATION_M**-2] * 3 + [DEFAULT_PRIOR_ROTATION_RAD**-2] * 3)
    return None, reference


def _solve_with_noise(model: RobotPoseModel, estimated: list[str], eMc_start, prior, alpha):
    """Robust fit; with unknown noise groups, alternate it with variance-component estimation."""
    from .estimation.fused import RobotPoseModel

    robust = robust_solve(model, eMc_start, prior, alpha=alpha)
    if not estimated:
        return model, robust
    start, total = model.noise, dict.fromkeys(estimated, 1.0)
    for _ in range(NOISE_ROUNDS):
        groups = model.group_covariances(robust.fit.poses)
        redundancy = model.residual_size * int(robust.inliers.sum()) - 12
        if redundancy < REDUNDANCY_PER_NOISE_GROUP * len(estimated):
            # too few poses to tell the groups apart: one common scale, the shape kept
            common = estimate_noise_scales(model, robust, {"all": sum(groups[g] for g in estimated)}, {"all": 1.0})
            scales = dict.fromkeys(estimated, common["all"])
        else:
            scales = estimate_noise_scales(model, robust, {g: groups[g] for g in estimated},
                                           dict.fromkeys(estimated, 1.0))
        # a group the data cannot see (no redundancy along it) must not vanish: that would make
        # the covariances singular; 1e-6 in variance is 1e-3 of the starting sigma
        total = {g: float(np.clip(total[g] * scales[g], NOISE_SCALE_RANGE[0], NOISE_SCALE_RANGE[1])) for g in total}
        model = RobotPoseModel(model.data, start.scaled(total))
        previous = robust.fit
        robust = robust_solve(model, robust.fit.eMc, prior, alpha=alpha, warm_start=robust.fit.poses)
        step = se3.log_se3(se3.inverse(previous.eMc) @ robust.fit.eMc)
        moved2 = float(step @ pinv_solve(robust.fit.covariance, step))
        if max(abs(np.log(s)) for s in scales.values()) < NOISE_SCALE_TOLERANCE and moved2 < 1e-3:
            break
    return model, robust


def _calibrate_hand_eye(measurements: Measurements, setup: Setup | None, alpha: float) -> CalibrationResult:
    from .estimation.fused import FusedData, RobotPoseModel
    from .estimation.handeye import MIN_POSES, closed_form, describe_motion, spread

    count = len(measurements)
    if count < MIN_POSES:
        raise EstimationError(f"expected at least {MIN_POSES} poses (two motions about different axes), "
                              f"got {count}")
    warnings = _input_warnings(measurements, setup)
    data = FusedData(measurements.bMe, measurements.cMo)
    noise, estimated = _hand_eye_noise(measurements, setup)
    prior, reference = _hand_eye_prior(setup)
    start = closed_form(data.bMe, data.cMo)
    model, robust = _solve_with_noise(RobotPoseModel(data, noise), estimated, start, prior, alpha)
    _check_finite(robust)
    fit = robust.fit
    if estimated:
        warnings.append(CalibrationWarning(
            "noise_estimated", f"no noise model given for {', '.join(estimated)}: estimated from the residuals "
                               f"({_noise_text(model.noise)}); give it in --setup for a better-founded result"))
    warnings += _fit_warnings(robust, measurements, alpha, lambda i: _pose_residual_text(robust.residuals[i]))
    if not estimated:
        warnings += _noise_model_warning(robust, "check the noise model of the setup, the pairing of the files "
                                                 "and that the poses are bMe (end effector in the base) and cMo")
    data_information = fit.camera_data_information
    unobservable = unobservable_directions(data_information, reference, fit.eMc, np.zeros((1, 3)))
    hint = describe_motion(data.bMe[robust.inliers])
    for direction in unobservable:
        direction.description = _undetermined(direction, "reference", hint)
    warnings += [CalibrationWarning("unobservable", d.description) for d in unobservable]
    rotation_std = np.degrees(np.sqrt(np.max(np.linalg.eigvalsh(fit.covariance[3:, 3:]))))
    if not unobservable and rotation_std > CAMERA_UNCERTAIN_DEG:
        warnings.append(CalibrationWarning(
            "camera_uncertain", f"the camera rotation is uncertain by up to {rotation_std:.1f} deg (1 sigma)"))
    gap = se3.log_se3(se3.inverse(start) @ fit.eMc)
    if not unobservable and (np.linalg.norm(gap[3:]) > np.deg2rad(5.0) or np.linalg.norm(gap[:3]) > 0.05):
        warnings.append(CalibrationWarning(
            "start_far", f"the estimate moved far from the closed-form start ({np.degrees(np.linalg.norm(gap[3:])):.1f} "
                         f"deg, {1e3 * np.linalg.norm(gap[:3]):.1f} mm): check the data (wrong pairing, inverted poses?)"))
    noise_info = {"estimated": bool(estimated), "estimated_groups": estimated, **_noise_dict(model.noise)}
    diagnostics = _diagnostics(robust, {"target_pose": robust.residuals}, unobservable, warnings,
                               data_information, prior.information if prior else reference, noise_info)
    return CalibrationResult("handeye", _camera(robust), diagnostics, measurements, setup, target=_target(robust, "target"),
                             spread=spread(data.bMe, fit.eMc, data.cMo, fit.poses[1]), start_eMc=start)


def _pose_residual_text(residual: np.ndarray) -> str:
    return f"{1e3 * np.linalg.norm(residual[:3]):.1f} mm, {np.degrees(np.linalg.norm(residual[3:])):.2f} deg"


def _noise_text(noise: FusedNoise) -> str:
    text = f"robot {1e3 * noise.robot.translation_m:.2f} mm, {1e3 * noise.robot.rotation_rad:.2f} mrad"
    if noise.target_covariances is not None:
        return text + f"; target covariance x {noise.target_scale:.2f}"
    t = ", ".join(f"{1e3 * v:.2f}" for v in noise.localization.translation_m)
    return text + f"; target {t} mm, {1e3 * noise.localization.rotation_rad:.2f} mrad"
