"""camtip plan --board-views: the setup section, the view design, the planner's stops, the plan JSON and its
rehearsal (camtip simulate --plan, then camtip handeye --board). The Monte Carlo at 12 views is bench/plan_board_views.py."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from camtip import se3
from camtip.api import load_setup, make_board, plan_board_views
from camtip.calibration import calibrate
from camtip.cli import main
from camtip.errors import SetupError
from camtip.planning import views as view_design
from camtip.io.board_view_files import read_board_view_plan
from camtip.io.camera_model import read_intrinsics
from camtip.io.setup_yaml import read_setup
from camtip.model import Measurements, Setup
from camtip.planning import board_views
from camtip.simulate import simulate_board_views
from camtip.vision.boards import BoardSpec

pytestmark = pytest.mark.end_to_end

pytest.importorskip("pinocchio")

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "robot"
BOARD_FLAGS = ["--board", "chessboard", "--board-size", "9x6", "--square", "0.027"]
VIEWS = 6


@pytest.fixture(scope="module")
def board():
    return make_board("chessboard", "9x6", 0.027)


@pytest.fixture(scope="module")
def plan(board, tmp_path_factory):
    """A 6-view plan of the example cell, with its JSON."""
    folder = tmp_path_factory.mktemp("plan")
    result = plan_board_views(EXAMPLE / "setup.yaml", VIEWS, board, json_path=folder / "plan.json",
                              out_path=folder / "configurations.csv", seed=0)
    result.json_path = folder / "plan.json"
    return result


def _setup_with(tmp_path: Path, section: str) -> Path:
    """The example setup with its board_views section replaced by ``section`` (YAML text), beside the URDF."""
    for name in ("cell.urdf", "part.urdf", "part.srdf", "camera.xml"):
        shutil.copy(EXAMPLE / name, tmp_path / name)
    text = (EXAMPLE / "setup.yaml").read_text()
    text = text[:text.index("board_views:")] + section
    (tmp_path / "setup.yaml").write_text(text)
    return tmp_path / "setup.yaml"


# ------------------------------------------------------------------ the setup section

@pytest.mark.unit
def test_the_example_section_is_read_with_its_defaults():
    views = read_setup(EXAMPLE / "setup.yaml").board_views
    assert views.optical_frame == "camera_color_optical_frame" and views.image_margin_px == 70
    assert np.allclose(views.distances_m, [0.4, 0.55, 0.7]) and Path(views.camera_intrinsics).is_file()
    assert views.max_tilt_rad is None and views.max_roll_rad is None and views.corner_noise_px == 0.25


@pytest.mark.parametrize("section, words", [
    ("board_views:\n  camera_intrinsics: camera.xml\n", "missing key 'board_views.board_in_base'"),
    ("board_views:\n  board_in_base: {translation_m: [0.6, 0.1, 0.81], rpy: [3.14159, 0, 0]}\n"
     "  camera_intrinsics: camera.xml\n  distance_range_m: [0.7, 0.4]\n", "not [near, far]"),
    ("board_views:\n  board_in_base: {translation_m: [0.6, 0.1, 0.81], rpy: [3.14159, 0, 0]}\n"
     "  camera_intrinsics: camera.xml\n  max_tilt_degs: 30\n", "did you mean 'max_tilt_deg'"),
])
@pytest.mark.unit
def test_a_bad_section_names_the_line_and_the_key(tmp_path, section, words):
    path = _setup_with(tmp_path, section)
    with pytest.raises(SetupError) as caught:
        read_setup(path)
    assert words in str(caught.value) and caught.value.line is not None


@pytest.mark.unit
def test_an_unknown_optical_frame_is_refused_with_the_close_names(tmp_path, board):
    path = _setup_with(tmp_path, "board_views:\n  board_in_base: {translation_m: [0.6, 0.1, 0.81], "
                                 "rpy: [3.14159, 0, 0]}\n  camera_intrinsics: camera.xml\n"
                                 "  optical_frame: camera_colour_optical_frame\n")
    with pytest.raises(SetupError, match="camera_color_optical_frame"):
        board_views.optical_frame_in_end_effector(load_setup(path))


# ------------------------------------------------------------------ the design (pure math)

@pytest.mark.unit
def test_the_design_has_no_repeats_and_beats_its_greedy_start_and_random_subsets():
    rng = np.random.default_rng(5)
    factors = rng.normal(size=(40, 6, 12))
    infos = np.einsum("kji,kjl->kil", factors, factors)  # rank-6 views, like one board pose each
    prior = np.eye(6)
    choice = view_design.choose_views(infos, 8, prior, seed=0)
    assert len(set(choice.tolist())) == 8
    cost = lambda c: float(view_design.d_cost(view_design._base(prior, False) + infos[c].sum(axis=0)))  # noqa: E731
    from camtip.planning.exchange import greedy

    start = greedy(infos, 8, view_design._base(prior, True), view_design.d_cost, distinct=True)
    assert cost(choice) <= cost(start) + 1e-9
    assert all(cost(choice) < cost(rng.choice(40, 8, replace=False)) for _ in range(20))


# ------------------------------------------------------------------ the planner

def test_every_stop_sees_the_whole_board_within_the_limits(plan, board):
    geometry = plan.geometry
    chain = board_views.load_chain(plan.setup.robot.spec.urdf, plan.setup.robot.spec.end_effector_frame)
    for stop, q, bMe in zip(plan.stops, plan.configurations, plan.bMe):
        assert chain.within_limits(q) and np.allclose(chain.forward(q), bMe)
        view = geometry.view(geometry.board_in_camera(bMe))
        assert view.sees_all, view.reason
        assert min(view.pixel_box[:2]) >= geometry.margin_px - 0.5
    assert len({(s.distance_m, s.tilt_rad, s.azimuth_rad, s.roll_rad) for s in plan.stops}) == VIEWS
    assert [s.number for s in plan.stops] == list(range(1, VIEWS + 1))


def test_candidates_that_would_cut_the_board_are_dropped(plan):
    """Near the board with a wide margin, part of the grid cuts it: only the viewpoints that see it all remain."""
    geometry = replace(plan.geometry, distances_m=np.array([0.3, 0.4]), margin_px=60.0)
    candidates = board_views.candidate_viewpoints(geometry)
    grid = 2 * (1 + board_views.TILT_STEPS * board_views.AZIMUTHS) * len(board_views.candidate_rolls(geometry.max_roll_rad))
    assert 0 < len(candidates) < grid
    assert all(geometry.view(se3.inverse(m)).sees_all for m in candidates.oMc)


def test_a_margin_smaller_than_the_mounting_tolerance_is_warned_about(plan):
    """fx 606.6 px x hypot(0.035 rad, 0.01 m / 0.4 m) = 26.1 px per sigma: 70 px covers 2.5 sigma, 50 px does not."""
    assert not board_views._margin_warnings(plan.geometry)
    (warning,) = board_views._margin_warnings(replace(plan.geometry, margin_px=50.0))
    assert "raise it to 66 px" in warning and "26 px of image shift per sigma at 0.4 m" in warning


def test_a_corner_in_the_detectors_window_from_the_border_is_not_a_view(plan, board):
    """The margin is counted beyond the sub-pixel window: a board OpenCV misses (corners 4 px from the top,
    a 9 px window) is no view at margin 0, one whose corners clear the window is."""
    pytest.importorskip("cv2")
    from camtip.vision.detect import detect_board
    from camtip.vision.pnp import project_points
    from camtip.vision.render import look_at, render_board

    geometry = replace(plan.geometry, margin_px=0.0)
    centre = geometry.centre_o
    cMo = look_at(centre, centre + 0.45 * np.array([0.0, np.sin(0.6), -np.cos(0.6)]))
    found = {}
    for top in (4.0, 20.0):  # turn the camera about its x axis until the corners' top is there
        angle = [a for a in np.linspace(0, 0.4, 2001) if project_points(
            se3.make_pose(se3.exp_so3(np.array([a, 0.0, 0.0])), np.zeros(3)) @ cMo, board.object_points(),
            geometry.intrinsics)[:, 1].min() <= top][0]
        m = se3.make_pose(se3.exp_so3(np.array([angle, 0.0, 0.0])), np.zeros(3)) @ cMo
        assert geometry.detector_border_px(m) == 10.0  # 28 px squares: a half-window of 9 px, and 1
        image = render_board(board, m, geometry.intrinsics, blur_sigma_px=1.0, noise_std=8.0,
                             rng=np.random.default_rng(0))
        found[top] = (detect_board(image, board).found, geometry.view(m).sees_all)
    assert found == {4.0: (False, False), 20.0: (True, True)}


def test_the_plan_is_more_precise_than_random_views(plan):
    assert plan.random is not None and plan.random.draws >= 10
    assert plan.improvement > 1.4, plan.improvement
    assert plan.predicted.rotation_total_rad < np.min(plan.random.rotation_totals_rad)


def test_a_refused_configuration_is_replaced(board):
    """The call point: a feasible() that refuses wrist 3 beyond +-0.3 rad gives stops that keep within it."""
    calls = []

    def feasible(q):
        calls.append(q)
        return None if abs(q[5]) <= 0.3 else "wrist_3_joint beyond the cell's +-0.3 rad"

    result = plan_board_views(EXAMPLE / "setup.yaml", 4, board, seed=0, feasible=feasible, random_draws=0)
    assert calls and np.all(np.abs(result.configurations[:, 5]) <= 0.3)
    assert any("cell's +-0.3 rad" in r for r in result.refused)


def test_the_plan_json_has_the_contract_keys_and_reads_back(plan):
    document = json.loads(plan.json_path.read_text())
    assert document["kind"] == "board_views" and len(document["configurations"]) == VIEWS
    assert document["joint_names"] == plan.joint_names
    assert set(document["predicted_std"]) >= {"camera_rotation_rad", "camera_translation_m"}
    assert [f["image"] for f in document["files"]] == [f"image-{k}.png" for k in range(1, VIEWS + 1)]
    back = read_board_view_plan(plan.json_path)
    assert np.allclose(back.bMe, plan.bMe, atol=1e-12) and np.allclose(back.eMc, plan.geometry.eMc, atol=1e-12)
    header = (plan.json_path.parent / "configurations.csv").read_text().splitlines()
    assert header[-VIEWS - 1] == ",".join(plan.joint_names)


# ------------------------------------------------------------------ the prediction against the estimator

@pytest.mark.statistical
def test_the_predicted_rotation_matches_a_seeded_monte_carlo(plan):
    """15 seeded hand-eye calibrations at the plan's stops (board poses with the corner-noise covariance, the
    robot noise and prior the prediction assumes): the RMS rotation error within 35 % of the prediction."""
    geometry, setup = plan.geometry, plan.setup
    covariances = geometry.board_covariances(geometry.board_in_camera(plan.bMe))
    prior_std = np.array([setup.prior_std_translation_m] * 3 + [setup.prior_std_rotation_rad] * 3)
    handeye_setup = Setup(np.full(3, np.nan), np.full(3, np.nan), geometry.eMc, setup.prior_std_translation_m,
                          setup.prior_std_rotation_rad, robot_pose_noise=geometry.robot_noise,
                          robot_pose_noise_given=True)
    rng, errors = np.random.default_rng(11), []
    for _ in range(15):
        sim = simulate_board_views(plan.bMe, geometry.eMc, geometry.bMo, prior_std, geometry.robot_noise, rng,
                                   covariances)
        measurements = Measurements(None, sim.cMo, [("sim", k) for k in range(VIEWS)], bMe=sim.bMe,
                                    cMo_covariance=covariances, numbers=list(range(VIEWS)))
        result = calibrate(measurements, handeye_setup)
        errors.append(se3.log_so3(result.camera.aMb[:3, :3].T @ sim.eMc_true[:3, :3]))
    ratio = np.sqrt(np.mean(np.sum(np.square(errors), axis=1))) / plan.predicted.rotation_total_rad
    assert 0.65 < ratio < 1.35, ratio


# ------------------------------------------------------------------ the rehearsal, end to end

def test_simulate_plan_writes_a_folder_handeye_reads(plan, tmp_path, capsys):
    pytest.importorskip("cv2")
    folder = tmp_path / "run"
    assert main(["simulate", "--plan", str(plan.json_path), "--out", str(folder), "--seed", "2"]) == 0
    names = {p.name for p in folder.iterdir()}
    assert {f"image-{k}.png" for k in range(1, VIEWS + 1)} | {"camera.xml", "setup.yaml", "truth.json"} <= names
    out = tmp_path / "result.json"
    assert main(["handeye", str(folder), *BOARD_FLAGS, "--setup", str(folder / "setup.yaml"),
                 "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    truth = json.loads((folder / "truth.json").read_text())["camera_in_end_effector"]
    assert all(image["used"] for image in result["images"]) and len(result["images"]) == VIEWS
    error = np.linalg.norm(np.array(result["camera_in_end_effector"]["translation"]) - truth["translation"])
    assert error < 5 * 1e-3 * np.linalg.norm(plan.predicted.translation_std_m) + 1e-3


@pytest.mark.unit
def test_simulate_plan_refuses_a_plan_of_another_kind(tmp_path, capsys):
    path = tmp_path / "plan.json"
    path.write_text(json.dumps({"kind": "something_else", "configurations": []}))
    assert main(["simulate", "--plan", str(path), "--out", str(tmp_path / "run")]) == 2
    assert "does not simulate this plan" in capsys.readouterr().err


@pytest.mark.unit
def test_plan_board_views_needs_the_board(capsys):
    assert main(["plan", "--setup", str(EXAMPLE / "setup.yaml"), "--board-views", "6"]) == 2
    assert "--board-views needs the board" in capsys.readouterr().err


@pytest.mark.unit
def test_intrinsics_are_read_relative_to_the_setup():
    setup = load_setup(EXAMPLE / "setup.yaml")
    intrinsics = read_intrinsics(setup.board_views.camera_intrinsics)
    assert (intrinsics.width, intrinsics.height) == (640, 480)


def test_the_cell_limits_hold_and_the_motion_files_carry_every_stop(board, tmp_path, capsys):
    """The setup's cell.joint_limits replace the URDF's in the default check; the motion runs through every stop."""
    for name in ("cell.urdf", "part.urdf", "part.srdf", "camera.xml", "camera_info.yaml"):
        shutil.copy(EXAMPLE / name, tmp_path / name)
    text = (EXAMPLE / "setup.yaml").read_text()
    assert "wrist_3_joint: [-2.5, 2.5]" in text
    (tmp_path / "setup.yaml").write_text(text.replace("wrist_3_joint: [-2.5, 2.5]", "wrist_3_joint: [-1.0, 1.0]"))
    paths = {name: tmp_path / name for name in ("plan.json", "plan.script", "trajectory.yaml")}
    assert main(["plan", "--setup", str(tmp_path / "setup.yaml"), "--board-views", "4", *BOARD_FLAGS,
                 "--json", str(paths["plan.json"]), "--urscript", str(paths["plan.script"]),
                 "--trajectory", str(paths["trajectory.yaml"])]) == 0
    plan = json.loads(paths["plan.json"].read_text())
    stops = np.array(plan["configurations"])
    assert np.all(np.abs(stops[:, plan["joint_names"].index("wrist_3_joint")]) <= 1.0 + 1e-9)
    import yaml

    trajectory = yaml.safe_load(paths["trajectory.yaml"].read_text())
    assert trajectory["joint_names"] == plan["joint_names"]
    positions = np.array([p["positions"] for p in trajectory["points"]])
    assert all(np.min(np.abs(positions - stop).max(axis=1)) < 1e-9 for stop in stops)
    np.testing.assert_allclose(positions[0], positions[-1])  # from the start and back
    script = paths["plan.script"].read_text()
    assert script.count("popup(") == script.count("save the image") == len(stops) and "tooltip" not in script
    popups = [line for line in script.splitlines() if "popup(" in line]
    for popup, files in zip(popups, plan["files"], strict=True):  # the names of the stop's files, N substituted
        assert f"({files['image']})" in popup and f"({files['robot_pose']})" in popup, popup


@pytest.mark.unit
def test_the_camera_of_the_board_views_defaults_to_the_cells(tmp_path):
    """Without board_views.camera_intrinsics and optical_frame, the cell section's are taken; with neither, exit 2."""
    for name in ("cell.urdf", "part.urdf", "part.srdf", "camera.xml", "camera_info.yaml"):
        shutil.copy(EXAMPLE / name, tmp_path / name)
    text = "".join(line for line in (EXAMPLE / "setup.yaml").read_text().splitlines(True)
                   if not line.startswith("  camera_intrinsics: camera.xml") and "# the frame of the images" not in line)
    (tmp_path / "setup.yaml").write_text(text)
    views = read_setup(tmp_path / "setup.yaml").board_views
    assert Path(views.camera_intrinsics) == tmp_path / "camera_info.yaml"
    assert views.optical_frame == "camera_color_optical_frame"
    (tmp_path / "setup.yaml").write_text(text.replace("  camera_intrinsics: camera_info.yaml", ""))
    with pytest.raises(SetupError, match="board_views has no camera_intrinsics"):
        read_setup(tmp_path / "setup.yaml")


