"""Robot poses per measurement, from a file beside the widget's lines (``solve --robot-poses``).

Pose ``i`` of the file is the robot's pose when measurement ``i`` (the ``i``-th line of the
widget's files, in the order given) was saved. Three forms are read:

- a plan JSON of ``camtip plan --poses N --json``: its ``joint_names`` and
  ``configurations`` (rad, m); the forward kinematics of the setup's URDF gives the poses;
- a configurations CSV (``camtip plan --poses N --out``): a header naming the joints, then
  one row of joint values per pose (rad, m), in any column order;
- an end-effector pose CSV: the header ``tx,ty,tz,qx,qy,qz,qw``, then one row per pose:
  the end effector in the robot base (m, quaternion ``x, y, z, w``), as ``camtip extract``
  writes it and as the widget's ``oMe`` tag carries it.

In the CSV forms blank lines and ``#`` comments are skipped and a trailing comma is
allowed. The configurations CSV is also written here (:func:`format_configurations_csv`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .. import se3
from ..errors import MeasurementError
from .files import atomic_write_text, comment_rows, read_text
from .plan_files import is_number
from ..model import RobotPoses
from .widget_csv import MAX_ABS_VALUE, unit_quaternion

POSE_HEADER = ("tx", "ty", "tz", "qx", "qy", "qz", "qw")
"""Header of an end-effector pose CSV."""

_FORMS = ("a plan JSON (camtip plan --poses --json), a CSV with a header of joint names, or a CSV with "
          "the header " + ",".join(POSE_HEADER))


def _number(token: str, path: str, line: int | None, what: str) -> float:
    text = token.strip()
    try:
        value = float(text)
    except ValueError as exc:
        raise MeasurementError(f"{what} is not a number", path=path, line=line, expected="a decimal number",
                               found=repr(text[:40])) from exc
    if not math.isfinite(value) or abs(value) > MAX_ABS_VALUE:
        raise MeasurementError(f"{what} is not a finite, plausible number", path=path, line=line,
                               expected=f"a finite number, |value| <= {MAX_ABS_VALUE:g}", found=repr(text[:40]))
    return value


def _pose_row(values: list[float], path: str, line: int, warnings: list[str]) -> np.ndarray:
    """``bMe`` (4, 4) of ``tx,ty,tz,qx,qy,qz,qw``, with the widget reader's quaternion checks."""
    quaternion = unit_quaternion(values[3:], "bMe", path, line, warnings)
    return se3.pose_from_translation_quaternion(np.array(values[:3]), quaternion)


def _read_csv(path: str, text: str) -> RobotPoses:
    rows: list[tuple[int, list[str]]] = []
    for number, raw in enumerate(text.replace("\r\n", "\n").replace("\r", "\n").split("\n"), start=1):
        stripped = raw.strip()
        if stripped and not stripped.startswith("#"):
            tokens = [t.strip() for t in stripped.split(",")]
            rows.append((number, tokens[:-1] if len(tokens) > 1 and tokens[-1] == "" else tokens))
    if not rows:
        raise MeasurementError("no robot pose in the file", path=path, expected=_FORMS, found="no line")
    header_line, header = rows[0]
    if any(is_number(t) or not t for t in header):
        raise MeasurementError("the file has no header", path=path, line=header_line,
                               expected="joint names, or " + ",".join(POSE_HEADER), found=",".join(header)[:60])
    if len(set(header)) != len(header):
        repeated = sorted({t for t in header if header.count(t) > 1})
        raise MeasurementError("the header names a column twice", path=path, line=header_line,
                               expected="distinct joint names", found=", ".join(repeated))
    if not rows[1:]:
        raise MeasurementError("no robot pose after the header", path=path, line=header_line,
                               expected="one row per measurement", found="the header only")
    values, lines = [], []
    for number, tokens in rows[1:]:
        if len(tokens) != len(header):
            raise MeasurementError("the row does not match the header", path=path, line=number,
                                   expected=f"{len(header)} values ({','.join(header)[:60]})",
                                   found=f"{len(tokens)} values")
        values.append([_number(t, path, number, f"column {c + 1} ({header[c]})") for c, t in enumerate(tokens)])
        lines.append(number)
    if tuple(h.lower() for h in header) == POSE_HEADER:
        warnings: list[str] = []
        bMe = np.array([_pose_row(v, path, n, warnings) for v, n in zip(values, lines)])
        return RobotPoses(path, "end_effector", bMe=bMe, lines=lines, header_line=header_line, warnings=warnings)
    if set(h.lower() for h in header) & set(POSE_HEADER):
        raise MeasurementError("the header mixes pose and joint columns", path=path, line=header_line,
                               expected=",".join(POSE_HEADER) + " exactly, or joint names only",
                               found=",".join(header)[:60])
    return RobotPoses(path, "configurations", joints=np.array(values), joint_names=list(header), lines=lines,
                      header_line=header_line)


