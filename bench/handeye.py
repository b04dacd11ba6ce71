"""camtip handeye against OpenCV's calibrateHandEye and a MAP estimate on simulated chessboard data.

Eye in hand (the UR10e cell's camera, camtip.simulate.simulate_hand_eye): per trial the
camera looks at a chessboard from N viewpoints; detection noise ~1 mm in depth, 0.3 mm
across, 2 mrad (anisotropic, along the camera axes); robot noise 0.5 mm / 0.5 mrad.

Tables (RMS over trials of the camera rotation (deg) and translation (mm) error against
the truth; NEES = mean of xi^T C^-1 xi, 6 for an honest covariance):

1. accuracy: camtip without a noise model (estimated from the data), camtip with the true
   noise model in its setup, the MAP estimate knowing the true noise (all poses trusted,
   started at the truth), camtip's closed-form start, OpenCV's five methods; then the same on
   a held-out generator whose noise camtip's defaults were not tuned on (``HELD_OUT``: the
   robot's error dominating, the board's isotropic);
2. one misdetected board among 20 poses (5 cm / 5 deg off): how often camtip names it, and
   the camera error against the same data without that pose;
3. degenerate motions: rotations about one axis only, identical poses: the number of
   undetermined directions camtip reports;
4. from rendered images (bench/handeye_images.py's UR10e-like dataset, 20 poses): camtip
   from the images (board poses with their corner covariances) against OpenCV's methods on
   the same PnP poses: camera error, and the leave-one-image-out corner reprojection (each
   image's corners predicted through its robot pose by a calibration without it).

Eye to hand (the camera fixed in the cell, the board on the flange, camtip.simulate.simulate_eye_to_hand,
the same noise): the accuracy table of ``bMc`` against the MAP estimate and OpenCV's seven methods
(``calibrateHandEye``'s five on the inverted robot poses, ``calibrateRobotWorldHandEye`` Shah and Li; their
directions checked on noise-free data first), the misdetected board, the degenerate motions, and how often
the configuration mix-up warning fires (on either mix-up, and on correct data).

OpenCV (opencv-python-headless, the ``images`` extra) is needed for the comparison only.

Run:   PYTHONPATH=src python bench/handeye.py [--trials 200] [--poses 5 10 20] [--image-sets 4]
           [--configuration eye-in-hand|eye-to-hand|both]
Write one dataset in ViSP's format:  ... bench/handeye.py --write DIR [--poses 12] [--seed 0]
The few-poses table alone (NEES, error / best OpenCV):  ... bench/handeye.py --few-poses [--trials 200]
       [--configuration eye-to-hand]
robot_noise_excess's false alarms on correct data:  ... bench/handeye.py --repeatability-alarms --trials 40 --seed 7
The arm's systematic error (camtip.arm) with and without the rescued gating:
       ... bench/handeye.py --systematic [--poses 13] [--image-sets 4]
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from camtip import calibrate, se3
from camtip.calibration import CONFIGURATIONS
from camtip.estimation.fused import FusedNoise
from camtip.estimation.solver import gauss_newton
from camtip.model import LocalizationNoise, Measurements, RobotPoseNoise, Setup
from camtip.simulate import CHESSBOARD_NOISE, simulate_eye_to_hand, simulate_hand_eye


def _opencv_methods():
    import cv2

    return {"OpenCV Tsai": cv2.CALIB_HAND_EYE_TSAI, "OpenCV Park": cv2.CALIB_HAND_EYE_PARK,
            "OpenCV Horaud": cv2.CALIB_HAND_EYE_HORAUD, "OpenCV Andreff": cv2.CALIB_HAND_EYE_ANDREFF,
            "OpenCV Daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS}


def opencv_hand_eye(bMe, cMo, method) -> np.ndarray:
    """``eMc`` (4, 4) by ``cv2.calibrateHandEye`` (gripper in base, target in camera)."""
    import cv2

    rotation, translation = cv2.calibrateHandEye(list(bMe[:, :3, :3]), list(bMe[:, :3, 3]),
                                                 list(cMo[:, :3, :3]), list(cMo[:, :3, 3]), method=method)
    return se3.make_pose(np.asarray(rotation), np.asarray(translation).reshape(3))


def opencv_eye_to_hand(bMe, cMo, method) -> np.ndarray:
    """``bMc`` (4, 4) by ``cv2.calibrateHandEye`` fed the inverted robot poses ``eMb_i`` as "gripper2base".

    OpenCV's eye-to-hand recipe: with ``eMb_i`` for ``bMe_i`` the relation is AX = XB with X = ``bMc``, so its
    "cam2gripper" output is the camera in the base (checked on noise-free data by :func:`check_opencv`).
    """
    return opencv_hand_eye(se3.inverse(bMe), cMo, method)


def _robot_world_methods():
    import cv2

    return {"OpenCV RWHE Shah": cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH, "OpenCV RWHE Li": cv2.CALIB_ROBOT_WORLD_HAND_EYE_LI}


def opencv_robot_world(bMe, cMo, method) -> np.ndarray:
    """``bMc`` (4, 4) by ``cv2.calibrateRobotWorldHandEye``, eye-to-hand.

    OpenCV solves ``world2cam_i = gripper2cam @ base2gripper_i @ base2world`` (``aMb`` read "b2a"). Eye to
    hand, ``cMo_i = cMb @ bMe_i @ eMo``: its "world" is the board, its "camera" the camera, its "gripper" the
    robot base and its "base" the end effector. So ``world2cam_i = cMo_i``, ``base2gripper_i = bMe_i`` (the
    robot poses inverted, as OpenCV reads them), and the outputs are ``gripper2cam = cMb`` (returned inverted:
    ``bMc``) and ``base2world = oMe``.
    """
    import cv2

    _, _, rotation, translation = cv2.calibrateRobotWorldHandEye(
        list(cMo[:, :3, :3]), list(cMo[:, :3, 3:]), list(bMe[:, :3, :3]), list(bMe[:, :3, 3:]), method=method)
    return se3.inverse(se3.make_pose(np.asarray(rotation), np.asarray(translation).reshape(3)))


@dataclass(frozen=True)
class Cell:
    """One hand-eye configuration as the bench runs it.

    Attributes
    ----------
    title : str
        Its name in the printed tables.
    configuration : str
        ``calibrate(configuration=...)``.
    simulate : callable
        ``(count, rng, **generator) -> simulation`` with ``bMe`` and ``cMo`` (N, 4, 4).
    camera, target : callable
        The simulation's true camera (``eMc`` or ``bMc``) and target (``bMo`` or ``eMo``), (4, 4).
    baselines : callable
        ``() -> {name: (bMe, cMo) -> camera (4, 4)}``: OpenCV's methods for this configuration.
    """

    title: str
    configuration: str
    simulate: Callable
    camera: Callable
    target: Callable
    baselines: Callable

    @property
    def pairs(self):
        return CONFIGURATIONS[self.configuration]

    def calibrate(self, bMe, cMo, setup=None):
        return calibrate(_measurements(bMe, cMo), setup, configuration=self.configuration)

    def board_poses(self, sim, bMe) -> np.ndarray:
        """Noise-free ``cMo`` (N, 4, 4) of the simulation's truth at the robot poses ``bMe``."""
        return se3.inverse(self.pairs.chain(bMe) @ self.camera(sim)) @ self.target(sim)


