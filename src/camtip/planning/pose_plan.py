"""Plan the robot poses of a calibration: orientations in front of the hole, reached within the joint limits.

The pose design is :mod:`camtip.planning.poses` (pure math: candidates, predicted
fused uncertainty, exchange); the inverse kinematics is
:mod:`camtip.robot.inverse_kinematics`. This module joins them:

1. candidate orientations (tilts about two axes, turns about the tooltip axis) with the
   nominal tooltip at the nominal hole, and their information;
2. the best N candidates by the design criterion, among those not yet found unreachable;
3. the chosen poses put in a short sequence (each the nearest orientation to the one
   before, from the start configuration's orientation) and solved by inverse kinematics,
   each starting from the previous pose's configuration first;
   keeping the arm on one branch: the solution from the previous stop is kept when it passes
   the checks and no joint moves more than ``cell.max_joint_step_rad``; else every start is
   tried and the passing solution of the smallest largest joint move is kept;
4. every stop is checked (:mod:`camtip.robot.cell`: joint limits, the camera's view of the
   part, the part's plane, obstacles, collisions) and the motion through the stops
   (:mod:`camtip.robot.motion`) too;
5. a pose that no start reaches, or that fails a check, or whose motion does, is recorded,
   its candidate removed, and step 2 runs again (from the design so far), until every
   chosen pose passes.

The poses reported are the forward kinematics of the configurations found (not the
targets): what the robot will do.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .. import se3
from ..errors import SetupError
from . import poses as design
from ..model import Setup
from ..robot.cell import CellModel, StopCheck, load_cell, with_joint_limits
from ..robot.inverse_kinematics import Chain, IkSolution, default_starts, load_chain, reach, solve, solve_all
from ..robot.kinematics import urdf_path_of
from ..robot.motion import Motion, plan_motion
from .comparison import RandomComparison, median_draw
from .stops import joint_sequence, nearest_first, rotation_distance, start_configuration

RANDOM_DRAWS = 25
"""Seeded draws of random orientations for the comparison; their median is reported."""
SIMULATE_TURN_RAD = np.pi / 4
"""Turns of the second comparison, as ``camtip simulate`` draws them (+-45 deg)."""
HOLE_TOLERANCE_M = 1e-6
"""A reached pose must put the nominal tooltip (plus offset) this close to the hole."""


@dataclass
class Unreachable:
    """A candidate pose no start of the inverse kinematics reached within the joint limits."""

    tilt_rad: float
    azimuth_rad: float
    turn_rad: float
    error: float
    """Smallest ``|log6|`` reached (m and rad mixed); infinite when beyond the arm's length."""
    attempts: int
    """Starts tried (0: beyond the arm's length, :func:`camtip.robot.inverse_kinematics.reach`)."""
    reason: str | None = None
    """The check it failed once reached (:mod:`camtip.robot.cell`, :mod:`camtip.robot.motion`), or None."""

    @property
    def failed(self) -> str:
        """What stopped it, in a word or two: ``out of reach`` or the check (``camera view``, ...)."""
        return "out of reach" if self.reason is None else self.reason.split(":")[0]

    def describe(self) -> str:
        why = (self.reason if self.reason is not None
               else f"best of {self.attempts} starts missed by {self.error:.3g}" if self.attempts
               else "beyond the arm's length")
        return (f"tilt {np.degrees(self.tilt_rad):.1f} deg about azimuth {np.degrees(self.azimuth_rad):.0f} deg, "
                f"turn {np.degrees(self.turn_rad):+.0f} deg ({why})")


