"""The human summary that ``camtip extract`` prints."""

from __future__ import annotations

import numpy as np

SKIPPED_LISTED = 20
"""At most this many skipped intervals are listed (the count of the others follows)."""


def _criteria_line(criteria) -> str:
    return (f"still: slower than {1e3 * criteria.max_speed:g} mm/s and {np.degrees(criteria.max_angular_speed):.3g} "
            f"deg/s for at least {criteria.min_duration:g} s; the first and last {criteria.margin:g} s of each stop "
            "not used")


def format_extract(result) -> str:
    """Source, tf chain, stops found (start, duration, messages used), stops skipped and why, files."""
    origin = result.origin_ns
    configuration = ", eye-to-hand: the camera fixed, the board on the flange" \
        if result.configuration == "eye_to_hand" else ""
    lines = [f"camtip extract: {len(result.stops)} stops in {result.bag} (ROS {result.ros_version}{configuration})",
             f"  tf chain   {result.chain.describe()}"]
    if result.pose_topic:
        frames = ", ".join(result.pose_frames) or "?"
        lines.append(f"  poses      {result.pose_topic} ({result.pose_type}), in frame {frames}")
    if result.image_topic:
        lines.append(f"  images     {result.image_topic}, intrinsics from {result.camera_info_topic}")
    lines += [f"  times      s from the first stamp, {origin // 10**9}.{origin % 10**9:09d} s",
              f"  {_criteria_line(result.criteria)}", "", "Stops"]
    header = "    k    start s  duration s  robot drift mm/deg"
    if result.pose_topic:
        header += "  messages  spread mm/deg"
    if result.image_topic:
        header += "  image at s"
    lines.append(header)
    for stop in result.stops:
        row = (f"  {stop.number:3d}  {stop.start:9.3f}  {stop.duration:10.3f}  "
               f"{1e3 * stop.drift_m:9.3f} {np.degrees(stop.drift_rad):7.4f}")
        if result.pose_topic:
            row += f"  {stop.messages:8d}  {1e3 * stop.spread_m:6.3f} {np.degrees(stop.spread_rad):7.4f}"
            if stop.refused:
                row += f"  ({stop.refused} refused)"
        if result.image_topic:
            row += f"  {stop.image_stamp:10.3f}"
        lines.append(row)
    lines += ["", f"Skipped still intervals: {len(result.skipped)}"]
    for item in result.skipped[:SKIPPED_LISTED]:
        lines.append(f"  at {item.start:9.3f} s for {item.duration:6.3f} s: {item.reason}")
    if len(result.skipped) > SKIPPED_LISTED:
        lines.append(f"  ... and {len(result.skipped) - SKIPPED_LISTED} more")
    if result.warnings:
        lines += ["", "Warnings:"] + [f"  - {w}" for w in result.warnings]
    if result.out is not None:
        lines += ["", f"Wrote {len(result.files)} files into {result.out}:"]
        names = sorted(p.name for p in result.files)
        pairs = sum(name.startswith("pose_cPo_") for name in names)
        images = sum(name.startswith("image-") for name in names)
        parts = [f"{len(result.stops)} pose_fPe_k.yaml"]
        if pairs:
            parts.append(f"{pairs} pose_cPo_k.yaml")
        if images:
            parts.append(f"{images} image-k.png")
        parts += [name for name in names if not name.startswith(("pose_", "image-"))]
        lines.append("  " + ", ".join(parts))
        if pairs:
            flag = " --eye-to-hand" if result.configuration == "eye_to_hand" else ""
            lines.append(f"  next: camtip handeye {result.out}{flag}")
        lines.append(f"  robot poses for the widget's lines: camtip solve ... --robot-poses {result.out}/robot_poses.csv")
    return "\n".join(lines)