def _eye_in_hand_baselines():
    return {name: (lambda bMe, cMo, m=method: opencv_hand_eye(bMe, cMo, m)) for name, method in _opencv_methods().items()}


def _eye_to_hand_baselines():
    out = {name: (lambda bMe, cMo, m=method: opencv_eye_to_hand(bMe, cMo, m)) for name, method in _opencv_methods().items()}
    out.update({name: (lambda bMe, cMo, m=method: opencv_robot_world(bMe, cMo, m))
                for name, method in _robot_world_methods().items()})
    return out


EYE_IN_HAND = Cell("eye in hand", "eye_in_hand", simulate_hand_eye, lambda sim: sim.eMc_true,
                   lambda sim: sim.bMo_true, _eye_in_hand_baselines)
EYE_TO_HAND = Cell("eye to hand", "eye_to_hand", simulate_eye_to_hand, lambda sim: sim.bMc_true,
                   lambda sim: sim.eMo_true, _eye_to_hand_baselines)


def check_opencv(cell: Cell, seed: int = 0) -> float:
    """The largest error (m or rad) of every OpenCV method on noise-free data: ~1e-12 when its directions are right."""
    still = {"noise": LocalizationNoise(np.zeros(3), 0.0), "robot_noise": RobotPoseNoise(0.0, 0.0)}
    sim = cell.simulate(10, np.random.default_rng(seed), **still)
    return max(float(np.max(np.abs(_error(method(sim.bMe, sim.cMo), cell.camera(sim)))))
               for method in cell.baselines().values())


