"""Camera accuracy with and without the recorded robot poses: a table (not a unit test).

For each scenario, seeded trials of the simulated UR10e cell (camtip.simulate). Columns:
RMS camera rotation / translation error against the truth for

- plain_gn: unweighted Gauss-Newton on the points, no prior (baselines.plain_gauss_newton);
- points: camtip on the tooltip/hole pairs alone (calibrate without bMe);
- fused: camtip with the robot poses (calibrate with bMe);
- MAP: the optimum of the fused posterior on the same data (all measurements trusted,
  started at the truth);
- bound: the Bayesian bound, sqrt(mean trace) of the inverse information at the truth.

Run:  PYTHONPATH=src /tmp/venv/bin/python bench/fused.py [--trials 300]
"""

from __future__ import annotations

import argparse

import numpy as np

from camtip import se3
from camtip.calibration import calibrate
from baselines import plain_gauss_newton
from camtip.estimation.fused import FusedData, FusedNoise, RobotPoseModel, jacobians, residual_covariances
from camtip.estimation.solver import Prior, gauss_newton
from camtip.estimation.unknowns import CAMERA, TARGET
from camtip.model import Measurements
from camtip.simulate import Scenario, simulate

SCENARIOS = {
    "4 x 25 deg, +-15 mm (done-when)": Scenario(4, 0.015, "box", np.deg2rad(25.0), robot_poses=True),
    "6 x 25 deg, +-15 mm": Scenario(6, 0.015, "box", np.deg2rad(25.0), robot_poses=True),
    "12 x 25 deg, +-60 mm": Scenario(12, 0.06, "box", np.deg2rad(25.0), robot_poses=True),
    "4 x 10 deg, same hole": Scenario(4, 0.015, "same", np.deg2rad(10.0), robot_poses=True),
}


def _errors(eMc, truth):
    xi = se3.log_se3(se3.inverse(eMc) @ truth)
    return xi[3:] @ xi[3:], xi[:3] @ xi[:3]


def run(scenario: Scenario, trials: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    out = {k: [] for k in ("plain_gn", "points", "fused", "MAP")}
    bound = []
    for _ in range(trials):
        sim = simulate(scenario, rng)
        m, setup = sim.measurements, sim.setup
        points_e = setup.tooltip_nominal + m.offsets
        holes_c = se3.transform_points(m.cMo, setup.hole_in_part)
        out["plain_gn"].append(_errors(plain_gauss_newton(points_e, holes_c, setup.eMc_nominal), sim.eMc_true))
        out["points"].append(_errors(calibrate(Measurements(m.offsets, m.cMo, m.sources), setup).camera.aMb, sim.eMc_true))
        out["fused"].append(_errors(calibrate(m, setup).camera.aMb, sim.eMc_true))
        data = FusedData(m.bMe, m.cMo, points_e, setup.hole_in_part)
        noise = FusedNoise(setup.localization_noise, setup.robot_pose_noise, setup.offset_resolution_m)
        weights = np.linalg.inv(residual_covariances(sim.eMc_true, data, noise))
        prior = Prior(CAMERA, setup.eMc_nominal, setup.prior_information)
        start = {CAMERA: sim.eMc_true, TARGET: sim.bMo_true}
        fit = gauss_newton(RobotPoseModel(data, None), weights, start, [prior])
        out["MAP"].append(_errors(fit.values[CAMERA], sim.eMc_true))
        jac = jacobians(sim.eMc_true, sim.bMo_true, data)
        information = np.einsum("nji,njk,nkl->il", jac, weights, jac)
        information[:6, :6] += setup.prior_information
        covariance = np.linalg.inv(information)[:6, :6]
        bound.append((np.trace(covariance[3:, 3:]), np.trace(covariance[:3, :3])))
    result = {k: np.sqrt(np.mean(np.array(v), axis=0)) for k, v in out.items()}
    result["bound"] = np.sqrt(np.mean(np.array(bound), axis=0))
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=300)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    columns = ("plain_gn", "points", "fused", "MAP", "bound")
    print(f"camera rotation RMS, deg (translation RMS, mm); {args.trials} trials per row, seed {args.seed}")
    print(f"| {'scenario':34s} | " + " | ".join(f"{c:>15s}" for c in columns) + " | fused/MAP | fused/bound |")
    print("|" + "-" * 36 + "|" + "|".join("-" * 17 for _ in columns) + "|-----------|-------------|")
    for name, scenario in SCENARIOS.items():
        r = run(scenario, args.trials, args.seed)
        cells = [f"{np.degrees(r[c][0]):7.3f} ({1e3 * r[c][1]:5.2f})" for c in columns]
        print(f"| {name:34s} | " + " | ".join(f"{c:>15s}" for c in cells)
              + f" | {r['fused'][0] / r['MAP'][0]:9.3f} | {r['fused'][0] / r['bound'][0]:11.3f} |")


if __name__ == "__main__":
    main()
