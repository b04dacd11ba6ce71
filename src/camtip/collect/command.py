"""``camtip collect``: the command's library call: a board-view plan run on the robot, the hand-eye folder recorded."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from ..io.files import prepare_output_folder


def collect(plan_path: str | Path, *, robot: str, camera: str, out: str | Path, seed: int = 0, resume: bool = False,
            speed: float | None = None, confirm=None, setup_path: str | Path | None = None, sim_occlude=(),
            sim_kinematic_errors: bool = False, progress=print):
    """``camtip collect``: run a board-view plan and record the hand-eye folder (docs/collect.md).

    Parameters
    ----------
    plan_path : path
        The JSON of ``camtip plan --board-views N --json``.
    robot, camera : str
        ``sim`` or ``ur:HOST``; ``sim``, ``opencv:N``, ``realsense[:SERIAL]`` or ``folder:PATH``.
    out : path
        The folder to write (created if needed).
    seed : int
        The simulation's seed (``sim``).
    resume : bool
        Continue the collection in ``out`` from its first missing stop.
    speed : float, optional
        Scales the cell's joint speed, 0 < speed <= 1; by default 1 in simulation, 0.25 on a real robot.
    confirm : callable, optional
        ``confirm(question) -> bool``, asked before a real robot's first move (required for one).
    setup_path : path, optional
        The setup of the plan; by default the plan's ``setup``.
    sim_occlude : iterable of int
        Stops at which the simulated camera hides half of the board (a test of the checks).
    sim_kinematic_errors : bool
        The simulated arm (UR10e) has kinematic errors (:mod:`camtip.collect.robot_sim`).
    progress : callable
        Receives one line per stop.

    Returns
    -------
    camtip.collect.session.CollectResult
    """
    from .backends import parse_camera, parse_robot
    from .session import load_collect_plan, open_backends, run_collection
    from .stop_files import complete_stops

    robot_choice, camera_choice = parse_robot(robot), parse_camera(camera)
    speed = (1.0 if robot_choice.simulated else 0.25) if speed is None else float(speed)
    if not 0 < speed <= 1:
        raise InputError("bad --speed", expected="a factor of the cell's joint speed, 0 < speed <= 1",
                         found=repr(speed))
    from ..io.board_view_files import read_board_view_plan
    from ..io.files import check_output_folder

    check_output_folder(out)
    only = None
    if resume and Path(out).is_dir():
        numbers = read_board_view_plan(plan_path).numbers
        done = set(complete_stops(Path(out), numbers))
        only = [n for n in numbers if n not in done]
    collect_plan = load_collect_plan(plan_path, setup_path, only=only)
    backends = open_backends(robot_choice, camera_choice, collect_plan, seed=seed, occlude=tuple(sim_occlude),
                             kinematic_errors=sim_kinematic_errors)
    try:
        folder = prepare_output_folder(out)  # after the checks: a refused plan leaves no folder behind
        return run_collection(collect_plan, backends, folder, labels=(robot, camera), seed=seed, resume=resume,
                              speed=speed, confirm=confirm, progress=progress)
    finally:
        backends.close()


def collect_text(result) -> str:
    """The summary of :func:`collect`."""
    from .session import collect_text as text

    return text(result)
