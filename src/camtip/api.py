"""File-level library calls, one per command: what the CLI does, callable from Python."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from . import se3
from .calibration import CalibrationResult, calibrate
from .kinds import KINDS, completed
from .errors import InputError, NotDeterminedError
from .io.files import (atomic_write_bytes, atomic_write_text, keep_copy, prepare_output_folder,
                       refuse_stale_dataset)
from .io.setup_yaml import check_image_margin, read_setup, write_setup
from .io.widget_csv import read_measurements, write_measurements
from .model import LocalizationNoise, Measurements, Setup, StopCriteria  # the last: the CLI's options
from .result import CalibrationWarning

if TYPE_CHECKING:  # the planner is imported inside plan(): `camtip solve` does not pay for it
    from .planning.offsets import Prediction


def load_setup(setup_path: str | Path) -> Setup:
    """Read a setup YAML; nominal values missing from it come from its robot model.

    With a ``robot_model`` section (keys in :mod:`camtip.io.robot_model_spec`), pinocchio's forward
    kinematics at the neutral configuration gives ``eMc_nominal`` and ``tooltip_nominal``
    (and an SRDF handle ``hole_in_part``); explicit values in the setup win, with a warning
    in ``setup.warnings``; ``setup.robot`` holds the resolved model.

    Raises
    ------
    SetupError, RobotModelError
    """
    setup = read_setup(setup_path)
    if setup.robot_model is not None:
        from .robot.model import resolve_setup  # pinocchio is loaded only for a robot model

        resolve_setup(setup)
    return setup


def solve(measurement_paths: list[str | Path], setup_path: str | Path, *,
          cross_validate: bool = False, robot_poses_path: str | Path | None = None) -> CalibrationResult:
    """Read the widget's CSV files and a setup YAML, and calibrate.

    Parameters
    ----------
    cross_validate : bool
        Also predict each measurement by a calibration without it
        (``result.cross_validation``, :func:`camtip.validation.cross_validate`).
    robot_poses_path : path, optional
        The robot pose of each measurement, in order (:mod:`camtip.io.robot_poses`: a plan
        JSON, its configurations CSV or an end-effector pose CSV); refused when the lines
        carry robot tags too, or when the counts differ.

    Returns
    -------
    CalibrationResult
        ``camera.aMb`` is eMc, the pose of the camera in the end-effector frame (m), with the
        covariance of ``xi`` in ``eMc_true = eMc @ exp(xi)``; with a robot model in the setup
        and a determined result, ``robot_outputs`` holds the joint origins.
    """
    setup = load_setup(setup_path)
    measurements = read_measurements(measurement_paths)
    if robot_poses_path is not None:  # poses beside the lines: line i was taken at pose i
        from .io.robot_poses import read_robot_poses
        from .robot.robot_poses import attach_robot_poses

        measurements = attach_robot_poses(measurements, read_robot_poses(robot_poses_path), setup)
    if measurements.joints is not None:  # joints,<q>... lines: bMe by forward kinematics
        from .robot.kinematics import with_robot_poses

        measurements = with_robot_poses(measurements, setup)
    result = calibrate(measurements, setup)
    notes, records = [], {}
    if cross_validate:
        from .validation import cross_validate as leave_one_out

        if len(result.measurements) < 2:
            notes.append(CalibrationWarning("cross_validation",
                                            "leave-one-out skipped: it needs at least 2 measurements"))
        else:
            records["cross_validation"] = leave_one_out(result)
    return completed(result, warnings=notes, **records)  # with the robot outputs the summary and the JSON print


TOOLTIP_NOMINAL_AGREEMENT_M = 1e-6
"""A setup whose ``tooltip_nominal`` differs from the result's by more than this is warned about."""


def verify(check_paths: list[str | Path] | str | Path, result_path: str | Path, setup_path: str | Path, *,
           level: float | None = None):
    """Check lines taken after a calibration against the calibration's prediction.

    Parameters
    ----------
    check_paths : path or list of paths
        The widget's CSV lines taken after calibration.
    result_path : path
        The result JSON of ``camtip solve --json``.
    setup_path : path
        The setup of the calibration (hole, nominal tooltip, noise model).
    level : float, optional
        Chi-square quantile of the tests (:data:`camtip.estimation.verify.DEFAULT_LEVEL`).

    Returns
    -------
    camtip.validation.Verification
        Misses (predicted minus recorded offset) in the end-effector frame, m.
    """
    from .estimation.verify import DEFAULT_LEVEL
    from .io.result_reader import read_result_json
    from .validation import verify_measurements

    setup = load_setup(setup_path)
    stored = read_result_json(result_path)
    if stored.camera.parent != "end_effector":  # eye-to-hand: bMc predicts no tooltip touch
        raise InputError("an eye-to-hand result (the camera in the robot base) cannot check tooltip lines",
                         path=str(result_path), expected="the result of camtip solve (eMc)", found=f"kind {stored.kind}")
    checks = read_measurements(check_paths)
    verification = verify_measurements(checks, setup, stored, level=DEFAULT_LEVEL if level is None else level)
    if stored.tooltip_nominal is not None:
        gap = float(np.linalg.norm(stored.tooltip_nominal - setup.tooltip_nominal))
        if gap > TOOLTIP_NOMINAL_AGREEMENT_M:
            verification.warnings.append(
                f"the setup's tooltip_nominal differs by {1e3 * gap:.3f} mm from the one {result_path} was "
                "computed with: is it the setup of that calibration?")
    return verification


def robot_outputs(result: CalibrationResult):
    """The joint origins and snippets that put ``result`` into the setup's robot model.

    Returns
    -------
    camtip.robot.outputs.RobotOutputs or camtip.robot.outputs.HandEyeOutputs
        ``camera_origin``/``tooltip_origin`` (new joint origins, parent link -> child link),
        ``urdf_bytes()``, ``camera_yaml()``, ``xacro_args()``, ``tf_command()``; ``camtip handeye``:
        the camera joint from the end effector (eye-in-hand) or from the base or world link
        (eye-to-hand), ``board_snippet()`` (``bMo`` or ``eMo``), no tooltip.

    Raises
    ------
    InputError
        When the setup names no robot model.
    NotDeterminedError
        When the data do not determine the answer (``result.determined`` is False): nothing
        of it may go into the robot model.
    """
    setup = result.setup
    if setup.robot is None:
        raise InputError("the setup has no robot_model, so there is no model to write into", path=setup.path,
                         expected="a robot_model section naming the URDF and its camera and tooltip joints")
    if not result.determined:
        raise NotDeterminedError("the data do not determine the answer, so nothing is written to the robot model: "
                                 + "; ".join(result.undetermined_reasons))
    if result.robot_outputs is None:  # a result not through the pipeline's last stage (camtip.kinds.completed)
        return KINDS[result.kind].robot_outputs(setup.robot, result)
    return result.robot_outputs


def _model_inputs(result: CalibrationResult) -> list[Path]:
    spec = result.setup.robot.spec
    return [p for p in (spec.urdf, spec.srdf, spec.part_urdf, result.setup.path) if p is not None]


def write_robot_model(result: CalibrationResult, out: str | Path | None = None, *, in_place: bool = False) -> Path:
    """Write the setup's URDF with the camera and tooltip joint origins calibrated.

    Only the ``origin`` of those two joints changes (see :mod:`camtip.robot.outputs`); every
    other byte stays. The written file is reloaded with pinocchio and checked to place the
    camera frame and the tooltip where ``result`` says (1e-9) before it replaces anything.

    Parameters
    ----------
    out : path, optional
        Where to write; must not be an input unless ``in_place``.
    in_place : bool
        Write over the input URDF (``out`` omitted or equal to it), keeping a ``.bak`` copy.

    Returns
    -------
    Path
        The file written.
    """
    outputs = robot_outputs(result)
    urdf = outputs.model.spec.urdf
    if in_place:
        target = urdf if out is None else Path(out)
        if target.resolve() != urdf.resolve():
            raise InputError("in place means over the model's URDF", path=str(target),
                             expected=f"no output path, or {urdf}")
    else:
        if out is None:
            raise InputError("no output URDF named", expected="an output path, or in place")
        target = Path(out)
        if target.resolve() == urdf.resolve():
            raise InputError("refusing to overwrite the input URDF", path=str(target),
                             expected="another output path, or --in-place (keeps a .bak)")
        check_outputs({"--write-urdf": target}, _model_inputs(result))
    data = outputs.urdf_bytes()
    from .robot.outputs import verify_urdf

    verify_urdf(outputs, data)
    if in_place:
        keep_copy(urdf)
    atomic_write_text(target, data.decode("utf-8"))
    return target