def test_no_joint_moves_more_than_the_cells_bound_between_consecutive_views(plan):
    # the example's 6-view plan moved the elbow 4.07 rad between two views before the views kept one branch
    bound = plan.setup.cell.max_joint_step_rad
    steps = np.abs(np.diff(np.vstack([plan.start, plan.configurations]), axis=0))
    assert steps.max() <= bound + 1e-9
    assert [s.largest_joint_move_rad for s in plan.stops] == pytest.approx(steps.max(axis=1).tolist())
    assert not [w for w in plan.warnings if "above cell.max_joint_step_rad" in w]


def test_a_view_a_joint_step_away_is_refused_naming_the_joint(plan):
    from camtip.planning.board_views import _reach_on_branch
    from camtip.robot.inverse_kinematics import load_chain

    spec = plan.setup.robot.spec
    chain = load_chain(spec.urdf, spec.end_effector_frame)
    previous = plan.configurations[0]
    far = previous + np.where(np.array(chain.joint_names) == "elbow_joint", -2.0 * np.sign(previous[2]), 0.0)
    target = chain.forward(far)
    rng = np.random.default_rng(0)
    solution, reason = _reach_on_branch(chain, target, previous, None, rng, lambda q: None, bound=1.5)
    assert reason is not None and reason.startswith("joint step: ") and "cell.max_joint_step_rad 1.5" in reason
    assert reason.split()[2] in chain.joint_names
    solution, reason = _reach_on_branch(chain, target, previous, None, rng, lambda q: None, bound=4.0)
    assert reason is None and np.allclose(chain.forward(solution.joints), target, atol=1e-6)


