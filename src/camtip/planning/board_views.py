"""Plan the chessboard views of an eye-in-hand hand-eye calibration: stops the camera sees the whole board from.

The view design is :mod:`camtip.planning.views` (pure math: the information of a
view on the keyed core, D-optimal greedy + exchange); the inverse kinematics is
:mod:`camtip.robot.inverse_kinematics`; whether the camera sees the board is
:func:`camtip.vision.visibility.view_of`. Frames: ``b`` the URDF root, ``e`` the end
effector, ``c`` the camera's optical frame (the frame of the images: ``z`` forward, ``x``
right, ``y`` down), ``o`` the board (its own frame, ``z`` into the board). This module
joins them:

1. candidate viewpoints on a grid of distances from the board's centre, tilts of the line
   of sight from the board's normal (up to ``max_tilt``), azimuths of that tilt and rolls
   of the camera about its line of sight (up to ``max_roll``), each looking at the board's
   centre, kept when every corner is in the image with the margin;
2. each candidate solved once from the start configuration (its solution on the start's IK
   branch); one not reached there, or whose solution the ``feasible`` check refuses, is dropped;
3. the D-optimal ``N`` among those not yet refused, for the predicted covariance of ``eMc``
   under the setup's robot noise and the corner noise;
4. the chosen views put in the order of small joint steps of their solutions on the start's
   branch (:func:`camtip.planning.stops.joint_sequence`, as touch plans) and solved each from
   the previous stop's configuration first, then from that solution (the same branch);
5. a view not reached, refused by ``feasible``, or moving a joint more than
   ``cell.max_joint_step_rad`` from the stop before (refused naming the joint) is removed and
   step 3 runs again, until every stop is reached, feasible and within the step bound.

The stops reported are the forward kinematics of the configurations found. The check of a
configuration is one call, ``feasible(q) -> str | None`` (the reason it is refused, or
None), by default the setup's ``cell`` checks (:meth:`camtip.robot.cell.CellModel.check`
without the part's view: the joint limits, ``cell.joint_limits`` replacing the URDF's, the
obstacle boxes, the part's plane when ``plan_poses`` places the part, and collisions when the
URDF has collision geometry). The motion through the stops (joint moves, no approach along
the tool axis) is :func:`camtip.robot.motion.plan_motion`, checked the same way; a stop whose
move fails a check is warned about.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .. import se3
from ..errors import SetupError
from ..io.handeye_names import IMAGE_NAME, ROBOT_POSE_NAME
from . import views as design
from ..model import Setup
from ..vision.detect import subpixel_half_window_px
from ..vision.pnp import project_points, projection_jacobian
from ..vision.render import look_at
from ..vision.visibility import view_of
from ..robot.cell import load_cell, with_joint_limits
from ..robot.motion import Motion, plan_motion
from .candidates import Candidates
from .comparison import RandomComparison, median_draw
from .stops import joint_sequence, pose_distance, start_configuration
from ..robot.inverse_kinematics import RANDOM_STARTS, Chain, IkSolution, default_starts, load_chain, reach, solve

Feasible = Callable[[np.ndarray], "str | None"]
"""``feasible(q)``: why the configuration ``q`` (nv,) cannot be used, or None when it can."""

TILT_STEPS = 3
"""Candidate tilts: 0 and ``max_tilt * k / TILT_STEPS``, k = 1..TILT_STEPS."""
AZIMUTHS = 8
"""Candidate azimuths of the tilt, evenly spaced over a turn."""
ROLL_STEP_RAD = np.pi / 4
"""Largest spacing of the candidate rolls (:func:`candidate_rolls`)."""
ORDER_LENGTH_M = 0.5
"""In the distance between two end-effector poses, a rotation of 1 rad counts as a move of this length."""
RANDOM_DRAWS = 15
"""Seeded draws of random views for the comparison; their median is reported."""
RANDOM_TRIES = 30
"""Random viewpoints tried per view of a draw before the draw gives up."""
FIRST_NUMBER = 1
"""The stops' file numbers start here (as the cell's grabber numbers them)."""


@dataclass
class ViewGeometry:
    """What the view design assumes: the board, the camera and the noise.

    Attributes
    ----------
    bMo : ndarray, shape (4, 4)
        Rough board pose in the robot base, m.
    board : camtip.vision.boards.BoardSpec
    intrinsics : camtip.io.camera_model.CameraIntrinsics
        With the image size.
    eMc : ndarray, shape (4, 4)
        Nominal optical frame in the end effector, m.
    margin_px : float
    distances_m : ndarray, shape (D,)
    max_tilt_rad, max_roll_rad : float
    corner_noise_px : float
    robot_noise : camtip.model.RobotPoseNoise
    prior_information : ndarray, shape (6, 6)
        Of the prior on ``xi`` of ``eMc``.
    """

    bMo: np.ndarray
    board: object
    intrinsics: object
    eMc: np.ndarray
    margin_px: float
    distances_m: np.ndarray
    max_tilt_rad: float
    max_roll_rad: float
    corner_noise_px: float
    robot_noise: object
    prior_information: np.ndarray

    @property
    def centre_o(self) -> np.ndarray:
        """The centre of the board's corners, board frame (3,), m."""
        points = self.board.object_points()
        return 0.5 * (points.min(axis=0) + points.max(axis=0))

    def end_effector(self, oMc: np.ndarray) -> np.ndarray:
        """``bMe`` (..., 4, 4) that puts the camera at ``oMc`` (..., 4, 4)."""
        return self.bMo @ oMc @ se3.inverse(self.eMc)

    def view(self, cMo: np.ndarray):
        """:func:`camtip.vision.visibility.view_of` of the board's corners at ``cMo``: each corner at least
        ``margin_px`` plus :meth:`detector_border_px` inside the image."""
        return view_of(cMo, self.board.object_points(), self.intrinsics,
                       margin_px=self.margin_px + self.detector_border_px(cMo))

    def detector_border_px(self, cMo: np.ndarray) -> float:
        """What the detector needs between a corner and the image border at ``cMo``, pixels.

        Its sub-pixel window (:func:`camtip.vision.detect.subpixel_half_window_px` of the
        closest corners' spacing) and one pixel: measured on rendered images (tilt 34 deg,
        28 px squares), the grid is found with the corners 8 px from the border and missed at
        3.5 px (a 9 px window); 0 when a corner is behind the camera (the view fails anyway).
        """
        columns, rows = self.board.corner_grid
        depths = se3.transform_points(np.asarray(cMo, dtype=float), self.board.object_points())[:, 2]
        if np.any(depths <= 1e-9):
            return 0.0
        pixels = project_points(cMo, self.board.object_points(), self.intrinsics)
        # a single marker's 4 corners (its corner_grid is 1 x 1) go round it: neighbours along one row
        grid = pixels.reshape(rows, columns, 2) if rows * columns == len(pixels) else pixels.reshape(1, -1, 2)
        return float(subpixel_half_window_px(grid) + 1)

    def board_covariances(self, cMo: np.ndarray) -> np.ndarray:
        """Covariance (K, 6, 6) of each board pose ``cMo`` (K, 4, 4) from the corner noise (board frame)."""
        points = self.board.object_points()
        out = np.empty((len(cMo), 6, 6))
        for k, pose in enumerate(cMo):
            jacobian = projection_jacobian(pose, points, self.intrinsics)
            out[k] = self.corner_noise_px**2 * np.linalg.inv(jacobian.T @ jacobian)
        return out

    def board_in_camera(self, bMe: np.ndarray) -> np.ndarray:
        """``cMo`` (..., 4, 4) seen from the end-effector poses ``bMe`` (..., 4, 4) at the nominal camera."""
        return se3.inverse(bMe @ self.eMc) @ self.bMo

    def informations(self, bMe: np.ndarray) -> np.ndarray:
        """:func:`camtip.planning.views.view_informations` (K, 12, 12) of end-effector poses (K, 4, 4)."""
        return design.view_informations(bMe, self.eMc, self.bMo, self.board_covariances(self.board_in_camera(bMe)),
                                        self.robot_noise)