@dataclass
class PosePlan:
    """What :func:`plan_robot_poses` proposes.

    Attributes
    ----------
    joint_names : list of str
        The model's joint order (pinocchio's; the URDF's for a serial arm).
    configurations : ndarray, shape (N, nv)
        Joint values within the limits, rad (m for a prismatic joint).
    bMe : ndarray, shape (N, 4, 4)
        Forward kinematics of the configurations: the end effector in the URDF root, m.
    offsets : ndarray, shape (N, 3)
        The offsets the plan puts the tooltip at the hole with (zero), end-effector frame, m.
    tilt_rad, azimuth_rad, turn_rad : ndarray, shape (N,)
        The orientation of each pose (see :mod:`camtip.planning.poses`).
    starts : list of str
        The start of the inverse kinematics that reached each pose.
    predicted : camtip.planning.poses.PredictedStd
    random : RandomComparison
        Tilts about random axes (no turn).
    random_turned : RandomComparison
        Tilts about random axes with turns within +-45 deg (as ``camtip simulate``).
    unreachable : list of Unreachable
        Candidates chosen at some point but not reached (others were chosen instead).
    candidates : int
    geometry : camtip.planning.poses.Geometry
    setup : Setup
    checks : list of camtip.robot.cell.StopCheck
        Per stop: the part's pixel box and depth, the clearance, the largest joint move from
        the stop before (the first: from the start configuration).
    motion : camtip.robot.motion.Motion or None
        The checked motion from the start through every stop and back.
    cell : camtip.robot.cell.CellModel or None
    warnings : list of str
    """

    joint_names: list[str]
    configurations: np.ndarray
    bMe: np.ndarray
    offsets: np.ndarray
    tilt_rad: np.ndarray
    azimuth_rad: np.ndarray
    turn_rad: np.ndarray
    starts: list[str]
    predicted: design.PredictedStd
    random: RandomComparison
    random_turned: RandomComparison
    unreachable: list[Unreachable]
    candidates: int
    geometry: design.Geometry
    setup: Setup
    checks: list[StopCheck] = field(default_factory=list)
    motion: Motion | None = None
    cell: CellModel | None = None
    warnings: list[str] = field(default_factory=list)

    @property
    def improvement(self) -> float:
        """Random (median) over planned camera-rotation uncertainty (sqrt of the traces)."""
        return self.random.predicted.rotation_total_rad / self.predicted.rotation_total_rad


def geometry_of(setup: Setup) -> design.Geometry:
    """The planner's view of a setup with a ``plan_poses`` section."""
    plan = setup.plan_poses
    return design.Geometry(plan.bMo, np.asarray(setup.hole_in_part, dtype=float),
                           np.asarray(setup.tooltip_nominal, dtype=float), setup.eMc_nominal,
                           plan.approach_in_part, plan.max_tilt_rad)


def noise_of(setup: Setup) -> design.Noise:
    """The noise the prediction assumes (the setup must have a localisation noise)."""
    return design.Noise(setup.localization_noise, setup.robot_pose_noise, setup.offset_resolution_m,
                        setup.prior_information)


def _stop_solution(chain: Chain, cell: CellModel, target: np.ndarray, previous: np.ndarray | None,
                   rng: np.random.Generator, strict: bool,
                   home: np.ndarray | None = None) -> tuple[IkSolution, StopCheck | None]:
    """The configuration of one stop on the branch of ``previous`` (see the module docstring) and its check.

    Tried in turn, the first that passes the checks is kept: the descent from ``previous``
    (the same branch), the descent from ``home`` (the pose's solution on the start
    configuration's branch, :func:`_screen`), then every start of
    :func:`~camtip.robot.inverse_kinematics.default_starts`, nearest ``previous`` first; with
    ``strict`` one of these last moves no joint by more than ``cell.max_joint_step_rad`` (a
    change of branch is refused). Returns the solution (``joints`` None when none passed)
    and the check that failed (None when no start reached the pose).
    """
    bound = cell.cell.max_joint_step_rad
    starts = default_starts(chain, rng, previous)
    reference = np.zeros(chain.nv) if previous is None else previous
    failed = None
    for label, x0 in ([] if previous is None else starts[:1]) + ([] if home is None else [("the start's branch", home)]):
        solution = solve(chain, target, [(label, x0)], reference=reference)
        if solution.reached:
            check = cell.check(solution.joints, previous)
            if check.passed:
                return solution, check
            failed = failed or check
    found = solve_all(chain, target, starts, reference=reference)
    if not found:
        return IkSolution(None, solve(chain, target, starts[:1], reference=reference).error, "none",
                          len(starts)), failed
    checks = [cell.check(s.joints, previous) for s in found]
    for solution, check in zip(found, checks):
        if check.passed and (not strict or check.largest_move_rad is None or check.largest_move_rad <= bound):
            return solution, check
    check = failed or (_too_far(checks[0], bound) if checks[0].passed else checks[0])
    return IkSolution(None, found[0].error, "none", len(starts)), check


def _too_far(check: StopCheck, bound: float) -> StopCheck:
    """``check`` failed for its largest joint move above ``bound`` (rad)."""
    return replace(check, passed=False, reason=f"joint step: {check.largest_move_joint} moves "
                                               f"{check.largest_move_rad:.2f} rad (more than "
                                               f"cell.max_joint_step_rad {bound:g})")


