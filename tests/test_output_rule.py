"""Issue 28, the one rule of every command's outputs: no output is an input, all are checked before the first is
written; and no folder mixes two datasets silently (stale poses, a duplicate pose file, an earlier simulation)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from camtip.cli import main

pytestmark = pytest.mark.end_to_end

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "robot"
BOARD = ["--board", "chessboard", "--board-size", "9x6", "--square", "0.027"]


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` and its bytes: what a refused command must leave as it was."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def images(tmp_path_factory) -> Path:
    """The issue's E: eye-to-hand board images with their robot poses and camera.xml."""
    pytest.importorskip("cv2")
    folder = tmp_path_factory.mktemp("e") / "E"
    assert main(["simulate", "--eye-to-hand", "--images", "--out", str(folder), "--seed", "6",
                 "--measurements", "6"]) == 0
    return folder


def _board_flags():
    from camtip.api import simulated_board_flags

    return simulated_board_flags()


def refused(args: list[str], capsys, *watched: Path) -> str:
    """Run ``args``; assert exit 2, one line on stderr and nothing changed under ``watched``; the message."""
    before = [snapshot(folder) for folder in watched]
    assert main(args) == 2
    error = capsys.readouterr().err
    assert error.startswith("camtip: error: ") and len(error.strip().splitlines()) == 1, error
    assert [snapshot(folder) for folder in watched] == before
    return error


def test_intrinsics_refuses_to_write_its_json_over_an_image(images, tmp_path, capsys):
    error = refused(["intrinsics", str(images), *_board_flags(), "--out", str(tmp_path / "o"),
                     "--json", str(images / "image-0.png")], capsys, images, tmp_path)
    assert "image-0.png: refusing to overwrite an input file with a result (--json)" in error


@pytest.mark.parametrize("option, name", [("--json", "camera.xml"), ("--json", "pose_fPe_2.yaml"),
                                          ("--write-camera-yaml", "pose_fPe_2.yaml"),
                                          ("--write-tf-command", "image-3.png")])
def test_handeye_refuses_any_file_of_its_folder_as_an_output(images, tmp_path, capsys, option, name):
    """Not only names starting pose_: every file a folder reader reads (camera.xml, images, poses)."""
    extra = ["--setup", str(EXAMPLE / "setup.yaml")] if option != "--json" else []
    error = refused(["handeye", str(images), "--eye-to-hand", *_board_flags(), *extra, option, str(images / name)],
                    capsys, images, tmp_path)
    assert f"{name}: refusing to overwrite an input file with a result ({option})" in error


def test_a_new_file_into_the_input_folder_is_allowed(images, tmp_path, capsys):
    result = tmp_path / "E"
    shutil.copytree(images, result)
    assert main(["handeye", str(result), "--eye-to-hand", *_board_flags(), "--json", str(result / "result.json")]) == 0
    assert (result / "result.json").is_file()


def test_the_camera_file_given_is_an_input(images, tmp_path, capsys):
    camera = tmp_path / "X.xml"
    shutil.copy(images / "camera.xml", camera)
    error = refused(["handeye", str(images), "--eye-to-hand", *_board_flags(), "--camera", str(camera),
                     "--json", str(camera)], capsys, images, tmp_path)
    assert "X.xml: refusing to overwrite" in error


def test_out_intrinsics_into_the_folder_it_read_is_refused(images, tmp_path, capsys):
    """--out-intrinsics B would replace the B/camera.xml read: refused before the (long) refinement."""
    error = refused(["handeye", str(images), *_board_flags(), "--refine-intrinsics", "--out-intrinsics", str(images)],
                    capsys, images)
    assert "camera.xml: refusing to overwrite an input file with a result (--out-intrinsics (camera.xml))" in error


@pytest.fixture
def cell(tmp_path) -> Path:
    """A copy of examples/robot (setup, URDF, intrinsics, touch plan)."""
    shutil.copytree(EXAMPLE, tmp_path / "R")
    return tmp_path / "R"


@pytest.mark.parametrize("option", ["--urscript", "--trajectory", "--waypoints", "--json", "--out"])
def test_a_plan_output_over_a_file_the_setup_names_is_refused(cell, capsys, option):
    """The cell's intrinsics (named by the setup, not on the command line) are an input too."""
    error = refused(["plan", "--setup", str(cell / "setup.yaml"), "--poses", "3", option,
                     str(cell / "camera_info.yaml")], capsys, cell)
    assert f"camera_info.yaml: refusing to overwrite an input file with a result ({option})" in error


