"""Issue 28 item 2: one safe YAML loader for the setup, target, camera_info and pose readers (its limits, its
numbers, its duplicate keys), and the fast path of the pose files that ViSP and camtip write."""

from __future__ import annotations

import time

import numpy as np
import pytest

from camtip import se3
from camtip.errors import InputError
from camtip.io import safe_yaml
from camtip.io.camera_model import read_intrinsics
from camtip.io.setup_yaml import read_setup
from camtip.io.target_yaml import read_target
from camtip.io.visp_yaml import _CANONICAL, read_pose_vector, write_pose_vector

pytestmark = pytest.mark.unit

BOMB = "\n".join(["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1]"]
                 + [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 10)]) + "\n"
"""Ten lines that expand to 9**10 (3.5e9) values."""

KALIBR = "target_type: 'aprilgrid'\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\ntagSpacing: 0.3\n"


@pytest.mark.parametrize("name, read", [("pose_fPe_0.yaml", read_pose_vector), ("target.yaml", read_target),
                                        ("camera_info.yaml", read_intrinsics), ("setup.yaml", read_setup)])
def test_an_alias_bomb_is_refused_at_once_by_every_reader(tmp_path, name, read):
    """Before: 5-27 s for a pose, target or camera_info file. 1 s leaves room for a loaded machine: the refusal
    itself takes milliseconds, the expansion it prevents minutes."""
    path = tmp_path / name
    path.write_text(BOMB)
    start = time.perf_counter()
    with pytest.raises(InputError, match="aliases expand to too many values") as error:
        read(path)
    assert time.perf_counter() - start < 1.0
    assert error.value.path == str(path)


def test_a_few_aliases_are_fine():
    document = safe_yaml.parse("a: &n [1, 2]\nb: *n\n", "x.yaml")
    assert document == {"a": [1, 2], "b": [1, 2]}


def test_a_duplicate_key_names_the_key_and_both_lines(tmp_path):
    """``tagCols`` twice: PyYAML kept the last, and the error then blamed the folder."""
    path = tmp_path / "target.yaml"
    path.write_text(KALIBR + "tagCols: 7\n")
    with pytest.raises(InputError) as error:
        read_target(path)
    assert error.value.path == str(path) and error.value.line == 6
    assert "duplicate key 'tagCols' (first on line 2)" in str(error.value)


def test_visp_small_numbers_are_numbers(tmp_path):
    """ViSP's C++ writes 1e-05 (no dot, as YAML 1.1 wants): read as the number, in both reading paths."""
    text = "rows: 6\ncols: 1\ndata:\n  - [1e-05]\n  - [0]\n  - [0.5]\n  - [-2E-3]\n  - [0]\n  - [1.5]\n"
    for variant in (text, "%YAML:1.0\n" + text, text.replace("\n", "\r\n")):  # fast path, YAML, YAML
        path = tmp_path / "pose_fPe_0.yaml"
        path.write_text(variant, newline="")
        pose = read_pose_vector(path)
        np.testing.assert_array_equal(pose[:3, 3], [1e-05, 0.0, 0.5])
        np.testing.assert_allclose(se3.log_so3(pose[:3, :3]), [-2e-3, 0.0, 1.5], rtol=1e-15, atol=0)


def test_a_huge_pose_value_names_the_file(tmp_path):
    """``1.0e+300`` used to fail deep in the estimation ("estimation failed numerically") without the file."""
    path = tmp_path / "pose_cPo_4.yaml"
    path.write_text("rows: 6\ncols: 1\ndata:\n  - [1.0e+300]\n  - [0]\n  - [0.5]\n  - [0]\n  - [0]\n  - [0]\n")
    with pytest.raises(InputError, match="out of any plausible range") as error:
        read_pose_vector(path)
    assert error.value.path == str(path)


def test_the_fast_path_reads_what_the_yaml_loader_reads(tmp_path):
    """Pose files as camtip writes them (every digit of repr) read bit for bit as the YAML loader reads them."""
    rng = np.random.default_rng(3)
    for k in range(50):
        pose = se3.exp_se3(rng.normal(size=6) * [1, 1, 1, 1, 1, 1] * 10.0 ** rng.integers(-8, 2))
        path = tmp_path / f"pose_fPe_{k}.yaml"
        write_pose_vector(path, pose, header=f"pose {k}\nsecond line")
        text = path.read_text()
        assert _CANONICAL.match(text)
        fast = read_pose_vector(path)
        path.write_text("%YAML:1.0\n" + text)  # not canonical: through the YAML loader
        assert not _CANONICAL.match(path.read_text())
        assert np.array_equal(fast, read_pose_vector(path))


@pytest.mark.parametrize("value", ["010", "0x1F", "1_000", ".nan", "1e5.0"])
def test_numbers_the_fast_path_does_not_know_go_through_yaml(value):
    """YAML 1.1 reads 010 as octal 8 and 1_000 as 1000; the fast path must not read them its own way."""
    text = f"rows: 6\ncols: 1\ndata:\n  - [{value}]\n" + "  - [0]\n" * 5
    assert not _CANONICAL.match(text)


@pytest.mark.parametrize("reader, name", [(read_intrinsics, "camera_opencv.yaml"), (read_pose_vector, "pose_cPo_1.yaml")])
def test_an_opencv_file_is_read_by_the_one_parser_with_its_lines_kept(tmp_path, reader, name):
    """safe_yaml.parse_opencv, shared by the camera and pose-vector readers: the %YAML:1.0 directive and the
    !!opencv-matrix tag are accepted, and an error below them names the file's own line."""
    path = tmp_path / name
    path.write_text("%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n  rows: 3\n  rows: 3\n")
    with pytest.raises(InputError) as info:
        reader(path)
    assert info.value.path == str(path) and info.value.line == 5 and "rows" in str(info.value)
    text = "%YAML:1.0\n---\npose: !!opencv-matrix\n  rows: 6\n  cols: 1\n  data: [0.1, 0.2, 0.3, 0.0, 0.0, 0.0]\n"
    path.write_text(text)
    if reader is read_pose_vector:
        assert np.allclose(reader(path)[:3, 3], [0.1, 0.2, 0.3])
