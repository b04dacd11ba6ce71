"""`camtip solve` must start fast: it loads no heavy library (issue 7; bench/latency.py times it)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "hostile"
HEAVY = ["scipy", "pinocchio", "matplotlib", "cv2", "pandas", "hypothesis", "numpy.random._examples"]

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
