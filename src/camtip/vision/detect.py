"""Board corners in an image, sub-pixel, matched to the board frame.

- **chessboard**: ``cv2.findChessboardCorners`` then ``cv2.cornerSubPix``
  (``method="classic"``, what ViSP's tutorials call) or ``cv2.findChessboardCornersSB``
  (OpenCV's sector-based detector with its own sub-pixel refinement, ``method="sb"``);
  by default (``"auto"``) the classic one, and the sector-based one when it fails: on
  rendered images the classic corners are the more accurate (bias < 0.005 px, against
  about 0.015 px) and 50 times faster, the sector-based detector finds boards in harder
  images. Either must find the whole ``columns x rows`` grid: a board
  partly hidden or partly out of the image is *not found*, with the reason. The corners
  are then put in the board's order (see :mod:`camtip.vision.boards`): the grid's
  handedness so that ``z`` of ``o`` points away from the camera, and, for a board that
  is not symmetric under a half turn, the colours of its squares (the corner square at
  the origin is black), so that the frame does not depend on how the camera is turned.
- **charuco**: ``cv2.aruco.CharucoDetector`` (markers, then the chessboard corners
  between them, refined to sub-pixel); the marker ids name the corners, so a partial
  view counts when it has at least ``min_corners`` corners (default
  :data:`MIN_CHARUCO_CORNERS`) that do not all lie on one line.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._extras import require
from .boards import BoardSpec

MIN_CHARUCO_CORNERS = 6
"""Fewest ChArUco corners for a pose: 4 determine it; 6 leave 6 degrees of freedom to check it."""

METHODS = ("auto", "classic", "sb")


@dataclass(frozen=True, eq=False)
class Detection:
    """The corners of a board found in one image.

    Attributes
    ----------
    found : bool
    image_points : ndarray, shape (M, 2)
        Corner positions, pixels (OpenCV's convention: pixel centres at integers).
    object_points : ndarray, shape (M, 3)
        The same corners in the board frame ``o``, m (``z = 0``).
    ids : ndarray of int, shape (M,)
        Corner ids (:meth:`BoardSpec.object_points` rows).
    reason : str
        Why the board was not found ("" when found).
    """

    found: bool
    image_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    object_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    reason: str = ""

    @classmethod
    def not_found(cls, reason: str) -> Detection:
        """A detection without corners, saying why."""
        return cls(False, reason=reason)


def detect_board(image: np.ndarray, board: BoardSpec, *, method: str = "auto",
                 min_corners: int = MIN_CHARUCO_CORNERS) -> Detection:
    """Find ``board`` in a grayscale image.

    Parameters
    ----------
    image : ndarray of uint8, shape (H, W) (or (H, W, 3), BGR, converted to gray)
    board : BoardSpec
    method : str
        Chessboard detector: ``"auto"`` (default), ``"classic"`` or ``"sb"`` (module notes).
    min_corners : int
        ChArUco: fewest corners to accept a partial view.

    Returns
    -------
    Detection
        ``found`` False with a ``reason`` when the board is not (wholly) found.

    Raises
    ------
    ValueError
        For an array that is not an 8-bit image, or an unknown method.
    """
    gray = _gray(image)
    if board.kind == "chessboard":
        if method not in METHODS:
            raise ValueError(f"unknown chessboard detector {method!r}: expected one of {METHODS}")
        return _detect_chessboard(gray, board, method)
    return _detect_charuco(gray, board, max(int(min_corners), 4))


def _gray(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.dtype != np.uint8:
        raise ValueError(f"expected an 8-bit image, got dtype {image.dtype}")
    if image.ndim == 3 and image.shape[2] in (3, 4):
        cv2 = require("cv2", "images")

        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    if image.ndim != 2:
        raise ValueError(f"expected a grayscale image (H, W), got shape {image.shape}")
    return np.ascontiguousarray(image)


def _detect_chessboard(gray: np.ndarray, board: BoardSpec, method: str) -> Detection:
    cv2 = require("cv2", "images")

    pattern = (board.columns, board.rows)
    found, corners = False, None
    if method in ("auto", "classic"):
        flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
        found, corners = cv2.findChessboardCorners(gray, pattern, flags=flags)
        refine = found
    if not found and method in ("auto", "sb"):
        flags = cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
        found, corners = cv2.findChessboardCornersSB(gray, pattern, flags=flags)
        refine = False
    if not found or corners is None or len(corners) != board.corner_count:
        return Detection.not_found(
            f"no complete {board.columns}x{board.rows} grid of inner corners (the board is absent, partly hidden "
            "or out of the image, or too blurred)")
    grid = corners.reshape(board.rows, board.columns, 2).astype(np.float64)
    if refine:
        grid = _refine_classic(gray, grid)
    misfit = _worst_misfit(grid)
    if misfit is not None:
        return Detection.not_found(misfit)
    grid = _canonical_order(gray, grid, board)
    points = grid.reshape(-1, 2)
    ids = np.arange(board.corner_count)
    return Detection(True, points, board.object_points()[ids], ids)


def chessboard_size_in(image: np.ndarray) -> tuple[int, int] | None:
    """The inner corners ``(more, fewer)`` of the chessboard in ``image``, whatever its size, or None.

    OpenCV's sector-based detector asked for a 3 x 3 grid with ``CALIB_CB_LARGER`` returns
    the whole grid it finds around one (about 0.3 s for 640 x 480 pixels): what a user's
    ``--board-size`` should have said, for a message when the board is not found.
    """
    cv2 = require("cv2", "images")

    gray = _gray(image)
    try:
        found, corners, meta = cv2.findChessboardCornersSBWithMeta(
            gray, (3, 3), cv2.CALIB_CB_LARGER | cv2.CALIB_CB_NORMALIZE_IMAGE)
    except (AttributeError, cv2.error):  # an OpenCV without the detector
        return None
    if not found or meta is None or corners is None or meta.size != len(corners):
        return None
    return max(meta.shape), min(meta.shape)


def subpixel_half_window_px(grid: np.ndarray) -> int:
    """Half-width (pixels) of the sub-pixel window for a chessboard's corners ``grid`` (rows, columns, 2), pixels.

    A third of the closest corners' spacing, 2 to 11 pixels (:func:`_refine_classic`). A
    corner nearer the image border than this plus one pixel has its window cut by the
    border: OpenCV then misses the grid or refines the corner off its place.
    """
    spacing = min(np.linalg.norm(np.diff(grid, axis=1), axis=-1).min(),
                  np.linalg.norm(np.diff(grid, axis=0), axis=-1).min())
    return int(np.clip(spacing / 3.0, 2, 11))


def _refine_classic(gray: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """``cv2.cornerSubPix`` with a half-window of a third of the corner spacing, 2 to 11 pixels.

    11 is ViSP's tutorial's choice (a 23x23 window); a third of the spacing keeps the
    window off the neighbouring corners on small or slanted boards. On rendered images
    with noise a larger window is the less noisy (0.10 px RMS at half-window 3, 0.05 at 8).
    """
    cv2 = require("cv2", "images")

    half = subpixel_half_window_px(grid)  # a window of 2*half+1 pixels
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 50, 1e-4)
    refined = cv2.cornerSubPix(gray, grid.reshape(-1, 1, 2).astype(np.float32), (half, half), (-1, -1), criteria)
    return refined.reshape(grid.shape).astype(np.float64)


def _local_spacing(grid: np.ndarray) -> np.ndarray:
    """Per corner (rows, columns): the shortest distance to a grid neighbour, pixels."""
    along_x = np.linalg.norm(np.diff(grid, axis=1), axis=-1)
    along_y = np.linalg.norm(np.diff(grid, axis=0), axis=-1)
    spacing = np.full(grid.shape[:2], np.inf)
    spacing[:, :-1] = np.minimum(spacing[:, :-1], along_x)
    spacing[:, 1:] = np.minimum(spacing[:, 1:], along_x)
    spacing[:-1] = np.minimum(spacing[:-1], along_y)
    spacing[1:] = np.minimum(spacing[1:], along_y)
    return spacing


def misfit_tolerance_px(spacing: np.ndarray) -> np.ndarray:
    """How far a corner may sit from where its neighbours put it: 10% of the spacing, 1.5 to 3 px."""
    return np.clip(0.1 * spacing, 1.5, 3.0)


def _worst_misfit(grid: np.ndarray) -> str | None:
    """Why the grid is not a board's, or None: each corner must be where its 8 neighbours put it.

    OpenCV's detectors may complete a grid whose corner is hidden by inventing it on the
    edge of what hides it. Each corner is predicted by the homography (fitted by DLT) of
    the 3x3 block of grid points around it (shifted inwards at the grid's edges) without
    itself: a plane seen through a lens is locally a homography, so a genuine corner
    misses by the detection noise only (hundredths to tenths of a pixel), an invented one
    by pixels.
    """
    rows, columns = grid.shape[:2]
    j, i = (index.ravel() for index in np.indices((rows, columns)))
    top, left = np.clip(j - 1, 0, rows - 3), np.clip(i - 1, 0, columns - 3)
    block_j, block_i = (index.ravel() for index in np.indices((3, 3)))
    source_j, source_i = top[:, None] + block_j, left[:, None] + block_i  # (corners, 9)
    keep = (source_j != j[:, None]) | (source_i != i[:, None])
    source_j = source_j[keep].reshape(-1, 8)
    source_i = source_i[keep].reshape(-1, 8)
    target = grid[source_j, source_i]  # (corners, 8, 2)
    scale = np.linalg.norm(target - target.mean(axis=1, keepdims=True), axis=-1).mean(axis=1)[:, None, None]
    centre = target.mean(axis=1, keepdims=True)
    homographies = _dlt((source_i - i[:, None]).astype(float), (source_j - j[:, None]).astype(float),
                        (target - centre) / scale)
    predicted = homographies[:, :2, 2] / homographies[:, 2:, 2]  # the corner sits at (0, 0) in its block
    miss = np.linalg.norm(predicted * scale[:, 0] + centre[:, 0] - grid[j, i], axis=1)
    tolerance = misfit_tolerance_px(_local_spacing(grid)).ravel()
    worst = int(np.argmax(miss - tolerance))
    if not np.all(np.isfinite(miss)) or miss[worst] > tolerance[worst]:
        u, v = grid[j[worst], i[worst]]
        return (f"the corner at ({u:.0f}, {v:.0f}) px is {miss[worst]:.1f} px from where its neighbours put it "
                f"(more than {tolerance[worst]:.1f}): the board is partly hidden or a corner is misdetected")
    return None


def _dlt(x: np.ndarray, y: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Homographies (n, 3, 3) mapping points ``(x, y)`` (n, k) to ``target`` (n, k, 2), least squares (DLT)."""
    u, v = target[..., 0], target[..., 1]
    one, zero = np.ones_like(x), np.zeros_like(x)
    rows_u = np.stack([x, y, one, zero, zero, zero, -u * x, -u * y, -u], axis=-1)
    rows_v = np.stack([zero, zero, zero, x, y, one, -v * x, -v * y, -v], axis=-1)
    system = np.concatenate([rows_u, rows_v], axis=1)  # (n, 2k, 9)
    return np.linalg.svd(system)[2][:, -1].reshape(-1, 3, 3)


def _canonical_order(gray: np.ndarray, grid: np.ndarray, board: BoardSpec) -> np.ndarray:
    """The detected grid (rows, columns, 2) in the board's own order (module notes)."""
    along_x = grid[0, -1] - grid[0, 0]
    along_y = grid[-1, 0] - grid[0, 0]
    if along_x[0] * along_y[1] - along_x[1] * along_y[0] < 0:  # left-handed in the image: z towards the camera
        grid = grid[:, ::-1]
    if not board.half_turn_symmetric and _square_contrast(gray, grid) < 0:
        grid = grid[::-1, ::-1]
    return grid


def _square_contrast(gray: np.ndarray, grid: np.ndarray) -> float:
    """Mean grey of the squares that should be white minus that of those that should be black.

    Square ``(i, j)`` lies between corner columns ``i, i+1`` and rows ``j, j+1``; it is
    black when ``i + j`` is even (the corner square at the origin, diagonal to square
    (0, 0), is black too). Each square is sampled at 9 points around its centre.
    """
    cv2 = require("cv2", "images")

    weights = np.linspace(0.3, 0.7, 3)
    a, b = np.meshgrid(weights, weights)
    a, b = a.ravel()[:, None, None, None], b.ravel()[:, None, None, None]
    p00, p01, p10, p11 = grid[:-1, :-1], grid[:-1, 1:], grid[1:, :-1], grid[1:, 1:]
    samples = (1 - a) * (1 - b) * p00 + a * (1 - b) * p01 + (1 - a) * b * p10 + a * b * p11  # (9, rows-1, cols-1, 2)
    values = cv2.remap(gray.astype(np.float32), samples[..., 0].reshape(1, -1).astype(np.float32),
                       samples[..., 1].reshape(1, -1).astype(np.float32), cv2.INTER_LINEAR)
    grey = values.reshape(samples.shape[:-1]).mean(axis=0)
    j, i = np.indices(grey.shape)
    black = (i + j) % 2 == 0
    return float(grey[~black].mean() - grey[black].mean())


def charuco_board(board: BoardSpec):
    """The ``cv2.aruco.CharucoBoard`` of a ChArUco :class:`BoardSpec`."""
    cv2 = require("cv2", "images")

    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, board.dictionary))
    return cv2.aruco.CharucoBoard((board.columns, board.rows), board.square_m, board.marker_m, dictionary)


def _detect_charuco(gray: np.ndarray, board: BoardSpec, min_corners: int) -> Detection:
    cv2 = require("cv2", "images")

    parameters = cv2.aruco.DetectorParameters()
    parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector = cv2.aruco.CharucoDetector(charuco_board(board), cv2.aruco.CharucoParameters(), parameters)
    corners, ids, _, marker_ids = detector.detectBoard(gray)
    markers = 0 if marker_ids is None else len(marker_ids)
    count = 0 if ids is None else len(ids)
    if count < min_corners:
        return Detection.not_found(f"{count} ChArUco corners found ({markers} markers), fewer than {min_corners}")
    ids = ids.reshape(-1).astype(int)
    order = np.argsort(ids)
    ids = ids[order]
    points = corners.reshape(-1, 2).astype(np.float64)[order]
    object_points = board.object_points()[ids]
    spread = np.linalg.svd(object_points[:, :2] - object_points[:, :2].mean(axis=0), compute_uv=False)
    if spread[-1] < 0.5 * board.square_m:
        return Detection.not_found(f"the {count} ChArUco corners found lie on one line: the pose is not determined")
    return Detection(True, points, object_points, ids)
