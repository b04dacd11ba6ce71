"""What camtip says: one line per usage error, the command that needs a missing package, options that would be
ignored refused, help text as printed, the ± of every figure in one form."""

from __future__ import annotations

import sys

import pytest

from camtip.cli import main

pytestmark = pytest.mark.unit


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


@pytest.mark.parametrize("argv, words", [
    (["solve", "--bogus"], "camtip solve: error: "),
    (["frobnicate"], "camtip: error: argument command: invalid choice"),
    (["handeye", "x", "--board", "chessboard", "--square", "abc"], "invalid float value: 'abc'"),
])
def test_an_argparse_error_is_one_line_with_exit_2(argv, words, capsys):
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    line = _error_line(capsys)
    assert words in line and "--help" in line


def test_handeye_help_shows_the_file_patterns_as_they_are_named(capsys):
    with pytest.raises(SystemExit):
        main(["handeye", "--help"])
    text = capsys.readouterr().out
    assert "image-%d.png" in text and "pose_fPe_%d.yaml" in text and "%%" not in text


@pytest.mark.parametrize("argv", [
    ["intrinsics", "DIR", "--board", "chessboard", "--board-size", "9x6", "--square", "0.027", "--out", "OUT"],
    ["simulate", "--eye-to-hand", "--images", "--out", "OUT"],
])
def test_a_missing_opencv_names_the_command_that_needs_it(argv, monkeypatch, capsys, tmp_path):
    for name in [m for m in sys.modules if m == "cv2" or m.startswith("cv2.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "cv2", None)
    (tmp_path / "DIR").mkdir()
    argv = [str(tmp_path / a) if a in ("DIR", "OUT") else a for a in argv]
    assert main(argv) == 2
    line = _error_line(capsys)
    assert line.startswith(f"camtip {argv[0]}: error: ") and "handeye --board" not in line
    assert "needs OpenCV: pip install 'camtip[images]'" in line


@pytest.mark.parametrize("options", [["--measurements", "30", "--gross-errors", "3"], ["--measurements", "12"],
                                     ["--eye-to-hand"], ["--layout", "box"]])
def test_simulate_plan_refuses_the_scenario_options_it_would_ignore(options, tmp_path, capsys):
    plan = tmp_path / "plan.json"
    plan.write_text('{"kind": "board_views"}')
    out = tmp_path / "run"
    assert main(["simulate", "--plan", str(plan), "--out", str(out), *options]) == 2
    line = _error_line(capsys)
    assert "do not apply to simulate --plan" in line and str(plan) in line and options[0] in line
    assert not out.exists()


def test_simulate_without_a_plan_keeps_its_defaults(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path / "run"), "--seed", "1"]) == 0
    lines = (tmp_path / "run" / "measurements.csv").read_text().splitlines()
    assert sum(line.startswith("offsets") for line in lines) == 12


@pytest.fixture(scope="module")
def pose_files(tmp_path_factory):
    from camtip.api import simulate_eye_to_hand_to_directory

    folder = tmp_path_factory.mktemp("e2h")
    simulate_eye_to_hand_to_directory(folder, seed=4, poses=10)
    setup = folder.parent / "robot-noise.yaml"
    setup.write_text("robot_pose_noise: {translation_m: 0.0007, rotation_rad: 0.0004}\n")
    return folder, setup


def _noise_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith("Noise ")]


def test_robot_noise_given_in_the_setup_is_not_printed_as_estimated(pose_files):
    from camtip.api import handeye, summary_text

    folder, setup = pose_files
    lines = _noise_lines(summary_text(handeye(folder, setup_path=setup, configuration="eye_to_hand")))
    assert "Noise given in the setup: robot 0.70 mm, 0.40 mrad" in lines
    assert not any("robot" in line for line in lines if line.startswith("Noise estimated"))
    lines = _noise_lines(summary_text(handeye(folder, configuration="eye_to_hand")))
    assert len(lines) == 1 and lines[0].startswith("Noise estimated from the data: robot ")


