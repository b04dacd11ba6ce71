"""Simulated calibration data with ground truth: pure math, no I/O.

The cell's geometry is that of the public UR10e pointing demo (docs/simulate.md): the nominal camera
pose of ``ref_camera_link`` in ``ur10e_d435_mount_link``, the tooltip 0.25 m along z, one
published hole at (0.1075, 0, 1.32) m in the part frame. The procedure:

- the true camera pose is drawn from the prior, ``eMc_true = eMc_nominal @ exp(xi)``,
  ``xi ~ N(0, diag(prior_std^2))``;
- for each measurement the hole sits at ``p_i = e_t + Delta_i`` in the end-effector
  frame; the recorded offset is ``Delta_i`` rounded to the slider step;
- the end effector points down at the hole, tilted by ``tilt_rad`` about a random
  horizontal axis and turned about the tool axis; the part pose seen by the camera is
  ``cMo_i = inverse(oMe_i @ eMc_true)``, perturbed by the localisation noise
  (translation along the camera axes, rotation in the part frame);
- a gross error replaces ``cMo_i`` by one whose hole is ``gross_error_m`` away, as a
  flipped or mismatched localisation does.

The truth of the tooltip is ``e_t + mean(Delta_i)`` with the unrounded offsets.

Robot poses (for the fused estimate): the part sits at a random fixed pose ``bMo`` in
the robot base ``b`` (a yaw about the vertical and a position about a metre from the base),
the true end-effector poses are ``bMo @ oMe_i``, and the recorded ones
``bMe_i = bMo @ oMe_i @ exp(d_i)`` with ``d_i`` the setup's ``robot_pose_noise`` (end-effector
frame). They are drawn after everything else, so the rest of a dataset does not depend
on them; ``Scenario.robot_poses`` puts them in the measurements.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import se3
from .planning.offsets import sample_orientations
from .model import DEFAULT_LOCALIZATION_NOISE, DEFAULT_TARGET_NOISE, LocalizationNoise, Measurements, Setup

CELL_HOLE_IN_PART = np.array([0.1075, 0.0, 1.32])
CELL_TOOLTIP_NOMINAL = np.array([0.0, 0.0, 0.25])
CELL_CAMERA_TRANSLATION = np.array([0.0023, 0.1175, -0.0101])
CELL_CAMERA_RPY = np.array([-0.0128, -1.0544, -1.5579])

LAYOUTS = ("box", "plane", "line", "same")


def cell_setup(**overrides) -> Setup:
    """The UR10e cell's setup (docs/simulate.md) with the default tolerances."""
    values = dict(
        hole_in_part=CELL_HOLE_IN_PART.copy(),
        tooltip_nominal=CELL_TOOLTIP_NOMINAL.copy(),
        eMc_nominal=se3.make_pose(se3.rpy_to_matrix(CELL_CAMERA_RPY), CELL_CAMERA_TRANSLATION),
        localization_noise=LocalizationNoise(DEFAULT_LOCALIZATION_NOISE.translation_m.copy(),
                                             DEFAULT_LOCALIZATION_NOISE.rotation_rad),
    )
    values.update(overrides)
    return Setup(**values)


@dataclass
class Scenario:
    """How a simulated calibration is taken.

    Attributes
    ----------
    measurements : int
    offset_spread_m : float
        Offsets are drawn within +-spread per axis of the end-effector frame.
    layout : str
        ``box`` (3D), ``plane`` (the xy plane), ``line`` (one random direction) or ``same``
        (one offset for every measurement: the tooltip stays in the same hole).
    tilt_rad : float
        Tilt of each orientation away from pointing straight down.
    gross_errors : int
        Number of measurements whose part pose is grossly wrong.
    robot_poses : bool
        Put the recorded end-effector poses ``bMe_i`` in the measurements (the CSV tag ``oMe``).
    gross_error_m : tuple of float
        Range of the displacement of the hole by a gross error.
    offsets : ndarray, shape (measurements, 3), optional
        The true offsets (end-effector frame, m) of a planned design; when given, they
        replace ``layout`` and ``offset_spread_m``.
    """

    measurements: int = 12
    offset_spread_m: float = 0.06
    layout: str = "box"
    tilt_rad: float = np.deg2rad(25.0)
    gross_errors: int = 0
    robot_poses: bool = False
    gross_error_m: tuple[float, float] = (0.02, 0.06)
    offsets: np.ndarray | None = None


