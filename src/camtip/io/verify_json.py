"""JSON of ``camtip verify`` and the ``cross_validation`` key of the result JSON."""

from __future__ import annotations

import json
from pathlib import Path

from .files import atomic_write_text


def verification_to_dict(verification) -> dict:
    """The JSON mapping of a :class:`camtip.validation.Verification` (metres, end-effector frame)."""
    verdict = verification.verdict
    checks = []
    for k, (path, line) in enumerate(verification.sources):
        checks.append({
            "file": path,
            "line": line,
            "predicted_offset": verification.predicted[k].tolist(),
            "recorded_offset": verification.recorded[k].tolist(),
            "miss_m": verification.misses[k].tolist(),
            "miss_covariance": verification.covariances[k].tolist(),
            "chi2": float(verdict.statistics[k]),
            "p_value": float(verdict.p_values[k]),
            "consistent": bool(verdict.consistent[k]),
        })
    return {
        "description": "miss = predicted offset (eMc * cMo * o_h - e_t) minus recorded offset, "
                       "end-effector frame, m; chi2 = miss^T miss_covariance^-1 miss (3 dof per line)",
        "checks": checks,
        "consistent": verification.consistent,
        "level": verdict.level,
        "line_threshold_chi2": verdict.line_threshold,
        "chi2": verdict.total,
        "dof": verdict.dof,
        "threshold_chi2": verdict.total_threshold,
        "p_value": verdict.total_p_value,
        "failing_lines": [{"file": path, "line": line} for path, line in verification.failing_lines],
        "rms_miss_m": verification.rms_miss_m,
        "expected_rms_miss_m": verification.expected_rms_miss_m,
        "noise_model": verification.noise_model,
        "warnings": list(verification.warnings),
    }


def write_verification_json(path: str | Path, verification) -> None:
    """Write the verification JSON atomically."""
    atomic_write_text(path, json.dumps(verification_to_dict(verification), indent=2) + "\n")


def cross_validation_to_dict(cross_validation) -> dict:
    """The ``cross_validation`` key: leave-one-out misses (m, end-effector frame) of every measurement."""
    return {
        "description": "each measurement predicted by a calibration without it: miss = predicted minus "
                       "recorded offset, end-effector frame, m; normalised = miss^T S^-1 miss (3 dof); "
                       "rms_miss_m and mean_normalised over the inliers only",
        "rms_miss_m": cross_validation.rms_miss_m,
        "expected_rms_miss_m": cross_validation.expected_rms_miss_m,
        "mean_normalised": cross_validation.mean_normalised,
        "expected_mean_normalised": cross_validation.expected_mean_normalised,
        "misses_m": cross_validation.misses.tolist(),
        "normalised": cross_validation.normalised.tolist(),
        "inliers": cross_validation.inliers.tolist(),
    }
