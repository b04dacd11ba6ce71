"""camtip collect on the simulated cell: the folder camtip handeye reads, the truth of the rehearsal, a
hidden board skipped and named, an interrupted run resumed to the same folder, the checks before the
first move, the confirmation of a real robot's first move, and the issue's Done-when run."""

from __future__ import annotations

import json
import shutil
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from camtip import se3
from camtip.api import collect, make_board, plan_board_views, simulate_board_view_plan_to_directory
from camtip.cli import main
from camtip.collect.backends import RobotError
from camtip.collect.session import CollectInterrupted, load_collect_plan, open_backends, run_collection
from camtip.collect.stop_files import stop_names

pytestmark = pytest.mark.end_to_end

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "robot"
BOARD_FLAGS = ["--board", "chessboard", "--board-size", "9x6", "--square", "0.027"]
VIEWS = 4
CHI2_6_999 = 22.46
"""The chi-square quantile of 6 degrees of freedom at 0.999 (scipy.stats.chi2.ppf(0.999, 6) = 22.458)."""


@pytest.fixture(scope="module")
def plan_path(tmp_path_factory) -> Path:
    """A 4-view plan of the example cell (no random comparison: faster)."""
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    plan_board_views(EXAMPLE / "setup.yaml", VIEWS, make_board("chessboard", "9x6", 0.027), json_path=path,
                     random_draws=0)
    return path


@pytest.fixture(scope="module")
def collected(plan_path, tmp_path_factory) -> tuple[Path, list[str]]:
    """An uninterrupted sim run, seed 3, and its progress lines."""
    lines: list[str] = []
    folder = tmp_path_factory.mktemp("collect") / "d"
    collect(plan_path, robot="sim", camera="sim", out=folder, seed=3, progress=lines.append)
    return folder, lines


def _files(folder: Path) -> dict[str, bytes]:
    """Every file of a folder, byte for byte, the folder's own path (in the handeye line) written DIR."""
    return {p.name: p.read_bytes().replace(str(folder).encode(), b"DIR") for p in sorted(folder.iterdir())}


