"""The calibration widget's measurement CSV (docs/formats.md), read and written.

One measurement per line::

    offsets,<dx>,<dy>,<dz>,cMo,<tx>,<ty>,<tz>,<qx>,<qy>,<qz>,<qw>,

offsets in the end-effector frame (m), ``cMo`` the part pose in the camera frame
(translation m, quaternion ``x, y, z, w``). A trailing comma is optional; blank lines and
``#`` comments are skipped; CRLF and a UTF-8 byte-order mark are accepted.

Optionally the robot's pose when the measurement was taken follows the ``cMo`` fields,
in one of two forms::

    ...,cMo,<7 numbers>,oMe,<tx>,<ty>,<tz>,<qx>,<qy>,<qz>,<qw>,
    ...,cMo,<7 numbers>,joints,<q1>,...,<qn>,

``oMe`` is the end-effector pose in the robot base as tf gave it. Its ``o`` is the
robot's *origin* (base), not the part: inside camtip it is called ``bMe``. ``joints`` are
the joint positions (rad, or m for a prismatic joint) of the setup's robot model. All the
measurements of one solve must carry the same kind (none, ``oMe`` or ``joints``).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from .. import se3
from ..errors import MeasurementError
from ..model import Measurements
from .files import atomic_write_text, comment_rows, read_text

QUATERNION_WARN_TOLERANCE = 1e-4
"""A quaternion whose norm differs from 1 by more than this is normalised with a warning."""
QUATERNION_ERROR_TOLERANCE = 1e-2
"""Beyond this the quaternion is refused: it is not a rotation that was merely rounded."""
OFFSET_RANGE_M = 0.1
"""The widget's sliders span +-0.1 m; beyond it the value is probably in millimetres."""
POSE_RANGE_M = 5.0
"""A part further from the camera than this is probably a unit slip."""
MAX_ABS_VALUE = 1e6
"""No field may exceed this in magnitude: 1000 km is not a distance slip, it is garbage."""

_NUMBER = r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
_NUMBER_RE = re.compile(_NUMBER, re.ASCII)
"""A plain decimal number: no underscores, no non-ASCII digits, no hexadecimal, no NaN words."""
_NOT_FINITE_RE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.ASCII | re.IGNORECASE)
"""What ``float`` reads as NaN or infinity: refused as "not finite" rather than "not a number"."""
_PLAIN_LINE_RE = re.compile(f"offsets,{_NUMBER},{_NUMBER},{_NUMBER},cMo," + ",".join([_NUMBER] * 7) + ",?",
                            re.ASCII)
"""The widget's own line exactly (no spaces): such lines take the vectorised fast path."""

_FIELDS = "offsets,<dx>,<dy>,<dz>,cMo,<tx>,<ty>,<tz>,<qx>,<qy>,<qz>,<qw>,"
_ROBOT_FIELDS = "oMe,<tx>,<ty>,<tz>,<qx>,<qy>,<qz>,<qw>, or joints,<q1>,...,<qn>,"


def _numbers(tokens: list[str], start: int, count: int, what: str, path: str, line: int) -> list[float]:
    values = []
    for position in range(start, start + count):
        if position >= len(tokens):
            raise MeasurementError("the line ends early", path=path, line=line,
                                   expected=f"{count} numbers for {what} ({_FIELDS})",
                                   found=f"{len(tokens)} fields")
        text = tokens[position].strip()
        if _NUMBER_RE.fullmatch(text) is None and _NOT_FINITE_RE.fullmatch(text) is None:
            raise MeasurementError(f"field {position + 1} ({what}) is not a number", path=path, line=line,
                                   expected="a decimal number", found=repr(text[:40]))
        value = float(text)
        if not math.isfinite(value):
            raise MeasurementError(f"field {position + 1} ({what}) is not finite", path=path, line=line,
                                   expected="a finite number", found=repr(text[:40]))
        if abs(value) > MAX_ABS_VALUE:
            raise MeasurementError(f"field {position + 1} ({what}) is out of any plausible range", path=path,
                                   line=line, expected=f"|value| <= {MAX_ABS_VALUE:g} (metres)",
                                   found=repr(text[:40]))
        values.append(value)
    return values


