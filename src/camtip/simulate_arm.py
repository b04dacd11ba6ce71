"""The UR10e cell's board views taken by an arm with kinematic errors, as a calibration sees them.

Pure math. :func:`camtip.arm.simulate_arm_views` gives the configurations, the true and the
recorded end-effector poses and the board in ``ref_camera_link``; here the camera is the
D435 colour optical frame ``k`` below it (:data:`camtip.simulate.OPTICAL_IN_REFERENCE`), the
board the cell's 9 x 6 chessboard of 27 mm in its pattern frame (OpenCV's: origin at the first
inner corner, z into the board; its centre where the generator's board frame is, as
:func:`camtip.simulate.render_eye_to_hand` places it), and each detected board pose gets the noise its
54 corners give at ``corner_noise_px`` (the RealSense colour camera_info of the public cell data):
``cMo = cMo_true @ exp(d)``, ``d ~ N(0, C)``, ``C = sigma^2 (J^T J)^-1`` with ``J`` the
projection's Jacobian (:func:`camtip.vision.pnp.projection_jacobian`, board frame).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from . import arm, se3
from .estimation.solver import Prior
from .estimation.unknowns import CAMERA, TARGET
from .io.camera_model import CameraIntrinsics
from .simulate import OPTICAL_IN_REFERENCE, _pattern_in_board, cell_setup
from .vision.boards import BoardSpec
from .vision.pnp import projection_jacobian

CORNER_NOISE_PX = 0.3
"""The real cell's corner residual (0.34 px RMS on the public cell data), per coordinate."""
CELL_BOARD = BoardSpec.chessboard(9, 6, 0.027)
D435_COLOUR = CameraIntrinsics(np.array([[606.6, 0.0, 320.6], [0.0, 605.5, 243.5], [0.0, 0.0, 1.0]]), np.zeros(5),
                               640, 480)


@dataclass
class ArmCell:
    """Board views of an arm with kinematic errors, in the optical frame, with the truth.

    Attributes
    ----------
    views : camtip.arm.ArmViews
        The configurations, the nominal and true arms (its board frame is the generator's).
    eMk_true : ndarray, shape (4, 4)
        The optical frame in the end effector.
    bMo_true : ndarray, shape (4, 4)
        The board's pattern frame in the base.
    cMo_true, cMo : ndarray, shape (N, 4, 4)
        The pattern frame in the optical frame: true, and as detected (corner noise).
    covariances : ndarray, shape (N, 6, 6)
        Of each detected ``cMo`` (right twist, board frame, m and rad).
    camera_prior : camtip.estimation.solver.Prior
        The cell's mounting tolerance around the nominal optical frame.
    """

    views: arm.ArmViews
    eMk_true: np.ndarray
    bMo_true: np.ndarray
    cMo_true: np.ndarray
    cMo: np.ndarray
    covariances: np.ndarray
    camera_prior: Prior


def board_pose_covariances(cMo: np.ndarray, corner_noise_px: float = CORNER_NOISE_PX) -> np.ndarray:
    """Covariance (N, 6, 6) of each board pose ``cMo`` (N, 4, 4) from the cell board's corners."""
    jacobian = projection_jacobian(cMo, np.broadcast_to(CELL_BOARD.object_points(), (len(cMo), 54, 3)), D435_COLOUR)
    return corner_noise_px**2 * np.linalg.inv(np.swapaxes(jacobian, 1, 2) @ jacobian)


def with_new_errors(views: arm.ArmViews, errors: arm.KinematicErrors) -> arm.ArmViews:
    """The same configurations, board and camera, taken by the nominal arm with other ``errors``."""
    true_arm = arm.perturbed(views.nominal, errors)
    bMe_true = true_arm.forward(views.configurations)
    return replace(views, bMe_true=bMe_true, cMo_true=se3.inverse(bMe_true @ views.eMc_true) @ views.bMo_true,
                   true_arm=true_arm, errors=errors)


