"""The fused estimate: camera pose and part pose from the robot poses, the part poses and the holes.

Frames: ``b`` robot base (tf's origin, the CSV tag ``oMe``), ``e`` end effector, ``c`` camera,
``o`` part. When every measurement carries the end-effector pose ``bMe_i``, two facts hold
per measurement ``i``:

- the part stays put: ``bMe_i @ eMc @ cMo_i == bMo`` (the full measured part pose);
- the hole sits where the tooltip was brought: ``bMe_i @ p_i == bMo @ o_h`` with
  ``p_i = e_t + Delta_i`` (end-effector frame).

Unknowns are ``eMc`` (prior as for the points-only fit) and ``bMo`` (no prior: one
measurement already fixes it), perturbed on the right: ``eMc @ exp(xi)``, ``bMo @ exp(eta)``,
``xi, eta = [v, w]``. Residual of measurement ``i`` (9,):

    r_pose = log(inverse(bMo) @ bMe_i @ eMc @ cMo_i)      (6, twist in the part frame)
    r_hole = bMe_i @ p_i - bMo @ o_h                       (3, base frame, m)

Jacobians (``Jr^-1`` is the inverse right Jacobian of SE(3), ``Ad`` the adjoint):

    d r_pose / d xi  =  Jr^-1(r_pose) Ad(inverse(cMo_i))
    d r_pose / d eta = -Jr^-1(-r_pose)
    d r_hole / d eta = -bRo [I, -[o_h]x],        d r_hole / d xi = 0

Noise (first order at ``r = 0``), one 9x9 covariance per measurement because the robot
error enters both parts:

- robot ``bMe_true = bMe_i @ exp(d_e)``, ``d_e ~ N(0, diag(s_t^2 I, s_r^2 I))`` (end-effector
  frame): ``r_pose += Ad(inverse(eMc @ cMo_i)) d_e``, ``r_hole += bRe [I, -[p_i]x] d_e``;
- localisation ``cMo_i = cMo_true @ exp(d_o)``: the translation noise is along the camera
  axes, so ``cov(v_o) = cRo^T diag(s_c^2) cRo``, ``cov(w_o) = s_rot^2 I``; ``r_pose += d_o``;
- slider rounding, uniform over one step: ``r_hole += bRe n``, ``cov(n) = step^2 / 12 I``.

The cost ``sum r_i^T S_i^-1 r_i + e_p^T Lambda e_p`` is minimised by damped Gauss-Newton
(as :mod:`camtip.estimation.camera`); the covariance is the inverse information at the
solution. Gross errors: a start from fits on pairs of measurements scored by capped
Mahalanobis residuals, then the leave-one-out chi-square test (9 dof) iterated to a fixed
point, as :mod:`camtip.estimation.robust` does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import se3
from ..model import LocalizationNoise, RobotPoseNoise
from .camera import Prior, right_jacobian_inverse
from .robust import DEFAULT_ALPHA
from .stats import chi2_quantile

RESIDUAL_SIZE = 9
"""6 (part pose) + 3 (hole) per measurement."""


@dataclass
class FusedData:
    """One solve's data in the internal form.

    Attributes
    ----------
    bMe : ndarray, shape (N, 4, 4)
        End-effector poses in the robot base.
    cMo : ndarray, shape (N, 4, 4)
        Part poses in the camera frame.
    points_e : ndarray, shape (N, 3)
        ``e_t + Delta_i``, where the hole sat in the end-effector frame, m.
    hole_in_part : ndarray, shape (3,)
        ``o_h``, m.
    """

    bMe: np.ndarray
    cMo: np.ndarray
    points_e: np.ndarray
    hole_in_part: np.ndarray

    def __len__(self) -> int:
        return len(self.bMe)

    def subset(self, indices) -> "FusedData":
        return FusedData(self.bMe[indices], self.cMo[indices], self.points_e[indices], self.hole_in_part)


@dataclass
class FusedNoise:
    """Noise of one solve: localisation, robot pose, slider."""

    localization: LocalizationNoise
    robot: RobotPoseNoise
    offset_resolution_m: float


@dataclass
class FusedFit:
    """The result of :func:`fit_fused`.

    Attributes
    ----------
    eMc, bMo : ndarray, shape (4, 4)
        Camera in the end-effector frame, part in the robot base.
    information : ndarray, shape (12, 12)
        Data information on ``[xi, eta]`` at the solution.
    prior_information : ndarray, shape (6, 6)
        Prior information on ``xi``.
    residuals : ndarray, shape (N, 9)
        ``[r_pose, r_hole]`` of the measurements fitted.
    iterations : int
    converged : bool
    cost : float
    """

    eMc: np.ndarray
    bMo: np.ndarray
    information: np.ndarray
    prior_information: np.ndarray
    residuals: np.ndarray
    iterations: int
    converged: bool
    cost: float

    @property
    def total_information(self) -> np.ndarray:
        total = self.information.copy()
        total[:6, :6] += self.prior_information
        return total

    @property
    def full_covariance(self) -> np.ndarray:
        """Covariance (12, 12) of ``[xi, eta]`` (m, rad)."""
        return np.linalg.pinv(self.total_information, rcond=1e-15, hermitian=True)

    @property
    def covariance(self) -> np.ndarray:
        """Covariance (6, 6) of ``xi`` in ``eMc_true = eMc @ exp(xi)``."""
        return self.full_covariance[:6, :6]

    @property
    def part_covariance(self) -> np.ndarray:
        """Covariance (6, 6) of ``eta`` in ``bMo_true = bMo @ exp(eta)`` (part frame)."""
        return self.full_covariance[6:, 6:]

    @property
    def camera_data_information(self) -> np.ndarray:
        """Information (6, 6) of the data alone on ``xi`` with ``bMo`` unknown (Schur complement)."""
        h = self.information
        return h[:6, :6] - h[:6, 6:] @ np.linalg.pinv(h[6:, 6:], rcond=1e-15, hermitian=True) @ h[6:, :6]


def residuals(eMc: np.ndarray, bMo: np.ndarray, data: FusedData) -> np.ndarray:
    """``[r_pose, r_hole]`` (N, 9) of every measurement (see the module docstring)."""
    consistency = se3.inverse(bMo) @ data.bMe @ eMc @ data.cMo
    r_pose = se3.log_se3(consistency)
    r_hole = se3.transform_points(data.bMe, data.points_e) - se3.transform_points(bMo, data.hole_in_part)
    return np.concatenate([r_pose, r_hole], axis=1)


def _adjoints(aMb: np.ndarray) -> np.ndarray:
    """Batched :func:`camtip.se3.adjoint`: (N, 4, 4) -> (N, 6, 6)."""
    rotation = aMb[:, :3, :3]
    out = np.zeros((len(aMb), 6, 6))
    out[:, :3, :3] = out[:, 3:, 3:] = rotation
    out[:, :3, 3:] = se3.skew(aMb[:, :3, 3]) @ rotation
    return out


def _right_jacobians_inverse(xi: np.ndarray) -> np.ndarray:
    """Batched :func:`camtip.estimation.camera.right_jacobian_inverse`: (N, 6) -> (N, 6, 6)."""
    ad = np.zeros((len(xi), 6, 6))
    ad[:, :3, :3] = ad[:, 3:, 3:] = se3.skew(xi[:, 3:])
    ad[:, :3, 3:] = se3.skew(xi[:, :3])
    ad2 = ad @ ad
    return np.eye(6) + 0.5 * ad + ad2 / 12.0 - ad2 @ ad2 / 720.0


def jacobians(eMc: np.ndarray, bMo: np.ndarray, data: FusedData, r: np.ndarray | None = None) -> np.ndarray:
    """Jacobians (N, 9, 12) of :func:`residuals` w.r.t. ``[xi, eta]`` at ``xi = eta = 0``."""
    r = residuals(eMc, bMo, data) if r is None else r
    out = np.zeros((len(data), RESIDUAL_SIZE, 12))
    out[:, :6, :6] = _right_jacobians_inverse(r[:, :6]) @ _adjoints(se3.inverse(data.cMo))
    out[:, :6, 6:] = -_right_jacobians_inverse(-r[:, :6])
    out[:, 6:, 6:] = -bMo[:3, :3] @ np.hstack([np.eye(3), -se3.skew(data.hole_in_part)])
    return out


def noise_jacobians(eMc: np.ndarray, data: FusedData) -> np.ndarray:
    """Jacobians (N, 9, 15) of the residuals w.r.t. the noise ``[d_e (6), d_o (6), n (3)]`` at ``r = 0``."""
    out = np.zeros((len(data), RESIDUAL_SIZE, 15))
    bRe = data.bMe[:, :3, :3]
    out[:, :6, :6] = _adjoints(se3.inverse(eMc @ data.cMo))
    out[:, 6:, :3] = bRe
    out[:, 6:, 3:6] = -bRe @ se3.skew(data.points_e)
    out[:, :6, 6:12] = np.eye(6)
    out[:, 6:, 12:] = bRe
    return out


def residual_covariances(eMc: np.ndarray, data: FusedData, noise: FusedNoise) -> np.ndarray:
    """Covariance (N, 9, 9) of each measurement's residual (m, rad), propagated from the noise."""
    source = np.zeros((len(data), 15, 15))
    robot = noise.robot
    source[:, :3, :3] = robot.translation_m**2 * np.eye(3)
    source[:, 3:6, 3:6] = robot.rotation_rad**2 * np.eye(3)
    cRo = data.cMo[:, :3, :3]
    camera_axes = np.diag(np.asarray(noise.localization.translation_m, dtype=float) ** 2)
    source[:, 6:9, 6:9] = np.einsum("nji,jk,nkl->nil", cRo, camera_axes, cRo)
    source[:, 9:12, 9:12] = noise.localization.rotation_rad**2 * np.eye(3)
    source[:, 12:, 12:] = noise.offset_resolution_m**2 / 12.0 * np.eye(3)
    g = noise_jacobians(eMc, data)
    return np.einsum("nij,njk,nlk->nil", g, source, g)