@pytest.mark.unit
@pytest.mark.parametrize("board, roll_deg, tilt_deg", [
    (BoardSpec.chessboard(9, 6, 0.027), 180, 35),     # odd x even: the origin is unambiguous
    (BoardSpec.chessboard(8, 6, 0.027), 90, 35),      # even x even: a half turn looks the same
    (BoardSpec.circles(4, 11, 0.02, asymmetric=True), 180, 20),
    (BoardSpec.circles(4, 11, 0.02), 90, 20),
    (BoardSpec.aprilgrid(6, 6, 0.03, 0.3), 90, 35),  # not measured whole at the cell's noise: as before
])
def test_the_default_roll_and_tilt_follow_the_target(board, roll_deg, tilt_deg):
    assert np.degrees(board_views.default_max_roll_rad(board)) == pytest.approx(roll_deg)
    assert np.degrees(board_views.default_max_tilt_rad(board)) == pytest.approx(tilt_deg)


@pytest.mark.unit
def test_the_candidate_rolls_are_at_most_45_degrees_apart_and_a_full_turn_counts_pi_once():
    np.testing.assert_allclose(np.degrees(board_views.candidate_rolls(np.pi / 2)), [-90, -45, 0, 45, 90])
    np.testing.assert_allclose(np.degrees(board_views.candidate_rolls(np.pi)), np.arange(-180, 180, 45))
    np.testing.assert_allclose(board_views.candidate_rolls(0.0), [0.0])


def test_more_views_than_the_branch_allows_is_a_setup_error_not_a_crash(board, tmp_path):
    # untilted, at most 3 distances x 8 rolls = 24 candidates; asking for more was a ValueError (exit 1) before
    text = (EXAMPLE / "setup.yaml").read_text().replace("  distance_range_m: [0.4, 0.7]",
                                                         "  distance_range_m: [0.4, 0.7]\n  max_tilt_deg: 0")
    shutil.copytree(EXAMPLE, tmp_path / "cell")
    (tmp_path / "cell" / "setup.yaml").write_text(text)
    with pytest.raises(SetupError, match="fewer than 30 of [0-9]+ viewpoints .* on the start configuration's branch"):
        plan_board_views(tmp_path / "cell" / "setup.yaml", 30, board, seed=0, random_draws=0)