@dataclass
class Simulation:
    """A simulated dataset and its truth.

    Attributes
    ----------
    measurements : Measurements
        What the widget would have written (offsets rounded to the slider step).
    setup : Setup
    eMc_true : ndarray, shape (4, 4)
    tooltip_true : ndarray, shape (3,)
        ``e_t + mean(Delta_i)`` of the unrounded offsets, end-effector frame.
    oMe : ndarray, shape (N, 4, 4)
        The end-effector poses in the part frame (robot poses, for the fused estimate).
    outliers : ndarray of int
        Indices of the gross errors.
    bMo_true : ndarray, shape (4, 4)
        The part in the robot base.
    bMe : ndarray, shape (N, 4, 4)
        The end-effector poses in the robot base as the robot recorded them (with noise).
    """

    measurements: Measurements
    setup: Setup
    eMc_true: np.ndarray
    tooltip_true: np.ndarray
    oMe: np.ndarray
    outliers: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    bMo_true: np.ndarray = field(default_factory=lambda: np.eye(4))
    bMe: np.ndarray | None = None

    @property
    def xi_true(self) -> np.ndarray:
        """``log(inverse(eMc_nominal) @ eMc_true)``: the truth as a twist from the nominal."""
        return se3.log_se3(se3.inverse(self.setup.eMc_nominal) @ self.eMc_true)


def _offsets(scenario: Scenario, rng: np.random.Generator) -> np.ndarray:
    n, spread = scenario.measurements, scenario.offset_spread_m
    if scenario.offsets is not None:
        offsets = np.asarray(scenario.offsets, dtype=float)
        if offsets.shape != (n, 3):
            raise ValueError(f"expected offsets of shape ({n}, 3), got {offsets.shape}")
        return offsets.copy()
    if scenario.layout == "box":
        return rng.uniform(-spread, spread, size=(n, 3))
    if scenario.layout == "plane":
        return np.column_stack([rng.uniform(-spread, spread, size=(n, 2)), np.zeros(n)])
    if scenario.layout == "line":
        direction = rng.normal(size=3)
        return rng.uniform(-spread, spread, size=(n, 1)) * (direction / np.linalg.norm(direction))
    if scenario.layout == "same":
        return np.repeat(rng.uniform(-spread, spread, size=(1, 3)), n, axis=0)
    raise ValueError(f"expected a layout among {LAYOUTS}, got {scenario.layout!r}")


def perturb_part_poses(cMo: np.ndarray, noise: LocalizationNoise, rng: np.random.Generator) -> np.ndarray:
    """Part poses (N, 4, 4) with localisation noise: translation along the camera axes,
    rotation applied on the right (in the part frame). Returns a new array."""
    cMo = np.array(cMo, dtype=float)
    count = len(cMo)
    cMo[:, :3, 3] += rng.normal(size=(count, 3)) * noise.translation_m
    cMo[:, :3, :3] = cMo[:, :3, :3] @ se3.exp_so3(rng.normal(size=(count, 3)) * noise.rotation_rad)
    return cMo