def arm_cell(views: arm.ArmViews, rng: np.random.Generator, *, corner_noise_px: float = CORNER_NOISE_PX) -> ArmCell:
    """The detected board poses of ``views`` with the noise of ``corner_noise_px`` corners, drawn from ``rng``."""
    oMp = _pattern_in_board(CELL_BOARD)
    cMo_true = se3.inverse(OPTICAL_IN_REFERENCE) @ views.cMo_true @ oMp
    covariances = board_pose_covariances(cMo_true, corner_noise_px)
    noise = np.einsum("nij,nj->ni", np.linalg.cholesky(covariances), rng.normal(size=(len(cMo_true), 6)))
    setup = cell_setup()
    std = np.array([setup.prior_std_translation_m] * 3 + [setup.prior_std_rotation_rad] * 3)
    prior = Prior(CAMERA, setup.eMc_nominal @ OPTICAL_IN_REFERENCE, np.diag(1.0 / std**2))
    return ArmCell(views, views.eMc_true @ OPTICAL_IN_REFERENCE, views.bMo_true @ oMp, cMo_true,
                   cMo_true @ se3.exp_se3(noise), covariances, prior)


def render_images(cell: ArmCell, rng: np.random.Generator, *, blur_px: float = 0.8,
                  noise_grey: float = 3.0) -> list[np.ndarray]:
    """The cell's views as the camera's grayscale images (640 x 480, uint8), at the true board poses.

    :func:`camtip.vision.render.render_board` of :data:`CELL_BOARD` at each ``cMo_true`` with
    :data:`D435_COLOUR`, a Gaussian blur of ``blur_px`` and noise of ``noise_grey`` grey levels
    (as :func:`camtip.simulate.render_eye_to_hand`). Needs OpenCV.
    """
    from .vision.render import render_board

    return [render_board(CELL_BOARD, pose, D435_COLOUR, blur_sigma_px=blur_px, noise_std=noise_grey, rng=rng,
                         supersample=2) for pose in cell.cMo_true]


HELD_OUT = 5
"""Views of a cell kept out of a trial's fit and predicted from it."""


@dataclass
class KinematicTrial:
    """One cell fitted with and without the kinematics (:func:`run_trial`).

    Attributes
    ----------
    nees : float
        Of the camera ``xi`` against :func:`identifiable_camera`, with the fit's covariance.
    camera_error_m, camera_error_rad : float
        The kinematic fit's camera against the identifiable camera.
    camera_offset_m, camera_offset_rad : float
        The identifiable camera against ``eMk_true`` (what the undetermined parameters hold).
    camera_true_error_m, camera_true_error_rad : float
        The kinematic fit's camera against ``eMk_true``.
    rigid_camera_error_m, rigid_camera_error_rad : float
        The rigid-arm fit's camera against ``eMk_true``.
    true_arm_camera_error_m, true_arm_camera_error_rad : float
        The fit with the true arm's kinematics (known, not fitted) against ``eMk_true``.
    held_out_m, rigid_held_out_m : float
        RMS distance of the board origin predicted in the held-out views from its true place.
    free : int
        Kinematic parameters fitted.
    seconds : float
        Of the kinematic fit.
    converged : bool
    """

    nees: float
    camera_error_m: float
    camera_error_rad: float
    camera_offset_m: float
    camera_offset_rad: float
    camera_true_error_m: float
    camera_true_error_rad: float
    rigid_camera_error_m: float
    rigid_camera_error_rad: float
    true_arm_camera_error_m: float
    true_arm_camera_error_rad: float
    held_out_m: float
    rigid_held_out_m: float
    free: int
    seconds: float
    converged: bool


def _norms(twist: np.ndarray) -> tuple[float, float]:
    return float(np.linalg.norm(twist[:3])), float(np.linalg.norm(twist[3:]))


