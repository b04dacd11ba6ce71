"""`camtip solve` must start fast: it loads no heavy library (issue 7; bench/latency.py times it)."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.end_to_end

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "hostile"
HEAVY = ["scipy", "pinocchio", "matplotlib", "cv2", "pandas", "hypothesis", "numpy.random._examples",
         "numpy.ma"]  # numpy.ma: 11 ms, loaded by np.unique (np.setdiff1d) on the solve path once

SCRIPT = """
import json, sys
from camtip.cli import main
status = main(sys.argv[1:])
print(json.dumps({"status": status, "modules": sorted(sys.modules)}))
"""


# The other commands' code (and the robot model's, the setup here has none): `camtip solve` on
# widget lines imports none of it (cli.py imports a command's module of camtip.commands where it runs,
# camtip.api on first use of one of its names, and that module what it runs).
OTHER_COMMANDS = [
    *(f"camtip.commands.{name}" for name in ("verify", "handeye", "boards", "simulate", "plan", "plan_poses",
                                             "plan_board_views", "intrinsics", "extract")),
    "camtip._extras", "camtip.simulate", "camtip.validation", "camtip.recording", "camtip.vision",
    "camtip.planning", "camtip.collect", "camtip.arm",
    *(f"camtip.estimation.{name}" for name in ("fused", "handeye", "eye_to_hand", "reprojection", "verify",
                                               "kinematics", "board_scale")),
    *(f"camtip.io.{name}" for name in ("visp_yaml", "image_folder", "calibration_images", "camera_model", "rosbag",
                                       "extract_files", "plan_files", "pose_plan_files", "board_view_files",
                                       "motion_files", "robot_poses", "result_reader", "verify_json", "target_yaml",
                                       "robot_model_spec", "handeye_folder")),
    *(f"camtip.robot.{name}" for name in ("model", "kinematics", "outputs", "cell",
                                          "inverse_kinematics", "motion", "robot_poses", "srdf", "urdf_text",
                                          "arm_urdf")),
    *(f"camtip.report.{name}" for name in ("document", "figures", "images", "intrinsics", "plan", "pose_plan",
                                           "extract", "verification", "board_view_plan")),
]


@pytest.fixture(scope="module")
def solve_modules(tmp_path_factory) -> list[str]:
    """``sys.modules`` after one ``camtip solve --json`` on widget lines, in a fresh interpreter."""
    out = tmp_path_factory.mktemp("startup") / "result.json"
    process = subprocess.run(
        [sys.executable, "-c", SCRIPT, "solve", str(DATA / "good.csv"), "--setup", str(DATA / "good_setup.yaml"),
         "--json", str(out)],
        capture_output=True, text=True, env={"PYTHONPATH": str(ROOT / "src")}, timeout=60)
    report = json.loads(process.stdout.splitlines()[-1])
    assert report["status"] == 0, process.stderr
    return report["modules"]


def _loaded(modules: list[str], packages: list[str]) -> list[str]:
    return [name for name in modules if any(name == p or name.startswith(p + ".") for p in packages)]


def test_solve_imports_no_heavy_library(solve_modules):
    assert _loaded(solve_modules, HEAVY) == []
    assert "numpy" in solve_modules  # the check is not vacuous


def test_solve_imports_no_other_commands_modules(solve_modules):
    assert _loaded(solve_modules, OTHER_COMMANDS) == []
    assert {"camtip.calibration", "camtip.io.widget_csv", "camtip.io.setup_yaml", "camtip.commands.solve"} <= set(
        solve_modules)
    missing = [name for name in OTHER_COMMANDS if importlib.util.find_spec(name) is None]
    assert missing == []  # every name is a module of the package: a renamed one would pass unseen


API = """
import json, sys
import camtip.api as api
before = sorted(name for name in sys.modules if name.startswith("camtip.commands."))
api.plan_poses
print(json.dumps({"before": before, "after": sorted(name for name in sys.modules if name.startswith("camtip."))}))
"""


def test_the_api_imports_a_command_module_only_when_one_of_its_names_is_used():
    process = subprocess.run([sys.executable, "-c", API], capture_output=True, text=True,
                             env={"PYTHONPATH": str(ROOT / "src")}, timeout=60)
    report = json.loads(process.stdout.splitlines()[-1])
    assert report["before"] == []
    assert "camtip.commands.plan_poses" in report["after"]
    assert _loaded(report["after"], ["camtip.commands.handeye", "camtip.commands.simulate", "camtip.calibration"]) == []


def _public_names(module) -> set[str]:
    """The public functions, classes and constants that ``module`` defines (not those it imports)."""
    import ast

    tree = ast.parse(Path(module.__file__).read_text(encoding="utf-8"))
    names = {node.name for node in tree.body if isinstance(node, (ast.FunctionDef, ast.ClassDef))}
    names |= {target.id for node in tree.body if isinstance(node, ast.Assign) for target in node.targets}
    return {name for name in names if not name.startswith("_")}


def test_the_api_re_exports_every_public_name_of_every_command_module():
    import pkgutil
    from importlib import import_module

    import camtip.api
    import camtip.commands

    modules = {info.name for info in pkgutil.iter_modules(camtip.commands.__path__)}
    assert modules == set(camtip.api._COMMANDS)  # a new command module is listed
    for name in modules:
        module = import_module(f"camtip.commands.{name}")
        assert _public_names(module) == set(camtip.api._COMMANDS[name]), name
        for public in camtip.api._COMMANDS[name]:
            assert getattr(camtip.api, public) is getattr(module, public)
    assert camtip.api.calibrate is import_module("camtip.calibration").calibrate
    with pytest.raises(AttributeError):
        camtip.api.no_such_command


def test_the_package_gives_every_name_of_the_api_but_its_own_modules():
    import types

    import camtip
    import camtip.api

    assert camtip.solve is camtip.api.solve and camtip.plan_board_views is camtip.api.plan_board_views
    assert {"solve", "handeye", "intrinsics", "extract"} <= set(dir(camtip))
    assert not callable(getattr(camtip, "collect", None))  # the package camtip.collect, not the api's collect()
    import camtip.collect

    assert isinstance(camtip.collect, types.ModuleType) and camtip.api.collect is not camtip.collect


THREADS = """
import json, os, sys
from camtip.cli import main
before = "numpy" in sys.modules
status = main(sys.argv[1:])
tasks = len(os.listdir("/proc/self/task")) if os.path.isdir("/proc/self/task") else None
print(json.dumps({"status": status, "numpy_before": before, "tasks": tasks,
                  "variables": {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}}))
