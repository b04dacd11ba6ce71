"""The one estimation core: robust, weighted least squares over keyed unknowns with priors.

Every estimator of camtip is a :class:`BlockSet` over this solver, as a set of factors is
over GTSAM's or a problem's residual blocks over Ceres':

- the unknowns are values under keys (:data:`Values`): poses ``T`` (4x4), perturbed on the
  right, ``T @ exp(d)``, ``d = [v, w]`` (6), points ``p`` (3,), perturbed ``p + d`` (3), or
  plain vectors ``x`` (n,) of any other size, perturbed ``x + d`` (n) (:func:`vector_kind`);
  the parameter vector stacks the perturbations of the block set's ``keys`` (:class:`Layout`);
- measurement ``i`` has a residual ``r_i`` (the block set's ``residual_size`` rows), its
  Jacobian ``J_i`` with respect to the stacked perturbations, and a covariance ``S_i``
  propagated from its noise sources (:meth:`BlockSet.covariances`);
- priors are blocks of their own on any unknown (:class:`Prior`): a mounting tolerance,
  a drawing tolerance, a rough pose.

:func:`gauss_newton` minimises ``sum_i r_i^T S_i^-1 r_i + sum_p e_p^T Lambda_p e_p`` by damped
Gauss-Newton (Levenberg-Marquardt damping whenever a full step would raise the cost;
pseudo-inverse steps, so that a direction neither the data nor a prior fix stays at its
start); the covariance of the estimate is the inverse of the information at the solution,
and :meth:`Fit.covariance` / :meth:`Fit.data_information_on` give the marginal and the
data's information (Schur complement) of any key or group of keys.
:func:`robust_solve` adds the gross-error handling: a start that a few bad measurements
cannot drag (MSAC over minimal subsets, each hypothesis scored by capped Mahalanobis
residuals) and the leave-one-out chi-square test iterated to a fixed point.
:func:`robust_solve_estimating_noise` estimates the scales of noise groups that the setup
does not give (variance components, Foerstner's iteration). The solver names no frame:
the keys and what they mean belong to the block sets. The equations are in
``docs/how-it-works.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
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


POSE = "pose"
"""An SE(3) unknown (4x4), perturbed on the right: ``T @ exp(d)``, ``d = [v, w]`` (6)."""
POINT = "point"
"""An R^3 unknown (3,), perturbed additively: ``p + d`` (3)."""
VECTOR = "vector"
"""The prefix of the kind of an R^n unknown (n,), perturbed additively: ``x + d`` (n); see :func:`vector_kind`."""
TANGENT_SIZE = {POSE: 6, POINT: 3}


def vector_kind(size: int) -> str:
    """The kind of a plain vector unknown of ``size`` parameters, e.g. ``"vector9"``."""
    if int(size) < 1:
        raise ValueError(f"expected a vector of at least one parameter, got size {size}")
    return f"{VECTOR}{int(size)}"


def tangent_size(kind: str) -> int:
    """Parameters of a perturbation of ``kind``: 6 for a pose, 3 for a point, n for a vector of n."""
    if kind in TANGENT_SIZE:
        return TANGENT_SIZE[kind]
    if kind.startswith(VECTOR) and kind[len(VECTOR):].isdigit():
        return int(kind[len(VECTOR):])
    raise ValueError(f"expected a kind among {sorted(TANGENT_SIZE)} or {VECTOR}<n>, got {kind!r}")


Values = dict[str, np.ndarray]
"""The unknowns under their keys: a 4x4 pose, a (3,) point or an (n,) vector each."""


def kind_of(value: np.ndarray) -> str:
    """:data:`POSE` for a 4x4 array, :data:`POINT` for a (3,) one, :func:`vector_kind` for another (n,)."""
    shape = np.shape(value)
    if shape == (4, 4):
        return POSE
    if shape == (3,):
        return POINT
    if len(shape) == 1 and shape[0] > 0:
        return vector_kind(shape[0])
    raise ValueError(f"expected a 4x4 pose, a (3,) point or an (n,) vector, got an array of shape {shape}")


@dataclass(frozen=True)
class Layout:
    """Where each key's perturbation sits in the stacked parameter vector.

    Attributes
    ----------
    keys : tuple of str
        The unknowns in column order (a block set's ``keys``).
    kinds : tuple of str
        :data:`POSE`, :data:`POINT` or a :func:`vector_kind` per key.
    """

    keys: tuple[str, ...]
    kinds: tuple[str, ...]

    @cached_property
    def _offsets(self) -> dict[str, int]:
        offsets, at = {}, 0
        for key, kind in zip(self.keys, self.kinds):
            offsets[key] = at
            at += tangent_size(kind)
        return offsets

    @property
    def size(self) -> int:
        return sum(tangent_size(kind) for kind in self.kinds)

    def slice(self, key: str) -> slice:
        """The columns of ``key``'s perturbation."""
        at = self._offsets[key]
        return slice(at, at + tangent_size(self.kinds[self.keys.index(key)]))

    def indices(self, keys) -> np.ndarray:
        """The columns of several keys, in the order given."""
        return np.concatenate([np.arange(self.size)[self.slice(key)] for key in keys])


def retract(values: Values, layout: Layout, step: np.ndarray) -> Values:
    """Each unknown moved by its part of ``step``: ``T @ exp(d)`` for a pose, ``x + d`` for a point or a vector."""
    moved = dict(values)
    for key, kind in zip(layout.keys, layout.kinds):
        d = step[layout.slice(key)]
        moved[key] = values[key] @ se3.exp_se3(d) if kind == POSE else values[key] + d
    return moved


@dataclass
class Prior:
    """A Gaussian prior block on one unknown: ``value = mean (+) d``, ``d ~ N(0, inv(information))``.

    For a pose the error is ``log(inverse(mean) @ T)`` (right twist, m and rad), for a point
    or a vector ``x - mean`` (its units). A mounting tolerance, a drawing tolerance, a rough
    pose or a calibration's parameters with their covariance are all priors.
    """

    key: str
    mean: np.ndarray
    information: np.ndarray

    @cached_property
    def kind(self) -> str:
        return kind_of(self.mean)

    @cached_property
    def _mean_inverse(self) -> np.ndarray:
        return se3.inverse(self.mean)

    def error(self, value: np.ndarray) -> np.ndarray:
        """The error (6,) of a pose, (3,) of a point, (n,) of a vector."""
        if self.kind == POSE:
            return se3.log_se3(self._mean_inverse @ value)
        return np.asarray(value, dtype=float) - self.mean

    def jacobian(self, error: np.ndarray) -> np.ndarray:
        """d error / d perturbation at ``error``: ``Jr^-1(error)`` for a pose, ``I`` for a point or a vector."""
        return se3.right_jacobian_inverse(error) if self.kind == POSE else np.eye(len(error))


class BlockSet(Protocol):
    """What the solver needs of an estimator: one residual block per measurement.

    ``keys`` names the unknowns the blocks touch; Jacobians are with respect to their stacked
    perturbations, in that order (:class:`Layout`). ``kinds`` gives each key's type.
    """

    keys: tuple[str, ...]
    kinds: tuple[str, ...]
    residual_size: int
    minimal_subset: int
    """Measurements of one MSAC hypothesis."""
    subset_iterations: int
    """Gauss-Newton iterations spent on one hypothesis."""
    state_dependent_noise: bool
    """True when the covariances depend on the estimate (re-evaluated each gating round)."""

    def __len__(self) -> int: ...
    def subset(self, indices: np.ndarray) -> "BlockSet": ...
    def start(self, guess: Values) -> Values: ...
    def closed_form_starts(self) -> list[Values]: ...
    def residuals(self, values: Values) -> np.ndarray: ...
    def jacobians(self, values: Values, residuals: np.ndarray) -> np.ndarray: ...
    def covariances(self, values: Values) -> np.ndarray: ...


def layout_of(blocks: BlockSet) -> Layout:
    return Layout(tuple(blocks.keys), tuple(blocks.kinds))


SCHUR_RCOND = 1e-15
"""Relative cut-off of the pseudo-inverses of information matrices (covariance, Schur complement)."""


def schur_complement(information: np.ndarray, keep: np.ndarray, *, rest_invertible: bool = False) -> np.ndarray:
    """The information on the parameters ``keep`` with all the others eliminated.

    ``H_kk - H_kr inverse(H_rr) H_rk``: what the information says about ``keep`` when nothing
    is known of the rest; the one Schur complement of the package (the solver's marginals,
    the planners' designs, the observability's rotation metric).

    Parameters
    ----------
    information : ndarray, shape (..., P, P)
        Symmetric information matrices (leading axes: a batch, e.g. a design's candidates).
    keep : ndarray of int, shape (k,)
        Indices into the last two axes of the parameters kept.
    rest_invertible : bool
        The caller knows ``H_rr`` is positive definite (a regularised or prior block): solve
        with it, unsymmetrised (the planners' hot loop). By default ``H_rr`` may be singular
        (unknowns the data leave free): its pseudo-inverse (:data:`SCHUR_RCOND`), and the
        result symmetrised.

    Returns
    -------
    ndarray, shape (..., k, k)
    """
    keep = np.asarray(keep, dtype=int)
    others = np.ones(information.shape[-1], dtype=bool)
    others[keep] = False
    rest = np.flatnonzero(others)  # not np.setdiff1d: its np.unique loads numpy.ma (11 ms of start-up)
    h_kk = information[..., keep[:, None], keep]
    if len(rest) == 0:
        return h_kk
    h_kr = information[..., keep[:, None], rest]
    h_rr = information[..., rest[:, None], rest]
    if rest_invertible:
        return h_kk - h_kr @ np.linalg.solve(h_rr, np.swapaxes(h_kr, -1, -2))
    reduced = h_kk - h_kr @ np.linalg.pinv(h_rr, rcond=SCHUR_RCOND, hermitian=True) @ np.swapaxes(h_kr, -1, -2)
    return 0.5 * (reduced + np.swapaxes(reduced, -1, -2))


@dataclass
class Fit:
    """The result of :func:`gauss_newton`.

    Attributes
    ----------
    values : dict of str to ndarray
        The unknowns at the solution, by key.
    layout : Layout
        Where each key sits in the information matrices.
    data_information : ndarray, shape (P, P)
        ``sum_i J_i^T S_i^-1 J_i`` on the stacked perturbations.
    prior_information : ndarray, shape (P, P)
        The priors' information at the solution (zero where no prior is).
    residuals : ndarray, shape (N, d)
        Of the measurements fitted.
    iterations : int
    converged : bool
        False when the iteration cap was reached.
    cost : float
        Data cost plus prior cost.
    data_cost : float
        ``sum_i r_i^T S_i^-1 r_i`` alone.
    """

    values: Values
    layout: Layout
    data_information: np.ndarray
    prior_information: np.ndarray
    residuals: np.ndarray
    iterations: int
    converged: bool
    cost: float
    data_cost: float

    @property
    def information(self) -> np.ndarray:
        """Total information (P, P): the data's plus the priors'."""
        return self.data_information + self.prior_information

    @cached_property
    def full_covariance(self) -> np.ndarray:
        """Covariance (P, P) of the stacked perturbations (m, rad)."""
        return np.linalg.pinv(self.information, rcond=SCHUR_RCOND, hermitian=True)

    def covariance(self, *keys: str) -> np.ndarray:
        """Joint covariance of the perturbations of ``keys`` (in that order)."""
        index = self.layout.indices(keys)
        return self.full_covariance[np.ix_(index, index)]

    def cross_covariance(self, key_a: str, key_b: str) -> np.ndarray:
        """``E[d_a d_b^T]``."""
        return self.full_covariance[self.layout.slice(key_a), self.layout.slice(key_b)]

    def data_information_on(self, *keys: str) -> np.ndarray:
        """Information of the data alone on ``keys``, every other unknown eliminated (Schur complement)."""
        return schur_complement(self.data_information, self.layout.indices(keys))

    def prior_information_on(self, *keys: str) -> np.ndarray:
        index = self.layout.indices(keys)
        return self.prior_information[np.ix_(index, index)]

    @property
    def redundancy(self) -> float:
        """Expected data cost at the solution: rows minus ``tr(H_data C)`` (the data's share of the unknowns)."""
        rows = self.residuals.size
        return float(rows - np.trace(self.data_information @ self.full_covariance))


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


def _solve_step(hessian: np.ndarray, gradient: np.ndarray, fully_constrained: bool) -> np.ndarray:
    """The Gauss-Newton step: a plain solve when priors on every unknown make the system positive
    definite, the pseudo-inverse otherwise (directions nothing fixes stay put)."""
    if fully_constrained:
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


def _prior_errors(values: Values, priors: list[Prior]) -> list[np.ndarray]:
    return [prior.error(values[prior.key]) for prior in priors]


def _evaluate(blocks, values, weights, priors):
    """``(cost, data cost, residuals, prior errors)`` at ``values``: what the normal equations reuse."""
    residuals = blocks.residuals(values)
    data_cost = float(mahalanobis2(residuals, weights).sum())
    errors = _prior_errors(values, priors)
    cost = data_cost + sum(float(e @ p.information @ e) for e, p in zip(errors, priors))
    return cost, data_cost, residuals, errors


def _system(blocks, layout, values, residuals, errors, weights, priors):
    """Data information, prior information and gradient at an :func:`_evaluate`."""
    jacobians = blocks.jacobians(values, residuals)
    weighted = weights @ jacobians  # (N, d, P)
    size = layout.size
    data_information = jacobians.reshape(-1, size).T @ weighted.reshape(-1, size)
    data_information = 0.5 * (data_information + data_information.T)
    gradient = np.einsum("nij,ni->j", weighted, residuals)
    prior_information = np.zeros((size, size))
    for prior, error in zip(priors, errors):
        columns = layout.slice(prior.key)
        jacobian = prior.jacobian(error)
        prior_information[columns, columns] += jacobian.T @ prior.information @ jacobian
        gradient[columns] += jacobian.T @ prior.information @ error
    return data_information, prior_information, gradient


def _priors_on(layout: Layout, priors) -> list[Prior]:
    """The priors on keys of ``layout`` (a prior on a key the blocks do not have is ignored)."""
    return [prior for prior in priors if prior.key in layout.keys]


def _fully_constrained(layout: Layout, priors: list[Prior]) -> bool:
    return set(layout.keys) <= {prior.key for prior in priors}


def gauss_newton(
    blocks: BlockSet,
    weights: np.ndarray,
    start: Values,
    priors: list[Prior] = (),
    *,
    max_iterations: int = 100,
    step_tolerance: float = 1e-10,
) -> Fit:
    """Damped Gauss-Newton on the unknowns of ``blocks``.

    Parameters
    ----------
    blocks : BlockSet
        The measurements to fit.
    weights : ndarray, shape (N, d, d)
        Inverse covariance of each residual.
    start : dict of str to ndarray
        Start value of every key of ``blocks``.
    priors : list of Prior
        Gaussian priors on any of the unknowns; where none applies the data alone decide
        (pseudo-inverse steps leave undetermined directions at their start value).
    max_iterations : int
        Cap on the iterations; ``converged`` is False when it is reached.
    step_tolerance : float
        Stop when the norm of the step (m and rad mixed) falls below it.

    Returns
    -------
    Fit
    """
    layout = layout_of(blocks)
    priors = _priors_on(layout, priors)
    constrained = _fully_constrained(layout, priors)
    values = {key: np.array(start[key], dtype=float) for key in layout.keys}
    state = _evaluate(blocks, values, weights, priors)
    damping, converged, iteration = 0.0, False, 0
    for iteration in range(1, max_iterations + 1):
        cost, _, residuals, errors = state
        data_info, prior_info, gradient = _system(blocks, layout, values, residuals, errors, weights, priors)
        hessian = data_info + prior_info
        while True:
            damped = hessian + damping * np.diag(np.diag(hessian)) if damping else hessian
            step = -_solve_step(damped, gradient, constrained)
            candidate = retract(values, layout, step)
            candidate_state = _evaluate(blocks, candidate, weights, priors)
            if candidate_state[0] <= cost * (1 + 1e-12) + 1e-300 or np.linalg.norm(step) < step_tolerance:
                break
            damping = max(10.0 * damping, 1e-4)
            if damping > 1e12:
                break
        values, state = candidate, candidate_state
        damping *= 0.1
        if np.linalg.norm(step) < step_tolerance:
            converged = True
            break
    cost, data_cost, residuals, errors = state
    data_info, prior_info, _ = _system(blocks, layout, values, residuals, errors, weights, priors)
    return Fit(values, layout, data_info, prior_info, residuals, iteration, converged, cost, data_cost)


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


def leave_one_out_mahalanobis2(blocks, fit: Fit, covariances: np.ndarray,
                               in_fit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Residuals (N, d) and leave-one-out ``r_i^T (S_i -+ J_i C J_i^T)^-1 r_i`` (N,).

    Minus for a measurement in the fit, plus for one left out: for a linear model both are
    the exact leave-one-out statistic.
    """
    residuals = blocks.residuals(fit.values)
    jacobians = blocks.jacobians(fit.values, residuals)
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


def _capped_score(blocks, values, weights, threshold) -> float:
    return float(np.minimum(mahalanobis2(blocks.residuals(values), weights), threshold).sum())


def _msac_start(blocks, weights, guess, priors, threshold, hypotheses, seed) -> Fit:
    """The best of the fits on all measurements (from the guess and the block set's closed forms)
    and the fits on random minimal subsets, by capped Mahalanobis score."""
    fits = [gauss_newton(blocks, weights, start, priors)
            for start in [blocks.start(guess), *blocks.closed_form_starts()]]
    scores = [_capped_score(blocks, fit.values, weights, threshold) for fit in fits]
    best, best_score = fits[int(np.argmin(scores))], min(scores)
    if len(blocks) <= blocks.minimal_subset + 1:
        return best
    if mahalanobis2(best.residuals, weights).max() < threshold:
        # Every measurement fits the start: no gross error drags it, and no hypothesis could start the
        # gating elsewhere (its leave-one-out test still follows from here).
        return best
    for subset in _subsets(len(blocks), blocks.minimal_subset, hypotheses, seed):
        part = blocks.subset(subset)
        trial = gauss_newton(part, weights[subset], part.start(guess), priors,
                             max_iterations=blocks.subset_iterations)
        score = _capped_score(blocks, trial.values, weights, threshold)
        if score < best_score:
            best, best_score = trial, score
    return best


def robust_solve(
    blocks: BlockSet,
    guess: Values,
    priors: list[Prior] = (),
    *,
    alpha: float = DEFAULT_ALPHA,
    hypotheses: int = 24,
    max_rounds: int = 20,
    seed: int = 0,
    warm_start: Values | None = None,
    warm_inliers: np.ndarray | None = None,
) -> RobustFit:
    """Fit the unknowns and reject the measurements that the noise model cannot explain.

    Parameters
    ----------
    blocks : BlockSet
    guess : dict of str to ndarray
        Start values of some unknowns (e.g. a nominal value from a model); the block set derives
        the others (:meth:`BlockSet.start`).
    priors : list of Prior
    alpha : float
        Probability that the test rejects a good measurement.
    hypotheses : int
        Number of random minimal subsets of the start.
    max_rounds : int
        Cap on test-and-refit rounds.
    seed : int
        The subsets are drawn from it: the same input gives the same answer.
    warm_start : dict of str to ndarray, optional
        Unknowns of an earlier robust fit of the same data (with another noise model): the
        gating starts from their refit instead of the MSAC hypotheses.
    warm_inliers : ndarray of bool, shape (N,), optional
        The measurements that earlier fit kept: the gating goes on from them when the refit of
        ``warm_start`` on every measurement leaves none that passes and they reject few
        (:data:`FEW_REJECTED`).

    Returns
    -------
    RobustFit
    """
    threshold = chi2_quantile(1.0 - alpha, blocks.residual_size)
    covariances = blocks.covariances(blocks.start(guess) if warm_start is None else warm_start)
    weights = np.linalg.inv(covariances)
    if warm_start is None:
        fit = _msac_start(blocks, weights, guess, priors, threshold, hypotheses, seed)
        return _gate(blocks, fit, covariances, priors, threshold, max_rounds)
    fit = gauss_newton(blocks, weights, warm_start, priors)
    return _gate(blocks, fit, covariances, priors, threshold, max_rounds, fallback=warm_inliers)


FEW_REJECTED = 0.1
"""A warm start's inliers are a fallback for the gating when it rejected at most this share (and one)."""


def _few_rejected(inliers: np.ndarray | None) -> bool:
    if inliers is None or not inliers.any():
        return False
    return int(np.sum(~inliers)) <= max(1, int(FEW_REJECTED * len(inliers)))


def _gate(blocks, fit: Fit, covariances: np.ndarray, priors, threshold: float, max_rounds: int,
          fallback: np.ndarray | None = None) -> RobustFit:
    """Test every measurement against ``fit`` and refit on those kept, until the set settles.

    When no measurement passes, the gating goes on from ``fallback`` (once) if it rejected few
    (:data:`FEW_REJECTED`), else keeps the set.
    """
    weights = np.linalg.inv(covariances)
    inliers = np.ones(len(blocks), dtype=bool)
    if len(blocks) > 1:
        inliers = mahalanobis2(blocks.residuals(fit.values), weights) < threshold
        if not inliers.any():
            inliers[:] = True
    seen: list[bytes] = []
    rounds, settled = 0, False
    for rounds in range(1, max_rounds + 1):
        if blocks.state_dependent_noise:
            covariances = blocks.covariances(fit.values)
            weights = np.linalg.inv(covariances)
        kept = np.flatnonzero(inliers)
        fit = gauss_newton(blocks.subset(kept), weights[kept], fit.values, priors)
        residuals, d2 = leave_one_out_mahalanobis2(blocks, fit, covariances, inliers)
        if settled:
            break
        new_inliers = d2 < threshold
        if not new_inliers.any() and _few_rejected(fallback):
            # A gross measurement pulled the fit so far that none passes (a warm start refitted on
            # all): go on from the measurements the earlier fit kept. Not when it rejected many: the
            # noise was then too small, and keeping them all lets its estimate grow.
            new_inliers, fallback = fallback.copy(), None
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


def estimate_noise_scales(blocks, robust: RobustFit, groups: dict[str, np.ndarray],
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
    blocks : BlockSet
        The block set the fit used.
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
    updated = {}
    for name, (numerator, redundancy) in _variance_components(blocks, robust, groups, scales).items():
        ratio = numerator / redundancy if redundancy > 1e-9 else 1.0
        updated[name] = scales[name] * float(np.clip(ratio, 1e-4, 1e4))
    return updated


def noise_redundancies(blocks, robust: RobustFit, groups: dict[str, np.ndarray]) -> dict[str, float]:
    """Each group's share ``tr(R_g)`` of the redundancy (:func:`estimate_noise_scales`), its shape ``G_g`` as
    the fit used it: the degrees of freedom of its variance estimate, about ``s_g chi2(tr R_g) / tr R_g``."""
    components = _variance_components(blocks, robust, groups, dict.fromkeys(groups, 1.0))
    return {name: redundancy for name, (_, redundancy) in components.items()}


def _variance_components(blocks, robust: RobustFit, groups: dict[str, np.ndarray],
                         scales: dict[str, float]) -> dict[str, tuple[float, float]]:
    """``(r^T W s_g G_g W r, tr(R_g))`` of each group over the inliers (:func:`estimate_noise_scales`)."""
    kept = np.flatnonzero(robust.inliers)
    residuals = robust.residuals[kept]
    weights = np.linalg.inv(robust.covariances[kept])
    jacobians = blocks.subset(kept).jacobians(robust.fit.values, residuals)
    spread = (jacobians @ robust.fit.full_covariance) @ np.swapaxes(jacobians, 1, 2)
    projector = weights - weights @ spread @ weights  # W - W J C J^T W
    whitened = np.einsum("nij,nj->ni", weights, residuals)
    components = {}
    for name, shape in groups.items():
        scaled = scales[name] * shape[kept]
        components[name] = (float(np.einsum("ni,nij,nj->", whitened, scaled, whitened)),
                            float(np.einsum("nij,nji->", projector, scaled)))
    return components


def difference(values: Values, reference: Values, layout: Layout) -> np.ndarray:
    """The stacked perturbation (P,) that takes ``reference`` to ``values`` (inverse of :func:`retract`)."""
    parts = []
    for key, kind in zip(layout.keys, layout.kinds):
        if kind == POSE:
            parts.append(se3.log_se3(se3.inverse(reference[key]) @ values[key]))
        else:
            parts.append(values[key] - reference[key])
    return np.concatenate(parts)


class NoisyBlockSet(BlockSet, Protocol):
    """A block set whose residual covariance is a sum of noise groups of known shape."""

    def group_covariances(self, values: Values) -> dict[str, np.ndarray]:
        """Each noise group's share (N, d, d) of the residual covariance."""

    def with_noise_scales(self, scales: dict[str, float]) -> "NoisyBlockSet":
        """The same blocks with each group's variance multiplied by ``scales[group]`` (default 1)."""


NOISE_ROUNDS = 10
"""Cap on the estimate-the-noise, refit rounds."""
NOISE_SCALE_TOLERANCE = 0.1
"""The rounds stop when no variance changes by more than this (log) and the estimate moves by
less than 0.03 sigma: the fixed-point iteration converges linearly, and the estimate settles first."""
REDUNDANCY_PER_NOISE_GROUP = 10
"""Fewer redundant residual rows than this per unknown noise group: one common scale is
estimated instead (bench/handeye.py: with 5 poses, 4 separate groups gave a mean NEES of 9.7
and a worse estimate)."""
NOISE_SCALE_RANGE = (1e-6, 1e6)
"""Bounds of an estimated noise variance relative to its starting value: a group the data cannot
see (no redundancy along it) must not vanish, which would make the covariances singular."""


MAX_REJECTED_WHILE_ESTIMATING = 1.0 / 3.0
"""With the noise estimated, a gating pass that rejects more than this share of the measurements says that
the noise scale is too small, not that most measurements are gross errors: the scale is re-estimated from the
median residual of every measurement and the gating is run again."""
MAX_RESCUES = 4
"""Cap on those re-estimates (each at least doubles the variances: 4 reach 16 x and more)."""


@dataclass(frozen=True)
class GatingPass:
    """One gating pass that rejected too many measurements while the noise was estimated.

    Attributes
    ----------
    rejected : int
        Measurements it rejected, of ``count``.
    count : int
    scales : dict of str to float
        The variance scales of the estimated groups it ran under (relative to the block set given).
    factor : float
        The variance factor the median residual then gave (applied to every estimated group).
    """

    rejected: int
    count: int
    scales: dict[str, float]
    factor: float


def _rejects_too_many(robust: RobustFit) -> bool:
    return int(np.sum(~robust.inliers)) > MAX_REJECTED_WHILE_ESTIMATING * len(robust.inliers)


def median_variance_factor(robust: RobustFit, residual_size: int) -> float:
    """The variance factor of the median of every measurement's squared Mahalanobis residual.

    Half of the measurements are good at least (else no estimate is possible): the median of
    their chi-square (``residual_size`` dof) over its median under the noise model scales the
    variances so that the median good measurement sits at the middle of its distribution. At
    least 2 (the pass rejected too many: the scale was too small) so that the rescue ends.
    """
    factor = float(np.median(robust.mahalanobis2)) / chi2_quantile(0.5, residual_size)
    return max(2.0, factor) if np.isfinite(factor) else 2.0


def _bounded(total: dict[str, float], bounds: dict[str, float]) -> dict[str, float]:
    """The scales within :data:`NOISE_SCALE_RANGE` and each group's upper bound."""
    return {g: float(np.clip(s, NOISE_SCALE_RANGE[0], min(NOISE_SCALE_RANGE[1], bounds.get(g, np.inf))))
            for g, s in total.items()}


def _rescued(start: NoisyBlockSet, robust: RobustFit, total: dict[str, float], guess: Values, priors,
             alpha: float, rescues: list[GatingPass],
             bounds: dict[str, float]) -> tuple[NoisyBlockSet, RobustFit, dict[str, float]]:
    """Re-estimate the scales robustly and gate again while a pass rejects too many (at most :data:`MAX_RESCUES`)."""
    blocks = start.with_noise_scales(total)
    while _rejects_too_many(robust) and len(rescues) < MAX_RESCUES:
        factor = median_variance_factor(robust, start.residual_size)
        rescues.append(GatingPass(int(np.sum(~robust.inliers)), len(robust.inliers), dict(total), factor))
        total = _bounded({g: s * factor for g, s in total.items()}, bounds)
        blocks = start.with_noise_scales(total)
        robust = robust_solve(blocks, guess, priors, alpha=alpha)
    return blocks, robust, total


@dataclass
class NoiseEstimate:
    """The block set with the estimated noise, its robust fit, and the variance scales found.

    Attributes
    ----------
    blocks : NoisyBlockSet
        With every estimated group's variance scaled by ``scales``.
    robust : RobustFit
    scales : dict of str to float
        Variance multipliers of the estimated groups, relative to the block set given.
    rounds : int
    common_scale : bool
        True when the data were too few to tell the groups apart (one common scale).
    rescues : list of GatingPass
        The gating passes that rejected more than :data:`MAX_REJECTED_WHILE_ESTIMATING` of the
        measurements, each followed by a robust re-estimate of the scale (empty when none did).
    """

    blocks: NoisyBlockSet
    robust: RobustFit
    scales: dict[str, float]
    rounds: int
    common_scale: bool
    rescues: list[GatingPass] = field(default_factory=list)


def _partition(estimated: list[str], ladder: list[list[tuple[str, ...]]] | None, redundancy: float):
    """The finest partition of the estimated groups whose parts each get enough redundancy."""
    ladder = ladder or [[(group,) for group in estimated]]
    for partition in ladder:
        if redundancy >= REDUNDANCY_PER_NOISE_GROUP * len(partition):
            return partition
    return [tuple(estimated)]


def robust_solve_estimating_noise(blocks: NoisyBlockSet, estimated: list[str], guess: Values,
                                  priors: list[Prior] = (), *, alpha: float = DEFAULT_ALPHA,
                                  ladder: list[list[tuple[str, ...]]] | None = None,
                                  scale_bounds: dict[str, float] | None = None) -> NoiseEstimate:
    """:func:`robust_solve` alternated with :func:`estimate_noise_scales` of the groups ``estimated``.

    The one outer noise loop of every estimator: fit, update the scales of the unknown groups
    (Foerstner), refit from the last estimate, until the scales and the estimate settle.

    Parameters
    ----------
    blocks : NoisyBlockSet
        Its noise groups at their starting scale (the shape of each group is kept).
    estimated : list of str
        The groups whose scale is unknown; empty for one plain robust fit.
    guess, priors, alpha
        As :func:`robust_solve`.
    ladder : list of partitions, optional
        Ways to tie the estimated groups together, finest first: each partition is a list of
        tuples of groups that share one scale. Each round uses the finest one whose parts each
        have :data:`REDUNDANCY_PER_NOISE_GROUP` redundant rows, else one common scale. Default:
        every group on its own, then one common scale.
    scale_bounds : dict of str to float, optional
        Upper bounds of some groups' variance scales (relative to ``blocks``): what other evidence allows
        (a board pose's covariance no larger than its image's corner residuals allow). A group at its bound
        leaves the rest of the misfit to the others. A bound acts on the scales the loop settles on, not
        on its way there: the loop runs free first, and again under the bounds (from the free fit) only
        when a settled scale exceeds its bound (an early round's scale can be far above the final one; capped
        there, the gating of that round can throw away the poses that would have brought it down).

    Returns
    -------
    NoiseEstimate
    """
    free = _noise_loop(blocks, estimated, guess, priors, alpha, ladder, {})
    bounds = scale_bounds or {}
    if not any(free.scales.get(group, 0.0) > bound for group, bound in bounds.items()):
        return free
    return _noise_loop(blocks, estimated, free.robust.fit.values, priors, alpha, ladder, bounds)


def _noise_loop(blocks: NoisyBlockSet, estimated: list[str], guess: Values, priors, alpha: float,
                ladder, bounds: dict[str, float]) -> NoiseEstimate:
    """The loop of :func:`robust_solve_estimating_noise` with the scales kept within ``bounds``."""
    robust = robust_solve(blocks, guess, priors, alpha=alpha)
    start, total = blocks, dict.fromkeys(estimated, 1.0)
    rounds, common, rescues = 0, False, []
    layout = layout_of(blocks)
    if estimated:
        blocks, robust, total = _rescued(start, robust, total, guess, priors, alpha, rescues, bounds)
    for rounds in range(1, NOISE_ROUNDS + 1 if estimated else 1):
        groups = blocks.group_covariances(robust.fit.values)
        partition = _partition(estimated, ladder, robust.fit.redundancy)
        common = len(partition) == 1 and len(estimated) > 1
        shares = {"+".join(part): sum(groups[g] for g in part) for part in partition}
        joint = estimate_noise_scales(blocks, robust, shares, dict.fromkeys(shares, 1.0))
        scales = {g: joint["+".join(part)] for part in partition for g in part}
        total = _bounded({g: total[g] * scales[g] for g in total}, bounds)
        blocks = start.with_noise_scales(total)
        previous = robust.fit.values
        robust = robust_solve(blocks, previous, priors, alpha=alpha, warm_start=previous,
                              warm_inliers=robust.inliers)
        if _rejects_too_many(robust):
            blocks, robust, total = _rescued(start, robust, total, previous, priors, alpha, rescues, bounds)
        step = difference(robust.fit.values, previous, layout)
        moved2 = float(step @ pinv_solve(robust.fit.full_covariance, step))
        if max(abs(np.log(s)) for s in scales.values()) < NOISE_SCALE_TOLERANCE and moved2 < 1e-3:
            break
    return NoiseEstimate(blocks, robust, total, rounds, common, rescues)


def normal_equations(blocks: BlockSet, values: Values, weights: np.ndarray,
                     priors: list[Prior] = ()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(data information, prior information, gradient)`` (P, P), (P, P), (P,) of the cost at ``values``.

    The gradient is of half the cost, ``sum_i J_i^T W_i r_i + sum_p J_p^T Lambda_p e_p``.
    """
    layout = layout_of(blocks)
    priors = _priors_on(layout, priors)
    _, _, residuals, errors = _evaluate(blocks, values, weights, priors)
    return _system(blocks, layout, values, residuals, errors, weights, priors)


def sandwich_covariance(blocks, robust: RobustFit) -> np.ndarray:
    """The covariance (P, P) of the estimate that holds whatever the weights: ``C (sum_i J_i^T W_i e_i e_i^T W_i J_i
    + Lambda_prior) C``, ``e_i = (I - J_i C J_i^T W_i)^-1 r_i`` (each residual freed of its own pull, HC3).

    ``C`` is the model covariance of ``robust.fit``; the sums run over its inliers. With the noise shape
    wrong (groups tied to a common scale) it stays honest where ``C`` does not.
    """
    kept = np.flatnonzero(robust.inliers)
    fit = robust.fit
    residuals = robust.residuals[kept]
    weights = np.linalg.inv(robust.covariances[kept])
    jacobians = blocks.subset(kept).jacobians(fit.values, residuals)
    covariance = fit.full_covariance
    leverage = jacobians @ covariance @ np.swapaxes(jacobians, 1, 2) @ weights  # H_ii = J_i C J_i^T W_i
    # pinv: along a direction a measurement fixes alone (leverage 1) its residual says nothing of the noise
    freed = np.einsum("nij,nj->ni", np.linalg.pinv(np.eye(residuals.shape[1]) - leverage, rcond=1e-6), residuals)
    scores = np.einsum("npi,nij,nj->np", np.swapaxes(jacobians, 1, 2), weights, freed)
    meat = scores.T @ scores + fit.prior_information
    return covariance @ meat @ covariance



def student_t_factor(dof: float) -> float:
    """``f / (f - 2)``: the covariance factor that carries a variance factor estimated with ``f`` degrees of freedom.

    With ``s^2 ~ sigma^2 chi2_f / f`` the estimate's error over the covariance ``s^2 C`` is a multivariate
    Student-t of ``f`` dof, whose covariance is ``f / (f - 2)`` times ``s^2 C``. Below 3 dof (variance
    infinite at 2) the factor of 3 dof, 3.
    """
    return float(max(dof, 3.0) / (max(dof, 3.0) - 2.0))


def covering_covariance(model: np.ndarray, sandwich: np.ndarray, count: int) -> np.ndarray:
    """The model covariance (n, n), widened in each direction where the sandwich covariance is larger.

    In the frame whitened by ``model`` (``L`` its Cholesky factor) the sandwich has eigenvalues ``w``;
    from ``count`` independent measurements it is a noisy estimate (about ``count`` dof), shrunk toward
    the model with ``n`` pseudo-measurements, ``(count w + n) / (count + n)``, and never below 1:
    ``C = L V diag(max(1, w_shrunk)) V^T L^T``. A spectral function: independent of the eigen-solver's order
    and signs. A model covariance that is not positive definite (undetermined directions) is returned as it is.
    """
    size = len(model)
    try:
        lower = np.linalg.cholesky(model)
    except np.linalg.LinAlgError:  # a direction nothing determines (pseudo-inverse): no frame to widen in
        return model
    inverse = np.linalg.inv(lower)
    values, vectors = np.linalg.eigh(inverse @ sandwich @ inverse.T)
    shrunk = np.maximum(1.0, (count * values + size) / (count + size))
    covering = lower @ (vectors * shrunk) @ vectors.T @ lower.T
    return 0.5 * (covering + covering.T)
