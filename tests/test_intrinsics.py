"""camtip intrinsics: the camera's own calibration, its ±, its files; handeye --board without an intrinsics file."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from camtip import api, se3
from camtip.cli import main
from camtip.io.camera_model import (VISP_WITH, CameraIntrinsics, read_intrinsics, write_opencv_yaml,
                                    write_ros_camera_info)
from camtip.io.visp_yaml import write_pose_vector
from camtip.vision.boards import BoardSpec
from camtip.vision.intrinsics import CalibrationView, opencv_arrays, calibrate_intrinsics, calibration_viewpoints
from camtip.vision.pnp import project_points
from camtip.vision.render import render_board
from file_fixtures import FORMATS, documented, section

pytestmark = pytest.mark.end_to_end

cv2 = pytest.importorskip("cv2")

CAMERA = CameraIntrinsics.from_values(606.6, 605.5, 320.6, 243.5, [0.1, -0.25, 0.001, -0.0005, 0.1],
                                      width=640, height=480)
TRUTH = np.r_[606.6, 605.5, 320.6, 243.5, CAMERA.distortion]
BOARD = BoardSpec.chessboard(9, 6, 0.027)
BOARD_FLAGS = ["--board", "chessboard", "--board-size", "9x6", "--square", "0.027"]
IMAGES = 12
EMC = se3.make_pose(se3.exp_so3(np.array([0.1, -0.2, 1.5])), np.array([0.03, 0.11, 0.02]))
BMO = se3.make_pose(se3.exp_so3(np.array([np.pi, 0.0, 0.7])), np.array([0.7, -0.1, 0.0]))


def _corner_views(rng, count=12, sigma_px=0.1):
    """Exact projections of the board's corners with Gaussian noise: the model the covariance assumes."""
    views = []
    for k, cMo in enumerate(calibration_viewpoints(BOARD, CAMERA, count, rng)):
        points = project_points(cMo, BOARD.object_points(), CAMERA) + rng.normal(scale=sigma_px, size=(54, 2))
        views.append(CalibrationView(f"view {k}", points, BOARD.object_points()))
    return views


@pytest.mark.statistical
def test_the_covariance_is_honest_on_gaussian_corners():
    """Seeded, 30 trials (bench/intrinsics.py does it on rendered images): each parameter within 3 sigma, NEES 4."""
    rng = np.random.default_rng(5)
    nees, inside = [], []
    for _ in range(30):
        fit = calibrate_intrinsics(_corner_views(rng), (640, 480))
        error = fit.values - TRUTH
        nees.append(error[:4] @ np.linalg.solve(fit.covariance[:4, :4], error[:4]))
        inside.append(np.abs(error) < 3 * fit.std)
    assert 3.0 <= np.mean(nees) <= 6.0
    assert np.all(np.mean(inside, axis=0) >= 0.95)


def test_the_standard_deviations_are_opencvs():
    views = _corner_views(np.random.default_rng(6))
    fit = calibrate_intrinsics(views, (640, 480))
    objects, images = opencv_arrays(views)
    opencv = cv2.calibrateCameraExtended(objects, images, (640, 480), None, None)[5].ravel()[:9]
    np.testing.assert_allclose(fit.std, opencv, rtol=1e-4)
    assert abs(fit.covariance[0, 1]) > 0.5 * fit.std[0] * fit.std[1]  # fx and fy move together: the whole matrix


def _render_folder(folder, rng, *, camera=CAMERA, count=IMAGES):
    """Rendered images with the robot pose of each (exact), without intrinsics file; returns the views' cMo."""
    folder.mkdir()
    views = calibration_viewpoints(BOARD, camera, count, rng)
    for k, cMo in enumerate(views, start=1):
        image = render_board(BOARD, cMo, camera, blur_sigma_px=0.7, noise_std=2.0, rng=rng, supersample=1)
        assert cv2.imwrite(str(folder / f"image-{k}.png"), image)
        write_pose_vector(folder / f"pose_fPe_{k}.yaml", BMO @ se3.inverse(cMo) @ se3.inverse(EMC))
    return views


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    path = tmp_path_factory.mktemp("intrinsics") / "images"
    _render_folder(path, np.random.default_rng(7))
    return path


