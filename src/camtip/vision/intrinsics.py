"""The camera's own calibration from board views: pinhole with OpenCV's distortion, and its ±.

**Fit.** ``cv2.calibrateCamera`` (Zhang's closed-form start for a planar target, then
Levenberg-Marquardt over the intrinsics and every view's pose) minimises the squared
distance between the detected features and their projection. Model ``plumb_bob``:
``fx fy cx cy k1 k2 p1 p2 k3`` (OpenCV's default); ``rational_polynomial``
(``CALIB_RATIONAL_MODEL``): ``k1 k2 p1 p2 k3 k4 k5 k6``. No skew.

**Covariance**: the features are independent Gaussian, ``sigma`` per coordinate, and
first-order propagation through the least-squares fit gives ``Cov(theta) = sigma^2 S^-1``
with ``S`` the Schur complement of the view poses in the normal matrix
(``S = sum_i A_i^T A_i - A_i^T B_i (B_i^T B_i)^-1 B_i^T A_i``, ``A_i``, ``B_i`` the
Jacobians of view ``i``'s features w.r.t. the intrinsics and its pose, from
``cv2.projectPoints``): the intrinsics' marginal covariance, the poses' uncertainty
included, and ``sigma^2 = sum |r|^2 / (2 N - p - 6 n)`` (N features, p intrinsics, n
views). OpenCV's ``stdDeviationsIntrinsics`` is the same algebra (its diagonal agrees to
1e-6, ``tests/test_intrinsics.py``), but it gives the standard deviations only: the
correlations (``fx`` and ``fy`` move together, ``cx`` with ``p2``...) are needed for the
NEES of ``(fx, fy, cx, cy)`` and for anything propagated further, so the whole matrix is
computed here. It is honest for feature noise that is independent between features;
``bench/intrinsics.py`` checks it on rendered images, where the detector's errors are not
quite independent: NEES of ``(fx, fy, cx, cy)`` 4.2, each parameter within 3 sigma in 98 % or
more of 100 trials (docs/intrinsics.md).

**Far-off images.** An image whose reprojection RMS exceeds :data:`REJECT_RATIO` times the
median of the images' RMS and :data:`REJECT_FLOOR_PX` (a board misdetected, an image from
another camera or zoom, a blurred one) is named and left out. The floor: on sharp or
rendered images the detector's own view-dependent bias spreads honest views' RMS over
several times (0.02 to 0.22 px on images rendered without supersampling), and a view
within a quarter pixel cannot pull the fit far; on real images (0.34 px RMS on the cell's
chessboard images) the ratio decides. The view's RMS in the message is that of the fit it
was left out of. Then the fit is redone until none is left out (at most
:data:`MAX_REJECTION_ROUNDS` rounds; never fewer than :data:`MIN_VIEWS` views).

**Coverage.** Where the features fell, on a :data:`COVERAGE_CELLS` grid over the image:
distortion is determined only where there are features, so an image whose corners saw
only features in the middle extrapolates there.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._extras import require

MODELS = {"plumb_bob": ("k1", "k2", "p1", "p2", "k3"),
          "rational_polynomial": ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")}
"""The distortion coefficients of each model, in OpenCV's order (ROS's model names)."""
PINHOLE = ("fx", "fy", "cx", "cy")
REJECT_RATIO = 3.0
REJECT_FLOOR_PX = 0.25
"""A view whose RMS is within this (pixels) is never far off (module notes)."""
MAX_REJECTION_ROUNDS = 3
MIN_VIEWS = 3
"""Fewest views for a fit: OpenCV's planar start needs several orientations of the board."""
COVERAGE_CELLS = (4, 4)
"""Cells across, down the image for :class:`Coverage`."""


@dataclass(frozen=True, eq=False)
class CalibrationView:
    """The features of a board found in one image.

    Attributes
    ----------
    name : str
        The image, for messages (its file).
    image_points : ndarray, shape (M, 2)
        Pixels (OpenCV's convention: pixel centres at integers).
    object_points : ndarray, shape (M, 3)
        The same features in the board frame ``o``, m.
    """

    name: str
    image_points: np.ndarray
    object_points: np.ndarray


@dataclass(frozen=True)
class ViewFit:
    """How one view fits the calibration.

    Attributes
    ----------
    name : str
    features : int
    rms_px : float
        RMS distance between detected and predicted features, pixels (with the view's own
        pose, fitted with the intrinsics; for a rejected view, the fit it was rejected from).
    used : bool
    reason : str
        Why it was left out ("" when used).
    """

    name: str
    features: int
    rms_px: float
    used: bool
    reason: str = ""


