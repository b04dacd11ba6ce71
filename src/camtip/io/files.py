"""File access shared by every reader and writer: clear errors in, atomic writes out."""

from __future__ import annotations

import os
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
    if path.is_char_device() or path.is_block_device() or path.is_socket():
        # /dev/zero or /dev/urandom would be read until memory runs out; a pipe (<(...)) is fine
        raise error("is a device, not a file", path=str(path), expected="a file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise error(f"cannot be read ({exc.strerror})", path=str(path)) from exc
    zero = data.find(b"\x00")
    if zero >= 0:
        raise error("is not a text file", path=str(path), line=data[:zero].count(b"\n") + 1,
                    expected="UTF-8 text", found="binary data (a NUL byte)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise error("is not UTF-8 text", path=str(path), line=line, expected="UTF-8 text",
                    found=f"byte 0x{data[exc.start]:02x}") from exc
    return text


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8, LF line ends) atomically: see :func:`atomic_write_bytes`."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to a temporary file in the same folder, then rename it onto ``path``.

    A reader never sees a half-written file, and a failure leaves no result behind: the
    temporary file is flushed to disk (``fsync``) before the rename and removed on any
    error. The new file gets the mode of the file it replaces, or the umask's default.

    Raises
    ------
    InputError
        When the folder does not exist, ``path`` is a directory, or the system refuses the
        write (permissions, full disk); nothing is left behind.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError("cannot write: the folder does not exist", path=str(path))
    if path.is_dir():
        raise InputError("cannot write: is a directory", path=str(path), expected="a file path")
    import tempfile  # here, not at the top: `camtip solve` without --json never needs it

    try:
        handle, temporary = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise InputError(f"cannot write ({exc.strerror})", path=str(path)) from exc
    try:
        os.fchmod(handle, _mode_for(path))
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException as exc:
        Path(temporary).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise InputError(f"cannot write ({exc.strerror or exc})", path=str(path)) from exc
        raise


def _mode_for(path: Path) -> int:
    """Permission bits for a new ``path``: those of the file it replaces, else 0o666 minus the umask."""
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def comment_rows(header: str | None) -> list[str]:
    """The rows of a header comment, made safe for any text reader.

    Characters that are not printable (a NUL would make the file binary, YAML refuses
    control characters) become ``?``; each row of ``header`` is one row of the result.
    """
    if not header:
        return []
    return ["".join(c if c.isprintable() or c == "\t" else "?" for c in row) for row in header.splitlines()]


def keep_copy(path: str | Path) -> Path:
    """Copy ``path`` to ``path.bak`` (``.bak.1``, ... when taken) before it is overwritten."""
    import shutil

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
        if output is not None and (Path(output).resolve() in resolved or _same_file(output, inputs)):
            raise InputError("refusing to overwrite an input file with a result", path=str(output),
                             expected="an output path that is not an input")


def _same_file(output: str | Path, inputs: list[str | Path]) -> bool:
    """True when ``output`` exists and is the same file as an input (hard links included)."""
    for candidate in inputs:
        try:
            if os.path.samefile(output, candidate):
                return True
        except OSError:
            continue
    return False
