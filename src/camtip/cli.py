"""The ``camtip`` command line: a thin layer over the commands of :mod:`camtip.commands` (:mod:`camtip.api`).

Exit status: 0 success (warnings allowed), 2 bad usage or bad input (one line naming the
file, the line and what is wrong; no result file left behind), 1 internal error; 3 for
``solve`` and ``handeye`` when the data do not determine the answer (the fit did not
converge, or it cannot be right: the summary and the JSON say so, and nothing is written to
the robot model), and for ``camtip verify --strict`` when the checks are not consistent with
the calibration.
"""

from __future__ import annotations

import argparse
import os
import sys


def _add_solve(subparsers) -> None:
    parser = subparsers.add_parser("solve", help="calibrate the camera and the tooltip from the widget's files")
    parser.add_argument("measurements", nargs="+", help="the widget's CSV files, read in order")
    parser.add_argument("--setup", required=True, help="setup YAML (hole, nominal tooltip and camera, noise)")
    parser.add_argument("--json", dest="json_path", help="also write the result JSON here")
    parser.add_argument("--cross-validate", action="store_true",
                        help="leave-one-out: predict each measurement by a calibration without it (RMS miss, mm)")
    parser.add_argument("--robot-poses", metavar="FILE", dest="robot_poses",
                        help="the robot pose of each line, in order: a plan JSON (camtip plan --poses --json), "
                             "its configurations CSV, or an end-effector pose CSV (tx,ty,tz,qx,qy,qz,qw)")
    _add_robot_flags(parser)
    parser.add_argument("--report", metavar="DIR",
                        help="also write figures (PNG), report.md and report.html (self-contained) into DIR")
    parser.set_defaults(run=_run_solve)


def _add_robot_flags(parser, handeye: bool = False) -> None:
    group = parser.add_argument_group("robot model out (the setup needs a robot_model section"
                                      + ("; the camera joint hangs from the end effector, with --eye-to-hand from "
                                         "the base or world link)" if handeye else ")"))
    group.add_argument("--write-urdf", metavar="OUT", help="a copy of the URDF with the camera "
                       + ("joint origin" if handeye else "and tooltip joint origins") + " calibrated (nothing else changes)")
    group.add_argument("--in-place", action="store_true", help="write the URDF over the input, keeping a .bak")
    group.add_argument("--accept-mismatch", action="store_true",
                       help="write the robot model even when the whole-fit test failed (a model_mismatch warning: "
                            "the data and the setup disagree); without it nothing is written then, exit status 3")
    group.add_argument("--write-camera-yaml", metavar="OUT", help="camera: {x, y, z, roll, pitch, yaw} of the camera joint")
    if not handeye:  # hand-eye calibrates no tooltip
        group.add_argument("--write-xacro-args", metavar="OUT", help="tip_offset_x/y/z:=.. relative to the model's "
                                                                     "tooltip")
    group.add_argument("--write-tf-command", metavar="OUT", help="a ROS 2 static_transform_publisher command line "
                       "(the camera joint's parent to its child)")
    if handeye:
        group.add_argument("--write-board-snippet", metavar="OUT",
                           help="the URDF joint of the board: fixed to the robot base (bMo), with --eye-to-hand on "
                                "the end effector (eMo)")


def _robot_files(args) -> list:
    """The robot-model outputs asked for (None where not asked; ``--in-place`` as words)."""
    urdf = getattr(args, "write_urdf", None) or (getattr(args, "in_place", False) and "the input URDF (--in-place)")
    return [urdf] + [getattr(args, name, None) for name in ("write_camera_yaml", "write_xacro_args",
                                                            "write_tf_command", "write_board_snippet")]


def _refuse_robot_files_without_a_model(args, result) -> None:
    """Robot-model outputs need the setup's robot_model: refused (exit 2) whether or not the data determine the
    answer, before any file is written."""
    from .errors import InputError

    asked = [path for path in _robot_files(args) if path]
    if asked and (result.setup is None or result.setup.robot is None):
        path = None if result.setup is None else result.setup.path
        raise InputError("the robot-model outputs need a robot model: the setup has no robot_model", path=path,
                         expected="a robot_model section in the setup (docs/solve.md), or no --write-* option",
                         found=", ".join(map(str, asked)))


def _robot_model_refusal(args, result) -> str | None:
    """Why no robot-model output may be written from ``result``; None when they may."""
    if not result.determined:
        return "the data do not determine the answer"
    if result.robot_model_withheld is not None and not getattr(args, "accept_mismatch", False):
        return result.robot_model_withheld
    return None


def _write_robot_files(args, result) -> list:
    """The robot-model outputs asked for, written only when :func:`_robot_model_refusal` allows them."""
    from .commands.robot_model import write_robot_model, write_robot_snippets

    if _robot_model_refusal(args, result) is not None:
        return []
    written = []
    if args.write_urdf or args.in_place:
        written.append(write_robot_model(result, args.write_urdf, in_place=args.in_place))
    snippets = dict(camera_yaml=args.write_camera_yaml, xacro_args=getattr(args, "write_xacro_args", None),
                    tf_command=args.write_tf_command)
    if getattr(args, "write_board_snippet", None):
        snippets["board_snippet"] = args.write_board_snippet
    if any(snippets.values()):
        written += write_robot_snippets(result, **snippets)
    return written


