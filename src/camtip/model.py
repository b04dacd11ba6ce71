"""The internal form every reader converts to: plain dataclasses of numpy arrays.

Frames: ``e`` end effector, ``c`` camera, ``o`` part. Poses are ``aMb`` 4x4 matrices
(pose of ``b`` in ``a``), metres and radians; see ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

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


@dataclass
class Measurements:
    """Measurements in the order read, numbered from 0.

    Attributes
    ----------
    offsets : ndarray, shape (N, 3)
        ``Delta_i``, the offset that aligned the tooltip with the hole, end-effector frame, m.
    cMo : ndarray, shape (N, 4, 4)
        Pose of the part in the camera frame as localised.
    sources : list of (str, int)
        File and 1-based line of each measurement.
    warnings : list of str
        What the reader noticed but tolerated (normalised quaternions, suspicious units).
    bMe : ndarray, shape (N, 4, 4), or None
        The end-effector pose in the robot base ``b`` when each measurement was taken (the
        CSV tag ``oMe``, whose ``o`` is the robot's origin/base, not the part), or None.
    joints : list of ndarray, or None
        The joint positions of each measurement (the CSV tag ``joints``), rad or m, or None.
    """

    offsets: np.ndarray
    cMo: np.ndarray
    sources: list[tuple[str, int]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    bMe: np.ndarray | None = None
    joints: list[np.ndarray] | None = None

    def __len__(self) -> int:
        return len(self.offsets)

    def subset(self, indices: np.ndarray) -> "Measurements":
        """The measurements at ``indices`` (sources kept, warnings dropped)."""
        indices = np.asarray(indices, dtype=int)
        return Measurements(self.offsets[indices], self.cMo[indices],
                            [self.sources[i] for i in indices] if self.sources else [],
                            bMe=None if self.bMe is None else self.bMe[indices],
                            joints=None if self.joints is None else [self.joints[i] for i in indices])

    def describe(self, index: int) -> str:
        """'file, line n' of measurement ``index``, or 'measurement index'."""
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
    path : str or None
        The file it was read from.
    robot_model : dict or None
        The ``robot_model`` section, when the setup names a URDF.
    robot : camtip.robot.model.RobotModel or None
        That model once resolved by :func:`camtip.api.load_setup` (pinocchio forward kinematics).
    """

    hole_in_part: np.ndarray
    tooltip_nominal: np.ndarray
    eMc_nominal: np.ndarray
    prior_std_translation_m: float = DEFAULT_PRIOR_TRANSLATION_M
    prior_std_rotation_rad: float = DEFAULT_PRIOR_ROTATION_RAD
    localization_noise: LocalizationNoise | None = None
    offset_resolution_m: float = DEFAULT_OFFSET_RESOLUTION_M
    robot_pose_noise: RobotPoseNoise = field(default_factory=RobotPoseNoise)
    path: str | None = None
    robot_model: dict | None = None
    warnings: list[str] = field(default_factory=list)
    robot: object | None = None

    @property
    def prior_information(self) -> np.ndarray:
        """Inverse prior covariance of ``xi`` (6x6, ``[v, w]`` order)."""
        return np.diag([self.prior_std_translation_m**-2] * 3 + [self.prior_std_rotation_rad**-2] * 3)
