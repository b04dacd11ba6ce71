"""Is the ± of ``camtip intrinsics`` honest? Rendered board images, calibrated, against the truth.

Each trial renders ``--views`` images of a 9 x 6 chessboard of 27 mm squares
(:func:`camtip.vision.intrinsics.calibration_viewpoints`: 0.3-0.6 m away, tilted 14-46
degrees, spread over the image) seen by a 640 x 480 camera with the D435's pinhole
(fx 606.6, fy 605.5, cx 320.6, cy 243.5) and a moderate barrel distortion (k1 0.1,
k2 -0.25, p1 0.001, p2 -0.0005, k3 0.1), blurred (0.7 px) and noisy (2 grey levels), then
detects the corners (:func:`camtip.vision.detect.detect_board`) and calibrates them
(:func:`camtip.vision.intrinsics.calibrate_intrinsics`).

The table: per parameter, the share of trials whose error is within 3 sigma (issue 23
asks >= 95 %), the mean and the standard deviation of the error over sigma (0 and 1 if
the ± is honest); then the NEES of (fx, fy, cx, cy) (chi-square(4): mean 4; issue 23
asks [3, 6]), the feature noise, and OpenCV's own ``stdDeviationsIntrinsics`` over the
± computed here (1.0: the same algebra).

Run:    PYTHONPATH=src .venv/bin/python bench/intrinsics.py [--trials 100] [--views 12] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from camtip.io.camera_model import CameraIntrinsics
from camtip.vision.boards import BoardSpec
from camtip.vision.detect import detect_board
from camtip.vision.intrinsics import (CalibrationView, opencv_arrays, calibrate_intrinsics,
                                      calibration_viewpoints)
from camtip.vision.render import render_board

CAMERA = CameraIntrinsics.from_values(606.6, 605.5, 320.6, 243.5, [0.1, -0.25, 0.001, -0.0005, 0.1],
                                      width=640, height=480)
BOARD = BoardSpec.chessboard(9, 6, 0.027)
TRUTH = np.r_[CAMERA.K[0, 0], CAMERA.K[1, 1], CAMERA.K[0, 2], CAMERA.K[1, 2], CAMERA.distortion]


def trial(rng: np.random.Generator, views: int, blur_px: float, noise_grey: float):
    """One calibration from rendered images: the fit, and OpenCV's standard deviations on the same views."""
    import cv2

    found = []
    for k, cMo in enumerate(calibration_viewpoints(BOARD, CAMERA, views, rng)):
        image = render_board(BOARD, cMo, CAMERA, blur_sigma_px=blur_px, noise_std=noise_grey, rng=rng, supersample=2)
        detection = detect_board(image, BOARD)
        if detection.found:
            found.append(CalibrationView(f"view {k}", detection.image_points, detection.object_points))
    fit = calibrate_intrinsics(found, (CAMERA.width, CAMERA.height), reject_ratio=np.inf)
    objects, images = opencv_arrays(found)
    opencv_std = cv2.calibrateCameraExtended(objects, images, (CAMERA.width, CAMERA.height), None, None)[5]
    return fit, opencv_std.ravel()[:len(fit.names)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--views", type=int, default=12)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--blur", type=float, default=0.7, help="Gaussian blur, px")
    parser.add_argument("--noise", type=float, default=2.0, help="image noise, grey levels")
    args = parser.parse_args()
    start = time.perf_counter()
    z, nees, sigma, ratio, stds = [], [], [], [], []
    for t in range(args.trials):
        fit, opencv_std = trial(np.random.default_rng([args.seed, t]), args.views, args.blur, args.noise)
        error = fit.values - TRUTH
        z.append(error / fit.std)
        nees.append(float(error[:4] @ np.linalg.solve(fit.covariance[:4, :4], error[:4])))
        sigma.append(fit.pixel_sigma)
        ratio.append(opencv_std / fit.std)
        stds.append(fit.std)
    z, names, stds = np.array(z), fit.names, np.mean(stds, axis=0)
    print(f"{args.trials} trials of {args.views} rendered views (blur {args.blur} px, noise {args.noise} grey), "
          f"seed {args.seed}, {time.perf_counter() - start:.0f} s")
    print(f"{'parameter':<10}{'truth':>11}{'within 3σ':>11}{'mean z':>9}{'std z':>8}{'mean σ':>11}")
    for i, name in enumerate(names):
        print(f"{name:<10}{TRUTH[i]:>11.4g}{100 * np.mean(np.abs(z[:, i]) < 3):>10.1f}%{z[:, i].mean():>9.2f}"
              f"{z[:, i].std():>8.2f}{stds[i]:>11.3g}")
    print(f"NEES of (fx, fy, cx, cy): mean {np.mean(nees):.2f} (chi-square(4): 4; 95% of a mean of {args.trials}: "
          f"{4 - 1.96 * np.sqrt(8 / args.trials):.2f}-{4 + 1.96 * np.sqrt(8 / args.trials):.2f})")
    print(f"feature noise: median {np.median(sigma):.3f} px; OpenCV's std / camtip's: "
          f"{np.min(ratio):.6f}-{np.max(ratio):.6f}")


if __name__ == "__main__":
    main()
