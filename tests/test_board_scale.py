"""The robot's test of the board poses' scale (square size, focal length): model, test, message, refusal."""

from __future__ import annotations

import re

import numpy as np
import pytest

from camtip import calibrate, se3
from camtip.estimation.board_scale import (DEPTH_SCALE, SQUARE_SCALE, BoardScaleModel, BoardUnits, line_of_sight,
                                           scale_failure)
from camtip.estimation.eye_to_hand import EyeToHandModel
from camtip.estimation.fused import FusedData, FusedNoise, RobotPoseModel
from camtip.estimation.unknowns import CAMERA, CAMERA_IN_BASE, TARGET, TARGET_ON_END_EFFECTOR
from camtip.model import DEFAULT_TARGET_NOISE, Measurements, RobotPoseNoise
from camtip.simulate import simulate_eye_to_hand, simulate_hand_eye

pytestmark = pytest.mark.unit

SQUARE_GIVEN, SQUARE_TRUE = 0.035, 0.027
"""The issue's case: a 27 mm board solved with --square 0.035."""


def _measurements(simulation, cMo=None) -> Measurements:
    count = len(simulation.bMe)
    return Measurements(None, simulation.cMo if cMo is None else cMo, bMe=simulation.bMe, numbers=list(range(count)))


def _scaled(cMo: np.ndarray, factor: float, along: np.ndarray | None = None) -> np.ndarray:
    """Board poses with their translation (or its part along ``along``) ``factor`` times as long."""
    out = cMo.copy()
    t = out[:, :3, 3]
    out[:, :3, 3] = factor * t if along is None else t + (factor - 1.0) * np.outer(t @ along, along)
    return out


def _check(result, key: str) -> dict:
    return next(c for c in result.diagnostics.scale_tests if c["of"] == {SQUARE_SCALE: "square size",
                                                                          DEPTH_SCALE: "focal length"}[key])


@pytest.mark.parametrize("key", [SQUARE_SCALE, DEPTH_SCALE])
@pytest.mark.parametrize("configuration", ["eye_in_hand", "eye_to_hand"])
def test_the_scale_column_is_the_derivative_of_the_residuals(rng, key, configuration):
    """The analytic column d r / d k against central differences at k = 1.3 (mutant: cRo instead of cRo^T)."""
    if configuration == "eye_in_hand":
        sim = simulate_hand_eye(6, rng)
        inner = RobotPoseModel(FusedData(sim.bMe, sim.cMo), FusedNoise(DEFAULT_TARGET_NOISE, RobotPoseNoise()))
        values = {CAMERA: sim.eMc_true, TARGET: sim.bMo_true}
    else:
        sim = simulate_eye_to_hand(6, rng)
        inner = EyeToHandModel(sim.bMe, sim.cMo, FusedNoise(DEFAULT_TARGET_NOISE, RobotPoseNoise()))
        values = {CAMERA_IN_BASE: sim.bMc_true, TARGET_ON_END_EFFECTOR: sim.eMo_true}
    model = BoardScaleModel(inner, key)
    at = {**values, key: np.array([1.3])}
    r = model.residuals(at)
    column = model.jacobians(at, r)[:, :, -1]
    h = 1e-6
    numeric = (model.residuals({**at, key: np.array([1.3 + h])}) - model.residuals({**at, key: np.array([1.3 - h])}))
    assert np.allclose(column, numeric / (2 * h), atol=1e-7)


def test_the_line_of_sight_is_the_optical_axis_of_boards_straight_ahead():
    cMo = np.tile(np.eye(4), (3, 1, 1))
    cMo[:, :3, 3] = [[0.02, 0.0, 0.5], [-0.02, 0.01, 0.6], [0.0, -0.01, 0.4]]
    assert np.allclose(line_of_sight(cMo), [0.0, 0.0, 1.0], atol=0.03)


def test_correct_boards_pass_both_scale_tests_and_stay_determined(rng):
    sim = simulate_hand_eye(15, rng)
    result = calibrate(_measurements(sim), None)
    assert result.determined
    assert [c["failed"] for c in result.diagnostics.scale_tests] == [False, False]
    assert "board_scale" not in [w.code for w in result.diagnostics.warnings]


@pytest.mark.parametrize("configuration", ["eye_in_hand", "eye_to_hand"])
def test_a_wrong_square_is_not_determined_and_the_square_the_data_indicate_is_named(rng, configuration):
    """Board poses from a 27 mm board solved with 35 mm squares: every translation 35/27 times too long."""
    if configuration == "eye_in_hand":
        sim = simulate_hand_eye(12, rng)
    else:
        sim = simulate_eye_to_hand(12, rng)
    measurements = _measurements(sim, _scaled(sim.cMo, SQUARE_GIVEN / SQUARE_TRUE))
    measurements.board_units = BoardUnits(SQUARE_GIVEN, 606.6)
    result = calibrate(measurements, None, configuration=configuration)
    assert not result.determined
    square = _check(result, SQUARE_SCALE)
    assert square["failed"]
    # the square indicated within 4 of its sigmas (and that sigma well below a millimetre) of the truth
    assert abs(SQUARE_GIVEN * square["value"] - SQUARE_TRUE) < 4 * SQUARE_GIVEN * square["std"]
    assert SQUARE_GIVEN * square["std"] < 5e-4
    [message] = [w.message for w in result.diagnostics.warnings if w.code == "board_scale"]
    named = re.search(r"agree on a ([0-9.]+) ± ([0-9.]+) mm square, not 35.0", message)
    assert named and abs(float(named[1]) - 1e3 * SQUARE_TRUE) < 4 * float(named[2]) + 0.01
    assert any("scale" in reason for reason in result.undetermined_reasons)


