"""File access shared by every reader and writer: clear errors in, atomic writes out."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from ..errors import InputError


def read_text(path: str | Path, error: type[InputError] = InputError) -> str:
    """The text of a UTF-8 file (a byte-order mark is dropped, CRLF kept for splitlines).

    Raises
    ------
    InputError (or the subclass ``error``)
        For a missing file, a directory, an unreadable file or bytes that are not text.
    """
    path = Path(path)
    if not path.exists():
        raise error("no such file", path=str(path))
    if path.is_dir():
        raise error("is a directory", path=str(path), expected="a file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise error(f"cannot be read ({exc.strerror})", path=str(path)) from exc
    if b"\x00" in data:
        raise error("is not a text file", path=str(path), expected="UTF-8 text", found="binary data")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise error("is not UTF-8 text", path=str(path), line=line, expected="UTF-8 text",
                    found=f"byte 0x{data[exc.start]:02x}") from exc
    return text


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to a temporary file in the same folder, then rename it onto ``path``.

    A reader never sees a half-written file, and a failure leaves no result behind.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError("cannot write: the folder does not exist", path=str(path))
    handle, temporary = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w", encoding="utf-8", newline="\n") as stream:
            stream.write(text)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def keep_copy(path: str | Path) -> Path:
    """Copy ``path`` to ``path.bak`` (``.bak.1``, ... when taken) before it is overwritten."""
    path = Path(path)
    backup = path.with_name(path.name + ".bak")
    number = 0
    while backup.exists():
        number += 1
        backup = path.with_name(f"{path.name}.bak.{number}")
    shutil.copy2(path, backup)
    return backup


def refuse_overwriting_inputs(outputs: list[str | Path | None], inputs: list[str | Path]) -> None:
    """Raise InputError when an output path names one of the input files."""
    resolved = {Path(p).resolve() for p in inputs}
    for output in outputs:
        if output is not None and Path(output).resolve() in resolved:
            raise InputError("refusing to overwrite an input file with a result", path=str(output),
                             expected="an output path that is not an input")
