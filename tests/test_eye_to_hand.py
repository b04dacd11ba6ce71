"""Eye-to-hand: the block set (Jacobians, noise propagation), calibration, the mix-up warning, the command."""

from __future__ import annotations

import re

import numpy as np
import pytest

from camtip import se3
from camtip.estimation.eye_to_hand import EyeToHandModel, closed_form_camera
from camtip.estimation.fused import FusedNoise
from camtip.estimation.unknowns import CAMERA_IN_BASE, TARGET_ON_END_EFFECTOR
from camtip.model import DEFAULT_TARGET_NOISE, RobotPoseNoise
from camtip.simulate import simulate_eye_to_hand

pytestmark = pytest.mark.unit

NOISE = FusedNoise(DEFAULT_TARGET_NOISE, RobotPoseNoise())


def _twist(rng, scale=(0.02, 0.1)):
    return np.concatenate([rng.normal(size=3) * scale[0], rng.normal(size=3) * scale[1]])


def test_jacobians_match_finite_differences_away_from_the_solution():
    rng = np.random.default_rng(1)
    sim = simulate_eye_to_hand(6, rng)
    model = EyeToHandModel(sim.bMe, sim.cMo, NOISE)
    values = {CAMERA_IN_BASE: sim.bMc_true @ se3.exp_se3(_twist(rng)),
              TARGET_ON_END_EFFECTOR: sim.eMo_true @ se3.exp_se3(_twist(rng))}
    r = model.residuals(values)
    analytic = model.jacobians(values, r)
    step, numeric = 1e-6, np.empty_like(analytic)
    for k in range(12):
        d = np.zeros(12)
        d[k] = step
        moved = {CAMERA_IN_BASE: values[CAMERA_IN_BASE] @ se3.exp_se3(d[:6]),
                 TARGET_ON_END_EFFECTOR: values[TARGET_ON_END_EFFECTOR] @ se3.exp_se3(d[6:])}
        numeric[:, :, k] = (model.residuals(moved) - r) / step
    np.testing.assert_allclose(analytic, numeric, atol=2e-5)


@pytest.mark.statistical
def test_propagated_covariance_matches_a_sampled_one():
    """Robot noise bMe exp(d_e) and board noise cMo exp(d_o), sampled, against the first-order covariance."""
    rng = np.random.default_rng(2)
    sim = simulate_eye_to_hand(3, rng, noise=DEFAULT_TARGET_NOISE, robot_noise=RobotPoseNoise(0.0, 0.0))
    bMe_true = sim.bMe
    cMo_true = se3.inverse(sim.bMc_true) @ bMe_true @ sim.eMo_true
    noise = FusedNoise(DEFAULT_TARGET_NOISE, RobotPoseNoise(0.002, 0.004))
    model = EyeToHandModel(bMe_true, cMo_true, noise)
    values = {CAMERA_IN_BASE: sim.bMc_true, TARGET_ON_END_EFFECTOR: sim.eMo_true}
    predicted = model.covariances(values)
    samples = 20000
    robot_sigma = np.array([0.002] * 3 + [0.004] * 3)
    target_cov = noise.source_groups(model.chain)
    d_o_cov = sum(v[:, 6:12, 6:12] for v in target_cov.values())
    for i in range(3):
        d_e = rng.normal(size=(samples, 6)) * robot_sigma
        d_o = rng.multivariate_normal(np.zeros(6), d_o_cov[i], size=samples)
        bMe = bMe_true[i] @ se3.exp_se3(d_e)
        cMo = cMo_true[i] @ se3.exp_se3(d_o)
        sampled = EyeToHandModel(bMe, cMo, noise).residuals(
            {CAMERA_IN_BASE: sim.bMc_true, TARGET_ON_END_EFFECTOR: sim.eMo_true})
        empirical = np.cov(sampled.T)
        scale = np.sqrt(np.outer(np.diag(predicted[i]), np.diag(predicted[i])))
        np.testing.assert_allclose(empirical / scale, predicted[i] / scale, atol=0.05)


