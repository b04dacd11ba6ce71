"""Is the board's scale right? The robot's metric motion tests the board poses' scale.

Frames: ``c`` camera, ``o`` target (board). A board pose ``cMo_i`` from the images carries
two scales the robot can check:

- the **square size**: a board whose squares are ``k`` times the size given sits ``k`` times
  as far, ``t_co -> k t_co`` (every component; the rotation is unchanged);
- the **focal length**: PnP with ``fx, fy`` ``1/k`` times the true ones puts the board
  ``1/k`` times as deep, to first order: the true depth is ``k`` times the depth given, the
  lateral position (``(u - cx) z / fx``) unchanged; so ``fx_true = k fx``. The depth is taken
  along :func:`line_of_sight`, the mean direction of the boards (the optical axis whatever the
  camera frame's convention).

A hand-eye block set (eye-in-hand or eye-to-hand) has the residual ``r_i = log(A_i cMo_i)``
with the board pose last; the scaled pose ``cMo_i(k)``, translation ``t_co_i + (k - 1) s_i``,
moves by the right perturbation ``[cRo_i^T s_i dk, 0]`` when ``k`` moves by ``dk``, so

    d r_i / d k = Jr^-1(r_i) [cRo_i^T s_i; 0],

``s_i`` of the board poses given (``k = 1``): ``t_co_i`` (square) or its part along the line of
sight (focal). :class:`BoardScaleModel` adds the one unknown
``k`` (key :data:`SQUARE_SCALE` or :data:`DEPTH_SCALE`) to such a block set; the test of
``k = 1`` is Rao's score test of :func:`camtip.estimation.consistency.score_test` at the fit
(it needs nothing refitted, and with the noise estimated from the residuals it is the
``n R^2`` form: the share of the residual cost that freeing the scale would explain), and
the value the data indicate is the Gauss-Newton fit of ``k`` from there, its ± from the
information with the variance factor of that fit when the noise was estimated.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import se3
from .consistency import ScoreTest, score_test
from .solver import Fit, Prior, Values, gauss_newton, layout_of, normal_equations, pinv_solve, vector_kind

SQUARE_SCALE = "square_scale"
"""Key of the board's scale: the true square is ``k`` times the square given."""
DEPTH_SCALE = "depth_scale"
"""Key of the depth scale: the true board depth is ``k`` times that of the board poses (``fx_true = k fx``)."""
SCALE_TEST_P = 1e-3
"""A scale test fails below this p-value (with two scales tested, at most 2 false alarms in 1000 good fits
when the noise model holds; tests/test_board_scale.py measures the rate on simulated correct data)."""
SCALE_ITERATIONS = 10
"""Gauss-Newton iterations of the scale-free fit from the fit (a figure of the value indicated, not a new estimate)."""


class BoardScaleModel:
    """A hand-eye block set with the board poses' translation (or depth) scaled by one unknown ``k``.

    Parameters
    ----------
    inner : NoisyBlockSet
        A block set whose residual is ``log(A_i cMo_i)`` (6 rows) and which has ``board_poses``
        (N, 4, 4) and ``with_board_poses(cMo)``: :class:`camtip.estimation.fused.RobotPoseModel`
        without holes, :class:`camtip.estimation.eye_to_hand.EyeToHandModel`.
    key : str
        :data:`SQUARE_SCALE` or :data:`DEPTH_SCALE`.
    """

    def __init__(self, inner, key: str):
        if key not in SCALES:
            raise ValueError(f"expected a scale key among {sorted(SCALES)}, got {key!r}")
        self.inner, self.key = inner, key
        self.keys = (*inner.keys, key)
        self.kinds = (*inner.kinds, vector_kind(1))
        self.residual_size = inner.residual_size
        self.minimal_subset = inner.minimal_subset
        self.subset_iterations = inner.subset_iterations
        self.state_dependent_noise = inner.state_dependent_noise
        self._scaled = scaled_translations(inner.board_poses, key)

    def __len__(self) -> int:
        return len(self.inner)

    def _at(self, values: Values):
        """The inner block set at the board poses scaled by ``values[key]``."""
        k = float(values[self.key][0]) if self.key in values else 1.0
        if k == 1.0:
            return self.inner
        cMo = self.inner.board_poses.copy()
        cMo[:, :3, 3] += (k - 1.0) * self._scaled
        return self.inner.with_board_poses(cMo)

    def subset(self, indices) -> "BoardScaleModel":
        return BoardScaleModel(self.inner.subset(indices), self.key)

    def start(self, guess: Values) -> Values:
        return {**self.inner.start(guess), self.key: np.asarray(guess.get(self.key, [1.0]), dtype=float)}

    def closed_form_starts(self) -> list[Values]:
        return [{**start, self.key: np.ones(1)} for start in self.inner.closed_form_starts()]

    def residuals(self, values: Values) -> np.ndarray:
        return self._at(values).residuals(values)

    def jacobians(self, values: Values, r: np.ndarray) -> np.ndarray:
        inner = self._at(values)
        # cMo(k + dk) = cMo(k) @ [I, cRo^T s dk]: a right translation of the board pose, the residual's last factor
        twist = np.zeros((len(r), 6))
        twist[:, :3] = np.einsum("nji,nj->ni", inner.board_poses[:, :3, :3], self._scaled)
        column = np.einsum("nij,nj->ni", se3.right_jacobian_inverse(r[:, :6]), twist)
        return np.concatenate([inner.jacobians(values, r), column[:, :, None]], axis=2)

    def covariances(self, values: Values) -> np.ndarray:
        return self._at(values).covariances(values)

    def group_covariances(self, values: Values) -> dict[str, np.ndarray]:
        return self._at(values).group_covariances(values)

    def with_noise_scales(self, scales: dict[str, float]) -> "BoardScaleModel":
        return BoardScaleModel(self.inner.with_noise_scales(scales), self.key)


