"""The baselines of the README's comparison tables (bench/baselines.py).

Both must be what they claim: exact on noise-free data (to 1e-9, rounding of a 4x4 pose
built from ~1e-1 m numbers is ~1e-15), and the minimiser of the *unweighted* sum of
squares without prior (the note's method), so that the tables compare camtip with the
published procedure and not with a straw man.
"""

from __future__ import annotations

import numpy as np
import pytest

from camtip import se3
from baselines import kabsch_fit, plain_gauss_newton
from camtip.simulate import cell_setup

pytestmark = pytest.mark.unit

EXACT = 1e-9
"""m and rad: noise-free data, double precision."""


def _noise_free(rng, count=6, spread=0.06, shift=(0.02, 0.1)):
    """Points ``p_i`` (end-effector frame) and holes ``h_i = inverse(eMc_true) p_i`` (camera frame).

    The truth is ``shift`` (m, rad: 2 cm and 6 degrees per axis) away from the cell's
    nominal camera, far enough that a method returning its start would fail.
    """
    setup = cell_setup()
    sigma = np.array([shift[0]] * 3 + [shift[1]] * 3)
    truth = setup.eMc_nominal @ se3.exp_se3(rng.normal(size=6) * sigma)
    points_e = setup.tooltip_nominal + rng.uniform(-spread, spread, size=(count, 3))
    return setup.eMc_nominal, truth, points_e, se3.transform_points(se3.inverse(truth), points_e)


def _pose_error(eMc, truth):
    return np.abs(se3.log_se3(se3.inverse(eMc) @ truth)).max()


@pytest.mark.parametrize("count", [3, 4, 12])
def test_both_baselines_recover_noise_free_data_exactly(rng, count):
    """Three points are coplanar: there the SVD alone can return a reflection, which the
    determinant correction of the closed form must undo."""
    for _ in range(5):
        nominal, truth, points_e, holes_c = _noise_free(rng, count)
        assert _pose_error(nominal, truth) > 1e-3  # the start is not the answer
        assert _pose_error(plain_gauss_newton(points_e, holes_c, nominal), truth) < EXACT
        assert _pose_error(kabsch_fit(points_e, holes_c), truth) < EXACT


def test_both_minimise_the_unweighted_sum_of_squares_without_prior(rng):
    """On noisy data the two baselines solve the same problem (unweighted least squares, no
    prior), so they agree with each other, and the unweighted gradient vanishes there."""
    nominal, truth, points_e, holes_c = _noise_free(rng, 12)
    holes_c = holes_c + rng.normal(size=holes_c.shape) * np.array([0.003, 0.001, 0.001])
    note, kabsch = plain_gauss_newton(points_e, holes_c, nominal), kabsch_fit(points_e, holes_c)
    assert _pose_error(note, kabsch) < EXACT
    points_c = se3.transform_points(se3.inverse(note), points_e)
    jacobians = np.zeros((len(points_c), 3, 6))  # of inverse(eMc exp(xi)) p_i at xi = 0: [-I, [q_i]x]
    jacobians[:, :, :3], jacobians[:, :, 3:] = -np.eye(3), se3.skew(points_c)
    gradient = jacobians.reshape(-1, 6).T @ (points_c - holes_c).reshape(-1)
    assert np.abs(gradient).max() < 1e-12  # m^2 (residuals ~3e-3 m, lever arms ~0.3 m)
