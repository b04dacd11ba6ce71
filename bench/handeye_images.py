"""A UR10e-like chessboard hand-eye dataset rendered as images, and how well PnP recovers each board pose.

The cell of the public UR10e demo: a 9 x 6 inner-corner chessboard of 27 mm squares on a
table, seen from about 0.5 m by the RealSense D435 colour camera (640 x 480, fx 606.6,
fy 605.5, cx 320.6, cy 243.5, no distortion) on the end effector. The truth: ``eMc`` is
the colour optical frame in the end effector (the cell's nominal ``ref_camera_link``
pose, then the D435 optical frame 11/33/13 mm from it, quaternion (-0.5, 0.5, -0.5, 0.5));
``bMo`` the board on the table. Each of the ``--poses`` viewpoints looks at the board's
centre from up to 30 degrees off its normal, turned about the optical axis by up to
+-60 degrees, so that the rotations between poses are about different axes. Images get
a Gaussian blur (1 px) and noise (8 grey levels), which give corners about 0.06 px
RMS; the robot poses written get the robot noise (right twist, 0.5 mm / 0.5 mrad by
default). With much cleaner images (``--noise 3 --blur 0.8``, 0.02 px) the detector's own
systematic error (up to ~0.05 px on oblique views) shows: the NEES of a few images then
exceeds chi-square's range.

The table: per image, the corner RMS, the pixel noise, and the error of the PnP pose
against the truth (board centre in mm, orientation in degrees, NEES of the 6-vector
with the pooled-noise covariance: chi-square(6), mean 6, if the covariance is honest).

Other targets (``--target``, :data:`TARGETS`): circle grids (symmetric 9 x 6 of 27 mm and
asymmetric 6 x 9 of 18 mm, 54 circles each), a ChArUco board of 10 x 7 squares of 27 mm (54
corners), Kalibr's AprilGrid of 4 x 3 tags of 44 mm (48 corners) and one 100 mm ArUco
marker (4 corners). Every target is seen from the same viewpoints with the same robot
poses and the same image noise (the views are drawn once, about the centre of the
pattern, and each target placed there in its own frame), so that only the target differs.

``--compare``: for each target over ``--seeds`` datasets, the mean board-pose NEES and
the hand-eye result (``camtip.api.handeye`` on the images, no setup): RMS error of ``eMc``
in translation (mm) and rotation (mrad) against the truth, and the mean NEES of ``eMc``
with the covariance it reports; beside each target, the chessboard with as many corners
(9 x 6 or 8 x 6 of 27 mm; none has 4).

Run:    PYTHONPATH=src /work/venv/bin/python bench/handeye_images.py [--poses 20] [--seed 0] [--target circles]
Write:  ... bench/handeye_images.py --write DIR   (image-%d.png, pose_fPe_%d.yaml, camera.xml, truth.json)

Eye-to-hand (``--eye-to-hand --seeds 20``): ``camtip simulate --eye-to-hand --images`` folders (seeds 0,
1, ...), each through ``camtip handeye --board --eye-to-hand``, with the noise estimated and with the
robot's given (its true 0.5 mm / 0.5 mrad): the mean NEES of the camera in the base and the fraction of
seeds whose camera lies within 3 sigma (chi-square(6) below 20.06, its 0.9973 quantile).

Compare: ... bench/handeye_images.py --compare [--seeds 5] [--robot-noise M RAD] [--known-robot-noise] [--only aprilgrid chessboard8x6]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from camtip import se3
from camtip.io.camera_model import CameraIntrinsics, write_visp_camera_xml
from camtip.io.image_folder import read_image_folder
from camtip.io.visp_yaml import write_pose_vector
from camtip.simulate import CELL_CAMERA_RPY, CELL_CAMERA_TRANSLATION, OPTICAL_IN_REFERENCE
from camtip.vision.boards import BoardSpec
from camtip.vision.pnp import project_points
from camtip.vision.render import look_at, render_board

CAMERA = CameraIntrinsics.from_values(606.6, 605.5, 320.6, 243.5, width=640, height=480)
BOARD = BoardSpec.chessboard(9, 6, 0.027)
TARGETS = {
    "chessboard": BOARD,
    "circles": BoardSpec.circles(9, 6, 0.027),
    "acircles": BoardSpec.circles(6, 9, 0.018, asymmetric=True),
    "charuco": BoardSpec.charuco(10, 7, 0.027, 0.02, "DICT_5X5_100"),
    "aprilgrid": BoardSpec.aprilgrid(4, 3, 0.044, 0.3),
    "marker": BoardSpec.marker(0.1, "DICT_5X5_100", 7),
}
"""The targets of ``--target``: each with about the chessboard's size (a 216 x 135 mm corner span)."""

