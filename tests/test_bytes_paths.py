"""Issue 28 item 2: file and folder names that are not UTF-8 read through a buffer (cv2.imread crashed on them),
and OpenCV's own log lines silenced (camtip's one line says what went wrong)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.end_to_end

SRC = Path(__file__).resolve().parents[1] / "src"


def camtip(*args: str, **env: str) -> subprocess.CompletedProcess:
    """A new process: a crash inside OpenCV (SIGSEGV) must fail the test, not kill pytest."""
    return subprocess.run([sys.executable, "-m", "camtip", *args], capture_output=True, timeout=120,
                          env=dict(os.environ, PYTHONPATH=str(SRC), **env))


@pytest.fixture(scope="module")
def odd_folder(tmp_path_factory) -> Path:
    """Eye-to-hand images in a folder named ``dat\\xffa``, with one more image named ``x\\xff.png``."""
    pytest.importorskip("cv2")
    folder = tmp_path_factory.mktemp("names") / os.fsdecode(b"dat\xffa")
    run = camtip("simulate", "--eye-to-hand", "--images", "--out", str(folder), "--seed", "6", "--measurements", "10")
    assert run.returncode == 0, run.stderr
    shutil.copy(folder / "image-0.png", folder / os.fsdecode(b"x\xff.png"))
    return folder


def _flags() -> list[str]:
    sys.path.insert(0, str(SRC))
    from camtip.api import simulated_board_flags

    return simulated_board_flags()


def test_handeye_reads_a_folder_whose_name_is_not_utf8(odd_folder, tmp_path):
    result = tmp_path / os.fsdecode(b"r\xff.json")
    run = camtip("handeye", str(odd_folder), "--eye-to-hand", *_flags(), "--json", str(result))
    assert run.returncode == 0, (run.returncode, run.stderr)
    assert b"10 poses from " + os.fsencode(odd_folder) + b", 10 used" in run.stdout
    assert result.is_file()


def test_intrinsics_reads_a_file_whose_name_is_not_utf8(odd_folder, tmp_path):
    run = camtip("intrinsics", str(odd_folder), *_flags(), "--out", str(tmp_path / "o"))
    assert run.returncode == 0, (run.returncode, run.stderr)
    assert b"x\xff.png" in run.stdout  # the image is used and named as the file system holds it
    assert (tmp_path / "o" / "camera_info.yaml").is_file()


def test_corrupt_images_give_camtips_line_not_opencvs(tmp_path):
    """About 30 lines of OpenCV ``[ERROR] readHeader`` came before camtip's line."""
    pytest.importorskip("cv2")
    for k in range(4):
        (tmp_path / f"image-{k}.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"x" * 40)
    run = camtip("intrinsics", str(tmp_path), *_flags(), "--out", str(tmp_path / "o"))
    assert run.returncode == 2
    error = run.stderr.decode()
    assert error.startswith("camtip: error: ") and len(error.strip().splitlines()) == 1, error
    assert "ERROR" not in error and "WARN" not in error


def test_odd_names_are_printed_and_written_not_a_unicode_error(odd_folder, tmp_path):
    """A strict UTF-8 stdout (PYTHONIOENCODING=utf-8, or a locale without surrogate escapes) and report.md used to
    raise UnicodeEncodeError on the folder's name (exit 1): the terminal gets its bytes, the files ``\\xff``."""
    pytest.importorskip("matplotlib")
    report = tmp_path / os.fsdecode(b"rep\xff")
    run = camtip("handeye", str(odd_folder), "--eye-to-hand", *_flags(), "--report", str(report),
                 PYTHONIOENCODING="utf-8")
    assert run.returncode == 0, (run.returncode, run.stderr[-400:])
    assert os.fsencode(odd_folder) in run.stdout
    text = (report / "report.md").read_bytes().decode("utf-8")  # still UTF-8 text
    assert "dat\\xffa" in text


def test_a_text_file_keeps_odd_bytes_of_a_name_readable(tmp_path):
    sys.path.insert(0, str(SRC))
    from camtip.io.files import atomic_write_text

    atomic_write_text(tmp_path / "t.md", "image " + os.fsdecode(b"x\xff\xfe.png") + " ±\n")
    assert (tmp_path / "t.md").read_text(encoding="utf-8") == "image x\\xff\\xfe.png ±\n"
    with pytest.raises(UnicodeEncodeError):  # only the file system's escapes: a lone surrogate of text stays an error
        atomic_write_text(tmp_path / "u.md", "\ud800")
