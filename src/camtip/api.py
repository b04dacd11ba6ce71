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
    result = calibrate(read_measurements(measurement_paths), setup)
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
