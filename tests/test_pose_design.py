"""The pose design (camtip.planning.poses): candidates, prediction, exchange. Pure math, no robot model."""

from __future__ import annotations

from itertools import combinations_with_replacement

import numpy as np
import pytest

from camtip import se3
from camtip.planning import poses as pd
from camtip.estimation.fused import FusedData, jacobians, residuals
from camtip.model import RobotPoseNoise
from camtip.simulate import cell_setup

pytestmark = pytest.mark.unit


def _geometry(rng, tilt_deg=25.0):
    """The simulated cell's nominal values with a seeded random part pose and approach."""
    setup = cell_setup()
    bMo = se3.make_pose(se3.exp_so3(rng.normal(size=3) * 0.3), rng.uniform(-0.5, 0.5, size=3))
    approach = rng.normal(size=3)
    return setup, pd.Geometry(bMo, setup.hole_in_part, setup.tooltip_nominal, setup.eMc_nominal,
                              approach / np.linalg.norm(approach), np.deg2rad(tilt_deg))


def _noise(setup):
    return pd.Noise(setup.localization_noise, RobotPoseNoise(), setup.offset_resolution_m, setup.prior_information)


def test_candidates_tilt_turn_and_put_the_tooltip_at_the_hole(rng):
    """Each candidate's tooltip axis makes exactly its tilt with the approach (1e-9 rad), turning
    keeps the axis, and poses_at_hole puts the nominal tooltip at the hole (1e-12 m)."""
    setup, geometry = _geometry(rng)
    home = se3.exp_so3(rng.normal(size=3))
    candidates = pd.candidate_orientations(geometry, home)
    assert len(candidates) == (1 + 2 * pd.AZIMUTHS) * pd.TURNS
    bMe = pd.poses_at_hole(geometry, candidates.bRe)
    assert np.allclose(pd.tilt_angles(geometry, bMe), candidates.tilt_rad, atol=1e-9)
    assert np.all(pd.tilt_angles(geometry, bMe) <= geometry.max_tilt_rad)
    assert np.allclose(se3.transform_points(bMe, geometry.tooltip_nominal), geometry.hole_in_base, atol=1e-12)
    axes = np.einsum("kij,j->ki", candidates.bRe, geometry.tooltip_axis)
    same_tilt = ((candidates.tilt_rad == candidates.tilt_rad[-1])
                 & (candidates.azimuth_rad == candidates.azimuth_rad[-1]))
    assert same_tilt.sum() == pd.TURNS  # one tilt, every turn: the same tooltip axis
    assert np.allclose(axes[same_tilt], axes[same_tilt][0], atol=1e-12)
    turns = candidates.turn_rad[same_tilt]
    assert len(np.unique(np.round(turns, 9))) == pd.TURNS
    offsets = rng.uniform(-0.05, 0.05, size=(len(bMe), 3))
    moved = pd.poses_at_hole(geometry, candidates.bRe, offsets)
    assert np.allclose(se3.transform_points(moved, geometry.tooltip_nominal + offsets), geometry.hole_in_base,
                       atol=1e-12)


def test_reference_orientation_is_the_smallest_turn_from_home(rng):
    """bRe_0 puts the tooltip axis along the approach, and differs from home by the angle between them."""
    _, geometry = _geometry(rng)
    home = se3.exp_so3(rng.normal(size=3))
    reference = pd.reference_orientation(geometry, home)
    assert np.allclose(reference @ geometry.tooltip_axis, geometry.approach_in_base, atol=1e-12)
    angle = np.arccos(np.clip((home @ geometry.tooltip_axis) @ geometry.approach_in_base, -1, 1))
    assert se3.rotation_angle(home.T @ reference) == pytest.approx(angle, abs=1e-9)
    a = np.array([0.0, 0.0, 1.0])
    flip = pd.rotation_between(a, -a)  # opposite vectors: a half turn
    assert np.allclose(flip @ a, -a, atol=1e-12)
    assert se3.rotation_angle(flip) == pytest.approx(np.pi)
    with pytest.raises(ValueError, match="no tooltip axis"):
        pd.tooltip_axis(np.zeros(3))


def test_random_orientations_are_tilted_at_the_limit_about_random_axes(rng):
    _, geometry = _geometry(rng, tilt_deg=20.0)
    plain = pd.random_orientations(geometry, 200, rng)
    bMe = pd.poses_at_hole(geometry, plain.bRe)
    assert np.allclose(pd.tilt_angles(geometry, bMe), geometry.max_tilt_rad, atol=1e-9)
    assert np.all(plain.turn_rad == 0)
    assert np.ptp(plain.azimuth_rad) > 5.0  # spread over the circle
    turned = pd.random_orientations(geometry, 200, rng, turn_range_rad=np.pi / 4)
    assert np.all(np.abs(turned.turn_rad) <= np.pi / 4) and np.std(turned.turn_rad) > 0.3


