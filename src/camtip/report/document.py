"""The calibration report of every kind: PNG figures, a ``report.md`` that names them, and
``report.html``, the same document with the figures embedded (one file a browser opens).

``report.md`` states the verdict (NOT DETERMINED, and why), the result with its 1-sigma,
every warning, each measurement's verdict (used or rejected, with its chi-square), the
figures with what they show, and the robot-model snippets of the run (URDF origin, xacro
arguments, the camera YAML), ready to paste. One document: a section or a figure appears
when the result has what it shows.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._extras import require
from ..io.files import atomic_write_text, check_output_folder, prepare_output_folder
from ..io.result_json import result_to_dict
from ..kinds import KINDS
from .figures import has_prior
from .html import HTML_NAME, markdown_to_html
from .summary import format_summary, residual_text, robot_model_lines

DOCUMENT_NAME = "report.md"


@dataclass
class ReportFiles:
    """What :func:`write_report` wrote.

    Attributes
    ----------
    directory : Path
    document : Path
        ``report.md``.
    page : Path
        ``report.html``: the document with every figure embedded.
    figures : dict of str to Path
        Figure name to PNG path, in the order the document shows them.
    """

    directory: Path
    document: Path
    page: Path
    figures: dict[str, Path] = field(default_factory=dict)


# name, file, title, what to read in it ({dof}: the gross-error test's degrees of freedom)
FIGURES = (
    ("residuals", "residuals.png", "Residuals per measurement",
     "Each dot is one measurement's residual `inverse(eMc)·(e_t + Δ_i) − cMo_i·o_h` along a camera axis "
     "(x is the depth axis), in mm. The shaded bands are the ±1σ and ±2σ that the noise model expects "
     "for that measurement (they differ because the lever arm of the part's orientation noise does). "
     "Rejected measurements are red, with their value and leave-one-out χ²; a triangle at the edge "
     "means the value lies beyond the panel."),
    ("outlier_test", "outlier_test.png", "Gross-error test",
     "The leave-one-out χ² ({dof} degrees of freedom, log scale) of every measurement against the "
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
    ("spread", "spread.png", "Spread of the target over the poses",
     "For each pose, how far the target `{spread_chain}` lies from the estimated target {target_where}: "
     "distance (mm, top) and angle (deg, bottom). The dashed line is the RMS; rejected poses are red."),
    ("reprojection", "reprojection.png", "Corner reprojection per image",
     "The RMS of each image's detected corners against the board pose fitted to that image alone (px). "
     "Grey: the image was skipped (board not found, or no robot pose); red: the calibration rejected "
     "the pose."),
    ("worst_image", "worst_image.png", "The worst image, predicted through the robot",
     "The image whose corners the calibration predicts worst: detected corners (green crosses) against "
     "the corners predicted through the robot pose, `{predicted_chain}` (red circles); the error "
     "vectors are magnified as the legend says. A few pixels is the robot's accuracy; tens of pixels "
     "mean a wrong pose pairing or a misdetected board."),
)


UNCERTAINTY_WITHOUT_PRIOR = (
    "The 1σ of the camera pose error ξ after the calibration, per camera axis (no prior: the setup gave no "
    "`camera_nominal`). Right: the same along the directions the data inform least, against the default "
    "mounting tolerance (1 cm, 2°); a direction in orange is not determined by these data (they carry less "
    "than a quarter of that tolerance's information along it).")
"""The uncertainty figure's caption when the fit had no prior on the camera."""


def report_paths(directory: str | Path) -> list[Path]:
    """Every file :func:`write_report` may write into ``directory`` (to check them before solving)."""
    directory = Path(directory)
    return [directory / file for _, file, _, _ in FIGURES] + [directory / DOCUMENT_NAME, directory / HTML_NAME]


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


POSE_NAMES = {"camera_in_end_effector": "camera in the end effector", "camera_in_base": "camera in the robot base",
              "target_in_base": "target in the robot base", "target_in_end_effector": "board on the end effector"}
CHAINS = {"end_effector": {"spread_chain": "bMe_i·eMc·cMo_i", "target_where": "in the robot base `bMo`",
                           "predicted_chain": "inverse(bMe_i·eMc)·bMo"},
          "base": {"spread_chain": "inverse(bMe_i)·bMc·cMo_i", "target_where": "on the end effector `eMo`",
                   "predicted_chain": "inverse(bMc)·bMe_i·eMo"}}
"""The words of the figure captions by the camera's parent frame: eye-in-hand, eye-to-hand (the camera in the base)."""