SAME_COUNT = {54: BOARD, 48: BoardSpec.chessboard(8, 6, 0.027)}
"""The chessboard with as many corners as a target (``--compare``)."""


def centred(board: BoardSpec) -> np.ndarray:
    """``qMo``: the board frame ``o`` in a frame ``q`` at the centre of its pattern, ``z`` into the board.

    Every target is placed in the cell through ``q``, so that the same views see each one at
    the same place; boards whose ``z`` points out of their face (Kalibr's, a marker's) are
    turned by half a turn about ``x``.
    """
    low, high = board.extent()
    qMo = se3.make_pose(np.eye(3), -np.r_[(low + high) / 2, 0.0])
    if not board.faces_negative_z:
        qMo = se3.make_pose(se3.exp_so3(np.array([np.pi, 0.0, 0.0])), np.zeros(3)) @ qMo
    return qMo


def truth(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``eMc`` (the colour optical frame) and ``bMq`` (the pattern's centre on the table, ``z`` down into it)."""
    eMc = se3.make_pose(se3.rpy_to_matrix(CELL_CAMERA_RPY), CELL_CAMERA_TRANSLATION) @ OPTICAL_IN_REFERENCE
    yaw = rng.uniform(-np.pi, np.pi)
    bMq = se3.make_pose(se3.exp_so3(np.array([0.0, 0.0, yaw])) @ se3.exp_so3(np.array([np.pi, 0.0, 0.0])),
                        np.array([0.75, rng.uniform(-0.2, 0.2), 0.02]))
    return eMc, bMq


def viewpoints(count: int, rng: np.random.Generator, *, boards=(BOARD,), margin_px: float = 15.0) -> list[np.ndarray]:
    """``count`` poses ``cMq`` that see every feature of each of ``boards`` at least ``margin_px`` inside the image."""
    views = []
    while len(views) < count:
        tilt, azimuth = rng.uniform(0.05, 1.0) * np.radians(30), rng.uniform(-np.pi, np.pi)
        direction = np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.cos(tilt)])
        camera_q = direction * rng.uniform(0.42, 0.58)
        target = np.r_[rng.normal(size=2) * 0.015, 0.0]
        cMq = look_at(target, camera_q, rng.uniform(-1.0, 1.0) * np.radians(60))
        inside = [np.all((corners > margin_px) & (corners < np.array([640, 480]) - margin_px))
                  for corners in (project_points(cMq @ centred(b), b.object_points(), CAMERA) for b in boards)]
        if all(inside):
            views.append(cMq)
    return views


def write_dataset(folder: Path, poses: int, seed: int, *, blur_px: float = 1.0, noise_grey: float = 8.0,
                  robot_noise: tuple[float, float] = (0.0005, 0.0005), without_board=(), board: BoardSpec = BOARD,
                  boards=None) -> dict:
    """Render the dataset of ``board`` into ``folder``; return its truth (also written as truth.json).

    ``boards`` (default ``[board]``): the targets the views must all see whole; the same
    ``seed`` and ``boards`` give every target the same views, robot poses and image noise.
    """
    import cv2

    rng = np.random.default_rng(seed)
    eMc, bMq = truth(rng)
    qMo = centred(board)
    bMo = bMq @ qMo
    folder.mkdir(parents=True, exist_ok=True)
    cMo_true = {}
    for k, cMq in enumerate(viewpoints(poses, rng, boards=boards or [board]), start=1):
        cMo = cMq @ qMo
        noise = np.random.default_rng([seed, k])  # the same image noise for every target
        if k in without_board:
            image = np.full((480, 640), 120, dtype=np.uint8)
        else:
            image = render_board(board, cMo, CAMERA, blur_sigma_px=blur_px, noise_std=noise_grey, rng=noise)
            cMo_true[k] = cMo
        cv2.imwrite(str(folder / f"image-{k}.png"), image)
        bMe_true = bMq @ se3.inverse(cMq) @ se3.inverse(eMc)
        sigma = np.array([robot_noise[0]] * 3 + [robot_noise[1]] * 3)
        write_pose_vector(folder / f"pose_fPe_{k}.yaml", bMe_true @ se3.exp_se3(rng.normal(size=6) * sigma),
                          header="fPe: the end effector in the robot base (rendered by bench/handeye_images.py)")
    write_visp_camera_xml(folder / "camera.xml", CAMERA)
    record = {"eMc": eMc.tolist(), "bMo": bMo.tolist(), "cMo": {str(k): v.tolist() for k, v in cMo_true.items()},
              "eMc_translation": eMc[:3, 3].tolist(), "eMc_rpy": se3.matrix_to_rpy(eMc[:3, :3]).tolist(),
              "board": board.describe(), "seed": seed, "blur_px": blur_px, "noise_grey": noise_grey,
              "robot_noise": list(robot_noise)}
    (folder / "truth.json").write_text(json.dumps(record, indent=2) + "\n")
    return record


