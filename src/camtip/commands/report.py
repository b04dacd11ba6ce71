"""The result's files of ``camtip solve`` and ``camtip handeye``: JSON, summary, report folder."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..calibration import CalibrationResult


def write_report(result: CalibrationResult, directory: str | Path):
    """Write the figures (PNG), ``report.md`` and ``report.html`` (figures embedded) of a calibration into
    ``directory``.

    Returns
    -------
    camtip.report.document.ReportFiles
        The paths written.
    """
    from ..report.document import write_report as write

    return write(result, directory)


def write_result(path: str | Path, result: CalibrationResult) -> None:
    """The result JSON (docs/formats.md), written atomically."""
    from ..io.result_json import write_result_json

    write_result_json(path, result)


def summary_text(result: CalibrationResult) -> str:
    """The human summary ``camtip solve`` and ``camtip handeye`` print."""
    from ..report.summary import format_summary

    return format_summary(result)


def report_file_names(folder: str | Path) -> list[str]:
    """The files a ``--report`` folder will hold (for :func:`check_outputs`); matplotlib checked first."""
    from .._extras import require
    from ..report.document import report_paths

    require("matplotlib", "report")
    return [path.name for path in report_paths(folder)]


def prepare_report_folder(folder: str | Path) -> None:
    from ..report.document import prepare_report_folder as prepare

    prepare(folder)