def _prior_terms(eMc: np.ndarray, prior: Prior) -> tuple[np.ndarray, np.ndarray]:
    error = se3.log_se3(se3.inverse(prior.eMc_mean) @ eMc)
    return error, right_jacobian_inverse(error)


def _cost(eMc, bMo, data, weights, prior) -> float:
    r = residuals(eMc, bMo, data)
    error, _ = _prior_terms(eMc, prior)
    return float(np.einsum("ni,nij,nj->", r, weights, r) + error @ prior.information @ error)


def fit_fused(
    data: FusedData,
    weights: np.ndarray,
    eMc_start: np.ndarray,
    bMo_start: np.ndarray,
    prior: Prior,
    *,
    max_iterations: int = 100,
    step_tolerance: float = 1e-10,
) -> FusedFit:
    """Damped Gauss-Newton fit of ``eMc`` and ``bMo``.

    Parameters
    ----------
    data : FusedData
    weights : ndarray, shape (N, 9, 9)
        Inverse residual covariances (see :func:`residual_covariances`).
    eMc_start, bMo_start : ndarray, shape (4, 4)
    prior : Prior
        Gaussian prior on ``eMc`` (none on ``bMo``).
    max_iterations : int
    step_tolerance : float
        Stop when the step norm (m and rad mixed) falls below it.

    Returns
    -------
    FusedFit
    """
    eMc, bMo = np.array(eMc_start, dtype=float), np.array(bMo_start, dtype=float)
    cost = _cost(eMc, bMo, data, weights, prior)
    damping, converged, iteration = 0.0, False, 0
    for iteration in range(1, max_iterations + 1):
        r = residuals(eMc, bMo, data)
        jac = jacobians(eMc, bMo, data, r)
        weighted = np.einsum("nij,njk->nik", weights, jac)
        hessian = np.einsum("nij,nik->jk", jac, weighted)
        gradient = np.einsum("nij,ni->j", weighted, r)
        error, prior_jac = _prior_terms(eMc, prior)
        hessian[:6, :6] += prior_jac.T @ prior.information @ prior_jac
        gradient[:6] += prior_jac.T @ prior.information @ error
        while True:
            damped = hessian + damping * np.diag(np.diag(hessian))
            step = -np.linalg.pinv(damped, rcond=1e-14, hermitian=True) @ gradient
            eMc_new, bMo_new = eMc @ se3.exp_se3(step[:6]), bMo @ se3.exp_se3(step[6:])
            new_cost = _cost(eMc_new, bMo_new, data, weights, prior)
            if new_cost <= cost * (1 + 1e-12) + 1e-300 or np.linalg.norm(step) < step_tolerance:
                break
            damping = max(10.0 * damping, 1e-4)
            if damping > 1e12:
                break
        eMc, bMo, cost = eMc_new, bMo_new, new_cost
        damping *= 0.1
        if np.linalg.norm(step) < step_tolerance:
            converged = True
            break
    r = residuals(eMc, bMo, data)
    jac = jacobians(eMc, bMo, data, r)
    information = np.einsum("nij,njk,nkl->il", jac.transpose(0, 2, 1), weights, jac)
    _, prior_jac = _prior_terms(eMc, prior)
    prior_information = prior_jac.T @ prior.information @ prior_jac
    return FusedFit(eMc, bMo, information, prior_information, r, iteration, converged, cost)