def board_nees(data, record: dict) -> list[float]:
    """NEES of each image's board pose against the truth, with the pooled-noise covariance."""
    nees = []
    for view in data.views:
        d = se3.log_se3(se3.inverse(view.cMo) @ np.array(record["cMo"][str(view.index)]))
        nees.append(float(d @ np.linalg.solve(view.covariance, d)))
    return nees


def table(folder: Path, record: dict, board: BoardSpec = BOARD) -> None:
    start = time.perf_counter()
    data = read_image_folder(folder, board)
    elapsed = time.perf_counter() - start
    centre = np.r_[(board.extent()[0] + board.extent()[1]) / 2, 0.0][None]
    print(f"{len(data.views)} of {len(data.records)} images used, pooled corner noise {data.pixel_sigma:.3f} px, "
          f"read + detected + solved in {elapsed:.2f} s")
    print("| image | corners | RMS (px) | own sigma (px) | centre error (mm) | 3-sigma depth (mm) | "
          "rotation error (deg) | NEES |")
    print("|------:|--------:|---------:|---------------:|------------------:|-------------------:|"
          "---------------------:|-----:|")
    nees = board_nees(data, record)
    for view, value in zip(data.views, nees):
        cMo = np.array(record["cMo"][str(view.index)])
        error = se3.transform_points(view.cMo, centre)[0] - se3.transform_points(cMo, centre)[0]
        lever = view.cMo[:3, :3] @ np.hstack([np.eye(3), -se3.skew(centre[0])])
        depth_std = np.sqrt((lever @ view.covariance @ lever.T)[2, 2])
        angle = np.degrees(se3.rotation_angle(view.cMo[:3, :3].T @ cMo[:3, :3]))
        print(f"| {view.index:5d} | {len(view.ids):7d} | {view.reprojection_rms_px:8.3f} | {view.own_sigma:14.3f} | "
              f"{1e3 * np.linalg.norm(error):17.3f} | {3e3 * depth_std:18.3f} | {angle:20.4f} | {value:4.1f} |")
    for record_ in data.records:
        if not record_.used:
            print(f"| {record_.index:5d} | skipped: {record_.reason}")
    if nees:
        print(f"mean NEES {np.mean(nees):.2f} over {len(nees)} images (chi-square(6): 6, "
              f"+-{2 * np.sqrt(12 / len(nees)):.2f} at 2 sigma)")


