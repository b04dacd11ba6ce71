"""File-level library calls, one per command: what the CLI does, callable from Python."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from . import se3
from .calibration import CalibrationResult, calibrate
from .errors import InputError
from .io.files import atomic_write_text, keep_copy, prepare_output_folder, refuse_overwriting_inputs
from .io.setup_yaml import read_setup, write_setup
from .io.widget_csv import read_measurements, write_measurements
from .model import Setup

if TYPE_CHECKING:  # imported lazily by handeye(): annotations only
    from .estimation.handeye import HandEyeFit
    from .io.visp_yaml import HandEyeData


def load_setup(setup_path: str | Path) -> Setup:
    """Read a setup YAML; nominal values missing from it come from its robot model.

    With a ``robot_model`` section (keys in :mod:`camtip.robot.spec`), pinocchio's forward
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
          cross_validate: bool = False) -> CalibrationResult:
    """Read the widget's CSV files and a setup YAML, and calibrate.

    Parameters
    ----------
    cross_validate : bool
        Also predict each measurement by a calibration without it
        (``result.cross_validation``, :func:`camtip.validation.cross_validate`).

    Returns
    -------
    CalibrationResult
        ``eMc`` is the pose of the camera in the end-effector frame (m), covariance of ``xi``
        in ``eMc_true = eMc @ exp(xi)``.
    """
    setup = load_setup(setup_path)
    measurements = read_measurements(measurement_paths)
    if measurements.joints is not None:  # joints,<q>... lines: bMe by forward kinematics
        from .robot.kinematics import with_robot_poses

        measurements = with_robot_poses(measurements, setup)
    result = calibrate(measurements, setup)
    if cross_validate:
        from .validation import cross_validate as leave_one_out

        if len(result.measurements) < 2:
            result.warnings.append("leave-one-out skipped: it needs at least 2 measurements")
        else:
            result.cross_validation = leave_one_out(result)
    return result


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
    camtip.robot.outputs.RobotOutputs
        ``camera_origin``/``tooltip_origin`` (new joint origins, parent link -> child link),
        ``urdf_bytes()``, ``camera_yaml()``, ``xacro_args()``, ``tf_command()``.

    Raises
    ------
    InputError
        When the setup names no robot model.
    """
    setup = result.setup
    if setup.robot is None:
        raise InputError("the setup has no robot_model, so there is no model to write into", path=setup.path,
                         expected="a robot_model section naming the URDF and its camera and tooltip joints")
    from .robot.outputs import robot_outputs as compute

    return compute(setup.robot, result.eMc, result.tooltip.in_end_effector, setup.tooltip_nominal)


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
        refuse_overwriting_inputs([target], _model_inputs(result))
    data = outputs.urdf_bytes()
    from .robot.outputs import verify_urdf

    verify_urdf(outputs, data)
    if in_place:
        keep_copy(urdf)
    atomic_write_text(target, data.decode("utf-8"))
    return target


def write_robot_snippets(result: CalibrationResult, *, camera_yaml: str | Path | None = None,
                         xacro_args: str | Path | None = None, tf_command: str | Path | None = None) -> list[Path]:
    """Write the camera joint origin YAML, the xacro arguments and the ROS 2 tf command.

    ``camera_yaml``: ``camera: {x, y, z, roll, pitch, yaw}`` (the cell's xacro input);
    ``xacro_args``: ``tip_offset_x:=.. tip_offset_y:=.. tip_offset_z:=..`` relative to the
    model's nominal tooltip; ``tf_command``: one ``ros2 run tf2_ros static_transform_publisher``
    line. Each is written atomically; returns the paths written.
    """
    outputs = robot_outputs(result)
    texts = {camera_yaml: outputs.camera_yaml, xacro_args: lambda: outputs.xacro_args() + "\n",
             tf_command: lambda: outputs.tf_command() + "\n"}
    targets = [Path(p) for p in texts if p is not None]
    refuse_overwriting_inputs(targets, _model_inputs(result))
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
    eMc = simulation.eMc_true
    cMe = se3.inverse(eMc)
    return {
        "camera_in_end_effector": {
            "translation": eMc[:3, 3].tolist(),
            "quaternion_xyzw": se3.matrix_to_quaternion(eMc[:3, :3]).tolist(),
            "rpy": se3.matrix_to_rpy(eMc[:3, :3]).tolist(),
        },
        "xi_from_nominal": simulation.xi_true.tolist(),
        "tooltip_in_end_effector": simulation.tooltip_true.tolist(),
        "tooltip_in_camera": se3.transform_points(cMe, simulation.tooltip_true).tolist(),
        "outliers": simulation.outliers.tolist(),
        "end_effector_in_part": [m.tolist() for m in simulation.oMe],
        "part_in_base": {
            "translation": simulation.bMo_true[:3, 3].tolist(),
            "quaternion_xyzw": se3.matrix_to_quaternion(simulation.bMo_true[:3, :3]).tolist(),
            "rpy": se3.matrix_to_rpy(simulation.bMo_true[:3, :3]).tolist(),
        },
    }


@dataclass
class HandEyeResult:
    """What :func:`handeye` found: the fit and the files it came from."""

    fit: HandEyeFit
    data: HandEyeData
    folder: str


def handeye(folder: str | Path) -> HandEyeResult:
    """Eye-in-hand calibration from a folder of ViSP pose files (chessboard data).

    Reads ``pose_fPe_%d.yaml`` (or ``pose_rPe_%d.yaml``) with ``pose_cPo_%d.yaml``.

    Returns
    -------
    HandEyeResult
        ``fit.eMc`` the camera in the end-effector frame, ``fit.bMo`` the target in the
        robot base, ``fit.spread`` the per-pose spread.
    """
    from .estimation.handeye import MIN_POSES, calibrate_hand_eye
    from .io.visp_yaml import HandEyeFileError, read_handeye_folder

    data = read_handeye_folder(folder)
    if len(data.indices) < MIN_POSES:
        raise HandEyeFileError("too few poses", path=str(folder),
                               expected=f"at least {MIN_POSES} pose pairs", found=str(len(data.indices)))
    return HandEyeResult(calibrate_hand_eye(data.bMe, data.cMo), data, str(folder))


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


from typing import TYPE_CHECKING  # noqa: E402 - kept with the plan it serves

if TYPE_CHECKING:  # the planner is imported inside plan(): `camtip solve` does not pay for it
    from .estimation.design import Prediction


@dataclass
class Plan:
    """What :func:`plan` predicts for a set of offsets, before any measurement is taken.

    Attributes
    ----------
    prediction : camtip.estimation.design.Prediction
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
    from .estimation.design import DEFAULT_TILT_RAD, SLIDER_RANGE_M, d_optimal_design, predict
    from .errors import InputError
    from .io.files import check_output_files, refuse_overwriting_inputs
    from .io.plan_files import read_offsets, slider_values, write_operator_csv, write_plan_json
    from .simulate import CELL_LOCALIZATION_NOISE

    inputs = [setup_path] + ([offsets_path] if offsets_path is not None else [])
    refuse_overwriting_inputs([json_path, csv_path], inputs)
    check_output_files(csv_path, json_path)  # both writable before either is written
    tilt_rad = DEFAULT_TILT_RAD if tilt_rad is None else float(tilt_rad)
    setup = load_setup(setup_path)
    warnings = list(setup.warnings)
    if setup.localization_noise is None:
        setup.localization_noise = CELL_LOCALIZATION_NOISE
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


def write_report(result: CalibrationResult, directory: str | Path):
    """Write the figures (PNG) and ``report.md`` of a calibration into ``directory``.

    Returns
    -------
    camtip.report.document.ReportFiles
        The paths written.
    """
    from .report.document import write_report as write

    return write(result, directory)


