"""Hand-eye data whose recorded robot poses carry a systematic error, as a real arm's kinematics do.

Interim generator until ``camtip.arm`` (the serial-arm model of the arm branch) lands: each
recorded pose ``bMe_i`` is the true one times a right twist that is a smooth function of the
pose (not white noise), 1.7 mm / 3.4 mrad RMS per axis (the real UR10e cell's
poses disagree by about that much); the board poses
from images carry their own small covariance (0.2 mm in depth, 0.05 mm across, 0.2 mrad).
"""

from dataclasses import dataclass

import numpy as np

from camtip import se3
from camtip.estimation.stats import chi2_quantile
from camtip.io.image_folder import COVARIANCE_BOUND_P
from camtip.model import LocalizationNoise, Measurements, RobotPoseNoise
from camtip.simulate import simulate_hand_eye

BOARD_SIGMA = np.array([2e-4, 5e-5, 5e-5, 2e-4, 2e-4, 2e-4])
"""1-sigma of the board poses along the camera axes, then rotation (m, rad): an image's PnP pose."""
CORNER_FREEDOM = 102
"""Degrees of freedom of an image's corner noise (54 corners of a 9 x 6 chessboard: 2 x 54 - 6)."""
SYSTEMATIC_RMS = (0.0017, 0.0034)
"""RMS of the systematic robot-pose error, translation (m) and rotation (rad): the real cell's disagreement."""


@dataclass
class SystematicHandEye:
    measurements: Measurements
    eMc_true: np.ndarray


def systematic_robot_error(bMe_true: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Right twists (N, 6) ``[v, w]``: a fixed random smooth function of the pose, scaled to :data:`SYSTEMATIC_RMS`."""
    mixing = rng.normal(size=(6, 6))
    features = np.concatenate([bMe_true[:, :3, 3] - bMe_true[:, :3, 3].mean(axis=0),
                               se3.log_so3(bMe_true[:, :3, :3])], axis=1)
    twists = np.sin(3.0 * features @ mixing.T)
    twists /= np.sqrt(np.mean(twists**2, axis=0))
    return twists * np.repeat(SYSTEMATIC_RMS, 3)


def systematic_hand_eye(count: int, seed: int) -> SystematicHandEye:
    """``count`` eye-in-hand views with the systematic robot-pose error and image-like board covariances."""
    rng = np.random.default_rng(seed)
    board = LocalizationNoise(BOARD_SIGMA[:3], float(BOARD_SIGMA[3]))
    sim = simulate_hand_eye(count, rng, noise=board, robot_noise=RobotPoseNoise(0.0, 0.0))
    bMe = sim.bMe @ se3.exp_se3(systematic_robot_error(sim.bMe, rng))
    covariance = np.tile(np.diag(BOARD_SIGMA**2), (count, 1, 1))
    bound = np.full(count, CORNER_FREEDOM / chi2_quantile(COVARIANCE_BOUND_P, CORNER_FREEDOM))  # as BoardView's
    measurements = Measurements(None, sim.cMo, bMe=bMe, cMo_covariance=covariance, numbers=list(range(1, count + 1)),
                                cMo_covariance_bound=bound)
    return SystematicHandEye(measurements, sim.eMc_true)
