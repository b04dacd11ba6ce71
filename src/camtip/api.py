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
    measurements = read_measurements(measurement_paths)
    if measurements.joints is not None:  # joints,<q>... lines: bMe by forward kinematics
        from .robot.kinematics import with_robot_poses

        measurements = with_robot_poses(measurements, setup)
    return calibrate(measurements, setup)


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

    fit: "HandEyeFit"  # noqa: F821 - camtip.estimation.handeye.HandEyeFit
    data: "HandEyeData"  # noqa: F821 - camtip.io.visp_yaml.HandEyeData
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

