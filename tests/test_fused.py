"""The fused estimate (camtip.estimation.fused through camtip.calibrate)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from camtip import se3
from camtip.calibration import calibrate
from camtip.estimation.fused import (FusedData, FusedNoise, RobotPoseModel, jacobians, noise_jacobians,
                                     residual_covariances, residuals)
from camtip.estimation.solver import Prior, gauss_newton, robust_solve
from camtip.estimation.unknowns import CAMERA, TARGET


def fit_fused(data, weights, eMc_start, bMo_start, prior):
    return gauss_newton(RobotPoseModel(data, None), weights, {CAMERA: eMc_start, TARGET: bMo_start}, [prior])


def robust_fit_fused(data, noise, prior):
    return robust_solve(RobotPoseModel(data, noise), {CAMERA: prior.mean}, [prior])
from camtip.model import Measurements
from camtip.simulate import Scenario, simulate

pytestmark = pytest.mark.unit

DONE_WHEN = Scenario(measurements=4, offset_spread_m=0.015, tilt_rad=np.deg2rad(25.0), robot_poses=True)


def _data(sim) -> FusedData:
    return FusedData(sim.measurements.bMe, sim.measurements.cMo,
                     sim.setup.tooltip_nominal + sim.measurements.offsets, sim.setup.hole_in_part)


def _noise(setup) -> FusedNoise:
    return FusedNoise(setup.localization_noise, setup.robot_pose_noise, setup.offset_resolution_m)


def _random_twist(rng, scale=(0.02, 0.1)):
    return np.concatenate([rng.normal(size=3) * scale[0], rng.normal(size=3) * scale[1]])


def test_adjoint_matches_pinocchio():
    rng = np.random.default_rng(0)
    pose = se3.exp_se3(_random_twist(rng, (0.5, 1.0)))
    xi = _random_twist(rng)
    assert np.allclose(pose @ se3.exp_se3(xi), se3.exp_se3(se3.adjoint(pose) @ xi) @ pose, atol=1e-12)
    assert np.allclose(se3.adjoint(pose), pin.SE3(pose).action, atol=1e-12)


def test_jacobians_match_finite_differences_away_from_the_solution():
    rng = np.random.default_rng(1)
    sim = simulate(DONE_WHEN, rng)
    data = _data(sim)
    # A state well off the solution, so that the Jr^-1 terms of the pose residual matter.
    eMc = sim.eMc_true @ se3.exp_se3(_random_twist(rng))
    bMo = sim.bMo_true @ se3.exp_se3(_random_twist(rng))
    analytic = jacobians(eMc, bMo, data)
    step = 1e-6
    numeric = np.empty_like(analytic)
    for k in range(12):
        d = np.zeros(12)
        d[k] = step
        plus = residuals(eMc @ se3.exp_se3(d[:6]), bMo @ se3.exp_se3(d[6:]), data)
        minus = residuals(eMc @ se3.exp_se3(-d[:6]), bMo @ se3.exp_se3(-d[6:]), data)
        numeric[:, :, k] = (plus - minus) / (2 * step)
    # Central differences are exact to O(step^2 * third derivative) ~ 1e-10 here.
    assert np.abs(analytic - numeric).max() < 1e-7


def test_noise_jacobians_match_finite_differences_at_the_truth():
    rng = np.random.default_rng(2)
    sim = simulate(DONE_WHEN, rng)
    data = _data(sim)
    # Noise-free data at the truth: residuals are exactly zero there.
    data = FusedData(sim.bMo_true @ sim.oMe, se3.inverse(sim.oMe @ sim.eMc_true),
                     se3.transform_points(se3.inverse(sim.oMe), sim.setup.hole_in_part), data.hole_in_part)
    assert np.abs(residuals(sim.eMc_true, sim.bMo_true, data)).max() < 1e-9
    analytic = noise_jacobians(sim.eMc_true, data)

    def perturbed(noise):
        return FusedData(data.bMe @ se3.exp_se3(noise[:6]), data.cMo @ se3.exp_se3(noise[6:12]),
                         data.points_e + noise[12:], data.hole_in_part)

    step = 1e-6
    for k in range(15):
        d = np.zeros(15)
        d[k] = step
        numeric = (residuals(sim.eMc_true, sim.bMo_true, perturbed(d))
                   - residuals(sim.eMc_true, sim.bMo_true, perturbed(-d))) / (2 * step)
        assert np.abs(numeric - analytic[:, :, k]).max() < 1e-7, k


@pytest.mark.statistical
def test_residual_covariance_matches_sampled_noise():
    """The propagated 9x9 covariance against the residuals of simulated noise (first order)."""
    rng = np.random.default_rng(3)
    sim = simulate(DONE_WHEN, rng)
    setup = sim.setup
    # Draw the noise directly (the simulator's model), through the exact residual function.
    truth = FusedData(sim.bMo_true @ sim.oMe[:1], se3.inverse(sim.oMe[:1] @ sim.eMc_true),
                      se3.transform_points(se3.inverse(sim.oMe[:1]), setup.hole_in_part), setup.hole_in_part)
    loc, robot = setup.localization_noise, setup.robot_pose_noise
    samples = []
    for _ in range(4000):
        cMo = truth.cMo.copy()
        cMo[:, :3, 3] += rng.normal(size=3) * loc.translation_m
        cMo[:, :3, :3] = cMo[:, :3, :3] @ se3.exp_so3(rng.normal(size=3) * loc.rotation_rad)
        bMe = truth.bMe @ se3.exp_se3(rng.normal(size=6) * ([robot.translation_m] * 3 + [robot.rotation_rad] * 3))
        points = truth.points_e + rng.uniform(-0.5, 0.5, size=3) * setup.offset_resolution_m
        samples.append(residuals(sim.eMc_true, sim.bMo_true, FusedData(bMe, cMo, points, setup.hole_in_part))[0])
    model = residual_covariances(sim.eMc_true, truth, _noise(setup))[0]
    sampled = np.cov(np.array(samples).T)
    # Whitened by the model, the sample covariance of 4000 draws is I within about
    # 3 * sqrt(2 / 4000) = 0.07 per diagonal entry; 0.15 leaves room for the off-diagonal ones.
    lower = np.linalg.cholesky(model)
    whitened = np.linalg.solve(lower, np.linalg.solve(lower, sampled).T)
    assert np.abs(whitened - np.eye(9)).max() < 0.15


def _bound_at_truth(sim) -> np.ndarray:
    """Covariance of xi from the information at the truth (data + prior): the Bayesian bound."""
    data = _data(sim)
    weights = np.linalg.inv(residual_covariances(sim.eMc_true, data, _noise(sim.setup)))
    jac = jacobians(sim.eMc_true, sim.bMo_true, data)
    information = np.einsum("nji,njk,nkl->il", jac, weights, jac)
    information[:6, :6] += sim.setup.prior_information
    return np.linalg.inv(information)[:6, :6]


def _map_on_same_data(sim) -> np.ndarray:
    """The MAP optimum (all measurements trusted, started at the truth) of the same data."""
    data = _data(sim)
    weights = np.linalg.inv(residual_covariances(sim.eMc_true, data, _noise(sim.setup)))
    prior = Prior(CAMERA, sim.setup.eMc_nominal, sim.setup.prior_information)
    return fit_fused(data, weights, sim.eMc_true, sim.bMo_true, prior).values[CAMERA]


@pytest.mark.statistical
def test_done_when_rotation_rms_within_1_15_of_the_map_optimum_and_the_bound():
    """4 orientations tilted 25 deg, offsets +-15 mm, robot poses: camera rotation RMS.

    200 seeded trials. camtip's estimate is compared with the MAP optimum of the same data
    (the issue's criterion): they differ only where the gross-error test rejects a good
    measurement (1 % per measurement: about 8 of 800), which costs camtip about 8 % of RMS
    here; 1.15 is the issue's figure. The MAP itself is compared with the Bayesian bound
    (the information at the truth, data + prior): the RMS over 200 x 3 components has a
    sampling spread of about 3-4 % (heavier than Gaussian: the geometry varies per trial),
    so [0.85, 1.15] is about 4 spreads each side and catches a wrong weighting or a
    covariance that is too large.
    """
    rng = np.random.default_rng(2024)
    errors, optimum, bounds, nees = [], [], [], []
    for _ in range(200):
        sim = simulate(DONE_WHEN, rng)
        result = calibrate(sim.measurements, sim.setup)
        xi = se3.log_se3(se3.inverse(result.camera.aMb) @ sim.eMc_true)
        errors.append(xi[3:] @ xi[3:])
        best = se3.log_so3(_map_on_same_data(sim)[:3, :3].T @ sim.eMc_true[:3, :3])
        optimum.append(best @ best)
        bounds.append(np.trace(_bound_at_truth(sim)[3:, 3:]))
        if not result.diagnostics.outliers:
            nees.append(xi @ np.linalg.solve(result.camera.covariance, xi))
    rms, map_rms, bound = (np.sqrt(np.mean(x)) for x in (errors, optimum, bounds))
    assert np.degrees(bound) < 0.4  # the "about 0.3 deg" (points alone: about 2.5)
    assert rms < 1.15 * map_rms, (np.degrees(rms), np.degrees(map_rms))
    assert 0.85 * bound < map_rms < 1.15 * bound, (np.degrees(map_rms), np.degrees(bound))
    # The reported covariance is honest: mean NEES (6 dof) of ~195 trials is 6 +- 0.25
    # for Gaussian errors; 5 .. 7.2 allows for the linearisation.
    assert 5.0 < np.mean(nees) < 7.2, np.mean(nees)


@pytest.mark.statistical
def test_fused_beats_points_only_on_the_same_data():
    rng = np.random.default_rng(7)
    fused, points = [], []
    for _ in range(40):
        sim = simulate(DONE_WHEN, rng)
        m = sim.measurements
        for target, measurements in ((fused, m), (points, Measurements(m.offsets, m.cMo, m.sources))):
            result = calibrate(measurements, sim.setup)
            target.append(se3.rotation_angle(result.camera.aMb[:3, :3].T @ sim.eMc_true[:3, :3]))
    # Points alone give degrees (about 2.5), fused tenths: at least a factor 4 on 40 trials.
    assert np.sqrt(np.mean(np.square(points))) > 4 * np.sqrt(np.mean(np.square(fused)))


@pytest.mark.statistical
def test_part_in_base_is_found_with_an_honest_covariance():
    rng = np.random.default_rng(11)
    nees = []
    for _ in range(60):
        sim = simulate(DONE_WHEN, rng)
        result = calibrate(sim.measurements, sim.setup)
        eta = se3.log_se3(se3.inverse(result.target.aMb) @ sim.bMo_true)
        nees.append(eta @ np.linalg.solve(result.target.covariance, eta))
        assert result.diagnostics.outlier_dof == 9 and {k: v.shape for k, v in result.diagnostics.residuals.items()} == \
            {"hole_in_camera": (4, 3), "target_pose": (4, 6), "hole_in_base": (4, 3)}
    # chi-square 6 dof averaged over 60: 6 +- 0.45; 4.5 .. 7.8 is more than 3 spreads.
    assert 4.5 < np.mean(nees) < 7.8


@pytest.mark.statistical
def test_gross_error_is_rejected():
    scenario = Scenario(measurements=10, offset_spread_m=0.03, gross_errors=1, robot_poses=True)
    found = 0
    for seed in range(10):
        sim = simulate(scenario, np.random.default_rng(seed))
        result = calibrate(sim.measurements, sim.setup)
        found += set(sim.outliers.tolist()) <= set(result.diagnostics.outliers)
        assert len(result.diagnostics.outliers) <= 2
        assert se3.rotation_angle(result.camera.aMb[:3, :3].T @ sim.eMc_true[:3, :3]) < np.deg2rad(1.0)
    assert found == 10


def test_fit_with_a_single_measurement_leaves_the_prior_in_charge():
    sim = simulate(Scenario(measurements=1, robot_poses=True), np.random.default_rng(5))
    result = calibrate(sim.measurements, sim.setup)
    assert np.all(np.isfinite(result.camera.covariance))
    # One pose fixes bMo; then the hole gives 3 constraints on eMc (eMc cMo o_h = p):
    # 3 of the 6 directions stay with the prior.
    assert len(result.diagnostics.unobservable) == 3
    assert all("orientations" in d.description for d in result.diagnostics.unobservable)
    # ... and the three it fixes are those that bring the measured hole onto the tooltip.
    assert np.linalg.norm(result.diagnostics.residuals["hole_in_camera"][0]) < 1e-3


def test_done_when_data_determine_the_camera():
    sim = simulate(DONE_WHEN, np.random.default_rng(9))
    result = calibrate(sim.measurements, sim.setup)
    assert result.diagnostics.unobservable == []


def test_robust_fit_converges_from_the_nominal():
    sim = simulate(DONE_WHEN, np.random.default_rng(13))
    prior = Prior(CAMERA, sim.setup.eMc_nominal, sim.setup.prior_information)
    robust = robust_fit_fused(_data(sim), _noise(sim.setup), prior)
    assert robust.fit.converged and robust.inliers.all()
    weights = np.linalg.inv(residual_covariances(robust.fit.values[CAMERA], _data(sim), _noise(sim.setup)))
    again = fit_fused(_data(sim), weights, robust.fit.values[CAMERA], robust.fit.values[TARGET], prior)
    # The weights depend (weakly) on eMc through the adjoint of the robot noise, so the
    # refit with the weights at the solution moves it by far less than its uncertainty.
    step = se3.log_se3(se3.inverse(robust.fit.values[CAMERA]) @ again.values[CAMERA])
    assert step @ np.linalg.solve(robust.fit.covariance(CAMERA), step) < 1e-4


def test_robot_poses_that_do_not_fit_are_warned_about():
    sim = simulate(DONE_WHEN, np.random.default_rng(21))
    m = sim.measurements
    wrong = Measurements(m.offsets, m.cMo, m.sources, bMe=se3.inverse(m.bMe))  # eMb instead of bMe
    assert any("disagree with the noise model" in w for w in calibrate(wrong, sim.setup).diagnostics.warnings)
    assert not any("disagree with the noise model" in w for w in calibrate(m, sim.setup).diagnostics.warnings)
