"""Regenerate the pose-plan example of this folder (run once; the files are kept in git).

    cd <repo> && PYTHONPATH=src python examples/robot/make_plan_example.py

Writes ``plan.json`` and ``plan_configurations.csv`` (``camtip plan --setup setup.yaml --poses 4``),
``plan_lines.csv`` (the widget's plain lines of a fused calibration simulated at those
poses, seed 12, the part within about half a millimetre of its nominal pose) and
``plan_truth.json`` (the camera and tooltip that simulation drew). Then

    camtip solve examples/robot/plan_lines.csv --setup examples/robot/setup.yaml \\
        --robot-poses examples/robot/plan.json
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from camtip import se3
from camtip.api import plan_poses
from camtip.io.widget_csv import write_measurements
from camtip.model import Measurements
from camtip.simulate import simulate_at_poses

HERE = Path(__file__).resolve().parent


def main() -> None:
    plan = plan_poses(HERE / "setup.yaml", 4, json_path=HERE / "plan.json", out_path=HERE / "plan_configurations.csv")
    document = json.loads((HERE / "plan.json").read_text())
    document["setup"] = "setup.yaml"  # relative to the plan: the folder can move
    (HERE / "plan.json").write_text(json.dumps(document, indent=2) + "\n")
    rng = np.random.default_rng(12)
    part = plan.geometry.bMo @ se3.exp_se3(np.array([0.0005, -0.0003, 0.0002, 0.0002, -0.0001, 0.0003]))
    simulation = simulate_at_poses(plan.bMe, plan.setup, part, rng)
    m = simulation.measurements
    write_measurements(HERE / "plan_lines.csv", Measurements(m.offsets, m.cMo),
                       header="simulated at the 4 poses of plan.json (make_plan_example.py, seed 12); "
                              "line i was taken at configuration i")
    eMc = simulation.eMc_true
    truth = {"camera_in_end_effector": {"translation": eMc[:3, 3].tolist(),
                                        "quaternion_xyzw": se3.matrix_to_quaternion(eMc[:3, :3]).tolist()},
             "tooltip_in_end_effector": simulation.tooltip_true.tolist(),
             "part_in_base": {"translation": part[:3, 3].tolist(),
                              "quaternion_xyzw": se3.matrix_to_quaternion(part[:3, :3]).tolist()}}
    (HERE / "plan_truth.json").write_text(json.dumps(truth, indent=2) + "\n")


if __name__ == "__main__":
    main()
