"""The human summary that ``camtip solve`` and ``camtip handeye`` print: one writer for every kind.

It formats what the :class:`camtip.CalibrationResult` holds and computes nothing: a section
appears when the result has its content (a tooltip, a target, setup points, a spread, robot
outputs).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io.result_json import urdf_origin
from ..kinds import KINDS
from ..uncertainty import pose_parameters


def _vector(values, stds, scale: float, unit: str, digits: int) -> str:
    return "  ".join(f"{scale * v:+.{digits}f} ± {scale * s:.{digits}f}" for v, s in zip(values, stds)) + f"  {unit}"


def _values(values, scale: float, digits: int) -> str:
    return "  ".join(f"{scale * v:+.{digits}f}" for v in values)


CAMERA_HEADING = "Camera pose in the end-effector frame (eMc: where the camera frame sits, seen from the end effector)"
CAMERA_HEADINGS = {"end_effector": CAMERA_HEADING,
                   "base": "Camera pose in the robot base (bMc: the camera fixed in the cell, eye-to-hand)"}
TARGET_HEADINGS = {("base", "part"): "Part pose in the robot base (bMo, fused with the recorded robot poses)",
                   ("base", "target"): "Target in the robot base (bMo)",
                   ("end_effector", "target"): "Target on the end effector (eMo, the board on the flange)"}
"""The heading of the target's pose, by its (parent, child) frames."""
NOT_DETERMINED = "NOT DETERMINED: the data do not determine the answer; nothing is written to the robot model:"


def pose_lines(parameters) -> list[str]:
    """xyz (mm), URDF rpy (deg) with their ± and the quaternion of a :class:`PoseParameters`."""
    return [
        "  xyz        " + _vector(parameters.translation, parameters.translation_std, 1e3, "mm", 2),
        "  rpy        " + _vector(parameters.rpy, parameters.rpy_std, 180 / np.pi,
                                  "deg (URDF: Rz(yaw) Ry(pitch) Rx(roll))", 3),
        "  quaternion " + "  ".join(f"{q:+.6f}" for q in parameters.quaternion_xyzw) + "  (x, y, z, w)",
    ]


def format_summary(result) -> str:
    """Multi-line text: the verdict, the estimates with ±, outliers, warnings, the robot-model lines."""
    lines = [_headline(result)]
    for section in (_verdict_lines, _camera_lines, _tooltip_lines, _setup_point_lines, _target_lines,
                    _intrinsics_lines, _spread_lines, _outlier_lines, _noise_lines, _warning_lines, _cross_validation_lines,
                    robot_model_lines):
        lines += section(result)
    return "\n".join(lines)


def _headline(result) -> str:
    measurements = result.measurements
    kept = int(result.inliers.sum())
    kind = KINDS[result.kind]
    if kind.hand_eye:
        folder = f" from {Path(measurements.sources[0][0]).parent}" if measurements.sources else ""
        configuration = " (eye-to-hand)" if kind.eye_to_hand else ""
        return f"camtip handeye{configuration}: {len(measurements)} poses{folder}, {kept} used"
    return (f"camtip: {len(measurements)} measurements, {kept} used, "
            f"residual RMS {1e3 * result.residual_rms_m:.2f} mm")


def _verdict_lines(result) -> list[str]:
    """NOT DETERMINED and why, near the top; nothing when the data determine the answer."""
    if result.determined:
        return []
    return ["", NOT_DETERMINED] + [f"  - {reason}" for reason in result.undetermined_reasons]


def _camera_lines(result) -> list[str]:
    camera = pose_parameters(result.camera.aMb, result.camera.covariance)
    heading = CAMERA_HEADINGS[result.camera.parent]
    if result.determined:
        lines = ["", heading, *pose_lines(camera)]
    else:
        lines = ["", heading + " -- NOT DETERMINED, do not use it:",
                 "  xyz        " + _values(camera.translation, 1e3, 2) + "  mm",
                 "  rpy        " + _values(camera.rpy, 180 / np.pi, 3) + "  deg"]
    shift = result.shift_from_nominal()
    if shift is not None:
        lines.append(f"  moved {1e3 * shift.translation_m:.1f} mm and {np.rad2deg(shift.rotation_rad):.2f} deg from "
                     f"camera_nominal ({shift.translation_sigmas:.1f} and {shift.rotation_sigmas:.1f} x the mounting "
                     "tolerance)")
    return lines


