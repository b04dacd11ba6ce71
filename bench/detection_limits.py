"""The largest tilt at which the detector still finds every corner, per target and size in pixels.

The camera of the example cell (examples/robot/camera.xml: the D435 colour stream, 640 x
480) looks at the centre of a target from ``--distances``, its line of sight tilted from the
target's normal (0 to 80 degrees in 5 degree steps) towards 4 azimuths (0, 45, 90 and 135
degrees about the target's z from its x: the tilt foreshortens the rows, the diagonal or
the columns), turned about the line of sight by a roll drawn uniformly over a turn. Each
image is rendered as ``camtip simulate --plan`` renders it (:func:`camtip.vision.render.render_board`,
blurred by ``RENDER_BLUR_PX``, grey noise ``RENDER_GREY_PER_PX * corner_noise_px`` with the
example's 0.25 px, at most ``RENDER_MAX_GREY``) and given to :func:`camtip.vision.detect.detect_board`.
A view counts when every corner is at least the planner's detector border plus 10 px inside
the image (else the geometry, not the detector, is the limit: the cell is ``-``).

Per target and distance, the table gives the square (tag, circle spacing) in pixels at the
untilted view and the largest tilt up to which every image (all azimuths, ``--trials`` rolls
each) was found with all its corners, then the first tilt at which one was missed.

    PYTHONPATH=src OPENBLAS_NUM_THREADS=1 python bench/detection_limits.py [--trials 2] [--distances 0.4 0.55 0.7]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from camtip import se3
from camtip.api import RENDER_BLUR_PX, RENDER_GREY_PER_PX, RENDER_MAX_GREY
from camtip.io.camera_model import read_intrinsics
from camtip.planning.board_views import viewpoints
from camtip.vision.boards import BoardSpec
from camtip.vision.detect import detect_board, subpixel_half_window_px
from camtip.vision.pnp import project_points
from camtip.vision.visibility import view_of

ROOT = Path(__file__).resolve().parents[1]
CAMERA = ROOT / "examples" / "robot" / "camera.xml"
CORNER_NOISE_PX = 0.25
"""The example's ``board_views.corner_noise_px``."""
TILTS_DEG = np.arange(0, 81, 5)
AZIMUTHS_DEG = (0, 45, 90, 135)
MARGIN_PX = 10.0
TARGETS = {
    "chessboard 9x6, 27 mm": BoardSpec.chessboard(9, 6, 0.027),
    "circles 4x11 asymmetric, 20 mm": BoardSpec.circles(4, 11, 0.02, asymmetric=True),
    "AprilGrid 5x4, 40 mm tags": BoardSpec.aprilgrid(5, 4, 0.04, 0.3),
}


def pitch_m(board: BoardSpec) -> float:
    """The target's repeat length: the square, the circles' spacing or the tag plus its gap, m."""
    if board.kind == "aprilgrid":
        return board.square_m * (1 + board.spacing_ratio)
    return board.square_m


def fits(board: BoardSpec, cMo: np.ndarray, intrinsics) -> bool:
    """Every corner at least the detector's border plus :data:`MARGIN_PX` inside the image."""
    points = board.object_points()
    if np.any(se3.transform_points(cMo, points)[:, 2] <= 0):
        return False
    pixels = project_points(cMo, points, intrinsics)
    columns, rows = board.corner_grid
    grid = pixels.reshape(rows, columns, 2) if rows * columns == len(pixels) else pixels.reshape(1, -1, 2)
    return view_of(cMo, points, intrinsics, margin_px=MARGIN_PX + subpixel_half_window_px(grid) + 1).sees_all


def found_all(board: BoardSpec, cMo: np.ndarray, intrinsics, rng: np.random.Generator) -> bool:
    noise = min(RENDER_GREY_PER_PX * CORNER_NOISE_PX, RENDER_MAX_GREY)
    from camtip.vision.render import render_board

    image = render_board(board, cMo, intrinsics, blur_sigma_px=RENDER_BLUR_PX, noise_std=noise, rng=rng)
    detection = detect_board(image, board)
    return bool(detection.found and len(detection.image_points) == len(board.object_points()))


def limit(board: BoardSpec, distance: float, intrinsics, trials: int, rng: np.random.Generator) -> tuple[str, str]:
    """(largest tilt with every image found, first tilt with one missed), degrees, as text."""
    geometry = SimpleNamespace(board=board, centre_o=0.5 * (board.object_points().min(axis=0)
                                                            + board.object_points().max(axis=0)))
    last_found = None
    for tilt in TILTS_DEG:
        seen = 0
        for azimuth in AZIMUTHS_DEG:
            for roll in rng.uniform(-np.pi, np.pi, size=trials):
                oMc = viewpoints(geometry, distance, np.radians(tilt), np.radians(azimuth), roll).oMc[0]
                cMo = se3.inverse(oMc)
                if not fits(board, cMo, intrinsics):
                    continue
                seen += 1
                if not found_all(board, cMo, intrinsics, rng):
                    return (f"{last_found}" if last_found is not None else "-"), f"{tilt}"
        if seen == 0:
            return (f"{last_found}" if last_found is not None else "-"), f"- (out of image at {tilt})"
        last_found = tilt
    return f"{last_found}", "-"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=2, help="rolls per tilt and azimuth")
    parser.add_argument("--distances", type=float, nargs="+", default=[0.4, 0.55, 0.7])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    intrinsics = read_intrinsics(CAMERA)
    rng = np.random.default_rng(args.seed)
    print(f"{CAMERA.relative_to(ROOT)}, blur {RENDER_BLUR_PX:g} px, grey noise "
          f"{min(RENDER_GREY_PER_PX * CORNER_NOISE_PX, RENDER_MAX_GREY):g}, {len(AZIMUTHS_DEG)} azimuths x "
          f"{args.trials} rolls per tilt, seed {args.seed}")
    print("| target | distance [m] | pitch [px] | all found up to [deg] | first missed [deg] | s |")
    print("|--------|-------------:|-----------:|----------------------:|-------------------:|--:|")
    for name, board in TARGETS.items():
        for distance in args.distances:
            start = time.perf_counter()
            found, missed = limit(board, distance, intrinsics, args.trials, rng)
            size = intrinsics.K[0, 0] * pitch_m(board) / distance
            print(f"| {name} | {distance:.2f} | {size:.0f} | {found} | {missed} | {time.perf_counter() - start:.0f} |",
                  flush=True)


if __name__ == "__main__":
    main()