def _expect_tag(tokens: list[str], position: int, tag: str, path: str, line: int) -> None:
    found = tokens[position].strip() if position < len(tokens) else "the end of the line"
    if found != tag:
        raise MeasurementError(f"field {position + 1} should be the tag {tag!r}", path=path, line=line,
                               expected=_FIELDS, found=repr(found[:40]))


def unit_quaternion(values: list[float], what: str, path: str, line: int, warnings: list[str]) -> np.ndarray:
    """``[x, y, z, w]`` checked: refused beyond 1e-2 of unit norm, a warning beyond 1e-4 (normalised later)."""
    quaternion = np.array(values)
    norm = float(np.linalg.norm(quaternion))
    if abs(norm - 1.0) > QUATERNION_ERROR_TOLERANCE:
        raise MeasurementError(f"the {what} quaternion is not a rotation", path=path, line=line,
                               expected=f"a unit quaternion (|q| within {QUATERNION_ERROR_TOLERANCE} of 1)",
                               found=f"|q| = {norm:.6g}")
    if abs(norm - 1.0) > QUATERNION_WARN_TOLERANCE:
        warnings.append(f"{path}, line {line}: {what} quaternion of norm {norm:.6f} normalised")
    return quaternion


def _robot_pose(tokens: list[str], path: str, line: int, warnings: list[str]):
    """The optional robot tag from field 13 on: None, ("oMe", bMe (4, 4)) or ("joints", (n,))."""
    if len(tokens) == 12:
        return None
    tag = tokens[12].strip()
    if tag == "oMe":
        values = _numbers(tokens, 13, 7, "oMe", path, line)
        if len(tokens) > 20:
            raise MeasurementError("unexpected fields after the oMe quaternion", path=path, line=line,
                                   expected=f"20 fields ({_FIELDS}{_ROBOT_FIELDS.split(' or ')[0]})",
                                   found=f"{len(tokens)} fields")
        quaternion = unit_quaternion(values[3:], "oMe", path, line, warnings)
        return "oMe", se3.pose_from_translation_quaternion(np.array(values[:3]), quaternion)
    if tag == "joints":
        if len(tokens) == 13:
            raise MeasurementError("the joints tag has no value", path=path, line=line,
                                   expected="joints,<q1>,...,<qn>,", found="none")
        return "joints", np.array(_numbers(tokens, 13, len(tokens) - 13, "joints", path, line))
    raise MeasurementError("unexpected fields after the cMo quaternion", path=path, line=line,
                           expected=f"12 fields ({_FIELDS}), optionally followed by {_ROBOT_FIELDS}",
                           found=repr(tag[:40]))


def parse_line_tagged(text: str, path: str, line: int, warnings: list[str]):
    """One measurement line -> (offset (3,), cMo (4, 4), robot); raises MeasurementError.

    ``robot`` is None, ``("oMe", bMe)`` with ``bMe`` (4, 4) the end-effector pose in the
    robot base, or ``("joints", q)`` with ``q`` (n,).
    """
    tokens = text.split(",")
    if tokens and tokens[-1].strip() == "":
        tokens = tokens[:-1]
    _expect_tag(tokens, 0, "offsets", path, line)
    offset = np.array(_numbers(tokens, 1, 3, "offsets", path, line))
    _expect_tag(tokens, 4, "cMo", path, line)
    pose = _numbers(tokens, 5, 7, "cMo", path, line)
    quaternion = unit_quaternion(pose[3:], "cMo", path, line, warnings)
    robot = _robot_pose(tokens, path, line, warnings)
    if np.max(np.abs(offset)) > OFFSET_RANGE_M:
        warnings.append(f"{path}, line {line}: offset {offset.tolist()} outside the widget's +-0.1 m: "
                        "millimetres instead of metres?")
    if np.linalg.norm(pose[:3]) > POSE_RANGE_M:
        warnings.append(f"{path}, line {line}: part {np.linalg.norm(pose[:3]):.1f} m from the camera: "
                        "millimetres instead of metres?")
    return offset, se3.pose_from_translation_quaternion(np.array(pose[:3]), quaternion), robot


