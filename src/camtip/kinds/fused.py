"""The fused kind: offsets, part poses and robot poses ``bMe_i`` (:mod:`camtip.estimation.fused`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .. import se3
from ..estimation.observability import describe_direction, unobservable_directions
from ..estimation.solver import robust_solve_estimating_noise
from ..estimation.unknowns import CAMERA, SETUP_POINTS, TARGET
from ..model import DEFAULT_LOCALIZATION_NOISE, Measurements, Setup
from ..noise import hole_covariances, localization_covariances
from ..result import CalibrationResult, CalibrationWarning
from .checks import (build_diagnostics, camera_estimate, check_finite, check_whole_fit, estimate_setup_points,
                     fit_test_dict, fit_warnings, input_warnings, noise_dict, noise_model_warning, setup_priors,
                     target_estimate, tolerances)
from .points import TouchKind, tooltip_at_fit, tooltip_warnings

if TYPE_CHECKING:  # the robot-pose blocks are imported where they are used: not on the points path
    from ..estimation.fused import FusedNoise


def _fused_description(direction, used: int) -> str:
    """A direction the fused data leave to the prior, and what to do about it."""
    return describe_direction(direction, f"with robot poses each orientation fixes the part pose and the camera "
                                         f"together; {used} measurement(s) are not enough along it — take at least "
                                         "3 orientations tilted about different axes")


def calibrate_fused(measurements: Measurements, setup: Setup, alpha: float) -> CalibrationResult:
    from ..estimation.fused import FusedData, FusedNoise, RobotPoseModel

    warnings = input_warnings(measurements, setup)
    localization = setup.localization_noise
    if localization is None:
        localization = DEFAULT_LOCALIZATION_NOISE
        warnings.append(CalibrationWarning(
            "noise_estimated", "the setup gives no localization_noise: the fused estimate uses 3, 1, 1 mm and "
                               "0.0035 rad (RGB-D figures); give the camera's noise for a better-founded result"))
    points_e = setup.tooltip_nominal + measurements.offsets
    data = FusedData(measurements.bMe, measurements.cMo, points_e, setup.hole_in_part, setup.tooltip_nominal)
    free = tuple(tolerances(setup))
    priors = setup_priors(setup)
    fused_noise = FusedNoise(localization, setup.robot_pose_noise, setup.offset_resolution_m)
    noise = robust_solve_estimating_noise(RobotPoseModel(data, fused_noise, free=free), [],
                                          {CAMERA: setup.eMc_nominal}, priors, alpha=alpha)
    robust, model = noise.robust, noise.blocks
    check_finite(robust)
    fit = robust.fit
    eMc = fit.values[CAMERA]
    holes_c = se3.transform_points(measurements.cMo, model.points.hole(fit.values))
    hole_residuals = se3.transform_points(se3.inverse(eMc), model.points.points(fit.values)) - holes_c
    warnings += fit_warnings(robust, measurements, alpha,
                              lambda i: f"{1e3 * np.linalg.norm(hole_residuals[i]):.1f} mm")
    test, mismatch, rejected = check_whole_fit(noise, [], priors, setup, free=free,
                                                extend=lambda keys: RobotPoseModel(data, fused_noise, free=keys))
    warnings += mismatch + noise_model_warning(
        robust, "are the robot poses the end effector in the robot base (oMe), in the model's joint order? "
                "Check also hole_in_part, camera_nominal and the noise")
    hole_noise = hole_covariances(measurements.cMo, setup.hole_in_part, localization, setup.offset_resolution_m)
    hole_only = localization_covariances(measurements.cMo, setup.hole_in_part, localization)
    tooltip = tooltip_at_fit(robust, holes_c, hole_only, measurements, setup)
    warnings += tooltip_warnings(tooltip, measurements.offsets)
    unobservable = unobservable_directions(fit.data_information_on(CAMERA), fit.prior_information_on(CAMERA), eMc,
                                           model.points.points(fit.values)[robust.inliers])
    for direction in unobservable:
        direction.description = _fused_description(direction, int(robust.inliers.sum()))
    warnings += [CalibrationWarning("unobservable", d.description) for d in unobservable]
    setup_points, point_warnings = estimate_setup_points(robust, setup)
    warnings += point_warnings
    residuals = {"hole_in_camera": hole_residuals, "target_pose": robust.residuals[:, :6],
                 "hole_in_base": robust.residuals[:, 6:]}
    noise_info = {"estimated": False, **noise_dict(model.noise), **fit_test_dict(test)}
    diagnostics = build_diagnostics(robust, residuals, unobservable, warnings, noise_info,
                               fit.prior_information_on(CAMERA), rejected, {"hole_in_camera": hole_noise})
    from ..estimation.handeye import spread

    return CalibrationResult("fused", camera_estimate(robust), diagnostics, measurements, setup, tooltip=tooltip,
                             target=target_estimate(robust, "part"),
                             spread=spread(data.bMe, eMc, data.cMo, fit.values[TARGET]),
                             setup_points=setup_points)


FUSED = TouchKind("fused", (CAMERA, TARGET, *SETUP_POINTS), calibrate_fused)
"""Offsets, part poses and robot poses: the camera ``eMc``, the part ``bMo`` (and the setup points)."""
