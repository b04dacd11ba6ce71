"""``camtip verify``: lines taken after calibration checked against its result."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.widget_csv import read_measurements
from .setup import load_setup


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
    from ..estimation.verify import DEFAULT_LEVEL
    from ..io.result_reader import read_result_json
    from ..validation import verify_measurements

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


def write_verification(path: str | Path, verification) -> None:
    from ..io.verify_json import write_verification_json

    write_verification_json(path, verification)


def verification_text(verification) -> str:
    from ..report.verification import format_verification

    return format_verification(verification)
