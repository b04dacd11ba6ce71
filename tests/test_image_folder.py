"""Hand-eye image folders: rendered board images paired by number with robot pose files."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from scipy import stats

from camtip import se3
from camtip.io.camera_model import CameraIntrinsics, CameraModelError, write_visp_camera_xml
from camtip.io.image_folder import ImageFolderError, read_image_folder
from camtip.io.visp_yaml import write_pose_vector
from camtip.vision.boards import BoardSpec
from camtip.vision.render import look_at, render_board

pytestmark = pytest.mark.unit

CAMERA = CameraIntrinsics.from_values(606.6, 605.5, 320.6, 243.5, width=640, height=480)
BOARD = BoardSpec.chessboard(9, 6, 0.027)
BOARD_NUMBERS = [1, 2, 4, 7, 8]  # gaps on purpose
CHI2_6_999 = stats.chi2.ppf(0.999, 6)


def _truth(rng):
    eMc = se3.make_pose(se3.exp_so3(rng.normal(size=3)), rng.normal(size=3) * 0.05)
    bMo = se3.make_pose(se3.exp_so3(np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi)])), np.array([0.7, 0.1, 0.0]))
    return eMc, bMo


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """A folder of 640x480 images; 5 show the board, plus the awkward cases."""
    rng = np.random.default_rng(11)
    folder = tmp_path_factory.mktemp("handeye")
    eMc, bMo = _truth(rng)
    centre = np.array([4 * 0.027, 2.5 * 0.027, 0.0])
    cMo = {}
    for k in BOARD_NUMBERS + [10]:
        camera_o = centre + np.r_[rng.uniform(-0.12, 0.12, size=2), -rng.uniform(0.45, 0.55)]
        cMo[k] = look_at(centre, camera_o, rng.uniform(-np.pi, np.pi))
        image = render_board(BOARD, cMo[k], CAMERA, blur_sigma_px=0.8, noise_std=3.0, rng=rng, supersample=2)
        _write_image(folder / (f"image-{k}.jpg" if k == 8 else f"image-{k}.png"), image, k == 8)
        if k != 10:  # image 10 has no robot pose
            write_pose_vector(folder / f"pose_fPe_{k}.yaml", bMo @ se3.inverse(cMo[k]) @ se3.inverse(eMc))
    _write_image(folder / "image-9.png", np.full((480, 640), 120, dtype=np.uint8))  # no board
    write_pose_vector(folder / "pose_fPe_9.yaml", np.eye(4))
    (folder / "image-5.png").write_bytes(b"\x89PNG\r\n\x1a\n not really")  # unreadable
    write_pose_vector(folder / "pose_fPe_5.yaml", np.eye(4))
    write_pose_vector(folder / "pose_fPe_12.yaml", np.eye(4))  # a robot pose without an image
    (folder / "pose_cPo_1.yaml").write_text("not a pose at all: ignored\n")
    (folder / "notes.txt").write_text("ignored\n")
    write_visp_camera_xml(folder / "camera.xml", CAMERA)
    return folder, cMo, eMc, bMo


def _write_image(path, image, jpeg=False):
    import cv2

    assert cv2.imwrite(str(path), image, [cv2.IMWRITE_JPEG_QUALITY, 100] if jpeg else [])


def test_folder_gives_a_pose_per_usable_image_paired_by_number(dataset):
    folder, cMo, eMc, bMo = dataset
    data = read_image_folder(folder, BOARD)
    assert data.indices == BOARD_NUMBERS and data.robot_frame == "fPe" and data.noise == "pooled"
    assert data.intrinsics.source == str(folder / "camera.xml")
    for view in data.views:
        expected_bMe = bMo @ se3.inverse(cMo[view.index]) @ se3.inverse(eMc)
        assert np.allclose(view.bMe, expected_bMe, atol=1e-12)
        d = se3.log_se3(se3.inverse(view.cMo) @ cMo[view.index])
        assert d @ np.linalg.solve(view.covariance, d) < CHI2_6_999  # honest covariance, JPEG included
        assert view.image_points.shape == (54, 2) and view.residuals_px.shape == (54, 2)
        assert view.image_file.endswith(f"image-{view.index}.{'jpg' if view.index == 8 else 'png'}")
    assert data.bMe.shape == (5, 4, 4) and data.cMo.shape == (5, 4, 4) and data.covariances.shape == (5, 6, 6)


def test_skipped_files_are_recorded_and_named_in_warnings(dataset):
    folder = dataset[0]
    data = read_image_folder(folder, BOARD)
    records = {r.index: r for r in data.records}
    assert sorted(records) == [1, 2, 4, 5, 7, 8, 9, 10]
    assert all(records[k].used and records[k].found and records[k].reprojection_rms_px < 0.5 for k in BOARD_NUMBERS)
    assert not records[5].found and "cannot be read" in records[5].reason
    assert not records[9].found and "board not found" in records[9].reason and records[9].reprojection_rms_px is None
    assert records[10].found and not records[10].used and "pose_fPe_10.yaml" in records[10].reason
    assert set(records[5].as_dict()) == {"file", "index", "found", "used", "reprojection_rms_px", "reason"}
    assert records[5].as_dict()["index"] == 5
    for name in ("image-5.png", "image-9.png", "image-10.png", "pose_fPe_12.yaml"):
        assert sum(str(folder / name) in warning for warning in data.warnings) == 1
    assert len(data.warnings) == 4


def test_pixel_noise_pooled_per_image_or_given(dataset):
    folder = dataset[0]
    pooled = read_image_folder(folder, BOARD)
    squares = sum(float(np.sum(v.residuals_px**2)) for v in pooled.views)
    assert np.isclose(pooled.pixel_sigma, np.sqrt(squares / (5 * (2 * 54 - 6))))
    for view in pooled.views:
        assert view.pixel_sigma == pooled.pixel_sigma
        assert np.allclose(view.covariance, pooled.pixel_sigma**2 * np.linalg.inv(view.information))
        assert np.isclose(view.own_sigma, np.sqrt(np.sum(view.residuals_px**2) / 102))
    own = read_image_folder(folder, BOARD, pixel_sigma="per-image")
    assert own.pixel_sigma is None and all(v.pixel_sigma == v.own_sigma for v in own.views)
    assert len({round(v.pixel_sigma, 9) for v in own.views}) == 5
    given = read_image_folder(folder, BOARD, pixel_sigma=0.5, intrinsics=folder / "camera.xml")
    assert given.noise == "given" and all(v.pixel_sigma == 0.5 for v in given.views)
    assert np.allclose(given.views[0].covariance, 0.25 * np.linalg.inv(given.views[0].information))
    with pytest.raises(ImageFolderError, match="bad pixel noise"):
        read_image_folder(folder, BOARD, pixel_sigma="robust")


def test_intrinsics_of_another_size_skip_every_image(dataset):
    folder = dataset[0]
    small = CameraIntrinsics.from_values(303.3, 302.75, 160.3, 121.75, width=320, height=240, source="small.xml")
    data = read_image_folder(folder, BOARD, intrinsics=small)
    assert data.views == [] and data.pixel_sigma is None
    assert all("640x480" in r.reason and "320x240" in r.reason for r in data.records if r.index != 5)


def test_rpe_files_duplicates_and_bad_folders(dataset, tmp_path):
    folder = dataset[0]
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    for path in copy.glob("pose_fPe_*.yaml"):
        path.rename(copy / path.name.replace("fPe", "rPe"))
    shutil.copy(copy / "image-1.png", copy / "image-1.jpeg")
    data = read_image_folder(copy, BOARD)
    assert data.robot_frame == "rPe" and data.indices == BOARD_NUMBERS
    assert any("image-1.jpeg" in w and "using image-1.png" in w for w in data.warnings)
    shutil.copy(folder / "pose_fPe_1.yaml", copy / "pose_fPe_1.yaml")
    with pytest.raises(ImageFolderError, match="which robot frame"):
        read_image_folder(copy, BOARD)
    with pytest.raises(ImageFolderError, match="no such folder"):
        read_image_folder(tmp_path / "missing", BOARD)
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "camera.xml").write_text((folder / "camera.xml").read_text())
    with pytest.raises(ImageFolderError, match="no images"):
        read_image_folder(empty, BOARD)
    (empty / "camera.xml").unlink()
    with pytest.raises(CameraModelError, match="no camera intrinsics"):
        read_image_folder(empty, BOARD)
