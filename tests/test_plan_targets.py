"""A board-view plan of every target kind: it stores the target's options, writes the setup (and an AprilGrid's
target file) a recording needs beside it, and the handeye commands it and its rehearsal print work."""

from __future__ import annotations

import json
import shlex
import shutil
from pathlib import Path

import numpy as np
import pytest

from camtip.api import make_board, plan_board_views
from camtip.cli import main
from camtip.io.board_view_files import read_board_view_plan
from camtip.io.setup_yaml import read_setup
from camtip.io.target_yaml import read_target
from camtip.vision.boards import BoardSpec

pytestmark = pytest.mark.end_to_end
pytest.importorskip("pinocchio")
pytest.importorskip("cv2")

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "robot"
VIEWS = 4


def _cell(tmp_path: Path, face_up_quaternion: str) -> Path:
    """The example cell with the board's rotation replaced (an AprilGrid's z points out of its face)."""
    cell = tmp_path / "cell"
    cell.mkdir()
    for name in ("cell.urdf", "part.urdf", "part.srdf", "camera.xml", "camera_info.yaml"):
        shutil.copy(EXAMPLE / name, cell / name)
    text = (EXAMPLE / "setup.yaml").read_text()
    old = "quaternion_xyzw: [1.0, 0.0, 0.0, 0.0]    # face up"
    assert old in text
    text = text.replace(old, f"quaternion_xyzw: {face_up_quaternion}    # face up")
    # The wall is left out: what is tested here is the target's options, and the AprilGrid's 4-view plan moves
    # into the wall (a colliding board-view motion is refused, tests/test_plan_safety.py).
    wall = "    - {name: wall, centre_m: [-0.6, 0.0, 1.0], size_m: [0.1, 2.0, 2.0]}\n"
    assert wall in text
    (cell / "setup.yaml").write_text(text.replace(wall, "    []\n"))
    return cell / "setup.yaml"


CASES = {
    # kind: (the board, the board's quaternion in the base with its printed face up)
    "circles": (make_board("circles", "4x11", spacing_m=0.02, asymmetric=True), "[1.0, 0.0, 0.0, 0.0]"),
    "aprilgrid": (BoardSpec.aprilgrid(6, 6, 0.03, 0.3), "[0.0, 0.0, 0.0, 1.0]"),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def planned(request, tmp_path_factory):
    """A 4-view plan of the kind, its JSON, and what camtip plan printed."""
    tmp = tmp_path_factory.mktemp(request.param)
    board, quaternion = CASES[request.param]
    setup = _cell(tmp, quaternion)
    json_path = tmp / "plan" / "views.json"
    json_path.parent.mkdir()
    result = plan_board_views(setup, VIEWS, board, json_path=json_path, seed=0, random_draws=0)
    return board, result, json_path


def _run(command: str, folder: Path, capsys) -> dict:
    """Run a printed ``camtip handeye`` line on ``folder`` (for DIR) with --json; the result."""
    words = shlex.split(command.replace("DIR", str(folder)))
    assert words[:2] == ["camtip", "handeye"]
    out = folder.parent / f"result-{len(list(folder.parent.glob('result-*')))}.json"
    capsys.readouterr()
    status = main([*words[1:], "--json", str(out)])
    assert status == 0, capsys.readouterr().err
    return json.loads(out.read_text())


def test_the_plan_stores_every_option_of_the_target(planned):
    board, _, json_path = planned
    assert read_board_view_plan(json_path).board == board  # spacing, asymmetric, tag spacing: all of them


def test_the_setup_beside_the_plan_holds_the_optical_frame_and_the_noise(planned):
    board, result, json_path = planned
    setup = read_setup(json_path.with_name("views.setup.yaml"), purpose="handeye")
    np.testing.assert_allclose(setup.eMc_nominal, result.geometry.eMc, atol=1e-12)
    assert setup.robot_pose_noise.translation_m == result.geometry.robot_noise.translation_m
    assert setup.prior_std_rotation_rad == result.setup.prior_std_rotation_rad
    target = json_path.with_name("views.target.yaml")
    assert (read_target(target) == board) if board.kind == "aprilgrid" else not target.exists()


def test_the_plans_command_and_the_rehearsals_command_calibrate_the_rehearsal(planned, tmp_path, capsys):
    board, result, json_path = planned
    folder = tmp_path / "run"
    assert main(["simulate", "--plan", str(json_path), "--out", str(folder), "--seed", "3"]) == 0
    printed = capsys.readouterr().out
    rehearsal_command = printed[printed.index("then camtip handeye") + len("then "):].strip()
    truth = np.array(json.loads((folder / "truth.json").read_text())["camera_in_end_effector"]["translation"])
    plan_command = json.loads(json_path.read_text())["handeye_command"]
    assert f"--setup {json_path.with_name('views.setup.yaml')}" in plan_command
    bound = 5 * np.linalg.norm(result.predicted.translation_std_m) + 1e-3  # 5 sigma of the prediction, 1 mm slack
    for command in (plan_command, rehearsal_command):
        found = _run(command, folder, capsys)
        assert len(found["images"]) == VIEWS and all(image["used"] for image in found["images"])
        error = np.linalg.norm(np.array(found["camera_in_end_effector"]["translation"]) - truth)
        assert error < bound, (command, error, bound)


def test_a_plan_of_an_old_circle_grid_without_its_spacing_names_the_plan(planned, tmp_path, capsys):
    board, _, json_path = planned
    document = json.loads(json_path.read_text())
    document["board"] = {"kind": "circles", "size": "4x11", "square_m": 0.02}  # what plans stored before
    old = tmp_path / "old.json"
    old.write_text(json.dumps(document))
    assert main(["simulate", "--plan", str(old), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert str(old) in err and "board" in err and "Traceback" not in err
