"""Block definitions for robot-pose data: the fused estimate and hand-eye.

Frames: ``b`` robot base, ``e`` end effector, ``c`` camera, ``o`` part (or chessboard
target). When every measurement carries the end-effector pose ``bMe_i``, two facts hold
per measurement ``i``:

- the target stays put: ``bMe_i @ eMc @ cMo_i == bMo`` (the full measured pose);
- with the tooltip (the fused estimate only), the hole sits where the tooltip was
  brought: ``bMe_i @ p_i == bMo @ o_h`` with ``p_i = e_t + Delta_i`` (end-effector frame).

Hand-eye calibration from a chessboard is the first fact alone: the same block without
the hole rows. Unknowns are ``eMc`` and ``bMo``, perturbed on the right: ``eMc @ exp(xi)``,
``bMo @ exp(eta)``, ``xi, eta = [v, w]``. Residual of measurement ``i`` (6 or 9 rows):

    r_pose = log(inverse(bMo) @ bMe_i @ eMc @ cMo_i)      (6, twist in the target frame)
    r_hole = bMe_i @ p_i - bMo @ o_h                       (3, base frame, m)

Jacobians (``Jr^-1`` the inverse right Jacobian of SE(3), ``Ad`` the adjoint):

    d r_pose / d xi  =  Jr^-1(r_pose) Ad(inverse(cMo_i))
    d r_pose / d eta = -Jr^-1(-r_pose)
    d r_hole / d eta = -bRo [I, -[o_h]x],        d r_hole / d xi = 0

Noise (first order at ``r = 0``), one covariance per measurement because the robot error
enters both parts:

- robot ``bMe_true = bMe_i @ exp(d_e)``, ``d_e ~ N(0, diag(s_t^2 I, s_r^2 I))`` (end-effector
  frame): ``r_pose += Ad(inverse(eMc @ cMo_i)) d_e``, ``r_hole += bRe [I, -[p_i]x] d_e``;
- target ``cMo_i = cMo_true @ exp(d_o)``: either a covariance per pose (a chessboard pose
  from its corners) or the localisation model, translation noise along the camera axes,
  ``cov(v_o) = cRo^T diag(s_c^2) cRo``, ``cov(w_o) = s_rot^2 I``; ``r_pose += d_o``;
- slider rounding, uniform over one step: ``r_hole += bRe n``, ``cov(n) = step^2 / 12 I``.

The solver is :mod:`camtip.estimation.solver`; the equations are in ``docs/how-it-works.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .. import se3
from ..model import LocalizationNoise, RobotPoseNoise
from ..noise import slider_variance
from .unknowns import CAMERA, TARGET, SetupPoints, kinds_of

RESIDUAL_SIZE = 9
"""6 (target pose) + 3 (hole) per measurement of the fused estimate."""
POSE_SIZE = 6
"""Rows of a hand-eye measurement: the target pose alone."""
NOISE_SOURCES = 15
"""Robot ``d_e`` (6), target ``d_o`` (6), slider ``n`` (3)."""
TARGET_TRANSLATION_AXES = ("target_translation_x", "target_translation_y", "target_translation_z")
"""The noise groups of the target's translation along each camera axis (x is the depth of ``ref_camera_link``)."""


@dataclass
class FusedData:
    """Robot-pose data in the internal form.

    Attributes
    ----------
    bMe : ndarray, shape (N, 4, 4)
        End-effector poses in the robot base.
    cMo : ndarray, shape (N, 4, 4)
        Target (part or chessboard) poses in the camera frame.
    points_e : ndarray, shape (N, 3), or None
        ``e_t + Delta_i``, where the hole sat in the end-effector frame, m; None for hand-eye
        data (no hole rows).
    hole_in_part : ndarray, shape (3,), or None
        ``o_h``, m.
    tooltip_nominal : ndarray, shape (3,), or None
        ``e_t`` that ``points_e`` were built with (needed only when the tooltip is an unknown).
    """

    bMe: np.ndarray
    cMo: np.ndarray
    points_e: np.ndarray | None = None
    hole_in_part: np.ndarray | None = None
    tooltip_nominal: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.bMe)

    @property
    def has_holes(self) -> bool:
        return self.points_e is not None

    @property
    def residual_size(self) -> int:
        return RESIDUAL_SIZE if self.has_holes else POSE_SIZE

    def subset(self, indices) -> "FusedData":
        points = None if self.points_e is None else self.points_e[indices]
        return FusedData(self.bMe[indices], self.cMo[indices], points, self.hole_in_part, self.tooltip_nominal)


