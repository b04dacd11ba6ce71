"""Hand-eye and the camera's intrinsics jointly, from the board's corners in every image.

Frames: ``b`` robot base, ``e`` end effector, ``c`` the camera's optical frame, ``o`` the
board. Unknowns (keys): ``eMc`` and ``bMo`` (poses, perturbed on the right, ``eMc @ exp(xi)``,
``bMo @ exp(eta)``) and :data:`INTRINSICS` ``k = [fx, fy, cx, cy, d_1 .. d_n]`` (a vector,
``k + delta``; pixels, then OpenCV's distortion coefficients). Image ``i`` is one
measurement: its ``M`` corners, residual (2M,)

    r_i = pi(cMo_i p_o; k) - u_i,    cMo_i = inverse(eMc) @ inverse(bMe_i) @ bMo,

with ``pi`` the pinhole with OpenCV's distortion (:func:`camtip.vision.pnp.project_points`)
and ``u_i`` the detected corners (pixels). With ``J_i`` (2M, 6) the projection's Jacobian
w.r.t. the right twist of ``cMo_i`` (:func:`camtip.vision.pnp.projection_jacobian`) and
``K_i`` (2M, 4 + n) w.r.t. ``k`` (:func:`camtip.vision.pnp.intrinsics_jacobian`; both at once by
:func:`camtip.vision.pnp.projection_jacobians`):

    d r_i / d xi = -J_i Ad(inverse(cMo_i)),    d r_i / d eta = J_i,    d r_i / d k = K_i

(``exp(-xi) cMo = cMo exp(-Ad(oMc) xi)``).

Noise: each corner coordinate ``sigma`` (pixels, independent), and the robot's error
``bMe_true = bMe_i @ exp(d_e)``, ``d_e ~ N(0, diag(s_t^2 I, s_r^2 I))`` (end-effector frame),
which moves the board in the camera by ``cMo_true = cMo_i @ exp(-Ad(oMe_i) d_e)``,
``oMe_i = inverse(bMo) @ bMe_i``. The robot error is one 6-vector per image shared by all its
corners, so it is marginalised into the image's covariance rather than estimated as a pose
unknown per image (to first order the two are the same estimate; this keeps the unknowns at
``12 + 4 + n`` and one image one measurement for the gross-error test):

    S_i = sigma^2 I + G_i diag(s_t^2 I, s_r^2 I) G_i^T,    G_i = J_i Ad(oMe_i).

The corner noise differs between images (blur and foreshortening of oblique views: on
bench/refine_intrinsics.py's rendered images from 0.034 to 0.052 px in one dataset, far
beyond the 7 % scatter of an estimate from 102 residuals), and one pooled ``sigma`` made the
gross-error test reject the noisier good images. So ``sigma_i`` is per image: the shape of
the corner group is each image's own noise (its corners' residual after
a fit of its own pose with the intrinsics at hand, so that neither a robot pose nor the
hand-eye enters it, :func:`refit_board_poses`), with one common scale estimated.

Noise groups (for :func:`camtip.estimation.solver.robust_solve_estimating_noise`):
``corners`` (``sigma_i^2 I``), ``robot_translation`` and ``robot_rotation``. Every image must
have the same ``M`` corners (a chessboard found whole).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .. import se3
from ..model import RobotPoseNoise
from ..vision.pnp import project_points, projection_jacobian, projection_jacobians
from .solver import POSE, vector_kind
from .unknowns import CAMERA, TARGET

INTRINSICS = "intrinsics"
"""The key of the camera's intrinsics ``[fx, fy, cx, cy, d_1 .. d_n]`` (pixels, then unitless)."""
INTRINSIC_NAMES = ("fx", "fy", "cx", "cy")
"""The first four entries of the intrinsics vector; the distortion coefficients follow."""
DISTORTION_NAMES = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4")
"""OpenCV's distortion coefficients in their order."""
CORNER_GROUP = "corners"