@dataclass(frozen=True, eq=False)
class Coverage:
    """Which cells of a grid over the image hold at least one feature.

    Attributes
    ----------
    occupied : ndarray of bool, shape (rows, columns)
    """

    occupied: np.ndarray

    @property
    def cells(self) -> int:
        """How many cells hold a feature."""
        return int(self.occupied.sum())

    @property
    def fraction(self) -> float:
        """The share of cells that hold a feature, 0 to 1."""
        return self.cells / self.occupied.size

    def describe(self) -> str:
        rows, columns = self.occupied.shape
        return f"features in {self.cells} of the {columns}x{rows} = {self.occupied.size} cells of the image"


@dataclass(eq=False)
class IntrinsicsFit:
    """A calibration of the camera's intrinsics.

    Attributes
    ----------
    model : str
        ``"plumb_bob"`` or ``"rational_polynomial"``.
    names : tuple of str
        ``fx fy cx cy`` then the distortion coefficients (:data:`MODELS`).
    values : ndarray, shape (p,)
        Pixels for the first four, unitless for the distortion.
    covariance : ndarray, shape (p, p)
        Of ``values`` (module notes).
    pixel_sigma : float
        The feature noise the covariance assumes, pixels per coordinate, from the residuals.
    rms_px : float
        RMS distance between detected and predicted features over the used views, pixels.
    image_size : (int, int)
        Width, height, pixels.
    views : list of ViewFit
        Every view given, in order.
    coverage : Coverage
        Of the used views' features.
    points : list of ndarray
        The features of each view given, (M, 2) pixels (for the coverage figure).
    """

    model: str
    names: tuple
    values: np.ndarray
    covariance: np.ndarray
    pixel_sigma: float
    rms_px: float
    image_size: tuple
    views: list
    coverage: Coverage
    points: list = field(default_factory=list)

    @property
    def std(self) -> np.ndarray:
        """The 1-sigma of every parameter, shape (p,)."""
        return np.sqrt(np.diag(self.covariance))

    @property
    def K(self) -> np.ndarray:
        """The camera matrix, shape (3, 3), pixels."""
        fx, fy, cx, cy = self.values[:4]
        return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])

    @property
    def distortion(self) -> np.ndarray:
        """OpenCV's distortion vector of the model, shape (5,) or (8,) (zeros where a simpler fit fixed them)."""
        return _opencv_distortion(self.values[4:], self.names)[:len(MODELS[self.model])]

    @property
    def used(self) -> list:
        """The views that went into the fit."""
        return [view for view in self.views if view.used]

    @property
    def rejected(self) -> list:
        """The views left out, with the reason."""
        return [view for view in self.views if not view.used]


def coverage(points: list, image_size: tuple, cells: tuple = COVERAGE_CELLS) -> Coverage:
    """The cells of a ``cells = (columns, rows)`` grid over an image that hold a feature.

    Parameters
    ----------
    points : list of ndarray, each (M, 2)
        Pixels.
    image_size : (width, height)
        Pixels.
    """
    columns, rows = cells
    width, height = image_size
    occupied = np.zeros((rows, columns), dtype=bool)
    for p in points:
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        inside = (p[:, 0] >= -0.5) & (p[:, 0] < width - 0.5) & (p[:, 1] >= -0.5) & (p[:, 1] < height - 0.5)
        i = np.clip(((p[inside, 0] + 0.5) * columns / width).astype(int), 0, columns - 1)
        j = np.clip(((p[inside, 1] + 0.5) * rows / height).astype(int), 0, rows - 1)
        occupied[j, i] = True
    return Coverage(occupied)


