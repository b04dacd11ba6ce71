"""The one estimation core: robust, weighted least squares on SE(3) unknowns with a prior.

Every estimator of camtip is a :class:`MeasurementModel` over this solver, as a factor of
Ceres or GTSAM is a residual block over theirs:

- the unknowns are poses ``T_k`` (4x4), the first always the camera ``eMc``, each perturbed
  on the right, ``T_k @ exp(d_k)``, ``d_k = [v, w]`` (the parameter vector stacks them);
- measurement ``i`` has a residual ``r_i`` (the model's ``residual_size`` rows), its Jacobian
  ``J_i`` with respect to the stacked perturbations, and a covariance ``S_i`` propagated from
  its noise sources (:meth:`MeasurementModel.covariances`);
- a Gaussian prior on the camera, ``log(inverse(eMc_prior) @ eMc) ~ N(0, Lambda^-1)``.

:func:`gauss_newton` minimises ``sum_i r_i^T S_i^-1 r_i + e_p^T Lambda e_p`` by damped
Gauss-Newton (Levenberg-Marquardt damping whenever a full step would raise the cost;
pseudo-inverse steps, so that a direction neither the data nor the prior fix stays at its
start); the covariance of the estimate is the inverse of the information at the solution.
:func:`robust_solve` adds the gross-error handling: a start that a few bad measurements
cannot drag (MSAC over minimal subsets, each hypothesis scored by capped Mahalanobis
residuals) and the leave-one-out chi-square test iterated to a fixed point.
:func:`estimate_noise_scales` estimates the scales of noise groups that the setup does not
give (variance components, Foerstner's iteration). The equations are in
``docs/how-it-works.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from itertools import combinations
from typing import Protocol

import numpy as np

from .. import se3
from .stats import chi2_quantile

DEFAULT_ALPHA = 0.005
"""False-alarm probability per good measurement of the outlier test.

Chosen on bench/accuracy.py's seeded cell: at 0.01 about one clean dataset of 12 in nine
lost a good measurement (precision 0.965 with 2 gross errors); at 0.001 more of the
smaller gross errors (2 cm) went unnoticed.
"""


@dataclass
class Prior:
    """Gaussian prior on the camera pose: ``eMc = eMc_mean @ exp(xi)``, ``xi ~ N(0, inv(information))``."""

    eMc_mean: np.ndarray
    information: np.ndarray

    @cached_property
    def cMe_mean(self) -> np.ndarray:
        """``inverse(eMc_mean)``, computed once: every prior residual needs it."""
        return se3.inverse(self.eMc_mean)

    def error(self, eMc: np.ndarray) -> np.ndarray:
        """``log(inverse(eMc_mean) @ eMc)`` (6,)."""
        return se3.log_se3(self.cMe_mean @ eMc)


class MeasurementModel(Protocol):
    """What the solver needs of an estimator: one residual block per measurement.

    ``poses`` is the list of unknown poses (camera ``eMc`` first); Jacobians are with
    respect to their stacked right perturbations (``6 * len(poses)`` columns).
    """

    residual_size: int
    minimal_subset: int
    """Measurements of one MSAC hypothesis."""
    subset_iterations: int
    """Gauss-Newton iterations spent on one hypothesis."""
    state_dependent_noise: bool
    """True when the covariances depend on the estimate (re-evaluated each gating round)."""

    def __len__(self) -> int: ...
    def subset(self, indices: np.ndarray) -> "MeasurementModel": ...
    def start(self, eMc: np.ndarray) -> list[np.ndarray]: ...
    def closed_form_starts(self) -> list[list[np.ndarray]]: ...
    def residuals(self, poses: list[np.ndarray]) -> np.ndarray: ...
    def jacobians(self, poses: list[np.ndarray], residuals: np.ndarray) -> np.ndarray: ...
    def covariances(self, poses: list[np.ndarray]) -> np.ndarray: ...


@dataclass
class Fit:
    """The result of :func:`gauss_newton`.

    Attributes
    ----------
    poses : list of ndarray, shape (4, 4)
        The unknowns at the solution, camera ``eMc`` first.
    data_information : ndarray, shape (6K, 6K)
        ``sum_i J_i^T S_i^-1 J_i`` on the stacked perturbations.
    prior_information : ndarray, shape (6, 6)
        The prior's information on the camera's ``xi`` at the solution (zero without prior).
    residuals : ndarray, shape (N, d)
        Of the measurements fitted.
    iterations : int
    converged : bool
        False when the iteration cap was reached.
    cost : float
    """

    poses: list[np.ndarray]
    data_information: np.ndarray
    prior_information: np.ndarray
    residuals: np.ndarray
    iterations: int
    converged: bool
    cost: float

    @property
    def eMc(self) -> np.ndarray:
        return self.poses[0]

    @property
    def information(self) -> np.ndarray:
        """Total information (6K, 6K): the data's plus the prior's on the camera block."""
        total = self.data_information.copy()
        total[:6, :6] += self.prior_information
        return total

    @cached_property
    def full_covariance(self) -> np.ndarray:
        """Covariance (6K, 6K) of the stacked perturbations (m, rad)."""
        return np.linalg.pinv(self.information, rcond=1e-15, hermitian=True)

    @property
    def covariance(self) -> np.ndarray:
        """Covariance (6, 6) of the camera's ``xi`` in ``eMc_true = eMc @ exp(xi)``."""
        return self.full_covariance[:6, :6]

    @property
    def camera_data_information(self) -> np.ndarray:
        """Information (6, 6) of the data alone on ``xi``, the other unknowns eliminated (Schur complement)."""
        h = self.data_information
        if len(h) == 6:
            return h
        return h[:6, :6] - h[:6, 6:] @ np.linalg.pinv(h[6:, 6:], rcond=1e-15, hermitian=True) @ h[6:, :6]