def test_the_command_writes_three_files_that_read_back(folder, tmp_path, capsys):
    out, report, summary = tmp_path / "out", tmp_path / "report", tmp_path / "intrinsics.json"
    assert main(["intrinsics", str(folder), *BOARD_FLAGS, "--out", str(out), "--json", str(summary),
                 "--report", str(report)]) == 0
    printed = capsys.readouterr().out
    assert "fx" in printed and "±" in printed and "image-12.png" in printed
    result = json.loads(summary.read_text())
    K, d = np.array(result["camera_matrix"]), np.array(result["distortion_coefficients"])
    std = np.array([result["parameters"][n]["std"] for n in result["names"]])
    assert np.all(np.abs(np.r_[K[0, 0], K[1, 1], K[0, 2], K[1, 2], d] - TRUTH) < 4 * std)
    for name in ("camera_info.yaml", "camera_opencv.yaml"):
        camera = read_intrinsics(out / name)
        np.testing.assert_array_equal(camera.K, K)
        np.testing.assert_array_equal(camera.distortion, d)
        assert (camera.width, camera.height) == (640, 480)
    storage = cv2.FileStorage(str(out / "camera_opencv.yaml"), cv2.FILE_STORAGE_READ)
    np.testing.assert_array_equal(storage.getNode("camera_matrix").mat(), K)
    np.testing.assert_allclose(storage.getNode("parameter_std").mat().ravel(), std)
    # issue 27: camera.xml's model with distortion is read by default (the closer camera), the other when asked
    without = read_intrinsics(out / "camera.xml", visp_model="perspectiveProjWithoutDistortion")
    with_k1 = read_intrinsics(out / "camera.xml")
    assert with_k1.model == f"ViSP {VISP_WITH}"
    assert not without.has_distortion and with_k1.distortion[0] != 0 and not np.any(with_k1.distortion[1:])
    assert abs(with_k1.K[0, 0] - K[0, 0]) < 5.0  # ViSP's simpler model, fitted to the same images
    models = result["visp_models"]  # each model's own fit and how well it reproduces the images
    assert models[VISP_WITH]["px"] == with_k1.K[0, 0] and models[VISP_WITH]["kud"] == with_k1.distortion[0]
    assert 0 < models[VISP_WITH]["reprojection_rms_px"] < 2 * result["reprojection_rms_px"] + 0.05
    assert models["perspectiveProjWithoutDistortion"]["reprojection_rms_px"] > models[VISP_WITH]["reprojection_rms_px"]
    assert result["coverage"]["cells"] >= 12 and all(image["used"] for image in result["images"])
    assert (report / "coverage.png").stat().st_size > 0
    _assert_documented(result)


def _assert_documented(document: dict) -> None:
    """Every key of the JSON, and of its images' and parameters' entries, in docs/formats.md."""
    text = section(FORMATS, "Intrinsics JSON and files")
    keys = set(document) | set(document["images"][0]) | set(document["coverage"]) | set(document["parameters"]) \
        | set(next(iter(document["parameters"].values())))
    missing = sorted(k for k in keys if not documented(k, text))
    assert not missing, f"docs/formats.md#intrinsics-json-and-files lacks {missing}"