def write_robot_snippets(result: CalibrationResult, *, camera_yaml: str | Path | None = None,
                         xacro_args: str | Path | None = None, tf_command: str | Path | None = None,
                         board_snippet: str | Path | None = None) -> list[Path]:
    """Write the camera joint origin YAML, the xacro arguments, the ROS 2 tf command and the board snippet.

    ``camera_yaml``: ``camera: {x, y, z, roll, pitch, yaw}`` (the cell's xacro input);
    ``xacro_args``: ``tip_offset_x:=.. tip_offset_y:=.. tip_offset_z:=..`` relative to the
    model's nominal tooltip (not for eye-to-hand, which calibrates no tooltip); ``tf_command``: one
    ``ros2 run tf2_ros static_transform_publisher`` line (the camera joint's parent to its child);
    ``board_snippet`` (``camtip handeye`` only): the URDF joint of the board, fixed to the base link
    (eye-in-hand) or on the end effector (eye-to-hand). Each is written atomically; returns the paths
    written.

    Raises
    ------
    InputError
        ``xacro_args`` for a hand-eye result, ``board_snippet`` for a ``camtip solve`` result.
    """
    handeye_kind = KINDS[result.kind].hand_eye
    for path, given, option, why in ((xacro_args, handeye_kind, "--write-xacro-args", "hand-eye calibrates no tooltip"),
                                     (board_snippet, not handeye_kind, "--write-board-snippet",
                                      "only camtip handeye estimates a board")):
        if path is not None and given:
            raise InputError(f"{option}: {why}", path=str(path), expected="the outputs of this configuration "
                             "(docs/handeye.md)", found=option)
    outputs = robot_outputs(result)
    texts = {camera_yaml: outputs.camera_yaml, xacro_args: lambda: outputs.xacro_args() + "\n",
             tf_command: lambda: outputs.tf_command() + "\n", board_snippet: lambda: outputs.board_snippet()}
    targets = [Path(p) for p in texts if p is not None]
    check_outputs({str(p): p for p in targets}, _model_inputs(result))
    for path, text in texts.items():
        if path is not None:
            atomic_write_text(path, text())
    return targets


@dataclass
class SimulatedFiles:
    """Where :func:`simulate_to_directory` wrote the dataset."""

    measurements: Path
    setup: Path
    truth: Path


def truth_to_dict(simulation) -> dict:
    """The ground truth of a simulation as JSON: camera pose, tooltip, outliers."""
    from .io.result_json import pose_to_dict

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


def load_handeye_setup(setup_path: str | Path | None, configuration: str = "eye_in_hand") -> Setup | None:
    """The optional setup of ``camtip handeye``: noise model and camera prior, every key optional.

    With a ``robot_model`` the camera nominal comes from it: ``eMc`` (the camera joint hanging from the
    end effector) for ``"eye_in_hand"``, ``bMc`` (the camera joint hanging from the base or world link)
    for ``"eye_to_hand"``; ``camera_joint`` may be omitted (found above ``camera_frame``).
    """
    if setup_path is None:
        return None
    setup = read_setup(setup_path, purpose="handeye")
    if setup.robot_model is not None:
        from .robot.model import resolve_setup

        resolve_setup(setup, configuration, purpose="handeye")
    return setup


def handeye(folder: str | Path, *, setup_path: str | Path | None = None, board=None,
            camera_path: str | Path | None = None, configuration: str = "eye_in_hand",
            refine_intrinsics: bool = False) -> CalibrationResult:
    """Eye-in-hand calibration from a folder of chessboard data: ViSP pose files or the images.

    Without ``board``: reads ``pose_fPe_%d.yaml`` (or ``pose_rPe_%d.yaml``) with
    ``pose_cPo_%d.yaml``, paired by number. With ``board``: detects it in every
    ``image-%d.png`` (or ``.jpg``), paired by number with the robot pose files, and takes
    each board pose with its covariance from the corner noise (:mod:`camtip.io.image_folder`);
    ``pose_cPo`` files are then ignored. Either way the pairs are calibrated through
    :func:`camtip.calibrate` (hand-eye: the robot-pose model without hole rows).

    Parameters
    ----------
    folder : path
    setup_path : path, optional
        A setup YAML with the noise model (``localization_noise``, ``robot_pose_noise``) and
        the camera prior (``camera_nominal`` + ``prior_std``, or ``robot_model``); without
        it, no prior and the noise estimated from the data.
    board : camtip.vision.boards.BoardSpec, optional
        The calibration board in the images (:func:`camtip.vision.boards.make_board`).
    camera_path : path, optional
        The intrinsics (ViSP camera XML, ROS camera_info YAML, OpenCV YAML); default the one of
        ``folder/camera.xml``, ``camera_info.yaml``, ``camera_opencv.yaml`` the folder holds (two
        or more: an InputError naming them), else calibrated from the folder's own images (:func:`intrinsics`; a warning says so; at least
        :data:`MIN_SELF_CALIBRATION_VIEWS` images with the board and features in
        :data:`MIN_COVERAGE_CELLS` cells of the image, else an InputError saying which is missing).
    configuration : str
        ``"eye_in_hand"`` (default) or ``"eye_to_hand"``: the camera fixed in the cell, the board
        on the end effector (from pose files or images alike; the result's camera is then
        ``bMc`` and its target ``eMo``, see :func:`camtip.calibrate`).
    refine_intrinsics : bool
        With ``board``, eye-in-hand: estimate the intrinsics (``fx fy cx cy`` and the distortion
        coefficients of those given or calibrated first) jointly with the hand-eye from every
        image's corners (:func:`camtip.calibration.calibrate_hand_eye_with_intrinsics`). The
        intrinsics given are the start, and a prior when the file holds their ``parameter_std``
        (``camtip intrinsics``' ``camera_opencv.yaml``: a diagonal covariance); those calibrated
        from the same images are the start only (their corners would count twice). The
        result's ``intrinsics`` holds them with their covariance.

    Returns
    -------
    CalibrationResult
        ``eMc`` the camera in the end-effector frame (with images: the camera's optical
        frame), ``target.aMb`` (bMo) the target in the robot base, ``spread`` the per-pose spread;
        ``measurements.numbers`` the file numbers; with images, ``images`` the image folder
        (per image file: found, used, reprojection RMS).

    Raises
    ------
    InputError
        For unreadable files, or fewer than 3 usable poses.
    """
    from .estimation.handeye import MIN_POSES
    from .io.visp_yaml import HandEyeFileError

    if refine_intrinsics:
        _check_refinable(board, configuration)
    setup = load_handeye_setup(setup_path, configuration)
    measurements, images, tally, intrinsics_used = _handeye_measurements(folder, board, camera_path,
                                                                         refine_intrinsics)
    if len(measurements) < MIN_POSES:
        raise HandEyeFileError("too few usable poses", path=str(folder),
                               expected=f"at least {MIN_POSES} pose pairs (robot pose and board pose)",
                               found=f"{len(measurements)}: {tally()}")
    if refine_intrinsics:
        result, notes = _refined_hand_eye(measurements, setup, images, folder)
    else:
        result, notes = calibrate(measurements, setup, configuration=configuration), []
    return completed(result, warnings=notes, images=images, intrinsics_used=intrinsics_used)


def _handeye_measurements(folder, board, camera_path, refine: bool = False):
    """The pose pairs of a hand-eye folder as measurements (no offsets), the image folder if any, a
    function that says what the folder held (for a message), and the intrinsics used (None without images)."""
    if board is None:
        from .io.handeye_folder import read_handeye_folder

        data = read_handeye_folder(folder)
        return Measurements(None, data.cMo, [(f, k) for f, k in zip(data.camera_files, data.indices)],
                            list(data.warnings), bMe=data.bMe, numbers=list(data.indices)), None, data.tally, None
    from .io.image_folder import read_image_folder

    warnings, calibrated, fx_std = [], camera_path is None and not _has_intrinsics_file(folder), None
    if calibrated:
        camera_path, warnings, fx_std = _self_calibrated_intrinsics(folder, board, refine)
    images = read_image_folder(folder, board, intrinsics=camera_path)
    views = images.views
    return Measurements(None, images.cMo, [(v.image_file, v.index) for v in views], warnings + list(images.warnings),
                        bMe=images.bMe, cMo_covariance=images.covariances, numbers=images.indices,
                        board_units=_board_units(board, images.intrinsics),
                        cMo_covariance_bound=images.covariance_bounds), images, images.tally, \
        _intrinsics_used(images.intrinsics, calibrated, fx_std)


