"""Issue 28: the crashes and the bad input that plans and their rehearsal took (each exit 2 with one line naming the
file, nothing written), on examples/robot."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from camtip.cli import main

pytestmark = pytest.mark.end_to_end
pytest.importorskip("pinocchio")

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "robot"
BOARD = ["--board", "chessboard", "--board-size", "9x6", "--square", "0.027"]


@pytest.fixture(scope="module")
def cell(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("cell") / "R"
    shutil.copytree(EXAMPLE, folder)
    return folder


@pytest.fixture(scope="module")
def plan(cell) -> dict:
    """The issue's board-view plan of R (bv.json)."""
    path = cell / "bv.json"
    assert main(["plan", "--setup", str(cell / "setup.yaml"), "--board-views", "4", *BOARD, "--json", str(path)]) == 0
    return json.loads(path.read_text())


def one_line_error(capsys) -> str:
    error = capsys.readouterr().err
    assert error.startswith("camtip: error: ") and len(error.strip().splitlines()) == 1, error
    return error


def _setup(cell: Path, old: str, new: str) -> Path:
    text = (cell / "setup.yaml").read_text()
    assert old in text
    path = cell / f"setup_{abs(hash(new))}.yaml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize("old, new, message", [
    ("  image_margin_px: 70 ", "  image_margin_px: 1000 ",
     "board_views.image_margin_px leaves no image; expected a margin below half the image's smaller side (240 px"),
    ("  image_margin_px: 20\n", "  image_margin_px: 400\n", "line 40: cell.image_margin_px leaves no image"),
    ("depth_range_m: [0.15, 1.5]", "depth_range_m: [-1, 1.5]", "line 41: cell.depth_range_m is negative"),
    ("    - {name: wall,", "    - {name: crate, centre_m: [0.6, 0.1, 0.81], size_m: [0.3, 0.3, 0.3]}\n    - {name: wall,",
     "board_in_base [0.6, 0.1, 0.81] m (robot base) lies inside obstacle crate"),
])
def test_a_setup_that_allows_no_board_view_is_refused(cell, tmp_path, capsys, old, new, message):
    """A traceback (margin), a plan into the crate (obstacle), a negative depth taken: now exit 2 naming the line."""
    setup = _setup(cell, old, new)
    assert main(["plan", "--setup", str(setup), "--board-views", "4", *BOARD, "--json", str(tmp_path / "p.json")]) == 2
    error = one_line_error(capsys)
    assert f"{setup}, line " in error and message in error
    assert not (tmp_path / "p.json").exists()


def test_a_single_marker_is_planned(cell, tmp_path, capsys):
    """``--board marker``: board_views.py reshaped its 4 corners into a 1 x 1 grid (a traceback). The marker's
    frame has z out of its printed face: face up on the table, its quaternion is [0, 0, 0, 1] (with the
    chessboard's [1, 0, 0, 0] it faced the table, and since the stops keep one IK branch no view of it from
    below the table was left: exit 2 naming the joint steps)."""
    setup = _setup(cell, "    quaternion_xyzw: [1.0, 0.0, 0.0, 0.0]    # face up", "    quaternion_xyzw: [0.0, 0.0, 0.0, 1.0]    #")
    assert main(["plan", "--setup", str(setup), "--board-views", "4", "--board", "marker",
                 "--marker-size", "0.1", "--dictionary", "DICT_5X5_100", "--marker-id", "7", "--seed", "1",
                 "--json", str(tmp_path / "m.json")]) == 0
    assert len(json.loads((tmp_path / "m.json").read_text())["configurations"]) == 4


@pytest.mark.parametrize("keys, value, message", [
    (("camera_intrinsics", "width"), 0, "bad camera_intrinsics.width in the board-view plan"),
    (("robot_pose_noise", "translation_m"), -0.0005, "bad robot_pose_noise.translation_m in the board-view plan"),
    (("corner_noise_px",), -0.25, "bad corner_noise_px in the board-view plan"),
    (("prior_std", "rotation_rad"), 0, "bad prior_std.rotation_rad in the board-view plan"),
])
def test_a_plan_with_an_impossible_value_is_not_rehearsed(plan, tmp_path, capsys, keys, value, message):
    """width 0 was a traceback that left pose_cPo_1.yaml and pose_fPe_1.yaml behind; negative noises and a zero
    prior wrote a setup that handeye then refused."""
    document = json.loads(json.dumps(plan))
    entry = document
    for key in keys[:-1]:
        entry = entry[key]
    entry[keys[-1]] = value
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(document))
    out = tmp_path / "B"
    assert main(["simulate", "--plan", str(path), "--out", str(out), "--seed", "3"]) == 2
    error = one_line_error(capsys)
    assert f"{path}: {message}" in error
    assert not out.exists()


def test_a_board_view_motion_that_fails_the_cell_is_refused(cell, tmp_path, capsys, monkeypatch):
    """The move back to the start into an obstacle was written with a warning: a UR program that collides. (A
    clearance below cell.min_clearance_m but above 0 stays a warning.)"""
    from camtip.planning import board_views

    real = board_views.plan_motion

    def colliding(cell_model, stops, start, **options):
        motion = real(cell_model, stops, start, **options)
        motion.failures.append((len(stops) - 1, "the move back to the start: collision with obstacle wall"))
        motion.clearance_m = -0.01
        return motion

    monkeypatch.setattr(board_views, "plan_motion", colliding)
    assert main(["plan", "--setup", str(cell / "setup.yaml"), "--board-views", "4", *BOARD,
                 "--urscript", str(tmp_path / "p.script")]) == 2
    error = one_line_error(capsys)
    assert "the motion through the board views collides" in error
    assert "found the move back to the start: collision with obstacle wall" in error
    assert not (tmp_path / "p.script").exists()
