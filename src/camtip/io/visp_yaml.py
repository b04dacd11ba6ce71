"""ViSP's hand-eye pose files, read and written.

ViSP's hand-eye tutorials save one ``vpPoseVector`` per file with ``vpArray2D::saveYAML``:
a 6x1 vector, translation (m) then theta-u (the rotation vector: axis times angle, rad)::

    rows: 6
    cols: 1
    data:
      - [0.1]
      - [-0.2]
      - [0.5]
      - [0.01]
      - [2.9]
      - [-0.03]

optionally after header lines. Files come in pairs per pose index ``k``:
``pose_fPe_k.yaml`` (or ``pose_rPe_k.yaml``): the end effector in the robot's base
(``f`` fixed frame, ``r`` reference; camtip's ``bMe``), and ``pose_cPo_k.yaml``: the
target (chessboard, ``o``) in the camera frame (``cMo``); the folder of them is read by
:mod:`camtip.io.handeye_folder`.

The reader is tolerant: ``data`` may be nested (``- [x]``) or flat (``[x, ...]``), 6x1 or
1x6; an OpenCV-style ``%YAML:1.0`` directive and ``!!opencv-matrix`` tag are accepted; a
bare list of six numbers is accepted too.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .. import se3
from ..errors import InputError
from . import safe_yaml
from .files import atomic_write_text, read_text
from .setup_yaml import MAX_ABS_VALUE


class HandEyeFileError(InputError):
    """A ViSP hand-eye pose file or folder cannot be used."""


_NUMBER = r"[-+]?(?:(?:0|[1-9][0-9]*)(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"  # no leading 0: YAML 1.1 octal
_CANONICAL = re.compile(r"(?:[ \t]*#[^\n]*\n)*rows: 6\ncols: 1\ndata:\n" + "".join(
    rf"[ \t]*-[ \t]*\[[ \t]*({_NUMBER})[ \t]*\][ \t]*\n" for _ in range(6)) + r"\s*\Z")
"""A pose file exactly as :func:`write_pose_vector` (and ViSP) writes it: header comments, then the 6x1 matrix of
plain numbers; its numbers read by ``float`` are those YAML (:mod:`camtip.io.safe_yaml`) reads. Anything else
goes through the YAML loader."""


def _flatten(value) -> list:
    if isinstance(value, list):
        return [x for item in value for x in _flatten(item)]
    return [value]


def _find_data(document):
    """The ``data`` list of a ViSP/OpenCV matrix mapping, or a bare list, or None."""
    if isinstance(document, list):
        return document, None, None
    if isinstance(document, dict):
        if "data" in document:
            return document["data"], document.get("rows"), document.get("cols")
        for value in document.values():  # OpenCV: name: !!opencv-matrix {rows, cols, data}
            if isinstance(value, dict) and "data" in value:
                return value["data"], value.get("rows"), value.get("cols")
    return None, None, None


def read_pose_vector(path: str | Path) -> np.ndarray:
    """Read one ViSP ``vpPoseVector`` YAML file as a pose (4, 4).

    Returns
    -------
    ndarray, shape (4, 4)
        ``make_pose(exp(theta_u), t)``: the pose the vector describes (m, rad).

    Raises
    ------
    HandEyeFileError
        Naming the file, what was expected and what was found.
    """
    return poses_of_vectors(read_pose_values(path))


def poses_of_vectors(vectors: np.ndarray) -> np.ndarray:
    """The poses (..., 4, 4) of ViSP pose vectors (..., 6): translation (m), then theta-u (rad)."""
    return se3.make_pose(se3.exp_so3(vectors[..., 3:]), vectors[..., :3])


def read_pose_values(path: str | Path) -> np.ndarray:
    """The 6 numbers (translation, theta-u) of one ViSP ``vpPoseVector`` YAML file, checked finite and plausible.

    Raises
    ------
    HandEyeFileError
        Naming the file, what was expected and what was found.
    """
    path = str(path)
    text = read_text(path, HandEyeFileError)
    canonical = _CANONICAL.match(text)
    if canonical:  # what ViSP and camtip write: read without the YAML machinery (thousands of files)
        return _checked_vector([float(v) for v in canonical.groups()], path)
    document = safe_yaml.parse_opencv(text, path, HandEyeFileError,
                                      expected="a ViSP pose vector (rows: 6, cols: 1, data: [...])")
    data, rows, cols = _find_data(document)
    expected = "a ViSP pose vector: rows: 6, cols: 1, data: [tx, ty, tz, tux, tuy, tuz]"
    if data is None:
        raise HandEyeFileError("no pose vector in the file", path=path, expected=expected,
                               found=type(document).__name__)
    if rows is not None and cols is not None and sorted((rows, cols)) != [1, 6]:
        raise HandEyeFileError("the pose vector has the wrong size", path=path, expected=expected,
                               found=f"rows: {rows}, cols: {cols}")
    values = _flatten(data)
    if len(values) != 6 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        raise HandEyeFileError("the pose vector has the wrong size or type", path=path, expected=expected,
                               found=repr(values)[:80])
    return _checked_vector(values, path)


def _checked_vector(values: list, path: str) -> np.ndarray:
    """The 6-vector (translation, theta-u), refused when not finite or beyond any plausible range."""
    vector = np.array(values, dtype=float)
    if not np.all(np.isfinite(vector)):
        raise HandEyeFileError("the pose vector is not finite", path=path, expected="finite numbers",
                               found=repr(values)[:80])
    if np.any(np.abs(vector) > MAX_ABS_VALUE):
        raise HandEyeFileError("the pose vector is out of any plausible range", path=path,
                               expected=f"|value| <= {MAX_ABS_VALUE:g} (metres, radians)", found=repr(values)[:80])
    return vector


def pose_vector_text(aMb: np.ndarray, *, header: str = "") -> str:
    """A pose (4, 4) as ViSP writes a ``vpPoseVector`` (translation, theta-u), each header line a comment."""
    vector = np.concatenate([aMb[:3, 3], se3.log_so3(aMb[:3, :3])])
    lines = [f"# {row}" for row in header.splitlines()] + ["rows: 6", "cols: 1", "data:"]
    lines += [f"  - [{float(v)!r}]" for v in vector]
    return "\n".join(lines) + "\n"


def write_pose_vector(path: str | Path, aMb: np.ndarray, *, header: str = "") -> None:
    """Write :func:`pose_vector_text` atomically."""
    atomic_write_text(path, pose_vector_text(aMb, header=header))
