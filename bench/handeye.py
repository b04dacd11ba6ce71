"""camtip handeye against OpenCV's calibrateHandEye on simulated chessboard data (a table).

Eye in hand (the UR10e cell's camera, camtip.simulate.simulate_hand_eye): per trial the
camera looks at a chessboard from N viewpoints; detection noise ~1 mm in depth, 0.3 mm
across, 2 mrad; robot noise 0.5 mm / 0.5 mrad. Columns: RMS over trials of the camera
rotation (deg) and translation (mm) error against the truth, and the RMS target spread
(bMe_i eMc cMo_i away from its chordal mean: mm, deg), the figure ViSP prints.

OpenCV (opencv-python-headless) is a bench-only dependency; camtip never imports it.

Run:   PYTHONPATH=src /tmp/venv/bin/python bench/handeye.py [--trials 200]
Write one dataset in ViSP's format:  ... bench/handeye.py --write DIR [--poses 12] [--seed 0]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from camtip import se3
from camtip.estimation.handeye import calibrate_hand_eye, spread
from camtip.simulate import simulate_hand_eye


def _opencv_methods():
    import cv2

    return {"OpenCV Tsai": cv2.CALIB_HAND_EYE_TSAI, "OpenCV Park": cv2.CALIB_HAND_EYE_PARK,
            "OpenCV Horaud": cv2.CALIB_HAND_EYE_HORAUD, "OpenCV Andreff": cv2.CALIB_HAND_EYE_ANDREFF,
            "OpenCV Daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS}


def _opencv(bMe, cMo, method) -> np.ndarray:
    import cv2

    rotation, translation = cv2.calibrateHandEye(list(bMe[:, :3, :3]), list(bMe[:, :3, 3]),
                                                 list(cMo[:, :3, :3]), list(cMo[:, :3, 3]), method=method)
    return se3.make_pose(np.asarray(rotation), np.asarray(translation).reshape(3))


def run(poses: int, trials: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    methods = _opencv_methods()
    rows: dict[str, list] = {"camtip closed form": [], "camtip refined": [], **{m: [] for m in methods}}
    for _ in range(trials):
        sim = simulate_hand_eye(poses, rng)
        fit = calibrate_hand_eye(sim.bMe, sim.cMo)
        estimates = {"camtip closed form": fit.eMc_closed_form, "camtip refined": fit.eMc}
        for name, method in methods.items():
            estimates[name] = _opencv(sim.bMe, sim.cMo, method)
        for name, eMc in estimates.items():
            if not np.all(np.isfinite(eMc)):
                rows[name].append([np.pi, 1.0, 1.0, np.pi])
                continue
            error = se3.log_se3(se3.inverse(eMc) @ sim.eMc_true)
            s = spread(sim.bMe, eMc, sim.cMo)
            rows[name].append([np.linalg.norm(error[3:]), np.linalg.norm(error[:3]),
                               s.translation_rms_m, s.rotation_rms_rad])
    return {name: np.sqrt(np.mean(np.square(values), axis=0)) for name, values in rows.items()}


def write_dataset(folder: Path, poses: int, seed: int) -> None:
    """One simulated dataset as ViSP writes it, with truth.txt."""
    from camtip.io.visp_yaml import write_pose_vector

    sim = simulate_hand_eye(poses, np.random.default_rng(seed))
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(poses):
        write_pose_vector(folder / f"pose_fPe_{k + 1}.yaml", sim.bMe[k], header="fPe (robot base -> end effector)")
        write_pose_vector(folder / f"pose_cPo_{k + 1}.yaml", sim.cMo[k], header="cPo (camera -> chessboard)")
    truth = sim.eMc_true
    (folder / "truth.txt").write_text(
        f"eMc translation {truth[:3, 3].tolist()}\neMc rpy {se3.matrix_to_rpy(truth[:3, :3]).tolist()}\n")
    print(f"wrote {poses} pose pairs and truth.txt to {folder}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--poses", type=int, nargs="+", default=[5, 10, 20])
    parser.add_argument("--write", type=Path, help="write one dataset in ViSP's format and stop")
    args = parser.parse_args()
    if args.write:
        write_dataset(args.write, args.poses[0], args.seed)
        return
    for poses in args.poses:
        table = run(poses, args.trials, args.seed)
        print(f"\n{poses} poses, {args.trials} trials (RMS over trials)")
        print("| method             | rotation error (deg) | translation error (mm) | spread (mm) | spread (deg) |")
        print("|--------------------|----------------------|------------------------|-------------|--------------|")
        for name, (rotation, translation, spread_t, spread_r) in table.items():
            print(f"| {name:18s} | {np.degrees(rotation):20.4f} | {1e3 * translation:22.3f} | "
                  f"{1e3 * spread_t:11.3f} | {np.degrees(spread_r):12.4f} |")


if __name__ == "__main__":
    main()
