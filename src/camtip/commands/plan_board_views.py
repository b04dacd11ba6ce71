"""``camtip plan --board-views``: robot stops that show the board to the camera."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.files import atomic_write_text
from ..io.setup_yaml import check_image_margin, write_setup
from ..model import Setup
from .boards import handeye_command
from .outputs import check_outputs
from .plan_poses import _write_plan_files
from .setup import load_setup


MAX_BOARD_VIEWS = 100
"""``camtip plan --board-views N`` accepts :data:`camtip.estimation.handeye.MIN_POSES` <= N <= this."""


@dataclass
class BoardViewCompanions:
    """The files a board-view plan writes beside its JSON (or configurations CSV) for the real recording.

    Attributes
    ----------
    setup : Path or None
        ``PLAN.setup.yaml``: ``camera_nominal`` (the nominal optical frame), ``prior_std`` and
        ``robot_pose_noise`` of the prediction. None when the plan writes no file.
    target : Path or None
        An AprilGrid's ``PLAN.target.yaml`` (Kalibr's format), else None.
    camera : str or None
        The intrinsics file the plan used (``--camera`` of the next command).
    """

    setup: Path | None
    target: Path | None
    camera: str | None

    @classmethod
    def of(cls, board, intrinsics_path, json_path=None, out_path=None) -> BoardViewCompanions:
        plan_file = json_path if json_path is not None else out_path
        if plan_file is None:
            return cls(None, None, None if intrinsics_path is None else str(intrinsics_path))
        plan_file = Path(plan_file)
        target = plan_file.with_name(plan_file.stem + ".target.yaml") if board.kind == "aprilgrid" else None
        return cls(plan_file.with_name(plan_file.stem + ".setup.yaml"), target,
                   None if intrinsics_path is None else str(intrinsics_path))

    def command(self, board, folder: str = "DIR") -> str:
        """The next command; without companion files, ``SETUP.yaml`` (and ``TARGET.yaml``) stand for them."""
        return handeye_command(board, folder, setup=self.setup or "SETUP.yaml", camera=self.camera,
                               target=self.target or "TARGET.yaml")


def _board_view_setup(eMc: np.ndarray, prior_std: tuple[float, float], robot_noise) -> Setup:
    """The hand-eye setup of a board-view plan: the nominal optical frame, its prior and the robot noise."""
    from ..model import RobotPoseNoise

    return Setup(hole_in_part=np.full(3, np.nan), tooltip_nominal=np.full(3, np.nan), eMc_nominal=eMc,
                 prior_std_translation_m=float(prior_std[0]), prior_std_rotation_rad=float(prior_std[1]),
                 robot_pose_noise=RobotPoseNoise(robot_noise.translation_m, robot_noise.rotation_rad))


BOARD_VIEW_SETUP_KEYS = ("camera_nominal", "prior_std", "robot_pose_noise")
"""The keys of the setup a board-view plan (and its rehearsal) writes for ``camtip handeye``."""


def _write_board_view_companions(companions: BoardViewCompanions, result, header: str) -> None:
    from ..io.target_yaml import target_to_text

    geometry, setup = result.geometry, result.setup
    if companions.target is not None:
        atomic_write_text(companions.target, target_to_text(geometry.board, header))
    if companions.setup is not None:
        board_setup = _board_view_setup(geometry.eMc, (setup.prior_std_translation_m, setup.prior_std_rotation_rad),
                                        geometry.robot_noise)
        write_setup(companions.setup, board_setup, keys=BOARD_VIEW_SETUP_KEYS,
                    header=header + "\ncamera_nominal: the nominal optical frame in the end effector; prior_std and "
                           "robot_pose_noise: what the plan's prediction assumed (give your robot's noise if known)"
                           f"\nthe intrinsics: {companions.camera}")


def plan_board_views(setup_path: str | Path, views: int, board, *, json_path: str | Path | None = None,
                     out_path: str | Path | None = None, seed: int = 0, feasible=None, random_draws: int | None = None,
                     urscript_path: str | Path | None = None, trajectory_path: str | Path | None = None,
                     waypoints_path: str | Path | None = None):
    """Plan the stops of an eye-in-hand hand-eye calibration: ``views`` views of the board.

    See :mod:`camtip.planning.board_views` and ``docs/plan-board-views.md``.

    Parameters
    ----------
    setup_path : path
        Setup YAML with ``robot_model`` and ``board_views``.
    views : int
        Number of views, 3 <= views <= :data:`MAX_BOARD_VIEWS`.
    board : camtip.vision.boards.BoardSpec
        The board (:func:`make_board`, the options of ``camtip handeye --board``).
    json_path, out_path : path, optional
        Write the plan JSON (:mod:`camtip.io.board_view_files`) and the configurations CSV there, atomically.
    seed : int
        The same inputs and seed give the same plan.
    feasible : callable, optional
        ``feasible(q) -> str | None`` on every configuration (default: the URDF's joint limits).
    random_draws : int, optional
        Draws of random views for the comparison (default
        :data:`camtip.planning.board_views.RANDOM_DRAWS`; 0: none).
    urscript_path, trajectory_path, waypoints_path : path, optional
        Write the motion through the stops there (as :func:`plan_poses`).

    Returns
    -------
    camtip.planning.board_views.BoardViewPlan

    Raises
    ------
    InputError
        A bad count, a setup without ``board_views``, a bad intrinsics file, an output that
        names an input, or too few reachable views.
    """
    from ..estimation.handeye import MIN_POSES
    from ..io.board_view_files import write_board_view_plan_json
    from ..io.camera_model import read_intrinsics
    from ..planning.board_views import RANDOM_DRAWS
    from ..planning.board_views import plan_board_views as plan

    if not MIN_POSES <= views <= MAX_BOARD_VIEWS:
        raise InputError("bad number of board views", expected=f"{MIN_POSES} <= --board-views <= {MAX_BOARD_VIEWS}",
                         found=str(views))
    setup = load_setup(setup_path)
    if setup.board_views is None:
        raise InputError("the setup has no board_views section", path=str(setup_path),
                         expected="board_views: {board_in_base: {translation_m: [x, y, z], quaternion_xyzw: "
                                  "[qx, qy, qz, qw]}, camera_intrinsics: camera.xml}", found="no such key")
    intrinsics_path = setup.board_views.camera_intrinsics
    companions = BoardViewCompanions.of(board, intrinsics_path, json_path, out_path)
    outputs = {"--json": json_path, "--out": out_path, "--urscript": urscript_path, "--trajectory": trajectory_path,
               "--waypoints": waypoints_path, "the setup beside the plan": companions.setup,
               "the target beside the plan": companions.target}
    check_outputs(outputs, [intrinsics_path], setups=[setup_path])
    intrinsics = read_intrinsics(intrinsics_path)
    check_image_margin(setup.board_views.image_margin_px, intrinsics, "board_views.image_margin_px", setup_path,
                       setup.board_views.line)
    result = plan(setup, board, intrinsics, views, seed=seed, feasible=feasible,
                  random_draws=RANDOM_DRAWS if random_draws is None else random_draws)
    command = companions.command(board)
    _write_board_view_companions(companions, result, f"camtip plan --board-views {views} (setup "
                                                     f"{Path(setup_path).name}): for {command}")
    csv_header = (f"camtip plan --board-views {views}: joint values (rad; m for a prismatic joint), one row per "
                  f"stop, in order\nat stop N (from {result.stops[0].number}) save image-N.png and pose_fPe_N.yaml\n"
                  f"then: {command}")
    _write_plan_files(result, setup, f"camtip plan --board-views {views}", setup_path, csv_header,
                     lambda path: write_board_view_plan_json(path, result, command), out_path=out_path,
                     json_path=json_path, urscript_path=urscript_path, trajectory_path=trajectory_path,
                     waypoints_path=waypoints_path, board_views=True)
    return result


def board_view_plan_text(result, *, json_path=None, out_path=None) -> str:
    """What ``camtip plan --board-views`` prints: the stops, the prediction, the files and the next command."""
    from ..report.board_view_plan import format_board_view_plan

    board = result.geometry.board
    companions = BoardViewCompanions.of(board, result.geometry.intrinsics.source, json_path, out_path)
    return format_board_view_plan(result, handeye_command=companions.command(board), json_path=json_path,
                                  out_path=out_path, setup_path=companions.setup, target_path=companions.target)