def _tooltip_lines(result) -> list[str]:
    tooltip = result.tooltip
    if tooltip is None:
        return []
    return [
        "", "Tooltip in the end-effector frame",
        "  xyz        " + _vector(tooltip.in_end_effector, np.sqrt(np.diag(tooltip.covariance)), 1e3, "mm", 2),
        "  from the camera  " + _values(tooltip.from_camera, 1e3, 2) + " mm; from the offsets "
        + _values(tooltip.from_offsets, 1e3, 2) + f" mm (agreement chi-square {tooltip.disagreement2:.2f}, 3 dof)",
        "Tooltip in the camera frame (mean of the measured holes)",
        "  xyz        " + _values(tooltip.in_camera, 1e3, 2) + "  mm",
    ]


def _setup_point_lines(result) -> list[str]:
    """Each setup point estimated with the camera: estimate ± 1 sigma, and its shift from the nominal."""
    if not result.setup_points:
        return []
    lines = ["", "Setup points estimated with the camera (a tolerance given in the setup)"]
    for point in result.setup_points:
        shift = np.asarray(point.value) - np.asarray(point.nominal)
        lines += [f"  {point.name} ({point.frame} frame)  " + _vector(point.value, point.std, 1e3, "mm", 2),
                  f"    moved {_values(shift, 1e3, 2)} mm from the setup's value ({1e3 * np.linalg.norm(shift):.2f} mm, "
                  f"{np.linalg.norm(shift) / point.prior_std_m:.1f} x its tolerance)"]
    return lines


def _intrinsics_lines(result) -> list[str]:
    """The intrinsics the board poses were computed with; those estimated with the camera
    (``--refine-intrinsics``): estimate ± 1 sigma, and the start."""
    return _intrinsics_used_lines(result) + _refined_intrinsics_lines(result.intrinsics)


def _intrinsics_used_lines(result) -> list[str]:
    """Which intrinsics, and how far their focal length's error would move the camera (not in its ±)."""
    used = result.intrinsics_used
    if used is None:
        return []
    where = "calibrated from the images" if used["calibrated_from_images"] else used["file"]
    lines = ["", f"Intrinsics: {where}: {used['description']}"]
    focal = [t for t in result.diagnostics.scale_tests if t["of"] == "focal length"]
    if focal and result.intrinsics is None:
        per_percent = 1e3 * float(np.linalg.norm(focal[0]["camera_shift_per_percent"][:3]))
        text = (f"  a focal length 1 % off would move the camera {per_percent:.1f} mm (mostly along its line of "
                "sight); the camera's ± does not include the intrinsics' uncertainty")
        fx_std = used.get("fx_std_px")
        if fx_std:
            percent = 100.0 * fx_std / float(result.images.intrinsics.K[0, 0])
            whose = "their calibration's" if used["calibrated_from_images"] else "the file's"
            text += f": {whose} fx ± {fx_std:.2f} px ({percent:.2f} %) is {percent * per_percent:.2f} mm"
        lines.append(text)
    return lines


def _refined_intrinsics_lines(refined) -> list[str]:
    if refined is None:
        return []
    how = "with their start as a prior" if refined.prior else "from the images alone, started"
    lines = ["", f"Intrinsics estimated with the camera ({how} from {refined.source}; corners "
                 f"{refined.pixel_sigma:.3f} px, reprojected through the robot poses {refined.rms_px:.3f} px RMS)"]
    from .intrinsics import intrinsic_text, intrinsic_value

    for name, value, std, start in zip(refined.names, refined.value, refined.std, refined.start):
        lines.append(f"  {intrinsic_text(name, value, std)}   (start {intrinsic_value(name, start)})")
    return lines


def _target_lines(result) -> list[str]:
    target = result.target
    if target is None:
        return []
    heading = TARGET_HEADINGS.get((target.parent, target.child), f"{target.child} in {target.parent}")
    return ["", heading,
            *pose_lines(pose_parameters(target.aMb, target.covariance))]


def _short_label(result, index: int) -> str:
    """``pose k`` (a pose file number) or ``#i`` (the index of a widget line)."""
    numbers = result.measurements.numbers
    return f"#{index}" if numbers is None else f"pose {numbers[index]:3d}"


