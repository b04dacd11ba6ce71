"""The calibration report: PNG figures and a ``report.md`` that names them.

``report.md`` states the result with its 1-sigma, every warning, each measurement's verdict
(used or rejected, with its chi-square), the figures with what they show, and the robot-model
snippets of the run (URDF origin, xacro arguments, the camera YAML), ready to paste.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._extras import require
from ..io.files import atomic_write_text, check_output_folder, prepare_output_folder
from ..io.result_json import result_to_dict, tip_offsets, urdf_origin
from .summary import format_summary

DOCUMENT_NAME = "report.md"


@dataclass
class ReportFiles:
    """What :func:`write_report` wrote.

    Attributes
    ----------
    directory : Path
    document : Path
        ``report.md``.
    figures : dict of str to Path
        Figure name to PNG path, in the order the document shows them.
    """

    directory: Path
    document: Path
    figures: dict[str, Path] = field(default_factory=dict)


# name, file, title, what to read in it
FIGURES = (
    ("residuals", "residuals.png", "Residuals per measurement",
     "Each dot is one measurement's residual `inverse(eMc)·(e_t + Δ_i) − cMo_i·o_h` along a camera axis "
     "(x is the depth axis), in mm. The shaded bands are the ±1σ and ±2σ that the noise model expects "
     "for that measurement (they differ because the lever arm of the part's orientation noise does). "
     "Rejected measurements are red, with their value and leave-one-out χ²; a triangle at the edge "
     "means the value lies beyond the panel."),
    ("outlier_test", "outlier_test.png", "Gross-error test",
     "The leave-one-out χ² (3 degrees of freedom, log scale) of every measurement against the "
     "rejection threshold (dashed). Red bars are the measurements the estimate did not trust; for a "
     "good measurement the value is typically near the dotted median."),
    ("geometry", "geometry.png", "Geometry in the end-effector frame",
     "Three orthographic views, in mm. Circles: where the hole sat, `e_t + Δ_i`. Grey crosses: the "
     "measured holes mapped into the end-effector frame by the nominal camera pose; blue dots: by the "
     "calibrated one (a line joins each to its circle: the residual). The star is the calibrated "
     "tooltip, the triangles the nominal (grey) and calibrated (green) camera origins with their "
     "depth axis."),
    ("uncertainty", "uncertainty.png", "Prior against posterior",
     "The 1σ of the camera pose error ξ before (grey, the mounting tolerance) and after (blue) the "
     "calibration, per camera axis, with the ratio. Right: the same along the directions the data "
     "inform least; a direction in orange is not determined by these data (the data "
     "carry less than a quarter of the prior's information along it)."),
)


HANDEYE_FIGURES = (
    ("spread", "spread.png", "Spread of the target over the poses",
     "For each pose (file number), how far the target `bMe_i·eMc·cMo_i` lies from the estimated target in "
     "the robot base `bMo`: distance (mm, top) and angle (deg, bottom). The dashed line is the RMS; "
     "rejected poses are red."),
    ("reprojection", "reprojection.png", "Corner reprojection per image",
     "The RMS of each image's detected corners against the board pose fitted to that image alone (px). "
     "Grey: the image was skipped (board not found, or no robot pose); red: the calibration rejected "
     "the pose."),
    ("worst_image", "worst_image.png", "The worst image, predicted through the robot",
     "The image whose corners the calibration predicts worst: detected corners (green crosses) against "
     "the corners predicted through the robot pose, `inverse(bMe_i·eMc)·bMo` (red circles); the error "
     "vectors are magnified as the legend says. A few pixels is the robot's accuracy; tens of pixels "
     "mean a wrong pose pairing or a misdetected board."),
)


def report_paths(directory: str | Path, kind: str = "points") -> list[Path]:
    """Every file :func:`write_report` may write into ``directory`` (to check them before solving)."""
    directory = Path(directory)
    figures = HANDEYE_FIGURES if kind == "handeye" else FIGURES
    return [directory / file for _, file, _, _ in figures] + [directory / DOCUMENT_NAME]


REPORT_FOLDER = "the report folder"
"""How errors name the folder of :func:`write_report`."""


def check_report_folder(directory: str | Path) -> None:
    """Raise OutputError when ``directory`` cannot be (or become) a folder accepting files.

    Checked before any work; nothing is created (see :func:`camtip.io.files.check_output_folder`).
    A missing matplotlib is a MissingDependencyError here, before any file is written.
    """
    require("matplotlib", "report")
    check_output_folder(directory, REPORT_FOLDER)


def prepare_report_folder(directory: str | Path) -> Path:
    """Create ``directory`` if needed and check it accepts files, before any report file is written."""
    return prepare_output_folder(directory, REPORT_FOLDER)


def _pm(values, stds, scale: float, digits: int) -> list[str]:
    return [f"{scale * v:+.{digits}f} ± {scale * s:.{digits}f}" for v, s in zip(values, stds)]


def _result_table(result, data: dict) -> list[str]:
    camera = data["camera_in_end_effector"]
    tip_std = np.sqrt(np.diag(result.tooltip.covariance))
    rows = [("camera translation x, y, z [mm]", _pm(camera["translation"], camera["translation_std"], 1e3, 2)),
            ("camera roll, pitch, yaw [deg] (URDF rpy)", _pm(camera["rpy"], camera["rpy_std"], 180 / np.pi, 3)),
            ("tooltip x, y, z [mm]", _pm(result.tooltip.in_end_effector, tip_std, 1e3, 2))]
    lines = ["| quantity (end-effector frame, ± 1σ) | x / roll | y / pitch | z / yaw |", "|---|---|---|---|"]
    lines += [f"| {name} | " + " | ".join(values) + " |" for name, values in rows]
    quaternion = ", ".join(f"{q:+.6f}" for q in camera["quaternion_xyzw"])
    lines += ["", f"Camera quaternion (x, y, z, w): {quaternion}. Tooltip in the camera frame (mean of the "
              "measured holes): " + ", ".join(f"{1e3 * v:+.2f}" for v in result.tooltip_in_camera) + " mm."]
    return lines


def _measurement_table(result) -> list[str]:
    lines = ["| # | source | residual x, y, z [mm] | abs [mm] | χ² (3 dof) | verdict |", "|---|---|---|---|---|---|"]
    for i in range(len(result.measurements)):
        r = 1e3 * result.residuals[i]
        d2 = result.mahalanobis2[i]
        verdict = (f"**rejected** (χ² {d2:.1f} > {result.outlier_threshold:.2f})" if not result.inliers[i]
                   else "used")
        lines.append(f"| {i} | {result.measurements.describe(i)} | " + ", ".join(f"{v:+.2f}" for v in r)
                     + f" | {np.linalg.norm(r):.2f} | {d2:.2f} | {verdict} |")
    return lines


def _snippets(result, data: dict) -> list[str]:
    if getattr(result.setup, "robot", None) is not None:
        # A setup with a robot model: the joints to edit may sit above the calibrated frame;
        # the summary's robot lines give their origins (aMr_new, docs/solve.md).
        from .summary import robot_model_lines

        return ["```text", *[line for line in robot_model_lines(result) if line], "```"]
    camera = data["camera_in_end_effector"]
    x, y, z = camera["translation"]
    roll, pitch, yaw = camera["rpy"]
    xacro = " ".join(f"{k}:={v:.6f}" for k, v in tip_offsets(result).items())
    return [
        "Camera joint (parent: the end effector, child: the calibrated camera frame):", "",
        "```xml", urdf_origin(result.eMc), "```", "",
        "The camera YAML that the cell's `ref_camera_joint` reads:", "",
        "```yaml", "camera:", f"  x: {x:.6f}", f"  y: {y:.6f}", f"  z: {z:.6f}",
        f"  roll: {roll:.6f}", f"  pitch: {pitch:.6f}", f"  yaw: {yaw:.6f}", "```", "",
        "Tooltip xacro arguments (calibrated tooltip minus the nominal one, m):", "",
        "```", xacro, "```",
    ]


def _figure_lines(table, figures: dict[str, Path]) -> list[str]:
    """A section per figure written: numbered heading, the image, what to read in it."""
    lines = []
    for number, (name, _, title, caption) in enumerate(table, start=1):
        if name in figures:
            file = figures[name].name
            lines += [f"### Figure {number}: {title} (`{file}`)", "", f"![{title}]({file})", "", caption, ""]
    return lines


def format_document(result, figures: dict[str, Path]) -> str:
    """The Markdown text of the report; ``figures`` maps figure names to their files."""
    data = result_to_dict(result)
    count, kept = len(result.measurements), int(result.inliers.sum())
    sources = sorted({path for path, _ in result.measurements.sources})
    lines = ["# camtip calibration report", "",
             f"Measurements: {', '.join(f'`{s}`' for s in sources) or '(in memory)'}; setup: "
             f"`{result.setup.path or '(in memory)'}`. {count} measurements, {kept} used, "
             f"{count - kept} rejected; residual RMS of those used {1e3 * result.residual_rms_m:.2f} mm.", "",
             "## Result", ""]
    lines += _result_table(result, data)
    lines += ["", "## Warnings", ""]
    lines += [f"- {w}" for w in result.warnings] or ["None."]
    lines += ["", "## Measurements", ""] + _measurement_table(result)
    lines += ["", "## Figures", ""]
    lines += _figure_lines(FIGURES, figures)
    lines += ["## For the robot model", ""] + _snippets(result, data)
    lines += ["", "## The summary `camtip solve` printed", "", "```text", format_summary(result), "```"]
    return "\n".join(lines) + "\n"


def write_report(result, directory: str | Path) -> ReportFiles:
    """Draw the figures and write ``report.md`` into ``directory`` (created if needed), atomically.

    Parameters
    ----------
    result : CalibrationResult
    directory : path

    Returns
    -------
    ReportFiles
    """
    from . import figures as draw

    if result.kind == "handeye":
        return _write_handeye_report(result, directory)
    directory = prepare_report_folder(directory)
    painters = {"residuals": draw.residuals_figure, "outlier_test": draw.outlier_test_figure,
                "geometry": draw.geometry_figure, "uncertainty": draw.uncertainty_figure}
    files = ReportFiles(directory, directory / DOCUMENT_NAME)
    for name, file, _, _ in FIGURES:
        files.figures[name] = painters[name](result, directory / file)
    atomic_write_text(files.document, format_document(result, files.figures))
    return files


def worst_prediction(result):
    """The image whose corners the calibration predicts worst through the robot pose.

    Returns
    -------
    (view, predicted_px, rms_px), or None without images.
    """
    if result.images is None or not result.images.views:
        return None
    from .. import se3
    from ..vision.pnp import project_points

    worst = None
    for view in result.images.views:
        cMo = se3.inverse(view.bMe @ result.eMc) @ result.target.bMo
        predicted = project_points(cMo, view.object_points, result.images.intrinsics)
        rms = float(np.sqrt(np.mean(np.sum((predicted - view.image_points) ** 2, axis=1))))
        if worst is None or rms > worst[2]:
            worst = (view, predicted, rms)
    return worst


def _handeye_figures(result, directory: Path) -> dict[str, Path]:
    from . import figures as draw

    files = {"spread": draw.spread_figure(result, directory / "spread.png")}
    if result.images is None:
        return files
    from .images import reprojection_rms_figure, worst_image_figure

    records = result.images.records
    numbers = result.measurements.numbers
    rejected = [str(numbers[i]) for i in result.outliers]
    files["reprojection"] = reprojection_rms_figure(
        [str(r.index) for r in records], [r.reprojection_rms_px if r.used else None for r in records],
        outliers=rejected, path=directory / "reprojection.png")
    worst = worst_prediction(result)
    if worst is not None:
        view, predicted, _ = worst
        files["worst_image"] = worst_image_figure(view.image_file, view.image_points, predicted,
                                                  path=directory / "worst_image.png")
    return files


def _pose_table(result) -> list[str]:
    numbers, spread = result.measurements.numbers, result.spread
    rms = {r.index: r.reprojection_rms_px for r in result.images.records} if result.images is not None else {}
    lines = [f"| pose | file | distance [mm] | angle [deg] | χ² ({result.outlier_dof} dof) | corner RMS [px] | verdict |",
             "|---|---|---|---|---|---|---|"]
    for i, k in enumerate(numbers):
        verdict = "used" if result.inliers[i] else f"**rejected** (χ² > {result.outlier_threshold:.2f})"
        corner = f"{rms[k]:.3f}" if rms.get(k) is not None else "-"
        lines.append(f"| {k} | {result.measurements.describe(i)} | {1e3 * spread.translation_m[i]:.3f} | "
                     f"{np.degrees(spread.rotation_rad[i]):.4f} | {result.mahalanobis2[i]:.2f} | {corner} | {verdict} |")
    return lines


def format_handeye_document(result, figures: dict[str, Path]) -> str:
    """The Markdown text of a hand-eye report."""
    data = result_to_dict(result)
    camera, target = data["camera_in_end_effector"], data["target_in_base"]
    count, kept = len(result.measurements), int(result.inliers.sum())
    lines = ["# camtip hand-eye report", "", f"{count} poses, {kept} used, {count - kept} rejected.", "",
             "## Result", "", "| pose (± 1σ) | x / roll | y / pitch | z / yaw |", "|---|---|---|---|"]
    for name, pose in (("camera in the end effector", camera), ("target in the robot base", target)):
        lines.append(f"| {name}, translation [mm] | " + " | ".join(_pm(pose["translation"], pose["translation_std"],
                                                                        1e3, 2)) + " |")
        lines.append(f"| {name}, URDF rpy [deg] | " + " | ".join(_pm(pose["rpy"], pose["rpy_std"], 180 / np.pi, 3))
                     + " |")
    if not result.determined:
        lines += ["", "**The data do not determine the camera pose: do not use these numbers.** See the "
                      "undetermined directions in the warnings."]
    lines += ["", "## Warnings", ""] + ([f"- {w}" for w in result.warnings] or ["None."])
    lines += ["", "## Poses", ""] + _pose_table(result) + ["", "## Figures", ""]
    lines += _figure_lines(HANDEYE_FIGURES, figures)
    if result.determined:
        lines += ["## For the robot model", "", "Camera joint (parent: the end effector, child: the camera frame):",
                  "", "```xml", data["camera_joint_origin"], "```", ""]
    lines += ["## The summary `camtip handeye` printed", "", "```text", format_summary(result), "```"]
    return "\n".join(lines) + "\n"


def _write_handeye_report(result, directory: str | Path) -> ReportFiles:
    directory = prepare_report_folder(directory)
    files = ReportFiles(directory, directory / DOCUMENT_NAME, _handeye_figures(result, directory))
    atomic_write_text(files.document, format_handeye_document(result, files.figures))
    return files
