"""The hand-eye kinds: robot and board poses without offsets, the camera on the end effector (eye-in-hand)
or fixed in the cell (eye-to-hand)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .. import se3
from ..errors import EstimationError
from ..estimation.observability import describe_direction, unobservable_directions
from ..estimation.solver import (NoiseEstimate, Prior, RobustFit, gauss_newton, mahalanobis2,
                                 robust_solve_estimating_noise)
from ..estimation.stats import chi2_quantile
from ..estimation.unknowns import CAMERA, CAMERA_IN_BASE, TARGET, TARGET_ON_END_EFFECTOR
from ..model import (DEFAULT_REPEATABILITY_ROTATION_RAD, DEFAULT_REPEATABILITY_TRANSLATION_M, DEFAULT_TARGET_NOISE,
                     Measurements, RobotPoseNoise, Setup)
from ..result import CalibrationResult, CalibrationWarning, PoseEstimate
from .checks import (FEW_POSES_FOR_NOISE, build_diagnostics, camera_warnings, check_finite, check_whole_fit,
                     fit_test_dict, fit_warnings, hand_eye_prior, input_warnings, noise_dict, noise_model_warning,
                     rescue_dicts, rescue_warnings)

if TYPE_CHECKING:  # the robot-pose blocks are imported where they are used: not on the points path
    from ..estimation.fused import FusedNoise


def _hand_eye_noise(measurements: Measurements, setup: Setup | None) -> tuple[FusedNoise, list[str]]:
    """The noise model of a hand-eye calibration and the groups whose scale is to be estimated.

    Board poses from images carry their own covariance (from the corner noise): its scale is
    estimated unless the setup gives ``localization_noise`` (then it is taken as it is).
    Pose files take the setup's ``localization_noise``, or :data:`DEFAULT_TARGET_NOISE`'s
    shape with both its scales estimated. The robot's noise is the setup's
    ``robot_pose_noise`` when given, else estimated from the default's shape.
    """
    from ..estimation.fused import TARGET_TRANSLATION_AXES, FusedNoise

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
    from ..estimation.fused import TARGET_TRANSLATION_AXES

    def tie(together: list[tuple[str, ...]]) -> list[tuple[str, ...]]:
        parts = [tuple(g for g in part if g in estimated) for part in together]
        rest = [(g,) for g in estimated if not any(g in part for part in together)]
        return [part for part in parts if part] + rest

    robot = ("robot_translation", "robot_rotation")
    target = (*TARGET_TRANSLATION_AXES, "target_rotation", "target")
    return [tie([TARGET_TRANSLATION_AXES]), tie([robot, target]), [tuple(estimated)]]


@dataclass(frozen=True)
class HandEyeKind:
    """A hand-eye kind: what differs between the two configurations (the block set, its keys, frames and words).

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

    @property
    def unknowns(self) -> tuple[str, str]:
        """The keys the solve estimates: the camera's and the target's pose."""
        return self.camera[0], self.target[0]

    @property
    def hand_eye(self) -> bool:
        return True

    def calibrate(self, measurements: Measurements, setup: Setup | None, alpha: float) -> CalibrationResult:
        """The hand-eye pipeline of this configuration (:func:`calibrate_hand_eye`)."""
        return calibrate_hand_eye(measurements, setup, alpha, self)

    def robot_outputs(self, robot, result: CalibrationResult):
        """The camera joint's origin (from the end effector, or from the base or world link) and the board."""
        from ..robot.outputs import handeye_outputs

        return handeye_outputs(robot, result.camera.aMb, result.target.aMb, eye_to_hand=self.eye_to_hand)

    def output_warnings(self, outputs) -> list[CalibrationWarning]:
        return camera_frame_warnings(outputs)

    def chain(self, bMe: np.ndarray) -> np.ndarray:
        """The poses that play ``bMe_i`` in the eye-in-hand equations (``eMb_i`` for eye-to-hand)."""
        return se3.inverse(bMe) if self.eye_to_hand else bMe

    def model(self, measurements: Measurements, noise: FusedNoise):
        from ..estimation.eye_to_hand import EyeToHandModel
        from ..estimation.fused import FusedData, RobotPoseModel

        if self.eye_to_hand:
            return EyeToHandModel(measurements.bMe, measurements.cMo, noise)
        return RobotPoseModel(FusedData(measurements.bMe, measurements.cMo), noise)

    def closed_form(self, measurements: Measurements) -> np.ndarray:
        from ..estimation.handeye import closed_form

        return closed_form(self.chain(measurements.bMe), measurements.cMo)

    def estimate(self, robust: RobustFit, which: tuple[str, str, str], covariances: dict) -> PoseEstimate:
        """The pose under ``which``'s key, with its covariance from ``covariances`` (else the fit's)."""
        key, parent, child = which
        covariance = covariances[key] if key in covariances else robust.fit.covariance(key)
        return PoseEstimate(robust.fit.values[key], covariance, parent, child)


