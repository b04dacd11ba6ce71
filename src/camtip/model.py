"""The internal form every reader converts to: plain dataclasses of numpy arrays.

Frames: ``e`` end effector, ``c`` camera, ``o`` part. Poses are ``aMb`` 4x4 matrices
(pose of ``b`` in ``a``), metres and radians; see ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InputError

DEFAULT_PRIOR_TRANSLATION_M = 0.01
"""Default 1-sigma mounting tolerance of the camera translation (a typical mounting tolerance)."""
DEFAULT_PRIOR_ROTATION_RAD = 0.035
"""Default 1-sigma mounting tolerance of the camera rotation (about 2 degrees)."""
DEFAULT_OFFSET_RESOLUTION_M = 0.001
"""The widget's slider step (the calibration widget's: 1 mm)."""
DEFAULT_ROBOT_TRANSLATION_M = 0.0005
"""Default 1-sigma of a recorded end-effector translation: the UR10e's ISO 9283 pose
repeatability is +-0.05 mm; absolute accuracy of an uncalibrated arm is worse, so a
conservative 0.5 mm is the default (``robot_pose_noise.translation_m``)."""
DEFAULT_ROBOT_ROTATION_RAD = 0.0005
"""Default 1-sigma of a recorded end-effector orientation, rad (``robot_pose_noise.rotation_rad``)."""
DEFAULT_REPEATABILITY_TRANSLATION_M = 0.0005
"""Default ``robot_repeatability.translation_m``: the largest 1-sigma robot-pose noise (m) taken as noise. A
UR's ISO 9283 repeatability is 0.05 mm; the default allows ten times that (the default robot_pose_noise, an
uncalibrated arm's pose noise), so an estimate significantly above it is a model error, not noise."""
DEFAULT_REPEATABILITY_ROTATION_RAD = 0.001
"""Default ``robot_repeatability.rotation_rad`` (rad): the translation default over a 0.5 m lever arm."""


@dataclass
class Measurements:
    """Measurements in the order read, numbered from 0.

    Attributes
    ----------
    offsets : ndarray, shape (N, 3), or None
        ``Delta_i``, the offset that aligned the tooltip with the hole, end-effector frame, m;
        None for hand-eye data (robot and target poses only).
    cMo : ndarray, shape (N, 4, 4)
        Pose of the part (or chessboard target) in the camera frame as localised.
    sources : list of (str, int)
        File and 1-based line of each measurement.
    warnings : list of str
        What the reader noticed but tolerated (normalised quaternions, suspicious units).
    bMe : ndarray, shape (N, 4, 4), or None
        The end-effector pose in the robot base ``b`` when each measurement was taken (the
        CSV tag ``oMe``, whose ``o`` is the robot's origin/base, not the part), or None.
    joints : list of ndarray, or None
        The joint positions of each measurement (the CSV tag ``joints``), rad or m, or None.
    cMo_covariance : ndarray, shape (N, 6, 6), or None
        Covariance of each ``cMo`` (right twist ``[v, w]``, target frame, m and rad), e.g. of
        a chessboard pose from its corners; None to use the setup's noise model.
    cMo_covariance_bound : ndarray, shape (N,), or None
        The largest factor on each ``cMo_covariance`` that its image's own corner residuals allow (the 99.9 %
        upper confidence limit of that image's corner variance over the one the covariance assumes); None: no
        bound (covariances not from images).
    numbers : list of int, or None
        Hand-eye data: the pose file number ``k`` of each measurement (``pose_cPo_k.yaml``,
        ``image-k.png``); ``sources`` then hold the robot pose file.
    board_units : camtip.estimation.board_scale.BoardUnits or None
        Board poses from images: the square size and focal length they were computed with (to name
        the values a failed board-scale test indicates); None when not known.
    """

    offsets: np.ndarray | None
    cMo: np.ndarray
    sources: list[tuple[str, int]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    bMe: np.ndarray | None = None
    joints: list[np.ndarray] | None = None
    cMo_covariance: np.ndarray | None = None
    numbers: list[int] | None = None
    board_units: object | None = None
    cMo_covariance_bound: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.cMo)

    def subset(self, indices: np.ndarray) -> "Measurements":
        """The measurements at ``indices`` (sources kept, warnings dropped)."""
        indices = np.asarray(indices, dtype=int)
        pick = lambda values: None if values is None else values[indices]  # noqa: E731
        return Measurements(pick(self.offsets), self.cMo[indices],
                            [self.sources[i] for i in indices] if self.sources else [],
                            bMe=pick(self.bMe),
                            joints=None if self.joints is None else [self.joints[i] for i in indices],
                            cMo_covariance=pick(self.cMo_covariance),
                            numbers=None if self.numbers is None else [self.numbers[i] for i in indices],
                            board_units=self.board_units,
                            cMo_covariance_bound=pick(self.cMo_covariance_bound))

    def describe(self, index: int) -> str:
        """'file, line n' (or 'pose k, file') of measurement ``index``, or 'measurement index'."""
        if self.numbers is not None:
            where = f", {self.sources[index][0]}" if self.sources else ""
            return f"pose {self.numbers[index]}{where}"
        if self.sources:
            path, line = self.sources[index]
            return f"{path}, line {line}"
        return f"measurement {index}"