def _result_table(result, data: dict) -> list[str]:
    """Every estimate with its ± 1σ: the poses, the tooltip, the setup points."""
    rows = []
    for key, name in POSE_NAMES.items():
        if key in data:
            pose = data[key]
            rows += [(f"{name}, translation [mm]", _pm(pose["translation"], pose["translation_std"], 1e3, 2)),
                     (f"{name}, URDF rpy [deg]", _pm(pose["rpy"], pose["rpy_std"], 180 / np.pi, 3))]
    if result.tooltip is not None:
        rows.append(("tooltip in the end effector [mm]", _pm(data["tooltip_in_end_effector"],
                                                             np.sqrt(np.diag(result.tooltip.covariance)), 1e3, 2)))
    rows += [(f"{p.name} ({p.frame} frame) [mm]", _pm(p.value, p.std, 1e3, 2)) for p in result.setup_points]
    lines = ["| estimate (± 1σ) | x / roll | y / pitch | z / yaw |", "|---|---|---|---|"]
    lines += [f"| {name} | " + " | ".join(values) + " |" for name, values in rows]
    quaternion = ", ".join(f"{q:+.6f}" for q in data[f"camera_in_{result.camera.parent}"]["quaternion_xyzw"])
    lines += ["", f"Camera quaternion (x, y, z, w): {quaternion}."]
    if result.tooltip is not None:
        lines[-1] += (" Tooltip in the camera frame (mean of the measured holes): "
                      + ", ".join(f"{1e3 * v:+.2f}" for v in result.tooltip.in_camera) + " mm.")
    return lines


def _verdict(result) -> list[str]:
    if result.determined:
        return []
    return ["**NOT DETERMINED: the data do not determine the answer; do not use these numbers, and nothing "
            "was written to the robot model.**", ""] + [f"- {reason}" for reason in result.undetermined_reasons] + [""]


def _measurement_table(result) -> list[str]:
    """One row per measurement: its number, source, residual, χ² and verdict; the spread and corner RMS
    when the result has them."""
    diagnostics, spread = result.diagnostics, result.spread
    corner = {r.index: r.reprojection_rms_px for r in result.images.records} if result.images is not None else None
    header = ["#", "source", "residual", f"χ² ({diagnostics.outlier_dof} dof)"]
    header += ["target distance [mm]", "target angle [deg]"] if spread is not None else []
    header += ["corner RMS [px]"] if corner is not None else []
    lines = ["| " + " | ".join(header + ["verdict"]) + " |", "|" + "---|" * (len(header) + 1)]
    for i, number in enumerate(result.numbers):
        d2 = diagnostics.mahalanobis2[i]
        cells = [str(number), result.measurements.describe(i), residual_text(result, i), f"{d2:.2f}"]
        if spread is not None:
            cells += [f"{1e3 * spread.translation_m[i]:.3f}", f"{np.degrees(spread.rotation_rad[i]):.4f}"]
        if corner is not None:
            cells.append(f"{corner[number]:.3f}" if corner.get(number) is not None else "-")
        verdict = "used" if result.inliers[i] else f"**rejected** (χ² {d2:.1f} > {diagnostics.outlier_threshold:.2f})"
        lines.append("| " + " | ".join(cells + [verdict]) + " |")
    return lines


def _snippets(result, data: dict) -> list[str]:
    """What to paste into the robot model; only when the data determine the answer."""
    if not result.determined:
        return ["Nothing: the data do not determine the answer."]
    if result.robot_outputs is not None or result.camera.parent == "base":
        # the joints to edit may sit above the calibrated frame (aMr_new, docs/solve.md)
        return ["```text", *[line for line in robot_model_lines(result) if line], "```"]
    values = dict(zip(("x", "y", "z"), data["camera_in_end_effector"]["translation"]))
    values.update(zip(("roll", "pitch", "yaw"), data["camera_in_end_effector"]["rpy"]))
    lines = ["Camera joint (parent: the end effector, child: the calibrated camera frame):", "",
             "```xml", data["camera_joint_origin"], "```", "",
             "The camera YAML that the cell's `ref_camera_joint` reads:", "",
             "```yaml", "camera:", *[f"  {k}: {v:.6f}" for k, v in values.items()], "```"]
    if "xacro_args" in data:
        lines += ["", "Tooltip xacro arguments (calibrated tooltip minus the nominal one, m):", "",
                  "```", " ".join(f"{k}:={v:.6f}" for k, v in data["xacro_args"].items()), "```"]
    return lines


def _figure_lines(result, figures: dict[str, Path]) -> list[str]:
    """A section per figure written: numbered heading, the image, what to read in it."""
    lines = []
    written = [entry for entry in FIGURES if entry[0] in figures]
    for number, (name, _, title, caption) in enumerate(written, start=1):
        if name == "uncertainty" and not has_prior(result):
            title, caption = "Posterior uncertainty", UNCERTAINTY_WITHOUT_PRIOR
        file = figures[name].name
        lines += [f"### Figure {number}: {title} (`{file}`)", "", f"![{title}]({file})", "",
                  caption.format(dof=result.diagnostics.outlier_dof, **CHAINS[result.camera.parent]), ""]
    return lines