def calibrate_intrinsics(views: list, image_size: tuple, *, rational: bool = False,
                         reject_ratio: float = REJECT_RATIO, distortion: str | None = None) -> IntrinsicsFit:
    """Calibrate the intrinsics from board views, leaving out the views that fit far off.

    Parameters
    ----------
    views : list of CalibrationView
        At least :data:`MIN_VIEWS`, each with at least 4 features not on one line.
    image_size : (width, height)
        Pixels.
    rational : bool
        The rational model (8 distortion coefficients) instead of ``plumb_bob`` (5).
    reject_ratio : float
        A view is left out when its RMS exceeds this many times the median (module notes).
    distortion : {None, "none", "k1"}
        A simpler model: no distortion at all, or the radial ``k1`` only (ViSP's models);
        ``names`` and ``values`` then hold just the pinhole (and ``k1``).

    Returns
    -------
    IntrinsicsFit

    Raises
    ------
    ValueError
        With fewer than :data:`MIN_VIEWS` views, or when OpenCV cannot fit them.
    """
    if len(views) < MIN_VIEWS:
        raise ValueError(f"{len(views)} views with the board: the intrinsics need at least {MIN_VIEWS}")
    model = "rational_polynomial" if rational else "plumb_bob"
    names = PINHOLE + (MODELS[model] if distortion is None else ("k1",) if distortion == "k1" else ())
    used = list(range(len(views)))
    reasons: dict[int, str] = {}
    for _ in range(MAX_REJECTION_ROUNDS + 1):
        K, d, rms = _fit([views[i] for i in used], image_size, model, distortion)
        far = _far_off(rms, reject_ratio) if len(used) > MIN_VIEWS else []
        if not far:
            break
        far = far[:len(used) - MIN_VIEWS]
        median = float(np.median(rms))
        for k in far:
            reasons[used[k]] = (f"reprojection RMS {rms[k]:.3g} px, more than {reject_ratio:g} x the median "
                                f"{median:.3g} px of the images: the board misdetected, or another camera or zoom")
        used = [i for k, i in enumerate(used) if k not in far]
    else:
        K, d, rms = _fit([views[i] for i in used], image_size, model, distortion)
    kept = [views[i] for i in used]
    values = np.r_[K[0, 0], K[1, 1], K[0, 2], K[1, 2], d[:len(names) - 4]]
    covariance, sigma, all_rms = _covariance(kept, values, names)
    view_rms = _all_view_rms(views, used, all_rms, K, d, image_size)
    fits = [ViewFit(v.name, len(v.image_points), float(view_rms[i]), i in used, reasons.get(i, ""))
            for i, v in enumerate(views)]
    squared = sum(float(np.sum(r**2)) for r in all_rms)
    count = sum(len(v.image_points) for v in kept)
    return IntrinsicsFit(model, names, values, covariance, sigma, float(np.sqrt(squared / count)), tuple(image_size),
                         fits, coverage([v.image_points for v in kept], image_size),
                         [np.asarray(v.image_points, dtype=float) for v in views])


def _far_off(rms: np.ndarray, ratio: float) -> list:
    """Indices of the views whose RMS exceeds ``ratio`` times the median and the floor, worst first."""
    limit = max(ratio * float(np.median(rms)), REJECT_FLOOR_PX)
    return [int(k) for k in np.argsort(-rms, kind="stable") if rms[k] > limit]


def _flags(cv2, model: str, distortion: str | None) -> int:
    if distortion == "none":
        return (cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST)
    if distortion == "k1":
        return cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST
    if distortion is not None:
        raise ValueError(f"unknown simpler distortion {distortion!r}: expected None, 'none' or 'k1'")
    return cv2.CALIB_RATIONAL_MODEL if model == "rational_polynomial" else 0


def opencv_arrays(views: list) -> tuple[list, list]:
    """The views as ``cv2.calibrateCamera`` takes them: object points (M, 1, 3) and image points (M, 1, 2), float32."""
    objects = [np.asarray(v.object_points, dtype=np.float32).reshape(-1, 1, 3) for v in views]
    images = [np.asarray(v.image_points, dtype=np.float32).reshape(-1, 1, 2) for v in views]
    return objects, images


def _fit(views: list, image_size: tuple, model: str, distortion: str | None):
    """``cv2.calibrateCamera``: K (3, 3), the distortion vector, and each view's RMS (n,)."""
    cv2 = require("cv2", "images")

    objects, images = opencv_arrays(views)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    try:
        _, K, d, _, _, _, _, per_view = cv2.calibrateCameraExtended(
            objects, images, tuple(int(s) for s in image_size), None, None, flags=_flags(cv2, model, distortion),
            criteria=criteria)
    except cv2.error as exc:
        raise ValueError(f"OpenCV cannot calibrate these views: {str(exc).strip().splitlines()[-1]}") from exc
    return K.astype(float), d.reshape(-1).astype(float), per_view.reshape(-1).astype(float)