def _check_same_robot_kind(kind, first_kind, first_source, path, number):
    """Refuse a solve whose lines differ in their robot tag (none, oMe, joints, joint count)."""
    if kind == first_kind:
        return
    describe = lambda k: "no robot pose" if k is None else (  # noqa: E731
        "an oMe robot pose" if k == "oMe" else f"{k[1]} joint values")
    raise MeasurementError(
        "measurements with and without the same robot data cannot be mixed in one solve", path=path,
        line=number, expected=f"{describe(first_kind)} like the first measurement ({first_source[0]}, "
                              f"line {first_source[1]})", found=describe(kind))


def read_measurements(paths: list[str | Path] | str | Path) -> Measurements:
    """Read one or several widget CSV files, measurements numbered from 0 in the order read.

    Parameters
    ----------
    paths : path or list of paths

    Returns
    -------
    Measurements
        Offsets (N, 3) in the end-effector frame (m) and part poses ``cMo`` (N, 4, 4);
        ``bMe`` (N, 4, 4) when the lines carry ``oMe`` (the end effector in the robot
        base), ``joints`` when they carry ``joints``.

    Raises
    ------
    MeasurementError
        Naming the file, the line, what was expected and what was found; also when the
        lines of one solve differ in their robot data (the first line that differs).
    """
    if isinstance(paths, (str, Path)):
        paths = [paths]
    offsets, poses, sources, warnings, robots = [], [], [], [], []
    first_kind = None
    for path in paths:
        file_offsets, file_poses, file_sources, file_robots = _read_file(str(path), warnings)
        offsets.append(file_offsets)
        poses.append(file_poses)
        sources += file_sources
        robots += file_robots
    kinds = [None if r is None else (r[0] if r[0] == "oMe" else ("joints", len(r[1]))) for r in robots]
    first_kind = kinds[0]
    for kind, (path, number) in zip(kinds, sources):
        _check_same_robot_kind(kind, first_kind, sources[0], path, number)
    values = [r[1] for r in robots] if first_kind is not None else []
    return Measurements(np.concatenate(offsets).reshape(-1, 3), np.concatenate(poses).reshape(-1, 4, 4),
                        sources, grouped_warnings(warnings),
                        bMe=np.array(values) if first_kind == "oMe" else None,
                        joints=values if isinstance(first_kind, tuple) else None)


def _read_file(path: str, warnings: list[str]) -> tuple[np.ndarray, np.ndarray, list[tuple[str, int]], list]:
    """Offsets (n, 3), poses (n, 4, 4), sources and robot tags (see :func:`parse_line_tagged`) of one file.

    Lines written exactly as the widget writes them are parsed together with numpy; every
    other line (robot tags included), and every line that a vectorised check flags (not finite,
    out of range, a quaternion off unit length, a suspicious unit), goes through
    :func:`parse_line_tagged`, in
    file order, so that errors and warnings are exactly those of the line-by-line reader.
    """
    # Lines end at LF, CRLF or a lone CR, as editors count them (str.splitlines would also
    # split at \x0b, \x1c, U+2028, ... and shift the line numbers of the messages).
    text = read_text(path, MeasurementError)
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    lines = [raw.strip() for raw in text.split("\n")]
    numbers = [n for n, line in enumerate(lines, start=1) if line and line[0] != "#"]
    if not numbers:
        raise MeasurementError("no measurement in the file", path=path, line=1,
                               expected=f"lines like {_FIELDS}",
                               found="an empty file" if not any(lines) else "only blank and comment lines")
    plain = np.array([_PLAIN_LINE_RE.fullmatch(lines[n - 1]) is not None for n in numbers], dtype=bool)
    count = len(numbers)
    offsets, poses = np.zeros((count, 3)), np.zeros((count, 4, 4))
    slow = ~plain
    if plain.any():
        fast = np.flatnonzero(plain)
        values = _plain_values([lines[numbers[i] - 1] for i in fast])
        flagged = _flag(values)
        good = fast[~flagged]
        offsets[good] = values[~flagged, :3]
        poses[good] = se3.pose_from_translation_quaternion(values[~flagged, 3:6], values[~flagged, 6:])
        slow[fast[flagged]] = True
    robots: list = [None] * count
    for index in np.flatnonzero(slow):
        offsets[index], poses[index], robots[index] = parse_line_tagged(
            lines[numbers[index] - 1], path, numbers[index], warnings)
    return offsets, poses, [(path, n) for n in numbers], robots


