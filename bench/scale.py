"""Time of a calibration against the number of measurements (issue 7: linear, 1e5 under 2 s).

    cd <repo> && PYTHONPATH=src python bench/scale.py [--sizes 1000 10000 20000 100000] [--repeat 3]

For each size: a simulated dataset (UR10e cell, 1% gross errors) written in the widget's
format; then the best of ``--repeat`` runs of ``read_measurements`` on it, of
``calibrate`` on what was read, and of the whole ``camtip solve`` path in-process
(``api.solve``: read setup + CSV, calibrate), with the time per measurement; last, one
run of the command line ``python -m camtip solve ... --json`` as a new process (start-up,
summary and result JSON included).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from camtip.api import solve
from camtip.calibration import calibrate
from camtip.io.setup_yaml import write_setup
from camtip.io.widget_csv import read_measurements, write_measurements
from camtip.simulate import Scenario, simulate


def best_time(function, repeat: int) -> tuple[float, object]:
    best, value = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        value = function()
        best = min(best, time.perf_counter() - start)
    return best, value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 20000, 100000])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"{'N':>7s} {'read CSV s':>10s} {'calibrate s':>11s} {'solve s':>8s} "
          f"{'us/meas (solve)':>15s} {'CLI --json s':>12s} {'outliers':>8s}")
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1] / "src"))
    with tempfile.TemporaryDirectory() as folder:
        for size in args.sizes:
            simulation = simulate(Scenario(measurements=size, gross_errors=size // 100),
                                  np.random.default_rng(size))
            csv, setup = Path(folder) / f"m{size}.csv", Path(folder) / f"s{size}.yaml"
            write_measurements(csv, simulation.measurements)
            write_setup(setup, simulation.setup)
            read_s, measurements = best_time(lambda: read_measurements(csv), args.repeat)
            calibrate_s, result = best_time(lambda: calibrate(measurements, simulation.setup), args.repeat)
            solve_s, _ = best_time(lambda: solve([csv], setup), args.repeat)
            command = [sys.executable, "-m", "camtip", "solve", str(csv), "--setup", str(setup),
                       "--json", str(Path(folder) / f"r{size}.json")]
            cli_s, _ = best_time(lambda: subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL), 1)
            print(f"{size:7d} {read_s:10.3f} {calibrate_s:11.3f} {solve_s:8.3f} "
                  f"{1e6 * solve_s / size:15.1f} {cli_s:12.3f} {len(result.diagnostics.outliers):8d}")


if __name__ == "__main__":
    main()
