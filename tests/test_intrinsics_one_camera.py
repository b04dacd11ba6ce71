"""One camera whichever intrinsics file: camtip intrinsics, then camtip handeye with each file it wrote, or none."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from camtip import se3
from camtip.cli import main
from camtip.io.camera_model import CameraIntrinsics
from camtip.io.visp_yaml import write_pose_vector
from camtip.vision.boards import BoardSpec
from camtip.vision.render import look_at, render_board

pytestmark = pytest.mark.end_to_end
pytest.importorskip("cv2")

CAMERA = CameraIntrinsics.from_values(598.2, 597.1, 322.4, 241.8, (-0.12, 0, 0, 0, 0), width=640, height=480)
"""A lens with radial distortion that every file's model can hold (ViSP's: one radial coefficient)."""
BOARD = BoardSpec.chessboard(9, 6, 0.027)
BOARD_FLAGS = ["--board", "chessboard", "--board-size", "9x6", "--square", "0.027"]
VIEWS = 14
FILES = ("camera_info.yaml", "camera.xml", "camera_opencv.yaml")
CHI2_6_999 = 22.46
"""chi-square(6) at 0.999."""


def _write_cell(folder, rng) -> np.ndarray:
    """Eye-in-hand views 0.35-0.55 m from the board, tilted 15-35 deg, the board across the image; robot poses
    with 0.2 mm / 0.2 mrad noise. Returns the true eMc."""
    import cv2

    folder.mkdir()
    eMc = se3.make_pose(se3.exp_so3(np.array([0.1, -0.2, 1.5])), np.array([0.03, 0.11, 0.02]))
    bMo = se3.make_pose(se3.exp_so3(np.array([0.0, 0.0, 0.7])), np.array([0.7, -0.1, 0.0]))
    centre = np.array([4 * 0.027, 2.5 * 0.027, 0.0])
    for k in range(VIEWS):
        azimuth, tilt = rng.uniform(0, 2 * np.pi), rng.uniform(0.25, 0.6)
        direction = np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.cos(tilt)])
        aim = centre + np.r_[rng.uniform(-0.06, 0.06, 2), 0.0]
        cMo = look_at(aim, centre + rng.uniform(0.35, 0.55) * direction, rng.uniform(-0.6, 0.6))
        image = render_board(BOARD, cMo, CAMERA, blur_sigma_px=0.7, noise_std=2.0, rng=rng, supersample=2)
        assert cv2.imwrite(str(folder / f"image-{k}.png"), image)
        noise = se3.exp_se3(rng.normal(size=6) * 2e-4)
        write_pose_vector(folder / f"pose_fPe_{k}.yaml", bMo @ se3.inverse(cMo) @ se3.inverse(eMc) @ noise)
    return eMc


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The cell's folder (no intrinsics file), camtip intrinsics' files, and a hand-eye JSON per file and without."""
    root = tmp_path_factory.mktemp("one-camera")
    folder, calibration = root / "cell", root / "calibration"
    _write_cell(folder, np.random.default_rng(5))
    assert main(["intrinsics", str(folder), *BOARD_FLAGS, "--out", str(calibration)]) == 0
    documents = {}
    for name in (*FILES, None):
        out = root / f"handeye-{name}.json"
        camera = ["--camera", str(calibration / name)] if name else []
        assert main(["handeye", str(folder), *BOARD_FLAGS, *camera, "--json", str(out)]) == 0
        documents[name] = json.loads(out.read_text())
    return folder, calibration, documents


def _camera(document: dict) -> tuple[np.ndarray, np.ndarray]:
    camera = document["camera_in_end_effector"]
    pose = se3.pose_from_translation_quaternion(np.array(camera["translation"]), np.array(camera["quaternion_xyzw"]))
    return pose, np.array(camera["covariance"])