@dataclass
class FusedNoise:
    """Noise of one solve: target (localisation), robot pose, slider.

    Attributes
    ----------
    localization : LocalizationNoise or None
        The target-pose noise along the camera axes; None when ``target_covariances`` is given.
    robot : RobotPoseNoise
    offset_resolution_m : float
    target_covariances : ndarray, shape (N, 6, 6), or None
        Covariance of each ``d_o`` (target frame, m and rad), e.g. from a chessboard's corners.
    target_scale : float
        Factor on ``target_covariances`` (estimated when the noise is estimated).
    """

    localization: LocalizationNoise | None
    robot: RobotPoseNoise
    offset_resolution_m: float = 0.0
    target_covariances: np.ndarray | None = None
    target_scale: float = 1.0

    def subset(self, indices) -> "FusedNoise":
        if self.target_covariances is None:
            return self
        return replace(self, target_covariances=self.target_covariances[indices])

    def source_groups(self, data: FusedData) -> dict[str, np.ndarray]:
        """Covariance (N, 15, 15) of the noise sources ``[d_e, d_o, n]``, one term per group."""
        count = len(data)

        def block(rows: slice, value: np.ndarray) -> np.ndarray:
            out = np.zeros((count, NOISE_SOURCES, NOISE_SOURCES))
            out[:, rows, rows] = value
            return out

        groups = {"robot_translation": block(slice(0, 3), self.robot.translation_m**2 * np.eye(3)),
                  "robot_rotation": block(slice(3, 6), self.robot.rotation_rad**2 * np.eye(3))}
        if self.target_covariances is not None:
            groups["target"] = block(slice(6, 12), self.target_scale * self.target_covariances)
        else:
            cRo = data.cMo[:, :3, :3]
            variances = np.asarray(self.localization.translation_m, dtype=float) ** 2 * np.ones(3)
            for axis, name in enumerate(TARGET_TRANSLATION_AXES):
                along = np.einsum("ni,nj->nij", cRo[:, axis], cRo[:, axis])  # cRo^T e_k e_k^T cRo
                groups[name] = block(slice(6, 9), variances[axis] * along)
            groups["target_rotation"] = block(slice(9, 12), self.localization.rotation_rad**2 * np.eye(3))
        if data.has_holes:
            groups["slider"] = block(slice(12, 15), slider_variance(self.offset_resolution_m) * np.eye(3))
        return groups

    def scaled(self, scales: dict[str, float]) -> "FusedNoise":
        """This noise with each group's variance multiplied by ``scales[group]`` (default 1)."""
        root = {name: float(np.sqrt(value)) for name, value in scales.items()}
        robot = RobotPoseNoise(self.robot.translation_m * root.get("robot_translation", 1.0),
                               self.robot.rotation_rad * root.get("robot_rotation", 1.0))
        localization = self.localization
        if localization is not None:
            axes = np.array([root.get(name, 1.0) for name in TARGET_TRANSLATION_AXES])
            localization = LocalizationNoise(
                np.asarray(localization.translation_m, dtype=float) * axes,
                localization.rotation_rad * root.get("target_rotation", 1.0))
        return replace(self, robot=robot, localization=localization,
                       target_scale=self.target_scale * scales.get("target", 1.0))


