"""Accuracy of camtip against plain Gauss-Newton, a closed-form fit and the bound.

Seeded Monte Carlo over the scenarios of the estimation issue (bench/evaluation.py, SCENARIOS),
noise of the UR10e cell (docs/simulate.md). Prints, per scenario and method, the RMS rotation (deg), translation
(mm) and tooltip (mm) errors, the Bayesian Cramér-Rao bound (bench/evaluation.py, bayesian_bound),
camtip's ratio to it, mean NEES, outlier recall/precision and how often directions were
reported undetermined.

    python bench/accuracy.py [--trials 500] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from evaluation import METHODS, SCENARIOS, evaluate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    print(f"{args.trials} trials per scenario, seed {args.seed}; errors RMS over trials")
    print("| scenario | method | rotation deg | translation mm | tooltip mm | ratio to bound (rot / trans) |")
    print("|---|---|---|---|---|---|")
    summary = []
    for name, scenario in SCENARIOS.items():
        start = time.perf_counter()
        ev = evaluate(scenario, args.trials, seed=args.seed)
        elapsed = time.perf_counter() - start
        for method in METHODS:
            rot, tra = ev.rms(method, "rotation"), ev.rms(method, "translation")
            ratio = f"{rot / ev.bound('rotation'):.3f} / {tra / ev.bound('translation'):.3f}"
            print(f"| {name} | {method} | {np.rad2deg(rot):.2f} | {1e3 * tra:.1f} | "
                  f"{1e3 * ev.rms(method, 'tooltip'):.3f} | {ratio} |")
        print(f"| {name} | **bound** | {np.rad2deg(ev.bound('rotation')):.2f} | "
              f"{1e3 * ev.bound('translation'):.1f} | | |")
        summary.append((name, ev, elapsed))

    print()
    print("| scenario | mean NEES (6 if honest) | outlier recall | outlier precision "
          "| trials with >=1 / >=3 undetermined directions | s per trial (all methods) |")
    print("|---|---|---|---|---|---|")
    for name, ev, elapsed in summary:
        if ev.true_positives + ev.false_negatives == 0:
            recall, precision = "-", f"- ({ev.false_positives} false alarms in {args.trials} trials)"
        else:
            recall, precision = f"{ev.recall:.3f}", f"{ev.precision:.3f}"
        print(f"| {name} | {ev.mean_nees:.2f} | {recall} | {precision} | "
              f"{ev.unobservable_share(1):.2f} / {ev.unobservable_share(3):.2f} | {elapsed / args.trials:.3f} |")


if __name__ == "__main__":
    main()
