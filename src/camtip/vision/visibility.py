"""Whether a camera sees a set of points: inside the image with a margin, within a depth range.

Pure numpy (the projection of :func:`camtip.vision.pnp.project_points`, OpenCV's model), so
plans can check their stops without OpenCV. Frames: ``c`` the camera (OpenCV's optical frame:
z forward, x right, y down), ``p`` the frame the points are given in; ``cMp`` is the pose of
``p`` in ``c``. Lengths in metres, image coordinates in pixels with the origin at the centre
of the top-left pixel (OpenCV's convention).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import se3
from .pnp import project_points

__all__ = ["View", "view_of"]


@dataclass(frozen=True)
class View:
    """What the camera sees of the points.

    Attributes
    ----------
    pixels : ndarray, shape (M, 2)
        Image positions (u, v), pixels; NaN for a point at or behind the camera plane.
    depths : ndarray, shape (M,)
        Each point's z in the camera frame, m.
    inside : ndarray of bool, shape (M,)
        In front of the camera, within the depth range and at least the margin inside the image.
    pixel_box : tuple of 4 floats
        ``(u_min, v_min, u_max, v_max)`` over the points in front of the camera (NaN if none).
    reason : str or None
        Why not every point is seen (None when all are).
    """

    pixels: np.ndarray
    depths: np.ndarray
    inside: np.ndarray
    pixel_box: tuple[float, float, float, float]
    reason: str | None

    @property
    def sees_all(self) -> bool:
        """True when every point is inside."""
        return self.reason is None

    @property
    def depth_range(self) -> tuple[float, float]:
        """The nearest and farthest point's depth, m."""
        return float(self.depths.min()), float(self.depths.max())


def view_of(cMp: np.ndarray, points_p: np.ndarray, intrinsics, *, margin_px: float = 0.0,
            depth_range_m: tuple[float, float] = (0.0, np.inf)) -> View:
    """Project points (frame ``p``) into the camera at ``cMp`` and check each one.

    Parameters
    ----------
    cMp : ndarray, shape (4, 4)
        The points' frame in the camera frame.
    points_p : ndarray, shape (M, 3)
        The points in frame ``p``, m.
    intrinsics : camtip.io.camera_model.CameraIntrinsics
        With ``width`` and ``height`` (pixels).
    margin_px : float
        How far inside the image border a point must be, pixels.
    depth_range_m : (float, float)
        The nearest and farthest depth the localisation works at, m.

    Raises
    ------
    ValueError
        When the intrinsics give no image size.
    """
    if not intrinsics.width or not intrinsics.height:
        raise ValueError(f"expected intrinsics with an image size (width, height), got {intrinsics.describe()}")
    width, height = float(intrinsics.width), float(intrinsics.height)  # a margin over half the image: none inside
    points_p = np.asarray(points_p, dtype=float).reshape(-1, 3)
    depths = se3.transform_points(np.asarray(cMp, dtype=float), points_p)[:, 2]
    front = depths > 1e-9
    pixels = np.full((len(points_p), 2), np.nan)
    if front.any():
        pixels[front] = project_points(cMp, points_p[front], intrinsics)
    lo, hi = margin_px - 0.5, np.array([width, height]) - 0.5 - margin_px
    in_image = front & np.all((pixels >= lo) & (pixels <= hi), axis=1)
    in_depth = front & (depths >= depth_range_m[0]) & (depths <= depth_range_m[1])
    box = (tuple(float(x) for x in (*pixels[front].min(axis=0), *pixels[front].max(axis=0)))
           if front.any() else (np.nan,) * 4)
    return View(pixels, depths, in_image & in_depth, box,
                _reason(front, in_image, in_depth, depths, margin_px, depth_range_m))


def _reason(front, in_image, in_depth, depths, margin_px, depth_range_m) -> str | None:
    count = len(front)
    if not front.all():
        return f"{count - front.sum()} of {count} points behind the camera"
    if not in_image.all():
        return f"{count - in_image.sum()} of {count} points outside the image (margin {margin_px:g} px)"
    if not in_depth.all():
        return (f"depth {depths.min():.3f}-{depths.max():.3f} m outside "
                f"{depth_range_m[0]:g}-{depth_range_m[1]:g} m")
    return None
