"""File-level library calls, one per command: what the CLI does, callable from Python."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import se3
from .calibrate import CalibrationResult, calibrate
from .errors import SetupError
from .io.files import atomic_write_text
from .io.setup_yaml import read_setup, write_setup
from .io.widget_csv import read_measurements, write_measurements
from .model import Setup


def load_setup(setup_path: str | Path) -> Setup:
    """Read a setup YAML; nominal values missing from it must come from its robot model."""
    setup = read_setup(setup_path)
    if setup.robot_model is not None:
        raise SetupError("robot_model is not supported by this version of camtip", path=str(setup_path),
                         expected="hole_in_part, tooltip_nominal and camera_nominal given explicitly")
    return setup


def solve(measurement_paths: list[str | Path], setup_path: str | Path) -> CalibrationResult:
    """Read the widget's CSV files and a setup YAML, and calibrate.

    Returns
    -------
    CalibrationResult
        ``eMc`` is the pose of the camera in the end-effector frame (m), covariance of ``xi``
        in ``eMc_true = eMc @ exp(xi)``.
    """
    setup = load_setup(setup_path)
    return calibrate(read_measurements(measurement_paths), setup)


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
    }


def simulate_to_directory(out: str | Path, *, seed: int = 0, scenario=None, setup: Setup | None = None) -> SimulatedFiles:
    """Simulate a calibration (UR10e cell of FACTS.md by default) and write its files.

    Writes ``measurements.csv`` (the widget's format), ``setup.yaml`` and ``truth.json``
    into ``out`` (created if needed), each atomically.
    """
    from .simulate import Scenario, simulate

    scenario = scenario if scenario is not None else Scenario()
    simulation = simulate(scenario, np.random.default_rng(seed), setup)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = SimulatedFiles(out / "measurements.csv", out / "setup.yaml", out / "truth.json")
    header = (f"camtip simulate --seed {seed}: {scenario.measurements} measurements, "
              f"layout {scenario.layout}, spread +-{scenario.offset_spread_m} m, "
              f"{scenario.gross_errors} gross errors")
    write_measurements(files.measurements, simulation.measurements, header=header)
    write_setup(files.setup, simulation.setup, header=header)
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
        Setup YAML; without ``localization_noise`` the cell's noise of FACTS.md is assumed.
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
        For a bad setup or offsets file, a bad ``measurements``, or an output that names an input.
    """
    from .estimation.design import DEFAULT_TILT_RAD, SLIDER_RANGE_M, d_optimal_design, predict
    from .errors import InputError
    from .io.files import refuse_overwriting_inputs
    from .io.plan_files import read_offsets, slider_values, write_operator_csv, write_plan_json
    from .simulate import CELL_LOCALIZATION_NOISE

    inputs = [setup_path] + ([offsets_path] if offsets_path is not None else [])
    refuse_overwriting_inputs([json_path, csv_path], inputs)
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
