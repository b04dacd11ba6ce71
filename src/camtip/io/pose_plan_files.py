"""The JSON of ``camtip plan --poses N --json`` (the configurations CSV is in :mod:`camtip.io.robot_poses`).

Keys: ``kind`` (``"touch"``: a plan of tooltip touches; ``camtip simulate --plan``
dispatches on it), ``setup`` (the setup file's absolute path), ``configurations`` (N joint vectors, rad/m, the order of ``joint_names``),
``joint_names``, ``end_effector_in_base`` (N ``{translation, quaternion_xyzw}``: the forward
kinematics of the configurations, URDF root frame, m), ``offsets`` (N x 3, m, end-effector
frame), ``predicted_std`` (``camera_rotation_rad``, ``camera_translation_m``, ``tooltip_m``:
per axis of the end-effector frame), ``random_orientations`` and
``random_turned_orientations`` (the same prediction for random orientations, with how they
were drawn), ``stops`` (per stop, :mod:`camtip.robot.cell`: ``pixel_box``, ``depth_m``,
``clearance_m``, ``nearest``, ``largest_joint_move`` and its joint), ``motion`` (the
waypoints from the start through every stop and back, :mod:`camtip.robot.motion`), and the
details: orientations, inverse-kinematics starts, unreachable candidates, the geometry
assumed, the camera covariance, warnings.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import se3
from .files import atomic_write_text


def _std(predicted) -> dict:
    return {"camera_rotation_rad": predicted.camera_rotation_rad.tolist(),
            "camera_translation_m": predicted.camera_translation_m.tolist(),
            "tooltip_m": predicted.tooltip_m.tolist()}


def _pose(aMb: np.ndarray) -> dict:
    return {"translation": aMb[:3, 3].tolist(), "quaternion_xyzw": se3.matrix_to_quaternion(aMb[:3, :3]).tolist()}


def _comparison(random) -> dict:
    return {"predicted_std": _std(random.predicted), "description": random.description, "draws": random.draws,
            "seed": random.seed, "turn_range_rad": random.turn_range_rad,
            "camera_rotation_total_rad": {"median": float(np.median(random.rotation_totals_rad)),
                                          "min": float(np.min(random.rotation_totals_rad)),
                                          "max": float(np.max(random.rotation_totals_rad))}}


def pose_plan_to_dict(plan) -> dict:
    """The plan JSON of a :class:`camtip.planning.pose_plan.PosePlan`."""
    geometry = plan.geometry
    return {
        "kind": "touch",
        "setup": None if plan.setup.path is None else str(Path(plan.setup.path).resolve()),
        "configurations": plan.configurations.tolist(),
        "joint_names": list(plan.joint_names),
        "end_effector_in_base": [_pose(m) for m in plan.bMe],
        "offsets": plan.offsets.tolist(),
        "predicted_std": _std(plan.predicted),
        "random_orientations": _comparison(plan.random),
        "random_turned_orientations": _comparison(plan.random_turned),
        "improvement_over_random": plan.improvement,
        "frame": "predicted_std per axis of the end-effector frame (rad, m); poses: end effector in the URDF "
                 "root frame; configurations in the order of joint_names (rad, m for a prismatic joint)",
        "orientations": [{"tilt_deg": float(np.degrees(t)), "azimuth_deg": float(np.degrees(a)),
                          "turn_deg": float(np.degrees(u))}
                         for t, a, u in zip(plan.tilt_rad, plan.azimuth_rad, plan.turn_rad)],
        "ik_starts": list(plan.starts),
        "unreachable": [{"tilt_deg": float(np.degrees(u.tilt_rad)), "azimuth_deg": float(np.degrees(u.azimuth_rad)),
                         "turn_deg": float(np.degrees(u.turn_rad)), "error": u.error, "attempts": u.attempts}
                        for u in plan.unreachable],
        "candidates": plan.candidates,
        "part_in_base": _pose(geometry.bMo),
        "hole_in_base": geometry.hole_in_base.tolist(),
        "approach_in_base": geometry.approach_in_base.tolist(),
        "tooltip_axis_in_end_effector": geometry.tooltip_axis.tolist(),
        "max_tilt_deg": float(np.degrees(geometry.max_tilt_rad)),
        "covariance_xi": plan.predicted.covariance.tolist(),
        "unobservable": [{"kind": d.kind, "twist": d.twist.tolist(), "description": d.description,
                          "information_ratio": d.information_ratio} for d in plan.predicted.unobservable],
        "stops": [_check(c) for c in plan.checks],
        "motion": None if plan.motion is None else _motion(plan.motion),
        "warnings": list(plan.warnings),
    }


def _check(check) -> dict:
    """The per-stop checks: the part's pixel box (u_min, v_min, u_max, v_max; null without intrinsics) and depth,
    the clearance and what it is to, the largest joint move from the stop before."""
    return {"passed": check.passed, "pixel_box": None if check.pixel_box is None else list(check.pixel_box),
            "depth_m": None if check.depth_m is None else list(check.depth_m),
            "clearance_m": check.clearance_m if np.isfinite(check.clearance_m) else None,
            "nearest": check.nearest, "largest_joint_move": check.largest_move_rad,
            "largest_joint_move_joint": check.largest_move_joint}


def _motion(motion) -> dict:
    return {"waypoints": [{"kind": w.kind, "stop": w.stop, "move": w.move, "time_s": w.time_s,
                           "positions": w.joints.tolist()} for w in motion.waypoints],
            "samples_checked": motion.samples,
            "clearance_m": motion.clearance_m if np.isfinite(motion.clearance_m) else None,
            "nearest": motion.nearest}


def write_pose_plan_json(path: str | Path, plan) -> None:
    """Write :func:`pose_plan_to_dict` atomically."""
    atomic_write_text(path, json.dumps(pose_plan_to_dict(plan), indent=2) + "\n")


def read_plan_document(path: str | Path) -> dict:
    """The mapping of a plan JSON (``camtip simulate --plan``), ``kind`` defaulting to ``"touch"``.

    Raises
    ------
    InputError
        When the file cannot be read or is not a JSON object.
    """
    from ..errors import InputError
    from .files import read_text

    text = read_text(path, InputError)
    try:
        document = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"not JSON ({exc.msg})", path=str(path), line=exc.lineno,
                         expected="the JSON of camtip plan --json") from exc
    if not isinstance(document, dict):
        raise InputError("not a plan JSON", path=str(path), expected="a JSON object with configurations",
                         found=type(document).__name__)
    document.setdefault("kind", "touch")
    return document
