"""``camtip intrinsics``: the summary it prints and its coverage figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np

DIGITS = {"fx": 2, "fy": 2, "cx": 2, "cy": 2}
"""Decimals of the pinhole parameters (pixels); the distortion gets significant figures."""


def intrinsic_text(name: str, value: float, std: float) -> str:
    """``fx    598.12 ± 0.10 px`` or ``k1 -0.01234 ± 0.00009``: an intrinsic with its 1-sigma, fixed decimals (never
    an exponent), as every summary prints it (``camtip intrinsics``, ``handeye --refine-intrinsics``)."""
    if name in DIGITS:
        return f"{name} {value:9.{DIGITS[name]}f} ± {std:.{DIGITS[name]}f} px"
    return f"{name} {value:+.5f} ± {std:.5f}"


def intrinsic_value(name: str, value: float) -> str:
    """The value alone, with the decimals of :func:`intrinsic_text` (and its unit)."""
    return f"{value:.{DIGITS[name]}f} px" if name in DIGITS else f"{value:+.5f}"


def format_intrinsics(result) -> str:
    """The human summary of a :class:`camtip.api.IntrinsicsResult`."""
    fit = result.fit
    width, height = fit.image_size
    lines = [f"Camera intrinsics from {len(fit.used)} of {len(result.images.files)} images "
             f"({width}x{height} px, {result.board.describe()}), model {fit.model}:"]
    lines += ["  " + intrinsic_text(n, v, s) for n, v, s in zip(fit.names, fit.values, fit.std)]
    lines.append(f"  feature noise {fit.pixel_sigma:.3f} px per coordinate, reprojection RMS {fit.rms_px:.3f} px; "
                 f"coverage: {fit.coverage.describe()}")
    lines += _visp_lines(result)
    lines.append("Per image (reprojection RMS, px):")
    for view in fit.views:
        mark = "" if view.used else f"  LEFT OUT: {view.reason}"
        lines.append(f"  {Path(view.name).name:<24} {view.rms_px:7.3f}  ({view.features} features){mark}")
    lines += [f"warning: {w}" for w in result.warnings]
    return "\n".join(lines)


def _visp_lines(result) -> list[str]:
    """camera.xml's two models, each fitted to the same images, and how well each reproduces them."""
    lines = ["camera.xml (ViSP), each model fitted to the images on its own:"]
    for kind, camera in (("perspectiveProjWithDistortion", result.visp_with),
                         ("perspectiveProjWithoutDistortion", result.visp_without)):
        kud = f", kud {camera.distortion[0]:+.5f}" if camera.has_distortion else ""
        rms = result.visp_rms_px.get(kind)
        lines.append(f"  {kind:<33} fx {camera.K[0, 0]:.2f} fy {camera.K[1, 1]:.2f}{kud}, reprojection RMS "
                     + ("?" if rms is None else f"{rms:.3f} px"))
    return lines


def coverage_figure(fit, path: str | Path) -> Path:
    """Where the features fell in the image (used views by colour, rejected ones red) and each view's RMS."""
    from .figures import OUTLIER_COLOUR, _figure, save_png

    width, height = fit.image_size
    figure = _figure(11.0, 4.2)
    where, rms = figure.subplots(1, 2, width_ratios=[1.5, 1.0])
    rows, columns = fit.coverage.occupied.shape
    for j in range(rows):
        for i in range(columns):
            if not fit.coverage.occupied[j, i]:
                where.add_patch(_cell(i * width / columns, j * height / rows, width / columns, height / rows))
    for view, points in zip(fit.views, fit.points):
        if view.used:
            where.plot(points[:, 0], points[:, 1], ".", markersize=2)
        else:
            where.plot(points[:, 0], points[:, 1], "x", color=OUTLIER_COLOUR, markersize=4)
    where.set_xlim(-0.5, width - 0.5)
    where.set_ylim(height - 0.5, -0.5)
    where.set_aspect("equal")
    where.set_xticks(np.linspace(0, width, columns + 1))
    where.set_yticks(np.linspace(0, height, rows + 1))
    where.grid(True, linewidth=0.5)
    where.set_title(f"features of {len(fit.used)} images ({fit.coverage.describe()}; grey: none)", fontsize=9)
    where.set_xlabel("u (px)")
    where.set_ylabel("v (px)")
    labels = [Path(view.name).stem for view in fit.views]
    values = [view.rms_px for view in fit.views]
    bar_colours = ["#1f5fa8" if view.used else OUTLIER_COLOUR for view in fit.views]
    rms.barh(np.arange(len(values)), values, color=bar_colours)
    rms.set_yticks(np.arange(len(values)), labels, fontsize=7)
    rms.invert_yaxis()
    rms.set_xlabel("reprojection RMS (px); red: left out")
    return save_png(figure, path)


def _cell(u: float, v: float, w: float, h: float):
    from .._extras import require

    Rectangle = require("matplotlib.patches", "report").Rectangle
    return Rectangle((u - 0.5, v - 0.5), w, h, color="#d9d9d9", zorder=0)
