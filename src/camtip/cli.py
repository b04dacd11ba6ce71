"""The ``camtip`` command line: a thin layer over :mod:`camtip.api`.

Exit status: 0 success (warnings allowed), 2 bad usage or bad input (one line naming the
file, the line and what is wrong; no result file left behind), 1 internal error.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback


def _add_solve(subparsers) -> None:
    parser = subparsers.add_parser("solve", help="calibrate the camera and the tooltip from the widget's files")
    parser.add_argument("measurements", nargs="+", help="the widget's CSV files, read in order")
    parser.add_argument("--setup", required=True, help="setup YAML (hole, nominal tooltip and camera, noise)")
    parser.add_argument("--json", dest="json_path", help="also write the result JSON here")
    parser.set_defaults(run=_run_solve)


def _add_simulate(subparsers) -> None:
    parser = subparsers.add_parser("simulate", help="write a simulated dataset with its ground truth")
    parser.add_argument("--out", required=True, help="folder for measurements.csv, setup.yaml, truth.json")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--measurements", type=int, default=12, help="number of measurements (default 12)")
    parser.add_argument("--spread", type=float, default=0.06, help="offsets within +-SPREAD m (default 0.06)")
    parser.add_argument("--layout", choices=["box", "plane", "line", "same"], default="box",
                        help="how the offsets are laid out (default box: 3D)")
    parser.add_argument("--tilt-deg", type=float, default=25.0, help="tilt of each orientation (default 25)")
    parser.add_argument("--gross-errors", type=int, default=0, help="measurements with a gross localisation error")
    parser.add_argument("--noise-translation", type=float, nargs=3, metavar=("X", "Y", "Z"),
                        default=[0.003, 0.001, 0.001], help="1-sigma localisation noise along the camera axes, m")
    parser.add_argument("--noise-rotation", type=float, default=0.0035, help="1-sigma localisation rotation noise, rad")
    parser.add_argument("--resolution", type=float, default=0.001, help="slider step, m (default 0.001)")
    parser.set_defaults(run=_run_simulate)


def _run_solve(args) -> int:
    from .api import solve
    from .io.files import refuse_overwriting_inputs
    from .io.result_json import write_result_json
    from .report.summary import format_summary

    refuse_overwriting_inputs([args.json_path], [*args.measurements, args.setup])
    result = solve(args.measurements, args.setup)
    if args.json_path:  # first: a closed standard output must not lose the result
        write_result_json(args.json_path, result)
    print(format_summary(result))
    return 0


def _run_simulate(args) -> int:
    import numpy as np

    from .api import simulate_to_directory
    from .errors import InputError
    from .model import LocalizationNoise
    from .simulate import Scenario, cell_setup

    if args.measurements < 1 or not 0 <= args.gross_errors <= args.measurements:
        raise InputError("bad simulation size", expected="--measurements >= 1 and 0 <= --gross-errors <= it",
                         found=f"{args.measurements} and {args.gross_errors}")
    if args.resolution <= 0 or args.spread < 0:
        raise InputError("bad simulation parameters", expected="--resolution > 0 and --spread >= 0",
                         found=f"{args.resolution} and {args.spread}")
    scenario = Scenario(args.measurements, args.spread, args.layout, np.deg2rad(args.tilt_deg), args.gross_errors)
    setup = cell_setup(localization_noise=LocalizationNoise(np.array(args.noise_translation), args.noise_rotation),
                       offset_resolution_m=args.resolution)
    files = simulate_to_directory(args.out, seed=args.seed, scenario=scenario, setup=setup)
    print(f"wrote {files.measurements}, {files.setup} and {files.truth}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="camtip",
        description="Calibrate the pose of the camera (eMc: camera in the end-effector frame) and the "
                    "tooltip of a robot end effector from the calibration widget's measurements.")
    from . import __version__

    parser.add_argument("--version", action="version", version=f"camtip {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for add in (_add_solve, _add_simulate):
        add(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    from .errors import CamtipError

    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except CamtipError as exc:
        print(f"camtip: error: {exc}", file=sys.stderr)
        return exc.exit_status
    except KeyboardInterrupt:
        print("camtip: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # standard output closed early (`| head`): no trace for that
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        print("camtip: standard output closed before the summary was printed", file=sys.stderr)
        return 1
    except Exception:  # noqa: BLE001 - the one place that turns a bug into exit status 1
        print("camtip: internal error (please report it with this trace):", file=sys.stderr)
        traceback.print_exc()
        return 1
