"""Read back the result JSON of ``camtip solve`` or ``camtip handeye`` (docs/formats.md), validated.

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
from ..result import PoseEstimate
from .files import read_text

POSE_AGREEMENT_M = 1e-6
"""``matrix`` and ``translation`` + ``quaternion_xyzw`` must agree to this (m, and rad)."""
SYMMETRY_TOLERANCE = 1e-9
"""Relative asymmetry of the covariance tolerated (JSON rounding)."""
KINDS = ("points", "fused", "handeye", "eye_to_hand")
CAMERA_KEYS = {"eye_to_hand": ("camera_in_base", "base", "camera")}
"""The camera's key, parent and child frame by kind, where it is not ``camera_in_end_effector`` (``eMc``)."""
TARGET_KEYS = {"eye_to_hand": ("target_in_end_effector", "end_effector", "target")}
"""The target's key, parent and child frame by kind, where it is required and not in the base."""


@dataclass
class StoredCalibration:
    """A calibration read back from its result JSON: what verification needs, and what it was.

    It shares :class:`camtip.result.Calibration` (``camera``, ``isotropic_sigma_m``) with a
    :class:`camtip.CalibrationResult`.

    Attributes
    ----------
    camera : PoseEstimate
        ``eMc`` (4, 4), m, and the covariance (6, 6) of ``xi`` in ``eMc_true = eMc @ exp(xi)``
        (camera frame, m and rad); for ``eye_to_hand`` ``bMc``, the camera in the robot base
        (``camera.parent == "base"``), its covariance of ``xi`` in ``bMc_true = bMc @ exp(xi)``.
    isotropic_sigma_m : float or None
        The isotropic noise the calibration estimated (None when the setup gave a model), m.
    kind : str
        ``points``, ``fused``, ``handeye`` or ``eye_to_hand`` (a schema-1 file without ``kind``: ``points``).
    tooltip_in_end_effector : ndarray, shape (3,), or None
        m; None for hand-eye.
    tooltip_nominal : ndarray or None, shape (3,)
        ``e_t`` the calibration used (schema 1: recovered from ``xacro_args`` when present).
    target : PoseEstimate or None
        ``bMo``: the part or the chessboard in the robot base, with robot poses; for ``eye_to_hand``
        ``eMo``, the board on the end effector (``target.parent == "end_effector"``).
    outliers : list of int
        The numbers of the measurements not trusted, as the summary printed them.
    determined : bool
    schema_version : int
    path : str
    """

    camera: PoseEstimate
    isotropic_sigma_m: float | None
    kind: str = "points"
    tooltip_in_end_effector: np.ndarray | None = None
    tooltip_nominal: np.ndarray | None = None
    target: PoseEstimate | None = None
    outliers: list[int] = field(default_factory=list)
    determined: bool = True
    schema_version: int = 1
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


def _pose(reader: _Reader, camera: dict, name: str) -> np.ndarray:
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


def _covariance(reader: _Reader, camera: dict, name: str) -> np.ndarray:
    covariance = reader.array(reader.get(camera, "covariance", name), (6, 6), name)
    scale = max(float(np.max(np.abs(covariance))), 1e-300)
    if np.max(np.abs(covariance - covariance.T)) > SYMMETRY_TOLERANCE * scale:
        raise reader.fail(name, "not symmetric", "a symmetric 6x6 covariance of xi = [v, w]", "an asymmetric matrix")
    lowest = float(np.linalg.eigvalsh(covariance).min())
    if lowest < -1e-9 * scale:
        raise reader.fail(name, "not positive semi-definite", "a covariance (eigenvalues >= 0)",
                          f"an eigenvalue {lowest:.3g}")
    return 0.5 * (covariance + covariance.T)


def _estimate(reader: _Reader, document: dict, key: str, parent: str, child: str) -> PoseEstimate:
    mapping = reader.get(document, key, key, dict)
    return PoseEstimate(_pose(reader, mapping, key), _covariance(reader, mapping, f"{key}.covariance"),
                        parent, child)