def _intrinsics_used(camera, calibrated: bool, fx_std: float | None = None) -> dict:
    """``intrinsics_used`` of the result: the file and its model, or calibrated from the images; ``fx_std_px``
    that calibration's, or the file's when it states one (``camtip intrinsics``' OpenCV YAML), else None."""
    from .io.camera_model import read_parameter_std

    if not calibrated and camera.source is not None:
        std = read_parameter_std(camera.source, 4 + camera.distortion.size)
        fx_std = None if std is None else float(std[0])
    return {"file": None if calibrated else camera.source, "model": camera.model,
            "calibrated_from_images": calibrated, "description": camera.describe(), "fx_std_px": fx_std}


def _board_units(board, intrinsics):
    """The square size and focal length the board poses were computed with (to name a failed scale test)."""
    from .estimation.board_scale import BoardUnits

    names = {"chessboard": "square", "charuco": "square", "circles": "circle spacing", "aprilgrid": "tag"}
    return BoardUnits(board.square_m, float(intrinsics.K[0, 0]) if intrinsics is not None else None,
                      names.get(board.kind, "marker"))


def _check_refinable(board, configuration: str) -> None:
    """``--refine-intrinsics`` takes the images of a camera on the end effector."""
    if board is None:
        raise InputError("--refine-intrinsics needs the images", expected="--board with --board-size and --square",
                         found="no --board")
    if configuration != "eye_in_hand":
        raise InputError("--refine-intrinsics is for a camera on the end effector",
                         expected="no --eye-to-hand with --refine-intrinsics", found="--eye-to-hand")


def _refined_hand_eye(measurements: Measurements, setup, images, folder) -> tuple[CalibrationResult, list]:
    """The hand-eye of an image folder with its intrinsics refined on every corner, and the warning on its
    intrinsics' images (:func:`_same_images_warnings`)."""
    from .calibration import calibrate_hand_eye_with_intrinsics
    from .estimation.reprojection import CornerData
    from .vision.pnp import MAX_DISTORTION

    views = images.views
    counts = sorted({len(view.image_points) for view in views})
    if len(counts) > 1:
        raise InputError("--refine-intrinsics needs the whole board in every image", path=str(folder),
                         expected="the same number of corners in every used image",
                         found=f"{counts[0]} to {counts[-1]} corners")
    corners = CornerData(np.stack([view.bMe for view in views]), np.stack([view.image_points for view in views]),
                         np.stack([view.object_points for view in views]))
    camera = images.intrinsics
    if camera.distortion.size > MAX_DISTORTION:
        raise InputError("--refine-intrinsics cannot refine the tilt of a 14-coefficient distortion",
                         path=camera.source, expected=f"at most {MAX_DISTORTION} distortion coefficients",
                         found=f"{camera.distortion.size}")
    pixel_sigma = float(np.sqrt(np.mean([view.pixel_sigma**2 for view in views])))
    covariance = None
    if camera.source is not None and Path(camera.source).is_file():
        from .io.camera_model import read_parameter_std

        std = read_parameter_std(camera.source, 4 + camera.distortion.size)
        covariance = None if std is None else np.diag(std**2)
    result = calibrate_hand_eye_with_intrinsics(measurements, setup, corners, camera.K, camera.distortion,
                                                pixel_sigma, intrinsics_covariance=covariance,
                                                source=camera.source or str(folder))
    notes = [] if covariance is None else _same_images_warnings(camera.source, [view.image_file for view in views])
    return result, notes


def _same_images_warnings(intrinsics_path: str, images: list[str]) -> list[CalibrationWarning]:
    """``intrinsics_same_images``: the prior of --refine-intrinsics was calibrated from some of these images."""
    from .io.camera_model import image_digest, read_image_digests

    calibrated = read_image_digests(intrinsics_path)
    shared = [Path(path).name for path in images if image_digest(path) in calibrated]
    if not shared:
        return []
    listed = ", ".join(shared[:5]) + (", ..." if len(shared) > 5 else "")
    return [CalibrationWarning("intrinsics_same_images", (
        f"{intrinsics_path} was calibrated from {len(shared)} of these {len(images)} images ({listed}): "
        "--refine-intrinsics takes its parameter_std as a prior, so their corners count twice and the ± of the "
        "intrinsics and the camera is optimistic — refine from its camera_info.yaml (no prior), or calibrate the "
        "intrinsics from other images"))]


def write_refined_intrinsics(result: CalibrationResult, out: str | Path) -> list[Path]:
    """Write the intrinsics of ``handeye --refine-intrinsics`` into ``out``, as ``camtip intrinsics`` writes them.

    ``camera_info.yaml`` (ROS) and ``camera_opencv.yaml`` (with ``parameter_std``,
    ``pixel_sigma_px``, ``reprojection_rms_px``), and ``camera.xml`` (ViSP) when ViSP's model
    holds the distortion (none or ``k1`` only).

    Raises
    ------
    InputError
        When the result has no refined intrinsics.
    """
    from .io.camera_model import CameraIntrinsics, write_visp_camera_xml

    refined = result.intrinsics
    if refined is None:
        raise InputError("no refined intrinsics to write", expected="--refine-intrinsics", found="none")
    images = result.images
    width, height = (images.intrinsics.width, images.intrinsics.height) if images is not None else (None, None)
    camera = CameraIntrinsics(refined.K, refined.distortion, width, height, refined.source,
                              "camtip handeye --refine-intrinsics")
    out = prepare_output_folder(out, "the --out-intrinsics folder")
    paths = [out / INTRINSICS_FILES[0], out / INTRINSICS_FILES[2]]
    fitted = [Path(view.image_file) for view in images.views] if images is not None else []
    _write_ros_and_opencv(paths[0], paths[1], camera, refined.pixel_sigma, refined.rms_px, refined.std, fitted)
    if not np.any(refined.distortion[1:] != 0.0):
        paths.append(out / INTRINSICS_FILES[1])
        write_visp_camera_xml(paths[-1], camera)
    return paths


def _has_intrinsics_file(folder) -> bool:
    """True when the folder holds an intrinsics file (several: the reader refuses them, naming them)."""
    from .io.camera_model import intrinsics_files

    return bool(intrinsics_files(folder))


def simulate_to_directory(out: str | Path, *, seed: int = 0, scenario=None, setup: Setup | None = None) -> SimulatedFiles:
    """Simulate a calibration (the UR10e cell of docs/simulate.md by default) and write its files.

    Writes ``measurements.csv`` (the widget's format), ``setup.yaml`` and ``truth.json``
    into ``out`` (created if needed), each atomically.

    Raises
    ------
    camtip.errors.OutputError
        When ``out`` cannot be created or written into; checked before any file is written.
    """
    from .simulate import Scenario, simulate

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
    from .io.pose_plan_files import read_plan_document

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

    from .io.robot_poses import read_robot_poses
    from .robot.kinematics import end_effector_poses
    from .model import DEFAULT_LOCALIZATION_NOISE
    from .simulate import simulate_at_poses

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

    from .io.handeye_names import BOARD_POSE_NAME, CONFIGURATION_NAME, IMAGE_NAME, ROBOT_POSE_NAME
    from .io.image_files import write_png
    from .io.result_json import pose_to_dict
    from .io.visp_yaml import write_pose_vector

    # configuration_N too: CONTRACT has simulate write it beside view N
    names = [name.format(k) for k in range(poses) for name in (ROBOT_POSE_NAME, CONFIGURATION_NAME)] + ["truth.json"]
    names += [IMAGE_NAME.format(k) for k in range(poses)] + ["camera.xml"] if images else \
        [BOARD_POSE_NAME.format(k) for k in range(poses)]
    _check_dataset_outputs(out, names)
    rng = np.random.default_rng(seed)
    header = f"camtip simulate --eye-to-hand{' --images' if images else ''} --seed {seed}: {poses} poses"
    if images:
        from ._extras import require
        from .simulate import render_eye_to_hand

        require("cv2", "images")
        simulation = render_eye_to_hand(poses, rng, tilt_rad=tilt_rad)
    else:
        from .simulate import simulate_eye_to_hand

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
        from .io.camera_model import write_visp_camera_xml

        write_visp_camera_xml(out / "camera.xml", simulation.intrinsics)
        truth.update(board=simulation.board.describe(), handeye_flags=["--eye-to-hand", *simulated_board_flags()],
                     camera_frame="optical (z along the optical axis)",
                     target_frame="the board's pattern frame (origin at the first inner corner, z into the board)")
    atomic_write_text(out / "truth.json", json.dumps(truth, indent=2) + "\n")
    return out / "truth.json"