def scaled_translations(cMo: np.ndarray, key: str) -> np.ndarray:
    """``s_i`` (N, 3), camera frame, m: what one unit of the scale ``key`` adds to each board translation."""
    translation = np.asarray(cMo, dtype=float)[:, :3, 3]
    if key == SQUARE_SCALE:
        return translation.copy()
    sight = line_of_sight(cMo)
    return np.outer(translation @ sight, sight)


def line_of_sight(cMo: np.ndarray) -> np.ndarray:
    """The unit mean direction (3,) from the camera to the board over the poses, camera frame.

    It stands for the optical axis without naming the camera frame's convention (z of an
    optical frame, x of a ROS ``camera_link``): boards seen near the image centre lie along it.
    """
    translation = np.asarray(cMo, dtype=float)[:, :3, 3]
    directions = translation / np.linalg.norm(translation, axis=1, keepdims=True)
    mean = directions.mean(axis=0)
    return mean / np.linalg.norm(mean)


SCALES = {SQUARE_SCALE: "square size", DEPTH_SCALE: "focal length"}
"""The scales tested and what in the setup each one stands for."""


@dataclass
class ScaleCheck:
    """The robot's test of one scale of the board poses.

    Attributes
    ----------
    key : str
        :data:`SQUARE_SCALE` or :data:`DEPTH_SCALE`.
    test : ScoreTest
        The score test of ``k = 1`` at the fit.
    value : float
        ``k`` the data indicate (the scale-free fit from the fit).
    std : float
        Its 1-sigma uncertainty.
    camera_per_unit : ndarray, shape (6,)
        How far a unit of ``k`` (k - 1 = 1) moves the camera estimate, as a twist of it (m, rad, the
        camera key's own frame; first order, the other unknowns refitted): times 0.01 what a
        1 % error of that scale would make of the camera, which the camera's ± does not include.
    """

    key: str
    test: ScoreTest
    value: float
    std: float
    camera_per_unit: np.ndarray

    @property
    def failed(self) -> bool:
        return self.test.p_value < SCALE_TEST_P

    @property
    def what(self) -> str:
        """What the scale stands for: ``"square size"`` or ``"focal length"``."""
        return SCALES[self.key]

    def as_dict(self) -> dict:
        """The JSON form: the scale, its ± and the test (``statistic``, ``dof``, ``p_value``, ``failed``)."""
        return {"of": self.what, "value": self.value, "std": self.std, "statistic": self.test.statistic,
                "dof": self.test.dof, "p_value": self.test.p_value, "failed": self.failed,
                "camera_shift_per_percent": (0.01 * self.camera_per_unit).tolist()}


