"""Time of a calibration against the number of measurements (issue 7: linear, 1e5 under 2 s), and of hand-eye
against the number of poses and images (issue 28: linear, 2000 poses within 10 s and 1 GB).

    cd <repo> && PYTHONPATH=src python bench/scale.py [--sizes 1000 10000 20000 100000] [--repeat 3]
        [--poses 20 200 2000] [--images 20 200]

For each size: a simulated dataset (UR10e cell, 1% gross errors) written in the widget's
format; then the best of ``--repeat`` runs of ``read_measurements`` on it, of
``calibrate`` on what was read, and of the whole ``camtip solve`` path in-process
(``api.solve``: read setup + CSV, calibrate), with the time per measurement; last, one
run of the command line ``python -m camtip solve ... --json`` as a new process (start-up,
summary and result JSON included).

Then hand-eye, each a new process ``python -m camtip handeye DIR --json`` timed from its start to its
end, with its peak resident memory (``os.wait4``'s ``ru_maxrss``): from ViSP pose files
(``pose_fPe_N.yaml``, ``pose_cPo_N.yaml`` of :func:`camtip.simulate.simulate_hand_eye`) at each of
``--poses``, and from board images (``camtip simulate --eye-to-hand --images``, then ``handeye
--eye-to-hand --board ...``) at each of ``--images`` (needs OpenCV; ``--images`` with no size skips it).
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
from camtip.io.visp_yaml import write_pose_vector
from camtip.io.widget_csv import read_measurements, write_measurements
from camtip.simulate import Scenario, simulate, simulate_hand_eye


def best_time(function, repeat: int) -> tuple[float, object]:
    best, value = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        value = function()
        best = min(best, time.perf_counter() - start)
    return best, value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="*", default=[1000, 10000, 20000, 100000])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--poses", type=int, nargs="*", default=[20, 200, 2000])
    parser.add_argument("--images", type=int, nargs="*", default=[20, 200])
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
        handeye_table(Path(folder), args.poses, args.images, env)


def run_measured(command: list[str], env: dict) -> tuple[float, float]:
    """Wall time (s) and peak resident memory (MB) of ``command`` run as a new process (its output dropped)."""
    start = time.perf_counter()
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(process.pid, 0)
    elapsed = time.perf_counter() - start
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode not in (0, 3):
        raise RuntimeError(f"{' '.join(command)} exited with {process.returncode}")
    return elapsed, usage.ru_maxrss / 1024  # Linux: kilobytes


def handeye_table(folder: Path, poses: list[int], images: list[int], env: dict) -> None:
    """``camtip handeye`` from pose files at each of ``poses`` and from images at each of ``images``."""
    print(f"\n{'hand-eye from':>14s} {'N':>5s} {'time s':>7s} {'peak RSS MB':>11s} {'ms/pose':>8s}")
    for count in poses:
        data = folder / f"poses{count}"
        data.mkdir()
        simulation = simulate_hand_eye(count, np.random.default_rng(count))
        for k in range(count):
            write_pose_vector(data / f"pose_fPe_{k}.yaml", simulation.bMe[k])
            write_pose_vector(data / f"pose_cPo_{k}.yaml", simulation.cMo[k])
        seconds, peak = run_measured([sys.executable, "-m", "camtip", "handeye", str(data), "--json",
                                      str(folder / f"poses{count}.json")], env)
        print(f"{'pose files':>14s} {count:5d} {seconds:7.2f} {peak:11.0f} {1e3 * seconds / count:8.2f}")
    from camtip.api import simulated_board_flags

    for count in images:
        data = folder / f"images{count}"
        subprocess.run([sys.executable, "-m", "camtip", "simulate", "--eye-to-hand", "--images", "--out", str(data),
                        "--seed", "6", "--measurements", str(count)], env=env, check=True, stdout=subprocess.DEVNULL)
        seconds, peak = run_measured([sys.executable, "-m", "camtip", "handeye", str(data), "--eye-to-hand",
                                      *simulated_board_flags(), "--json", str(folder / f"images{count}.json")], env)
        print(f"{'images':>14s} {count:5d} {seconds:7.2f} {peak:11.0f} {1e3 * seconds / count:8.2f}")


if __name__ == "__main__":
    main()
