"""Simulated board views of an arm with kinematic errors, with the board-pose noise of 0.3 px corners."""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from camtip import arm, se3
from camtip.estimation.solver import Prior
from camtip.estimation.unknowns import CAMERA
from camtip.io.camera_model import CameraIntrinsics
from camtip.robot.board_views import ViewGeometry
from camtip.simulate import OPTICAL_IN_REFERENCE, cell_setup
from camtip.vision.boards import BoardSpec

CORNER_NOISE_PX = 0.3
BOARD = BoardSpec.chessboard(9, 6, 0.027)
D435 = CameraIntrinsics(np.array([[606.6, 0.0, 320.6], [0.0, 605.5, 243.5], [0.0, 0.0, 1.0]]), np.zeros(5), 640, 480)


@dataclass
class Cell:
    """Views of the generator in the optical frame ``k``: the truth, the detected board poses, their covariance."""

    views: arm.ArmViews
    eMk_true: np.ndarray
    cMo_true: np.ndarray
    cMo: np.ndarray
    covariances: np.ndarray
    camera_prior: Prior


def board_covariances(cMo: np.ndarray) -> np.ndarray:
    """Of each board pose (N, 6, 6) from its 54 corners at :data:`CORNER_NOISE_PX` (ViewGeometry's formula)."""
    geometry = ViewGeometry(np.eye(4), BOARD, D435, np.eye(4), 0.0, np.zeros(1), 0.0, 0.0, CORNER_NOISE_PX, None,
                            np.zeros((6, 6)))
    return geometry.board_covariances(cMo)


@lru_cache(maxsize=8)
def _views(count: int, seed: int) -> arm.ArmViews:
    return arm.simulate_arm_views(count, np.random.default_rng(seed))


def simulated_cell(count: int, seed: int, *, views_seed: int | None = None) -> Cell:
    """``count`` views of the UR10e cell, board poses with corner noise.

    The configurations, the board and the camera are :func:`camtip.arm.simulate_arm_views`'
    with ``views_seed`` (``seed`` by default; cached: its inverse kinematics is the slow part);
    the arm's kinematic errors (issue 30's 0.5 mm / 2 mrad) and the corner noise are drawn
    afresh from ``seed``.
    """
    views = _views(count, seed if views_seed is None else views_seed)
    rng = np.random.default_rng(seed)
    errors = arm.draw_kinematic_errors(views.nominal.dof, rng)
    true_arm = arm.perturbed(views.nominal, errors)
    bMe_true = true_arm.forward(views.configurations)
    views = replace(views, bMe_true=bMe_true, cMo_true=se3.inverse(bMe_true @ views.eMc_true) @ views.bMo_true,
                    true_arm=true_arm, errors=errors)
    cMo_true = se3.inverse(OPTICAL_IN_REFERENCE) @ views.cMo_true
    covariances = board_covariances(cMo_true)
    noise = np.einsum("nij,nj->ni", np.linalg.cholesky(covariances), rng.normal(size=(count, 6)))
    setup = cell_setup()
    std = np.array([setup.prior_std_translation_m] * 3 + [setup.prior_std_rotation_rad] * 3)
    prior = Prior(CAMERA, setup.eMc_nominal @ OPTICAL_IN_REFERENCE, np.diag(1.0 / std**2))
    return Cell(views, views.eMc_true @ OPTICAL_IN_REFERENCE, cMo_true, cMo_true @ se3.exp_se3(noise), covariances,
                prior)