def eye_to_hand_rows(seeds: int, poses: int) -> None:
    """The eye-to-hand row: rendered folders through ``api.handeye(board=..., configuration="eye_to_hand")``."""
    from camtip import api

    flags = api.simulated_board_flags()
    board = api.make_board("chessboard", flags[3], float(flags[5]))
    print("| poses | noise | mean NEES (6) | within 3 sigma | seeds | s per seed |\n|---:|---|---:|---:|---:|---:|")
    for given in (False, True):
        nees, start = [], time.perf_counter()
        for seed in range(seeds):
            with tempfile.TemporaryDirectory() as scratch:
                folder = Path(scratch)
                truth = json.loads(api.simulate_eye_to_hand_to_directory(folder / "sim", seed=seed, poses=poses,
                                                                         images=True).read_text())
                setup = None
                if given:
                    setup = folder / "setup.yaml"
                    setup.write_text("robot_pose_noise:\n  translation_m: 0.0005\n  rotation_rad: 0.0005\n")
                result = api.handeye(folder / "sim", board=board, configuration="eye_to_hand", setup_path=setup)
            true = se3.pose_from_translation_quaternion(np.array(truth["camera_in_base"]["translation"]),
                                                        np.array(truth["camera_in_base"]["quaternion_xyzw"]))
            xi = se3.log_se3(se3.inverse(result.camera.aMb) @ true)
            nees.append(float(xi @ np.linalg.solve(result.camera.covariance, xi)))
        within = np.mean(np.array(nees) < 20.06)
        print(f"| {poses} | {'robot given' if given else 'estimated'} | {np.mean(nees):.2f} | {within:.0%} | {seeds} | "
              f"{(time.perf_counter() - start) / seeds:.2f} |")


def handeye_errors(folder: Path, record: dict, board: BoardSpec, *, known_noise: bool = False
                   ) -> tuple[np.ndarray, float, np.ndarray]:
    """The hand-eye ``eMc`` error twist (6,) against the truth, its NEES and the reported covariance (6, 6).

    ``known_noise``: a setup gives the simulated robot noise (``robot_pose_noise``); else
    every noise is estimated from the data (what a user without a setup gets).
    """
    from camtip.api import handeye

    setup = None
    if known_noise:
        setup = folder / "setup.yaml"
        translation, rotation = record["robot_noise"]
        setup.write_text(f"robot_pose_noise:\n  translation_m: {translation}\n  rotation_rad: {rotation}\n")
    result = handeye(folder, board=board, setup_path=setup)
    xi = se3.log_se3(se3.inverse(result.camera.aMb) @ np.array(record["eMc"]))
    return xi, float(xi @ np.linalg.solve(result.camera.covariance, xi)), result.camera.covariance


def view_figures(data, board: BoardSpec) -> np.ndarray:
    """Per view (V, 4): the features' RMS distance from their centroid (px), the board pose's standard
    deviation along the optical axis at the pattern's centre (mm) and of its tilt (mrad, the largest
    across the axis), and the pixel noise (px)."""
    centre = np.r_[(board.extent()[0] + board.extent()[1]) / 2, 0.0]
    figures = []
    for view in data.views:
        spread = np.sqrt(np.mean(np.sum((view.image_points - view.image_points.mean(axis=0))**2, axis=1)))
        lever = view.cMo[:3, :3] @ np.hstack([np.eye(3), -se3.skew(centre)])
        depth = np.sqrt((lever @ view.covariance @ lever.T)[2, 2])
        turn = view.cMo[:3, :3] @ view.covariance[3:, 3:] @ view.cMo[:3, :3].T
        figures.append([spread, 1e3 * depth, 1e3 * np.sqrt(np.linalg.eigvalsh(turn[:2, :2])[-1]), view.pixel_sigma])
    return np.array(figures)


