"""Per-measurement noise covariance of the hole in the camera frame: pure math.

The measured hole is ``h_i = cMo_i @ o_h``. Its error, in the camera frame, gathers
(1) the localisation translation noise along the camera axes, (2) the localisation
rotation noise times the lever arm ``a_i = cRo_i @ o_h`` (a rotation ``dtheta`` moves
the hole by ``dtheta x a_i``), and (3) the slider resolution: the offset is rounded to
the step, a uniform error of variance ``step**2 / 12`` per axis of the end-effector
frame, isotropic so the same in the camera frame.
"""

from __future__ import annotations

import numpy as np

from .model import LocalizationNoise


def slider_variance(step_m: float) -> float:
    """Variance (m^2) per axis of a value rounded to ``step_m``: uniform over one step.

    A step of 0 (values known exactly) gives 0.
    """
    return step_m**2 / 12.0


def localization_covariances(cMo: np.ndarray, hole_in_part: np.ndarray, noise: LocalizationNoise) -> np.ndarray:
    """Covariance of each measured hole ``cMo_i @ o_h``, camera frame: terms (1) and (2), no slider.

    What the camera alone contributes: the hole's share of the residual covariance
    :func:`hole_covariances` (the tooltip estimate and the miss predictions add the slider
    term where it belongs).

    Parameters
    ----------
    cMo : ndarray, shape (N, 4, 4)
        Part poses in the camera frame.
    hole_in_part : ndarray, shape (3,)
        ``o_h``, m.
    noise : LocalizationNoise
        1-sigma translation per camera axis (m) and rotation (rad) of ``cMo``.

    Returns
    -------
    ndarray, shape (N, 3, 3)
        m^2.
    """
    lever = np.einsum("nij,j->ni", cMo[:, :3, :3], hole_in_part)
    # [a]x [a]x^T = |a|^2 I - a a^T
    lever_term = np.einsum("ni,ni->n", lever, lever)[:, None, None] * np.eye(3) - lever[:, :, None] * lever[:, None, :]
    translation = np.diag(np.asarray(noise.translation_m, dtype=float) ** 2)
    return translation + noise.rotation_rad**2 * lever_term


def hole_covariances(
    cMo: np.ndarray,
    hole_in_part: np.ndarray,
    noise: LocalizationNoise,
    offset_resolution_m: float,
) -> np.ndarray:
    """Covariance of each residual ``cMe @ (e_t + Delta_i) - cMo_i @ o_h``, camera frame.

    :func:`localization_covariances` (its parameters ``cMo``, ``hole_in_part`` and ``noise``,
    the same shape (N, 3, 3) and unit m^2) plus the slider term ``step^2/12 I``.

    Parameters
    ----------
    offset_resolution_m : float
        Slider step, m (0: exact offsets, no slider term).
    """
    return localization_covariances(cMo, hole_in_part, noise) + slider_variance(offset_resolution_m) * np.eye(3)


def isotropic_covariances(count: int, sigma_m: float) -> np.ndarray:
    """``count`` copies of ``sigma_m**2 * I`` (N, 3, 3)."""
    return np.broadcast_to(sigma_m**2 * np.eye(3), (count, 3, 3)).copy()
