"""Planned board views against random ones: predicted and Monte Carlo camera accuracy (camtip plan --board-views).

On the example cell (examples/robot/setup.yaml, its ``board_views``: a 9x6 chessboard of
27 mm squares on the table, the D435 colour camera, 640 x 480), with a plan of N views:

- the time of ``camtip plan --board-views N`` (the command, start-up included, and the
  library call);
- per row, ``trials`` seeded rehearsals: ``camtip simulate --plan`` (rendered images, the
  plan's robot noise, the true camera drawn from the prior, the true board within 5 mm and
  10 mrad of its rough pose) followed by ``camtip handeye --board ... --setup DIR/setup.yaml``
  (library calls, the same as the commands), and the camera's rotation and translation
  error against the truth;
- rows: "plan" (the planned stops) and "random" (the stops of the plan JSON's
  ``random_views``: the draw of median predicted rotation uncertainty among the seeded
  draws of random reachable views that see the board).

Columns: the predicted rotation ± (root of the summed variances), the Monte Carlo RMS of
the rotation error (the norm of ``w`` in ``eMc_true = eMc_est exp([v, w])``), their ratio,
the same for the translation (mm), the mean number of images used, the mean NEES of the
6-vector (6 if the reported covariance is honest), the trials in which every image was
used (the errors, ratios and NEES are over those: the prediction is for every view), the
rehearsals that failed (fewer than 3 images with the board: the true camera, drawn from
the prior, put the board out of view), and the seconds the row took.
``--fast`` replaces the images by the pose files' board poses with the corner noise's
covariance (in-process, no rendering: many more trials). ``--corners`` measures, per stop
of both rows, the detector on images rendered at the nominal pose: the closest corners'
spacing, the corners' bias on a noise-free image, their noise (``trials`` noisy images,
the render of ``simulate --plan``), the board pose's rotation error on the noise-free
image and the RMS over the noisy ones against the rotation 1 sigma of the board-pose
covariance the prediction uses.

``--real-like`` plans on a cell like the real UR10e cell of issue 32 (:func:`real_like_cell`:
+-2.5 rad on every joint, the board upright ahead at shoulder height) and compares with
:data:`CAREFUL_VIEWS` views chosen the way a careful person would (:func:`careful_views`)
instead of random ones. Every run prints the largest joint move between consecutive stops.

    PYTHONPATH=src python bench/plan_board_views.py [--views 12] [--trials 30] [--seed 0] [--fast | --corners] [--real-like]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from camtip import se3
from camtip.api import handeye, load_handeye_setup, make_board, plan_board_views, simulate_board_view_plan_to_directory
from camtip.calibration import calibrate
from camtip.errors import InputError
from camtip.io.board_view_files import board_view_plan_to_dict, read_board_view_plan
from camtip.io.handeye_folder import read_handeye_folder
from camtip.model import Measurements
from camtip.vision.pnp import projection_jacobian

ROOT = Path(__file__).resolve().parents[1]
SETUP = ROOT / "examples" / "robot" / "setup.yaml"
BOARD = ("chessboard", "9x6", 0.027)


def cli_seconds(views: int, seed: int) -> float:
    """Wall time of the command ``camtip plan --board-views`` (start-up included)."""
    command = [sys.executable, "-m", "camtip", "plan", "--setup", str(SETUP), "--board-views", str(views),
               "--board", BOARD[0], "--board-size", BOARD[1], "--square", str(BOARD[2]), "--seed", str(seed)]
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, env={"PYTHONPATH": str(ROOT / "src"),
                                                                 "OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"})
    return time.perf_counter() - start


def random_plan(document: dict) -> dict:
    """The plan JSON with the stops of its median random draw."""
    poses = document["random_views"]["end_effector_in_base"]
    files = [{"number": k, "image": f"image-{k}.png", "robot_pose": f"pose_fPe_{k}.yaml"}
             for k in range(1, len(poses) + 1)]
    return {**document, "end_effector_in_base": poses, "files": files}


def error_of(result, truth_eMc: np.ndarray) -> tuple[np.ndarray, float]:
    """``xi`` (6,) of ``eMc_true = eMc_est exp(xi)`` and its NEES under the reported covariance."""
    xi = se3.log_se3(se3.inverse(result.camera.aMb) @ truth_eMc)
    return xi, float(xi @ np.linalg.solve(result.camera.covariance, xi))


def trial_images(plan_path: Path, seed: int, board, scratch: Path):
    folder = scratch / f"run{seed}"
    truth = json.loads(simulate_board_view_plan_to_directory(plan_path, folder, seed=seed).read_text())
    result = handeye(folder, setup_path=folder / "setup.yaml", board=board)
    return result, _pose(truth["camera_in_end_effector"])


def _pose(entry: dict) -> np.ndarray:
    return se3.pose_from_translation_quaternion(np.array(entry["translation"]), np.array(entry["quaternion_xyzw"]))


def trial_fast(plan_path: Path, seed: int, board, scratch: Path):
    """The pose files of the rehearsal (no images), each board pose with the corner-noise covariance."""
    folder = scratch / f"run{seed}"
    truth = json.loads(simulate_board_view_plan_to_directory(plan_path, folder, seed=seed, images=False).read_text())
    plan = read_board_view_plan(plan_path)
    data = read_handeye_folder(folder)
    points = plan.board.object_points()
    covariances = np.array([plan.corner_noise_px**2 * np.linalg.inv(j.T @ j) for j in
                            (projection_jacobian(m, points, plan.intrinsics) for m in data.cMo)])
    measurements = Measurements(None, data.cMo, [(f, k) for f, k in zip(data.camera_files, data.indices)],
                                bMe=data.bMe, cMo_covariance=covariances, numbers=list(data.indices))
    return calibrate(measurements, load_handeye_setup(folder / "setup.yaml")), _pose(truth["camera_in_end_effector"])


def corner_study(plan_path: Path, board, trials: int) -> None:
    """The detector at every stop of a plan JSON, on images rendered at the nominal board pose (module notes)."""
    from camtip.api import RENDER_BLUR_PX, RENDER_GREY_PER_PX
    from camtip.vision.detect import detect_board
    from camtip.vision.pnp import board_pose, project_points
    from camtip.vision.render import render_board

    plan = read_board_view_plan(plan_path)
    points, rng = plan.board.object_points(), np.random.default_rng(0)
    print("| stop | tilt [deg] | spacing [px] | bias [px] | noise [px] | rot, no noise [deg] | rot MC / pred |")
    print("|-----:|-----------:|-------------:|----------:|-----------:|--------------------:|--------------:|")
    for k, cMo in enumerate(se3.inverse(plan.bMe @ plan.eMc) @ plan.bMo):
        jacobian = projection_jacobian(cMo, points, plan.intrinsics)
        predicted = plan.corner_noise_px * np.sqrt(np.trace(np.linalg.inv(jacobian.T @ jacobian)[3:, 3:]))
        truth = project_points(cMo, points, plan.intrinsics)

        def detected(noise):
            image = render_board(board, cMo, plan.intrinsics, blur_sigma_px=RENDER_BLUR_PX, noise_std=noise, rng=rng)
            found = detect_board(image, board)
            rotation = se3.log_se3(se3.inverse(board_pose(found, plan.intrinsics).cMo) @ cMo)[3:]
            return found.image_points - truth, float(np.linalg.norm(rotation))

        bias, rotation0 = detected(0.0)
        noisy = [detected(RENDER_GREY_PER_PX * plan.corner_noise_px) for _ in range(trials)]
        errors = np.array([e for e, _ in noisy])
        spacing = np.linalg.norm(np.diff(truth.reshape(board.rows, board.columns, 2), axis=1), axis=-1).min()
        print(f"| {k + 1:4d} | {np.degrees(np.arccos(abs(cMo[2, 2]))):10.1f} | {spacing:12.1f} | "
              f"{np.sqrt(np.mean(bias**2)):9.3f} | {np.sqrt(np.mean((errors - errors.mean(axis=0))**2)):10.3f} | "
              f"{np.degrees(rotation0):19.4f} | {np.sqrt(np.mean([r**2 for _, r in noisy])) / predicted:13.2f} |")


REAL_LIKE_LIMIT_RAD = 2.5
"""The real UR10e cell's controller limits, on every joint (issue 32)."""
CAREFUL_VIEWS = 23
CAREFUL_MAX_TILT_DEG = 60.0
CAREFUL_DRAWS = 5


