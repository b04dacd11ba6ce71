"""Planned robot poses against random orientations: predicted and simulated camera accuracy (camtip plan --poses).

For each row, ``trials`` seeded fused calibrations (``camtip.calibrate`` with the robot
poses) on the example cell (examples/robot/setup.yaml, its ``plan_poses``), with the
setup's noise and the true part within (3 mm, 3 mrad) of its nominal pose:

- plan: the poses of ``camtip plan --poses N`` (the same every trial);
- random tilts: N orientations tilted to the limit about random axes, no turn (drawn
  afresh each trial: what the plan's JSON calls ``random_orientations``);
- random tilts + turns: the same, turned within +-45 deg about the tooltip axis (as
  ``camtip simulate`` draws them).

Columns: the predicted camera rotation ± (root of the summed variances; for random rows
the RMS of the prediction over the draws), the Monte Carlo RMS over all trials and over
the trials where every measurement was kept (the prediction is for those), their ratio,
the same for the translation (mm) and the tooltip (mm), the trials with a rejection, and
the planned rotation RMS over the row's.

    PYTHONPATH=src python bench/plan_poses.py [--trials 150] [--seed 0] [--poses 4 6] [--timing 4 8]

``--timing N ...`` first times ``camtip plan --setup examples/robot/setup.yaml --poses N``
with the motion files (a fresh process each: start-up, the design, the inverse kinematics
and every check of the cell), best of ``--repeat`` runs, and prints what was checked;
``--trials 0`` skips the Monte Carlo.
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

from camtip.api import plan_poses
from camtip.planning import poses as pd
from evaluation import robot_pose_spread
from camtip.planning.pose_plan import noise_of

SETUP = Path(__file__).resolve().parents[1] / "examples" / "robot" / "setup.yaml"
PART_STD = (0.003, 0.003)


def rows(plan, count):
    geometry = plan.geometry
    yield "plan", plan.bMe
    yield "random tilts", lambda rng: pd.poses_at_hole(geometry, pd.random_orientations(geometry, count, rng).bRe)
    yield "random tilts + turns", lambda rng: pd.poses_at_hole(
        geometry, pd.random_orientations(geometry, count, rng, turn_range_rad=np.pi / 4).bRe)


def timing(counts: list[int], repeat: int, seed: int) -> None:
    """The table of ``camtip plan --poses N`` wall-clock times (a fresh process each, best of ``repeat``)."""
    print(f"camtip plan --poses N on {SETUP.parent.name}/{SETUP.name} with --json --urscript --trajectory --waypoints "
          f"(best of {repeat}, seed {seed})")
    print("| N | wall [s] | candidates rejected | waypoints | configurations checked | motion clearance [mm] |")
    print("|---|---|---|---|---|---|")
    for count in counts:
        best = np.inf
        with tempfile.TemporaryDirectory() as folder:
            out = Path(folder)
            command = [sys.executable, "-m", "camtip", "plan", "--setup", str(SETUP), "--poses", str(count),
                       "--seed", str(seed), "--json", str(out / "plan.json"), "--urscript", str(out / "plan.script"),
                       "--trajectory", str(out / "trajectory.yaml"), "--waypoints", str(out / "waypoints.csv")]
            for _ in range(repeat):
                start = time.perf_counter()
                subprocess.run(command, check=True, capture_output=True)
                best = min(best, time.perf_counter() - start)
            plan = json.loads((out / "plan.json").read_text())
        motion = plan["motion"]
        print(f"| {count} | {best:.1f} | {len(plan['unreachable'])} | {len(motion['waypoints'])} | "
              f"{motion['samples_checked']} | {1e3 * motion['clearance_m']:.0f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=150)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--poses", type=int, nargs="+", default=[4, 6])
    parser.add_argument("--timing", type=int, nargs="*", default=[], metavar="N")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    if args.timing:
        timing(args.timing, args.repeat, args.seed)
    if args.trials <= 0:
        return
    print(f"{args.trials} simulated fused calibrations per row, seed {args.seed}; setup {SETUP.name} of examples/robot")
    header = (f"| {'N':>2s} | {'poses':22s} | {'rot pred':>8s} | {'rot MC':>7s} | {'MC kept':>7s} | {'kept/pred':>9s} "
              f"| {'tr pred':>7s} | {'tr MC':>6s} | {'tip pred':>8s} | {'tip MC':>6s} | {'rejected':>8s} | "
              f"{'plan/row':>8s} | {'s':>4s} |")
    print(header)
    print(f"| {'':2s} | {'':22s} | {'[deg]':>8s} | {'[deg]':>7s} | {'[deg]':>7s} | {'':9s} | {'[mm]':>7s} | "
          f"{'[mm]':>6s} | {'[mm]':>8s} | {'[mm]':>6s} | {'trials':>8s} | {'':8s} | {'':4s} |")
    for count in args.poses:
        plan = plan_poses(SETUP, count, seed=args.seed)
        noise, plan_rms = noise_of(plan.setup), None
        for name, poses in rows(plan, count):
            start = time.perf_counter()
            drawn = []
            source = poses if not callable(poses) else (lambda rng, draw=poses: drawn.append(draw(rng)) or drawn[-1])
            spread = robot_pose_spread(source, plan.setup, plan.geometry.bMo, args.trials,
                                       np.random.default_rng(args.seed + count), part_std=PART_STD)
            predictions = [plan.predicted] if not drawn else [pd.predict(plan.geometry, b, noise) for b in drawn]
            rms = lambda values: float(np.sqrt(np.mean(np.square(values))))  # noqa: E731
            rot = rms([p.rotation_total_rad for p in predictions])
            kept = spread.rms("rotation", kept_all=True)
            plan_rms = kept if plan_rms is None else plan_rms
            print(f"| {count:2d} | {name:22s} | {np.degrees(rot):8.3f} | {np.degrees(spread.rms('rotation')):7.3f} | "
                  f"{np.degrees(kept):7.3f} | {kept / rot:9.2f} | "
                  f"{1e3 * rms([p.translation_total_m for p in predictions]):7.2f} | "
                  f"{1e3 * spread.rms('translation', kept_all=True):6.2f} | "
                  f"{1e3 * rms([p.tooltip_total_m for p in predictions]):8.3f} | "
                  f"{1e3 * spread.rms('tooltip', kept_all=True):6.3f} | {int(spread.rejected.sum()):8d} | "
                  f"{plan_rms / kept:8.2f} | {time.perf_counter() - start:4.0f} |")


if __name__ == "__main__":
    main()
