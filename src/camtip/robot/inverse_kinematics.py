"""Inverse kinematics within the joint limits: pinocchio, damped least squares (CLIK).

Frames: ``b`` the URDF root (pinocchio's universe), ``e`` the setup's end-effector frame.
Joint values are the model's velocity-space coordinates in pinocchio's joint order (the
order of the ``joints,...`` tag of the widget's lines and of
:func:`camtip.robot.kinematics.end_effector_poses`), mapped onto a configuration by
``pin.integrate`` from the neutral one: one value per revolute, continuous or prismatic
joint (rad or m). Other joint types (spherical, planar, free-flyer) are refused.

The solver drives ``err = log6(inverse(bMe(x)) @ bMe_target)`` (a twist in the current
end-effector frame) to zero by Levenberg-Marquardt steps on

    d err / d x = -Jlog6(inverse(iMd)) @ J_e(x),   iMd = inverse(bMe(x)) @ bMe_target,

with ``J_e`` pinocchio's frame Jacobian in the local frame, each step clipped to the joint
limits (a projected step), the damping raised when a step does not lower ``|err|`` and
lowered when it does. Only the joints that move the end-effector frame take part; the
others keep their start (neutral) value.

Starts, in this order, until one converges (``|err|`` below :data:`TOLERANCE`):

1. the configuration of the previous pose, when there is one (the robot's next move is short);
2. the neutral configuration (every joint at zero);
3. the middle of every joint's limits (skipped when equal to the neutral one);
4. :data:`RANDOM_STARTS` seeded random configurations, uniform within the limits
   (within +-pi for a joint whose range is wider than a turn or unbounded).

A pose none of them reaches within the limits is reported as unreachable. A revolute
joint's value is finally moved by whole turns to the one nearest the previous pose (or
zero) that stays within its limits: the same pose, a shorter motion.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from .._extras import require
from ..errors import RobotModelError
from .kinematics import configuration, frame_placement, load_model

TOLERANCE = 1e-10
"""Convergence: ``|log6(inverse(bMe) @ target)|`` below this (m and rad mixed)."""
MAX_ITERATIONS = 200
RANDOM_STARTS = 8
UNBOUNDED_RANGE_RAD = np.pi
"""Random starts of a joint with a range wider than a turn are drawn within +-this."""
PRISMATIC_RANGE_M = 1.0
"""Random starts of an unbounded prismatic joint are drawn within +-this."""


@dataclass
class Chain:
    """A robot model ready for forward and inverse kinematics of one frame.

    Attributes
    ----------
    model, data : pinocchio.Model, pinocchio.Data
    frame_id : int
    joint_names : list of str
        One per velocity coordinate, pinocchio's order.
    lower, upper : ndarray, shape (nv,)
        Joint limits in velocity coordinates (``-inf``/``inf`` for a continuous joint).
    revolute : ndarray of bool, shape (nv,)
        Whether each coordinate is an angle.
    active : ndarray of bool, shape (nv,)
        Whether each joint moves the end-effector frame.
    """

    model: object
    data: object
    frame_id: int
    joint_names: list[str]
    lower: np.ndarray
    upper: np.ndarray
    revolute: np.ndarray
    active: np.ndarray

    @property
    def nv(self) -> int:
        return len(self.joint_names)

    @cached_property
    def neutral(self) -> np.ndarray:
        """pinocchio's neutral configuration (nq,): every joint value zero."""
        pin = require("pinocchio", "robot")

        return pin.neutral(self.model)

    def placement(self, x: np.ndarray):
        """``bMe`` at joint values ``x`` (nv,) as a ``pinocchio.SE3`` (:func:`camtip.robot.kinematics.frame_placement`)."""
        return frame_placement(self.model, self.data, self.frame_id, x, self.neutral)

    def forward(self, x: np.ndarray) -> np.ndarray:
        """``bMe`` (4, 4) at joint values ``x`` (nv,)."""
        return self.placement(x).homogeneous.copy()

    def _configuration(self, x: np.ndarray) -> np.ndarray:
        return configuration(self.model, x, self.neutral)

    def within_limits(self, x: np.ndarray, tolerance: float = 0.0) -> bool:
        x = np.asarray(x, dtype=float)
        return bool(np.all(x >= self.lower - tolerance) and np.all(x <= self.upper + tolerance))