@dataclass
class LocalizationNoise:
    """1-sigma noise of the part pose ``cMo``.

    Attributes
    ----------
    translation_m : ndarray, shape (3,)
        Along the camera axes (x is the depth axis of ``ref_camera_link``).
    rotation_rad : float
        Isotropic orientation noise; it moves the hole by the lever arm ``cRo @ o_h``.
    """

    translation_m: np.ndarray
    rotation_rad: float


DEFAULT_LOCALIZATION_NOISE = LocalizationNoise(np.array([0.003, 0.001, 0.001]), 0.0035)
"""RGB-D part localisation from one view (1 sigma): about 1 mm across the image, 3 mm in depth
(x of the camera frame ``ref_camera_link``), a few tenths of a degree in orientation; the
simulated cell's noise, and what the fused estimate and ``camtip plan`` assume when the
setup gives no ``localization_noise``."""
DEFAULT_TARGET_NOISE = LocalizationNoise(np.array([0.001, 0.0003, 0.0003]), 0.002)
"""A chessboard pose's noise (1 sigma): ~1 mm in depth, 0.3 mm across, 2 mrad; the simulated
hand-eye data's, and the start of its estimation when hand-eye is given no noise model."""


@dataclass
class RobotPoseNoise:
    """1-sigma noise of a recorded end-effector pose ``bMe`` (right twist, end-effector frame).

    Attributes
    ----------
    translation_m : float
        Isotropic translation noise, m.
    rotation_rad : float
        Isotropic orientation noise, rad.
    """

    translation_m: float = DEFAULT_ROBOT_TRANSLATION_M
    rotation_rad: float = DEFAULT_ROBOT_ROTATION_RAD


@dataclass
class PlanPoses:
    """The setup's ``plan_poses`` section: where the planner of robot poses puts the tool.

    Attributes
    ----------
    bMo : ndarray, shape (4, 4)
        Nominal pose of the part in the robot base (the URDF root frame), m.
    approach_in_part : ndarray, shape (3,)
        Unit direction in which the tooltip enters the hole, part frame.
    max_tilt_rad : float
        Largest angle between the tooltip axis and the approach.
    start_configuration : ndarray, shape (nv,), or None
        Joint values (rad, m; the model's joint order) the inverse kinematics starts from
        first, e.g. the robot's usual working configuration.
    line : int or None
        Line of the section in the setup file (for messages).
    """

    bMo: np.ndarray
    approach_in_part: np.ndarray
    max_tilt_rad: float
    start_configuration: np.ndarray | None = None
    line: int | None = None