def _measurements(bMe, cMo) -> Measurements:
    return Measurements(None, cMo, bMe=bMe, numbers=list(range(1, len(bMe) + 1)))


def true_noise_setup(noise=CHESSBOARD_NOISE, robot_noise=None) -> Setup:
    """A hand-eye setup holding the simulation's noise model and nothing else."""
    setup = Setup(np.full(3, np.nan), np.full(3, np.nan), np.full((4, 4), np.nan),
                  localization_noise=noise, robot_pose_noise=robot_noise or RobotPoseNoise())
    setup.robot_pose_noise_given = True
    return setup


def map_estimate(sim, noise=CHESSBOARD_NOISE, robot_noise=None, cell: Cell = None) -> np.ndarray:
    """The optimum of the true-noise likelihood, every pose trusted, started at the truth."""
    cell = cell or EYE_IN_HAND
    pairs = cell.pairs
    model = pairs.model(_measurements(sim.bMe, sim.cMo), FusedNoise(noise, robot_noise or RobotPoseNoise()))
    start = {pairs.camera[0]: cell.camera(sim), pairs.target[0]: cell.target(sim)}
    weights = np.linalg.inv(model.covariances(start))
    return gauss_newton(model, weights, start).values[pairs.camera[0]]


def _error(eMc, truth) -> np.ndarray:
    return se3.log_se3(se3.inverse(eMc) @ truth)


HELD_OUT = {"noise": LocalizationNoise(np.array([0.0005, 0.0005, 0.0005]), 0.001),
            "robot_noise": RobotPoseNoise(0.002, 0.002)}
"""A generator camtip's defaults were not tuned on: the robot's error dominates (2 mm / 2 mrad, as on
the real UR10e cell, whose recorded robot poses miss by ~4 mm at 0.5 m), the board's is isotropic."""


def accuracy(poses: int, trials: int, seed: int, generator: dict | None = None,
             cell: Cell = EYE_IN_HAND) -> tuple[dict, dict]:
    generator = generator or {}
    rng = np.random.default_rng(seed)
    methods = cell.baselines()
    names = ["camtip, noise estimated", "camtip, noise in setup", "MAP (true noise)", "camtip closed form",
             *methods]
    errors: dict[str, list] = {name: [] for name in names}
    nees: dict[str, list] = {"camtip, noise estimated": [], "camtip, noise in setup": []}
    setup = true_noise_setup(**generator)
    for _ in range(trials):
        sim = cell.simulate(poses, rng, **generator)
        truth = cell.camera(sim)
        blind = cell.calibrate(sim.bMe, sim.cMo)
        informed = cell.calibrate(sim.bMe, sim.cMo, setup)
        estimates = {names[0]: blind.camera.aMb, names[1]: informed.camera.aMb,
                     names[2]: map_estimate(sim, **generator, cell=cell), names[3]: blind.start_eMc}
        for name, method in methods.items():
            estimates[name] = method(sim.bMe, sim.cMo)
        for name, camera in estimates.items():
            xi = _error(camera, truth) if np.all(np.isfinite(camera)) else np.full(6, np.pi)
            errors[name].append([np.linalg.norm(xi[3:]), np.linalg.norm(xi[:3])])
        for name, result in ((names[0], blind), (names[1], informed)):
            xi = _error(result.camera.aMb, truth)
            nees[name].append(float(xi @ np.linalg.solve(result.camera.covariance, xi)))
    rms = {name: np.sqrt(np.mean(np.square(values), axis=0)) for name, values in errors.items()}
    return rms, {name: float(np.mean(values)) for name, values in nees.items()}


