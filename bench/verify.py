"""Monte Carlo of camtip verify and leave-one-out: are the predicted misses honest?

Each trial: one truth (the UR10e cell of docs/simulate.md, camera drawn from the prior), 12
calibration measurements and 4 check lines; calibrate on the 12, predict the 4. The table
gives the mean of ``d2 = miss^T S^-1 miss`` (3 expected for a correct covariance), its
standard error (from the per-trial means, which are independent), the share of lines beyond
the 0.99 quantile (1% expected), and the RMS miss against the RMS the calibration expects,
for the covariance camtip uses and for deliberately wrong ones (what the test detects).

    PYTHONPATH=src python bench/verify.py [--trials 1000] [--loo-trials 60]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from camtip import se3
from camtip.calibration import calibrate
from camtip.estimation.stats import chi2_quantile
from camtip.estimation.verify import miss_covariances, normalised_squares, offset_jacobians
from camtip.model import LocalizationNoise
from camtip.simulate import Scenario, cell_setup, perturb_part_poses, simulate
from camtip.validation import cross_validate, hole_noise, verify_measurements

THRESHOLD = chi2_quantile(0.99, 3)
HEADER = f"{'covariance of the miss':<40} {'mean d2':>7} {'SE':>6} {'>q0.99':>7} {'RMS mm':>7} {'exp. mm':>7}"


def _variants(result, checks, setup):
    """Misses (K, 3) and named covariances (K, 3, 3) of the check lines."""
    verification = verify_measurements(checks, setup, result)
    holes = se3.transform_points(checks.cMo, setup.hole_in_part)
    noise, _ = hole_noise(checks.cMo, setup, result.isotropic_sigma_m)
    J = offset_jacobians(result.camera.aMb, holes)
    calibration_only = J @ result.camera.covariance @ np.swapaxes(J, 1, 2)
    slider = setup.offset_resolution_m**2 / 12 * np.eye(3)
    variants = {"camtip (calibration + view + slider)": verification.covariances}
    if setup.localization_noise is not None:
        variants.update({
            "slider counted twice": verification.covariances + slider,
            "without the calibration term": miss_covariances(result.camera.aMb, np.zeros((6, 6)), holes, noise),
            "without the view's noise": calibration_only + slider,
            "view noise not rotated to e": calibration_only + noise,
        })
    return verification.misses, variants


def _row(name, stats_by_trial, misses2, expected2):
    stats = np.concatenate(stats_by_trial)
    trial_means = np.array([s.mean() for s in stats_by_trial])
    se = trial_means.std(ddof=1) / np.sqrt(len(trial_means))
    return (f"{name:<40} {stats.mean():7.3f} {se:6.3f} {100 * np.mean(stats > THRESHOLD):6.2f}%"
            f" {1e3 * np.sqrt(np.mean(misses2)):7.2f} {1e3 * np.sqrt(np.mean(expected2)):7.2f}")


def held_out(trials, rng, label, solve_setup, calibration_noise, check_noise, check_setup=None):
    """Simulate noise-free, add ``calibration_noise`` / ``check_noise`` to the 12 / 4 lines."""
    check_setup = check_setup or solve_setup
    collected, expected, misses2 = {}, {}, []
    for _ in range(trials):
        clean = simulate(Scenario(16), rng, cell_setup(localization_noise=None)).measurements
        cal, checks = clean.subset(np.arange(12)), clean.subset(np.arange(12, 16))
        cal.cMo = perturb_part_poses(cal.cMo, calibration_noise, rng)
        checks.cMo = perturb_part_poses(checks.cMo, check_noise, rng)
        misses, variants = _variants(calibrate(cal, solve_setup), checks, check_setup)
        misses2.extend(np.sum(misses**2, axis=1))
        for name, covariances in variants.items():
            collected.setdefault(name, []).append(normalised_squares(misses, covariances))
            expected.setdefault(name, []).extend(np.trace(covariances, axis1=1, axis2=2))
    print(f"\n{label}: {trials} trials x 4 check lines after a 12-measurement calibration")
    print(HEADER)
    for name in collected:
        print(_row(name, collected[name], misses2, expected[name]))


def leave_one_out(trials, rng, setup) -> None:
    by_trial, misses2, expected2, residual2 = [], [], [], []
    for _ in range(trials):
        result = calibrate(simulate(Scenario(12), rng, setup).measurements, setup)
        cv = cross_validate(result)
        by_trial.append(cv.normalised[cv.inliers])
        misses2.extend(np.sum(cv.misses[cv.inliers] ** 2, axis=1))
        expected2.extend(np.trace(cv.covariances[cv.inliers], axis1=1, axis2=2))
        residual2.append(result.residual_rms_m**2)
    print(f"\nleave-one-out: {trials} calibrations of 12 measurements, each measurement refitted without it"
          "\n(over the inliers: 2.89 and 0% expected, the calibration's outlier test cut the tail at q0.99)")
    print(HEADER)
    print(_row("leave-one-out miss", by_trial, misses2, expected2))
    print(f"{'(in-sample residual RMS, for contrast)':<40} {'':>7} {'':>6} {'':>7} {1e3 * np.sqrt(np.mean(residual2)):7.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--loo-trials", type=int, default=60)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    start = time.perf_counter()
    cell = cell_setup()
    noise = cell.localization_noise
    fine = LocalizationNoise(noise.translation_m / 10, noise.rotation_rad / 10)
    held_out(args.trials, rng, "cell noise (the simulated one) on every line", cell, noise, noise)
    held_out(args.trials // 2, rng, "check views localised 10x better (the calibration term dominates)",
             cell, noise, fine, cell_setup(localization_noise=fine))
    held_out(args.trials // 2, rng, "setup without localization_noise (isotropic sigma from solve)",
             cell_setup(localization_noise=None), noise, noise)
    leave_one_out(args.loo_trials, rng, cell)
    print(f"\n({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
