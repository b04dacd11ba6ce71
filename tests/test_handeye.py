"""camtip handeye: ViSP pose files, closed form, refinement, spread, the command."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from camtip import se3
from camtip.cli import main
from camtip.estimation.handeye import (calibrate_hand_eye, closed_form, disagreement, disagreement_jacobians,
                                      spread)
from camtip.io.visp_yaml import HandEyeFileError, read_handeye_folder, read_pose_vector, write_pose_vector
from camtip.model import LocalizationNoise, RobotPoseNoise
from camtip.simulate import simulate_hand_eye

VECTOR = [0.1, -0.2, 0.5, 0.3, -0.2, 1.1]


def _expected(vector):
    return pin.SE3(pin.exp3(np.array(vector[3:])), np.array(vector[:3])).homogeneous


@pytest.mark.parametrize("text", [
    "rows: 6\ncols: 1\ndata:\n  - [0.1]\n  - [-0.2]\n  - [0.5]\n  - [0.3]\n  - [-0.2]\n  - [1.1]\n",
    "# a header\nexample: header\nrows: 6\ncols: 1\ndata: [0.1, -0.2, 0.5, 0.3, -0.2, 1.1]\n",
    "rows: 1\ncols: 6\ndata:\n  - [0.1, -0.2, 0.5, 0.3, -0.2, 1.1]\n",
    "%YAML:1.0\n---\npose: !!opencv-matrix\n  rows: 6\n  cols: 1\n  dt: d\n  data: [0.1, -0.2, 0.5, 0.3, -0.2, 1.1]\n",
    "[0.1, -0.2, 0.5, 0.3, -0.2, 1.1]\n",
])
def test_reader_is_tolerant_of_the_layouts_and_agrees_with_pinocchio(tmp_path, text):
    path = tmp_path / "pose_cPo_1.yaml"
    path.write_text(text)
    assert np.allclose(read_pose_vector(path), _expected(VECTOR), atol=1e-12)


@pytest.mark.parametrize("text, message", [
    ("rows: 6\ncols: 1\ndata: [1, 2, 3]\n", "wrong size"),
    ("rows: 3\ncols: 2\ndata: [1, 2, 3, 4, 5, 6]\n", "wrong size"),
    ("rows: 6\ncols: 1\ndata: [1, 2, 3, 4, 5, x]\n", "wrong size or type"),
    ("hello: world\n", "no pose vector"),
    ("data: [1, 2\n", "YAML syntax"),
])
def test_reader_refuses_bad_files_naming_them(tmp_path, text, message):
    path = tmp_path / "pose_fPe_3.yaml"
    path.write_text(text)
    with pytest.raises(HandEyeFileError, match=message) as info:
        read_pose_vector(path)
    assert info.value.path == str(path)


def test_writer_round_trips(tmp_path):
    pose = _expected(VECTOR)
    write_pose_vector(tmp_path / "p.yaml", pose, header="x")
    assert np.allclose(read_pose_vector(tmp_path / "p.yaml"), pose, atol=1e-14)


def _write_folder(folder, sim, robot="fPe"):
    folder.mkdir(exist_ok=True)
    for k in range(len(sim.bMe)):
        write_pose_vector(folder / f"pose_{robot}_{k}.yaml", sim.bMe[k])
        write_pose_vector(folder / f"pose_cPo_{k}.yaml", sim.cMo[k])


def test_folder_reading_and_its_errors(tmp_path):
    sim = simulate_hand_eye(4, np.random.default_rng(0))
    _write_folder(tmp_path / "a", sim, "rPe")
    data = read_handeye_folder(tmp_path / "a")
    assert data.indices == [0, 1, 2, 3] and np.allclose(data.bMe, sim.bMe, atol=1e-12)
    write_pose_vector(tmp_path / "a" / "pose_fPe_0.yaml", sim.bMe[0])
    with pytest.raises(HandEyeFileError, match="both"):
        read_handeye_folder(tmp_path / "a")
    (tmp_path / "a" / "pose_fPe_0.yaml").unlink()
    (tmp_path / "a" / "pose_cPo_2.yaml").unlink()
    with pytest.raises(HandEyeFileError, match="no partner") as info:
        read_handeye_folder(tmp_path / "a")
    assert "pose_rPe_2.yaml" in info.value.path and "pose_cPo_2.yaml" in str(info.value)
    with pytest.raises(HandEyeFileError, match="no such folder"):
        read_handeye_folder(tmp_path / "missing")


def test_disagreement_jacobians_match_finite_differences():
    rng = np.random.default_rng(8)
    sim = simulate_hand_eye(6, rng)
    # Off the solution, so that the Jr^-1 terms matter.
    eMc = sim.eMc_true @ se3.exp_se3(np.concatenate([rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.2]))
    bMo = sim.bMo_true @ se3.exp_se3(np.concatenate([rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.2]))
    analytic = disagreement_jacobians(sim.bMe, sim.cMo, eMc, bMo)
    step = 1e-6
    for k in range(12):
        d = np.zeros(12)
        d[k] = step
        plus = disagreement(sim.bMe, sim.cMo, eMc @ se3.exp_se3(d[:6]), bMo @ se3.exp_se3(d[6:]))
        minus = disagreement(sim.bMe, sim.cMo, eMc @ se3.exp_se3(-d[:6]), bMo @ se3.exp_se3(-d[6:]))
        assert np.abs((plus - minus) / (2 * step) - analytic[:, :, k]).max() < 1e-7, k


def test_noise_free_data_give_the_truth():
    none = LocalizationNoise(np.zeros(3), 0.0)
    sim = simulate_hand_eye(6, np.random.default_rng(1), noise=none, robot_noise=RobotPoseNoise(0.0, 0.0))
    assert np.allclose(closed_form(sim.bMe, sim.cMo), sim.eMc_true, atol=1e-9)
    fit = calibrate_hand_eye(sim.bMe, sim.cMo)
    assert np.allclose(fit.eMc, sim.eMc_true, atol=1e-9) and np.allclose(fit.bMo, sim.bMo_true, atol=1e-9)
    assert fit.spread.translation_rms_m < 1e-9


def test_refinement_beats_the_closed_form_and_reports_an_honest_covariance():
    """60 seeded trials of 10 poses.

    The refinement is at least as accurate as the closed form (Park's), in rotation and
    translation (RMS over trials, 5 % margin for Monte Carlo noise). Its covariance
    (isotropic weights with the two variances estimated from the residuals, while the
    true noise is anisotropic and couples rotation into translation through the lever
    arms) must predict the camera error RMS within a factor 1.5 either way: the sampling
    spread of the RMS is ~7 % here, the rest is the model's approximation (measured:
    0.83 in translation, 0.99 in rotation).
    """
    rng = np.random.default_rng(3)
    refined, start, predicted = [], [], []
    for _ in range(60):
        sim = simulate_hand_eye(10, rng)
        fit = calibrate_hand_eye(sim.bMe, sim.cMo)
        for target, eMc in ((refined, fit.eMc), (start, fit.eMc_closed_form)):
            error = se3.log_se3(se3.inverse(eMc) @ sim.eMc_true)
            target.append([error[:3] @ error[:3], error[3:] @ error[3:]])
        predicted.append([np.trace(fit.camera_covariance[:3, :3]), np.trace(fit.camera_covariance[3:, 3:])])
    refined, start, predicted = (np.sqrt(np.mean(x, axis=0)) for x in (refined, start, predicted))
    assert np.all(refined <= 1.05 * start), (refined, start)
    assert np.all((predicted / 1.5 < refined) & (refined < 1.5 * predicted)), (refined, predicted)


def test_spread_is_distance_and_angle_from_the_target():
    sim = simulate_hand_eye(5, np.random.default_rng(4))
    fit = calibrate_hand_eye(sim.bMe, sim.cMo)
    poses = sim.bMe @ fit.eMc @ sim.cMo
    s = spread(sim.bMe, fit.eMc, sim.cMo, fit.bMo)
    k = 2
    assert np.isclose(s.translation_m[k], np.linalg.norm(poses[k, :3, 3] - fit.bMo[:3, 3]))
    assert np.isclose(s.rotation_rad[k], np.linalg.norm(pin.log3(fit.bMo[:3, :3].T @ poses[k, :3, :3])))
    assert np.isclose(s.rotation_rms_rad, np.sqrt(np.mean(s.rotation_rad**2)))


def test_one_rotation_axis_is_warned_about():
    sim = simulate_hand_eye(5, np.random.default_rng(5))
    # Every pose turned about the same base axis through one point: one motion axis only.
    base = sim.bMe[0]
    turns = [se3.make_pose(se3.exp_so3(np.array([0.0, 0.0, a])), np.zeros(3)) for a in (0, 0.3, 0.6, 0.9)]
    bMe = np.array([t @ base for t in turns])
    bMo = bMe[0] @ sim.eMc_true @ sim.cMo[0]
    cMo = se3.inverse(bMe @ sim.eMc_true) @ bMo
    assert any("one axis" in w for w in calibrate_hand_eye(bMe, cMo).warnings)


def test_command_writes_the_documented_json(tmp_path, capsys):
    sim = simulate_hand_eye(8, np.random.default_rng(6))
    _write_folder(tmp_path / "d", sim)
    out = tmp_path / "he.json"
    assert main(["handeye", str(tmp_path / "d"), "--json", str(out)]) == 0
    assert "RMS" in capsys.readouterr().out
    result = json.loads(out.read_text())
    camera = result["camera_in_end_effector"]
    assert set(camera) >= {"translation", "quaternion_xyzw", "rpy", "covariance"}
    assert np.linalg.norm(np.subtract(camera["translation"], sim.eMc_true[:3, 3])) < 0.005
    assert len(result["spread"]["poses"]) == 8 and result["spread"]["rotation_rms_rad"] > 0
    assert np.array(result["target_in_base"]["covariance"]).shape == (6, 6)


def test_command_bad_input_exits_2_with_one_line(tmp_path, capsys):
    (tmp_path / "e").mkdir()
    (tmp_path / "e" / "pose_fPe_1.yaml").write_text("rows: 6\n")
    (tmp_path / "e" / "pose_cPo_1.yaml").write_text("rows: 6\n")
    assert main(["handeye", str(tmp_path / "e"), "--json", str(tmp_path / "x.json")]) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1 and "pose_" in error
    assert not (tmp_path / "x.json").exists()