"""


def _run_threads(tmp_path, extra_env):
    args = ["solve", str(DATA / "good.csv"), "--setup", str(DATA / "good_setup.yaml")]
    env = {"PYTHONPATH": str(ROOT / "src"), **extra_env}
    process = subprocess.run([sys.executable, "-c", THREADS, *args], capture_output=True, text=True, env=env,
                             timeout=60)
    return json.loads(process.stdout.splitlines()[-1])


def test_the_command_line_runs_numpy_on_one_blas_thread(tmp_path):
    """`import camtip.cli` leaves numpy unloaded, so main() can ask OpenBLAS for one thread first."""
    report = _run_threads(tmp_path, {})
    assert report["status"] == 0 and report["numpy_before"] is False
    assert report["variables"]["OPENBLAS_NUM_THREADS"] == "1"
    if report["tasks"] is not None:  # Linux: no BLAS worker thread was started
        assert report["tasks"] == 1


def test_a_thread_count_the_user_chose_is_kept(tmp_path):
    report = _run_threads(tmp_path, {"OMP_NUM_THREADS": "2"})
    assert report["variables"] == {"OPENBLAS_NUM_THREADS": None, "OMP_NUM_THREADS": "2"}
    report = _run_threads(tmp_path, {"OPENBLAS_NUM_THREADS": "3"})
    assert report["variables"]["OPENBLAS_NUM_THREADS"] == "3"