def residuals(tMc: np.ndarray, rMo: np.ndarray, data: FusedData, *, points_e: np.ndarray | None = None,
              hole_in_part: np.ndarray | None = None) -> np.ndarray:
    """``[r_pose, r_hole]`` (N, 9), or ``r_pose`` (N, 6) without holes (see the module docstring).

    A pose pair, in role-neutral names: the chain's pose ``rMt_i`` (``data.bMe``: ``bMe_i`` eye-in-hand,
    ``eMb_i`` eye-to-hand), the camera on its tip ``tMc`` (``eMc``; ``bMc``) and the target in its
    root ``rMo`` (``bMo``; ``eMo``): ``r_pose = log(inverse(rMo) rMt_i tMc cMo_i)``. ``points_e`` and
    ``hole_in_part`` override the data's (their values as unknowns).
    """
    r_pose = se3.log_se3(se3.inverse(rMo) @ data.bMe @ tMc @ data.cMo)
    if not data.has_holes:
        return r_pose
    points_e = data.points_e if points_e is None else points_e
    hole = data.hole_in_part if hole_in_part is None else hole_in_part
    r_hole = se3.transform_points(data.bMe, points_e) - se3.transform_points(rMo, hole)
    return np.concatenate([r_pose, r_hole], axis=1)


def jacobians(tMc: np.ndarray, rMo: np.ndarray, data: FusedData, r: np.ndarray | None = None, *,
              hole_in_part: np.ndarray | None = None) -> np.ndarray:
    """Jacobians (N, d, 12) of :func:`residuals` w.r.t. ``[xi, eta]`` (``tMc exp(xi)``, ``rMo exp(eta)``) at 0."""
    r = residuals(tMc, rMo, data, hole_in_part=hole_in_part) if r is None else r
    hole = data.hole_in_part if hole_in_part is None else hole_in_part
    out = np.zeros((len(data), data.residual_size, 12))
    out[:, :6, :6] = se3.right_jacobian_inverse(r[:, :6]) @ se3.adjoint(se3.inverse(data.cMo))
    out[:, :6, 6:] = -se3.right_jacobian_inverse(-r[:, :6])
    if data.has_holes:
        out[:, 6:, 6:] = -se3.point_jacobian(rMo[:3, :3], hole)
    return out


def noise_jacobians(eMc: np.ndarray, data: FusedData) -> np.ndarray:
    """Jacobians (N, d, 15) of the residuals w.r.t. the noise ``[d_e (6), d_o (6), n (3)]`` at ``r = 0``."""
    out = np.zeros((len(data), data.residual_size, NOISE_SOURCES))
    out[:, :6, :6] = se3.adjoint(se3.inverse(eMc @ data.cMo))
    out[:, :6, 6:12] = np.eye(6)
    if data.has_holes:
        bRe = data.bMe[:, :3, :3]
        out[:, 6:, :6] = se3.point_jacobian(bRe, data.points_e)
        out[:, 6:, 12:] = bRe
    return out


def residual_group_covariances(eMc: np.ndarray, data: FusedData, noise: FusedNoise) -> dict[str, np.ndarray]:
    """Each noise group's share (N, d, d) of the residual covariance."""
    g = noise_jacobians(eMc, data)
    return {name: np.einsum("nij,njk,nlk->nil", g, source, g)
            for name, source in noise.source_groups(data).items()}


def residual_covariances(eMc: np.ndarray, data: FusedData, noise: FusedNoise) -> np.ndarray:
    """Covariance (N, d, d) of each measurement's residual (m, rad), propagated from the noise."""
    g = noise_jacobians(eMc, data)
    source = sum(noise.source_groups(data).values())
    return np.einsum("nij,njk,nlk->nil", g, source, g)


def start_part_pose(data: FusedData, tMc: np.ndarray) -> np.ndarray:
    """Chordal mean of ``rMt_i @ tMc @ cMo_i`` (:func:`residuals`' names): the target in the chain's root seen
    by every measurement (``bMo`` eye-in-hand, ``eMo`` eye-to-hand)."""
    return se3.mean_pose(data.bMe @ tMc @ data.cMo)