def simulated_board_flags() -> list[str]:
    """The ``camtip handeye`` options of the board that ``simulate --eye-to-hand --images`` renders."""
    from .simulate import EYE_TO_HAND_SQUARES

    columns, rows, square = EYE_TO_HAND_SQUARES
    return ["--board", "chessboard", "--board-size", f"{columns}x{rows}", "--square", f"{square:g}"]


@dataclass
class Plan:
    """What :func:`plan` predicts for a set of offsets, before any measurement is taken.

    Attributes
    ----------
    prediction : camtip.planning.offsets.Prediction
        Offsets (m) and the predicted per-axis std, end-effector frame.
    setup : Setup
        The setup the prediction is for (with the noise model assumed, if it had none).
    source : str
        ``"D-optimal within +-0.1 m"`` or ``"from <file>"``.
    reference : Prediction or None
        The D-optimal design of the same size, when the offsets came from a file.
    tilt_rad : float
        Tilt of the tool at each measurement assumed for the lever-arm noise.
    warnings : list of str
    """

    prediction: Prediction
    setup: Setup
    source: str
    reference: Prediction | None
    tilt_rad: float
    warnings: list[str]


def plan(setup_path: str | Path, *, measurements: int | None = None, offsets_path: str | Path | None = None,
         tilt_rad: float | None = None, json_path: str | Path | None = None,
         csv_path: str | Path | None = None) -> Plan:
    """Predict the calibration's ± for given offsets, or propose a D-optimal design.

    Parameters
    ----------
    setup_path : path
        Setup YAML; without ``localization_noise`` the UR10e cell's noise (docs/plan.md) is assumed.
    measurements : int, optional
        Size of the proposed design (default 4); must match the offsets file when both are given.
    offsets_path : path, optional
        Offsets to predict for (see :mod:`camtip.io.plan_files` for the forms accepted).
    tilt_rad : float, optional
        Tilt of the tool at each measurement (default 25 deg, as ``camtip simulate``).
    json_path, csv_path : path, optional
        Write the plan JSON and the operator's CSV (slider values in mm) there, atomically.

    Returns
    -------
    Plan
        The offsets (rounded to the slider step) and their predicted per-axis std in the
        end-effector frame.

    Raises
    ------
    InputError
        For a bad setup or offsets file, a bad ``measurements``, or an output that names an input
        (:class:`camtip.errors.OutputError` for an output that cannot be written).
    """
    from .planning.offsets import DEFAULT_TILT_RAD, SLIDER_RANGE_M, d_optimal_design, predict
    from .errors import InputError
    from .io.plan_files import read_offsets, slider_values, write_operator_csv, write_plan_json
    from .model import DEFAULT_LOCALIZATION_NOISE

    check_outputs({"--json": json_path, "--csv": csv_path}, [offsets_path], setups=[setup_path])
    tilt_rad = DEFAULT_TILT_RAD if tilt_rad is None else float(tilt_rad)
    setup = load_setup(setup_path)
    warnings = list(setup.warnings)
    if setup.localization_noise is None:
        setup.localization_noise = DEFAULT_LOCALIZATION_NOISE
        warnings.append("the setup gives no localization_noise: the UR10e cell's (3, 1, 1 mm along the camera "
                        "axes, 0.0035 rad) is assumed for the prediction")
    if measurements is not None and not 1 <= measurements <= 1000:
        raise InputError("bad number of measurements", expected="1 <= --measurements <= 1000",
                         found=str(measurements))
    reference = None
    if offsets_path is not None:
        offsets, read_warnings = read_offsets(offsets_path)
        warnings += read_warnings
        if measurements is not None and measurements != len(offsets):
            raise InputError("--measurements disagrees with the offsets file", path=str(offsets_path),
                             expected=f"{measurements} offsets", found=str(len(offsets)))
        source = f"from {offsets_path}"
        reference = predict(d_optimal_design(len(offsets), setup, tilt_rad=tilt_rad), setup, tilt_rad=tilt_rad)
    else:
        offsets = d_optimal_design(4 if measurements is None else measurements, setup, tilt_rad=tilt_rad)
        source = f"D-optimal within +-{SLIDER_RANGE_M:g} m"
    rounded = slider_values(offsets, setup.offset_resolution_m)
    if not np.allclose(rounded, offsets, atol=1e-9):
        warnings.append(f"offsets rounded to the slider step ({1e3 * setup.offset_resolution_m:g} mm)")
    result = Plan(predict(rounded, setup, tilt_rad=tilt_rad), setup, source, reference, tilt_rad, warnings)
    if csv_path is not None:
        header = (f"camtip plan: {len(rounded)} measurements, offsets {source}\n"
                  "slider values in mm, end-effector frame; set them, align the tooltip, save")
        write_operator_csv(csv_path, rounded, setup.offset_resolution_m, header)
    if json_path is not None:
        write_plan_json(json_path, result)
    return result


MAX_PLANNED_POSES = 200
"""``camtip plan --poses N`` accepts 1 <= N <= this."""


def plan_poses(setup_path: str | Path, poses: int, *, json_path: str | Path | None = None,
               out_path: str | Path | None = None, seed: int = 0, urscript_path: str | Path | None = None,
               trajectory_path: str | Path | None = None, waypoints_path: str | Path | None = None):
    """Plan the robot poses of a fused calibration: ``poses`` orientations in front of the hole.

    See :mod:`camtip.planning.pose_plan` and ``docs/plan-poses.md``.

    Parameters
    ----------
    setup_path : path
        Setup YAML with ``robot_model`` and ``plan_poses``; without ``localization_noise``,
        :data:`camtip.model.DEFAULT_LOCALIZATION_NOISE` is assumed (with a warning).
    poses : int
        Number of poses, 1 <= poses <= :data:`MAX_PLANNED_POSES`.
    json_path : path, optional
        Write the plan JSON (:mod:`camtip.io.pose_plan_files`) there, atomically.
    out_path : path, optional
        Write the configurations CSV (header: joint names; one row per pose, rad) there.
    seed : int
        The same inputs and seed give the same plan.
    urscript_path, trajectory_path, waypoints_path : path, optional
        Write the motion through the stops (:mod:`camtip.io.motion_files`) there: a UR
        program, a ROS ``trajectory_msgs/JointTrajectory`` YAML, a waypoints CSV.

    Returns
    -------
    camtip.planning.pose_plan.PosePlan

    Raises
    ------
    InputError
        A bad count, a setup without ``plan_poses``, an output that names an input, or no
        reachable pose.
    """
    from .io.pose_plan_files import write_pose_plan_json
    from .io.robot_poses import write_configurations_csv
    from .model import DEFAULT_LOCALIZATION_NOISE
    from .planning.pose_plan import plan_robot_poses

    if not 1 <= poses <= MAX_PLANNED_POSES:
        raise InputError("bad number of poses", expected=f"1 <= --poses <= {MAX_PLANNED_POSES}", found=str(poses))
    setup = load_setup(setup_path)
    if setup.plan_poses is None:
        raise InputError("the setup has no plan_poses section", path=str(setup_path),
                         expected="plan_poses: {part_in_base: {translation_m: [x, y, z], quaternion_xyzw: "
                                  "[qx, qy, qz, qw]}, approach_in_part: [0, 0, -1], max_tilt_deg: 25}",
                         found="no such key")
    check_outputs({"--json": json_path, "--out": out_path, "--urscript": urscript_path,
                   "--trajectory": trajectory_path, "--waypoints": waypoints_path}, setups=[setup_path])
    if setup.localization_noise is None:
        setup.localization_noise = DEFAULT_LOCALIZATION_NOISE
        setup.warnings.append("the setup gives no localization_noise: the UR10e cell's (3, 1, 1 mm along the "
                              "camera axes, 0.0035 rad) is assumed for the prediction")
    result = plan_robot_poses(setup, poses, seed=seed)
    if out_path is not None:
        header = (f"camtip plan --poses {poses}: joint values (rad; m for a prismatic joint), one row per pose, "
                  f"in order\nrun each, align the tooltip with the hole, save one widget line per pose\n"
                  f"then: camtip solve LINES.csv --setup {Path(setup_path).name} --robot-poses THIS_FILE")
        write_configurations_csv(out_path, result.joint_names, result.configurations, header)
    if json_path is not None:
        write_pose_plan_json(json_path, result)
    _write_motion(result.motion, setup, urscript_path, trajectory_path, waypoints_path,
                  f"camtip plan --poses {poses}: the motion from the start through every stop and back "
                  f"(setup {Path(setup_path).name})")
    return result