EYE_IN_HAND = HandEyeKind("handeye", (CAMERA, "end_effector", "camera"), (TARGET, "base", "target"), "end-effector", "")
EYE_TO_HAND = HandEyeKind("eye_to_hand", (CAMERA_IN_BASE, "base", "camera"),
                         (TARGET_ON_END_EFFECTOR, "end_effector", "target"), "robot base", "--eye-to-hand")
CONFIGURATIONS = {"eye_in_hand": EYE_IN_HAND, "eye_to_hand": EYE_TO_HAND}
"""``calibrate(configuration=...)``: the camera on the end effector (default) or fixed in the cell."""
CONFIGURATION_FACTOR = 10.0
"""The configuration mix-up warning fires when the other configuration's fit of the same poses, with
the same noise model, has a median chi-square (6 dof) this many times smaller than the one asked
for (about 3 times smaller residuals): a right configuration fits at the noise level, a wrong one
leaves residuals of the robot's motion (centimetres, degrees). A configuration whose own median is within
the factor of the noise model's (10 x 5.35) fits as expected and is not compared (the other fit is skipped)."""


def calibrate_hand_eye(measurements: Measurements, setup: Setup | None, alpha: float,
                        pairs: HandEyeKind = EYE_IN_HAND) -> CalibrationResult:
    from ..estimation.handeye import MIN_POSES, describe_motion, spread

    count = len(measurements)
    if count < MIN_POSES:
        raise EstimationError(f"expected at least {MIN_POSES} poses (two motions about different axes), "
                              f"got {count}")
    warnings = input_warnings(measurements, setup)
    key = pairs.camera[0]
    start_noise, estimated = _hand_eye_noise(measurements, setup)
    prior, reference = hand_eye_prior(setup, key)
    priors = [prior] if prior else []
    start = pairs.closed_form(measurements)
    start_blocks = pairs.model(measurements, start_noise)
    bounds = _target_scale_bounds(measurements, estimated)
    noise = robust_solve_estimating_noise(start_blocks, estimated, {key: start}, priors, alpha=alpha,
                                          ladder=_hand_eye_ladder(estimated), scale_bounds=bounds)
    robust, model = noise.robust, noise.blocks
    check_finite(robust)
    fit = robust.fit
    camera = fit.values[key]
    if estimated:
        kept = int(robust.inliers.sum())
        few = kept < FEW_POSES_FOR_NOISE and any(g.startswith("robot") for g in estimated)
        caveat = (f"; from {kept} poses the robot's share of the noise is poorly separated from "
                  "the board's: the ± is widened to cover it (Student-t factor on the noise scale, weight-robust "
                  "sandwich covariance; docs/how-it-works.md), give robot_pose_noise for a tighter one" if few else "")
        warnings.append(CalibrationWarning(
            "noise_estimated", f"no noise model given for {', '.join(estimated)}: estimated from the residuals "
                               f"({_noise_text(model.noise)}); give it in --setup for a better-founded result"
                               f"{caveat}"))
    describe = lambda scales: _noise_text(start_blocks.with_noise_scales(scales).noise)  # noqa: E731
    warnings += rescue_warnings(noise, describe) + _board_bound_warning(noise, bounds)
    warnings += fit_warnings(robust, measurements, alpha, lambda i: _pose_residual_text(robust.residuals[i]))
    test, mismatch, rejected = check_whole_fit(noise, estimated, priors, setup, key, bounds=bounds)
    scales, scale_warnings, rejected = _scale_checks(noise, priors, estimated, alpha, rejected,
                                                      measurements.board_units)
    dofs = _scale_dof(noise, estimated)
    repeatability = _repeatability(setup)
    excess = _robot_excess(noise, dofs, repeatability)
    warnings += _robot_noise_excess(noise, excess, repeatability)
    warnings += mismatch + scale_warnings + _configuration_warning(measurements, start_noise, pairs)
    if not estimated:
        warnings += noise_model_warning(robust, "check the noise model of the setup, the pairing of the files "
                                                 "and that the poses are bMe (end effector in the base) and cMo")
    unobservable = unobservable_directions(fit.data_information_on(key), reference, camera, np.zeros((1, 3)))
    chain = pairs.chain(measurements.bMe)
    hint = describe_motion(chain, pairs.motion_frame)  # the motions given, not the kept
    for direction in unobservable:
        direction.description = describe_direction(direction, _held_by_prior(prior, pairs) + hint,
                                                   reference="prior's" if prior else "reference",
                                                   frame=pairs.motion_frame)
    warnings += [CalibrationWarning("unobservable", d.description) for d in unobservable]
    covariances, widening = _estimated_noise_covariances(noise, estimated, (key, pairs.target[0]))
    warnings += camera_warnings(covariances.get(key, fit.covariance(key)), se3.log_se3(se3.inverse(start) @ camera),
                                 bool(unobservable))
    noise_info = {"estimated": bool(estimated), "estimated_groups": estimated, **noise_dict(model.noise),
                  **fit_test_dict(test), "rescued_gating": rescue_dicts(noise, start_blocks),
                  "target_covariance_bound": bounds.get("target"),
                  "robot_noise_excess": excess, "scale_dof": dofs, **widening}
    diagnostics = build_diagnostics(robust, {"target_pose": robust.residuals}, unobservable, warnings, noise_info,
                               reference, rejected, key=key)
    diagnostics.scale_tests = [check.as_dict() for check in scales]
    return CalibrationResult(pairs.kind, pairs.estimate(robust, pairs.camera, covariances), diagnostics, measurements,
                             setup, target=pairs.estimate(robust, pairs.target, covariances),
                             spread=spread(chain, camera, measurements.cMo,
                                           fit.values[pairs.target[0]]), start_eMc=start)


