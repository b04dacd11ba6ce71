"""The definitions of the result JSON, checked against independent computations.

One ``camtip solve --json`` run (a subprocess, as a script would call it) on a simulated
dataset with one gross error; every value is recomputed here from the input files and
from scipy (not from camtip.se3), to 1e-12 (the JSON carries full double precision):

- ``camera_in_end_effector``: the pose of the camera in the end-effector frame, the
  quaternion in ``x, y, z, w`` order (``w >= 0``), ``rpy`` URDF's
  ``R = Rz(yaw) Ry(pitch) Rx(roll)``, the covariance the library reports;
- ``residuals_m``: ``inverse(eMc) (e_t + Delta_i) - cMo_i o_h`` in the camera frame, one
  row per measurement in file order, rejected ones included;
- ``outliers``: measurement indices from 0 in the order read (not file line numbers);
- ``tooltip_in_camera``: the mean of the measured holes kept, camera frame;
- ``unobservable``: twists ``[v, w]`` of ``xi``, in the camera frame.

The covariance's own definition (of the right perturbation ``xi = [v, w]`` in the camera
frame) is checked statistically in tests/test_estimation_statistics.py (NEES).
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

from camtip import calibrate, se3
from camtip.api import load_setup, simulate_to_directory, solve
from camtip.io.widget_csv import read_measurements
from camtip.model import LocalizationNoise
from camtip.report.summary import format_summary
from camtip.simulate import Scenario, simulate

pytestmark = pytest.mark.unit

EXACT = 1e-12
"""m, rad and unitless: values recomputed from the same doubles."""


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """Files, the JSON written by the command, the library's result on the same files, the truth."""
    folder = tmp_path_factory.mktemp("contract")
    files = simulate_to_directory(folder, seed=9, scenario=Scenario(12, 0.06, "box", gross_errors=1,
                                                                    gross_error_m=(0.05, 0.06)))
    out = folder / "result.json"
    run = subprocess.run([sys.executable, "-m", "camtip", "solve", str(files.measurements), "--setup",
                          str(files.setup), "--json", str(out)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return (files, json.loads(out.read_text()), solve([files.measurements], files.setup),
            json.loads(files.truth.read_text()))


def _pose(document) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_quat(document["quaternion_xyzw"]).as_matrix()  # scipy: x, y, z, w
    pose[:3, 3] = document["translation"]
    return pose


def test_the_pose_is_the_camera_in_the_end_effector_in_xyzw_and_urdf_rpy(solved):
    _, document, result, truth = solved
    camera = document["camera_in_end_effector"]
    expected = Rotation.from_matrix(result.camera.aMb[:3, :3]).as_quat()
    expected = expected if expected[3] >= 0 else -expected
    np.testing.assert_allclose(camera["quaternion_xyzw"], expected, atol=EXACT)
    assert camera["quaternion_xyzw"][3] >= 0
    # scipy's lower-case "xyz" is extrinsic: R = Rz(yaw) Ry(pitch) Rx(roll), URDF's rpy
    np.testing.assert_allclose(camera["rpy"], Rotation.from_matrix(result.camera.aMb[:3, :3]).as_euler("xyz"), atol=EXACT)
    np.testing.assert_allclose(camera["translation"], result.camera.aMb[:3, 3], atol=EXACT)
    np.testing.assert_allclose(camera["covariance"], result.camera.covariance, atol=0, rtol=EXACT)
    # the camera in the end effector, not its inverse: close to the truth (4 sigma per axis of xi)
    xi = se3.log_se3(se3.inverse(_pose(camera)) @ _pose(truth["camera_in_end_effector"]))
    assert np.all(np.abs(xi) < 4 * np.sqrt(np.diag(camera["covariance"]))), xi


def test_residuals_are_in_the_camera_frame_in_file_order_with_the_rejected_ones(solved):
    files, document, _, _ = solved
    setup, measurements = load_setup(files.setup), read_measurements([files.measurements])
    eMc = _pose(document["camera_in_end_effector"])
    cMe = np.linalg.inv(eMc)
    expected = [cMe[:3, :3] @ (setup.tooltip_nominal + offset) + cMe[:3, 3] - (cMo[:3, :3] @ setup.hole_in_part
                                                                            + cMo[:3, 3])
                for offset, cMo in zip(measurements.offsets, measurements.cMo)]
    np.testing.assert_allclose(document["residuals_m"], expected, atol=EXACT)
    assert document["outliers"] and len(document["residuals_m"]) == len(measurements)


def test_outliers_are_measurement_indices_from_zero(solved):
    files, document, _, truth = solved
    assert document["outliers"] == truth["outliers"] and all(isinstance(i, int) for i in document["outliers"])
    # the file starts with comment lines: an index is not a line number
    index = document["outliers"][0]
    data_lines = [line for line in files.measurements.read_text().splitlines()
                  if line.strip() and not line.startswith("#")]
    assert data_lines[index] != files.measurements.read_text().splitlines()[index]
    residuals = np.linalg.norm(document["residuals_m"], axis=1)
    assert residuals[index] > 0.03 and np.delete(residuals, index).max() < 0.03


def test_tooltip_in_camera_is_the_mean_of_the_kept_holes(solved):
    files, document, _, _ = solved
    setup, measurements = load_setup(files.setup), read_measurements([files.measurements])
    holes = [cMo[:3, :3] @ setup.hole_in_part + cMo[:3, 3] for cMo in measurements.cMo]
    kept = np.delete(np.array(holes), document["outliers"], axis=0)
    np.testing.assert_allclose(document["tooltip_in_camera"], kept.mean(axis=0), atol=EXACT)


def test_an_undetermined_twist_is_in_the_camera_frame(rng):
    """Offsets on a line leave the rotation about that line: the reported twist's rotation,
    turned into the end-effector frame by eMc, is along the line (the same twist read in the
    end-effector frame would be off by the camera's ~90 degree mounting rotation), and its
    screw axis ``w x v / |w|^2`` (camera frame) passes through the offsets' points."""
    sim = simulate(Scenario(6, 0.06, "line"), rng)
    result = calibrate(sim.measurements, sim.setup)
    twist = np.asarray(result.diagnostics.unobservable[0].twist)
    v, w = twist[:3], twist[3:]
    points_e = sim.setup.tooltip_nominal + sim.measurements.offsets
    line = np.linalg.svd(points_e - points_e.mean(axis=0))[2][0]
    assert abs(result.camera.aMb[:3, :3] @ w @ line) / np.linalg.norm(w) > 0.99
    assert abs(w @ line) / np.linalg.norm(w) < 0.9  # the frame matters for this test
    axis_point_e = result.camera.aMb[:3, :3] @ (np.cross(w, v) / (w @ w)) + result.camera.aMb[:3, 3]
    gap = points_e.mean(axis=0) - axis_point_e
    assert np.linalg.norm(gap - (gap @ line) * line) < 1e-3


def test_measurements_are_numbered_across_files_in_the_order_read(solved, tmp_path):
    """CONTRACT: several files may be given; measurements are numbered from 0 in the order
    read. The same lines split into two files (the gross error in the second) give the same
    indices."""
    files, document, _, _ = solved
    lines = [line for line in files.measurements.read_text().splitlines() if line and not line.startswith("#")]
    split = document["outliers"][0]  # the second file starts with the gross error
    assert 0 < split < len(lines)
    first, second = tmp_path / "first.csv", tmp_path / "second.csv"
    first.write_text("\n".join(lines[:split]) + "\n")
    second.write_text("# the rest\n" + "\n".join(lines[split:]) + "\n")
    result = solve([first, second], files.setup)
    assert result.diagnostics.outliers == document["outliers"]
    np.testing.assert_allclose(result.diagnostics.residuals["hole_in_camera"], document["residuals_m"], atol=EXACT)


@pytest.mark.end_to_end
def test_handeye_json_has_the_contract_keys(tmp_path):
    from camtip.io.visp_yaml import write_pose_vector
    from camtip.simulate import simulate_hand_eye

    sim = simulate_hand_eye(6, np.random.default_rng(71))
    folder = tmp_path / "poses"
    folder.mkdir()
    for k in range(len(sim.bMe)):
        write_pose_vector(folder / f"pose_fPe_{k}.yaml", sim.bMe[k])
        write_pose_vector(folder / f"pose_cPo_{k}.yaml", sim.cMo[k])
    out = tmp_path / "handeye.json"
    run = subprocess.run([sys.executable, "-m", "camtip", "handeye", str(folder), "--json", str(out)],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    document = json.loads(out.read_text())
    assert {"camera_in_end_effector", "target_in_base", "spread", "outliers", "unobservable",
            "warnings"} <= set(document), sorted(document)
    assert {"translation", "quaternion_xyzw", "rpy", "covariance"} <= set(document["camera_in_end_effector"])


def test_the_summary_states_the_outlier_test_it_ran(solved):
    """README's summary: 'Rejected measurements (leave-one-out chi-square > 12.84, 3 dof)'."""
    _, _, result, _ = solved
    expected = f"leave-one-out chi-square > {stats.chi2.isf(0.005, 3):.2f}, 3 dof"
    assert expected in format_summary(result)


def test_the_fused_estimate_without_a_noise_model_uses_the_stated_rgbd_figures(rng):
    """Its warning says 3, 1, 1 mm and 0.0035 rad: the same answer as with those in the setup."""
    sim = simulate(Scenario(6, 0.03, "box", robot_poses=True), rng)
    stated = dataclasses.replace(sim.setup, localization_noise=LocalizationNoise(np.array([0.003, 0.001, 0.001]),
                                                                                0.0035))
    without = calibrate(sim.measurements, dataclasses.replace(sim.setup, localization_noise=None))
    assert any("3, 1, 1 mm and 0.0035 rad" in str(w) for w in without.diagnostics.warnings)
    np.testing.assert_allclose(without.camera.aMb, calibrate(sim.measurements, stated).camera.aMb, atol=1e-12)


@pytest.mark.parametrize("scenario", [Scenario(6, 0.06, "line"), Scenario(2, 0.06, "box", robot_poses=True)])
def test_the_covariance_is_a_posterior_within_the_prior(rng, scenario):
    """The covariance of a MAP estimate with the mounting tolerance as prior is positive
    definite and not larger than the prior's (Loewner order), also along a direction the
    data leave undetermined (offsets on a line; two robot poses), where the two nearly meet.

    Not larger up to the prior's own linearisation at the estimate: its information is
    ``Jr^-1(e)^T Lambda Jr^-1(e)`` with ``e`` the estimate's shift from nominal, which
    differs from ``Lambda`` by about ``|e| / 2`` per direction (a 3-sigma rotation, 0.1
    rad, allows 1.1 in prior units).
    """
    sim = simulate(scenario, rng)
    result = calibrate(sim.measurements, sim.setup)
    scale = np.sqrt(np.diag(np.linalg.inv(sim.setup.prior_information)))
    relative = np.linalg.eigvalsh(result.camera.covariance / np.outer(scale, scale))  # the prior is 1
    assert relative.min() > 0 and relative.max() < 1.1, relative
    assert relative.max() > 0.5, relative  # the weak direction is there to be tested