def pinv_solve(matrix: np.ndarray, vector: np.ndarray, rcond: float = 1e-12) -> np.ndarray:
    """``pinv(matrix) @ vector`` for a symmetric ``matrix``, by one eigendecomposition.

    Eigenvalues below ``rcond`` times the largest in magnitude are dropped, as
    ``np.linalg.pinv(matrix, rcond, hermitian=True)`` does, without its SVD wrapper.
    """
    values, vectors = np.linalg.eigh(matrix)
    magnitudes = np.abs(values)
    keep = magnitudes > rcond * magnitudes.max()
    inverse = np.divide(1.0, values, out=np.zeros_like(values), where=keep)
    return vectors @ (inverse * (vectors.T @ vector))


def _solve_step(hessian: np.ndarray, gradient: np.ndarray, prior: Prior | None) -> np.ndarray:
    """The Gauss-Newton step: a plain solve when a prior makes the system positive definite
    and well conditioned, the pseudo-inverse otherwise (directions nothing fixes stay put)."""
    if prior is not None and len(hessian) == 6:
        try:
            step = np.linalg.solve(hessian, gradient)
        except np.linalg.LinAlgError:
            return pinv_solve(hessian, gradient)
        if np.all(np.isfinite(step)):
            return step
    return pinv_solve(hessian, gradient)


