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


KINDS = ("chessboard", "charuco")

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
    """A calibration board.

    Attributes
    ----------
    kind : str
        ``"chessboard"`` or ``"charuco"``.
    columns, rows : int
        Chessboard: inner corners along ``x`` and along ``y``. ChArUco: squares along ``x``
        and along ``y``.
    square_m : float
        Side of a square, m.
    marker_m : float or None
        ChArUco only: side of a marker, m (smaller than ``square_m``).
    dictionary : str or None
        ChArUco only: OpenCV's name of the predefined dictionary, e.g. ``DICT_5X5_100``.

    Build one with :meth:`chessboard`, :meth:`charuco` or :func:`make_board`, which
    validate.
    """

    kind: str
    columns: int
    rows: int
    square_m: float
    marker_m: float | None = None
    dictionary: str | None = None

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
        name = dictionary_name(dictionary)
        markers = (columns * rows) // 2
        if markers > DICTIONARIES[name]:
            raise BoardError(f"the board needs {markers} markers but {name} has only {DICTIONARIES[name]}",
                             expected="a dictionary with at least as many markers as white squares",
                             found=name)
        return cls("charuco", int(columns), int(rows), square, marker, name)

    @property
    def corner_count(self) -> int:
        """Number of corners the board carries (``columns * rows`` or ``(columns-1) * (rows-1)``)."""
        if self.kind == "chessboard":
            return self.columns * self.rows
        return (self.columns - 1) * (self.rows - 1)

    @property
    def half_turn_symmetric(self) -> bool:
        """True for a chessboard whose pattern is the same after a half turn (see the module notes)."""
        return self.kind == "chessboard" and (self.columns + self.rows) % 2 == 0

    @property
    def corner_grid(self) -> tuple[int, int]:
        """Corners along ``x`` and along ``y``."""
        if self.kind == "chessboard":
            return self.columns, self.rows
        return self.columns - 1, self.rows - 1

    def object_points(self) -> np.ndarray:
        """Every corner in the board frame ``o``, by id (row-major), shape (corner_count, 3), m."""
        along_x, along_y = self.corner_grid
        k = np.arange(along_x * along_y)
        offset = 0.0 if self.kind == "chessboard" else 1.0
        return np.column_stack([(k % along_x + offset) * self.square_m, (k // along_x + offset) * self.square_m,
                                np.zeros(len(k))])

    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        """The printed squares' outer corners in ``o``: (min xy, max xy), m, each shape (2,)."""
        if self.kind == "chessboard":
            low = np.array([-self.square_m, -self.square_m])
            return low, low + self.square_m * np.array([self.columns + 1, self.rows + 1])
        return np.zeros(2), self.square_m * np.array([self.columns, self.rows], dtype=float)

    def describe(self) -> str:
        """One line for a summary, e.g. ``chessboard 9x6 inner corners, 27 mm squares``."""
        if self.kind == "chessboard":
            return f"chessboard {self.columns}x{self.rows} inner corners, {1e3 * self.square_m:g} mm squares"
        return (f"ChArUco {self.columns}x{self.rows} squares of {1e3 * self.square_m:g} mm, "
                f"{1e3 * self.marker_m:g} mm markers {self.dictionary}")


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


def make_board(kind: str, size: str | tuple[int, int], square_m: float, *, marker_m: float | None = None,
               dictionary: str | None = None) -> BoardSpec:
    """A validated board from command-line style options.

    Parameters
    ----------
    kind : str
        ``"chessboard"`` or ``"charuco"``.
    size : str or (int, int)
        ``"9x6"``: inner corners for a chessboard, squares for a ChArUco board.
    square_m : float
        Square side, m.
    marker_m, dictionary : optional
        Required for ``charuco``, refused for ``chessboard``.

    Raises
    ------
    BoardError
        Saying which option is wrong, what was expected and found.
    """
    if kind not in KINDS:
        close = difflib.get_close_matches(str(kind), KINDS, n=1)
        raise BoardError("unknown board kind", expected=" or ".join(KINDS), found=repr(kind)
                         + (f" (did you mean {close[0]}?)" if close else ""))
    columns, rows = parse_board_size(size) if isinstance(size, str) else size
    if kind == "chessboard":
        if marker_m is not None or dictionary is not None:
            raise BoardError("a chessboard has no markers", expected="no marker size nor dictionary",
                             found=f"marker {marker_m}, dictionary {dictionary}")
        return BoardSpec.chessboard(columns, rows, square_m)
    if marker_m is None or dictionary is None:
        raise BoardError("a ChArUco board needs its marker size and dictionary",
                         expected="a marker side (m) and a dictionary name such as DICT_5X5_100",
                         found=f"marker {marker_m}, dictionary {dictionary}")
    return BoardSpec.charuco(columns, rows, square_m, marker_m, dictionary)
