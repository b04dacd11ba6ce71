"""``camtip plan``: the widget offsets that determine the calibration best (D-optimal design)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .outputs import check_outputs
from .setup import load_setup

if TYPE_CHECKING:
    from ..model import Setup
    from ..planning.offsets import Prediction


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
    from ..planning.offsets import DEFAULT_TILT_RAD, SLIDER_RANGE_M, d_optimal_design, predict
    from ..errors import InputError
    from ..io.plan_files import read_offsets, slider_values, write_operator_csv, write_plan_json
    from ..model import DEFAULT_LOCALIZATION_NOISE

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


def plan_text(result) -> str:
    from ..report.plan import format_plan

    return format_plan(result)