@dataclass
class Viewpoints(Candidates):
    """Camera poses looking at the board's centre, and how each was made.

    Attributes
    ----------
    oMc : ndarray, shape (K, 4, 4)
        The optical frame in the board frame, m.
    distance_m, tilt_rad, azimuth_rad, roll_rad : ndarray, shape (K,)
    """

    oMc: np.ndarray
    distance_m: np.ndarray
    tilt_rad: np.ndarray
    azimuth_rad: np.ndarray
    roll_rad: np.ndarray


def viewpoints(geometry: ViewGeometry, distance, tilt, azimuth, roll) -> Viewpoints:
    """The camera at ``distance`` (m) from the board's centre, its line of sight ``tilt`` (rad) from the
    board's normal towards ``azimuth`` (rad, about the board's z from its x), turned by ``roll`` (rad) about
    the line of sight; arrays of one shape (K,)."""
    distance, tilt, azimuth, roll = (np.asarray(v, dtype=float).reshape(-1) for v in (distance, tilt, azimuth, roll))
    centre = geometry.centre_o
    front = -1.0 if geometry.board.faces_negative_z else 1.0  # the printed face: -z of a chessboard, +z of an AprilGrid
    direction = np.column_stack([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), front * np.cos(tilt)])
    cameras = centre + distance[:, None] * direction
    oMc = np.array([se3.inverse(look_at(centre, p, r)) for p, r in zip(cameras, roll)]).reshape(-1, 4, 4)
    return Viewpoints(oMc, distance, tilt, azimuth, roll)