def _solve_sequence(chain: Chain, cell: CellModel, targets: np.ndarray, start: np.ndarray | None,
                    rng: np.random.Generator, strict: bool,
                    homes: list) -> list[tuple[IkSolution, StopCheck | None]]:
    solved, previous = [], start
    for target, home in zip(targets, homes):
        solution, check = _stop_solution(chain, cell, target, previous, rng, strict, home)
        solved.append((solution, check))
        if solution.reached:
            previous = solution.joints
    return solved


def _reached_well(geometry: design.Geometry, chain: Chain, solution: IkSolution) -> bool:
    """The configuration's forward kinematics keeps the tooltip at the hole and within the tilt."""
    if not solution.reached:
        return False
    bMe = chain.forward(solution.joints)
    miss = np.linalg.norm(se3.transform_points(bMe, geometry.tooltip_nominal) - geometry.hole_in_base)
    return bool(miss <= HOLE_TOLERANCE_M and design.tilt_angles(geometry, bMe[None])[0] <= geometry.max_tilt_rad)


def _approach_way(angle_deg: float) -> tuple[str, str]:
    """Which way an approach at ``angle_deg`` from the robot-to-hole direction points, and where that puts
    the end effector."""
    if angle_deg > 120.0:
        return "toward the robot", "beyond the hole, on its far side from the robot"
    if angle_deg < 60.0:
        return "away from the robot", "between the robot and the hole, the tooltip pointing away from the robot"
    return "across the direction to the robot", "beside the hole"


def _nothing_reached(setup: Setup, geometry: design.Geometry, centre: np.ndarray, radius: float,
                     tried: int) -> SetupError:
    """The error when no candidate is reached: where the hole and the end effector are, which way the approach
    points relative to the robot, and what to change.

    ``centre`` (3,) and ``radius`` (m) bound the end-effector origin's reach in the base
    (:func:`camtip.robot.inverse_kinematics.reach`); the end effector of the untilted pose sits
    ``|e_t|`` back from the hole along the approach.
    """
    hole, approach = geometry.hole_in_base, geometry.approach_in_base
    to_hole = hole - centre
    hole_distance = float(np.linalg.norm(to_hole))
    end_effector_distance = float(np.linalg.norm(hole - np.linalg.norm(geometry.tooltip_nominal) * approach - centre))
    given = np.round(setup.plan_poses.approach_in_part, 3) + 0.0  # + 0.0: no -0.0 shown
    where = (f"the hole is at {np.round(hole, 3).tolist()} m in the robot base, {hole_distance:.3f} m from the arm's "
             f"first joint at {np.round(centre, 3).tolist()} m (no pose of the end effector is farther than "
             f"{radius:.3f} m)")
    if hole_distance > radius:
        return SetupError(f"no candidate pose can be reached within the joint limits ({tried} tried): {where}",
                          path=setup.path, line=setup.plan_poses.line,
                          expected="plan_poses.part_in_base placing the hole within the arm's reach",
                          found=f"the hole {hole_distance - radius:.3f} m beyond it")
    angle = float(np.degrees(np.arccos(np.clip(approach @ to_hole / max(hole_distance, 1e-12), -1.0, 1.0))))
    way, side = _approach_way(angle)
    return SetupError(
        f"no candidate pose can be reached within the joint limits ({tried} tried): {where}; approach_in_part "
        f"{given.tolist()} (the direction in which the tooltip moves into the hole, part frame) is "
        f"{(np.round(approach, 3) + 0.0).tolist()} in the base, {angle:.0f} deg from the direction from the robot to the "
        f"hole: it points {way}, so the end effector has to sit {side}, {end_effector_distance:.3f} m from the "
        f"first joint (untilted). If the tooltip enters the hole the other way, write approach_in_part: "
        f"{(-given + 0.0).tolist()}; else move plan_poses.part_in_base or raise max_tilt_deg",
        path=setup.path, line=setup.plan_poses.line,
        expected="an approach_in_part and part_in_base the arm can reach within its joint limits",
        found=f"the approach pointing {way}, every candidate out of reach")