def _target(reader: _Reader, document: dict, kind: str) -> PoseEstimate | None:
    """``target_in_base`` (schema 2, and hand-eye of schema 1) or ``part_in_base`` (fused, schema 1);
    ``target_in_end_effector`` (required) for ``eye_to_hand``."""
    if kind in TARGET_KEYS:
        return _estimate(reader, document, *TARGET_KEYS[kind])
    for key, child in (("target_in_base", "target"), ("part_in_base", "part")):
        if key in document:
            target = _estimate(reader, document, key, "base", child)
            target.child = document[key].get("child", child)
            return target
    return None


def _noise_sigma(reader: _Reader, document: dict) -> float | None:
    """``noise.isotropic_sigma_m`` (schema 2) or ``noise_sigma_m`` (schema 1)."""
    noise = document.get("noise")
    name, value = "noise_sigma_m", document.get("noise_sigma_m")
    if isinstance(noise, dict) and "isotropic_sigma_m" in noise:
        name, value = "noise.isotropic_sigma_m", noise["isotropic_sigma_m"]
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0:
        raise reader.fail(name, "not a noise", "null or a positive number of metres", value)
    return float(value)


def _tooltip_nominal(reader: _Reader, document: dict, tooltip: np.ndarray | None) -> np.ndarray | None:
    if "tooltip_nominal" in document:
        return reader.array(document["tooltip_nominal"], (3,), "tooltip_nominal")
    args = document.get("xacro_args")
    if tooltip is None:
        return None
    if not isinstance(args, dict):
        return None
    try:
        offset = np.array([float(args[f"tip_offset_{axis}"]) for axis in "xyz"])
    except (KeyError, TypeError, ValueError):
        return None
    return tooltip - offset


def _tooltip(reader: _Reader, document: dict, kind: str) -> np.ndarray | None:
    key = "tooltip_in_end_effector"
    if kind in ("handeye", "eye_to_hand") and key not in document:
        return None
    return reader.array(reader.get(document, key, key), (3,), key)


def _kind(reader: _Reader, document: dict) -> str:
    kind = document.get("kind", "points")
    if kind not in KINDS:
        raise reader.fail("kind", "unknown kind", " or ".join(KINDS), kind)
    return kind


def _flag(reader: _Reader, document: dict, key: str, default: bool) -> bool:
    value = document.get(key, default)
    if not isinstance(value, bool):
        raise reader.fail(key, "not true or false", "true or false", value)
    return value


def read_result_json(path: str | Path) -> StoredCalibration:
    """Read and validate the result JSON of ``camtip solve --json`` or ``camtip handeye --json``.

    Reads schema 2 (camtip 0.2) and schema 1 (camtip 0.1). Uses
    ``camera_in_end_effector.matrix`` when present (else ``translation`` and
    ``quaternion_xyzw``; both must agree when both are given) and its ``covariance`` (6x6, of
    ``xi = [v, w]``); ``tooltip_in_end_effector`` (required unless ``kind`` is ``handeye`` or
    ``eye_to_hand``), ``target_in_base`` (or schema 1's ``part_in_base``), the isotropic noise,
    ``outliers`` and ``determined``. A ``kind: "eye_to_hand"`` file holds ``camera_in_base``
    (``bMc``) and ``target_in_end_effector`` (``eMo``) instead of ``camera_in_end_effector`` and
    ``target_in_base``, read in the same form.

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
    kind = _kind(reader, document)
    camera = _estimate(reader, document, *CAMERA_KEYS.get(kind, ("camera_in_end_effector", "end_effector", "camera")))
    tooltip = _tooltip(reader, document, kind)
    outliers = document.get("outliers", [])
    if not isinstance(outliers, list) or not all(isinstance(i, int) and not isinstance(i, bool) for i in outliers):
        raise reader.fail("outliers", "not a list of measurement numbers", "a list of integers", outliers)
    version = document.get("schema_version", 1)
    if version not in (1, 2):
        raise reader.fail("schema_version", "unknown schema", "1 or 2 (camtip 0.1 or 0.2)", version)
    return StoredCalibration(
        camera=camera, isotropic_sigma_m=_noise_sigma(reader, document), kind=kind, tooltip_in_end_effector=tooltip,
        tooltip_nominal=_tooltip_nominal(reader, document, tooltip), target=_target(reader, document, kind),
        outliers=list(outliers), determined=_flag(reader, document, "determined", True), schema_version=version,
        path=path)
