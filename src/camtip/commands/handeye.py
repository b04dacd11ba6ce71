"""``camtip handeye``: the camera from hand-eye pose pairs or board images."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..calibration import calibrate
from ..errors import InputError
from ..io.files import prepare_output_folder
from ..io.setup_yaml import read_setup
from ..kinds import completed
from ..model import Measurements
from ..result import CalibrationWarning
from .intrinsics import INTRINSICS_FILES, _self_calibrated_intrinsics, _write_ros_and_opencv

if TYPE_CHECKING:
    from ..calibration import CalibrationResult
    from ..model import Setup


def load_handeye_setup(setup_path: str | Path | None, configuration: str = "eye_in_hand") -> Setup | None:
    """The optional setup of ``camtip handeye``: noise model and camera prior, every key optional.

    With a ``robot_model`` the camera nominal comes from it: ``eMc`` (the camera joint hanging from the
    end effector) for ``"eye_in_hand"``, ``bMc`` (the camera joint hanging from the base or world link)
    for ``"eye_to_hand"``; ``camera_joint`` may be omitted (found above ``camera_frame``).
    """
    if setup_path is None:
        return None
    setup = read_setup(setup_path, purpose="handeye")
    if setup.robot_model is not None:
        from ..robot.model import resolve_setup

        resolve_setup(setup, configuration, purpose="handeye")
    return setup


def handeye(folder: str | Path, *, setup_path: str | Path | None = None, board=None,
            camera_path: str | Path | None = None, configuration: str = "eye_in_hand",
            refine_intrinsics: bool = False) -> CalibrationResult:
    """Eye-in-hand calibration from a folder of chessboard data: ViSP pose files or the images.

    Without ``board``: reads ``pose_fPe_%d.yaml`` (or ``pose_rPe_%d.yaml``) with
    ``pose_cPo_%d.yaml``, paired by number. With ``board``: detects it in every
    ``image-%d.png`` (or ``.jpg``), paired by number with the robot pose files, and takes
    each board pose with its covariance from the corner noise (:mod:`camtip.io.image_folder`);
    ``pose_cPo`` files are then ignored. Either way the pairs are calibrated through
    :func:`camtip.calibrate` (hand-eye: the robot-pose model without hole rows).

    Parameters
    ----------
    folder : path
    setup_path : path, optional
        A setup YAML with the noise model (``localization_noise``, ``robot_pose_noise``) and
        the camera prior (``camera_nominal`` + ``prior_std``, or ``robot_model``); without
        it, no prior and the noise estimated from the data.
    board : camtip.vision.boards.BoardSpec, optional
        The calibration board in the images (:func:`camtip.vision.boards.make_board`).
    camera_path : path, optional
        The intrinsics (ViSP camera XML, ROS camera_info YAML, OpenCV YAML); default the one of
        ``folder/camera.xml``, ``camera_info.yaml``, ``camera_opencv.yaml`` the folder holds (two
        or more: an InputError naming them), else calibrated from the folder's own images (:func:`intrinsics`; a warning says so; at least
        :data:`MIN_SELF_CALIBRATION_VIEWS` images with the board and features in
        :data:`MIN_COVERAGE_CELLS` cells of the image, else an InputError saying which is missing).
    configuration : str
        ``"eye_in_hand"`` (default) or ``"eye_to_hand"``: the camera fixed in the cell, the board
        on the end effector (from pose files or images alike; the result's camera is then
        ``bMc`` and its target ``eMo``, see :func:`camtip.calibrate`).
    refine_intrinsics : bool
        With ``board``, eye-in-hand: estimate the intrinsics (``fx fy cx cy`` and the distortion
        coefficients of those given or calibrated first) jointly with the hand-eye from every
        image's corners (:func:`camtip.calibration.calibrate_hand_eye_with_intrinsics`). The
        intrinsics given are the start, and a prior when the file holds their ``parameter_std``
        (``camtip intrinsics``' ``camera_opencv.yaml``: a diagonal covariance); those calibrated
        from the same images are the start only (their corners would count twice). The
        result's ``intrinsics`` holds them with their covariance.

    Returns
    -------
    CalibrationResult
        ``eMc`` the camera in the end-effector frame (with images: the camera's optical
        frame), ``target.aMb`` (bMo) the target in the robot base, ``spread`` the per-pose spread;
        ``measurements.numbers`` the file numbers; with images, ``images`` the image folder
        (per image file: found, used, reprojection RMS).

    Raises
    ------
    InputError
        For unreadable files, or fewer than 3 usable poses.
    """
    from ..estimation.handeye import MIN_POSES
    from ..io.visp_yaml import HandEyeFileError

    if refine_intrinsics:
        _check_refinable(board, configuration)
    setup = load_handeye_setup(setup_path, configuration)
    measurements, images, tally, intrinsics_used = _handeye_measurements(folder, board, camera_path,
                                                                         refine_intrinsics)
    if len(measurements) < MIN_POSES:
        raise HandEyeFileError("too few usable poses", path=str(folder),
                               expected=f"at least {MIN_POSES} pose pairs (robot pose and board pose)",
                               found=f"{len(measurements)}: {tally()}")
    if refine_intrinsics:
        result, notes = _refined_hand_eye(measurements, setup, images, folder)
    else:
        result, notes = calibrate(measurements, setup, configuration=configuration), []
    return completed(result, warnings=notes, images=images, intrinsics_used=intrinsics_used)


def _handeye_measurements(folder, board, camera_path, refine: bool = False):
    """The pose pairs of a hand-eye folder as measurements (no offsets), the image folder if any, a
    function that says what the folder held (for a message), and the intrinsics used (None without images)."""
    if board is None:
        from ..io.handeye_folder import read_handeye_folder

        data = read_handeye_folder(folder)
        return Measurements(None, data.cMo, [(f, k) for f, k in zip(data.camera_files, data.indices)],
                            list(data.warnings), bMe=data.bMe, numbers=list(data.indices)), None, data.tally, None
    from ..io.image_folder import read_image_folder

    warnings, calibrated, fx_std = [], camera_path is None and not _has_intrinsics_file(folder), None
    if calibrated:
        camera_path, warnings, fx_std = _self_calibrated_intrinsics(folder, board, refine)
    images = read_image_folder(folder, board, intrinsics=camera_path)
    views = images.views
    return Measurements(None, images.cMo, [(v.image_file, v.index) for v in views], warnings + list(images.warnings),
                        bMe=images.bMe, cMo_covariance=images.covariances, numbers=images.indices,
                        board_units=_board_units(board, images.intrinsics),
                        cMo_covariance_bound=images.covariance_bounds), images, images.tally, \
        _intrinsics_used(images.intrinsics, calibrated, fx_std)


def _intrinsics_used(camera, calibrated: bool, fx_std: float | None = None) -> dict:
    """``intrinsics_used`` of the result: the file and its model, or calibrated from the images; ``fx_std_px``
    that calibration's, or the file's when it states one (``camtip intrinsics``' OpenCV YAML), else None."""
    from ..io.camera_model import read_parameter_std

    if not calibrated and camera.source is not None:
        std = read_parameter_std(camera.source, 4 + camera.distortion.size)
        fx_std = None if std is None else float(std[0])
    return {"file": None if calibrated else camera.source, "model": camera.model,
            "calibrated_from_images": calibrated, "description": camera.describe(), "fx_std_px": fx_std}


def _board_units(board, intrinsics):
    """The square size and focal length the board poses were computed with (to name a failed scale test)."""
    from ..estimation.board_scale import BoardUnits

    names = {"chessboard": "square", "charuco": "square", "circles": "circle spacing", "aprilgrid": "tag"}
    return BoardUnits(board.square_m, float(intrinsics.K[0, 0]) if intrinsics is not None else None,
                      names.get(board.kind, "marker"))


def _check_refinable(board, configuration: str) -> None:
    """``--refine-intrinsics`` takes the images of a camera on the end effector."""
    if board is None:
        raise InputError("--refine-intrinsics needs the images", expected="--board with --board-size and --square",
                         found="no --board")
    if configuration != "eye_in_hand":
        raise InputError("--refine-intrinsics is for a camera on the end effector",
                         expected="no --eye-to-hand with --refine-intrinsics", found="--eye-to-hand")


def _refined_hand_eye(measurements: Measurements, setup, images, folder) -> tuple[CalibrationResult, list]:
    """The hand-eye of an image folder with its intrinsics refined on every corner, and the warning on its
    intrinsics' images (:func:`_same_images_warnings`)."""
    from ..calibration import calibrate_hand_eye_with_intrinsics
    from ..estimation.reprojection import CornerData
    from ..vision.pnp import MAX_DISTORTION

    views = images.views
    counts = sorted({len(view.image_points) for view in views})
    if len(counts) > 1:
        raise InputError("--refine-intrinsics needs the whole board in every image", path=str(folder),
                         expected="the same number of corners in every used image",
                         found=f"{counts[0]} to {counts[-1]} corners")
    corners = CornerData(np.stack([view.bMe for view in views]), np.stack([view.image_points for view in views]),
                         np.stack([view.object_points for view in views]))
    camera = images.intrinsics
    if camera.distortion.size > MAX_DISTORTION:
        raise InputError("--refine-intrinsics cannot refine the tilt of a 14-coefficient distortion",
                         path=camera.source, expected=f"at most {MAX_DISTORTION} distortion coefficients",
                         found=f"{camera.distortion.size}")
    pixel_sigma = float(np.sqrt(np.mean([view.pixel_sigma**2 for view in views])))
    covariance = None
    if camera.source is not None and Path(camera.source).is_file():
        from ..io.camera_model import read_parameter_std

        std = read_parameter_std(camera.source, 4 + camera.distortion.size)
        covariance = None if std is None else np.diag(std**2)
    result = calibrate_hand_eye_with_intrinsics(measurements, setup, corners, camera.K, camera.distortion,
                                                pixel_sigma, intrinsics_covariance=covariance,
                                                source=camera.source or str(folder))
    notes = [] if covariance is None else _same_images_warnings(camera.source, [view.image_file for view in views])
    return result, notes


def _same_images_warnings(intrinsics_path: str, images: list[str]) -> list[CalibrationWarning]:
    """``intrinsics_same_images``: the prior of --refine-intrinsics was calibrated from some of these images."""
    from ..io.camera_model import image_digest, read_image_digests

    calibrated = read_image_digests(intrinsics_path)
    shared = [Path(path).name for path in images if image_digest(path) in calibrated]
    if not shared:
        return []
    listed = ", ".join(shared[:5]) + (", ..." if len(shared) > 5 else "")
    return [CalibrationWarning("intrinsics_same_images", (
        f"{intrinsics_path} was calibrated from {len(shared)} of these {len(images)} images ({listed}): "
        "--refine-intrinsics takes its parameter_std as a prior, so their corners count twice and the ± of the "
        "intrinsics and the camera is optimistic — refine from its camera_info.yaml (no prior), or calibrate the "
        "intrinsics from other images"))]


def write_refined_intrinsics(result: CalibrationResult, out: str | Path) -> list[Path]:
    """Write the intrinsics of ``handeye --refine-intrinsics`` into ``out``, as ``camtip intrinsics`` writes them.

    ``camera_info.yaml`` (ROS) and ``camera_opencv.yaml`` (with ``parameter_std``,
    ``pixel_sigma_px``, ``reprojection_rms_px``), and ``camera.xml`` (ViSP) when ViSP's model
    holds the distortion (none or ``k1`` only).

    Raises
    ------
    InputError
        When the result has no refined intrinsics.
    """
    from ..io.camera_model import CameraIntrinsics, write_visp_camera_xml

    refined = result.intrinsics
    if refined is None:
        raise InputError("no refined intrinsics to write", expected="--refine-intrinsics", found="none")
    images = result.images
    width, height = (images.intrinsics.width, images.intrinsics.height) if images is not None else (None, None)
    camera = CameraIntrinsics(refined.K, refined.distortion, width, height, refined.source,
                              "camtip handeye --refine-intrinsics")
    out = prepare_output_folder(out, "the --out-intrinsics folder")
    paths = [out / INTRINSICS_FILES[0], out / INTRINSICS_FILES[2]]
    fitted = [Path(view.image_file) for view in images.views] if images is not None else []
    _write_ros_and_opencv(paths[0], paths[1], camera, refined.pixel_sigma, refined.rms_px, refined.std, fitted)
    if not np.any(refined.distortion[1:] != 0.0):
        paths.append(out / INTRINSICS_FILES[1])
        write_visp_camera_xml(paths[-1], camera)
    return paths


def _has_intrinsics_file(folder) -> bool:
    """True when the folder holds an intrinsics file (several: the reader refuses them, naming them)."""
    from ..io.camera_model import intrinsics_files

    return bool(intrinsics_files(folder))
