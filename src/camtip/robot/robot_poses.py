"""Robot poses read beside the widget's lines, put onto the measurements (``solve --robot-poses``).

Pose ``i`` of the file goes with measurement ``i``. Joint values are put into the model's
joint order by their names (the file's columns may come in any order); the forward
kinematics then runs where the ``joints,...`` tags of the lines would have it
(:func:`camtip.robot.kinematics.with_robot_poses`), so that the calibration is the same as
with tagged lines. End-effector poses become ``bMe`` as the ``oMe`` tag does.
"""

from __future__ import annotations

import numpy as np

from ..errors import MeasurementError
from ..model import Measurements, RobotPoses, Setup

PLAN_OFFSET_SIGMAS = 3.0
"""Offsets further than this many robot-pose sigmas from a plan's are warned about."""


def _robot_tags(measurements: Measurements) -> str | None:
    if measurements.bMe is not None:
        return "oMe"
    if measurements.joints is not None:
        return "joints"
    return None


def joints_in_model_order(poses: RobotPoses, setup: Setup) -> np.ndarray:
    """The joint values (N, nv) of ``poses`` in the setup model's joint order.

    Raises
    ------
    MeasurementError
        When the file's joint names are not exactly the model's moving joints.
    SetupError, RobotModelError
        When the setup has no usable robot model.
    """
    from .inverse_kinematics import load_chain
    from .kinematics import urdf_path_of

    urdf, frame = urdf_path_of(setup)
    model_names = load_chain(urdf, frame).joint_names
    missing = [n for n in model_names if n not in poses.joint_names]
    extra = [n for n in poses.joint_names if n not in model_names]
    if missing or extra:
        found = "; ".join(part for part in (("missing " + ", ".join(missing)) if missing else "",
                                            ("unknown " + ", ".join(extra)) if extra else "") if part)
        raise MeasurementError(f"the joint names do not match the joints of {urdf.name}", path=poses.path,
                               line=poses.header_line,
                               expected="the model's joints: " + ", ".join(model_names), found=found[:200])
    columns = [poses.joint_names.index(n) for n in model_names]
    return poses.joints[:, columns]


def attach_robot_poses(measurements: Measurements, poses: RobotPoses, setup: Setup) -> Measurements:
    """The measurements with the robot pose of each: ``joints`` (model order) or ``bMe``.

    Raises
    ------
    MeasurementError
        When the lines already carry robot tags (two sources for one pose: refused rather
        than silently preferring one), or when the counts differ (saying both).
    """
    tags = _robot_tags(measurements)
    if tags is not None:
        raise MeasurementError(
            f"the widget's lines already carry robot poses ({tags} tags): give the poses either in the lines "
            "or with --robot-poses, not both", path=poses.path,
            expected="lines without oMe/joints tags", found=f"{tags} tags from {measurements.describe(0)}")
    if len(poses) != len(measurements):
        raise MeasurementError(
            f"{len(poses)} robot poses for {len(measurements)} measurements", path=poses.path,
            expected=f"{len(measurements)} robot poses, one per measurement line in order",
            found=f"{len(poses)} poses")
    warnings = list(measurements.warnings) + list(poses.warnings)
    if poses.planned_offsets is not None:
        warnings += _plan_offset_warnings(measurements, poses, setup)
    if poses.kind == "end_effector":
        return Measurements(measurements.offsets, measurements.cMo, measurements.sources, warnings,
                            bMe=np.array(poses.bMe))
    joints = joints_in_model_order(poses, setup)
    return Measurements(measurements.offsets, measurements.cMo, measurements.sources, warnings,
                        joints=[row.copy() for row in joints])


def _plan_offset_warnings(measurements: Measurements, poses: RobotPoses, setup: Setup) -> list[str]:
    """Offsets far from the plan's: the robot may not have been at the planned configuration."""
    gaps = np.linalg.norm(measurements.offsets - poses.planned_offsets, axis=1)
    limit = PLAN_OFFSET_SIGMAS * setup.robot_pose_noise.translation_m
    far = np.flatnonzero(gaps > limit)
    if not len(far):
        return []
    listed = ", ".join(str(i) for i in far[:10]) + (", ..." if len(far) > 10 else "")
    return [f"{len(far)} measurement(s) ({listed}) have offsets up to {1e3 * gaps.max():.1f} mm from the plan's: "
            "if the controller moved the robot to apply an offset, the robot was not at the planned configuration "
            "when the line was saved and the fused estimate will not fit; record the pose at each save instead "
            "(an end-effector pose CSV, tx,ty,tz,qx,qy,qz,qw)"]
