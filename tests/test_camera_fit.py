"""Step 1: the Jacobian, exact recovery on noise-free data, damping and the iteration cap."""

import numpy as np
import pytest

from camtip import calibrate, se3
from camtip.estimation.unknowns import CAMERA
from camtip.se3 import right_jacobian_inverse
from camtip.simulate import cell_setup
from solver_fixtures import camera_prior, fit_points

pytestmark = pytest.mark.unit


def residual(eMc, points_e, holes_c):
    return (se3.transform_points(se3.inverse(eMc), points_e) - holes_c).reshape(-1)


def test_jacobian_matches_finite_differences(rng):
    eMc = se3.exp_se3(rng.normal(size=6))
    points_e, holes_c = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    analytic = se3.inverse_point_jacobian(se3.transform_points(se3.inverse(eMc), points_e)).reshape(-1, 6)
    numeric = np.empty((15, 6))
    for k in range(6):
        step = np.zeros(6)
        step[k] = 1e-6
        numeric[:, k] = (residual(eMc @ se3.exp_se3(step), points_e, holes_c)
                         - residual(eMc @ se3.exp_se3(-step), points_e, holes_c)) / 2e-6
    np.testing.assert_allclose(analytic, numeric, atol=1e-8)


def test_jacobian_is_the_facts_block_for_a_perturbation_of_cMe(rng):
    """docs/how-it-works.md: J_i = [cRe, -cRe [p_i]x] for cMe @ exp(nu); ours is for eMc @ exp(xi)."""
    cMe = se3.exp_se3(rng.normal(size=6))
    p_e = rng.normal(size=3)
    facts = np.hstack([cMe[:3, :3], -cMe[:3, :3] @ se3.skew(p_e)])
    numeric = np.empty((3, 6))
    for k in range(6):
        step = np.zeros(6)
        step[k] = 1e-6
        numeric[:, k] = (se3.transform_points(cMe @ se3.exp_se3(step), p_e)
                         - se3.transform_points(cMe @ se3.exp_se3(-step), p_e)) / 2e-6
    np.testing.assert_allclose(facts, numeric, atol=1e-8)


def test_prior_jacobian_is_the_inverse_right_jacobian(rng):
    for _ in range(20):
        a = rng.normal(size=6) * 0.2
        numeric = np.empty((6, 6))
        for k in range(6):
            step = np.zeros(6)
            step[k] = 1e-6
            numeric[:, k] = (se3.log_se3(se3.exp_se3(a) @ se3.exp_se3(step))
                             - se3.log_se3(se3.exp_se3(a) @ se3.exp_se3(-step))) / 2e-6
        # the series is exact to |a|^5 / 720 (|a| <= 0.7 here: under 3e-4)
        np.testing.assert_allclose(right_jacobian_inverse(a), numeric, atol=3e-4)


def noise_free(rng, measurements=12, layout="box"):
    setup = cell_setup(localization_noise=None)
    truth = setup.eMc_nominal @ se3.exp_se3(rng.normal(size=6) * [0.02, 0.02, 0.02, 0.1, 0.1, 0.1])
    offsets = rng.uniform(-0.06, 0.06, size=(measurements, 3))
    points_e = setup.tooltip_nominal + offsets
    return setup, truth, points_e, se3.transform_points(se3.inverse(truth), points_e)


def test_noise_free_data_are_recovered_exactly(rng):
    for _ in range(10):
        setup, truth, points_e, holes_c = noise_free(rng)
        fit = fit_points(points_e, holes_c, np.broadcast_to(np.eye(3), (12, 3, 3)), setup.eMc_nominal)
        assert fit.converged
        assert se3.rotation_angle(fit.values[CAMERA][:3, :3].T @ truth[:3, :3]) < 1e-9
        assert np.linalg.norm(fit.values[CAMERA][:3, 3] - truth[:3, 3]) < 1e-9