def test_each_file_and_none_give_one_camera_within_the_combined_uncertainty(runs):
    """Issue 27's done-when: camera.xml's model without distortion was read before (mutant: read it again)."""
    _, _, documents = runs
    reference, reference_covariance = _camera(documents["camera_info.yaml"])
    for name, document in documents.items():
        pose, covariance = _camera(document)
        xi = se3.log_se3(se3.inverse(reference) @ pose)
        assert xi @ np.linalg.solve(reference_covariance + covariance, xi) < CHI2_6_999, name
        assert np.linalg.norm(xi[:3]) < 3e-4, name  # and a fraction of a millimetre: the same camera


def test_the_result_names_the_intrinsics_used(runs):
    folder, calibration, documents = runs
    used = {name: document["intrinsics_used"] for name, document in documents.items()}
    assert used["camera.xml"]["file"] == str(calibration / "camera.xml")
    assert used["camera.xml"]["model"] == "ViSP perspectiveProjWithDistortion"
    assert "plumb_bob" in used["camera_info.yaml"]["model"] and not used["camera_info.yaml"]["calibrated_from_images"]
    assert used[None]["calibrated_from_images"] and used[None]["file"] is None
    assert used[None]["fx_std_px"] > 0 and used["camera_opencv.yaml"]["fx_std_px"] > 0
    assert used["camera_info.yaml"]["fx_std_px"] is None  # ROS camera_info states no ±


def test_the_summary_names_the_intrinsics_used(runs, capsys):
    folder, calibration, _ = runs
    assert main(["handeye", str(folder), *BOARD_FLAGS, "--camera", str(calibration / "camera.xml")]) == 0
    assert f"Intrinsics: {calibration / 'camera.xml'}: " in capsys.readouterr().out
    assert main(["handeye", str(folder), *BOARD_FLAGS]) == 0
    printed = capsys.readouterr().out
    assert "Intrinsics: calibrated from the images: " in printed
    assert "a focal length 1 % off would move the camera" in printed and "their calibration's fx ± " in printed


def test_two_intrinsics_files_in_the_folder_exit_2_naming_both(runs, tmp_path, capsys):
    """Issue 27: camera.xml was taken silently beside camera_info.yaml; now exit 2, nothing written."""
    folder, calibration, _ = runs
    copy = tmp_path / "cell"
    shutil.copytree(folder, copy)
    for name in ("camera_info.yaml", "camera.xml"):
        shutil.copy(calibration / name, copy / name)
    out = tmp_path / "result.json"
    assert main(["handeye", str(copy), *BOARD_FLAGS, "--json", str(out)]) == 2
    message = capsys.readouterr().err
    assert "camera.xml and camera_info.yaml" in message and "--camera" in message and "Traceback" not in message
    assert not out.exists()
    assert main(["handeye", str(copy), *BOARD_FLAGS, "--camera", str(copy / "camera_info.yaml")]) == 0


def test_refining_intrinsics_with_a_prior_from_the_same_images_is_warned(runs, tmp_path):
    """camtip intrinsics records the digests of its images; --refine-intrinsics with camera_opencv.yaml's
    parameter_std as a prior on those same images counts their corners twice (mutant: no digest written)."""
    folder, calibration, _ = runs
    few = tmp_path / "few"  # 5 of the images: the joint fit of every corner is quicker
    few.mkdir()
    for k in range(5):
        for name in (f"image-{k}.png", f"pose_fPe_{k}.yaml"):
            shutil.copy(folder / name, few / name)
    codes = {}
    for name in ("camera_opencv.yaml", "camera_info.yaml"):
        out = tmp_path / f"{name}.json"
        assert main(["handeye", str(few), *BOARD_FLAGS, "--camera", str(calibration / name),
                     "--refine-intrinsics", "--json", str(out)]) == 0
        codes[name] = json.loads(out.read_text())["warning_codes"]
    assert "intrinsics_same_images" in codes["camera_opencv.yaml"]
    assert "intrinsics_same_images" not in codes["camera_info.yaml"]  # a start only: no prior, nothing counted twice
