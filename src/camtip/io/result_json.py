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


def pose_to_dict(aMb: np.ndarray, covariance: np.ndarray | None = None, description: str | None = None) -> dict:
    """A pose as JSON: translation (m), quaternion ``[x, y, z, w]``, URDF rpy and matrix; with its
    covariance (of the right twist ``[v, w]``, m and rad) and the 1-sigma of each parameter."""
    out = {} if description is None else {"description": description}
    if covariance is None:
        from ..se3 import matrix_to_quaternion, matrix_to_rpy

        return {**out, "translation": aMb[:3, 3].tolist(),
                "quaternion_xyzw": matrix_to_quaternion(aMb[:3, :3]).tolist(),
                "rpy": matrix_to_rpy(aMb[:3, :3]).tolist()}
    pose = pose_parameters(aMb, covariance)
    return {**out, "translation": pose.translation.tolist(), "quaternion_xyzw": pose.quaternion_xyzw.tolist(),
            "rpy": pose.rpy.tolist(), "covariance": covariance.tolist(),
            "translation_std": pose.translation_std.tolist(), "rpy_std": pose.rpy_std.tolist(),
            "matrix": aMb.tolist()}


CAMERA_DESCRIPTION = ("pose of the camera frame in the end-effector frame (eMc): p_end_effector = eMc * p_camera; "
                      "covariance of xi in eMc_true = eMc * exp(xi), [v, w], camera frame")
TARGET_DESCRIPTION = ("pose of the {what} in the robot base (bMo): p_base = bMo * p_{short}; covariance of eta in "
                      "bMo_true = bMo * exp(eta), [v, w], {short} frame")


def _target(result, what: str, short: str) -> dict:
    part = result.target
    return pose_to_dict(part.bMo, part.covariance, TARGET_DESCRIPTION.format(what=what, short=short))


def _common(result) -> dict:
    """The keys every calibration writes: the camera, outliers, undetermined directions, warnings."""
    diagnostics = result.diagnostics
    return {
        "schema_version": SCHEMA_VERSION,
        "kind": result.kind,
        "camera_in_end_effector": pose_to_dict(result.eMc, result.covariance, CAMERA_DESCRIPTION),
        "unobservable": [{"kind": d.kind, "twist": d.twist.tolist(), "description": d.description,
                          "information_ratio": d.information_ratio} for d in result.unobservable],
        "determined": result.determined,
        "warnings": [str(w) for w in result.warnings],
        "warning_codes": [w.code for w in result.warnings],
        "residual_mahalanobis2": diagnostics.mahalanobis2.tolist(),
        "outlier_threshold_chi2": diagnostics.outlier_threshold,
        "outlier_test_dof": diagnostics.outlier_dof,
        "noise": diagnostics.noise,
    }


def _spread(result) -> dict:
    """Per pose the target away from ``bMo``; hand-eye poses by file number and file, measurements by index."""
    spread, measurements = result.spread, result.measurements
    poses = [{"index": i, "translation_m": float(t), "rotation_rad": float(r)}
             for i, (t, r) in enumerate(zip(spread.translation_m, spread.rotation_rad))]
    if measurements.numbers is not None:
        for pose, number, (file, _) in zip(poses, measurements.numbers, measurements.sources):
            pose.update(index=number, file=file)
    return {
        "description": "per pose, the target bMe_i * eMc * cMo_i away from target_in_base: "
                       "distance (m, base frame) and rotation angle (rad)",
        "poses": poses,
        "translation_rms_m": spread.translation_rms_m,
        "rotation_rms_rad": spread.rotation_rms_rad,
    }


def handeye_to_dict(result) -> dict:
    """The JSON of ``camtip handeye``: outliers are pose file numbers."""
    numbers = result.measurements.numbers
    document = {
        **_common(result),
        "target_in_base": _target(result, "target (chessboard)", "target"),
        "spread": _spread(result),
        "outliers": [numbers[i] for i in result.outliers],
        "outlier_indices": list(result.outliers),
        "residuals": result.diagnostics.residuals["target_pose"].tolist(),
        "closed_form_camera_in_end_effector": pose_to_dict(result.start_eMc),
    }
    if result.determined:
        document["camera_joint_origin"] = urdf_origin(result.eMc)
    if result.images is not None:
        document["images"] = [record.as_dict() for record in result.images.records]
        document["pixel_sigma_px"] = result.images.pixel_sigma
    return document


def result_to_dict(result) -> dict:
    """The JSON mapping (docs/formats.md) of a :class:`camtip.CalibrationResult`, with extra keys."""
    if result.kind == "handeye":
        return handeye_to_dict(result)
    from ..calibration import camera_shift

    tooltip = result.tooltip
    document = {
        **_common(result),
        "camera_shift_from_nominal": vars(camera_shift(result.eMc, result.setup)),
        "tooltip_in_end_effector": tooltip.in_end_effector.tolist(),
        "tooltip_in_end_effector_covariance": tooltip.covariance.tolist(),
        "tooltip_from_camera": tooltip.from_camera.tolist(),
        "tooltip_from_camera_covariance": tooltip.from_camera_covariance.tolist(),
        "tooltip_from_offsets": tooltip.from_offsets.tolist(),
        "tooltip_from_offsets_covariance": tooltip.from_offsets_covariance.tolist(),
        "tooltip_check_chi2": tooltip.disagreement2,
        "tooltip_in_camera": tooltip.in_camera.tolist(),
        "residuals_m": result.residuals.tolist(),
        "outliers": list(result.outliers),
        "noise_sigma_m": result.noise_sigma_m,
        "measurements": [{"file": f, "line": n} for f, n in result.measurements.sources],
        "camera_joint_origin": urdf_origin(result.eMc),
        "xacro_args": tip_offsets(result),
        **_cross_validation(result),
    }
    if result.target is not None:
        document["part_in_base"] = _target(result, "part frame", "part")
        document["fused_residuals"] = result.fused_residuals.tolist()
        document["spread"] = _spread(result)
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
