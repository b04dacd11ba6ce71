"""The keyed solver: poses and points under keys, priors on any key, marginals and Schur complements."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from camtip import se3
from camtip.estimation.solver import (POINT, POSE, Layout, Prior, difference, gauss_newton, kind_of, retract,
                                      schur_complement, tangent_size, vector_kind)

pytestmark = pytest.mark.unit


class PointsInPose:
    """Toy block set: points ``p_j`` (keys ``p0..``) seen from a pose ``T`` (key ``T``): ``r = inverse(T) p_j - y``."""

    residual_size = 3
    minimal_subset = 1
    subset_iterations = 3
    state_dependent_noise = False

    def __init__(self, observed: np.ndarray, which: np.ndarray, count: int):
        self.observed, self.which, self.count = observed, which, count
        self.keys = ("T", *(f"p{j}" for j in range(count)))
        self.kinds = (POSE, *([POINT] * count))

    def __len__(self):
        return len(self.observed)

    def residuals(self, values):
        points = np.array([values[f"p{j}"] for j in self.which])
        return se3.transform_points(se3.inverse(values["T"]), points) - self.observed

    def jacobians(self, values, residuals):
        out = np.zeros((len(self), 3, 6 + 3 * self.count))
        q = residuals + self.observed
        out[:, :, :3] = -np.eye(3)
        out[:, :, 3:6] = se3.skew(q)
        cRw = values["T"][:3, :3].T
        for i, j in enumerate(self.which):
            out[i, :, 6 + 3 * j:9 + 3 * j] = cRw
        return out


def _problem(rng, count=3, repeats=4, sigma=1e-3):
    T = se3.exp_se3(rng.normal(size=6) * 0.3)
    points = rng.normal(size=(count, 3))
    which = np.repeat(np.arange(count), repeats)
    observed = se3.transform_points(se3.inverse(T), points[which]) + sigma * rng.normal(size=(len(which), 3))
    return T, points, PointsInPose(observed, which, count), which


def test_layout_places_each_key_by_its_kind():
    layout = Layout(("T", "p", "U"), (POSE, POINT, POSE))
    assert layout.size == 15
    assert (layout.slice("T"), layout.slice("p"), layout.slice("U")) == (slice(0, 6), slice(6, 9), slice(9, 15))
    np.testing.assert_array_equal(layout.indices(["U", "p"]), [9, 10, 11, 12, 13, 14, 6, 7, 8])


def test_a_vector_key_takes_its_own_size_and_an_additive_step(rng):
    layout = Layout(("T", "k", "p"), (POSE, vector_kind(5), POINT))
    assert layout.size == 14 and layout.slice("k") == slice(6, 11) and layout.slice("p") == slice(11, 14)
    assert kind_of(np.zeros(5)) == vector_kind(5) and tangent_size(vector_kind(1)) == 1
    values = {"T": se3.exp_se3(rng.normal(size=6)), "k": rng.normal(size=5), "p": rng.normal(size=3)}
    step = rng.normal(size=14) * 0.2
    moved = retract(values, layout, step)
    np.testing.assert_allclose(moved["k"], values["k"] + step[6:11])
    np.testing.assert_allclose(difference(moved, values, layout), step, atol=1e-12)
    prior = Prior("k", values["k"], np.eye(5))
    np.testing.assert_allclose(prior.error(moved["k"]), step[6:11])
    np.testing.assert_array_equal(prior.jacobian(step[6:11]), np.eye(5))
    with pytest.raises(ValueError, match="vector"):
        tangent_size("vectorx")


def test_retract_and_difference_are_inverse(rng):
    layout = Layout(("T", "p"), (POSE, POINT))
    values = {"T": se3.exp_se3(rng.normal(size=6)), "p": rng.normal(size=3)}
    step = rng.normal(size=9) * 0.2
    np.testing.assert_allclose(difference(retract(values, layout, step), values, layout), step, atol=1e-12)


def test_priors_on_points_alone_fix_the_gauge(rng):
    """Points seen from an unknown pose: without priors on the points the gauge (the pose) is free;
    a prior on every point fixes it, and the estimate reaches the truth within the noise."""
    T, points, blocks, which = _problem(rng)
    weights = np.broadcast_to(np.eye(3) / 1e-6, (len(which), 3, 3))
    start = {"T": T @ se3.exp_se3([0.01, 0, 0, 0, 0.02, 0]), **{f"p{j}": points[j] + 0.005 for j in range(3)}}
    priors = [Prior(f"p{j}", points[j], np.eye(3) / 1e-8) for j in range(3)]
    fit = gauss_newton(blocks, weights, start, priors)
    assert fit.converged
    error = se3.log_se3(se3.inverse(fit.values["T"]) @ T)
    assert error @ np.linalg.solve(fit.covariance("T"), error) < 30.0  # chi-square 6 dof, p < 1e-4
    free = gauss_newton(blocks, weights, start, [])
    # the pose and the points move together: the data alone carry no information on that motion
    assert np.linalg.matrix_rank(free.information, tol=1e-6 * np.abs(free.information).max()) == 15 - 6


def test_a_prior_on_a_point_moves_only_its_own_block(rng):
    T, points, blocks, which = _problem(rng)
    weights = np.broadcast_to(np.eye(3) / 1e-6, (len(which), 3, 3))
    start = {"T": T, **{f"p{j}": points[j] for j in range(3)}}
    fit = gauss_newton(blocks, weights, start, [Prior("p1", points[1], np.eye(3) * 7.0), Prior("T", T, np.eye(6))],
                       max_iterations=0)
    prior = fit.prior_information
    np.testing.assert_allclose(prior[9:12, 9:12], 7.0 * np.eye(3))
    np.testing.assert_allclose(prior[:6, :6], np.eye(6), atol=1e-12)
    assert np.count_nonzero(prior[6:9]) == 0 and np.count_nonzero(prior[12:]) == 0


def test_schur_complement_is_the_inverse_of_the_marginal_covariance(rng):
    a = rng.normal(size=(9, 9))
    information = a @ a.T + np.eye(9)
    keep = np.array([6, 2, 3])
    expected = np.linalg.inv(np.linalg.inv(information)[np.ix_(keep, keep)])
    np.testing.assert_allclose(schur_complement(information, keep), expected, rtol=1e-9)


def test_fit_marginals_and_data_information_by_key(rng):
    T, points, blocks, which = _problem(rng)
    weights = np.broadcast_to(np.eye(3) / 1e-6, (len(which), 3, 3))
    priors = [Prior(f"p{j}", points[j], np.eye(3) / 1e-8) for j in range(3)]
    fit = gauss_newton(blocks, weights, {"T": T, **{f"p{j}": points[j] for j in range(3)}}, priors)
    index = fit.layout.indices(["T"])
    np.testing.assert_allclose(fit.covariance("T"), fit.full_covariance[np.ix_(index, index)])
    np.testing.assert_allclose(fit.cross_covariance("T", "p2"), fit.full_covariance[:6, 12:15])
    # the data alone, with the points eliminated, carry nothing on the pose (the gauge)
    assert np.abs(fit.data_information_on("T")).max() < 1e-6 * np.abs(fit.data_information).max()


def test_the_solver_names_no_frame():
    """Issue 19: the keys and their meaning belong to the block sets."""
    source = (Path(__file__).parents[1] / "src/camtip/estimation/solver.py").read_text()
    for name in ("eMc", "bMo", "cMo", "camera", "hole", "tooltip", "robot"):
        assert not re.search(rf"\b{name}\b", source), name


def test_an_unknown_key_kind_is_refused():
    with pytest.raises(ValueError, match="shape"):
        Prior("x", np.zeros((2, 2)), np.eye(2)).kind
