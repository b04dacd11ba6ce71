"""Calibration boards: their layout and their corners in the board frame ``o``.

Two kinds of board, as OpenCV knows them:

- **chessboard**: ``columns x rows`` *inner* corners (a board of ``(columns + 1) x
  (rows + 1)`` squares of side ``square_m``). The board frame ``o`` has its origin at the
  first inner corner, ``x`` along a row of ``columns`` corners, ``y`` along a column of
  ``rows`` corners, ``z = x × y`` into the board (away from a camera that sees its
  printed face). Corner ``k`` (OpenCV's row-major order, the order
  ``cv2.findChessboardCorners`` returns) sits at
  ``(k % columns, k // columns, 0) * square_m``: the object points of OpenCV's
  calibration samples and of ViSP's chessboard tutorials. The square that touches the
  first inner corner from outside (the board's corner square at ``x < 0, y < 0``) is
  black: with one of ``columns``, ``rows`` even and the other odd (9 x 6, OpenCV's
  example) this makes the frame unambiguous under a half turn of the board, and
  :func:`camtip.vision.detect.detect_board` uses it. A board with both counts even or
  both odd looks the same after a half turn (:attr:`BoardSpec.half_turn_symmetric`):
  its corners are then taken in OpenCV's order, and the frame jumps by 180 degrees about
  ``z`` between two images whose views differ by more than a quarter turn about the
  optical axis; such a pose looks grossly wrong to a hand-eye estimate.
- **charuco**: ``columns x rows`` *squares* with ArUco markers of side ``marker_m`` in
  the white squares, from the predefined dictionary ``dictionary`` (OpenCV's name, e.g.
  ``DICT_5X5_100``), in OpenCV's layout (``cv2.aruco.CharucoBoard``, OpenCV >= 4.6; the
  top-left square black, marker 0 in the second square of the first row). The frame is
  OpenCV's: origin at the board's outer corner (the top-left corner of the generated
  image), ``x`` along the first row, ``y`` down the columns, ``z`` into the board. The
  ``(columns - 1) x (rows - 1)`` inner corners have ids ``k`` in row-major order, at
  ``((k % (columns - 1)) + 1, (k // (columns - 1)) + 1, 0) * square_m``
  (``CharucoBoard.getChessboardCorners``). The markers name the corners, so a partial
  view is usable.
- **circles**: ``columns x rows`` dark circles (``columns`` per row), OpenCV's circle grids
  (``cv2.findCirclesGrid``). Symmetric: circle ``k`` at ``(k % columns, k // columns, 0) *
  spacing``. Asymmetric (``asymmetric=True``, OpenCV's ``CALIB_CB_ASYMMETRIC_GRID``): the
  rows are ``spacing`` apart, the circles of a row ``2 spacing`` apart, the odd rows
  shifted by ``spacing``: circle ``k`` at ``(2 (k % columns) + (k // columns) % 2, k //
  columns, 0) * spacing``, the object points of OpenCV's calibration sample
  (``samples/cpp/calibration.cpp``, ``calcChessboardCorners``). The frame is the
  chessboard's: origin at circle 0, ``z`` into the board. The printed circles have a
  diameter of ``0.4 spacing`` (``circle_radius_m``; rendering only: the centres are what
  is measured).
- **aprilgrid**: Kalibr's AprilGrid (``aslam_cameras_april``,
  ``GridCalibrationTargetAprilgrid``): ``columns x rows`` AprilTags 36h11 (``tagCols x
  tagRows``) of side ``square_m`` (``tagSize``, the black square edge to edge, with
  Kalibr's 2-bit black border), ``spacing_ratio * square_m`` apart (``tagSpacing``).
  Kalibr's frame and point ids: origin at the bottom-left corner of tag 0, ``x`` along a
  row of tags, ``y`` up the printed target (tag ``t`` in tag row ``t // columns`` from the
  bottom, column ``t % columns``), ``z = x × y`` *out of* the printed face (towards a
  camera that sees it). Kalibr's corner grid has ``2 rows x 2 columns`` points, point
  ``r * 2 columns + c`` at ``((c // 2)(1 + spacing_ratio) + c % 2, (r // 2)(1 +
  spacing_ratio) + r % 2, 0) * square_m``; tag ``t``'s corners bottom-left, bottom-right,
  top-right, top-left are points ``b, b + 1, b + 2 columns + 1, b + 2 columns`` with
  ``b = (t // columns) 4 columns + 2 (t % columns)``. Kalibr's print adds a black square
  of the gap's side at every crossing of the gaps, touching the tags' corners
  (:func:`camtip.vision.render.board_texture` draws them).
- **marker**: one ArUco (or AprilTag) marker of side ``square_m`` from ``dictionary``, id
  ``marker_id`` (any single marker of the dictionary when None). OpenCV's frame of a
  marker (``SOLVEPNP_IPPE_SQUARE``, ``aruco_ros``): origin at its centre, ``x`` to the
  right, ``y`` up the marker, ``z`` out of it; corners 0-3 (top-left, top-right,
  bottom-right, bottom-left: OpenCV's detection order) at ``(-1, 1), (1, 1), (1, -1),
  (-1, -1) * square_m / 2``. Four corners only: a pose from one marker is several times
  less certain than from a board of the same size (:data:`MARKER_WARNING`).
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass

import numpy as np

from ..errors import InputError


class BoardError(InputError):
    """A board description (kind, size, square, marker, dictionary) cannot be used."""


KINDS = ("chessboard", "charuco", "circles", "aprilgrid", "marker")

APRILGRID_DICTIONARY = "DICT_APRILTAG_36h11"
"""The AprilTag family of Kalibr's AprilGrid."""