def test_closed_form_recovers_the_camera_from_noiseless_poses():
    rng = np.random.default_rng(3)
    sim = simulate_eye_to_hand(8, rng, noise=DEFAULT_TARGET_NOISE, robot_noise=RobotPoseNoise(0.0, 0.0))
    cMo = se3.inverse(sim.bMc_true) @ sim.bMe @ sim.eMo_true
    np.testing.assert_allclose(closed_form_camera(sim.bMe, cMo), sim.bMc_true, atol=1e-8)


def test_noise_scales_scale_the_group_covariances():
    rng = np.random.default_rng(4)
    sim = simulate_eye_to_hand(4, rng)
    model = EyeToHandModel(sim.bMe, sim.cMo, NOISE)
    values = {CAMERA_IN_BASE: sim.bMc_true, TARGET_ON_END_EFFECTOR: sim.eMo_true}
    groups = model.group_covariances(values)
    scaled = model.with_noise_scales({"robot_rotation": 4.0}).group_covariances(values)
    np.testing.assert_allclose(scaled["robot_rotation"], 4.0 * groups["robot_rotation"])
    np.testing.assert_allclose(scaled["target_rotation"], groups["target_rotation"])


# --- calibration: calibrate(..., configuration="eye_to_hand") ---------------------------

from camtip import calibrate  # noqa: E402
from camtip.model import Measurements, Setup  # noqa: E402
from camtip.simulate import simulate_hand_eye  # noqa: E402


def calibrate_pairs(bMe, cMo, setup=None, configuration="eye_to_hand"):
    return calibrate(Measurements(None, cMo, bMe=bMe, numbers=list(range(len(bMe)))), setup,
                     configuration=configuration)


def _noise_given() -> Setup:
    """A hand-eye setup with the simulation's noise and no camera prior."""
    return Setup(np.zeros(3), np.zeros(3), np.full((4, 4), np.nan), localization_noise=DEFAULT_TARGET_NOISE,
                 robot_pose_noise=RobotPoseNoise(), robot_pose_noise_given=True)


def _error(result, bMc_true):
    return se3.log_se3(se3.inverse(result.camera.aMb) @ bMc_true)


def test_the_result_names_the_camera_in_the_base_and_holds_the_truth_within_3_sigma():
    rng = np.random.default_rng(7)
    sim = simulate_eye_to_hand(15, rng)
    result = calibrate_pairs(sim.bMe, sim.cMo)
    assert result.kind == "eye_to_hand" and result.determined
    assert (result.camera.parent, result.camera.child) == ("base", "camera")
    assert (result.target.parent, result.target.child) == ("end_effector", "target")
    assert np.all(np.abs(_error(result, sim.bMc_true)) < 3 * result.camera.std)
    target_error = se3.log_se3(se3.inverse(result.target.aMb) @ sim.eMo_true)
    assert np.all(np.abs(target_error) < 3 * result.target.std)
    assert not any(w.code == "configuration" for w in result.diagnostics.warnings)


@pytest.mark.statistical
@pytest.mark.parametrize("count, given", [(10, False), (20, False), (10, True)])
def test_mean_nees_of_the_camera_is_honest(count, given):
    """40 seeded trials: mean NEES of bMc's xi in [4.5, 8] (6 for an honest covariance; standard error
    sqrt(12 / 40) = 0.55). Measured (seed 11): 6.88 (10 poses), 6.23 (20), noise estimated; 6.39 (10),
    5.70 (20) with the noise given."""
    rng = np.random.default_rng(11)
    nees = []
    for _ in range(40):
        sim = simulate_eye_to_hand(count, rng)
        result = calibrate_pairs(sim.bMe, sim.cMo, _noise_given() if given else None)
        xi = _error(result, sim.bMc_true)
        nees.append(xi @ np.linalg.solve(result.camera.covariance, xi))
    assert 4.5 <= np.mean(nees) <= 8.0, np.mean(nees)