def misdetection(trials: int, seed: int, *, poses: int = 20, cell: Cell = EYE_IN_HAND) -> dict:
    """One board pose 5 cm / 5 deg off among ``poses``: recall (its file number among the outliers), and the
    error ratio to the same data without that pose."""
    rng = np.random.default_rng(seed)
    named, with_bad, without = 0, [], []
    for _ in range(trials):
        sim = cell.simulate(poses, rng)
        bad = int(rng.integers(poses))
        direction = rng.normal(size=3)
        kick = np.concatenate([0.05 * direction / np.linalg.norm(direction),
                               np.deg2rad(5.0) * se3.exp_so3(rng.normal(size=3)) @ [1.0, 0.0, 0.0]])
        cMo = sim.cMo.copy()
        cMo[bad] = cMo[bad] @ se3.exp_se3(kick)
        result = cell.calibrate(sim.bMe, cMo)
        named += bad + 1 in result.outlier_numbers  # pose files numbered from 1
        keep = np.delete(np.arange(poses), bad)
        clean = cell.calibrate(sim.bMe[keep], sim.cMo[keep])
        for target, camera in ((with_bad, result.camera.aMb), (without, clean.camera.aMb)):
            xi = _error(camera, cell.camera(sim))
            target.append([xi[3:] @ xi[3:], xi[:3] @ xi[:3]])
    ratio = np.sqrt(np.mean(with_bad, axis=0) / np.mean(without, axis=0))
    return {"recall": named / trials, "rotation_ratio": float(ratio[0]), "translation_ratio": float(ratio[1])}


def degenerate(trials: int, seed: int, cell: Cell = EYE_IN_HAND) -> dict:
    """Undetermined directions named on one-axis and identical motions (minimum, maximum over trials).

    The motions that carry the information (``bMe_i`` eye in hand, ``eMb_i`` eye to hand) are pure
    rotations about one random axis (of the end-effector frame, or of the base), or all the same pose."""
    rng = np.random.default_rng(seed)
    counts: dict[str, list] = {"one axis": [], "identical": []}
    chain = cell.pairs.chain
    for _ in range(trials):
        sim = cell.simulate(8, rng)
        axis = se3.exp_so3(rng.normal(size=3)) @ [0.0, 0.0, 1.0]
        turns = se3.make_pose(se3.exp_so3(np.outer(np.linspace(0.0, 1.2, 8), axis)), np.zeros((8, 3)))
        for name, bMe in (("one axis", chain(chain(sim.bMe[:1]) @ turns)), ("identical", np.repeat(sim.bMe[:1], 8, axis=0))):
            cMo = cell.board_poses(sim, bMe)
            cMo[:, :3, 3] += rng.normal(size=(8, 3)) * 3e-4
            counts[name].append(len(cell.calibrate(bMe, cMo).diagnostics.unobservable))
    return {name: (min(values), max(values)) for name, values in counts.items()}


def _configuration_warned(result) -> bool:
    return any(w.code == "configuration" for w in result.diagnostics.warnings)