def _add_verify(subparsers) -> None:
    parser = subparsers.add_parser("verify", help="check lines taken after calibration: the miss at the tooltip")
    parser.add_argument("checks", nargs="+", help="the widget's CSV lines taken after calibration")
    parser.add_argument("--result", required=True, help="the result JSON written by camtip solve --json")
    parser.add_argument("--setup", required=True, help="the setup YAML of that calibration")
    parser.add_argument("--json", dest="json_path", help="also write the verification JSON here")
    parser.add_argument("--level", type=float, default=None,
                        help="chi-square quantile of the per-line and overall tests (default 0.99)")
    parser.add_argument("--strict", action="store_true",
                        help="exit with status 3 when the checks are not consistent with the calibration")
    parser.set_defaults(run=_run_verify)


def _add_simulate(subparsers) -> None:
    parser = subparsers.add_parser("simulate", help="write a simulated dataset with its ground truth")
    parser.add_argument("--out", required=True, help="folder for measurements.csv, setup.yaml, truth.json")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--measurements", type=int, help="number of measurements (default 12)")
    parser.add_argument("--spread", type=float, help="offsets within +-SPREAD m (default 0.06)")
    parser.add_argument("--layout", choices=["box", "plane", "line", "same"],
                        help="how the offsets are laid out (default box: 3D)")
    parser.add_argument("--tilt-deg", type=float, help="tilt of each orientation (default 25)")
    parser.add_argument("--gross-errors", type=int, help="measurements with a gross localisation error (default 0)")
    parser.add_argument("--noise-translation", type=float, nargs=3, metavar=("X", "Y", "Z"),
                        help="1-sigma localisation noise along the camera axes, m (default 0.003 0.001 0.001)")
    parser.add_argument("--noise-rotation", type=float,
                        help="1-sigma localisation rotation noise, rad (default 0.0035)")
    parser.add_argument("--resolution", type=float, help="slider step, m (default 0.001; 0: exact offsets)")
    parser.add_argument("--robot-poses", action="store_true",
                        help="also write the end-effector pose in the robot base (tag oMe) on every line")
    parser.add_argument("--eye-to-hand", action="store_true",
                        help="write eye-to-hand pose files instead (camera fixed in the cell, board on the flange): "
                             "pose_fPe_N.yaml, pose_cPo_N.yaml and truth.json, --measurements poses tilted by up to "
                             "--tilt-deg (the other options do not apply)")
    parser.add_argument("--images", action="store_true",
                        help="with --eye-to-hand: render the board as the fixed camera sees it (image-N.png, "
                             "camera.xml) instead of writing pose_cPo_N.yaml (needs OpenCV)")
    parser.add_argument("--plan", metavar="PLAN.json",
                        help="rehearse a plan instead: a touch plan (camtip plan --poses --json) gives the "
                             "widget lines at its configurations (measurements.csv); a board-view plan (camtip plan "
                             "--board-views) image-N.png, pose_fPe_N.yaml, pose_cPo_N.yaml, camera.xml and setup.yaml "
                             "at its stops; both with truth.json (the other options do not apply)")
    parser.set_defaults(run=_run_simulate)


def _add_board_flags(parser) -> None:
    """The target options (:func:`_board_from_args`) of ``handeye``, ``intrinsics`` and ``plan --board-views``."""
    parser.add_argument("--board", choices=["chessboard", "charuco", "circles", "aprilgrid", "marker"],
                        help="detect this target in the images")
    parser.add_argument("--board-size", metavar="CxR", help="inner corners (chessboard), squares (charuco) or "
                                                             "circles per row x rows (circles), e.g. 9x6")
    parser.add_argument("--square", type=float, metavar="M", help="chessboard, charuco: square side, m (e.g. 0.027)")
    parser.add_argument("--spacing", type=float, metavar="M", help="circles: the grid spacing, m (asymmetric: "
                                                                    "between rows; a row's circles are 2 M apart)")
    parser.add_argument("--asymmetric", action="store_true", help="circles: OpenCV's asymmetric circle grid")
    parser.add_argument("--marker-size", "--marker", dest="marker", type=float, metavar="M",
                        help="charuco: marker side; marker: the marker's side, m")
    parser.add_argument("--dictionary", help="charuco, marker: OpenCV's dictionary name, e.g. DICT_5X5_100")
    parser.add_argument("--marker-id", type=int, metavar="K", help="marker: the id of the marker (default: the "
                                                                   "one marker of the dictionary in each image)")
    parser.add_argument("--target", metavar="FILE", help="aprilgrid (or charuco): Kalibr's target YAML "
                                                         "(target_type, tagCols, tagRows, tagSize, tagSpacing)")


