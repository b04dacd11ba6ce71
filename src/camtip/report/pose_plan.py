"""The human summary that ``camtip plan --poses`` prints."""

from __future__ import annotations

import numpy as np


def _stds(values: np.ndarray, scale: float, digits: int) -> str:
    return "  ".join(f"{scale * v:.{digits}f}" for v in values)


def _prediction_lines(predicted) -> list[str]:
    return [
        f"  camera rotation     ± {_stds(predicted.camera_rotation_rad, 180 / np.pi, 3)} deg   (about x, y, z; "
        f"root of the sum of variances {np.degrees(predicted.rotation_total_rad):.3f} deg)",
        f"  camera translation  ± {_stds(predicted.camera_translation_m, 1e3, 2)} mm",
        f"  tooltip             ± {_stds(predicted.tooltip_m, 1e3, 2)} mm",
    ]


def _check_lines(plan) -> list[str]:
    """Per stop: the part's pixel box and depth, the clearance, the largest joint move; then the motion's."""
    if not plan.checks:
        return []
    lines = ["", "Checks per stop (part in the image: pixel box u, v; depth along the optical axis; clearance; "
                 "largest joint move from the stop before):"]
    for i, check in enumerate(plan.checks, 1):
        seen = ("camera not checked" if check.pixel_box is None else
                "box u {:.0f}-{:.0f} v {:.0f}-{:.0f} px".format(check.pixel_box[0], check.pixel_box[2],
                                                                 check.pixel_box[1], check.pixel_box[3])
                + f", depth {check.depth_m[0]:.3f}-{check.depth_m[1]:.3f} m")
        move = ("" if check.largest_move_rad is None
                else f", {check.largest_move_joint} {check.largest_move_rad:.2f} rad")
        lines.append(f"  {i:3d}  {seen}, clearance {1e3 * check.clearance_m:.0f} mm ({check.nearest}){move}")
    motion = plan.motion
    if motion is not None:
        lines.append(f"  motion: {len(motion.waypoints)} waypoints, {motion.samples} configurations checked, "
                     f"clearance {1e3 * motion.clearance_m:.0f} mm ({motion.nearest}), "
                     f"{motion.waypoints[-1].time_s:.0f} s at the cell's speeds")
    return lines


def format_pose_plan(plan, *, json_path=None, out_path=None) -> str:
    """Multi-line text: the poses, their configurations, the predicted ± against random ones, what to do next."""
    count, geometry = len(plan.configurations), plan.geometry
    tilt = np.degrees(geometry.max_tilt_rad)
    lines = [f"camtip plan --poses: {count} robot poses, tooltip at the hole "
             f"{np.round(1e3 * geometry.hole_in_base, 1).tolist()} mm (robot base), within {tilt:g} deg "
             "of the approach",
             "", "Poses (orientation, then joint values in rad: " + ", ".join(plan.joint_names) + "):"]
    for i, (q, t, a, u) in enumerate(zip(plan.configurations, plan.tilt_rad, plan.azimuth_rad, plan.turn_rad), 1):
        lines.append(f"  {i:3d}  tilt {np.degrees(t):5.1f} deg about {np.degrees(a):5.0f} deg, turn "
                     f"{np.degrees(u):+5.0f} deg:  " + " ".join(f"{v:+.4f}" for v in q))
    lines += _check_lines(plan)
    lines += ["", "Predicted 1-sigma of the fused calibration (end-effector frame, per axis):"]
    lines += _prediction_lines(plan.predicted)
    if plan.predicted.unobservable:
        lines += [f"  Would stay undetermined ({len(plan.predicted.unobservable)} direction(s)):"]
        lines += [f"  - {d.description}" for d in plan.predicted.unobservable]
    for random in (plan.random, plan.random_turned):
        ratio = random.predicted.rotation_total_rad / plan.predicted.rotation_total_rad
        lines += ["", f"Random orientations ({random.description}):"]
        lines += _prediction_lines(random.predicted)
        lines.append(f"  -> the plan's camera rotation is {ratio:.1f} times more precise")
    lines += ["", "Next: run the motion (or each configuration) on the robot, align the tooltip with "
                  "the hole with the widget and save one line per pose, in this order; then",
              f"  camtip solve LINES.csv --setup SETUP --robot-poses {json_path or out_path or 'PLAN.json'}"]
    if plan.warnings:
        lines += ["", "Warnings:"] + [f"  - {w}" for w in plan.warnings]
    return "\n".join(lines)
