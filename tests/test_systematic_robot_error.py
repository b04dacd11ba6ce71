"""Hand-eye with a systematic robot-pose error (an arm's kinematics, camtip.arm): the gating must not eat the data."""

import numpy as np
import pytest

from camtip import calibrate, se3
from camtip.estimation.stats import chi2_quantile
from camtip.model import LocalizationNoise
from camtip.simulate import Scenario, cell_setup, simulate

from systematic_fixtures import systematic_hand_eye

pytestmark = pytest.mark.statistical

ELLIPSOID = chi2_quantile(0.999, 6)
"""The 99.9 % ellipsoid of a 6-dof camera pose: a subset's camera must lie inside it about the full set's."""


def _distance2(camera, reference) -> float:
    xi = se3.log_se3(se3.inverse(camera.aMb) @ reference.aMb)
    return float(xi @ np.linalg.solve(camera.covariance, xi))


def test_a_gating_that_would_eat_the_data_is_rescued_and_says_under_which_noise():
    # Seed 0, 13 views: without the rescue the default robot noise (0.5 mm) rejected 6 of the 13 poses as gross
    # errors (outlier_share, model_mismatch).
    data = systematic_hand_eye(13, 0)
    result = calibrate(data.measurements, None)
    assert result.determined and not result.diagnostics.unobservable
    assert result.diagnostics.outliers == []
    rescued = result.diagnostics.noise["rescued_gating"]
    assert rescued and rescued[0]["rejected"] > 13 / 3 and rescued[0]["count"] == 13
    assert rescued[0]["noise"]["robot_translation_m"] == pytest.approx(0.0005)
    assert "noise_rescaled" in [w.code for w in result.diagnostics.warnings]


@pytest.mark.parametrize("count, seed", [(13, 0), (16, 4)])
def test_every_leave_one_out_and_random_twelve_view_subset_is_determined_near_the_full_set(count, seed):
    data = systematic_hand_eye(count, seed)
    full = calibrate(data.measurements, None)
    assert full.determined
    rng = np.random.default_rng(seed)
    subsets = [np.delete(np.arange(count), k) for k in range(count)]
    subsets += [np.sort(rng.choice(count, 12, replace=False)) for _ in range(4)]
    for keep in subsets:
        part = calibrate(data.measurements.subset(keep), None)
        assert part.determined, keep
        # Nested data: the subset's camera is closer to the full set's than an independent estimate would be.
        assert _distance2(part.camera, full.camera) < ELLIPSOID, keep


def test_widget_lines_whose_noise_is_far_above_the_start_are_rescued_too():
    # The one noise loop: widget lines without localization_noise start from a 3 mm isotropic sigma; with a
    # 30 mm / 10 mm localisation noise the first pass rejected 11 of 12 lines.
    noisy = cell_setup(localization_noise=LocalizationNoise(np.array([0.03, 0.01, 0.01]), 0.02))
    sim = simulate(Scenario(measurements=12), np.random.default_rng(0), noisy)
    result = calibrate(sim.measurements, cell_setup(localization_noise=None))
    assert result.diagnostics.outliers == []
    (message,) = [w.message for w in result.diagnostics.warnings if w.code == "noise_rescaled"]
    assert "11 of 12 measurements rejected under the noise isotropic sigma 3.00 mm" in message