def real_like_cell(scratch: Path) -> Path:
    """examples/robot with a ``cell:`` like the real one, written into ``scratch``: +-2.5 rad on every joint, no wall,
    the board upright ahead of the robot at its shoulder height (its centre 1.1 m ahead along the base's -x, the
    side the arm faces with the shoulder pan at 0, 0.18 m above the mounting plate), the start with the pan at 0."""
    import shutil

    folder = scratch / "real-like"
    shutil.copytree(SETUP.parent, folder)
    text = (folder / "setup.yaml").read_text()
    limits = "".join(f"    {joint}: [-{REAL_LIKE_LIMIT_RAD}, {REAL_LIKE_LIMIT_RAD}]\n" for joint in (
        "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"))
    old_limits = text[text.index("  joint_limits:"):text.index("  obstacles:")]
    text = text.replace(old_limits, "  joint_limits:\n" + limits)
    text = text.replace("    - {name: wall, centre_m: [-0.6, 0.0, 1.0], size_m: [0.1, 2.0, 2.0]}\n", "    []\n")
    # the board's x along +y of the base, its y down, its z (into the board) along -x: its face towards the robot
    text = text.replace("    translation_m: [0.6, 0.1, 0.81]          # on the table, 1 cm above the robot's mounting plate (z 0.8)\n"
                        "    quaternion_xyzw: [1.0, 0.0, 0.0, 0.0]    # face up: its z points down into the table\n",
                        "    translation_m: [-1.1, -0.108, 1.0475]\n    quaternion_xyzw: [-0.5, -0.5, 0.5, 0.5]\n")
    text = text.replace("  start_configuration: [3.14159, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]\n  image_margin_px",
                        "  start_configuration: [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]\n  image_margin_px")
    (folder / "setup.yaml").write_text(text)
    return folder / "setup.yaml"