def _spread_lines(result) -> list[str]:
    spread = result.spread
    if spread is None:
        return []
    chain = "eMb_i bMc cMo_i away from eMo" if result.camera.parent == "base" else "bMe_i eMc cMo_i away from bMo"
    lines = ["", f"Spread of the target over the poses ({chain})"]
    rejected = set(result.diagnostics.outliers)
    for i, (t, r) in enumerate(zip(spread.translation_m, spread.rotation_rad)):
        mark = "  rejected" if i in rejected else ""
        lines.append(f"  {_short_label(result, i):<8}: {1e3 * t:7.3f} mm  {np.degrees(r):7.4f} deg{mark}")
    lines.append(f"  {'RMS':<8}: {1e3 * spread.translation_rms_m:7.3f} mm  "
                 f"{np.degrees(spread.rotation_rms_rad):7.4f} deg")
    return lines


def residual_text(result, index: int) -> str:
    """The residual of one measurement: the hole's (mm, camera frame), or the target pose's (mm, deg)."""
    residuals = result.diagnostics.residuals
    if "hole_in_camera" in residuals:
        r = residuals["hole_in_camera"][index]
        return " ".join(f"{1e3 * v:+.1f}" for v in r) + f" mm (|r| {1e3 * np.linalg.norm(r):.1f} mm)"
    r = residuals["target_pose"][index]
    return f"{1e3 * np.linalg.norm(r[:3]):.1f} mm, {np.degrees(np.linalg.norm(r[3:])):.2f} deg"


def _outlier_lines(result) -> list[str]:
    diagnostics = result.diagnostics
    if not diagnostics.outliers:
        return []
    lines = ["", f"Rejected measurements (leave-one-out chi-square > {diagnostics.outlier_threshold:.2f}, "
                 f"{diagnostics.outlier_dof} dof):"]
    for index in diagnostics.outliers:
        where = result.measurements.describe(index)
        label = where if result.measurements.numbers is not None else f"#{index} {where}"
        lines.append(f"  {label}: residual {residual_text(result, index)}, "
                     f"chi-square {diagnostics.mahalanobis2[index]:.1f}")
    return lines


def _noise_lines(result) -> list[str]:
    """What noise the fit estimated, and (beside it) the robot noise the setup gave: never the latter as estimated."""
    noise = result.diagnostics.noise
    if not noise.get("estimated"):
        return []
    groups = noise.get("estimated_groups")  # None: the points fit, whose one noise is isotropic
    estimated, given = [], []
    if noise.get("isotropic_sigma_m") is not None:
        estimated.append(f"isotropic {1e3 * noise['isotropic_sigma_m']:.2f} mm")
    if "robot_translation_m" in noise:
        robot = f"robot {1e3 * noise['robot_translation_m']:.2f} mm, {1e3 * noise['robot_rotation_rad']:.2f} mrad"
        (estimated if groups is None or any(g.startswith("robot") for g in groups) else given).append(robot)
    target = groups is None or any(g.startswith("target") for g in groups)
    if "corner_sigma_px" in noise and target:
        estimated.append(f"corners {noise['corner_sigma_px']:.3f} px")
    elif "target_covariance_scale" in noise and target:
        estimated.append(f"board-pose covariance x {noise['target_covariance_scale']:.2f}")
    elif "target_translation_m" in noise and target:
        estimated.append("target " + ", ".join(f"{1e3 * v:.2f}" for v in noise["target_translation_m"])
                         + f" mm, {1e3 * noise['target_rotation_rad']:.2f} mrad")
    lines = ["", "Noise estimated from the data: " + "; ".join(estimated)] if estimated else []
    if given:
        lines += ([""] if not lines else []) + ["Noise given in the setup: " + "; ".join(given)]
    return lines


def _warning_lines(result) -> list[str]:
    """The warnings; the undetermined directions are in the NOT DETERMINED lines above."""
    other = [w for w in result.diagnostics.warnings if w.code != "unobservable"]
    return ["", "Warnings:"] + [f"  - {w}" for w in other] if other else []


def _cross_validation_lines(result) -> list[str]:
    if result.cross_validation is None:
        return []
    from .verification import format_cross_validation

    return [""] + format_cross_validation(result.cross_validation)