def load_chain(urdf_path: str | Path, end_effector_frame: str) -> Chain:
    """Read a URDF for the kinematics of ``end_effector_frame``.

    Raises
    ------
    RobotModelError
        When the URDF cannot be read, has no such frame, or has a joint that is not
        revolute, continuous or prismatic.
    """
    pin = require("pinocchio", "robot")

    model = load_model(urdf_path, end_effector_frame)
    frame_id = model.getFrameId(end_effector_frame)
    names, lower, upper, revolute = [], [], [], []
    neutral = pin.neutral(model)
    for index in range(1, model.njoints):
        joint = model.joints[index]
        kind = joint.shortname()
        if joint.nv != 1 or joint.nq not in (1, 2):
            raise RobotModelError(f"joint {model.names[index]!r} is a {kind}: only revolute, continuous and "
                                  "prismatic joints are planned for", path=str(urdf_path),
                                  expected="one degree of freedom per joint", found=kind)
        names.append(model.names[index])
        is_revolute = kind.startswith("JointModelR")
        revolute.append(is_revolute)
        if joint.nq == 2:  # continuous: cos/sin, no limit
            lower.append(-np.inf)
            upper.append(np.inf)
        else:
            q = joint.idx_q
            lower.append(float(model.lowerPositionLimit[q] - neutral[q]))
            upper.append(float(model.upperPositionLimit[q] - neutral[q]))
    supports = set(model.supports[model.frames[frame_id].parentJoint])
    active = np.array([model.joints[i].idx_v >= 0 and i in supports for i in range(1, model.njoints)], dtype=bool)
    return Chain(model, model.createData(), frame_id, names, np.array(lower), np.array(upper),
                 np.array(revolute, dtype=bool), active)


def reach(chain: Chain) -> tuple[np.ndarray, float]:
    """A sphere no pose of the end-effector origin leaves: centre (3,) in the base and radius (m).

    The centre is the origin of the first joint that moves the end effector (it does not
    move itself); the radius sums the distances between the successive joint origins down
    to the end-effector origin at the neutral configuration, plus the stroke of every
    prismatic joint. Rotations do not change those distances, so the bound holds for any
    joint values: a target outside it is unreachable without trying.
    """
    pin = require("pinocchio", "robot")

    data = chain.model.createData()
    pin.framesForwardKinematics(chain.model, data, pin.neutral(chain.model))
    joints = [i for i in chain.model.supports[chain.model.frames[chain.frame_id].parentJoint] if i > 0]
    points = [data.oMi[i].translation.copy() for i in joints] + [data.oMf[chain.frame_id].translation.copy()]
    radius = float(sum(np.linalg.norm(b - a) for a, b in zip(points, points[1:])))
    for i in joints:
        v = chain.model.joints[i].idx_v
        if not chain.revolute[v]:
            radius += float(max(abs(chain.lower[v]), abs(chain.upper[v])))
    return points[0], radius


@dataclass
class IkSolution:
    """The outcome of :func:`solve` for one target pose.

    Attributes
    ----------
    joints : ndarray, shape (nv,), or None
        Joint values within the limits, or None when no start reached the pose.
    error : float
        ``|log6(inverse(bMe(joints)) @ target)|`` of the best attempt.
    start : str
        The start that converged (or ``"none"``).
    attempts : int
        Number of starts tried.
    """

    joints: np.ndarray | None
    error: float
    start: str
    attempts: int

    @property
    def reached(self) -> bool:
        return self.joints is not None


def _log_error(chain: Chain, x: np.ndarray, target) -> tuple[np.ndarray, object]:
    pin = require("pinocchio", "robot")

    iMd = chain.placement(x).actInv(target)
    return pin.log6(iMd).vector, iMd


def _descend(chain: Chain, x0: np.ndarray, target, *, tolerance: float,
             max_iterations: int) -> tuple[np.ndarray, float]:
    """Projected Levenberg-Marquardt from ``x0``; returns the last joint values and error norm."""
    pin = require("pinocchio", "robot")

    x = np.clip(np.asarray(x0, dtype=float), chain.lower, chain.upper)
    err, iMd = _log_error(chain, x, target)
    norm = float(np.linalg.norm(err))
    damping, stalled = 1e-6, 0
    for _ in range(max_iterations):
        if norm < tolerance:
            break
        jacobian = pin.computeFrameJacobian(chain.model, chain.data, chain._configuration(x), chain.frame_id,
                                            pin.LOCAL)
        jacobian = -pin.Jlog6(iMd.inverse()) @ jacobian[:, chain.active]
        step = np.zeros_like(x)
        step[chain.active] = -jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damping * np.eye(6), err)
        trial = np.clip(x + step, chain.lower, chain.upper)
        trial_err, trial_iMd = _log_error(chain, trial, target)
        trial_norm = float(np.linalg.norm(trial_err))
        if trial_norm < norm:
            x, err, iMd = trial, trial_err, trial_iMd
            stalled = stalled + 1 if trial_norm > 0.999 * norm else 0
            norm, damping = trial_norm, max(damping / 10.0, 1e-12)
        else:
            damping, stalled = damping * 10.0, stalled + 1
        if damping > 1e6 or stalled > 20:  # stuck against a limit or in a local minimum
            break
    return x, norm