def identifiable_camera(cell: ArmCell, blocks, fit) -> np.ndarray:
    """The camera the data determine: the noiseless fit of ``fit``'s free parameters, without priors.

    The parameters that are not identifiable stay at their nominal 0 (e.g. the last joint's
    zero and translation along its axis, which are the camera's rotation and translation along
    that axis), so the camera that reproduces the true arm with them differs from ``eMk_true``
    by those errors. The fit on the true board poses finds it (its residuals vanish when the
    free parameters represent the true arm); the noise is what the covariance must cover.
    """
    from .estimation import kinematics as kin
    from .estimation.solver import gauss_newton

    exact = kin.ArmPoseModel(blocks.arm, blocks.configurations, cell.cMo_true[: len(blocks)], blocks.board_covariances,
                             free=fit.identifiability.free, robot_noise=blocks.robot_noise)
    start = exact.start({CAMERA: fit.eMc, TARGET: fit.bMo, kin.KINEMATICS: fit.fit.values[kin.KINEMATICS]})
    reference = gauss_newton(exact, np.linalg.inv(exact.covariances(start)), start)
    if reference.data_cost > 1e-12:
        raise AssertionError(f"the free parameters do not represent the true arm (cost {reference.data_cost:.3g})")
    return reference.values[CAMERA]


def held_out_error_m(cell: ArmCell, arm_fit: arm.SerialArm, eMk: np.ndarray, bMo: np.ndarray,
                     views: slice) -> float:
    """RMS distance (m) of the board origin predicted in ``views`` (through ``arm_fit``) from where it is."""
    predicted = se3.inverse(arm_fit.forward(cell.views.configurations[views]) @ eMk) @ bMo
    return float(np.sqrt(np.mean(np.sum((predicted[:, :3, 3] - cell.cMo_true[views, :3, 3]) ** 2, axis=1))))


def run_trial(cell: ArmCell, fitted: int) -> KinematicTrial:
    """Fit the first ``fitted`` views with the kinematics, with a rigid arm and with the true arm known.

    The kinematic and the rigid fits predict the next :data:`HELD_OUT` views.

    The model's white robot noise is zero, as the generator's (its arm has kinematic errors only).
    """
    import time

    from .estimation import kinematics as kin
    from .estimation.solver import gauss_newton
    from .model import RobotPoseNoise

    views = slice(0, fitted)
    held = slice(fitted, fitted + HELD_OUT)
    blocks = kin.ArmPoseModel(cell.views.nominal, cell.views.configurations[views], cell.cMo[views],
                              cell.covariances[views], robot_noise=RobotPoseNoise(0.0, 0.0))
    started = time.perf_counter()
    fit = kin.fit_kinematics(blocks, cell.camera_prior)
    seconds = time.perf_counter() - started
    reference = identifiable_camera(cell, blocks, fit)
    error = se3.log_se3(se3.inverse(reference) @ fit.eMc)
    rigid_blocks = blocks.with_free(np.array([], dtype=int))
    start = rigid_blocks.start({})
    rigid = gauss_newton(rigid_blocks, np.linalg.inv(rigid_blocks.covariances(start)), start, [cell.camera_prior])
    known = kin.ArmPoseModel(cell.views.true_arm, blocks.configurations, blocks.cMo, blocks.board_covariances,
                             free=np.array([], dtype=int), robot_noise=blocks.robot_noise)
    start = known.start({})
    known_fit = gauss_newton(known, np.linalg.inv(known.covariances(start)), start, [cell.camera_prior])
    return KinematicTrial(
        float(error @ np.linalg.solve(fit.camera_covariance(), error)), *_norms(error),
        *_norms(se3.log_se3(se3.inverse(cell.eMk_true) @ reference)),
        *_norms(se3.log_se3(se3.inverse(cell.eMk_true) @ fit.eMc)),
        *_norms(se3.log_se3(se3.inverse(cell.eMk_true) @ rigid.values[CAMERA])),
        *_norms(se3.log_se3(se3.inverse(cell.eMk_true) @ known_fit.values[CAMERA])),
        held_out_error_m(cell, fit.arm, fit.eMc, fit.bMo, held),
        held_out_error_m(cell, cell.views.nominal, rigid.values[CAMERA], rigid.values[TARGET], held),
        len(fit.identifiability.free), seconds, bool(fit.fit.converged))
