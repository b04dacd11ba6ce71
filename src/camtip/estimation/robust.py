"""Gross-error rejection around :func:`camtip.estimation.camera.fit_camera`.

1. A start that one bad measurement cannot drag: MSAC over fits on small random subsets
   (each with the prior), plus the fit on all measurements; each hypothesis is scored by
   the sum of the capped Mahalanobis residuals of every measurement.
2. A statistical test per measurement, iterated to a fixed point: the leave-one-out
   residual ``d2_i = r_i^T S_i^-1 r_i`` with ``S_i = Sigma_i -+ J_i C J_i^T`` (minus for a
   measurement in the fit, plus for one left out: for a linear model both are the exact
   leave-one-out statistic) against the chi-square quantile at ``1 - alpha``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import se3
from .camera import CameraFit, Prior, fit_camera, point_jacobians
from .stats import chi2_quantile

DEFAULT_ALPHA = 0.005
"""False-alarm probability per good measurement of the outlier test.

Chosen on bench/accuracy.py's seeded cell: at 0.01 about one clean dataset of 12 in nine
lost a good measurement (precision 0.965 with 2 gross errors); at 0.001 more of the
smaller gross errors (2 cm) went unnoticed.
"""


@dataclass
class RobustFit:
    """The fit on the measurements kept, and the test of every measurement.

    Attributes
    ----------
    fit : CameraFit
        Fit on the inliers; its ``residuals`` cover the inliers only.
    inliers : ndarray of bool, shape (N,)
    residuals : ndarray, shape (N, 3)
        ``inverse(eMc) @ p_i - h_i`` for every measurement, camera frame, m.
    mahalanobis2 : ndarray, shape (N,)
        Leave-one-out squared Mahalanobis residual of every measurement.
    threshold : float
        The chi-square quantile (3 dof) it was compared with.
    rounds : int
        Test-and-refit rounds until the inlier set stopped changing.
    """

    fit: CameraFit
    inliers: np.ndarray
    residuals: np.ndarray
    mahalanobis2: np.ndarray
    threshold: float
    rounds: int


def leave_one_out_mahalanobis2(
    fit_eMc: np.ndarray,
    covariance_xi: np.ndarray,
    points_e: np.ndarray,
    holes_c: np.ndarray,
    covariances: np.ndarray,
    in_fit: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Residuals (N, 3) and their leave-one-out squared Mahalanobis norms (N,)."""
    points_c = se3.transform_points(se3.inverse(fit_eMc), points_e)
    residuals = points_c - holes_c
    jacobians = point_jacobians(points_c)
    spread = (jacobians @ covariance_xi) @ np.swapaxes(jacobians, 1, 2)
    sign = np.where(in_fit, -1.0, 1.0)[:, None, None]
    innovation = covariances + sign * spread
    return residuals, _symmetric_quadratic_inverse(innovation, residuals)


_WELL_CONDITIONED = 1e-4
"""``det(S) / trace(S)^3`` above this (with S positive definite) bounds the condition number
of S by 1e4: the closed-form inverse is then exact to ~1e-12 and ``pinv`` would drop nothing."""


