"""The one listing of a hand-eye folder (camtip.io.handeye_folder): pairing by number, duplicates, the
configuration_N files, and the names shared by every writer and reader (camtip.io.handeye_names)."""

from __future__ import annotations

import numpy as np
import pytest

from camtip.errors import InputError
from camtip.io.handeye_folder import list_handeye_folder, read_configuration, read_handeye_folder
from camtip.io.handeye_names import (BOARD_POSE_NAME, CONFIGURATION_NAME, DATASET_FILE, IMAGE_NAME,
                                     ROBOT_POSE_NAME)
from camtip.io.image_folder import ImageFolderError
from camtip.io.visp_yaml import HandEyeFileError, write_pose_vector

pytestmark = pytest.mark.unit

JOINTS = np.array([[0.1, -1.2, 1.5, -0.3, 1.57, 0.0], [0.2, -1.1, 1.4, -0.2, 1.5, 0.1],
                   [0.3, -1.0, 1.3, 0.0, 1.4, 0.2]])


def _folder(tmp_path, numbers=(1, 2, 5), *, configurations=True, images=True):
    """Robot and board pose files (and optionally images and configurations) of the views ``numbers``."""
    folder = tmp_path / "views"
    folder.mkdir()
    for row, k in enumerate(numbers):
        pose = np.eye(4)
        pose[:3, 3] = [0.1 * k, 0.0, 0.5]
        write_pose_vector(folder / ROBOT_POSE_NAME.format(k), pose)
        write_pose_vector(folder / BOARD_POSE_NAME.format(k), pose)
        if images:
            (folder / IMAGE_NAME.format(k)).write_bytes(b"")
        if configurations:
            (folder / CONFIGURATION_NAME.format(k)).write_text(",".join(repr(float(v)) for v in JOINTS[row]) + "\n")
    (folder / "notes.txt").write_text("ignored")
    return folder


def test_the_listing_pairs_by_number_with_gaps_and_both_readers_use_it(tmp_path):
    folder = _folder(tmp_path)
    files = list_handeye_folder(folder)
    numbers = [sorted(files.robot), sorted(files.board), sorted(files.images), sorted(files.configurations)]
    assert numbers == [[1, 2, 5]] * 4
    assert files.robot_frame == "fPe" and files.robot[5].name == "pose_fPe_5.yaml"
    data = read_handeye_folder(folder)
    assert data.indices == [1, 2, 5] and np.allclose(data.bMe[:, 0, 3], [0.1, 0.2, 0.5])
    assert np.array_equal(data.configurations(), JOINTS)


def test_every_written_name_is_a_dataset_file_and_others_are_not():
    for name in (ROBOT_POSE_NAME, BOARD_POSE_NAME, IMAGE_NAME, CONFIGURATION_NAME, "pose_rPe_{}.yml", "image-{}.JPG"):
        assert DATASET_FILE.match(name.format(12)), name
    for name in ("pose_fPe_x.yaml", "image-3.bmp", "configuration_3.txt", "truth.json", "camera.xml"):
        assert not DATASET_FILE.match(name), name


def test_a_robot_pose_with_two_files_is_refused_on_both_paths(tmp_path):
    folder = _folder(tmp_path)
    write_pose_vector(folder / "pose_fPe_2.yml", np.eye(4))
    for board_poses in (True, False):
        with pytest.raises(HandEyeFileError, match="two files of pose 2: pose_fPe_2.yaml and pose_fPe_2.yml"):
            list_handeye_folder(folder, ImageFolderError, board_poses=board_poses)


def test_a_board_pose_with_two_files_is_refused_only_where_board_poses_are_read(tmp_path):
    folder = _folder(tmp_path)
    write_pose_vector(folder / "pose_cPo_5.yml", np.eye(4))
    with pytest.raises(HandEyeFileError, match="two files of pose 5"):
        read_handeye_folder(folder)
    files = list_handeye_folder(folder, ImageFolderError, board_poses=False)
    assert files.board == {} and sorted(files.robot) == [1, 2, 5]


def test_two_images_of_one_number_keep_the_png_with_a_warning(tmp_path):
    folder = _folder(tmp_path)
    (folder / "image-2.jpg").write_bytes(b"")
    files = list_handeye_folder(folder, board_poses=False)
    assert files.images[2].name == "image-2.png"
    assert files.warnings == [f"{folder / 'image-2.jpg'}: another image has number 2 (image-2.png); using image-2.png"]


def test_both_robot_frames_are_refused_with_the_callers_error(tmp_path):
    folder = _folder(tmp_path)
    write_pose_vector(folder / "pose_rPe_7.yaml", np.eye(4))
    with pytest.raises(ImageFolderError, match="which robot frame"):
        list_handeye_folder(folder, ImageFolderError, board_poses=False)


def test_no_configuration_files_give_none(tmp_path):
    assert read_handeye_folder(_folder(tmp_path, configurations=False)).configurations() is None


@pytest.mark.parametrize("text, values", [
    ("0.1, -1.2, 1.5\n", [0.1, -1.2, 1.5]),
    ("0.1 -1.2\t1.5", [0.1, -1.2, 1.5]),
    ("\n  0.1,-1.2,1.5,\r\n\n", [0.1, -1.2, 1.5]),
    ("\ufeff1e-3 2", [0.001, 2.0]),
])
def test_a_configuration_line_is_comma_or_space_separated(tmp_path, text, values):
    path = tmp_path / "configuration_0"
    path.write_text(text, encoding="utf-8")
    assert read_configuration(path) == values


@pytest.mark.parametrize("text, line, found", [
    ("0.1,zero,1.5\n", 1, "'zero'"),
    ("0.1,,1.5\n", 1, "''"),
    ("\n0.1,1.2,nan\n", 2, "'nan'"),
    ("0.1 1.2\n0.3 0.4\n", 2, "2 non-blank lines"),
    ("", 1, "0 non-blank lines"),
    ("1e9 0", 1, "'1e9'"),
])
def test_a_malformed_configuration_names_the_file_and_the_line(tmp_path, text, line, found):
    path = tmp_path / "configuration_4"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_configuration(path)
    assert info.value.path == str(path) and info.value.line == line and found in info.value.found
    assert f"{path}, line {line}: " in str(info.value) and "; expected " in str(info.value)


def test_configurations_of_only_some_views_or_of_another_length_are_refused(tmp_path):
    folder = _folder(tmp_path)
    (folder / CONFIGURATION_NAME.format(2)).unlink()
    with pytest.raises(HandEyeFileError, match="some views have no joint configuration") as info:
        read_handeye_folder(folder).configurations()
    assert info.value.found == "none for view(s) 2, one for 1, 5"
    (folder / CONFIGURATION_NAME.format(2)).write_text("0.1 0.2 0.3\n")
    with pytest.raises(HandEyeFileError, match="another number of joints") as info:
        read_handeye_folder(folder).configurations()
    assert info.value.path == str(folder / "configuration_2") and info.value.line == 1
    assert info.value.found == "3 values"


def test_a_configuration_of_a_view_without_its_pair_is_not_read(tmp_path):
    folder = _folder(tmp_path)
    (folder / BOARD_POSE_NAME.format(5)).unlink()
    (folder / CONFIGURATION_NAME.format(5)).write_text("not read")
    assert np.array_equal(read_handeye_folder(folder).configurations(), JOINTS[:2])
