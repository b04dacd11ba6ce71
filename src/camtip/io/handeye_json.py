"""The JSON of ``camtip handeye``: camera in the end effector, target in the base, spread."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..uncertainty import pose_parameters
from .files import atomic_write_text

SCHEMA_VERSION = 1


def _pose(aMb: np.ndarray, covariance: np.ndarray, description: str) -> dict:
    pose = pose_parameters(aMb, covariance)
    return {
        "description": description,
        "translation": pose.translation.tolist(),
        "quaternion_xyzw": pose.quaternion_xyzw.tolist(),
        "rpy": pose.rpy.tolist(),
        "covariance": covariance.tolist(),
        "translation_std": pose.translation_std.tolist(),
        "rpy_std": pose.rpy_std.tolist(),
        "matrix": aMb.tolist(),
    }


def handeye_to_dict(result) -> dict:
    """The mapping of a :class:`camtip.api.HandEyeResult`."""
    fit, data = result.fit, result.data
    closed = fit.eMc_closed_form
    return {
        "schema_version": SCHEMA_VERSION,
        "camera_in_end_effector": _pose(
            fit.eMc, fit.camera_covariance,
            "pose of the camera frame in the end-effector frame (eMc): p_end_effector = eMc * p_camera; "
            "covariance of xi in eMc_true = eMc * exp(xi), [v, w], camera frame"),
        "target_in_base": _pose(
            fit.bMo, fit.target_covariance,
            "pose of the target in the robot base (bMo): p_base = bMo * p_target; covariance of eta "
            "in bMo_true = bMo * exp(eta), target frame"),
        "spread": {
            "description": "per pose, the target bMe_i * eMc * cMo_i away from target_in_base: "
                           "distance (m, base frame) and rotation angle (rad)",
            "poses": [{"index": k, "robot_file": rf, "camera_file": cf, "translation_m": float(t),
                       "rotation_rad": float(r)}
                      for k, rf, cf, t, r in zip(data.indices, data.robot_files, data.camera_files,
                                                  fit.spread.translation_m, fit.spread.rotation_rad)],
            "translation_rms_m": fit.spread.translation_rms_m,
            "rotation_rms_rad": fit.spread.rotation_rms_rad,
        },
        "closed_form_camera_in_end_effector": {"translation": closed[:3, 3].tolist(),
                                               "matrix": closed.tolist()},
        "noise_estimate": {"translation_m": fit.sigma_translation_m, "rotation_rad": fit.sigma_rotation_rad},
        "warnings": list(fit.warnings),
    }


def write_handeye_json(path: str | Path, result) -> None:
    """Write the hand-eye result JSON atomically."""
    atomic_write_text(path, json.dumps(handeye_to_dict(result), indent=2) + "\n")
