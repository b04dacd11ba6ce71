"""The setup's robot_repeatability: an estimated robot noise above it is a model error, said as such."""

import numpy as np
import pytest

from camtip import calibrate
from camtip.errors import SetupError
from camtip.io.setup_yaml import read_setup, write_setup
from camtip.model import (DEFAULT_REPEATABILITY_ROTATION_RAD, DEFAULT_REPEATABILITY_TRANSLATION_M, Measurements,
                          RobotPoseNoise)
from camtip.simulate import cell_setup, simulate_eye_to_hand, simulate_hand_eye

from systematic_fixtures import systematic_hand_eye

pytestmark = pytest.mark.statistical

EXCESS = "robot_noise_excess"


def _codes(result) -> list[str]:
    return [w.code for w in result.diagnostics.warnings]


def _measurements(sim) -> Measurements:
    return Measurements(None, sim.cMo, bMe=sim.bMe, numbers=list(range(1, len(sim.bMe) + 1)))


def test_the_setup_reads_validates_and_writes_robot_repeatability(tmp_path):
    path = tmp_path / "setup.yaml"
    path.write_text("robot_repeatability: {translation_m: 0.0001, rotation_rad: 0.0002}\n")
    setup = read_setup(path, purpose="handeye")
    assert setup.robot_repeatability == RobotPoseNoise(0.0001, 0.0002)
    assert read_setup(_write(tmp_path, "{}\n"), purpose="handeye").robot_repeatability == RobotPoseNoise(
        DEFAULT_REPEATABILITY_TRANSLATION_M, DEFAULT_REPEATABILITY_ROTATION_RAD)
    written = tmp_path / "written.yaml"
    write_setup(written, cell_setup(robot_repeatability=RobotPoseNoise(0.0003, 0.0006)))
    assert read_setup(written).robot_repeatability == RobotPoseNoise(0.0003, 0.0006)
    for text, message in (("robot_repeatability: {translation_m: -1}\n", "should be a positive number"),
                          ("robot_repeatability: {rotation_rad: 4}\n", "larger than pi"),
                          ("robot_repeatability: {translation: 0.001}\n", "unknown key")):
        with pytest.raises(SetupError, match=message) as info:
            read_setup(_write(tmp_path, text), purpose="handeye")
        assert info.value.line == 1


def _write(tmp_path, text):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return path


def test_a_systematic_arm_error_is_named_with_its_size_and_the_candidates():
    data = systematic_hand_eye(16, 3)
    result = calibrate(data.measurements, None)
    message = next(w.message for w in result.diagnostics.warnings if w.code == EXCESS)
    for candidate in ("square size", "intrinsics", "pairing", "kinematics", "x the robot_repeatability"):
        assert candidate in message
    assert set(result.diagnostics.noise["robot_noise_excess"]) == {"robot_translation", "robot_rotation"}
    # With a repeatability that allows the error (3 mm, 6 mrad: twice the generator's per-axis RMS) it is quiet.
    tolerant = cell_setup(robot_repeatability=RobotPoseNoise(0.003, 0.006))
    tolerant.eMc_nominal, tolerant.localization_noise = np.full((4, 4), np.nan), None  # no prior, noise estimated
    assert EXCESS not in _codes(calibrate(data.measurements, tolerant))


def test_a_wrong_square_size_eye_to_hand_is_a_model_error_not_robot_noise():
    # --square 0.035 for a 27 mm board: every board translation 35/27 too long.
    sim = simulate_eye_to_hand(12, np.random.default_rng(5))
    sim.cMo[:, :3, 3] *= 0.035 / 0.027
    assert EXCESS in _codes(calibrate(_measurements(sim), None, configuration="eye_to_hand"))


def test_false_alarm_rate_on_correct_data_at_most_one_in_forty():
    # The suite's generators at their default noise (robot 0.5 mm / 0.5 mrad: at the default repeatability in
    # translation, half of it in rotation). The test is at p = 0.001 per group; the estimate is not exactly
    # chi-square (groups partly confounded), so allow 1 alarm in 40 trials, the bound. Measured: 1 in 240
    # (`bench/handeye.py --repeatability-alarms --trials 40 --seed 7`: 5, 10, 20 poses, both configurations).
    rng = np.random.default_rng(2026)
    alarms = 0
    for trial in range(40):
        simulate, configuration = ((simulate_hand_eye, "eye_in_hand") if trial % 2 else
                                   (simulate_eye_to_hand, "eye_to_hand"))
        sim = simulate((5, 10, 20)[trial % 3], rng)
        alarms += EXCESS in _codes(calibrate(_measurements(sim), None, configuration=configuration))
    assert alarms <= 1