def start_part_pose(data: FusedData, eMc: np.ndarray) -> np.ndarray:
    """Chordal mean of ``bMe_i @ eMc @ cMo_i``: the part in the base seen by every measurement."""
    return se3.mean_pose(data.bMe @ eMc @ data.cMo)


@dataclass
class RobustFusedFit:
    """The fused fit on the measurements kept, and the test of every measurement.

    Attributes
    ----------
    fit : FusedFit
        On the inliers.
    inliers : ndarray of bool, shape (N,)
    residuals : ndarray, shape (N, 9)
        ``[r_pose, r_hole]`` of every measurement at the fit.
    mahalanobis2 : ndarray, shape (N,)
        Leave-one-out squared Mahalanobis residual (chi-square, 9 dof for a good one).
    threshold : float
    rounds : int
    """

    fit: FusedFit
    inliers: np.ndarray
    residuals: np.ndarray
    mahalanobis2: np.ndarray
    threshold: float
    rounds: int


def leave_one_out_mahalanobis2(fit: FusedFit, data: FusedData, covariances: np.ndarray,
                               in_fit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Residuals (N, 9) and leave-one-out ``r^T (S -+ J C J^T)^-1 r`` (N,) of every measurement."""
    r = residuals(fit.eMc, fit.bMo, data)
    jac = jacobians(fit.eMc, fit.bMo, data, r)
    spread = np.einsum("nij,jk,nlk->nil", jac, fit.full_covariance, jac)
    sign = np.where(in_fit, -1.0, 1.0)[:, None, None]
    inverse = np.linalg.pinv(covariances + sign * spread, rcond=1e-9, hermitian=True)
    return r, np.einsum("ni,nij,nj->n", r, inverse, r)


def _subsets(count: int, size: int, number: int, rng: np.random.Generator) -> list[np.ndarray]:
    if math.comb(count, size) <= number:
        from itertools import combinations
        return [np.array(c) for c in combinations(range(count), size)]
    return [rng.choice(count, size=size, replace=False) for _ in range(number)]


def _capped_score(fit: FusedFit, data: FusedData, weights: np.ndarray, threshold: float) -> float:
    r = residuals(fit.eMc, fit.bMo, data)
    return float(np.minimum(np.einsum("ni,nij,nj->n", r, weights, r), threshold).sum())


def robust_fit_fused(
    data: FusedData,
    noise: FusedNoise,
    prior: Prior,
    *,
    alpha: float = DEFAULT_ALPHA,
    hypotheses: int = 24,
    max_rounds: int = 20,
    seed: int = 0,
) -> RobustFusedFit:
    """Fit ``eMc`` and ``bMo`` and reject the measurements the noise model cannot explain.

    Parameters
    ----------
    data : FusedData
    noise : FusedNoise
    prior : Prior
        On ``eMc``; its mean is also the start.
    alpha : float
        Probability that the test rejects a good measurement.
    hypotheses : int
        Number of pairs of measurements tried for the start.
    max_rounds : int
    seed : int
        The pairs are drawn from it: the same input gives the same answer.

    Returns
    -------
    RobustFusedFit
    """
    count = len(data)
    threshold = chi2_quantile(1.0 - alpha, RESIDUAL_SIZE)
    covariances = residual_covariances(prior.eMc_mean, data, noise)
    weights = np.linalg.inv(covariances)
    best = fit_fused(data, weights, prior.eMc_mean, start_part_pose(data, prior.eMc_mean), prior)
    if count > 3:
        best_score = _capped_score(best, data, weights, threshold)
        for subset in _subsets(count, 2, hypotheses, np.random.default_rng(seed)):
            part = data.subset(subset)
            trial = fit_fused(part, weights[subset], prior.eMc_mean, start_part_pose(part, prior.eMc_mean),
                              prior, max_iterations=5)
            score = _capped_score(trial, data, weights, threshold)
            if score < best_score:
                best, best_score = trial, score
    inliers = np.ones(count, dtype=bool)
    if count > 1:
        r = residuals(best.eMc, best.bMo, data)
        inliers = np.einsum("ni,nij,nj->n", r, weights, r) < threshold
        if not inliers.any():
            inliers[:] = True
    fit, rounds, seen = best, 0, []
    for rounds in range(1, max_rounds + 1):
        covariances = residual_covariances(fit.eMc, data, noise)
        weights = np.linalg.inv(covariances)
        kept = np.flatnonzero(inliers)
        fit = fit_fused(data.subset(kept), weights[kept], fit.eMc, fit.bMo, prior)
        r, d2 = leave_one_out_mahalanobis2(fit, data, covariances, inliers)
        new_inliers = d2 < threshold
        if not new_inliers.any() or np.array_equal(new_inliers, inliers):
            break
        if new_inliers.tobytes() in seen:
            break
        seen.append(inliers.tobytes())
        inliers = new_inliers
    return RobustFusedFit(fit, inliers, r, d2, threshold, rounds)
