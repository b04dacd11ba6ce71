"""calibrate() on whatever the readers accept never crashes: a finite answer or EstimationError.

The readers accept any finite number up to 1e6 in magnitude and any positive tolerance;
the data drawn here span that (unit slips, identical measurements, one measurement,
tolerances from 1e-12 to 1e6, extreme noise ratios).
"""

from __future__ import annotations

import os

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
import pytest

from camtip import se3
from camtip.calibration import calibrate
from camtip.errors import EstimationError
from camtip.io.result_json import result_to_dict
from camtip.model import LocalizationNoise, Measurements
from camtip.report.summary import format_summary
from camtip.simulate import cell_setup

pytestmark = pytest.mark.statistical

SCALE = float(os.environ.get("CAMTIP_HYPOTHESIS_SCALE", "1"))
"""CAMTIP_HYPOTHESIS_SCALE=50 with HYPOTHESIS_PROFILE=random for a long hunt."""


def hostile_case(seed: int):
    rng = np.random.default_rng(seed)
    count = int(rng.integers(1, 15))
    magnitude = 10.0 ** rng.uniform(-6, 6)
    quaternions = rng.normal(size=(count, 4))
    if rng.random() < 0.3:
        quaternions[:] = quaternions[0]
    translations = rng.uniform(-1, 1, size=(count, 3)) * (magnitude if rng.random() < 0.5 else 1.0)
    offsets = rng.uniform(-1, 1, size=(count, 3)) * (magnitude if rng.random() < 0.5 else 0.1)
    if rng.random() < 0.2:
        offsets[:] = offsets[0]
    measurements = Measurements(offsets, se3.pose_from_translation_quaternion(translations, quaternions))

    def tolerance() -> float:
        return float(10.0 ** rng.uniform(-12, 6))

    noise = cell_setup().localization_noise
    if rng.random() < 0.5:
        noise = None if rng.random() < 0.3 else LocalizationNoise(
            np.array([tolerance(), tolerance(), tolerance()]), min(tolerance(), np.pi))
    setup = cell_setup(
        prior_std_translation_m=tolerance() if rng.random() < 0.5 else 0.01,
        prior_std_rotation_rad=min(tolerance(), np.pi) if rng.random() < 0.5 else 0.035,
        offset_resolution_m=tolerance() if rng.random() < 0.5 else 0.001,
        hole_in_part=rng.uniform(-1, 1, 3) * (magnitude if rng.random() < 0.3 else 1.0),
        localization_noise=noise)
    return measurements, setup


def _answers(seed: int) -> bool:
    """True when calibrate() gives a finite, printable answer, False for an EstimationError."""
    measurements, setup = hostile_case(seed)
    try:
        result = calibrate(measurements, setup)
    except EstimationError:
        return False
    for array in (result.camera.aMb, result.camera.covariance, result.tooltip.in_end_effector, result.tooltip.covariance,
                  result.diagnostics.residuals["hole_in_camera"]):
        assert np.all(np.isfinite(array))
    se3.check_pose(result.camera.aMb, tolerance=1e-6)
    result_to_dict(result)
    format_summary(result)
    return True


@pytest.mark.unit
@settings(max_examples=int(15 * SCALE), deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_calibrate_gives_a_finite_answer_or_an_estimation_error(seed):
    _answers(seed)


def test_most_hostile_cases_get_an_answer():
    """30 fixed cases: each a finite answer or an EstimationError, and at least 24 answered.

    Measured: 30 of 30 answered (and 120 of 120 over seeds 0-59 and 1000-1059). The
    contract allows an EstimationError where the numbers break the arithmetic, but every
    one of these inputs is accepted by the readers and has a finite answer; a solver that
    refused more than one in five (or that raised on everything, which the check above
    alone would let pass) fails here.
    """
    answered = sum(_answers(seed) for seed in range(30))
    assert answered >= 24, answered
