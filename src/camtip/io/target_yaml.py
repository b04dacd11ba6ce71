"""A calibration target described by a Kalibr-style target YAML (``--target FILE``).

Kalibr's AprilGrid (its ``aprilgrid.yaml``, the Kalibr wiki's "Calibration targets")::

    target_type: 'aprilgrid'  # gridtype
    tagCols: 6                # number of apriltags along x
    tagRows: 6                # number of apriltags along y
    tagSize: 0.088            # size of apriltag, edge to edge [m]
    tagSpacing: 0.3           # ratio of space between tags to tagSize

and a ChArUco board in the same style (Kalibr has none; these keys are camtip's)::

    target_type: 'charuco'
    squareCols: 7             # squares along x
    squareRows: 5             # squares along y
    squareSize: 0.04          # square side [m]
    markerSize: 0.03          # marker side [m]
    dictionary: DICT_5X5_100  # OpenCV's predefined dictionary

Every key is required and no other is accepted (a misspelt key would otherwise be
ignored). A bad file is refused naming the file, the line, the key, what was expected
and what was found (:class:`TargetFileError`, exit status 2).
"""

from __future__ import annotations

import difflib
import math
from pathlib import Path

import yaml

from ..errors import InputError
from ..vision.boards import BoardError, BoardSpec
from . import safe_yaml
from .files import read_text


class TargetFileError(InputError):
    """A target YAML file cannot be used."""


TARGET_KEYS: dict[str, dict[str, str]] = {
    "aprilgrid": {"tagCols": "count", "tagRows": "count", "tagSize": "length", "tagSpacing": "ratio"},
    "charuco": {"squareCols": "count", "squareRows": "count", "squareSize": "length", "markerSize": "length",
                "dictionary": "name"},
}
"""The keys of each ``target_type`` besides ``target_type`` itself, and what each holds."""

_EXPECTED = {"count": "a whole number from 1 to 10000", "length": "a length in metres > 0 (e.g. 0.088)",
             "ratio": "a ratio > 0 (e.g. 0.3)", "name": "an OpenCV dictionary name such as DICT_5X5_100"}


def _mapping_with_lines(path: str, text: str) -> tuple[dict, dict[str, int]]:
    """The YAML mapping of ``text`` and the line (1-based) of each of its keys."""
    document = safe_yaml.parse(text, path, TargetFileError)
    if not isinstance(document, dict):
        raise TargetFileError("not a target description", path=path,
                              expected="a YAML mapping with target_type (aprilgrid or charuco) and its keys",
                              found=repr(document)[:60])
    return {str(key): value for key, value in document.items()}, dict(document.lines)


def _value(path: str, lines: dict[str, int], key: str, value, kind: str):
    """``value`` of ``key`` as ``kind`` holds it (int, float or str)."""
    if kind == "name":
        if isinstance(value, str) and value.strip():
            return value.strip()
    elif not isinstance(value, bool):
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if math.isfinite(number) and kind == "count" and number == int(number) and 1 <= number <= 10000:
            return int(number)
        if math.isfinite(number) and kind != "count" and number > 0:
            return number
    raise TargetFileError(f"bad {key}", path=path, line=lines.get(key), expected=_EXPECTED[kind],
                          found=repr(value)[:60])


def read_target(path: str | Path) -> BoardSpec:
    """The target a Kalibr-style YAML describes (module notes).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    camtip.vision.boards.BoardSpec
        ``aprilgrid`` or ``charuco``.

    Raises
    ------
    TargetFileError
        For a missing or unreadable file, bad YAML, an unknown ``target_type``, a missing,
        unknown or bad key, or a target that cannot be built (e.g. a dictionary too small).
    """
    path = str(path)
    data, lines = _mapping_with_lines(path, read_text(path, TargetFileError))
    kind = data.get("target_type")
    if kind not in TARGET_KEYS:
        known = " or ".join(TARGET_KEYS)
        raise TargetFileError("unknown target_type", path=path, line=lines.get("target_type"),
                              expected=f"{known} (Kalibr's checkerboard and circlegrid: use --board chessboard or "
                                       "circles with their options)", found=repr(kind)[:60])
    keys = TARGET_KEYS[kind]
    for key in data:
        if key != "target_type" and key not in keys:
            close = difflib.get_close_matches(key, list(keys), n=1)
            raise TargetFileError(f"unknown key {key} for target_type {kind}", path=path, line=lines.get(key),
                                  expected=", ".join(keys) + (f" (did you mean {close[0]}?)" if close else ""),
                                  found=key)
    missing = [key for key in keys if key not in data]
    if missing:
        raise TargetFileError(f"target_type {kind} lacks {', '.join(missing)}", path=path,
                              line=lines.get("target_type"), expected="every key of " + ", ".join(keys),
                              found=", ".join(sorted(data)))
    values = {key: _value(path, lines, key, data[key], holds) for key, holds in keys.items()}
    try:
        if kind == "aprilgrid":
            return BoardSpec.aprilgrid(values["tagCols"], values["tagRows"], values["tagSize"], values["tagSpacing"])
        return BoardSpec.charuco(values["squareCols"], values["squareRows"], values["squareSize"],
                                 values["markerSize"], values["dictionary"])
    except BoardError as exc:
        raise TargetFileError(exc.message, path=path, line=lines.get("target_type"), expected=exc.expected,
                              found=exc.found) from exc


def target_to_text(board: BoardSpec, header: str = "") -> str:
    """The target YAML of an ``aprilgrid`` or ``charuco`` board, which :func:`read_target` reads back to ``board``.

    ``header``: comment lines above the keys.
    """
    if board.kind == "aprilgrid":
        values = {"tagCols": board.columns, "tagRows": board.rows, "tagSize": board.square_m,
                  "tagSpacing": board.spacing_ratio}
    elif board.kind == "charuco":
        values = {"squareCols": board.columns, "squareRows": board.rows, "squareSize": board.square_m,
                  "markerSize": board.marker_m, "dictionary": board.dictionary}
    else:
        raise ValueError(f"no target YAML for a {board.kind}")
    comment = "".join(f"# {row}\n" for row in header.splitlines())
    return comment + yaml.safe_dump({"target_type": board.kind, **values}, sort_keys=False)