def _plain_values(lines: list[str]) -> np.ndarray:
    """The 10 numbers (offset, translation, quaternion) of lines that match the widget's form."""
    text = "\n".join(lines).replace("offsets,", "").replace(",cMo,", ",").replace(",\n", "\n")
    text = text.replace("\n", ",").rstrip(",")
    values = np.fromstring(text, sep=",")  # C parser, correctly rounded like float()
    if values.size != 10 * len(lines):  # cannot happen for lines the regex accepted; be safe
        values = np.array([float(token) for token in text.split(",")])
    return values.reshape(len(lines), 10)


def _flag(values: np.ndarray) -> np.ndarray:
    """Rows (n,) that need the line-by-line reader: an error or a warning may be due.

    The thresholds are tightened by a margin so that rounding never lets through a row
    that :func:`parse_line_tagged` would refuse or warn about; a row flagged needlessly only
    costs the slow path.
    """
    margin = 0.99
    with np.errstate(invalid="ignore", over="ignore"):
        norms = np.sqrt(np.sum(values[:, 6:] ** 2, axis=1))
        return (~np.all(np.isfinite(values), axis=1)
                | ~np.all(np.abs(values) <= margin * MAX_ABS_VALUE, axis=1)
                | ~(np.abs(norms - 1.0) <= margin * QUATERNION_WARN_TOLERANCE)
                | ~(np.max(np.abs(values[:, :3]), axis=1) <= margin * OFFSET_RANGE_M)
                | ~(np.sqrt(np.sum(values[:, 3:6] ** 2, axis=1)) <= margin * POSE_RANGE_M))


WARNINGS_PER_KIND = 3
"""Line warnings of one kind beyond this many are counted in one line, not repeated."""

_WARNING_KINDS = ("quaternion of norm", "outside the widget's", "m from the camera")


def grouped_warnings(warnings: list[str]) -> list[str]:
    """The first few line warnings of each kind, then one line counting the rest of that kind.

    A file written in millimetres warns on every line; 1e5 copies of it help nobody.
    """
    kept, extra = [], {}
    for warning in warnings:
        kind = next((k for k in _WARNING_KINDS if k in warning), warning)
        extra[kind] = extra.get(kind, 0) + 1
        if extra[kind] <= WARNINGS_PER_KIND:
            kept.append(warning)
    for kind, count in extra.items():
        if count > WARNINGS_PER_KIND:
            kept.append(f"... and {count - WARNINGS_PER_KIND} more lines with the same warning ({kind!r})")
    return kept


def format_line(offset: np.ndarray, cMo: np.ndarray, *, bMe: np.ndarray | None = None,
                joints: np.ndarray | None = None) -> str:
    """The widget's line for one measurement (17 significant digits: lossless).

    ``bMe`` (the end effector in the robot base) is written under the tag ``oMe``;
    ``joints`` under ``joints``.
    """
    quaternion = se3.matrix_to_quaternion(cMo[:3, :3])
    numbers = lambda values: ",".join(repr(float(v)) for v in values)  # noqa: E731
    text = f"offsets,{numbers(np.round(offset, 12))},cMo,{numbers(cMo[:3, 3])},{numbers(quaternion)},"
    if bMe is not None:
        text += f"oMe,{numbers(bMe[:3, 3])},{numbers(se3.matrix_to_quaternion(bMe[:3, :3]))},"
    if joints is not None:
        text += f"joints,{numbers(joints)},"
    return text


def write_measurements(path: str | Path, measurements: Measurements, *, header: str | None = None) -> None:
    """Write measurements in the widget's format, atomically (temporary file renamed)."""
    lines = [f"# {row}" for row in comment_rows(header)]
    for i, (offset, cMo) in enumerate(zip(measurements.offsets, measurements.cMo)):
        lines.append(format_line(offset, cMo, bMe=None if measurements.bMe is None else measurements.bMe[i],
                                 joints=None if measurements.joints is None else measurements.joints[i]))
    atomic_write_text(path, "\n".join(lines) + "\n")
