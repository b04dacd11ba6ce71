"""The arm's kinematics fitted with the camera and the board, on simulated UR10e cells (issue 30).

Each cell: :func:`camtip.arm.simulate_arm_views` (the UR10e's nominal chain, per joint a zero
offset and a placement error of 0.5 mm / 2 mrad, the board 0.5-0.8 m in front of the base seen
from 0.4-0.7 m), board poses with the noise of 0.3 px corners (camtip.simulate_arm), ``--views``
views fitted and 5 more held out. Per view set (``--sets``, its configurations drawn once),
``--trials`` draws of the kinematic errors and the corner noise. Each trial is fitted
(camtip.simulate_arm.run_trial) with the kinematics (camtip.estimation.kinematics.fit_kinematics:
the 18 identifiable parameters, priors 2 mm / 5 mrad) and with a rigid arm (the nominal
kinematics), both with the camera's mounting prior.

Columns: the camera NEES against the identifiable camera (the undetermined last-joint zero and
axial translation held at nominal, mean 6 if the covariance is honest); camera errors (mm, mrad,
RMS) against it and against the true camera; the rigid fit's against the true camera; the board
origin predicted in the held-out views (mm RMS); the fit's time (s, max). The camera of a fit with
the true arm's kinematics known (issue 30's "MAP with the true kinematic model") against the true
camera is the floor a perfectly known arm would give; the kinematic fit pays for its 18 parameters
against the identifiable camera, and against the true one also for the last joint's zero and axial
translation, which are the camera's.

Run: PYTHONPATH=src OPENBLAS_NUM_THREADS=1 /work/venv/bin/python bench/kinematics.py [--sets 8] [--trials 8]
"""

from __future__ import annotations

import argparse

import numpy as np

from camtip import arm
from camtip.simulate_arm import HELD_OUT, arm_cell, run_trial, with_new_errors

VIEW_COUNTS = (15, 17, 19, 21, 23)
CAMERA_COLUMNS = (("camera vs identifiable", "camera_error"), ("camera vs true", "camera_true_error"),
                  ("rigid camera vs true", "rigid_camera_error"), ("true-arm camera vs true", "true_arm_camera_error"))
"""(column title, KinematicTrial field without its _m / _rad) of the camera errors."""


def _rms(values) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets", type=int, default=8, help="view sets (seeds 200, 201, ...)")
    parser.add_argument("--trials", type=int, default=8, help="error and noise draws per view set")
    args = parser.parse_args()
    rows = []
    for k in range(args.sets):
        count = VIEW_COUNTS[k % len(VIEW_COUNTS)]
        views = arm.simulate_arm_views(count + HELD_OUT, np.random.default_rng(200 + k))
        for trial in range(args.trials):
            rng = np.random.default_rng(10_000 * (200 + k) + trial)
            cell = arm_cell(with_new_errors(views, arm.draw_kinematic_errors(6, rng)), rng)
            rows.append((count, run_trial(cell, count)))
    print(f"{len(rows)} trials, {args.sets} view sets of {', '.join(str(c) for c in VIEW_COUNTS[:args.sets])} views")
    print("| views | trials | NEES | " + " | ".join(f"{title} mm / mrad" for title, _ in CAMERA_COLUMNS)
          + " | held-out mm | rigid held-out mm | fit s (max) |")
    print("|---" * (6 + len(CAMERA_COLUMNS)) + "|")
    groups = [(str(c), [r for n, r in rows if n == c]) for c in sorted({n for n, _ in rows})]
    for label, group in groups + [("all", [r for _, r in rows])]:
        nees = np.array([r.nees for r in group])
        cameras = [f"{1e3 * _rms([getattr(r, field + '_m') for r in group]):.3f} / "
                   f"{1e3 * _rms([getattr(r, field + '_rad') for r in group]):.3f}" for _, field in CAMERA_COLUMNS]
        held_out = [f"{1e3 * _rms([getattr(r, field) for r in group]):.3f}"
                    for field in ("held_out_m", "rigid_held_out_m")]
        print(f"| {label} | {len(group)} | {nees.mean():.2f} ± {nees.std() / np.sqrt(len(group)):.2f} | "
              + " | ".join(cameras + held_out) + f" | {max(r.seconds for r in group):.2f} |")

if __name__ == "__main__":
    main()
