"""Plan the offsets before measuring: predicted posterior and a D-optimal design. Pure math.

The measurement model is the one :mod:`camtip.estimation.points` defines: for offset ``Delta_i``

    r_i = inverse(eMc) @ (e_t + Delta_i) - cMo_i @ o_h,    J_i = [-I, [q_i]x],
    q_i = cMe @ (e_t + Delta_i)                             (camera frame)

w.r.t. the right perturbation ``xi = [v, w]`` of ``eMc``. Its Fisher information is
``H = sum_i J_i^T W_i J_i`` with ``W_i`` the inverse of the residual covariance of
:func:`camtip.noise.hole_covariances`. That covariance depends on the part orientation
``cRo_i`` through the lever arm ``cRo_i @ o_h``; before measuring ``cRo_i`` is unknown, so the
planner uses its *expected* weight: ``W_bar = mean_k inverse(Sigma(cRo_k))`` over a fixed
grid of orientations of the tool pointing down at the hole, tilted by ``tilt_rad`` about
every horizontal azimuth and turned within +-45 deg about the tool axis (the geometry of
:func:`camtip.simulate.simulate`). Because ``J_i`` does not depend on the orientation,
``sum_i J_i^T W_bar J_i`` is exactly the expected information.

The predicted posterior covariance of ``xi`` is the expected posterior covariance
``E[inverse(H_k + Lambda)]`` (``Lambda`` the prior information), averaged over seeded draws
``k`` of one orientation per measurement from that distribution. It is larger than
``inverse(E[H] + Lambda)`` (Jensen): for 4 measurements of the cell by about 15%, which is
what a Monte Carlo of calibrations shows (``tests/test_design.py``, ``bench/plan.py``).

A D-optimal design maximises ``log det(E[H] + Lambda)`` over ``N`` offsets in the slider
box, by coordinate exchange on a grid of candidate offsets from several seeded starts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import se3
from ..model import Setup
from ..noise import hole_covariances, localization_covariances
from .exchange import best_design
from .information import fisher_information
from ..estimation.observability import Direction, unobservable_directions
from ..estimation.tooltip import estimate_tooltip

SLIDER_RANGE_M = 0.1
"""The widget's sliders span +-0.1 m per axis (the calibration widget's)."""
DEFAULT_TILT_RAD = np.deg2rad(25.0)
"""Tilt of the tool away from pointing straight down, as in :class:`camtip.simulate.Scenario`."""


@dataclass
class Prediction:
    """Predicted posterior of a calibration with given offsets, before measuring.

    Attributes
    ----------
    offsets : ndarray, shape (N, 3)
        ``Delta_i``, end-effector frame, m.
    data_information, prior_information : ndarray, shape (6, 6)
        Expected information on ``xi = [v, w]`` (camera frame) from the data and from the prior.
    covariance : ndarray, shape (6, 6)
        Expected posterior covariance of ``xi`` (m, rad): ``E[inverse(H_k + prior)]`` over
        draws of the part orientations.
    camera_rotation_std_rad, camera_translation_std_m : ndarray, shape (3,)
        Per-axis 1-sigma of the camera rotation and translation, end-effector frame.
    tooltip_std_m : ndarray, shape (3,)
        Per-axis 1-sigma of the tooltip, end-effector frame.
    unobservable : list of Direction
        Directions the data would leave undetermined (the 1/4 rule of docs/how-it-works.md).
    log_det : float
        ``log det(data + prior)``, the D-criterion (information in m^-2 and rad^-2).
    """

    offsets: np.ndarray
    data_information: np.ndarray
    prior_information: np.ndarray
    covariance: np.ndarray
    camera_rotation_std_rad: np.ndarray
    camera_translation_std_m: np.ndarray
    tooltip_std_m: np.ndarray
    unobservable: list[Direction]
    log_det: float


def planning_orientations(tilt_rad: float = DEFAULT_TILT_RAD, azimuths: int = 12, turns: int = 5) -> np.ndarray:
    """oRe (K, 3, 3): tool axis (z of e) pointing down, tilted about each azimuth, turned.

    A deterministic grid over the distribution :func:`camtip.simulate.simulate` draws from:
    azimuth uniform over a turn, turn about the tool axis uniform within +-pi/4.
    """
    down = se3.exp_so3(np.array([np.pi, 0.0, 0.0]))
    azimuth = np.arange(azimuths) * 2 * np.pi / azimuths
    turn = (np.arange(turns) + 0.5) / turns * (np.pi / 2) - np.pi / 4
    azimuth, turn = (a.ravel() for a in np.meshgrid(azimuth, turn))
    tilt_axes = np.column_stack([np.cos(azimuth), np.sin(azimuth), np.zeros_like(azimuth)])
    tilts = se3.exp_so3(tilt_axes * tilt_rad)
    twists = se3.exp_so3(np.column_stack([np.zeros((len(turn), 2)), turn]))
    return tilts @ down @ twists


def sample_orientations(shape: tuple[int, ...], tilt_rad: float, rng: np.random.Generator) -> np.ndarray:
    """oRe (*shape, 3, 3) drawn from the distribution of :func:`planning_orientations`.

    The tool axis (z of ``e``) points down, tilted by ``tilt_rad`` about a horizontal axis
    of uniform azimuth and turned about itself uniformly within +-pi/4: the orientations
    :func:`camtip.simulate.simulate` draws. Draws the azimuths, then the turns, from ``rng``.
    """
    count = int(np.prod(shape))
    down = se3.exp_so3(np.array([np.pi, 0.0, 0.0]))
    azimuth = rng.uniform(0.0, 2 * np.pi, size=count)
    tilt_axes = np.column_stack([np.cos(azimuth), np.sin(azimuth), np.zeros(count)])
    turn = rng.uniform(-np.pi / 4, np.pi / 4, size=count)
    twists = se3.exp_so3(np.column_stack([np.zeros((count, 2)), turn]))
    return (se3.exp_so3(tilt_axes * tilt_rad) @ down @ twists).reshape(*shape, 3, 3)


def _orientation_covariances(setup: Setup, oRe: np.ndarray, *, include_slider: bool = True) -> np.ndarray:
    """Residual covariance (..., 3, 3) per orientation, camera frame, m^2 (the hole's alone without the slider)."""
    shape = oRe.shape[:-2]
    oRe = oRe.reshape(-1, 3, 3)
    cRo = np.swapaxes(oRe @ setup.eMc_nominal[:3, :3], -1, -2)
    cMo = se3.make_pose(cRo, np.zeros(3))
    if include_slider:
        covariances = hole_covariances(cMo, setup.hole_in_part, setup.localization_noise, setup.offset_resolution_m)
    else:
        covariances = localization_covariances(cMo, setup.hole_in_part, setup.localization_noise)
    return covariances.reshape(*shape, 3, 3)


def expected_weight(setup: Setup, tilt_rad: float = DEFAULT_TILT_RAD) -> tuple[np.ndarray, np.ndarray]:
    """Expected weight ``W_bar`` (3, 3, 1/m^2) and mean hole covariance (3, 3, m^2, no slider).

    Raises
    ------
    ValueError
        When the setup has no ``localization_noise`` (the caller supplies one).
    """
    if setup.localization_noise is None:
        raise ValueError("planning needs a localization noise model")
    orientations = planning_orientations(tilt_rad)
    weight = np.linalg.inv(_orientation_covariances(setup, orientations)).mean(axis=0)
    return weight, _orientation_covariances(setup, orientations, include_slider=False).mean(axis=0)


def _jacobians(offsets: np.ndarray, setup: Setup) -> np.ndarray:
    points_c = se3.transform_points(se3.inverse(setup.eMc_nominal), setup.tooltip_nominal + offsets)
    return se3.inverse_point_jacobian(points_c)


def data_information(offsets: np.ndarray, setup: Setup, weight: np.ndarray) -> np.ndarray:
    """Expected information (6, 6) on ``xi`` of measurements at ``offsets`` (N, 3), m."""
    return fisher_information(_jacobians(offsets, setup), weight)


def expected_covariance(offsets: np.ndarray, setup: Setup, *, tilt_rad: float = DEFAULT_TILT_RAD,
                        draws: int = 256, seed: int = 0) -> np.ndarray:
    """``E[inverse(H_k + Lambda)]`` (6, 6) over ``draws`` seeded draws of the orientations."""
    oRe = sample_orientations((draws, len(offsets)), tilt_rad, np.random.default_rng(seed))
    weights = np.linalg.inv(_orientation_covariances(setup, oRe))
    informations = fisher_information(_jacobians(offsets, setup), weights)
    return np.linalg.inv(informations + setup.prior_information).mean(axis=0)


def predict(offsets: np.ndarray, setup: Setup, *, tilt_rad: float = DEFAULT_TILT_RAD,
            draws: int = 256, seed: int = 0) -> Prediction:
    """Predict the posterior std of the camera pose and the tooltip for these offsets.

    Parameters
    ----------
    offsets : ndarray, shape (N, 3)
        ``Delta_i``, end-effector frame, m.
    setup : Setup
        Nominal geometry, prior and a localisation noise model (required).
    tilt_rad : float
        Tilt of the tool at each measurement (sets the expected lever-arm noise).
    draws, seed : int
        Orientation draws for the expected posterior covariance, and their seed.

    Returns
    -------
    Prediction
        Standard deviations per axis of the end-effector frame.
    """
    offsets = np.asarray(offsets, dtype=float).reshape(-1, 3)
    weight, hole_only = expected_weight(setup, tilt_rad)
    data_info = data_information(offsets, setup, weight)
    prior_info = setup.prior_information
    covariance = expected_covariance(offsets, setup, tilt_rad=tilt_rad, draws=draws, seed=seed)
    eMc = setup.eMc_nominal
    translation_cov, rotation_cov = se3.covariances_in_parent(eMc, covariance)
    points_e = setup.tooltip_nominal + offsets
    holes_c = se3.transform_points(se3.inverse(eMc), points_e)
    tooltip = estimate_tooltip(eMc, covariance, holes_c, np.broadcast_to(hole_only, (len(offsets), 3, 3)),
                               offsets, np.ones(len(offsets), dtype=bool), setup.tooltip_nominal,
                               setup.offset_resolution_m)
    unobservable = unobservable_directions(data_info, prior_info, eMc, points_e)
    return Prediction(
        offsets=offsets, data_information=data_info, prior_information=prior_info, covariance=covariance,
        camera_rotation_std_rad=np.sqrt(np.diag(rotation_cov)),
        camera_translation_std_m=np.sqrt(np.diag(translation_cov)),
        tooltip_std_m=np.sqrt(np.diag(tooltip.covariance)),
        unobservable=unobservable, log_det=float(np.linalg.slogdet(data_info + prior_info)[1]))


def candidate_grid(half_range_m: float = SLIDER_RANGE_M, step_m: float = 0.01) -> np.ndarray:
    """Candidate offsets (K, 3): a cubic grid over ``[-half_range, half_range]^3``, corners included."""
    count = int(round(half_range_m / step_m))
    axis = np.linspace(-half_range_m, half_range_m, 2 * count + 1)
    return np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)


