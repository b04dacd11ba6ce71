"""Nothing lost: atomic writes, no partial file on failure, inputs never overwritten."""

from __future__ import annotations

import ast
import os
import stat
from pathlib import Path

import pytest

from camtip.errors import InputError, OutputError
from camtip.io import files
from camtip.io.files import atomic_write_text, check_outputs, comment_rows, keep_copy, read_text

pytestmark = pytest.mark.unit

SRC = Path(__file__).resolve().parents[1] / "src" / "camtip"


def test_atomic_write_replaces_the_whole_file(tmp_path):
    path = tmp_path / "out.txt"
    atomic_write_text(path, "first\n")
    atomic_write_text(path, "second\n")
    assert path.read_text() == "second\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


class Boom(RuntimeError):
    pass


def test_a_failure_mid_write_leaves_no_partial_file(tmp_path, monkeypatch):
    """The stream dies after half the text: no target, no temporary file."""
    real_fdopen = os.fdopen

    def failing_fdopen(*args, **kwargs):
        stream = real_fdopen(*args, **kwargs)
        real_write = stream.write

        def half_then_fail(text):
            real_write(text[: len(text) // 2])
            stream.flush()
            raise Boom("disk pulled out")
        stream.write = half_then_fail
        return stream

    monkeypatch.setattr(files.os, "fdopen", failing_fdopen)
    with pytest.raises(Boom):
        atomic_write_text(tmp_path / "result.json", "x" * 10_000)
    assert list(tmp_path.iterdir()) == []


def test_a_failure_mid_write_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "result.json"
    path.write_text("old result\n")

    def failing_replace(source, target):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files.os, "replace", failing_replace)
    with pytest.raises(InputError, match="No space left on device"):
        atomic_write_text(path, "new result\n")
    assert path.read_text() == "old result\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json"]