def _add_handeye(subparsers) -> None:
    parser = subparsers.add_parser("handeye", help="camera in the end effector from chessboard poses (ViSP files)")
    parser.add_argument("folder", help="folder of pose_fPe_%%d.yaml (or pose_rPe_%%d.yaml) and pose_cPo_%%d.yaml")
    parser.add_argument("--setup", help="optional setup YAML: localization_noise, robot_pose_noise, camera_nominal "
                                        "+ prior_std or robot_model (without: no prior, noise estimated)")
    parser.add_argument("--json", dest="json_path", help="also write the result JSON here")
    parser.add_argument("--report", metavar="DIR",
                        help="also write figures (PNG), report.md and report.html (self-contained) into DIR")
    parser.add_argument("--eye-to-hand", action="store_true",
                        help="the camera fixed in the cell, the board on the end effector: estimate the camera in "
                             "the robot base (bMc) and the board on the end effector (eMo), from pose files or "
                             "images (--board)")
    _add_robot_flags(parser, handeye=True)
    images = parser.add_argument_group("from the images (image-%d.png paired with the robot pose files; "
                                       "pose_cPo files are then ignored)")
    _add_board_flags(images)
    images.add_argument("--camera", dest="camera_path", metavar="FILE",
                        help="intrinsics: ViSP camera XML, ROS camera_info YAML or OpenCV YAML (default: the one "
                             "of FOLDER/camera.xml, camera_info.yaml, camera_opencv.yaml there is, two or more "
                             "refused; else calibrated from the images)")
    images.add_argument("--refine-intrinsics", action="store_true",
                        help="estimate the intrinsics (fx fy cx cy and the distortion of those given or calibrated "
                             "first) jointly with the hand-eye from every image's corners")
    images.add_argument("--out-intrinsics", metavar="DIR",
                        help="with --refine-intrinsics: write them into DIR (camera_info.yaml, camera_opencv.yaml, "
                             "and camera.xml when ViSP's model holds the distortion)")
    parser.set_defaults(run=_run_handeye)


def _add_intrinsics(subparsers) -> None:
    parser = subparsers.add_parser("intrinsics", help="the camera's intrinsics (pinhole, distortion) from board images")
    parser.add_argument("folder", help="folder of board images (.png, .jpg, ...; other files are ignored)")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="write camera_info.yaml (ROS), camera.xml (ViSP) and camera_opencv.yaml here")
    parser.add_argument("--rational", action="store_true",
                        help="OpenCV's rational model (k1 k2 p1 p2 k3 k4 k5 k6) instead of plumb_bob (k1 k2 p1 p2 k3)")
    parser.add_argument("--json", dest="json_path", help="also write the summary JSON here")
    parser.add_argument("--report", metavar="DIR", help="also write the coverage figure (coverage.png) into DIR")
    _add_board_flags(parser.add_argument_group("the board"))
    parser.set_defaults(run=_run_intrinsics, camera_path=None)


def _run_intrinsics(args) -> int:
    from .commands.intrinsics import (INTRINSICS_FILES, intrinsics, intrinsics_text, write_intrinsics,
                                      write_intrinsics_json, write_intrinsics_report)
    from .commands.outputs import check_outputs
    from .errors import InputError

    board = _board_from_args(args)
    if board is None:
        raise InputError("camtip intrinsics needs the board", expected="--board chessboard or charuco, "
                         "--board-size CxR and --square M", found="no --board")
    check_outputs({"--json": args.json_path}, [args.target], input_folders=[args.folder],
                  folders={"--out": (args.out, INTRINSICS_FILES), "--report": (args.report, ["coverage.png"])})
    result = intrinsics(args.folder, board, rational=args.rational)
    write_intrinsics(result, args.out)
    if args.report:
        write_intrinsics_report(result, args.report)
    if args.json_path:
        write_intrinsics_json(args.json_path, result)
    print(intrinsics_text(result))
    for path in result.files + ([args.json_path] if args.json_path else []):
        print(f"wrote {path}")
    return 0


def _board_from_args(args):
    """The target of ``--board``, or None; options given without it are refused."""
    from .errors import InputError

    board_options = {"--board-size": args.board_size, "--square": args.square, "--spacing": args.spacing,
                     "--asymmetric": args.asymmetric or None, "--marker-size": args.marker,
                     "--dictionary": args.dictionary, "--marker-id": args.marker_id, "--target": args.target,
                     "--camera": getattr(args, "camera_path", None)}
    if args.board is None:
        given = [name for name, value in board_options.items() if value is not None]
        if given:
            raise InputError(f"{', '.join(given)} without --board",
                             expected="--board chessboard, charuco, circles, aprilgrid or marker", found="no --board")
        return None
    from .commands.boards import make_board

    return make_board(args.board, args.board_size, args.square, marker_m=args.marker, dictionary=args.dictionary,
                      spacing_m=args.spacing, asymmetric=args.asymmetric, marker_id=args.marker_id,
                      target_path=args.target)