def mix_up(trials: int, seed: int, poses: int = 10) -> dict:
    """How often the configuration warning fires: on eye-in-hand data run eye to hand, the reverse, and on
    correct data of both (share of trials)."""
    rng = np.random.default_rng(seed)
    counts = {"eye-in-hand data, --eye-to-hand": 0, "eye-to-hand data, without it": 0, "correct data": 0}
    for _ in range(trials):
        in_hand, to_hand = EYE_IN_HAND.simulate(poses, rng), EYE_TO_HAND.simulate(poses, rng)
        counts["eye-in-hand data, --eye-to-hand"] += _configuration_warned(EYE_TO_HAND.calibrate(in_hand.bMe, in_hand.cMo))
        counts["eye-to-hand data, without it"] += _configuration_warned(EYE_IN_HAND.calibrate(to_hand.bMe, to_hand.cMo))
        counts["correct data"] += (_configuration_warned(EYE_IN_HAND.calibrate(in_hand.bMe, in_hand.cMo))
                                   + _configuration_warned(EYE_TO_HAND.calibrate(to_hand.bMe, to_hand.cMo)))
    return {"eye-in-hand data, --eye-to-hand": counts["eye-in-hand data, --eye-to-hand"] / trials,
            "eye-to-hand data, without it": counts["eye-to-hand data, without it"] / trials,
            "correct data": counts["correct data"] / (2 * trials)}

def _predicted_corner_rms(view, eMc, bMo, intrinsics) -> float:
    from camtip.vision.pnp import project_points

    predicted = project_points(se3.inverse(view.bMe @ eMc) @ bMo, view.object_points, intrinsics)
    return float(np.sqrt(np.mean(np.sum((predicted - view.image_points) ** 2, axis=1))))


def images(sets: int, seed: int) -> dict:
    """Rendered image datasets: camera error and leave-one-image-out corner RMS per method."""
    import sys
    import tempfile

    sys.path.insert(0, str(Path(__file__).parent))
    from handeye_images import BOARD, write_dataset as render_dataset

    from camtip import api

    errors: dict[str, list] = {}
    held_out: dict[str, list] = {}
    for k in range(sets):
        with tempfile.TemporaryDirectory() as scratch:
            folder = Path(scratch)
            truth = np.array(render_dataset(folder, 20, seed + k)["eMc"])
            full = api.handeye(folder, board=BOARD)
            views, intrinsics = full.images.views, full.images.intrinsics
            bMe, cMo = full.images.bMe, full.images.cMo
            estimates = {"camtip (images)": full.camera.aMb}
            for name, method in _opencv_methods().items():
                estimates[name] = opencv_hand_eye(bMe, cMo, method)
            for name, eMc in estimates.items():
                errors.setdefault(name, []).append(_error(eMc, truth))
            for i, view in enumerate(views):
                keep = np.delete(np.arange(len(views)), i)
                part = calibrate(Measurements(None, cMo[keep], bMe=bMe[keep], cMo_covariance=full.images.covariances[keep],
                                              numbers=[views[j].index for j in keep]), None)
                held_out.setdefault("camtip (images)", []).append(
                    _predicted_corner_rms(view, part.camera.aMb, part.target.aMb, intrinsics))
                for name, method in _opencv_methods().items():
                    eMc = opencv_hand_eye(bMe[keep], cMo[keep], method)
                    bMo = se3.mean_pose(bMe[keep] @ eMc @ cMo[keep])
                    held_out.setdefault(name, []).append(_predicted_corner_rms(view, eMc, bMo, intrinsics))
    return {name: (np.sqrt(np.mean([x[3:] @ x[3:] for x in errors[name]])),
                   np.sqrt(np.mean([x[:3] @ x[:3] for x in errors[name]])),
                   np.sqrt(np.mean(np.square(held_out[name])))) for name in errors}


def write_dataset(folder: Path, poses: int, seed: int) -> None:
    """One simulated dataset as ViSP writes it, with truth.txt."""
    from camtip.io.visp_yaml import write_pose_vector

    sim = simulate_hand_eye(poses, np.random.default_rng(seed))
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(poses):
        write_pose_vector(folder / f"pose_fPe_{k + 1}.yaml", sim.bMe[k], header="fPe (robot base -> end effector)")
        write_pose_vector(folder / f"pose_cPo_{k + 1}.yaml", sim.cMo[k], header="cPo (camera -> chessboard)")
    truth = sim.eMc_true
    (folder / "truth.txt").write_text(
        f"eMc translation {truth[:3, 3].tolist()}\neMc rpy {se3.matrix_to_rpy(truth[:3, :3]).tolist()}\n")
    print(f"wrote {poses} pose pairs and truth.txt to {folder}")


