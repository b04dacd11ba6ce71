"""Step 1: the camera pose in the end-effector frame, by damped Gauss-Newton on SE(3).

Model: for each measurement ``i``

    r_i(eMc) = inverse(eMc) @ p_i - h_i,    p_i = e_t + Delta_i   (end-effector frame)
                                           h_i = cMo_i @ o_h      (camera frame)

and the unknown is perturbed on the right, ``eMc = eMc_k @ exp(xi)`` with ``xi = [v, w]``
in the camera frame (docs/conventions.md). Then ``cMe = exp(-xi) @ cMe_k`` and, with
``q_i = cMe_k @ p_i``, the 3x6 Jacobian block is ``J_i = [-I, [q_i]x]``. (The form
``[cRe, -cRe [p_i]x]`` is the same block for a perturbation ``cMe @ exp(nu)``.)

The prior is Gaussian on ``log(inverse(eMc_prior) @ eMc)`` with information ``Lambda``;
its Jacobian is the inverse right Jacobian of SE(3). The cost is

    sum_i r_i^T W_i r_i + e_p^T Lambda e_p

and each step solves the normal equations with a pseudo-inverse, damped
(Levenberg-Marquardt) whenever a full step would raise the cost.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .. import se3


@dataclass
class Prior:
    """Gaussian prior on the camera pose: ``eMc = eMc_mean @ exp(xi)``, ``xi ~ N(0, inv(information))``."""

    eMc_mean: np.ndarray
    information: np.ndarray

    @cached_property
    def cMe_mean(self) -> np.ndarray:
        """``inverse(eMc_mean)``, computed once: every prior residual needs it."""
        return se3.inverse(self.eMc_mean)


@dataclass
class CameraFit:
    """The result of :func:`fit_camera`.

    Attributes
    ----------
    eMc : ndarray, shape (4, 4)
        Camera pose in the end-effector frame.
    data_information, prior_information : ndarray, shape (6, 6)
        Information on ``xi`` (right perturbation of ``eMc``) from the measurements and from
        the prior, at the solution.
    residuals : ndarray, shape (N, 3)
        ``inverse(eMc) @ p_i - h_i``, camera frame, m.
    iterations : int
    converged : bool
        False when the iteration cap was reached.
    cost : float
    """

    eMc: np.ndarray
    data_information: np.ndarray
    prior_information: np.ndarray
    residuals: np.ndarray
    iterations: int
    converged: bool
    cost: float

    @property
    def information(self) -> np.ndarray:
        """Total information on ``xi`` (6x6)."""
        return self.data_information + self.prior_information

    @property
    def covariance(self) -> np.ndarray:
        """Covariance of ``xi`` (6x6, m and rad): the inverse of the total information."""
        return np.linalg.pinv(self.information, rcond=1e-15, hermitian=True)


def point_jacobians(points_c: np.ndarray) -> np.ndarray:
    """Jacobians (N, 3, 6) of ``inverse(eMc @ exp(xi)) @ p_i`` at ``xi = 0``, given ``q_i = cMe @ p_i``."""
    jacobians = np.empty((len(points_c), 3, 6))
    jacobians[:, :, :3] = -np.eye(3)
    jacobians[:, :, 3:] = se3.skew(points_c)
    return jacobians


def adjoint_twist(xi: np.ndarray) -> np.ndarray:
    """The 6x6 ``ad(xi)`` of a twist ``[v, w]``: ``[[w]x, [v]x; 0, [w]x]``."""
    ad = np.zeros((6, 6))
    ad[:3, :3] = ad[3:, 3:] = se3.skew(xi[3:])
    ad[:3, 3:] = se3.skew(xi[:3])
    return ad


def right_jacobian_inverse(xi: np.ndarray) -> np.ndarray:
    """``d log(exp(xi) @ exp(d)) / d d`` at ``d = 0``; series to 4th order (exact to |xi|^5 / 720)."""
    ad = adjoint_twist(xi)
    ad2 = ad @ ad
    return np.eye(6) + 0.5 * ad + ad2 / 12.0 - ad2 @ ad2 / 720.0


def _prior_error(eMc: np.ndarray, prior: Prior) -> np.ndarray:
    """Prior residual ``log(inverse(eMc_mean) @ eMc)`` (6,)."""
    return se3.log_se3(prior.cMe_mean @ eMc)


def _evaluate(eMc, points_e, holes_c, weights, prior):
    """Cost at ``eMc`` and what the normal equations reuse: ``(cost, points_c, residuals, prior error)``."""
    points_c = se3.transform_points(se3.inverse(eMc), points_e)
    residuals = points_c - holes_c
    cost = float(np.einsum("ni,ni->", residuals, (weights @ residuals[:, :, None])[:, :, 0]))
    error = None
    if prior is not None:
        error = _prior_error(eMc, prior)
        cost += float(error @ prior.information @ error)
    return cost, points_c, residuals, error


def _cost(eMc, points_e, holes_c, weights, prior) -> float:
    return _evaluate(eMc, points_e, holes_c, weights, prior)[0]


def _system(points_c, residuals, error, weights, prior):
    """Data information, prior information and gradient from an :func:`_evaluate`."""
    jacobians = point_jacobians(points_c)
    weighted = weights @ jacobians  # (N, 3, 6)
    # sum_i J_i^T W_i J_i as one (6 x 3N) @ (3N x 6) product
    data_information = jacobians.reshape(-1, 6).T @ weighted.reshape(-1, 6)
    data_information = 0.5 * (data_information + data_information.T)
    gradient = np.einsum("nij,ni->j", weighted, residuals)
    prior_information = np.zeros((6, 6))
    if prior is not None:
        prior_jacobian = right_jacobian_inverse(error)
        prior_information = prior_jacobian.T @ prior.information @ prior_jacobian
        gradient = gradient + prior_jacobian.T @ prior.information @ error
    return data_information, prior_information, gradient


def normal_equations(eMc, points_e, holes_c, weights, prior):
    """Gauss-Newton system at ``eMc``: data and prior information, gradient, residuals."""
    _, points_c, residuals, error = _evaluate(eMc, points_e, holes_c, weights, prior)
    return (*_system(points_c, residuals, error, weights, prior), residuals)


def _pinv_solve(matrix: np.ndarray, vector: np.ndarray, rcond: float = 1e-12) -> np.ndarray:
    """``pinv(matrix) @ vector`` for a symmetric ``matrix`` (6x6), by one eigendecomposition.

    The same as ``np.linalg.pinv(matrix, rcond, hermitian=True) @ vector`` (eigenvalues
    below ``rcond`` times the largest in magnitude are dropped) without its SVD wrapper.
    """
    values, vectors = np.linalg.eigh(matrix)
    magnitudes = np.abs(values)
    keep = magnitudes > rcond * magnitudes.max()
    inverse = np.divide(1.0, values, out=np.zeros_like(values), where=keep)
    return vectors @ (inverse * (vectors.T @ vector))


def fit_camera(
    points_e: np.ndarray,
    holes_c: np.ndarray,
    weights: np.ndarray,
    eMc_start: np.ndarray,
    *,
    prior: Prior | None = None,
    max_iterations: int = 100,
    step_tolerance: float = 1e-10,
) -> CameraFit:
    """Weighted, damped Gauss-Newton fit of the camera pose ``eMc``.

    Parameters
    ----------
    points_e : ndarray, shape (N, 3)
        ``p_i = e_t + Delta_i``, where the hole sat in the end-effector frame, m.
    holes_c : ndarray, shape (N, 3)
        ``h_i = cMo_i @ o_h``, the measured hole in the camera frame, m.
    weights : ndarray, shape (N, 3, 3)
        Inverse covariance of each residual, camera frame, 1/m^2.
    eMc_start : ndarray, shape (4, 4)
        Start point (the robot model's value).
    prior : Prior, optional
        Gaussian prior on ``eMc``; without it the data alone decide (pseudo-inverse steps
        leave undetermined directions at their start value).
    max_iterations : int
        Cap on Gauss-Newton iterations; ``converged`` is False when it is reached.
    step_tolerance : float
        Stop when the norm of the step ``xi`` (m and rad mixed) falls below it.

    Returns
    -------
    CameraFit
    """
    eMc = np.asarray(eMc_start, dtype=float).copy()
    state = _evaluate(eMc, points_e, holes_c, weights, prior)
    damping = 0.0
    converged = False
    iteration = 0
    for iteration in range(1, max_iterations + 1):
        cost, points_c, residuals, error = state
        data_info, prior_info, gradient = _system(points_c, residuals, error, weights, prior)
        hessian = data_info + prior_info
        while True:
            damped = hessian + damping * np.diag(np.diag(hessian)) if damping else hessian
            step = -_pinv_solve(damped, gradient)
            candidate = eMc @ se3.exp_se3(step)
            candidate_state = _evaluate(candidate, points_e, holes_c, weights, prior)
            if candidate_state[0] <= cost * (1 + 1e-12) + 1e-300 or np.linalg.norm(step) < step_tolerance:
                break
            damping = max(10.0 * damping, 1e-4)
            if damping > 1e12:
                break
        eMc, state = candidate, candidate_state
        damping *= 0.1
        if np.linalg.norm(step) < step_tolerance:
            converged = True
            break
    cost, points_c, residuals, error = state
    data_info, prior_info, _ = _system(points_c, residuals, error, weights, prior)
    return CameraFit(eMc, data_info, prior_info, residuals, iteration, converged, cost)
