"""``camtip intrinsics``: the camera's intrinsics from board images, and their files."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..io.files import atomic_write_text, prepare_output_folder


MIN_SELF_CALIBRATION_VIEWS = 10
"""``camtip handeye --board`` without intrinsics: fewest images with the board to calibrate them from."""


MIN_COVERAGE_CELLS = 8
"""... and fewest cells of the 4 x 4 grid over the image that must hold features (half the image)."""


INTRINSICS_FILES = ("camera_info.yaml", "camera.xml", "camera_opencv.yaml")
"""What ``camtip intrinsics --out DIR`` writes: ROS camera_info, ViSP camera XML, OpenCV YAML."""


@dataclass(eq=False)
class IntrinsicsResult:
    """What :func:`intrinsics` calibrated, and the files it wrote.

    Attributes
    ----------
    folder : str
    board : camtip.vision.boards.BoardSpec
    fit : camtip.vision.intrinsics.IntrinsicsFit
        The parameters, their covariance, every view's fit, the coverage.
    camera : camtip.io.camera_model.CameraIntrinsics
        The calibrated intrinsics (the model asked for).
    visp_with, visp_without : CameraIntrinsics
        Fits of ViSP's models (radial ``k1`` only; no distortion) to the same views, for
        ``camera.xml``.
    images : camtip.io.calibration_images.CalibrationImages
    warnings : list of str
    files : list of Path
        Written by :func:`write_intrinsics`.
    """

    folder: str
    board: object
    fit: object
    camera: object
    visp_with: object
    visp_without: object
    images: object
    warnings: list
    files: list
    visp_rms_px: dict = field(default_factory=dict)
    """The reprojection RMS (px) of each ViSP model's own fit, by ViSP's model type."""


def intrinsics(folder: str | Path, board, *, rational: bool = False) -> IntrinsicsResult:
    """Calibrate the camera's intrinsics from the board images of a folder (``camtip intrinsics``).

    Parameters
    ----------
    folder : path
        Images (:mod:`camtip.io.calibration_images`).
    board : camtip.vision.boards.BoardSpec
    rational : bool
        OpenCV's rational model (8 distortion coefficients) instead of plumb_bob (5).

    Returns
    -------
    IntrinsicsResult

    Raises
    ------
    InputError
        For a missing folder, images of different sizes, or fewer than 3 images with the board.
    """
    from ..io.calibration_images import CalibrationImagesError, read_calibration_images
    from ..io.camera_model import CameraIntrinsics
    from ..vision.intrinsics import MIN_VIEWS, calibrate_intrinsics

    images = read_calibration_images(folder, board)
    if len(images.views) < MIN_VIEWS:
        raise CalibrationImagesError("too few images with the board", path=str(folder),
                                     expected=f"at least {MIN_VIEWS} (10 or more for a useful ±)",
                                     found=f"the board in {len(images.views)} of {len(images.files)} images")
    try:
        fit = calibrate_intrinsics(images.views, images.image_size, rational=rational)
        used = [view for view, fitted in zip(images.views, fit.views) if fitted.used]
        simpler = [calibrate_intrinsics(used, images.image_size, distortion=kind, reject_ratio=np.inf)
                   for kind in ("k1", "none")]
    except ValueError as exc:
        raise CalibrationImagesError("the intrinsics cannot be fitted", path=str(folder),
                                     expected="views of the board from several directions", found=str(exc)) from exc
    width, height = images.image_size
    camera, visp_with, visp_without = (
        CameraIntrinsics(f.K, f.distortion, width, height, str(folder), f"camtip intrinsics {model}")
        for f, model in ((fit, fit.model), (simpler[0], "k1"), (simpler[1], "no distortion")))
    rms = {"perspectiveProjWithDistortion": simpler[0].rms_px, "perspectiveProjWithoutDistortion": simpler[1].rms_px}
    return IntrinsicsResult(str(folder), board, fit, camera, visp_with, visp_without, images,
                            images.warnings + _intrinsics_warnings(fit), [], rms)


def _intrinsics_warnings(fit) -> list[str]:
    warnings = [f"{view.name}: left out: {view.reason}" for view in fit.rejected]
    if len(fit.used) < MIN_SELF_CALIBRATION_VIEWS:
        warnings.append(f"only {len(fit.used)} images in the fit: take at least {MIN_SELF_CALIBRATION_VIEWS}, the "
                        "board tilted by 20-45 degrees in different directions")
    if fit.coverage.cells < MIN_COVERAGE_CELLS:
        warnings.append(f"{fit.coverage.describe()}: the distortion is extrapolated where there are none; take "
                        "views with the board near the corners and edges of the image")
    return warnings


def write_intrinsics(result: IntrinsicsResult, out: str | Path) -> list[Path]:
    """Write ``camera_info.yaml`` (ROS), ``camera.xml`` (ViSP) and ``camera_opencv.yaml`` into ``out``.

    The OpenCV YAML also holds ``parameter_std`` (the 1-sigma of ``fx fy cx cy`` and the
    distortion coefficients), ``pixel_sigma_px`` and ``reprojection_rms_px``.
    """
    from ..io.camera_model import write_visp_camera_xml

    out = prepare_output_folder(out, "the --out folder")
    paths = [out / name for name in INTRINSICS_FILES]
    _write_ros_and_opencv(paths[0], paths[2], result.camera, result.fit.pixel_sigma, result.fit.rms_px,
                          result.fit.std, [Path(view.name) for view in result.fit.used])
    write_visp_camera_xml(paths[1], result.visp_with, without_distortion=result.visp_without)
    result.files += paths
    return paths


def _write_ros_and_opencv(ros_path: Path, opencv_path: Path, camera, pixel_sigma: float, rms_px: float,
                          std: np.ndarray, images: list[Path] = ()) -> None:
    """``camera_info.yaml`` and ``camera_opencv.yaml`` (with ``parameter_std``, ``pixel_sigma_px``,
    ``reprojection_rms_px`` and the digests of the ``images`` fitted) of calibrated intrinsics."""
    from ..io.camera_model import IMAGE_DIGESTS_KEY, image_digest, write_opencv_yaml, write_ros_camera_info

    write_ros_camera_info(ros_path, camera)
    write_opencv_yaml(opencv_path, camera, scalars={"pixel_sigma_px": pixel_sigma, "reprojection_rms_px": rms_px},
                      matrices={"parameter_std": np.asarray(std).reshape(1, -1)},
                      strings={IMAGE_DIGESTS_KEY: [image_digest(path) for path in images]} if images else None)


def _visp_models(result: IntrinsicsResult) -> dict:
    """``visp_models``: each model of ``camera.xml``, fitted to the images on its own, with its reprojection RMS."""
    models = {}
    for kind, camera in (("perspectiveProjWithDistortion", result.visp_with),
                         ("perspectiveProjWithoutDistortion", result.visp_without)):
        K = camera.K
        models[kind] = {"px": float(K[0, 0]), "py": float(K[1, 1]), "u0": float(K[0, 2]), "v0": float(K[1, 2]),
                        "reprojection_rms_px": result.visp_rms_px.get(kind)}
        if camera.has_distortion:
            models[kind]["kud"] = float(camera.distortion[0])
    return models


def intrinsics_to_dict(result: IntrinsicsResult) -> dict:
    """The ``camtip intrinsics --json`` summary (docs/formats.md)."""
    fit = result.fit
    by_name = {view.name: view for view in fit.views}
    images = []
    for file in result.images.files:
        view = by_name.get(file)
        images.append({"file": file, "found": view is not None, "used": bool(view and view.used),
                       "reprojection_rms_px": None if view is None else view.rms_px,
                       "reason": "" if view is None or view.used else view.reason})
    return {"model": fit.model, "image_size": list(fit.image_size),
            "camera_matrix": fit.K.tolist(), "distortion_coefficients": fit.distortion.tolist(),
            "parameters": {n: {"value": float(v), "std": float(s)} for n, v, s in zip(fit.names, fit.values, fit.std)},
            "names": list(fit.names), "covariance": fit.covariance.tolist(),
            "pixel_sigma_px": fit.pixel_sigma, "reprojection_rms_px": fit.rms_px,
            "visp_models": _visp_models(result),
            "coverage": {"grid": list(fit.coverage.occupied.shape[::-1]), "cells": fit.coverage.cells,
                         "occupied": fit.coverage.occupied.astype(int).tolist()},
            "images": images, "files": [str(p) for p in result.files], "warnings": list(result.warnings)}


def write_intrinsics_json(path: str | Path, result: IntrinsicsResult) -> None:
    import json

    atomic_write_text(path, json.dumps(intrinsics_to_dict(result), indent=2) + "\n")


def write_intrinsics_report(result: IntrinsicsResult, directory: str | Path) -> Path:
    """The coverage figure ``coverage.png`` in ``directory`` (created if needed)."""
    from ..report.intrinsics import coverage_figure

    directory = prepare_output_folder(directory, "the --report folder")
    path = coverage_figure(result.fit, directory / "coverage.png")
    result.files.append(path)
    return path


def intrinsics_text(result: IntrinsicsResult) -> str:
    from ..report.intrinsics import format_intrinsics

    return format_intrinsics(result)


def _self_calibrated_intrinsics(folder, board, refine: bool = False):
    """The intrinsics of a hand-eye image folder without an intrinsics file, from its own images, a warning,
    and the 1 sigma of their ``fx`` (px).

    Raises
    ------
    InputError
        With fewer than :data:`MIN_SELF_CALIBRATION_VIEWS` images with the board, or features
        in fewer than :data:`MIN_COVERAGE_CELLS` cells of the image, saying which.
    """
    from ..io.calibration_images import CalibrationImagesError

    if not Path(folder).is_dir():
        return None, [], None  # read_image_folder says so
    result = intrinsics(folder, board)
    fit = result.fit
    missing = []
    if len(fit.used) < MIN_SELF_CALIBRATION_VIEWS:
        missing.append(f"{len(fit.used)} images with the board fit (need {MIN_SELF_CALIBRATION_VIEWS})")
    if fit.coverage.cells < MIN_COVERAGE_CELLS:
        missing.append(f"{fit.coverage.describe()} (need {MIN_COVERAGE_CELLS})")
    if missing:
        raise CalibrationImagesError("no intrinsics file, and too little in the images to calibrate them",
                                     path=str(folder),
                                     expected="camera.xml or camera_info.yaml in the folder, --camera FILE, or "
                                              f"at least {MIN_SELF_CALIBRATION_VIEWS} images with the board whose "
                                              f"features cover {MIN_COVERAGE_CELLS} of the 16 cells of the image",
                                     found="; ".join(missing))
    std = dict(zip(fit.names, fit.std))
    warning = (f"no intrinsics file in {folder} (camera.xml, camera_info.yaml, camera_opencv.yaml) nor --camera: "
               "the intrinsics were "
               f"calibrated from the same {len(fit.used)} images first ({result.camera.describe()}; ± fx "
               f"{std['fx']:.2f}, fy {std['fy']:.2f}, cx {std['cx']:.2f}, cy {std['cy']:.2f} px), "
               + ("the start of --refine-intrinsics" if refine else
                  "and the board poses' covariances do not include their uncertainty; camtip intrinsics writes them "
                  "to a file"))
    return result.camera, [warning] + _intrinsics_warnings(fit), float(std["fx"])