@dataclass
class BoardViews:
    """The setup's ``board_views`` section: where the chessboard is for ``camtip plan --board-views N``.

    Attributes
    ----------
    bMo : ndarray, shape (4, 4)
        Rough pose of the board frame ``o`` (the board's own, ``z`` into the board) in the
        robot base (the URDF root frame), m.
    camera_intrinsics : str
        The intrinsics file (ViSP XML, ROS ``camera_info`` YAML or OpenCV YAML), resolved
        against the setup file's folder; by default ``cell.camera_intrinsics``.
    start_configuration : ndarray, shape (nv,), or None
        Joint values (rad, m; the model's joint order) the robot starts from.
    optical_frame : str or None
        The URDF frame the images are taken in (the camera's optical frame: ``z`` forward,
        ``x`` right, ``y`` down); by default ``cell.optical_frame``; None: ``robot_model.camera_frame``.
    image_margin_px : float
        Every board corner must be at least this far inside the image, pixels.
    distances_m : ndarray, shape (D,)
        Distances of the candidate viewpoints from the board's centre, m.
    max_tilt_rad : float or None
        Largest angle between the line of sight and the board's normal; None: by the target
        (:func:`camtip.planning.board_views.default_max_tilt_rad`).
    max_roll_rad : float or None
        Largest turn of the camera about its line of sight (from the board's rows along the image rows);
        None: by the target (:func:`camtip.planning.board_views.default_max_roll_rad`).
    corner_noise_px : float
        1-sigma noise of a detected corner per image coordinate, pixels (for the prediction);
        by default 0.25, that of the UR10e cell's 23 public demo images (0.34 px RMS corner residual).
    line : int or None
        Line of the section in the setup file (for messages).
    """

    bMo: np.ndarray
    camera_intrinsics: str | None
    start_configuration: np.ndarray | None = None
    optical_frame: str | None = None
    image_margin_px: float = 20.0
    distances_m: np.ndarray = field(default_factory=lambda: np.array([0.4, 0.55, 0.7]))
    max_tilt_rad: float | None = None
    max_roll_rad: float | None = None
    corner_noise_px: float = 0.25
    line: int | None = None


@dataclass
class Obstacle:
    """A box in the robot base (``cell.obstacles``): a table, a wall, a fence.

    Attributes
    ----------
    name : str
    bMx : ndarray, shape (4, 4)
        Pose of the box's centre frame ``x`` in the robot base (the URDF root), m.
    size_m : ndarray, shape (3,)
        Edge lengths along the axes of ``x``, m.
    """

    name: str
    bMx: np.ndarray
    size_m: np.ndarray


DEFAULT_MAX_JOINT_STEP_RAD = 1.5
"""``cell.max_joint_step_rad`` by default: a larger move of one joint between stops is warned about."""
DEFAULT_STANDOFF_M = 0.05
"""``cell.standoff_m`` by default: the retreat along the tool axis before and after each stop."""
DEFAULT_MIN_CLEARANCE_M = 0.005
"""``cell.min_clearance_m`` by default: the smallest distance a waypoint keeps to obstacles and the part's plane."""


