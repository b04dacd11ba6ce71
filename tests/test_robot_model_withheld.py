"""What goes into the robot model: a failed scale test refuses (exit 3), a model_mismatch withholds unless accepted."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from camtip.cli import main

pytestmark = pytest.mark.end_to_end

ROBOT = Path(__file__).resolve().parents[1] / "examples" / "robot"


@pytest.fixture
def overconfident(tmp_path) -> Path:
    """examples/robot with its localization_noise 10 times too small: the whole-fit test fails near the nominal
    (a model_mismatch warning), the result stays determined."""
    folder = tmp_path / "robot"
    shutil.copytree(ROBOT, folder)
    setup = folder / "setup.yaml"
    text = setup.read_text()
    text = text.replace("translation_m: [0.003, 0.001, 0.001]", "translation_m: [0.0003, 0.0001, 0.0001]")
    setup.write_text(text.replace("  rotation_rad: 0.0035\n", "  rotation_rad: 0.00035\n"))
    return folder


def _solve(folder: Path, out: Path, *extra: str) -> int:
    return main(["solve", str(folder / "measurements.csv"), "--setup", str(folder / "setup.yaml"),
                 "--json", str(out / "result.json"), "--write-urdf", str(out / "cell.urdf"),
                 "--write-camera-yaml", str(out / "camera.yaml"), *extra])


def test_a_model_mismatch_writes_no_robot_model_and_exits_3(overconfident, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    assert _solve(overconfident, out) == 3
    printed = capsys.readouterr().out
    assert "not written (the data and the setup disagree (model_mismatch" in printed and "--accept-mismatch" in printed
    assert not (out / "cell.urdf").exists() and not (out / "camera.yaml").exists()
    document = json.loads((out / "result.json").read_text())
    assert document["determined"] is True and "model_mismatch" in document["warning_codes"]
    assert "model_mismatch" in document["robot_model_withheld"]


def test_accept_mismatch_writes_the_robot_model(overconfident, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    assert _solve(overconfident, out, "--accept-mismatch") == 0
    assert (out / "cell.urdf").exists() and (out / "camera.yaml").exists()


def test_without_a_mismatch_the_robot_model_is_written_and_nothing_withheld(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    assert _solve(ROBOT, out) == 0
    assert (out / "cell.urdf").exists()
    assert json.loads((out / "result.json").read_text())["robot_model_withheld"] is None


def test_eye_to_hand_images_with_a_wrong_square_exit_3_naming_the_square(tmp_path, capsys):
    """Issue 27: eye-to-hand, a 40 mm board solved with --square 0.052 (30 % too large, as 35 for 27) gave exit 0."""
    folder = tmp_path / "sim"
    assert main(["simulate", "--eye-to-hand", "--images", "--out", str(folder), "--seed", "1"]) == 0
    capsys.readouterr()
    out = tmp_path / "result.json"
    flags = ["--eye-to-hand", "--board", "chessboard", "--board-size", "9x6", "--json", str(out)]
    assert main(["handeye", str(folder), *flags, "--square", "0.052"]) == 3
    printed = capsys.readouterr().out
    named = re.search(r"the images and the robot agree on a ([0-9.]+) ± ([0-9.]+) mm square, not 52.0", printed)
    assert named and abs(float(named[1]) - 40.0) < 4 * float(named[2]) + 0.05, printed
    document = json.loads(out.read_text())
    assert document["determined"] is False and any("scale" in r for r in document["undetermined_reasons"])
    assert [t["failed"] for t in document["scale_tests"] if t["of"] == "square size"] == [True]
    assert main(["handeye", str(folder), *flags, "--square", "0.04"]) == 0
    assert not any(t["failed"] for t in json.loads(out.read_text())["scale_tests"])
