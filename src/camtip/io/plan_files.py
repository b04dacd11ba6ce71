"""Files of ``camtip plan``: the offsets to predict for, the operator's CSV, the plan JSON.

Offsets file (``--offsets``), end-effector frame, one measurement per line; blank lines
and ``#`` comments are skipped. Three forms are accepted:

- the widget's measurement CSV (lines starting with ``offsets,``): the three numbers after
  ``offsets`` are the offsets in metres, the rest of the line is ignored;
- a header naming the columns, then rows: ``x_mm,y_mm,z_mm`` (or ``dx_mm``...) in
  millimetres, ``x_m,y_m,z_m`` / ``dx,dy,dz`` / ``x,y,z`` in metres; other columns (such as
  ``measurement``) are ignored. The CSV that ``camtip plan --csv`` writes is of this form;
- rows of exactly three numbers ``dx,dy,dz``, metres.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import MeasurementError
from .files import atomic_write_text, read_text

SLIDER_RANGE_M = 0.1
UNIT_SLIP_M = 1.0
"""An offset beyond this many metres is a unit slip (millimetres read as metres)."""

_FORMS = "rows dx,dy,dz (m), a header x_mm,y_mm,z_mm, or the widget's 'offsets,...' lines"


def _float(token: str, path: str, line: int) -> float:
    try:
        value = float(token)
    except ValueError as exc:
        raise MeasurementError("not a number", path=path, line=line, expected="a number",
                               found=repr(token)) from exc
    if not np.isfinite(value):
        raise MeasurementError("not a finite number", path=path, line=line, expected="a finite number",
                               found=repr(token))
    return value


def is_number(token: str) -> bool:
    """True when ``float`` reads the token."""
    try:
        float(token)
    except ValueError:
        return False
    return True


def _header_columns(tokens: list[str], path: str, line: int) -> tuple[list[int], float]:
    """Column indices of x, y, z and the scale to metres, from a header row."""
    names = [t.strip().lower() for t in tokens]
    for suffix, scale in (("_mm", 1e-3), ("_m", 1.0), ("", 1.0)):
        for prefix in ("d", ""):
            wanted = [f"{prefix}{axis}{suffix}" for axis in "xyz"]
            if all(w in names for w in wanted):
                return [names.index(w) for w in wanted], scale
    raise MeasurementError("the header names no offset columns", path=path, line=line,
                           expected="x_mm,y_mm,z_mm or dx,dy,dz", found=",".join(tokens))


def read_offsets(path: str | Path) -> tuple[np.ndarray, list[str]]:
    """Read planned offsets (N, 3), end-effector frame, m, and the warnings of the reader.

    Raises
    ------
    MeasurementError
        Naming the file and the line, for a file with no offset, a bad number, a row of
        the wrong length or a unit slip.
    """
    path = str(path)
    rows: list[list[float]] = []
    lines: list[int] = []
    columns, scale = None, 1.0
    for number, raw in enumerate(read_text(path, MeasurementError).splitlines(), start=1):
        text = raw.strip()
        if not text or text.startswith("#"):
            continue
        tokens = [t.strip() for t in text.rstrip(",").split(",")]
        if tokens[0].lower() == "offsets":
            if len(tokens) < 4:
                raise MeasurementError("the line ends early", path=path, line=number,
                                       expected="offsets,<dx>,<dy>,<dz>,...", found=text)
            rows.append([_float(t, path, number) for t in tokens[1:4]])
        elif columns is None and not rows and not all(is_number(t) for t in tokens):
            columns, scale = _header_columns(tokens, path, number)
            continue
        elif columns is not None:
            if len(tokens) <= max(columns):
                raise MeasurementError("the row is shorter than the header", path=path, line=number,
                                       expected=f"at least {max(columns) + 1} values", found=str(len(tokens)))
            rows.append([scale * _float(tokens[c], path, number) for c in columns])
        else:
            if len(tokens) != 3:
                raise MeasurementError("expected three offsets", path=path, line=number,
                                       expected="dx,dy,dz in metres", found=f"{len(tokens)} values")
            rows.append([_float(t, path, number) for t in tokens])
        lines.append(number)
    if not rows:
        raise MeasurementError("no offset in the file", path=path, expected=_FORMS, found="none")
    offsets = np.array(rows)
    warnings = []
    for row, number in zip(offsets, lines):
        if np.max(np.abs(row)) > UNIT_SLIP_M:
            raise MeasurementError("offset beyond 1 m: millimetres read as metres?", path=path, line=number,
                                   expected="metres, or a header x_mm,y_mm,z_mm",
                                   found=", ".join(f"{v:g}" for v in row))
        if np.max(np.abs(row)) > SLIDER_RANGE_M + 1e-9:
            warnings.append(f"{path}, line {number}: offset beyond the sliders' +-0.1 m")
    return offsets, warnings


def format_operator_csv(offsets: np.ndarray, step_m: float, header: str = "") -> str:
    """The operator's CSV: one row per measurement, the slider values in mm (rounded to the step)."""
    lines = [f"# {row}" for row in header.splitlines()] if header else []
    lines.append("measurement,x_mm,y_mm,z_mm")
    rounded = slider_values(offsets, step_m)
    for index, row in enumerate(rounded, start=1):
        lines.append(f"{index}," + ",".join(f"{1e3 * v:.6g}" for v in row))
    return "\n".join(lines) + "\n"


def slider_values(offsets: np.ndarray, step_m: float) -> np.ndarray:
    """Offsets rounded to the slider step (m); ``-0.0`` cleaned to ``0.0``."""
    offsets = np.asarray(offsets, dtype=float)
    rounded = np.round(offsets / step_m) * step_m if step_m > 0 else offsets.copy()
    return np.round(rounded, 12) + 0.0


def write_operator_csv(path: str | Path, offsets: np.ndarray, step_m: float, header: str = "") -> None:
    """Write :func:`format_operator_csv` atomically."""
    atomic_write_text(path, format_operator_csv(offsets, step_m, header))


def plan_to_dict(plan) -> dict:
    """The plan JSON: offsets (m), predicted per-axis std (end-effector frame), undetermined directions."""
    prediction = plan.prediction
    return {
        "offsets": prediction.offsets.tolist(),
        "predicted_std": {
            "camera_rotation_rad": prediction.camera_rotation_std_rad.tolist(),
            "camera_translation_m": prediction.camera_translation_std_m.tolist(),
            "tooltip_m": prediction.tooltip_std_m.tolist(),
        },
        "unobservable": [{"kind": d.kind, "twist": d.twist.tolist(), "description": d.description,
                          "information_ratio": d.information_ratio} for d in prediction.unobservable],
        "frame": "end effector (per-axis standard deviations); offsets in metres",
        "source": plan.source,
        "prior_std": {"camera_rotation_rad": plan.setup.prior_std_rotation_rad,
                      "camera_translation_m": plan.setup.prior_std_translation_m},
        "covariance_xi": prediction.covariance.tolist(),
        "log_det_information": prediction.log_det,
        "tilt_rad": plan.tilt_rad,
        "warnings": list(plan.warnings),
    }


def write_plan_json(path: str | Path, plan) -> None:
    """Write :func:`plan_to_dict` atomically."""
    atomic_write_text(path, json.dumps(plan_to_dict(plan), indent=2) + "\n")