def print_accuracy(table: dict, nees: dict) -> None:
    """The accuracy table, and the ratios: camtip with the true noise / MAP, camtip estimating it / the best
    OpenCV method in each column (rotation and translation, each its own best)."""
    print("| method                  | rotation error (deg) | translation error (mm) | mean NEES |")
    print("|-------------------------|----------------------|------------------------|-----------|")
    for name, (rotation, translation) in table.items():
        shown = f"{nees[name]:9.2f}" if name in nees else "        -"
        print(f"| {name:23s} | {np.degrees(rotation):20.4f} | {1e3 * translation:22.3f} | {shown} |")
    informed, best = table["camtip, noise in setup"], table["MAP (true noise)"]
    blind = table["camtip, noise estimated"]
    opencv = np.min([v for k, v in table.items() if k.startswith("OpenCV")], axis=0)
    print(f"camtip (noise in setup) / MAP: rotation {informed[0] / best[0]:.3f}, translation "
          f"{informed[1] / best[1]:.3f}; camtip (noise estimated) / best OpenCV: rotation "
          f"{blind[0] / opencv[0]:.3f}, translation {blind[1] / opencv[1]:.3f}")
    print(f"camtip (noise in setup) / best OpenCV: rotation {informed[0] / opencv[0]:.3f}, translation "
          f"{informed[1] / opencv[1]:.3f}")


def print_robustness(cell: Cell, trials: int, seed: int) -> None:
    """The misdetected board and the degenerate motions of ``cell``."""
    bad = misdetection(trials, seed, cell=cell)
    print(f"\n{cell.title}: one misdetected board (5 cm / 5 deg) among 20 poses, {trials} trials: named in outliers "
          f"(by file number) in {100 * bad['recall']:.1f}% of trials; camera error / without that pose: rotation "
          f"{bad['rotation_ratio']:.3f}, translation {bad['translation_ratio']:.3f}")
    counts = degenerate(trials, seed, cell)
    print("Undetermined directions named (min, max over trials): "
          + "; ".join(f"{name}: {low}..{high}" for name, (low, high) in counts.items()))


def few_poses(trials: int, seed: int, sizes, cell: Cell = EYE_IN_HAND) -> list[tuple[str, int, float, float, float]]:
    """Issue 27 item 5: with the noise estimated from few poses, the camera's mean NEES and its error over the
    best OpenCV method (rotation, translation; each column's own best), on the held-out (robot-dominated) and the
    default generators: ``(generator, poses, NEES, rotation ratio, translation ratio)`` rows."""
    rows = []
    for label, generator in (("held-out (robot 2 mm / 2 mrad)", HELD_OUT), ("default", None)):
        for poses in sizes:
            table, nees = accuracy(poses, trials, seed, generator, cell)
            best = np.min([v for k, v in table.items() if k.startswith("OpenCV")], axis=0)
            blind = table["camtip, noise estimated"]
            rows.append((label, poses, nees["camtip, noise estimated"], blind[0] / best[0], blind[1] / best[1]))
    return rows