def compare(seeds: int, poses: int, seed: int, known_noise: bool = False, only=None, **noise) -> None:
    """The table of ``--compare`` (module notes); ``only``: the targets to run (names of
    :data:`TARGETS` or ``chessboard8x6``), the views still drawn to see every target whole."""
    targets = dict(TARGETS)
    boards = list(targets.values())
    rows = {}
    candidates = [*targets.items(), *((f"chessboard{b.columns}x{b.rows}", b) for b in SAME_COUNT.values()
                                      if b is not BOARD)]
    for name, board in (c for c in candidates if only is None or c[0] in only):
        nees, errors, camera_nees, predicted, figures = [], [], [], [], []
        for trial in range(seeds):
            with tempfile.TemporaryDirectory() as scratch:
                record = write_dataset(Path(scratch), poses, seed + trial, board=board, boards=boards, **noise)
                data = read_image_folder(Path(scratch), board)
                nees += board_nees(data, record)
                figures.append(view_figures(data, board))
                xi, value, covariance = handeye_errors(Path(scratch), record, board, known_noise=known_noise)
                errors.append(xi)
                camera_nees.append(value)
                predicted.append([np.trace(covariance[:3, :3]), np.trace(covariance[3:, 3:])])
        errors = np.array(errors)
        rows[name] = (board, np.mean(nees), len(nees), 1e3 * np.sqrt(np.mean(np.sum(errors[:, :3]**2, axis=1))),
                      1e3 * np.sqrt(np.mean(np.sum(errors[:, 3:]**2, axis=1))), np.mean(camera_nees),
                      1e3 * np.sqrt(np.mean(predicted, axis=0)), np.concatenate(figures).mean(axis=0))
    print(f"{seeds} datasets of {poses} poses per target (seeds {seed}..{seed + seeds - 1}), robot noise "
          f"{1e3 * noise['robot_noise'][0]:g} mm / {1e3 * noise['robot_noise'][1]:g} mrad "
          + ("given in a setup" if known_noise else "estimated with the rest"))
    print("| target | features | board-pose NEES (images) | eMc error mm | eMc error mrad | eMc NEES | "
          "chessboard, same features: mm, mrad |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, (board, nees, images, mm, mrad, camera, _, _) in rows.items():
        same = SAME_COUNT.get(board.corner_count)
        reference = next((r for r in rows.values() if r[0] is same), None)
        versus = "-" if reference is None or same is board else f"{reference[3]:.3f}, {reference[4]:.3f}"
        print(f"| {board.describe()} | {board.corner_count} | {nees:.2f} ({images}) | {mm:.3f} | {mrad:.3f} | "
              f"{camera:.2f} | {versus} |")
    print("\nThe same, as the covariances predict (means over the views and datasets):\n")
    print("| target | feature spread (px) | pixel noise (px) | board depth sigma (mm) | board tilt sigma (mrad) | "
          "eMc sigma mm | eMc sigma mrad |\n|---|---:|---:|---:|---:|---:|---:|")
    for name, (board, *_, (mm, mrad), (spread, depth, tilt, sigma)) in rows.items():
        print(f"| {board.describe()} | {spread:.1f} | {sigma:.3f} | {depth:.3f} | {tilt:.3f} | {mm:.3f} | "
              f"{mrad:.3f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--target", choices=list(TARGETS), default="chessboard", help="the target in the images")
    parser.add_argument("--compare", action="store_true", help="every target, hand-eye results (module notes)")
    parser.add_argument("--seeds", type=int, help="--compare: datasets per target (default 5); --eye-to-hand: "
                                                  "datasets per row (default 20)")
    parser.add_argument("--only", nargs="+", metavar="NAME", help="--compare: just these targets (names of "
                        "--target, or chessboard8x6)")
    parser.add_argument("--known-robot-noise", action="store_true",
                        help="--compare: give the robot noise in a setup (default: estimated from the data)")
    parser.add_argument("--blur", type=float, default=1.0, help="Gaussian blur sigma, px")
    parser.add_argument("--noise", type=float, default=8.0, help="image noise sigma, grey levels")
    parser.add_argument("--robot-noise", type=float, nargs=2, default=(0.0005, 0.0005), metavar=("M", "RAD"))
    parser.add_argument("--without-board", type=int, nargs="*", default=[], metavar="K",
                        help="pose numbers whose image shows no board")
    parser.add_argument("--write", type=Path, help="write the dataset here (kept)")
    parser.add_argument("--eye-to-hand", action="store_true", help="the eye-to-hand rows instead (see above)")
    args = parser.parse_args()
    if args.eye_to_hand:
        eye_to_hand_rows(args.seeds or 20, args.poses)
        return
    noise = {"blur_px": args.blur, "noise_grey": args.noise, "robot_noise": tuple(args.robot_noise)}
    if args.compare:
        compare(args.seeds or 5, args.poses, args.seed, known_noise=args.known_robot_noise, only=args.only,
                **noise)
        return
    board = TARGETS[args.target]
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.write or Path(scratch)
        record = write_dataset(folder, args.poses, args.seed, without_board=set(args.without_board), board=board,
                               **noise)
        if args.write:
            print(f"wrote {args.poses} images, pose_fPe files, camera.xml and truth.json to {folder}")
        table(folder, record, board)


if __name__ == "__main__":
    main()
