"""The human summary that ``camtip handeye`` prints."""

from __future__ import annotations

import numpy as np

from ..io.result_json import urdf_origin
from ..uncertainty import pose_parameters


def _row(values, stds, scale, unit, digits) -> str:
    return "  ".join(f"{scale * v:+.{digits}f} ± {scale * s:.{digits}f}" for v, s in zip(values, stds)) + f"  {unit}"


def format_handeye(result) -> str:
    """Camera pose with ±, target pose, per-pose spread with RMS, warnings, URDF snippet."""
    fit, data = result.fit, result.data
    camera = pose_parameters(fit.eMc, fit.camera_covariance)
    target = pose_parameters(fit.bMo, fit.target_covariance)
    lines = [
        f"camtip handeye: {len(data.indices)} poses from {result.folder}",
        "",
        "Camera pose in the end-effector frame (eMc: where the camera frame sits, seen from the end effector)",
        "  xyz        " + _row(camera.translation, camera.translation_std, 1e3, "mm", 2),
        "  rpy        " + _row(camera.rpy, camera.rpy_std, 180 / np.pi, "deg (URDF: Rz(yaw) Ry(pitch) Rx(roll))", 3),
        "  quaternion " + "  ".join(f"{q:+.6f}" for q in camera.quaternion_xyzw) + "  (x, y, z, w)",
        "",
        "Target in the robot base (bMo)",
        "  xyz        " + _row(target.translation, target.translation_std, 1e3, "mm", 2),
        "  rpy        " + _row(target.rpy, target.rpy_std, 180 / np.pi, "deg", 3),
        "",
        "Spread of the target over the poses (bMe_i eMc cMo_i away from bMo)",
    ]
    for k, t, r in zip(data.indices, fit.spread.translation_m, fit.spread.rotation_rad):
        lines.append(f"  pose {k:3d}: {1e3 * t:7.3f} mm  {np.degrees(r):7.4f} deg")
    lines.append(f"  RMS     : {1e3 * fit.spread.translation_rms_m:7.3f} mm  "
                 f"{np.degrees(fit.spread.rotation_rms_rad):7.4f} deg")
    if fit.warnings:
        lines += ["", "Warnings:"] + [f"  - {w}" for w in fit.warnings]
    lines += ["", "For the robot model:",
              f"  camera joint (parent: end effector, child: camera frame)  {urdf_origin(fit.eMc)}"]
    return "\n".join(lines)