def test_noise_free_data_through_calibrate_with_the_prior(rng):
    """With a noise model of 1e-9 m the prior weighs 1e-14 of the data: recovery to 1e-9."""
    from camtip.model import LocalizationNoise, Measurements

    setup, truth, points_e, holes_c = noise_free(rng)
    setup.localization_noise = LocalizationNoise(np.full(3, 1e-9), 1e-12)
    setup.offset_resolution_m = 1e-9
    cMo = se3.make_pose(np.broadcast_to(np.eye(3), (12, 3, 3)), holes_c - setup.hole_in_part)
    result = calibrate(Measurements(points_e - setup.tooltip_nominal, cMo), setup)
    assert result.diagnostics.outliers == []
    assert se3.rotation_angle(result.camera.aMb[:3, :3].T @ truth[:3, :3]) < 1e-9
    assert np.linalg.norm(result.camera.aMb[:3, 3] - truth[:3, 3]) < 1e-9
    np.testing.assert_allclose(result.tooltip.in_end_effector, points_e.mean(axis=0), atol=1e-9)


def test_noise_free_data_with_exact_offsets(rng):
    """offset_resolution_m = 0: no slider term; recovery to 1e-9 and the tooltip is the offsets' own."""
    from camtip.model import LocalizationNoise, Measurements

    setup, truth, points_e, holes_c = noise_free(rng)
    setup.localization_noise = LocalizationNoise(np.full(3, 1e-9), 1e-12)
    setup.offset_resolution_m = 0.0
    cMo = se3.make_pose(np.broadcast_to(np.eye(3), (12, 3, 3)), holes_c - setup.hole_in_part)
    result = calibrate(Measurements(points_e - setup.tooltip_nominal, cMo), setup)
    assert result.diagnostics.outliers == [] and np.all(np.isfinite(result.camera.covariance))
    assert se3.rotation_angle(result.camera.aMb[:3, :3].T @ truth[:3, :3]) < 1e-9
    assert np.linalg.norm(result.camera.aMb[:3, 3] - truth[:3, 3]) < 1e-9
    # exact offsets carry all the weight: the combination is their mean, with no variance left
    np.testing.assert_array_equal(result.tooltip.from_offsets_covariance, np.zeros((3, 3)))
    np.testing.assert_allclose(result.tooltip.in_end_effector, points_e.mean(axis=0), atol=1e-15)
    np.testing.assert_allclose(result.tooltip.covariance, np.zeros((3, 3)), atol=1e-30)


def test_damping_keeps_the_cost_from_rising(rng):
    """From a start 90 degrees off, every accepted step lowers the cost."""
    setup, truth, points_e, holes_c = noise_free(rng)
    weights = np.broadcast_to(np.eye(3), (12, 3, 3))
    start = truth @ se3.exp_se3([0.2, -0.1, 0.3, 1.2, 0.5, -0.9])
    costs = [fit_points(points_e, holes_c, weights, start, max_iterations=k).cost for k in range(1, 15)]
    # 1e-25: the rounding floor of a cost of squared residuals near 1e-16 m
    assert all(later <= earlier * (1 + 1e-12) + 1e-25 for earlier, later in zip(costs, costs[1:]))
    final = fit_points(points_e, holes_c, weights, start)
    assert final.converged and se3.rotation_angle(final.values[CAMERA][:3, :3].T @ truth[:3, :3]) < 1e-9


def test_iteration_cap_is_reported(rng):
    setup, truth, points_e, holes_c = noise_free(rng)
    capped = fit_points(points_e, holes_c, np.broadcast_to(np.eye(3), (12, 3, 3)),
                        truth @ se3.exp_se3([0, 0, 0, 1.0, 0, 0]), max_iterations=1)
    assert not capped.converged and capped.iterations == 1


def test_prior_alone_returns_the_nominal(rng):
    setup = cell_setup()
    prior = camera_prior(setup)
    points_e = np.repeat(setup.tooltip_nominal[None], 4, axis=0)
    holes_c = se3.transform_points(se3.inverse(setup.eMc_nominal), points_e)
    fit = fit_points(points_e, holes_c, np.broadcast_to(np.eye(3) * 1e4, (4, 3, 3)), setup.eMc_nominal, prior=prior)
    np.testing.assert_allclose(fit.values[CAMERA], setup.eMc_nominal, atol=1e-12)
    # the three rotations about the common point carry no data information
    assert np.linalg.matrix_rank(fit.data_information, tol=1e-6 * np.abs(fit.data_information).max()) == 3
