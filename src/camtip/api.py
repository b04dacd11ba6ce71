"""The library calls of the command line, one per command: what ``camtip`` does, callable from Python.

Each command lives in its own module of :mod:`camtip.commands` (``solve``, ``verify``, ``handeye``,
``intrinsics``, ``simulate``, ``plan``, ``plan_poses``, ``plan_board_views``, ``extract``, with
the setup, the robot-model outputs, the result's files, the board options and the output-path
checks that several share); ``camtip collect``'s in :mod:`camtip.collect.command`. This module
only re-exports their names, lazily (PEP 562): ``from camtip.api import solve`` imports
:mod:`camtip.commands.solve` and what it runs, not the other commands (tests/test_startup.py).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

_COMMANDS = {
    "setup": ("load_setup",),
    "solve": ("solve",),
    "verify": ("TOOLTIP_NOMINAL_AGREEMENT_M", "verify", "write_verification", "verification_text"),
    "robot_model": ("robot_outputs", "write_robot_model", "write_robot_snippets"),
    "handeye": ("load_handeye_setup", "handeye", "write_refined_intrinsics"),
    "boards": ("make_board", "handeye_command", "handeye_arguments"),
    "simulate": ("SimulatedFiles", "truth_to_dict", "simulate_to_directory", "SIMULATED_FILES", "SIMULATED_PART_STD",
                 "simulate_plan", "simulated_plan_text", "simulate_eye_to_hand_to_directory", "simulated_board_flags",
                 "RENDER_BLUR_PX", "RENDER_GREY_PER_PX", "RENDER_MAX_GREY", "simulate_board_view_plan_to_directory",
                 "write_board_view_folder_files", "write_board_view_truth", "simulation_inputs"),
    "plan": ("Plan", "plan", "plan_text"),
    "plan_poses": ("MAX_PLANNED_POSES", "plan_poses", "pose_plan_text"),
    "plan_board_views": ("MAX_BOARD_VIEWS", "BoardViewCompanions", "BOARD_VIEW_SETUP_KEYS", "plan_board_views",
                         "board_view_plan_text"),
    "intrinsics": ("MIN_SELF_CALIBRATION_VIEWS", "MIN_COVERAGE_CELLS", "INTRINSICS_FILES", "IntrinsicsResult",
                   "intrinsics", "write_intrinsics", "intrinsics_to_dict", "write_intrinsics_json",
                   "write_intrinsics_report", "intrinsics_text"),
    "extract": ("ExtractResult", "extract", "extract_text"),
    "outputs": ("check_outputs",),
    "report": ("write_result", "summary_text", "write_report", "report_file_names", "prepare_report_folder"),
}
"""The public names of each module of :mod:`camtip.commands`, re-exported here."""

_PACKAGE = {".collect.command": ("collect", "collect_text"),
            ".calibration": ("CalibrationResult", "calibrate"),
            ".errors": ("InputError", "NotDeterminedError"),
            ".model": ("LocalizationNoise", "Measurements", "Setup", "StopCriteria")}
"""``camtip collect``'s call (its package stands above commands/, whose folder writers it uses), and the names of
the package that the commands take and return, re-exported as before the commands moved."""

_LAZY = {name: f".commands.{module}" for module, names in _COMMANDS.items() for name in names}
_LAZY.update({name: module for module, names in _PACKAGE.items() for name in names})

__all__ = sorted(_LAZY)

if TYPE_CHECKING:
    from .commands.setup import load_setup
    from .commands.solve import solve
    from .commands.verify import TOOLTIP_NOMINAL_AGREEMENT_M, verification_text, verify, write_verification
    from .commands.robot_model import robot_outputs, write_robot_model, write_robot_snippets
    from .commands.handeye import handeye, load_handeye_setup, write_refined_intrinsics
    from .commands.boards import handeye_arguments, handeye_command, make_board
    from .commands.simulate import (RENDER_BLUR_PX, RENDER_GREY_PER_PX, RENDER_MAX_GREY, SIMULATED_FILES,
                                    SIMULATED_PART_STD, SimulatedFiles, simulate_board_view_plan_to_directory,
                                    simulate_eye_to_hand_to_directory, simulate_plan, simulate_to_directory,
                                    simulated_board_flags, simulated_plan_text, simulation_inputs, truth_to_dict,
                                    write_board_view_folder_files, write_board_view_truth)
    from .commands.plan import Plan, plan, plan_text
    from .commands.plan_poses import MAX_PLANNED_POSES, plan_poses, pose_plan_text
    from .commands.plan_board_views import (BOARD_VIEW_SETUP_KEYS, BoardViewCompanions, MAX_BOARD_VIEWS,
                                            board_view_plan_text, plan_board_views)
    from .commands.intrinsics import (INTRINSICS_FILES, IntrinsicsResult, MIN_COVERAGE_CELLS,
                                      MIN_SELF_CALIBRATION_VIEWS, intrinsics, intrinsics_text, intrinsics_to_dict,
                                      write_intrinsics, write_intrinsics_json, write_intrinsics_report)
    from .commands.extract import ExtractResult, extract, extract_text
    from .commands.outputs import check_outputs
    from .commands.report import prepare_report_folder, report_file_names, summary_text, write_report, write_result
    from .calibration import CalibrationResult, calibrate
    from .collect.command import collect, collect_text
    from .errors import InputError, NotDeterminedError
    from .model import LocalizationNoise, Measurements, Setup, StopCriteria


def __getattr__(name: str):
    """Import the module of ``name`` (:data:`_LAZY`) on first use and keep the name here."""
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(_LAZY[name], "camtip"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