def candidate_rolls(max_roll_rad: float) -> np.ndarray:
    """The candidate rolls (R,), rad: ``max_roll * k / n``, k = -n..n, ``n`` the fewest steps of at most
    :data:`ROLL_STEP_RAD` (5 rolls for a quarter turn each way, 8 for a full turn: +pi is the view of -pi)."""
    steps = max(int(np.ceil(max_roll_rad / ROLL_STEP_RAD - 1e-9)), 1)
    rolls = max_roll_rad * np.arange(-steps, steps + 1) / steps
    return np.unique(rolls[:-1] if max_roll_rad >= np.pi - 1e-9 else rolls)


def candidate_viewpoints(geometry: ViewGeometry) -> Viewpoints:
    """The grid of the module docstring (step 1), only the viewpoints that see every corner with the margin."""
    tilts = geometry.max_tilt_rad * np.arange(1, TILT_STEPS + 1) / TILT_STEPS
    azimuths = 2 * np.pi * np.arange(AZIMUTHS) / AZIMUTHS
    rolls = candidate_rolls(geometry.max_roll_rad)
    directions = [(0.0, 0.0)] + [(t, a) for t in tilts for a in azimuths] if geometry.max_tilt_rad > 0 \
        else [(0.0, 0.0)]
    grid = np.array([(d, t, a, r) for d in geometry.distances_m for t, a in directions for r in rolls])
    candidates = viewpoints(geometry, *grid.T)
    seen = [geometry.view(se3.inverse(m)).sees_all for m in candidates.oMc]
    return candidates.subset(np.flatnonzero(seen))


def random_viewpoints(geometry: ViewGeometry, count: int, rng: np.random.Generator) -> Viewpoints:
    """``count`` viewpoints drawn uniformly: distance within the range, direction uniform over the cap of
    ``max_tilt`` around the normal, roll within ``+-max_roll``."""
    low, high = float(np.min(geometry.distances_m)), float(np.max(geometry.distances_m))
    cos_tilt = rng.uniform(np.cos(geometry.max_tilt_rad), 1.0, size=count)
    return viewpoints(geometry, rng.uniform(low, high, size=count), np.arccos(cos_tilt),
                      rng.uniform(0, 2 * np.pi, size=count),
                      rng.uniform(-geometry.max_roll_rad, geometry.max_roll_rad, size=count))


@dataclass
class Stop:
    """One planned view: where the camera is, what it sees, how the robot gets there.

    Attributes
    ----------
    number : int
        The file number (``image-N.png``, ``pose_fPe_N.yaml``).
    distance_m, tilt_rad, azimuth_rad, roll_rad : float
        The viewpoint (:func:`viewpoints`).
    pixel_box : tuple of 4 floats
        ``(u_min, v_min, u_max, v_max)`` of the board's corners, pixels.
    depth_range_m : tuple of 2 floats
        Nearest and farthest corner along the optical axis, m.
    ik_start : str
        The start of the inverse kinematics that reached it.
    largest_joint_move_rad : float
        The largest joint move from the previous stop (the start configuration for the first).
    largest_joint : str
        The joint that makes it.
    """

    number: int
    distance_m: float
    tilt_rad: float
    azimuth_rad: float
    roll_rad: float
    pixel_box: tuple
    depth_range_m: tuple
    ik_start: str
    largest_joint_move_rad: float
    largest_joint: str

    @property
    def image(self) -> str:
        return IMAGE_NAME.format(self.number)

    @property
    def robot_pose(self) -> str:
        return ROBOT_POSE_NAME.format(self.number)


