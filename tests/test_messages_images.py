"""What ``camtip handeye --board`` says when no image gives a board: the images it could not read, intrinsics of
another image size, the chessboard size the images show."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from camtip.cli import main

pytestmark = pytest.mark.end_to_end
pytest.importorskip("cv2")

BOARD = ["--eye-to-hand", "--board", "chessboard", "--square", "0.04"]


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """The eye-to-hand images of seed 6 (a 9x6 board; OpenCV's any-size search reads image 0 as 10x6)."""
    from camtip.api import simulate_eye_to_hand_to_directory

    folder = tmp_path_factory.mktemp("rendered") / "E"
    simulate_eye_to_hand_to_directory(folder, seed=6, poses=12, images=True, tilt_rad=np.deg2rad(25.0))  # the CLI's
    return folder


def _copy(rendered, tmp_path, numbers=range(12)):
    folder = tmp_path / "copy"
    folder.mkdir()
    shutil.copy(rendered / "camera.xml", folder / "camera.xml")
    for k in numbers:
        for name in (f"image-{k}.png", f"pose_fPe_{k}.yaml"):
            shutil.copy(rendered / name, folder / name)
    return folder


def _error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_intrinsics_of_another_image_size_are_named_not_the_board_size(rendered, tmp_path, capsys):
    folder = _copy(rendered, tmp_path, range(4))
    xml = folder / "camera.xml"
    text = xml.read_text()
    assert "<image_width>640</image_width>" in text
    xml.write_text(text.replace("<image_width>640<", "<image_width>1280<").replace("<image_height>480<",
                                                                                  "<image_height>960<"))
    assert main(["handeye", str(folder), *BOARD, "--board-size", "9x6"]) == 2
    line = _error(capsys)
    assert f"4 images: the image is 640x480 pixels but the intrinsics ({xml}) are for 1280x960" in line
    assert "--board-size" not in line


def test_unreadable_images_are_counted_in_the_one_line(rendered, tmp_path, capsys):
    folder = _copy(rendered, tmp_path, range(4))
    for image in folder.glob("image-*.png"):
        image.write_bytes(b"\x89PNG\r\n\x1a\n not really")
    assert main(["handeye", str(folder), *BOARD, "--board-size", "9x6"]) == 2
    line = _error(capsys)
    assert "found in 0 of 4 images" in line and "4 images: cannot be read as an image" in line
    assert "--board-size" not in line


def test_a_wrong_board_size_gets_the_size_most_images_show(rendered):
    """The tally of a folder whose 8x6 board was found nowhere (the detection itself is the tests above')."""
    from camtip.io.camera_model import read_intrinsics
    from camtip.io.image_folder import ImageFolder, ImageRecord
    from camtip.vision.boards import BoardSpec

    records = [ImageRecord(str(rendered / f"image-{k}.png"), k, False, False, None, "board not found: no 8x6 grid")
               for k in range(3)]  # image 0 alone would say 10x6 (the board's outer edge taken for a row)
    folder = ImageFolder(str(rendered), BoardSpec.chessboard(8, 6, 0.04), read_intrinsics(rendered / "camera.xml"),
                         [], records)
    assert folder.tally().endswith("the images show 9x6 inner corners: try --board-size 9x6"), folder.tally()
