"""Block set of step 1: the holes seen by the camera, registered onto the offsets.

Model: for each measurement ``i``

    r_i(eMc, o_h, e_t) = inverse(eMc) @ p_i - cMo_i @ o_h,    p_i = e_t + Delta_i   (end-effector frame)

and the camera is perturbed on the right, ``eMc = eMc_k @ exp(xi)`` with ``xi = [v, w]``
in the camera frame. Then ``cMe = exp(-xi) @ cMe_k`` and, with ``q_i = cMe_k @ p_i``, the
3x6 Jacobian block is ``J_i = [-I, [q_i]x]`` (for a perturbation ``cMe @ exp(nu)`` of the
inverse pose the same block reads ``[cRe, -cRe [p_i]x]``). When the setup states drawing
tolerances, the hole ``o_h`` (part frame) and the tooltip ``e_t`` (end-effector frame) are
unknowns too: ``d r_i / d o_h = -cRo_i``, ``d r_i / d e_t = cRe``. The covariance of ``r_i``
is :func:`camtip.noise.hole_covariances` (or one isotropic group whose scale is estimated).
The solver is :mod:`camtip.estimation.solver`.
"""

from __future__ import annotations

import numpy as np

from .. import se3
from .unknowns import CAMERA, HOLE, SetupPoints, kinds_of

class HoleInCamera:
    """The measurements of step 1 as residual blocks of the solver.

    Parameters
    ----------
    points : SetupPoints
        ``e_t + Delta_i`` and ``o_h``, and which of them are unknowns.
    cMo : ndarray, shape (N, 4, 4)
        Part poses in the camera frame.
    noise_groups : dict of str to ndarray, shape (N, 3, 3)
        The residual covariance as a sum of named groups, camera frame, m^2 (e.g. the
        localisation model, or one isotropic group whose scale is estimated).
    """

    residual_size = 3
    minimal_subset = 3
    subset_iterations = 3
    state_dependent_noise = False

    def __init__(self, points: SetupPoints, cMo: np.ndarray, noise_groups: dict[str, np.ndarray]):
        self.points, self.cMo, self.noise_groups = points, cMo, noise_groups
        self.keys = (CAMERA, *points.free)
        self.kinds = kinds_of(self.keys)
        self._covariances = sum(noise_groups.values())
        # with the hole a constant, h_i is computed once (every residual and Jacobian needs it)
        self._fixed_holes_c = None if HOLE in points.free else se3.transform_points(cMo, points.hole_in_part)

    def __len__(self) -> int:
        return len(self.cMo)

    def subset(self, indices: np.ndarray) -> "HoleInCamera":
        return HoleInCamera(self.points.subset(indices), self.cMo[indices],
                            {name: group[indices] for name, group in self.noise_groups.items()})

    def start(self, guess):
        return {**self.points.nominal(), **guess}

    def closed_form_starts(self) -> list:
        """None: a closed-form registration is arbitrary where the offsets coincide; the prior decides."""
        return []

    def holes_c(self, values) -> np.ndarray:
        """``h_i = cMo_i @ o_h`` (N, 3), camera frame, m."""
        if self._fixed_holes_c is not None:
            return self._fixed_holes_c
        return se3.transform_points(self.cMo, self.points.hole(values))

    def residuals(self, values) -> np.ndarray:
        """``inverse(eMc) @ p_i - h_i`` (N, 3), camera frame, m."""
        return se3.transform_points(se3.inverse(values[CAMERA]), self.points.points(values)) - self.holes_c(values)

    def jacobians(self, values, residuals: np.ndarray) -> np.ndarray:
        camera = se3.inverse_point_jacobian(residuals + self.holes_c(values))
        if not self.points.free:
            return camera
        cRe = values[CAMERA][:3, :3].T
        return np.concatenate([camera, *self.points.columns(cRe[None], self.cMo[:, :3, :3])], axis=2)

    def covariances(self, values) -> np.ndarray:
        return self._covariances

    def group_covariances(self, values) -> dict[str, np.ndarray]:
        return self.noise_groups

    def with_noise_scales(self, scales: dict[str, float]) -> "HoleInCamera":
        groups = {name: scales.get(name, 1.0) * group for name, group in self.noise_groups.items()}
        return HoleInCamera(self.points, self.cMo, groups)