def _nothing_passed(setup: Setup, geometry: design.Geometry, centre: np.ndarray, radius: float,
                    rejected: list[Unreachable]) -> SetupError:
    """The error when no candidate passes: :func:`_nothing_reached` when none was reached, else what failed."""
    checked = [u for u in rejected if u.reason is not None]
    if not checked:
        return _nothing_reached(setup, geometry, centre, radius, len(rejected))
    tally: dict[str, int] = {}
    for u in rejected:
        tally[u.failed] = tally.get(u.failed, 0) + 1
    counts = ", ".join(f"{n} {what}" for what, n in sorted(tally.items(), key=lambda t: -t[1]))
    return SetupError(f"no candidate pose passes the cell's checks ({len(rejected)} tried: {counts}); for example "
                      + "; ".join(u.describe() for u in checked[:3]), path=setup.path, line=setup.plan_poses.line,
                      expected="a part placement, approach and cell (limits, camera, obstacles) that leave poses "
                               "the robot can reach and the camera sees from", found=counts)


def _unseen(cell: CellModel, candidates, targets: np.ndarray, allowed: np.ndarray) -> list[Unreachable]:
    """The allowed candidates from whose pose the camera does not see the part points, disallowed.

    The view depends on the end-effector pose only: it is checked before any inverse kinematics.
    """
    if cell.cell.intrinsics is None:
        return []
    rejected = []
    for k in np.flatnonzero(allowed):
        seen = cell.view(targets[k], cell.bMo, cell.part_points)
        if not seen.sees_all:
            allowed[k] = False
            rejected.append(Unreachable(float(candidates.tilt_rad[k]), float(candidates.azimuth_rad[k]),
                                        float(candidates.turn_rad[k]), 0.0, 0, f"camera view: {seen.reason}"))
    return rejected


def _branch_of(cell: CellModel, candidates, targets: np.ndarray, allowed: np.ndarray, *,
               rng_seed: int) -> np.ndarray | None:
    """Without a start configuration, the branch to keep: the passing solution of the least tilted, least
    turned allowed candidate nearest the neutral configuration (None when it has none)."""
    allowed_k = np.flatnonzero(allowed)
    if not len(allowed_k):
        return None
    k = allowed_k[np.lexsort((np.abs(candidates.turn_rad[allowed_k]), candidates.tilt_rad[allowed_k]))[0]]
    rng = np.random.default_rng(rng_seed)
    chain = cell.chain
    for solution in solve_all(chain, targets[k], default_starts(chain, rng), reference=np.zeros(chain.nv)):
        if cell.check(solution.joints, view=False).passed:
            return solution.joints
    return None


def _screen(cell: CellModel, candidates, targets: np.ndarray, allowed: np.ndarray,
            start: np.ndarray | None) -> tuple[dict, list[Unreachable]]:
    """Each allowed candidate's solution on the branch of the start configuration, checked.

    One descent from ``start`` per candidate; a candidate it reaches whose solution fails a
    check (the part's plane, a collision) is disallowed: its other solutions are on other
    branches, far from the start. Returns ``{candidate: joints}`` of the passing ones and
    the rejected. Nothing without a start configuration.
    """
    if start is None:
        return {}, []
    homes, rejected = {}, []
    for k in np.flatnonzero(allowed):
        solution = solve(cell.chain, targets[k], [("the start configuration", start)], reference=start)
        if not solution.reached:
            continue
        check = cell.check(solution.joints, view=False)
        if check.passed:
            homes[int(k)] = solution.joints
        else:
            allowed[k] = False
            rejected.append(Unreachable(float(candidates.tilt_rad[k]), float(candidates.azimuth_rad[k]),
                                        float(candidates.turn_rad[k]), solution.error, 1, check.reason))
    return homes, rejected


def _step_warnings(chain: Chain, cell: CellModel, configurations: np.ndarray, start: np.ndarray | None) -> list[str]:
    """A warning per move between consecutive stops (from the start first) of a joint by more than the bound."""
    bound = cell.cell.max_joint_step_rad
    path = configurations if start is None else np.vstack([start, configurations])
    first = 1 if start is None else 0
    warnings = []
    for k, (a, b) in enumerate(zip(path, path[1:])):
        for name, step in zip(chain.joint_names, np.abs(b - a)):
            if step > bound:
                where = f"from stop {k + first} to stop {k + first + 1}" if k + first else "from the start to stop 1"
                warnings.append(f"{name} moves {step:.2f} rad {where}, more than cell.max_joint_step_rad {bound:g} "
                                "(no passing order or solution keeps it smaller)")
    return warnings


