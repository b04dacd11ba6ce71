"""The miss at the tooltip: predicted offset against recorded offset, and its covariance.

Pure math on numpy arrays. For a line of the widget taken after calibration (or left out of
it), the hole measured in the camera frame ``h = cMo @ o_h`` and the calibration's camera
pose ``eMc`` predict the offset that aligns the nominal tooltip ``e_t`` with the hole:

    predicted = eMc @ h - e_t                        (end-effector frame, m)
    miss      = predicted - recorded

With the truth ``eMc_true = eMc @ exp(xi)``, ``xi ~ N(0, C)`` (the calibration's
covariance, ``xi = [v, w]`` in the camera frame), the localisation error ``n`` of ``h``
(camera frame, covariance ``N``) and the rounding of the recorded offset to the slider step
``u`` (uniform, ``step^2 / 12`` per axis):

    miss ~= -J xi + eRc n + u,      J = d(eMc exp(xi) h)/dxi = eRc [I, -[h]x]

and the three terms are independent for a line the calibration did not use, so

    S = J C J^T + eRc N eRc^T + step^2/12 I.

``camtip.noise.hole_covariances`` already returns ``N + step^2/12 I`` (the residual
covariance of the calibration, whose slider term is isotropic and so the same in either
frame): callers pass it as ``noise_c`` and the slider is counted once. With an isotropic
sigma estimated by ``camtip solve`` (no localisation noise in the setup), ``sigma^2 I``
stands for the whole of ``N + step^2/12 I``, as it did in the calibration.

The test: ``d2 = miss^T S^-1 miss`` is chi-square with 3 degrees of freedom per line, and
the sum over K independent lines chi-square with 3K (the lines share the calibration
error ``xi``, so the sum is only approximately chi-square; its mean is exactly 3K).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import se3
from .stats import chi2_quantile, chi2_survival

DEFAULT_LEVEL = 0.99
"""Chi-square quantile above which a check (one line, or all lines together) fails."""


@dataclass
class ChiSquareVerdict:
    """Per-line and overall chi-square test of normalised misses.

    Attributes
    ----------
    statistics : ndarray, shape (K,)
        ``miss^T S^-1 miss`` per line (chi-square, 3 dof).
    p_values : ndarray, shape (K,)
        Probability of a statistic at least this large for a consistent calibration.
    line_threshold : float
        ``chi2_quantile(level, 3)``.
    consistent : ndarray of bool, shape (K,)
        ``statistics <= line_threshold``.
    total, total_threshold : float
        Sum of the statistics and ``chi2_quantile(level, 3K)``.
    total_p_value : float
    dof : int
        ``3K``.
    overall_consistent : bool
        ``total <= total_threshold``.
    level : float
    """

    statistics: np.ndarray
    p_values: np.ndarray
    line_threshold: float
    consistent: np.ndarray
    total: float
    total_threshold: float
    total_p_value: float
    dof: int
    overall_consistent: bool
    level: float


def predicted_offsets(eMc: np.ndarray, holes_c: np.ndarray, tooltip_nominal: np.ndarray) -> np.ndarray:
    """Offsets (K, 3) that bring the nominal tooltip onto each hole: ``eMc @ h_k - e_t``, m.

    Parameters
    ----------
    eMc : ndarray, shape (4, 4)
        Camera pose in the end-effector frame.
    holes_c : ndarray, shape (K, 3)
        ``cMo_k @ o_h``, camera frame, m.
    tooltip_nominal : ndarray, shape (3,)
        ``e_t``, end-effector frame, m.
    """
    return se3.transform_points(eMc, holes_c) - np.asarray(tooltip_nominal, dtype=float)


def offset_jacobians(eMc: np.ndarray, holes_c: np.ndarray) -> np.ndarray:
    """``d(eMc @ exp(xi) @ h_k) / dxi = eRc [I, -[h_k]x]`` at ``xi = 0``, shape (K, 3, 6)."""
    return se3.point_jacobian(eMc[:3, :3], holes_c)


def miss_covariances(eMc: np.ndarray, covariance_xi: np.ndarray, holes_c: np.ndarray,
                     noise_c: np.ndarray) -> np.ndarray:
    """Covariance (K, 3, 3) of each miss, end-effector frame, m^2.

    Parameters
    ----------
    eMc : ndarray, shape (4, 4)
    covariance_xi : ndarray, shape (6, 6)
        Of ``xi`` in ``eMc_true = eMc @ exp(xi)`` (camera frame, m and rad).
    holes_c : ndarray, shape (K, 3)
        Measured holes, camera frame, m.
    noise_c : ndarray, shape (K, 3, 3)
        Covariance of each measured hole *including* the slider term ``step^2/12 I``
        (:func:`camtip.noise.hole_covariances`), camera frame, m^2.
    """
    return se3.point_covariance(eMc, covariance_xi, holes_c, noise_c)


def normalised_squares(misses: np.ndarray, covariances: np.ndarray) -> np.ndarray:
    """``miss_k^T S_k^-1 miss_k`` (K,) for misses (K, 3) and covariances (K, 3, 3)."""
    return np.einsum("ni,ni->n", misses, np.linalg.solve(covariances, misses[..., None])[..., 0])


def chi_square_verdict(statistics: np.ndarray, level: float = DEFAULT_LEVEL) -> ChiSquareVerdict:
    """Test each statistic against chi-square(3) and their sum against chi-square(3K) at ``level``."""
    statistics = np.asarray(statistics, dtype=float)
    if not 0.0 < level < 1.0:
        raise ValueError(f"expected a level in (0, 1), got {level}")
    dof = 3 * len(statistics)
    line_threshold = chi2_quantile(level, 3)
    total = float(statistics.sum())
    total_threshold = chi2_quantile(level, dof) if dof else 0.0
    return ChiSquareVerdict(
        statistics=statistics,
        p_values=np.array([chi2_survival(float(s), 3) for s in statistics]),
        line_threshold=line_threshold,
        consistent=statistics <= line_threshold,
        total=total,
        total_threshold=total_threshold,
        total_p_value=chi2_survival(total, dof) if dof else 1.0,
        dof=dof,
        overall_consistent=bool(total <= total_threshold),
        level=level,
    )
