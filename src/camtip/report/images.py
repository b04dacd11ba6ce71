"""Figures of a hand-eye calibration from images (PNG, matplotlib's Agg canvas, imported here only).

- :func:`worst_image_figure`: one image with its detected features (corners, or circle
  centres) and those the calibration predicts (``pi(inverse(bMe eMc) bMo p_o)``, the caller computes them, e.g.
  with :func:`camtip.vision.pnp.project_points`), joined by their error magnified.
- :func:`reprojection_rms_figure`: the corner reprojection RMS of every image file, the
  skipped ones marked.

Each returns the matplotlib Figure, or writes it as PNG atomically when given ``path``
and returns the path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .figures import INLIER_COLOUR, NOMINAL_COLOUR, OUTLIER_COLOUR, _figure, save_png

DETECTED_COLOUR = "#2ca02c"


def _image(image) -> np.ndarray:
    """A grayscale image array from an array or a file path (:func:`camtip.io.image_files.read_grey_image`)."""
    if isinstance(image, (str, Path)):
        from ..io.image_files import read_grey_image

        array = read_grey_image(image)
        if array is None:
            raise ValueError(f"{image}: cannot be read as an image")
        return array
    return np.asarray(image)


def worst_image_figure(image, detected_px: np.ndarray, predicted_px: np.ndarray, *, title: str | None = None,
                       magnify: float | None = None, features: str = "corners", path: str | Path | None = None):
    """An image with its detected and predicted features.

    Parameters
    ----------
    image : str, Path or ndarray (H, W)
        The image file (read in grayscale) or the image.
    detected_px, predicted_px : ndarray, shape (M, 2)
        Features found in the image and those the calibration predicts, pixels.
    title : str, optional
        By default "<file>: <feature> error RMS ... px, max ... px".
    magnify : float, optional
        The error vectors are drawn this many times longer; by default so that the RMS
        error is drawn about 15 px long (never shorter than true).
    features : str
        What the points are, for the legend and title: ``"corners"`` (chessboard, ChArUco,
        AprilGrid, marker) or ``"circle centres"`` (circle grids, ``BoardSpec.feature_name``).
    path : str or Path, optional
        Write a PNG there (atomically) and return the path.

    Returns
    -------
    matplotlib.figure.Figure, or Path when ``path`` is given
    """
    array = _image(image)
    detected, predicted = np.asarray(detected_px, dtype=float), np.asarray(predicted_px, dtype=float)
    error = np.linalg.norm(detected - predicted, axis=1)
    rms = float(np.sqrt(np.mean(error**2))) if error.size else 0.0
    if magnify is None:
        magnify = max(1.0, 15.0 / rms) if rms > 0 else 1.0
    height, width = array.shape[:2]
    figure = _figure(9.0, 9.0 * height / width + 0.8)
    ax = figure.subplots()
    ax.imshow(array, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
    tips = predicted + magnify * (detected - predicted)
    for start, end in zip(predicted, tips):
        ax.plot([start[0], end[0]], [start[1], end[1]], color=OUTLIER_COLOUR, linewidth=1.2)
    ax.plot(detected[:, 0], detected[:, 1], "+", color=DETECTED_COLOUR, markersize=9, markeredgewidth=1.5,
            label=f"detected {features}")
    ax.plot(predicted[:, 0], predicted[:, 1], "o", markerfacecolor="none", color=OUTLIER_COLOUR, markersize=7,
            label="predicted by the calibration")
    ax.plot([], [], color=OUTLIER_COLOUR, label=f"error × {magnify:.3g}")
    ax.set_xlim(-0.5, width - 0.5)
    ax.set_ylim(height - 0.5, -0.5)
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.legend(loc="lower right", fontsize=9, framealpha=0.85)
    name = Path(image).name if isinstance(image, (str, Path)) else "image"
    singular = "circle centre" if features == "circle centres" else features.rstrip("s")
    ax.set_title(title or f"{name}: {singular} error RMS {rms:.2f} px, max {error.max(initial=0.0):.2f} px",
                 fontsize=11)
    return save_png(figure, path) if path is not None else figure


def reprojection_rms_figure(labels: list[str], rms_px: list[float | None], *, outliers=(),
                            title: str | None = None, path: str | Path | None = None):
    """Bar chart of the corner reprojection RMS per image.

    Parameters
    ----------
    labels : list of str
        One per image, e.g. the file names or numbers.
    rms_px : list of float or None
        The RMS per image, pixels; None for an image not used (drawn as a grey "skipped").
    outliers : iterable
        Labels (or their positions) to draw in red: images the calibration did not trust.
    title : str, optional
    path : str or Path, optional
        Write a PNG there (atomically) and return the path.

    Returns
    -------
    matplotlib.figure.Figure, or Path when ``path`` is given
    """
    if len(labels) != len(rms_px):
        raise ValueError(f"{len(labels)} labels for {len(rms_px)} values")
    flagged = {str(o) for o in outliers}
    values = np.array([np.nan if r is None else float(r) for r in rms_px])
    count = len(values)
    figure = _figure(max(6.0, 0.35 * count + 2.0), 4.5)
    ax = figure.subplots()
    positions = np.arange(count)
    colours = [OUTLIER_COLOUR if str(label) in flagged or str(k) in flagged else INLIER_COLOUR
               for k, label in enumerate(labels)]
    used = np.isfinite(values)
    ax.bar(positions[used], values[used], color=[c for c, u in zip(colours, used) if u], width=0.7)
    top = float(np.nanmax(values)) if used.any() else 1.0
    for k in np.flatnonzero(~used):
        ax.bar([k], [0.04 * top], color=NOMINAL_COLOUR, width=0.7)
        ax.annotate("skipped", (k, 0.04 * top), textcoords="offset points", xytext=(0, 3), ha="center",
                    rotation=90, fontsize=8, color=NOMINAL_COLOUR, va="bottom")
    if used.any():
        ax.axhline(float(np.median(values[used])), color="black", linestyle=":", label="median")
        ax.legend(loc="upper left", fontsize=9)
    ax.set_xticks(positions, [str(label) for label in labels], rotation=90 if count > 12 else 0, fontsize=8)
    ax.set_xlim(-0.6, max(count, 1) - 0.4)
    ax.set_ylim(0, 1.2 * top)
    ax.set_ylabel("corner reprojection RMS [px]")
    ax.grid(True, axis="y", alpha=0.3)
    ax.set_title(title or "Corner reprojection RMS per image (red: not trusted, grey: skipped)", fontsize=11)
    return save_png(figure, path) if path is not None else figure
