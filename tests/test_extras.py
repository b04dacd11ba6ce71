"""An install sized to the use: each optional package comes with an extra, and a command
that needs a missing one exits 2 with one line naming the extra to install.

The missing package is simulated with ``sys.modules[name] = None`` (``import name`` then
raises ImportError), so these tests run in the full test venv.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

from camtip._extras import DEVICE_EXTRAS, USES, require
from camtip.cli import main
from camtip.errors import MissingDependencyError

pytestmark = pytest.mark.unit

ROOT = Path(__file__).resolve().parents[1]
UR10E = ROOT / "examples" / "ur10e"
ROBOT = ROOT / "examples" / "robot"
OPTIONAL = {"pinocchio": "robot", "matplotlib": "report", "cv2": "images", "rosbags": "bags",
            "rtde_control": "ur", "pyrealsense2": "realsense"}
"""Each optional module and the extra that installs it (pyproject.toml)."""


def _hide(monkeypatch, module: str) -> None:
    """Make ``import module`` (and its submodules) fail as if it were not installed."""
    for name in [m for m in sys.modules if m == module or m.startswith(module + ".")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, module, None)


def _one_line_error(capsys) -> str:
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1, error
    return error


def test_a_setup_with_a_robot_model_without_pinocchio_exits_2_naming_the_extra(monkeypatch, capsys, tmp_path):
    _hide(monkeypatch, "pinocchio")
    out = tmp_path / "result.json"
    status = main(["solve", str(ROBOT / "measurements.csv"), "--setup", str(ROBOT / "setup.yaml"), "--json", str(out)])
    error = _one_line_error(capsys)
    assert status == 2 and not out.exists()
    assert error.endswith("a robot model (robot_model in the setup) needs pinocchio: pip install 'camtip[robot]'")


def test_widget_lines_without_a_robot_model_need_no_extra(monkeypatch, capsys):
    for module in OPTIONAL:
        _hide(monkeypatch, module)
    assert main(["solve", str(UR10E / "measurements.csv"), "--setup", str(UR10E / "setup.yaml")]) == 0
    assert "Camera pose in the end-effector frame" in capsys.readouterr().out


def test_report_without_matplotlib_exits_2_before_writing_anything(monkeypatch, capsys, tmp_path):
    _hide(monkeypatch, "matplotlib")
    out, report = tmp_path / "result.json", tmp_path / "report"
    status = main(["solve", str(UR10E / "measurements.csv"), "--setup", str(UR10E / "setup.yaml"),
                   "--json", str(out), "--report", str(report)])
    assert status == 2 and "pip install 'camtip[report]'" in _one_line_error(capsys)
    assert not out.exists() and not report.exists()


def test_board_images_without_opencv_exit_2_naming_the_extra(monkeypatch, capsys, tmp_path):
    _hide(monkeypatch, "cv2")
    status = main(["handeye", str(tmp_path), "--board", "chessboard", "--board-size", "9x6", "--square", "0.027"])
    assert status == 2 and "needs OpenCV: pip install 'camtip[images]'" in _one_line_error(capsys)


@pytest.mark.parametrize("module, extra", OPTIONAL.items())
def test_require_names_the_extra_of_each_optional_module(monkeypatch, module, extra):
    _hide(monkeypatch, module)
    with pytest.raises(MissingDependencyError, match=rf"^{re.escape(USES[extra])} needs \w+: pip install 'camtip\[{extra}\]'$") as caught:
        require(module + ".sub" if module == "rosbags" else module, extra)
    assert caught.value.exit_status == 2


def test_a_missing_dependency_of_the_optional_module_is_named_too(monkeypatch):
    """An installed package that cannot import one of its own dependencies: the reason is in the message."""
    monkeypatch.setitem(sys.modules, "camtip_test_broken", None)
    monkeypatch.setattr("camtip._extras.import_module", lambda name: __import__("camtip_test_broken"))
    with pytest.raises(MissingDependencyError, match=r"needs matplotlib \(it cannot be imported: .*camtip_test_broken"):
        require("matplotlib", "report")


def test_require_returns_the_module_when_it_is_there():
    assert require("json", "report") is sys.modules["json"]


def test_every_optional_import_of_the_package_goes_through_require():
    """A plain ``import cv2`` somewhere in src/ would fail with a traceback where the extra is missing."""
    offenders = []
    for path in sorted((ROOT / "src" / "camtip").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
            offenders += [f"{path.relative_to(ROOT)}:{node.lineno}: {name}" for name in names
                          if name.partition(".")[0] in OPTIONAL]
    assert offenders == []


def test_the_extras_install_what_the_package_imports():
    """pyproject.toml: numpy and PyYAML only at run time; each extra of the table exists; all has them all."""
    tomllib = pytest.importorskip("tomllib")  # Python 3.11
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert sorted(d.split(">")[0] for d in project["dependencies"]) == ["PyYAML", "numpy"]
    extras = project["optional-dependencies"]
    assert set(USES) <= set(extras) and set(OPTIONAL.values()) == set(USES)
    assert extras["all"] == [f"camtip[{','.join(u for u in USES if u not in DEVICE_EXTRAS)}]"]
    assert "camtip[all]" in extras["test"]
