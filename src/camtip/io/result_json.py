"""The result JSON (docs/formats.md) and the robot-model snippets printed with it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..uncertainty import pose_parameters
from .files import atomic_write_text

SCHEMA_VERSION = 1


def urdf_origin(aMb: np.ndarray) -> str:
    """``<origin xyz=".." rpy=".."/>`` of a joint whose origin is the pose ``aMb``."""
    from ..se3 import matrix_to_rpy

    xyz = " ".join(f"{v:.6f}" for v in aMb[:3, 3])
    rpy = " ".join(f"{v:.6f}" for v in matrix_to_rpy(aMb[:3, :3]))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def tip_offsets(result) -> dict[str, float]:
    """The xacro arguments ``tip_offset_x/y/z``: calibrated tooltip minus the nominal one (m)."""
    offset = result.tooltip.in_end_effector - result.setup.tooltip_nominal
    return {f"tip_offset_{axis}": float(v) for axis, v in zip("xyz", offset)}


def _part_in_base(result) -> dict:
    """``part_in_base`` (bMo, the part in the robot base) when the fused estimate ran, else nothing."""
    part = getattr(result, "part_in_base", None)
    if part is None:
        return {}
    pose = pose_parameters(part.bMo, part.covariance)
    return {
        "part_in_base": {
            "description": "pose of the part frame in the robot base (bMo): p_base = bMo * p_part; "
                           "covariance of eta in bMo_true = bMo * exp(eta), [v, w], part frame",
            "translation": pose.translation.tolist(),
            "quaternion_xyzw": pose.quaternion_xyzw.tolist(),
            "rpy": pose.rpy.tolist(),
            "covariance": part.covariance.tolist(),
            "translation_std": pose.translation_std.tolist(),
            "rpy_std": pose.rpy_std.tolist(),
            "matrix": part.bMo.tolist(),
        },
        "fused_residuals": None if result.fused_residuals is None else result.fused_residuals.tolist(),
        "outlier_test_dof": result.outlier_dof,
    }


def result_to_dict(result) -> dict:
    """The JSON mapping (docs/formats.md) of a :class:`camtip.CalibrationResult`, with extra keys."""
    from ..calibration import camera_shift

    camera = pose_parameters(result.eMc, result.covariance)
    tooltip = result.tooltip
    document = {
        "schema_version": SCHEMA_VERSION,
        "camera_in_end_effector": {
            "description": "pose of the camera frame in the end-effector frame (eMc): "
                           "p_end_effector = eMc * p_camera",
            "translation": camera.translation.tolist(),
            "quaternion_xyzw": camera.quaternion_xyzw.tolist(),
            "rpy": camera.rpy.tolist(),
            "covariance": result.covariance.tolist(),
            "translation_std": camera.translation_std.tolist(),
            "rpy_std": camera.rpy_std.tolist(),
            "matrix": result.eMc.tolist(),
        },
        "camera_shift_from_nominal": vars(camera_shift(result.eMc, result.setup)),
        "tooltip_in_end_effector": tooltip.in_end_effector.tolist(),
        "tooltip_in_end_effector_covariance": tooltip.covariance.tolist(),
        "tooltip_from_camera": tooltip.from_camera.tolist(),
        "tooltip_from_camera_covariance": tooltip.from_camera_covariance.tolist(),
        "tooltip_from_offsets": tooltip.from_offsets.tolist(),
        "tooltip_from_offsets_covariance": tooltip.from_offsets_covariance.tolist(),
        "tooltip_check_chi2": tooltip.disagreement2,
        "tooltip_in_camera": tooltip.in_camera.tolist(),
        **_part_in_base(result),
        "residuals_m": result.residuals.tolist(),
        "residual_mahalanobis2": result.mahalanobis2.tolist(),
        "outlier_threshold_chi2": result.outlier_threshold,
        "outliers": list(result.outliers),
        "unobservable": [{"twist": d.twist.tolist(), "description": d.description,
                          "information_ratio": d.information_ratio} for d in result.unobservable],
        "warnings": list(result.warnings),
        "noise_sigma_m": result.noise_sigma_m,
        "measurements": [{"file": f, "line": n} for f, n in result.measurements.sources],
        "camera_joint_origin": urdf_origin(result.eMc),
        "xacro_args": tip_offsets(result),
        **_cross_validation(result),
    }
    if getattr(result.setup, "robot", None) is not None:  # the joint origins of the setup's robot model
        from ..robot.outputs import robot_outputs

        outputs = robot_outputs(result.setup.robot, result.eMc, tooltip.in_end_effector, result.setup.tooltip_nominal)
        document.update(outputs.to_dict())
    return document


def _cross_validation(result) -> dict:
    if getattr(result, "cross_validation", None) is None:
        return {}
    from .verify_json import cross_validation_to_dict

    return {"cross_validation": cross_validation_to_dict(result.cross_validation)}


def write_result_json(path: str | Path, result) -> None:
    """Write the result JSON atomically (temporary file renamed into place)."""
    atomic_write_text(path, dumps(result_to_dict(result)) + "\n")


def dumps(value, level: int = 0) -> str:
    """JSON text laid out for people and written at C speed.

    Mappings get one key per line; a list of rows (lists) or of records (mappings) gets
    one compact row per line. ``json.dumps(indent=2)`` gives the same document but runs
    the pure-Python encoder, 3x slower on 1e5 residual rows.
    """
    import json  # here: `camtip solve` without --json never needs it

    pad, inner = "  " * level, "  " * (level + 1)
    if isinstance(value, dict) and value:
        items = [f"{inner}{json.dumps(str(key))}: {dumps(item, level + 1)}" for key, item in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, list) and value and all(isinstance(item, list) for item in value):
        body = json.dumps(value)[1:-1].replace("], [", "],\n" + inner + "[")
        return "[\n" + inner + body + "\n" + pad + "]"
    if isinstance(value, list) and value and all(isinstance(item, dict) for item in value):
        return "[\n" + ",\n".join(inner + json.dumps(item) for item in value) + "\n" + pad + "]"
    return json.dumps(value)