def simulate(scenario: Scenario, rng: np.random.Generator, setup: Setup | None = None) -> Simulation:
    """Draw one calibration dataset with its truth.

    Parameters
    ----------
    scenario : Scenario
    rng : numpy.random.Generator
    setup : Setup, optional
        Geometry, prior and noise; the UR10e cell's (:func:`cell_setup`) by default. Its
        ``localization_noise`` is the noise applied (none when it is ``None``).

    Returns
    -------
    Simulation
    """
    setup = setup if setup is not None else cell_setup()
    n = scenario.measurements
    prior_std = np.array([setup.prior_std_translation_m] * 3 + [setup.prior_std_rotation_rad] * 3)
    eMc_true = setup.eMc_nominal @ se3.exp_se3(rng.normal(size=6) * prior_std)
    offsets_true = _offsets(scenario, rng)
    step = setup.offset_resolution_m
    offsets_recorded = np.round(offsets_true / step) * step if step > 0 else offsets_true.copy()
    points_e = setup.tooltip_nominal + offsets_true

    oRe = sample_orientations((n,), scenario.tilt_rad, rng)
    oMe = se3.make_pose(oRe, setup.hole_in_part - np.einsum("nij,nj->ni", oRe, points_e))
    cMo = se3.inverse(oMe @ eMc_true)

    if setup.localization_noise is not None:
        cMo = perturb_part_poses(cMo, setup.localization_noise, rng)
    outliers = np.sort(rng.choice(n, size=scenario.gross_errors, replace=False))
    for index in outliers:
        direction = rng.normal(size=3)
        cMo[index, :3, 3] += direction / np.linalg.norm(direction) * rng.uniform(*scenario.gross_error_m)

    bMo_true, bMe = _robot_poses(oMe, setup, rng)
    measurements = Measurements(offsets_recorded, cMo, [("simulated", i + 1) for i in range(n)],
                                bMe=bMe.copy() if scenario.robot_poses else None)
    return Simulation(measurements, setup, eMc_true, points_e.mean(axis=0), oMe, outliers, bMo_true, bMe)


