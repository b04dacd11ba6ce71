"""The joint fit of camera, board and kinematics on simulated UR10e cells with kinematic errors (issue 30)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from camtip import se3
from camtip.estimation import kinematics as kin
from camtip.estimation.solver import gauss_newton
from camtip.estimation.unknowns import CAMERA, TARGET
from camtip.model import RobotPoseNoise
from kinematics_fixtures import simulated_cell

pytestmark = pytest.mark.statistical

HELD_OUT = 5
"""Views of each cell kept out of the fit, predicted from it."""
VIEW_SETS = ((15, 101), (19, 102), (23, 103))
"""(views fitted, views seed): three cells of issue 30's 15-23 views."""
TRIALS_PER_SET = 6
NO_WHITE_NOISE = RobotPoseNoise(0.0, 0.0)
"""The generator's arm has kinematic errors and no white pose noise: the model is told so."""


def _identifiable_camera(cell, blocks: kin.ArmPoseModel, fit: kin.KinematicFit) -> np.ndarray:
    """The camera the data determine: the fit of the same free parameters, no prior, on noiseless poses.

    The parameters that are not identifiable (the last joint's zero and translation along its
    axis are the camera's rotation and translation along that axis) stay at their nominal 0, so
    the camera that reproduces the true arm with them differs from ``eMk_true`` by those errors;
    the noiseless fit finds it exactly (its residuals vanish), and the noise is what the
    covariance must cover.
    """
    exact = kin.ArmPoseModel(blocks.arm, blocks.configurations, cell.cMo_true[: len(blocks)],
                             blocks.board_covariances, free=fit.identifiability.free, robot_noise=NO_WHITE_NOISE)
    start = exact.start({CAMERA: fit.eMc, TARGET: fit.bMo, kin.KINEMATICS: fit.fit.values[kin.KINEMATICS]})
    reference = gauss_newton(exact, np.linalg.inv(exact.covariances(start)), start)
    assert reference.data_cost < 1e-12  # the reduced parameters represent the true arm
    return reference.values[CAMERA]


def _held_out_error_m(cell, arm_fit, eMc: np.ndarray, bMo: np.ndarray, fitted: int) -> float:
    """RMS distance (m) between the board origin predicted in held-out views and where it is."""
    held = slice(fitted, fitted + HELD_OUT)
    predicted = se3.inverse(arm_fit.forward(cell.views.configurations[held]) @ eMc) @ bMo
    return float(np.sqrt(np.mean(np.sum((predicted[:, :3, 3] - cell.cMo_true[held, :3, 3]) ** 2, axis=1))))


@pytest.fixture(scope="module")
def trials():
    rows = []
    for count, views_seed in VIEW_SETS:
        for trial in range(TRIALS_PER_SET):
            cell = simulated_cell(count + HELD_OUT, seed=1000 * views_seed + trial, views_seed=views_seed)
            fitted = slice(0, count)
            blocks = kin.ArmPoseModel(cell.views.nominal, cell.views.configurations[fitted], cell.cMo[fitted],
                                      cell.covariances[fitted], robot_noise=NO_WHITE_NOISE)
            started = time.perf_counter()
            fit = kin.fit_kinematics(blocks, cell.camera_prior)
            seconds = time.perf_counter() - started
            reference = _identifiable_camera(cell, blocks, fit)
            error = se3.log_se3(se3.inverse(reference) @ fit.eMc)
            rigid_blocks = blocks.with_free(np.array([], dtype=int))
            start = rigid_blocks.start({})
            rigid = gauss_newton(rigid_blocks, np.linalg.inv(rigid_blocks.covariances(start)), start,
                                 [cell.camera_prior])
            rows.append(dict(
                nees=float(error @ np.linalg.solve(fit.camera_covariance(), error)),
                camera_error_m=float(np.linalg.norm(error[:3])),
                rigid_camera_error_m=float(np.linalg.norm(se3.log_se3(se3.inverse(cell.eMk_true)
                                                                      @ rigid.values[CAMERA])[:3])),
                held_out_m=_held_out_error_m(cell, fit.arm, fit.eMc, fit.bMo, count),
                rigid_held_out_m=_held_out_error_m(cell, cell.views.nominal, rigid.values[CAMERA],
                                                   rigid.values[TARGET], count),
                free=len(fit.identifiability.free), seconds=seconds, converged=fit.fit.converged))
    return rows


def test_the_camera_covariance_is_honest(trials):
    # the mean of 18 NEES of a 6-dof estimate: 6 +- 0.82 (chi2(6)/18) if the covariance is right;
    # issue 30's band [4.5, 8] is -1.8 / +2.4 sigma of that mean
    nees = np.mean([row["nees"] for row in trials])
    assert 4.5 <= nees <= 8.0, nees
    assert all(row["converged"] and row["free"] == 18 for row in trials)


def test_the_kinematics_reduce_the_held_out_error_against_a_rigid_arm(trials):
    held_out = np.sqrt(np.mean([row["held_out_m"] ** 2 for row in trials]))
    rigid = np.sqrt(np.mean([row["rigid_held_out_m"] ** 2 for row in trials]))
    # measured (seeds of VIEW_SETS): about 0.12 mm against 2.1 mm; asserted with a wide margin
    assert held_out < 0.25 * rigid, (held_out, rigid)
    assert rigid > 0.001  # the rigid arm shows the gap: millimetres
    camera = np.sqrt(np.mean([row["camera_error_m"] ** 2 for row in trials]))
    rigid_camera = np.sqrt(np.mean([row["rigid_camera_error_m"] ** 2 for row in trials]))
    assert camera < 0.25 * rigid_camera, (camera, rigid_camera)


def test_a_fit_of_23_views_is_fast(trials):
    assert max(row["seconds"] for row in trials) < 10.0  # issue 30's bound on a fit of 23 views
