"""The internal form every reader converts to: plain dataclasses of numpy arrays.

Frames: ``e`` end effector, ``c`` camera, ``o`` part. Poses are ``aMb`` 4x4 matrices
(pose of ``b`` in ``a``), metres and radians; see ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

DEFAULT_PRIOR_TRANSLATION_M = 0.01
"""Default 1-sigma mounting tolerance of the camera translation (the contract's example)."""
DEFAULT_PRIOR_ROTATION_RAD = 0.035
"""Default 1-sigma mounting tolerance of the camera rotation (about 2 degrees)."""
DEFAULT_OFFSET_RESOLUTION_M = 0.001
"""The widget's slider step (FACTS.md: 1 mm)."""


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
    """

    offsets: np.ndarray
    cMo: np.ndarray
    sources: list[tuple[str, int]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.offsets)

    def subset(self, indices: np.ndarray) -> "Measurements":
        """The measurements at ``indices`` (sources kept, warnings dropped)."""
        indices = np.asarray(indices, dtype=int)
        return Measurements(self.offsets[indices], self.cMo[indices],
                            [self.sources[i] for i in indices] if self.sources else [])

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
        The slider step; its error is uniform, of standard deviation step / sqrt(12).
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
    path: str | None = None
    robot_model: dict | None = None
    warnings: list[str] = field(default_factory=list)
    robot: object | None = None

    @property
    def prior_information(self) -> np.ndarray:
        """Inverse prior covariance of ``xi`` (6x6, ``[v, w]`` order)."""
        return np.diag([self.prior_std_translation_m**-2] * 3 + [self.prior_std_rotation_rad**-2] * 3)