def test_pose_information_is_that_of_the_fused_residual(rng):
    """pose_informations uses the fused model at the nominal values: the residual there is zero
    (the poses are consistent) and the information is J^T S^-1 J, checked against a finite
    difference Jacobian of camtip.estimation.fused.residuals (1e-6 relative)."""
    setup, geometry = _geometry(rng)
    noise = _noise(setup)
    candidates = pd.random_orientations(geometry, 3, rng, turn_range_rad=np.pi)
    bMe = pd.poses_at_hole(geometry, candidates.bRe)
    data = pd.fused_data(geometry, bMe)
    assert np.abs(residuals(geometry.eMc, geometry.bMo, data)).max() < 1e-12
    numeric = np.zeros((3, 9, 12))
    step = 1e-7
    for k in range(12):
        delta = np.zeros(12)
        delta[k] = step
        plus = residuals(geometry.eMc @ se3.exp_se3(delta[:6]), geometry.bMo @ se3.exp_se3(delta[6:]), data)
        minus = residuals(geometry.eMc @ se3.exp_se3(-delta[:6]), geometry.bMo @ se3.exp_se3(-delta[6:]), data)
        numeric[:, :, k] = (plus - minus) / (2 * step)
    assert np.allclose(jacobians(geometry.eMc, geometry.bMo, FusedData(data.bMe, data.cMo, data.points_e,
                                                                    data.hole_in_part)), numeric, atol=1e-6)
    from camtip.estimation.fused import residual_covariances

    weights = np.linalg.inv(residual_covariances(geometry.eMc, data, noise.fused))
    expected = np.einsum("nji,njk,nkl->nil", numeric, weights, numeric)
    infos = pd.pose_informations(geometry, bMe, noise)
    assert np.allclose(infos, expected, rtol=1e-5, atol=1e-6 * np.abs(expected).max())


def test_predict_is_the_inverse_information_in_the_end_effector_frame(rng):
    setup, geometry = _geometry(rng)
    noise = _noise(setup)
    bMe = pd.poses_at_hole(geometry, pd.random_orientations(geometry, 4, rng, turn_range_rad=np.pi).bRe)
    total = pd.pose_informations(geometry, bMe, noise).sum(axis=0)
    total[:6, :6] += setup.prior_information
    covariance = np.linalg.inv(total)[:6, :6]
    predicted = pd.predict(geometry, bMe, noise)
    assert np.allclose(predicted.covariance, covariance, rtol=1e-10)
    eRc = geometry.eMc[:3, :3]
    assert np.allclose(predicted.camera_rotation_rad ** 2, np.diag(eRc @ covariance[3:, 3:] @ eRc.T), rtol=1e-10)
    assert predicted.rotation_total_rad == pytest.approx(np.sqrt(np.trace(covariance[3:, 3:])), rel=1e-10)
    # The tooltip cannot be better known than the offsets' rounding alone allows
    offsets_only = setup.offset_resolution_m / np.sqrt(12 * len(bMe))
    assert np.all(predicted.tooltip_m < offsets_only) and np.all(predicted.tooltip_m > 0.3 * offsets_only)


def test_exchange_finds_the_best_design_of_a_small_candidate_set(rng):
    """Against brute force over every multiset of 3 out of 14 candidates (560 designs)."""
    setup, geometry = _geometry(rng)
    noise = _noise(setup)
    candidates = pd.random_orientations(geometry, 14, rng, turn_range_rad=np.pi)
    infos = pd.pose_informations(geometry, pd.poses_at_hole(geometry, candidates.bRe), noise)
    prior = setup.prior_information

    def value(choice):
        total = infos[list(choice)].sum(axis=0)
        total[:6, :6] += prior
        return float(pd.criterion(total, prior))

    best = min(combinations_with_replacement(range(14), 3), key=value)
    found = pd.choose_poses(infos, 3, prior)
    assert value(found) == pytest.approx(value(best), rel=1e-9)
    allowed = np.ones(14, dtype=bool)
    allowed[list(best)] = False  # the best is forbidden: the design avoids it
    avoided = pd.choose_poses(infos, 3, prior, allowed=allowed)
    assert not set(avoided) & set(best)
    worst_allowed = min((c for c in combinations_with_replacement(range(14), 3) if not set(c) & set(best)), key=value)
    assert value(avoided) == pytest.approx(value(worst_allowed), rel=1e-9)
    with pytest.raises(ValueError, match="no candidate"):
        pd.choose_poses(infos, 3, prior, allowed=np.zeros(14, dtype=bool))


def test_the_design_beats_random_orientations_in_prediction(rng):
    """Rotation first: the chosen 4 poses predict a smaller camera rotation uncertainty than
    every one of 50 random draws (tilts about random axes at the limit, turned or not)."""
    setup, geometry = _geometry(rng)
    noise = _noise(setup)
    candidates = pd.candidate_orientations(geometry)
    targets = pd.poses_at_hole(geometry, candidates.bRe)
    chosen = pd.choose_poses(pd.pose_informations(geometry, targets, noise), 4, setup.prior_information)
    planned = pd.predict(geometry, targets[chosen], noise).rotation_total_rad
    for turn in (0.0, np.pi / 4, np.pi):
        draws = [pd.predict(geometry, pd.poses_at_hole(geometry, pd.random_orientations(
            geometry, 4, rng, turn_range_rad=turn).bRe), noise).rotation_total_rad for _ in range(50)]
        assert planned < min(draws)


def test_one_pose_leaves_the_camera_rotation_to_the_prior(rng):
    """One orientation: the part pose absorbs the camera rotation (3 directions at ~0% of the
    prior's information); the designed 4 leave nothing undetermined."""
    setup, geometry = _geometry(rng)
    noise = _noise(setup)
    candidates = pd.candidate_orientations(geometry)
    targets = pd.poses_at_hole(geometry, candidates.bRe)
    one = pd.predict(geometry, targets[:1], noise)
    assert [d.kind for d in one.unobservable] == ["rotation"] * 3
    assert all(d.information_ratio < 0.01 and "plan more poses" in d.description for d in one.unobservable)
    chosen = pd.choose_poses(pd.pose_informations(geometry, targets, noise), 4, setup.prior_information)
    assert pd.predict(geometry, targets[chosen], noise).unobservable == []