def _run_handeye(args) -> int:
    from .commands.handeye import handeye, write_refined_intrinsics
    from .commands.intrinsics import INTRINSICS_FILES
    from .commands.outputs import check_outputs
    from .commands.report import write_result
    from .errors import InputError

    if args.out_intrinsics is not None and not args.refine_intrinsics:
        raise InputError("--out-intrinsics writes the refined intrinsics", expected="--refine-intrinsics with it",
                         found="--out-intrinsics alone")
    configuration = "eye_to_hand" if args.eye_to_hand else "eye_in_hand"
    _check_handeye_robot_files(args)
    check_outputs(_output_files(args), [args.camera_path, args.target], setups=[args.setup],
                  input_folders=[args.folder],
                  folders={**_report_outputs(args), "--out-intrinsics": (args.out_intrinsics, INTRINSICS_FILES)})
    result = handeye(args.folder, setup_path=args.setup, board=_board_from_args(args), camera_path=args.camera_path,
                     configuration=configuration, refine_intrinsics=args.refine_intrinsics)
    _refuse_robot_files_without_a_model(args, result)
    # before the JSON: a bad robot option leaves no result file; nothing when not determined
    written = _write_robot_files(args, result) if any(_robot_files(args)) else []
    if args.out_intrinsics and result.determined:
        written += write_refined_intrinsics(result, args.out_intrinsics)
    if args.json_path:  # files first, as for solve
        write_result(args.json_path, result)
    return _finish(args, result, written)


OUTPUT_OPTIONS = ("json_path", "write_urdf", "write_camera_yaml", "write_xacro_args", "write_tf_command",
                  "write_board_snippet")
"""The output files of ``solve`` and ``handeye`` (attributes of the parsed arguments)."""


def _output_files(args) -> dict:
    """Option to output file, for :func:`camtip.commands.outputs.check_outputs` (None where not given)."""
    return {"--" + name.replace("_path", "").replace("_", "-"): getattr(args, name, None) for name in OUTPUT_OPTIONS}


def _report_outputs(args) -> dict:
    """The ``--report`` folder and the files it will hold, for :func:`camtip.commands.outputs.check_outputs`."""
    if not args.report:
        return {}
    from .commands.report import report_file_names

    return {"--report": (args.report, report_file_names(args.report))}


def _check_handeye_robot_files(args) -> None:
    """The robot-model outputs of ``camtip handeye`` are refused (before solving) without a setup."""
    from .errors import InputError

    asked = [name for name, value in (("--write-urdf", args.write_urdf), ("--in-place", args.in_place),
                                      ("--write-camera-yaml", args.write_camera_yaml),
                                      ("--write-tf-command", args.write_tf_command),
                                      ("--write-board-snippet", args.write_board_snippet)) if value]
    if asked and not args.setup:
        raise InputError(f"{', '.join(asked)}: the robot model to write into is named by the setup",
                         expected="--setup SETUP.yaml with a robot_model section", found="no --setup")


NOT_DETERMINED_STATUS = 3
"""``solve`` and ``handeye``: the data do not determine the answer, or a robot-model output was asked of a result
with a ``model_mismatch`` warning without ``--accept-mismatch``; nothing went into the robot model."""


def _finish(args, result, written: list) -> int:
    """The report, the summary and the files written; exit 3 when the data do not determine the answer."""
    from .commands.report import summary_text, write_report

    if args.report:
        report = write_report(result, args.report)
        written += [report.document, report.page]
    print(summary_text(result))
    for path in written:
        print(f"wrote {path}")
    refusal = _robot_model_refusal(args, result)
    refused = [path for path in _robot_files(args) if path] if refusal is not None else []
    if refused:
        print(f"not written ({refusal}): " + ", ".join(map(str, refused)))
    if result.determined and not refused:
        return 0
    return NOT_DETERMINED_STATUS


def _run_solve(args) -> int:
    from .commands.outputs import check_outputs
    from .commands.report import prepare_report_folder, write_result
    from .commands.solve import solve

    # checked before solving: bad input must leave no result file behind
    check_outputs(_output_files(args), [*args.measurements, args.robot_poses], setups=[args.setup],
                  folders=_report_outputs(args))
    result = solve(args.measurements, args.setup, cross_validate=args.cross_validate,
                   robot_poses_path=args.robot_poses)
    _refuse_robot_files_without_a_model(args, result)
    if args.report:  # created before any file is written: a folder refused now leaves nothing
        prepare_report_folder(args.report)
    # before the JSON: a bad robot option leaves no result file; nothing when not determined
    written = _write_robot_files(args, result)
    if args.json_path:  # files first: a closed pipe on stdout must not lose them
        write_result(args.json_path, result)
    return _finish(args, result, written)


INCONSISTENT_STATUS = 3
"""``camtip verify --strict``: the checks ran but do not agree with the calibration."""


