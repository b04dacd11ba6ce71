"""`camtip handeye` refines its closed-form start, and the refinement pays where it matters.

Compared through the public call (:func:`camtip.api.handeye` on a folder of ViSP pose
files) with an independent closed form, OpenCV's ``calibrateHandEye`` (Park and Martin's
method, the one camtip starts from), on the same seeded data.
"""

from __future__ import annotations

import numpy as np
import pytest

from camtip import se3
from camtip.api import handeye
from camtip.io.visp_yaml import write_pose_vector
from camtip.model import RobotPoseNoise
from camtip.simulate import simulate_hand_eye

pytestmark = pytest.mark.statistical

TRIALS = 20
POSES = 6


def _camera_pose(result) -> np.ndarray:
    """``eMc`` of a hand-eye result."""
    return result.camera.aMb


def _write_folder(folder, bMe, cMo):
    folder.mkdir()
    for k in range(len(bMe)):
        write_pose_vector(folder / f"pose_fPe_{k}.yaml", bMe[k])
        write_pose_vector(folder / f"pose_cPo_{k}.yaml", cMo[k])


def _opencv_park(bMe, cMo) -> np.ndarray:
    import cv2

    rotation, translation = cv2.calibrateHandEye(
        list(bMe[:, :3, :3]), list(bMe[:, :3, 3]), list(cMo[:, :3, :3]), list(cMo[:, :3, 3]),
        method=cv2.CALIB_HAND_EYE_PARK)
    return se3.make_pose(rotation, np.ravel(translation))


def _squared_errors(eMc, truth) -> tuple[float, float]:
    xi = se3.log_se3(se3.inverse(eMc) @ truth)
    return float(xi[:3] @ xi[:3]), float(xi[3:] @ xi[3:])


def test_refinement_clearly_beats_the_closed_form_in_translation(tmp_path):
    """20 seeded trials of 6 chessboard poses, paired: the same data for both methods.

    Detection noise ``simulate_hand_eye``'s default (1 mm in depth, 0.3 mm across,
    2 mrad); a repeatable robot (0.1 mm, 0.1 mrad; the UR10e's ISO 9283 repeatability
    is +-0.05 mm). There the closed form's translation suffers from the detection's
    rotation noise and the refinement recovers much of it.

    Measured (seeds 0-19, 20 trials each): refined / closed-form RMS camera error
    0.53 +- 0.08 (worst 0.71) in translation, 0.92 +- 0.06 (worst 1.00) in rotation.
    Returning the closed-form start gives exactly 1.0. Limits: 0.85 in translation
    (4 standard deviations above the measured mean, 0.15 below the broken value), and
    no loss beyond 10 % in rotation.
    """
    rng = np.random.default_rng(2024)
    refined, closed = [], []
    for trial in range(TRIALS):
        sim = simulate_hand_eye(POSES, rng, robot_noise=RobotPoseNoise(1e-4, 1e-4))
        folder = tmp_path / f"poses{trial}"
        _write_folder(folder, sim.bMe, sim.cMo)
        refined.append(_squared_errors(_camera_pose(handeye(folder)), sim.eMc_true))
        closed.append(_squared_errors(_opencv_park(sim.bMe, sim.cMo), sim.eMc_true))
    ratio = np.sqrt(np.mean(refined, axis=0) / np.mean(closed, axis=0))
    assert ratio[0] < 0.85, ratio
    assert ratio[1] < 1.10, ratio
