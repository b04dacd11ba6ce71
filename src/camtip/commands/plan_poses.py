"""``camtip plan --poses``: robot poses in front of the hole, and their motion files."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import InputError
from .outputs import check_outputs
from .setup import load_setup

if TYPE_CHECKING:
    from ..model import Setup


MAX_PLANNED_POSES = 200
"""``camtip plan --poses N`` accepts 1 <= N <= this."""


def plan_poses(setup_path: str | Path, poses: int, *, json_path: str | Path | None = None,
               out_path: str | Path | None = None, seed: int = 0, urscript_path: str | Path | None = None,
               trajectory_path: str | Path | None = None, waypoints_path: str | Path | None = None):
    """Plan the robot poses of a fused calibration: ``poses`` orientations in front of the hole.

    See :mod:`camtip.planning.pose_plan` and ``docs/plan-poses.md``.

    Parameters
    ----------
    setup_path : path
        Setup YAML with ``robot_model`` and ``plan_poses``; without ``localization_noise``,
        :data:`camtip.model.DEFAULT_LOCALIZATION_NOISE` is assumed (with a warning).
    poses : int
        Number of poses, 1 <= poses <= :data:`MAX_PLANNED_POSES`.
    json_path : path, optional
        Write the plan JSON (:mod:`camtip.io.pose_plan_files`) there, atomically.
    out_path : path, optional
        Write the configurations CSV (header: joint names; one row per pose, rad) there.
    seed : int
        The same inputs and seed give the same plan.
    urscript_path, trajectory_path, waypoints_path : path, optional
        Write the motion through the stops (:mod:`camtip.io.motion_files`) there: a UR
        program, a ROS ``trajectory_msgs/JointTrajectory`` YAML, a waypoints CSV.

    Returns
    -------
    camtip.planning.pose_plan.PosePlan

    Raises
    ------
    InputError
        A bad count, a setup without ``plan_poses``, an output that names an input, or no
        reachable pose.
    """
    from ..io.pose_plan_files import write_pose_plan_json
    from ..model import DEFAULT_LOCALIZATION_NOISE
    from ..planning.pose_plan import plan_robot_poses

    if not 1 <= poses <= MAX_PLANNED_POSES:
        raise InputError("bad number of poses", expected=f"1 <= --poses <= {MAX_PLANNED_POSES}", found=str(poses))
    setup = load_setup(setup_path)
    if setup.plan_poses is None:
        raise InputError("the setup has no plan_poses section", path=str(setup_path),
                         expected="plan_poses: {part_in_base: {translation_m: [x, y, z], quaternion_xyzw: "
                                  "[qx, qy, qz, qw]}, approach_in_part: [0, 0, -1], max_tilt_deg: 25}",
                         found="no such key")
    check_outputs({"--json": json_path, "--out": out_path, "--urscript": urscript_path,
                   "--trajectory": trajectory_path, "--waypoints": waypoints_path}, setups=[setup_path])
    if setup.localization_noise is None:
        setup.localization_noise = DEFAULT_LOCALIZATION_NOISE
        setup.warnings.append("the setup gives no localization_noise: the UR10e cell's (3, 1, 1 mm along the "
                              "camera axes, 0.0035 rad) is assumed for the prediction")
    result = plan_robot_poses(setup, poses, seed=seed)
    csv_header = (f"camtip plan --poses {poses}: joint values (rad; m for a prismatic joint), one row per pose, "
                  f"in order\nrun each, align the tooltip with the hole, save one widget line per pose\n"
                  f"then: camtip solve LINES.csv --setup {Path(setup_path).name} --robot-poses THIS_FILE")
    _write_plan_files(result, setup, f"camtip plan --poses {poses}", setup_path, csv_header,
                     lambda path: write_pose_plan_json(path, result), out_path=out_path, json_path=json_path,
                     urscript_path=urscript_path, trajectory_path=trajectory_path, waypoints_path=waypoints_path)
    return result


def _write_plan_files(result, setup: Setup, command: str, setup_path, csv_header: str, write_json, *, out_path,
                     json_path, urscript_path, trajectory_path, waypoints_path, board_views: bool = False) -> None:
    """The files a plan was asked for, after every output was checked: the configurations CSV (``--out``,
    with ``csv_header``), the JSON (``write_json(path)``) and the motion files, headed by ``command``."""
    from ..io.robot_poses import write_configurations_csv

    if out_path is not None:
        write_configurations_csv(out_path, result.joint_names, result.configurations, csv_header)
    if json_path is not None:
        write_json(json_path)
    _write_motion(result.motion, setup, urscript_path, trajectory_path, waypoints_path,
                  f"{command}: the motion from the start through every stop and back (setup {Path(setup_path).name})",
                  board_views=board_views)


def _write_motion(motion, setup: Setup, urscript_path, trajectory_path, waypoints_path, header: str,
                  board_views: bool = False) -> None:
    """The motion files asked for (:mod:`camtip.io.motion_files`)."""
    if motion is None or all(p is None for p in (urscript_path, trajectory_path, waypoints_path)):
        return
    from ..io.motion_files import BOARD_VIEW_STOP_TASK, TOUCH_STOP_TASK, write_motion_files

    write_motion_files(motion, urscript=urscript_path, trajectory=trajectory_path, waypoints=waypoints_path,
                       joint_speed_rad_s=setup.cell.joint_speed_rad_s, tool_speed_m_s=setup.cell.tool_speed_m_s,
                       header=header, stop_task=BOARD_VIEW_STOP_TASK if board_views else TOUCH_STOP_TASK)


def pose_plan_text(result, **paths) -> str:
    from ..report.pose_plan import format_pose_plan

    return format_pose_plan(result, **paths)