def _run_verify(args) -> int:
    from .commands.outputs import check_outputs
    from .commands.verify import verification_text, verify, write_verification
    from .errors import InputError

    if args.level is not None and not 0.0 < args.level < 1.0:
        raise InputError("bad --level", expected="a probability strictly between 0 and 1", found=str(args.level))
    check_outputs({"--json": args.json_path}, [*args.checks, args.result], setups=[args.setup])
    verification = verify(args.checks, args.result, args.setup, level=args.level)
    if args.json_path:  # files first, as for solve
        write_verification(args.json_path, verification)
    print(verification_text(verification))
    return INCONSISTENT_STATUS if args.strict and not verification.consistent else 0


SIMULATION_DEFAULTS = {"measurements": 12, "spread": 0.06, "layout": "box", "tilt_deg": 25.0, "gross_errors": 0,
                       "noise_translation": [0.003, 0.001, 0.001], "noise_rotation": 0.0035, "resolution": 0.001}
"""``camtip simulate``'s scenario options when not given (None in the parser, so that ``--plan`` can refuse them)."""


def _refuse_scenario_options_with_a_plan(args) -> None:
    """``simulate --plan``: the plan fixes the stops and the noise; a scenario option would be ignored."""
    from .errors import InputError

    given = [f"--{name.replace('_', '-')}" for name in SIMULATION_DEFAULTS if getattr(args, name) is not None]
    given += [flag for flag, on in (("--robot-poses", args.robot_poses), ("--eye-to-hand", args.eye_to_hand),
                                    ("--images", args.images)) if on]
    if given:
        raise InputError(f"{', '.join(given)} do not apply to simulate --plan", path=args.plan,
                         expected="simulate --plan PLAN.json --out DIR [--seed N] (the plan gives the stops and "
                                  "the noise)", found=" ".join(given))


def _run_simulate(args) -> int:
    import numpy as np

    from .commands.simulate import simulate_to_directory, simulation_inputs
    from .errors import InputError

    if args.plan is not None:
        from .commands.simulate import simulate_plan, simulated_plan_text

        _refuse_scenario_options_with_a_plan(args)
        print(simulated_plan_text(simulate_plan(args.plan, args.out, seed=args.seed), args.plan))
        return 0
    for name, value in SIMULATION_DEFAULTS.items():
        if getattr(args, name) is None:
            setattr(args, name, value)
    if args.measurements < 1 or not 0 <= args.gross_errors <= args.measurements:
        raise InputError("bad simulation size", expected="--measurements >= 1 and 0 <= --gross-errors <= it",
                         found=f"{args.measurements} and {args.gross_errors}")
    if not (args.resolution >= 0 and args.spread >= 0):  # also refuses nan
        raise InputError("bad simulation parameters", expected="--resolution >= 0 and --spread >= 0",
                         found=f"{args.resolution} and {args.spread}")
    if args.images and not args.eye_to_hand:
        raise InputError("--images renders eye-to-hand board images", expected="--eye-to-hand --images",
                         found="--images without --eye-to-hand")
    if args.eye_to_hand:
        from .commands.simulate import simulate_eye_to_hand_to_directory

        truth = simulate_eye_to_hand_to_directory(args.out, seed=args.seed, poses=args.measurements,
                                                  tilt_rad=np.deg2rad(args.tilt_deg), images=args.images)
        files = "pose_fPe_N.yaml, image-N.png, camera.xml" if args.images else "pose_fPe_N.yaml, pose_cPo_N.yaml"
        print(f"wrote {args.measurements} poses ({files}) and {truth}")
        if args.images:
            from .commands.simulate import simulated_board_flags

            print(f"next: camtip handeye {args.out} --eye-to-hand " + " ".join(simulated_board_flags()))
        return 0
    scenario, setup = simulation_inputs(args.measurements, args.spread, args.layout, np.deg2rad(args.tilt_deg),
                                        args.gross_errors, robot_poses=args.robot_poses,
                                        noise_translation_m=args.noise_translation,
                                        noise_rotation_rad=args.noise_rotation, resolution_m=args.resolution)
    files = simulate_to_directory(args.out, seed=args.seed, scenario=scenario, setup=setup)
    print(f"wrote {files.measurements}, {files.setup} and {files.truth}")
    return 0


PLAN_PROCEDURE = """\
robot poses (--poses N; the setup needs robot_model and plan_poses):
  1. camtip plan --setup SETUP --poses 4 --json plan.json --out configurations.csv
     N end-effector poses with the nominal tooltip at the hole, tilted within
     plan_poses.max_tilt_deg and turned about the tooltip axis, chosen for the
     smallest predicted camera uncertainty; each reached by joint values within
     the URDF's limits (configurations.csv: joint names, then one row per pose, rad).
  2. Run the configurations on the robot, in order: --urscript, --trajectory or
     --waypoints write the motion from the start through every stop and back,
     checked against the setup's cell (limits, camera view, the part's plane,
     obstacles, collisions).
  3. At each, align the tooltip with the hole with the widget and save one line.
  4. camtip solve LINES.csv --setup SETUP --robot-poses plan.json
     (or --robot-poses configurations.csv): line i was taken at pose i.
  If aligning moved the robot away from the configuration, record the pose at
  each save and give that instead (a CSV tx,ty,tz,qx,qy,qz,qw, end effector in
  the robot base). See docs/plan-poses.md.

offsets (without --poses): a D-optimal design of the widget's offsets, or the
predicted ± of given offsets (--offsets)."""


