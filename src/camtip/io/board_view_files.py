"""The JSON of ``camtip plan --board-views N --json``, written and read back (``camtip simulate --plan``).

Keys (the stable surface): ``kind`` (``"board_views"``), ``configurations`` (N joint vectors in
the order of ``joint_names``, rad, m for a prismatic joint), ``joint_names``,
``predicted_std`` (``camera_rotation_rad``, ``camera_translation_m``: per axis of the
camera's optical frame), and what a rehearsal needs without the robot model:
``end_effector_in_base`` (N ``{translation, quaternion_xyzw}``, the forward kinematics of
the configurations, URDF root frame, m), ``board``, ``camera_intrinsics``,
``camera_in_end_effector`` (the nominal optical frame), ``board_in_base``, ``prior_std``,
``robot_pose_noise``, ``corner_noise_px``, ``setup`` (the setup file the plan was made from, an
absolute path: ``camtip collect`` re-checks the plan against its cell); per stop ``stops`` (viewpoint, pixel box, depth,
largest joint move) and ``files`` (the names ``camtip handeye`` reads).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import se3
from ..errors import InputError
from .files import atomic_write_text
from .pose_plan_files import read_plan_document

KIND = "board_views"


def _pose(aMb: np.ndarray) -> dict:
    return {"translation": aMb[:3, 3].tolist(), "quaternion_xyzw": se3.matrix_to_quaternion(aMb[:3, :3]).tolist()}


def _std(predicted) -> dict:
    return {"camera_rotation_rad": predicted.rotation_std_rad.tolist(),
            "camera_translation_m": predicted.translation_std_m.tolist(),
            "camera_rotation_total_rad": predicted.rotation_total_rad,
            "camera_translation_total_m": predicted.translation_total_m}


def _board(board) -> dict:
    """The kind and every option of :func:`camtip.vision.boards.make_board` that builds the board again."""
    from ..vision.boards import board_options

    return {"kind": board.kind, **board_options(board)}


def _board_of(document: dict, path: str):
    """The board of a plan JSON, built by :func:`camtip.vision.boards.make_board` from its stored options."""
    from ..vision.boards import BoardError, make_board

    board = _get(document, path, "board")
    kind = _get(document, path, "board", "kind")
    options = {key: value for key, value in board.items() if key != "kind" and value is not None}
    try:
        return make_board(kind, **options)
    except BoardError as exc:
        raise InputError(f"the board-view plan's board cannot be built: {exc.message}", path=path,
                         expected=f"{exc.expected} in board (camtip plan --board-views writes them; plan again)",
                         found=exc.found) from exc
    except TypeError as exc:
        raise InputError("the board-view plan's board has an unknown key", path=path,
                         expected="board: {kind, size, square_m, spacing_m, asymmetric, marker_m, dictionary, "
                                  "marker_id, spacing_ratio}", found=", ".join(sorted(options))) from exc


def _intrinsics(intrinsics) -> dict:
    K = intrinsics.K
    return {"fx": float(K[0, 0]), "fy": float(K[1, 1]), "cx": float(K[0, 2]), "cy": float(K[1, 2]),
            "distortion": intrinsics.distortion.tolist(), "width": intrinsics.width, "height": intrinsics.height,
            "file": intrinsics.source}


def board_view_plan_to_dict(plan, handeye_command: str) -> dict:
    """The plan JSON of a :class:`camtip.planning.board_views.BoardViewPlan`."""
    geometry, setup = plan.geometry, plan.setup
    random = plan.random
    return {
        "kind": KIND,
        "configurations": plan.configurations.tolist(),
        "joint_names": list(plan.joint_names),
        "start_configuration": plan.start.tolist(),
        "end_effector_in_base": [_pose(m) for m in plan.bMe],
        "predicted_std": _std(plan.predicted),
        "random_views": None if random is None else {
            "predicted_std": _std(random.predicted), "description": random.description, "draws": random.draws,
            "end_effector_in_base": [_pose(m) for m in random.bMe],
            "seed": random.seed, "camera_rotation_total_rad": {
                "median": float(np.median(random.rotation_totals_rad)),
                "min": float(np.min(random.rotation_totals_rad)), "max": float(np.max(random.rotation_totals_rad))}},
        "improvement_over_random": None if random is None else plan.improvement,
        "frame": "predicted_std per axis of the camera's optical frame (rad, m); poses: end effector in the URDF "
                 "root frame; configurations in the order of joint_names (rad, m for a prismatic joint)",
        "covariance_xi": plan.predicted.covariance.tolist(),
        "stops": [{"number": s.number, "distance_m": s.distance_m, "tilt_deg": float(np.degrees(s.tilt_rad)),
                   "azimuth_deg": float(np.degrees(s.azimuth_rad)), "roll_deg": float(np.degrees(s.roll_rad)),
                   "pixel_box": list(s.pixel_box), "depth_range_m": list(s.depth_range_m), "ik_start": s.ik_start,
                   "largest_joint_move_rad": s.largest_joint_move_rad, "largest_joint": s.largest_joint}
                  for s in plan.stops],
        "files": [{"number": s.number, "image": s.image, "robot_pose": s.robot_pose} for s in plan.stops],
        "handeye_command": handeye_command,
        "joint_travel_rad": plan.joint_travel_rad,
        "candidates": plan.candidates,
        "refused": list(plan.refused),
        "board": _board(geometry.board),
        "camera_intrinsics": _intrinsics(geometry.intrinsics),
        "camera_in_end_effector": _pose(geometry.eMc),
        "board_in_base": _pose(geometry.bMo),
        "image_margin_px": geometry.margin_px,
        "prior_std": {"translation_m": setup.prior_std_translation_m, "rotation_rad": setup.prior_std_rotation_rad},
        "robot_pose_noise": {"translation_m": geometry.robot_noise.translation_m,
                             "rotation_rad": geometry.robot_noise.rotation_rad},
        "corner_noise_px": geometry.corner_noise_px,
        "warnings": list(plan.warnings),
        "setup": None if setup.path is None else str(Path(setup.path).resolve()),
    }


def write_board_view_plan_json(path: str | Path, plan, handeye_command: str) -> None:
    """Write :func:`board_view_plan_to_dict` atomically."""
    atomic_write_text(path, json.dumps(board_view_plan_to_dict(plan, handeye_command), indent=2) + "\n")


@dataclass
class BoardViewPlanFile:
    """What ``camtip simulate --plan`` takes from a board-view plan JSON.

    Attributes
    ----------
    path : str
    bMe : ndarray, shape (N, 4, 4)
        The stops' end effector in the robot base, m.
    numbers : list of int
        The stops' file numbers.
    board : camtip.vision.boards.BoardSpec
    intrinsics : camtip.io.camera_model.CameraIntrinsics
    eMc : ndarray, shape (4, 4)
        The nominal optical frame in the end effector.
    bMo : ndarray, shape (4, 4)
        The rough board pose in the robot base.
    prior_std : ndarray, shape (6,)
        1-sigma of ``xi`` of ``eMc`` (m, m, m, rad, rad, rad).
    robot_pose_noise : camtip.model.RobotPoseNoise
    corner_noise_px : float
    """

    path: str
    bMe: np.ndarray
    numbers: list[int]
    board: object
    intrinsics: object
    eMc: np.ndarray
    bMo: np.ndarray
    prior_std: np.ndarray
    robot_pose_noise: object
    corner_noise_px: float


def _get(document: dict, path: str, *keys: str):
    value = document
    for key in keys:
        if not isinstance(value, dict) or key not in value:
            raise InputError(f"the board-view plan lacks {'.'.join(keys)}", path=path,
                             expected=f"a plan JSON of camtip plan --board-views with {'.'.join(keys)}",
                             found="no such key")
        value = value[key]
    return value


def _array(document: dict, path: str, shape: tuple, *keys: str) -> np.ndarray:
    value = _get(document, path, *keys)
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        array = None
    if array is None or array.shape != shape or not np.all(np.isfinite(array)):
        raise InputError(f"bad {'.'.join(keys)} in the board-view plan", path=path,
                         expected=f"finite numbers of shape {shape}", found=repr(value)[:60])
    return array


def _pose_of(document: dict, path: str, *keys: str) -> np.ndarray:
    translation = _array(document, path, (3,), *keys, "translation")
    quaternion = _array(document, path, (4,), *keys, "quaternion_xyzw")
    norm = float(np.linalg.norm(quaternion))
    if abs(norm - 1.0) > 1e-6:
        raise InputError(f"{'.'.join(keys)}: not a unit quaternion", path=path, expected="|q| = 1",
                         found=f"|q| = {norm:.6g}")
    return se3.pose_from_translation_quaternion(translation, quaternion / norm)


def read_board_view_plan(path: str | Path, document: dict | None = None) -> BoardViewPlanFile:
    """Read a board-view plan JSON (:func:`board_view_plan_to_dict`).

    Raises
    ------
    InputError
        Naming the file and the key that is missing or malformed.
    """
    from ..model import RobotPoseNoise
    from .camera_model import CameraIntrinsics

    path = str(path)
    document = read_plan_document(path) if document is None else document
    stops = _get(document, path, "end_effector_in_base")
    if not isinstance(stops, list) or not stops:
        raise InputError("the board-view plan has no stop", path=path, expected="end_effector_in_base: N poses",
                         found=repr(stops)[:60])
    bMe = np.array([_pose_of({"s": s}, path, "s") for s in stops])
    files = _get(document, path, "files")
    numbers = [f.get("number") for f in files if isinstance(f, dict)] if isinstance(files, list) else []
    if len(numbers) != len(bMe) or not all(isinstance(n, int) and n >= 0 for n in numbers) \
            or len(set(numbers)) != len(numbers):
        raise InputError("the board-view plan's files do not match its stops", path=path,
                         expected=f"{len(bMe)} entries {{number: N, image: image-N.png, robot_pose: "
                                  "pose_fPe_N.yaml}, distinct numbers N >= 0", found=repr(files)[:60])
    spec = _board_of(document, path)
    try:
        camera = _get(document, path, "camera_intrinsics")
        width, height = (_image_side(camera, path, key) for key in ("width", "height"))
        intrinsics = CameraIntrinsics.from_values(*(float(_get(camera, path, k)) for k in ("fx", "fy", "cx", "cy")),
                                                  camera.get("distortion") or (), width=width, height=height,
                                                  source=path)
    except InputError:
        raise
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"bad board or camera_intrinsics in the board-view plan: {exc}", path=path,
                         expected="as camtip plan --board-views writes them") from exc
    prior = [_positive(document, path, "prior_std", key) for key in ("translation_m", "rotation_rad")]
    noise = RobotPoseNoise(*(_positive(document, path, "robot_pose_noise", key)
                             for key in ("translation_m", "rotation_rad")))
    return BoardViewPlanFile(path, bMe, numbers, spec, intrinsics, _pose_of(document, path, "camera_in_end_effector"),
                             _pose_of(document, path, "board_in_base"), np.repeat(prior, 3), noise,
                             _positive(document, path, "corner_noise_px"))


def _positive(document: dict, path: str, *keys: str) -> float:
    """A standard deviation of the plan: a number of at least :data:`camtip.io.setup_yaml.MIN_POSITIVE`."""
    from .setup_yaml import MIN_POSITIVE

    value = float(_array(document, path, (), *keys))
    if not value >= MIN_POSITIVE:
        raise InputError(f"bad {'.'.join(keys)} in the board-view plan: a standard deviation", path=path,
                         expected=f"a number >= {MIN_POSITIVE:g}", found=f"{value:g}")
    return value


MAX_IMAGE_SIDE_PX = 20_000
"""``camtip simulate --plan`` renders its images at the plan's size: a side beyond this (no camera has it) would
ask for gigabytes."""


def _image_side(camera: dict, path: str, key: str) -> int:
    """``camera_intrinsics.width`` or ``height``: a whole number of pixels > 0 (images are rendered at that size)."""
    value = _get(camera, path, key)
    if isinstance(value, bool) or not isinstance(value, int) or not 0 < value <= MAX_IMAGE_SIDE_PX:
        raise InputError(f"bad camera_intrinsics.{key} in the board-view plan", path=path,
                         expected=f"a whole number of pixels from 1 to {MAX_IMAGE_SIDE_PX}", found=repr(value)[:40])
    return value
