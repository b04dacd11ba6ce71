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
- **circles**: ``cv2.findCirclesGrid`` (its blob detector: dark discs on a light
  background; symmetric or ``CALIB_CB_ASYMMETRIC_GRID``), each centre then refined to the
  centroid of the disc's ink in a window around it (the blob detector's centres are those
  of thresholded blobs, noisier). The whole grid must be found. The order OpenCV gives is
  then checked against the board: of the grid's symmetries (half turn, mirror, and for a
  square grid the quarter turns), the one whose homography from the board fits the centres
  and keeps ``z`` into the board is kept; an asymmetric grid with an odd number of rows
  has one, a symmetric grid (or an even number of rows) two (four for a square grid) that
  fit equally: the one whose ``x`` axis points most to the right in the image, so that the
  frame flips by half a turn between two views whose rolls about the optical axis differ
  by more than a quarter turn (as for a chessboard with both counts odd or even).
- **aprilgrid**, **marker**: ``cv2.aruco.ArucoDetector`` with the dictionary (AprilGrid:
  AprilTag 36h11 with Kalibr's 2-bit border, and a second pass with a higher threshold
  constant for the tags whose corners merge with Kalibr's black squares,
  :data:`THRESHOLD_CONSTANTS`), then the corners refined (:func:`refine_marker_corners`). OpenCV >= 5 gives an AprilTag's corners in the ArUco order
  (top-left, top-right, bottom-right, bottom-left of the tag as printed by the AprilTag
  project); OpenCV 4 generated and detected its AprilTags turned by half a turn
  (opencv/opencv pull request 28823), undone here (:func:`marker_image_turns`). The
  AprilGrid's tags name its corners (Kalibr's ids, :meth:`BoardSpec.tag_corner_ids`):
  a partial view counts with at least :data:`MIN_APRILGRID_TAGS` tags; a tag id beyond
  the grid or seen twice (a tag that is not the grid's) is left out with the rest of the
  view counted. A marker: exactly one marker of the dictionary (or of the id asked for).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._extras import require
from .boards import BoardSpec

MIN_CHARUCO_CORNERS = 6
"""Fewest ChArUco corners for a pose: 4 determine it; 6 leave 6 degrees of freedom to check it."""

MIN_APRILGRID_TAGS = 2
"""Fewest AprilGrid tags for a pose: 8 corners, not on one line."""

THRESHOLD_CONSTANTS = (7, 25)
"""``adaptiveThreshConstant`` of OpenCV's marker detector, one pass each (AprilGrid: both; markers: the
first, OpenCV's default). Kalibr's black squares touch the tags' corners: at OpenCV's 7 grey levels
the thresholded tag and squares merge and half the tags of a rendered grid are missed; at 25 none."""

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
    circle_radius_m : float
        Circle grids: the circles' radius, m (their image is an ellipse whose centre is not
        the image of the circle's centre: :func:`camtip.vision.pnp.board_pose` models it);
        0 for corners.
    feature_covariance : ndarray, shape (2M, 2M), or None
        The shape of the features' noise covariance, rows ``u_0, v_0, u_1, ...`` (for a unit
        noise of the measurements they are computed from; :mod:`camtip.vision.pnp` scales
        it): marker corners are intersections of fitted lines, so the corners of one marker
        are correlated (:func:`refine_marker_corners`). None: independent, isotropic.
    """

    found: bool
    image_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    object_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    reason: str = ""
    circle_radius_m: float = 0.0
    feature_covariance: np.ndarray | None = None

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
    if board.kind == "circles":
        return _detect_circles(gray, board)
    if board.kind == "aprilgrid":
        return _detect_aprilgrid(gray, board)
    if board.kind == "marker":
        return _detect_marker(gray, board)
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
    spacing = min(np.linalg.norm(np.diff(grid, axis=axis), axis=-1).min() for axis in (0, 1) if grid.shape[axis] > 1)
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


# --- circle grids -----------------------------------------------------------------------

CIRCLE_RETRY_BLUR_PX = 1.0
"""When no circle grid is found, it is looked for once more in the image blurred by this (Gaussian sigma, px):
per-pixel noise of 40 grey levels (``camtip simulate --plan``'s images) hides every grid from the blob detector."""


def _detect_circles(gray: np.ndarray, board: BoardSpec) -> Detection:
    cv2 = require("cv2", "images")

    flags = cv2.CALIB_CB_ASYMMETRIC_GRID if board.asymmetric else cv2.CALIB_CB_SYMMETRIC_GRID
    found, centres = cv2.findCirclesGrid(gray, (board.columns, board.rows), flags=flags)
    if not found:  # pixel noise splits the blob detector's thresholded discs; the centroids below use the original
        smoothed = cv2.GaussianBlur(gray, (0, 0), CIRCLE_RETRY_BLUR_PX)
        found, centres = cv2.findCirclesGrid(smoothed, (board.columns, board.rows), flags=flags)
    if not found or centres is None or len(centres) != board.corner_count:
        kind = "asymmetric" if board.asymmetric else "symmetric"
        return Detection.not_found(
            f"no complete {kind} {board.columns}x{board.rows} grid of circles (the board is absent, partly hidden "
            "or out of the image, or too blurred; CxR counts circles per row x rows)")
    points = centres.reshape(-1, 2).astype(np.float64)
    order = _grid_order(points, board)
    if order is None:
        return Detection.not_found("the circles found do not fit the board's grid (a wrong --board-size or "
                                   "--asymmetric?)")
    points = _refine_centroids(gray, points[order])
    ids = np.arange(board.corner_count)
    return Detection(True, points, board.object_points(), ids, circle_radius_m=board.circle_radius_m)


def _grid_symmetries(columns: int, rows: int) -> list[np.ndarray]:
    """Permutations of the row-major grid ids by the grid's symmetries, the identity first."""
    grid = np.arange(columns * rows).reshape(rows, columns)
    shapes = [grid, grid[::-1, ::-1], grid[:, ::-1], grid[::-1, :]]
    if columns == rows:
        shapes += [np.rot90(grid, 1), np.rot90(grid, 3), grid.T, grid.T[::-1, ::-1]]
    return [shape.ravel() for shape in shapes]


def _homography_fit(source_xy: np.ndarray, target_px: np.ndarray) -> tuple[float, float, np.ndarray]:
    """The DLT homography from board points to pixels: RMS misfit (px), the sign of its Jacobian's
    determinant, and the image direction (2,) of the board's ``x`` axis, both at the points' centroid."""
    centre, scale = target_px.mean(axis=0), np.linalg.norm(target_px - target_px.mean(axis=0), axis=1).mean()
    origin, unit = source_xy.mean(axis=0), np.linalg.norm(source_xy - source_xy.mean(axis=0), axis=1).mean()
    x, y = ((source_xy - origin) / unit).T
    H = _dlt(x[None], y[None], ((target_px - centre) / scale)[None])[0]
    mapped = np.column_stack([x, y, np.ones_like(x)]) @ H.T
    predicted = mapped[:, :2] / mapped[:, 2:] * scale + centre
    jacobian = (H[:2, :2] * H[2, 2] - np.outer(H[:2, 2], H[2, :2])) / H[2, 2] ** 2  # at the points' centroid
    misfit = float(np.sqrt(np.mean(np.sum((predicted - target_px) ** 2, axis=1))))
    return misfit, float(np.sign(np.linalg.det(jacobian))), jacobian[:, 0] / np.linalg.norm(jacobian[:, 0])


def _grid_order(points: np.ndarray, board: BoardSpec) -> np.ndarray | None:
    """Indices into ``points`` (OpenCV's order) giving the board's ids, or None when no symmetry fits.

    A symmetry fits when its homography misfits by less than a tenth of the smallest circle
    spacing seen in the image (a wrong pairing misses by about a spacing) and maps the board's
    ``x, y`` onto the image with ``z`` away from the camera (orientation-preserving, the image's
    ``v`` axis pointing down). Of several that fit (a pattern symmetric under a half or a quarter
    turn), the one whose ``x`` axis points most along the image's ``u``.
    """
    object_xy = board.object_points()[:, :2]
    spacing = np.min(np.linalg.norm(points[:, None] - points[None], axis=-1) + 1e9 * np.eye(len(points)))
    best, best_u = None, -np.inf
    for order in _grid_symmetries(board.columns, board.rows):
        misfit, orientation, x_axis = _homography_fit(object_xy, points[order])
        if misfit < 0.1 * spacing and orientation > 0 and x_axis[0] > best_u + 1e-9:
            best, best_u = order, x_axis[0]
    return best


def _refine_centroids(gray: np.ndarray, centres: np.ndarray, passes: int = 3) -> np.ndarray:
    """Each disc's centre as the centroid of its ink in a window around it.

    The ink of a pixel is how much darker than the paper it is, less a quarter of the disc's
    contrast (paper: the window's 90th grey percentile, disc: its 2nd), clipped at 0: the
    paper's noise then adds nothing, and a threshold that is the same all round keeps the
    centroid of a symmetric blurred disc at its centre. The window is a square of half-side
    half the distance to the nearest other centre at first; then 1.6 times the radius of the
    disc its ink shows plus 3 px of blur, at most the first (a window that reached the
    board's edge would take the background for ink). Iterated ``passes`` times, each window
    re-centred on the last centroid.
    """
    image = gray.astype(np.float64)
    distance = np.linalg.norm(centres[:, None] - centres[None], axis=-1) + 1e9 * np.eye(len(centres))
    widest = np.clip(0.5 * distance.min(axis=1), 2.0, 60.0)
    half = widest.copy()
    refined = centres.copy()
    height, width = image.shape
    for _ in range(passes):
        for k, (u, v) in enumerate(refined):
            u0, u1 = int(max(np.floor(u - half[k]), 0)), int(min(np.ceil(u + half[k]), width - 1))
            v0, v1 = int(max(np.floor(v - half[k]), 0)), int(min(np.ceil(v + half[k]), height - 1))
            window = image[v0:v1 + 1, u0:u1 + 1]
            paper, disc = np.percentile(window, [90, 2])
            ink = np.clip(paper - window - 0.25 * (paper - disc), 0.0, None)
            total = ink.sum()
            if total > 0:
                vv, uu = np.mgrid[v0:v1 + 1, u0:u1 + 1]
                refined[k] = [(ink * uu).sum() / total, (ink * vv).sum() / total]
                radius = np.sqrt(total / (0.75 * max(paper - disc, 1.0)) / np.pi)  # ink ~ 0.75 contrast inside
                half[k] = min(widest[k], 1.6 * radius + 3.0)
    return refined


# --- markers: AprilGrid and single markers ----------------------------------------------

def aruco_dictionary(name: str):
    """OpenCV's predefined ArUco dictionary ``name`` (e.g. ``DICT_APRILTAG_36h11``)."""
    cv2 = require("cv2", "images")

    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


def marker_image_turns(dictionary: str) -> int:
    """Quarter turns (``numpy.rot90``) from OpenCV's generated marker image to the marker as printed.

    2 for an AprilTag dictionary before OpenCV 5 (its images and corners were turned by
    half a turn from the AprilTag project's), else 0.
    """
    cv2 = require("cv2", "images")

    major = int(cv2.__version__.split(".")[0])
    return 2 if dictionary.startswith("DICT_APRILTAG") and major < 5 else 0


def _detect_markers(gray: np.ndarray, board: BoardSpec) -> tuple[list[np.ndarray], np.ndarray, list[np.ndarray]]:
    """Corners (each (4, 2), top-left first as printed), ids and corner covariances (each (8, 8),
    :func:`refine_marker_corners`) of the markers of ``board.dictionary``."""
    cv2 = require("cv2", "images")

    dictionary = aruco_dictionary(board.dictionary)
    corners, ids = [], []
    for constant in THRESHOLD_CONSTANTS if board.kind == "aprilgrid" else THRESHOLD_CONSTANTS[:1]:
        parameters = cv2.aruco.DetectorParameters()
        parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        parameters.markerBorderBits = board.border_bits
        parameters.adaptiveThreshConstant = constant
        found, found_ids, _ = cv2.aruco.ArucoDetector(dictionary, parameters).detectMarkers(gray)
        seen = set(ids)
        for quad, marker in zip(found, [] if found_ids is None else found_ids.reshape(-1).tolist()):
            if marker not in seen:  # a later pass adds the markers the earlier ones missed
                corners.append(quad)
                ids.append(marker)
    if not ids:
        return [], np.zeros(0, dtype=int), []
    ids = np.array(ids)
    shift = marker_image_turns(board.dictionary)  # rot90 turns counter-clockwise: corner order rolls by as many
    quads = np.array([np.roll(c.reshape(4, 2).astype(np.float64), -shift, axis=0) for c in corners])
    border = board.border_bits / (dictionary.markerSize + 2 * board.border_bits)  # of the marker side
    quads, covariances, whole = refine_marker_corners(gray, quads, border)
    ids = ids.astype(int)[whole]
    return list(quads[whole]), ids, list(covariances[whole])


def refine_marker_corners(gray: np.ndarray, quads: np.ndarray, border_share: float, passes: int = 6):
    """Marker corners as the intersections of the lines fitted to its four outer edges, sub-pixel.

    OpenCV's corner refinements (``cornerSubPix`` on a corner that is not a chessboard's
    saddle, the contour's lines) leave 0.2-0.5 px errors on rendered markers: the data bits
    inside the window pull them, and the ink of a convex corner is rounded by the blur. Here
    each side is sampled at 24 points between 15 and 85 % of its length (away from the
    corners), across the edge over +-``w`` pixels (``w`` 60 % of the black border, 2 to 3
    px, bicubic interpolation); the edge's offset ``e`` is read from the area under the
    profile scaled from its inner to its outer grey, ``w - e`` for a step at ``e`` whatever
    its (symmetric) blur and however the pixels sample it, unlike the crossing of the
    middle grey, biased by up to 0.07 px on edges along the pixel rows. A profile centred on
    the edge is antisymmetric about it even where the blur is wider than ``w``, so the
    passes, each centred on the last lines, converge to the edge, if more slowly (a blur of
    2 px leaves about half of the offset per pass: 6 passes); a narrow ``w`` keeps the
    noise of the area low. The corners are the
    intersections of the straight lines fitted through neighbouring sides' edge points.

    Parameters
    ----------
    gray : ndarray of uint8, shape (H, W)
    quads : ndarray, shape (N, 4, 2)
        The markers' corners in order round the marker, pixels.
    border_share : float
        The black border's width over the marker's side.
    passes : int
        Refinements, each sampling around the last lines.

    Returns
    -------
    corners : ndarray, shape (N, 4, 2)
    covariances : ndarray, shape (N, 8, 8)
        Of each marker's corners (rows ``u_0, v_0, ..., v_3``) for edge offsets of unit
        variance, independent (:func:`_corner_covariance`).
    whole : ndarray of bool, shape (N,)
        False for a marker one of whose sides shows less than 3/4 of the contrast of its
        best side (median over the side of outer minus inner grey): its border is partly
        hidden (the marker can still be decoded), and that side's line would be the edge of
        what hides it, pixels off.
    """
    cv2 = require("cv2", "images")

    image = gray.astype(np.float32)
    quads = np.asarray(quads, dtype=np.float64).copy()
    along = np.linspace(0.15, 0.85, 24)
    for _ in range(passes):
        start, end = quads, np.roll(quads, -1, axis=1)  # side k from corner k to corner k+1
        direction = end - start
        length = np.linalg.norm(direction, axis=-1, keepdims=True)
        direction = direction / length
        normal = np.stack([direction[..., 1], -direction[..., 0]], axis=-1)
        centre = quads.mean(axis=1, keepdims=True)
        outward = np.sign(np.sum(normal * (0.5 * (start + end) - centre), axis=-1, keepdims=True))
        normal = normal * outward
        width = np.clip(0.6 * border_share * length, 2.0, 3.0)  # (N, 4, 1)
        offsets = np.linspace(-1.0, 1.0, 33)
        base = start[:, :, None] + along[None, None, :, None] * (end - start)[:, :, None]  # (N, 4, S, 2)
        samples = base[..., None, :] + (width[..., None, None] * offsets[:, None]) * normal[:, :, None, None]
        grey = cv2.remap(image, samples[..., 0].reshape(-1, len(offsets)).astype(np.float32),
                         samples[..., 1].reshape(-1, len(offsets)).astype(np.float32),
                         cv2.INTER_CUBIC).reshape(samples.shape[:-1])
        inner, outer = grey[..., :3].mean(axis=-1, keepdims=True), grey[..., -3:].mean(axis=-1, keepdims=True)
        rise = (grey - inner) / np.where(np.abs(outer - inner) > 1e-6, outer - inner, 1.0)
        area = np.sum(0.5 * (rise[..., 1:] + rise[..., :-1]), axis=-1) * (offsets[1] - offsets[0])  # in units of w
        shift = (1.0 - area) * width[..., 0, None]  # a step at e has area w - e over [-w, w]
        points = base + shift[..., None] * normal[:, :, None]
        quads = _intersect_sides(points)
    contrast = np.median((outer - inner)[..., 0], axis=-1)  # (N, 4)
    whole = contrast.min(axis=1) >= 0.75 * contrast.max(axis=1)
    return quads, _corner_covariance(quads, along), whole


def _corner_covariance(quads: np.ndarray, along: np.ndarray) -> np.ndarray:
    """The covariance (N, 8, 8) of the corners of each quad (N, 4, 2) found as intersections of lines fitted
    to edge offsets of unit variance sampled at fractions ``along`` of each side.

    Side ``k`` (corner ``k`` to ``k + 1``) is the line ``offset = a_k + b_k (s - mean s)`` along
    its normal ``n_k``; its fit gives ``var a_k = 1 / S`` and ``var b_k = 1 / sum (s - mean s)^2``,
    independent. Corner ``k`` solves ``n_{k-1} . dc = offset_{k-1}(s at the corner)`` and
    ``n_k . dc = offset_k(s at the corner)``: a linear map of the four sides' ``(a, b)``.
    """
    count = len(quads)
    start, end = quads, np.roll(quads, -1, axis=1)
    length = np.linalg.norm(end - start, axis=-1)  # (N, 4) px
    direction = (end - start) / length[..., None]
    normal = np.stack([direction[..., 1], -direction[..., 0]], axis=-1)
    positions = along[None, None, :] * length[..., None]
    mean = positions.mean(axis=-1)
    spread = np.sum((positions - mean[..., None]) ** 2, axis=-1)
    line_variance = np.stack([np.full_like(spread, 1.0 / len(along)), 1.0 / spread], axis=-1).reshape(count, 8)
    mapping = np.zeros((count, 8, 8))  # corner coordinates <- (a_0, b_0, a_1, b_1, ...)
    for k in range(4):
        before = (k - 1) % 4
        # corner k is at s = length (the end) of side k-1 and at s = 0 (the start) of side k
        rows = np.stack([normal[:, before], normal[:, k]], axis=1)  # (N, 2, 2)
        solve = np.linalg.inv(rows)  # dc = solve @ [offset_before, offset_k]
        lever = np.stack([length[:, before] - mean[:, before], -mean[:, k]], axis=-1)  # (N, 2)
        for j, side in enumerate((before, k)):
            mapping[:, 2 * k:2 * k + 2, 2 * side] += solve[:, :, j]
            mapping[:, 2 * k:2 * k + 2, 2 * side + 1] += solve[:, :, j] * lever[:, j, None]
    return np.einsum("nij,nj,nkj->nik", mapping, line_variance, mapping)


def _intersect_sides(points: np.ndarray) -> np.ndarray:
    """Corners (N, 4, 2) from edge points (N, 4, S, 2) of sides k (corner k to k+1): corner k is where the
    lines of sides k-1 and k meet (each line the total-least-squares fit of its points)."""
    mean = points.mean(axis=2)
    centred = points - mean[:, :, None]
    scatter = np.einsum("nksi,nksj->nkij", centred, centred)
    direction = np.linalg.eigh(scatter)[1][..., -1]  # (N, 4, 2) the main axis of each side's points
    previous_mean, previous_direction = np.roll(mean, 1, axis=1), np.roll(direction, 1, axis=1)
    # mean + a direction = previous_mean + b previous_direction
    system = np.stack([direction, -previous_direction], axis=-1)  # (N, 4, 2, 2)
    a = np.linalg.solve(system, (previous_mean - mean)[..., None])[..., 0, 0]
    return mean + a[..., None] * direction


def _block_diagonal(blocks: list[np.ndarray]) -> np.ndarray:
    size = sum(len(block) for block in blocks)
    matrix = np.zeros((size, size))
    at = 0
    for block in blocks:
        matrix[at:at + len(block), at:at + len(block)] = block
        at += len(block)
    return matrix


def _detect_aprilgrid(gray: np.ndarray, board: BoardSpec) -> Detection:
    corners, ids, covariances = _detect_markers(gray, board)
    tags = board.columns * board.rows
    counts = np.bincount(ids[ids < tags], minlength=tags) if len(ids) else np.zeros(tags, dtype=int)
    keep = [k for k, tag in enumerate(ids) if tag < tags and counts[tag] == 1]
    if len(keep) < MIN_APRILGRID_TAGS:
        return Detection.not_found(f"{len(keep)} tags of the AprilGrid found ({len(ids)} whole AprilTag 36h11 "
                                   f"markers in all), fewer than {MIN_APRILGRID_TAGS}")
    keep.sort(key=lambda k: ids[k])
    corner_ids = board.tag_corner_ids()
    point_ids = np.concatenate([corner_ids[ids[k]] for k in keep])
    points = np.concatenate([corners[k] for k in keep])
    order = np.argsort(point_ids)
    rows = np.column_stack([2 * order, 2 * order + 1]).ravel()  # (u, v) of each corner, in id order
    covariance = _block_diagonal([covariances[k] for k in keep])[np.ix_(rows, rows)]
    return Detection(True, points[order], board.object_points()[point_ids[order]], point_ids[order],
                     feature_covariance=covariance)


def _detect_marker(gray: np.ndarray, board: BoardSpec) -> Detection:
    corners, ids, covariances = _detect_markers(gray, board)
    wanted = [k for k, marker in enumerate(ids) if board.marker_id is None or marker == board.marker_id]
    if len(wanted) != 1:
        which = f"id {board.marker_id}" if board.marker_id is not None else "any id"
        seen = ", ".join(map(str, sorted(ids))) or "none"
        hint = "; give --marker-id" if len(wanted) > 1 and board.marker_id is None else ""
        return Detection.not_found(f"{len(wanted)} markers of {board.dictionary} ({which}) found, not one "
                                   f"(ids seen: {seen}; a marker whose border is partly hidden is left out){hint}")
    return Detection(True, corners[wanted[0]], board.object_points(), np.arange(4),
                     feature_covariance=covariances[wanted[0]])