def parameter_names(size: int) -> tuple[str, ...]:
    """The names of an intrinsics vector of ``size`` entries: :data:`INTRINSIC_NAMES` then the distortion's."""
    return INTRINSIC_NAMES + DISTORTION_NAMES[:size - 4]


@dataclass(frozen=True, eq=False)
class Pinhole:
    """The intrinsics vector as the projection functions take it: ``K`` (3, 3) and ``distortion`` (n,)."""

    K: np.ndarray
    distortion: np.ndarray

    @classmethod
    def from_vector(cls, vector: np.ndarray) -> "Pinhole":
        fx, fy, cx, cy = vector[:4]
        return cls(np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]), np.asarray(vector[4:], dtype=float))


def intrinsics_vector(K: np.ndarray, distortion: np.ndarray) -> np.ndarray:
    """``[fx, fy, cx, cy, d_1 .. d_n]`` (4 + n,) of a camera matrix (3, 3) and its distortion (n,)."""
    return np.r_[K[0, 0], K[1, 1], K[0, 2], K[1, 2], np.asarray(distortion, dtype=float).reshape(-1)]


@dataclass
class CornerData:
    """The corners of every image and the robot pose it was taken at.

    Attributes
    ----------
    bMe : ndarray, shape (N, 4, 4)
        The end effector in the robot base, m.
    image_points : ndarray, shape (N, M, 2)
        The detected corners, pixels.
    object_points : ndarray, shape (N, M, 3)
        The same corners in the board frame, m.
    """

    bMe: np.ndarray
    image_points: np.ndarray
    object_points: np.ndarray

    def __post_init__(self):
        if self.image_points.ndim != 3 or self.object_points.shape[:2] != self.image_points.shape[:2]:
            raise ValueError(f"expected the same M corners in every image, got image points of shape "
                             f"{self.image_points.shape} and board points of shape {self.object_points.shape}")

    def __len__(self) -> int:
        return len(self.bMe)

    def subset(self, indices) -> "CornerData":
        return CornerData(self.bMe[indices], self.image_points[indices], self.object_points[indices])


@dataclass(frozen=True, eq=False)
class CornerNoise:
    """Each image's corner noise ``pixel_sigma`` (N,) (pixels per coordinate) and the robot's pose noise."""

    pixel_sigma: np.ndarray
    robot: RobotPoseNoise

    def subset(self, indices) -> "CornerNoise":
        return replace(self, pixel_sigma=np.asarray(self.pixel_sigma)[indices])

    def scaled(self, scales: dict[str, float]) -> "CornerNoise":
        """This noise with each group's variance multiplied by ``scales[group]`` (default 1)."""
        root = {name: float(np.sqrt(value)) for name, value in scales.items()}
        robot = RobotPoseNoise(self.robot.translation_m * root.get("robot_translation", 1.0),
                               self.robot.rotation_rad * root.get("robot_rotation", 1.0))
        return replace(self, pixel_sigma=self.pixel_sigma * root.get(CORNER_GROUP, 1.0), robot=robot)


