"""Block definition of step 1: the holes seen by the camera, registered onto the offsets.

Model: for each measurement ``i``

    r_i(eMc) = inverse(eMc) @ p_i - h_i,    p_i = e_t + Delta_i   (end-effector frame)
                                           h_i = cMo_i @ o_h      (camera frame)

and the unknown is perturbed on the right, ``eMc = eMc_k @ exp(xi)`` with ``xi = [v, w]``
in the camera frame. Then ``cMe = exp(-xi) @ cMe_k`` and, with ``q_i = cMe_k @ p_i``, the
3x6 Jacobian block is ``J_i = [-I, [q_i]x]`` (for a perturbation ``cMe @ exp(nu)`` of the
inverse pose the same block reads ``[cRe, -cRe [p_i]x]``). The covariance of ``r_i`` is
:func:`camtip.noise.hole_covariances`. The solver is :mod:`camtip.estimation.solver`.
"""

from __future__ import annotations

import numpy as np

from .. import se3
from .solver import Fit, Prior, gauss_newton


_MINUS_EYE3 = -np.eye(3)


def point_jacobians(points_c: np.ndarray) -> np.ndarray:
    """Jacobians (N, 3, 6) of ``inverse(eMc @ exp(xi)) @ p_i`` at ``xi = 0``, given ``q_i = cMe @ p_i``."""
    jacobians = np.empty((len(points_c), 3, 6))
    jacobians[:, :, :3] = _MINUS_EYE3
    jacobians[:, :, 3:] = se3.skew(points_c)
    return jacobians


class HoleInCamera:
    """The measurements of :mod:`camtip.estimation.points` as residual blocks of the solver.

    Parameters
    ----------
    points_e : ndarray, shape (N, 3)
        ``p_i = e_t + Delta_i``, end-effector frame, m.
    holes_c : ndarray, shape (N, 3)
        ``h_i = cMo_i @ o_h``, camera frame, m.
    covariances : ndarray, shape (N, 3, 3)
        Covariance of each residual, camera frame, m^2.
    """

    residual_size = 3
    minimal_subset = 3
    subset_iterations = 3
    state_dependent_noise = False

    def __init__(self, points_e: np.ndarray, holes_c: np.ndarray, covariances: np.ndarray):
        self.points_e, self.holes_c, self._covariances = points_e, holes_c, covariances

    def __len__(self) -> int:
        return len(self.points_e)

    def subset(self, indices: np.ndarray) -> "HoleInCamera":
        return HoleInCamera(self.points_e[indices], self.holes_c[indices], self._covariances[indices])

    def start(self, eMc: np.ndarray) -> list[np.ndarray]:
        return [eMc]

    def closed_form_starts(self) -> list[list[np.ndarray]]:
        """None: a closed-form registration is arbitrary where the offsets coincide; the prior decides."""
        return []

    def residuals(self, poses: list[np.ndarray]) -> np.ndarray:
        """``inverse(eMc) @ p_i - h_i`` (N, 3), camera frame, m."""
        return se3.transform_points(se3.inverse(poses[0]), self.points_e) - self.holes_c

    def jacobians(self, poses: list[np.ndarray], residuals: np.ndarray) -> np.ndarray:
        return point_jacobians(residuals + self.holes_c)

    def covariances(self, poses: list[np.ndarray]) -> np.ndarray:
        return self._covariances


def fit_camera(points_e: np.ndarray, holes_c: np.ndarray, weights: np.ndarray, eMc_start: np.ndarray, *,
               prior: Prior | None = None, max_iterations: int = 100, step_tolerance: float = 1e-10) -> Fit:
    """Weighted, damped Gauss-Newton fit of ``eMc`` to the holes (no gross-error test).

    Parameters
    ----------
    points_e, holes_c : ndarray, shape (N, 3)
        As :class:`HoleInCamera`.
    weights : ndarray, shape (N, 3, 3)
        Inverse covariance of each residual, camera frame, 1/m^2.
    eMc_start : ndarray, shape (4, 4)
    prior : Prior, optional

    Returns
    -------
    camtip.estimation.solver.Fit
    """
    model = HoleInCamera(points_e, holes_c, np.zeros((len(points_e), 3, 3)))
    return gauss_newton(model, np.asarray(weights), [eMc_start], prior,
                        max_iterations=max_iterations, step_tolerance=step_tolerance)
