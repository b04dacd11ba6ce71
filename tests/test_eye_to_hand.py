"""Eye-to-hand: the block set (Jacobians, noise propagation), calibration, the mix-up warning, the command."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import se3
from camtip.estimation.eye_to_hand import EyeToHandModel, closed_form_camera
from camtip.estimation.fused import FusedNoise
from camtip.estimation.unknowns import CAMERA_IN_BASE, TARGET_ON_END_EFFECTOR
from camtip.model import DEFAULT_TARGET_NOISE, RobotPoseNoise
from camtip.simulate import simulate_eye_to_hand

NOISE = FusedNoise(DEFAULT_TARGET_NOISE, RobotPoseNoise())


def _twist(rng, scale=(0.02, 0.1)):
    return np.concatenate([rng.normal(size=3) * scale[0], rng.normal(size=3) * scale[1]])


def test_jacobians_match_finite_differences_away_from_the_solution():
    rng = np.random.default_rng(1)
    sim = simulate_eye_to_hand(6, rng)
    model = EyeToHandModel(sim.bMe, sim.cMo, NOISE)
    values = {CAMERA_IN_BASE: sim.bMc_true @ se3.exp_se3(_twist(rng)),
              TARGET_ON_END_EFFECTOR: sim.eMo_true @ se3.exp_se3(_twist(rng))}
    r = model.residuals(values)
    analytic = model.jacobians(values, r)
    step, numeric = 1e-6, np.empty_like(analytic)
    for k in range(12):
        d = np.zeros(12)
        d[k] = step
        moved = {CAMERA_IN_BASE: values[CAMERA_IN_BASE] @ se3.exp_se3(d[:6]),
                 TARGET_ON_END_EFFECTOR: values[TARGET_ON_END_EFFECTOR] @ se3.exp_se3(d[6:])}
        numeric[:, :, k] = (model.residuals(moved) - r) / step
    np.testing.assert_allclose(analytic, numeric, atol=2e-5)


def test_propagated_covariance_matches_a_sampled_one():
    """Robot noise bMe exp(d_e) and board noise cMo exp(d_o), sampled, against the first-order covariance."""
    rng = np.random.default_rng(2)
    sim = simulate_eye_to_hand(3, rng, noise=DEFAULT_TARGET_NOISE, robot_noise=RobotPoseNoise(0.0, 0.0))
    bMe_true = sim.bMe
    cMo_true = se3.inverse(sim.bMc_true) @ bMe_true @ sim.eMo_true
    noise = FusedNoise(DEFAULT_TARGET_NOISE, RobotPoseNoise(0.002, 0.004))
    model = EyeToHandModel(bMe_true, cMo_true, noise)
    values = {CAMERA_IN_BASE: sim.bMc_true, TARGET_ON_END_EFFECTOR: sim.eMo_true}
    predicted = model.covariances(values)
    samples = 20000
    robot_sigma = np.array([0.002] * 3 + [0.004] * 3)
    target_cov = noise.source_groups(model.chain)
    d_o_cov = sum(v[:, 6:12, 6:12] for v in target_cov.values())
    for i in range(3):
        d_e = rng.normal(size=(samples, 6)) * robot_sigma
        d_o = rng.multivariate_normal(np.zeros(6), d_o_cov[i], size=samples)
        bMe = bMe_true[i] @ se3.exp_se3(d_e)
        cMo = cMo_true[i] @ se3.exp_se3(d_o)
        sampled = EyeToHandModel(bMe, cMo, noise).residuals(
            {CAMERA_IN_BASE: sim.bMc_true, TARGET_ON_END_EFFECTOR: sim.eMo_true})
        empirical = np.cov(sampled.T)
        scale = np.sqrt(np.outer(np.diag(predicted[i]), np.diag(predicted[i])))
        np.testing.assert_allclose(empirical / scale, predicted[i] / scale, atol=0.05)


def test_closed_form_recovers_the_camera_from_noiseless_poses():
    rng = np.random.default_rng(3)
    sim = simulate_eye_to_hand(8, rng, noise=DEFAULT_TARGET_NOISE, robot_noise=RobotPoseNoise(0.0, 0.0))
    cMo = se3.inverse(sim.bMc_true) @ sim.bMe @ sim.eMo_true
    np.testing.assert_allclose(closed_form_camera(sim.bMe, cMo), sim.bMc_true, atol=1e-8)


def test_noise_scales_scale_the_group_covariances():
    rng = np.random.default_rng(4)
    sim = simulate_eye_to_hand(4, rng)
    model = EyeToHandModel(sim.bMe, sim.cMo, NOISE)
    values = {CAMERA_IN_BASE: sim.bMc_true, TARGET_ON_END_EFFECTOR: sim.eMo_true}
    groups = model.group_covariances(values)
    scaled = model.with_noise_scales({"robot_rotation": 4.0}).group_covariances(values)
    np.testing.assert_allclose(scaled["robot_rotation"], 4.0 * groups["robot_rotation"])
    np.testing.assert_allclose(scaled["target_rotation"], groups["target_rotation"])