def _scale_checks(noise: NoiseEstimate, priors: list[Prior], estimated: list[str], alpha: float,
                  rejected: str | None, units):
    """The robot's test of the board poses' scale (square size, focal length): the checks, the
    ``board_scale`` warning and the rejection reason (a failed scale test makes the result NOT DETERMINED)."""
    from ..estimation.board_scale import check_board_scales, scale_failure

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
    from ..estimation.solver import covering_covariance, sandwich_covariance, student_t_factor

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
    from ..estimation.solver import noise_redundancies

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


def _held_by_prior(prior: Prior | None, pairs: HandEyeKind) -> str:
    """What holds an undetermined hand-eye direction: with a prior, camera_nominal (the MAP estimate stays there)."""
    if prior is None:
        return ""
    where = "in the robot base" if pairs.eye_to_hand else "in the end-effector frame"
    return f"the estimate there stays at the setup's camera_nominal (the camera {where}, its prior); "


def configuration_misfit(measurements: Measurements, noise: FusedNoise, pairs: HandEyeKind) -> float:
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
                           pairs: HandEyeKind) -> list[CalibrationWarning]:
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


def camera_frame_warnings(outputs) -> list[CalibrationWarning]:
    """``camera_frame``: the calibrated camera frame turned far from the model's: the board poses are likely in
    another frame than ``robot_model.camera_frame`` (images: the optical frame)."""
    from ..robot.outputs import FRAME_MIXUP_ROTATION_RAD

    angle = outputs.rotation_from_model()
    if angle <= FRAME_MIXUP_ROTATION_RAD:
        return []
    frame = outputs.model.spec.camera_frame
    return [CalibrationWarning(
        "camera_frame", f"the calibrated camera frame is turned {np.rad2deg(angle):.1f} deg from "
                        f"the model's robot_model.camera_frame {frame!r}: the board poses are likely in another "
                        "frame (pose_cPo files must be in that frame; with images, name the camera's optical "
                        f"frame as camera_frame); the robot outputs put {frame!r} at the estimate")]
