"""The command line end to end: simulate, solve, exit statuses, the result JSON's required keys."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from camtip import se3
from camtip.cli import main

pytestmark = pytest.mark.end_to_end

REQUIRED_KEYS = {"camera_in_end_effector", "tooltip_in_end_effector", "tooltip_in_camera",
                 "residuals_m", "outliers", "unobservable", "warnings"}


@pytest.fixture
def dataset(tmp_path):
    assert main(["simulate", "--out", str(tmp_path / "sim"), "--seed", "4", "--gross-errors", "1"]) == 0
    return tmp_path / "sim"


def test_simulate_then_solve_writes_the_result_json(dataset, tmp_path, capsys):
    out = tmp_path / "result.json"
    status = main(["solve", str(dataset / "measurements.csv"), "--setup", str(dataset / "setup.yaml"),
                   "--json", str(out)])
    assert status == 0
    summary = capsys.readouterr().out
    assert "Camera pose in the end-effector frame" in summary and "<origin xyz=" in summary
    assert "tip_offset_x:=" in summary
    result = json.loads(out.read_text())
    truth = json.loads((dataset / "truth.json").read_text())
    assert REQUIRED_KEYS <= set(result)
    camera = result["camera_in_end_effector"]
    assert {"translation", "quaternion_xyzw", "rpy", "covariance"} <= set(camera)
    assert np.array(camera["covariance"]).shape == (6, 6)
    assert np.array(result["residuals_m"]).shape == (12, 3)
    # every gross error is found; a good measurement is flagged with probability 0.005, so two
    # false alarms among 11 happen once in 700 datasets: at most one is allowed
    assert set(truth["outliers"]) <= set(result["outliers"])
    assert len(result["outliers"]) <= len(truth["outliers"]) + 1
    # the three forms of the pose agree with each other
    rotation = se3.quaternion_to_matrix(camera["quaternion_xyzw"])
    np.testing.assert_allclose(se3.rpy_to_matrix(camera["rpy"]), rotation, atol=1e-12)
    # and the estimate is within 4 sigma of the truth along each axis of xi
    xi = se3.log_se3(se3.inverse(se3.make_pose(rotation, camera["translation"]))
                     @ se3.make_pose(se3.quaternion_to_matrix(truth["camera_in_end_effector"]["quaternion_xyzw"]),
                                     truth["camera_in_end_effector"]["translation"]))
    assert np.all(np.abs(xi) < 4 * np.sqrt(np.diag(camera["covariance"])))


def test_malformed_line_exits_2_naming_file_and_line_and_leaves_no_result(dataset, tmp_path):
    bad = tmp_path / "bad.csv"
    lines = (dataset / "measurements.csv").read_text().splitlines()
    lines[5] = lines[5].replace("cMo,", "cMo,abc,", 1)
    bad.write_text("\n".join(lines) + "\n")
    out = tmp_path / "result.json"
    run = subprocess.run([sys.executable, "-m", "camtip", "solve", str(bad), "--setup",
                          str(dataset / "setup.yaml"), "--json", str(out)], capture_output=True, text=True)
    assert run.returncode == 2
    assert f"{bad}, line 6:" in run.stderr and "is not a number" in run.stderr
    assert "Traceback" not in run.stderr and len(run.stderr.strip().splitlines()) == 1
    assert not out.exists() and list(tmp_path.glob(".result.json.*")) == []


def test_bad_setup_exits_2(dataset, tmp_path, capsys):
    setup = tmp_path / "setup.yaml"
    setup.write_text((dataset / "setup.yaml").read_text().replace("hole_in_part", "hole_in_prat"))
    assert main(["solve", str(dataset / "measurements.csv"), "--setup", str(setup)]) == 2
    assert "did you mean 'hole_in_part'" in capsys.readouterr().err


def test_refuses_to_write_the_result_over_an_input(dataset, capsys):
    csv = dataset / "measurements.csv"
    before = csv.read_text()
    assert main(["solve", str(csv), "--setup", str(dataset / "setup.yaml"), "--json", str(csv)]) == 2
    assert "refusing to overwrite an input" in capsys.readouterr().err
    assert csv.read_text() == before


def test_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["solve"])
    assert info.value.code == 2
    assert main(["simulate", "--out", "/nonexistent-dir/x", "--measurements", "0"]) == 2


def test_simulate_and_solve_with_exact_offsets(tmp_path, capsys):
    """--resolution 0: the offsets are recorded unrounded, the setup says 0 and solve accepts it."""
    out = tmp_path / "exact"
    assert main(["simulate", "--out", str(out), "--seed", "5", "--resolution", "0"]) == 0
    assert "offset_resolution_m: 0.0" in (out / "setup.yaml").read_text()
    offsets = np.array([line.split(",")[1:4] for line in (out / "measurements.csv").read_text().splitlines()
                        if line.startswith("offsets")], dtype=float)
    assert not np.allclose(offsets, np.round(offsets, 3))  # not on a millimetre grid
    assert main(["solve", str(out / "measurements.csv"), "--setup", str(out / "setup.yaml")]) == 0
    assert main(["simulate", "--out", str(tmp_path / "bad"), "--resolution", "-0.001"]) == 2
    assert "--resolution >= 0" in capsys.readouterr().err and not (tmp_path / "bad").exists()


def test_console_entry_point_is_python_dash_m(dataset):
    run = subprocess.run([sys.executable, "-m", "camtip", "--version"], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.startswith("camtip ")


def test_a_closed_pipe_is_not_an_internal_error(dataset, tmp_path):
    out = tmp_path / "result.json"
    command = (f"{sys.executable} -m camtip solve {dataset / 'measurements.csv'} --setup "
               f"{dataset / 'setup.yaml'} --json {out} | head -1")
    run = subprocess.run(["bash", "-o", "pipefail", "-c", command], capture_output=True, text=True)
    assert "internal error" not in run.stderr and run.returncode == 0, run.stderr
    assert out.exists()


@pytest.fixture
def inputs(tmp_path):
    """Every command's inputs under tmp_path/in: a dataset, its result JSON, a hand-eye folder."""
    from camtip.io.visp_yaml import write_pose_vector
    from camtip.simulate import simulate_hand_eye

    folder = tmp_path / "in"
    assert main(["simulate", "--out", str(folder), "--seed", "4", "--measurements", "6"]) == 0
    assert main(["solve", str(folder / "measurements.csv"), "--setup", str(folder / "setup.yaml"),
                 "--json", str(folder / "result.json")]) == 0
    sim = simulate_hand_eye(4, np.random.default_rng(6))
    (folder / "poses").mkdir()
    for k in range(4):
        write_pose_vector(folder / "poses" / f"pose_fPe_{k}.yaml", sim.bMe[k])
        write_pose_vector(folder / "poses" / f"pose_cPo_{k}.yaml", sim.cMo[k])
    return folder


