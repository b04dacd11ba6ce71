"""Step 2: where the hole sat in the end-effector frame on average (the tooltip).

Two estimates of the same point, ``t = e_t + mean_i(Delta_i)`` averaged over every
measurement:

- the camera's: ``eMc @ mean(h_i)`` over the measurements kept by step 1, shifted by the
  difference between the mean offset of all measurements and of those kept (zero when
  none was dropped) so that both estimates refer to the same average;
- the offsets': ``e_t + mean(Delta_i)`` over all measurements (the offsets do not suffer
  from localisation errors), limited only by the slider resolution (exact when it is 0).

They are combined weighted by their inverse covariances; their disagreement, a
chi-square with 3 degrees of freedom, is the check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import se3
from ..noise import slider_variance


@dataclass
class TooltipEstimate:
    """The tooltip in the end-effector frame (m) and in the camera frame.

    Attributes
    ----------
    in_end_effector, covariance : ndarray, shapes (3,), (3, 3)
        The combined estimate and its covariance (m, m^2).
    from_camera, from_camera_covariance : ndarray
        The camera's ``eMc @ mean(h_i)``.
    from_offsets, from_offsets_covariance : ndarray
        ``e_t + mean(Delta_i)``.
    in_camera : ndarray, shape (3,)
        ``mean(h_i)`` over the measurements kept, camera frame.
    disagreement2 : float
        ``d^T (C1 + C2)^-1 d`` with ``d = from_camera - from_offsets``; chi-square, 3 dof.
    """

    in_end_effector: np.ndarray
    covariance: np.ndarray
    from_camera: np.ndarray
    from_camera_covariance: np.ndarray
    from_offsets: np.ndarray
    from_offsets_covariance: np.ndarray
    in_camera: np.ndarray
    disagreement2: float


def estimate_tooltip(
    eMc: np.ndarray,
    covariance_xi: np.ndarray,
    holes_c: np.ndarray,
    hole_covariances: np.ndarray,
    offsets: np.ndarray,
    inliers: np.ndarray,
    tooltip_nominal: np.ndarray,
    offset_resolution_m: float,
    *,
    tooltip_covariance: np.ndarray | None = None,
) -> TooltipEstimate:
    """Combine the two estimates of the average hole position in the end-effector frame.

    Parameters
    ----------
    eMc : ndarray, shape (4, 4)
        Camera pose in the end-effector frame (step 1).
    covariance_xi : ndarray, shape (6, 6)
        Its covariance (of ``xi`` in ``eMc @ exp(xi)``).
    holes_c : ndarray, shape (N, 3)
        ``cMo_i @ o_h``, camera frame, m.
    hole_covariances : ndarray, shape (N, 3, 3)
        Covariance of each ``h_i`` (localisation part), m^2.
    offsets : ndarray, shape (N, 3)
        ``Delta_i``, end-effector frame, m.
    inliers : ndarray of bool, shape (N,)
        The measurements step 1 kept.
    tooltip_nominal : ndarray, shape (3,)
        ``e_t``, m.
    offset_resolution_m : float
        Slider step, m; 0 for exact offsets.
    tooltip_covariance : ndarray, shape (3, 3), optional
        Covariance of ``tooltip_nominal`` when it was estimated (a drawing tolerance in the
        setup); it adds to the offsets' estimate (its correlation with the camera is neglected).

    Returns
    -------
    TooltipEstimate
    """
    kept = np.flatnonzero(inliers)
    in_camera = holes_c[kept].mean(axis=0)
    in_camera_cov = hole_covariances[kept].sum(axis=0) / len(kept) ** 2
    shift = offsets.mean(axis=0) - offsets[kept].mean(axis=0)
    from_camera = se3.transform_points(eMc, in_camera) + shift
    camera_cov = se3.point_covariance(eMc, covariance_xi, in_camera, in_camera_cov)
    from_offsets = np.asarray(tooltip_nominal, dtype=float) + offsets.mean(axis=0)
    offsets_cov = slider_variance(offset_resolution_m) / len(offsets) * np.eye(3)
    if tooltip_covariance is not None:
        offsets_cov = offsets_cov + tooltip_covariance
    # The inverse-covariance weighting in its gain form, exact also for exact offsets
    # (offsets_cov = 0 with a zero step: the combination is then the offsets' estimate).
    difference = from_camera - from_offsets
    total = camera_cov + offsets_cov
    gain = np.linalg.solve(total, offsets_cov).T  # offsets_cov @ inv(total), both symmetric
    combined = from_offsets + gain @ difference
    covariance = offsets_cov - gain @ offsets_cov
    covariance = 0.5 * (covariance + covariance.T)
    disagreement2 = float(difference @ np.linalg.solve(total, difference))
    return TooltipEstimate(combined, covariance, from_camera, camera_cov, from_offsets,
                           offsets_cov, in_camera, disagreement2)
