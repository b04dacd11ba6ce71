"""The board's pose ``cMo`` from its corners, with the covariance the corner noise gives it.

Pose: ``cv2.solvePnP`` with ``SOLVEPNP_SQPNP`` (a global minimum of the algebraic error,
no start point needed), refined by Levenberg-Marquardt (``cv2.solvePnPRefineLM``) on the
reprojection error.

Covariance: the corners are taken as independent, isotropic Gaussian in the image, with
one standard deviation ``sigma`` (pixels) per coordinate. A small pose error is the
right twist ``d = [v, w]`` in the board frame, ``cMo_true = cMo @ exp(d)`` (camtip's
convention, ``docs/conventions.md``). With ``J`` (2M x 6) the Jacobian of the predicted
corners ``pi(cMo @ exp(d) @ p_o)`` at ``d = 0``, first-order propagation through the
least-squares fit gives

    Cov(d) = sigma^2 (J^T J)^-1,

with ``sigma^2 = sum(r^2) / (2M - 6)`` from the residuals ``r`` when not given. Features
whose noise is correlated (marker corners, intersections of fitted edge lines:
``Detection.feature_covariance = S``, the shape of their covariance ``sigma^2 S``) are
fitted by weighted least squares, ``min r^T S^-1 r`` (Gauss-Newton from OpenCV's pose,
:func:`_weighted_refinement`): the best linear estimate, of covariance
``sigma^2 (J^T S^-1 J)^-1``; the plain least-squares pose (OpenCV's) would have the larger
``sigma^2 (J^T J)^-1 J^T S J (J^T J)^-1`` (on the AprilGrid's views of
bench/handeye_images.py, 1.4 times the variance in tilt). Then ``sigma^2 = sum(r^2) / (tr S - tr(J (J^T S^-1 J)^-1 J^T))``,
the residuals' expected square over ``sigma^2``; with ``S = I`` these are the formulas above. ``J`` is
analytic: ``d p_c / d d = R [I, -[p_o]x]``, then the pinhole and OpenCV's distortion
model (:func:`projection_jacobian`). A board seen face-on is far less certain along the
optical axis (its distance rests on the board's apparent size) than across it.

Circles: the image of a circle is an ellipse whose centre is not the image of the circle's
centre (by about ``f (r / Z)^2 tan(tilt)``: hundredths of a pixel, as much as the noise
of a centroid). The predicted feature is then the centre of the projected ellipse
(:func:`ellipse_centres`): the fit subtracts the offset (ellipse centre minus projected
centre) at the last pose from the detected centres and solves again, three times (the
offset changes by a fraction of itself per pose change; the Jacobian is the point's).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .. import se3
from .._extras import require
from .detect import Detection


@dataclass(frozen=True, eq=False)
class BoardPose:
    """A board's pose in the camera and its uncertainty.

    Attributes
    ----------
    cMo : ndarray, shape (4, 4)
        The board frame ``o`` in the camera's optical frame (``z`` along the optical
        axis, ``x`` along the image rows, ``y`` down), m.
    covariance : ndarray, shape (6, 6)
        Of the right twist ``d = [v, w]`` (board frame, m and rad):
        ``cMo_true = cMo @ exp(d)``.
    reprojection_rms_px : float
        ``sqrt(mean |r_k|^2)`` over the M corners: the RMS distance between detected and
        predicted corners, pixels.
    residuals_px : ndarray, shape (M, 2)
        Detected minus predicted corners, pixels.
    pixel_sigma : float
        The corner noise (pixels, per coordinate) the covariance assumes.
    information : ndarray, shape (6, 6)
        ``J^T J`` (px^2 per unit twist), or with correlated features ``J^T S^-1 J`` (module
        notes): ``covariance = pixel_sigma^2 * inv(information)``.
    freedom : float
        What the residuals leave to estimate the noise: ``2M - 6``, or
        ``tr S - tr(J (J^T S^-1 J)^-1 J^T)`` with correlated features.
    """

    cMo: np.ndarray
    covariance: np.ndarray
    reprojection_rms_px: float
    residuals_px: np.ndarray
    pixel_sigma: float
    information: np.ndarray
    freedom: float

    @property
    def degrees_of_freedom(self) -> float:
        """``2M - 6`` (or its correlated features' analogue): what the residuals leave to estimate the noise."""
        return self.freedom

    def with_pixel_sigma(self, pixel_sigma: float) -> BoardPose:
        """The same pose with the covariance of another corner noise (pixels)."""
        sigma = float(pixel_sigma)
        return replace(self, covariance=sigma**2 * np.linalg.inv(self.information), pixel_sigma=sigma)


def _distort(normalised: np.ndarray, distortion: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's distortion of normalised points (..., 2): distorted points and their 2x2 Jacobians (..., 2, 2)."""
    d = np.zeros(12)
    d[:min(distortion.size, 12)] = distortion[:12]
    k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4 = d
    x, y = normalised[..., 0], normalised[..., 1]
    r2 = x * x + y * y
    numerator = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    denominator = 1 + r2 * (k4 + r2 * (k5 + r2 * k6))
    radial = numerator / denominator
    d_radial = ((k1 + r2 * (2 * k2 + 3 * k3 * r2)) * denominator
                - numerator * (k4 + r2 * (2 * k5 + 3 * k6 * r2))) / denominator**2  # d radial / d r2
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) + s1 * r2 + s2 * r2 * r2
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y + s3 * r2 + s4 * r2 * r2
    prism_x, prism_y = s1 + 2 * s2 * r2, s3 + 2 * s4 * r2
    jacobian = np.empty(x.shape + (2, 2))
    jacobian[..., 0, 0] = radial + 2 * x * x * d_radial + 2 * p1 * y + 6 * p2 * x + 2 * x * prism_x
    jacobian[..., 0, 1] = 2 * x * y * d_radial + 2 * p1 * x + 2 * p2 * y + 2 * y * prism_x
    jacobian[..., 1, 0] = 2 * x * y * d_radial + 2 * p1 * x + 2 * p2 * y + 2 * x * prism_y
    jacobian[..., 1, 1] = radial + 2 * y * y * d_radial + 6 * p1 * y + 2 * p2 * x + 2 * y * prism_y
    return np.stack([xd, yd], axis=-1), jacobian


def project_points(cMo: np.ndarray, object_points: np.ndarray, intrinsics) -> np.ndarray:
    """Pixel positions (M, 2) of board points (M, 3) (frame ``o``, m) seen at ``cMo`` (4, 4).

    The same model as ``cv2.projectPoints`` (pinhole, OpenCV's distortion up to 12
    coefficients). Several views at once: ``cMo`` (N, 4, 4) and points (N, M, 3) give (N, M, 2).
    """
    return _project(cMo, object_points, intrinsics)[0]


def _project(cMo, object_points, intrinsics):
    cMo = np.asarray(cMo, dtype=float)
    object_points = np.asarray(object_points, dtype=float)
    pose = cMo if cMo.ndim == 2 else cMo[..., None, :, :]  # one pose per view, broadcast over its points
    p_c = se3.transform_points(pose, object_points)
    z = p_c[..., 2]
    normalised = p_c[..., :2] / z[..., None]
    distorted, d_distort = _distort(normalised, intrinsics.distortion)
    K = intrinsics.K
    pixels = distorted * np.array([K[0, 0], K[1, 1]]) + np.array([K[0, 2], K[1, 2]])
    return pixels, p_c, normalised, d_distort, distorted


def ellipse_centres(cMo: np.ndarray, object_points: np.ndarray, radius_m: float, intrinsics) -> np.ndarray:
    """Pixel centres (M, 2) of the images of circles of ``radius_m`` centred at ``object_points`` (plane z = 0).

    The circle's conic ``Q`` on the board plane maps through the plane's homography
    ``H = [r1 r2 t]`` to the image's, whose centre is the pole of the line at infinity:
    ``H Q^-1 H^T (0, 0, 1)`` in normalised coordinates, then OpenCV's distortion and ``K``
    (applied to the centre: the distortion's curvature over an ellipse is neglected).
    """
    cMo = np.asarray(cMo, dtype=float)
    centres = np.asarray(object_points, dtype=float)[:, :2]
    count = len(centres)
    conic = np.zeros((count, 3, 3))
    conic[:, 0, 0] = conic[:, 1, 1] = 1.0
    conic[:, :2, 2] = conic[:, 2, :2] = -centres
    conic[:, 2, 2] = np.sum(centres**2, axis=1) - float(radius_m) ** 2
    plane = cMo[:3][:, [0, 1, 3]]
    pole = plane @ np.linalg.inv(conic) @ plane.T @ np.array([0.0, 0.0, 1.0])  # (M, 3)
    normalised = pole[:, :2] / pole[:, 2:]
    distorted, _ = _distort(normalised, intrinsics.distortion)
    K = intrinsics.K
    return distorted * np.array([K[0, 0], K[1, 1]]) + np.array([K[0, 2], K[1, 2]])


def predicted_features(cMo: np.ndarray, detection: Detection, intrinsics) -> np.ndarray:
    """Where the detection's features should be seen at ``cMo`` (M, 2), pixels: corners projected, or the
    centres of the circles' ellipses."""
    if detection.circle_radius_m > 0:
        return ellipse_centres(cMo, detection.object_points, detection.circle_radius_m, intrinsics)
    return project_points(cMo, detection.object_points, intrinsics)


def projection_jacobian(cMo: np.ndarray, object_points: np.ndarray, intrinsics) -> np.ndarray:
    """Jacobian (2M, 6) of :func:`project_points` w.r.t. the right twist ``d`` of ``cMo @ exp(d)``.

    Rows ``2k, 2k+1`` are ``u_k, v_k``; columns ``[v, w]`` (board frame, m and rad). Several
    views at once (``cMo`` (N, 4, 4), points (N, M, 3)): (N, 2M, 6).
    """
    return _pose_jacobian(cMo, object_points, intrinsics, _project(cMo, object_points, intrinsics))


def _pose_jacobian(cMo, object_points, intrinsics, projected) -> np.ndarray:
    _, p_c, normalised, d_distort, _ = projected
    cMo = np.asarray(cMo, dtype=float)
    rotation = cMo[:3, :3] if cMo.ndim == 2 else cMo[..., None, :3, :3]
    d_point = se3.point_jacobian(rotation, np.asarray(object_points, dtype=float))  # d p_c / d d = R [I, -[p_o]x]
    z = p_c[..., 2]
    d_normalised = np.zeros(z.shape + (2, 3))
    d_normalised[..., 0, 0] = d_normalised[..., 1, 1] = 1.0 / z
    d_normalised[..., :, 2] = -normalised / z[..., None]
    focal = np.array([intrinsics.K[0, 0], intrinsics.K[1, 1]])[:, None]
    jacobian = focal * d_distort @ d_normalised @ d_point
    return jacobian.reshape(z.shape[:-1] + (2 * z.shape[-1], 6))


def projection_jacobians(cMo: np.ndarray, object_points: np.ndarray, intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """:func:`projection_jacobian` and :func:`intrinsics_jacobian` at once (one projection)."""
    projected = _project(cMo, object_points, intrinsics)
    return (_pose_jacobian(cMo, object_points, intrinsics, projected),
            _intrinsics_jacobian(intrinsics, projected[2], projected[4]))


MAX_DISTORTION = 12
"""Distortion coefficients :func:`intrinsics_jacobian` differentiates: ``k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4``."""


def _distortion_coefficient_jacobian(normalised: np.ndarray, distortion: np.ndarray) -> np.ndarray:
    """d (distorted point) / d (coefficients), (..., 2, n), of OpenCV's model at normalised points (..., 2)."""
    count = distortion.size
    if count == 0:
        return np.zeros(normalised.shape[:-1] + (2, 0))
    d = np.zeros(MAX_DISTORTION)
    d[:count] = distortion
    k1, k2, _, _, k3, k4, k5, k6 = d[:8]
    x, y = normalised[..., 0], normalised[..., 1]
    r2 = x * x + y * y
    powers = np.stack([r2, r2 * r2, r2**3])  # r^2, r^4, r^6
    numerator = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    denominator = 1 + r2 * (k4 + r2 * (k5 + r2 * k6))
    d_radial = np.concatenate([powers / denominator, -numerator * powers / denominator**2])  # k1 k2 k3, k4 k5 k6
    zero = np.zeros_like(x)
    columns = [
        (x * d_radial[0], y * d_radial[0]), (x * d_radial[1], y * d_radial[1]),  # k1, k2
        (2 * x * y, r2 + 2 * y * y), (r2 + 2 * x * x, 2 * x * y),  # p1, p2
        (x * d_radial[2], y * d_radial[2]),  # k3
        *((x * d_radial[j], y * d_radial[j]) for j in (3, 4, 5)),  # k4, k5, k6
        (r2, zero), (r2 * r2, zero), (zero, r2), (zero, r2 * r2),  # s1, s2, s3, s4
    ]
    return np.stack([np.stack(pair, axis=-1) for pair in columns[:count]], axis=-1)


def intrinsics_jacobian(cMo: np.ndarray, object_points: np.ndarray, intrinsics) -> np.ndarray:
    """Jacobian (2M, 4 + n) of :func:`project_points` w.r.t. ``[fx, fy, cx, cy, d_1 .. d_n]``.

    Rows ``2k, 2k+1`` are ``u_k, v_k`` (pixels); columns the focal lengths and principal
    point (pixels) and the ``n`` distortion coefficients of ``intrinsics`` (OpenCV's order,
    unitless), ``n <= 12``. Several views at once (``cMo`` (N, 4, 4), points (N, M, 3)):
    (N, 2M, 4 + n).

    Raises
    ------
    ValueError
        For more than :data:`MAX_DISTORTION` distortion coefficients.
    """
    projected = _project(cMo, object_points, intrinsics)
    return _intrinsics_jacobian(intrinsics, projected[2], projected[4])


def _intrinsics_jacobian(intrinsics, normalised: np.ndarray, distorted: np.ndarray) -> np.ndarray:
    distortion = np.asarray(intrinsics.distortion, dtype=float).reshape(-1)
    if distortion.size > MAX_DISTORTION:
        raise ValueError(f"expected at most {MAX_DISTORTION} distortion coefficients, got {distortion.size}")
    lead, count = normalised.shape[:-2], normalised.shape[-2]
    out = np.zeros(normalised.shape[:-1] + (2, 4 + distortion.size))
    out[..., 0, 0], out[..., 1, 1] = distorted[..., 0], distorted[..., 1]
    out[..., 0, 2] = out[..., 1, 3] = 1.0
    focal = np.array([intrinsics.K[0, 0], intrinsics.K[1, 1]])[:, None]
    out[..., 4:] = focal * _distortion_coefficient_jacobian(normalised, distortion)
    return out.reshape(lead + (2 * count, 4 + distortion.size))


def board_pose(detection: Detection, intrinsics, *, pixel_sigma: float | None = None) -> BoardPose:
    """The pose ``cMo`` of a detected board and its covariance (module notes).

    Parameters
    ----------
    detection : Detection
        Found, with at least 4 corners.
    intrinsics : camtip.io.camera_model.CameraIntrinsics
    pixel_sigma : float, optional
        Corner noise, pixels per coordinate; by default ``sqrt(sum r^2 / (2M - 6))``.

    Returns
    -------
    BoardPose

    Raises
    ------
    ValueError
        When the detection is not found, has fewer than 4 corners, or OpenCV finds no pose
        with the board in front of the camera.
    """
    cv2 = require("cv2", "images")

    if not detection.found or len(detection.image_points) < 4:
        raise ValueError("board_pose needs a found board with at least 4 corners")
    object_points = np.ascontiguousarray(detection.object_points, dtype=np.float64)
    image_points = np.ascontiguousarray(detection.image_points, dtype=np.float64)
    K, distortion = intrinsics.K, intrinsics.distortion
    ok, rvec, tvec = cv2.solvePnP(object_points, image_points, K, distortion, flags=cv2.SOLVEPNP_SQPNP)
    if not ok:
        raise ValueError("OpenCV found no pose for the corners")
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-12)
    targets = image_points
    for _ in range(3 if detection.circle_radius_m > 0 else 1):
        rvec, tvec = cv2.solvePnPRefineLM(object_points, targets, K, distortion, rvec, tvec, criteria=criteria)
        cMo = se3.make_pose(se3.exp_so3(rvec.reshape(3)), tvec.reshape(3))
        offset = predicted_features(cMo, detection, intrinsics) - project_points(cMo, object_points, intrinsics)
        targets = np.ascontiguousarray(image_points - offset)
    if detection.feature_covariance is not None:
        cMo = _weighted_refinement(cMo, detection, intrinsics)
    if np.any(se3.transform_points(cMo, object_points)[:, 2] <= 0):
        raise ValueError("the pose OpenCV found puts the board behind the camera")
    residuals = image_points - predicted_features(cMo, detection, intrinsics)
    jacobian = projection_jacobian(cMo, object_points, intrinsics)
    information, freedom = _information(jacobian, detection.feature_covariance)
    if pixel_sigma is None:
        pixel_sigma = float(np.sqrt(np.sum(residuals**2) / freedom)) if freedom > 0 else float("nan")
    rms = float(np.sqrt(np.mean(np.sum(residuals**2, axis=1))))
    sigma = float(pixel_sigma)
    return BoardPose(cMo, sigma**2 * np.linalg.inv(information), rms, residuals, sigma, information, float(freedom))


def _weighted_refinement(cMo: np.ndarray, detection: Detection, intrinsics, iterations: int = 10) -> np.ndarray:
    """``cMo`` (4, 4) moved to the minimum of ``r^T S^-1 r`` (``S`` the detection's feature covariance shape,
    ``r`` the detected minus the predicted features, pixels) by Gauss-Newton on the right twist, from
    OpenCV's plain least-squares pose (which it moves by a fraction of its uncertainty)."""
    weight = np.linalg.inv(detection.feature_covariance)
    points = np.asarray(detection.object_points, dtype=float)
    for _ in range(iterations):
        residuals = (detection.image_points - predicted_features(cMo, detection, intrinsics)).reshape(-1)
        jacobian = projection_jacobian(cMo, points, intrinsics)
        step = np.linalg.solve(jacobian.T @ weight @ jacobian, jacobian.T @ weight @ residuals)
        cMo = cMo @ se3.exp_se3(step)
        if np.linalg.norm(step) < 1e-12:
            break
    return cMo


def _information(jacobian: np.ndarray, shape: np.ndarray | None) -> tuple[np.ndarray, float]:
    """The pose's information per unit feature noise (6, 6) and the residuals' degrees of freedom.

    Independent features: ``J^T J`` and ``2M - 6``. Features of covariance ``sigma^2 S``, fitted by
    weighted least squares: ``J^T S^-1 J`` and ``E |r|^2 / sigma^2 = tr S - tr(J (J^T S^-1 J)^-1 J^T)``
    (the residuals' covariance is ``sigma^2 (S - J (J^T S^-1 J)^-1 J^T)``).
    """
    if shape is None:
        return jacobian.T @ jacobian, float(len(jacobian) - 6)
    information = jacobian.T @ np.linalg.solve(shape, jacobian)
    return information, float(np.trace(shape) - np.trace(jacobian @ np.linalg.solve(information, jacobian.T)))