def _json_list(document: dict, key: str, path: str) -> list:
    if key not in document:
        raise MeasurementError(f"the plan JSON has no {key!r}", path=path,
                               expected="the JSON of camtip plan --poses N --json", found="keys " +
                               ", ".join(sorted(document))[:60])
    value = document[key]
    if not isinstance(value, list) or not value:
        raise MeasurementError(f"{key!r} of the plan JSON is not a non-empty list", path=path,
                               expected="a list, one entry per pose", found=type(value).__name__)
    return value


def _read_json(path: str, text: str) -> RobotPoses:
    try:
        document = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MeasurementError(f"not valid JSON ({exc.msg})", path=path, line=exc.lineno,
                               expected="the JSON of camtip plan --poses N --json") from exc
    if not isinstance(document, dict):
        raise MeasurementError("the JSON is not an object", path=path, expected="the plan JSON",
                               found=type(document).__name__)
    names = _json_list(document, "joint_names", path)
    if not all(isinstance(n, str) and n for n in names) or len(set(names)) != len(names):
        raise MeasurementError("'joint_names' of the plan JSON are not distinct names", path=path,
                               expected="a list of distinct joint names", found=str(names)[:60])
    rows = _json_list(document, "configurations", path)
    joints = []
    for index, row in enumerate(rows):
        if (not isinstance(row, list) or len(row) != len(names)
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in row)):
            raise MeasurementError(f"configuration {index} of the plan JSON does not match 'joint_names'",
                                   path=path, expected=f"{len(names)} numbers", found=str(row)[:60])
        if not all(math.isfinite(float(v)) and abs(float(v)) <= MAX_ABS_VALUE for v in row):
            raise MeasurementError(f"configuration {index} of the plan JSON has a value that is not finite",
                                   path=path, expected="finite joint values (rad, m)", found=str(row)[:60])
        joints.append([float(v) for v in row])
    offsets = None
    if isinstance(document.get("offsets"), list) and len(document["offsets"]) == len(rows):
        try:
            offsets = np.array(document["offsets"], dtype=float).reshape(len(rows), 3)
        except (TypeError, ValueError):
            offsets = None
    return RobotPoses(path, "configurations", joints=np.array(joints, dtype=float), joint_names=list(names),
                      planned_offsets=offsets)


def read_robot_poses(path: str | Path) -> RobotPoses:
    """Read robot poses, one per measurement (the module docstring's three forms).

    Raises
    ------
    MeasurementError
        Naming the file and the line: no header, a row that does not match it, a value
        that is not a finite number, a quaternion that is not a rotation, a JSON that is
        not a plan.
    """
    path = str(path)
    text = read_text(path, MeasurementError)
    if text.lstrip().startswith("{") or path.lower().endswith(".json"):
        return _read_json(path, text)
    return _read_csv(path, text)


def format_configurations_csv(joint_names: list[str], configurations: np.ndarray, header: str = "") -> str:
    """The configurations CSV: ``#`` comment rows, the joint names, one row per pose (17 digits: lossless)."""
    lines = [f"# {row}" for row in comment_rows(header)]
    lines.append(",".join(joint_names))
    lines += [",".join(repr(float(v)) for v in row) for row in np.asarray(configurations, dtype=float)]
    return "\n".join(lines) + "\n"


def write_configurations_csv(path: str | Path, joint_names: list[str], configurations: np.ndarray,
                             header: str = "") -> None:
    """Write :func:`format_configurations_csv` atomically."""
    atomic_write_text(path, format_configurations_csv(joint_names, configurations, header))
