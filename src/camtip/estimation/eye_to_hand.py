"""Eye-to-hand: the camera fixed in the cell, the board on the end effector, as a block set.

Frames: ``b`` robot base, ``e`` end effector, ``c`` camera, ``o`` target (board). Data per
pose ``i``: ``bMe_i`` (robot) and ``cMo_i`` (board in the camera). Unknowns, under the keys
:data:`~camtip.estimation.unknowns.CAMERA_IN_BASE` ``bMc`` and
:data:`~camtip.estimation.unknowns.TARGET_ON_END_EFFECTOR` ``eMo``, perturbed on the right
(``bMc @ exp(xi)``, ``eMo @ exp(eta)``, ``[v, w]``). The board stays put on the flange:
``inverse(bMe_i) @ bMc @ cMo_i == eMo``. Residual (6, twist in the board frame):

    r_i = log(inverse(eMo) @ eMb_i @ bMc @ cMo_i),       eMb_i = inverse(bMe_i)

This is the pose pair of :mod:`camtip.estimation.fused` (:func:`~camtip.estimation.fused.residuals`,
role-neutral ``inverse(rMo) rMt_i tMc cMo_i``) with the chain ``rMt_i = eMb_i``, the camera on its tip
``tMc = bMc`` and the target in its root ``rMo = eMo``; its functions are reused with those data. Jacobians (``T_i`` the product inside the log, ``Jr^-1`` the inverse right Jacobian):

- ``bMc exp(xi)``: ``T_i -> T_i inverse(cMo_i) exp(xi) cMo_i = T_i exp(Ad(inverse(cMo_i)) xi)``,
  so ``d r / d xi = Jr^-1(r) Ad(inverse(cMo_i))``;
- ``eMo exp(eta)``: ``T_i -> exp(-eta) T_i``, so ``d r / d eta = -Jr^-1(-r)`` (the inverse left
  Jacobian).

Noise, first order at ``r = 0`` (where ``eMb_i bMc cMo_i = eMo``):

- robot ``bMe_true = bMe_i @ exp(d_e)``: the ``eMb_i`` used is ``exp(d_e) eMb_true``, so
  ``T_i = inverse(eMo) exp(d_e) eMo = exp(Ad(inverse(eMo)) d_e)``: ``r += Ad(inverse(eMo)) d_e``
  (the same for every pose: the board's lever arm on the flange);
- board ``cMo_i = cMo_true @ exp(d_o)``: ``r += d_o``.

The noise groups, their shapes and :meth:`EyeToHandModel.with_noise_scales` are those of
:class:`camtip.estimation.fused.FusedNoise` (robot translation and rotation, the board's
translation along each camera axis and its rotation, or one covariance per pose).

Closed form: with ``eMb_i`` for ``bMe_i`` the relation is the eye-in-hand AX = XB,
:func:`camtip.estimation.handeye.closed_form` of ``(eMb_i, cMo_i)`` gives ``bMc``.
"""

from __future__ import annotations

import numpy as np

from .. import se3
from .fused import NOISE_SOURCES, POSE_SIZE, FusedData, FusedNoise, jacobians, residuals, start_part_pose
from .solver import POSE, Values
from .unknowns import CAMERA_IN_BASE, TARGET_ON_END_EFFECTOR


def end_effector_chain(bMe: np.ndarray, cMo: np.ndarray) -> FusedData:
    """The eye-in-hand data form of eye-to-hand poses: ``eMb_i`` (N, 4, 4) in place of ``bMe_i``, ``cMo_i``."""
    return FusedData(se3.inverse(bMe), cMo)


def closed_form_camera(bMe: np.ndarray, cMo: np.ndarray) -> np.ndarray:
    """``bMc`` (4, 4), the camera in the robot base, from the AX = XB pairs of ``(eMb_i, cMo_i)``."""
    from .handeye import closed_form

    return closed_form(se3.inverse(bMe), cMo)