def _robot_poses(oMe: np.ndarray, setup: Setup, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random part pose in the base and the recorded end-effector poses ``bMe_i`` with robot noise."""
    yaw = rng.uniform(-np.pi, np.pi)
    position = np.array([rng.uniform(0.6, 1.0), rng.uniform(-0.3, 0.3), rng.uniform(-1.4, -1.2)])
    # The hole (1.32 m up the part frame) then sits about 0.1 m above the robot's base plane.
    bMo = se3.make_pose(se3.exp_so3(np.array([0.0, 0.0, yaw])), position)
    noise = setup.robot_pose_noise
    sigma = np.array([noise.translation_m] * 3 + [noise.rotation_rad] * 3)
    bMe = bMo @ oMe @ se3.exp_se3(rng.normal(size=(len(oMe), 6)) * sigma)
    return bMo, bMe


def simulate_at_poses(bMe_true: np.ndarray, setup: Setup, bMo_true: np.ndarray,
                      rng: np.random.Generator) -> Simulation:
    """A fused calibration taken at given end-effector poses (a robot-pose plan), with its truth.

    The robot stands at ``bMe_true`` (N, 4, 4, in the base) for every measurement; the part
    is at ``bMo_true``. The hole then sits at ``p_i = inverse(bMe_i) @ bMo @ o_h`` in the
    end-effector frame, so the offset that aligns the tooltip with it is ``p_i - e_t``
    (recorded rounded to the slider step). The true camera is drawn from the prior, the
    part poses seen get the localisation noise and the recorded robot poses the robot
    noise, in that order, as :func:`simulate` does.

    Returns
    -------
    Simulation
        ``measurements.bMe`` holds the recorded (noisy) robot poses; ``tooltip_true`` is
        ``mean(p_i)``.
    """
    bMe_true = np.asarray(bMe_true, dtype=float).reshape(-1, 4, 4)
    count = len(bMe_true)
    prior_std = np.array([setup.prior_std_translation_m] * 3 + [setup.prior_std_rotation_rad] * 3)
    eMc_true = setup.eMc_nominal @ se3.exp_se3(rng.normal(size=6) * prior_std)
    points_e = se3.transform_points(se3.inverse(bMe_true), se3.transform_points(bMo_true, setup.hole_in_part))
    step = setup.offset_resolution_m
    offsets_true = points_e - setup.tooltip_nominal
    offsets_recorded = np.round(offsets_true / step) * step if step > 0 else offsets_true.copy()
    cMo = se3.inverse(bMe_true @ eMc_true) @ bMo_true
    if setup.localization_noise is not None:
        cMo = perturb_part_poses(cMo, setup.localization_noise, rng)
    noise = setup.robot_pose_noise
    sigma = np.array([noise.translation_m] * 3 + [noise.rotation_rad] * 3)
    bMe = bMe_true @ se3.exp_se3(rng.normal(size=(count, 6)) * sigma)
    measurements = Measurements(offsets_recorded, cMo, [("simulated", i + 1) for i in range(count)], bMe=bMe.copy())
    return Simulation(measurements, setup, eMc_true, points_e.mean(axis=0), se3.inverse(bMo_true) @ bMe_true,
                      bMo_true=np.array(bMo_true, dtype=float), bMe=bMe)


@dataclass
class HandEyeSimulation:
    """Simulated chessboard hand-eye data (eye in hand) with its truth.

    Attributes
    ----------
    bMe : ndarray, shape (N, 4, 4)
        End effector in the robot base, as recorded (robot noise).
    cMo : ndarray, shape (N, 4, 4)
        Target in the camera frame, as detected (detection noise).
    eMc_true, bMo_true : ndarray, shape (4, 4)
    """

    bMe: np.ndarray
    cMo: np.ndarray
    eMc_true: np.ndarray
    bMo_true: np.ndarray


CHESSBOARD_NOISE = DEFAULT_TARGET_NOISE


def simulate_hand_eye(count: int, rng: np.random.Generator, *, tilt_rad: float = np.deg2rad(30.0),
                      noise: LocalizationNoise = CHESSBOARD_NOISE, robot_noise=None,
                      eMc_true: np.ndarray | None = None) -> HandEyeSimulation:
    """Eye-in-hand views of a chessboard from ``count`` viewpoints around it.

    The camera (UR10e cell's nominal pose, perturbed by the mounting tolerance unless
    ``eMc_true`` is given) looks at the target from 0.4 to 0.7 m, its depth axis (x of
    ``ref_camera_link``) through the target's origin, from directions up to ``tilt_rad``
    off the target's normal and turned at random about the depth axis. ``cMo`` gets
    ``noise`` (translation along the camera axes, rotation), ``bMe`` the robot noise
    (``RobotPoseNoise()`` by default) as right twists.
    """
    setup = cell_setup()
    if eMc_true is None:
        prior_std = np.array([setup.prior_std_translation_m] * 3 + [setup.prior_std_rotation_rad] * 3)
        eMc_true = setup.eMc_nominal @ se3.exp_se3(rng.normal(size=6) * prior_std)
    bMo = se3.make_pose(se3.exp_so3(np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi)])),
                        np.array([rng.uniform(0.5, 0.8), rng.uniform(-0.3, 0.3), 0.0]))
    oMc = np.empty((count, 4, 4))
    for k in range(count):
        azimuth, tilt = rng.uniform(0, 2 * np.pi), rng.uniform(0.3, 1.0) * tilt_rad
        view = se3.exp_so3(np.array([np.cos(azimuth), np.sin(azimuth), 0.0]) * tilt) @ np.array([0.0, 0.0, 1.0])
        depth = -view  # the camera's x axis points from the camera to the target
        helper = np.array([1.0, 0.0, 0.0]) if abs(depth[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        y = np.cross(depth, helper)
        y /= np.linalg.norm(y)
        rotation = np.column_stack([depth, y, np.cross(depth, y)])
        rotation = rotation @ se3.exp_so3(np.array([rng.uniform(-np.pi, np.pi), 0.0, 0.0]))
        oMc[k] = se3.make_pose(rotation, view * rng.uniform(0.4, 0.7) + rng.normal(size=3) * 0.02)
    bMe, cMo = _noisy_pairs(bMo @ oMc @ se3.inverse(eMc_true), se3.inverse(oMc), rng, noise, robot_noise)
    return HandEyeSimulation(bMe, cMo, eMc_true, bMo)


def _noisy_pairs(bMe_true: np.ndarray, cMo_true: np.ndarray, rng: np.random.Generator, noise: LocalizationNoise,
                 robot_noise) -> tuple[np.ndarray, np.ndarray]:
    """``(bMe, cMo)`` (N, 4, 4) as recorded: ``cMo`` with ``noise`` (translation along the camera axes, then
    rotation on the right), ``bMe`` with the robot noise (``RobotPoseNoise()`` when None) as right twists."""
    from .model import RobotPoseNoise

    count = len(bMe_true)
    cMo = cMo_true.copy()
    cMo[:, :3, 3] += rng.normal(size=(count, 3)) * noise.translation_m
    cMo[:, :3, :3] = cMo[:, :3, :3] @ se3.exp_so3(rng.normal(size=(count, 3)) * noise.rotation_rad)
    robot_noise = robot_noise if robot_noise is not None else RobotPoseNoise()
    sigma = np.array([robot_noise.translation_m] * 3 + [robot_noise.rotation_rad] * 3)
    return bMe_true @ se3.exp_se3(rng.normal(size=(count, 6)) * sigma), cMo


@dataclass
class EyeToHandSimulation:
    """Simulated eye-to-hand board data (camera fixed in the cell, board on the flange) with its truth.

    Attributes
    ----------
    bMe : ndarray, shape (N, 4, 4)
        End effector in the robot base, as recorded (robot noise), m.
    cMo : ndarray, shape (N, 4, 4)
        Board in the camera frame, as detected (detection noise), m.
    bMc_true : ndarray, shape (4, 4)
        The camera in the robot base.
    eMo_true : ndarray, shape (4, 4)
        The board on the end effector.
    """

    bMe: np.ndarray
    cMo: np.ndarray
    bMc_true: np.ndarray
    eMo_true: np.ndarray


EYE_TO_HAND_WORKSPACE = np.array([0.55, 0.0, 0.35])
"""Where the board is shown to the fixed camera, robot base frame, m."""
EYE_TO_HAND_CAMERA = np.array([1.35, 0.45, 1.05])
"""The fixed camera's nominal position in the robot base, m (1.1-1.2 m from the workspace)."""


def _looking_at(position: np.ndarray, target: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose x axis (the depth of ``ref_camera_link``) points from ``position`` to ``target``."""
    depth = (target - position) / np.linalg.norm(target - position)
    helper = np.array([0.0, 0.0, 1.0]) if abs(depth[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(helper, depth)
    y /= np.linalg.norm(y)
    return np.column_stack([depth, y, np.cross(depth, y)])


def simulate_eye_to_hand(count: int, rng: np.random.Generator, *, tilt_rad: float = np.deg2rad(30.0),
                         noise: LocalizationNoise = CHESSBOARD_NOISE, robot_noise=None,
                         axis_b: np.ndarray | None = None) -> EyeToHandSimulation:
    """A camera fixed about 1.2 m from the workspace watching a board on the flange, ``count`` poses.

    The camera (``ref_camera_link`` convention: x is the depth) sits near
    :data:`EYE_TO_HAND_CAMERA` (±5 cm, ±3 deg at random) looking at
    :data:`EYE_TO_HAND_WORKSPACE`; the board is 8-15 cm out of the flange, its normal
    (z) back towards the flange. Each pose shows the board within ±12 cm of the workspace
    point, its normal towards the camera, tilted up to ``tilt_rad`` about a random axis (or
    about ``axis_b``, a unit vector in the base frame: all rotations about one axis) and
    turned up to ±45 deg about the viewing direction. ``cMo`` gets ``noise`` (translation
    along the camera axes, rotation), ``bMe`` the robot noise (``RobotPoseNoise()`` by
    default), both as right twists, as :func:`simulate_hand_eye`.
    """
    position = EYE_TO_HAND_CAMERA + rng.uniform(-0.05, 0.05, size=3)
    bMc = se3.make_pose(_looking_at(position, EYE_TO_HAND_WORKSPACE) @ se3.exp_so3(rng.normal(size=3) * 0.05),
                        position)
    flip = se3.exp_so3(np.array([np.pi, 0.0, 0.0]))  # the board's z points back at the flange
    eMo = se3.make_pose(flip @ se3.exp_so3(rng.normal(size=3) * 0.2),
                        np.array([rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), rng.uniform(0.08, 0.15)]))
    facing = _looking_at(EYE_TO_HAND_WORKSPACE, position)[:, [1, 2, 0]]  # board z (normal) towards the camera
    bMo = np.empty((count, 4, 4))
    for k in range(count):
        if axis_b is None:
            azimuth = rng.uniform(0, 2 * np.pi)
            axis = facing @ np.array([np.cos(azimuth), np.sin(azimuth), 0.0])
            turn = se3.exp_so3(axis * rng.uniform(0.3, 1.0) * tilt_rad) \
                @ se3.exp_so3(facing[:, 2] * rng.uniform(-1.0, 1.0) * np.pi / 4)
        else:
            turn = se3.exp_so3(np.asarray(axis_b, dtype=float) * rng.uniform(-1.0, 1.0) * tilt_rad)
        bMo[k] = se3.make_pose(turn @ facing, EYE_TO_HAND_WORKSPACE + rng.uniform(-0.12, 0.12, size=3))
    bMe, cMo = _noisy_pairs(bMo @ se3.inverse(eMo), se3.inverse(bMc) @ bMo, rng, noise, robot_noise)
    return EyeToHandSimulation(bMe, cMo, bMc, eMo)


OPTICAL_IN_REFERENCE = se3.pose_from_translation_quaternion(np.array([0.011, 0.033, 0.013]),
                                                            np.array([-0.5, 0.5, -0.5, 0.5]))
"""The RealSense D435 colour optical frame (z along the optical axis) in its reference link (x the depth):
about (11, 33, 13) mm, quaternion (x, y, z, w) = (-0.5, 0.5, -0.5, 0.5) (the public D435 model)."""
EYE_TO_HAND_SQUARES = (9, 6, 0.04)
"""The board on the flange of rendered eye-to-hand images: 9 x 6 inner corners of 40 mm (about 21 px a
square at the fixed camera's 1.1-1.2 m)."""


@dataclass
class EyeToHandImages:
    """Rendered eye-to-hand images (the fixed camera sees the board on the flange) with their truth.

    Attributes
    ----------
    images : list of ndarray of uint8, shape (height, width)
        One grayscale image per pose.
    bMe : ndarray, shape (N, 4, 4)
        End effector in the robot base, as recorded (robot noise), m.
    bMc_true : ndarray, shape (4, 4)
        The camera's optical frame (z along the optical axis) in the robot base, m.
    eMo_true : ndarray, shape (4, 4)
        The board's pattern frame (OpenCV's: origin at the first inner corner, z into the board) on
        the end effector, m.
    cMo_true : ndarray, shape (N, 4, 4)
        The pattern frame in the optical frame at each pose (what the images show), m.
    board : camtip.vision.boards.BoardSpec
    intrinsics : camtip.io.camera_model.CameraIntrinsics
    """

    images: list
    bMe: np.ndarray
    bMc_true: np.ndarray
    eMo_true: np.ndarray
    cMo_true: np.ndarray
    board: object
    intrinsics: object


def _pattern_in_board(board) -> np.ndarray:
    """``oMp``: the pattern frame ``p`` in the generator's board frame ``o`` (z towards the camera): turned by
    pi about x (z into the board, away from the camera), the pattern's centre at ``o``'s origin."""
    low, high = board.extent()
    flip = se3.exp_so3(np.array([np.pi, 0.0, 0.0]))
    return se3.make_pose(flip, -flip @ np.r_[(low + high) / 2, 0.0])


def render_eye_to_hand(count: int, rng: np.random.Generator, *, tilt_rad: float = np.deg2rad(30.0), robot_noise=None,
                       blur_px: float = 0.8, noise_grey: float = 3.0, board=None, intrinsics=None) -> EyeToHandImages:
    """The poses of :func:`simulate_eye_to_hand` (exact board poses) rendered as the fixed camera's images.

    The camera is the D435 colour stream of the cell (640 x 480, fx 606.6, fy 605.5, cx 320.6, cy 243.5,
    no distortion), its optical frame :data:`OPTICAL_IN_REFERENCE` from the generator's camera; the board
    :data:`EYE_TO_HAND_SQUARES` (a chessboard), its centre at the generator's board origin. Each image gets
    a Gaussian blur of ``blur_px`` and noise of ``noise_grey`` grey levels (:func:`camtip.vision.render.render_board`);
    the recorded ``bMe`` the robot noise. Needs OpenCV.
    """
    from .io.camera_model import CameraIntrinsics
    from .vision.boards import BoardSpec
    from .vision.render import render_board

    board = board if board is not None else BoardSpec.chessboard(*EYE_TO_HAND_SQUARES)
    if intrinsics is None:
        intrinsics = CameraIntrinsics.from_values(606.6, 605.5, 320.6, 243.5, width=640, height=480)
    exact = LocalizationNoise(np.zeros(3), 0.0)
    simulation = simulate_eye_to_hand(count, rng, tilt_rad=tilt_rad, noise=exact, robot_noise=robot_noise)
    oMp = _pattern_in_board(board)
    cMo = se3.inverse(OPTICAL_IN_REFERENCE) @ simulation.cMo @ oMp
    images = [render_board(board, pose, intrinsics, blur_sigma_px=blur_px, noise_std=noise_grey, rng=rng,
                           supersample=2) for pose in cMo]
    return EyeToHandImages(images, simulation.bMe, simulation.bMc_true @ OPTICAL_IN_REFERENCE,
                           simulation.eMo_true @ oMp, cMo, board, intrinsics)
BOARD_POSE_STD = (0.005, 0.01)
"""1-sigma (m, rad) of the true board pose around a board-view plan's rough ``board_in_base``."""


@dataclass
class BoardViewSimulation:
    """A hand-eye calibration taken at a board-view plan's stops, with its truth.

    Attributes
    ----------
    bMe : ndarray, shape (N, 4, 4)
        End effector in the robot base as recorded (robot noise), m.
    cMo_true : ndarray, shape (N, 4, 4)
        The board in the optical frame at each stop (what the images show).
    cMo : ndarray, shape (N, 4, 4)
        ``cMo_true`` with the board-pose noise of ``board_covariances`` (a right twist), or
        ``cMo_true`` when none was given.
    eMc_true, bMo_true : ndarray, shape (4, 4)
        The optical frame in the end effector, the board in the robot base.
    """

    bMe: np.ndarray
    cMo_true: np.ndarray
    cMo: np.ndarray
    eMc_true: np.ndarray
    bMo_true: np.ndarray


def simulate_board_views(bMe_true: np.ndarray, eMc_nominal: np.ndarray, bMo_nominal: np.ndarray,
                         prior_std: np.ndarray, robot_noise, rng: np.random.Generator,
                         board_covariances: np.ndarray | None = None) -> BoardViewSimulation:
    """Eye-in-hand board views taken with the robot at ``bMe_true`` (N, 4, 4, the plan's stops).

    In this order: the true camera ``eMc_nominal @ exp(xi)``, ``xi ~ N(0, diag(prior_std^2))``
    (``prior_std`` (6,), m and rad); the true board ``bMo_nominal @ exp(eta)`` with
    :data:`BOARD_POSE_STD`; the recorded robot poses ``bMe_true @ exp(d_e)`` with
    ``robot_noise`` (a :class:`camtip.model.RobotPoseNoise`); then, when
    ``board_covariances`` (N, 6, 6) are given, the detected board poses
    ``cMo_true @ exp(d_o)``, ``d_o ~ N(0, C_k)``.
    """
    bMe_true = np.asarray(bMe_true, dtype=float).reshape(-1, 4, 4)
    count = len(bMe_true)
    eMc_true = eMc_nominal @ se3.exp_se3(rng.normal(size=6) * np.asarray(prior_std, dtype=float))
    board_std = np.array([BOARD_POSE_STD[0]] * 3 + [BOARD_POSE_STD[1]] * 3)
    bMo_true = bMo_nominal @ se3.exp_se3(rng.normal(size=6) * board_std)
    sigma = np.array([robot_noise.translation_m] * 3 + [robot_noise.rotation_rad] * 3)
    bMe = bMe_true @ se3.exp_se3(rng.normal(size=(count, 6)) * sigma)
    cMo_true = se3.inverse(bMe_true @ eMc_true) @ bMo_true
    cMo = cMo_true.copy()
    if board_covariances is not None:
        twists = np.einsum("nij,nj->ni", np.linalg.cholesky(board_covariances), rng.normal(size=(count, 6)))
        cMo = cMo_true @ se3.exp_se3(twists)
    return BoardViewSimulation(bMe, cMo_true, cMo, eMc_true, bMo_true)
