"""The text that ``camtip verify`` prints, and the leave-one-out lines of ``camtip solve``."""

from __future__ import annotations

import numpy as np


def _mm(vector) -> str:
    return " ".join(f"{1e3 * v:+6.2f}" for v in vector)


def format_verification(verification) -> str:
    """One row per check line (miss, its expected 1-sigma per axis, chi-square), then the verdict."""
    verdict = verification.verdict
    places = [f"{path}:{line}" for path, line in verification.sources]
    width = max([len("file:line")] + [len(p) for p in places])
    lines = [
        f"camtip verify: {len(verification.sources)} check line(s); miss = predicted - recorded offset, "
        "end-effector frame",
        f"  {'file:line':<{width}}  {'miss x, y, z (mm)':^20}  {'|miss|':>6}  {'expected 1-sigma (mm)':^20}"
        f"  {'chi2':>6}  verdict",
    ]
    for k, where in enumerate(places):
        sigma = np.sqrt(np.diag(verification.covariances[k]))
        lines.append(f"  {where:<{width}}  {_mm(verification.misses[k])}  {1e3 * np.linalg.norm(verification.misses[k]):6.2f}"
                     f"  {' '.join(f'{1e3 * s:6.2f}' for s in sigma)}  {verdict.statistics[k]:6.2f}  "
                     + ("ok" if verdict.consistent[k] else "MISS"))
    lines += [
        "",
        f"RMS miss {1e3 * verification.rms_miss_m:.2f} mm (the calibration expects "
        f"{1e3 * verification.expected_rms_miss_m:.2f} mm); noise: {verification.noise_model}",
        f"per line: chi-square (3 dof) above {verdict.line_threshold:.2f} fails (level {verdict.level:g})",
        f"overall: chi-square {verdict.total:.2f} for {verdict.dof} dof, threshold {verdict.total_threshold:.2f} "
        f"(p = {verdict.total_p_value:.3g}): "
        + ("CONSISTENT with the calibration" if verification.consistent else "NOT consistent with the calibration"),
    ]
    failing = verification.failing_lines
    if failing:
        listed = ", ".join(f"{path} line {line}" for path, line in failing)
        lines.append(f"lines beyond their own threshold: {listed}"
                     + ("" if not verification.consistent else
                        f" (about {100 * (1 - verdict.level):g}% of good lines are expected there by chance; "
                        "touch that hole again)"))
    if verification.warnings:
        lines += ["", "Warnings:"] + [f"  - {w}" for w in verification.warnings]
    return "\n".join(lines)


def format_cross_validation(cross_validation) -> list[str]:
    """The summary's leave-one-out lines."""
    kept = int(cross_validation.inliers.sum())
    excluded = np.flatnonzero(~cross_validation.inliers)
    lines = [
        f"Leave-one-out (each measurement predicted by a calibration without it, {kept} inliers)",
        f"  RMS miss at the tooltip {1e3 * cross_validation.rms_miss_m:.2f} mm "
        f"(expected {1e3 * cross_validation.expected_rms_miss_m:.2f} mm); mean normalised miss "
        f"{cross_validation.mean_normalised:.2f} ({cross_validation.expected_mean_normalised:.2f} expected)",
    ]
    if len(excluded):
        lines.append("  rejected measurements not counted: "
                     + ", ".join(f"#{i} ({1e3 * np.linalg.norm(cross_validation.misses[i]):.1f} mm)" for i in excluded))
    return lines