def noise_jacobians(eMo: np.ndarray, count: int) -> np.ndarray:
    """Jacobians (N, 6, 15) of the residuals w.r.t. ``[d_e (6), d_o (6), (3 unused)]`` at ``r = 0``."""
    out = np.zeros((count, POSE_SIZE, NOISE_SOURCES))
    out[:, :, :6] = se3.adjoint(se3.inverse(eMo))
    out[:, :, 6:12] = np.eye(6)
    return out


class EyeToHandModel:
    """Eye-to-hand pose pairs as residual blocks of :mod:`camtip.estimation.solver` (see the module docstring).

    Parameters
    ----------
    bMe : ndarray, shape (N, 4, 4)
        End effector in the robot base, m.
    cMo : ndarray, shape (N, 4, 4)
        Board in the camera frame, m.
    noise : FusedNoise
        Robot and board noise (no slider).
    """

    subset_iterations = 5
    state_dependent_noise = True
    residual_size = POSE_SIZE
    minimal_subset = 3
    keys = (CAMERA_IN_BASE, TARGET_ON_END_EFFECTOR)
    kinds = (POSE, POSE)

    def __init__(self, bMe: np.ndarray, cMo: np.ndarray, noise: FusedNoise):
        self.bMe, self.cMo, self.noise = np.asarray(bMe, dtype=float), np.asarray(cMo, dtype=float), noise
        self.chain = end_effector_chain(self.bMe, self.cMo)

    def __len__(self) -> int:
        return len(self.bMe)

    def subset(self, indices) -> "EyeToHandModel":
        return EyeToHandModel(self.bMe[indices], self.cMo[indices], self.noise.subset(indices))

    def start(self, guess: Values) -> Values:
        """The closed form of these poses (the guess's ``bMc`` when it is not finite), the board from it."""
        if CAMERA_IN_BASE in guess and TARGET_ON_END_EFFECTOR in guess:
            return dict(guess)
        bMc = closed_form_camera(self.bMe, self.cMo)
        if not np.all(np.isfinite(bMc)) and CAMERA_IN_BASE in guess:
            bMc = guess[CAMERA_IN_BASE]
        return {CAMERA_IN_BASE: bMc, TARGET_ON_END_EFFECTOR: start_part_pose(self.chain, bMc)}

    def closed_form_starts(self) -> list:
        return []

    def residuals(self, values: Values) -> np.ndarray:
        return residuals(values[CAMERA_IN_BASE], values[TARGET_ON_END_EFFECTOR], self.chain)

    def jacobians(self, values: Values, r: np.ndarray) -> np.ndarray:
        return jacobians(values[CAMERA_IN_BASE], values[TARGET_ON_END_EFFECTOR], self.chain, r)

    def group_covariances(self, values: Values) -> dict[str, np.ndarray]:
        """Each noise group's share (N, 6, 6) of the residual covariance."""
        g = noise_jacobians(values[TARGET_ON_END_EFFECTOR], len(self))
        return {name: np.einsum("nij,njk,nlk->nil", g, source, g)
                for name, source in self.noise.source_groups(self.chain).items()}

    def covariances(self, values: Values) -> np.ndarray:
        """Covariance (N, 6, 6) of each residual (m, rad), propagated from the noise."""
        return sum(self.group_covariances(values).values())

    def with_noise_scales(self, scales: dict[str, float]) -> "EyeToHandModel":
        return EyeToHandModel(self.bMe, self.cMo, self.noise.scaled(scales))

    @property
    def board_poses(self) -> np.ndarray:
        """The board poses ``cMo_i`` (N, 4, 4)."""
        return self.cMo

    def with_board_poses(self, cMo: np.ndarray) -> "EyeToHandModel":
        """The same blocks with the board poses ``cMo`` (N, 4, 4) instead (a board-scale test rescales them)."""
        return EyeToHandModel(self.bMe, cMo, self.noise)
