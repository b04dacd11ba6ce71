"""The human summary that ``camtip plan`` prints."""

from __future__ import annotations

import numpy as np


def _stds(values: np.ndarray, scale: float, digits: int) -> str:
    return "  ".join(f"{scale * v:.{digits}f}" for v in values)


def _prediction_lines(prediction, setup) -> list[str]:
    rotation = prediction.camera_rotation_std_rad
    return [
        f"  camera rotation     ± {_stds(rotation, 180 / np.pi, 3)} deg   (about x, y, z; RMS "
        f"{np.degrees(np.sqrt(np.mean(rotation ** 2))):.3f} deg; prior {np.degrees(setup.prior_std_rotation_rad):.3f})",
        f"  camera translation  ± {_stds(prediction.camera_translation_std_m, 1e3, 2)} mm    "
        f"(prior {1e3 * setup.prior_std_translation_m:.2f})",
        f"  tooltip             ± {_stds(prediction.tooltip_std_m, 1e3, 2)} mm",
    ]


def format_plan(plan) -> str:
    """Multi-line text: the offsets to set, the predicted ±, what stays undetermined, warnings."""
    prediction, setup = plan.prediction, plan.setup
    count = len(prediction.offsets)
    lines = [f"camtip plan: {count} measurements, offsets {plan.source}", "",
             "Offsets to set on the sliders (mm, end-effector frame):",
             "     #      x      y      z"]
    for index, row in enumerate(prediction.offsets, start=1):
        lines.append(f"  {index:4d} " + " ".join(f"{1e3 * v:+6.0f}" for v in row))
    lines += ["", "Predicted 1-sigma after calibrating (end-effector frame, per axis):"]
    lines += _prediction_lines(prediction, setup)
    if plan.reference is not None:
        lines += ["", f"For comparison, the D-optimal design of {count} measurements would give:"]
        lines += _prediction_lines(plan.reference, setup)
    if prediction.unobservable:
        lines += ["", f"Would stay undetermined ({len(prediction.unobservable)} direction(s)):"]
        lines += [f"  - {d.description}" for d in prediction.unobservable]
    else:
        lines += ["", "Every direction of the camera pose would be determined by the data."]
    if plan.warnings:
        lines += ["", "Warnings:"] + [f"  - {w}" for w in plan.warnings]
    return "\n".join(lines)
