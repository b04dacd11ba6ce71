"""The calibration widget's measurement CSV (CONTRACT.md), read and written.

One measurement per line::

    offsets,<dx>,<dy>,<dz>,cMo,<tx>,<ty>,<tz>,<qx>,<qy>,<qz>,<qw>,

offsets in the end-effector frame (m), ``cMo`` the part pose in the camera frame
(translation m, quaternion ``x, y, z, w``). A trailing comma is optional; blank lines and
``#`` comments are skipped; CRLF and a UTF-8 byte-order mark are accepted.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import se3
from ..errors import MeasurementError
from ..model import Measurements
from .files import atomic_write_text, read_text

QUATERNION_WARN_TOLERANCE = 1e-4
"""A quaternion whose norm differs from 1 by more than this is normalised with a warning."""
QUATERNION_ERROR_TOLERANCE = 1e-2
"""Beyond this the quaternion is refused: it is not a rotation that was merely rounded."""
OFFSET_RANGE_M = 0.1
"""The widget's sliders span +-0.1 m; beyond it the value is probably in millimetres."""
POSE_RANGE_M = 5.0
"""A part further from the camera than this is probably a unit slip."""

_FIELDS = "offsets,<dx>,<dy>,<dz>,cMo,<tx>,<ty>,<tz>,<qx>,<qy>,<qz>,<qw>,"


def _numbers(tokens: list[str], start: int, count: int, what: str, path: str, line: int) -> list[float]:
    values = []
    for position in range(start, start + count):
        if position >= len(tokens):
            raise MeasurementError(f"the line ends early", path=path, line=line,
                                   expected=f"{count} numbers for {what} ({_FIELDS})",
                                   found=f"{len(tokens)} fields")
        text = tokens[position].strip()
        try:
            value = float(text)
        except ValueError:
            raise MeasurementError(f"field {position + 1} ({what}) is not a number", path=path, line=line,
                                   expected="a decimal number", found=repr(text[:40])) from None
        if not math.isfinite(value):
            raise MeasurementError(f"field {position + 1} ({what}) is not finite", path=path, line=line,
                                   expected="a finite number", found=repr(text[:40]))
        values.append(value)
    return values


def _expect_tag(tokens: list[str], position: int, tag: str, path: str, line: int) -> None:
    found = tokens[position].strip() if position < len(tokens) else "the end of the line"
    if found != tag:
        raise MeasurementError(f"field {position + 1} should be the tag {tag!r}", path=path, line=line,
                               expected=_FIELDS, found=repr(found[:40]))


def parse_line(text: str, path: str, line: int, warnings: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """One measurement line -> (offset (3,), cMo (4, 4)); raises MeasurementError."""
    tokens = text.split(",")
    if tokens and tokens[-1].strip() == "":
        tokens = tokens[:-1]
    _expect_tag(tokens, 0, "offsets", path, line)
    offset = np.array(_numbers(tokens, 1, 3, "offsets", path, line))
    _expect_tag(tokens, 4, "cMo", path, line)
    pose = _numbers(tokens, 5, 7, "cMo", path, line)
    if len(tokens) > 12:
        raise MeasurementError("unexpected fields after the cMo quaternion", path=path, line=line,
                               expected=f"12 fields ({_FIELDS})", found=f"{len(tokens)} fields")
    quaternion = np.array(pose[3:])
    norm = float(np.linalg.norm(quaternion))
    if abs(norm - 1.0) > QUATERNION_ERROR_TOLERANCE:
        raise MeasurementError("the cMo quaternion is not a rotation", path=path, line=line,
                               expected=f"a unit quaternion (|q| within {QUATERNION_ERROR_TOLERANCE} of 1)",
                               found=f"|q| = {norm:.6g}")
    if abs(norm - 1.0) > QUATERNION_WARN_TOLERANCE:
        warnings.append(f"{path}, line {line}: cMo quaternion of norm {norm:.6f} normalised")
    if np.max(np.abs(offset)) > OFFSET_RANGE_M:
        warnings.append(f"{path}, line {line}: offset {offset.tolist()} outside the widget's +-0.1 m: "
                        "millimetres instead of metres?")
    if np.linalg.norm(pose[:3]) > POSE_RANGE_M:
        warnings.append(f"{path}, line {line}: part {np.linalg.norm(pose[:3]):.1f} m from the camera: "
                        "millimetres instead of metres?")
    return offset, se3.pose_from_translation_quaternion(np.array(pose[:3]), quaternion)


def read_measurements(paths: list[str | Path] | str | Path) -> Measurements:
    """Read one or several widget CSV files, measurements numbered from 0 in the order read.

    Parameters
    ----------
    paths : path or list of paths

    Returns
    -------
    Measurements
        Offsets (N, 3) in the end-effector frame (m) and part poses ``cMo`` (N, 4, 4).

    Raises
    ------
    MeasurementError
        Naming the file, the line, what was expected and what was found.
    """
    if isinstance(paths, (str, Path)):
        paths = [paths]
    offsets, poses, sources, warnings = [], [], [], []
    for path in paths:
        path = str(path)
        read_before = len(offsets)
        for number, raw in enumerate(read_text(path, MeasurementError).splitlines(), start=1):
            text = raw.strip()
            if not text or text.startswith("#"):
                continue
            offset, pose = parse_line(text, path, number, warnings)
            offsets.append(offset)
            poses.append(pose)
            sources.append((path, number))
        if len(offsets) == read_before:
            raise MeasurementError("no measurement in the file", path=path,
                                   expected=f"lines like {_FIELDS}", found="none")
    return Measurements(np.array(offsets).reshape(-1, 3), np.array(poses).reshape(-1, 4, 4),
                        sources, warnings)


def format_line(offset: np.ndarray, cMo: np.ndarray) -> str:
    """The widget's line for one measurement (17 significant digits: lossless)."""
    quaternion = se3.matrix_to_quaternion(cMo[:3, :3])
    numbers = lambda values: ",".join(repr(float(v)) for v in values)  # noqa: E731
    return f"offsets,{numbers(np.round(offset, 12))},cMo,{numbers(cMo[:3, 3])},{numbers(quaternion)},"


def write_measurements(path: str | Path, measurements: Measurements, *, header: str | None = None) -> None:
    """Write measurements in the widget's format, atomically (temporary file renamed)."""
    lines = [f"# {row}" for row in header.splitlines()] if header else []
    lines += [format_line(o, m) for o, m in zip(measurements.offsets, measurements.cMo)]
    atomic_write_text(path, "\n".join(lines) + "\n")