class RobotPoseModel:
    """Robot-pose measurements as residual blocks of :mod:`camtip.estimation.solver`.

    Keys ``eMc``, ``bMo`` and the setup points in ``free`` (``o_h``, ``e_t``; fused only). With
    holes (``data.points_e``) it is the fused estimate, started from the camera guess; without,
    hand-eye, started from the closed form of its own poses
    (:func:`camtip.estimation.handeye.closed_form`) unless ``closed_form_start`` is False.
    """

    subset_iterations = 5
    state_dependent_noise = True

    def __init__(self, data: FusedData, noise: FusedNoise, *, closed_form_start: bool | None = None,
                 free: tuple[str, ...] = ()):
        if free and not data.has_holes:
            raise ValueError(f"expected no free setup points for hand-eye data, got {free}")
        self.data, self.noise = data, noise
        self.starts_from_closed_form = (not data.has_holes) if closed_form_start is None else closed_form_start
        self.residual_size = data.residual_size
        self.minimal_subset = 2 if data.has_holes else 3
        self.points = SetupPoints(data.points_e if data.has_holes else np.zeros((len(data), 3)),
                                  data.hole_in_part if data.has_holes else np.zeros(3), data.tooltip_nominal, free)
        self.keys = (CAMERA, TARGET, *self.points.free)
        self.kinds = kinds_of(self.keys)

    def __len__(self) -> int:
        return len(self.data)

    def subset(self, indices) -> "RobotPoseModel":
        return RobotPoseModel(self.data.subset(indices), self.noise.subset(indices),
                              closed_form_start=self.starts_from_closed_form, free=self.points.free)

    def _camera_guess(self, guess) -> np.ndarray:
        eMc = guess[CAMERA]
        if self.starts_from_closed_form:
            from .handeye import closed_form

            candidate = closed_form(self.data.bMe, self.data.cMo)
            if np.all(np.isfinite(candidate)):
                eMc = candidate
        return eMc

    def start(self, guess):
        if TARGET in guess and CAMERA in guess:
            return {**self.points.nominal(), **guess}
        eMc = self._camera_guess(guess)
        return {**self.points.nominal(), CAMERA: eMc, TARGET: start_part_pose(self.data, eMc)}

    def closed_form_starts(self) -> list:
        """The fused estimate also starts from the hand-eye closed form of its poses (not the nominal)."""
        if self.starts_from_closed_form or len(self.data) < 3:
            return []
        from .handeye import closed_form

        eMc = closed_form(self.data.bMe, self.data.cMo)
        if not np.all(np.isfinite(eMc)):
            return []
        return [{**self.points.nominal(), CAMERA: eMc, TARGET: start_part_pose(self.data, eMc)}]

    def residuals(self, values) -> np.ndarray:
        if not self.points.free:
            return residuals(values[CAMERA], values[TARGET], self.data)
        return residuals(values[CAMERA], values[TARGET], self.data, points_e=self.points.points(values),
                         hole_in_part=self.points.hole(values))

    def jacobians(self, values, r: np.ndarray) -> np.ndarray:
        bMo = values[TARGET]
        out = jacobians(values[CAMERA], bMo, self.data, r, hole_in_part=self.points.hole(values))
        if not self.points.free:
            return out
        extra = np.zeros((len(self.data), self.residual_size, 3 * len(self.points.free)))
        columns = self.points.columns(self.data.bMe[:, :3, :3], bMo[None, :3, :3])
        extra[:, 6:, :] = np.concatenate(columns, axis=2)
        return np.concatenate([out, extra], axis=2)

    def covariances(self, values) -> np.ndarray:
        return residual_covariances(values[CAMERA], self.data, self.noise)

    def group_covariances(self, values) -> dict[str, np.ndarray]:
        return residual_group_covariances(values[CAMERA], self.data, self.noise)

    def with_noise_scales(self, scales: dict[str, float]) -> "RobotPoseModel":
        return RobotPoseModel(self.data, self.noise.scaled(scales), closed_form_start=self.starts_from_closed_form,
                              free=self.points.free)

    @property
    def board_poses(self) -> np.ndarray:
        """The target poses ``cMo_i`` (N, 4, 4) of the data."""
        return self.data.cMo

    def with_board_poses(self, cMo: np.ndarray) -> "RobotPoseModel":
        """The same blocks with the target poses ``cMo`` (N, 4, 4) instead (a board-scale test rescales them)."""
        return RobotPoseModel(replace(self.data, cMo=cMo), self.noise, closed_form_start=self.starts_from_closed_form,
                              free=self.points.free)