def check_board_scales(blocks, fit: Fit, kept: np.ndarray, priors: list[Prior], *, noise_estimated: bool,
                       refit: Callable[[BoardScaleModel, Values], Fit] | None = None) -> list[ScaleCheck]:
    """The score test of each board scale at ``fit``, and the value the data indicate.

    Parameters
    ----------
    blocks : NoisyBlockSet
        The fit's block set (at the noise it was fitted with), as :class:`BoardScaleModel` takes.
    fit : Fit
        The fit of ``blocks`` on the measurements ``kept``.
    kept : ndarray of int
        The measurements used (the inliers).
    priors : list of Prior
        The fit's priors.
    noise_estimated : bool
        True when the noise scale came from these residuals: the ± of the value then takes the
        variance factor of the scale-free fit (the data cost per redundant row).
    refit : callable, optional
        ``refit(model, values)``: the fit of a failed scale with the noise estimated again, ``model``
        the :class:`BoardScaleModel` of every measurement at the fit's noise, ``values`` the start.
        A wrong scale inflates the estimated noise of the fit (mostly the robot's translation): the ±
        of the value indicated is then of that refit, not of the inflated noise.

    Returns
    -------
    list of ScaleCheck
        One per key of :data:`SCALES`.
    """
    checks = []
    for key in SCALES:
        model = BoardScaleModel(blocks, key)
        used = model.subset(kept)
        values = {**fit.values, key: np.ones(1)}
        weights = np.linalg.inv(used.covariances(values))
        test = score_test(used, values, weights, priors, (key,))
        refitted = refit is not None and test.p_value < SCALE_TEST_P
        free = refit(model, values) if refitted else gauss_newton(used, weights, values, priors,
                                                                    max_iterations=SCALE_ITERATIONS)
        variance = free.covariance(key)[0, 0]
        if noise_estimated and not refitted:
            variance *= free.data_cost / max(free.redundancy, 1.0)
        checks.append(ScaleCheck(key, test, float(free.values[key][0]), float(np.sqrt(variance)),
                                 camera_sensitivity(used, values, weights, priors, key)))
    return checks


def camera_sensitivity(model: BoardScaleModel, values: Values, weights: np.ndarray, priors: list[Prior],
                       key: str) -> np.ndarray:
    """``d camera / d k`` (6,): the camera's twist per unit of the scale ``key``, every other unknown refitted.

    ``-(H_xx^-1 H_xk)`` of the information ``H`` of ``model`` at ``values``, rows of the camera (the inner
    block set's first key): the first-order move of the least-squares estimate when ``k`` is held off 1."""
    information, prior_information, _ = normal_equations(model, values, weights, priors)
    total = information + prior_information
    layout = layout_of(model)
    scale = layout.indices((key,))
    others = np.ones(layout.size, dtype=bool)
    others[scale] = False
    rest = np.flatnonzero(others)
    full = np.zeros(layout.size)
    full[rest] = -pinv_solve(total[np.ix_(rest, rest)], total[np.ix_(rest, scale)][:, 0])
    return full[layout.slice(model.inner.keys[0])]


@dataclass(frozen=True)
class BoardUnits:
    """The setup values the board scales stand for, to name them in a message.

    Attributes
    ----------
    square_m : float or None
        The square size the board poses were computed with (``--square``), m.
    focal_px : float or None
        Their focal length ``fx``, pixels.
    """

    square_m: float | None = None
    focal_px: float | None = None
    size_name: str = "square"
    """What ``square_m`` is the side of: ``"square"``, ``"circle spacing"``, ``"tag"``, ``"marker"``."""


def _figure(value: float, std: float) -> str:
    """``27.0 ± 0.1``: one decimal, two for a ± below 0.05."""
    return f"{value:.1f} ± {std:.1f}" if std >= 0.05 else f"{value:.2f} ± {std:.2f}"


def _indicated(check: ScaleCheck, units: BoardUnits) -> str:
    """``a 27.0 ± 0.1 mm square, not 35.0`` (or the factor when the unit is not known)."""
    if check.key == SQUARE_SCALE:
        if units.square_m is None:
            return f"a board {check.value:.3f} ± {check.std:.3f} times the size given"
        given = 1e3 * units.square_m
        return f"a {_figure(given * check.value, given * check.std)} mm {units.size_name}, not {given:.1f}"
    if units.focal_px is None:
        return f"a focal length {check.value:.3f} ± {check.std:.3f} times the one given"
    given = units.focal_px
    return f"a focal length fx of {_figure(given * check.value, given * check.std)} px, not {given:.1f}"


def scale_failure(checks: list[ScaleCheck], units: BoardUnits | None = None) -> str | None:
    """Why the board poses' scale cannot be right, naming the values the data indicate; None when no test failed.

    The scale with the larger score statistic explains the residuals best and comes first; with the
    board seen straight on the two are nearly the same unknown and both are named."""
    failed = sorted((c for c in checks if c.failed), key=lambda c: -c.test.statistic)
    if not failed:
        return None
    units = units or BoardUnits()
    best = failed[0]
    named = [f"{_indicated(c, units)} (at the {SCALES[_other(c.key)]} given)" for c in failed]
    return (f"the robot's motion and the board poses disagree on their scale (score test of the {best.what}: "
            f"chi-square {best.test.statistic:.1f}, {best.test.dof} dof, p = {best.test.p_value:.1g}): the images "
            f"and the robot agree on {' or on '.join(named)} — check the square size (--square) and the "
            "intrinsics (--camera)")


def _other(key: str) -> str:
    return DEPTH_SCALE if key == SQUARE_SCALE else SQUARE_SCALE
