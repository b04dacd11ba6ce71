"""Start-up latency of ``camtip solve`` on the shipped example against ``python -c "import numpy"``.

    cd <repo> && PYTHONPATH=src python bench/latency.py [--runs 21]

Start to answer, wall clock, of the whole process. Both commands run with the same
interpreter and environment, in pairs (the order inside a pair alternates, so that neither
side always runs on a warm or a cold machine): the ratio is taken pair by pair, so a machine
whose speed drifts during the run still gives a fair figure. The table prints each side's
median and the median (and spread) of the paired ratios; the target is a median ratio of
at most 1.4 (docs/accuracy.md).

    PYTHONPATH=src python bench/latency.py --against OTHER_CHECKOUT [--runs 21]

pairs ``camtip solve`` of this checkout with the same command of another checkout of camtip
(the code before a change) instead, and prints their medians and the paired ratios.
"""

from __future__ import annotations

import argparse
import compileall
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "ur10e"
TARGET_RATIO = 1.4  # issue 29


def wall_time(command: list[str], env: dict[str, str]) -> float:
    """Seconds from start to exit of ``command`` (its output discarded)."""
    start = time.perf_counter()
    subprocess.run(command, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def paired(command: list[str], baseline: list[str], runs: int, env: dict[str, str],
           baseline_env: dict[str, str] | None = None) -> tuple[list, list, list]:
    """``runs`` pairs (order alternating): the command's times, the baseline's, and their ratios."""
    baseline_env = env if baseline_env is None else baseline_env
    wall_time(command, env)  # warm the file cache
    wall_time(baseline, baseline_env)
    times, bases = [], []
    for run in range(runs):
        if run % 2:
            bases.append(wall_time(baseline, baseline_env))
            times.append(wall_time(command, env))
        else:
            times.append(wall_time(command, env))
            bases.append(wall_time(baseline, baseline_env))
    return times, bases, [t / b for t, b in zip(times, bases)]


def print_against(other: Path, solve: list[str], runs: int, env: dict[str, str]) -> None:
    """``solve`` of this checkout paired with the same command run on the package of ``other``."""
    compileall.compile_dir(other / "src", quiet=1)
    other_env = dict(os.environ, PYTHONPATH=str(other / "src"))
    times, bases, ratios = paired(solve, solve, runs, env, other_env)
    print(f"{runs} pairs, {sys.executable}: camtip solve (example) of {ROOT} against {other}")
    print(f"{'this ms':>8s} {'other ms':>8s} {'paired ratio':>20s}")
    print(f"{'median':>8s} {'median':>8s} {'median':>6s} {'min':>6s} {'max':>6s}")
    print(f"{1e3 * statistics.median(times):8.1f} {1e3 * statistics.median(bases):8.1f} "
          f"{statistics.median(ratios):6.2f} {min(ratios):6.2f} {max(ratios):6.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=21, help="pairs per command (default 21)")
    parser.add_argument("--against", type=Path, metavar="CHECKOUT",
                        help="pair camtip solve with the same command on another checkout instead of numpy")
    args = parser.parse_args()
    # As installed: the bytecode cached (pip compiles it; a checkout run under
    # PYTHONDONTWRITEBYTECODE would otherwise recompile every module on every start).
    compileall.compile_dir(ROOT / "src", quiet=1)
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    baseline = [sys.executable, "-c", "import numpy"]
    solve = [sys.executable, "-m", "camtip", "solve", str(EXAMPLE / "measurements.csv"),
             "--setup", str(EXAMPLE / "setup.yaml")]
    if args.against is not None:
        print_against(args.against.resolve(), solve, args.runs, env)
        return
    with tempfile.TemporaryDirectory() as folder:
        commands = {"camtip solve (example)": solve,
                    "camtip solve --json": solve + ["--json", f"{folder}/result.json"]}
        print(f"{args.runs} pairs each, {sys.executable}; baseline: python -c \"import numpy\"")
        print(f"{'':24s} {'camtip ms':>17s} {'numpy ms':>17s} {'paired ratio':>20s}")
        print(f"{'command':24s} {'median':>8s} {'min':>8s} {'median':>8s} {'min':>8s} "
              f"{'median':>6s} {'min':>6s} {'max':>6s}")
        for name, command in commands.items():
            times, bases, ratios = paired(command, baseline, args.runs, env)
            print(f"{name:24s} {1e3 * statistics.median(times):8.1f} {1e3 * min(times):8.1f} "
                  f"{1e3 * statistics.median(bases):8.1f} {1e3 * min(bases):8.1f} "
                  f"{statistics.median(ratios):6.2f} {min(ratios):6.2f} {max(ratios):6.2f}")
    print(f"target: median paired ratio <= {TARGET_RATIO} (the minima show a quiet machine)")


if __name__ == "__main__":
    main()
