"""`camtip solve` must start fast: it loads no heavy library (issue 7; bench/latency.py times it)."""

from __future__ import annotations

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


def test_solve_imports_no_heavy_library(tmp_path):
    process = subprocess.run(
        [sys.executable, "-c", SCRIPT, "solve", str(DATA / "good.csv"), "--setup", str(DATA / "good_setup.yaml"),
         "--json", str(tmp_path / "result.json")],
        capture_output=True, text=True, env={"PYTHONPATH": str(ROOT / "src")}, timeout=60)
    report = json.loads(process.stdout.splitlines()[-1])
    assert report["status"] == 0, process.stderr
    loaded = [name for name in report["modules"] if any(name == h or name.startswith(h + ".") for h in HEAVY)]
    assert loaded == []
    assert "numpy" in report["modules"]  # the check is not vacuous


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