@dataclass
class BoardViewPlan:
    """What :func:`plan_board_views` proposes.

    Attributes
    ----------
    joint_names : list of str
        The model's joint order.
    start : ndarray, shape (nv,)
        The start configuration (rad, m).
    configurations : ndarray, shape (N, nv)
        The stops, in order (rad, m), within the limits and feasible.
    bMe : ndarray, shape (N, 4, 4)
        Forward kinematics of the configurations: the end effector in the URDF root, m.
    stops : list of Stop
    predicted : camtip.planning.views.ViewPrediction
        Of the camera pose ``eMc`` (optical frame) from these views.
    random : camtip.planning.comparison.RandomComparison or None
        None when no draw of random views was complete.
    candidates : int
        Viewpoints that see the board.
    refused : list of str
        Why chosen viewpoints were replaced (unreachable or not feasible).
    geometry : ViewGeometry
    setup : Setup
    warnings : list of str
    motion : camtip.robot.motion.Motion or None
        From the start through every stop and back (``--urscript``, ``--trajectory``,
        ``--waypoints``).
    """

    joint_names: list[str]
    start: np.ndarray
    configurations: np.ndarray
    bMe: np.ndarray
    stops: list[Stop]
    predicted: design.ViewPrediction
    random: RandomComparison | None
    candidates: int
    refused: list[str]
    geometry: ViewGeometry
    setup: Setup
    warnings: list[str] = field(default_factory=list)
    motion: Motion | None = None

    @property
    def improvement(self) -> float:
        """Random (median) over planned camera-rotation uncertainty; NaN without a random comparison."""
        if self.random is None:
            return float("nan")
        return self.random.predicted.rotation_total_rad / self.predicted.rotation_total_rad

    @property
    def joint_travel_rad(self) -> float:
        """Sum over the moves (start to the last stop) of the largest joint move, rad."""
        return float(sum(s.largest_joint_move_rad for s in self.stops))


def optical_frame_in_end_effector(setup: Setup) -> np.ndarray:
    """``eMc`` of ``board_views.optical_frame`` from the robot model, or the setup's nominal camera."""
    frame = setup.board_views.optical_frame
    if frame is None:
        return np.array(setup.eMc_nominal, dtype=float)
    placements = setup.robot.placements
    if frame not in placements:
        import difflib

        close = difflib.get_close_matches(frame, sorted(placements), n=3)
        raise SetupError(f"board_views.optical_frame {frame!r} is not a link of the robot model", path=setup.path,
                         line=setup.board_views.line, expected="a link of " + str(setup.robot.spec.urdf)
                         + (f" (did you mean {', '.join(close)}?)" if close else ""), found=frame)
    return setup.robot.pose(setup.robot.spec.end_effector_frame, frame)


DEFAULT_MAX_TILT_DEG = {"chessboard": 35.0, "charuco": 35.0, "circles": 20.0}
"""``board_views.max_tilt_deg`` by target kind when the setup gives none (35 for the others): 10 degrees below
the tilt up to which every image was found whole at the farthest default distance, 0.7 m
(bench/detection_limits.py: a 9x6 chessboard of 23 px squares up to 45 deg, asymmetric circles 17 px apart up
to 30 deg; docs/plan-board-views.md). The margin covers the 5 degree steps of the measurement and 2.5 sigma of
the prior's 2 degrees on the camera's mounting (the true view is that much more tilted than the planned one: at
40 degrees planned, a rehearsal of the example lost a 0.7 m view to the detector's misfit check). ChArUco takes
the chessboard's; AprilGrid and markers (:data:`FULL_ROLL_KINDS`) keep 35."""


def default_max_tilt_rad(board) -> float:
    """The tilt range of a target without ``board_views.max_tilt_deg`` (:data:`DEFAULT_MAX_TILT_DEG`), rad."""
    return float(np.radians(DEFAULT_MAX_TILT_DEG.get(board.kind, 35.0)))


FULL_ROLL_KINDS = ("chessboard", "circles", "charuco")
"""Targets that get a full turn of roll by default when their origin is unambiguous. Not the AprilGrid nor a
marker: their tags are not found whole at the cell's image noise even untilted (bench/detection_limits.py), a
rehearsal of an AprilGrid plan with a full turn lost a 0.7 m view (one tag found), so they keep the quarter
turn they had until their detection is measured."""


