"""The information of measurements on the unknowns: the one formula of every planner's design. Pure math."""

from __future__ import annotations

import numpy as np


def fisher_information(jacobians: np.ndarray, weights: np.ndarray, *, each: bool = False) -> np.ndarray:
    """The information ``sum_i J_i^T W_i J_i`` of independent measurements on the unknowns' perturbations.

    Parameters
    ----------
    jacobians : ndarray, shape (N, r, P)
        ``J_i``: the residual's Jacobian w.r.t. the ``P`` perturbations (the planner's frames and units).
    weights : ndarray, shape (..., N, r, r) or (r, r)
        ``W_i``: the inverse of the residual covariance (or its expectation over what is not
        yet known); one (r, r) for every measurement; leading axes (draws of the unknown
        geometry, say) are kept.
    each : bool
        Return each measurement's ``J_i^T W_i J_i`` instead of the sum (the candidates of a design).

    Returns
    -------
    ndarray, shape (..., P, P), or (..., N, P, P) with ``each``
    """
    weight_axes = "jk" if np.ndim(weights) == 2 else "...njk"
    return np.einsum(f"nji,{weight_axes},nkl->...{'n' if each else ''}il", jacobians, weights, jacobians)


def with_prior(information: np.ndarray, prior_information: np.ndarray) -> np.ndarray:
    """A copy of ``information`` (..., P, P) with the prior's (p, p) added on the first ``p`` perturbations.

    The prior is the camera's mounting tolerance, on ``xi`` (the first 6); nothing is known
    beforehand of the rest (the part or the board).
    """
    total = np.array(information, dtype=float)
    size = len(prior_information)
    total[..., :size, :size] += prior_information
    return total
