"""Tests of camtip.planning.offsets: predicted posterior and D-optimal offsets."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import se3
from camtip.planning.offsets import (
    SLIDER_RANGE_M, _jacobians, _orientation_covariances, d_optimal_design, predict, sample_orientations)
from evaluation import design_spread
from camtip.simulate import cell_setup
from camtip.uncertainty import pose_parameters
from solver_fixtures import fit_points

pytestmark = pytest.mark.unit


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


@pytest.fixture(scope="module")
def setup():
    return cell_setup()


@pytest.fixture(scope="module")
def design4(setup):
    return d_optimal_design(4, setup)


def test_information_matches_the_fit_normal_equations(setup):
    """The planner's information for known orientations is the fit's, at the nominal pose."""
    rng = np.random.default_rng(1)
    offsets = rng.uniform(-0.05, 0.05, size=(5, 3))
    oRe = sample_orientations((5,), np.deg2rad(25), rng)
    covariances = _orientation_covariances(setup, oRe)
    jacobians = _jacobians(offsets, setup)
    planned = np.einsum("nji,njk,nkl->il", jacobians, np.linalg.inv(covariances), jacobians)

    points_e = setup.tooltip_nominal + offsets
    oMe = se3.make_pose(oRe, setup.hole_in_part - np.einsum("nij,nj->ni", oRe, points_e))
    holes_c = se3.transform_points(se3.inverse(oMe @ setup.eMc_nominal), setup.hole_in_part)
    at_start = fit_points(points_e, holes_c, np.linalg.inv(covariances), setup.eMc_nominal, max_iterations=0)
    fitted, residuals = at_start.data_information, at_start.residuals
    np.testing.assert_allclose(residuals, 0.0, atol=1e-12)  # the geometry puts the hole at e_t + Delta
    np.testing.assert_allclose(planned, fitted, rtol=1e-10)


def test_translation_std_is_the_pose_parameters_one(setup, design4):
    prediction = predict(design4, setup, draws=32)
    expected = pose_parameters(setup.eMc_nominal, prediction.covariance).translation_std
    np.testing.assert_allclose(prediction.camera_translation_std_m, expected, rtol=1e-6)


def test_design_is_in_the_box_on_the_slider_grid_and_deterministic(setup):
    design = d_optimal_design(6, setup)
    assert design.shape == (6, 3)
    assert np.all(np.abs(design) <= SLIDER_RANGE_M + 1e-12)
    np.testing.assert_allclose(design * 1e3, np.round(design * 1e3), atol=1e-9)  # whole millimetres
    np.testing.assert_array_equal(design, d_optimal_design(6, setup))


def test_d_optimal_beats_every_design_it_could_have_picked_among_corners(setup, design4):
    """Exchange over the grid finds a design at least as good as the best 4 box corners."""
    from itertools import combinations

    corners = np.array(np.meshgrid(*[[-0.1, 0.1]] * 3)).reshape(3, -1).T
    best_corners = max(predict(corners[list(c)], setup, draws=4).log_det for c in combinations(range(8), 4))
    assert predict(design4, setup, draws=4).log_det >= best_corners - 1e-9


@pytest.mark.statistical
def test_d_optimal_rotation_std_is_2_3_times_smaller_than_random_15mm(setup, design4):
    """The issue's criterion: 4 D-optimal offsets against 4 random offsets within +-15 mm."""
    designed = _rms(predict(design4, setup, draws=64).camera_rotation_std_rad)
    rng = np.random.default_rng(7)
    random = [_rms(predict(rng.uniform(-0.015, 0.015, size=(4, 3)), setup, draws=64).camera_rotation_std_rad)
              for _ in range(20)]
    assert np.mean(random) / designed >= 2.3


def test_nearly_equal_offsets_leave_the_rotation_undetermined(setup, design4):
    nearly_equal = np.array([[0.010, 0.002, -0.005], [0.011, 0.002, -0.004],
                             [0.010, 0.003, -0.005], [0.010, 0.002, -0.006]])
    weak = predict(nearly_equal, setup, draws=16)
    assert len(weak.unobservable) >= 2
    assert all(d.kind == "rotation" for d in weak.unobservable)
    assert "nearly equal" in weak.unobservable[0].description
    assert predict(design4, setup, draws=16).unobservable == []


@pytest.mark.statistical
def test_prediction_matches_simulated_calibrations(setup, design4):
    """Seeded Monte Carlo: 200 calibrations of the D-optimal design against the predicted std.

    Each trial draws a true camera from the prior, one random tool orientation per
    measurement (25 deg tilt) and the localisation noise; the operator sets the slider to
    the design value, i.e. the true offset lies within +-0.5 mm of it (uniform).
    Tolerance 20%: the std of 200 draws has a relative standard error of 1/sqrt(2*199), 5%,
    so sampling alone stays within 15% (3 SE); the rest covers what the prediction leaves out
    (linearisation, and good measurements rejected by the 0.5% outlier test, which widen the
    tails): measured with this seed, the ratios are 0.90 to 1.08.
    """
    simulated_std = design_spread(design4, setup, 200, np.random.default_rng(2024))
    prediction = predict(design4, setup)
    predicted_std = (prediction.camera_rotation_std_rad, prediction.camera_translation_std_m,
                     prediction.tooltip_std_m)
    for simulated, predicted in zip(simulated_std, predicted_std):
        ratio = simulated / predicted
        assert np.all(np.abs(ratio - 1.0) <= 0.2), ratio


def test_planning_orientations_are_the_simulated_tilts_and_turns():
    """The grid the planner averages over: the tool axis (z of e) tilted by exactly
    ``tilt_rad`` from straight down, about horizontal axes at 12 equally spaced azimuths,
    and turned about the tool axis by 5 values evenly within +-pi/4 (as simulate draws)."""
    from camtip.planning.offsets import planning_orientations

    tilt = np.deg2rad(25.0)
    oRe = planning_orientations(tilt)
    down = np.array([0.0, 0.0, -1.0])
    tool_axes = oRe[:, :, 2]
    np.testing.assert_allclose(np.arccos(tool_axes @ down), tilt, atol=1e-12)
    azimuths = np.sort(np.unique(np.round(np.arctan2(tool_axes[:, 1], tool_axes[:, 0]), 9)))
    assert len(azimuths) == 12
    np.testing.assert_allclose(np.diff(azimuths), 2 * np.pi / 12, atol=1e-9)
    axes = np.cross(down, tool_axes)
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    untilted = np.swapaxes(se3.exp_so3(axes * tilt), 1, 2) @ oRe  # the tilt undone: down @ Rz(turn)
    flipped = se3.exp_so3(np.array([np.pi, 0.0, 0.0])).T @ untilted
    np.testing.assert_allclose(flipped[:, 2], [[0.0, 0.0, 1.0]] * len(oRe), atol=1e-12)
    turns = np.unique(np.round(np.arctan2(flipped[:, 1, 0], flipped[:, 0, 0]), 9))
    assert len(oRe) == 60
    np.testing.assert_allclose(turns, (np.arange(5) + 0.5) / 5 * (np.pi / 2) - np.pi / 4, atol=1e-9)