def systematic(datasets: int, count: int, seed: int, rescue: bool = True) -> dict:
    """The arm's systematic error (camtip.arm's UR10e, kinematic errors twice its defaults, the recorded poses
    from the nominal kinematics, board poses with 0.3 px corner covariances): per dataset the full set and its
    leave-one-out subsets, the noise estimated. ``rescue=False`` runs without the rescue of a gating that
    rejects more than a third (``MAX_RESCUES = 0``): the behaviour before it. Shares over every run; errors
    (RMS over the full sets) of camtip and of the best OpenCV method against the true optical frame."""
    from camtip import arm
    from camtip.estimation import solver
    from camtip.simulate_arm import arm_cell

    saved, solver.MAX_RESCUES = solver.MAX_RESCUES, solver.MAX_RESCUES if rescue else 0
    runs = determined = rejected = excess = 0
    errors, opencv = [], []
    try:
        for k in range(datasets):
            rng = np.random.default_rng(seed + k)
            errors_drawn = arm.draw_kinematic_errors(6, rng, translation_m=2 * arm.DEFAULT_PLACEMENT_TRANSLATION_M,
                                                     rotation_rad=2 * arm.DEFAULT_PLACEMENT_ROTATION_RAD,
                                                     zero_offset_rad=2 * arm.DEFAULT_ZERO_OFFSET_RAD)
            cell = arm_cell(arm.simulate_arm_views(count, rng, errors=errors_drawn), rng)
            bMe = cell.views.bMe_recorded
            data = Measurements(None, cell.cMo, bMe=bMe, cMo_covariance=cell.covariances,
                                numbers=list(range(1, count + 1)))
            for keep in [np.arange(count)] + [np.delete(np.arange(count), i) for i in range(count)]:
                result = calibrate(data.subset(keep), None)
                runs += 1
                determined += result.determined
                rejected += len(result.diagnostics.outliers) > len(keep) / 3
                if len(keep) == count:
                    excess += any(w.code == "robot_noise_excess" for w in result.diagnostics.warnings)
                    errors.append(_error(result.camera.aMb, cell.eMk_true))
                    opencv.append([_error(opencv_hand_eye(bMe, cell.cMo, m), cell.eMk_true)
                                   for m in _opencv_methods().values()])
    finally:
        solver.MAX_RESCUES = saved
    rms = lambda xs: np.sqrt(np.mean([[x[3:] @ x[3:], x[:3] @ x[:3]] for x in xs], axis=0))  # noqa: E731
    best = np.min([rms([row[m] for row in opencv]) for m in range(len(opencv[0]))], axis=0)
    return {"runs": runs, "determined": determined / runs, "eaten": rejected / runs, "excess": excess / datasets,
            "camtip": rms(errors), "opencv": best}


def print_systematic(args) -> None:
    count = max(args.poses)
    print(f"\nThe arm's systematic error (camtip.arm, kinematic errors 2 x its defaults), {args.image_sets * 5} "
          f"datasets of {count} views and their leave-one-out subsets, seed {args.seed}, noise estimated")
    print("| gating                 | runs | determined | > 1/3 rejected | robot_noise_excess (full sets) "
          "| camtip error (deg, mm) | best OpenCV (deg, mm) |")
    print("|------------------------|------|------------|----------------|--------------------------------"
          "|------------------------|-----------------------|")
    for label, rescue in (("rescued (this version)", True), ("without the rescue", False)):
        row = systematic(args.image_sets * 5, count, args.seed, rescue)
        print(f"| {label:22s} | {row['runs']:4d} | {100 * row['determined']:9.1f}% | {100 * row['eaten']:13.1f}% "
              f"| {100 * row['excess']:29.1f}% | {np.degrees(row['camtip'][0]):9.3f}, {1e3 * row['camtip'][1]:9.2f} "
              f"| {np.degrees(row['opencv'][0]):9.3f}, {1e3 * row['opencv'][1]:8.2f} |")


def repeatability_alarms(trials: int, seed: int, sizes) -> dict[tuple[str, int], int]:
    """How often ``robot_noise_excess`` fires on correct data (the generators' default noise, no setup): per
    configuration and pose count, the number of the ``trials`` seeded datasets it fired on."""
    counts = {}
    for cell in (EYE_IN_HAND, EYE_TO_HAND):
        for poses in sizes:
            rng = np.random.default_rng(seed)
            counts[cell.title, poses] = sum(
                any(w.code == "robot_noise_excess" for w in cell.calibrate(sim.bMe, sim.cMo).diagnostics.warnings)
                for sim in (cell.simulate(poses, rng) for _ in range(trials)))
    return counts


def print_repeatability_alarms(args) -> None:
    counts = repeatability_alarms(args.trials, args.seed, args.poses)
    print(f"\nrobot_noise_excess on correct data (default noise, default robot_repeatability), seed {args.seed}: "
          + "; ".join(f"{title}, {poses} poses: {n} of {args.trials}" for (title, poses), n in counts.items())
          + f"; all: {sum(counts.values())} of {args.trials * len(counts)}")


