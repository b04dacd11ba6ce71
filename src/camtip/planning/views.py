"""Design of the views of a hand-eye calibration (eye in hand): which board views determine the camera best. Pure math.

Each candidate view ``k`` is a robot pose ``bMe_k`` and the board pose it would show,
``cMo_k = inverse(bMe_k @ eMc) @ bMo`` at the nominal camera ``eMc`` and the rough board
pose ``bMo`` (base ``b``, end effector ``e``, camera ``c``, board ``o``), with the covariance
``C_k`` (6, 6) of the board pose the corners would give (board frame, m and rad). The
information one view carries on ``[xi, eta]`` (the perturbations of ``eMc`` and ``bMo``) is
that of the hand-eye block set of the keyed core
(:class:`camtip.estimation.fused.RobotPoseModel`: the residual
``log(inverse(bMo) @ bMe_k @ eMc @ cMo_k)``, its Jacobian and its covariance from the robot
noise and ``C_k``), evaluated at the nominal values:

    I_k = J_k^T S_k^-1 J_k    (12, 12)

Views are independent, so a set of views carries ``sum_k I_k``; with the prior on ``eMc``
(information ``Lambda``, padded to 12) and nothing known of the board, the predicted
covariance of ``xi`` is the inverse of the Schur complement on ``xi`` of
``Lambda + sum_k I_k``. The design is D-optimal on that: ``-log det`` of the camera's
information (unit-free: a change of units scales the determinant by a constant), greedy,
then Fedorov exchange (:mod:`camtip.planning.exchange`) from the greedy design and seeded
random ones, each candidate at most once. The board's pose gets a vanishing regularisation (:data:`BOARD_REGULARISATION`)
so that the Schur complement exists before the first view.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import se3
from .exchange import best_design, greedy
from .information import fisher_information, with_prior
from ..estimation.fused import FusedData, FusedNoise, RobotPoseModel
from ..estimation.solver import schur_complement
from ..estimation.unknowns import CAMERA, TARGET

BOARD_REGULARISATION = 1e-9
"""Information added on the board pose (per m^2 and rad^2) in the design criterion only."""
CAMERA_INDICES = np.arange(6)
"""Where ``xi`` (the camera's perturbation) sits in ``[xi, eta]``."""
RANDOM_STARTS = 4
"""Seeded random designs the exchange also starts from (besides the greedy one)."""


@dataclass
class ViewPrediction:
    """The predicted uncertainty of the camera pose ``eMc`` from a set of views.

    Attributes
    ----------
    covariance : ndarray, shape (6, 6)
        Of ``xi = [v, w]`` (``eMc_true = eMc @ exp(xi)``, camera frame, m and rad).
    """

    covariance: np.ndarray

    @property
    def translation_std_m(self) -> np.ndarray:
        """1-sigma per axis of the camera frame (3,), m."""
        return np.sqrt(np.diag(self.covariance)[:3])

    @property
    def rotation_std_rad(self) -> np.ndarray:
        """1-sigma per axis of the camera frame (3,), rad."""
        return np.sqrt(np.diag(self.covariance)[3:])

    @property
    def rotation_total_rad(self) -> float:
        """``sqrt(trace)`` of the rotation block: the RMS angle of the rotation error, rad."""
        return float(np.sqrt(np.trace(self.covariance[3:, 3:])))

    @property
    def translation_total_m(self) -> float:
        """``sqrt(trace)`` of the translation block: the RMS translation error, m."""
        return float(np.sqrt(np.trace(self.covariance[:3, :3])))


def view_informations(bMe: np.ndarray, eMc: np.ndarray, bMo: np.ndarray, board_covariances: np.ndarray,
                      robot_noise) -> np.ndarray:
    """Information ``I_k`` (K, 12, 12) on ``[xi, eta]`` of one view at each robot pose.

    Parameters
    ----------
    bMe : ndarray, shape (K, 4, 4)
        End effector in the robot base at each view, m.
    eMc : ndarray, shape (4, 4)
        Nominal camera (the frame the board poses are in) in the end effector.
    bMo : ndarray, shape (4, 4)
        Rough board pose in the robot base.
    board_covariances : ndarray, shape (K, 6, 6)
        Covariance of each view's board pose (right twist, board frame, m and rad).
    robot_noise : camtip.model.RobotPoseNoise
        1-sigma of a recorded end-effector pose.
    """
    bMe = np.asarray(bMe, dtype=float).reshape(-1, 4, 4)
    cMo = se3.inverse(bMe @ eMc) @ bMo
    blocks = RobotPoseModel(FusedData(bMe, cMo), FusedNoise(None, robot_noise, target_covariances=board_covariances),
                            closed_form_start=False)
    values = {CAMERA: np.asarray(eMc, dtype=float), TARGET: np.asarray(bMo, dtype=float)}
    jacobians = blocks.jacobians(values, blocks.residuals(values))
    weights = np.linalg.inv(blocks.covariances(values))
    return fisher_information(jacobians, weights, each=True)


def _base(prior_information: np.ndarray, regularise: bool) -> np.ndarray:
    base = with_prior(np.zeros((12, 12)), prior_information)
    if regularise:
        base[6:, 6:] = BOARD_REGULARISATION * np.eye(6)
    return base


def d_cost(totals: np.ndarray) -> np.ndarray:
    """``-log det`` of the camera's information (...,) of total informations (..., 12, 12); lower is better."""
    sign, logdet = np.linalg.slogdet(schur_complement(totals, CAMERA_INDICES, rest_invertible=True))
    return np.where(sign > 0, -logdet, np.inf)


def _better(new: float, old: float) -> bool:
    """An improvement of ``-log det`` beyond rounding."""
    return new < old - 1e-9


def choose_views(infos: np.ndarray, count: int, prior_information: np.ndarray, *,
                 allowed: np.ndarray | None = None, seed: int = 0) -> np.ndarray:
    """The D-optimal ``count`` distinct views among the candidates (indices), greedy then exchange.

    No view is chosen twice: the robot's error at one pose repeats when the pose does (on the
    UR10e cell's public data it is mostly systematic), so a second image from the same stop
    adds little.

    Parameters
    ----------
    infos : ndarray, shape (K, 12, 12)
        :func:`view_informations` of the candidates.
    count : int
    prior_information : ndarray, shape (6, 6)
        Of the prior on ``xi`` (the mounting tolerance).
    allowed : ndarray of bool, shape (K,), optional
        Candidates that may be chosen (all by default).
    seed : int
        Seeds the random starts of the exchange: the same inputs give the same design.

    Returns
    -------
    ndarray of int, shape (count,)
    """
    base = _base(prior_information, regularise=True)
    pool = np.arange(len(infos)) if allowed is None else np.flatnonzero(allowed)
    if count > len(pool):
        raise ValueError(f"expected at most {len(pool)} views (the distinct candidates allowed), got {count}")
    rng = np.random.default_rng(seed)
    starts = [greedy(infos, count, base, d_cost, allowed, distinct=True)]
    starts += [rng.choice(pool, size=count, replace=False) for _ in range(RANDOM_STARTS)]
    choice, _ = best_design(infos, starts, base, d_cost, _better, allowed, distinct=True)
    return choice


def predict(infos: np.ndarray, prior_information: np.ndarray) -> ViewPrediction:
    """The predicted covariance of ``xi`` from the views' informations (N, 12, 12) and the prior."""
    total = _base(prior_information, regularise=False) + np.asarray(infos).sum(axis=0)
    return ViewPrediction(np.linalg.pinv(schur_complement(total, CAMERA_INDICES), hermitian=True))