def default_max_roll_rad(board) -> float:
    """The roll range of a target without ``board_views.max_roll_deg``, rad: a full turn (pi) for a target of
    :data:`FULL_ROLL_KINDS` whose origin is unambiguous under every turn (a chessboard of odd x even inner
    corners, asymmetric circles of an odd row count, ChArUco), else a quarter turn (pi / 2: a half turn of a
    :attr:`camtip.vision.boards.BoardSpec.half_turn_symmetric` grid looks the same, its frame would jump by
    180 degrees)."""
    return float(np.pi if board.kind in FULL_ROLL_KINDS and not board.half_turn_symmetric else np.pi / 2)


def geometry_of(setup: Setup, board, intrinsics) -> ViewGeometry:
    """The planner's view of a setup with a ``board_views`` section and a resolved robot model."""
    views = setup.board_views
    roll = default_max_roll_rad(board) if views.max_roll_rad is None else views.max_roll_rad
    tilt = default_max_tilt_rad(board) if views.max_tilt_rad is None else views.max_tilt_rad
    return ViewGeometry(views.bMo, board, intrinsics, optical_frame_in_end_effector(setup), views.image_margin_px,
                        np.asarray(views.distances_m, dtype=float), tilt, roll,
                        views.corner_noise_px, setup.robot_pose_noise, setup.prior_information)


def _reach_feasibly(chain: Chain, target: np.ndarray, previous: np.ndarray, rng: np.random.Generator,
                    feasible: Feasible, random_starts: int = RANDOM_STARTS) -> tuple[IkSolution, str | None]:
    """The inverse kinematics from ``previous`` first, and why its configuration is refused (None: it is not)."""
    solution = solve(chain, target, default_starts(chain, rng, previous, random_starts=random_starts),
                     reference=previous)
    if not solution.reached:
        return solution, f"not reached within the joint limits ({solution.attempts} starts, best {solution.error:.3g})"
    return solution, feasible(solution.joints)


def _largest_move(chain: Chain, q: np.ndarray, previous: np.ndarray) -> tuple[str, float]:
    """The joint that moves most from ``previous`` to ``q`` (nv,) and its move, rad (m)."""
    moves = np.abs(np.asarray(q) - previous)
    j = int(np.argmax(moves))
    return chain.joint_names[j], float(moves[j])


def _reach_on_branch(chain: Chain, target: np.ndarray, previous: np.ndarray, home: np.ndarray | None,
                     rng: np.random.Generator, feasible: Feasible, bound: float) -> tuple[IkSolution, str | None]:
    """A feasible configuration of ``target`` that moves no joint more than ``bound`` (rad) from ``previous``.

    Tried in turn, as :mod:`camtip.planning.pose_plan` keeps a touch plan on one branch: the
    descent from ``previous`` (the same branch), from ``home`` (the view's solution on the start
    configuration's branch); only when neither reaches the view, the first solution from the
    starts of :func:`~camtip.robot.inverse_kinematics.default_starts` (a view whose solutions
    near the branch move a joint too far is refused, not solved on another branch).
    Returns the solution and why it is refused (None: it is not; a step above the bound is
    refused naming the joint).
    """
    starts = default_starts(chain, rng, previous)
    first = [starts[0]] + ([] if home is None else [("the start's branch", home)])
    solutions = [solve(chain, target, [start], reference=previous) for start in first]
    solutions = [s for s in solutions if s.reached]
    if not solutions:
        best = solve(chain, target, starts, reference=previous)
        if not best.reached:
            return best, f"not reached within the joint limits ({len(starts)} starts, best {best.error:.3g})"
        solutions = [best]
    first_reason = None
    for solution in solutions:
        reason = feasible(solution.joints)
        joint, move = _largest_move(chain, solution.joints, previous)
        if reason is None and move <= bound:
            return solution, None
        first_reason = first_reason or reason or (f"joint step: {joint} moves {move:.2f} rad from the stop before "
                                                  f"(more than cell.max_joint_step_rad {bound:g})")
    return solutions[0], first_reason


MARGIN_SIGMAS = 2.5
"""The image margin should cover this many sigma of the image shift the camera's mounting tolerance gives."""


