"""The joint fit of camera, board and kinematics on simulated UR10e cells with kinematic errors (issue 30)."""

from __future__ import annotations

import numpy as np
import pytest

from camtip.simulate_arm import HELD_OUT, run_trial
from kinematics_fixtures import simulated_cell

pytestmark = pytest.mark.statistical

VIEW_SETS = ((15, 101), (19, 102), (23, 103))
"""(views fitted, views seed): three cells of issue 30's 15-23 views."""
TRIALS_PER_SET = 6
"""Per view set, fresh kinematic errors (0.5 mm / 2 mrad per joint) and corner noise (0.3 px)."""


@pytest.fixture(scope="module")
def trials():
    return [run_trial(simulated_cell(count + HELD_OUT, seed=1000 * views_seed + trial, views_seed=views_seed), count)
            for count, views_seed in VIEW_SETS for trial in range(TRIALS_PER_SET)]


def test_the_camera_covariance_is_honest(trials):
    # The mean of 18 NEES of a 6-dof estimate is 6 +- 0.82 (chi2(6)/18) if the covariance is right;
    # issue 30's band [4.5, 8] is -1.8 / +2.4 sigma of it. These seeds give 5.5; over 64 other trials
    # (bench/kinematics.py, its defaults) the mean is 6.48 +- 0.45.
    nees = np.mean([row.nees for row in trials])
    assert 4.5 <= nees <= 8.0, nees
    assert all(row.converged and row.free == 18 for row in trials)


def test_the_kinematics_reduce_the_held_out_error_against_a_rigid_arm(trials):
    held_out = np.sqrt(np.mean([row.held_out_m**2 for row in trials]))
    rigid = np.sqrt(np.mean([row.rigid_held_out_m**2 for row in trials]))
    # measured on these seeds: 0.12 mm against 2.3 mm; asserted with a wide margin
    assert held_out < 0.25 * rigid, (held_out, rigid)
    assert rigid > 0.001  # the rigid arm shows the gap: millimetres
    # both against the true camera (the kinematic fit's then holds the undetermined last-joint errors):
    # measured 0.67 mm against 2.4 mm
    camera = np.sqrt(np.mean([row.camera_true_error_m**2 for row in trials]))
    rigid_camera = np.sqrt(np.mean([row.rigid_camera_error_m**2 for row in trials]))
    assert camera < 0.5 * rigid_camera, (camera, rigid_camera)


def test_a_fit_of_up_to_23_views_is_fast(trials):
    assert max(row.seconds for row in trials) < 10.0  # issue 30's bound on a fit of 23 views
