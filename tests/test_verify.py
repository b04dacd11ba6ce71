"""camtip verify and leave-one-out: misses at the tooltip and their predicted covariance."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.stats import chi2

from camtip import se3
from camtip.api import verify
from camtip.calibration import calibrate
from camtip.cli import main
from camtip.estimation.stats import chi2_quantile, chi2_survival
from camtip.estimation.verify import chi_square_verdict, offset_jacobians
from camtip.io.result_json import write_result_json
from camtip.io.result_reader import read_result_json
from camtip.io.setup_yaml import write_setup
from camtip.io.widget_csv import read_measurements, write_measurements
from camtip.model import LocalizationNoise
from camtip.simulate import Scenario, cell_setup, perturb_part_poses, simulate
from camtip.validation import CrossValidation, cross_validate, verify_measurements

pytestmark = pytest.mark.unit

SRC = Path(__file__).resolve().parents[1] / "src"


def calibration_and_checks(rng, setup=None, calibration=12, checks=4, gross_errors=0):
    """One truth, ``calibration + checks`` measurements: the first for calibrating, the rest to check."""
    simulation = simulate(Scenario(calibration + checks, gross_errors=gross_errors), rng, setup)
    everything = simulation.measurements
    return (everything.subset(np.arange(calibration)),
            everything.subset(np.arange(calibration, calibration + checks)), simulation)


@pytest.fixture()
def files(tmp_path):
    """A 12-line calibration with its result JSON, and a 4-line check file, from one truth."""
    setup = cell_setup()
    cal, check, _ = calibration_and_checks(np.random.default_rng(7), setup)
    result = calibrate(cal, setup)
    paths = {name: tmp_path / name for name in ("setup.yaml", "calibration.csv", "check.csv", "result.json")}
    write_setup(paths["setup.yaml"], setup)
    write_measurements(paths["calibration.csv"], cal)
    write_measurements(paths["check.csv"], check, header="check lines")
    write_result_json(paths["result.json"], result)
    return paths, result


# --- chi-square beyond 6 dof (the overall test has 3 per line) ---------------------------

@pytest.mark.parametrize("dof", [1, 3, 6, 7, 12, 13, 48, 301])
@pytest.mark.parametrize("probability", [0.5, 0.99, 0.999])
def test_chi2_quantile_any_dof_matches_scipy(dof, probability):
    assert chi2_quantile(probability, dof) == pytest.approx(chi2.ppf(probability, dof), rel=1e-9)
    x = chi2.ppf(probability, dof)
    assert chi2_survival(x, dof) == pytest.approx(chi2.sf(x, dof), rel=1e-9)


def test_verdict_tests_lines_at_3_dof_and_the_sum_at_3k():
    statistics = np.array([1.0, 2.0, 12.0, 3.0])  # 12 > chi2.ppf(0.99, 3) = 11.34
    verdict = chi_square_verdict(statistics, 0.99)
    assert verdict.line_threshold == pytest.approx(chi2.ppf(0.99, 3))
    assert verdict.total_threshold == pytest.approx(chi2.ppf(0.99, 12))
    assert verdict.consistent.tolist() == [True, True, False, True]
    assert verdict.overall_consistent  # 18 < 26.2: one high line alone does not sink the sum
    assert verdict.total_p_value == pytest.approx(chi2.sf(18.0, 12))
    assert not chi_square_verdict(statistics * 2, 0.99).overall_consistent


# --- the misses are what the result file implies -----------------------------------------

def test_reported_misses_equal_those_implied_by_the_result_file(files):
    paths, _ = files
    verification = verify(paths["check.csv"], paths["result.json"], paths["setup.yaml"])
    document = json.loads(paths["result.json"].read_text())
    eMc = pin.SE3(np.array(document["camera_in_end_effector"]["matrix"]))
    checks = read_measurements(paths["check.csv"])
    setup = cell_setup()
    for k in range(4):
        hole_c = pin.SE3(checks.cMo[k]).act(setup.hole_in_part)  # pinocchio, independently of camtip.se3
        predicted = eMc.act(hole_c) - setup.tooltip_nominal
        np.testing.assert_allclose(verification.predicted[k], predicted, atol=1e-12)
        np.testing.assert_allclose(verification.misses[k], predicted - checks.offsets[k], atol=1e-12)
    assert [line for _, line in verification.sources] == [2, 3, 4, 5]  # after the header line


def test_offset_jacobian_against_pinocchio_finite_differences():
    rng = np.random.default_rng(3)
    eMc = se3.exp_se3(rng.normal(size=6))
    holes = rng.normal(size=(3, 3))
    analytic = offset_jacobians(eMc, holes)
    step = 1e-6
    for k, hole in enumerate(holes):
        numeric = np.empty((3, 6))
        for j in range(6):
            d = np.zeros(6)
            d[j] = step
            plus = (pin.SE3(eMc) * pin.exp6(pin.Motion(d))).act(hole)
            minus = (pin.SE3(eMc) * pin.exp6(pin.Motion(-d))).act(hole)
            numeric[:, j] = (plus - minus) / (2 * step)
        np.testing.assert_allclose(analytic[k], numeric, atol=1e-8)


def test_misses_of_the_calibration_lines_are_its_residuals_in_the_end_effector_frame(files):
    _, result = files
    own = verify_measurements(result.measurements, result.setup, result)
    # residual r_i = inverse(eMc) p_i - h_i (camera frame); miss = eMc h_i - p_i = -eRc r_i
    np.testing.assert_allclose(own.misses, -result.diagnostics.residuals["hole_in_camera"] @ result.camera.aMb[:3, :3].T, atol=1e-12)


def test_isotropic_sigma_of_the_result_is_used_without_a_noise_model(files):
    paths, result = files
    document = json.loads(paths["result.json"].read_text())
    document["noise"]["isotropic_sigma_m"] = 0.004
    stored_path = paths["result.json"].with_name("iso.json")
    stored_path.write_text(json.dumps(document))
    setup = cell_setup(localization_noise=None)
    checks = read_measurements(paths["check.csv"])
    verification = verify_measurements(checks, setup, read_result_json(stored_path))
    J = offset_jacobians(result.camera.aMb, se3.transform_points(checks.cMo, setup.hole_in_part))
    expected = J @ result.camera.covariance @ np.swapaxes(J, 1, 2) + 0.004**2 * np.eye(3)  # slider inside sigma
    np.testing.assert_allclose(verification.covariances, expected, rtol=1e-9, atol=1e-15)


# --- the normalised misses are distributed as predicted ----------------------------------

@pytest.mark.statistical
def test_normalised_misses_of_held_out_checks_average_three():
    # 200 trials x 4 checks. For a correct covariance each statistic is chi-square(3): mean 3,
    # variance 6. The 4 checks of a trial share the calibration error, so the 800 values are
    # not independent; even fully correlated groups of 4 would give a standard error of
    # sqrt(6 * 4 / 800) = 0.17. [2, 4.5] (the acceptance band) is then more than
    # 5.8 standard errors from 3 on either side. In this cell the view's own noise dominates
    # the miss (0.0035 rad times the 1.32 m lever: 4.6 mm per axis), so this test catches a
    # missing or unrotated view term (bench/verify.py: mean 32, or 6% false alarms); the
    # calibration term is tested with precise check views below.
    rng = np.random.default_rng(2026)
    setup = cell_setup()
    statistics, failing = [], 0
    for _ in range(200):
        cal, check, _ = calibration_and_checks(rng, setup)
        verification = verify_measurements(check, setup, calibrate(cal, setup))
        statistics.extend(verification.verdict.statistics)
        failing += int((~verification.verdict.consistent).sum())
    mean = float(np.mean(statistics))
    assert 2.0 <= mean <= 4.5, mean
    # per-line false alarms at level 0.99: 1% expected, binomial SE for 800 lines 0.35%;
    # 3% is more than 5 SE above 1%.
    assert failing / len(statistics) <= 0.03, failing
    # and the middle of the distribution: half below the chi-square(3) median; binomial SE
    # 0.018 for 800 independent values, 0.035 for fully correlated groups of 4: +-0.1 is
    # 2.9 to 5.7 SE.
    below = float(np.mean(np.array(statistics) < chi2.ppf(0.5, 3)))
    assert 0.4 <= below <= 0.6, below


@pytest.mark.statistical
def test_calibration_term_with_precise_check_views():
    # The same truth; calibration lines with the cell's noise, check lines localised 10 times
    # better, so the calibration's own error dominates the miss (expected RMS ~2.6 mm against
    # 0.6 mm of view noise and slider). Without the term J C J^T the mean is about 27
    # (bench/verify.py). 120 trials x 4: SE <= sqrt(6 * 4 / 480) = 0.22 even for fully
    # correlated lines of a trial; [2, 4.5] is more than 4.5 SE from 3.
    rng = np.random.default_rng(99)
    setup = cell_setup()
    noise = setup.localization_noise
    fine = LocalizationNoise(noise.translation_m / 10, noise.rotation_rad / 10)
    check_setup = cell_setup(localization_noise=fine)
    statistics = []
    for _ in range(120):
        clean = simulate(Scenario(16), rng, cell_setup(localization_noise=None)).measurements  # no noise
        cal, check = clean.subset(np.arange(12)), clean.subset(np.arange(12, 16))
        cal.cMo, check.cMo = perturb_part_poses(cal.cMo, noise, rng), perturb_part_poses(check.cMo, fine, rng)
        statistics.extend(verify_measurements(check, check_setup, calibrate(cal, setup)).verdict.statistics)
    assert 2.0 <= float(np.mean(statistics)) <= 4.5, np.mean(statistics)


def test_a_wrong_calibration_is_caught(files):
    paths, result = files
    wrong = calibrate(result.measurements, result.setup)
    wrong.camera.aMb = wrong.camera.aMb @ se3.exp_se3(np.array([0.02, 0.0, 0.0, 0.0, 0.0, 0.0]))  # 20 mm off
    wrong_path = paths["result.json"].with_name("wrong.json")
    write_result_json(wrong_path, wrong)
    verification = verify(paths["check.csv"], wrong_path, paths["setup.yaml"])
    assert not verification.consistent
    assert verification.failing_lines
    assert main([
        "verify", str(paths["check.csv"]), "--result", str(wrong_path), "--setup", str(paths["setup.yaml"]),
        "--strict"]) == 3
    assert main([
        "verify", str(paths["check.csv"]), "--result", str(wrong_path), "--setup", str(paths["setup.yaml"])]) == 0


# --- leave-one-out ------------------------------------------------------------------------

def test_leave_one_out_equals_explicit_refits(files):
    _, result = files
    cv = cross_validate(result)
    count = len(result.measurements)
    for index in (0, 5, count - 1):
        fold = calibrate(result.measurements.subset(np.delete(np.arange(count), index)), result.setup)
        hole_c = se3.transform_points(result.measurements.cMo[index], result.setup.hole_in_part)
        miss = se3.transform_points(fold.camera.aMb, hole_c) - result.setup.tooltip_nominal - result.measurements.offsets[index]
        np.testing.assert_allclose(cv.misses[index], miss, atol=1e-12)
    assert cv.rms_miss_m == pytest.approx(np.sqrt(np.mean(np.sum(cv.misses**2, axis=1))))
    # a left-out measurement is predicted worse than a fitted one is reproduced
    assert cv.rms_miss_m > result.residual_rms_m


def test_leave_one_out_agrees_with_the_linearised_statistic_of_the_fit():
    # For a linear-Gaussian model the leave-one-out statistic has a closed form from the full
    # fit, r_i^T (Sigma_i -+ J_i C J_i^T)^-1 r_i, which the outlier test of the calibration
    # computes (result.diagnostics.mahalanobis2). The explicit refits must agree up to the model's
    # nonlinearity: measured at most 2.4% on three seeds; 6% allowed. Outlier included.
    rng = np.random.default_rng(0)
    setup = cell_setup()
    cal, _, _ = calibration_and_checks(rng, setup, checks=0, gross_errors=1)
    result = calibrate(cal, setup)
    assert result.diagnostics.outliers
    cv = cross_validate(result)
    np.testing.assert_allclose(cv.normalised, result.diagnostics.mahalanobis2, rtol=0.06)


@pytest.mark.statistical
def test_leave_one_out_normalised_misses_average_three():
    # 12 trials x 12 folds = 144 values; folds of one trial share 10 of their 11 measurements,
    # so take the trial means as the independent samples: each has variance <= 6 (fully
    # correlated folds), SE of their mean <= sqrt(6 / 12) = 0.71, and [2, 4.5] is 1.4 SE below
    # and 2.1 above 3 in that worst case; in practice the folds are nearly independent
    # (SE ~ sqrt(6 / 144) = 0.2) and the band is 5 SE wide on each side. (Over the inliers the
    # expected mean is 2.89, not 3: the calibration dropped the good measurements whose
    # statistic exceeded its 0.99 quantile; see test_expected_mean_normalised_...)
    rng = np.random.default_rng(11)
    setup = cell_setup()
    values = []
    for _ in range(12):
        cal, _, _ = calibration_and_checks(rng, setup, checks=0)
        values.extend(cross_validate(calibrate(cal, setup)).normalised)
    assert 2.0 <= float(np.mean(values)) <= 4.5, np.mean(values)


def test_expected_mean_normalised_is_the_truncated_chi_square_mean():
    q = chi2.ppf(0.99, 3)
    cv = CrossValidation(np.zeros((1, 3)), np.eye(3)[None], np.zeros(1), np.ones(1, bool), q)
    assert cv.expected_mean_normalised == pytest.approx(chi2.expect(lambda x: x, args=(3,), ub=q) / 0.99, rel=1e-6)


def test_leave_one_out_leaves_outliers_out_of_the_rms():
    rng = np.random.default_rng(5)
    setup = cell_setup()
    cal, _, simulation = calibration_and_checks(rng, setup, checks=0, gross_errors=1)
    result = calibrate(cal, setup)
    assert result.diagnostics.outliers == simulation.outliers.tolist()
    cv = cross_validate(result)
    bad = result.diagnostics.outliers[0]
    assert not cv.inliers[bad]
    kept = np.delete(cv.misses, bad, axis=0)
    assert cv.rms_miss_m == pytest.approx(np.sqrt(np.mean(np.sum(kept**2, axis=1))))
    assert np.linalg.norm(cv.misses[bad]) > 0.015  # the gross error is 20 to 60 mm
    assert cv.normalised[bad] > chi2.ppf(0.99, 3)


# --- command line -------------------------------------------------------------------------

@pytest.mark.end_to_end
def test_cli_verify_end_to_end(files, tmp_path):
    paths, _ = files
    out = tmp_path / "verify.json"
    completed = subprocess.run(
        [sys.executable, "-m", "camtip", "verify", str(paths["check.csv"]), "--result", str(paths["result.json"]),
         "--setup", str(paths["setup.yaml"]), "--json", str(out)],
        capture_output=True, text=True, env={"PYTHONPATH": str(SRC)}, check=False)
    assert completed.returncode == 0, completed.stderr
    assert "consistent with the calibration" in completed.stdout.lower()
    document = json.loads(out.read_text())
    assert isinstance(document["consistent"], bool)
    assert len(document["checks"]) == 4
    for check in document["checks"]:
        assert {"line", "predicted_offset", "recorded_offset", "miss_m", "miss_covariance", "consistent"} <= set(check)
        assert np.array(check["miss_covariance"]).shape == (3, 3)
        np.testing.assert_allclose(np.subtract(check["predicted_offset"], check["recorded_offset"]), check["miss_m"])


def _corrupt(path: Path, change) -> Path:
    document = json.loads(path.read_text())
    change(document)
    bad = path.with_name("bad.json")
    bad.write_text(json.dumps(document))
    return bad


@pytest.mark.parametrize("change, key", [
    (lambda d: d.pop("tooltip_in_end_effector"), "tooltip_in_end_effector"),
    (lambda d: d["camera_in_end_effector"].update(covariance=[[1.0, 0.0]]), "covariance"),
    (lambda d: d["camera_in_end_effector"].update(covariance=(-np.eye(6)).tolist()), "covariance"),
    (lambda d: d["camera_in_end_effector"].update(translation=[0.5, 0.0, 0.0]), "matrix"),
    (lambda d: d["camera_in_end_effector"].update(quaternion_xyzw=[0.0, 0.0, 0.0, 2.0]), "quaternion_xyzw"),
    (lambda d: d.update(camera_in_end_effector="eMc"), "camera_in_end_effector"),
    (lambda d: d["noise"].update(isotropic_sigma_m=-1.0), "noise.isotropic_sigma_m"),
    (lambda d: d.pop("noise") and d.update(noise_sigma_m=-1.0), "noise_sigma_m"),  # schema 1
])
def test_cli_bad_result_file_exits_2_naming_the_key(files, tmp_path, capsys, change, key):
    paths, _ = files
    bad = _corrupt(paths["result.json"], change)
    out = tmp_path / "verify.json"
    status = main(["verify", str(paths["check.csv"]), "--result", str(bad), "--setup", str(paths["setup.yaml"]),
                   "--json", str(out)])
    error = capsys.readouterr().err
    assert status == 2
    assert key in error and str(bad) in error and len(error.strip().splitlines()) == 1
    assert not out.exists()


def test_cli_result_file_that_is_not_json_names_the_line(files, capsys):
    paths, _ = files
    bad = paths["result.json"].with_name("broken.json")
    bad.write_text('{\n  "camera_in_end_effector": {\n    "matrix": [1, 2,,]\n')
    assert main(["verify", str(paths["check.csv"]), "--result", str(bad), "--setup", str(paths["setup.yaml"])]) == 2
    assert "line 3" in capsys.readouterr().err


def test_cli_bad_check_line_or_level_exits_2(files, tmp_path, capsys):
    paths, _ = files
    check = tmp_path / "bad_check.csv"
    check.write_text(paths["check.csv"].read_text() + "offsets,0.001,0.002,cMo,1,2,3,0,0,0,1,\n")
    common = ["--result", str(paths["result.json"]), "--setup", str(paths["setup.yaml"])]
    assert main(["verify", str(check), *common]) == 2
    assert f"{check}, line 6" in capsys.readouterr().err
    assert main(["verify", str(paths["check.csv"]), *common, "--level", "1.5"]) == 2
    assert "--level" in capsys.readouterr().err


def test_a_setup_with_another_nominal_tooltip_is_warned_about(files, tmp_path):
    paths, _ = files
    other = tmp_path / "other.yaml"
    write_setup(other, cell_setup(tooltip_nominal=np.array([0.0, 0.0, 0.26])))
    verification = verify(paths["check.csv"], paths["result.json"], other)
    assert any("tooltip_nominal differs by 10.000 mm" in w for w in verification.warnings)
    assert not any("tooltip_nominal" in w for w in verify(paths["check.csv"], paths["result.json"],
                                                          paths["setup.yaml"]).warnings)


def test_cli_no_noise_model_anywhere_exits_2(files, tmp_path, capsys):
    paths, result = files
    bare = tmp_path / "bare.yaml"
    write_setup(bare, cell_setup(localization_noise=None))
    assert main(["verify", str(paths["check.csv"]), "--result", str(paths["result.json"]), "--setup", str(bare)]) == 2
    assert "noise_sigma_m" in capsys.readouterr().err


def test_cli_refuses_to_write_over_an_input(files, capsys):
    paths, _ = files
    before = paths["check.csv"].read_text()
    assert main(["verify", str(paths["check.csv"]), "--result", str(paths["result.json"]),
                 "--setup", str(paths["setup.yaml"]), "--json", str(paths["check.csv"])]) == 2
    assert paths["check.csv"].read_text() == before


@pytest.mark.end_to_end
def test_cli_solve_cross_validate(files, tmp_path, capsys):
    paths, _ = files
    out = tmp_path / "result.json"
    assert main(["solve", str(paths["calibration.csv"]), "--setup", str(paths["setup.yaml"]), "--json", str(out),
                 "--cross-validate"]) == 0
    text = capsys.readouterr().out
    document = json.loads(out.read_text())["cross_validation"]
    assert f"RMS miss at the tooltip {1e3 * document['rms_miss_m']:.2f} mm" in text
    assert np.array(document["misses_m"]).shape == (12, 3) and len(document["normalised"]) == 12
    assert main(["solve", str(paths["calibration.csv"]), "--setup", str(paths["setup.yaml"]), "--json", str(out)]) == 0
    assert "cross_validation" not in json.loads(out.read_text())
