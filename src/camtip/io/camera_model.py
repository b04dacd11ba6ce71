"""Camera intrinsics files: ViSP's camera XML, ROS ``camera_info`` YAML, OpenCV calibration files.

Every format converts to one :class:`CameraIntrinsics`: the pinhole matrix ``K`` and
OpenCV's distortion vector, which is what :mod:`camtip.vision` uses. All use the same
pixel convention (OpenCV's, ViSP's, ROS's): the centre of pixel ``(0, 0)`` is at
``u = v = 0``.

**ViSP** (``vpXmlParserCamera``)::

    <root><camera>
      <name>Camera</name> <image_width>640</image_width> <image_height>480</image_height>
      <model> <type>perspectiveProjWithoutDistortion</type>
              <px>606.6</px> <py>605.5</py> <u0>320.6</u0> <v0>243.5</v0> </model>
      <model> <type>perspectiveProjWithDistortion</type>
              <px>..</px> <py>..</py> <u0>..</u0> <v0>..</v0> <kud>..</kud> <kdu>..</kdu> </model>
    </camera></root>

A file may hold both models: they are two calibrations of the same camera (their ``px``
... differ). The model with distortion is used when present (``visp_model`` chooses
otherwise; the model read is named in ``CameraIntrinsics.model``), else the one without. ViSP's distortion model is one radial
coefficient each way: ``kud`` maps undistorted to distorted,
``u = u0 + px x (1 + kud r^2)`` with ``r^2 = x^2 + y^2`` in normalised coordinates
(``vpMeterPixelConversion``), which is exactly OpenCV's model with
``k1 = kud`` and every other coefficient zero; that is what is used. ``kdu`` maps back,
``x = (u - u0) (1 + kdu r_d^2) / px`` with ``r_d`` the distorted radius
(``vpPixelMeterConversion``): a one-term polynomial that is only approximately the
inverse of the ``kud`` model. camtip ignores ``kdu`` and inverts the ``kud`` model
exactly (OpenCV iterates), so where ViSP itself undistorts detected points with ``kdu``
its poses differ slightly from camtip's: the difference is of order
``|kud + kdu| r^3 + 3 kud^2 r^5`` in normalised units, pixels only in the image corners of
a strongly distorted lens; the files camtip writes carry ``kdu`` fitted to ``kud`` over the
image (:func:`visp_kdu`), not ``-kud``. Kannala-Brandt (fisheye) models are refused.

**ROS** ``camera_info`` (``camera_calibration``'s YAML)::

    image_width: 640
    image_height: 480
    camera_matrix: {rows: 3, cols: 3, data: [fx, 0, cx, 0, fy, cy, 0, 0, 1]}
    distortion_model: plumb_bob
    distortion_coefficients: {rows: 1, cols: 5, data: [k1, k2, p1, p2, k3]}

or a ``sensor_msgs/CameraInfo`` as ``rostopic echo`` / ``ros2 topic echo`` print it
(``width``, ``height``, ``K``/``k`` 9 values, ``D``/``d``, ``distortion_model``).
``plumb_bob`` and ``rational_polynomial`` are OpenCV's models; ``equidistant`` (fisheye)
is refused.

**OpenCV** (``cv2.FileStorage``, YAML with its ``%YAML:1.0`` header or XML): the
matrices ``camera_matrix`` (or ``K``, ``cameraMatrix``) and ``distortion_coefficients``
(or ``D``, ``dist_coeffs``, ``distCoeffs``) as ``opencv-matrix`` nodes, and
``image_width``/``image_height`` when present.

Distortion vectors have OpenCV's order and length 0, 4, 5, 8, 12 or 14:
``k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [tx ty]]]]``; the tilt ``tx ty`` must be zero.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

from ..errors import InputError
from .handeye_names import INTRINSICS_FILE_NAMES
from .files import atomic_write_text, read_text


class CameraModelError(InputError):
    """A camera intrinsics file cannot be used."""


DISTORTION_LENGTHS = (0, 4, 5, 8, 12, 14)
VISP_WITHOUT = "perspectiveProjWithoutDistortion"
VISP_WITH = "perspectiveProjWithDistortion"
_EXPECTED = ("camera intrinsics: ViSP's camera XML, a ROS camera_info YAML (camera_matrix, "
             "distortion_coefficients) or an OpenCV calibration file (camera_matrix, distortion_coefficients)")


@dataclass(frozen=True, eq=False)
class CameraIntrinsics:
    """A pinhole camera with OpenCV's distortion model.

    Attributes
    ----------
    K : ndarray, shape (3, 3)
        ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``, pixels.
    distortion : ndarray, shape (k,)
        OpenCV's coefficients ``k1 k2 p1 p2 [k3 ...]``; ``k = 0`` for none.
    width, height : int or None
        The image size the calibration is for, pixels (None when the file does not say).
    source : str or None
        The file it was read from.
    model : str
        What the file described, e.g. ``ViSP perspectiveProjWithoutDistortion``.
    """

    K: np.ndarray
    distortion: np.ndarray
    width: int | None = None
    height: int | None = None
    source: str | None = None
    model: str = "pinhole"

    def __post_init__(self) -> None:
        K = np.array(self.K, dtype=float)
        distortion = np.array(self.distortion, dtype=float).reshape(-1)
        check_intrinsics(K, distortion, path=self.source)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "distortion", distortion)

    @classmethod
    def from_values(cls, fx: float, fy: float, cx: float, cy: float, distortion=(), *, width: int | None = None,
                    height: int | None = None, source: str | None = None, model: str = "pinhole") -> CameraIntrinsics:
        """From focal lengths and principal point (pixels)."""
        K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        return cls(K, np.asarray(distortion, dtype=float), width, height, source, model)

    @property
    def has_distortion(self) -> bool:
        """True when a distortion coefficient is not zero."""
        return bool(np.any(self.distortion != 0.0))

    def describe(self) -> str:
        """One line for a summary."""
        size = f"{self.width}x{self.height}, " if self.width and self.height else ""
        distortion = "distortion " + " ".join(f"{d:.4g}" for d in self.distortion) if self.has_distortion \
            else "no distortion"
        return (f"{size}fx {self.K[0, 0]:.1f} fy {self.K[1, 1]:.1f} cx {self.K[0, 2]:.1f} cy {self.K[1, 2]:.1f} px, "
                f"{distortion} ({self.model})")


def check_intrinsics(K: np.ndarray, distortion: np.ndarray, *, path: str | None = None) -> None:
    """Validate a camera matrix and a distortion vector.

    Raises
    ------
    CameraModelError
        For a matrix that is not ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` with positive
        finite focal lengths, or a distortion vector of a length OpenCV does not know, a
        value that is not finite, or a tilt (coefficients 13 and 14) that is not zero.
    """
    expected_k = "a camera matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0"
    if K.shape != (3, 3) or not np.all(np.isfinite(K)):
        raise CameraModelError("bad camera matrix", path=path, expected=expected_k, found=_short(K))
    if K[0, 0] <= 0 or K[1, 1] <= 0 or np.any(K[2] != [0.0, 0.0, 1.0]) or K[1, 0] != 0 \
            or abs(K[0, 1]) > 1e-9 * K[0, 0]:
        raise CameraModelError("bad camera matrix", path=path, expected=expected_k, found=_short(K))
    if distortion.size not in DISTORTION_LENGTHS or not np.all(np.isfinite(distortion)):
        raise CameraModelError("bad distortion coefficients", path=path,
                               expected=f"{', '.join(map(str, DISTORTION_LENGTHS))} finite values "
                                        "(OpenCV's k1 k2 p1 p2 [k3 ...])", found=_short(distortion))
    if distortion.size == 14 and np.any(distortion[12:] != 0.0):
        raise CameraModelError("a tilted sensor model is not supported", path=path,
                               expected="tilt coefficients tx, ty of zero", found=_short(distortion[12:]))


def _short(values) -> str:
    return repr(np.asarray(values).tolist())[:100]



def intrinsics_files(folder: str | Path) -> list[Path]:
    """The intrinsics files of :data:`INTRINSICS_FILE_NAMES` that ``folder`` holds, in that order."""
    folder = Path(folder)
    return [folder / name for name in INTRINSICS_FILE_NAMES if (folder / name).is_file()]


def default_intrinsics_path(folder: str | Path) -> Path:
    """The one intrinsics file of an image folder: ``camera.xml``, ``camera_info.yaml`` or ``camera_opencv.yaml``.

    Never chosen silently among several: files of one camera in different models give different
    cameras (a model without distortion against one with, millimetres apart in a hand-eye).

    Raises
    ------
    CameraModelError
        When the folder holds none of them, or more than one (both named: ``--camera`` picks one).
    """
    found = intrinsics_files(folder)
    if len(found) > 1:
        raise CameraModelError("several camera intrinsics files in the folder, none chosen", path=str(folder),
                               expected="one intrinsics file, or --camera FILE naming the one to use",
                               found=" and ".join(path.name for path in found))
    if not found:
        raise CameraModelError("no camera intrinsics in the folder", path=str(folder),
                               expected="camera.xml (ViSP), camera_info.yaml (ROS) or camera_opencv.yaml (OpenCV), "
                                        "or a file given with --camera", found="none of them")
    return found[0]


def read_intrinsics(path: str | Path, *, camera_name: str | None = None,
                    visp_model: str | None = None) -> CameraIntrinsics:
    """Read camera intrinsics from ViSP's XML, a ROS camera_info YAML or an OpenCV file.

    Parameters
    ----------
    path : str or Path
    camera_name : str, optional
        ViSP: which ``<camera>`` when the file holds several (by ``<name>``).
    visp_model : str, optional
        ViSP: ``perspectiveProjWithoutDistortion`` or ``perspectiveProjWithDistortion``;
        by default the second when present (the closer model of a camera with distortion: the two
        put a hand-eye camera millimetres apart), else the first. The model read is named in
        ``CameraIntrinsics.model``.

    Returns
    -------
    CameraIntrinsics

    Raises
    ------
    CameraModelError
        Naming the file (and the line where there is one), what was expected and what
        was found.
    """
    text = read_text(path, CameraModelError)
    path = str(path)
    stripped = text.lstrip()
    if stripped.startswith("<"):
        root = _parse_xml(text, path)
        if root.tag == "opencv_storage":
            return _from_mapping(_opencv_xml_mapping(root, path), path, "OpenCV XML")
        if root.find("camera") is not None:
            return _from_visp(root, path, camera_name, visp_model)
        raise CameraModelError("unknown XML camera file", path=path, expected=_EXPECTED,
                               found=f"an XML file with root <{root.tag}>")
    document = _parse_yaml(text, path)
    kind = "OpenCV YAML" if stripped.startswith("%YAML") else "YAML"
    return _from_mapping(document, path, kind)


def read_parameter_std(path: str | Path, count: int) -> np.ndarray | None:
    """The ``parameter_std`` (1-sigma of ``fx fy cx cy`` and the distortion) of ``camtip intrinsics``' OpenCV YAML.

    None when the file is not a YAML file or holds no ``parameter_std``.

    Raises
    ------
    CameraModelError
        When it holds one of another length than ``count``, or not positive and finite.
    """
    text = read_text(path, CameraModelError)
    if text.lstrip().startswith("<"):
        return None
    document = _parse_yaml(text, str(path))
    if "parameter_std" not in document:
        return None
    std = _matrix(document["parameter_std"], "parameter_std", str(path), None).reshape(-1)
    if std.size != count or not np.all(np.isfinite(std) & (std > 0)):
        raise CameraModelError("bad parameter_std", path=str(path),
                               expected=f"{count} positive numbers (fx fy cx cy and each distortion coefficient)",
                               found=_short(std))
    return std


# --- ViSP XML ---------------------------------------------------------------------------

def _parse_xml(text: str, path: str) -> ElementTree.Element:
    try:
        return ElementTree.fromstring(text)
    except ElementTree.ParseError as exc:
        raise CameraModelError("XML syntax error", path=path, line=exc.position[0], expected=_EXPECTED,
                               found=str(exc)) from exc


def _from_visp(root: ElementTree.Element, path: str, camera_name: str | None,
               visp_model: str | None) -> CameraIntrinsics:
    cameras = root.findall("camera")
    names = [(c.findtext("name") or "").strip() for c in cameras]
    if camera_name is not None:
        cameras = [c for c, n in zip(cameras, names) if n == camera_name]
        if not cameras:
            raise CameraModelError("no camera of that name", path=path, expected=f"<name>{camera_name}</name>",
                                   found=", ".join(repr(n) for n in names))
    elif len(cameras) > 1:
        raise CameraModelError("several cameras in the file: which one?", path=path,
                               expected="one <camera>, or a camera name", found=", ".join(repr(n) for n in names))
    camera = cameras[0]
    models = {(m.findtext("type") or "").strip(): m for m in camera.findall("model")}
    wanted = visp_model or (VISP_WITH if VISP_WITH in models else VISP_WITHOUT)  # the closer model of the camera
    if wanted not in (VISP_WITHOUT, VISP_WITH):
        raise CameraModelError("unknown ViSP model requested", expected=f"{VISP_WITHOUT} or {VISP_WITH}",
                               found=repr(visp_model))
    if wanted not in models:
        raise CameraModelError(f"no {wanted} model in the ViSP camera file", path=path,
                               expected=f"<model><type>{VISP_WITHOUT}</type>...</model> or {VISP_WITH}",
                               found="models: " + (", ".join(repr(t) for t in models) or "none"))
    model = models[wanted]
    px, py, u0, v0 = (_visp_number(model, tag, path) for tag in ("px", "py", "u0", "v0"))
    distortion = [_visp_number(model, "kud", path), 0.0, 0.0, 0.0, 0.0] if wanted == VISP_WITH else []
    width, height = (_visp_size(camera, tag, path) for tag in ("image_width", "image_height"))
    return CameraIntrinsics.from_values(px, py, u0, v0, distortion, width=width, height=height, source=path,
                                        model=f"ViSP {wanted}")


def _visp_number(node: ElementTree.Element, tag: str, path: str) -> float:
    text = node.findtext(tag)
    if text is None:
        raise CameraModelError(f"the ViSP model has no <{tag}>", path=path,
                               expected="<px>, <py>, <u0>, <v0> (and <kud> with distortion)", found="none")
    try:
        return float(text)
    except ValueError as exc:
        raise CameraModelError(f"bad <{tag}> in the ViSP model", path=path, expected="a number",
                               found=repr(text.strip())[:40]) from exc


def _visp_size(camera: ElementTree.Element, tag: str, path: str) -> int | None:
    text = camera.findtext(tag)
    if text is None or not text.strip():
        return None
    return _size(text.strip(), tag, path)


def _size(value, tag: str, path: str) -> int | None:
    try:
        number = int(str(value).strip())
    except ValueError as exc:
        raise CameraModelError(f"bad {tag}", path=path, expected="a whole number of pixels",
                               found=repr(value)[:40]) from exc
    if number < 0:
        raise CameraModelError(f"bad {tag}", path=path, expected="a whole number of pixels >= 0", found=str(number))
    return number or None  # ROS writes 0 for "unknown"


# --- YAML (ROS, OpenCV) and OpenCV XML -------------------------------------------------

def _parse_yaml(text: str, path: str):
    from . import safe_yaml

    document = safe_yaml.parse_opencv(text, path, CameraModelError, expected=_EXPECTED, all_documents=True)
    documents = [] if document is None else [document]
    if not documents or not isinstance(documents[0], dict):
        raise CameraModelError("not a camera file", path=path, expected=_EXPECTED,
                               found=type(documents[0]).__name__ if documents else "an empty file")
    return documents[0]


def _opencv_xml_mapping(root: ElementTree.Element, path: str) -> dict:
    """``cv2.FileStorage`` XML as a mapping: matrices become ``{rows, cols, data}``, scalars text."""
    mapping: dict = {}
    for node in root:
        if node.find("data") is not None:
            mapping[node.tag] = {"rows": node.findtext("rows"), "cols": node.findtext("cols"),
                                 "data": (node.findtext("data") or "").split()}
        else:
            mapping[node.tag] = (node.text or "").strip()
    return mapping


_MATRIX_KEYS = ("camera_matrix", "cameraMatrix", "K", "k")
_DISTORTION_KEYS = ("distortion_coefficients", "dist_coeffs", "distCoeffs", "D", "d")


def _from_mapping(document: dict, path: str, kind: str) -> CameraIntrinsics:
    matrix_key = next((key for key in _MATRIX_KEYS if key in document), None)
    if matrix_key is None:
        raise CameraModelError("no camera matrix in the file", path=path, expected=_EXPECTED,
                               found="keys " + ", ".join(map(str, list(document)[:8])))
    K = _matrix(document[matrix_key], matrix_key, path, (3, 3))
    distortion_key = next((key for key in _DISTORTION_KEYS if key in document), None)
    distortion = np.zeros(0) if distortion_key is None else _matrix(document[distortion_key], distortion_key,
                                                                    path, None).reshape(-1)
    model = str(document.get("distortion_model", "") or "").strip()
    if model and model not in ("plumb_bob", "rational_polynomial"):
        raise CameraModelError("unsupported distortion model", path=path,
                               expected="plumb_bob or rational_polynomial (OpenCV's pinhole models)",
                               found=repr(model))
    width = _size(document["image_width"], "image_width", path) if "image_width" in document else \
        _size(document["width"], "width", path) if "width" in document else None
    height = _size(document["image_height"], "image_height", path) if "image_height" in document else \
        _size(document["height"], "height", path) if "height" in document else None
    description = f"{kind} {matrix_key}" + (f", {model}" if model else "")
    return CameraIntrinsics(K, distortion, width, height, path, description)


def _matrix(node, key: str, path: str, shape: tuple[int, int] | None) -> np.ndarray:
    """A matrix node ``{rows, cols, data}``, a flat list or a nested list, as an array."""
    rows = cols = None
    data = node
    if isinstance(node, dict):
        if "data" not in node:
            raise CameraModelError(f"{key} has no data", path=path, expected=f"{key}: {{rows, cols, data: [...]}}",
                                   found="keys " + ", ".join(map(str, node)))
        rows, cols, data = node.get("rows"), node.get("cols"), node["data"]
    if not isinstance(data, list):
        raise CameraModelError(f"bad {key}", path=path, expected="a list of numbers", found=repr(data)[:60])
    flat = [x for row in data for x in (row if isinstance(row, list) else [row])]
    try:
        values = np.array([float(x) for x in flat if not isinstance(x, bool)], dtype=float)
    except (TypeError, ValueError) as exc:
        raise CameraModelError(f"bad {key}", path=path, expected="numbers", found=repr(flat)[:80]) from exc
    if len(values) != len(flat):
        raise CameraModelError(f"bad {key}", path=path, expected="numbers", found=repr(flat)[:80])
    if rows is not None and cols is not None:
        try:
            declared = int(rows) * int(cols)
        except (TypeError, ValueError):
            declared = -1
        if declared != values.size:
            raise CameraModelError(f"{key} does not have the size it declares", path=path,
                                   expected=f"rows x cols = {rows} x {cols} values", found=f"{values.size} values")
    if shape is not None:
        if values.size != shape[0] * shape[1]:
            raise CameraModelError(f"bad {key}", path=path, expected=f"{shape[0] * shape[1]} values (3x3)",
                                   found=f"{values.size} values")
        return values.reshape(shape)
    return values


# --- writing ----------------------------------------------------------------------------

def write_visp_camera_xml(path: str | Path, intrinsics: CameraIntrinsics, *, name: str = "Camera",
                          without_distortion: CameraIntrinsics | None = None) -> None:
    """Write intrinsics as ViSP's camera XML (``vpXmlParserCamera``), atomically.

    Without distortion the file holds a ``perspectiveProjWithoutDistortion`` model. With a
    radial ``k1`` only, a ``perspectiveProjWithDistortion`` model with ``kud = k1`` (exact)
    and ``kdu`` fitted to it over the image (:func:`visp_kdu`; camtip does not read it back).
    ``without_distortion``: a second calibration, without distortion, written as the
    ``perspectiveProjWithoutDistortion`` model beside the first (as ViSP's own calibration
    tool writes both; :func:`read_intrinsics` reads the one with distortion unless asked otherwise).

    Raises
    ------
    CameraModelError
        When the distortion has terms ViSP's model cannot hold (anything but ``k1``), or
        ``without_distortion`` has distortion or another image size.
    """
    models = [intrinsics]
    if without_distortion is not None:
        if without_distortion.has_distortion or not intrinsics.has_distortion or \
                (without_distortion.width, without_distortion.height) != (intrinsics.width, intrinsics.height):
            raise CameraModelError("two ViSP models need one with distortion and one without, of one image size",
                                   path=str(path), expected="without_distortion free of distortion",
                                   found=_short(without_distortion.distortion))
        models = [without_distortion, intrinsics]
    lines = ['<?xml version="1.0"?>', "<root>", "  <camera>", f"    <name>{_xml_text(name)}</name>"]
    if intrinsics.width and intrinsics.height:
        lines += [f"    <image_width>{int(intrinsics.width)}</image_width>",
                  f"    <image_height>{int(intrinsics.height)}</image_height>"]
    for model in models:
        lines += _visp_model_lines(model, path)
    lines += ["  </camera>", "</root>"]
    atomic_write_text(path, "\n".join(lines) + "\n")


def _visp_model_lines(intrinsics: CameraIntrinsics, path) -> list[str]:
    d = intrinsics.distortion
    if d.size and np.any(d[1:] != 0.0):
        raise CameraModelError("ViSP's camera model has one radial coefficient only", path=str(path),
                               expected="distortion k1 only (or none)", found=_short(d))
    fx, fy, cx, cy = intrinsics.K[0, 0], intrinsics.K[1, 1], intrinsics.K[0, 2], intrinsics.K[1, 2]
    model = VISP_WITH if intrinsics.has_distortion else VISP_WITHOUT
    lines = ["    <model>", f"      <type>{model}</type>", f"      <px>{float(fx)!r}</px>", f"      <py>{float(fy)!r}</py>",
             f"      <u0>{float(cx)!r}</u0>", f"      <v0>{float(cy)!r}</v0>"]
    if intrinsics.has_distortion:
        kdu = visp_kdu(intrinsics.K, float(d[0]), intrinsics.width, intrinsics.height)
        lines += [f"      <kud>{float(d[0])!r}</kud>", f"      <kdu>{kdu!r}</kdu>"]
    return lines + ["    </model>"]


KDU_GRID = (41, 31)
"""Distorted pixels across the image (columns, rows) on which ViSP's ``kdu`` is fitted."""


def visp_kdu(K: np.ndarray, kud: float, width: int | None, height: int | None) -> float:
    """ViSP's ``kdu`` fitted to the ``kud`` model, least squares in pixels over the whole image.

    ViSP undistorts a pixel with ``x_u = x_d (1 + kdu r_d^2)`` (``x_d = (u - u0) / px``, ``r_d`` its
    radius), a polynomial that is only approximately the inverse of ``x_d = x_u (1 + kud r_u^2)``;
    ``-kud`` is its first-order value, which misses by ``~3 kud^2 r^5`` at the image corners. On a
    grid of distorted pixels over the image the exact undistorted points (``r_u`` from ``r_d`` by
    Newton) give ``kdu`` by linear least squares. Without the image size, ``-kud``.

    Parameters
    ----------
    K : ndarray, shape (3, 3)
        ``px, py, u0, v0`` of the ``kud`` model, pixels.
    kud : float
    width, height : int or None
        The image size, pixels.

    Returns
    -------
    float
    """
    if not (width and height) or kud == 0.0:
        return -kud
    u, v = np.meshgrid(np.linspace(0.0, width, KDU_GRID[0]), np.linspace(0.0, height, KDU_GRID[1]))
    focal = np.array([K[0, 0], K[1, 1]])
    distorted = (np.stack([u.ravel(), v.ravel()], axis=1) - [K[0, 2], K[1, 2]]) / focal
    r_d = np.linalg.norm(distorted, axis=1)
    r_u = r_d.copy()
    for _ in range(20):  # r_u (1 + kud r_u^2) = r_d
        r_u -= (r_u * (1.0 + kud * r_u**2) - r_d) / (1.0 + 3.0 * kud * r_u**2)
    exact = np.abs(r_u * (1.0 + kud * r_u**2) - r_d) < 1e-12 + 1e-9 * r_d  # beyond a barrel's fold: no inverse
    keep = exact & (r_d > 0.0)
    undistorted = distorted[keep] * (r_u[keep] / r_d[keep])[:, None]
    a = distorted[keep] * (r_d[keep] ** 2)[:, None] * focal
    b = (undistorted - distorted[keep]) * focal
    return float(np.sum(a * b) / np.sum(a * a)) if np.sum(a * a) > 0.0 else -kud


ROS_MODELS = {5: "plumb_bob", 8: "rational_polynomial"}
"""ROS's name of OpenCV's distortion models, by the number of coefficients."""


def _ros_distortion(intrinsics: CameraIntrinsics, path) -> tuple[str, np.ndarray]:
    """ROS's distortion model and coefficients: none or 4 become plumb_bob's 5, 8 rational_polynomial."""
    d = intrinsics.distortion
    if d.size in (0, 4):
        d = np.r_[d, np.zeros(5 - d.size)]
    if d.size not in ROS_MODELS:
        raise CameraModelError("ROS's camera_info has no model for these distortion coefficients", path=str(path),
                               expected="0, 4, 5 (plumb_bob) or 8 (rational_polynomial) coefficients",
                               found=f"{d.size}")
    return ROS_MODELS[d.size], d


def _flow(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in np.asarray(values, dtype=float).ravel()) + "]"


def write_ros_camera_info(path: str | Path, intrinsics: CameraIntrinsics, *, name: str = "camera") -> None:
    """Write intrinsics as ROS's ``camera_info`` YAML (``camera_calibration``'s file), atomically.

    ``image_width``, ``image_height`` (0 when unknown), ``camera_name``, ``camera_matrix``,
    ``distortion_model`` (``plumb_bob`` or ``rational_polynomial``),
    ``distortion_coefficients``, ``rectification_matrix`` (identity: a monocular camera)
    and ``projection_matrix`` (``[K | 0]``), each matrix as ``{rows, cols, data}``.

    Raises
    ------
    CameraModelError
        For a distortion vector ROS has no model for (12 or 14 coefficients).
    """
    model, d = _ros_distortion(intrinsics, path)
    projection = np.hstack([intrinsics.K, np.zeros((3, 1))])
    atomic_write_text(path, camera_info_text(int(intrinsics.width or 0), int(intrinsics.height or 0), name,
                                             intrinsics.K, model, d, np.eye(3), projection))


def camera_info_text(width: int, height: int, name: str, K: np.ndarray, distortion_model: str, D: np.ndarray,
                     R: np.ndarray, P: np.ndarray) -> str:
    """ROS's ``camera_info`` YAML (camera_calibration_parsers' keys, in its order), the one writer of it.

    Parameters
    ----------
    width, height, name, K, distortion_model, D, R, P
        As the fields of :class:`camtip.io.rosbag.CameraInfo` (size 0 when unknown; ``name`` is quoted).

    Returns
    -------
    str
        ``image_width``, ``image_height``, ``camera_name``, ``camera_matrix``, ``distortion_model``,
        ``distortion_coefficients``, ``rectification_matrix``, ``projection_matrix``; each matrix as
        ``{rows, cols, data}``.
    """
    D = np.asarray(D, dtype=float).ravel()
    plain = re.fullmatch(r"[a-z][a-z0-9_]*", distortion_model) and distortion_model not in _YAML_WORDS
    model = distortion_model if plain else _yaml_name(distortion_model)
    lines = [f"image_width: {int(width)}", f"image_height: {int(height)}", f"camera_name: {_yaml_name(name)}",
             f"camera_matrix: {{rows: 3, cols: 3, data: {_flow(K)}}}",
             f"distortion_model: {model}",
             f"distortion_coefficients: {{rows: 1, cols: {D.size}, data: {_flow(D)}}}",
             f"rectification_matrix: {{rows: 3, cols: 3, data: {_flow(R)}}}",
             f"projection_matrix: {{rows: 3, cols: 4, data: {_flow(P)}}}"]
    return "\n".join(lines) + "\n"


_YAML_WORDS = {"true", "false", "yes", "no", "on", "off", "null", "y", "n"}
"""Plain words YAML 1.1 reads as something else than a string."""


def _yaml_name(name: str) -> str:
    text = "".join(c for c in str(name) if c.isprintable())
    return "'" + text.replace("'", "''") + "'"


def _opencv_matrix(key: str, values: np.ndarray) -> list[str]:
    values = np.atleast_2d(np.asarray(values, dtype=float))
    return [f"{key}: !!opencv-matrix", f"   rows: {values.shape[0]}", f"   cols: {values.shape[1]}", "   dt: d",
            f"   data: {_flow(values)}"]


def write_opencv_yaml(path: str | Path, intrinsics: CameraIntrinsics, *, scalars: dict | None = None,
                      matrices: dict | None = None, strings: dict | None = None) -> None:
    """Write intrinsics as ``cv2.FileStorage`` reads them (YAML with its ``%YAML:1.0`` header), atomically.

    ``image_width``, ``image_height`` (when known), ``camera_matrix`` and
    ``distortion_coefficients`` (a 1 x k ``opencv-matrix``, OpenCV's order), then the
    extra ``scalars`` (name -> number), ``matrices`` (name -> array, written as
    ``opencv-matrix`` rows x cols; a vector as one row) and ``strings`` (name -> list of
    plain ASCII words, a YAML sequence).
    """
    lines = ["%YAML:1.0", "---"]
    if intrinsics.width and intrinsics.height:
        lines += [f"image_width: {int(intrinsics.width)}", f"image_height: {int(intrinsics.height)}"]
    lines += _opencv_matrix("camera_matrix", intrinsics.K)
    lines += _opencv_matrix("distortion_coefficients", intrinsics.distortion.reshape(1, -1))
    for key, value in (scalars or {}).items():
        lines.append(f"{key}: {float(value)!r}")
    for key, value in (matrices or {}).items():
        lines += _opencv_matrix(key, value)
    for key, words in (strings or {}).items():
        lines.append(f"{key}: [" + ", ".join(f'"{word}"' for word in words) + "]")
    atomic_write_text(path, "\n".join(lines) + "\n")


IMAGE_DIGESTS_KEY = "calibration_image_digests"
"""``camtip intrinsics``' OpenCV YAML: the digests (:func:`image_digest`) of the images it was fitted to."""


def image_digest(path: str | Path) -> str:
    """The first 16 hex digits of the SHA-256 of a file's bytes (to recognise an image whatever its name)."""
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def read_image_digests(path: str | Path) -> set[str]:
    """The digests of the images an intrinsics file was calibrated from (empty when it does not say)."""
    text = read_text(path, CameraModelError)
    if text.lstrip().startswith("<"):
        return set()
    words = _parse_yaml(text, str(path)).get(IMAGE_DIGESTS_KEY) or []
    return {str(word) for word in words} if isinstance(words, list) else set()


def _xml_text(text: str) -> str:
    return "".join(c for c in str(text) if c.isprintable()).replace("&", "&amp;").replace("<", "&lt;")