def _random_comparison(geometry, noise, count, seed, turn_range_rad, home) -> RandomComparison:
    rng = np.random.default_rng(seed)
    predictions = []
    for _ in range(RANDOM_DRAWS):
        drawn = design.random_orientations(geometry, count, rng, turn_range_rad=turn_range_rad, bRe_home=home)
        predictions.append(design.predict(geometry, design.poses_at_hole(geometry, drawn.bRe), noise))
    median, totals = median_draw(predictions)
    tilt = np.degrees(geometry.max_tilt_rad)
    description = (f"{count} orientations tilted {tilt:g} deg about random axes"
                   + (f", turned within +-{np.degrees(turn_range_rad):.0f} deg about the tooltip axis"
                      if turn_range_rad > 0 else ", not turned")
                   + f"; the draw of median camera-rotation uncertainty among {RANDOM_DRAWS} (seed {seed})")
    return RandomComparison(predictions[median], totals, seed, description, turn_range_rad=turn_range_rad)


@dataclass
class _Search:
    """The loop of the module docstring's steps 2-5 over the candidates of one plan."""

    setup: Setup
    geometry: design.Geometry
    chain: Chain
    cell: CellModel
    candidates: object
    targets: np.ndarray
    infos: np.ndarray
    noise: design.Noise
    count: int
    start: np.ndarray | None
    home: np.ndarray
    seed: int
    rejected_before: list = field(default_factory=list)
    homes: dict = field(default_factory=dict)
    branch: np.ndarray | None = None
    """The configuration whose branch the stops keep: the start, or :func:`_branch_of`."""

    def run(self, allowed: np.ndarray, *, strict: bool, rng: np.random.Generator):
        """Choose, solve, check until every stop and the motion pass: ``(choice, solved, motion, rejected)``.

        ``allowed`` (candidates,) is updated; ``strict``: joint steps above the bound fail too
        (None when only that left no candidate).

        Raises
        ------
        SetupError
            When no candidate passes (:func:`_nothing_passed`).
        """
        candidates, rejected, choice = self.candidates, [], None
        while True:
            if not allowed.any():
                if strict and any(u.failed == "joint step" for u in rejected):
                    return None  # the caller runs again allowing steps above the bound
                centre, radius = reach(self.chain)
                raise _nothing_passed(self.setup, self.geometry, centre, radius, self.rejected_before + rejected)
            choice = design.choose_poses(self.infos, self.count, self.noise.prior_information, allowed=allowed,
                                         start=choice, seed=self.seed)
            homes = [self.homes.get(int(k)) for k in choice]
            if self.branch is not None and all(h is not None for h in homes):
                choice = choice[joint_sequence(np.array(homes), self.branch)]
            else:
                choice = choice[nearest_first(candidates.bRe[choice], self.home, rotation_distance)]
            solved = _solve_sequence(self.chain, self.cell, self.targets[choice], self.branch, rng, strict,
                                     [self.homes.get(int(k)) for k in choice])
            failed = {i: (None if c is None else c.reason) for i, (s, c) in enumerate(solved)
                      if not _reached_well(self.geometry, self.chain, s)}
            motion = None
            if not failed:
                motion = plan_motion(self.cell, np.array([s.joints for s, _ in solved]), self.start)
                failed = {k: why for k, why in motion.failures if k >= 0}
            if not failed:
                if self.start is None and solved:  # the first stop's move was from the branch, not a start
                    solved[0] = (solved[0][0], replace(solved[0][1], largest_move_rad=None, largest_move_joint=None))
                return choice, solved, motion, rejected
            for i, why in failed.items():
                k = choice[i]
                if allowed[k]:
                    allowed[k] = False
                    rejected.append(Unreachable(float(candidates.tilt_rad[k]), float(candidates.azimuth_rad[k]),
                                                float(candidates.turn_rad[k]), solved[i][0].error,
                                                solved[i][0].attempts, why))