def _write_motion(motion, setup: Setup, urscript_path, trajectory_path, waypoints_path, header: str,
                  board_views: bool = False) -> None:
    """The motion files asked for (:mod:`camtip.io.motion_files`)."""
    if motion is None or all(p is None for p in (urscript_path, trajectory_path, waypoints_path)):
        return
    from .io.motion_files import BOARD_VIEW_STOP_TASK, TOUCH_STOP_TASK, write_motion_files

    write_motion_files(motion, urscript=urscript_path, trajectory=trajectory_path, waypoints=waypoints_path,
                       joint_speed_rad_s=setup.cell.joint_speed_rad_s, tool_speed_m_s=setup.cell.tool_speed_m_s,
                       header=header, stop_task=BOARD_VIEW_STOP_TASK if board_views else TOUCH_STOP_TASK)


MAX_BOARD_VIEWS = 100
"""``camtip plan --board-views N`` accepts :data:`camtip.estimation.handeye.MIN_POSES` <= N <= this."""


def handeye_command(board, folder: str = "DIR", *, setup: str | Path | None = "DIR/setup.yaml",
                    camera: str | Path | None = None, target: str | Path | None = None) -> str:
    """The ``camtip handeye`` line that reads a board-view folder: :func:`handeye_arguments` joined by spaces."""
    return " ".join(handeye_arguments(board, folder, setup=setup, camera=camera, target=target))


def handeye_arguments(board, folder: str = "DIR", *, setup: str | Path | None = "DIR/setup.yaml",
                      camera: str | Path | None = None, target: str | Path | None = None) -> list[str]:
    """The words of the ``camtip handeye`` line that reads a board-view folder: every option the target needs.

    Parameters
    ----------
    board : camtip.vision.boards.BoardSpec
        Its options (:func:`camtip.vision.boards.board_options`) become ``--board-size``, ``--square``,
        ``--spacing``, ``--asymmetric``, ... as ``camtip handeye --board`` takes them.
    folder : str
    setup, camera : path, optional
        ``--setup`` and ``--camera`` (the intrinsics); left out when None.
    target : path, optional
        An AprilGrid's Kalibr target YAML (``--target``: its tag spacing has no option); required for one.
    """
    from .vision.boards import OPTIONS, board_options

    if board.kind == "aprilgrid":
        if target is None:
            raise ValueError("an AprilGrid's handeye command needs its target file")
        options = ["--target", str(target)]
    else:
        options = []
        for name, value in board_options(board).items():
            options += [OPTIONS[name]] if value is True else [OPTIONS[name], f"{value:g}" if isinstance(value, float)
                                                              else str(value)]
    words = ["camtip", "handeye", str(folder), "--board", board.kind, *options]
    words += ["--camera", str(camera)] if camera is not None else []
    words += ["--setup", str(setup)] if setup is not None else []
    return words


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
    from .model import RobotPoseNoise

    return Setup(hole_in_part=np.full(3, np.nan), tooltip_nominal=np.full(3, np.nan), eMc_nominal=eMc,
                 prior_std_translation_m=float(prior_std[0]), prior_std_rotation_rad=float(prior_std[1]),
                 robot_pose_noise=RobotPoseNoise(robot_noise.translation_m, robot_noise.rotation_rad))


BOARD_VIEW_SETUP_KEYS = ("camera_nominal", "prior_std", "robot_pose_noise")
"""The keys of the setup a board-view plan (and its rehearsal) writes for ``camtip handeye``."""


def _write_board_view_companions(companions: BoardViewCompanions, result, header: str) -> None:
    from .io.target_yaml import target_to_text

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
    from .estimation.handeye import MIN_POSES
    from .io.board_view_files import write_board_view_plan_json
    from .io.camera_model import read_intrinsics
    from .io.robot_poses import write_configurations_csv
    from .planning.board_views import RANDOM_DRAWS
    from .planning.board_views import plan_board_views as plan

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
    if out_path is not None:
        header = (f"camtip plan --board-views {views}: joint values (rad; m for a prismatic joint), one row per "
                  f"stop, in order\nat stop N (from {result.stops[0].number}) save image-N.png and pose_fPe_N.yaml\n"
                  f"then: {command}")
        write_configurations_csv(out_path, result.joint_names, result.configurations, header)
    if json_path is not None:
        write_board_view_plan_json(json_path, result, command)
    _write_motion(result.motion, setup, urscript_path, trajectory_path, waypoints_path,
                  f"camtip plan --board-views {views}: the motion from the start through every stop and back "
                  f"(setup {Path(setup_path).name})", board_views=True)
    return result


def board_view_plan_text(result, *, json_path=None, out_path=None) -> str:
    """What ``camtip plan --board-views`` prints: the stops, the prediction, the files and the next command."""
    from .report.board_view_plan import format_board_view_plan

    board = result.geometry.board
    companions = BoardViewCompanions.of(board, result.geometry.intrinsics.source, json_path, out_path)
    return format_board_view_plan(result, handeye_command=companions.command(board), json_path=json_path,
                                  out_path=out_path, setup_path=companions.setup, target_path=companions.target)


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
    from .io.board_view_files import read_board_view_plan
    from .io.visp_yaml import write_pose_vector
    from .io.handeye_names import BOARD_POSE_NAME, CONFIGURATION_NAME, IMAGE_NAME, ROBOT_POSE_NAME
    from .simulate import simulate_board_views
    from .vision.pnp import projection_jacobian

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
    from .io.camera_model import write_visp_camera_xml
    from .io.target_yaml import target_to_text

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

    from .io.result_json import pose_to_dict

    truth = {"camera_in_end_effector": pose_to_dict(simulation.eMc_true),
             "target_in_base": pose_to_dict(simulation.bMo_true), "plan": str(plan_path), "seed": seed,
             "handeye_command": handeye_command(plan.board, str(out), setup=out / "setup.yaml", target=target),
             **(extra or {})}
    atomic_write_text(out / "truth.json", json.dumps(truth, indent=2) + "\n")
    return out / "truth.json"


def _rendered_pngs(plan, cMo_true: np.ndarray, rng: np.random.Generator) -> dict[int, bytes]:
    """The PNG of the board seen at each stop of a board-view plan (by stop number), with the plan's image noise."""
    from ._extras import require
    from .io.handeye_names import IMAGE_NAME
    from .io.image_files import png_bytes
    from .vision.render import render_board

    require("cv2", "images")
    grey = min(RENDER_GREY_PER_PX * plan.corner_noise_px, RENDER_MAX_GREY)
    pngs = {}
    for number, pose in zip(plan.numbers, cMo_true):
        image = render_board(plan.board, pose, plan.intrinsics, blur_sigma_px=RENDER_BLUR_PX, noise_std=grey, rng=rng)
        pngs[number] = png_bytes(image, IMAGE_NAME.format(number))
    return pngs


def write_report(result: CalibrationResult, directory: str | Path):
    """Write the figures (PNG), ``report.md`` and ``report.html`` (figures embedded) of a calibration into
    ``directory``.

    Returns
    -------
    camtip.report.document.ReportFiles
        The paths written.
    """
    from .report.document import write_report as write

    return write(result, directory)


MIN_SELF_CALIBRATION_VIEWS = 10
"""``camtip handeye --board`` without intrinsics: fewest images with the board to calibrate them from."""
MIN_COVERAGE_CELLS = 8
"""... and fewest cells of the 4 x 4 grid over the image that must hold features (half the image)."""
INTRINSICS_FILES = ("camera_info.yaml", "camera.xml", "camera_opencv.yaml")
"""What ``camtip intrinsics --out DIR`` writes: ROS camera_info, ViSP camera XML, OpenCV YAML."""


@dataclass(eq=False)
class IntrinsicsResult:
    """What :func:`intrinsics` calibrated, and the files it wrote.

    Attributes
    ----------
    folder : str
    board : camtip.vision.boards.BoardSpec
    fit : camtip.vision.intrinsics.IntrinsicsFit
        The parameters, their covariance, every view's fit, the coverage.
    camera : camtip.io.camera_model.CameraIntrinsics
        The calibrated intrinsics (the model asked for).
    visp_with, visp_without : CameraIntrinsics
        Fits of ViSP's models (radial ``k1`` only; no distortion) to the same views, for
        ``camera.xml``.
    images : camtip.io.calibration_images.CalibrationImages
    warnings : list of str
    files : list of Path
        Written by :func:`write_intrinsics`.
    """

    folder: str
    board: object
    fit: object
    camera: object
    visp_with: object
    visp_without: object
    images: object
    warnings: list
    files: list
    visp_rms_px: dict = field(default_factory=dict)
    """The reprojection RMS (px) of each ViSP model's own fit, by ViSP's model type."""


