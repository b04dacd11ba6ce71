"""Eye-in-hand calibration from pose pairs (chessboard data): pure math.

Frames: ``b`` robot base, ``e`` end effector, ``c`` camera, ``o`` target (chessboard).
Data: ``bMe_i`` (robot) and ``cMo_i`` (camera) for poses ``i``. Unknowns: ``X = eMc`` and
the target in the base ``bMo``, with ``bMe_i @ X @ cMo_i == bMo`` for every pose.

1. Closed form (AX = XB). For each pair ``i < j``: ``A = inverse(bMe_j) @ bMe_i``,
   ``B = cMo_j @ inverse(cMo_i)`` satisfy ``A X = X B``. The rotation axes obey
   ``log(R_A) = R_X log(R_B)`` (Park and Martin's observation): ``R_X`` is the rotation
   that best maps the ``log(R_B)`` onto the ``log(R_A)`` (an SVD, as in Kabsch), and the
   translation solves ``(R_A - I) t_X = R_X t_B - t_A`` in least squares.
2. Refinement: Gauss-Newton on ``X`` and ``bMo`` of the target-pose disagreement, the
   very quantities of the spread: with ``T_i = bMe_i @ X @ cMo_i``,

       r_i = [t(T_i) - t(bMo),  log(R(bMo)^T R(T_i))]     (m in the base, rad)

   minimising ``sum |r_t|^2 / s_t^2 + |r_w|^2 / s_r^2``; the two variances are estimated
   from the residuals (3 refits), so that metres and radians are weighed by what the data
   show. Jacobians, for ``X @ exp(xi)`` and ``bMo @ exp(eta)`` (``xi, eta = [v, w]``):

       d r_t / d xi  = R_be R_X [I, -[t_co]x]        d r_t / d eta = [-R_o, 0]
       d r_w / d xi  = [0, Jr^-1(r_w) R_co^T]        d r_w / d eta = [0, -Jr^-1(-r_w)]

   (``Jr^-1`` the inverse right Jacobian of SO(3)). The covariance is the inverse
   information scaled by the estimated variances.
3. The spread (what ViSP prints): per pose, the translation (m, base frame) and rotation
   angle (rad) of ``bMe_i @ X @ cMo_i`` away from ``bMo``, and their RMS.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import se3

MIN_POSES = 3
MIN_MOTION_RAD = np.deg2rad(5.0)
"""Relative rotations below this carry little axis information (they are still used)."""


@dataclass
class Spread:
    """How far each pose's target ``bMe_i @ eMc @ cMo_i`` lies from the estimated ``bMo``.

    Attributes
    ----------
    translation_m, rotation_rad : ndarray, shape (N,)
        Distance (m, base frame) and rotation angle (rad) per pose.
    translation_rms_m, rotation_rms_rad : float
    """

    translation_m: np.ndarray
    rotation_rad: np.ndarray

    @property
    def translation_rms_m(self) -> float:
        return float(np.sqrt(np.mean(self.translation_m**2)))

    @property
    def rotation_rms_rad(self) -> float:
        return float(np.sqrt(np.mean(self.rotation_rad**2)))


@dataclass
class HandEyeFit:
    """The result of :func:`calibrate_hand_eye`.

    Attributes
    ----------
    eMc : ndarray, shape (4, 4)
        Camera in the end-effector frame (refined).
    bMo : ndarray, shape (4, 4)
        Target in the robot base.
    covariance : ndarray, shape (12, 12)
        Of ``[xi, eta]``: ``eMc_true = eMc @ exp(xi)``, ``bMo_true = bMo @ exp(eta)``.
    eMc_closed_form : ndarray, shape (4, 4)
        The closed-form start.
    spread : Spread
    sigma_translation_m, sigma_rotation_rad : float
        The noise of one target-pose disagreement, estimated from the residuals.
    iterations : int
    warnings : list of str
    """

    eMc: np.ndarray
    bMo: np.ndarray
    covariance: np.ndarray
    eMc_closed_form: np.ndarray
    spread: Spread
    sigma_translation_m: float
    sigma_rotation_rad: float
    iterations: int
    warnings: list[str] = field(default_factory=list)

    @property
    def camera_covariance(self) -> np.ndarray:
        return self.covariance[:6, :6]

    @property
    def target_covariance(self) -> np.ndarray:
        return self.covariance[6:, 6:]


def _pairs(count: int) -> tuple[np.ndarray, np.ndarray]:
    i, j = np.triu_indices(count, k=1)
    return i, j


def closed_form(bMe: np.ndarray, cMo: np.ndarray) -> np.ndarray:
    """``eMc`` (4, 4) from the AX = XB pairs: rotation by axis alignment, translation by least squares.

    Parameters
    ----------
    bMe : ndarray, shape (N, 4, 4)
    cMo : ndarray, shape (N, 4, 4)
    """
    i, j = _pairs(len(bMe))
    a = se3.inverse(bMe[j]) @ bMe[i]
    b = cMo[j] @ se3.inverse(cMo[i])
    alpha, beta = se3.log_so3(a[:, :3, :3]), se3.log_so3(b[:, :3, :3])
    u, _, vt = np.linalg.svd(alpha.T @ beta)
    rotation = u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt
    lhs = (a[:, :3, :3] - np.eye(3)).reshape(-1, 3)
    rhs = (np.einsum("ij,nj->ni", rotation, b[:, :3, 3]) - a[:, :3, 3]).reshape(-1)
    translation = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
    return se3.make_pose(rotation, translation)


def target_poses(bMe: np.ndarray, eMc: np.ndarray, cMo: np.ndarray) -> np.ndarray:
    """``bMe_i @ eMc @ cMo_i`` (N, 4, 4): where each pose puts the target in the base."""
    return bMe @ eMc @ cMo


def spread(bMe: np.ndarray, eMc: np.ndarray, cMo: np.ndarray, bMo: np.ndarray | None = None) -> Spread:
    """Per-pose distance and angle of the target away from ``bMo`` (their chordal mean by default)."""
    poses = target_poses(bMe, eMc, cMo)
    bMo = se3.mean_pose(poses) if bMo is None else bMo
    return Spread(np.linalg.norm(poses[:, :3, 3] - bMo[:3, 3], axis=1),
                  se3.rotation_angle(np.swapaxes(poses[:, :3, :3], 1, 2) @ bMo[:3, :3]))


def _so3_right_jacobian_inverse(phi: np.ndarray) -> np.ndarray:
    """Batched inverse right Jacobian of SO(3): ``log(exp(phi) exp(d)) = phi + Jr^-1(phi) d + O(d^2)``."""
    theta = np.linalg.norm(phi, axis=-1)[..., None, None]
    k = se3.skew(phi)
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    c = np.where(small, 1.0 / 12.0 + theta**2 / 720.0,
                 1.0 / safe**2 - (1.0 + np.cos(safe)) / (2.0 * safe * np.sin(safe)))
    return np.eye(3) + 0.5 * k + c * (k @ k)


def disagreement(bMe: np.ndarray, cMo: np.ndarray, eMc: np.ndarray, bMo: np.ndarray) -> np.ndarray:
    """``[t(T_i) - t(bMo), log(R(bMo)^T R(T_i))]`` (N, 6) with ``T_i = bMe_i @ eMc @ cMo_i``."""
    poses = target_poses(bMe, eMc, cMo)
    return np.concatenate([poses[:, :3, 3] - bMo[:3, 3],
                           se3.log_so3(bMo[:3, :3].T @ poses[:, :3, :3])], axis=1)


def disagreement_jacobians(bMe, cMo, eMc, bMo, r=None) -> np.ndarray:
    """Jacobians (N, 6, 12) of :func:`disagreement` w.r.t. ``[xi, eta]`` (see the module docstring)."""
    r = disagreement(bMe, cMo, eMc, bMo) if r is None else r
    out = np.zeros((len(bMe), 6, 12))
    rotation = bMe[:, :3, :3] @ eMc[:3, :3]
    out[:, :3, :3] = rotation
    out[:, :3, 3:6] = -rotation @ se3.skew(cMo[:, :3, 3])
    out[:, :3, 6:9] = -bMo[:3, :3]
    out[:, 3:, 3:6] = _so3_right_jacobian_inverse(r[:, 3:]) @ np.swapaxes(cMo[:, :3, :3], 1, 2)
    out[:, 3:, 9:] = -_so3_right_jacobian_inverse(-r[:, 3:])
    return out


def _refine(bMe, cMo, eMc, bMo, weight: np.ndarray, max_iterations: int = 50):
    """Damped Gauss-Newton on ``sum r_i^T diag(weight) r_i``; returns eMc, bMo, information, iterations."""
    cost = lambda e, o: float(np.sum(disagreement(bMe, cMo, e, o) ** 2 * weight))  # noqa: E731
    current, damping, iteration = cost(eMc, bMo), 0.0, 0
    for iteration in range(1, max_iterations + 1):
        r = disagreement(bMe, cMo, eMc, bMo)
        jac = disagreement_jacobians(bMe, cMo, eMc, bMo, r)
        hessian = np.einsum("nji,j,njk->ik", jac, weight, jac)
        gradient = np.einsum("nji,j,nj->i", jac, weight, r)
        while True:
            step = -np.linalg.pinv(hessian + damping * np.diag(np.diag(hessian)), rcond=1e-14,
                                   hermitian=True) @ gradient
            new_eMc, new_bMo = eMc @ se3.exp_se3(step[:6]), bMo @ se3.exp_se3(step[6:])
            new = cost(new_eMc, new_bMo)
            if new <= current * (1 + 1e-12) + 1e-300 or damping > 1e12:
                break
            damping = max(10.0 * damping, 1e-4)
        eMc, bMo, current = new_eMc, new_bMo, new
        damping *= 0.1
        if np.linalg.norm(step) < 1e-12:
            break
    jac = disagreement_jacobians(bMe, cMo, eMc, bMo)
    return eMc, bMo, np.einsum("nji,j,njk->ik", jac, weight, jac), iteration


def calibrate_hand_eye(bMe: np.ndarray, cMo: np.ndarray) -> HandEyeFit:
    """Camera in the end effector and target in the base from pose pairs (eye in hand).

    Parameters
    ----------
    bMe : ndarray, shape (N, 4, 4)
        End effector in the robot base, m.
    cMo : ndarray, shape (N, 4, 4)
        Target in the camera frame, m.

    Returns
    -------
    HandEyeFit

    Raises
    ------
    ValueError
        With fewer than 3 poses.
    """
    count = len(bMe)
    if count < MIN_POSES:
        raise ValueError(f"expected at least {MIN_POSES} poses (two motions about different axes), got {count}")
    warnings = []
    bMe, cMo = np.asarray(bMe, dtype=float), np.asarray(cMo, dtype=float)
    start = closed_form(bMe, cMo)
    bMo = se3.mean_pose(target_poses(bMe, start, cMo))
    sigma_t, sigma_r = 1e-3, 1e-3
    eMc = start
    for _ in range(3):
        weight = np.array([sigma_t**-2] * 3 + [sigma_r**-2] * 3)
        eMc, bMo, information, iterations = _refine(bMe, cMo, eMc, bMo, weight)
        r = disagreement(bMe, cMo, eMc, bMo)
        # 6N residuals, 12 unknowns: share the lost degrees of freedom between the two groups.
        dof = max(3 * count - 6, 1)
        sigma_t = max(float(np.sqrt(np.sum(r[:, :3] ** 2) / dof)), 1e-9)
        sigma_r = max(float(np.sqrt(np.sum(r[:, 3:] ** 2) / dof)), 1e-9)
    weight = np.array([sigma_t**-2] * 3 + [sigma_r**-2] * 3)
    jac = disagreement_jacobians(bMe, cMo, eMc, bMo)
    information = np.einsum("nji,j,njk->ik", jac, weight, jac)
    covariance = np.linalg.pinv(information, rcond=1e-15, hermitian=True)
    i, j = _pairs(count)
    angles = se3.rotation_angle(np.swapaxes(bMe[j, :3, :3], 1, 2) @ bMe[i, :3, :3])
    axes = se3.log_so3(np.swapaxes(bMe[j, :3, :3], 1, 2) @ bMe[i, :3, :3])[angles > MIN_MOTION_RAD]
    if len(axes) < 2 or np.linalg.svd(axes / np.linalg.norm(axes, axis=1, keepdims=True),
                                      compute_uv=False)[1] < 0.1:
        warnings.append("the robot rotated about (nearly) one axis only, or by less than "
                        f"{np.degrees(MIN_MOTION_RAD):.0f} deg: the camera pose is poorly determined; "
                        "take poses rotated about at least two different axes")
    rotation_std = np.degrees(np.sqrt(np.max(np.linalg.eigvalsh(covariance[3:6, 3:6]))))
    if rotation_std > 1.0:
        warnings.append(f"the camera rotation is uncertain by up to {rotation_std:.1f} deg (1 sigma)")
    gap = se3.log_se3(se3.inverse(start) @ eMc)
    if np.linalg.norm(gap[3:]) > np.deg2rad(5.0) or np.linalg.norm(gap[:3]) > 0.05:
        warnings.append(f"the refinement moved far from the closed-form start ({np.degrees(np.linalg.norm(gap[3:])):.1f} "
                        f"deg, {1e3 * np.linalg.norm(gap[:3]):.1f} mm): check the data (wrong pairing, "
                        "inverted poses?)")
    return HandEyeFit(eMc, bMo, covariance, start, spread(bMe, eMc, cMo, bMo), sigma_t, sigma_r,
                      iterations, warnings)