def test_a_rejected_pose_is_named_by_its_file_number_alone(tmp_path):
    from camtip.api import handeye, simulate_eye_to_hand_to_directory
    from camtip.io.visp_yaml import read_pose_vector, write_pose_vector

    simulate_eye_to_hand_to_directory(tmp_path, seed=4, poses=14)
    for k in range(3):  # the files start at 3: list position and file number differ by 3
        (tmp_path / f"pose_fPe_{k}.yaml").unlink()
        (tmp_path / f"pose_cPo_{k}.yaml").unlink()
    bad = tmp_path / "pose_cPo_8.yaml"
    cMo = read_pose_vector(bad)
    cMo[:3, 3] += [0.05, -0.04, 0.03]  # a board pose off by 7 cm: a gross error
    write_pose_vector(bad, cMo)
    result = handeye(tmp_path, configuration="eye_to_hand")
    assert result.outlier_numbers == [8]
    warning = next(w for w in result.diagnostics.warnings if "rejected as gross errors" in w)
    assert f"pose 8, {bad}: " in warning and "5 (pose 8" not in warning


@pytest.mark.parametrize("layout, status_without_the_option", [("same", 3), ("box", 0)])
def test_write_camera_yaml_without_a_robot_model_is_exit_2_determined_or_not(layout, status_without_the_option,
                                                                            tmp_path, capsys):
    from camtip.api import simulate_to_directory
    from camtip.simulate import Scenario

    files = simulate_to_directory(tmp_path / "data", seed=2, scenario=Scenario(layout=layout))
    inputs = [str(files.measurements), "--setup", str(files.setup)]
    assert main(["solve", *inputs]) == status_without_the_option  # "same": one hole, the camera undetermined
    out, result = tmp_path / "camera.yaml", tmp_path / "result.json"
    capsys.readouterr()
    assert main(["solve", *inputs, "--write-camera-yaml", str(out), "--json", str(result)]) == 2
    assert "the setup has no robot_model" in _error_line(capsys)
    assert not out.exists() and not result.exists()


PLUS_MINUS = r"[+-]?\d+\.\d+ ± \d+\.\d+"
"""camtip's one form of a figure with its 1-sigma: fixed decimals on both sides, never an exponent."""


def _every_plus_minus_has_the_one_form(text: str) -> int:
    import re

    figures = re.findall(r"\S+ ± \S+", text)  # a figure and its sigma (not the word "±" of a sentence)
    figures = [f for f in figures if f[0].isdigit() or f[0] in "+-"]
    assert all(re.fullmatch(PLUS_MINUS + r"[^\de.]*", f) for f in figures), figures  # no exponent after it
    decimals = [[len(part.rstrip("px%,;)").split(".")[1]) for part in f.split(" ± ")] for f in figures]
    assert all(a == b for a, b in decimals), figures  # the value and its sigma to the same decimal
    return len(figures)


def test_every_plus_minus_of_the_summaries_has_one_form(pose_files, tmp_path):
    from types import SimpleNamespace

    from camtip.api import handeye, simulate_to_directory, solve, summary_text
    from camtip.report.summary import _refined_intrinsics_lines

    folder, setup = pose_files
    assert _every_plus_minus_has_the_one_form(summary_text(handeye(folder, configuration="eye_to_hand"))) >= 12
    files = simulate_to_directory(tmp_path / "data", seed=1)
    assert _every_plus_minus_has_the_one_form(summary_text(solve([files.measurements], files.setup))) >= 9
    refined = SimpleNamespace(prior=None, source="camera.xml", pixel_sigma=0.2, rms_px=1.9,
                              names=["fx", "fy", "cx", "cy", "k1"], value=[598.1234, 597.9, 320.1, 243.2, -0.01234],
                              std=[0.1, 0.12, 0.3, 0.25, 8.7e-05], start=[606.6, 605.5, 320.6, 243.5, 0.0])
    lines = "\n".join(_refined_intrinsics_lines(refined))
    assert _every_plus_minus_has_the_one_form(lines) == 5
    assert "fx    598.12 ± 0.10 px" in lines and "k1 -0.01234 ± 0.00009" in lines