def intrinsics(folder: str | Path, board, *, rational: bool = False) -> IntrinsicsResult:
    """Calibrate the camera's intrinsics from the board images of a folder (``camtip intrinsics``).

    Parameters
    ----------
    folder : path
        Images (:mod:`camtip.io.calibration_images`).
    board : camtip.vision.boards.BoardSpec
    rational : bool
        OpenCV's rational model (8 distortion coefficients) instead of plumb_bob (5).

    Returns
    -------
    IntrinsicsResult

    Raises
    ------
    InputError
        For a missing folder, images of different sizes, or fewer than 3 images with the board.
    """
    from .io.calibration_images import CalibrationImagesError, read_calibration_images
    from .io.camera_model import CameraIntrinsics
    from .vision.intrinsics import MIN_VIEWS, calibrate_intrinsics

    images = read_calibration_images(folder, board)
    if len(images.views) < MIN_VIEWS:
        raise CalibrationImagesError("too few images with the board", path=str(folder),
                                     expected=f"at least {MIN_VIEWS} (10 or more for a useful ±)",
                                     found=f"the board in {len(images.views)} of {len(images.files)} images")
    try:
        fit = calibrate_intrinsics(images.views, images.image_size, rational=rational)
        used = [view for view, fitted in zip(images.views, fit.views) if fitted.used]
        simpler = [calibrate_intrinsics(used, images.image_size, distortion=kind, reject_ratio=np.inf)
                   for kind in ("k1", "none")]
    except ValueError as exc:
        raise CalibrationImagesError("the intrinsics cannot be fitted", path=str(folder),
                                     expected="views of the board from several directions", found=str(exc)) from exc
    width, height = images.image_size
    camera, visp_with, visp_without = (
        CameraIntrinsics(f.K, f.distortion, width, height, str(folder), f"camtip intrinsics {model}")
        for f, model in ((fit, fit.model), (simpler[0], "k1"), (simpler[1], "no distortion")))
    rms = {"perspectiveProjWithDistortion": simpler[0].rms_px, "perspectiveProjWithoutDistortion": simpler[1].rms_px}
    return IntrinsicsResult(str(folder), board, fit, camera, visp_with, visp_without, images,
                            images.warnings + _intrinsics_warnings(fit), [], rms)


def _intrinsics_warnings(fit) -> list[str]:
    warnings = [f"{view.name}: left out: {view.reason}" for view in fit.rejected]
    if len(fit.used) < MIN_SELF_CALIBRATION_VIEWS:
        warnings.append(f"only {len(fit.used)} images in the fit: take at least {MIN_SELF_CALIBRATION_VIEWS}, the "
                        "board tilted by 20-45 degrees in different directions")
    if fit.coverage.cells < MIN_COVERAGE_CELLS:
        warnings.append(f"{fit.coverage.describe()}: the distortion is extrapolated where there are none; take "
                        "views with the board near the corners and edges of the image")
    return warnings


def write_intrinsics(result: IntrinsicsResult, out: str | Path) -> list[Path]:
    """Write ``camera_info.yaml`` (ROS), ``camera.xml`` (ViSP) and ``camera_opencv.yaml`` into ``out``.

    The OpenCV YAML also holds ``parameter_std`` (the 1-sigma of ``fx fy cx cy`` and the
    distortion coefficients), ``pixel_sigma_px`` and ``reprojection_rms_px``.
    """
    from .io.camera_model import write_visp_camera_xml

    out = prepare_output_folder(out, "the --out folder")
    paths = [out / name for name in INTRINSICS_FILES]
    _write_ros_and_opencv(paths[0], paths[2], result.camera, result.fit.pixel_sigma, result.fit.rms_px,
                          result.fit.std, [Path(view.name) for view in result.fit.used])
    write_visp_camera_xml(paths[1], result.visp_with, without_distortion=result.visp_without)
    result.files += paths
    return paths


def _write_ros_and_opencv(ros_path: Path, opencv_path: Path, camera, pixel_sigma: float, rms_px: float,
                          std: np.ndarray, images: list[Path] = ()) -> None:
    """``camera_info.yaml`` and ``camera_opencv.yaml`` (with ``parameter_std``, ``pixel_sigma_px``,
    ``reprojection_rms_px`` and the digests of the ``images`` fitted) of calibrated intrinsics."""
    from .io.camera_model import IMAGE_DIGESTS_KEY, image_digest, write_opencv_yaml, write_ros_camera_info

    write_ros_camera_info(ros_path, camera)
    write_opencv_yaml(opencv_path, camera, scalars={"pixel_sigma_px": pixel_sigma, "reprojection_rms_px": rms_px},
                      matrices={"parameter_std": np.asarray(std).reshape(1, -1)},
                      strings={IMAGE_DIGESTS_KEY: [image_digest(path) for path in images]} if images else None)


def _visp_models(result: IntrinsicsResult) -> dict:
    """``visp_models``: each model of ``camera.xml``, fitted to the images on its own, with its reprojection RMS."""
    models = {}
    for kind, camera in (("perspectiveProjWithDistortion", result.visp_with),
                         ("perspectiveProjWithoutDistortion", result.visp_without)):
        K = camera.K
        models[kind] = {"px": float(K[0, 0]), "py": float(K[1, 1]), "u0": float(K[0, 2]), "v0": float(K[1, 2]),
                        "reprojection_rms_px": result.visp_rms_px.get(kind)}
        if camera.has_distortion:
            models[kind]["kud"] = float(camera.distortion[0])
    return models


def intrinsics_to_dict(result: IntrinsicsResult) -> dict:
    """The ``camtip intrinsics --json`` summary (docs/formats.md)."""
    fit = result.fit
    by_name = {view.name: view for view in fit.views}
    images = []
    for file in result.images.files:
        view = by_name.get(file)
        images.append({"file": file, "found": view is not None, "used": bool(view and view.used),
                       "reprojection_rms_px": None if view is None else view.rms_px,
                       "reason": "" if view is None or view.used else view.reason})
    return {"model": fit.model, "image_size": list(fit.image_size),
            "camera_matrix": fit.K.tolist(), "distortion_coefficients": fit.distortion.tolist(),
            "parameters": {n: {"value": float(v), "std": float(s)} for n, v, s in zip(fit.names, fit.values, fit.std)},
            "names": list(fit.names), "covariance": fit.covariance.tolist(),
            "pixel_sigma_px": fit.pixel_sigma, "reprojection_rms_px": fit.rms_px,
            "visp_models": _visp_models(result),
            "coverage": {"grid": list(fit.coverage.occupied.shape[::-1]), "cells": fit.coverage.cells,
                         "occupied": fit.coverage.occupied.astype(int).tolist()},
            "images": images, "files": [str(p) for p in result.files], "warnings": list(result.warnings)}


def write_intrinsics_json(path: str | Path, result: IntrinsicsResult) -> None:
    import json

    atomic_write_text(path, json.dumps(intrinsics_to_dict(result), indent=2) + "\n")


def write_intrinsics_report(result: IntrinsicsResult, directory: str | Path) -> Path:
    """The coverage figure ``coverage.png`` in ``directory`` (created if needed)."""
    from .report.intrinsics import coverage_figure

    directory = prepare_output_folder(directory, "the --report folder")
    path = coverage_figure(result.fit, directory / "coverage.png")
    result.files.append(path)
    return path


def intrinsics_text(result: IntrinsicsResult) -> str:
    from .report.intrinsics import format_intrinsics

    return format_intrinsics(result)


