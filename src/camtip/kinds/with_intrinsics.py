"""The hand-eye kind with the intrinsics refined: every corner on the keyed core
(:mod:`camtip.estimation.reprojection`)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..estimation.observability import unobservable_directions
from ..estimation.solver import (DEFAULT_ALPHA, NoiseEstimate, Prior, RobustFit, robust_solve,
                                 robust_solve_estimating_noise)
from ..estimation.unknowns import CAMERA, TARGET
from ..model import Measurements, RobotPoseNoise, Setup
from ..result import CalibrationResult, CalibrationWarning, PoseEstimate
from .checks import (build_diagnostics, camera_warnings, check_finite, check_whole_fit, fit_test_dict, fit_warnings,
                     guarded, hand_eye_prior, require_measurements)
from .hand_eye import EYE_IN_HAND


def _joint_noise(plain: CalibrationResult, pixel_sigma: np.ndarray):
    """The start of the joint fit's noise (the board-pose fit's robot noise, the images' corner noise) and the
    groups to estimate: the corners' scale always (the corner noise comes from the residuals), the robot's
    when the board-pose fit estimated it (no robot_pose_noise in the setup)."""
    from ..estimation.reprojection import CORNER_GROUP, CornerNoise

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
    from ..estimation.reprojection import INTRINSICS, ReprojectionModel, refit_board_poses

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
    warnings += fit_warnings(robust, measurements, alpha,
                              lambda i: f"{_corner_rms(robust.residuals[i]):.2f} px RMS")
    if estimated:
        warnings.append(CalibrationWarning(
            "noise_estimated", f"no noise model given for {', '.join(estimated)}: estimated from the corners "
                               f"(corners {np.sqrt(np.mean(noise.pixel_sigma**2)):.3f} px RMS over the images, "
                               f"robot {1e3 * noise.robot.translation_m:.2f} mm, "
                               f"{1e3 * noise.robot.rotation_rad:.2f} mrad)"))
    return warnings


def _refined_intrinsics(robust: RobustFit, start: np.ndarray, prior: bool, corner_sigma: float, source: str):
    from ..estimation.reprojection import INTRINSICS, parameter_names
    from ..result import IntrinsicsEstimate

    fit = robust.fit
    return IntrinsicsEstimate(parameter_names(start.size), start, fit.values[INTRINSICS].copy(),
                              fit.covariance(INTRINSICS), prior, corner_sigma,
                              _corner_rms(robust.residuals[robust.inliers]), source)


def calibrate_hand_eye_with_intrinsics(measurements: Measurements, setup: Setup | None, corners, K: np.ndarray,
                                       distortion: np.ndarray, pixel_sigma: float, *,
                                       intrinsics_covariance: np.ndarray | None = None, source: str = "",
                                       alpha: float = DEFAULT_ALPHA) -> CalibrationResult:
    """Eye-in-hand calibration with the camera's intrinsics estimated jointly, from every image's corners.

    First the hand-eye of the board poses (:data:`~camtip.kinds.hand_eye.EYE_IN_HAND`, the start and the noise's start);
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
        Built once (not a copy of the board-pose fit's): as :func:`calibrate` for hand-eye, with
        ``intrinsics`` (an IntrinsicsEstimate), the camera and the board from the joint fit, its
        gross-error test (per image, 2M dof) and noise.
    """
    from ..estimation.handeye import spread
    from ..estimation.reprojection import INTRINSICS, intrinsics_vector, refit_board_poses

    require_measurements(measurements)
    plain = guarded(EYE_IN_HAND.calibrate, measurements, setup, alpha)
    start_intrinsics = intrinsics_vector(K, distortion)
    noise_start, estimated = _joint_noise(plain, np.broadcast_to(pixel_sigma, (len(corners),)))
    prior, reference = hand_eye_prior(setup, CAMERA)
    priors = [prior] if prior else []
    if intrinsics_covariance is not None:
        priors.append(Prior(INTRINSICS, start_intrinsics, np.linalg.inv(intrinsics_covariance)))
    start = {CAMERA: plain.camera.aMb, TARGET: plain.target.aMb, INTRINSICS: start_intrinsics}
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        noise = _joint_fit(corners, noise_start, estimated, start, priors, alpha)
    robust = noise.robust
    check_finite(robust)
    fit, camera = robust.fit, robust.fit.values[CAMERA]
    joint_noise = noise.blocks.noise
    corner_sigma = float(np.sqrt(np.mean(joint_noise.pixel_sigma**2)))
    warnings = _joint_warnings(plain, robust, measurements, alpha, estimated, joint_noise)
    test, mismatch, rejected = check_whole_fit(noise, estimated, priors, setup, CAMERA)
    unobservable = unobservable_directions(fit.data_information_on(CAMERA), reference, camera, np.zeros((1, 3)))
    warnings += mismatch + [CalibrationWarning("unobservable", d.description) for d in unobservable]
    warnings += camera_warnings(fit.covariance(CAMERA), np.zeros(6), bool(unobservable))
    refined = _refined_intrinsics(robust, start_intrinsics, intrinsics_covariance is not None, corner_sigma, source)
    noise_info = {"estimated": bool(estimated), "estimated_groups": estimated,
                  "robot_translation_m": float(joint_noise.robot.translation_m),
                  "robot_rotation_rad": float(joint_noise.robot.rotation_rad),
                  "corner_sigma_px": corner_sigma, **fit_test_dict(test)}
    diagnostics = build_diagnostics(robust, plain.diagnostics.residuals, unobservable, warnings, noise_info, reference,
                                    rejected)  # the board-pose fit's residuals; no scale test: the focal length is free
    bMo = fit.values[TARGET]
    cMo = refit_board_poses(corners, refined.value, noise.blocks.board_poses(fit.values))[0]  # at the intrinsics found
    return CalibrationResult(plain.kind, PoseEstimate(camera, fit.covariance(CAMERA), "end_effector", "camera"),
                             diagnostics, measurements, setup,
                             target=PoseEstimate(bMo, fit.covariance(TARGET), "base", "target"),
                             spread=spread(measurements.bMe, camera, cMo, bMo), start_eMc=plain.start_eMc,
                             intrinsics=refined)