def careful_views(plan, seed: int):
    """:data:`CAREFUL_VIEWS` views chosen the way a careful person would: the planner's random comparison with the
    direction uniform over the cap of :data:`CAREFUL_MAX_TILT_DEG` around the board's normal (median tilt 41
    deg, as the real cell's authors' 42), the roll uniform over a full turn, the distance uniform in the range,
    each seeing the whole board with the margin and reached feasibly from the start; the draw of median
    predicted camera-rotation uncertainty among :data:`CAREFUL_DRAWS`."""
    from dataclasses import replace

    from camtip.planning.board_views import _random_comparison
    from camtip.robot.cell import load_cell, with_joint_limits
    from camtip.robot.inverse_kinematics import load_chain

    setup = plan.setup
    chain = with_joint_limits(load_chain(setup.robot.spec.urdf, setup.robot.spec.end_effector_frame), setup)
    cell = load_cell(setup, chain, setup.robot.spec.urdf, setup.board_views.bMo)
    geometry = replace(plan.geometry, max_tilt_rad=float(np.radians(CAREFUL_MAX_TILT_DEG)), max_roll_rad=float(np.pi))
    return _random_comparison(geometry, chain, CAREFUL_VIEWS, seed, plan.start,
                              lambda q: cell.check(q, view=False).reason, CAREFUL_DRAWS)


