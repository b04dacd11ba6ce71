"""The human summary that ``camtip solve`` and ``camtip handeye`` print."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..calibration import camera_shift
from ..io.result_json import tip_offsets, urdf_origin
from ..uncertainty import pose_parameters


def _vector(values, stds, scale: float, unit: str, digits: int) -> str:
    return "  ".join(f"{scale * v:+.{digits}f} ± {scale * s:.{digits}f}" for v, s in zip(values, stds)) + f"  {unit}"


CAMERA_HEADING = "Camera pose in the end-effector frame (eMc: where the camera frame sits, seen from the end effector)"


def pose_lines(parameters) -> list[str]:
    """xyz (mm), URDF rpy (deg) with their ± and the quaternion of a :class:`PoseParameters`."""
    return [
        "  xyz        " + _vector(parameters.translation, parameters.translation_std, 1e3, "mm", 2),
        "  rpy        " + _vector(parameters.rpy, parameters.rpy_std, 180 / np.pi,
                                  "deg (URDF: Rz(yaw) Ry(pitch) Rx(roll))", 3),
        "  quaternion " + "  ".join(f"{q:+.6f}" for q in parameters.quaternion_xyzw) + "  (x, y, z, w)",
    ]


def format_summary(result) -> str:
    """Multi-line text: camera pose with ±, tooltip with ±, residuals, outliers, warnings, snippets."""
    if result.kind == "handeye":
        return format_handeye(result)
    camera = pose_parameters(result.camera.aMb, result.camera.covariance)
    shift = camera_shift(result.camera.aMb, result.setup)
    tooltip = result.tooltip
    tip_std = np.sqrt(np.diag(tooltip.covariance))
    kept = int(result.inliers.sum())
    lines = [
        f"camtip: {len(result.measurements)} measurements, {kept} used, "
        f"residual RMS {1e3 * result.residual_rms_m:.2f} mm",
        "",
        CAMERA_HEADING,
        *pose_lines(camera),
        f"  moved {1e3 * shift.translation_m:.1f} mm and {np.rad2deg(shift.rotation_rad):.2f} deg from "
        f"camera_nominal ({shift.translation_sigmas:.1f} and {shift.rotation_sigmas:.1f} x the mounting tolerance)",
        "",
        "Tooltip in the end-effector frame",
        "  xyz        " + _vector(tooltip.in_end_effector, tip_std, 1e3, "mm", 2),
        "  from the camera  " + "  ".join(f"{1e3 * v:+.2f}" for v in tooltip.from_camera)
        + " mm; from the offsets " + "  ".join(f"{1e3 * v:+.2f}" for v in tooltip.from_offsets)
        + f" mm (agreement chi-square {tooltip.disagreement2:.2f}, 3 dof)",
        "Tooltip in the camera frame (mean of the measured holes)",
        "  xyz        " + "  ".join(f"{1e3 * v:+.2f}" for v in tooltip.in_camera) + "  mm",
    ]
    part = getattr(result, "part_in_base", None)
    if part is not None:
        pose = pose_parameters(part.bMo, part.camera.covariance)
        lines += ["", "Part pose in the robot base (bMo, fused with the recorded robot poses)",
                  "  xyz        " + _vector(pose.translation, pose.translation_std, 1e3, "mm", 2),
                  "  rpy        " + _vector(pose.rpy, pose.rpy_std, 180 / np.pi, "deg", 3)]
    if result.diagnostics.outliers:
        dof = getattr(result, "outlier_dof", 3)
        lines += ["", f"Rejected measurements (leave-one-out chi-square > {result.diagnostics.outlier_threshold:.2f}, {dof} dof):"]
        for index in result.diagnostics.outliers:
            r = result.diagnostics.residuals[RESIDUALS_KEY][index]
            lines.append(f"  #{index} {result.measurements.describe(index)}: residual "
                         + " ".join(f"{1e3 * v:+.1f}" for v in r)
                         + f" mm (|r| {1e3 * np.linalg.norm(r):.1f} mm, chi-square {result.diagnostics.mahalanobis2[index]:.1f})")
    lines += _warning_lines(result)
    if getattr(result, "cross_validation", None) is not None:
        from .verification import format_cross_validation

        lines += [""] + format_cross_validation(result.cross_validation)
    if getattr(result.setup, "robot", None) is not None:
        return "\n".join(lines + robot_model_lines(result))
    offsets = tip_offsets(result)
    lines += [
        "",
        "For the robot model:",
        f"  camera joint (parent: end effector, child: camera frame)  {urdf_origin(result.camera.aMb)}",
        "  xacro  " + " ".join(f"{k}:={v:.6f}" for k, v in offsets.items()),
    ]
    return "\n".join(lines)


def robot_model_lines(result) -> list[str]:
    """The calibrated joint origins and snippets for the setup's robot model (6 decimals)."""
    from ..robot.outputs import robot_outputs
    from ..se3 import matrix_to_rpy

    setup = result.setup
    outputs = robot_outputs(setup.robot, result.camera.aMb, result.tooltip.in_end_effector, setup.tooltip_nominal)
    spec, joint = outputs.model.spec, outputs.camera_joint
    camera = outputs.camera_origin
    rpy = matrix_to_rpy(camera[:3, :3])
    lines = ["", f"For the robot model {spec.urdf.name} (files written by --write-* carry full precision):",
             f"  joint {joint.name} ({joint.child} in {joint.parent})  {urdf_origin(camera)}",
             "  camera: {" + ", ".join(f"{k}: {v:.6f}" for k, v in zip(("x", "y", "z", "roll", "pitch", "yaw"),
                                                                      [*camera[:3, 3], *rpy])) + "}"]
    if outputs.tooltip_origin is not None:
        tooltip = outputs.model.document.joints[spec.tooltip_joint]
        xyz = " ".join(f"{v:.6f}" for v in outputs.tooltip_origin[:3, 3])
        lines.append(f'  joint {tooltip.name} ({tooltip.child} in {tooltip.parent})  <origin xyz="{xyz}"/>'
                     " (its rpy kept)")
    reference = f"the model's {spec.tooltip_frame}" if spec.tooltip_frame else "tooltip_nominal"
    lines += [f"  xacro  {outputs.xacro_args(6)}  (relative to {reference})",
              f"  {outputs.tf_command(6)}"]
    return lines