def _self_calibrated_intrinsics(folder, board, refine: bool = False):
    """The intrinsics of a hand-eye image folder without an intrinsics file, from its own images, a warning,
    and the 1 sigma of their ``fx`` (px).

    Raises
    ------
    InputError
        With fewer than :data:`MIN_SELF_CALIBRATION_VIEWS` images with the board, or features
        in fewer than :data:`MIN_COVERAGE_CELLS` cells of the image, saying which.
    """
    from .io.calibration_images import CalibrationImagesError

    if not Path(folder).is_dir():
        return None, [], None  # read_image_folder says so
    result = intrinsics(folder, board)
    fit = result.fit
    missing = []
    if len(fit.used) < MIN_SELF_CALIBRATION_VIEWS:
        missing.append(f"{len(fit.used)} images with the board fit (need {MIN_SELF_CALIBRATION_VIEWS})")
    if fit.coverage.cells < MIN_COVERAGE_CELLS:
        missing.append(f"{fit.coverage.describe()} (need {MIN_COVERAGE_CELLS})")
    if missing:
        raise CalibrationImagesError("no intrinsics file, and too little in the images to calibrate them",
                                     path=str(folder),
                                     expected="camera.xml or camera_info.yaml in the folder, --camera FILE, or "
                                              f"at least {MIN_SELF_CALIBRATION_VIEWS} images with the board whose "
                                              f"features cover {MIN_COVERAGE_CELLS} of the 16 cells of the image",
                                     found="; ".join(missing))
    std = dict(zip(fit.names, fit.std))
    warning = (f"no intrinsics file in {folder} (camera.xml, camera_info.yaml, camera_opencv.yaml) nor --camera: "
               "the intrinsics were "
               f"calibrated from the same {len(fit.used)} images first ({result.camera.describe()}; ± fx "
               f"{std['fx']:.2f}, fy {std['fy']:.2f}, cx {std['cx']:.2f}, cy {std['cy']:.2f} px), "
               + ("the start of --refine-intrinsics" if refine else
                  "and the board poses' covariances do not include their uncertainty; camtip intrinsics writes them "
                  "to a file"))
    return result.camera, [warning] + _intrinsics_warnings(fit), float(std["fx"])


if TYPE_CHECKING:  # imported inside extract(): `camtip solve` does not pay for rosbags
    from .io.rosbag import CameraInfo
    from .recording import Chain, SkippedStop, Stop


@dataclass
class ExtractResult:
    """What :func:`extract` found in a recording, and the files it wrote.

    Attributes
    ----------
    bag : str
    ros_version : int
        1 or 2.
    chain : camtip.recording.Chain
        The tf chain from the base to the end effector.
    stops : list of camtip.recording.Stop
        Kept, numbered 1, 2, ... in time order (the ``k`` of the files); times in s from
        ``origin_ns``.
    skipped : list of camtip.recording.SkippedStop
        Still intervals not used, with the reason.
    criteria : camtip.recording.StopCriteria
    origin_ns : int
        The earliest stamp of tf and the pose topic, ns: times count from it.
    pose_topic, pose_type : str or None
    image_topic, camera_info_topic : str or None
    camera_info : camtip.io.rosbag.CameraInfo or None
        As written to ``camera_info.yaml``.
    out : Path or None
        The folder written, None when nothing was written.
    files : list of Path
    warnings : list of str
    configuration : str
        ``"eye_in_hand"`` or ``"eye_to_hand"`` (the camera fixed in the cell, the board on the flange):
        the same files, the next command and the frame check differ.
    """

    bag: str
    ros_version: int
    chain: Chain
    stops: list[Stop]
    skipped: list[SkippedStop]
    criteria: StopCriteria
    origin_ns: int
    pose_topic: str | None = None
    pose_type: str | None = None
    image_topic: str | None = None
    camera_info_topic: str | None = None
    camera_info: CameraInfo | None = None
    out: Path | None = None
    files: list[Path] | None = None
    warnings: list[str] | None = None
    configuration: str = "eye_in_hand"

    @property
    def pose_frames(self) -> list[str]:
        """The frames the pose messages used are expressed in (one, unless the warnings say otherwise)."""
        return sorted({frame for stop in self.stops for frame in stop.frames})


def extract(bag: str | Path, *, base: str, end_effector: str, pose_topic: str | None = None,
            image_topic: str | None = None, camera_info_topic: str | None = None, out: str | Path | None = None,
            criteria: StopCriteria | None = None, configuration: str = "eye_in_hand") -> ExtractResult:
    """Hand-eye pose pairs from a recording: one per stop of the robot.

    Reads the bag's tf, composes the chain from ``base`` to ``end_effector``, finds the
    stops (:func:`camtip.recording.find_stops`) and, for each, averages the end-effector
    pose and the pose topic's messages stamped in the stop (margins excluded), and picks
    the sharpest image. See ``docs/extract.md``.

    Parameters
    ----------
    bag : path
        A ROS 1 ``.bag`` file or a ROS 2 bag folder (sqlite3 or mcap).
    base, end_effector : str
        tf frames (leading slashes ignored).
    pose_topic : str, optional
        ``geometry_msgs`` PoseStamped, PoseWithCovarianceStamped or TransformStamped: the
        target in the camera (``cMo``). A stop without a valid message in it is skipped.
    image_topic : str, optional
        ``sensor_msgs`` Image or CompressedImage; a stop without an image is skipped.
    camera_info_topic : str, optional
        Default ``<image namespace>/camera_info``.
    out : path, optional
        Folder to write into (created); nothing is written without it.
    criteria : camtip.recording.StopCriteria, optional
    configuration : str
        ``"eye_in_hand"`` (default): the camera on the end effector, the pose topic the target in it;
        ``"eye_to_hand"``: the camera fixed in the cell, the pose topic the board on the flange in the
        camera frame. The files are the same (``camtip handeye [--eye-to-hand]`` reads them); a warning
        says when the pose messages' frame hangs in tf where the other configuration puts the camera.

    Returns
    -------
    ExtractResult

    Raises
    ------
    RecordingError
        Unreadable bag, unknown frame or topic, broken chain, no usable stop; nothing is written.
    InputError
        Bad criteria, neither topic, or an output folder that already holds extracted files.
    MissingDependencyError
        rosbags (or, for images, OpenCV) is not installed.
    """
    from .errors import RecordingError
    from .io.extract_files import check_output_folder, extraction_writers, write_files
    from .io.rosbag import import_cv2, read_recording, read_sharpest_images
    from .recording import StopCriteria, find_stops, sharpness

    criteria = criteria or StopCriteria()
    criteria.check()
    if pose_topic is None and image_topic is None:
        raise InputError("nothing to extract", expected="a pose topic, an image topic, or both")
    if image_topic is not None:
        import_cv2()  # before reading anything
    if out is not None:
        check_output_folder(out, [bag])
    recording = read_recording(bag, pose_topic=pose_topic, image_topic=image_topic,
                               camera_info_topic=camera_info_topic)
    try:
        chain = recording.tf.chain(base, end_effector)
        search = find_stops(chain, criteria, recording.poses)
    except RecordingError as exc:
        raise _located(exc, bag)
    warnings = list(recording.warnings) + _clock_warnings(chain, recording)
    images = []
    if image_topic is not None and search.stops:
        images = read_sharpest_images(bag, recording.image_topic, [s.window for s in search.stops],
                                      recording.origin_ns, sharpness)
        for stop, image in zip(search.stops, images):
            if image is not None:
                stop.image_stamp, stop.sharpness = image.stamp, image.sharpness
        search = search.without({i: "no image" for i, image in enumerate(images) if image is None})
        images = [image for image in images if image is not None]
    if not search.stops:
        raise RecordingError("no usable stop in the recording", path=str(bag),
                             expected=f"the end effector still for at least {criteria.min_duration:g} s with "
                                      "the messages asked for", found=_skipped_counts(search.skipped))
    result = ExtractResult(str(bag), recording.ros_version, chain, search.stops, search.skipped, criteria,
                           recording.origin_ns, recording.pose_topic, recording.pose_type, recording.image_topic,
                           recording.camera_info_topic, warnings=warnings)
    if recording.camera_info is not None:
        result.camera_info = _camera_info_to_write(recording.camera_info, images, warnings)
    if len(result.pose_frames) > 1:
        warnings.append(f"the pose messages used are in different frames ({', '.join(result.pose_frames)}): "
                        "the pose_cPo files mix them")
    result.configuration = configuration
    warnings += _camera_mount_warnings(recording.tf, result.pose_frames, base, end_effector, configuration)
    if out is not None:
        result.out = Path(out)
        result.files = write_files(out, extraction_writers(result.stops, images, result.camera_info, str(bag),
                                                           configuration))
    return result


