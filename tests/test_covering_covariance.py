"""The pieces of the widened ± of an estimated noise: the Student-t factor and the covering covariance."""

import numpy as np
import pytest

from camtip.estimation.solver import covering_covariance, student_t_factor

pytestmark = pytest.mark.unit


def test_student_t_factor():
    assert student_t_factor(12.0) == pytest.approx(1.2)
    assert student_t_factor(1.0) == pytest.approx(3.0)  # capped at 3 dof: a variance infinite at 2


def test_covering_covariance_widens_only_where_the_sandwich_is_larger():
    rng = np.random.default_rng(0)
    basis = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    model = basis @ np.diag([1.0, 4.0, 9.0]) @ basis.T
    assert np.allclose(covering_covariance(model, 0.5 * model, 10), model)  # never below the model
    sandwich = model.copy()
    direction = basis[:, 0]
    sandwich += 10.0 * np.outer(direction, direction)  # 11 x the model's variance along it
    covering = covering_covariance(model, sandwich, 10)
    # along it: (10 * 11 + 3) / (10 + 3) times the model's variance; elsewhere the model's
    assert direction @ covering @ direction == pytest.approx((10 * 11 + 3) / 13)
    for other in basis[:, 1:].T:
        assert other @ covering @ other == pytest.approx(other @ model @ other)


def test_covering_covariance_keeps_a_singular_model():
    model = np.diag([1.0, 1.0, 0.0])  # a direction nothing determines
    assert np.array_equal(covering_covariance(model, np.eye(3), 10), model)
