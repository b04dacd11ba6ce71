"""File access shared by every reader and writer: clear errors in, atomic writes out."""

from __future__ import annotations

import codecs
import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path

from ..errors import InputError, OutputError
from .handeye_names import CONFIGURATION_PATTERN, DATASET_FILE, INTRINSICS_FILE_NAMES, POSE_PATTERN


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


def _undecodable_as_hex(error: UnicodeError) -> tuple[str, int]:
    """A byte of a file name that is not UTF-8 (Python's surrogate escape, U+DC80..U+DCFF) written as ``\\xNN``."""
    if not isinstance(error, UnicodeEncodeError):
        raise error
    bad = error.object[error.start:error.end]
    if not all(0xDC80 <= ord(c) <= 0xDCFF for c in bad):
        raise error
    return "".join(f"\\x{ord(c) - 0xDC00:02x}" for c in bad), error.end


codecs.register_error("camtip-hex", _undecodable_as_hex)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8, LF line ends) atomically: see :func:`atomic_write_bytes`.

    A file name in ``text`` that is not UTF-8 (``dat\\xffa``) is written with its odd bytes as ``\\xNN``: the
    file stays UTF-8 text.
    """
    atomic_write_bytes(path, text.encode("utf-8", errors="camtip-hex"))


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to a temporary file in the same folder, then rename it onto ``path``.

    A reader never sees a half-written file, and a failure leaves no result behind: the
    temporary file is flushed to disk (``fsync``) before the rename and removed on any
    error. The new file gets the mode of the file it replaces, or the umask's default.

    Raises
    ------
    OutputError
        When the folder does not exist, ``path`` is a directory, or the system refuses the
        write (permissions, full disk, read-only file system); nothing is left behind.
    """
    path = Path(path)
    _check_file_target(path)
    import tempfile  # here, not at the top: `camtip solve` without --json never needs it

    try:
        handle, temporary = tempfile.mkstemp(dir=_folder(path), prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise OutputError(f"cannot write ({_reason(exc)})", path=str(path)) from exc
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
            raise OutputError(f"cannot write ({_reason(exc)})", path=str(path)) from exc
        raise


def check_output_file(path: str | Path) -> None:
    """Check, before any work, that a file can be written at ``path``; nothing is left behind.

    Its folder must exist and accept a new file (a temporary probe, removed at once), and
    ``path`` must not be a directory.

    Raises
    ------
    OutputError
        Naming ``path`` and why it cannot be written.
    """
    path = Path(path)
    _check_file_target(path)
    _probe(_folder(path), path)


def check_output_files(*paths: str | Path | None) -> None:
    """:func:`check_output_file` for each path given (``None`` skipped), before any work."""
    for path in paths:
        if path is not None:
            check_output_file(path)


def check_output_folder(path: str | Path, what: str = "the output folder") -> None:
    """Check, before any work, that ``path`` is or can become a folder that accepts files.

    Nothing is created: the nearest existing ancestor must be a folder that accepts new
    entries (a temporary probe, removed at once).

    Raises
    ------
    OutputError
        Naming ``path`` and why it cannot be used (``what`` says which folder it is).
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{what} is a file", path=str(path), expected="a folder (created if needed)")
    ancestor = path
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise OutputError(f"cannot create {what}: {ancestor} is a file", path=str(path),
                          expected="a folder path (created if needed)")
    _probe(ancestor, path, f"cannot write into {what}" if ancestor == path else f"cannot create {what} in {ancestor}")


def prepare_output_folder(path: str | Path, what: str = "the output folder") -> Path:
    """Create the folder ``path`` if needed (with its parents) and check it accepts files.

    Returns
    -------
    Path
        The folder, ready to be written into.

    Raises
    ------
    OutputError
        Naming ``path`` and the system's reason; a folder created here is removed again.
    """
    path = Path(path)
    check_output_folder(path, what)
    created = [p for p in [path, *path.parents] if not p.exists()]
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create {what} ({_reason(exc)})", path=str(path)) from exc
    try:
        _probe(path, path, f"cannot write into {what}")
    except OutputError:
        for folder in created:  # innermost first
            try:
                folder.rmdir()
            except OSError:
                break
        raise
    return path


def _folder(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def _check_file_target(path: Path) -> None:
    folder = _folder(path)
    if not folder.is_dir():
        ancestor = folder
        while not ancestor.exists() and ancestor != ancestor.parent:
            ancestor = ancestor.parent
        if ancestor.exists() and not ancestor.is_dir():
            raise OutputError(f"cannot write: {ancestor} is a file, not a folder", path=str(path),
                              expected="a path in an existing folder")
        raise OutputError("cannot write: the folder does not exist", path=str(path),
                          expected="a path in an existing folder")
    if path.is_dir():
        raise OutputError("cannot write: is a directory", path=str(path), expected="a file path")


def _probe(folder: Path, path: Path, message: str = "cannot write") -> None:
    """Create and remove a temporary file in ``folder``: OutputError naming ``path`` if refused."""
    import tempfile

    try:
        handle, probe = tempfile.mkstemp(dir=folder, prefix=".camtip-probe-", suffix=".tmp")
    except OSError as exc:
        raise OutputError(f"{message} ({_reason(exc)})", path=str(path)) from exc
    os.close(handle)
    Path(probe).unlink(missing_ok=True)


def _reason(exc: OSError) -> str:
    """The system's reason for an OSError, in words (``strerror``, else the message)."""
    return exc.strerror or str(exc)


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
    """Copy ``path`` to ``path.bak`` (``.bak.1``, ... when taken) before it is overwritten.

    Raises
    ------
    OutputError
        When the copy cannot be written (nothing is left of it).
    """
    import shutil

    path = Path(path)
    backup = path.with_name(path.name + ".bak")
    number = 0
    while backup.exists():
        number += 1
        backup = path.with_name(f"{path.name}.bak.{number}")
    try:
        shutil.copy2(path, backup)
    except OSError as exc:
        backup.unlink(missing_ok=True)  # a partial copy is no backup
        raise OutputError(f"cannot keep a copy ({_reason(exc)})", path=str(backup)) from exc
    return backup


INPUT_FOLDER_FILE = re.compile(
    rf"^(?:{POSE_PATTERN}|{CONFIGURATION_PATTERN}|{'|'.join(map(re.escape, INTRINSICS_FILE_NAMES))}"
    r"|.+\.(?:png|jpe?g|bmp|tiff?))$", re.IGNORECASE)
"""The files of an input folder that camtip's folder readers read (hand-eye pose files, configurations,
intrinsics, images): an output may be a new file in such a folder, never one of these."""


def input_folder_files(folder: str | Path) -> list[Path]:
    """The files of ``folder`` that a folder reader reads (:data:`INPUT_FOLDER_FILE`); [] for no folder."""
    folder = Path(folder)
    try:
        return [entry for entry in folder.iterdir() if INPUT_FOLDER_FILE.match(entry.name) and entry.is_file()]
    except OSError:
        return []  # a missing folder is the reader's error, named there


def check_outputs(files: Mapping[str, str | Path | None], inputs: Iterable[str | Path | None] = (), *,
                  input_folders: Iterable[str | Path | None] = (),
                  folders: Mapping[str, tuple[str | Path | None, Iterable[str]]] | None = None) -> None:
    """The one rule of every command's outputs, checked before the first is written.

    No output may be one of the command's input files (a file it reads, or a file of an input
    folder that a folder reader reads: :func:`input_folder_files`; a new file into an input
    folder is fine), no two outputs may be the same file, and each must be writable.

    Parameters
    ----------
    files : mapping
        Option (for the message, e.g. ``"--json"``) to an output file; None where not asked.
    inputs : iterable of paths
        The files the command reads (None skipped).
    input_folders : iterable of paths
        The folders the command reads files from (None skipped).
    folders : mapping, optional
        Option to ``(folder, names)``: an output folder (created if needed) and the names of the
        files the command writes into it; None for a folder not asked.

    Raises
    ------
    InputError
        An output that names an input or another output.
    OutputError
        An output that cannot be written.
    """
    folders = {option: value for option, value in (folders or {}).items() if value[0] is not None}
    targets = [(option, Path(path)) for option, path in files.items() if path is not None]
    targets += [(f"{option} ({name})", Path(folder) / name) for option, (folder, names) in folders.items()
                for name in names]
    read = [Path(p) for p in inputs if p is not None]
    read += [file for folder in input_folders if folder is not None for file in input_folder_files(folder)]
    refuse_overwriting_inputs(targets, read)
    _refuse_same_outputs(targets)
    for option, path in targets:
        if option in files:
            check_output_file(path)
        elif path.is_dir():  # a file the command writes into an output folder
            raise OutputError("cannot write: is a directory", path=str(path), expected="a file path")
    for option, (folder, _) in folders.items():
        check_output_folder(folder, f"the {option} folder")


def refuse_overwriting_inputs(outputs: Iterable[tuple[str, Path]], inputs: Iterable[str | Path]) -> None:
    """Raise InputError when an output ``(option, path)`` is one of the input files.

    Files are compared by identity (device and inode), so a relative path, ``..``, a symbolic or
    a hard link to an input are caught; an output that does not exist yet is no input.
    """
    existing = [(option, output, _identity(output)) for option, output in outputs]
    existing = [item for item in existing if item[2] is not None]
    if not existing:
        return
    read = {_identity(path) for path in inputs}
    for option, output, identity in existing:
        if identity in read:
            hint = " (or --in-place, which keeps a .bak)" if option == "--write-urdf" else ""
            raise InputError(f"refusing to overwrite an input file with a result ({option})", path=str(output),
                             expected="an output path that is not an input of the command" + hint)


def _identity(path: str | Path) -> tuple[int, int] | None:
    """``(device, inode)`` of the file at ``path`` (links followed), None when there is none."""
    try:
        status = os.stat(path)
    except (OSError, ValueError):
        return None
    return status.st_dev, status.st_ino


def _refuse_same_outputs(outputs: list[tuple[str, Path]]) -> None:
    seen: dict[Path, str] = {}
    for option, path in outputs:
        key = path.resolve()
        if key in seen:
            raise InputError(f"{seen[key]} and {option} name the same file", path=str(path),
                             expected="a different file for each output")
        seen[key] = option


def refuse_stale_dataset(folder: str | Path, names: Iterable[str], option: str = "--out") -> None:
    """Refuse an output folder holding numbered dataset files
    (:data:`camtip.io.handeye_names.DATASET_FILE`) that this run does not replace.

    An earlier, larger dataset would otherwise leave its extra images and pose files beside the new
    ones, and a reader of the folder would mix the two.

    Raises
    ------
    InputError
        Naming the folder and the first stale files.
    """
    names = set(names)
    try:
        entries = [entry.name for entry in Path(folder).iterdir()]
    except OSError:
        return  # a new folder (or one the writer will name in its error)
    stale = sorted(name for name in entries if DATASET_FILE.match(name) and name not in names)
    if stale:
        shown = ", ".join(stale[:5]) + (f", ... ({len(stale) - 5} more)" if len(stale) > 5 else "")
        raise InputError(f"the {option} folder holds files of an earlier dataset that this run would not replace",
                         path=str(folder), expected="an empty or new folder, or one this run overwrites exactly "
                         "(the old files would mix with the new ones)", found=shown)
