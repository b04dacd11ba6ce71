"""Predicted against simulated posterior std for a few offset designs (camtip plan).

For each design: the std that ``camtip.planning.offsets.predict`` expects, and the spread
of ``trials`` simulated calibrations (true camera from the prior, one random tool
orientation per measurement, localisation noise, the operator within +-0.5 mm of the
slider value). RMS over the three axes of the end-effector frame.

    PYTHONPATH=src python bench/plan.py [--trials 300] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from camtip.planning.offsets import d_optimal_design, predict
from evaluation import design_spread
from camtip.simulate import cell_setup


def rms(values) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def designs(setup, rng):
    yield "D-optimal, 4", d_optimal_design(4, setup)
    yield "D-optimal, 6", d_optimal_design(6, setup)
    yield "D-optimal, 12", d_optimal_design(12, setup)
    yield "random +-15 mm, 4", np.round(rng.uniform(-0.015, 0.015, size=(4, 3)), 3)
    yield "random +-60 mm, 12", np.round(rng.uniform(-0.06, 0.06, size=(12, 3)), 3)
    yield "plane z=0 +-100 mm, 4", np.array([[-0.1, -0.1, 0], [-0.1, 0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0]])
    yield "nearly equal, 4", np.array([[0.010, 0.002, -0.005], [0.011, 0.002, -0.004],
                                       [0.010, 0.003, -0.005], [0.010, 0.002, -0.006]])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    setup = cell_setup()
    rng = np.random.default_rng(args.seed)
    print(f"{args.trials} simulated calibrations per design; RMS over the 3 end-effector axes; "
          f"prior: rotation {np.degrees(setup.prior_std_rotation_rad):.2f} deg, translation "
          f"{1e3 * setup.prior_std_translation_m:.1f} mm")
    header = (f"{'design':24s} {'rot pred':>9s} {'rot sim':>8s} {'ratio':>6s} {'tr pred':>8s} {'tr sim':>7s} "
              f"{'ratio':>6s} {'tip pred':>8s} {'tip sim':>8s} {'ratio':>6s} {'undet.':>6s} {'s':>5s}")
    print(header)
    print(f"{'':24s} {'[deg]':>9s} {'[deg]':>8s} {'':6s} {'[mm]':>8s} {'[mm]':>7s} {'':6s} {'[mm]':>8s} "
          f"{'[mm]':>8s}")
    for name, design in designs(setup, rng):
        start = time.perf_counter()
        prediction = predict(design, setup)
        rotation, translation, tooltip = design_spread(design, setup, args.trials, rng)
        pairs = [(np.degrees(rms(prediction.camera_rotation_std_rad)), np.degrees(rms(rotation))),
                 (1e3 * rms(prediction.camera_translation_std_m), 1e3 * rms(translation)),
                 (1e3 * rms(prediction.tooltip_std_m), 1e3 * rms(tooltip))]
        cells = " ".join(f"{p:8.3f} {s:8.3f} {s / p:6.2f}" for p, s in pairs)
        print(f"{name:24s} {cells} {len(prediction.unobservable):6d} {time.perf_counter() - start:5.1f}")


if __name__ == "__main__":
    main()