def _covariance(views: list, values: np.ndarray, names: tuple):
    """The covariance of ``values`` (module notes), the noise sigma and every view's residuals (M, 2)."""
    cv2 = require("cv2", "images")

    K = np.array([[values[0], 0.0, values[2]], [0.0, values[1], values[3]], [0.0, 0.0, 1.0]])
    d = _opencv_distortion(values[4:], names)
    keep = np.r_[0:4, 4 + np.array([_OPENCV_ORDER.index(n) for n in names[4:]], dtype=int)]
    p = len(values)
    schur = np.zeros((p, p))
    residuals, count = [], 0
    for view in views:
        rvec, tvec = _pose(view, K, d)
        projected, jacobian = cv2.projectPoints(np.asarray(view.object_points, dtype=float), rvec, tvec, K, d)
        residuals.append(np.asarray(view.image_points, dtype=float) - projected.reshape(-1, 2))
        B, A = jacobian[:, :6], jacobian[:, 6:][:, keep]
        BtA = B.T @ A
        schur += A.T @ A - BtA.T @ np.linalg.solve(B.T @ B, BtA)
        count += 2 * len(view.image_points)
    freedom = count - p - 6 * len(views)
    sigma2 = sum(float(np.sum(r**2)) for r in residuals) / max(freedom, 1)
    return sigma2 * np.linalg.inv(schur), float(np.sqrt(sigma2)), residuals


_OPENCV_ORDER = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")


def _opencv_distortion(coefficients: np.ndarray, names: tuple) -> np.ndarray:
    """The 8-vector ``cv2.projectPoints`` takes (its Jacobian then has a column for each)."""
    d = np.zeros(len(_OPENCV_ORDER))
    for name, value in zip(names[4:], coefficients):
        d[_OPENCV_ORDER.index(name)] = value
    return d


def _pose(view: CalibrationView, K: np.ndarray, d: np.ndarray):
    """The view's pose at these intrinsics: SQPnP then Levenberg-Marquardt (as :mod:`camtip.vision.pnp`)."""
    cv2 = require("cv2", "images")

    objects = np.asarray(view.object_points, dtype=float)
    image = np.asarray(view.image_points, dtype=float)
    ok, rvec, tvec = cv2.solvePnP(objects, image, K, d, flags=cv2.SOLVEPNP_SQPNP)
    if not ok:
        raise ValueError(f"{view.name}: no board pose at the calibrated intrinsics")
    return cv2.solvePnPRefineLM(objects, image, K, d, rvec, tvec)


def _all_view_rms(views, used, residuals, K, d, image_size) -> np.ndarray:
    """Every view's RMS at the final intrinsics (its own pose refitted): the used ones from ``residuals``."""
    rms = np.empty(len(views))
    by_index = dict(zip(used, residuals))
    for i, view in enumerate(views):
        r = by_index.get(i)
        if r is None:
            cv2 = require("cv2", "images")

            rvec, tvec = _pose(view, K, d)
            projected = cv2.projectPoints(np.asarray(view.object_points, dtype=float), rvec, tvec, K, d)[0]
            r = np.asarray(view.image_points, dtype=float) - projected.reshape(-1, 2)
        rms[i] = float(np.sqrt(np.mean(np.sum(r**2, axis=1))))
    return rms


def calibration_viewpoints(board, intrinsics, count: int, rng: np.random.Generator, *,
                           tilt_rad: tuple = (0.25, 0.8), distance_m: tuple = (0.3, 0.6),
                           margin_px: float = 10.0) -> list:
    """``count`` poses ``cMo`` of ``board`` for a calibration: tilted, spread over the image (simulation).

    Each view looks from ``distance_m`` (range, m) at a point of the board plane ``tilt_rad``
    (range, rad) off its normal, in a random direction, aimed off the board's centre so
    that the board falls anywhere in the image, turned about the optical axis by up to
    ±0.8 rad; views where a feature would fall within ``margin_px`` of the image's edge
    are drawn again.

    Returns
    -------
    list of ndarray, each (4, 4)
        The board frame in the camera's optical frame, m.
    """
    from .pnp import project_points
    from .render import look_at

    low, high = board.extent()
    centre = np.r_[(low + high) / 2, 0.0]
    size = np.array([intrinsics.width, intrinsics.height], dtype=float)
    points = board.object_points()
    views = []
    while len(views) < count:
        tilt, azimuth = rng.uniform(*tilt_rad), rng.uniform(-np.pi, np.pi)
        direction = np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.cos(tilt)])
        distance = rng.uniform(*distance_m)
        aim = centre + np.r_[rng.uniform(-0.6, 0.6, size=2) * distance * size / intrinsics.K[[0, 1], [0, 1]], 0.0]
        cMo = look_at(aim, centre + distance * direction, rng.uniform(-0.8, 0.8))
        corners = project_points(cMo, points, intrinsics)
        if np.all(_depths(cMo, points) > 0) and np.all((corners > margin_px) & (corners < size - 1 - margin_px)):
            views.append(cMo)
    return views


def _depths(cMo: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The depth ``z`` (m) of board points (M, 3) in the camera at ``cMo``."""
    return points @ cMo[2, :3] + cMo[2, 3]
