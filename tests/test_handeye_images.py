"""camtip handeye --board: from rendered chessboard images to the camera pose, end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from camtip import api, se3
from camtip.cli import main
from camtip.io.visp_yaml import write_pose_vector
from file_fixtures import BOARD, BOARD_FLAGS, CAMERA, NO_BOARD, POSES
from file_fixtures import write_board_dataset as _write_dataset

pytestmark = pytest.mark.end_to_end


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    folder = tmp_path_factory.mktemp("images") / "d"
    return folder, _write_dataset(folder, np.random.default_rng(41))


def test_images_give_the_camera_pose_and_name_the_image_without_board(dataset, tmp_path, capsys):
    """Exact robot poses and 0.05-px corners: the camera within 0.5 mm / 0.05 deg (its 1-sigma is
    ~0.05 mm / 0.005 deg), and inside the 99.9% ellipsoid of its own covariance."""
    folder, eMc = dataset
    out = tmp_path / "he.json"
    assert main(["handeye", str(folder), *BOARD_FLAGS, "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"image-{NO_BOARD}.png" in printed and "board not found" in printed
    document = json.loads(out.read_text())
    camera = document["camera_in_end_effector"]
    estimate = se3.pose_from_translation_quaternion(np.array(camera["translation"]),
                                                    np.array(camera["quaternion_xyzw"]))
    xi = se3.log_se3(se3.inverse(estimate) @ eMc)
    assert np.linalg.norm(xi[:3]) < 5e-4 and np.linalg.norm(xi[3:]) < np.deg2rad(0.05)
    assert xi @ np.linalg.solve(np.array(camera["covariance"]), xi) < 22.5  # chi-square(6) at 0.999
    images = {entry["file"].rsplit("/", 1)[-1]: entry for entry in document["images"]}
    assert len(images) == POSES and not images[f"image-{NO_BOARD}.png"]["found"]
    assert all(e["found"] and 0 < e["reprojection_rms_px"] < 0.5 for name, e in images.items()
               if name != f"image-{NO_BOARD}.png")
    assert document["outliers"] == [] and document["determined"]


def test_images_and_pose_files_go_through_the_same_estimator(dataset, tmp_path):
    """The board poses from the images, written as pose_cPo files, give the same camera (1e-9):
    one calibration entry for both, the covariances aside."""
    folder, _ = dataset
    from_images = api.handeye(folder, board=BOARD)
    copy = tmp_path / "poses"
    copy.mkdir()
    for view in from_images.images.views:
        write_pose_vector(copy / f"pose_fPe_{view.index}.yaml", view.bMe)
        write_pose_vector(copy / f"pose_cPo_{view.index}.yaml", view.cMo)
    from_files = api.handeye(copy)
    assert from_files.measurements.numbers == from_images.measurements.numbers
    assert from_images.measurements.cMo_covariance is not None and from_files.measurements.cMo_covariance is None
    gap = se3.log_se3(se3.inverse(from_files.camera.aMb) @ from_images.camera.aMb)
    assert np.linalg.norm(gap) < 2e-3  # different weights (per-image covariance vs estimated model)


def test_fewer_than_three_usable_images_exit_2(tmp_path, capsys):
    folder = tmp_path / "few"
    _write_dataset(folder, np.random.default_rng(42), count=4, no_board=(1, 2))
    out = tmp_path / "x.json"
    assert main(["handeye", str(folder), *BOARD_FLAGS, "--json", str(out)]) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1 and "too few usable poses" in error and "found 2" in error
    assert "the board was found in 2 of 4 images, 2 of them used" in error
    assert "--board-size 9x6 counts the INNER corners" in error and "try --board-size" not in error  # blank images
    assert not out.exists()


@pytest.mark.parametrize("size, suggested", [("7x5", "9x6"), ("10x7", "9x6"), ("5x7", "6x9")])
def test_a_wrong_board_size_is_named_with_the_size_the_images_show(dataset, size, suggested):
    """A 9x6 board given as 7x5 (or as its 10 x 7 squares), not found in the images: the tally says in how
    many images the board was found, that the size counts inner corners, and the size the images show (in
    the user's order), searched in the images without a board only (the blank one first)."""
    from camtip.io.image_folder import ImageFolder, ImageRecord
    from camtip.vision.boards import make_board

    folder, _ = dataset
    records = [ImageRecord(str(folder / f"image-{k}.png"), k, False, False, None, "board not found")
               for k in (NO_BOARD, 1)]
    images = ImageFolder(str(folder), make_board("chessboard", size, 0.027), CAMERA, [], records)
    tally = images.tally()
    assert tally.startswith("the board was found in 0 of 2 images, 0 of them used")
    assert f"--board-size {size} counts the INNER corners of a chessboard, columns x rows" in tally
    assert tally.endswith(f"the images show {suggested} inner corners: try --board-size {suggested}")
    assert "try --board-size" not in images.tally(size_checks=1)  # the blank image shows no board
    images.board = make_board("chessboard", suggested, 0.027)
    assert "try --board-size" not in images.tally()  # the size the images show: no hint


@pytest.mark.parametrize("flags, message", [
    (["--board", "chessboard", "--square", "0.027"], "--board-size"),
    (["--board-size", "9x6"], "without --board"),
    (["--board", "charuco", "--board-size", "9x6", "--square", "0.027"], "marker"),
])
def test_bad_board_options_exit_2(dataset, flags, message, capsys):
    folder, _ = dataset
    assert main(["handeye", str(folder), *flags]) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1 and message in error


def test_report_has_the_figures_and_the_pose_table(dataset, tmp_path, capsys):
    folder, _ = dataset
    report = tmp_path / "report"
    assert main(["handeye", str(folder), *BOARD_FLAGS, "--report", str(report)]) == 0
    capsys.readouterr()
    pngs = sorted(p.name for p in report.glob("*.png"))
    assert pngs == ["outlier_test.png", "reprojection.png", "spread.png", "uncertainty.png", "worst_image.png"]
    assert all((report / name).read_bytes().startswith(b"\x89PNG") for name in pngs)
    text = (report / "report.md").read_text()
    assert "# camtip calibration report (handeye)" in text and text.count("| used |") == POSES - 1
    assert all(f"]({name})" in text for name in pngs) and "<origin" in text


def test_worst_prediction_is_the_image_the_calibration_misses_most(dataset):
    """Moving one robot pose by 3 mm makes its image the worst predicted, by pixels."""
    from camtip.report.document import worst_prediction

    folder, _ = dataset
    result = api.handeye(folder, board=BOARD)
    view, _, rms = worst_prediction(result)
    assert rms < 1.0  # exact robot poses: a fraction of a pixel
    shifted = result.images.views[2]
    shifted.bMe = shifted.bMe @ se3.exp_se3(np.array([0.003, 0.0, 0.0, 0.0, 0.0, 0.0]))
    view, _, rms = worst_prediction(result)
    assert view is shifted and rms > 2.0  # 3 mm at 0.5 m is about 3.6 px
