"""Seeded Monte Carlo of calibration accuracy against the Bayesian Cramér-Rao bound.

Used by ``bench/accuracy.py`` (many trials) and by the tests (fewer trials, same seeds; pytest puts ``bench/`` on
the import path, pyproject.toml). Not part of the package: nothing in ``src/`` imports it.

Per trial the truth is drawn from the prior (:func:`camtip.simulate.simulate`), so the
bound is Bayesian (Van Trees): ``B = (I(truth) + Lambda)^-1`` with ``I`` the Fisher
information of the good measurements at the true camera pose and ``Lambda`` the prior
information; the RMS bound over trials is ``sqrt(mean(trace(B_block)))``.

Errors: rotation, the angle of ``R_est^T R_true``; translation, ``|t_est - t_true|`` of
``eMc`` (m); tooltip, ``|tooltip_est - tooltip_true|`` (m). NEES is
``xi^T C^-1 xi`` with ``xi = log(inverse(eMc_est) @ eMc_true)`` and ``C`` the reported
covariance: 6 on average when the covariance is honest.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from baselines import kabsch_fit, plain_gauss_newton
from camtip import se3
from camtip.calibration import calibrate
from camtip.noise import hole_covariances
from camtip.simulate import Scenario, Simulation, simulate

METHODS = ("plain_gn", "kabsch", "camtip")


def bayesian_bound(simulation: Simulation) -> np.ndarray:
    """Van Trees bound (6, 6) on ``xi`` given the design, from the good measurements only."""
    setup, measurements = simulation.setup, simulation.measurements
    good = np.ones(len(measurements), dtype=bool)
    good[simulation.outliers] = False
    points_e = setup.tooltip_nominal + measurements.offsets[good]
    jacobians = se3.inverse_point_jacobian(se3.transform_points(se3.inverse(simulation.eMc_true), points_e))
    weights = np.linalg.inv(hole_covariances(measurements.cMo[good], setup.hole_in_part,
                                             setup.localization_noise, setup.offset_resolution_m))
    information = np.einsum("nij,nik,nkl->jl", jacobians, weights, jacobians) + setup.prior_information
    return np.linalg.inv(information)


@dataclass
class Evaluation:
    """Squared errors per trial and method, bounds, NEES and outlier detection figures."""

    scenario: Scenario
    rotation2: dict[str, list[float]] = field(default_factory=lambda: {m: [] for m in METHODS})
    translation2: dict[str, list[float]] = field(default_factory=lambda: {m: [] for m in METHODS})
    tooltip2: dict[str, list[float]] = field(default_factory=lambda: {m: [] for m in METHODS})
    bound_rotation2: list[float] = field(default_factory=list)
    bound_translation2: list[float] = field(default_factory=list)
    nees: list[float] = field(default_factory=list)
    true_positives: int = 0
    false_positives: int = 0
    false_negatives: int = 0
    unobservable_counts: list[int] = field(default_factory=list)

    @staticmethod
    def _rms(values) -> float:
        return float(np.sqrt(np.mean(values)))

    def rms(self, method: str, quantity: str) -> float:
        """RMS error of ``method`` for ``quantity`` in {'rotation', 'translation', 'tooltip'} (rad, m)."""
        return self._rms(getattr(self, quantity + "2")[method])

    def bound(self, quantity: str) -> float:
        """RMS Bayesian bound for 'rotation' (rad) or 'translation' (m)."""
        return self._rms(getattr(self, "bound_" + quantity + "2"))

    def ratio_standard_error(self, method: str, quantity: str) -> float:
        """Standard error of ``rms / bound`` from the trial-to-trial spread of the squared errors."""
        values = np.asarray(getattr(self, quantity + "2")[method])
        relative = np.std(values, ddof=1) / (np.mean(values) * np.sqrt(len(values))) / 2.0
        return float(relative * self.rms(method, quantity) / self.bound(quantity))

    @property
    def mean_nees(self) -> float:
        return float(np.mean(self.nees))

    @property
    def recall(self) -> float:
        found = self.true_positives + self.false_negatives
        return float("nan") if found == 0 else self.true_positives / found

    @property
    def precision(self) -> float:
        flagged = self.true_positives + self.false_positives
        return float("nan") if flagged == 0 else self.true_positives / flagged

    def unobservable_share(self, at_least: int) -> float:
        """Share of trials with at least ``at_least`` unobservable directions."""
        return float(np.mean(np.asarray(self.unobservable_counts) >= at_least))


def _record(evaluation: Evaluation, method: str, eMc: np.ndarray, tooltip: np.ndarray, simulation: Simulation):
    rotation = se3.rotation_angle(eMc[:3, :3].T @ simulation.eMc_true[:3, :3])
    evaluation.rotation2[method].append(float(rotation**2))
    evaluation.translation2[method].append(float(np.sum((eMc[:3, 3] - simulation.eMc_true[:3, 3]) ** 2)))
    evaluation.tooltip2[method].append(float(np.sum((tooltip - simulation.tooltip_true) ** 2)))


def evaluate(scenario: Scenario, trials: int, *, seed: int = 0, methods=METHODS) -> Evaluation:
    """Run ``trials`` seeded calibrations of ``scenario`` with each method.

    Parameters
    ----------
    scenario : Scenario
    trials : int
    seed : int
        Trials are drawn from ``numpy.random.default_rng(seed)``: the same seed, the same data.
    methods : iterable of str
        Among ``'plain_gn'`` (unweighted Gauss-Newton, no prior), ``'kabsch'`` (closed form) and
        ``'camtip'``.

    Returns
    -------
    Evaluation
    """
    rng = np.random.default_rng(seed)
    evaluation = Evaluation(scenario)
    for _ in range(trials):
        simulation = simulate(scenario, rng)
        setup, measurements = simulation.setup, simulation.measurements
        points_e = setup.tooltip_nominal + measurements.offsets
        holes_c = se3.transform_points(measurements.cMo, setup.hole_in_part)
        bound = bayesian_bound(simulation)
        evaluation.bound_rotation2.append(float(np.trace(bound[3:, 3:])))
        evaluation.bound_translation2.append(float(np.trace(bound[:3, :3])))
        for method in methods:
            if method == "camtip":
                result = calibrate(measurements, setup)
                xi = se3.log_se3(se3.inverse(result.camera.aMb) @ simulation.eMc_true)
                evaluation.nees.append(float(xi @ np.linalg.solve(result.camera.covariance, xi)))
                flagged, truth = set(result.diagnostics.outliers), set(simulation.outliers.tolist())
                evaluation.true_positives += len(flagged & truth)
                evaluation.false_positives += len(flagged - truth)
                evaluation.false_negatives += len(truth - flagged)
                evaluation.unobservable_counts.append(len(result.diagnostics.unobservable))
                _record(evaluation, method, result.camera.aMb, result.tooltip.in_end_effector, simulation)
                continue
            if method == "plain_gn":
                eMc = plain_gauss_newton(points_e, holes_c, setup.eMc_nominal)
            elif method == "kabsch":
                eMc = kabsch_fit(points_e, holes_c)
            else:
                raise ValueError(f"expected a method among {METHODS}, got {method!r}")
            _record(evaluation, method, eMc, se3.transform_points(eMc, holes_c.mean(axis=0)), simulation)
    return evaluation


def design_spread(design: np.ndarray, setup, trials: int, rng: np.random.Generator):
    """Per-axis std of simulated calibrations of an offset design, end-effector frame.

    Each trial draws a true camera from the prior, one tool orientation per measurement and
    the localisation noise; the true offset lies within +-0.5 mm of the design value (the
    operator sets the 1 mm slider to it).

    Returns
    -------
    rotation_rad, translation_m, tooltip_m : ndarray, shape (3,)
    """
    rotation, translation, tooltip = [], [], []
    for _ in range(trials):
        true = design + rng.uniform(-5e-4, 5e-4, size=design.shape)
        simulation = simulate(Scenario(len(design), offsets=true), rng, setup)
        result = calibrate(simulation.measurements, setup)
        error = se3.log_se3(se3.inverse(result.camera.aMb) @ simulation.eMc_true)
        rotation.append(result.camera.aMb[:3, :3] @ error[3:])
        translation.append(simulation.eMc_true[:3, 3] - result.camera.aMb[:3, 3])
        tooltip.append(result.tooltip.in_end_effector - simulation.tooltip_true)
    return [np.std(v, axis=0, ddof=1) for v in (rotation, translation, tooltip)]


@dataclass
class PoseSpread:
    """Errors of simulated fused calibrations along robot poses (:func:`robot_pose_spread`).

    Attributes
    ----------
    rotation_rad, translation_m, tooltip_m : ndarray, shape (T, 3)
        Per trial: the camera rotation error (rotation vector, end-effector frame), the
        camera translation error and the tooltip error (end-effector frame), estimate minus truth.
    rejected : ndarray of bool, shape (T,)
        Trials in which the calibration rejected at least one (good) measurement.
    """

    rotation_rad: np.ndarray
    translation_m: np.ndarray
    tooltip_m: np.ndarray
    rejected: np.ndarray

    def rms(self, quantity: str, *, kept_all: bool = False) -> float:
        """RMS norm of the errors of ``quantity`` ('rotation', 'translation', 'tooltip').

        ``kept_all``: only over the trials in which every measurement was kept.
        """
        errors = {"rotation": self.rotation_rad, "translation": self.translation_m, "tooltip": self.tooltip_m}[quantity]
        if kept_all:
            errors = errors[~self.rejected]
        return float(np.sqrt(np.mean(np.sum(errors**2, axis=1))))

    def rms_relative_standard_error(self, quantity: str, *, kept_all: bool = False) -> float:
        """Standard error of :meth:`rms`, relative to it (from the spread of the squared errors)."""
        errors = {"rotation": self.rotation_rad, "translation": self.translation_m, "tooltip": self.tooltip_m}[quantity]
        if kept_all:
            errors = errors[~self.rejected]
        squared = np.sum(errors**2, axis=1)
        return float(np.std(squared, ddof=1) / (np.mean(squared) * np.sqrt(len(squared))) / 2.0)


def robot_pose_spread(poses, setup, bMo, trials: int, rng: np.random.Generator, *,
                      part_std: tuple[float, float] = (0.0, 0.0)) -> PoseSpread:
    """Seeded Monte Carlo of fused calibrations (:func:`camtip.calibrate` with ``bMe``) along robot poses.

    Parameters
    ----------
    poses : ndarray, shape (N, 4, 4), or callable
        The end-effector poses in the base, the same every trial (a plan), or a function
        ``rng -> (N, 4, 4)`` drawing new ones each trial (random orientations).
    setup : Setup
        Nominal geometry, prior and noise (localisation, robot, slider).
    bMo : ndarray, shape (4, 4)
        The nominal part in the base.
    trials : int
    rng : numpy.random.Generator
    part_std : (float, float)
        1-sigma translation (m) and rotation (rad) of the true part around ``bMo`` (a right
        twist, drawn each trial): the part is never exactly where the plan assumed, so the
        offsets that align the tooltip are not exactly zero and their rounding to the slider
        step is a real error.

    Returns
    -------
    PoseSpread
    """
    from camtip.simulate import simulate_at_poses

    rotation, translation, tooltip, rejected = [], [], [], []
    for _ in range(trials):
        bMe = poses(rng) if callable(poses) else poses
        sigma = np.array([part_std[0]] * 3 + [part_std[1]] * 3)
        bMo_true = bMo @ se3.exp_se3(rng.normal(size=6) * sigma) if np.any(sigma > 0) else bMo
        simulation = simulate_at_poses(bMe, setup, bMo_true, rng)
        result = calibrate(simulation.measurements, setup)
        error = se3.log_se3(se3.inverse(simulation.eMc_true) @ result.camera.aMb)
        rotation.append(simulation.eMc_true[:3, :3] @ error[3:])
        translation.append(result.camera.aMb[:3, 3] - simulation.eMc_true[:3, 3])
        tooltip.append(result.tooltip.in_end_effector - simulation.tooltip_true)
        rejected.append(bool(result.diagnostics.outliers))
    return PoseSpread(np.array(rotation), np.array(translation), np.array(tooltip), np.array(rejected))


SCENARIOS = {
    "12 offsets +-60 mm (3D)": Scenario(12, 0.06, "box"),
    "4 offsets +-15 mm (original procedure)": Scenario(4, 0.015, "box"),
    "6 offsets on a line": Scenario(6, 0.06, "line"),
    "4 in the same hole": Scenario(4, 0.015, "same"),
    "12 with 2 gross errors": Scenario(12, 0.06, "box", gross_errors=2),
}
"""The scenarios of the estimation issue, in its order."""