def plan_with_poses(document: dict, bMe: np.ndarray) -> dict:
    """The plan JSON with other stops ``bMe`` (N, 4, 4)."""
    from camtip.io.board_view_files import _pose

    return random_plan({**document, "random_views": {"end_effector_in_base": [_pose(m) for m in bMe]}})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--views", type=int, default=12)
    parser.add_argument("--trials", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--fast", action="store_true", help="pose files instead of rendered images")
    parser.add_argument("--corners", action="store_true", help="the detector at every stop (module notes)")
    parser.add_argument("--real-like", action="store_true", help="the cell like the real one, and a careful "
                                                                  "person's 23 views instead of random ones")
    args = parser.parse_args()
    board = make_board(*BOARD)
    setup_path = real_like_cell(Path(tempfile.mkdtemp())) if args.real_like else SETUP
    start = time.perf_counter()
    plan = plan_board_views(setup_path, args.views, board, seed=args.seed)
    library = time.perf_counter() - start
    steps = np.abs(np.diff(np.vstack([plan.start, plan.configurations]), axis=0)).max()
    print(f"largest joint move between consecutive stops (the start first): {steps:.2f} rad")
    if args.real_like:
        careful = careful_views(plan, args.seed + 1)
        print(f"{plan.candidates} candidates; planned {args.views}: predicted rotation "
              f"{np.degrees(plan.predicted.rotation_total_rad):.4f} deg; careful {CAREFUL_VIEWS}: "
              f"{np.degrees(careful.predicted.rotation_total_rad):.4f} deg ({careful.description})")
        document = board_view_plan_to_dict(plan, "")
        rows = (("plan", document, plan.predicted), ("careful", plan_with_poses(document, careful.bMe),
                                                      careful.predicted))
        run_rows(rows, board, args)
        return
    print(f"camtip plan --board-views {args.views} on {SETUP.relative_to(ROOT)}: {cli_seconds(args.views, args.seed):.1f} s "
          f"(the command), {library:.1f} s (the library call); {plan.candidates} candidates; predicted rotation "
          f"{np.degrees(plan.predicted.rotation_total_rad):.4f} deg, random {np.degrees(plan.random.predicted.rotation_total_rad):.4f} deg "
          f"(x {plan.improvement:.2f})")
    document = board_view_plan_to_dict(plan, "")
    if args.corners:
        with tempfile.TemporaryDirectory() as scratch:
            for name, doc in (("plan", document), ("random", random_plan(document))):
                print(f"{name}: the detector at each stop, {args.trials} noisy images each")
                (Path(scratch) / "plan.json").write_text(json.dumps(doc))
                corner_study(Path(scratch) / "plan.json", board, args.trials)
        return
    run_rows((("plan", document, plan.predicted), ("random", random_plan(document), plan.random.predicted)), board,
             args)


def run_rows(rows, board, args) -> None:
    """The table of the module docstring, one row per ``(name, plan JSON document, prediction)``."""
    trial = trial_fast if args.fast else trial_images
    print(f"{args.trials} trials per row ({'pose files, corner-noise covariance' if args.fast else 'rendered images'}), "
          f"seed {args.seed}")
    print("| views  | rot pred [deg] | rot MC [deg] | MC/pred | tr pred [mm] | tr MC [mm] | MC/pred | images | NEES | "
          "all | failed | s |")
    print("|--------|---------------:|-------------:|--------:|-------------:|-----------:|--------:|-------:|-----:|"
          "----:|-------:|--:|")
    with tempfile.TemporaryDirectory() as scratch:
        for name, doc, predicted in rows:
            plan_path = Path(scratch) / f"{name}.json"
            plan_path.write_text(json.dumps(doc))
            start = time.perf_counter()
            errors, nees, used, failed = [], [], [], 0
            for k in range(args.trials):
                try:
                    result, truth = trial(plan_path, args.seed * 1000 + k, board, Path(scratch))
                except InputError:  # fewer than 3 images with the board: the rehearsal fails
                    failed += 1
                    continue
                used.append(len(result.measurements))
                if used[-1] == len(doc["end_effector_in_base"]):  # the prediction is for every view used
                    xi, value = error_of(result, truth)
                    errors.append(xi)
                    nees.append(value)
            errors = np.array(errors)
            rot = float(np.sqrt(np.mean(np.sum(errors[:, 3:] ** 2, axis=1))))
            tr = float(np.sqrt(np.mean(np.sum(errors[:, :3] ** 2, axis=1))))
            print(f"| {name:6s} | {np.degrees(predicted.rotation_total_rad):14.4f} | {np.degrees(rot):12.4f} | "
                  f"{rot / predicted.rotation_total_rad:7.2f} | {1e3 * predicted.translation_total_m:12.3f} | "
                  f"{1e3 * tr:10.3f} | {tr / predicted.translation_total_m:7.2f} | {np.mean(used):6.1f} | "
                  f"{np.mean(nees):4.1f} | {len(errors):4d} | {failed:6d} | {time.perf_counter() - start:3.0f} |")


if __name__ == "__main__":
    main()