def _warning_lines(result) -> list[str]:
    lines = []
    if result.diagnostics.unobservable:
        lines += ["", f"Not determined by these data ({len(result.diagnostics.unobservable)} direction(s)):"]
        lines += [f"  - {d.description}" for d in result.diagnostics.unobservable]
    other = [w for w in result.diagnostics.warnings if w.code != "unobservable"]
    if other:
        lines += ["", "Warnings:"] + [f"  - {w}" for w in other]
    return lines


def format_handeye(result) -> str:
    """Camera pose with ±, target pose, per-pose spread with RMS, outliers, warnings, URDF snippet."""
    measurements, spread = result.measurements, result.spread
    numbers = measurements.numbers
    camera = pose_parameters(result.camera.aMb, result.camera.covariance)
    target = pose_parameters(result.target.aMb, result.target.covariance)
    kept = int(result.inliers.sum())
    folder = f" from {Path(measurements.sources[0][0]).parent}" if measurements.sources else ""
    lines = [f"camtip handeye: {len(measurements)} poses{folder}, {kept} used", ""]
    if result.determined:
        lines += [CAMERA_HEADING, *pose_lines(camera)]
    else:
        lines += [CAMERA_HEADING + " -- NOT DETERMINED by these data, do not use it:",
                  "  xyz        " + "  ".join(f"{1e3 * v:+.2f}" for v in camera.translation) + "  mm (undetermined)"]
    lines += ["", "Target in the robot base (bMo)", *pose_lines(target), "",
              "Spread of the target over the poses (bMe_i eMc cMo_i away from bMo)"]
    outliers = set(result.diagnostics.outliers)
    for i, (t, r) in enumerate(zip(spread.translation_m, spread.rotation_rad)):
        mark = "  rejected" if i in outliers else ""
        lines.append(f"  pose {numbers[i]:3d}: {1e3 * t:7.3f} mm  {np.degrees(r):7.4f} deg{mark}")
    lines.append(f"  RMS     : {1e3 * spread.translation_rms_m:7.3f} mm  {np.degrees(spread.rotation_rms_rad):7.4f} deg")
    if result.diagnostics.outliers:
        lines += ["", f"Rejected poses (leave-one-out chi-square > {result.diagnostics.outlier_threshold:.2f}, "
                      f"{result.diagnostics.outlier_dof} dof): " + ", ".join(str(numbers[i]) for i in result.diagnostics.outliers)]
    noise = result.diagnostics.noise
    if noise.get("estimated"):
        lines += ["", "Noise estimated from the data: robot "
                  f"{1e3 * noise['robot_translation_m']:.2f} mm, {1e3 * noise['robot_rotation_rad']:.2f} mrad"]
    lines += _warning_lines(result)
    if result.determined:
        lines += ["", "For the robot model:",
                  f"  camera joint (parent: end effector, child: camera frame)  {urdf_origin(result.camera.aMb)}"]
    else:
        lines += ["", "No joint origin for the robot model: the data do not determine the camera pose."]
    return "\n".join(lines)