def default_starts(chain: Chain, rng: np.random.Generator, previous: np.ndarray | None = None,
                   random_starts: int = RANDOM_STARTS) -> list[tuple[str, np.ndarray]]:
    """The starts of the module docstring, labelled: ``[(label, x0), ...]``."""
    starts = []
    if previous is not None:
        starts.append(("the previous pose's configuration", np.asarray(previous, dtype=float)))
    neutral = np.zeros(chain.nv)
    starts.append(("the neutral configuration", neutral))
    finite = np.isfinite(chain.lower) & np.isfinite(chain.upper)
    middle = np.where(finite, 0.5 * (np.where(finite, chain.lower, 0) + np.where(finite, chain.upper, 0)), 0.0)
    middle = np.where(chain.active, middle, 0.0)
    if not np.allclose(middle, neutral):
        starts.append(("the middle of the joint limits", middle))
    low, high = _random_range(chain)
    for k in range(random_starts):
        starts.append((f"random start {k + 1}", np.where(chain.active, rng.uniform(low, high), 0.0)))
    return starts


def _random_range(chain: Chain) -> tuple[np.ndarray, np.ndarray]:
    span = np.where(chain.revolute, UNBOUNDED_RANGE_RAD, PRISMATIC_RANGE_M)
    finite = np.isfinite(chain.lower) & np.isfinite(chain.upper)
    lower, upper = np.where(finite, chain.lower, 0.0), np.where(finite, chain.upper, 0.0)
    wide = ~finite | (upper - lower > 2 * span)
    centre = 0.5 * (lower + upper)
    centre = np.where(wide & (chain.lower <= 0) & (chain.upper >= 0), 0.0, centre)
    low = np.where(wide, np.maximum(chain.lower, centre - span), chain.lower)
    high = np.where(wide, np.minimum(chain.upper, centre + span), chain.upper)
    return low, high


def nearest_turns(chain: Chain, x: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``x`` with each revolute value moved by whole turns nearest ``reference``, within the limits."""
    x = np.array(x, dtype=float)
    for j in np.flatnonzero(chain.revolute):
        candidates = x[j] + 2 * np.pi * np.arange(-3, 4)
        candidates = candidates[(candidates >= chain.lower[j]) & (candidates <= chain.upper[j])]
        if len(candidates):
            x[j] = candidates[np.argmin(np.abs(candidates - reference[j]))]
    return x


def solve(chain: Chain, bMe_target: np.ndarray, starts: list[tuple[str, np.ndarray]], *,
          tolerance: float = TOLERANCE, max_iterations: int = MAX_ITERATIONS,
          reference: np.ndarray | None = None) -> IkSolution:
    """Joint values (within the limits) that put the end-effector frame at ``bMe_target`` (4, 4).

    Parameters
    ----------
    chain : Chain
    bMe_target : ndarray, shape (4, 4)
        In the URDF root frame, m.
    starts : list of (str, ndarray)
        Tried in order (see :func:`default_starts`).
    tolerance, max_iterations : float, int
    reference : ndarray, shape (nv,), optional
        Revolute joints are moved by whole turns nearest it (default zero).

    Returns
    -------
    IkSolution
    """
    pin = require("pinocchio", "robot")

    target = pin.SE3(np.asarray(bMe_target, dtype=float))
    best = np.inf
    for attempt, (label, x0) in enumerate(starts, start=1):
        x, norm = _descend(chain, x0, target, tolerance=tolerance, max_iterations=max_iterations)
        best = min(best, norm)
        if norm < tolerance and chain.within_limits(x):
            x = nearest_turns(chain, x, np.zeros(chain.nv) if reference is None else reference)
            return IkSolution(x, float(np.linalg.norm(_log_error(chain, x, target)[0])), label, attempt)
    return IkSolution(None, float(best), "none", len(starts))


def solve_all(chain: Chain, bMe_target: np.ndarray, starts: list[tuple[str, np.ndarray]], *,
              reference: np.ndarray, tolerance: float = TOLERANCE,
              max_iterations: int = MAX_ITERATIONS) -> list[IkSolution]:
    """Every distinct solution (within the limits) the ``starts`` converge to, nearest ``reference`` first.

    Distinct: no two within 1e-6 of each other in every joint. Each is moved by whole
    turns nearest ``reference`` (:func:`nearest_turns`); they are sorted by their largest
    joint move from ``reference``, so the first stays on the branch of ``reference``
    wherever a solution there exists. Empty when no start converges.
    """
    pin = require("pinocchio", "robot")

    target = pin.SE3(np.asarray(bMe_target, dtype=float))
    found: list[IkSolution] = []
    for attempt, (label, x0) in enumerate(starts, start=1):
        x, norm = _descend(chain, x0, target, tolerance=tolerance, max_iterations=max_iterations)
        if not (norm < tolerance and chain.within_limits(x)):
            continue
        x = nearest_turns(chain, x, reference)
        if not any(np.all(np.abs(x - s.joints) < 1e-6) for s in found):
            found.append(IkSolution(x, float(np.linalg.norm(_log_error(chain, x, target)[0])), label, attempt))
    return sorted(found, key=lambda s: float(np.max(np.abs(s.joints - reference))))