def _inputs_line(result) -> str:
    count, kept = len(result.measurements), int(result.inliers.sum())
    sources = sorted({path for path, _ in result.measurements.sources})
    setup = "none" if result.setup is None else f"`{result.setup.path or '(in memory)'}`"
    return (f"Inputs: {', '.join(f'`{s}`' for s in sources) or '(in memory)'}; setup: {setup}. {count} "
            f"measurements, {kept} used, {count - kept} rejected; residual RMS of those used "
            f"{1e3 * result.residual_rms_m:.2f} mm.")


def format_document(result, figures: dict[str, Path]) -> str:
    """The Markdown text of the report; ``figures`` maps figure names to their files."""
    data = result_to_dict(result)
    command = "camtip handeye" if KINDS[result.kind].hand_eye else "camtip solve"
    lines = [f"# camtip calibration report ({result.kind})", "", _inputs_line(result), "", "## Result", ""]
    lines += _verdict(result) + _result_table(result, data)
    lines += ["", "## Warnings", ""] + ([f"- {w}" for w in result.diagnostics.warnings] or ["None."])
    lines += ["", "## Measurements", ""] + _measurement_table(result)
    lines += ["", "## Figures", ""] + _figure_lines(result, figures)
    lines += ["## For the robot model", ""] + _snippets(result, data)
    lines += ["", f"## The summary `{command}` printed", "", "```text", format_summary(result), "```"]
    return "\n".join(lines) + "\n"


def _draw_figures(result, directory: Path) -> dict[str, Path]:
    """Every figure the result has the content for, in the order of :data:`FIGURES`."""
    from . import figures as draw

    files = {"outlier_test": draw.outlier_test_figure(result, directory / "outlier_test.png"),
             "uncertainty": draw.uncertainty_figure(result, directory / "uncertainty.png")}
    if "hole_in_camera" in result.diagnostics.residual_covariances:
        files["residuals"] = draw.residuals_figure(result, directory / "residuals.png")
    if result.tooltip is not None:
        files["geometry"] = draw.geometry_figure(result, directory / "geometry.png")
    if result.spread is not None:
        files["spread"] = draw.spread_figure(result, directory / "spread.png")
    if result.images is not None:
        files.update(_image_figures(result, directory))
    return {name: files[name] for name, *_ in FIGURES if name in files}


def _image_figures(result, directory: Path) -> dict[str, Path]:
    from .images import reprojection_rms_figure, worst_image_figure

    records = result.images.records
    rejected = [str(n) for n in result.outlier_numbers]
    files = {"reprojection": reprojection_rms_figure(
        [str(r.index) for r in records], [r.reprojection_rms_px if r.used else None for r in records],
        outliers=rejected, path=directory / "reprojection.png")}
    worst = worst_prediction(result)
    if worst is not None:
        view, predicted, _ = worst
        files["worst_image"] = worst_image_figure(view.image_file, view.image_points, predicted,
                                                  features=result.images.board.feature_name,
                                                  path=directory / "worst_image.png")
    return files


def write_report(result, directory: str | Path) -> ReportFiles:
    """Draw the figures and write ``report.md`` and ``report.html`` into ``directory`` (created if needed),
    each atomically.

    Parameters
    ----------
    result : CalibrationResult
        Of any kind: the figures and sections follow what it holds.
    directory : path

    Returns
    -------
    ReportFiles
    """
    directory = prepare_report_folder(directory)
    files = ReportFiles(directory, directory / DOCUMENT_NAME, directory / HTML_NAME, _draw_figures(result, directory))
    document = format_document(result, files.figures)
    atomic_write_text(files.page, markdown_to_html(document, directory, f"camtip calibration report ({result.kind})"))
    atomic_write_text(files.document, document)
    return files


def worst_prediction(result):
    """The image whose corners the calibration predicts worst through the robot pose.

    Returns
    -------
    (view, predicted_px, rms_px), or None without images.
    """
    if result.images is None or not result.images.views:
        return None
    from ..vision.pnp import project_points

    worst = None
    for view in result.images.views:
        cMo = predicted_target_in_camera(result, view.bMe)
        predicted = project_points(cMo, view.object_points, result.images.intrinsics)
        rms = float(np.sqrt(np.mean(np.sum((predicted - view.image_points) ** 2, axis=1))))
        if worst is None or rms > worst[2]:
            worst = (view, predicted, rms)
    return worst




def predicted_target_in_camera(result, bMe: np.ndarray) -> np.ndarray:
    """``cMo`` (4, 4, m) the calibration predicts at the robot pose ``bMe``: ``inverse(bMe eMc) bMo`` with the
    camera on the end effector, ``inverse(bMc) bMe eMo`` with the camera fixed in the cell (eye-to-hand)."""
    from .. import se3

    camera, target = result.camera.aMb, result.target.aMb
    if result.camera.parent == "base":
        return se3.inverse(camera) @ bMe @ target
    return se3.inverse(bMe @ camera) @ target