class ReprojectionModel:
    """Every image's corners as one residual block of :mod:`camtip.estimation.solver` (module notes).

    Keys ``eMc``, ``bMo``, :data:`INTRINSICS`; started from the values given (a hand-eye fit of
    the board poses and the intrinsics those poses were computed with).
    """

    minimal_subset = 3
    subset_iterations = 5
    state_dependent_noise = True

    def __init__(self, data: CornerData, noise: CornerNoise, parameter_count: int):
        self.data, self.noise, self.parameter_count = data, noise, int(parameter_count)
        self.keys = (CAMERA, TARGET, INTRINSICS)
        self.kinds = (POSE, POSE, vector_kind(self.parameter_count))
        self.residual_size = 2 * data.image_points.shape[1]

    def __len__(self) -> int:
        return len(self.data)

    def subset(self, indices) -> "ReprojectionModel":
        return ReprojectionModel(self.data.subset(indices), self.noise.subset(indices), self.parameter_count)

    def start(self, guess):
        return dict(guess)

    def closed_form_starts(self) -> list:
        return []

    def board_poses(self, values) -> np.ndarray:
        """``cMo_i = inverse(eMc) @ inverse(bMe_i) @ bMo`` (N, 4, 4)."""
        return se3.inverse(values[CAMERA]) @ se3.inverse(self.data.bMe) @ values[TARGET]

    def residuals(self, values) -> np.ndarray:
        predicted = project_points(self.board_poses(values), self.data.object_points,
                                   Pinhole.from_vector(values[INTRINSICS]))
        return (predicted - self.data.image_points).reshape(len(self), -1)

    def _pose_jacobians(self, values) -> np.ndarray:
        return projection_jacobian(self.board_poses(values), self.data.object_points,
                                   Pinhole.from_vector(values[INTRINSICS]))

    def jacobians(self, values, residuals: np.ndarray) -> np.ndarray:
        cMo = self.board_poses(values)
        pose, by_intrinsics = projection_jacobians(cMo, self.data.object_points,
                                                   Pinhole.from_vector(values[INTRINSICS]))
        return np.concatenate([-pose @ se3.adjoint(se3.inverse(cMo)), pose, by_intrinsics], axis=2)

    def group_covariances(self, values) -> dict[str, np.ndarray]:
        """The corners' and the robot's shares (N, 2M, 2M) of each image's residual covariance."""
        robot_noise = self._pose_jacobians(values) @ se3.adjoint(se3.inverse(values[TARGET]) @ self.data.bMe)
        count, size = len(self), self.residual_size
        variances = np.broadcast_to(np.asarray(self.noise.pixel_sigma, dtype=float) ** 2, (count,))
        groups = {CORNER_GROUP: variances[:, None, None] * np.eye(size)}
        for name, columns, std in (("robot_translation", slice(0, 3), self.noise.robot.translation_m),
                                   ("robot_rotation", slice(3, 6), self.noise.robot.rotation_rad)):
            part = robot_noise[:, :, columns]
            groups[name] = std**2 * part @ np.swapaxes(part, 1, 2)
        return groups

    def covariances(self, values) -> np.ndarray:
        return sum(self.group_covariances(values).values())

    def with_noise_scales(self, scales: dict[str, float]) -> "ReprojectionModel":
        return ReprojectionModel(self.data, self.noise.scaled(scales), self.parameter_count)


POSE_ITERATIONS = 10
"""Gauss-Newton iterations of :func:`refit_board_poses` (its fits start within a fraction of a pixel)."""


def refit_board_poses(data: CornerData, intrinsics: np.ndarray, cMo: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each image's board pose fitted to its own corners through ``intrinsics``, and its corner noise.

    Parameters
    ----------
    data : CornerData
    intrinsics : ndarray, shape (4 + n,)
        ``[fx, fy, cx, cy, d]`` to project with.
    cMo : ndarray, shape (N, 4, 4)
        Each image's board pose to start from (e.g. :meth:`ReprojectionModel.board_poses`).

    Returns
    -------
    cMo : ndarray, shape (N, 4, 4)
        The board in the camera's optical frame, m (Gauss-Newton on the right twist).
    sigma : ndarray, shape (N,)
        ``sqrt(sum |r|^2 / (2M - 6))`` of each image's corner residuals at its pose, pixels.
    """
    camera = Pinhole.from_vector(intrinsics)
    poses, sigmas = [], []
    for pose, points, detected in zip(cMo, data.object_points, data.image_points):
        for _ in range(POSE_ITERATIONS):
            residual = (project_points(pose, points, camera) - detected).reshape(-1)
            step = np.linalg.lstsq(projection_jacobian(pose, points, camera), -residual, rcond=None)[0]
            pose = pose @ se3.exp_se3(step)
            if np.linalg.norm(step) < 1e-12:
                break
        residual = project_points(pose, points, camera) - detected
        poses.append(pose)
        sigmas.append(np.sqrt(np.sum(residual**2) / (residual.size - 6)))
    return np.array(poses), np.array(sigmas)