@dataclass
class Cell:
    """The setup's ``cell`` section: what a plan's stops and motion must respect.

    Attributes
    ----------
    intrinsics : camtip.io.camera_model.CameraIntrinsics or None
        The camera (``camera_intrinsics``); None: the view of the part is not checked.
    optical_frame : str or None
        The URDF frame of the image (OpenCV's optical frame: z forward, x right, y down); None:
        the setup's camera frame is that frame.
    part_points : ndarray, shape (M, 3), or None
        Points in the part frame the localisation must see, m; None: the hole.
    image_margin_px : float
    depth_range_m : tuple of 2 floats
        Nearest and farthest depth (optical axis) of the part points, m.
    joint_limits : dict of str to (float, float)
        Per joint name, ``[lower, upper]`` (rad, m) replacing the URDF's.
    obstacles : list of Obstacle
    package_dirs : list of str
        Folders for ``package://`` meshes, resolved against the setup file.
    max_joint_step_rad : float
    standoff_m : float
    min_clearance_m : float
    part_radius_m : float
        The part's plane is checked within this distance of the hole, m (the rest of the
        plane is no part).
    joint_speed_rad_s : float
        Speed of the joint-space moves (URScript ``v``, trajectory timing), rad/s.
    tool_speed_m_s : float
        Speed of the moves along the tool axis, m/s.
    line : int or None
    """

    intrinsics: object | None = None
    optical_frame: str | None = None
    part_points: np.ndarray | None = None
    image_margin_px: float = 0.0
    depth_range_m: tuple[float, float] = (0.0, float("inf"))
    joint_limits: dict = field(default_factory=dict)
    obstacles: list = field(default_factory=list)
    package_dirs: list = field(default_factory=list)
    max_joint_step_rad: float = DEFAULT_MAX_JOINT_STEP_RAD
    standoff_m: float = DEFAULT_STANDOFF_M
    min_clearance_m: float = DEFAULT_MIN_CLEARANCE_M
    part_radius_m: float = 0.5
    joint_speed_rad_s: float = 0.5
    tool_speed_m_s: float = 0.05
    line: int | None = None


@dataclass
class Setup:
    """What a calibration needs besides the measurements.

    Attributes
    ----------
    hole_in_part : ndarray, shape (3,)
        ``o_h``, the hole in the part frame, m.
    tooltip_nominal : ndarray, shape (3,)
        ``e_t``, the nominal tooltip in the end-effector frame, m.
    eMc_nominal : ndarray, shape (4, 4)
        Camera pose in the end-effector frame from the robot model: start point and prior mean.
    prior_std_translation_m, prior_std_rotation_rad : float
        1-sigma mounting tolerance around ``eMc_nominal`` (of ``xi`` in
        ``eMc = eMc_nominal @ exp(xi)``).
    localization_noise : LocalizationNoise or None
        ``None``: one isotropic sigma is estimated from the residuals.
    offset_resolution_m : float
        The slider step, m; its error is uniform, of standard deviation step / sqrt(12).
        0: the offsets are known exactly (no quantisation).
    robot_pose_noise : RobotPoseNoise
        Noise of the recorded robot poses (used only when the measurements carry them).
    robot_pose_noise_given : bool
        True when the setup file gave ``robot_pose_noise`` (hand-eye estimates it otherwise).
    robot_repeatability : RobotPoseNoise
        The largest 1-sigma robot-pose noise that is noise (``robot_repeatability``): a hand-eye robot noise
        estimated significantly above it is warned about as a model error (``robot_noise_excess``).
    path : str or None
        The file it was read from.
    robot_model : dict or None
        The ``robot_model`` section, when the setup names a URDF.
    robot : camtip.robot.model.RobotModel or None
        That model once resolved by :func:`camtip.api.load_setup` (pinocchio forward kinematics).
    plan_poses : PlanPoses or None
        The ``plan_poses`` section (``camtip plan --poses``), when the setup has one.
    board_views : BoardViews or None
        The ``board_views`` section (``camtip plan --board-views``), when the setup has one.
    cell : Cell
        The ``cell`` section (the checks of a plan's stops and motion); defaults when absent.
    hole_in_part_std_m, tooltip_nominal_std_m : float or None
        1-sigma drawing tolerance (per axis, m) of ``hole_in_part`` and ``tooltip_nominal``: when
        given, that point is an unknown with this prior, estimated with the camera; None: a
        constant, as the setup states it.
    """

    hole_in_part: np.ndarray
    tooltip_nominal: np.ndarray
    eMc_nominal: np.ndarray
    prior_std_translation_m: float = DEFAULT_PRIOR_TRANSLATION_M
    prior_std_rotation_rad: float = DEFAULT_PRIOR_ROTATION_RAD
    localization_noise: LocalizationNoise | None = None
    offset_resolution_m: float = DEFAULT_OFFSET_RESOLUTION_M
    robot_pose_noise: RobotPoseNoise = field(default_factory=RobotPoseNoise)
    robot_pose_noise_given: bool = False
    robot_repeatability: RobotPoseNoise = field(default_factory=lambda: RobotPoseNoise(
        DEFAULT_REPEATABILITY_TRANSLATION_M, DEFAULT_REPEATABILITY_ROTATION_RAD))
    path: str | None = None
    robot_model: dict | None = None
    warnings: list[str] = field(default_factory=list)
    robot: object | None = None
    plan_poses: PlanPoses | None = None
    board_views: BoardViews | None = None
    cell: Cell = field(default_factory=Cell)
    hole_in_part_std_m: float | None = None
    tooltip_nominal_std_m: float | None = None

    @property
    def prior_information(self) -> np.ndarray:
        """Inverse prior covariance of ``xi`` (6x6, ``[v, w]`` order)."""
        return np.diag([self.prior_std_translation_m**-2] * 3 + [self.prior_std_rotation_rad**-2] * 3)


