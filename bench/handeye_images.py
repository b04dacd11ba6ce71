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

Run:    PYTHONPATH=src /work/venv/bin/python bench/handeye_images.py [--poses 20] [--seed 0]
Write:  ... bench/handeye_images.py --write DIR   (image-%d.png, pose_fPe_%d.yaml, camera.xml, truth.json)

Eye-to-hand (``--eye-to-hand --seeds 20``): ``camtip simulate --eye-to-hand --images`` folders (seeds 0,
1, ...), each through ``camtip handeye --board --eye-to-hand``, with the noise estimated and with the
robot's given (its true 0.5 mm / 0.5 mrad): the mean NEES of the camera in the base and the fraction of
seeds whose camera lies within 3 sigma (chi-square(6) below 20.06, its 0.9973 quantile).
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
from camtip.simulate import CELL_CAMERA_RPY, CELL_CAMERA_TRANSLATION
from camtip.vision.boards import BoardSpec
from camtip.vision.pnp import project_points
from camtip.vision.render import look_at, render_board

CAMERA = CameraIntrinsics.from_values(606.6, 605.5, 320.6, 243.5, width=640, height=480)
BOARD = BoardSpec.chessboard(9, 6, 0.027)
OPTICAL_IN_REFERENCE = se3.pose_from_translation_quaternion(np.array([0.011, 0.033, 0.013]),
                                                            np.array([-0.5, 0.5, -0.5, 0.5]))


