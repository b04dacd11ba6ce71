"""Start-up latency of ``camtip solve`` on a 12-line file against ``python -c "import numpy"``.

    cd <repo> && PYTHONPATH=src python bench/latency.py [--runs 15]

Both commands run with the same interpreter in the same run, interleaved, and the median
of ``--runs`` wall-clock times is printed with their ratio (issue 7: aim 2x, at worst 3x).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"


def wall_time(command: list[str], env: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=15)
    args = parser.parse_args()
    env = dict(os.environ, PYTHONPATH=str(SRC))
    with tempfile.TemporaryDirectory() as folder:
        subprocess.run([sys.executable, "-m", "camtip", "simulate", "--out", folder, "--seed", "1"],
                       check=True, env=env, stdout=subprocess.DEVNULL)
        commands = {
            'python -c "import numpy"': [sys.executable, "-c", "import numpy"],
            "camtip solve (12 lines)": [sys.executable, "-m", "camtip", "solve", f"{folder}/measurements.csv",
                                        "--setup", f"{folder}/setup.yaml"],
            "camtip solve --json": [sys.executable, "-m", "camtip", "solve", f"{folder}/measurements.csv",
                                    "--setup", f"{folder}/setup.yaml", "--json", f"{folder}/result.json"],
        }
        times: dict[str, list[float]] = {name: [] for name in commands}
        for name, command in commands.items():  # warm the file cache
            wall_time(command, env)
        for _ in range(args.runs):
            for name, command in commands.items():
                times[name].append(wall_time(command, env))
    base = statistics.median(times['python -c "import numpy"'])
    print(f"{'command':28s} {'median ms':>10s} {'min ms':>8s} {'ratio':>6s}   ({args.runs} runs, {sys.executable})")
    for name, values in times.items():
        median = statistics.median(values)
        print(f"{name:28s} {1e3 * median:10.1f} {1e3 * min(values):8.1f} {median / base:6.2f}")


if __name__ == "__main__":
    main()
