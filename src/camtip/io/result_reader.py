"""Read back the result JSON that ``camtip solve --json`` wrote (docs/formats.md), validated.

Every error names the file and the key (``camera_in_end_effector.covariance``), what was
expected and what was found; a JSON syntax error also names the line.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import se3
from ..errors import ResultFileError
from .files import read_text

POSE_AGREEMENT_M = 1e-6
"""``matrix`` and ``translation`` + ``quaternion_xyzw`` must agree to this (m, and rad)."""
SYMMETRY_TOLERANCE = 1e-9
"""Relative asymmetry of the covariance tolerated (JSON rounding)."""


@dataclass
class StoredCalibration:
    """What verification needs from a result file.

    Attributes
    ----------
    eMc : ndarray, shape (4, 4)
        Camera pose in the end-effector frame.
    covariance : ndarray, shape (6, 6)
        Of ``xi`` in ``eMc_true = eMc @ exp(xi)`` (camera frame, m and rad).
    tooltip_in_end_effector : ndarray, shape (3,)
        m.
    noise_sigma_m : float or None
        The isotropic noise the calibration estimated (None when the setup gave a model).
    tooltip_nominal : ndarray or None, shape (3,)
        ``e_t`` the calibration used, recovered from ``xacro_args`` when present.
    outliers : list of int
    path : str
    """

    eMc: np.ndarray
    covariance: np.ndarray
    tooltip_in_end_effector: np.ndarray
    noise_sigma_m: float | None
    tooltip_nominal: np.ndarray | None = None
    outliers: list[int] = field(default_factory=list)
    path: str = ""


class _Reader:
    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, key: str, message: str, expected: str, found: Any) -> ResultFileError:
        text = repr(found) if not isinstance(found, str) else found
        return ResultFileError(f"{key}: {message}", path=self.path, expected=expected,
                               found=text if len(text) <= 80 else text[:77] + "...")

    def get(self, mapping: dict, key: str, name: str, kind: type = object) -> Any:
        if not isinstance(mapping, dict) or key not in mapping:
            raise self.fail(name, "missing key", f"the key {key!r} (a result of camtip solve --json)",
                            "no such key")
        value = mapping[key]
        if kind is dict and not isinstance(value, dict):
            raise self.fail(name, "not a mapping", "a JSON object", type(value).__name__)
        return value

    def array(self, value: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
        expected = f"{'x'.join(map(str, shape))} finite numbers"
        try:
            array = np.array(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise self.fail(name, "not numbers", expected, value) from exc
        if array.shape != shape:
            raise self.fail(name, "wrong shape", expected, f"shape {array.shape}")
        if not np.all(np.isfinite(array)):
            raise self.fail(name, "not finite", expected, value)
        return array


def _pose(reader: _Reader, camera: dict) -> np.ndarray:
    name = "camera_in_end_effector"
    from_parts = None
    if "translation" in camera or "quaternion_xyzw" in camera or "matrix" not in camera:
        translation = reader.array(reader.get(camera, "translation", f"{name}.translation"), (3,),
                                   f"{name}.translation")
        quaternion = reader.array(reader.get(camera, "quaternion_xyzw", f"{name}.quaternion_xyzw"), (4,),
                                  f"{name}.quaternion_xyzw")
        try:
            quaternion = se3.check_quaternion(quaternion)
        except ValueError as exc:
            raise reader.fail(f"{name}.quaternion_xyzw", "not a rotation", "a unit quaternion [x, y, z, w]",
                              quaternion.tolist()) from exc
        from_parts = se3.pose_from_translation_quaternion(translation, quaternion)
    if "matrix" not in camera:
        return from_parts
    matrix = reader.array(camera["matrix"], (4, 4), f"{name}.matrix")
    try:
        se3.check_pose(matrix, tolerance=1e-6)
    except ValueError as exc:
        raise reader.fail(f"{name}.matrix", "not a rigid transform", "a 4x4 pose", str(exc)) from exc
    if from_parts is not None:
        gap = se3.log_se3(se3.inverse(from_parts) @ matrix)
        if np.max(np.abs(gap)) > POSE_AGREEMENT_M:
            raise reader.fail(f"{name}.matrix", "disagrees with translation and quaternion_xyzw",
                              "the same pose twice (was one edited by hand?)",
                              f"a difference of {np.max(np.abs(gap)):.3g} (m or rad)")
    return matrix


def _covariance(reader: _Reader, camera: dict) -> np.ndarray:
    name = "camera_in_end_effector.covariance"
    covariance = reader.array(reader.get(camera, "covariance", name), (6, 6), name)
    scale = max(float(np.max(np.abs(covariance))), 1e-300)
    if np.max(np.abs(covariance - covariance.T)) > SYMMETRY_TOLERANCE * scale:
        raise reader.fail(name, "not symmetric", "a symmetric 6x6 covariance of xi = [v, w]", "an asymmetric matrix")
    lowest = float(np.linalg.eigvalsh(covariance).min())
    if lowest < -1e-9 * scale:
        raise reader.fail(name, "not positive semi-definite", "a covariance (eigenvalues >= 0)",
                          f"an eigenvalue {lowest:.3g}")
    return 0.5 * (covariance + covariance.T)


def _noise_sigma(reader: _Reader, document: dict) -> float | None:
    value = document.get("noise_sigma_m")
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0:
        raise reader.fail("noise_sigma_m", "not a noise", "null or a positive number of metres", value)
    return float(value)


def _tooltip_nominal(reader: _Reader, document: dict, tooltip: np.ndarray) -> np.ndarray | None:
    args = document.get("xacro_args")
    if not isinstance(args, dict):
        return None
    try:
        offset = np.array([float(args[f"tip_offset_{axis}"]) for axis in "xyz"])
    except (KeyError, TypeError, ValueError):
        return None
    return tooltip - offset


def read_result_json(path: str | Path) -> StoredCalibration:
    """Read and validate a result JSON of ``camtip solve --json``.

    Uses ``camera_in_end_effector.matrix`` when present (else ``translation`` and
    ``quaternion_xyzw``; both must agree when both are given), ``covariance`` (6x6, of
    ``xi = [v, w]``), ``tooltip_in_end_effector`` and ``noise_sigma_m``.

    Raises
    ------
    ResultFileError
        Naming the file, the key, what was expected and what was found.
    """
    path = str(path)
    text = read_text(path, ResultFileError)
    try:
        document = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ResultFileError(f"JSON syntax error: {exc.msg}", path=path, line=exc.lineno,
                              expected="the JSON that camtip solve --json writes") from exc
    reader = _Reader(path)
    if not isinstance(document, dict):
        raise reader.fail("(top level)", "not a result", "a JSON object", type(document).__name__)
    camera = reader.get(document, "camera_in_end_effector", "camera_in_end_effector", dict)
    tooltip = reader.array(reader.get(document, "tooltip_in_end_effector", "tooltip_in_end_effector"), (3,),
                           "tooltip_in_end_effector")
    outliers = document.get("outliers", [])
    if not isinstance(outliers, list) or not all(isinstance(i, int) and not isinstance(i, bool) for i in outliers):
        raise reader.fail("outliers", "not a list of indices", "a list of integers", outliers)
    return StoredCalibration(
        eMc=_pose(reader, camera), covariance=_covariance(reader, camera), tooltip_in_end_effector=tooltip,
        noise_sigma_m=_noise_sigma(reader, document), tooltip_nominal=_tooltip_nominal(reader, document, tooltip),
        outliers=list(outliers), path=path)