def test_a_corrupted_image_is_named_and_left_out(folder, tmp_path):
    """One image through another lens (strong pincushion): the board is found, but it fits far off."""
    corrupted = tmp_path / "corrupted"
    shutil.copytree(folder, corrupted)
    other = CameraIntrinsics.from_values(606.6, 605.5, 320.6, 243.5, [-0.35, 0.0, 0.0, 0.0, 0.0], width=640, height=480)
    cMo = calibration_viewpoints(BOARD, other, 1, np.random.default_rng(8))[0]
    assert cv2.imwrite(str(corrupted / "image-4.png"), render_board(BOARD, cMo, other, supersample=1))
    result = api.intrinsics(corrupted, BOARD)
    rejected = [view.name for view in result.fit.rejected]
    assert rejected == [str(corrupted / "image-4.png")]
    assert any("image-4.png: left out" in w for w in result.warnings)
    assert np.all(np.abs(result.fit.values - TRUTH) < 4 * result.fit.std)


def test_handeye_without_an_intrinsics_file_calibrates_them_first(folder):
    result = api.handeye(folder, board=BOARD)
    assert any("the intrinsics were calibrated from the same 12 images" in w for w in result.diagnostics.warnings)
    error = se3.log_se3(se3.inverse(EMC) @ result.camera.aMb)
    assert np.linalg.norm(error[:3]) < 2e-3 and np.linalg.norm(error[3:]) < 2e-3


def test_handeye_with_too_few_images_to_calibrate_the_intrinsics_exits_2(folder, tmp_path, capsys):
    few = tmp_path / "few"
    few.mkdir()
    for k in range(1, 10):
        for name in (f"image-{k}.png", f"pose_fPe_{k}.yaml"):
            shutil.copy(folder / name, few / name)
    assert main(["handeye", str(few), *BOARD_FLAGS]) == 2
    message = capsys.readouterr().err
    assert "no intrinsics file" in message and "9 images with the board fit (need 10)" in message


@pytest.mark.parametrize("flags, message", [
    ([], "needs the board"),
    (BOARD_FLAGS[:2], "--board chessboard needs --board-size, --square"),
])
def test_bad_options_exit_2(folder, tmp_path, flags, message, capsys):
    assert main(["intrinsics", str(folder), "--out", str(tmp_path / "o"), *flags]) == 2
    assert message in capsys.readouterr().err


def test_too_few_images_with_the_board_exit_2(folder, tmp_path, capsys):
    two = tmp_path / "two"
    two.mkdir()
    for k in (1, 2):
        shutil.copy(folder / f"image-{k}.png", two / f"image-{k}.png")
    assert main(["intrinsics", str(two), *BOARD_FLAGS, "--out", str(tmp_path / "o")]) == 2
    assert "too few images with the board" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.unit
@pytest.mark.parametrize("distortion, model", [([0.1, -0.2, 0.001, 0.002, 0.05], "plumb_bob"),
                                               ([0.1, -0.2, 0.001, 0.002, 0.05, 0.01, -0.02, 0.03],
                                                "rational_polynomial")])
def test_the_writers_round_trip(tmp_path, distortion, model):
    camera = CameraIntrinsics.from_values(600.125, 601.5, 320.25, 240.75, distortion, width=640, height=480)
    write_ros_camera_info(tmp_path / "camera_info.yaml", camera)
    write_opencv_yaml(tmp_path / "camera.yaml", camera)
    assert f"distortion_model: {model}" in (tmp_path / "camera_info.yaml").read_text()
    for name in ("camera_info.yaml", "camera.yaml"):
        back = read_intrinsics(tmp_path / name)
        np.testing.assert_array_equal(back.K, camera.K)
        np.testing.assert_array_equal(back.distortion, camera.distortion)


def test_the_rational_model_on_request(folder, tmp_path):
    assert main(["intrinsics", str(folder), *BOARD_FLAGS, "--rational", "--out", str(tmp_path)]) == 0
    assert "distortion_model: rational_polynomial" in (tmp_path / "camera_info.yaml").read_text()
    camera = read_intrinsics(tmp_path / "camera_opencv.yaml")
    assert camera.distortion.size == 8
    assert np.all(np.abs(camera.K[[0, 1, 0, 1], [0, 1, 2, 2]] - TRUTH[:4]) < [2.0, 2.0, 2.0, 2.0])