def _camera_mount_warnings(tf, frames: list[str], base: str, end_effector: str, configuration: str) -> list[str]:
    """A warning per pose-message frame that tf puts where the other configuration has the camera: rigidly on
    the end effector (only static edges from it) for eye-to-hand, rigidly on the base for eye-in-hand."""
    from .errors import RecordingError
    from .recording import normalise_frame

    warnings = []
    for frame in frames:
        try:
            on_hand, fixed = (not tf.chain(end_effector, frame).dynamic), (not tf.chain(base, frame).dynamic)
        except RecordingError:  # not in tf, or the base or the end effector itself: nothing to compare
            continue
        if configuration == "eye_to_hand" and on_hand and not fixed:
            warnings.append(f"the pose messages' frame {frame} moves with the end effector in tf (only static "
                            f"transforms from {normalise_frame(end_effector)}): the camera looks mounted on the robot; "
                            "if so, extract and run camtip handeye without --eye-to-hand")
        elif configuration == "eye_in_hand" and fixed and not on_hand:
            warnings.append(f"the pose messages' frame {frame} is fixed to the base in tf (only static transforms "
                            f"from {normalise_frame(base)}): the camera looks fixed in the cell; if so, extract and "
                            "run camtip handeye with --eye-to-hand")
    return warnings


def _located(exc: InputError, path: str | Path) -> InputError:
    """``exc`` naming ``path`` when it names no file yet."""
    if exc.path is None:
        exc.path = str(path)
        exc.args = (str(exc),)
    return exc


def _skipped_counts(skipped) -> str:
    """``2 still intervals skipped: 1 too short, 1 no pose message`` (or that none was still)."""
    if not skipped:
        return "no interval in which the end effector was still"
    reasons: dict[str, int] = {}
    for item in skipped:
        key = item.reason.split(" (")[0]
        reasons[key] = reasons.get(key, 0) + 1
    longest = max(item.duration for item in skipped)
    return (f"{len(skipped)} still intervals, all skipped: "
            + ", ".join(f"{n} {reason}" for reason, n in reasons.items()) + f"; the longest lasts {longest:.2f} s")


def _clock_warnings(chain, recording) -> list[str]:
    """A warning when the pose messages' stamps fall outside the tf stamps (two clocks?)."""
    poses = recording.poses
    if poses is None or poses.stamps.size == 0:
        return [f"the pose topic {recording.pose_topic} has no message"] if poses is not None else []
    start, end = chain.span
    if poses.stamps.max() < start or poses.stamps.min() > end:
        return [f"the stamps of {recording.pose_topic} ({poses.stamps.min():.3f} to {poses.stamps.max():.3f} s) "
                f"do not overlap those of the tf chain ({start:.3f} to {end:.3f} s): two clocks (sim time?)"]
    return []


def _camera_info_to_write(info, images, warnings: list[str]):
    """The camera_info to write: a recording without distortion gets plumb_bob zeros; size checked."""
    from dataclasses import replace

    if info.D.size == 0 and not info.distortion_model:
        warnings.append("camera_info records no distortion: written as plumb_bob with zero coefficients")
        info = replace(info, distortion_model="plumb_bob", D=np.zeros(5))
    sizes = {image.image.shape[1::-1] for image in images}
    if sizes and sizes != {(info.width, info.height)}:
        warnings.append(f"camera_info says {info.width}x{info.height} px but the images are "
                        + ", ".join(f"{w}x{h}" for w, h in sorted(sizes)) + " px")
    return info


# --- What the command line needs besides the commands: it imports nothing else of camtip. ---



def check_outputs(files: dict, inputs=(), *, setups=(), input_folders=(), folders: dict | None = None) -> None:
    """The one rule of every command's outputs (:func:`camtip.io.files.check_outputs`), before the first is written.

    ``setups``: setup files read by the command; the files they name (robot model, intrinsics) count
    as inputs too.
    """
    from .io.files import check_outputs as check
    from .io.setup_yaml import referenced_files

    check(files, [*inputs, *(file for setup in setups for file in referenced_files(setup))],
          input_folders=input_folders, folders=folders)


def write_result(path: str | Path, result: CalibrationResult) -> None:
    """The result JSON (docs/formats.md), written atomically."""
    from .io.result_json import write_result_json

    write_result_json(path, result)


def summary_text(result: CalibrationResult) -> str:
    """The human summary ``camtip solve`` and ``camtip handeye`` print."""
    from .report.summary import format_summary

    return format_summary(result)


def report_file_names(folder: str | Path) -> list[str]:
    """The files a ``--report`` folder will hold (for :func:`check_outputs`); matplotlib checked first."""
    from ._extras import require
    from .report.document import report_paths

    require("matplotlib", "report")
    return [path.name for path in report_paths(folder)]


def prepare_report_folder(folder: str | Path) -> None:
    from .report.document import prepare_report_folder as prepare

    prepare(folder)


def write_verification(path: str | Path, verification) -> None:
    from .io.verify_json import write_verification_json

    write_verification_json(path, verification)


def verification_text(verification) -> str:
    from .report.verification import format_verification

    return format_verification(verification)


def plan_text(result) -> str:
    from .report.plan import format_plan

    return format_plan(result)


def pose_plan_text(result, **paths) -> str:
    from .report.pose_plan import format_pose_plan

    return format_pose_plan(result, **paths)


def extract_text(result) -> str:
    from .report.extract import format_extract

    return format_extract(result)


def make_board(kind: str, size: str | None = None, square_m: float | None = None, *, marker_m=None, dictionary=None,
               spacing_m=None, asymmetric: bool = False, marker_id=None, target_path=None):
    """The target of ``camtip handeye --board`` (:func:`camtip.vision.boards.make_board`).

    With ``target_path``, the target is read from a Kalibr-style YAML
    (:func:`camtip.io.target_yaml.read_target`) whose ``target_type`` must be ``kind``, and
    no other geometry option may be given. Without it, ``aprilgrid`` is refused (its
    geometry comes from the file). A single marker's pose is less certain than a board's:
    :data:`camtip.vision.boards.MARKER_WARNING` says so in the result's warnings.

    Raises
    ------
    InputError
        Naming the option (or the file, line and key) that is wrong.
    """
    from .vision.boards import make_board as make

    options = {"--board-size": size, "--square": square_m, "--marker-size": marker_m, "--dictionary": dictionary,
               "--spacing": spacing_m, "--asymmetric": asymmetric or None, "--marker-id": marker_id}
    if target_path is None:
        if kind == "aprilgrid":
            raise InputError("--board aprilgrid needs its target file", expected="--target FILE, Kalibr's "
                             "aprilgrid YAML (target_type, tagCols, tagRows, tagSize, tagSpacing)", found="no --target")
        return make(kind, size, square_m, marker_m=marker_m, dictionary=dictionary, spacing_m=spacing_m,
                    asymmetric=asymmetric, marker_id=marker_id)
    from .io.target_yaml import read_target

    given = [name for name, value in options.items() if value is not None]
    if given or kind not in ("aprilgrid", "charuco"):
        raise InputError(f"--target with --board {kind}" + (f" and {', '.join(given)}" if given else ""),
                         path=str(target_path), expected="--board aprilgrid or charuco with --target FILE alone "
                         "(the file gives the geometry)", found=", ".join([f"--board {kind}", *given]))
    board = read_target(target_path)
    if board.kind != kind:
        raise InputError("the target file describes another target", path=str(target_path),
                         expected=f"target_type: {kind} (--board {kind})", found=f"target_type: {board.kind}")
    return board


def simulation_inputs(measurements: int, spread_m: float, layout: str, tilt_rad: float, gross_errors: int, *,
                      robot_poses: bool, noise_translation_m, noise_rotation_rad: float, resolution_m: float):
    """The scenario and the setup of ``camtip simulate`` (:mod:`camtip.simulate`'s UR10e cell)."""
    from .simulate import Scenario, cell_setup

    scenario = Scenario(measurements, spread_m, layout, tilt_rad, gross_errors)
    scenario.robot_poses = robot_poses
    setup = cell_setup(localization_noise=LocalizationNoise(np.array(noise_translation_m), noise_rotation_rad),
                       offset_resolution_m=resolution_m)
    return scenario, setup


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
    from .collect.backends import parse_camera, parse_robot
    from .collect.session import load_collect_plan, open_backends, run_collection
    from .collect.stop_files import complete_stops

    robot_choice, camera_choice = parse_robot(robot), parse_camera(camera)
    speed = (1.0 if robot_choice.simulated else 0.25) if speed is None else float(speed)
    if not 0 < speed <= 1:
        raise InputError("bad --speed", expected="a factor of the cell's joint speed, 0 < speed <= 1",
                         found=repr(speed))
    from .io.board_view_files import read_board_view_plan
    from .io.files import check_output_folder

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
    from .collect.session import collect_text as text

    return text(result)
