"""The human summary that ``camtip plan --board-views`` prints."""

from __future__ import annotations

import numpy as np


def _prediction_lines(predicted) -> list[str]:
    rotation = "  ".join(f"{np.degrees(v):.4f}" for v in predicted.rotation_std_rad)
    translation = "  ".join(f"{1e3 * v:.3f}" for v in predicted.translation_std_m)
    return [f"  camera rotation     ± {rotation} deg   (about x, y, z of the optical frame; root of the sum of "
            f"variances {np.degrees(predicted.rotation_total_rad):.4f} deg)",
            f"  camera translation  ± {translation} mm"]


def format_board_view_plan(plan, *, handeye_command: str, json_path=None, out_path=None, setup_path=None,
                           target_path=None) -> str:
    """Multi-line text: the stops, what the camera sees there, the predicted ± against random views, what next."""
    geometry = plan.geometry
    lines = [f"camtip plan --board-views: {len(plan.stops)} views of the {geometry.board.describe()} at "
             f"{np.round(1e3 * geometry.bMo[:3, 3], 1).tolist()} mm (robot base); {plan.candidates} candidate "
             f"viewpoints see the whole board with {geometry.margin_px:g} px to spare",
             "", "Stops (viewpoint; the board's pixel box; largest joint move from the previous stop; joint values "
                 "in rad: " + ", ".join(plan.joint_names) + "):"]
    for stop, q in zip(plan.stops, plan.configurations):
        box = ", ".join(f"{v:.0f}" for v in stop.pixel_box)
        lines.append(f"  {stop.number:3d}  {stop.distance_m:.2f} m, tilt {np.degrees(stop.tilt_rad):4.1f} deg towards "
                     f"{np.degrees(stop.azimuth_rad):4.0f} deg, roll {np.degrees(stop.roll_rad):+4.0f} deg; box "
                     f"[{box}] px; {stop.largest_joint_move_rad:.2f} rad ({stop.largest_joint}):  "
                     + " ".join(f"{v:+.4f}" for v in q))
    lines += ["", "Predicted 1-sigma of the camera pose (eMc, the optical frame in the end effector):"]
    lines += _prediction_lines(plan.predicted)
    if plan.random is not None:
        lines += ["", f"Random views ({plan.random.description}):"]
        lines += _prediction_lines(plan.random.predicted)
        lines += [f"  the plan's camera rotation is {plan.improvement:.2f} times more precise"]
    if plan.warnings:
        lines += ["", "Warnings:"] + [f"  - {w}" for w in plan.warnings]
    lines += ["", "Next: at each stop, in order, save the image as image-N.png and the end effector in the base as "
                  "pose_fPe_N.yaml (N as listed), then", f"  {handeye_command}"]
    for label, path in (("plan JSON", json_path), ("configurations", out_path),
                        ("the setup of the recording: the nominal optical frame, its prior, the robot noise",
                         setup_path), ("the target file", target_path)):
        if path:
            lines.append(f"  ({label}: {path})")
    if setup_path is None:
        lines.append("  (SETUP.yaml: give --json or --out and the plan writes it beside them)")
    return "\n".join(lines)
