"""The human summary that ``camtip handeye`` prints."""

from __future__ import annotations

import numpy as np

from ..io.result_json import urdf_origin
from .summary import CAMERA_HEADING, pose_lines
from ..uncertainty import pose_parameters


def format_handeye(result) -> str:
    """Camera pose with ±, target pose, per-pose spread with RMS, warnings, URDF snippet."""
    fit, data = result.fit, result.data
    camera = pose_parameters(fit.eMc, fit.camera_covariance)
    target = pose_parameters(fit.bMo, fit.target_covariance)
    lines = [
        f"camtip handeye: {len(data.indices)} poses from {result.folder}",
        "",
        CAMERA_HEADING,
        *pose_lines(camera),
        "",
        "Target in the robot base (bMo)",
        *pose_lines(target),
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
