"""The robot's test of the board poses' scale: false alarms on correct data, power on a wrong square or focal length.

    cd <repo> && PYTHONPATH=src python bench/board_scale.py [--trials 100] [--poses 8 12 20]

Per configuration (eye-in-hand, eye-to-hand; camtip.simulate's generators, the robot noise 4 x the default,
the noise estimated from the data, no setup) and pose count: the share of results refused (a scale test
failing, exit 3) on correct boards, and with every board translation scaled (a wrong --square: 1 %, 3 %,
30 %) or its depth along the line of sight scaled (a wrong focal length: 1 %, 2 %); and the median of
|indicated - true| / std for the scale changed (the ± of the value named; about 0.67 when honest).
Seeds 9000 + trial.
"""

from __future__ import annotations

import argparse

import numpy as np

from camtip import calibrate
from camtip.estimation.board_scale import line_of_sight
from camtip.model import Measurements, RobotPoseNoise
from camtip.simulate import simulate_eye_to_hand, simulate_hand_eye

CASES = [("correct", None, 1.0), ("square +1 %", "square size", 1.01), ("square +3 %", "square size", 1.03),
         ("square +30 %", "square size", 1.30), ("focal +1 %", "focal length", 1.01),
         ("focal +2 %", "focal length", 1.02)]
ROBOT = RobotPoseNoise(0.002, 0.002)


def scaled(cMo: np.ndarray, of: str | None, factor: float) -> np.ndarray:
    """Board poses as a wrong square (every translation) or focal length (the depth) would give them."""
    out = cMo.copy()
    if of == "square size":
        out[:, :3, 3] *= factor
    elif of == "focal length":
        sight = line_of_sight(cMo)
        t = out[:, :3, 3]
        out[:, :3, 3] = t + (factor - 1.0) * np.outer(t @ sight, sight)
    return out


def run(configuration: str, poses: int, trials: int) -> list[tuple[str, float, float]]:
    rows = []
    for name, of, factor in CASES:
        refused, errors = 0, []
        for trial in range(trials):
            rng = np.random.default_rng(9000 + trial)
            if configuration == "eye_to_hand":
                sim = simulate_eye_to_hand(poses, rng, robot_noise=ROBOT)
            else:
                sim = simulate_hand_eye(poses, rng, robot_noise=ROBOT)
            cMo = scaled(sim.cMo, of, factor)
            result = calibrate(Measurements(None, cMo, bMe=sim.bMe, numbers=list(range(poses))), None,
                               configuration=configuration)
            refused += any(t["failed"] for t in result.diagnostics.scale_tests)
            if of is not None:
                test = next(t for t in result.diagnostics.scale_tests if t["of"] == of)
                errors.append(abs(test["value"] - 1.0 / factor) / test["std"])
        rows.append((name, refused / trials, float(np.median(errors)) if errors else float("nan")))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--poses", type=int, nargs="+", default=[8, 12, 20])
    args = parser.parse_args()
    print(f"| configuration | poses | case | refused (of {args.trials}) | median abs(k - k_true) / std |")
    print("|---|---|---|---|---|")
    for configuration in ("eye_in_hand", "eye_to_hand"):
        for poses in args.poses:
            for name, refused, error in run(configuration, poses, args.trials):
                print(f"| {configuration} | {poses} | {name} | {refused:.2f} | {error:.2f} |", flush=True)


if __name__ == "__main__":
    main()