def mounting_shift_px(geometry: ViewGeometry) -> float:
    """1 sigma of the board's shift in the image (pixels, per image axis) that the prior on the camera gives
    at the nearest distance: ``fx * sqrt(rotation std^2 + (translation std / distance)^2)``."""
    covariance = np.linalg.inv(geometry.prior_information)
    rotation, translation = np.sqrt(covariance[3, 3]), np.sqrt(covariance[0, 0])
    return float(geometry.intrinsics.K[0, 0] * np.hypot(rotation, translation / np.min(geometry.distances_m)))


def _margin_warnings(geometry: ViewGeometry) -> list[str]:
    """A warning when the margin covers less than :data:`MARGIN_SIGMAS` of :func:`mounting_shift_px`."""
    shift = mounting_shift_px(geometry)
    if geometry.margin_px >= MARGIN_SIGMAS * shift:
        return []
    return [f"board_views.image_margin_px ({geometry.margin_px:g} px) covers less than {MARGIN_SIGMAS:g} sigma of the "
            f"camera's mounting tolerance ({shift:.0f} px of image shift per sigma at "
            f"{np.min(geometry.distances_m):g} m): on the robot, corners may fall outside the image and views be "
            f"lost; raise it to {np.ceil(MARGIN_SIGMAS * shift):.0f} px"]


def _describe(points: Viewpoints, k: int) -> str:
    return (f"{points.distance_m[k]:.2f} m, tilt {np.degrees(points.tilt_rad[k]):.0f} deg towards "
            f"{np.degrees(points.azimuth_rad[k]):.0f} deg, roll {np.degrees(points.roll_rad[k]):+.0f} deg")


def _stops(geometry: ViewGeometry, chain: Chain, points: Viewpoints, configurations: np.ndarray,
           solutions: list[IkSolution], start: np.ndarray) -> list[Stop]:
    stops, previous = [], start
    for i, q in enumerate(configurations):
        view = geometry.view(geometry.board_in_camera(chain.forward(q)))
        moves = np.abs(q - previous)
        j = int(np.argmax(moves))
        stops.append(Stop(FIRST_NUMBER + i, float(points.distance_m[i]), float(points.tilt_rad[i]),
                          float(points.azimuth_rad[i]), float(points.roll_rad[i]), view.pixel_box, view.depth_range,
                          solutions[i].start, float(moves[j]), chain.joint_names[j]))
        previous = q
    return stops


def _random_comparison(geometry: ViewGeometry, chain: Chain, count: int, seed: int, start: np.ndarray,
                       feasible: Feasible, draws_wanted: int) -> RandomComparison | None:
    """``draws_wanted`` draws of ``count`` random viewpoints that see the board and are reached feasibly
    (inverse kinematics from the start configuration, the neutral one and the middle of the limits)."""
    rng = np.random.default_rng(seed)
    centre, radius = reach(chain)
    predictions, draws = [], []
    for _ in range(draws_wanted):
        infos, poses = [], []
        for _ in range(RANDOM_TRIES * count):
            if len(infos) == count:
                break
            point = random_viewpoints(geometry, 1, rng)
            if not geometry.view(se3.inverse(point.oMc[0])).sees_all:
                continue
            target = geometry.end_effector(point.oMc[0])
            if np.linalg.norm(target[:3, 3] - centre) > radius:
                continue
            solution, refused = _reach_feasibly(chain, target, start, rng, feasible, random_starts=0)
            if refused is None:
                infos.append(geometry.informations(target[None])[0])
                poses.append(chain.forward(solution.joints))
        if len(infos) == count:
            predictions.append(design.predict(np.array(infos), geometry.prior_information))
            draws.append(np.array(poses))
    if not predictions:
        return None
    median, totals = median_draw(predictions)
    description = (f"{count} views drawn uniformly (distance {np.min(geometry.distances_m):g}-"
                   f"{np.max(geometry.distances_m):g} m, within {np.degrees(geometry.max_tilt_rad):.0f} deg of the "
                   f"board's normal, roll within +-{np.degrees(geometry.max_roll_rad):.0f} deg) that see the whole "
                   f"board and are reached feasibly; the draw of median camera-rotation uncertainty among "
                   f"{len(predictions)} (seed {seed})")
    return RandomComparison(predictions[median], totals, seed, description, bMe=draws[median])


SCREEN_PASSES = 3
"""Passes of :func:`_screen` that reach viewpoints from the solutions of their neighbours."""