@pytest.mark.statistical
def test_a_misdetected_board_among_20_is_named():
    """12 trials of 20 poses, one board 5 cm / 5 deg off: named alone in >= 90 % (11 of 12; measured 19 of 20
    on 20); the camera error RMS within 1.25 x that of the same data without it (measured 1.00)."""
    rng = np.random.default_rng(32)
    named, with_bad, without = 0, [], []
    for _ in range(12):
        sim = simulate_eye_to_hand(20, rng)
        bad = int(rng.integers(20))
        u, w = rng.normal(size=3), rng.normal(size=3)
        cMo = sim.cMo.copy()
        cMo[bad] = cMo[bad] @ se3.exp_se3(np.concatenate([0.05 * u / np.linalg.norm(u),
                                                          np.deg2rad(5.0) * w / np.linalg.norm(w)]))
        result = calibrate_pairs(sim.bMe, cMo)
        named += result.diagnostics.outliers == [bad]
        keep = np.delete(np.arange(20), bad)
        for errors, fit in ((with_bad, result), (without, calibrate_pairs(sim.bMe[keep], sim.cMo[keep]))):
            xi = _error(fit, sim.bMc_true)
            errors.append(xi @ xi)
    assert named >= 11, named
    assert np.sqrt(np.mean(with_bad) / np.mean(without)) <= 1.25


def test_rotations_about_one_axis_name_the_undetermined_directions_in_the_base():
    rng = np.random.default_rng(8)
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    sim = simulate_eye_to_hand(10, rng, axis_b=axis, tilt_rad=np.deg2rad(40.0))
    result = calibrate_pairs(sim.bMe, sim.cMo)
    # The board moves in the workspace too (screws about parallel axes at different places): that
    # fixes the camera's rotation about the axis, not its translation along it.
    kinds = [d.kind for d in result.diagnostics.unobservable]
    assert not result.determined and kinds[0] == "translation", kinds
    for direction in result.diagnostics.unobservable:
        assert abs(direction.axis_direction_e @ axis) > 0.99  # the base frame, for bMc
        assert "in the robot base frame" in direction.description
        assert "all rotations about one axis" in direction.description
        # the hint names the axis of the motions in the base (either sign)
        hint = re.search(r"one axis, \(([^)]*)\) in the robot base frame", direction.description)
        assert hint and abs(np.array([float(x) for x in hint.group(1).split(",")]) @ axis) > 0.99


def test_identical_poses_refuse_clearly():
    rng = np.random.default_rng(9)
    sim = simulate_eye_to_hand(6, rng)
    bMe = np.repeat(sim.bMe[:1], 6, axis=0)
    cMo = np.repeat(sim.cMo[:1], 6, axis=0) @ se3.exp_se3(rng.normal(size=(6, 6)) * 1e-4)
    result = calibrate_pairs(bMe, cMo)
    assert not result.determined and len(result.diagnostics.unobservable) >= 3
    assert "identical" in result.diagnostics.unobservable[0].description


def _warned(result) -> bool:
    return any(w.code == "configuration" for w in result.diagnostics.warnings)


@pytest.mark.statistical
def test_either_configuration_mix_up_is_warned_and_correct_data_are_not():
    """6 trials each of 10 poses: eye-in-hand data with eye_to_hand and eye-to-hand data without it
    are warned every time (the issue asks >= 95 %; measured 20 of 20 each), correct data of both never
    (measured 0 of 20 each). The command-line tests below add one more of each."""
    rng = np.random.default_rng(5)
    mixed, false_alarms = [0, 0], 0
    for _ in range(6):
        in_hand, to_hand = simulate_hand_eye(10, rng), simulate_eye_to_hand(10, rng)
        wrong = calibrate_pairs(in_hand.bMe, in_hand.cMo)
        mixed[0] += _warned(wrong)
        assert not _warned(wrong) or "run without --eye-to-hand" in next(
            w for w in wrong.diagnostics.warnings if w.code == "configuration")
        mixed[1] += _warned(calibrate_pairs(to_hand.bMe, to_hand.cMo, configuration="eye_in_hand"))
        false_alarms += _warned(calibrate_pairs(to_hand.bMe, to_hand.cMo))
        false_alarms += _warned(calibrate_pairs(in_hand.bMe, in_hand.cMo, configuration="eye_in_hand"))
    assert min(mixed) == 6 and false_alarms == 0, (mixed, false_alarms)


