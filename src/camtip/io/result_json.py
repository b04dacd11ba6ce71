"""The result JSON (docs/formats.md) of every kind of calibration: one writer, formatting only."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..uncertainty import pose_parameters
from .files import atomic_write_text

SCHEMA_VERSION = 2
"""2 (camtip 0.2): one schema for every kind; 1 (camtip 0.1) is still read."""


def urdf_origin(aMb: np.ndarray) -> str:
    """``<origin xyz=".." rpy=".."/>`` of a joint whose origin is the pose ``aMb``."""
    from ..se3 import matrix_to_rpy

    xyz = " ".join(f"{v:.6f}" for v in aMb[:3, 3])
    rpy = " ".join(f"{v:.6f}" for v in matrix_to_rpy(aMb[:3, :3]))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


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


DESCRIPTIONS = {
    ("end_effector", "camera"): "pose of the camera frame in the end-effector frame (eMc): p_end_effector = eMc * "
                                "p_camera; covariance of xi in eMc_true = eMc * exp(xi), [v, w], camera frame",
    ("base", "part"): "pose of the part frame in the robot base (bMo): p_base = bMo * p_part; covariance of eta in "
                      "bMo_true = bMo * exp(eta), [v, w], part frame",
    ("base", "target"): "pose of the target (chessboard) in the robot base (bMo): p_base = bMo * p_target; "
                        "covariance of eta in bMo_true = bMo * exp(eta), [v, w], target frame",
    ("base", "camera"): "pose of the camera frame in the robot base (bMc, eye-to-hand: the camera fixed in the "
                        "cell): p_base = bMc * p_camera; covariance of xi in bMc_true = bMc * exp(xi), [v, w], "
                        "camera frame",
    ("end_effector", "target"): "pose of the target (board) on the end effector (eMo, eye-to-hand): p_end_effector "
                                "= eMo * p_target; covariance of eta in eMo_true = eMo * exp(eta), [v, w], target "
                                "frame",
}
"""The description of each pose the result JSON holds, by its (parent, child) frames."""
RESIDUAL_KEYS = {"hole_in_camera": "residuals_m", "target_pose": "target_pose_residuals",
                 "hole_in_base": "hole_in_base_residuals_m"}
"""The JSON key of each kind of residual (``Diagnostics.residuals``): one key per meaning."""


def _estimate(pose) -> dict:
    """A :class:`camtip.result.PoseEstimate` as JSON, with its frames."""
    return {**pose_to_dict(pose.aMb, pose.covariance, DESCRIPTIONS[pose.parent, pose.child]),
            "parent": pose.parent, "child": pose.child}


def _measurements(result) -> list[dict]:
    """Per measurement its number (as the summary prints it) and where it came from."""
    sources, numbers = result.measurements.sources, result.numbers
    if result.measurements.numbers is not None:  # pose files: the number is the file's
        return [{"number": n, "file": file} for n, (file, _) in zip(numbers, sources)]
    return [{"number": n, "file": file, "line": line} for n, (file, line) in zip(numbers, sources)]


def _diagnostics(result) -> dict:
    """Outliers (as the summary numbers them), the gross-error test, undetermined directions, warnings."""
    diagnostics = result.diagnostics
    return {
        "outliers": result.outlier_numbers,
        "outlier_indices": list(diagnostics.outliers),
        "residual_mahalanobis2": diagnostics.mahalanobis2.tolist(),
        "outlier_threshold_chi2": diagnostics.outlier_threshold,
        "outlier_test_dof": diagnostics.outlier_dof,
        "unobservable": [{"kind": d.kind, "twist": d.twist.tolist(), "description": d.description,
                          "information_ratio": d.information_ratio} for d in diagnostics.unobservable],
        "warnings": [str(w) for w in diagnostics.warnings],
        "warning_codes": [w.code for w in diagnostics.warnings],
        "noise": diagnostics.noise,
        **({"scale_tests": diagnostics.scale_tests} if diagnostics.scale_tests else {}),
        **{RESIDUAL_KEYS[name]: rows.tolist() for name, rows in diagnostics.residuals.items()},
    }


def _tooltip(tooltip) -> dict:
    return {
        "tooltip_in_end_effector": tooltip.in_end_effector.tolist(),
        "tooltip_in_end_effector_covariance": tooltip.covariance.tolist(),
        "tooltip_from_camera": tooltip.from_camera.tolist(),
        "tooltip_from_camera_covariance": tooltip.from_camera_covariance.tolist(),
        "tooltip_from_offsets": tooltip.from_offsets.tolist(),
        "tooltip_from_offsets_covariance": tooltip.from_offsets_covariance.tolist(),
        "tooltip_check_chi2": tooltip.disagreement2,
        "tooltip_in_camera": tooltip.in_camera.tolist(),
    }


def _setup_points(points) -> dict:
    """``setup_points``: each setup point estimated with the camera, m (covariance m^2, in ``frame``)."""
    return {"setup_points": {p.name: {"frame": p.frame, "nominal": np.asarray(p.nominal).tolist(),
                                      "value": np.asarray(p.value).tolist(), "std": p.std.tolist(),
                                      "covariance": np.asarray(p.covariance).tolist(),
                                      "prior_std_m": p.prior_std_m} for p in points}}


def _intrinsics(refined) -> dict:
    """``intrinsics``: those estimated with the camera (``handeye --refine-intrinsics``), by name (px; unitless)."""
    return {"names": list(refined.names), "value": refined.value.tolist(), "std": refined.std.tolist(),
            "covariance": refined.covariance.tolist(), "start": refined.start.tolist(), "prior": refined.prior,
            "corner_sigma_px": refined.pixel_sigma, "reprojection_rms_px": refined.rms_px, "source": refined.source}


def _robot_model(result) -> dict:
    """The joint origins for the robot model; only when the data determine the answer."""
    if not result.determined:
        return {}
    if result.robot_outputs is not None:
        return result.robot_outputs.to_dict()
    document = {"camera_joint_origin": urdf_origin(result.camera.aMb)}
    if result.tooltip is not None:
        document["xacro_args"] = result.tip_offsets()
    return document


def _sections(result) -> dict:
    """The keys of what this kind of calibration estimated beside the camera."""
    document = {}
    if result.tooltip is not None:
        document.update(_tooltip(result.tooltip), tooltip_nominal=result.setup.tooltip_nominal.tolist())
    if result.setup_points:
        document.update(_setup_points(result.setup_points))
    if result.target is not None:
        document[f"target_in_{result.target.parent}"] = _estimate(result.target)
    if result.spread is not None:
        document["spread"] = _spread(result)
    if result.start_eMc is not None:
        document[f"closed_form_camera_in_{result.camera.parent}"] = pose_to_dict(result.start_eMc)
    if result.images is not None:
        document["images"] = [record.as_dict() for record in result.images.records]
        document["pixel_sigma_px"] = result.images.pixel_sigma
    if result.intrinsics_used is not None:
        document["intrinsics_used"] = result.intrinsics_used
    if result.intrinsics is not None:
        document["intrinsics"] = _intrinsics(result.intrinsics)
    if result.cross_validation is not None:
        from .verify_json import cross_validation_to_dict

        document["cross_validation"] = cross_validation_to_dict(result.cross_validation)
    return document


def _spread(result) -> dict:
    """Per measurement (by its number) the target away from ``bMo``."""
    spread = result.spread
    poses = [{"number": n, "translation_m": float(t), "rotation_rad": float(r)}
             for n, t, r in zip(result.numbers, spread.translation_m, spread.rotation_rad)]
    if result.camera.parent == "base":  # eye-to-hand
        text = "the target eMb_i * bMc * cMo_i away from target_in_end_effector: distance (m, end-effector frame)"
    else:
        text = "the target bMe_i * eMc * cMo_i away from target_in_base: distance (m, base frame)"
    return {
        "description": f"per pose, {text} and rotation angle (rad)",
        "poses": poses,
        "translation_rms_m": spread.translation_rms_m,
        "rotation_rms_rad": spread.rotation_rms_rad,
    }


def result_to_dict(result) -> dict:
    """The result JSON (docs/formats.md) of any :class:`camtip.CalibrationResult`: it formats, never computes."""
    shift = result.shift_from_nominal()
    return {
        "schema_version": SCHEMA_VERSION,
        "kind": result.kind,
        "determined": result.determined,
        "undetermined_reasons": result.undetermined_reasons,
        "robot_model_withheld": result.robot_model_withheld,
        f"camera_in_{result.camera.parent}": _estimate(result.camera),
        **({} if shift is None else {"camera_shift_from_nominal": vars(shift)}),
        **_diagnostics(result),
        **_sections(result),
        "measurements": _measurements(result),
        **_robot_model(result),
    }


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