def test_a_wrong_focal_length_is_named_when_the_boards_depth_varies(rng):
    """Depths 2 % too long along the line of sight (fx 2 % too large), boards at 0.4-0.7 m."""
    sim = simulate_hand_eye(20, rng)
    sight = line_of_sight(sim.cMo)
    measurements = _measurements(sim, _scaled(sim.cMo, 1.02, sight))
    measurements.board_units = BoardUnits(0.027, 612.0)
    result = calibrate(measurements, None)
    focal = _check(result, DEPTH_SCALE)
    assert focal["failed"] and not result.determined
    assert abs(focal["value"] - 1 / 1.02) < 4 * focal["std"]
    [message] = [w.message for w in result.diagnostics.warnings if w.code == "board_scale"]
    assert f"focal length fx of {612.0 * focal['value']:.1f}" in message


def test_the_message_names_the_best_explanation_first_and_both_when_both_fail():
    from camtip.estimation.board_scale import ScaleCheck
    from camtip.estimation.consistency import ScoreTest

    square = ScaleCheck(SQUARE_SCALE, ScoreTest((SQUARE_SCALE,), 40.0, 1, 2e-10, np.zeros(1)), 0.7714, 0.0029, np.zeros(6))
    focal = ScaleCheck(DEPTH_SCALE, ScoreTest((DEPTH_SCALE,), 30.0, 1, 4e-8, np.zeros(1)), 0.80, 0.01, np.zeros(6))
    text = scale_failure([focal, square], BoardUnits(0.035, 600.0))
    assert text.index("27.0 ± 0.1 mm square, not 35.0") < text.index("focal length fx of 480.0 ± 6.0 px, not 600.0")
    assert "chi-square 40.0" in text
    # each value indicated holds with the other scale as given
    assert "not 35.0 (at the focal length given)" in text and "not 600.0 (at the square size given)" in text
    passing = ScaleCheck(SQUARE_SCALE, ScoreTest((SQUARE_SCALE,), 1.0, 1, 0.3, np.zeros(1)), 1.0, 0.01, np.zeros(6))
    assert scale_failure([passing]) is None
    assert "0.990 ± 0.010 times the size given" in scale_failure(
        [ScaleCheck(SQUARE_SCALE, ScoreTest((SQUARE_SCALE,), 20.0, 1, 1e-5, np.zeros(1)), 0.99, 0.01, np.zeros(6))])


@pytest.mark.parametrize("key", [SQUARE_SCALE, DEPTH_SCALE])
def test_the_camera_shift_per_percent_is_what_a_percent_of_scale_does_to_the_camera(rng, key):
    """The first-order sensitivity against a calibration of boards 1 % deeper (or larger): within 10 %."""
    sim = simulate_hand_eye(15, rng)
    base = calibrate(_measurements(sim), None)
    along = line_of_sight(sim.cMo) if key == DEPTH_SCALE else None
    moved = calibrate(_measurements(sim, _scaled(sim.cMo, 1.01, along)), None)
    xi = se3.log_se3(se3.inverse(base.camera.aMb) @ moved.camera.aMb)
    predicted = np.array(_check(base, key)["camera_shift_per_percent"])
    assert np.linalg.norm(predicted[:3]) > 1e-3  # millimetres per percent at 0.4-0.7 m
    assert np.linalg.norm(xi[:3] - predicted[:3]) < 0.1 * np.linalg.norm(predicted[:3])


def test_the_value_indicated_takes_the_variance_factor_only_when_the_noise_was_estimated():
    """Without a refit, the ± of the value indicated is the scale-free fit's, times the square root of its
    variance factor (data cost per redundant row) when the noise came from these residuals, as it is when
    the noise was given (mutants: the factor never or always applied)."""
    from camtip.estimation.board_scale import SCALE_ITERATIONS, check_board_scales
    from camtip.estimation.solver import gauss_newton

    sim = simulate_hand_eye(10, np.random.default_rng(12))
    inner = RobotPoseModel(FusedData(sim.bMe, sim.cMo), FusedNoise(DEFAULT_TARGET_NOISE, RobotPoseNoise()))
    values = {CAMERA: sim.eMc_true, TARGET: sim.bMo_true}
    weights = np.linalg.inv(inner.covariances(values))
    fit = gauss_newton(inner, weights, values, [])
    kept = np.arange(len(sim.bMe))
    given = check_board_scales(inner, fit, kept, [], noise_estimated=False)
    estimated = check_board_scales(inner, fit, kept, [], noise_estimated=True)
    for plain, scaled in zip(given, estimated):
        model, start = BoardScaleModel(inner, plain.key), {**fit.values, plain.key: np.ones(1)}
        at_fit = np.linalg.inv(model.covariances(start))  # the weights at the fit, as the check takes them
        free = gauss_newton(model, at_fit, start, [], max_iterations=SCALE_ITERATIONS)
        factor = free.data_cost / free.redundancy
        assert abs(factor - 1.0) > 0.05, factor  # the case tells the two apart
        assert scaled.value == plain.value
        assert scaled.std == pytest.approx(plain.std * np.sqrt(factor), rel=1e-9)
