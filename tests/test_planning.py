"""The planners' shared pieces: the information formula, the Schur complement, the order of the stops,
the start configuration and the random comparison (camtip.planning, camtip.estimation.solver)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
import pytest

from camtip import se3
from camtip.errors import SetupError
from camtip.estimation.solver import schur_complement
from camtip.planning.comparison import median_draw
from camtip.planning.information import fisher_information, with_prior
from camtip.planning.stops import nearest_first, pose_distance, rotation_distance, start_configuration

pytestmark = pytest.mark.unit

CELL_URDF = Path(__file__).resolve().parents[1] / "examples" / "robot" / "cell.urdf"


def _informations(rng, count: int, size: int) -> np.ndarray:
    a = rng.normal(size=(count, size, size))
    return a @ np.swapaxes(a, -1, -2) + np.eye(size)


@pytest.mark.parametrize("rest_invertible", [False, True])
def test_schur_complement_of_a_batch_is_the_inverse_of_each_marginal_covariance(rng, rest_invertible):
    informations = _informations(rng, 5, 9)
    keep = np.array([6, 2, 3])
    batch = schur_complement(informations, keep, rest_invertible=rest_invertible)
    assert batch.shape == (5, 3, 3)
    for information, reduced in zip(informations, batch):
        expected = np.linalg.inv(np.linalg.inv(information)[np.ix_(keep, keep)])
        np.testing.assert_allclose(reduced, expected, rtol=1e-9)  # well conditioned: rounding only
        np.testing.assert_array_equal(schur_complement(information, keep, rest_invertible=rest_invertible),
                                      reduced)


def test_schur_complement_ignores_an_unknown_nothing_informs(rng):
    """A singular eliminated block (an unknown no measurement touches): the pseudo-inverse drops it."""
    informed = _informations(rng, 1, 6)[0]
    information = np.zeros((7, 7))
    information[:6, :6] = informed  # unknown 6: no information at all
    keep = np.arange(3)
    expected = schur_complement(informed, keep)
    reduced = schur_complement(information, keep)
    np.testing.assert_allclose(reduced, expected, rtol=1e-9)
    np.testing.assert_array_equal(reduced, reduced.T)


def test_fisher_information_is_the_sum_of_each_measurement_s(rng):
    jacobians = rng.normal(size=(4, 3, 6))
    weights = _informations(rng, 4, 3)
    each = fisher_information(jacobians, weights, each=True)
    for jacobian, weight, information in zip(jacobians, weights, each):
        np.testing.assert_allclose(information, jacobian.T @ weight @ jacobian, rtol=1e-12)
    np.testing.assert_allclose(fisher_information(jacobians, weights), each.sum(axis=0), rtol=1e-12)
    one = rng.normal(size=(3, 3))  # one weight for every measurement; not symmetric, so J^T W^T J would show
    np.testing.assert_allclose(fisher_information(jacobians, one), sum(j.T @ one @ j for j in jacobians), rtol=1e-12)
    np.testing.assert_allclose(fisher_information(jacobians, one),
                               fisher_information(jacobians, np.broadcast_to(one, (4, 3, 3))), rtol=1e-12)


def test_fisher_information_keeps_the_draws_axis(rng):
    jacobians = rng.normal(size=(4, 3, 6))
    draws = np.stack([_informations(rng, 4, 3) for _ in range(2)])  # (2 draws, 4 measurements, 3, 3)
    totals = fisher_information(jacobians, draws)
    assert totals.shape == (2, 6, 6)
    for weights, total in zip(draws, totals):
        np.testing.assert_allclose(total, fisher_information(jacobians, weights), rtol=1e-12)


def test_with_prior_adds_the_prior_on_the_camera_alone_to_a_copy(rng):
    informations = _informations(rng, 3, 12)
    before = informations.copy()
    prior = np.diag([1e4, 1e4, 1e4, 800.0, 800.0, 800.0])
    total = with_prior(informations, prior)
    np.testing.assert_array_equal(informations, before)
    np.testing.assert_array_equal(total[:, :6, :6], informations[:, :6, :6] + prior)
    np.testing.assert_array_equal(total[:, 6:, :], informations[:, 6:, :])
    np.testing.assert_array_equal(total[:, :6, 6:], informations[:, :6, 6:])


def test_nearest_first_goes_from_each_stop_to_the_nearest_left():
    """From 0: -1 first, then -4 (3 away) before 3 (4 away); an order by distance from home would take 3 second."""
    order = nearest_first(np.array([-1.0, 3.0, -4.0]), 0.0, lambda a, b: abs(a - b))
    np.testing.assert_array_equal(order, [0, 2, 1])


def test_nearest_first_breaks_ties_by_the_earlier_item():
    np.testing.assert_array_equal(nearest_first(np.array([1.0, -1.0, 1.0]), 0.0, lambda a, b: abs(a - b)),
                                  [0, 2, 1])


def test_pose_distance_counts_a_radian_as_the_length_given():
    a = np.eye(4)
    b = se3.make_pose(se3.exp_so3(np.array([0.0, 0.0, 0.3])), np.array([0.3, 0.4, 0.0]))
    assert pose_distance(a, b, 0.5) == pytest.approx(0.5 + 0.5 * 0.3, rel=1e-12)
    assert rotation_distance(a[:3, :3], b[:3, :3]) == pytest.approx(0.3, rel=1e-12)
    order = nearest_first(np.array([b, a]), a, partial(pose_distance, metres_per_radian=0.5))
    np.testing.assert_array_equal(order, [1, 0])


@pytest.fixture(scope="module")
def chain():
    from camtip.robot.inverse_kinematics import load_chain

    return load_chain(CELL_URDF, "ur10e_d435_mount_link")


@pytest.mark.parametrize("section", ["plan_poses", "board_views"])
def test_start_configuration_is_checked_against_the_model(chain, section):
    where = dict(section=section, path="setup.yaml", line=7, urdf=CELL_URDF)
    assert start_configuration(None, chain, **where) is None
    inside = 0.5 * (chain.lower + chain.upper)
    np.testing.assert_array_equal(start_configuration(list(inside), chain, **where), inside)
    with pytest.raises(SetupError, match=f"{section}.start_configuration does not match the robot model") as info:
        start_configuration([0.0, 0.0], chain, **where)
    assert info.value.found == "2 values" and info.value.line == 7 and info.value.path == "setup.yaml"
    outside = inside.copy()
    k = chain.joint_names.index("elbow_joint")
    outside[k] = 9.0
    with pytest.raises(SetupError, match=f"{section}.start_configuration is outside the joint limits") as info:
        start_configuration(list(outside), chain, **where)
    assert info.value.found == f"elbow_joint = 9 rad outside [{chain.lower[k]:.6g}, {chain.upper[k]:.6g}]"
    assert str(CELL_URDF) in info.value.expected


@dataclass
class _Prediction:
    rotation_total_rad: float


@pytest.mark.parametrize("totals, median", [([3.0, 1.0, 2.0, 5.0], 0), ([0.2, 0.3, 0.1], 0), ([4.0], 0),
                                            ([1.0, 9.0, 5.0, 7.0, 3.0], 2)])
def test_median_draw_is_the_upper_median(totals, median):
    index, all_totals = median_draw([_Prediction(t) for t in totals])
    assert index == median
    np.testing.assert_array_equal(all_totals, totals)


def test_candidates_subset_takes_every_field_in_the_order_given(rng):
    from camtip.planning.board_views import Viewpoints
    from camtip.planning.poses import Orientations

    bRe = se3.exp_so3(rng.normal(size=(4, 3)))
    orientations = Orientations(bRe, np.arange(4.0), 10 + np.arange(4.0), 20 + np.arange(4.0))
    chosen = orientations.subset([3, 1, 1])
    assert isinstance(chosen, Orientations) and len(chosen) == 3 and len(orientations) == 4
    np.testing.assert_array_equal(chosen.bRe, bRe[[3, 1, 1]])
    np.testing.assert_array_equal(np.column_stack([chosen.tilt_rad, chosen.azimuth_rad, chosen.turn_rad]),
                                  [[3, 13, 23], [1, 11, 21], [1, 11, 21]])
    views = Viewpoints(se3.make_pose(bRe, rng.normal(size=(4, 3))), *(k + np.arange(4.0) for k in (0, 10, 20, 30)))
    picked = views.subset(np.array([2]))
    assert isinstance(picked, Viewpoints) and len(picked) == 1
    np.testing.assert_array_equal(picked.oMc, views.oMc[[2]])
    assert (picked.distance_m[0], picked.tilt_rad[0], picked.azimuth_rad[0], picked.roll_rad[0]) == (2, 12, 22, 32)