def plan_robot_poses(setup: Setup, count: int, *, seed: int = 0) -> PosePlan:
    """Propose ``count`` end-effector poses and their joint configurations for a fused calibration.

    Parameters
    ----------
    setup : Setup
        Resolved (:func:`camtip.api.load_setup`), with ``plan_poses``, a robot model and a
        ``localization_noise``.
    count : int
        Number of poses, >= 1.
    seed : int
        Seeds the random starts of the design and of the inverse kinematics and the random
        comparison: the same inputs give the same plan.

    Returns
    -------
    PosePlan

    Raises
    ------
    SetupError
        When no candidate pose can be reached within the joint limits or passes the cell's
        checks, the hole lies inside an obstacle or the robot's base, or the start
        configuration does not fit the model.
    RobotModelError
        When the URDF or its end-effector frame cannot be used.
    """
    geometry, noise = geometry_of(setup), noise_of(setup)
    try:
        geometry.tooltip_axis
    except ValueError as exc:
        raise SetupError(str(exc), path=setup.path, expected="a tooltip_nominal away from the end-effector origin",
                         found=str(setup.tooltip_nominal.tolist())) from exc
    if setup.robot is not None:
        urdf, frame = setup.robot.spec.urdf, setup.robot.spec.end_effector_frame
    else:  # a setup built in code: robot_model with urdf and end_effector_frame only
        urdf, frame = urdf_path_of(setup)
    chain = with_joint_limits(load_chain(urdf, frame), setup)
    start = start_configuration(setup.plan_poses.start_configuration, chain, section="plan_poses",
                                path=setup.path, line=setup.plan_poses.line, urdf=urdf)
    cell = load_cell(setup, chain, urdf, geometry.bMo)
    inside = cell.hole_inside()
    if inside is not None:
        raise SetupError(f"the hole {np.round(geometry.hole_in_base, 3).tolist()} m (robot base) lies inside {inside}: "
                         "no pose can put the tooltip there", path=setup.path, line=setup.plan_poses.line,
                         expected="plan_poses.part_in_base placing the hole in free space in front of the robot",
                         found=f"the hole inside {inside}")
    home = chain.forward(np.zeros(chain.nv) if start is None else start)[:3, :3]
    candidates = design.candidate_orientations(geometry, home)
    targets = design.poses_at_hole(geometry, candidates.bRe)
    infos = design.pose_informations(geometry, targets, noise)
    centre, radius = reach(chain)
    allowed = np.linalg.norm(targets[:, :3, 3] - centre, axis=1) <= radius  # the others cannot be reached
    unreachable = [Unreachable(float(candidates.tilt_rad[k]), float(candidates.azimuth_rad[k]),
                               float(candidates.turn_rad[k]), float("inf"), 0) for k in np.flatnonzero(~allowed)]
    unreachable += _unseen(cell, candidates, targets, allowed)
    branch = start if start is not None else _branch_of(cell, candidates, targets, allowed, rng_seed=seed)
    homes, rejected = _screen(cell, candidates, targets, allowed, branch)
    unreachable += rejected
    rng = np.random.default_rng(seed)
    search = _Search(setup, geometry, chain, cell, candidates, targets, infos, noise, count, start, home, seed,
                     unreachable, homes, branch)
    found = search.run(allowed.copy(), strict=True, rng=rng)
    if found is None:  # every choice moves a joint too far somewhere: allow it, with a warning
        found = search.run(allowed.copy(), strict=False, rng=rng)
    choice, solved, motion, rejected = found
    unreachable += rejected
    solutions = [s for s, _ in solved]
    configurations = np.array([s.joints for s in solutions])
    bMe = np.array([chain.forward(q) for q in configurations])
    warnings = list(setup.warnings) + cell.warnings + _step_warnings(chain, cell, configurations, start)
    warnings += [f"the motion: {why}" for k, why in motion.failures if k < 0]
    if unreachable:
        warnings.append(f"{len(unreachable)} candidate pose(s) could not be reached within the joint limits "
                        "(inverse kinematics from the previous pose's configuration, the neutral one, the middle "
                        "of the limits and random ones within them) or failed the cell's checks; other candidates "
                        "were chosen: " + "; ".join(u.describe() for u in unreachable[:5])
                        + (f"; and {len(unreachable) - 5} more" if len(unreachable) > 5 else ""))
    chosen = candidates.subset(choice)
    return PosePlan(
        joint_names=list(chain.joint_names), configurations=configurations, bMe=bMe,
        offsets=np.zeros((count, 3)), tilt_rad=design.tilt_angles(geometry, bMe), azimuth_rad=chosen.azimuth_rad,
        turn_rad=chosen.turn_rad, starts=[s.start for s in solutions],
        predicted=design.predict(geometry, bMe, noise),
        random=_random_comparison(geometry, noise, count, seed + 1, 0.0, home),
        random_turned=_random_comparison(geometry, noise, count, seed + 2, SIMULATE_TURN_RAD, home),
        unreachable=unreachable, candidates=len(candidates), geometry=geometry, setup=setup,
        checks=[c for _, c in solved], motion=motion, cell=cell, warnings=warnings)
