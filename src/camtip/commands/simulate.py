"""``camtip simulate``: simulated datasets with their ground truth, and plan rehearsals."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import se3
from ..errors import InputError
from ..io.files import atomic_write_bytes, atomic_write_text, prepare_output_folder, refuse_stale_dataset
from ..io.setup_yaml import write_setup
from ..io.widget_csv import write_measurements
from ..model import LocalizationNoise, Measurements
from .boards import handeye_command
from .outputs import check_outputs
from .plan_board_views import BOARD_VIEW_SETUP_KEYS, _board_view_setup
from .setup import load_setup

if TYPE_CHECKING:
    from ..model import Setup


@dataclass
class SimulatedFiles:
    """Where :func:`simulate_to_directory` wrote the dataset."""

    measurements: Path
    setup: Path
    truth: Path


def truth_to_dict(simulation) -> dict:
    """The ground truth of a simulation as JSON: camera pose, tooltip, outliers."""
    from ..io.result_json import pose_to_dict

    cMe = se3.inverse(simulation.eMc_true)
    return {
        "camera_in_end_effector": pose_to_dict(simulation.eMc_true),
        "xi_from_nominal": simulation.xi_true.tolist(),
        "tooltip_in_end_effector": simulation.tooltip_true.tolist(),
        "tooltip_in_camera": se3.transform_points(cMe, simulation.tooltip_true).tolist(),
        "outliers": simulation.outliers.tolist(),
        "end_effector_in_part": [m.tolist() for m in simulation.oMe],
        "part_in_base": pose_to_dict(simulation.bMo_true),
    }


def simulate_to_directory(out: str | Path, *, seed: int = 0, scenario=None, setup: Setup | None = None) -> SimulatedFiles:
    """Simulate a calibration (the UR10e cell of docs/simulate.md by default) and write its files.

    Writes ``measurements.csv`` (the widget's format), ``setup.yaml`` and ``truth.json``
    into ``out`` (created if needed), each atomically.

    Raises
    ------
    camtip.errors.OutputError
        When ``out`` cannot be created or written into; checked before any file is written.
    """
    from ..simulate import Scenario, simulate

    scenario = scenario if scenario is not None else Scenario()
    _check_dataset_outputs(out, SIMULATED_FILES)
    simulation = simulate(scenario, np.random.default_rng(seed), setup)
    out = prepare_output_folder(out)
    files = SimulatedFiles(out / "measurements.csv", out / "setup.yaml", out / "truth.json")
    header = (f"camtip simulate --seed {seed}: {scenario.measurements} measurements, "
              f"layout {scenario.layout}, spread +-{scenario.offset_spread_m} m, "
              f"{scenario.gross_errors} gross errors")
    write_measurements(files.measurements, simulation.measurements, header=header)
    write_setup(files.setup, simulation.setup, header=header)
    import json

    atomic_write_text(files.truth, json.dumps(truth_to_dict(simulation), indent=2) + "\n")
    return files


SIMULATED_FILES = ("measurements.csv", "setup.yaml", "truth.json")
"""What ``camtip simulate`` writes into ``--out`` (a touch plan: the first and the last)."""


def _check_dataset_outputs(out: str | Path, names: list[str] | tuple[str, ...], inputs=(), setups=()) -> None:
    """The output rule for a folder of simulated data, and no file of an earlier dataset left beside it."""
    check_outputs({}, inputs, setups=setups, folders={"--out": (out, names)})
    refuse_stale_dataset(out, names)


SIMULATED_PART_STD = (0.0005, 0.0005)
"""``simulate --plan``: the true part is the plan's nominal one moved by this 1-sigma (m, rad) per axis."""


def simulate_plan(plan_path: str | Path, out: str | Path, *, seed: int = 0) -> SimulatedFiles | Path:
    """Rehearse a plan: the data it would give, with the truth (``camtip simulate --plan``).

    A touch plan (``kind: "touch"``, ``camtip plan --poses``): the widget's plain lines taken
    at the plan's configurations (:func:`camtip.simulate.simulate_at_poses`; the true part
    within :data:`SIMULATED_PART_STD` of the nominal one, the true camera drawn from the
    prior), ``measurements.csv`` that ``camtip solve OUT/measurements.csv --setup SETUP
    --robot-poses PLAN.json`` reads, and ``truth.json``; the setup is the plan JSON's
    ``setup``. A board-view plan (``kind: "board_views"``, ``camtip plan --board-views``):
    :func:`simulate_board_view_plan_to_directory`.

    Returns
    -------
    SimulatedFiles or Path
        The touch plan's files; the board-view plan's ``truth.json``.

    Raises
    ------
    InputError
        An unreadable plan, an unknown kind, a setup that is gone or whose robot does not match.
    """
    from ..io.pose_plan_files import read_plan_document

    document = read_plan_document(plan_path)
    kind = document["kind"]
    simulators = {"touch": _simulate_touch_plan, "board_views": _simulate_board_view_plan}
    if kind not in simulators:
        raise InputError("camtip simulate --plan does not simulate this plan", path=str(plan_path),
                         expected="a plan JSON with kind " + " or ".join(f'"{k}"' for k in simulators),
                         found=f"kind {kind!r}")
    return simulators[kind](document, plan_path, out, seed)


def simulated_plan_text(result: SimulatedFiles | Path, plan_path: str | Path) -> str:
    """What ``camtip simulate --plan`` prints: the files written and the command that reads them."""
    if isinstance(result, SimulatedFiles):
        return (f"wrote {result.measurements} and {result.truth}; then camtip solve {result.measurements} "
                f"--setup {result.setup} --robot-poses {plan_path}")
    import json

    command = json.loads(Path(result).read_text(encoding="utf-8"))["handeye_command"]
    return f"wrote the data of {plan_path} into {result.parent}, with {result}; then {command}"


def _simulate_board_view_plan(document: dict, plan_path, out, seed: int) -> Path:
    return simulate_board_view_plan_to_directory(plan_path, out, seed=seed, document=document)


def _simulate_touch_plan(document: dict, plan_path, out, seed: int) -> SimulatedFiles:
    import json

    from ..io.robot_poses import read_robot_poses
    from ..robot.kinematics import end_effector_poses
    from ..model import DEFAULT_LOCALIZATION_NOISE
    from ..simulate import simulate_at_poses

    setup_path = document.get("setup")
    if isinstance(setup_path, str):  # a relative path is relative to the plan JSON
        setup_path = str(Path(plan_path).parent / setup_path)
    if not isinstance(setup_path, str) or not Path(setup_path).is_file():
        raise InputError("the plan's setup file is not found", path=str(plan_path),
                         expected="the setup named by the plan JSON's setup key", found=repr(setup_path))
    setup = load_setup(setup_path)
    poses = read_robot_poses(plan_path)
    spec = setup.robot.spec
    bMe = end_effector_poses(spec.urdf, spec.end_effector_frame, poses.joints)
    if setup.localization_noise is None:
        setup.localization_noise = DEFAULT_LOCALIZATION_NOISE
    _check_dataset_outputs(out, (SIMULATED_FILES[0], SIMULATED_FILES[2]), [plan_path], setups=[setup_path])
    rng = np.random.default_rng(seed)
    std = np.repeat(SIMULATED_PART_STD, 3)
    part = setup.plan_poses.bMo @ se3.exp_se3(rng.normal(size=6) * std)
    simulation = simulate_at_poses(bMe, setup, part, rng)
    out = prepare_output_folder(out)
    files = SimulatedFiles(out / "measurements.csv", Path(setup_path), out / "truth.json")
    m = simulation.measurements
    write_measurements(files.measurements, Measurements(m.offsets, m.cMo),
                       header=f"camtip simulate --plan {Path(plan_path).name} --seed {seed}: line i taken at "
                              f"configuration i of the plan; solve with --robot-poses {Path(plan_path).name}")
    atomic_write_text(files.truth, json.dumps(truth_to_dict(simulation), indent=2) + "\n")
    return files


def simulate_eye_to_hand_to_directory(out: str | Path, *, seed: int = 0, poses: int = 12,
                                      tilt_rad: float = np.deg2rad(30.0), images: bool = False) -> Path:
    """Simulate eye-to-hand board data (:func:`camtip.simulate.simulate_eye_to_hand`) and write its files.

    Writes ``pose_fPe_N.yaml`` (the end effector in the robot base) and ``pose_cPo_N.yaml``
    (the board in the fixed camera), N from 0, as ViSP writes them, and ``truth.json``
    (``camera_in_base``, ``target_in_end_effector``) into ``out`` (created if needed). With
    ``images``, the board rendered as the camera sees it instead of the ``pose_cPo`` files
    (:func:`camtip.simulate.render_eye_to_hand`): ``image-N.png``, ``camera.xml`` (ViSP
    intrinsics), and the truth of the optical frame and of the pattern frame, with the board.

    Returns
    -------
    Path
        ``truth.json``.

    Raises
    ------
    camtip.errors.MissingDependencyError
        With ``images`` and no OpenCV, before anything is written.
    """
    import json

    from ..io.handeye_names import BOARD_POSE_NAME, CONFIGURATION_NAME, IMAGE_NAME, ROBOT_POSE_NAME
    from ..io.image_files import write_png
    from ..io.result_json import pose_to_dict
    from ..io.visp_yaml import write_pose_vector

    # configuration_N too: CONTRACT has simulate write it beside view N
    names = [name.format(k) for k in range(poses) for name in (ROBOT_POSE_NAME, CONFIGURATION_NAME)] + ["truth.json"]
    names += [IMAGE_NAME.format(k) for k in range(poses)] + ["camera.xml"] if images else \
        [BOARD_POSE_NAME.format(k) for k in range(poses)]
    _check_dataset_outputs(out, names)
    rng = np.random.default_rng(seed)
    header = f"camtip simulate --eye-to-hand{' --images' if images else ''} --seed {seed}: {poses} poses"
    if images:
        from .._extras import require
        from ..simulate import render_eye_to_hand

        require("cv2", "images")
        simulation = render_eye_to_hand(poses, rng, tilt_rad=tilt_rad)
    else:
        from ..simulate import simulate_eye_to_hand

        simulation = simulate_eye_to_hand(poses, rng, tilt_rad=tilt_rad)
    bMc, eMo = simulation.bMc_true, simulation.eMo_true
    out = prepare_output_folder(out)
    for k in range(poses):
        write_pose_vector(out / ROBOT_POSE_NAME.format(k), simulation.bMe[k], header=header)
        if images:
            write_png(out / IMAGE_NAME.format(k), simulation.images[k])
        else:
            write_pose_vector(out / BOARD_POSE_NAME.format(k), simulation.cMo[k], header=header)
    truth = {"camera_in_base": pose_to_dict(bMc), "target_in_end_effector": pose_to_dict(eMo)}
    if images:
        from ..io.camera_model import write_visp_camera_xml

        write_visp_camera_xml(out / "camera.xml", simulation.intrinsics)
        truth.update(board=simulation.board.describe(), handeye_flags=["--eye-to-hand", *simulated_board_flags()],
                     camera_frame="optical (z along the optical axis)",
                     target_frame="the board's pattern frame (origin at the first inner corner, z into the board)")
    atomic_write_text(out / "truth.json", json.dumps(truth, indent=2) + "\n")
    return out / "truth.json"


def simulated_board_flags() -> list[str]:
    """The ``camtip handeye`` options of the board that ``simulate --eye-to-hand --images`` renders."""
    from ..simulate import EYE_TO_HAND_SQUARES

    columns, rows, square = EYE_TO_HAND_SQUARES
    return ["--board", "chessboard", "--board-size", f"{columns}x{rows}", "--square", f"{square:g}"]


RENDER_BLUR_PX = 1.0
"""Gaussian blur of the images ``camtip simulate --plan`` renders, pixels (bench/handeye_images.py's)."""


RENDER_GREY_PER_PX = 135.0
"""Image noise (grey levels) per pixel of the plan's ``corner_noise_px``: with the blur, the detected corners
of the 12 stops of the example's plan had 0.054, 0.22, 0.26 and 0.33 px of noise at 8, 30, 34 and 40 grey levels."""


RENDER_MAX_GREY = 40.0
"""The image noise is capped here (above it the detector's corners stop following the noise)."""


def simulate_board_view_plan_to_directory(plan_path: str | Path, out: str | Path, *, seed: int = 0,
                                          images: bool = True, document: dict | None = None) -> Path:
    """Write the folder a board-view plan would give, with its truth.

    At every stop N of the plan: ``pose_fPe_N.yaml`` (the recorded end effector in the robot
    base, with the plan's robot noise), ``pose_cPo_N.yaml`` (the board pose with the noise
    its corners give, for ``camtip handeye`` without ``--board``) and, unless ``images`` is
    False, ``image-N.png`` (the board rendered at the true pose, blurred by
    :data:`RENDER_BLUR_PX`, with image noise that gives corners of about the plan's
    ``corner_noise_px``: :data:`RENDER_GREY_PER_PX`, at most :data:`RENDER_MAX_GREY`). Once:
    ``camera.xml`` (the plan's intrinsics), ``setup.yaml`` (the nominal optical frame as
    ``camera_nominal`` with the plan's ``prior_std`` and ``robot_pose_noise``: what the
    prediction assumed), for an AprilGrid ``target.yaml`` (its Kalibr target file) and ``truth.json``
    (``camera_in_end_effector``, ``target_in_base``, ``handeye_command``: the line that reads the folder).
    The truth is drawn by :func:`camtip.simulate.simulate_board_views`.

    Returns
    -------
    Path
        ``truth.json``.
    """
    from ..io.board_view_files import read_board_view_plan
    from ..io.visp_yaml import write_pose_vector
    from ..io.handeye_names import BOARD_POSE_NAME, CONFIGURATION_NAME, IMAGE_NAME, ROBOT_POSE_NAME
    from ..simulate import simulate_board_views
    from ..vision.pnp import projection_jacobian

    plan = read_board_view_plan(plan_path, document)
    names = [name.format(number) for number in plan.numbers
             for name in (ROBOT_POSE_NAME, BOARD_POSE_NAME, CONFIGURATION_NAME) + ((IMAGE_NAME,) if images else ())]
    _check_dataset_outputs(out, names + ["camera.xml", "setup.yaml", "truth.json"], [plan_path])
    rng = np.random.default_rng(seed)
    cMo_nominal = se3.inverse(plan.bMe @ plan.eMc) @ plan.bMo
    points = plan.board.object_points()
    covariances = np.array([plan.corner_noise_px**2 * np.linalg.inv(j.T @ j) for j in
                            (projection_jacobian(m, points, plan.intrinsics) for m in cMo_nominal)])
    simulation = simulate_board_views(plan.bMe, plan.eMc, plan.bMo, plan.prior_std, plan.robot_pose_noise, rng,
                                      covariances)
    pngs = _rendered_pngs(plan, simulation.cMo_true, rng) if images else {}  # all rendered before the first write
    out = prepare_output_folder(out)
    header = f"camtip simulate --plan {Path(plan_path).name} --seed {seed}"
    for k, number in enumerate(plan.numbers):
        write_pose_vector(out / ROBOT_POSE_NAME.format(number), simulation.bMe[k], header=header)
        write_pose_vector(out / BOARD_POSE_NAME.format(number), simulation.cMo[k], header=header)
        if images:
            atomic_write_bytes(out / IMAGE_NAME.format(number), pngs[number])
    target = write_board_view_folder_files(plan, out, header)
    return write_board_view_truth(simulation, plan, plan_path, seed, out, target)


def write_board_view_folder_files(plan, out: Path, header: str) -> Path | None:
    """Write what a hand-eye folder of a board-view plan holds once: ``camera.xml`` (the plan's
    intrinsics), ``setup.yaml`` (the nominal optical frame as ``camera_nominal`` with the plan's
    ``prior_std`` and ``robot_pose_noise``) and, for an AprilGrid, ``target.yaml``.

    Parameters
    ----------
    plan : camtip.io.board_view_files.BoardViewPlanFile
    out : Path
        The folder (it exists).
    header : str
        The comment line of the files: the command that wrote them.

    Returns
    -------
    Path or None
        ``target.yaml`` when one was written.
    """
    from ..io.camera_model import write_visp_camera_xml
    from ..io.target_yaml import target_to_text

    write_visp_camera_xml(out / "camera.xml", plan.intrinsics)
    setup = _board_view_setup(plan.eMc, (plan.prior_std[0], plan.prior_std[3]), plan.robot_pose_noise)
    write_setup(out / "setup.yaml", setup, header=header, keys=BOARD_VIEW_SETUP_KEYS)
    if plan.board.kind != "aprilgrid":
        return None
    atomic_write_text(out / "target.yaml", target_to_text(plan.board, header))
    return out / "target.yaml"


def write_board_view_truth(simulation, plan, plan_path, seed: int, out: Path, target: Path | None,
                           extra: dict | None = None) -> Path:
    """Write ``truth.json`` of a simulated board-view folder: ``camera_in_end_effector`` and
    ``target_in_base`` of ``simulation`` (a :class:`camtip.simulate.BoardViewSimulation`), the plan, the
    seed, ``handeye_command`` (the line that reads the folder) and the keys of ``extra``. Returns its path."""
    import json

    from ..io.result_json import pose_to_dict

    truth = {"camera_in_end_effector": pose_to_dict(simulation.eMc_true),
             "target_in_base": pose_to_dict(simulation.bMo_true), "plan": str(plan_path), "seed": seed,
             "handeye_command": handeye_command(plan.board, str(out), setup=out / "setup.yaml", target=target),
             **(extra or {})}
    atomic_write_text(out / "truth.json", json.dumps(truth, indent=2) + "\n")
    return out / "truth.json"


def _rendered_pngs(plan, cMo_true: np.ndarray, rng: np.random.Generator) -> dict[int, bytes]:
    """The PNG of the board seen at each stop of a board-view plan (by stop number), with the plan's image noise."""
    from .._extras import require
    from ..io.handeye_names import IMAGE_NAME
    from ..io.image_files import png_bytes
    from ..vision.render import render_board

    require("cv2", "images")
    grey = min(RENDER_GREY_PER_PX * plan.corner_noise_px, RENDER_MAX_GREY)
    pngs = {}
    for number, pose in zip(plan.numbers, cMo_true):
        image = render_board(plan.board, pose, plan.intrinsics, blur_sigma_px=RENDER_BLUR_PX, noise_std=grey, rng=rng)
        pngs[number] = png_bytes(image, IMAGE_NAME.format(number))
    return pngs


def simulation_inputs(measurements: int, spread_m: float, layout: str, tilt_rad: float, gross_errors: int, *,
                      robot_poses: bool, noise_translation_m, noise_rotation_rad: float, resolution_m: float):
    """The scenario and the setup of ``camtip simulate`` (:mod:`camtip.simulate`'s UR10e cell)."""
    from ..simulate import Scenario, cell_setup

    scenario = Scenario(measurements, spread_m, layout, tilt_rad, gross_errors)
    scenario.robot_poses = robot_poses
    setup = cell_setup(localization_noise=LocalizationNoise(np.array(noise_translation_m), noise_rotation_rad),
                       offset_resolution_m=resolution_m)
    return scenario, setup
