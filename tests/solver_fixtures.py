"""Step 1 fitted straight on points: ``inverse(eMc) @ p_i`` against holes ``h_i`` given in the camera frame.

The holes enter as part poses ``cMo_i = (I, h_i)`` with the hole at the part origin, so the
block set of :mod:`camtip.estimation.points` sees exactly ``h_i``.
"""

import numpy as np

from camtip import se3
from camtip.estimation.points import HoleInCamera
from camtip.estimation.solver import Prior, gauss_newton
from camtip.estimation.unknowns import CAMERA, SetupPoints


def points_blocks(points_e, holes_c, covariances=None) -> HoleInCamera:
    count = len(points_e)
    cMo = se3.make_pose(np.broadcast_to(np.eye(3), (count, 3, 3)), np.asarray(holes_c, dtype=float))
    covariances = np.broadcast_to(np.eye(3), (count, 3, 3)) if covariances is None else covariances
    return HoleInCamera(SetupPoints(points_e, np.zeros(3), np.zeros(3)), cMo, {"given": np.asarray(covariances)})


def fit_points(points_e, holes_c, weights, eMc_start, *, prior=None, **options):
    """Weighted Gauss-Newton of ``eMc`` alone (no gross-error test); ``prior`` a :class:`Prior` on it."""
    priors = [] if prior is None else [prior]
    return gauss_newton(points_blocks(points_e, holes_c), np.asarray(weights), {CAMERA: eMc_start}, priors, **options)


def camera_prior(setup) -> Prior:
    return Prior(CAMERA, setup.eMc_nominal, setup.prior_information)