def _screen(chain: Chain, points: Viewpoints, targets: np.ndarray, allowed: np.ndarray, start: np.ndarray,
            feasible: Feasible) -> tuple[dict[int, np.ndarray], list[str]]:
    """Each allowed viewpoint's solution on the branch of the start configuration.

    One descent from ``start``; then, for a viewpoint it does not reach, passes of one descent
    from the solution of the nearest viewpoint reached so far (end-effector poses, a radian
    counting as :data:`ORDER_LENGTH_M`): the branch followed from the start through
    neighbouring views. A viewpoint still not reached, or whose solution ``feasible`` refuses,
    is disallowed (its other solutions are on other branches, far from the start). Returns
    ``{viewpoint: joints}`` of the passing ones and why the others were disallowed.
    """
    homes: dict[int, np.ndarray] = {}
    reasons: dict[int, str] = {}

    def descend(k: int, x0: np.ndarray, label: str) -> None:
        solution = solve(chain, targets[k], [(label, x0)], reference=start)
        if solution.reached:
            reason = feasible(solution.joints)
            if reason is None:
                homes[k] = solution.joints
                reasons.pop(k, None)
            else:
                reasons[k] = f"on the start configuration's branch, {reason}"

    for k in np.flatnonzero(allowed):
        descend(int(k), start, "the start configuration")
    for _ in range(SCREEN_PASSES):
        left = [int(k) for k in np.flatnonzero(allowed) if int(k) not in homes and int(k) not in reasons]
        if not left or not homes:
            break
        found = len(homes)
        reached = np.array(sorted(homes))
        for k in left:
            j = reached[int(np.argmin([pose_distance(targets[k], targets[r], ORDER_LENGTH_M) for r in reached]))]
            descend(k, homes[int(j)], "a neighbouring view's configuration")
        if len(homes) == found:
            break
    refused = []
    for k in np.flatnonzero(allowed):
        if int(k) not in homes:
            allowed[k] = False
            refused.append(f"{_describe(points, k)}: "
                           + reasons.get(int(k), "not reached on the start configuration's branch"))
    return homes, refused


def _refuse_board_inside(cell, geometry: ViewGeometry, where: dict) -> None:
    """No plan for a board whose frame or centre lies inside an obstacle or the robot (as ``--poses`` refuses a hole
    there): no view could see it."""
    for name, point_o in (("board_in_base", np.zeros(3)), ("the board's centre", geometry.centre_o)):
        point_b = se3.transform_points(geometry.bMo, point_o)
        inside = cell.point_inside(point_b)
        if inside is not None:
            raise SetupError(f"{name} {np.round(point_b, 3).tolist()} m (robot base) lies inside {inside}",
                             **where, expected="board_views.board_in_base in free space in front of the robot",
                             found=f"the board inside {inside}")