def _commands(data, bad, good):
    """(arguments, the unwritable path) per command and output option; ``good`` is a writable folder."""
    solve = ["solve", str(data / "measurements.csv"), "--setup", str(data / "setup.yaml")]
    plan = ["plan", "--setup", str(data / "setup.yaml")]
    verify = ["verify", str(data / "measurements.csv"), "--result", str(data / "result.json"),
              "--setup", str(data / "setup.yaml")]
    return [
        (["simulate", "--out", str(bad / "sim")], bad / "sim"),
        (solve + ["--json", str(bad / "r.json")], bad / "r.json"),
        (solve + ["--json", str(good / "r.json"), "--report", str(bad / "report")], bad / "report"),
        (solve + ["--json", str(good / "r.json"), "--write-camera-yaml", str(bad / "c.yaml")], bad / "c.yaml"),
        (verify + ["--json", str(bad / "v.json")], bad / "v.json"),
        (plan + ["--csv", str(good / "p.csv"), "--json", str(bad / "p.json")], bad / "p.json"),
        (plan + ["--csv", str(bad / "p.csv")], bad / "p.csv"),
        (["handeye", str(data / "poses"), "--json", str(bad / "h.json")], bad / "h.json"),
    ]


@pytest.mark.parametrize("case", range(8))
@pytest.mark.parametrize("kind", ["file where a folder is expected", "folder the system refuses"])
def test_an_unwritable_output_exits_2_naming_it_and_writes_nothing(inputs, tmp_path, capsys, case, kind):
    """chmod does not stop root (the sandbox runs as root): a file in the way, and /proc, do."""
    if kind == "file where a folder is expected":
        bad = tmp_path / "blocker"
        bad.write_text("")
    else:
        if not Path("/proc/self").exists():
            pytest.skip("needs Linux /proc")
        bad = Path("/proc/camtip-no-such-folder")
    good = tmp_path / "out"
    good.mkdir()
    before = sorted(tmp_path.rglob("*"))
    capsys.readouterr()
    arguments, unwritable = _commands(inputs, bad, good)[case]
    assert main(arguments) == 2
    error = capsys.readouterr().err
    assert error.startswith(f"camtip: error: {unwritable}:") and len(error.strip().splitlines()) == 1
    assert "Traceback" not in error and "internal error" not in error
    assert sorted(tmp_path.rglob("*")) == before  # nothing written, not even the good outputs


def test_an_unwritable_simulate_folder_from_the_shell(tmp_path):
    """The case found by hand: a traceback and exit 1 before; now one line and exit 2."""
    (tmp_path / "blocker").write_text("")
    run = subprocess.run([sys.executable, "-m", "camtip", "simulate", "--out", str(tmp_path / "blocker" / "sub")],
                         capture_output=True, text=True)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert run.stderr == f"camtip: error: {tmp_path / 'blocker' / 'sub'}: cannot create the --out folder: " \
                         f"{tmp_path / 'blocker'} is a file; expected a folder path (created if needed)\n"