def _add_plan(subparsers) -> None:
    parser = subparsers.add_parser("plan", help="before measuring: plan the robot poses (--poses), or predict the "
                                                "± of given offsets or propose a D-optimal design",
                                   epilog=PLAN_PROCEDURE, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--setup", required=True, help="setup YAML (hole, nominal tooltip and camera, noise)")
    parser.add_argument("--poses", type=int, metavar="N", help="plan N robot poses (needs robot_model and "
                                                               "plan_poses in the setup)")
    parser.add_argument("--board-views", type=int, metavar="N",
                        help="plan N views of the calibration board for camtip handeye (needs robot_model and "
                             "board_views in the setup, and --board, --board-size, --square)")
    _add_board_flags(parser.add_argument_group("the board of --board-views (as camtip handeye --board)"))
    parser.add_argument("--out", dest="out_path", metavar="FILE",
                        help="with --poses or --board-views: write the configurations CSV (joint names, one row "
                             "per stop, rad)")
    parser.add_argument("--measurements", type=int, help="size of the proposed design (default 4)")
    parser.add_argument("--offsets", help="predict for these offsets instead (CSV: dx,dy,dz in m, a header "
                                          "x_mm,y_mm,z_mm, or the widget's lines)")
    parser.add_argument("--tilt-deg", type=float, default=None, help="tilt of the tool at each measurement "
                                                                     "(default 25)")
    parser.add_argument("--json", dest="json_path", help="write the plan JSON here")
    parser.add_argument("--urscript", metavar="FILE", help="with --poses or --board-views: write the motion as a UR program "
                                                          "(movej/movel, a popup at each stop)")
    parser.add_argument("--trajectory", metavar="FILE", help="with --poses or --board-views: write the motion as a ROS "
                                                            "trajectory_msgs/JointTrajectory (YAML)")
    parser.add_argument("--waypoints", metavar="FILE", help="with --poses or --board-views: write the motion's waypoints (CSV: "
                                                           "joint names, kind, stop, move, time_s)")
    parser.add_argument("--csv", dest="csv_path", help="write the operator's CSV (slider values, mm) here")
    parser.add_argument("--seed", type=int, default=0, help="with --poses: seed of the random starts and of the "
                                                            "random comparison (default 0)")
    parser.set_defaults(run=_run_plan)


def _run_board_views(args) -> int:
    from .commands.plan_board_views import board_view_plan_text, plan_board_views
    from .errors import InputError

    if args.poses is not None:
        raise InputError("--poses and --board-views are two plans", expected="one of them", found="both")
    board = _board_from_args(args)
    if board is None:
        raise InputError("--board-views needs the board", expected="--board chessboard --board-size 9x6 --square "
                                                                   "0.027 (as camtip handeye --board)",
                         found="no --board")
    result = plan_board_views(args.setup, args.board_views, board, json_path=args.json_path,
                              out_path=args.out_path, seed=args.seed, urscript_path=args.urscript,
                              trajectory_path=args.trajectory, waypoints_path=args.waypoints)
    print(board_view_plan_text(result, json_path=args.json_path, out_path=args.out_path))
    _print_written(args.urscript, args.trajectory, args.waypoints)
    return 0


def _print_written(*paths) -> None:
    for path in paths:
        if path:
            print(f"wrote {path}")


def _offset_options(args) -> list[str]:
    """The options of the offset design given (refused with a robot plan)."""
    return [name for name, value in (("--measurements", args.measurements), ("--offsets", args.offsets),
                                     ("--csv", args.csv_path), ("--tilt-deg", args.tilt_deg)) if value is not None]


def _run_plan(args) -> int:
    import math

    from .errors import InputError

    if args.board_views is not None:
        if _offset_options(args):
            raise InputError("--board-views plans board views; " + ", ".join(_offset_options(args)) + " belong to "
                             "the offset design", expected="--board-views with --board options, --json, --out, "
                             "--seed", found=" ".join(_offset_options(args)))
        return _run_board_views(args)
    if args.board is not None or args.board_size is not None or args.square is not None:
        raise InputError("--board belongs to --board-views", expected="--board-views N with --board",
                         found="--board options without --board-views")
    if args.poses is not None:
        offset_options = [name for name, value in (("--measurements", args.measurements), ("--offsets", args.offsets),
                                                   ("--csv", args.csv_path), ("--tilt-deg", args.tilt_deg))
                          if value is not None]
        if offset_options:
            raise InputError("--poses plans robot poses; " + ", ".join(offset_options) + " belong to the offset "
                             "design", expected="--poses with --json/--out/--seed only (the tilt limit is the "
                             "setup's plan_poses.max_tilt_deg)", found=" ".join(offset_options))
        from .commands.plan_poses import plan_poses, pose_plan_text

        result = plan_poses(args.setup, args.poses, json_path=args.json_path, out_path=args.out_path, seed=args.seed,
                            urscript_path=args.urscript, trajectory_path=args.trajectory,
                            waypoints_path=args.waypoints)
        print(pose_plan_text(result, json_path=args.json_path, out_path=args.out_path))
        _print_written(args.json_path, args.out_path, args.urscript, args.trajectory, args.waypoints)
        return 0
    for option, value in (("--out", args.out_path), ("--urscript", args.urscript), ("--trajectory", args.trajectory),
                          ("--waypoints", args.waypoints)):
        if value is not None:
            raise InputError(f"{option} writes a file of a robot plan", expected=f"--poses N or --board-views N "
                             f"with {option}", found=f"{option} without --poses or --board-views")
    from .commands.plan import plan, plan_text

    result = plan(args.setup, measurements=args.measurements, offsets_path=args.offsets,
                  tilt_rad=None if args.tilt_deg is None else math.radians(args.tilt_deg), json_path=args.json_path,
                  csv_path=args.csv_path)
    print(plan_text(result))
    return 0


def _add_extract(subparsers) -> None:
    from .model import StopCriteria  # not the api: the parser of every command is built

    default = StopCriteria()
    parser = subparsers.add_parser(
        "extract", help="hand-eye pose pairs, robot poses and images from a ROS 1 or ROS 2 bag: one per stop")
    parser.add_argument("bag", help="a ROS 1 .bag file, or a ROS 2 bag folder (sqlite3 or mcap)")
    parser.add_argument("--base", required=True, help="tf frame of the robot base")
    parser.add_argument("--end-effector", required=True, help="tf frame of the end effector")
    parser.add_argument("--pose-topic", help="the target in the camera (cMo): geometry_msgs PoseStamped, "
                                             "PoseWithCovarianceStamped or TransformStamped")
    parser.add_argument("--image-topic", help="sensor_msgs Image or CompressedImage: the sharpest still frame "
                                              "of each stop is written as image-k.png")
    parser.add_argument("--camera-info-topic", help="sensor_msgs CameraInfo (default: <image namespace>/camera_info)")
    parser.add_argument("--out", required=True, help="folder for the files (created; must hold no extracted files)")
    parser.add_argument("--eye-to-hand", action="store_true",
                        help="the camera fixed in the cell, the pose topic the board on the flange in the camera frame "
                             "(the same files; then camtip handeye --eye-to-hand)")
    group = parser.add_argument_group("stops (the end effector still)")
    group.add_argument("--max-speed", type=float, default=default.max_speed,
                       help=f"m/s between tf samples (default {default.max_speed:g})")
    group.add_argument("--max-angular-speed", type=float, default=default.max_angular_speed,
                       help=f"rad/s between tf samples (default {default.max_angular_speed:g})")
    group.add_argument("--min-stop", type=float, default=default.min_duration,
                       help=f"shortest stop, s (default {default.min_duration:g})")
    group.add_argument("--margin", type=float, default=default.margin,
                       help=f"s not used at each end of a stop (default {default.margin:g})")
    group.add_argument("--max-gap", type=float, default=default.max_gap,
                       help=f"tf samples farther apart than this, s, are not still (default {default.max_gap:g})")
    group.add_argument("--max-drift", type=float, default=default.max_drift,
                       help=f"m a robot pose of a stop may lie from their mean (default {default.max_drift:g})")
    group.add_argument("--max-drift-angle", type=float, default=default.max_drift_angle,
                       help=f"rad a robot pose of a stop may turn from their mean (default {default.max_drift_angle:g})")
    parser.set_defaults(run=_run_extract)


def _run_extract(args) -> int:
    from .commands.extract import extract, extract_text
    from .model import StopCriteria

    criteria = StopCriteria(args.max_speed, args.max_angular_speed, args.min_stop, args.margin, args.max_gap,
                            args.max_drift, args.max_drift_angle)
    result = extract(args.bag, base=args.base, end_effector=args.end_effector, pose_topic=args.pose_topic,
                     image_topic=args.image_topic, camera_info_topic=args.camera_info_topic, out=args.out,
                     criteria=criteria, configuration="eye_to_hand" if args.eye_to_hand else "eye_in_hand")
    print(extract_text(result))
    return 0


def _add_collect(subparsers) -> None:
    parser = subparsers.add_parser("collect", help="run a board-view plan on the robot and record the hand-eye folder")
    parser.add_argument("plan", help="the JSON of camtip plan --board-views N --json")
    parser.add_argument("--robot", required=True, help="sim (camtip's simulated arm) or ur:HOST (a UR arm, ur-rtde)")
    parser.add_argument("--camera", required=True,
                        help="sim, opencv:N (cv2.VideoCapture), realsense[:SERIAL] (pyrealsense2) or folder:PATH "
                             "(the newest image a grabber writes there)")
    parser.add_argument("--out", required=True, help="the hand-eye folder to write (created if needed)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulation (sim; default 0)")
    parser.add_argument("--resume", action="store_true", help="continue the collection in --out from its first "
                                                              "missing stop")
    parser.add_argument("--speed", type=float, help="factor of the cell's joint speed, 0 < speed <= 1 (default 0.25 on "
                                                    "a real robot, 1 in simulation)")
    parser.add_argument("--yes", action="store_true", help="move a real robot without asking first (scripts)")
    parser.add_argument("--setup", help="the setup the plan was made from (default: the plan's setup key)")
    parser.add_argument("--calibrate", action="store_true", help="then run the camtip handeye line on the folder")
    parser.add_argument("--sim-kinematic-errors", action="store_true",
                        help="test option of --robot sim: the simulated UR10e has kinematic errors (truth.json)")
    parser.add_argument("--sim-occlude", default="", metavar="N,M",
                        help="test option of --camera sim: hide half of the board at these stops")
    parser.set_defaults(run=_run_collect)


def _confirm_first_move(question: str) -> bool:
    """Ask on the terminal; without one, exit 2 saying to pass --yes."""
    from .errors import InputError

    if sys.stdin is None or not sys.stdin.isatty():
        raise InputError("no terminal to confirm the robot's first move", expected="--yes to move without asking",
                         found="standard input is not a terminal")
    return input(f"{question} [y/N] ").strip().lower() in ("y", "yes")


def _run_collect(args) -> int:
    from .collect.command import collect, collect_text
    from .errors import InputError

    try:
        occlude = [int(n) for n in args.sim_occlude.split(",") if n.strip()]
    except ValueError as exc:
        raise InputError("bad --sim-occlude", expected="stop numbers N,M,...", found=repr(args.sim_occlude)) from exc
    confirm = (lambda question: True) if args.yes else _confirm_first_move
    result = collect(args.plan, robot=args.robot, camera=args.camera, out=args.out, seed=args.seed,
                     resume=args.resume, speed=args.speed, confirm=confirm, setup_path=args.setup,
                     sim_occlude=occlude, sim_kinematic_errors=args.sim_kinematic_errors,
                     progress=lambda line: print(line, flush=True))
    print(collect_text(result))
    if not args.calibrate:
        return 0
    if not result.taken:
        raise InputError("--calibrate: no stop was taken", path=str(args.out), expected="complete stops",
                         found="none")
    print(f"\n$ {result.handeye_command}", flush=True)
    return main(result.handeye_arguments[1:])


class _Parser(argparse.ArgumentParser):
    """argparse with its usage error in one line (the usage itself stays with ``--help``), exit status 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="camtip",
        description="Calibrate the pose of the camera (eMc: camera in the end-effector frame) and the "
                    "tooltip of a robot end effector from the calibration widget's measurements.")
    from . import __version__

    parser.add_argument("--version", action="version", version=f"camtip {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for add in (_add_solve, _add_simulate, _add_verify, _add_plan, _add_extract, _add_collect):
        add(subparsers)
    _add_handeye(subparsers)
    _add_intrinsics(subparsers)
    return parser


BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")
"""What OpenBLAS (numpy's BLAS in its wheels) reads, in this order, for its number of threads."""


def use_one_blas_thread() -> None:
    """Ask OpenBLAS for one thread, before numpy loads it, unless the user chose a number.

    camtip's matrices are 3x3 to 15x15: a pool of BLAS threads never pays off for them, and
    starting one (at ``import numpy``, one thread per core) is a large share of the start-up
    of ``camtip solve`` (docs/accuracy.md). No effect once numpy is loaded.
    """
    if "numpy" not in sys.modules and not any(name in os.environ for name in BLAS_THREAD_VARIABLES):
        os.environ["OPENBLAS_NUM_THREADS"] = "1"


def print_file_names_as_they_are() -> None:
    """A file name that is not UTF-8 (``dat\\xffa``) is printed as its bytes, never a UnicodeEncodeError."""
    for stream in (sys.stdout, sys.stderr):
        if getattr(stream, "errors", None) == "strict" and hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="surrogateescape")


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    use_one_blas_thread()
    print_file_names_as_they_are()
    from .errors import CamtipError, MissingDependencyError

    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except MissingDependencyError as exc:  # what needs the package is the command that runs (USES says what for)
        print(f"camtip {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_status
    except CamtipError as exc:
        print(f"camtip: error: {exc}", file=sys.stderr)
        return exc.exit_status
    except BrokenPipeError:  # `camtip solve ... | head`: the reader left, nothing is wrong
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # silences the flush at exit
        return 0
    except KeyboardInterrupt:
        print("camtip: interrupted", file=sys.stderr)
        return 130
    except Exception:  # noqa: BLE001 - the one place that turns a bug into exit status 1
        import traceback  # here: a run that goes well never needs it

        print("camtip: internal error (please report it with this trace):", file=sys.stderr)
        traceback.print_exc()
        return 1