APRILGRID_BORDER_BITS = 2
"""Kalibr's AprilGrid tags have a black border two bits wide (``blackTagBorder``)."""

CIRCLE_DIAMETER_RATIO = 0.4
"""Printed circle diameter over the grid spacing (OpenCV's ``gen_pattern.py``: radius = spacing / 5)."""

MARKER_WARNING = ("one marker gives 4 corners: its pose is several times less certain than a board's of the same "
                  "size (a 9x6 chessboard gives 54), and it may flip between two nearly equal solutions on views "
                  "facing it; prefer a board")

DICTIONARIES: dict[str, int] = {
    **{f"DICT_{bits}X{bits}_{count}": count for bits in (4, 5, 6, 7) for count in (50, 100, 250, 1000)},
    "DICT_ARUCO_ORIGINAL": 1024,
    "DICT_APRILTAG_16h5": 30,
    "DICT_APRILTAG_25h9": 35,
    "DICT_APRILTAG_36h10": 2320,
    "DICT_APRILTAG_36h11": 587,
    "DICT_ARUCO_MIP_36h12": 250,
}
"""OpenCV's predefined ArUco dictionaries (``cv2.aruco.DICT_*``) and their marker counts."""


@dataclass(frozen=True)
class BoardSpec:
    """A calibration target (module notes for each kind's layout and frame).

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    columns, rows : int
        Chessboard: inner corners along ``x`` and along ``y``. ChArUco: squares. Circles:
        circles per row and rows. AprilGrid: tags along ``x`` and along ``y``. Marker: 1, 1.
    square_m : float
        Chessboard, ChArUco: side of a square. Circles: the grid spacing. AprilGrid: the
        tag side. Marker: the marker side. m.
    marker_m : float or None
        ChArUco only: side of a marker, m (smaller than ``square_m``).
    dictionary : str or None
        ChArUco, AprilGrid and marker: OpenCV's name of the predefined dictionary, e.g.
        ``DICT_5X5_100``.
    asymmetric : bool
        Circles: OpenCV's asymmetric grid.
    spacing_ratio : float or None
        AprilGrid: the gap between tags over the tag side (Kalibr's ``tagSpacing``).
    marker_id : int or None
        Marker: the id to find (None: any single marker of the dictionary).

    Build one with :meth:`chessboard`, :meth:`charuco`, :meth:`circles`,
    :meth:`aprilgrid`, :meth:`marker` or :func:`make_board`, which validate.
    """

    kind: str
    columns: int
    rows: int
    square_m: float
    marker_m: float | None = None
    dictionary: str | None = None
    asymmetric: bool = False
    spacing_ratio: float | None = None
    marker_id: int | None = None

    @classmethod
    def chessboard(cls, columns: int, rows: int, square_m: float) -> BoardSpec:
        """A chessboard of ``columns x rows`` inner corners, squares of ``square_m`` metres."""
        _check_count("inner corners", columns, rows, minimum=3)
        return cls("chessboard", int(columns), int(rows), _check_length("square", square_m))

    @classmethod
    def charuco(cls, columns: int, rows: int, square_m: float, marker_m: float, dictionary: str) -> BoardSpec:
        """A ChArUco board of ``columns x rows`` squares with ``marker_m`` markers of ``dictionary``."""
        _check_count("squares", columns, rows, minimum=3)
        square = _check_length("square", square_m)
        marker = _check_length("marker", marker_m)
        if marker >= square:
            raise BoardError("the marker must be smaller than the square", expected=f"marker < {square} m",
                             found=f"marker {marker} m")
        name = _dictionary_with(dictionary, (columns * rows) // 2, "white squares")
        return cls("charuco", int(columns), int(rows), square, marker, name)

    @classmethod
    def circles(cls, columns: int, rows: int, spacing_m: float, *, asymmetric: bool = False) -> BoardSpec:
        """A grid of ``columns`` circles per row times ``rows`` rows, ``spacing_m`` apart (module notes)."""
        _check_count("circles", columns, rows, minimum=3 if not asymmetric else 2)
        return cls("circles", int(columns), int(rows), _check_length("spacing", spacing_m), asymmetric=bool(asymmetric))

    @classmethod
    def aprilgrid(cls, columns: int, rows: int, tag_m: float, spacing_ratio: float) -> BoardSpec:
        """Kalibr's AprilGrid of ``columns x rows`` tags of side ``tag_m``, gaps of ``spacing_ratio * tag_m``."""
        _check_count("tags", columns, rows, minimum=1)
        if columns * rows < 2:
            raise BoardError("an AprilGrid needs at least 2 tags", expected="tagCols x tagRows >= 2",
                             found=f"{columns}x{rows}")
        ratio = _check_ratio(spacing_ratio)
        name = _dictionary_with(APRILGRID_DICTIONARY, columns * rows, "tags")
        return cls("aprilgrid", int(columns), int(rows), _check_length("tag", tag_m), dictionary=name,
                   spacing_ratio=ratio)

    @classmethod
    def marker(cls, side_m: float, dictionary: str, marker_id: int | None = None) -> BoardSpec:
        """One marker of ``dictionary`` of side ``side_m`` (id ``marker_id``, or any)."""
        name = dictionary_name(dictionary)
        if marker_id is not None:
            if isinstance(marker_id, bool) or not isinstance(marker_id, (int, np.integer)) \
                    or not 0 <= marker_id < DICTIONARIES[name]:
                raise BoardError("bad marker id", expected=f"a whole number from 0 to {DICTIONARIES[name] - 1} "
                                 f"({name})", found=repr(marker_id))
            marker_id = int(marker_id)
        return cls("marker", 1, 1, _check_length("marker", side_m), dictionary=name, marker_id=marker_id)

    @property
    def corner_count(self) -> int:
        """Number of features (corners, circle centres) the target carries."""
        if self.kind == "charuco":
            return (self.columns - 1) * (self.rows - 1)
        if self.kind == "aprilgrid":
            return 4 * self.columns * self.rows
        if self.kind == "marker":
            return 4
        return self.columns * self.rows

    @property
    def feature_name(self) -> str:
        """What the features are called in messages and figures: ``corners`` or ``circle centres``."""
        return "circle centres" if self.kind == "circles" else "corners"

    @property
    def half_turn_symmetric(self) -> bool:
        """True for a grid whose pattern is the same after a half turn (see the module notes)."""
        if self.kind == "chessboard":
            return (self.columns + self.rows) % 2 == 0
        if self.kind == "circles":
            return not self.asymmetric or self.rows % 2 == 0
        return False

    @property
    def corner_grid(self) -> tuple[int, int]:
        """Features along ``x`` and along ``y`` (chessboard, ChArUco, circles, AprilGrid)."""
        if self.kind == "charuco":
            return self.columns - 1, self.rows - 1
        if self.kind == "aprilgrid":
            return 2 * self.columns, 2 * self.rows
        return self.columns, self.rows

    @property
    def circle_radius_m(self) -> float:
        """Circles: the printed circles' radius, m."""
        return 0.5 * CIRCLE_DIAMETER_RATIO * self.square_m

    @property
    def border_bits(self) -> int:
        """The black border of the markers, in bits (AprilGrid: Kalibr's 2; other markers: OpenCV's 1)."""
        return APRILGRID_BORDER_BITS if self.kind == "aprilgrid" else 1

    def object_points(self) -> np.ndarray:
        """Every feature in the board frame ``o``, by id, shape (corner_count, 3), m."""
        if self.kind == "marker":
            half = 0.5 * self.square_m
            return np.array([[-half, half, 0.0], [half, half, 0.0], [half, -half, 0.0], [-half, -half, 0.0]])
        along_x, along_y = self.corner_grid
        k = np.arange(along_x * along_y)
        column, row = k % along_x, k // along_x
        if self.kind == "aprilgrid":
            pitch = 1.0 + self.spacing_ratio
            x, y = (column // 2) * pitch + column % 2, (row // 2) * pitch + row % 2
        elif self.kind == "circles" and self.asymmetric:
            x, y = 2 * column + row % 2, row
        else:
            offset = 1.0 if self.kind == "charuco" else 0.0
            x, y = column + offset, row + offset
        return np.column_stack([x * self.square_m, y * self.square_m, np.zeros(len(k))])

    def tag_corner_ids(self) -> np.ndarray:
        """AprilGrid: the point ids of each tag's corners in OpenCV's detection order (top-left,
        top-right, bottom-right, bottom-left of the upright tag), shape (tags, 4)."""
        tags = np.arange(self.columns * self.rows)
        base = (tags // self.columns) * 4 * self.columns + 2 * (tags % self.columns)
        width = 2 * self.columns
        return np.column_stack([base + width, base + width + 1, base + 1, base])

    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        """The printed pattern's outer edges in ``o``: (min xy, max xy), m, each shape (2,)."""
        if self.kind == "chessboard":
            low = np.array([-self.square_m, -self.square_m])
            return low, low + self.square_m * np.array([self.columns + 1, self.rows + 1])
        if self.kind == "charuco":
            return np.zeros(2), self.square_m * np.array([self.columns, self.rows], dtype=float)
        if self.kind == "circles":
            points = self.object_points()[:, :2]
            spacing = self.square_m
            return points.min(axis=0) - spacing, points.max(axis=0) + spacing
        if self.kind == "aprilgrid":  # with the black squares at the gaps' crossings
            gap = self.spacing_ratio * self.square_m
            return np.full(2, -gap), self.object_points()[:, :2].max(axis=0) + gap
        half = 0.5 * self.square_m
        return np.array([-half, -half]), np.array([half, half])

    @property
    def faces_negative_z(self) -> bool:
        """True when a camera seeing the printed face is on the ``z < 0`` side of ``o`` (``z`` into the
        board: chessboard, ChArUco, circles); False for Kalibr's and OpenCV's marker frames (``z`` out)."""
        return self.kind in ("chessboard", "charuco", "circles")

    def describe(self) -> str:
        """One line for a summary, e.g. ``chessboard 9x6 inner corners, 27 mm squares``."""
        mm = 1e3 * self.square_m
        if self.kind == "chessboard":
            return f"chessboard {self.columns}x{self.rows} inner corners, {mm:g} mm squares"
        if self.kind == "charuco":
            return (f"ChArUco {self.columns}x{self.rows} squares of {mm:g} mm, "
                    f"{1e3 * self.marker_m:g} mm markers {self.dictionary}")
        if self.kind == "circles":
            grid = "asymmetric" if self.asymmetric else "symmetric"
            return f"{grid} circle grid {self.columns}x{self.rows}, {mm:g} mm spacing"
        if self.kind == "aprilgrid":
            return f"AprilGrid {self.columns}x{self.rows} tags of {mm:g} mm, spacing {self.spacing_ratio:g}"
        which = "any id" if self.marker_id is None else f"id {self.marker_id}"
        return f"marker {self.dictionary} {which}, {mm:g} mm"


def _check_count(what: str, columns, rows, *, minimum: int) -> None:
    for value in (columns, rows):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
            raise BoardError(f"bad board size ({what})", expected=f"two whole numbers >= {minimum}",
                             found=f"{columns}x{rows}")


def _check_length(what: str, value) -> float:
    try:
        length = float(value)
    except (TypeError, ValueError):
        length = math.nan
    if isinstance(value, bool) or not math.isfinite(length) or length <= 0 or length > 10:
        raise BoardError(f"bad {what} side", expected="a length in metres, > 0 (e.g. 0.027)", found=repr(value))
    return length


def _check_ratio(value) -> float:
    try:
        ratio = float(value)
    except (TypeError, ValueError):
        ratio = math.nan
    if isinstance(value, bool) or not math.isfinite(ratio) or ratio <= 0 or ratio > 10:
        raise BoardError("bad tag spacing", expected="the gap between tags over the tag side, > 0 (e.g. 0.3)",
                         found=repr(value))
    return ratio


def _dictionary_with(dictionary: str, markers: int, what: str) -> str:
    """The checked name of ``dictionary``, which must hold at least ``markers`` markers."""
    name = dictionary_name(dictionary)
    if markers > DICTIONARIES[name]:
        raise BoardError(f"the board needs {markers} markers but {name} has only {DICTIONARIES[name]}",
                         expected=f"a dictionary with at least as many markers as {what}", found=name)
    return name


def dictionary_name(name: str) -> str:
    """OpenCV's spelling of a predefined ArUco dictionary name (case-insensitive match).

    Raises
    ------
    BoardError
        When ``name`` is not one of :data:`DICTIONARIES`, listing the closest names.
    """
    by_upper = {key.upper(): key for key in DICTIONARIES}
    text = str(name).strip().upper()
    if not text.startswith("DICT_"):
        text = "DICT_" + text
    if text in by_upper:
        return by_upper[text]
    close = difflib.get_close_matches(text, list(by_upper), n=4, cutoff=0.6)
    hint = ", ".join(by_upper[c] for c in close) if close else ", ".join(list(DICTIONARIES)[:6]) + ", ..."
    raise BoardError("unknown ArUco dictionary", expected=f"one of OpenCV's predefined names ({hint})",
                     found=repr(name))


_SIZE = re.compile(r"^\s*(\d+)\s*[xX×*]\s*(\d+)\s*$")


def parse_board_size(text: str) -> tuple[int, int]:
    """``"9x6"`` -> ``(9, 6)``.

    Raises
    ------
    BoardError
        When ``text`` is not two whole numbers joined by ``x``.
    """
    match = _SIZE.match(str(text))
    if not match:
        raise BoardError("bad board size", expected="COLUMNSxROWS, e.g. 9x6", found=repr(text))
    return int(match.group(1)), int(match.group(2))


OPTIONS = {"size": "--board-size", "square_m": "--square", "marker_m": "--marker-size", "dictionary": "--dictionary",
           "spacing_m": "--spacing", "asymmetric": "--asymmetric", "marker_id": "--marker-id",
           "spacing_ratio": "tagSpacing"}
"""The command-line option of each :func:`make_board` parameter (for messages)."""

_TAKES = {"chessboard": (("size", "square_m"), ()),
          "charuco": (("size", "square_m", "marker_m", "dictionary"), ()),
          "circles": (("size", "spacing_m"), ("asymmetric",)),
          "aprilgrid": (("size", "square_m", "spacing_ratio"), ()),
          "marker": (("marker_m", "dictionary"), ("marker_id",))}
"""Per kind: the parameters it needs and those it may take."""


def board_options(board: BoardSpec) -> dict[str, object]:
    """The :func:`make_board` parameters that give ``board`` back: ``make_board(board.kind, **board_options(board))``.

    Only the parameters its kind takes (:data:`_TAKES`), e.g. ``{"size": "4x11", "spacing_m": 0.02,
    "asymmetric": True}`` for an asymmetric circle grid; a plan stores them and prints them as options.
    """
    values = {"size": f"{board.columns}x{board.rows}", "square_m": board.square_m, "marker_m": board.marker_m,
              "dictionary": board.dictionary, "spacing_m": board.square_m, "asymmetric": board.asymmetric,
              "marker_id": board.marker_id, "spacing_ratio": board.spacing_ratio}
    if board.kind == "marker":
        values["marker_m"] = board.square_m  # a marker's side is its square
    needed, optional = _TAKES[board.kind]
    return {name: values[name] for name in needed + optional if values[name] not in (None, False)}


def make_board(kind: str, size: str | tuple[int, int] | None = None, square_m: float | None = None, *,
               marker_m: float | None = None, dictionary: str | None = None, spacing_m: float | None = None,
               asymmetric: bool = False, marker_id: int | None = None,
               spacing_ratio: float | None = None) -> BoardSpec:
    """A validated target from command-line style options.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    size : str or (int, int)
        ``"9x6"``: inner corners (chessboard), squares (ChArUco), circles per row x rows
        (circles), tags (AprilGrid).
    square_m : float
        Square side (chessboard, ChArUco) or tag side (AprilGrid), m.
    marker_m : float
        ChArUco: marker side; marker: its side, m.
    dictionary : str
        ChArUco, marker: OpenCV's dictionary name.
    spacing_m : float
        Circles: the grid spacing, m.
    asymmetric : bool
        Circles: OpenCV's asymmetric grid.
    marker_id : int, optional
        Marker: the id to find.
    spacing_ratio : float
        AprilGrid: Kalibr's ``tagSpacing``.

    Raises
    ------
    BoardError
        Saying which option is missing or does not apply, what was expected and found.
    """
    if kind not in KINDS:
        close = difflib.get_close_matches(str(kind), KINDS, n=1)
        raise BoardError("unknown board kind", expected=", ".join(KINDS), found=repr(kind)
                         + (f" (did you mean {close[0]}?)" if close else ""))
    given = {"size": size, "square_m": square_m, "marker_m": marker_m, "dictionary": dictionary,
             "spacing_m": spacing_m, "asymmetric": asymmetric or None, "marker_id": marker_id,
             "spacing_ratio": spacing_ratio}
    needed, optional = _TAKES[kind]
    missing = [OPTIONS[name] for name in needed if given[name] is None]
    if missing:
        raise BoardError(f"--board {kind} needs {', '.join(missing)}",
                         expected=" and ".join(OPTIONS[name] for name in needed),
                         found="; ".join(f"{OPTIONS[name]} {given[name]}" for name in needed))
    extra = [OPTIONS[name] for name, value in given.items() if value is not None and name not in needed + optional]
    if extra:
        raise BoardError(f"{', '.join(extra)} does not apply to --board {kind}",
                         expected=" and ".join(OPTIONS[name] for name in needed + optional), found=", ".join(extra))
    columns, rows = (parse_board_size(size) if isinstance(size, str) else size) if size is not None else (1, 1)
    if kind == "chessboard":
        return BoardSpec.chessboard(columns, rows, square_m)
    if kind == "charuco":
        return BoardSpec.charuco(columns, rows, square_m, marker_m, dictionary)
    if kind == "circles":
        return BoardSpec.circles(columns, rows, spacing_m, asymmetric=asymmetric)
    if kind == "aprilgrid":
        return BoardSpec.aprilgrid(columns, rows, square_m, spacing_ratio)
    return BoardSpec.marker(marker_m, dictionary, marker_id)