@dataclass
class RobotPoses:
    """Robot poses read from a file, one per measurement, in order.

    Attributes
    ----------
    path : str
    kind : str
        ``"configurations"`` (joint values) or ``"end_effector"`` (poses).
    joints : ndarray, shape (N, n), or None
        Joint values (rad, m), in the file's column order ``joint_names``.
    joint_names : list of str or None
    bMe : ndarray, shape (N, 4, 4), or None
        End effector in the robot base, m.
    lines : list of int or None
        1-based line of each pose (CSV forms).
    header_line : int or None
        1-based line of the CSV header.
    planned_offsets : ndarray, shape (N, 3), or None
        The offsets a plan JSON expects at each pose, end-effector frame, m.
    warnings : list of str
    """

    path: str
    kind: str
    joints: np.ndarray | None = None
    joint_names: list[str] | None = None
    bMe: np.ndarray | None = None
    lines: list[int] | None = None
    header_line: int | None = None
    planned_offsets: np.ndarray | None = None
    warnings: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.joints) if self.joints is not None else len(self.bMe)


@dataclass(frozen=True)
class StopCriteria:
    """When the end effector counts as still, and which part of a stop is used.

    Attributes
    ----------
    max_speed : float
        m/s: the end-effector origin moves slower than this between two tf samples.
    max_angular_speed : float
        rad/s: and turns slower than this.
    min_duration : float
        s: a still interval shorter than this is skipped.
    margin : float
        s: the first and last ``margin`` seconds of a still interval are not used (a
        message stamped there may have been taken while the robot still moved).
    max_gap : float
        s: two tf samples farther apart than this leave the motion unknown: not still.
    max_drift : float
        m: in the part used, no robot pose may lie farther than this from their mean (a
        slow creep below the speed limits is motion).
    max_drift_angle : float
        rad: nor turned farther than this from it.
    """

    max_speed: float = 0.001
    max_angular_speed: float = 0.005
    min_duration: float = 0.5
    margin: float = 0.1
    max_gap: float = 1.0
    max_drift: float = 0.001
    max_drift_angle: float = 0.0035

    def check(self) -> None:
        """Raise InputError when a value is not finite, not positive, or the margins eat the stop."""
        values = {"max_speed": self.max_speed, "max_angular_speed": self.max_angular_speed,
                  "min_duration": self.min_duration, "max_gap": self.max_gap, "max_drift": self.max_drift,
                  "max_drift_angle": self.max_drift_angle}
        for name, value in values.items():
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"bad stop criterion {name}", expected="a finite positive number", found=str(value))
        if not (np.isfinite(self.margin) and 0 <= 2 * self.margin < self.min_duration):
            raise InputError("bad stop margin", expected=f"0 <= 2 x margin < the minimum duration ({self.min_duration:g} s)",
                             found=f"{self.margin:g} s")