def truth(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``eMc`` (the colour optical frame) and ``bMo`` (the board on the table, ``z`` down into it)."""
    eMc = se3.make_pose(se3.rpy_to_matrix(CELL_CAMERA_RPY), CELL_CAMERA_TRANSLATION) @ OPTICAL_IN_REFERENCE
    yaw = rng.uniform(-np.pi, np.pi)
    bMo = se3.make_pose(se3.exp_so3(np.array([0.0, 0.0, yaw])) @ se3.exp_so3(np.array([np.pi, 0.0, 0.0])),
                        np.array([0.75, rng.uniform(-0.2, 0.2), 0.02]))
    return eMc, bMo


def viewpoints(count: int, rng: np.random.Generator, *, margin_px: float = 15.0) -> list[np.ndarray]:
    """``count`` poses ``cMo`` that see every corner at least ``margin_px`` inside the image."""
    low, high = BOARD.extent()
    centre = np.r_[(low + high) / 2, 0.0]
    views = []
    while len(views) < count:
        tilt, azimuth = rng.uniform(0.05, 1.0) * np.radians(30), rng.uniform(-np.pi, np.pi)
        direction = np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.cos(tilt)])
        camera_o = centre + direction * rng.uniform(0.42, 0.58)
        target = centre + np.r_[rng.normal(size=2) * 0.015, 0.0]
        cMo = look_at(target, camera_o, rng.uniform(-1.0, 1.0) * np.radians(60))
        corners = project_points(cMo, BOARD.object_points(), CAMERA)
        if np.all((corners > margin_px) & (corners < np.array([640, 480]) - margin_px)):
            views.append(cMo)
    return views


def write_dataset(folder: Path, poses: int, seed: int, *, blur_px: float = 1.0, noise_grey: float = 8.0,
                  robot_noise: tuple[float, float] = (0.0005, 0.0005), without_board=()) -> dict:
    """Render the dataset into ``folder``; return its truth (also written as truth.json)."""
    rng = np.random.default_rng(seed)
    eMc, bMo = truth(rng)
    folder.mkdir(parents=True, exist_ok=True)
    cMo_true = {}
    for k, cMo in enumerate(viewpoints(poses, rng), start=1):
        import cv2

        if k in without_board:
            image = np.full((480, 640), 120, dtype=np.uint8)
        else:
            image = render_board(BOARD, cMo, CAMERA, blur_sigma_px=blur_px, noise_std=noise_grey, rng=rng)
            cMo_true[k] = cMo
        cv2.imwrite(str(folder / f"image-{k}.png"), image)
        bMe_true = bMo @ se3.inverse(cMo) @ se3.inverse(eMc)
        sigma = np.array([robot_noise[0]] * 3 + [robot_noise[1]] * 3)
        write_pose_vector(folder / f"pose_fPe_{k}.yaml", bMe_true @ se3.exp_se3(rng.normal(size=6) * sigma),
                          header="fPe: the end effector in the robot base (rendered by bench/handeye_images.py)")
    write_visp_camera_xml(folder / "camera.xml", CAMERA)
    record = {"eMc": eMc.tolist(), "bMo": bMo.tolist(), "cMo": {str(k): v.tolist() for k, v in cMo_true.items()},
              "eMc_translation": eMc[:3, 3].tolist(), "eMc_rpy": se3.matrix_to_rpy(eMc[:3, :3]).tolist(),
              "board": BOARD.describe(), "seed": seed, "blur_px": blur_px, "noise_grey": noise_grey,
              "robot_noise": list(robot_noise)}
    (folder / "truth.json").write_text(json.dumps(record, indent=2) + "\n")
    return record


def table(folder: Path, record: dict) -> None:
    start = time.perf_counter()
    data = read_image_folder(folder, BOARD)
    elapsed = time.perf_counter() - start
    centre = np.r_[(BOARD.extent()[0] + BOARD.extent()[1]) / 2, 0.0][None]
    print(f"{len(data.views)} of {len(data.records)} images used, pooled corner noise {data.pixel_sigma:.3f} px, "
          f"read + detected + solved in {elapsed:.2f} s")
    print("| image | corners | RMS (px) | own sigma (px) | centre error (mm) | 3-sigma depth (mm) | "
          "rotation error (deg) | NEES |")
    print("|------:|--------:|---------:|---------------:|------------------:|-------------------:|"
          "---------------------:|-----:|")
    nees = []
    for view in data.views:
        cMo = np.array(record["cMo"][str(view.index)])
        d = se3.log_se3(se3.inverse(view.cMo) @ cMo)
        nees.append(float(d @ np.linalg.solve(view.covariance, d)))
        error = se3.transform_points(view.cMo, centre)[0] - se3.transform_points(cMo, centre)[0]
        lever = view.cMo[:3, :3] @ np.hstack([np.eye(3), -se3.skew(centre[0])])
        depth_std = np.sqrt((lever @ view.covariance @ lever.T)[2, 2])
        angle = np.degrees(se3.rotation_angle(view.cMo[:3, :3].T @ cMo[:3, :3]))
        print(f"| {view.index:5d} | {len(view.ids):7d} | {view.reprojection_rms_px:8.3f} | {view.own_sigma:14.3f} | "
              f"{1e3 * np.linalg.norm(error):17.3f} | {3e3 * depth_std:18.3f} | {angle:20.4f} | {nees[-1]:4.1f} |")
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--blur", type=float, default=1.0, help="Gaussian blur sigma, px")
    parser.add_argument("--noise", type=float, default=8.0, help="image noise sigma, grey levels")
    parser.add_argument("--robot-noise", type=float, nargs=2, default=(0.0005, 0.0005), metavar=("M", "RAD"))
    parser.add_argument("--without-board", type=int, nargs="*", default=[], metavar="K",
                        help="pose numbers whose image shows no board")
    parser.add_argument("--write", type=Path, help="write the dataset here (kept)")
    parser.add_argument("--eye-to-hand", action="store_true", help="the eye-to-hand rows instead (see above)")
    parser.add_argument("--seeds", type=int, default=20, help="with --eye-to-hand: datasets per row")
    args = parser.parse_args()
    if args.eye_to_hand:
        eye_to_hand_rows(args.seeds, args.poses)
        return
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.write or Path(scratch)
        record = write_dataset(folder, args.poses, args.seed, blur_px=args.blur, noise_grey=args.noise,
                               robot_noise=tuple(args.robot_noise), without_board=set(args.without_board))
        if args.write:
            print(f"wrote {args.poses} images, pose_fPe files, camera.xml and truth.json to {folder}")
        table(folder, record)


if __name__ == "__main__":
    main()