def robot_model_lines(result) -> list[str]:
    """The calibrated joint origins and snippets (6 decimals); a sentence when not determined."""
    if not result.determined:
        return ["", "Nothing for the robot model: the data do not determine the answer (see NOT DETERMINED above)."]
    if result.robot_model_withheld is not None:
        return [*_robot_model_lines(result), f"  Not for the robot model as it is: {result.robot_model_withheld}."]
    return _robot_model_lines(result)


def _robot_model_lines(result) -> list[str]:
    """The calibrated joint origins and snippets of a determined result (6 decimals)."""
    if result.camera.parent == "base" or hasattr(result.robot_outputs, "board_snippet"):  # camtip handeye's outputs
        return _fixed_camera_lines(result)
    if result.robot_outputs is None:
        lines = ["", "For the robot model:",
                 f"  camera joint (parent: end effector, child: camera frame)  {urdf_origin(result.camera.aMb)}"]
        if result.tooltip is not None:
            lines.append("  xacro  " + " ".join(f"{k}:={v:.6f}" for k, v in result.tip_offsets().items()))
        return lines
    outputs = result.robot_outputs
    spec, joint, camera = outputs.model.spec, outputs.camera_joint, outputs.camera_origin
    from ..se3 import matrix_to_rpy

    values = [*camera[:3, 3], *matrix_to_rpy(camera[:3, :3])]
    lines = ["", f"For the robot model {spec.urdf.name} (files written by --write-* carry full precision):",
             f"  joint {joint.name} ({joint.child} in {joint.parent})  {urdf_origin(camera)}",
             "  camera: {" + ", ".join(f"{k}: {v:.6f}" for k, v in zip(("x", "y", "z", "roll", "pitch", "yaw"),
                                                                      values)) + "}"]
    if outputs.tooltip_origin is not None:
        tooltip = outputs.model.document.joints[spec.tooltip_joint]
        xyz = " ".join(f"{v:.6f}" for v in outputs.tooltip_origin[:3, 3])
        lines.append(f'  joint {tooltip.name} ({tooltip.child} in {tooltip.parent})  <origin xyz="{xyz}"/>'
                     " (its rpy kept)")
    reference = f"the model's {spec.tooltip_frame}" if spec.tooltip_frame else "tooltip_nominal"
    lines += [f"  xacro  {outputs.xacro_args(6)}  (relative to {reference})", f"  {outputs.tf_command(6)}"]
    return lines


def _fixed_camera_lines(result) -> list[str]:
    """Eye-to-hand: the camera joint from the robot base (the model's, with a robot_model), the board on the
    flange, and a static tf line from the base to the camera; eye-in-hand ``camtip handeye`` with a robot_model:
    the model's camera joint from the end effector, the board fixed to the base, the tf line."""
    from ..se3 import matrix_to_quaternion

    board = f"  board on the flange (parent: end effector, child: target)  {urdf_origin(result.target.aMb)}"
    outputs = result.robot_outputs
    if result.camera.parent != "base":
        board = f"  board fixed to the base (parent: robot base, child: target)  {urdf_origin(result.target.aMb)}"
    if outputs is not None:
        joint = outputs.camera_joint
        return ["", f"For the robot model {outputs.model.spec.urdf.name} (files written by --write-* carry full "
                    "precision):",
                f"  joint {joint.name} ({joint.child} in {joint.parent})  {urdf_origin(outputs.camera_origin)}",
                board, f"  {outputs.tf_command(6)}"]
    bMc = result.camera.aMb
    values = [*bMc[:3, 3], *matrix_to_quaternion(bMc[:3, :3])]
    command = ("ros2 run tf2_ros static_transform_publisher "
               + " ".join(f"--{n} {v:.6f}" for n, v in zip(("x", "y", "z", "qx", "qy", "qz", "qw"), values))
               + " --frame-id base_link --child-frame-id camera_link")
    return ["", "For the robot model (camera fixed in the cell; with a robot_model in the setup, --write-urdf "
                "patches its camera joint):",
            f"  camera joint (parent: robot base, child: camera frame)  {urdf_origin(bMc)}", board,
            f"  {command}",
            "  (base_link and camera_link: rename them to your robot's base link and camera frame)"]