def test_a_plan_output_in_a_missing_folder_leaves_nothing_written(cell, tmp_path, capsys):
    """--urscript nope/x.script used to exit 2 after the JSON and the CSV were written."""
    out = tmp_path / "out"
    out.mkdir()
    error = refused(["plan", "--setup", str(cell / "setup.yaml"), "--poses", "3", "--json", str(out / "p.json"),
                     "--out", str(out / "c.csv"), "--urscript", str(out / "nope" / "x.script")], capsys, cell, out)
    assert "x.script: cannot write: the folder does not exist" in error
    assert not list(out.iterdir())


def test_two_outputs_naming_one_file_are_refused(images, tmp_path, capsys):
    same = tmp_path / "r.json"
    error = refused(["handeye", str(images), "--eye-to-hand", *_board_flags(), "--setup", str(EXAMPLE / "setup.yaml"),
                     "--json", str(same), "--write-tf-command", str(same)], capsys, tmp_path)
    assert "--json and --write-tf-command name the same file" in error


def test_simulate_refuses_to_write_over_the_plan_it_rehearses(cell, capsys):
    (cell / "truth.json").unlink()
    shutil.copy(cell / "plan.json", cell / "truth.json")
    error = refused(["simulate", "--plan", str(cell / "truth.json"), "--out", str(cell)], capsys, cell)
    assert "truth.json: refusing to overwrite an input file with a result (--out (truth.json))" in error


def test_simulate_refuses_a_folder_of_an_earlier_larger_dataset(tmp_path, capsys):
    """Choice: refuse (exit 2, naming the stale files), never delete; the same run again overwrites exactly."""
    out = tmp_path / "E"
    assert main(["simulate", "--eye-to-hand", "--out", str(out), "--seed", "6", "--measurements", "8"]) == 0
    capsys.readouterr()
    error = refused(["simulate", "--eye-to-hand", "--out", str(out), "--seed", "7", "--measurements", "6"], capsys,
                    tmp_path)
    assert "holds files of an earlier dataset that this run would not replace" in error
    assert "pose_cPo_6.yaml, pose_cPo_7.yaml, pose_fPe_6.yaml, pose_fPe_7.yaml" in error
    assert main(["simulate", "--eye-to-hand", "--out", str(out), "--seed", "7", "--measurements", "8"]) == 0


@pytest.mark.parametrize("other", ["pose_fPe_3.yml", "pose_cPo_3.yml"])
def test_a_second_file_of_one_pose_is_refused_naming_both(tmp_path, capsys, other):
    """A stale pose_fPe_3.yml beside pose_fPe_3.yaml used to replace it without a word."""
    out = tmp_path / "E"
    assert main(["simulate", "--eye-to-hand", "--out", str(out), "--seed", "6", "--measurements", "6"]) == 0
    shutil.copy(out / other.replace("_3.yml", "_4.yaml"), out / other)
    capsys.readouterr()
    error = refused(["handeye", str(out), "--eye-to-hand"], capsys, tmp_path)
    assert f"two files of pose 3: {other.replace('.yml', '.yaml')} and {other}" in error


def test_a_second_robot_pose_file_beside_images_is_refused(images, tmp_path, capsys):
    folder = tmp_path / "E"
    shutil.copytree(images, folder)
    shutil.copy(folder / "pose_fPe_4.yaml", folder / "pose_fPe_3.yml")
    error = refused(["handeye", str(folder), "--eye-to-hand", *_board_flags()], capsys, tmp_path)
    assert "two files of pose 3: pose_fPe_3.yaml and pose_fPe_3.yml" in error


def test_a_folder_in_the_place_of_an_output_file_is_refused_first(tmp_path, capsys):
    """simulate --out O where O/truth.json is a folder: refused before the measurements are written."""
    out = tmp_path / "O"
    (out / "truth.json").mkdir(parents=True)
    error = refused(["simulate", "--out", str(out)], capsys, tmp_path)
    assert "truth.json: cannot write: is a directory" in error
    assert sorted(p.name for p in out.iterdir()) == ["truth.json"]
