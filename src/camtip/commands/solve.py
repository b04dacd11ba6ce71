"""``camtip solve``: the camera and the tooltip from the widget's lines (and robot poses)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..calibration import calibrate
from ..io.widget_csv import read_measurements
from ..kinds import completed
from ..result import CalibrationWarning
from .setup import load_setup

if TYPE_CHECKING:
    from ..calibration import CalibrationResult


def solve(measurement_paths: list[str | Path], setup_path: str | Path, *,
          cross_validate: bool = False, robot_poses_path: str | Path | None = None) -> CalibrationResult:
    """Read the widget's CSV files and a setup YAML, and calibrate.

    Parameters
    ----------
    cross_validate : bool
        Also predict each measurement by a calibration without it
        (``result.cross_validation``, :func:`camtip.validation.cross_validate`).
    robot_poses_path : path, optional
        The robot pose of each measurement, in order (:mod:`camtip.io.robot_poses`: a plan
        JSON, its configurations CSV or an end-effector pose CSV); refused when the lines
        carry robot tags too, or when the counts differ.

    Returns
    -------
    CalibrationResult
        ``camera.aMb`` is eMc, the pose of the camera in the end-effector frame (m), with the
        covariance of ``xi`` in ``eMc_true = eMc @ exp(xi)``; with a robot model in the setup
        and a determined result, ``robot_outputs`` holds the joint origins.
    """
    setup = load_setup(setup_path)
    measurements = read_measurements(measurement_paths)
    if robot_poses_path is not None:  # poses beside the lines: line i was taken at pose i
        from ..io.robot_poses import read_robot_poses
        from ..robot.robot_poses import attach_robot_poses

        measurements = attach_robot_poses(measurements, read_robot_poses(robot_poses_path), setup)
    if measurements.joints is not None:  # joints,<q>... lines: bMe by forward kinematics
        from ..robot.kinematics import with_robot_poses

        measurements = with_robot_poses(measurements, setup)
    result = calibrate(measurements, setup)
    notes, records = [], {}
    if cross_validate:
        from ..validation import cross_validate as leave_one_out

        if len(result.measurements) < 2:
            notes.append(CalibrationWarning("cross_validation",
                                            "leave-one-out skipped: it needs at least 2 measurements"))
        else:
            records["cross_validation"] = leave_one_out(result)
    return completed(result, warnings=notes, **records)  # with the robot outputs the summary and the JSON print
