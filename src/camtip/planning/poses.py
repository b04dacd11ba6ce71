"""Plan the robot's orientations in front of the hole: the predicted fused uncertainty. Pure math.

Frames: ``b`` robot base (the URDF root), ``e`` end effector, ``c`` camera, ``o`` part.
The part sits at its nominal pose ``bMo``; the hole is ``o_h`` (part frame), so
``h_b = bMo @ o_h`` in the base. The tooltip axis is the unit direction of the nominal
tooltip ``e_t`` from the end-effector origin, ``u_e = e_t / |e_t|``; the approach is the
unit direction ``a_b = bRo @ approach_in_part`` in which the tooltip enters the hole.

**Candidate orientations.** A reference orientation ``bRe_0`` puts the tooltip axis
along the approach (``bRe_0 @ u_e = a_b``) by the smallest rotation from a home
orientation (the robot's neutral one, say). Each candidate is

    bRe = exp(theta * (cos(alpha) t_1 + sin(alpha) t_2)) @ bRe_0 @ exp(phi * u_e)

with ``t_1, t_2`` unit vectors of the base orthogonal to ``a_b``: a *tilt* ``theta``
about an axis of the plane orthogonal to the approach (the angle between the tooltip
axis and the approach is exactly ``theta``), with azimuth ``alpha`` (tilts about two
axes), and a *turn* ``phi`` about the tooltip axis, which keeps the tooltip in the hole.
The end-effector pose then follows from the hole: ``bMe = [bRe, h_b - bRe @ p_e]``
with ``p_e = e_t + Delta`` (``Delta = 0``: the nominal tooltip at the hole).

**Predicted uncertainty.** At the nominal camera ``eMc`` and part ``bMo`` the part pose
the camera would see is ``cMo = inverse(bMe @ eMc) @ bMo``. The fused estimate
(:mod:`camtip.estimation.fused`) then has, per pose ``i``, the Jacobian ``J_i`` (9, 12)
of its residual w.r.t. ``[xi, eta]`` (camera, part) and the residual covariance
``S_i`` (9, 9, localisation, robot and slider noise). The predicted information is

    H = sum_i J_i^T S_i^-1 J_i + diag(Lambda, 0)

(``Lambda`` the prior information on ``xi``; none on the part) and the predicted
covariance ``C = H^-1``; its top-left 6x6 block is the camera's (``xi = [v, w]``,
camera frame). This is the linearised (Cramér-Rao) covariance of the MAP estimate: the
robot poses are commanded, so nothing about the geometry is random, unlike the
offset planner of :mod:`camtip.planning.offsets`.

**Design.** Rotation first: the criterion is

    f = trace(C_ww) / sigma_w^2 + TRANSLATION_WEIGHT * trace(C_vv) / sigma_v^2

(``sigma`` the prior std: both terms are dimensionless; the small translation weight
only breaks near-ties in rotation). It is minimised over N candidates (repeats allowed)
by a greedy pass (each pose in turn the candidate that lowers ``f`` most) followed by
exchange sweeps (each pose replaced by the best candidate until a sweep changes
nothing), from the greedy start and from seeded random starts; the best design wins.

**Tooltip.** Its predicted covariance is what the calibration reports
(:func:`camtip.estimation.tooltip.estimate_tooltip`): the camera's predicted
covariance and the localisation noise of the holes propagated through
``eMc @ mean(h_i)``, combined with the offsets' slider rounding.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import se3
from ..model import LocalizationNoise, RobotPoseNoise
from ..noise import localization_covariances
from ..estimation.fused import FusedData, FusedNoise, jacobians, residual_covariances
from .candidates import Candidates
from .exchange import best_design, greedy
from .information import fisher_information, with_prior
from ..estimation.observability import Direction, describe_direction, unobservable_directions
from ..estimation.solver import schur_complement
from ..estimation.tooltip import estimate_tooltip

TRANSLATION_WEIGHT = 1e-2
"""Weight of the (prior-normalised) camera translation variance in the criterion: rotation first."""
TILT_FRACTIONS = (0.0, 0.5, 1.0 - 1e-6)
"""Candidate tilts as fractions of the limit; the outer ring sits a hair inside the limit
(25 deg * 1e-6 = 4e-7 rad, far above the inverse kinematics' 1e-9 tolerance), so that a
reached pose never exceeds the limit by a rounding."""
AZIMUTHS = 8
"""Tilt axes per ring: every 45 deg about the approach."""
TURNS = 12
"""Turns about the tooltip axis: every 30 deg over a full turn."""


@dataclass
class Geometry:
    """The cell as the planner sees it (nominal values).

    Attributes
    ----------
    bMo : ndarray, shape (4, 4)
        The part in the robot base (URDF root), m.
    hole_in_part : ndarray, shape (3,)
        ``o_h``, m.
    tooltip_nominal : ndarray, shape (3,)
        ``e_t`` in the end-effector frame, m; its direction is the tooltip axis.
    eMc : ndarray, shape (4, 4)
        The nominal camera in the end-effector frame.
    approach_in_part : ndarray, shape (3,)
        Unit direction in which the tooltip enters the hole, part frame.
    max_tilt_rad : float
        Largest angle between the tooltip axis and the approach.
    """

    bMo: np.ndarray
    hole_in_part: np.ndarray
    tooltip_nominal: np.ndarray
    eMc: np.ndarray
    approach_in_part: np.ndarray
    max_tilt_rad: float

    @property
    def hole_in_base(self) -> np.ndarray:
        """``h_b = bMo @ o_h`` (3,), m."""
        return se3.transform_points(self.bMo, self.hole_in_part)

    @property
    def approach_in_base(self) -> np.ndarray:
        """``a_b`` (3,), unit."""
        a = self.bMo[:3, :3] @ np.asarray(self.approach_in_part, dtype=float)
        return a / np.linalg.norm(a)

    @property
    def tooltip_axis(self) -> np.ndarray:
        """``u_e`` (3,), unit, end-effector frame."""
        return tooltip_axis(self.tooltip_nominal)


@dataclass
class Noise:
    """The noise the prediction assumes (the setup's)."""

    localization: LocalizationNoise
    robot: RobotPoseNoise
    offset_resolution_m: float
    prior_information: np.ndarray
    """Information (6, 6) of the prior on ``xi`` (``setup.prior_information``)."""

    @property
    def fused(self) -> FusedNoise:
        return FusedNoise(self.localization, self.robot, self.offset_resolution_m)


@dataclass
class Orientations(Candidates):
    """Orientations of the end effector and their parameters.

    Attributes
    ----------
    bRe : ndarray, shape (K, 3, 3)
    tilt_rad, azimuth_rad, turn_rad : ndarray, shape (K,)
        ``theta``, ``alpha``, ``phi`` of the module docstring.
    """

    bRe: np.ndarray
    tilt_rad: np.ndarray
    azimuth_rad: np.ndarray
    turn_rad: np.ndarray


@dataclass
class PredictedStd:
    """Predicted 1-sigma of the fused calibration, per axis of the end-effector frame.

    Attributes
    ----------
    camera_rotation_rad, camera_translation_m, tooltip_m : ndarray, shape (3,)
    covariance : ndarray, shape (6, 6)
        Of the camera's ``xi = [v, w]`` (camera frame, m, rad).
    tooltip_covariance : ndarray, shape (3, 3)
        End-effector frame, m^2.
    unobservable : list of Direction
        Directions of ``xi`` the poses would leave to the prior (the 1/4 rule of docs/formats.md, on
        the camera's information with the part unknown).
    """

    camera_rotation_rad: np.ndarray
    camera_translation_m: np.ndarray
    tooltip_m: np.ndarray
    covariance: np.ndarray
    tooltip_covariance: np.ndarray
    unobservable: list[Direction] = field(default_factory=list)

    @property
    def rotation_total_rad(self) -> float:
        """``sqrt(trace)`` of the rotation covariance: the predicted RMS rotation error, rad."""
        return float(np.sqrt(np.sum(self.camera_rotation_rad**2)))

    @property
    def translation_total_m(self) -> float:
        """``sqrt(trace)`` of the translation covariance, m."""
        return float(np.sqrt(np.sum(self.camera_translation_m**2)))

    @property
    def tooltip_total_m(self) -> float:
        return float(np.sqrt(np.sum(self.tooltip_m**2)))


def tooltip_axis(tooltip_nominal: np.ndarray) -> np.ndarray:
    """Unit direction (3,) of the nominal tooltip from the end-effector origin.

    Raises
    ------
    ValueError
        When the tooltip sits at the origin (within a micrometre): it has no direction.
    """
    t = np.asarray(tooltip_nominal, dtype=float)
    norm = float(np.linalg.norm(t))
    if norm < 1e-6:
        raise ValueError("the nominal tooltip is at the end-effector origin: it defines no tooltip axis")
    return t / norm


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation (3, 3) taking unit vector ``a`` onto unit vector ``b``.

    For opposite vectors (no unique smallest rotation) a half turn about an axis
    orthogonal to ``a``, the one closest to the base's x (else y) axis.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    axis = np.cross(a, b)
    sine, cosine = float(np.linalg.norm(axis)), float(a @ b)
    if sine < 1e-12 and cosine > 0:
        return np.eye(3)
    if sine < 1e-12:
        helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        axis = helper - (helper @ a) * a
        return se3.exp_so3(np.pi * axis / np.linalg.norm(axis))
    return se3.exp_so3(axis / sine * np.arctan2(sine, cosine))


def reference_orientation(geometry: Geometry, bRe_home: np.ndarray | None = None) -> np.ndarray:
    """``bRe_0`` (3, 3): the home orientation turned, by the smallest rotation, to put the
    tooltip axis along the approach."""
    home = np.eye(3) if bRe_home is None else np.asarray(bRe_home, dtype=float)
    return rotation_between(home @ geometry.tooltip_axis, geometry.approach_in_base) @ home


def _tilt_axes(approach: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors ``t_1, t_2`` orthogonal to ``approach`` and to each other."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(approach[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = helper - (helper @ approach) * approach
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(approach, t1)


def orientations(geometry: Geometry, tilt_rad, azimuth_rad, turn_rad,
                 bRe_home: np.ndarray | None = None) -> Orientations:
    """The orientations (K, 3, 3) of given tilts, azimuths and turns (K,) each, rad."""
    tilt, azimuth, turn = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (tilt_rad, azimuth_rad, turn_rad))
    t1, t2 = _tilt_axes(geometry.approach_in_base)
    axes = np.cos(azimuth)[:, None] * t1 + np.sin(azimuth)[:, None] * t2
    turns = se3.exp_so3(turn[:, None] * geometry.tooltip_axis)
    bRe = se3.exp_so3(axes * tilt[:, None]) @ reference_orientation(geometry, bRe_home) @ turns
    return Orientations(bRe, tilt, azimuth, turn)


def candidate_orientations(geometry: Geometry, bRe_home: np.ndarray | None = None, *,
                           tilt_fractions=TILT_FRACTIONS, azimuths: int = AZIMUTHS,
                           turns: int = TURNS) -> Orientations:
    """The candidate grid: each tilt ring (one pose at zero tilt) times each turn.

    Returns
    -------
    Orientations
        ``(1 + azimuths * rings) * turns`` candidates for ``tilt_fractions = (0, ...)``.
    """
    tilt, azimuth = [], []
    for fraction in tilt_fractions:
        count = 1 if fraction == 0 else azimuths
        tilt += [fraction * geometry.max_tilt_rad] * count
        azimuth += list(np.arange(count) * 2 * np.pi / azimuths)
    turn = np.arange(turns) * 2 * np.pi / turns
    turn = np.where(turn > np.pi, turn - 2 * np.pi, turn)
    tilt_grid, turn_grid = np.meshgrid(tilt, turn, indexing="ij")
    azimuth_grid, _ = np.meshgrid(azimuth, turn, indexing="ij")
    return orientations(geometry, tilt_grid.ravel(), azimuth_grid.ravel(), turn_grid.ravel(), bRe_home)


def random_orientations(geometry: Geometry, count: int, rng: np.random.Generator, *,
                        turn_range_rad: float = 0.0, bRe_home: np.ndarray | None = None) -> Orientations:
    """``count`` orientations an operator might choose without a plan: tilts about random axes.

    Each is tilted by the full ``max_tilt_rad`` (the most informative tilt, so the
    comparison is not with timid tilts) about an axis of uniformly random azimuth, and
    turned about the tooltip axis by a uniform angle within ``+-turn_range_rad`` (none by
    default: "tilted about random axes"; ``pi / 4`` is what ``camtip simulate`` draws).
    """
    azimuth = rng.uniform(0.0, 2 * np.pi, size=count)
    turn = rng.uniform(-turn_range_rad, turn_range_rad, size=count) if turn_range_rad > 0 else np.zeros(count)
    return orientations(geometry, np.full(count, geometry.max_tilt_rad), azimuth, turn, bRe_home)


def poses_at_hole(geometry: Geometry, bRe: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
    """``bMe`` (K, 4, 4) of orientations (K, 3, 3) with ``e_t + Delta`` at the hole.

    Parameters
    ----------
    offsets : ndarray, shape (K, 3) or (3,), optional
        ``Delta`` in the end-effector frame, m (default zero).
    """
    bRe = np.asarray(bRe, dtype=float).reshape(-1, 3, 3)
    points = geometry.tooltip_nominal + (np.zeros(3) if offsets is None else np.asarray(offsets, dtype=float))
    points = np.broadcast_to(points, (len(bRe), 3))
    return se3.make_pose(bRe, geometry.hole_in_base - np.einsum("kij,kj->ki", bRe, points))


def fused_data(geometry: Geometry, bMe: np.ndarray, offsets: np.ndarray | None = None) -> FusedData:
    """What the fused estimate would see at the nominal camera and part: ``cMo`` of each pose."""
    bMe = np.asarray(bMe, dtype=float).reshape(-1, 4, 4)
    cMo = se3.inverse(bMe @ geometry.eMc) @ geometry.bMo
    points = geometry.tooltip_nominal + (np.zeros(3) if offsets is None else np.asarray(offsets, dtype=float))
    return FusedData(bMe, cMo, np.broadcast_to(points, (len(bMe), 3)).copy(), np.asarray(geometry.hole_in_part))


def pose_informations(geometry: Geometry, bMe: np.ndarray, noise: Noise,
                      offsets: np.ndarray | None = None) -> np.ndarray:
    """Information ``J_i^T S_i^-1 J_i`` (K, 12, 12) on ``[xi, eta]`` of one measurement at each pose."""
    data = fused_data(geometry, bMe, offsets)
    jac = jacobians(geometry.eMc, geometry.bMo, data)
    weights = np.linalg.inv(residual_covariances(geometry.eMc, data, noise.fused))
    return fisher_information(jac, weights, each=True)


def criterion(total_information: np.ndarray, prior_information: np.ndarray) -> np.ndarray:
    """The design criterion ``f`` (...,) of total informations (..., 12, 12); lower is better."""
    covariance = np.linalg.inv(total_information)
    rotation = np.trace(covariance[..., 3:6, 3:6], axis1=-2, axis2=-1)
    translation = np.trace(covariance[..., :3, :3], axis1=-2, axis2=-1)
    prior_variance = 1.0 / np.diag(prior_information)
    return rotation / prior_variance[3:].mean() + TRANSLATION_WEIGHT * translation / prior_variance[:3].mean()


def _better(new: float, old: float) -> bool:
    """A relative improvement of the (positive) criterion beyond rounding."""
    return new < old * (1 - 1e-12)


def choose_poses(infos: np.ndarray, count: int, prior_information: np.ndarray, *,
                 allowed: np.ndarray | None = None, start: np.ndarray | None = None,
                 random_starts: int = 4, seed: int = 0, max_sweeps: int = 20) -> np.ndarray:
    """Indices (count,) of the candidates that minimise :func:`criterion`.

    Parameters
    ----------
    infos : ndarray, shape (K, 12, 12)
        :func:`pose_informations` of the candidates.
    count : int
        Number of poses, >= 1 (a candidate may be chosen more than once).
    prior_information : ndarray, shape (6, 6)
    allowed : ndarray of bool, shape (K,), optional
        Candidates that may be chosen (e.g. the reachable ones); all by default.
    start : ndarray of int, shape (count,), optional
        An extra start (a previous design); its disallowed entries are replaced greedily.
    random_starts, seed, max_sweeps : int
        Seeded random starts besides the greedy one; exchange sweeps cap.

    Raises
    ------
    ValueError
        When no candidate is allowed.
    """
    allowed = np.ones(len(infos), dtype=bool) if allowed is None else np.asarray(allowed, dtype=bool)
    if not allowed.any():
        raise ValueError("no candidate pose is allowed")
    base = with_prior(np.zeros(infos.shape[1:]), prior_information)
    cost = lambda totals: criterion(totals, prior_information)  # noqa: E731
    starts = [greedy(infos, count, base, cost, allowed)]
    if start is not None:
        kept = np.array([k for k in start if allowed[k]], dtype=int)
        fill = greedy(infos, count - len(kept), base, cost, allowed) if len(kept) < count else []
        starts.append(np.concatenate([kept, np.asarray(fill, dtype=int)]))
    rng = np.random.default_rng(seed)
    pool = np.flatnonzero(allowed)
    starts += [rng.choice(pool, size=count) for _ in range(random_starts)]
    return best_design(infos, starts, base, cost, _better, allowed, max_sweeps)[0]


def predict(geometry: Geometry, bMe: np.ndarray, noise: Noise, offsets: np.ndarray | None = None) -> PredictedStd:
    """Predicted per-axis std of the fused calibration with measurements at poses ``bMe`` (N, 4, 4).

    Returns
    -------
    PredictedStd
        End-effector frame; see the module docstring for the tooltip.
    """
    bMe = np.asarray(bMe, dtype=float).reshape(-1, 4, 4)
    count = len(bMe)
    deltas = np.zeros((count, 3)) if offsets is None else np.broadcast_to(np.asarray(offsets, float), (count, 3))
    information = pose_informations(geometry, bMe, noise, deltas).sum(axis=0)
    covariance = np.linalg.inv(with_prior(information, noise.prior_information))[:6, :6]
    unobservable = _unobservable(information, noise.prior_information, geometry, deltas)
    translation, rotation = se3.covariances_in_parent(geometry.eMc, covariance)
    data = fused_data(geometry, bMe, deltas)
    holes_c = se3.transform_points(data.cMo, geometry.hole_in_part)
    hole_only = localization_covariances(data.cMo, geometry.hole_in_part, noise.localization)
    tooltip = estimate_tooltip(geometry.eMc, covariance, holes_c, hole_only, deltas, np.ones(count, dtype=bool),
                               geometry.tooltip_nominal, noise.offset_resolution_m)
    return PredictedStd(np.sqrt(np.diag(rotation)), np.sqrt(np.diag(translation)),
                        np.sqrt(np.diag(tooltip.covariance)), covariance, tooltip.covariance, unobservable)


def _unobservable(information: np.ndarray, prior_information: np.ndarray, geometry: Geometry,
                  offsets: np.ndarray) -> list[Direction]:
    """The camera directions the poses leave to the prior, described for a robot-pose plan."""
    camera = schur_complement(information, np.arange(6))
    directions = unobservable_directions(camera, prior_information, geometry.eMc, geometry.tooltip_nominal + offsets)
    for d in directions:
        d.description = describe_direction(d, "plan more poses", carrier="the poses", verb="would not be determined")
    return directions


def tilt_angles(geometry: Geometry, bMe: np.ndarray) -> np.ndarray:
    """Angle (N,) between the tooltip axis of each pose and the approach, rad."""
    axes = np.einsum("nij,j->ni", np.asarray(bMe)[:, :3, :3], geometry.tooltip_axis)
    return np.arccos(np.clip(axes @ geometry.approach_in_base, -1.0, 1.0))
