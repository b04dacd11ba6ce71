"""The session of ``camtip collect``: the plan re-checked, the backends opened, the loop over the stops.

1. :func:`load_collect_plan` reads a board-view plan JSON (``camtip plan --board-views``) and the
   setup it was made from (the plan's ``setup`` key, or ``--setup``), and checks it again before the
   robot moves: the URDF still gives the plan's end-effector poses, every stop passes the cell's checks
   (:meth:`camtip.robot.cell.CellModel.check`: joint limits, obstacles, the part's plane) and the
   joint-space motion through the stops to take passes them too (:func:`camtip.robot.motion.plan_motion`).
2. :func:`open_backends` opens ``--robot`` and ``--camera``; with ``sim`` both, the truth is drawn as
   the rehearsal draws it (:func:`camtip.simulate.simulate_board_views` with ``default_rng(seed)``:
   the same true camera and board as ``camtip simulate --plan`` with that seed).
3. :func:`run_collection` goes to the start configuration, then to every stop not yet in the folder:
   it moves, waits until two frames agree (:mod:`.checks`), reads the joint values, checks them against
   the commanded ones and writes the stop as one set (:mod:`.stop_files`): ``image-N.png``,
   ``pose_fPe_N.yaml`` (the URDF's forward kinematics of the measured joint values: the frame of the
   plan, whatever the controller's TCP setting), ``configuration_N``. A stop that fails a check is
   skipped: its number stays a gap (``camtip handeye`` pairs files by number), the reason goes to the
   progress line and to ``collect.json``. Ctrl-C or a robot or camera error stops the motion
   (``Robot.stop``), records the state in ``collect.json`` and leaves only complete stops; ``--resume``
   takes every stop that is not complete, in the plan's order.

``collect.json`` (rewritten atomically after each stop): ``kind`` ``"collect"``, ``plan``, ``setup``,
``robot``, ``camera``, ``seed``, ``speed``, ``status`` (``running``, ``complete``, ``interrupted``,
``robot error``, ``camera error``), ``stops`` (per stop taken or skipped: ``number``, ``status``,
``reason``, ``corners``, ``still_px``, ``joint_error_rad``, ``controller_pose``), ``taken``,
``skipped`` (``{number, reason}``), ``missing`` (stops not yet tried), ``handeye_command``, ``warnings``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import CamtipError, InputError
from . import checks
from .backends import BackendChoice, CameraError, RobotError, parse_camera, parse_robot
from .stop_files import complete_stops, remove_partial, stop_names, write_stop

SUMMARY_NAME = "collect.json"
JOINT_MATCH_M = 1e-3
"""Largest distance between the plan's end-effector pose and the URDF's forward kinematics of its
configuration, m: more means the robot model changed since the plan was made."""


class CollectInterrupted(CamtipError):
    """Ctrl-C during ``camtip collect``: the motion was stopped, the folder holds complete stops only."""

    exit_status = 130


@dataclass
class CollectPlan:
    """A board-view plan ready to run.

    Attributes
    ----------
    path : Path
    plan : camtip.io.board_view_files.BoardViewPlanFile
    joint_names : list of str
    configurations : ndarray, shape (N, nv)
        The stops' joint values, rad (m for a prismatic joint), the order of ``joint_names``.
    start : ndarray, shape (nv,)
        The start configuration: the first move goes there.
    setup_path : Path
    setup : camtip.model.Setup
    chain : camtip.robot.inverse_kinematics.Chain
        The URDF's kinematics of the end effector, with the cell's joint limits.
    cell : camtip.robot.cell.CellModel
    route : list of int
        Indices of the stops the robot goes through, in order (all of them, but for ``--resume``).
    via : int or None
        ``--resume``: the index of the last complete stop before the first one to take, passed through
        without a picture so that the robot comes to that stop as in an uninterrupted run.
    warnings : list of str
    """

    path: Path
    plan: object
    joint_names: list
    configurations: np.ndarray
    start: np.ndarray
    setup_path: Path
    setup: object
    chain: object
    cell: object
    route: list = field(default_factory=list)
    via: int | None = None
    warnings: list = field(default_factory=list)

    @property
    def numbers(self) -> list[int]:
        return list(self.plan.numbers)


@dataclass
class StopOutcome:
    """One stop of a run: taken (its files written) or skipped (``reason`` says why)."""

    number: int
    taken: bool
    reason: str = ""
    corners: int = 0
    still_px: float | None = None
    joint_error_rad: float | None = None
    controller_pose: dict | None = None

    def to_dict(self) -> dict:
        return {"number": self.number, "status": "taken" if self.taken else "skipped", "reason": self.reason,
                "corners": self.corners, "still_px": self.still_px, "joint_error_rad": self.joint_error_rad,
                "controller_pose": self.controller_pose}


@dataclass
class CollectResult:
    """What ``camtip collect`` did.

    Attributes
    ----------
    folder : Path
    stops : list of StopOutcome
        Every stop taken or skipped so far, this run's and the earlier runs' (``--resume``), by number.
    already : list of int
        The stops that were complete before this run.
    missing : list of int
        Stops neither taken nor skipped (none after a complete run).
    handeye_command : str
        The ``camtip handeye`` line that reads the folder.
    handeye_arguments : list of str
        Its words (``camtip collect --calibrate`` runs them).
    truth : Path or None
        ``truth.json`` (``sim`` only).
    warnings : list of str
    """

    folder: Path
    stops: list
    already: list
    missing: list
    handeye_command: str
    handeye_arguments: list = field(default_factory=list)
    truth: Path | None = None
    warnings: list = field(default_factory=list)

    @property
    def taken(self) -> list[int]:
        return [s.number for s in self.stops if s.taken]

    @property
    def skipped(self) -> list[StopOutcome]:
        return [s for s in self.stops if not s.taken]


# ---------------------------------------------------------------------------------------- the plan
def _joint_values(document: dict, path: str, key: str, shape: tuple) -> np.ndarray:
    try:
        values = np.array(document.get(key), dtype=float)
    except (TypeError, ValueError):
        values = None
    if values is None or values.shape != shape or not np.all(np.isfinite(values)):
        raise InputError(f"bad {key} in the board-view plan", path=path, expected=f"finite numbers of shape {shape}",
                         found=repr(document.get(key))[:60])
    return values


def _setup_path(document: dict, plan_path: Path, setup_path) -> Path:
    if setup_path is not None:
        return Path(setup_path)
    named = document.get("setup")
    if not isinstance(named, str):
        raise InputError("the board-view plan does not name its setup", path=str(plan_path),
                         expected="a plan of camtip plan --board-views with a setup key, or --setup SETUP.yaml "
                                  "(the setup the plan was made from)", found="no setup key")
    return plan_path.parent / named


def load_collect_plan(plan_path: str | Path, setup_path: str | Path | None = None, *,
                      only: list[int] | None = None) -> CollectPlan:
    """Read a board-view plan and check it against its setup's cell before the robot moves.

    Parameters
    ----------
    plan_path : path
        The JSON of ``camtip plan --board-views N --json``.
    setup_path : path, optional
        The setup YAML (with ``robot_model``); by default the plan's ``setup``.
    only : list of int, optional
        The stop numbers to take (``--resume``): the motion is checked through these.

    Raises
    ------
    InputError
        Naming the plan or the setup: not a board-view plan, no setup, joint names that are not the
        URDF's, a robot model that no longer gives the plan's poses, a stop or a move that fails the
        cell's checks.
    """
    from ..commands.setup import load_setup
    from ..io.board_view_files import KIND, read_board_view_plan
    from ..io.pose_plan_files import read_plan_document
    from ..robot.cell import load_cell, with_joint_limits
    from ..robot.inverse_kinematics import load_chain

    plan_path = Path(plan_path)
    document = read_plan_document(plan_path)
    if document.get("kind") != KIND:
        raise InputError("not a board-view plan", path=str(plan_path),
                         expected=f"kind {KIND!r} (camtip plan --board-views N --json)", found=repr(document["kind"]))
    plan = read_board_view_plan(plan_path, document)
    names = document.get("joint_names")
    count = len(plan.numbers)
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise InputError("bad joint_names in the board-view plan", path=str(plan_path),
                         expected="a list of joint names", found=repr(names)[:60])
    configurations = _joint_values(document, str(plan_path), "configurations", (count, len(names)))
    start = (configurations[0] if document.get("start_configuration") is None
             else _joint_values(document, str(plan_path), "start_configuration", (len(names),)))
    setup_file = _setup_path(document, plan_path, setup_path)
    setup = load_setup(setup_file)
    if setup.robot is None:
        raise InputError("the setup has no robot model", path=str(setup_file),
                         expected="robot_model: {urdf, end_effector_frame, ...} (the setup of the plan)")
    spec = setup.robot.spec
    chain = with_joint_limits(load_chain(spec.urdf, spec.end_effector_frame), setup)
    if list(chain.joint_names) != names:
        raise InputError("the plan's joints are not the robot model's", path=str(plan_path),
                         expected=f"joint_names {list(chain.joint_names)} (the URDF of {setup_file.name})",
                         found=str(names))
    # the part the cell's checks keep clear of, as camtip plan --board-views takes it (the board without either)
    bMo = (setup.plan_poses.bMo if setup.plan_poses is not None
           else setup.board_views.bMo if setup.board_views is not None else plan.bMo)
    cell = load_cell(setup, chain, spec.urdf, bMo)
    route, via = _route(plan.numbers, only)
    collect_plan = CollectPlan(plan_path, plan, names, configurations, start, setup_file, setup, chain, cell,
                               route, via)
    collect_plan.warnings = check_plan(collect_plan)
    return collect_plan


def _route(numbers: list[int], only: list[int] | None) -> tuple[list[int], int | None]:
    """The indices the robot goes through and the stop passed through first (module notes of ``via``)."""
    if only is None:
        return list(range(len(numbers))), None
    take = [k for k, n in enumerate(numbers) if n in only]
    if not take:
        return [], None
    before = [k for k in range(take[0]) if numbers[k] not in only]
    via = before[-1] if before else None
    return ([via] if via is not None else []) + take, via


def check_plan(collect_plan: CollectPlan) -> list[str]:
    """The checks before the first move (module notes), along ``collect_plan.route``; returns the warnings
    (joint steps above ``cell.max_joint_step_rad``, but at the stop passed through).

    Raises
    ------
    InputError
        Naming the plan, the stop and the check that failed.
    """
    from ..robot.motion import plan_motion

    cp, where = collect_plan, dict(path=str(collect_plan.path))
    for number, q, bMe in zip(cp.numbers, cp.configurations, cp.plan.bMe):
        gap = float(np.linalg.norm(cp.chain.forward(q)[:3, 3] - bMe[:3, 3]))
        if gap > JOINT_MATCH_M:
            raise InputError(f"stop {number}: the robot model puts the end effector {1e3 * gap:.1f} mm from the "
                             "plan's end_effector_in_base", **where,
                             expected=f"the URDF the plan was made with (plan again with {cp.setup_path.name})",
                             found=f"{1e3 * gap:.1f} mm")
    keep = cp.route
    warnings, previous = [], cp.start
    bound = cp.setup.cell.max_joint_step_rad
    for k in keep:
        check = cp.cell.check(cp.configurations[k], previous, view=False)
        if not check.passed:
            raise InputError(f"stop {cp.numbers[k]} fails the cell's checks: {check.reason}", **where,
                             expected="stops that pass the setup's cell (plan again)", found=check.reason)
        if k != cp.via and check.largest_move_rad is not None and check.largest_move_rad > bound:
            warnings.append(f"stop {cp.numbers[k]}: {check.largest_move_joint} moves {check.largest_move_rad:.2f} "
                            f"rad from the configuration before (above cell.max_joint_step_rad {bound:g})")
        previous = cp.configurations[k]
    if keep:
        motion = plan_motion(cp.cell, cp.configurations[keep], cp.start, approach_lines=False)
        for k, why in motion.failures:
            stop = "the start" if k < 0 else f"stop {cp.numbers[keep[k]]}"
            raise InputError(f"the motion to {stop} fails the cell's checks: {why}", **where,
                             expected="a motion that passes the setup's cell (plan again)", found=why)
    return warnings + list(cp.cell.warnings)


# ------------------------------------------------------------------------------------- the backends
@dataclass
class Backends:
    """The opened robot and camera, the truth of a simulation (None on a real cell) and its arm's kinematic
    errors (a :class:`camtip.arm.KinematicErrors`, or None)."""

    robot: object
    camera: object
    truth: object | None = None
    kinematic_errors: object | None = None

    def close(self) -> None:
        for backend in (self.camera, self.robot):
            backend.close()


def open_backends(robot: str | BackendChoice, camera: str | BackendChoice, collect_plan: CollectPlan, *,
                  seed: int = 0, occlude=(), kinematic_errors: bool = False) -> Backends:
    """The backends of ``--robot`` and ``--camera`` (``sim`` goes with ``sim`` only).

    Raises
    ------
    InputError
        For an unknown backend, a simulated camera on a real robot (or the reverse), ``occlude``
        without the simulated camera, ``kinematic_errors`` without the simulated UR10e.
    """
    robot = parse_robot(robot) if isinstance(robot, str) else robot
    camera = parse_camera(camera) if isinstance(camera, str) else camera
    if robot.simulated != camera.simulated:
        raise InputError("--robot sim and --camera sim go together", expected="both sim (a rehearsal) or both real",
                         found=f"--robot {robot.kind} --camera {camera.kind}")
    if occlude and not camera.simulated:
        raise InputError("--sim-occlude is an option of the simulated camera", expected="--camera sim",
                         found=f"--camera {camera.kind}")
    if kinematic_errors and not robot.simulated:
        raise InputError("--sim-kinematic-errors is an option of the simulated robot", expected="--robot sim",
                         found=f"--robot {robot.kind}")
    plan = collect_plan.plan
    if robot.simulated:
        return _simulated(collect_plan, seed, occlude, kinematic_errors)
    from .robot_ur import URRobot

    opened = URRobot(robot.argument, collect_plan.setup.cell.joint_speed_rad_s)
    try:
        return Backends(opened, _real_camera(camera, plan.intrinsics))
    except BaseException:
        opened.close()
        raise


def _simulated(collect_plan: CollectPlan, seed: int, occlude, kinematic_errors: bool) -> Backends:
    from ..arm import UR10E_JOINT_NAMES
    from ..simulate import simulate_board_views
    from .camera_sim import SimCamera
    from .robot_sim import SimRobot, draw_arm_errors

    plan = collect_plan.plan
    arm_errors = draw_arm_errors(collect_plan.joint_names, seed) if kinematic_errors else None
    if kinematic_errors and arm_errors is None:
        raise InputError("--sim-kinematic-errors: the simulator has the kinematic errors of the UR10e chain only",
                         path=str(collect_plan.path), expected=f"joint_names {list(UR10E_JOINT_NAMES)}",
                         found=str(collect_plan.joint_names))
    truth = simulate_board_views(np.empty((0, 4, 4)), plan.eMc, plan.bMo, plan.prior_std, plan.robot_pose_noise,
                                 np.random.default_rng(seed))
    robot = SimRobot(collect_plan.chain, plan.robot_pose_noise, seed, arm_errors)
    camera = SimCamera(robot, truth.eMc_true, truth.bMo_true, plan.board, plan.intrinsics, plan.corner_noise_px,
                       seed, occlude)
    return Backends(robot, camera, truth, None if arm_errors is None else arm_errors[1])


def _real_camera(camera: BackendChoice, intrinsics):
    if camera.kind == "opencv":
        from .camera_opencv import OpenCVCamera

        return OpenCVCamera(int(camera.argument))
    if camera.kind == "realsense":
        from .camera_realsense import RealSenseCamera

        return RealSenseCamera(camera.argument, intrinsics.width, intrinsics.height)
    from .camera_folder import FolderCamera

    return FolderCamera(camera.argument)


# -------------------------------------------------------------------------------------- the session
@dataclass
class Session:
    """One run: the plan, the backends, the folder and how to report progress."""

    collect_plan: CollectPlan
    robot: object
    camera: object
    folder: Path
    header: str
    speed: float
    progress: Callable[[str], None]
    summary: dict

    def take(self, index: int, total: int, number: int, q: np.ndarray) -> StopOutcome:
        """Move to stop ``number`` (the ``index``-th of ``total`` to take), check, write; the outcome."""
        self.robot.move_to(q, self.speed, stop=number)
        outcome = self._take_at(number, q)
        what = (f"taken: {stop_names(number)[-1]}, {outcome.corners} corners, still to {outcome.still_px:.2f} px, "
                f"joints within {outcome.joint_error_rad:.1e} rad" if outcome.taken else f"skipped: {outcome.reason}")
        self.progress(f"stop {index} of {total} (number {number}): {what}")
        return outcome

    def _take_at(self, number: int, q: np.ndarray) -> StopOutcome:
        from ..io.result_json import pose_to_dict

        image, board, shift = self._still_image()
        if image is None:
            return StopOutcome(number, False, board.reason, board.corners, shift)
        measured = np.asarray(self.robot.configuration(), dtype=float)
        error, joint = checks.joint_error(measured, q)
        if error > checks.JOINT_TOLERANCE_RAD:
            return StopOutcome(number, False, f"{self.collect_plan.joint_names[joint]} is {error:.2g} rad from the "
                                              f"commanded value (at most {checks.JOINT_TOLERANCE_RAD:g})",
                               board.corners, shift, error)
        controller = self.robot.controller_pose()
        write_stop(self.folder, number, image, self.collect_plan.chain.forward(measured), measured, self.header)
        return StopOutcome(number, True, "", board.corners, shift, error,
                           None if controller is None else pose_to_dict(np.asarray(controller)))

    def _still_image(self):
        """``(image, BoardCheck, shift_px)`` of the second of two frames that agree; image None when the board
        check fails or the frames never agree."""
        from ..vision.detect import detect_board

        plan = self.collect_plan.plan
        width, height = plan.intrinsics.width, plan.intrinsics.height
        shift = None
        for _ in range(checks.STILL_TRIES):
            detections, images = [], []
            for _frame in range(2):
                image = self.camera.grab()
                detection = detect_board(image, plan.board)
                board = checks.check_board(detection, width, height)
                if not board.passed:
                    return None, board, shift
                detections.append(detection)
                images.append(image)
            shift = checks.corner_shift_px(*detections)
            if shift <= checks.STILL_PX:
                return images[1], board, shift
        return None, checks.BoardCheck(False, f"the image is not still: the corners moved {shift:.2f} px between "
                                              f"two frames (at most {checks.STILL_PX:g}), {checks.STILL_TRIES} "
                                              "tries", board.corners), shift

    def record(self, status: str, outcomes: dict[int, StopOutcome]) -> None:
        """Rewrite ``collect.json`` with the stops so far."""
        from ..io.files import atomic_write_text

        stops = [outcomes[n] for n in self.collect_plan.numbers if n in outcomes]
        self.summary.update(status=status, stops=[s.to_dict() for s in stops],
                            taken=[s.number for s in stops if s.taken],
                            skipped=[{"number": s.number, "reason": s.reason} for s in stops if not s.taken],
                            missing=[n for n in self.collect_plan.numbers if n not in outcomes])
        atomic_write_text(self.folder / SUMMARY_NAME, json.dumps(self.summary, indent=2) + "\n")


def _previous_summary(folder: Path, summary: dict, resume: bool, complete: list[int]) -> dict:
    """The ``collect.json`` of an earlier run, checked to be of the same plan, seed and backends."""
    path = folder / SUMMARY_NAME
    if not resume:
        if complete or path.exists():
            raise InputError("the folder already holds a collection", path=str(folder),
                             expected="--resume to continue it, or another --out",
                             found=f"{len(complete)} complete stop(s)"
                             + (f" and {SUMMARY_NAME}" if path.exists() else ""))
        return {}
    if not path.exists():
        return {}
    try:
        previous = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read the collection to resume ({exc})", path=str(path),
                         expected=f"the {SUMMARY_NAME} of camtip collect") from exc
    for key in ("plan", "seed", "robot", "camera"):
        if previous.get(key) != summary[key]:
            raise InputError(f"--resume with another {key} than the collection in the folder", path=str(path),
                             expected=f"{key} {previous.get(key)!r} (as the run that began it)",
                             found=repr(summary[key]))
    return previous


def _outcome(entry: dict) -> StopOutcome:
    return StopOutcome(int(entry["number"]), entry.get("status") == "taken", entry.get("reason", ""),
                       int(entry.get("corners", 0)), entry.get("still_px"), entry.get("joint_error_rad"),
                       entry.get("controller_pose"))


def run_collection(collect_plan: CollectPlan, backends: Backends, folder: Path, *, labels: tuple[str, str],
                   seed: int = 0, resume: bool = False, speed: float = 1.0,
                   confirm: Callable[[str], bool] | None = None,
                   progress: Callable[[str], None] = print) -> CollectResult:
    """Take every stop of the plan not yet in ``folder`` (module notes).

    Parameters
    ----------
    collect_plan : CollectPlan
    backends : Backends
    folder : Path
        The hand-eye folder (it exists).
    labels : (str, str)
        ``--robot`` and ``--camera`` as given, for ``collect.json`` and the files' header.
    seed : int
    resume : bool
        Continue the collection in ``folder``; without it the folder must hold none.
    speed : float
        Scales the cell's joint speed, 0 < speed <= 1.
    confirm : callable, optional
        Asked before the first move of a real robot; False stops with nothing moved. Required for a
        real robot (the caller passes one that says yes for ``--yes``).
    progress : callable
        Receives one line per stop.

    Raises
    ------
    InputError
        A folder that holds another collection (or one without ``--resume``), a first move not confirmed.
    CollectInterrupted
        Ctrl-C: the motion was stopped; the folder holds complete stops.
    RobotError, CameraError
        The robot or the camera failed: the motion was stopped; the folder holds complete stops.
    """
    from ..commands.boards import handeye_arguments
    from ..commands.simulate import write_board_view_folder_files, write_board_view_truth
    from ..io.files import refuse_overwriting_inputs

    cp, plan = collect_plan, collect_plan.plan
    robot, camera = backends.robot, backends.camera
    summary = {"kind": "collect", "plan": str(cp.path.resolve()), "setup": str(cp.setup_path.resolve()),
               "robot": labels[0], "camera": labels[1], "seed": int(seed), "speed": float(speed)}
    refuse_overwriting_inputs([(f"--out ({name})", folder / name)
                               for name in (SUMMARY_NAME, "setup.yaml", "camera.xml", "truth.json")],
                              [cp.path, cp.setup_path])
    complete = complete_stops(folder, cp.numbers)
    previous = _previous_summary(folder, summary, resume, complete)
    outcomes = {e["number"]: _outcome(e) for e in previous.get("stops", []) if e.get("number") in complete}
    todo = [(k, cp.numbers[k]) for k in cp.route if k != cp.via and cp.numbers[k] not in complete]
    if todo and robot.real and not (confirm is not None and confirm(
            f"Move the robot at {speed:g} x {cp.setup.cell.joint_speed_rad_s:g} rad/s to the start configuration, "
            f"then through {len(todo)} stop(s)?")):
        raise InputError("the first move was not confirmed: the robot did not move", expected="yes (or --yes)")
    for _, number in todo:
        remove_partial(folder, number)
    header = f"camtip collect {cp.path.name} --robot {labels[0]} --camera {labels[1]} --seed {seed}"
    target = write_board_view_folder_files(plan, folder, header)
    truth = None if backends.truth is None else write_board_view_truth(backends.truth, plan, cp.path, seed, folder,
                                                                       target, _extra_truth(backends))
    arguments = handeye_arguments(plan.board, str(folder), setup=folder / "setup.yaml", target=target)
    command = " ".join(arguments)
    warnings = list(dict.fromkeys(previous.get("warnings", []) + list(cp.warnings)))
    summary.update(handeye_command=command, warnings=warnings)
    session = Session(cp, robot, camera, folder, header, speed, progress, summary)
    status = "running"
    try:
        if todo:
            robot.move_to(cp.start, speed)
            if cp.via is not None:
                robot.move_to(cp.configurations[cp.via], speed)
        for index, (k, number) in enumerate(todo, start=1):
            outcomes[number] = session.take(index, len(todo), number, cp.configurations[k])
            session.record(status, outcomes)
        if todo:
            robot.move_to(cp.start, speed)
        status = "complete"
    except KeyboardInterrupt as exc:
        robot.stop()
        status = "interrupted"
        raise CollectInterrupted(_stopped_message("interrupted", folder, outcomes, cp)) from exc
    except (RobotError, CameraError) as exc:
        robot.stop()
        status = "robot error" if isinstance(exc, RobotError) else "camera error"
        raise type(exc)(f"{exc}; {_stopped_message('stopped', folder, outcomes, cp)}") from exc
    finally:
        session.record(status, outcomes)
    return CollectResult(folder, [outcomes[n] for n in cp.numbers if n in outcomes], complete,
                         [n for n in cp.numbers if n not in outcomes], command, arguments, truth, warnings)


def _extra_truth(backends: Backends) -> dict:
    """``kinematic_errors`` of truth.json with ``--sim-kinematic-errors``: ``zero_offsets_rad`` (per joint)
    and ``placement_twists`` (per joint ``[v, w]``, m and rad, in the joint frame: camtip.arm's convention)."""
    errors = backends.kinematic_errors
    if errors is None:
        return {}
    return {"kinematic_errors": {"zero_offsets_rad": np.asarray(errors.zero_offsets).tolist(),
                                 "placement_twists": np.asarray(errors.placement_twists).tolist()}}


def _stopped_message(what: str, folder: Path, outcomes: dict, cp: CollectPlan) -> str:
    taken = sum(1 for o in outcomes.values() if o.taken)
    return (f"{what}: the motion was stopped; {folder} holds {taken} complete stop(s) of {len(cp.numbers)}; "
            f"continue with the same command and --resume")


def collect_text(result: CollectResult) -> str:
    """The summary that ``camtip collect`` prints at the end."""
    total = len(result.stops) + len(result.missing)
    lines = [f"camtip collect: {len(result.taken)} of {total} stop(s) in {result.folder}"
             + (f" ({len(result.already)} from an earlier run)" if result.already else "")]
    lines += [f"  skipped stop {s.number}: {s.reason}" for s in result.skipped]
    if result.missing:
        lines.append(f"  not taken yet: {', '.join(map(str, result.missing))} (--resume continues)")
    lines += [f"  warning: {w}" for w in result.warnings]
    if result.truth is not None:
        lines.append(f"  the simulation's truth: {result.truth}")
    lines += ["Next:", f"  {result.handeye_command}"]
    return "\n".join(lines)
