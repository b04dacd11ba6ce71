"""Figures of a calibration report (PNG, matplotlib's Agg canvas, imported only here).

Each ``*_figure`` function draws one figure of a :class:`camtip.CalibrationResult` and
writes it atomically (temporary file in the same folder, then renamed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import se3
from .._extras import require
from ..estimation.observability import UNOBSERVABLE_RATIO, information_ratios
from ..io.files import atomic_write_bytes

DPI = 100
INLIER_COLOUR = "#1f5fa8"
OUTLIER_COLOUR = "#d62728"
NOMINAL_COLOUR = "#8c8c8c"
CAMERA_AXES = ("camera x (depth)", "camera y", "camera z")


def _figure(width_in: float, height_in: float):
    """A matplotlib Figure on an Agg canvas (no pyplot, no global backend state)."""
    FigureCanvasAgg = require("matplotlib.backends.backend_agg", "report").FigureCanvasAgg
    Figure = require("matplotlib.figure", "report").Figure

    figure = Figure(figsize=(width_in, height_in), dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def save_png(figure, path: str | Path) -> Path:
    """Write ``figure`` as PNG at ``path`` atomically (rendered in memory, then renamed into place)."""
    import io

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=DPI)
    atomic_write_bytes(path, buffer.getvalue())
    return Path(path)


def _clip_limits(values_mm: np.ndarray, band_mm: np.ndarray, kept: np.ndarray) -> float:
    """Half-height (mm) of a residual panel: the 2-sigma band and the kept residuals, with room."""
    candidates = [2.0 * band_mm.max(initial=0.0)]
    if kept.any():
        candidates.append(np.abs(values_mm[kept]).max())
    return 1.25 * max(max(candidates), 0.5)


def residuals_figure(result, path: str | Path) -> Path:
    """Residual per measurement along each camera axis, the noise band, the rejected ones marked.

    Rejected residuals beyond the panel are drawn at its edge (a triangle) with their value.
    """
    residuals = 1e3 * result.diagnostics.residuals["hole_in_camera"]
    sigma = 1e3 * np.sqrt(np.einsum("nii->ni", result.diagnostics.residual_covariances["hole_in_camera"]))
    count = len(residuals)
    index = np.arange(count)
    rejected = ~result.inliers
    figure = _figure(10.0, 7.5)
    axes = figure.subplots(3, 1, sharex=True)
    for k, ax in enumerate(axes):
        ax.fill_between(index, -2 * sigma[:, k], 2 * sigma[:, k], step="mid", color="#c6dbef",
                        label="expected ±2σ (noise model)")
        ax.fill_between(index, -sigma[:, k], sigma[:, k], step="mid", color="#9ecae1", label="expected ±1σ")
        ax.axhline(0.0, color="black", linewidth=0.8)
        limit = _clip_limits(residuals[:, k], sigma[:, k], ~rejected)
        ax.plot(index[~rejected], residuals[~rejected, k], "o", color=INLIER_COLOUR, label="used")
        for i in np.flatnonzero(rejected):
            value = residuals[i, k]
            shown = float(np.clip(value, -0.95 * limit, 0.95 * limit))
            marker = "X" if shown == value else ("^" if value > 0 else "v")
            ax.plot([i], [shown], marker, color=OUTLIER_COLOUR, markersize=10)
            ax.annotate(f"#{i}: {value:+.1f} mm\nχ² {result.diagnostics.mahalanobis2[i]:.0f}", (i, shown),
                        textcoords="offset points", xytext=(9, 0), va="top" if shown > 0 else "bottom",
                        fontsize=9, color=OUTLIER_COLOUR,
                        bbox=dict(boxstyle="round,pad=0.15", facecolor="white", alpha=0.8, linewidth=0))
        ax.set_ylim(-limit, limit)
        ax.set_ylabel(f"{CAMERA_AXES[k]}\nresidual [mm]")
        ax.grid(True, alpha=0.3)
    Line2D = require("matplotlib.lines", "report").Line2D

    handles, labels = axes[0].get_legend_handles_labels()
    if rejected.any():
        handles += [Line2D([], [], marker="X", linestyle="none", color=OUTLIER_COLOUR, markersize=10),
                    Line2D([], [], marker="^", linestyle="none", color=OUTLIER_COLOUR, markersize=10)]
        labels += ["rejected", "rejected, beyond the panel"]
    figure.legend(handles, labels, loc="outside lower center", ncol=5, fontsize=9)
    axes[-1].set_xlabel("measurement index (file order)")
    axes[-1].set_xticks(index if count <= 30 else np.arange(0, count, max(1, count // 15)))
    axes[-1].set_xlim(-0.6, count - 0.4)
    figure.suptitle(f"Residuals inverse(eMc)·(e_t + Δ_i) − cMo_i·o_h in the camera frame: "
                    f"{int(rejected.sum())} of {count} rejected", fontsize=12)
    return save_png(figure, path)


def outlier_test_figure(result, path: str | Path) -> Path:
    """Leave-one-out chi-square of every measurement against the rejection threshold (the result's dof)."""
    from ..estimation.stats import chi2_cdf, chi2_quantile

    dof, threshold = result.diagnostics.outlier_dof, result.diagnostics.outlier_threshold
    numbers = result.numbers
    d2 = np.maximum(result.diagnostics.mahalanobis2, 1e-3)
    count = len(d2)
    rejected = ~result.inliers
    figure = _figure(10.0, 4.5)
    ax = figure.subplots()
    colours = np.where(rejected, OUTLIER_COLOUR, INLIER_COLOUR)
    ax.bar(np.arange(count), d2, color=colours, width=0.7)
    level = chi2_cdf(threshold, dof) if threshold > 0 else 0.0
    ax.axhline(threshold, color=OUTLIER_COLOUR, linestyle="--",
               label=f"rejection threshold {threshold:.2f} (χ²({dof}) quantile {level:.3g})")
    ax.axhline(chi2_quantile(0.5, dof), color="black", linestyle=":", label=f"median of χ²({dof}) for a good one")
    for i in np.flatnonzero(rejected):
        ax.annotate(f"#{numbers[i]}\n{d2[i]:.0f}", (i, d2[i]), textcoords="offset points", xytext=(0, 3),
                    ha="center", fontsize=9, color=OUTLIER_COLOUR)
    ax.set_yscale("log")
    ax.set_ylim(min(0.5 * d2.min(), 0.1), max(d2.max(), threshold) * 4)
    ax.set_xlim(-0.6, max(count, 6) - 0.4)
    ax.set_xlabel("measurement (its number in the summary)")
    ax.set_ylabel(f"leave-one-out χ² ({dof} dof)")
    ticks = np.arange(count) if count <= 30 else np.arange(0, count, max(1, count // 15))
    ax.set_xticks(ticks, [str(numbers[i]) for i in ticks])
    ax.legend(loc="upper left", fontsize=9)
    ax.grid(True, axis="y", alpha=0.3)
    ax.set_title("Gross-error test: red bars are the rejected measurements (χ² above the threshold)")
    return save_png(figure, path)


_VIEWS = ((0, 1, "top view (x, y)"), (0, 2, "front view (x, z)"), (1, 2, "side view (y, z)"))


def geometry_figure(result, path: str | Path) -> Path:
    """Three orthographic views of the end-effector frame: points, mapped holes, tooltip, camera."""
    setup, measurements = result.setup, result.measurements
    points = 1e3 * (setup.tooltip_nominal + measurements.offsets)
    holes_c = se3.transform_points(measurements.cMo, setup.hole_in_part)
    by_nominal = 1e3 * se3.transform_points(setup.eMc_nominal, holes_c)
    by_calibrated = 1e3 * se3.transform_points(result.camera.aMb, holes_c)
    tooltip = 1e3 * result.tooltip.in_end_effector
    rejected = ~result.inliers
    figure = _figure(15.0, 5.6)
    axes = figure.subplots(1, 3)
    for ax, (a, b, title) in zip(axes, _VIEWS):
        for i in range(len(points)):
            ax.plot([points[i, a], by_calibrated[i, a]], [points[i, b], by_calibrated[i, b]],
                    color=OUTLIER_COLOUR if rejected[i] else INLIER_COLOUR, linewidth=0.8, alpha=0.7)
        ax.plot(by_nominal[:, a], by_nominal[:, b], "x", color=NOMINAL_COLOUR, label="hole mapped by nominal eMc")
        ax.plot(points[:, a], points[:, b], "o", mfc="none", color="black", label="e_t + Δ_i (where the hole sat)")
        ax.plot(by_calibrated[~rejected, a], by_calibrated[~rejected, b], ".", color=INLIER_COLOUR,
                markersize=8, label="hole mapped by calibrated eMc")
        if rejected.any():
            ax.plot(by_calibrated[rejected, a], by_calibrated[rejected, b], "X", color=OUTLIER_COLOUR,
                    markersize=9, label="rejected measurement")
            for i in np.flatnonzero(rejected):
                ax.annotate(f"#{i}", (by_calibrated[i, a], by_calibrated[i, b]), textcoords="offset points",
                            xytext=(5, 5), color=OUTLIER_COLOUR, fontsize=9)
        ax.plot(tooltip[a], tooltip[b], "*", color="#ff7f0e", markersize=16, markeredgecolor="black",
                label="calibrated tooltip", zorder=5)
        _draw_camera(ax, setup.eMc_nominal, a, b, NOMINAL_COLOUR, "nominal camera")
        _draw_camera(ax, result.camera.aMb, a, b, "#2ca02c", "calibrated camera")
        ax.plot(0, 0, "P", color="black", markersize=9, label="end-effector origin", zorder=4)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(f"end effector {'xyz'[a]} [mm]")
        ax.set_ylabel(f"end effector {'xyz'[b]} [mm]")
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="outside lower center", ncol=5, fontsize=9)
    figure.suptitle("Geometry in the end-effector frame: where the holes sat (e_t + Δ_i) and the measured "
                    "holes mapped by the nominal and the calibrated camera pose", fontsize=12)
    return save_png(figure, path)


def _draw_camera(ax, eMc: np.ndarray, a: int, b: int, colour: str, label: str) -> None:
    """The camera origin (triangle) and its depth axis (x, 50 mm arrow)."""
    origin = 1e3 * eMc[:3, 3]
    depth = 50.0 * eMc[:3, 0]
    ax.plot(origin[a], origin[b], "^", color=colour, markersize=11, markeredgecolor="black", label=label)
    ax.annotate("", xy=(origin[a] + depth[a], origin[b] + depth[b]), xytext=(origin[a], origin[b]),
                arrowprops=dict(arrowstyle="->", color=colour, linewidth=1.5))


POINT_KINDS = ("points", "fused")
"""Result kinds whose camera frame is ``ref_camera_link`` (depth along x); hand-eye's is the optical frame (z)."""


def depth_axis(result) -> int:
    """The index (0, 1, 2) of the camera's depth axis: x of ``ref_camera_link``, z of an optical frame."""
    return 0 if result.kind in POINT_KINDS else 2


def camera_axis_names(result) -> list[str]:
    """``["x", "y", "z"]`` with the depth axis marked, for the tick labels of the camera's axes."""
    names = ["x", "y", "z"]
    names[depth_axis(result)] += "\n(depth)"
    return names


def has_prior(result) -> bool:
    """True when the fit had a prior on the camera pose (a setup with a finite ``camera_nominal``)."""
    setup = result.setup
    return setup is not None and bool(np.all(np.isfinite(setup.eMc_nominal)))


def _direction_label(vector: np.ndarray, aMc: np.ndarray, prior_information: np.ndarray, frame: str) -> str:
    """'rotation about e(...)' or 'translation along e(...)' for an eigen-direction of xi, in the camera's
    parent frame ``frame`` (``e`` or ``b``)."""
    v, w = vector[:3], vector[3:]
    rotation_share = w @ prior_information[3:, 3:] @ w
    translation_share = v @ prior_information[:3, :3] @ v
    aRc = aMc[:3, :3]
    if rotation_share >= translation_share:
        axis, kind = aRc @ w, "rotation about"
    else:
        axis, kind = aRc @ v, "translation along"
    axis = axis / np.linalg.norm(axis)
    axis = axis * np.sign(axis[np.argmax(np.abs(axis))])
    return f"{kind} {frame}({axis[0]:+.2f}, {axis[1]:+.2f}, {axis[2]:+.2f})"


def _std_panel(ax, part: slice, scale: float, prior_std: np.ndarray, posterior_std: np.ndarray, prior: bool) -> None:
    """One panel of std per camera axis: prior (when there is one) and posterior bars, with the ratio or value."""
    x = np.arange(3)
    if prior:
        ax.bar(x - 0.2, scale * prior_std[part], width=0.4, color="#bdbdbd", label="prior (mounting tolerance)")
    ax.bar(x + 0.2 if prior else x, scale * posterior_std[part], width=0.4, color=INLIER_COLOUR,
           label="posterior (this fit)")
    for k in range(3):
        std = posterior_std[part][k]
        text = f"×{std / prior_std[part][k]:.2f}" if prior else f"{scale * std:.3f}"
        ax.annotate(text, (k + 0.2 if prior else k, scale * posterior_std[part][k]), textcoords="offset points",
                    xytext=(0, 3), ha="center", fontsize=9)
    top = max(prior_std[part].max() if prior else 0.0, posterior_std[part].max())
    ax.set_ylim(top=1.4 * scale * top)


def uncertainty_figure(result, path: str | Path) -> Path:
    """Prior against posterior std per axis of ``xi``, and per eigen-direction with the undetermined ones.

    Without a prior (no ``camera_nominal``) only the posterior is drawn; the directions are then
    compared with the default mounting tolerance that the undetermined-direction test uses.
    """
    prior = has_prior(result)
    reference_std = np.sqrt(np.diag(np.linalg.inv(result.diagnostics.prior_information)))
    posterior_std = result.camera.std
    frame = "b" if result.camera.parent == "base" else "e"
    figure = _figure(14.0, 5.6)
    grid = figure.add_gridspec(1, 3, width_ratios=[1, 1, 1.6])
    panels = [(slice(0, 3), 1e3, "translation std [mm]", "translation (v of ξ)"),
              (slice(3, 6), 180 / np.pi, "rotation std [deg]", "rotation (w of ξ)")]
    for column, (part, scale, ylabel, title) in enumerate(panels):
        ax = figure.add_subplot(grid[0, column])
        _std_panel(ax, part, scale, reference_std, posterior_std, prior)
        ax.set_xticks(np.arange(3), camera_axis_names(result))
        ax.set_xlabel("camera axis")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(True, axis="y", alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    ax = figure.add_subplot(grid[0, 2])
    ratios, vectors = information_ratios(result.diagnostics.data_information, result.diagnostics.prior_information)
    shrink = 1.0 / np.sqrt(1.0 + np.maximum(ratios, 0.0))
    undetermined = ratios < UNOBSERVABLE_RATIO
    labels = [_direction_label(vectors[:, k], result.camera.aMb, result.diagnostics.prior_information, frame)
              for k in range(6)]
    y = np.arange(6)
    ax.barh(y, shrink, color=np.where(undetermined, "#ff7f0e", INLIER_COLOUR))
    limit = 1.0 / np.sqrt(1.0 + UNOBSERVABLE_RATIO)
    ax.axvline(limit, color="#ff7f0e", linestyle="--",
               label=f"undetermined above {limit:.2f} (data < ¼ {'prior' if prior else 'reference'})")
    for k in range(6):
        if undetermined[k]:
            ax.text(shrink[k] / 2, k, f"undetermined ({shrink[k]:.2f})", ha="center", va="center",
                    color="white", fontsize=10, fontweight="bold")
        else:
            ax.annotate(f"{shrink[k]:.2f}", (shrink[k], k), textcoords="offset points", xytext=(4, 0),
                        va="center", fontsize=9)
    ax.set_yticks(y, labels, fontsize=9)
    ax.set_xlim(0, 1.35)
    ax.invert_yaxis()
    against = "prior std" if prior else "reference std (1 cm, 2°)"
    ax.set_xlabel(f"posterior std / {against}\nalong the direction")
    ax.set_title("What the data narrowed, weakest first")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(True, axis="x", alpha=0.3)
    pose = f"{frame}Mc"
    what = "prior against posterior" if prior else "posterior (no prior given)"
    figure.suptitle(f"Camera pose: {what} 1-sigma of ξ ({pose}_true = {pose}·exp(ξ))", fontsize=12)
    return save_png(figure, path)


def spread_figure(result, path: str | Path) -> Path:
    """Hand-eye: per pose, the target ``bMe_i eMc cMo_i`` away from ``bMo`` (eye-to-hand: ``inverse(bMe_i) bMc cMo_i``
    away from ``eMo``), mm and deg, rejected in red."""
    spread, numbers = result.spread, result.measurements.numbers
    colours = [INLIER_COLOUR if kept else OUTLIER_COLOUR for kept in result.inliers]
    figure = _figure(max(6.0, 0.35 * len(numbers) + 2.0), 5.0)
    top, bottom = figure.subplots(2, 1, sharex=True)
    positions = np.arange(len(numbers))
    top.bar(positions, 1e3 * spread.translation_m, color=colours, width=0.7)
    top.axhline(1e3 * spread.translation_rms_m, color=NOMINAL_COLOUR, linestyle="--", linewidth=1, label="RMS")
    top.set_ylabel("distance [mm]")
    top.legend(loc="upper right", fontsize=9)
    bottom.bar(positions, np.degrees(spread.rotation_rad), color=colours, width=0.7)
    bottom.axhline(np.degrees(spread.rotation_rms_rad), color=NOMINAL_COLOUR, linestyle="--", linewidth=1)
    bottom.set_ylabel("angle [deg]")
    bottom.set_xticks(positions, [str(k) for k in numbers], fontsize=8)
    bottom.set_xlabel("pose (file number); red: rejected")
    where = "on the end effector" if result.camera.parent == "base" else "in the base"
    top.set_title(f"Target seen from each pose,\naway from the estimated target {where}", fontsize=11)
    return save_png(figure, path)