def test_offsets_refuse_the_eye_to_hand_configuration():
    rng = np.random.default_rng(10)
    sim = simulate_eye_to_hand(4, rng)
    with pytest.raises(Exception, match="eye_to_hand"):
        calibrate(Measurements(np.zeros((4, 3)), sim.cMo, bMe=sim.bMe), None, configuration="eye_to_hand")


# --- the commands ---------------------------------------------------------------------

import json  # noqa: E402

from camtip.cli import main  # noqa: E402


@pytest.mark.end_to_end
def test_simulate_then_handeye_eye_to_hand_writes_the_contract_json(tmp_path, capsys):
    folder, out = tmp_path / "e2h", tmp_path / "result.json"
    assert main(["simulate", "--eye-to-hand", "--out", str(folder), "--seed", "4", "--measurements", "12"]) == 0
    assert (folder / "pose_fPe_11.yaml").exists() and (folder / "pose_cPo_11.yaml").exists()
    assert main(["handeye", str(folder), "--eye-to-hand", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "Camera pose in the robot base" in printed and "static_transform_publisher" in printed
    result, truth = json.loads(out.read_text()), json.loads((folder / "truth.json").read_text())
    assert result["kind"] == "eye_to_hand" and result["determined"] is True
    assert "camera_in_end_effector" not in result and "target_in_base" not in result
    for key in ("camera_in_base", "target_in_end_effector"):
        pose = result[key]
        assert set(pose) >= {"translation", "quaternion_xyzw", "rpy", "covariance"}
        assert np.array(pose["covariance"]).shape == (6, 6)
        error = np.subtract(pose["translation"], truth[key]["translation"])
        assert np.all(np.abs(error) < 3 * np.array(pose["translation_std"]) + 1e-9), (key, error)
    assert result["outliers"] == [] and result["unobservable"] == []
    assert not any("configuration" in w for w in result["warning_codes"])


@pytest.mark.end_to_end
def test_eye_in_hand_files_given_eye_to_hand_warn_naming_the_flag(tmp_path, capsys):
    from camtip.io.visp_yaml import write_pose_vector

    sim = simulate_hand_eye(10, np.random.default_rng(12))
    for k in range(10):
        write_pose_vector(tmp_path / f"pose_fPe_{k}.yaml", sim.bMe[k])
        write_pose_vector(tmp_path / f"pose_cPo_{k}.yaml", sim.cMo[k])
    out = tmp_path / "r.json"
    main(["handeye", str(tmp_path), "--eye-to-hand", "--json", str(out)])
    result = json.loads(out.read_text())
    assert "configuration" in result["warning_codes"]
    assert any("--eye-to-hand" in w for w in result["warnings"])


@pytest.mark.end_to_end
def test_a_setup_gives_the_noise_and_the_camera_in_the_base(tmp_path, capsys):
    """camera_nominal in a setup with --eye-to-hand is the prior of bMc; a robot_model without its keys is refused."""
    folder = tmp_path / "e2h"
    assert main(["simulate", "--eye-to-hand", "--out", str(folder), "--seed", "5", "--measurements", "8"]) == 0
    truth = json.loads((folder / "truth.json").read_text())["camera_in_base"]
    setup = tmp_path / "setup.yaml"
    setup.write_text("camera_nominal:\n  translation: [%s]\n  quaternion_xyzw: [%s]\n"
                     "prior_std:\n  translation_m: 0.005\n  rotation_rad: 0.02\n"
                     % (", ".join(map(repr, truth["translation"])), ", ".join(map(repr, truth["quaternion_xyzw"]))))
    out = tmp_path / "r.json"
    assert main(["handeye", str(folder), "--eye-to-hand", "--setup", str(setup), "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    camera = result["camera_in_base"]
    # the nominal is compared with bMc (an eMc reading would put it metres away)
    assert result["camera_shift_from_nominal"]["translation_m"] < 0.005
    error = np.subtract(camera["translation"], truth["translation"])
    assert np.all(np.abs(error) < 3 * np.array(camera["translation_std"]))
    setup.write_text("robot_model:\n  urdf: robot.urdf\n")
    assert main(["handeye", str(folder), "--eye-to-hand", "--setup", str(setup)]) == 2


# --- the result JSON read back ---------------------------------------------------------


def test_the_eye_to_hand_json_reads_back(tmp_path):
    from camtip.errors import ResultFileError
    from camtip.io.result_json import write_result_json
    from camtip.io.result_reader import read_result_json

    sim = simulate_eye_to_hand(8, np.random.default_rng(13))
    cMo = sim.cMo.copy()
    cMo[2] = cMo[2] @ se3.exp_se3(np.array([0.05, 0.0, 0.0, 0.0, 0.1, 0.0]))  # a gross pose: file number 2
    result = calibrate_pairs(sim.bMe, cMo)
    path = tmp_path / "e2h.json"
    write_result_json(path, result)
    stored = read_result_json(path)
    assert stored.kind == "eye_to_hand" and stored.determined and stored.tooltip_in_end_effector is None
    assert stored.outliers == result.outlier_numbers == [2]
    for read, written in ((stored.camera, result.camera), (stored.target, result.target)):
        assert (read.parent, read.child) == (written.parent, written.child)
        np.testing.assert_allclose(read.aMb, written.aMb, atol=1e-12)
        np.testing.assert_allclose(read.covariance, written.covariance, rtol=1e-12, atol=1e-30)
    document = json.loads(path.read_text())
    del document["target_in_end_effector"]
    path.write_text(json.dumps(document))
    with pytest.raises(ResultFileError, match="target_in_end_effector: missing key"):
        read_result_json(path)


@pytest.mark.end_to_end
def test_camera_nominal_holds_an_undetermined_direction_and_the_summary_says_so(tmp_path, capsys):
    """Rotations about one axis of the base leave bMc's translation along it to the prior: the estimate
    there is camera_nominal (read from the setup YAML as the camera in the base), and the summary says so."""
    from camtip.io.visp_yaml import write_pose_vector

    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    sim = simulate_eye_to_hand(10, np.random.default_rng(8), axis_b=axis, tilt_rad=np.deg2rad(40.0))
    for k in range(10):
        write_pose_vector(tmp_path / f"pose_fPe_{k}.yaml", sim.bMe[k])
        write_pose_vector(tmp_path / f"pose_cPo_{k}.yaml", sim.cMo[k])
    nominal = sim.bMc_true @ se3.exp_se3(np.full(6, 0.01))
    setup = tmp_path / "setup.yaml"
    setup.write_text("camera_nominal:\n  translation: %s\n  quaternion_xyzw: %s\n"
                     "prior_std: {translation_m: 0.01, rotation_rad: 0.035}\n"
                     % (nominal[:3, 3].tolist(), se3.matrix_to_quaternion(nominal[:3, :3]).tolist()))
    out = tmp_path / "r.json"
    assert main(["handeye", str(tmp_path), "--eye-to-hand", "--setup", str(setup), "--json", str(out)]) == 3
    printed = capsys.readouterr().out
    assert "stays at the setup's camera_nominal (the camera in the robot base" in printed
    result = json.loads(out.read_text())
    [direction] = result["unobservable"]
    twist = np.array(direction["twist"]) / np.linalg.norm(direction["twist"])
    estimate = np.array(result["camera_in_base"]["matrix"])
    moved = se3.log_se3(se3.inverse(nominal) @ estimate) @ twist
    truth = se3.log_se3(se3.inverse(nominal) @ sim.bMc_true) @ twist
    assert abs(truth) > 0.005 and abs(moved) < 0.05 * abs(truth), (moved, truth)


@pytest.fixture(scope="module")
def bench():
    """bench/handeye.py as a module (it needs OpenCV)."""
    pytest.importorskip("cv2")
    import importlib.util
    import sys
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("bench_handeye", Path(__file__).parents[1] / "bench" / "handeye.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    yield module
    del sys.modules[spec.name]


def test_the_bench_feeds_opencv_the_eye_to_hand_directions_it_expects(bench):
    """bench/handeye.py compares camtip with OpenCV's seven eye-to-hand methods: on noise-free data each
    must give the true bMc (a wrong inversion of the robot poses or of an output is metres off)."""
    assert len(bench.EYE_TO_HAND.baselines()) == 7
    assert bench.check_opencv(bench.EYE_TO_HAND) < 1e-9
    assert bench.check_opencv(bench.EYE_IN_HAND) < 1e-9


@pytest.mark.statistical
def test_with_the_noise_given_the_camera_is_as_good_as_the_map_and_better_than_opencv(bench):
    """12 seeded trials of 10 poses (bench/handeye.py's table on fewer trials): camtip with the true noise in
    its setup within 5 % of the MAP estimate (same data, so the ratio is steady; 200 trials: 1.017 and 1.019)
    and at most the best OpenCV method, in rotation and in translation RMS (measured here: 1.000 and 1.000 x the
    MAP, 0.71 and 0.84 x the best OpenCV)."""
    rng, cell, setup = np.random.default_rng(3), bench.EYE_TO_HAND, _noise_given()
    errors: dict[str, list] = {}
    for _ in range(12):
        sim = simulate_eye_to_hand(10, rng)
        estimates = {"camtip": calibrate_pairs(sim.bMe, sim.cMo, setup).camera.aMb,
                     "MAP": bench.map_estimate(sim, cell=cell)}
        estimates.update({name: method(sim.bMe, sim.cMo) for name, method in cell.baselines().items()})
        for name, bMc in estimates.items():
            xi = se3.log_se3(se3.inverse(bMc) @ sim.bMc_true)
            errors.setdefault(name, []).append([xi[3:] @ xi[3:], xi[:3] @ xi[:3]])
    rms = {name: np.sqrt(np.mean(values, axis=0)) for name, values in errors.items()}
    opencv = np.min([v for k, v in rms.items() if k.startswith("OpenCV")], axis=0)
    ratios = rms["camtip"] / rms["MAP"], rms["camtip"] / opencv
    assert np.all(ratios[0] <= 1.05) and np.all(ratios[1] <= 1.0), ratios


@pytest.mark.end_to_end
def test_verify_refuses_an_eye_to_hand_result(tmp_path, capsys):
    """The reader takes an eye-to-hand JSON; ``camtip verify`` must not read its bMc as an eMc."""
    folder, out = tmp_path / "e2h", tmp_path / "e2h.json"
    assert main(["simulate", "--eye-to-hand", "--out", str(folder), "--measurements", "6"]) == 0
    assert main(["handeye", str(folder), "--eye-to-hand", "--json", str(out)]) == 0
    (tmp_path / "checks.csv").write_text("offsets,0,0,0,cMo,0,0,0.5,0,0,0,1,\n")
    (tmp_path / "setup.yaml").write_text("hole_in_part: [0, 0, 0]\ntooltip_nominal: [0, 0, 0.25]\n"
                                         "camera_nominal: {translation: [0, 0, 0], rpy: [0, 0, 0]}\n")
    capsys.readouterr()
    code = main(["verify", str(tmp_path / "checks.csv"), "--result", str(out), "--setup", str(tmp_path / "setup.yaml")])
    error = capsys.readouterr().err
    assert code == 2 and "eye-to-hand result" in error and len(error.strip().splitlines()) == 1


def test_a_misdetected_board_is_named_when_a_refit_on_every_pose_is_pulled_by_it(bench):
    """Trial 24 of bench/handeye.py's eye-to-hand misdetection run (seed 1): the noise loop's refit on
    every pose, the bad one included, was pulled so far that no pose passed, and the gating kept them
    all (the bad board went unnamed); it now goes on from the poses the earlier fit kept."""
    rng = np.random.default_rng(1)
    for _ in range(25):
        sim = bench.EYE_TO_HAND.simulate(20, rng)
        bad = int(rng.integers(20))
        direction = rng.normal(size=3)
        kick = np.concatenate([0.05 * direction / np.linalg.norm(direction),
                               np.deg2rad(5.0) * se3.exp_so3(rng.normal(size=3)) @ [1.0, 0.0, 0.0]])
    cMo = sim.cMo.copy()
    cMo[bad] = cMo[bad] @ se3.exp_se3(kick)
    result = bench.EYE_TO_HAND.calibrate(sim.bMe, cMo)
    assert result.outlier_numbers == [bad + 1]
