"""The motion of a touch plan: from the start through every stop and back, checked all along.

Around each stop ``q_k`` the tool retreats along its axis (the end effector's unit vector
towards the nominal tooltip, ``a_e``) to a standoff ``s`` (``cell.standoff_m``): the
approach pose is ``bMe_k @ T(-s a_e)``. The motion is

    start -> approach_1 -> stop_1 -> retreat_1 -> approach_2 -> ... -> retreat_N -> end (= start)

where ``->approach`` and ``->end`` are joint-space moves (linear in the joint values) and
``approach -> stop -> retreat`` are straight lines along the tool axis (``retreat_k`` is
``approach_k``). Without a ``start_configuration`` the start is the first approach.

Every waypoint and the samples between them are checked like a stop but for the view
(:meth:`camtip.robot.cell.CellModel.check` with ``view=False``): joint moves every
:data:`JOINT_SAMPLE_RAD` of the largest joint, straight lines every
:data:`LINE_SAMPLE_M` along the tool axis, each sample's joints by inverse kinematics from
the one before (so a straight line that leaves the limits or flips the arm is found).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import se3
from .cell import CellModel, StopCheck
from .inverse_kinematics import solve

JOINT_SAMPLE_RAD = 0.05
"""Joint moves are checked at samples this far apart in their largest joint, rad."""
LINE_SAMPLE_M = 0.01
"""Straight moves along the tool axis are checked at samples this far apart, m."""
MIN_SEGMENT_S = 0.1
"""No segment of the trajectory takes less (its times must increase)."""


@dataclass
class Waypoint:
    """One waypoint of the motion.

    Attributes
    ----------
    kind : str
        ``start``, ``approach``, ``stop``, ``retreat`` or ``end``.
    stop : int or None
        The stop (0-based) it belongs to.
    joints : ndarray, shape (nv,)
        rad (m for a prismatic joint), the chain's joint order.
    move : str
        How the robot comes here from the waypoint before: ``joint`` (linear in the joint
        values) or ``line`` (straight along the tool axis); ``none`` for the start.
    time_s : float
        Time from the start at a joint speed of ``cell.joint_speed_rad_s`` and a tool speed
        of ``cell.tool_speed_m_s``, s.
    """

    kind: str
    stop: int | None
    joints: np.ndarray
    move: str
    time_s: float = 0.0


@dataclass
class Motion:
    """The checked motion of :func:`plan_motion`.

    Attributes
    ----------
    joint_names : list of str
    waypoints : list of Waypoint
    samples : int
        Configurations checked along the way (waypoints included).
    failures : list of (int, str)
        The stop (0-based) whose approach, lines or departure failed a check, and why
        (-1: the start configuration itself).
    clearance_m : float
        Smallest clearance along the whole motion, m.
    nearest : str
        What that clearance is to.
    """

    joint_names: list[str]
    waypoints: list[Waypoint]
    samples: int = 0
    failures: list = field(default_factory=list)
    clearance_m: float = float("inf")
    nearest: str = "nothing near"

    @property
    def configurations(self) -> np.ndarray:
        """The waypoints' joint values (W, nv)."""
        return np.array([w.joints for w in self.waypoints])


def _line(cell: CellModel, q_stop: np.ndarray) -> list[np.ndarray] | None:
    """Joint values along the tool axis from the stop out to the standoff (stop excluded), or None."""
    chain, standoff = cell.chain, cell.cell.standoff_m
    axis = np.asarray(cell.setup.tooltip_nominal, dtype=float)
    axis = axis / np.linalg.norm(axis)
    bMe = chain.forward(q_stop)
    count = max(1, int(np.ceil(standoff / LINE_SAMPLE_M)))
    out, previous = [], q_stop
    for s in np.linspace(0.0, standoff, count + 1)[1:]:
        target = bMe @ se3.make_pose(np.eye(3), -s * axis)
        solution = solve(chain, target, [("the sample before", previous)], reference=previous)
        if not solution.reached:
            return None
        out.append(solution.joints)
        previous = solution.joints
    return out


class _Checker:
    """Checks configurations in order and keeps the worst clearance and the first failure of each stop."""

    def __init__(self, cell: CellModel, motion: Motion) -> None:
        self.cell, self.motion = cell, motion

    def __call__(self, q: np.ndarray, stop: int, what: str) -> bool:
        check: StopCheck = self.cell.check(q, view=False)
        self.motion.samples += 1
        if check.clearance_m < self.motion.clearance_m:
            self.motion.clearance_m, self.motion.nearest = check.clearance_m, check.nearest
        if not check.passed:
            if not any(k == stop for k, _ in self.motion.failures):
                self.motion.failures.append((stop, f"{what}: {check.reason}"))
            return False
        return True

    def joint_move(self, a: np.ndarray, b: np.ndarray, stop: int, what: str) -> bool:
        count = max(1, int(np.ceil(np.max(np.abs(b - a)) / JOINT_SAMPLE_RAD)))
        return all(self(a + t * (b - a), stop, what) for t in np.linspace(0.0, 1.0, count + 1)[1:])


def plan_motion(cell: CellModel, stops: np.ndarray, start: np.ndarray | None, *,
                approach_lines: bool = True) -> Motion:
    """The motion through ``stops`` (N, nv) from ``start`` (nv,) and back, checked.

    With ``approach_lines`` (touch stops) each stop is entered and left along the tool axis
    from the standoff; without (board views) the robot moves in joint space from stop to stop.

    Returns
    -------
    Motion
        ``failures`` names the stops whose motion failed (the caller replaces them).
    """
    motion = Motion(list(cell.chain.joint_names), [])
    check = _Checker(cell, motion)
    lines = []
    for k, q in enumerate(stops):
        line = _line(cell, q) if approach_lines else []
        if line is None:
            motion.failures.append((k, "the straight line along the tool axis leaves the joint limits"))
        lines.append(line if line is not None else [q])
    if motion.failures:
        return motion
    here = (lines[0] or [stops[0]])[-1] if start is None else np.asarray(start, dtype=float)
    motion.waypoints.append(Waypoint("start", None, here, "none"))
    check(here, -1, "the start")
    for k, (q, line) in enumerate(zip(stops, lines)):
        if not line:
            check.joint_move(here, q, k, f"the move to stop {k + 1}")
            motion.waypoints.append(Waypoint("stop", k, q, "joint"))
            here = q
            continue
        approach = line[-1]
        check.joint_move(here, approach, k, f"the move to the approach of stop {k + 1}")
        for sample in line[::-1][1:] + [q] + line:
            check(sample, k, f"the straight line at stop {k + 1}")
        motion.waypoints += [Waypoint("approach", k, approach, "joint"), Waypoint("stop", k, q, "line"),
                             Waypoint("retreat", k, approach, "line")]
        here = approach
    end = motion.waypoints[0].joints
    check.joint_move(here, end, len(stops) - 1, "the move back to the start")
    motion.waypoints.append(Waypoint("end", None, end, "joint"))
    _time(motion, cell)
    return motion


def _time(motion: Motion, cell: CellModel) -> None:
    """Each waypoint's time from the start (joint moves at the joint speed, lines at the tool speed)."""
    time = 0.0
    for before, waypoint in zip(motion.waypoints, motion.waypoints[1:]):
        if waypoint.move == "line":
            duration = cell.cell.standoff_m / cell.cell.tool_speed_m_s
        else:
            duration = float(np.max(np.abs(waypoint.joints - before.joints))) / cell.cell.joint_speed_rad_s
        time += max(duration, MIN_SEGMENT_S)
        waypoint.time_s = time