def plan_board_views(setup: Setup, board, intrinsics, count: int, *, seed: int = 0,
                     feasible: Feasible | None = None, random_draws: int = RANDOM_DRAWS) -> BoardViewPlan:
    """Propose ``count`` board views (joint configurations) for an eye-in-hand hand-eye calibration.

    Parameters
    ----------
    setup : Setup
        Resolved (:func:`camtip.api.load_setup`), with ``board_views`` and a robot model.
    board : camtip.vision.boards.BoardSpec
    intrinsics : camtip.io.camera_model.CameraIntrinsics
        With the image size.
    count : int
        Number of views, >= 3.
    seed : int
        Seeds the design's random starts, the inverse kinematics' random starts and the
        random comparison: the same inputs give the same plan.
    feasible : callable, optional
        :data:`Feasible`, called on every configuration found; the cell's checks by default.
    random_draws : int
        Draws of random views for the comparison (0: none, ``random`` is then None).

    Returns
    -------
    BoardViewPlan

    Raises
    ------
    SetupError
        When no viewpoint sees the whole board, too few can be reached feasibly, or the
        start configuration does not fit the model.
    RobotModelError
        When the URDF or its end-effector frame cannot be used.
    """
    geometry = geometry_of(setup, board, intrinsics)
    chain = with_joint_limits(load_chain(setup.robot.spec.urdf, setup.robot.spec.end_effector_frame), setup)
    cell = load_cell(setup, chain, setup.robot.spec.urdf,
                     setup.plan_poses.bMo if setup.plan_poses is not None else setup.board_views.bMo)
    if feasible is None:
        def feasible(q: np.ndarray) -> str | None:
            return cell.check(q, view=False).reason
    start = start_configuration(setup.board_views.start_configuration, chain, section="board_views",
                                path=setup.path, line=setup.board_views.line, urdf=setup.robot.spec.urdf)
    start = np.zeros(chain.nv) if start is None else start
    points = candidate_viewpoints(geometry)
    where = dict(path=setup.path, line=setup.board_views.line)
    _refuse_board_inside(cell, geometry, where)
    if len(points) == 0:
        raise SetupError("no candidate viewpoint sees the whole board with the margin", **where,
                         expected=f"board_views distances ({geometry.distances_m.tolist()} m) at which the board "
                                  f"({board.describe()}) fits in the image ({intrinsics.describe()}) with "
                                  f"{geometry.margin_px:g} px to spare", found="none")
    targets = geometry.end_effector(points.oMc)
    infos = geometry.informations(targets)
    centre, radius = reach(chain)
    allowed = np.linalg.norm(targets[:, :3, 3] - centre, axis=1) <= radius
    refused = [f"{_describe(points, k)}: beyond the arm's length" for k in np.flatnonzero(~allowed)]
    rng = np.random.default_rng(seed)
    bound = setup.cell.max_joint_step_rad
    homes, screened = _screen(chain, points, targets, allowed, start, feasible)
    refused += screened
    while True:
        if allowed.sum() < max(count, 3):
            raise SetupError(f"fewer than {max(count, 3)} of {len(points)} viewpoints that see the board can be "
                             "reached feasibly on the start configuration's branch",
                             **where, expected="board_views.board_in_base within the arm's reach, the board's "
                                               "printed face (-z of a chessboard's frame, +z of an AprilGrid's or "
                                               "a marker's) towards the robot",
                             found="; ".join(refused[-3:]))
        choice = design.choose_views(infos, count, geometry.prior_information, allowed=allowed, seed=seed)
        choice = choice[joint_sequence(np.array([homes[int(k)] for k in choice]), start)]
        solutions, failed, previous = [], [], start
        for i, k in enumerate(choice):
            solution, reason = _reach_on_branch(chain, targets[k], previous, homes.get(int(k)), rng, feasible, bound)
            solutions.append(solution)
            if reason is None:
                previous = solution.joints
            else:
                failed.append(i)
                if allowed[k]:
                    allowed[k] = False
                    refused.append(f"{_describe(points, k)}: {reason}")
        if not failed:
            break
    configurations = np.array([s.joints for s in solutions])
    chosen = points.subset(choice)
    warnings = list(setup.warnings) + _margin_warnings(geometry)
    if len(refused):
        warnings.append(f"{len(refused)} viewpoint(s) that see the board were not used (other viewpoints were "
                        "chosen instead): " + "; ".join(refused[:3]) + (f"; and {len(refused) - 3} more"
                                                                        if len(refused) > 3 else ""))
    if len(np.unique(choice)) < len(choice):
        warnings.append(f"the design repeats {len(choice) - len(np.unique(choice))} view(s): a repeated stop is taken "
                        "twice (independent robot and corner noise); fewer views lose little")
    random = _random_comparison(geometry, chain, count, seed + 1, start, feasible, random_draws)
    if random is None and random_draws:
        warnings.append("no draw of random views was complete: no comparison with random views")
    bMe = np.array([chain.forward(q) for q in configurations])
    predicted = design.predict(geometry.informations(bMe), geometry.prior_information)
    motion = plan_motion(cell, configurations, start, approach_lines=False)
    if motion.failures and motion.clearance_m <= 0:  # a program that drives the arm into the cell: not written
        raise SetupError("the motion through the board views collides", **where,
                         expected="a motion from the start through every stop and back that collides with nothing "
                                  "(move the start_configuration, the board or the obstacles)",
                         found="; ".join(why for _, why in motion.failures[:3]))
    warnings += cell.warnings + [f"the motion to stop {k + 1}: {why}" for k, why in motion.failures]
    stops = _stops(geometry, chain, chosen, configurations, solutions, start)
    warnings += [f"stop {stop.number}: {stop.largest_joint} moves {stop.largest_joint_move_rad:.2f} rad from the "
                 f"stop before (above cell.max_joint_step_rad {bound:g}: the arm may change its IK branch there)"
                 for stop in stops if stop.largest_joint_move_rad > bound]
    return BoardViewPlan(list(chain.joint_names), start, configurations, bMe, stops, predicted, random,
                         len(points), refused, geometry, setup, warnings, motion)