def test_the_sim_run_writes_every_stop_and_the_folder_handeye_reads(collected, plan_path, tmp_path):
    """Every stop's image, pose and configuration_N (the plan's joint values); camtip handeye reads the folder
    as it is, configuration_N files and all."""
    folder, lines = collected
    plan = json.loads(plan_path.read_text())
    assert len(lines) == VIEWS and all(f"of {VIEWS}" in line and ": taken: image-" in line for line in lines)
    for number, q in zip(range(1, VIEWS + 1), plan["configurations"]):
        assert all((folder / name).is_file() for name in stop_names(number))
        written = np.array((folder / f"configuration_{number}").read_text().split(","), dtype=float)
        np.testing.assert_array_equal(written, q)  # the sim robot reaches the commanded configuration exactly
    summary = json.loads((folder / "collect.json").read_text())
    assert summary["status"] == "complete" and summary["taken"] == list(range(1, VIEWS + 1))
    assert summary["skipped"] == [] and summary["missing"] == []
    out = tmp_path / "he.json"
    assert main(["handeye", str(folder), *BOARD_FLAGS, "--setup", str(folder / "setup.yaml"), "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["determined"] and all(image["found"] for image in result["images"])


def test_the_recorded_poses_are_the_models_kinematics_of_the_configurations(collected, plan_path):
    """pose_fPe_N is the URDF's forward kinematics of configuration_N: the plan's end_effector_in_base
    (the robot noise is in where the simulated camera really is, not in the record)."""
    from camtip.io.visp_yaml import read_pose_vector

    folder, _ = collected
    plan = json.loads(plan_path.read_text())
    for number, pose in enumerate(plan["end_effector_in_base"], start=1):
        recorded = read_pose_vector(folder / f"pose_fPe_{number}.yaml")
        planned = se3.pose_from_translation_quaternion(np.array(pose["translation"]),
                                                       np.array(pose["quaternion_xyzw"]))
        np.testing.assert_allclose(recorded, planned, atol=1e-9)


def test_the_sim_truth_is_the_rehearsals_of_the_same_seed(collected, plan_path, tmp_path):
    """camtip simulate --plan with the same seed draws the same true camera and board."""
    folder, _ = collected
    rehearsal = json.loads(simulate_board_view_plan_to_directory(plan_path, tmp_path / "r", seed=3,
                                                                 images=False).read_text())
    truth = json.loads((folder / "truth.json").read_text())
    for key in ("camera_in_end_effector", "target_in_base"):
        assert truth[key] == rehearsal[key]
    setups = [(f / "setup.yaml").read_text().splitlines()[1:] for f in (folder, tmp_path / "r")]
    assert setups[0] == setups[1]  # the same setup.yaml, but for its header line (the command)


def test_a_hidden_board_is_skipped_named_and_leaves_a_gap(plan_path, tmp_path):
    lines: list[str] = []
    folder = tmp_path / "d"
    result = collect(plan_path, robot="sim", camera="sim", out=folder, seed=3, sim_occlude=[2], progress=lines.append)
    assert result.taken == [1, 3, 4] and [s.number for s in result.skipped] == [2]
    assert lines[1].startswith(f"stop 2 of {VIEWS} (number 2): skipped: board not found")
    assert not any((folder / name).exists() for name in stop_names(2))
    summary = json.loads((folder / "collect.json").read_text())
    assert [s["number"] for s in summary["skipped"]] == [2] and "board not found" in summary["skipped"][0]["reason"]
    assert main(["handeye", str(folder), *BOARD_FLAGS, "--setup", str(folder / "setup.yaml")]) == 0


class _Interrupting:
    """A stand-in robot around the sim robot that raises at the move to stop ``at`` (Ctrl-C or a robot
    error) and records that the motion was stopped."""

    def __init__(self, robot, at: int, error: BaseException) -> None:
        self.robot, self.at, self.error, self.stopped = robot, at, error, False
        self.real = robot.real

    def move_to(self, joints, speed, *, stop=None):
        if stop == self.at:
            raise self.error
        self.robot.move_to(joints, speed, stop=stop)

    def __getattr__(self, name):
        return getattr(self.robot, name)

    def stop(self):
        self.stopped = True


@pytest.mark.parametrize("error, raised", [(KeyboardInterrupt(), CollectInterrupted),
                                           (RobotError("protective stop"), RobotError)])
def test_an_interrupted_run_resumed_gives_the_folder_of_an_uninterrupted_one(collected, plan_path, tmp_path,
                                                                             error, raised):
    folder = tmp_path / "d"
    folder.mkdir()
    collect_plan = load_collect_plan(plan_path)
    backends = open_backends("sim", "sim", collect_plan, seed=3)
    robot = _Interrupting(backends.robot, 3, error)
    backends.robot = robot
    with pytest.raises(raised, match="--resume") as caught:
        run_collection(collect_plan, backends, folder, labels=("sim", "sim"), seed=3, progress=lambda line: None)
    assert caught.value.exit_status == (130 if raised is CollectInterrupted else 2)
    assert robot.stopped
    summary = json.loads((folder / "collect.json").read_text())
    assert summary["status"] in ("interrupted", "robot error") and summary["taken"] == [1, 2]
    assert summary["missing"] == [3, 4] and not (folder / "image-3.png").exists()
    lines: list[str] = []
    resumed_plan = load_collect_plan(plan_path, only=[3, 4])
    resumed = open_backends("sim", "sim", resumed_plan, seed=3)
    result = run_collection(resumed_plan, resumed, folder, labels=("sim", "sim"), seed=3, resume=True,
                            progress=lines.append)
    assert result.already == [1, 2] and len(lines) == 2 and lines[0].startswith("stop 1 of 2 (number 3)")
    assert _files(folder) == _files(collected[0])
    # the robot comes to stop 3 through stop 2, as in the uninterrupted run, and back to the start
    configurations = resumed_plan.configurations
    expected = [resumed_plan.start, configurations[1], configurations[2], configurations[3], resumed_plan.start]
    np.testing.assert_array_equal(np.array(resumed.robot.moves), np.array(expected))


class _Shaking:
    """A stand-in camera around the sim camera whose every second frame at stop ``at`` is shifted by a
    pixel: the arm has not settled."""

    def __init__(self, camera, at: int) -> None:
        self.camera, self.at, self.frames = camera, at, 0

    def grab(self):
        image = self.camera.grab()
        if self.camera.robot.stop_number != self.at:
            return image
        self.frames += 1
        return np.roll(image, self.frames % 2, axis=1)

    def close(self):
        pass


class _Off:
    """A stand-in robot around the sim robot that stops 0.01 rad short on its wrist_3 joint at stop ``at``."""

    def __init__(self, robot, at: int) -> None:
        self.robot, self.at, self.real = robot, at, robot.real

    def __getattr__(self, name):
        return getattr(self.robot, name)

    def configuration(self):
        joints = self.robot.configuration()
        if self.robot.stop_number == self.at:
            joints[5] -= 0.01
        return joints


@pytest.mark.parametrize("wrap, reason", [
    (lambda b: setattr(b, "camera", _Shaking(b.camera, 2)), "the image is not still: the corners moved "),
    (lambda b: setattr(b, "robot", _Off(b.robot, 2)), "wrist_3_joint is 0.01 rad from the commanded value")])
def test_a_stop_not_still_or_not_reached_is_skipped_and_named(plan_path, tmp_path, wrap, reason):
    folder = tmp_path / "d"
    folder.mkdir()
    collect_plan = load_collect_plan(plan_path)
    backends = open_backends("sim", "sim", collect_plan, seed=3)
    wrap(backends)
    lines: list[str] = []
    result = run_collection(collect_plan, backends, folder, labels=("sim", "sim"), seed=3, progress=lines.append)
    assert result.taken == [1, 3, 4] and reason in result.skipped[0].reason and reason in lines[1]
    assert not any((folder / name).exists() for name in stop_names(2))


def test_a_folder_with_a_collection_needs_resume_and_resume_needs_the_same_seed(collected, plan_path, tmp_path, capsys):
    folder = tmp_path / "d"
    shutil.copytree(collected[0], folder)
    before = _files(folder)
    run = ["collect", str(plan_path), "--robot", "sim", "--camera", "sim", "--out", str(folder)]
    assert main([*run, "--seed", "3"]) == 2
    assert "already holds a collection" in capsys.readouterr().err
    assert main([*run, "--seed", "4", "--resume"]) == 2
    assert "--resume with another seed" in capsys.readouterr().err
    assert _files(folder) == before
    assert main([*run, "--seed", "3", "--resume"]) == 0
    assert "4 of 4 stop(s) in" in capsys.readouterr().out and _files(folder) == _files(collected[0])


def _setup_with_limits(tmp_path: Path, limits: str) -> Path:
    """The example setup beside copies of its files, with other cell joint limits."""
    for name in ("cell.urdf", "part.urdf", "part.srdf", "camera.xml", "camera_info.yaml"):
        shutil.copy(EXAMPLE / name, tmp_path / name)
    text = (EXAMPLE / "setup.yaml").read_text()
    start = text.index("  joint_limits:")
    end = text.index("  obstacles:")
    path = tmp_path / "setup.yaml"
    path.write_text(text[:start] + limits + text[end:])
    return path


def test_the_plan_is_checked_against_the_cell_before_the_first_move(plan_path, tmp_path, capsys):
    setup = _setup_with_limits(tmp_path, "  joint_limits:\n    shoulder_pan_joint: [-1.0, 1.0]\n")
    out = tmp_path / "d"
    status = main(["collect", str(plan_path), "--robot", "sim", "--camera", "sim", "--out", str(out),
                   "--setup", str(setup)])
    error = capsys.readouterr().err
    assert status == 2 and f"{plan_path}: stop 1 fails the cell's checks" in error and "shoulder_pan_joint" in error
    assert not out.exists()


@pytest.mark.parametrize("flags, message", [(["--speed", "1.5"], "bad --speed"), (["--speed", "0"], "bad --speed"),
                                            (["--sim-occlude", "x"], "bad --sim-occlude")])
def test_bad_options_exit_2(plan_path, tmp_path, capsys, flags, message):
    status = main(["collect", str(plan_path), "--robot", "sim", "--camera", "sim", "--out", str(tmp_path / "d"),
                   *flags])
    assert status == 2 and message in capsys.readouterr().err


def test_a_real_robot_without_a_terminal_and_without_yes_does_not_move(plan_path, tmp_path, monkeypatch, capsys):
    """Stand-ins of ur_rtde and a grabber folder: with no terminal and no --yes, exit 2 before any moveJ."""
    moves = []
    control = types.ModuleType("rtde_control")
    control.RTDEControlInterface = lambda host: types.SimpleNamespace(
        moveJ=lambda q, v, a: moves.append(q) or True, stopJ=lambda a: None, stopScript=lambda: None)
    receive = types.ModuleType("rtde_receive")
    receive.RTDEReceiveInterface = lambda host: types.SimpleNamespace()
    monkeypatch.setitem(sys.modules, "rtde_control", control)
    monkeypatch.setitem(sys.modules, "rtde_receive", receive)
    monkeypatch.setattr(sys, "stdin", types.SimpleNamespace(isatty=lambda: False))
    grabber = tmp_path / "grabber"
    grabber.mkdir()
    status = main(["collect", str(plan_path), "--robot", "ur:192.0.2.1", "--camera", f"folder:{grabber}",
                   "--out", str(tmp_path / "d")])
    error = capsys.readouterr().err
    assert status == 2 and "no terminal to confirm the robot's first move" in error and "--yes" in error
    assert moves == [] and list((tmp_path / "d").iterdir()) == []  # nothing moved, nothing written


def test_done_when_ten_planned_views_collected_give_a_camera_within_its_ellipsoid(tmp_path, capsys):
    """The issue's Done-when, with its commands: a 10-view plan, camtip collect with seed 5, camtip handeye;
    the camera error xi (truth against estimate) inside the 99.9 % ellipsoid of the reported covariance."""
    plan, folder, out = tmp_path / "P.json", tmp_path / "D", tmp_path / "he.json"
    assert main(["plan", "--setup", str(EXAMPLE / "setup.yaml"), "--board-views", "10", *BOARD_FLAGS,
                 "--json", str(plan)]) == 0
    assert main(["collect", str(plan), "--robot", "sim", "--camera", "sim", "--out", str(folder), "--seed", "5"]) == 0
    printed = capsys.readouterr().out
    assert "10 of 10 stop(s)" in printed and all(f"(number {n}): taken" in printed for n in range(1, 11))
    assert main(["handeye", str(folder), *BOARD_FLAGS, "--setup", str(folder / "setup.yaml"), "--json", str(out)]) == 0
    camera = json.loads(out.read_text())["camera_in_end_effector"]
    truth = json.loads((folder / "truth.json").read_text())["camera_in_end_effector"]
    estimate, true = (se3.pose_from_translation_quaternion(np.array(p["translation"]), np.array(p["quaternion_xyzw"]))
                      for p in (camera, truth))
    xi = se3.log_se3(se3.inverse(estimate) @ true)
    assert xi @ np.linalg.solve(np.array(camera["covariance"]), xi) < CHI2_6_999


def test_calibrate_runs_the_handeye_line_on_the_folder(plan_path, tmp_path, capsys):
    folder = tmp_path / "d"
    assert main(["collect", str(plan_path), "--robot", "sim", "--camera", "sim", "--out", str(folder), "--seed", "3",
                 "--calibrate"]) == 0
    printed = capsys.readouterr().out
    assert f"\n$ camtip handeye {folder} --board chessboard" in printed
    assert "Camera pose in the end-effector frame" in printed.split("$ camtip handeye")[1]


def test_the_simulated_arm_with_kinematic_errors_moves_the_true_end_effector_by_the_arms_error(plan_path, tmp_path):
    """--sim-kinematic-errors: at every stop, the true end effector is FK(q) D(q) exp(d), D(q) the error of
    camtip.arm's perturbed UR10e against its nominal chain (1e-12), the same robot noise d as without; the
    recorded poses do not change, and truth.json holds the errors."""
    from camtip import arm
    from camtip.collect.robot_sim import SimRobot, draw_arm_errors

    collect_plan = load_collect_plan(plan_path)
    plan = collect_plan.plan
    nominal, errors = draw_arm_errors(collect_plan.joint_names, 3)
    with_errors = SimRobot(collect_plan.chain, plan.robot_pose_noise, 3, (nominal, errors))
    without = SimRobot(collect_plan.chain, plan.robot_pose_noise, 3)
    sizes = []
    for number, q in zip(collect_plan.numbers, collect_plan.configurations):
        for robot in (with_errors, without):
            robot.move_to(q, 1.0, stop=number)
        fk = collect_plan.chain.forward(q)
        measured = se3.inverse(fk) @ with_errors.true_end_effector() @ se3.inverse(without.true_end_effector()) @ fk
        expected = se3.inverse(nominal.forward(q)) @ arm.perturbed(nominal, errors).forward(q)
        np.testing.assert_allclose(measured, expected, atol=1e-12)
        sizes.append(np.linalg.norm(expected[:3, 3]))
    assert min(sizes) > 1e-4  # errors of 0.5 mm and 2 mrad per joint: millimetres at the end effector
    folder = tmp_path / "d"
    assert main(["collect", str(plan_path), "--robot", "sim", "--camera", "sim", "--out", str(folder), "--seed", "3",
                 "--sim-kinematic-errors"]) == 0
    truth = json.loads((folder / "truth.json").read_text())["kinematic_errors"]
    np.testing.assert_array_equal(truth["zero_offsets_rad"], errors.zero_offsets)
    np.testing.assert_array_equal(truth["placement_twists"], errors.placement_twists)


def test_a_real_robot_moves_at_a_quarter_speed_and_a_failed_move_stops_it(plan_path, tmp_path, monkeypatch, capsys):
    """Stand-ins of ur_rtde: with --yes the first moveJ goes to the start configuration at 0.25 x the cell's
    joint speed (0.5 rad/s); the controller failing it is a robot error (exit 2), stopJ is sent, and the
    message says how to go on."""
    calls = []

    def move(q, speed, acceleration):
        calls.append(("moveJ", list(q), speed, acceleration))
        raise RuntimeError("RTDE control script is not running")

    control = types.ModuleType("rtde_control")
    control.RTDEControlInterface = lambda host: types.SimpleNamespace(
        moveJ=move, stopJ=lambda a: calls.append(("stopJ",)), stopScript=lambda: calls.append(("stopScript",)))
    receive = types.ModuleType("rtde_receive")
    receive.RTDEReceiveInterface = lambda host: types.SimpleNamespace()
    monkeypatch.setitem(sys.modules, "rtde_control", control)
    monkeypatch.setitem(sys.modules, "rtde_receive", receive)
    grabber = tmp_path / "grabber"
    grabber.mkdir()
    status = main(["collect", str(plan_path), "--robot", "ur:192.0.2.1", "--camera", f"folder:{grabber}",
                   "--out", str(tmp_path / "d"), "--yes"])
    error = capsys.readouterr().err
    start = json.loads(plan_path.read_text())["start_configuration"]
    assert status == 2 and "failed the move" in error and "--resume" in error
    assert calls == [("moveJ", start, 0.125, 0.25), ("stopJ",), ("stopScript",)]
    assert json.loads((tmp_path / "d" / "collect.json").read_text())["status"] == "robot error"
