"""``camtip handeye --board --refine-intrinsics`` on rendered images: wrong intrinsics, exact ones.

Each seed renders bench/handeye_images.py's UR10e-like chessboard dataset (9 x 6 corners,
D435-like camera, robot noise 0.5 mm / 0.5 mrad, corners ~0.05 px). Every dataset is
calibrated four ways through :func:`camtip.api.handeye` (noise estimated, no setup):

- ``plain, exact``: the board poses from the true intrinsics (the reference);
- ``plain, off``: the board poses from intrinsics off by ``--focal-error`` (relative, fx up,
  fy down) and ``--centre-error`` px (cx up, cy down);
- ``refined, off``: the same wrong intrinsics as the start of ``--refine-intrinsics``;
- ``refined, exact``: the true intrinsics as the start of ``--refine-intrinsics``;
- ``refined, exact with its ± as prior``: the true intrinsics in an OpenCV YAML with a
  ``parameter_std`` of 1 px each (as ``camtip intrinsics`` writes it), a prior.

The table: per way, the RMS over seeds of the camera's position error against the truth
and of the error its covariance predicts (the root of the trace), of its rotation error, its mean NEES (chi-square(6): 6 if the covariance is honest), the share
of seeds within 3 sigma (chi-square(6) < 20.06) and, refined, the mean NEES of
``fx fy cx cy`` (chi-square(4): 4).

Run:  PYTHONPATH=src python bench/refine_intrinsics.py [--seeds 20] [--poses 15]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from handeye_images import BOARD, CAMERA, write_dataset  # noqa: E402

from camtip import api, se3  # noqa: E402
from camtip.io.camera_model import CameraIntrinsics, write_opencv_yaml, write_visp_camera_xml  # noqa: E402

WAYS = (("plain, exact", None, False), ("plain, off", "wrong.xml", False), ("refined, off", "wrong.xml", True),
        ("refined, exact", None, True), ("refined, exact with its ± as prior", "exact_opencv.yaml", True))
"""Name, intrinsics file (None: the folder's true camera.xml), --refine-intrinsics."""
PRIOR_STD = (1.0, 1.0, 1.0, 1.0)
"""The ``parameter_std`` (px) of the exact intrinsics' file: about what camtip intrinsics gives from 15 views."""


def wrong_camera(focal_error: float, centre_error_px: float) -> CameraIntrinsics:
    """The bench camera with fx, fy scaled by ``1 +- focal_error`` and cx, cy moved by ``+- centre_error_px``."""
    K = CAMERA.K
    return CameraIntrinsics.from_values(K[0, 0] * (1 + focal_error), K[1, 1] * (1 - focal_error),
                                        K[0, 2] + centre_error_px, K[1, 2] - centre_error_px, width=640, height=480)


def camera_errors(result, eMc_true: np.ndarray) -> tuple[float, float, float, float]:
    """Position error (mm), rotation error (deg), NEES of the camera against the truth, and its predicted
    position error (mm, ``sqrt`` of the trace of the position covariance)."""
    xi = se3.log_se3(se3.inverse(result.camera.aMb) @ eMc_true)
    covariance = result.camera.covariance
    nees = float(xi @ np.linalg.solve(covariance, xi))
    rotation = result.camera.aMb[:3, :3]
    predicted = np.sqrt(np.trace(rotation @ covariance[:3, :3] @ rotation.T))
    return 1e3 * float(np.linalg.norm(result.camera.aMb[:3, 3] - eMc_true[:3, 3])), \
        float(np.degrees(np.linalg.norm(xi[3:]))), nees, 1e3 * float(predicted)


def intrinsics_nees(result) -> float:
    refined = result.intrinsics
    error = refined.value[:4] - np.r_[CAMERA.K[0, 0], CAMERA.K[1, 1], CAMERA.K[0, 2], CAMERA.K[1, 2]]
    return float(error @ np.linalg.solve(refined.covariance[:4, :4], error))


def run_seed(seed: int, poses: int, wrong: CameraIntrinsics, folder: Path) -> dict:
    record = write_dataset(folder / "images", poses, seed)
    write_visp_camera_xml(folder / "wrong.xml", wrong)
    write_opencv_yaml(folder / "exact_opencv.yaml", CAMERA, matrices={"parameter_std": np.array([PRIOR_STD])})
    eMc_true = np.array(record["eMc"])
    rows = {}
    for name, camera, refine in WAYS:
        result = api.handeye(folder / "images", board=BOARD, camera_path=camera and folder / camera,
                             refine_intrinsics=refine)
        rows[name] = (*camera_errors(result, eMc_true), intrinsics_nees(result) if refine else float("nan"),
                      len(result.diagnostics.outliers))  # position, rotation, NEES, predicted, NEES k, rejected
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--poses", type=int, default=15)
    parser.add_argument("--focal-error", type=float, default=0.01, help="relative error of fx (+) and fy (-)")
    parser.add_argument("--centre-error", type=float, default=5.0, help="error of cx (+) and cy (-), px")
    args = parser.parse_args()
    wrong = wrong_camera(args.focal_error, args.centre_error)
    table = {name: [] for name, _, _ in WAYS}
    start = time.perf_counter()
    for seed in range(args.seeds):
        with tempfile.TemporaryDirectory() as scratch:
            for name, row in run_seed(seed, args.poses, wrong, Path(scratch)).items():
                table[name].append(row)
    elapsed = (time.perf_counter() - start) / args.seeds
    print(f"{args.seeds} seeds, {args.poses} poses, intrinsics off by fx +{100 * args.focal_error:g} %, "
          f"fy -{100 * args.focal_error:g} %, cx +{args.centre_error:g} px, cy -{args.centre_error:g} px; "
          f"{elapsed:.1f} s per seed ({len(WAYS)} calibrations)")
    print("| way | position RMS (mm) | predicted (mm) | rotation RMS (deg) | mean NEES (6) | within 3 sigma | "
          "NEES fx fy cx cy (4) | images rejected |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, rows in table.items():
        rows = np.array(rows)
        print(f"| {name} | {np.sqrt(np.mean(rows[:, 0] ** 2)):.3f} | {np.sqrt(np.mean(rows[:, 3] ** 2)):.3f} | "
              f"{np.sqrt(np.mean(rows[:, 1] ** 2)):.4f} | {np.mean(rows[:, 2]):.2f} | {np.mean(rows[:, 2] < 20.06):.0%} | "
              + ("" if np.isnan(rows[0, 4]) else f"{np.mean(rows[:, 4]):.2f}") + f" | {np.mean(rows[:, 5]):.2f} |")


if __name__ == "__main__":
    main()
