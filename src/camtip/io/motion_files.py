"""The motion of a plan in the forms robot controllers run: URScript, a ROS JointTrajectory, a CSV.

Each writes every waypoint of a :class:`camtip.robot.motion.Motion` (the start, per stop the
approach, the stop and the retreat, the end), joint values in rad (m for a prismatic joint)
in the model's joint order:

- ``--urscript``: a UR program ``def camtip_plan(): ... end``. Joint-space moves are
  ``movej([q1, ..., q6], a=A, v=V)``; the straight moves along the tool axis are
  ``movel([q1, ..., q6], a=A, v=V)`` (URScript takes joint positions for ``movel`` too,
  moving the tool in a straight line to their pose); at each stop ``popup(...)`` blocks until
  the operator has aligned the tooltip with the widget, saved the line and pressed Continue.
  The joint values must be in the controller's joint order (the model's order; the UR's is
  base, shoulder, elbow, wrist 1, 2, 3).
- ``--trajectory``: a ``trajectory_msgs/JointTrajectory`` as YAML (``joint_names``, ``points``
  with ``positions`` and ``time_from_start: {sec, nanosec}``), times at the cell's speeds; it
  does not pause at the stops (for a rehearsal in simulation, or run segment by segment).
- ``--waypoints``: a CSV, header the joint names then ``kind,stop,move,time_s``.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from .files import atomic_write_text

URSCRIPT_JOINT_ACCELERATION = 1.0
"""``a`` of the ``movej`` commands, rad/s^2."""
URSCRIPT_TOOL_ACCELERATION = 0.5
"""``a`` of the ``movel`` commands, m/s^2."""


def _joints(values) -> str:
    return "[" + ", ".join(f"{v:.6f}" for v in values) + "]"


TOUCH_STOP_TASK = "align the tooltip with the hole with the widget, save the line"
"""What the operator does at a stop of a touch plan (the URScript popup)."""
BOARD_VIEW_STOP_TASK = "save the image (image-{number}.png) and the robot pose (pose_fPe_{number}.yaml)"
"""What the operator does at a stop of a board-view plan; ``{number}`` is the stop's number, from 1 as the plan's
files are numbered (:data:`camtip.planning.board_views.FIRST_NUMBER`)."""


def format_urscript(motion, *, joint_speed_rad_s: float, tool_speed_m_s: float, header: str = "",
                    stop_task: str = TOUCH_STOP_TASK) -> str:
    """The URScript program of a motion (see the module docstring); ``stop_task`` is the popup's request."""
    stops = sum(w.kind == "stop" for w in motion.waypoints)
    lines = [f"# {row}" for row in header.splitlines()] if header else []
    lines += ["def camtip_plan():", f"  # joints: {', '.join(motion.joint_names)} (rad)"]
    for w in motion.waypoints:
        if w.move == "line":
            lines.append(f"  movel({_joints(w.joints)}, a={URSCRIPT_TOOL_ACCELERATION:g}, v={tool_speed_m_s:g})"
                         f"  # {w.kind} {w.stop + 1}")
        else:
            label = w.kind if w.stop is None else f"{w.kind} {w.stop + 1}"
            lines.append(f"  movej({_joints(w.joints)}, a={URSCRIPT_JOINT_ACCELERATION:g}, v={joint_speed_rad_s:g})"
                         f"  # {label}")
        if w.kind == "stop":
            task = stop_task.format(number=w.stop + 1)
            lines.append(f'  popup("camtip stop {w.stop + 1} of {stops}: {task}, then Continue", '
                         f'title="camtip plan", blocking=True)')
    lines.append("end")
    return "\n".join(lines) + "\n"


def trajectory_to_dict(motion) -> dict:
    """The ``trajectory_msgs/JointTrajectory`` mapping of a motion."""
    points = []
    for w in motion.waypoints:
        sec = int(w.time_s)
        nanosec = min(int(round((w.time_s - sec) * 1e9)), 999_999_999)
        points.append({"positions": [float(v) for v in w.joints], "time_from_start": {"sec": sec, "nanosec": nanosec}})
    return {"joint_names": list(motion.joint_names), "points": points}


def format_waypoints_csv(motion, header: str = "") -> str:
    """The waypoints CSV: the joint names then ``kind,stop,move,time_s``; ``stop`` 1-based, empty for start/end."""
    lines = [f"# {row}" for row in header.splitlines()] if header else []
    lines.append(",".join(list(motion.joint_names) + ["kind", "stop", "move", "time_s"]))
    for w in motion.waypoints:
        stop = "" if w.stop is None else str(w.stop + 1)
        lines.append(",".join([f"{v:.9g}" for v in w.joints] + [w.kind, stop, w.move, f"{w.time_s:.3f}"]))
    return "\n".join(lines) + "\n"


def write_motion_files(motion, *, urscript: str | Path | None = None, trajectory: str | Path | None = None,
                       waypoints: str | Path | None = None, joint_speed_rad_s: float, tool_speed_m_s: float,
                       header: str = "", stop_task: str = TOUCH_STOP_TASK) -> list[str]:
    """Write the files asked for (atomically); returns their paths."""
    written = []
    if urscript is not None:
        atomic_write_text(urscript, format_urscript(motion, joint_speed_rad_s=joint_speed_rad_s,
                                                    tool_speed_m_s=tool_speed_m_s, header=header,
                                                    stop_task=stop_task))
        written.append(str(urscript))
    if trajectory is not None:
        comment = "".join(f"# {row}\n" for row in header.splitlines()) if header else ""
        atomic_write_text(trajectory, comment + yaml.safe_dump(trajectory_to_dict(motion), sort_keys=False))
        written.append(str(trajectory))
    if waypoints is not None:
        atomic_write_text(waypoints, format_waypoints_csv(motion, header))
        written.append(str(waypoints))
    return written
