"""A board pose's covariance may not be inflated beyond what its image's corner residuals allow."""

import numpy as np
import pytest

from camtip import calibrate
from camtip.estimation.stats import chi2_quantile
from camtip.io.image_folder import COVARIANCE_BOUND_P, BoardView
from camtip.model import LocalizationNoise, Measurements, RobotPoseNoise, Setup
from camtip.simulate import simulate_hand_eye

pytestmark = pytest.mark.unit

SIGMA = np.array([2e-4, 5e-5, 5e-5, 2e-4, 2e-4, 2e-4])


def _view(own_sigma: float, pixel_sigma: float, freedom: float) -> BoardView:
    eye = np.eye(4)
    return BoardView(1, "image-1.png", "pose_fPe_1.yaml", eye, eye, np.eye(6), 0.3, pixel_sigma, np.zeros((1, 2)),
                     np.zeros((1, 2)), np.zeros((1, 3)), np.zeros(1, dtype=int), np.eye(6), own_sigma, freedom)


def test_the_bound_is_the_upper_confidence_limit_of_the_image_s_own_corner_variance():
    view = _view(0.4, 0.2, 102.0)
    assert view.covariance_bound == pytest.approx(4.0 * 102 / chi2_quantile(COVARIANCE_BOUND_P, 102))
    assert 1.3 < _view(0.2, 0.2, 102.0).covariance_bound < 1.7  # ~100 dof: at most ~1.5 x the variance
    assert _view(0.2, 0.2, float("inf")).covariance_bound == np.inf


def _board_data(scale: float, seed: int = 4) -> Measurements:
    count = 14
    sim = simulate_hand_eye(count, np.random.default_rng(seed), noise=LocalizationNoise(SIGMA[:3], float(SIGMA[3])),
                            robot_noise=RobotPoseNoise(0.0002, 0.0002))
    cMo = sim.cMo.copy()
    cMo[:, :3, 3] *= scale  # a wrong square size scales every board translation
    return Measurements(None, cMo, bMe=sim.bMe, numbers=list(range(1, count + 1)),
                        cMo_covariance=np.tile(np.diag(SIGMA**2), (count, 1, 1)),
                        cMo_covariance_bound=np.full(count, 1.5))


def _robot_noise_given() -> Setup:
    """A hand-eye setup with robot_pose_noise only (as `camtip collect` writes): the board's scale is estimated."""
    setup = Setup(np.full(3, np.nan), np.full(3, np.nan), np.full((4, 4), np.nan),
                  robot_pose_noise=RobotPoseNoise(0.0002, 0.0002))
    setup.robot_pose_noise_given = True
    return setup


def test_a_wrong_square_size_cannot_hide_in_the_board_noise():
    # --square 0.025 for a 27 mm board with the robot noise given: unbounded, the board covariance was inflated
    # to absorb it (the 308 x) and the fit "passed".
    result = calibrate(_board_data(0.025 / 0.027), _robot_noise_given())
    noise = result.diagnostics.noise
    assert noise["target_covariance_bound"] == 1.5 and noise["target_covariance_scale"] == pytest.approx(1.5)
    assert not noise["fit_test"]["passed"]
    codes = [w.code for w in result.diagnostics.warnings]
    assert "board_noise_bounded" in codes and "model_mismatch" in codes
    mismatch = next(str(w) for w in result.diagnostics.warnings if w.code == "model_mismatch")
    assert "square size" in mismatch and "hole_in_part" not in mismatch  # hand-eye has no setup point to blame
    # Without robot_pose_noise the robot's scale takes the misfit and is named a model error.
    assert "robot_noise_excess" in [w.code for w in calibrate(_board_data(0.025 / 0.027), None).diagnostics.warnings]


@pytest.mark.parametrize("setup", [None, _robot_noise_given()])
def test_right_data_stay_under_the_bound_and_quiet(setup):
    result = calibrate(_board_data(1.0), setup)
    assert result.diagnostics.noise["target_covariance_scale"] < 1.5
    assert not ({"board_noise_bounded", "robot_noise_excess", "model_mismatch"}
                & {w.code for w in result.diagnostics.warnings})
