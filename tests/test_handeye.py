"""camtip handeye: ViSP pose files, closed form, refinement, spread, the command."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from camtip import se3
from camtip.cli import main
from camtip import calibrate
from camtip.estimation.fused import FusedData, jacobians, residuals
from camtip.estimation.handeye import closed_form, spread
from camtip.io.handeye_folder import read_handeye_folder
from camtip.io.visp_yaml import HandEyeFileError, read_pose_vector, write_pose_vector
from camtip.model import LocalizationNoise, Measurements, RobotPoseNoise
from camtip.simulate import simulate_hand_eye
from file_fixtures import write_pose_folder as _write_folder

pytestmark = pytest.mark.unit

VECTOR = [0.1, -0.2, 0.5, 0.3, -0.2, 1.1]


def calibrate_hand_eye(bMe, cMo, setup=None):
    """Hand-eye through the one calibration entry, as ``camtip handeye`` calls it."""
    return calibrate(Measurements(None, cMo, bMe=bMe, numbers=list(range(len(bMe)))), setup)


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
    (tmp_path / "a" / "pose_rPe_3.yaml").unlink()
    data = read_handeye_folder(tmp_path / "a")
    assert data.indices == [0, 1] and data.skipped == [2, 3] and np.allclose(data.cMo, sim.cMo[:2], atol=1e-12)
    assert data.warnings == [f"{tmp_path / 'a' / 'pose_rPe_2.yaml'}: no pose_cPo_2.yaml for this robot pose; skipped",
                             f"{tmp_path / 'a' / 'pose_cPo_3.yaml'}: no pose_rPe_3.yaml for this board pose; skipped"]
    for k in (0, 1):
        (tmp_path / "a" / f"pose_cPo_{k}.yaml").unlink()
    with pytest.raises(HandEyeFileError, match="no pose has both its files") as info:
        read_handeye_folder(tmp_path / "a")
    assert info.value.found == "robot poses 0, 1, 2, board poses 3"
    with pytest.raises(HandEyeFileError, match="no such folder"):
        read_handeye_folder(tmp_path / "missing")


@pytest.mark.end_to_end
def test_command_skips_a_robot_pose_without_its_board_pose(tmp_path, capsys):
    """A grabber's pose_fPe_N.yaml without pose_cPo_N.yaml (the board not seen): skipped with a warning that
    names it, the others calibrated; with fewer than 3 pairs left, exit 2 saying which were skipped."""
    sim = simulate_hand_eye(6, np.random.default_rng(6))
    _write_folder(tmp_path / "d", sim)
    (tmp_path / "d" / "pose_cPo_4.yaml").unlink()
    out = tmp_path / "he.json"
    assert main(["handeye", str(tmp_path / "d"), "--json", str(out)]) == 0
    warning = f"{tmp_path / 'd' / 'pose_fPe_4.yaml'}: no pose_cPo_4.yaml for this robot pose; skipped"
    assert warning in capsys.readouterr().out
    result = json.loads(out.read_text())
    assert any(warning in w for w in result["warnings"]) and len(result["spread"]["poses"]) == 5
    for k in (0, 1, 2):
        (tmp_path / "d" / f"pose_cPo_{k}.yaml").unlink()
    out.unlink()
    assert main(["handeye", str(tmp_path / "d"), "--json", str(out)]) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1 and not out.exists()
    assert "too few usable poses" in error and "found 2: 2 pose pair(s); pose(s) 0, 1, 2, 4 skipped" in error


def test_pose_block_jacobians_match_finite_differences():
    rng = np.random.default_rng(8)
    sim = simulate_hand_eye(6, rng)
    # Off the solution, so that the Jr^-1 terms matter.
    eMc = sim.eMc_true @ se3.exp_se3(np.concatenate([rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.2]))
    bMo = sim.bMo_true @ se3.exp_se3(np.concatenate([rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.2]))
    data = FusedData(sim.bMe, sim.cMo)
    analytic = jacobians(eMc, bMo, data)
    step = 1e-6
    for k in range(12):
        d = np.zeros(12)
        d[k] = step
        plus = residuals(eMc @ se3.exp_se3(d[:6]), bMo @ se3.exp_se3(d[6:]), data)
        minus = residuals(eMc @ se3.exp_se3(-d[:6]), bMo @ se3.exp_se3(-d[6:]), data)
        assert np.abs((plus - minus) / (2 * step) - analytic[:, :, k]).max() < 1e-7, k


def test_noise_free_data_give_the_truth():
    none = LocalizationNoise(np.zeros(3), 0.0)
    sim = simulate_hand_eye(6, np.random.default_rng(1), noise=none, robot_noise=RobotPoseNoise(0.0, 0.0))
    assert np.allclose(closed_form(sim.bMe, sim.cMo), sim.eMc_true, atol=1e-9)
    fit = calibrate_hand_eye(sim.bMe, sim.cMo)
    assert np.allclose(fit.camera.aMb, sim.eMc_true, atol=1e-9) and np.allclose(fit.target.aMb, sim.bMo_true, atol=1e-9)
    assert fit.spread.translation_rms_m < 1e-9


@pytest.fixture(scope="module")
def noise_estimated_trials():
    """60 seeded trials of 12 poses, anisotropic board noise and robot noise, no noise model
    given: per trial the squared errors ``[translation, rotation]`` of the refined estimate
    and of its closed-form start, the traces of the reported covariance's two blocks, the
    NEES of the camera's xi, and whether the noise was estimated with nothing undetermined.
    Shared by the two tests below (one Monte Carlo, not two)."""
    rng = np.random.default_rng(3)
    trials = {"refined": [], "start": [], "predicted": [], "nees": [], "estimated": []}
    for _ in range(60):
        sim = simulate_hand_eye(12, rng)
        fit = calibrate_hand_eye(sim.bMe, sim.cMo)
        for name, eMc in (("refined", fit.camera.aMb), ("start", fit.start_eMc)):
            error = se3.log_se3(se3.inverse(eMc) @ sim.eMc_true)
            trials[name].append([error[:3] @ error[:3], error[3:] @ error[3:]])
        covariance = fit.camera.covariance
        trials["predicted"].append([np.trace(covariance[:3, :3]), np.trace(covariance[3:, 3:])])
        xi = se3.log_se3(se3.inverse(fit.camera.aMb) @ sim.eMc_true)
        trials["nees"].append(xi @ np.linalg.solve(covariance, xi))
        trials["estimated"].append(bool(fit.diagnostics.noise["estimated"]) and fit.diagnostics.unobservable == [])
    return {name: np.array(values) for name, values in trials.items()}


@pytest.mark.statistical
def test_refinement_beats_the_closed_form_and_reports_an_honest_covariance(noise_estimated_trials):
    """The 60 trials of 12 poses above.

    The refinement is at least as accurate as the closed form (Park's), in rotation and
    translation (RMS over trials, 5 % margin for Monte Carlo noise; measured 0.66 and 0.97).
    Its covariance (the noise estimated from the residuals, while the true noise is
    anisotropic and couples rotation into translation through the lever arms) must predict
    the camera error RMS within a factor 1.5 either way: the sampling spread of the RMS is
    ~6 % here, the rest is the model's approximation (measured: 0.99 in translation, 0.98
    in rotation; 0.91-1.16 over seeds 1, 3, 31).
    """
    refined, start, predicted = (np.sqrt(noise_estimated_trials[name].mean(axis=0))
                                 for name in ("refined", "start", "predicted"))
    assert np.all(refined <= 1.05 * start), (refined, start)
    assert np.all((predicted / 1.5 < refined) & (refined < 1.5 * predicted)), (refined, predicted)


def test_spread_is_distance_and_angle_from_the_target():
    sim = simulate_hand_eye(5, np.random.default_rng(4))
    fit = calibrate_hand_eye(sim.bMe, sim.cMo)
    poses = sim.bMe @ fit.camera.aMb @ sim.cMo
    s = spread(sim.bMe, fit.camera.aMb, sim.cMo, fit.target.aMb)
    k = 2
    assert np.isclose(s.translation_m[k], np.linalg.norm(poses[k, :3, 3] - fit.target.aMb[:3, 3]))
    assert np.isclose(s.rotation_rad[k], np.linalg.norm(pin.log3(fit.target.aMb[:3, :3].T @ poses[k, :3, :3])))
    assert np.isclose(s.rotation_rms_rad, np.sqrt(np.mean(s.rotation_rad**2)))
    assert np.isclose(s.translation_rms_m, np.sqrt(np.mean(s.translation_m**2)))


def test_one_rotation_axis_is_warned_about():
    sim = simulate_hand_eye(5, np.random.default_rng(5))
    # Every pose turned about the same base axis through one point: one motion axis only.
    base = sim.bMe[0]
    turns = [se3.make_pose(se3.exp_so3(np.array([0.0, 0.0, a])), np.zeros(3)) for a in (0, 0.3, 0.6, 0.9)]
    bMe = np.array([t @ base for t in turns])
    bMo = bMe[0] @ sim.eMc_true @ sim.cMo[0]
    cMo = se3.inverse(bMe @ sim.eMc_true) @ bMo
    assert any("one axis" in w for w in calibrate_hand_eye(bMe, cMo).diagnostics.warnings)


@pytest.mark.end_to_end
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


def _kicked(sim, index, rng, metres=0.05, degrees=5.0):
    """The data with the board of pose ``index`` misdetected by ``metres`` and ``degrees``."""
    direction = rng.normal(size=3)
    axis = rng.normal(size=3)
    kick = np.concatenate([metres * direction / np.linalg.norm(direction),
                           np.deg2rad(degrees) * axis / np.linalg.norm(axis)])
    cMo = sim.cMo.copy()
    cMo[index] = cMo[index] @ se3.exp_se3(kick)
    return cMo


@pytest.mark.statistical
def test_noise_estimated_from_the_data_gives_an_honest_covariance(noise_estimated_trials):
    """The 60 trials of 12 poses above, no noise model given.

    The mean NEES of the camera's xi is 6 for an honest covariance; over 60 trials its
    standard error is about sqrt(2 * 6 / 60) = 0.45 (chi-square, 6 dof), so [4.5, 8] is
    about -3.4 / +4.5 standard errors (measured: 6.07; 5.7-6.7 over seeds 1, 3, 31).
    """
    assert noise_estimated_trials["estimated"].all()
    nees = noise_estimated_trials["nees"].mean()
    assert 4.5 <= nees <= 8.0, nees


@pytest.mark.statistical
def test_a_misdetected_board_is_named_and_does_not_drag_the_camera():
    """8 trials of 20 poses with one board 5 cm / 5 deg off: named each time; camera error RMS
    within 1.25x of the same data without that pose (measured 1.00)."""
    rng = np.random.default_rng(32)
    with_bad, without = [], []
    for _ in range(8):
        sim = simulate_hand_eye(20, rng)
        bad = int(rng.integers(20))
        result = calibrate_hand_eye(sim.bMe, _kicked(sim, bad, rng))
        assert result.diagnostics.outliers == [bad]
        assert any(w.code == "gross_errors" and f"pose {bad}" in w for w in result.diagnostics.warnings)
        keep = np.delete(np.arange(20), bad)
        clean = calibrate_hand_eye(sim.bMe[keep], sim.cMo[keep])
        for target, eMc in ((with_bad, result.camera.aMb), (without, clean.camera.aMb)):
            xi = se3.log_se3(se3.inverse(eMc) @ sim.eMc_true)
            target.append(xi @ xi)
    assert np.sqrt(np.mean(with_bad) / np.mean(without)) <= 1.25


def _one_axis_data(rng, count=8):
    sim = simulate_hand_eye(count, rng)
    axis = se3.exp_so3(rng.normal(size=3)) @ [0.0, 0.0, 1.0]
    turns = se3.make_pose(se3.exp_so3(np.outer(np.linspace(0.0, 1.2, count), axis)), np.zeros((count, 3)))
    bMe = sim.bMe[0] @ turns
    cMo = se3.inverse(bMe @ sim.eMc_true) @ sim.bMo_true
    cMo[:, :3, 3] += rng.normal(size=(count, 3)) * 3e-4
    return sim, bMe, cMo, axis


def test_rotations_about_one_axis_leave_the_translation_along_it_undetermined():
    rng = np.random.default_rng(33)
    sim, bMe, cMo, axis = _one_axis_data(rng)
    result = calibrate_hand_eye(bMe, cMo)
    assert len(result.diagnostics.unobservable) >= 1 and not result.determined
    translations = [d for d in result.diagnostics.unobservable if d.kind == "translation"]
    assert translations, [d.description for d in result.diagnostics.unobservable]
    # the axis of the turns, seen from the end effector (the turns act on the right of bMe_0)
    assert abs(translations[0].axis_direction_e @ axis) > 0.99
    assert "all rotations about one axis" in translations[0].description
    assert "add poses rotated about another axis" in translations[0].description


def _undetermined(result):
    """Kinds, unit axes (end-effector frame) and axis points of the undetermined directions."""
    return ([d.kind for d in result.diagnostics.unobservable], np.array([d.axis_direction_e for d in result.diagnostics.unobservable]),
            np.array([d.axis_point_e for d in result.diagnostics.unobservable]))


@pytest.mark.statistical
@pytest.mark.parametrize("seed", range(12))
def test_turns_about_a_random_axis_name_that_translation_and_rotation_in_any_order_and_base(seed):
    """Turns about one random axis (through the end-effector origin), every fourth case with
    robot-pose noise (the null space then not exact): the translation along the axis and
    the rotation about it, whatever the order of the poses and wherever the robot base is."""
    rng = np.random.default_rng(1000 + seed)
    sim, bMe, cMo, axis = _one_axis_data(rng)
    if seed % 4 == 3:
        noise = RobotPoseNoise()
        sigma = [noise.translation_m] * 3 + [noise.rotation_rad] * 3
        bMe = bMe @ se3.exp_se3(rng.normal(size=(len(bMe), 6)) * sigma)
    kinds, axes, points = _undetermined(calibrate_hand_eye(bMe, cMo))
    assert kinds == ["translation", "rotation"]
    assert np.all(np.abs(axes @ axis) > 0.99)
    assert np.linalg.norm(np.cross(points[1], axis)) < 0.02  # the turns' axis passes through the origin
    order = rng.permutation(len(bMe))
    # the base turned and moved: bMe -> B bMe, the target with it (cMo unchanged)
    base = se3.make_pose(se3.exp_so3(rng.normal(size=3)), rng.normal(size=3))
    for moved in (calibrate_hand_eye(bMe[order], cMo[order]), calibrate_hand_eye(base @ bMe, cMo)):
        moved_kinds, moved_axes, _ = _undetermined(moved)
        assert moved_kinds == kinds
        np.testing.assert_allclose(np.abs(np.sum(moved_axes * axes, axis=1)), 1.0, atol=1e-6)


def test_translation_only_motions_leave_the_camera_translation_undetermined():
    """No rotation between the poses: the camera rotation is fixed by the translations, its
    translation not at all -- three undetermined translations, spanning every direction."""
    rng = np.random.default_rng(37)
    sim = simulate_hand_eye(8, rng)
    shifts = se3.make_pose(np.broadcast_to(np.eye(3), (8, 3, 3)), rng.uniform(-0.15, 0.15, size=(8, 3)))
    bMe = shifts @ sim.bMe[0]
    cMo = se3.inverse(bMe @ sim.eMc_true) @ sim.bMo_true
    cMo[:, :3, 3] += rng.normal(size=(8, 3)) * 3e-4
    result = calibrate_hand_eye(bMe, cMo)
    kinds, axes, _ = _undetermined(result)
    assert not result.determined and kinds == ["translation"] * 3
    assert abs(np.linalg.det(axes)) > 0.99


def test_identical_poses_determine_nothing():
    rng = np.random.default_rng(34)
    sim = simulate_hand_eye(6, rng)
    bMe = np.repeat(sim.bMe[:1], 6, axis=0)
    cMo = se3.inverse(bMe @ sim.eMc_true) @ sim.bMo_true
    cMo[:, :3, 3] += rng.normal(size=(6, 3)) * 3e-4
    result = calibrate_hand_eye(bMe, cMo)
    assert len(result.diagnostics.unobservable) >= 3
    assert "identical" in result.diagnostics.unobservable[0].description


@pytest.mark.end_to_end
def test_command_on_undetermined_data_gives_no_joint_origin(tmp_path, capsys):
    rng = np.random.default_rng(35)
    sim, bMe, cMo, _ = _one_axis_data(rng)
    folder = tmp_path / "axis"
    folder.mkdir()
    for k in range(len(bMe)):
        write_pose_vector(folder / f"pose_fPe_{k + 3}.yaml", bMe[k])
        write_pose_vector(folder / f"pose_cPo_{k + 3}.yaml", cMo[k])
    out = tmp_path / "he.json"
    assert main(["handeye", str(folder), "--json", str(out)]) == 3  # the data do not determine the answer
    printed = capsys.readouterr().out
    assert "NOT DETERMINED" in printed and "<origin" not in printed
    document = json.loads(out.read_text())
    assert document["determined"] is False and "camera_joint_origin" not in document
    assert document["unobservable"] and set(document["unobservable"][0]) >= {"kind", "twist", "description"}
    assert [d["kind"] for d in document["unobservable"]] == ["translation", "rotation"]


@pytest.mark.end_to_end
def test_command_names_outliers_by_file_number_and_reads_a_noise_only_setup(tmp_path, capsys):
    rng = np.random.default_rng(36)
    sim = simulate_hand_eye(12, rng)
    cMo = _kicked(sim, 4, rng)
    folder = tmp_path / "d"
    folder.mkdir()
    for k in range(12):  # files numbered from 10: outliers are file numbers, not list indices
        write_pose_vector(folder / f"pose_fPe_{k + 10}.yaml", sim.bMe[k])
        write_pose_vector(folder / f"pose_cPo_{k + 10}.yaml", cMo[k])
    setup = tmp_path / "noise.yaml"
    setup.write_text("localization_noise: {translation_m: [0.001, 0.0003, 0.0003], rotation_rad: 0.002}\n"
                     "robot_pose_noise: {translation_m: 0.0005, rotation_rad: 0.0005}\n")
    out = tmp_path / "he.json"
    assert main(["handeye", str(folder), "--setup", str(setup), "--json", str(out)]) == 0
    document = json.loads(out.read_text())
    assert document["outliers"] == [14]
    assert document["noise"]["estimated"] is False
    assert "Rejected measurements" in capsys.readouterr().out
    assert document["determined"] is True and "<origin" in document["camera_joint_origin"]


def test_motion_axes_with_two_relative_rotations_above_the_floor():
    """Three poses, the last two 3 deg apart: only two relative rotations count (above 5 deg),
    both nearly about x: one axis."""
    from camtip.estimation.handeye import motion_axes

    turn = lambda w: se3.make_pose(se3.exp_so3(np.array(w, dtype=float)), np.zeros(3))  # noqa: E731
    bMe = np.array([turn([0, 0, 0]), turn([0.52, 0, 0]), turn([0.52, 0, 0]) @ turn([0, 0, 0.05])])
    count, axis = motion_axes(bMe)
    assert count == 1 and abs(axis[0]) > 0.99
    count, _ = motion_axes(np.array([turn([0, 0, 0]), turn([0.52, 0, 0]), turn([0, 0.52, 0])]))
    assert count == 2


@pytest.mark.parametrize("poses, caveat", [(10, True), (20, False)])
def test_noise_estimated_from_few_poses_says_its_uncertainty_is_widened(poses, caveat):
    """From few poses the estimated robot noise is poorly separated from the board's (bench/handeye.py's
    held-out generator: mean NEES 14 at 10 poses before the widening); the noise_estimated warning says the ±
    is widened to cover it."""
    sim = simulate_hand_eye(poses, np.random.default_rng(4))
    result = calibrate_hand_eye(sim.bMe, sim.cMo)
    (warning,) = [w for w in result.diagnostics.warnings if w.code == "noise_estimated"]
    assert ("widened" in warning and "robot_pose_noise" in warning) == caveat, str(warning)