def _point_information(offsets: np.ndarray, setup: Setup, weight: np.ndarray) -> np.ndarray:
    """Information (K, 6, 6) of one measurement at each offset."""
    return fisher_information(_jacobians(offsets, setup), weight, each=True)


def _minus_log_det(informations: np.ndarray) -> np.ndarray:
    return -np.linalg.slogdet(informations)[1]


def _better_log_det(new: float, old: float) -> bool:
    return new < old - 1e-9


def d_optimal_design(
    count: int,
    setup: Setup,
    *,
    tilt_rad: float = DEFAULT_TILT_RAD,
    half_range_m: float = SLIDER_RANGE_M,
    grid_step_m: float = 0.01,
    starts: int = 8,
    seed: int = 0,
    max_sweeps: int = 20,
) -> np.ndarray:
    """Offsets (count, 3) maximising ``log det(H + Lambda)`` within the slider box.

    Coordinate exchange: from each of ``starts`` seeded random picks of grid points, each
    measurement in turn moves to the candidate that most raises the criterion, until a
    sweep changes nothing. The best design over the starts is returned, sorted so that the
    operator's sequence is stable (lexicographic on x, y, z).

    Parameters
    ----------
    count : int
        Number of measurements, >= 1.
    setup : Setup
    tilt_rad : float
    half_range_m, grid_step_m : float
        The box ``+-half_range`` per axis and the spacing of the candidate grid, m.
    starts, seed, max_sweeps : int
        Multistart size, its seed (the same inputs give the same design) and sweep cap.

    Returns
    -------
    ndarray, shape (count, 3)
        End-effector frame, m, on the candidate grid.
    """
    weight, _ = expected_weight(setup, tilt_rad)
    candidates = candidate_grid(half_range_m, grid_step_m)
    infos = _point_information(candidates, setup, weight)
    prior = setup.prior_information
    rng = np.random.default_rng(seed)
    picks = [rng.choice(len(candidates), size=count, replace=count > len(candidates)) for _ in range(starts)]
    best_choice, _ = best_design(infos, picks, prior, _minus_log_det, _better_log_det, max_sweeps=max_sweeps)
    design = candidates[best_choice]
    return design[np.lexsort(design.T[::-1])]
