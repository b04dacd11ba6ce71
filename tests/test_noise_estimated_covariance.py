"""An honest ± from few poses with the noise estimated: the covariance carries the noise's own uncertainty."""

import numpy as np
import pytest

from camtip import calibrate, se3
from camtip.estimation.solver import covering_covariance, student_t_factor
from camtip.model import LocalizationNoise, Measurements, RobotPoseNoise
from camtip.simulate import simulate_hand_eye

ROBOT_DOMINATED = {"noise": LocalizationNoise(np.full(3, 0.0005), 0.001), "robot_noise": RobotPoseNoise(0.002, 0.002)}
"""bench/handeye.py's held-out generator: the robot's error (2 mm / 2 mrad) four times the default, the board's
isotropic; camtip's default noise shape is wrong for it, which is what the widened ± must cover."""


def _mean_nees(poses: int, trials: int, seed: int) -> float:
    rng = np.random.default_rng(seed)
    values = []
    for _ in range(trials):
        sim = simulate_hand_eye(poses, rng, **ROBOT_DOMINATED)
        result = calibrate(Measurements(None, sim.cMo, bMe=sim.bMe, numbers=list(range(1, poses + 1))), None)
        xi = se3.log_se3(se3.inverse(result.camera.aMb) @ sim.eMc_true)
        values.append(float(xi @ np.linalg.solve(result.camera.covariance, xi)))
    return float(np.mean(values))


@pytest.mark.statistical
@pytest.mark.parametrize("poses", [5, 10])
def test_mean_nees_from_few_robot_dominated_poses_is_honest(poses):
    # Target [4.5, 8] (issue 27; 6 for an exact covariance). One trial's NEES has a standard deviation of about
    # 3.5 (chi-square, 6 dof) and heavier tails here (the systematic share of a wrong noise shape): over 40
    # trials the mean's is ~1, so the band is widened by one unit at the top and half a unit at the bottom:
    # [4.0, 9.0]. Before the widening of the ±: 15.5 at 5 poses (fails), 9.2 at 10 (bench/handeye.py).
    assert 4.0 <= _mean_nees(poses, 40, seed=11) <= 9.0


@pytest.mark.unit
def test_student_t_factor():
    assert student_t_factor(12.0) == pytest.approx(1.2)
    assert student_t_factor(1.0) == pytest.approx(3.0)  # capped at 3 dof: a variance infinite at 2


@pytest.mark.unit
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


@pytest.mark.unit
def test_covering_covariance_keeps_a_singular_model():
    model = np.diag([1.0, 1.0, 0.0])  # a direction nothing determines
    assert np.array_equal(covering_covariance(model, np.eye(3), 10), model)