def _symmetric_quadratic_inverse(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``r_i^T pinv(S_i) r_i`` (N,) for symmetric 3x3 ``S_i``, in closed form where it is safe.

    A measurement that alone fixes a direction has a (near) singular S_i: that direction
    carries no test, and ``pinv`` (``rcond=1e-9``) drops it; such rows, and any row that
    is not clearly positive definite, take the batched ``pinv``.
    """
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


def _weight_components(weights: np.ndarray) -> tuple[np.ndarray, ...]:
    """The six distinct entries (N,) each of symmetric weights (N, 3, 3), contiguous."""
    return tuple(np.ascontiguousarray(weights[:, i, j]) for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)))


def _mahalanobis2(residuals: np.ndarray, components: tuple[np.ndarray, ...]) -> np.ndarray:
    """``r_i^T W_i r_i`` (N,) from :func:`_weight_components`: elementwise, no batched products."""
    r0, r1, r2 = (np.ascontiguousarray(column) for column in residuals.T)
    w00, w11, w22, w01, w02, w12 = components
    return w00 * r0 * r0 + w11 * r1 * r1 + w22 * r2 * r2 + 2.0 * (w01 * r0 * r1 + w02 * r0 * r2 + w12 * r1 * r2)


def _capped_score(eMc, points_e, holes_c, components, threshold) -> float:
    residuals = se3.transform_points(se3.inverse(eMc), points_e) - holes_c
    return float(np.minimum(_mahalanobis2(residuals, components), threshold).sum())


def _subsets(count: int, size: int, number: int, rng: np.random.Generator) -> list[np.ndarray]:
    if math.comb(count, size) <= number:
        from itertools import combinations
        return [np.array(c) for c in combinations(range(count), size)]
    return [rng.choice(count, size=size, replace=False) for _ in range(number)]


def robust_fit_camera(
    points_e: np.ndarray,
    holes_c: np.ndarray,
    covariances: np.ndarray,
    eMc_start: np.ndarray,
    *,
    prior: Prior | None,
    alpha: float = DEFAULT_ALPHA,
    subset_size: int = 3,
    hypotheses: int = 24,
    max_rounds: int = 20,
    seed: int = 0,
) -> RobustFit:
    """Fit the camera pose and reject the measurements that the noise model cannot explain.

    Parameters
    ----------
    points_e : ndarray, shape (N, 3)
        ``e_t + Delta_i``, end-effector frame, m.
    holes_c : ndarray, shape (N, 3)
        ``cMo_i @ o_h``, camera frame, m.
    covariances : ndarray, shape (N, 3, 3)
        Residual covariance of each measurement, camera frame, m^2.
    eMc_start : ndarray, shape (4, 4)
    prior : Prior or None
    alpha : float
        Probability that the test rejects a good measurement.
    subset_size, hypotheses : int
        Size and number of the random subsets of the MSAC start.
    max_rounds : int
        Cap on test-and-refit rounds.
    seed : int
        The subsets are drawn from this seed: the same input gives the same answer.

    Returns
    -------
    RobustFit
    """
    count = len(points_e)
    weights = np.linalg.inv(covariances)
    components = _weight_components(weights)
    threshold = chi2_quantile(1.0 - alpha, 3)
    best = fit_camera(points_e, holes_c, weights, eMc_start, prior=prior)
    if count > subset_size + 1:
        best_score = _capped_score(best.eMc, points_e, holes_c, components, threshold)
        rng = np.random.default_rng(seed)
        for subset in _subsets(count, subset_size, hypotheses, rng):
            trial = fit_camera(points_e[subset], holes_c[subset], weights[subset], eMc_start,
                               prior=prior, max_iterations=3)
            score = _capped_score(trial.eMc, points_e, holes_c, components, threshold)
            if score < best_score:
                best, best_score = trial, score
    inliers = np.ones(count, dtype=bool)
    fit, rounds = best, 0
    if count > 1:
        residuals = se3.transform_points(se3.inverse(best.eMc), points_e) - holes_c
        inliers = _mahalanobis2(residuals, components) < threshold
        if not inliers.any():
            inliers[:] = True
    seen: list[bytes] = []
    for rounds in range(1, max_rounds + 1):
        fit = fit_camera(points_e[inliers], holes_c[inliers], weights[inliers], fit.eMc, prior=prior)
        residuals, d2 = leave_one_out_mahalanobis2(
            fit.eMc, fit.covariance, points_e, holes_c, covariances, inliers)
        new_inliers = d2 < threshold
        if not new_inliers.any() or np.array_equal(new_inliers, inliers):
            break
        key = new_inliers.tobytes()
        if key in seen:  # a cycle between two sets: stop at the current one
            break
        seen.append(inliers.tobytes())
        inliers = new_inliers
    return RobustFit(fit, inliers, residuals, d2, threshold, rounds)