def print_few_poses(args) -> None:
    cell = EYE_TO_HAND if args.configuration == "eye-to-hand" else EYE_IN_HAND
    print(f"\nNoise estimated from few poses, {args.trials} trials per row, seed {args.seed} ({cell.title})")
    print("| generator                      | poses | mean NEES | rotation / best OpenCV | translation / best OpenCV |")
    print("|--------------------------------|-------|-----------|------------------------|---------------------------|")
    for label, poses, nees, rotation, translation in few_poses(args.trials, args.seed, args.poses, cell):
        print(f"| {label:30s} | {poses:5d} | {nees:9.2f} | {rotation:22.3f} | {translation:25.3f} |")


def run_eye_in_hand(args) -> None:
    for label, generator in (("", None), (", held-out generator (robot 2 mm / 2 mrad, board 0.5 mm / 1 mrad)", HELD_OUT)):
        for poses in args.poses:
            table, nees = accuracy(poses, args.trials, args.seed, generator)
            print(f"\n{poses} poses, {args.trials} trials, seed {args.seed}{label} (RMS over trials)")
            print_accuracy(table, nees)
    print_robustness(EYE_IN_HAND, max(args.trials // 2, 20), args.seed)
    if args.image_sets:
        table = images(args.image_sets, args.seed)
        print(f"\nFrom rendered images, {args.image_sets} datasets of 20 poses (robot noise 0.5 mm / 0.5 mrad), "
              "RMS over datasets")
        print("| method            | rotation error (deg) | translation error (mm) | leave-one-image-out corner RMS (px) |")
        print("|-------------------|----------------------|------------------------|-------------------------------------|")
        for name, (rotation, translation, corners) in table.items():
            print(f"| {name:17s} | {np.degrees(rotation):20.4f} | {1e3 * translation:22.3f} | {corners:35.3f} |")


def run_eye_to_hand(args) -> None:
    worst = check_opencv(EYE_TO_HAND)
    if worst > 1e-9:
        raise SystemExit(f"OpenCV's eye-to-hand directions are wrong: an error of {worst:.3g} on noise-free data")
    print(f"\nEye to hand: OpenCV on noise-free data, largest error {worst:.1e} (m or rad)")
    for poses in args.poses:
        table, nees = accuracy(poses, args.trials, args.seed, cell=EYE_TO_HAND)
        print(f"\nEye to hand, {poses} poses, {args.trials} trials, seed {args.seed} (RMS over trials of bMc)")
        print_accuracy(table, nees)
    trials = max(args.trials // 2, 20)
    print_robustness(EYE_TO_HAND, trials, args.seed)
    shares = mix_up(trials, args.seed)
    print(f"Configuration warning, {trials} trials of 10 poses: "
          + "; ".join(f"{name}: {100 * share:.1f}%" for name, share in shares.items()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--poses", type=int, nargs="+", default=[5, 10, 20])
    parser.add_argument("--image-sets", type=int, default=4, help="rendered image datasets of 20 poses")
    parser.add_argument("--configuration", choices=["eye-in-hand", "eye-to-hand", "both"], default="both")
    parser.add_argument("--write", type=Path, help="write one dataset in ViSP's format and stop")
    parser.add_argument("--systematic", action="store_true",
                        help="only the arm's systematic error: 5 x --image-sets datasets of max(--poses) views")
    parser.add_argument("--repeatability-alarms", action="store_true",
                        help="only the false alarms of robot_noise_excess on correct data (--trials per row)")
    parser.add_argument("--few-poses", action="store_true",
                        help="only the table of the noise estimated from few poses (NEES, error / best OpenCV)")
    args = parser.parse_args()
    if args.write:
        write_dataset(args.write, args.poses[0], args.seed)
        return
    if args.few_poses:
        print_few_poses(args)
        return
    if args.systematic:
        print_systematic(args)
        return
    if args.repeatability_alarms:
        print_repeatability_alarms(args)
        return
    if args.configuration != "eye-to-hand":
        run_eye_in_hand(args)
    if args.configuration != "eye-in-hand":
        run_eye_to_hand(args)


if __name__ == "__main__":
    main()
