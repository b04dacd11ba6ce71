"""The methods camtip is measured against (bench/accuracy.py, bench/evaluation.py): pure math,
outside the package.

- :func:`plain_gauss_newton`: the original procedure: unweighted Gauss-Newton
  from the robot model's value, Moore-Penrose pseudo-inverse steps, no prior, no damping.
- :func:`kabsch_fit`: the closed-form rigid registration of the points ``p_i`` onto the
  holes ``h_i`` (Kabsch/Umeyama without scale), unweighted, no prior.
"""

from __future__ import annotations

import numpy as np

from camtip import se3


def plain_gauss_newton(points_e, holes_c, eMc_start, *, max_iterations: int = 50,
                      step_tolerance: float = 1e-10) -> np.ndarray:
    """Plain Gauss-Newton (unweighted, no prior); returns ``eMc`` (4, 4), possibly diverged."""
    eMc = np.asarray(eMc_start, dtype=float).copy()
    for _ in range(max_iterations):
        points_c = se3.transform_points(se3.inverse(eMc), points_e)
        jacobian = se3.inverse_point_jacobian(points_c).reshape(-1, 6)
        step = -np.linalg.pinv(jacobian) @ (points_c - holes_c).reshape(-1)
        if not np.all(np.isfinite(step)):
            break
        eMc = eMc @ se3.exp_se3(step)
        if np.linalg.norm(step) < step_tolerance:
            break
    return eMc


def kabsch_fit(points_e: np.ndarray, holes_c: np.ndarray) -> np.ndarray:
    """Closed-form ``eMc`` (4, 4) minimising ``sum |inverse(eMc) p_i - h_i|^2``."""
    mean_p, mean_h = points_e.mean(axis=0), holes_c.mean(axis=0)
    covariance = (holes_c - mean_h).T @ (points_e - mean_p)
    cRe = se3.nearest_rotation(covariance)  # maps the points (end effector) onto the holes (camera)
    cMe = se3.make_pose(cRe, mean_h - cRe @ mean_p)
    return se3.inverse(cMe)
