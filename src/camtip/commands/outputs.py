"""The output-path checks of every command: no input overwritten, no output twice."""

from __future__ import annotations


def check_outputs(files: dict, inputs=(), *, setups=(), input_folders=(), folders: dict | None = None) -> None:
    """The one rule of every command's outputs (:func:`camtip.io.files.check_outputs`), before the first is written.

    ``setups``: setup files read by the command; the files they name (robot model, intrinsics) count
    as inputs too.
    """
    from ..io.files import check_outputs as check
    from ..io.setup_yaml import referenced_files

    check(files, [*inputs, *(file for setup in setups for file in referenced_files(setup))],
          input_folders=input_folders, folders=folders)
