"""The kind of offsets and part poses only: the holes in the camera frame (:mod:`camtip.estimation.points`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..estimation.observability import unobservable_directions
from ..estimation.points import HoleInCamera
from ..estimation.solver import RobustFit, robust_solve_estimating_noise
from ..estimation.stats import chi2_quantile
from ..estimation.tooltip import TooltipEstimate, estimate_tooltip
from ..estimation.unknowns import CAMERA, SETUP_POINTS, TOOLTIP, SetupPoints
from ..model import Measurements, Setup
from ..noise import hole_covariances, isotropic_covariances, localization_covariances
from ..result import CalibrationResult, CalibrationWarning, camera_shift
from .checks import (ISOTROPIC_START_M, SHIFT_WARNING_SIGMAS, TOOLTIP_CHECK_PROBABILITY, TOOLTIP_SPREAD_WARNING_M,
                     build_diagnostics, camera_estimate, check_finite, check_whole_fit, estimate_setup_points,
                     fit_test_dict, fit_warnings, input_warnings, rescue_warnings, setup_priors, tolerances)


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


def calibrate_points(measurements: Measurements, setup: Setup, alpha: float) -> CalibrationResult:
    warnings = input_warnings(measurements, setup)
    groups, estimated = _points_noise(measurements, setup)
    free = tuple(tolerances(setup))
    priors = setup_priors(setup)
    noise = robust_solve_estimating_noise(_hole_in_camera(measurements, setup, groups, free), estimated,
                                          {CAMERA: setup.eMc_nominal}, priors, alpha=alpha)
    robust, blocks = noise.robust, noise.blocks
    check_finite(robust)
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
        warnings += rescue_warnings(noise, _isotropic_text)
    else:
        covariances = blocks.noise_groups["localization"]
        hole_only = localization_covariances(measurements.cMo, setup.hole_in_part, setup.localization_noise)
    warnings += fit_warnings(robust, measurements, alpha,
                              lambda i: f"{1e3 * np.linalg.norm(robust.residuals[i]):.1f} mm")
    test, mismatch, rejected = check_whole_fit(
        noise, estimated, priors, setup, free=free,
        extend=lambda keys: _hole_in_camera(measurements, setup, groups, keys))
    warnings += mismatch
    eMc = fit.values[CAMERA]
    tooltip = tooltip_at_fit(robust, blocks.holes_c(fit.values), hole_only, measurements, setup)
    warnings += tooltip_warnings(tooltip, measurements.offsets) + shift_warnings(eMc, setup)
    points_e = blocks.points.points(fit.values)
    unobservable = unobservable_directions(fit.data_information_on(CAMERA), fit.prior_information_on(CAMERA),
                                           eMc, points_e[robust.inliers])
    warnings += [CalibrationWarning("unobservable", d.description) for d in unobservable]
    setup_points, point_warnings = estimate_setup_points(robust, setup)
    warnings += point_warnings
    noise_info = {"estimated": sigma is not None, "isotropic_sigma_m": sigma, **fit_test_dict(test)}
    diagnostics = build_diagnostics(robust, {"hole_in_camera": robust.residuals}, unobservable, warnings, noise_info,
                               fit.prior_information_on(CAMERA), rejected, {"hole_in_camera": covariances})
    return CalibrationResult("points", camera_estimate(robust), diagnostics, measurements, setup, tooltip=tooltip,
                             setup_points=setup_points)


def tooltip_at_fit(robust: RobustFit, holes_c: np.ndarray, hole_only: np.ndarray, measurements: Measurements,
             setup: Setup) -> TooltipEstimate:
    """Step 2 at the fit: the tooltip from the camera and from the offsets (at the estimated ``e_t`` when free)."""
    fit = robust.fit
    tooltip_nominal = fit.values.get(TOOLTIP, setup.tooltip_nominal)
    return estimate_tooltip(fit.values[CAMERA], fit.covariance(CAMERA), holes_c, hole_only, measurements.offsets,
                            robust.inliers, tooltip_nominal, setup.offset_resolution_m,
                            tooltip_covariance=fit.covariance(TOOLTIP) if TOOLTIP in fit.values else None)


def tooltip_warnings(tooltip: TooltipEstimate, offsets: np.ndarray) -> list[CalibrationWarning]:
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


def shift_warnings(eMc: np.ndarray, setup: Setup) -> list[CalibrationWarning]:
    shift = camera_shift(eMc, setup)
    if max(shift.translation_sigmas, shift.rotation_sigmas) <= SHIFT_WARNING_SIGMAS:
        return []
    return [CalibrationWarning(
        "camera_shift",
        f"the camera moved {1e3 * shift.translation_m:.1f} mm and {np.rad2deg(shift.rotation_rad):.2f} deg "
        f"from camera_nominal, {max(shift.translation_sigmas, shift.rotation_sigmas):.1f} times the "
        "mounting tolerance (prior_std): check camera_nominal, tooltip_nominal and hole_in_part")]


# --- robot poses: the fused estimate ---------------------------------------------------


@dataclass(frozen=True)
class TouchKind:
    """A kind of widget touches (offsets and part poses): its result's ``kind``, its unknowns, its pipeline."""

    kind: str
    unknowns: tuple[str, ...]
    pipeline: Callable[[Measurements, Setup, float], CalibrationResult]
    hand_eye: bool = False

    def calibrate(self, measurements: Measurements, setup: Setup, alpha: float) -> CalibrationResult:
        return self.pipeline(measurements, setup, alpha)

    def robot_outputs(self, robot, result: CalibrationResult):
        return touch_outputs(robot, result)

    def output_warnings(self, outputs) -> list[CalibrationWarning]:
        return []


def touch_outputs(robot, result: CalibrationResult):
    """The camera and tooltip joint origins of a touch calibration in the robot model ``robot``."""
    from ..robot.outputs import robot_outputs

    return robot_outputs(robot, result.camera.aMb, result.tooltip.in_end_effector, result.setup.tooltip_nominal)


POINTS = TouchKind("points", (CAMERA, *SETUP_POINTS), calibrate_points)
"""Offsets and part poses only: the camera ``eMc`` (and the setup points given a tolerance)."""