def test_an_interrupt_mid_write_leaves_no_partial_file(tmp_path, monkeypatch):
    monkeypatch.setattr(files.os, "fsync", lambda fd: (_ for _ in ()).throw(KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(tmp_path / "out.txt", "text")
    assert list(tmp_path.iterdir()) == []


def test_written_files_get_ordinary_permissions(tmp_path):
    """mkstemp makes 0600 files; a result must be as readable as any file the user writes."""
    umask = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "new.txt", "text")
        assert stat.S_IMODE((tmp_path / "new.txt").stat().st_mode) == 0o644
        existing = tmp_path / "existing.txt"
        existing.write_text("old")
        existing.chmod(0o640)
        atomic_write_text(existing, "new")
        assert stat.S_IMODE(existing.stat().st_mode) == 0o640
    finally:
        os.umask(umask)


def test_unwritable_targets_are_input_errors(tmp_path):
    with pytest.raises(InputError, match="folder does not exist"):
        atomic_write_text(tmp_path / "missing" / "out.txt", "text")
    with pytest.raises(InputError, match="is a directory"):
        atomic_write_text(tmp_path, "text")


def test_keep_copy_never_overwrites_a_copy(tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text("version 1")
    assert keep_copy(path).read_text() == "version 1"
    path.write_text("version 2")
    second = keep_copy(path)
    assert second.name == "robot.urdf.bak.1" and second.read_text() == "version 2"
    assert (tmp_path / "robot.urdf.bak").read_text() == "version 1"


def test_outputs_equal_to_inputs_are_refused(tmp_path):
    source = tmp_path / "m.csv"
    source.write_text("x")
    (tmp_path / "sub").mkdir()
    for same in (source, tmp_path / "sub" / ".." / "m.csv"):
        with pytest.raises(InputError, match="refusing to overwrite"):
            check_outputs({"--json": same}, [source])
    link = tmp_path / "link.csv"
    link.symlink_to(source)
    with pytest.raises(InputError, match="refusing to overwrite"):
        check_outputs({"--json": link}, [source])
    check_outputs({"--json": tmp_path / "result.json", "--csv": None}, [source])


def test_read_text_errors_name_the_line(tmp_path):
    path = tmp_path / "f.csv"
    path.write_bytes(b"line one\nline two\nthree \x00 four\n")
    with pytest.raises(InputError) as error:
        read_text(path)
    assert error.value.line == 3
    path.write_bytes("\ufeffline\r\nnext\r\n".encode())
    assert read_text(path) == "line\r\nnext\r\n"


def test_comment_rows_are_printable():
    assert comment_rows("a\x00b\nc\td\x1b") == ["a?b", "c\td?"]
    assert comment_rows(None) == [] and comment_rows("") == []


WRITE_CALLS = {"write_text", "write_bytes", "dump", "savetxt", "savefig", "to_csv"}


def _writes_outside_atomic(tree: ast.AST) -> list[int]:
    """Lines of calls that write a file directly: open(..., "w"/"a"/"x"), .write_text(), json.dump()..."""
    lines = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        name = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
        in_memory = bool(node.args) and isinstance(node.args[0], ast.Name) and node.args[0].id == "buffer"
        if name in WRITE_CALLS and not in_memory:  # rendering into an io.BytesIO named buffer is no file
            lines.append(node.lineno)
        if name == "open":
            modes = [a.value for a in node.args[1:2] if isinstance(a, ast.Constant)]
            modes += [k.value.value for k in node.keywords if k.arg == "mode" and isinstance(k.value, ast.Constant)]
            if any(isinstance(m, str) and set(m) & set("wax+") for m in modes):
                lines.append(node.lineno)
    return sorted(lines)


def test_every_writer_goes_through_atomic_write_text():
    """No module of the package writes a file but through files.atomic_write_text."""
    offenders = {}
    for path in SRC.rglob("*.py"):
        if path.name == "files.py" and path.parent.name == "io":
            continue
        lines = _writes_outside_atomic(ast.parse(path.read_text()))
        if lines:
            offenders[str(path.relative_to(SRC))] = lines
    assert offenders == {}


def test_the_scan_finds_direct_writes():
    tree = ast.parse("open(p, 'w').write(x)\nPath(p).write_text(x)\njson.dump(d, f)\nopen(p)\n")
    assert _writes_outside_atomic(tree) == [1, 2, 3]


def _tree(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


UNCREATABLE = Path("/proc/camtip-no-such-folder")
"""A folder no one can create, not even root (chmod does not stop root): /proc refuses new entries."""


def test_a_file_where_a_folder_is_expected_is_an_output_error(tmp_path):
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    with pytest.raises(OutputError, match=r"blocker is a file, not a folder") as info:
        atomic_write_text(blocker / "out.txt", "text")
    assert info.value.path == str(blocker / "out.txt")
    with pytest.raises(OutputError, match=r"cannot create the output folder: .*blocker is a file"):
        files.prepare_output_folder(blocker / "sub" / "deeper")
    with pytest.raises(OutputError, match=r"the output folder is a file"):
        files.check_output_folder(blocker)
    with pytest.raises(OutputError, match=r"is a directory"):
        files.check_output_file(tmp_path)
    assert _tree(tmp_path) == ["blocker"]


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs Linux /proc")
def test_a_folder_the_system_refuses_names_the_path_and_the_reason(tmp_path):
    with pytest.raises(OutputError, match=r"cannot create the report folder in /proc \(No such file") as info:
        files.prepare_output_folder(UNCREATABLE / "sub", "the report folder")
    assert info.value.path == str(UNCREATABLE / "sub")
    with pytest.raises(OutputError, match=r"cannot write \(No such file"):
        files.check_output_file("/proc/camtip-result.json")
    with pytest.raises(OutputError, match=r"cannot write \(No such file"):
        atomic_write_text("/proc/camtip-result.json", "text")


def test_output_checks_create_nothing(tmp_path):
    files.check_output_folder(tmp_path / "a" / "b")
    files.check_output_files(tmp_path / "r.json", None)
    assert _tree(tmp_path) == []
    assert files.prepare_output_folder(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert _tree(tmp_path) == ["a", "a/b"]  # no probe file left


def test_a_refused_folder_is_removed_again(tmp_path, monkeypatch):
    """mkdir succeeds but the folder refuses files (a full disk, say): the folders made are removed."""
    real = files._probe

    def refuse_inside(folder, path, message="cannot write"):
        if Path(folder) == tmp_path / "a" / "b":
            raise OutputError(f"{message} (No space left on device)", path=str(path))
        real(folder, path, message)

    monkeypatch.setattr(files, "_probe", refuse_inside)
    with pytest.raises(OutputError, match="No space left"):
        files.prepare_output_folder(tmp_path / "a" / "b")
    assert _tree(tmp_path) == []


def test_a_copy_that_cannot_be_kept_is_an_output_error(tmp_path, monkeypatch):
    path = tmp_path / "robot.urdf"
    path.write_text("model")

    def full_disk(source, target):
        Path(target).write_text("mo")  # a partial copy, then the failure
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("shutil.copy2", full_disk)
    with pytest.raises(OutputError, match=r"robot.urdf.bak: cannot keep a copy \(No space left on device\)"):
        keep_copy(path)
    assert _tree(tmp_path) == ["robot.urdf"]


def test_every_undecodable_byte_of_a_file_name_is_written_as_its_hex_escape(tmp_path):
    """The file system's escapes run from U+DC80 (byte 0x80) to U+DCFF (byte 0xff), both ends included;
    U+DC7F just below is not one (a lone surrogate of text) and stays an error."""
    name = os.fsdecode(b"a\x80b\xffc")
    atomic_write_text(tmp_path / "t.md", name)
    assert (tmp_path / "t.md").read_text(encoding="utf-8") == "a\\x80b\\xffc"
    with pytest.raises(UnicodeEncodeError):
        atomic_write_text(tmp_path / "u.md", "\udc7f")


def test_a_missing_input_folder_is_left_to_its_reader(tmp_path):
    """The output rule does not fail on an input folder that does not exist (the reader names it)."""
    assert files.input_folder_files(tmp_path / "missing") == []
    check_outputs({"--json": tmp_path / "out.json"}, input_folders=[tmp_path / "missing", None])
    assert not (tmp_path / "out.json").exists()