def mahalanobis2(residuals: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``r_i^T W_i r_i`` (N,) of residuals (N, d) and weights (N, d, d)."""
    return np.einsum("ni,nij,nj->n", residuals, weights, residuals)


def _evaluate(model, poses, weights, prior):
    """Cost at ``poses`` and what the normal equations reuse: ``(cost, residuals, prior error)``."""
    residuals = model.residuals(poses)
    cost = float(mahalanobis2(residuals, weights).sum())
    error = None
    if prior is not None:
        error = prior.error(poses[0])
        cost += float(error @ prior.information @ error)
    return cost, residuals, error


def _system(model, poses, residuals, error, weights, prior):
    """Data information, prior information and gradient at an :func:`_evaluate`."""
    jacobians = model.jacobians(poses, residuals)
    weighted = weights @ jacobians  # (N, d, P)
    size = jacobians.shape[-1]
    data_information = jacobians.reshape(-1, size).T @ weighted.reshape(-1, size)
    data_information = 0.5 * (data_information + data_information.T)
    gradient = np.einsum("nij,ni->j", weighted, residuals)
    prior_information = np.zeros((6, 6))
    if prior is not None:
        prior_jacobian = se3.right_jacobian_inverse(error)
        prior_information = prior_jacobian.T @ prior.information @ prior_jacobian
        gradient[:6] += prior_jacobian.T @ prior.information @ error
    return data_information, prior_information, gradient


def _retract(poses: list[np.ndarray], step: np.ndarray) -> list[np.ndarray]:
    return [pose @ se3.exp_se3(step[6 * k:6 * k + 6]) for k, pose in enumerate(poses)]


def gauss_newton(
    model: MeasurementModel,
    weights: np.ndarray,
    start: list[np.ndarray],
    prior: Prior | None,
    *,
    max_iterations: int = 100,
    step_tolerance: float = 1e-10,
) -> Fit:
    """Damped Gauss-Newton on the unknown poses of ``model``.

    Parameters
    ----------
    model : MeasurementModel
        The measurements to fit.
    weights : ndarray, shape (N, d, d)
        Inverse covariance of each residual.
    start : list of ndarray, shape (4, 4)
        Start values of the unknowns, camera ``eMc`` first.
    prior : Prior or None
        Gaussian prior on the camera; without it the data alone decide (pseudo-inverse steps
        leave undetermined directions at their start value).
    max_iterations : int
        Cap on the iterations; ``converged`` is False when it is reached.
    step_tolerance : float
        Stop when the norm of the step (m and rad mixed) falls below it.

    Returns
    -------
    Fit
    """
    poses = [np.array(pose, dtype=float) for pose in start]
    state = _evaluate(model, poses, weights, prior)
    damping, converged, iteration = 0.0, False, 0
    for iteration in range(1, max_iterations + 1):
        cost, residuals, error = state
        data_info, prior_info, gradient = _system(model, poses, residuals, error, weights, prior)
        hessian = data_info
        hessian[:6, :6] += prior_info
        while True:
            damped = hessian + damping * np.diag(np.diag(hessian)) if damping else hessian
            step = -_solve_step(damped, gradient, prior)
            candidate = _retract(poses, step)
            candidate_state = _evaluate(model, candidate, weights, prior)
            if candidate_state[0] <= cost * (1 + 1e-12) + 1e-300 or np.linalg.norm(step) < step_tolerance:
                break
            damping = max(10.0 * damping, 1e-4)
            if damping > 1e12:
                break
        poses, state = candidate, candidate_state
        damping *= 0.1
        if np.linalg.norm(step) < step_tolerance:
            converged = True
            break
    cost, residuals, error = state
    data_info, prior_info, _ = _system(model, poses, residuals, error, weights, prior)
    return Fit(poses, data_info, prior_info, residuals, iteration, converged, cost)


@dataclass
class RobustFit:
    """The fit on the measurements kept, and the test of every measurement.

    Attributes
    ----------
    fit : Fit
        On the inliers; its ``residuals`` cover the inliers only.
    inliers : ndarray of bool, shape (N,)
    residuals : ndarray, shape (N, d)
        Every measurement's residual at the fit.
    mahalanobis2 : ndarray, shape (N,)
        Leave-one-out squared Mahalanobis residual of every measurement (chi-square with
        ``d`` dof for a good one).
    threshold : float
        The chi-square quantile it was compared with.
    rounds : int
        Test-and-refit rounds until the inlier set stopped changing.
    covariances : ndarray, shape (N, d, d)
        The residual covariances of the last round.
    """

    fit: Fit
    inliers: np.ndarray
    residuals: np.ndarray
    mahalanobis2: np.ndarray
    threshold: float
    rounds: int
    covariances: np.ndarray


_WELL_CONDITIONED = 1e-4
"""``det(S) / trace(S)^3`` above this (with S positive definite) bounds the condition number
of S by 1e4: the closed-form inverse is then exact to ~1e-12 and ``pinv`` would drop nothing."""


def quadratic_inverse(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``r_i^T pinv(S_i) r_i`` (N,) for symmetric ``S_i`` (N, d, d).

    A measurement that alone fixes a direction has a (near) singular ``S_i``: that direction
    carries no test, and ``pinv`` (``rcond=1e-9``) drops it. For ``d = 3`` the closed-form
    inverse serves the rows that are clearly positive definite (the bulk of a large file).
    """
    if matrices.shape[-1] != 3:
        inverse = np.linalg.pinv(matrices, rcond=1e-9, hermitian=True)
        return np.einsum("ni,nij,nj->n", vectors, inverse, vectors)
    s00, s11, s22 = matrices[:, 0, 0], matrices[:, 1, 1], matrices[:, 2, 2]
    s01, s02, s12 = matrices[:, 0, 1], matrices[:, 0, 2], matrices[:, 1, 2]
    c00, c11, c22 = s11 * s22 - s12 * s12, s00 * s22 - s02 * s02, s00 * s11 - s01 * s01
    c01, c02, c12 = s02 * s12 - s01 * s22, s01 * s12 - s02 * s11, s01 * s02 - s00 * s12
    det = s00 * c00 + s01 * c01 + s02 * c02
    r0, r1, r2 = vectors[:, 0], vectors[:, 1], vectors[:, 2]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        trace = s00 + s11 + s22
        safe = (s00 > 0) & (c22 > 0) & (det > 0) & (det > _WELL_CONDITIONED * trace**3)
        form = (c00 * r0 * r0 + c11 * r1 * r1 + c22 * r2 * r2
                + 2.0 * (c01 * r0 * r1 + c02 * r0 * r2 + c12 * r1 * r2)) / det
    if not safe.all():
        rest = ~safe
        inverse = np.linalg.pinv(matrices[rest], rcond=1e-9, hermitian=True)
        form[rest] = np.einsum("ni,nij,nj->n", vectors[rest], inverse, vectors[rest])
    return form


def leave_one_out_mahalanobis2(model, fit: Fit, covariances: np.ndarray,
                               in_fit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Residuals (N, d) and leave-one-out ``r_i^T (S_i -+ J_i C J_i^T)^-1 r_i`` (N,).

    Minus for a measurement in the fit, plus for one left out: for a linear model both are
    the exact leave-one-out statistic.
    """
    residuals = model.residuals(fit.poses)
    jacobians = model.jacobians(fit.poses, residuals)
    spread = (jacobians @ fit.full_covariance) @ np.swapaxes(jacobians, 1, 2)
    sign = np.where(in_fit, -1.0, 1.0)[:, None, None]
    return residuals, quadratic_inverse(covariances + sign * spread, residuals)


def _splitmix64(state: int):
    """SplitMix64 (Steele, Lea and Flood, 2014): a seeded stream of 64-bit integers.

    The MSAC subsets need only a reproducible spread of indices; this keeps
    ``numpy.random`` (a tenth of ``camtip solve``'s start-up) off the solve path.
    """
    mask = (1 << 64) - 1
    while True:
        state = (state + 0x9E3779B97F4A7C15) & mask
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        yield z ^ (z >> 31)


def _subsets(count: int, size: int, number: int, seed: int) -> list[np.ndarray]:
    """``number`` distinct-index subsets of ``range(count)`` (all of them when there are few)."""
    if math.comb(count, size) <= number:
        return [np.array(c) for c in combinations(range(count), size)]
    stream, subsets = _splitmix64(seed), []
    for _ in range(number):
        chosen: list[int] = []
        while len(chosen) < size:
            index = next(stream) % count
            if index not in chosen:
                chosen.append(index)
        subsets.append(np.array(chosen))
    return subsets


def _capped_score(model, poses, weights, threshold) -> float:
    return float(np.minimum(mahalanobis2(model.residuals(poses), weights), threshold).sum())


def _msac_start(model, weights, eMc_start, prior, threshold, hypotheses, seed) -> Fit:
    """The best of the fits on all measurements (from the start and the model's closed forms)
    and the fits on random minimal subsets, by capped Mahalanobis score."""
    fits = [gauss_newton(model, weights, start, prior)
            for start in [model.start(eMc_start), *model.closed_form_starts()]]
    scores = [_capped_score(model, fit.poses, weights, threshold) for fit in fits]
    best, best_score = fits[int(np.argmin(scores))], min(scores)
    if len(model) <= model.minimal_subset + 1:
        return best
    for subset in _subsets(len(model), model.minimal_subset, hypotheses, seed):
        part = model.subset(subset)
        trial = gauss_newton(part, weights[subset], part.start(eMc_start), prior,
                             max_iterations=model.subset_iterations)
        score = _capped_score(model, trial.poses, weights, threshold)
        if score < best_score:
            best, best_score = trial, score
    return best


def robust_solve(
    model: MeasurementModel,
    eMc_start: np.ndarray,
    prior: Prior | None,
    *,
    alpha: float = DEFAULT_ALPHA,
    hypotheses: int = 24,
    max_rounds: int = 20,
    seed: int = 0,
    warm_start: list[np.ndarray] | None = None,
) -> RobustFit:
    """Fit the unknowns and reject the measurements that the noise model cannot explain.

    Parameters
    ----------
    model : MeasurementModel
    eMc_start : ndarray, shape (4, 4)
        The camera start (the robot model's value); the model derives its other unknowns.
    prior : Prior or None
    alpha : float
        Probability that the test rejects a good measurement.
    hypotheses : int
        Number of random minimal subsets of the start.
    max_rounds : int
        Cap on test-and-refit rounds.
    seed : int
        The subsets are drawn from it: the same input gives the same answer.
    warm_start : list of ndarray, optional
        Unknowns of an earlier robust fit of the same data (with another noise model): the
        gating starts from their refit instead of the MSAC hypotheses.

    Returns
    -------
    RobustFit
    """
    count = len(model)
    threshold = chi2_quantile(1.0 - alpha, model.residual_size)
    covariances = model.covariances(model.start(eMc_start) if warm_start is None else warm_start)
    weights = np.linalg.inv(covariances)
    if warm_start is None:
        fit = _msac_start(model, weights, eMc_start, prior, threshold, hypotheses, seed)
    else:
        fit = gauss_newton(model, weights, warm_start, prior)
    inliers = np.ones(count, dtype=bool)
    if count > 1:
        inliers = mahalanobis2(model.residuals(fit.poses), weights) < threshold
        if not inliers.any():
            inliers[:] = True
    seen: list[bytes] = []
    rounds, settled = 0, False
    for rounds in range(1, max_rounds + 1):
        if model.state_dependent_noise:
            covariances = model.covariances(fit.poses)
            weights = np.linalg.inv(covariances)
        kept = np.flatnonzero(inliers)
        fit = gauss_newton(model.subset(kept), weights[kept], fit.poses, prior)
        residuals, d2 = leave_one_out_mahalanobis2(model, fit, covariances, inliers)
        if settled:
            break
        new_inliers = d2 < threshold
        if not new_inliers.any() or np.array_equal(new_inliers, inliers):
            break
        if new_inliers.tobytes() in seen:
            # A cycle (a fit on few measurements accepts those a fit on more rejects): keep the
            # larger set, refit once on it, and stop.
            if new_inliers.sum() <= inliers.sum():
                break
            settled = True
        seen.append(inliers.tobytes())
        inliers = new_inliers
    return RobustFit(fit, inliers, residuals, d2, threshold, rounds, covariances)


def estimate_noise_scales(model, robust: RobustFit, groups: dict[str, np.ndarray],
                          scales: dict[str, float]) -> dict[str, float]:
    """One step of variance-component estimation on the inliers of ``robust``.

    The residual covariance is ``S_i = sum_g s_g G_g,i`` over noise groups ``g`` of known
    shape ``G_g`` and unknown scale ``s_g``. Foerstner's update is

        s_g <- s_g * (sum_i r_i^T W_i s_g G_g,i W_i r_i) / tr(R_g),
        tr(R_g) = sum_i tr(W_i s_g G_g,i) - tr(W_i J_i C J_i^T W_i s_g G_g,i)

    (``W_i = S_i^-1``, ``C`` the covariance of the estimate): each group's share of the
    weighted residual over its share of the redundancy. Iterated to a fixed point it is the
    restricted maximum likelihood estimate of the scales.

    Parameters
    ----------
    model : MeasurementModel
        The model the fit used.
    robust : RobustFit
    groups : dict of str to ndarray, shape (N, d, d)
        The shape ``G_g`` of each group whose scale is estimated.
    scales : dict of str to float
        The scales ``s_g`` the fit used.

    Returns
    -------
    dict of str to float
        The updated scales (each kept within 1e-4 and 1e4 times its previous value).
    """
    kept = np.flatnonzero(robust.inliers)
    residuals = robust.residuals[kept]
    weights = np.linalg.inv(robust.covariances[kept])
    jacobians = model.subset(kept).jacobians(robust.fit.poses, residuals)
    spread = (jacobians @ robust.fit.full_covariance) @ np.swapaxes(jacobians, 1, 2)
    projector = weights - weights @ spread @ weights  # W - W J C J^T W
    whitened = np.einsum("nij,nj->ni", weights, residuals)
    updated = {}
    for name, shape in groups.items():
        scaled = scales[name] * shape[kept]
        numerator = float(np.einsum("ni,nij,nj->", whitened, scaled, whitened))
        redundancy = float(np.einsum("nij,nji->", projector, scaled))
        ratio = numerator / redundancy if redundancy > 1e-9 else 1.0
        updated[name] = scales[name] * float(np.clip(ratio, 1e-4, 1e4))
    return updated
