"""camtip: calibrate the camera pose and the tooltip of a robot end effector.

Conventions (docs/conventions.md): ``aMb`` is the pose of frame ``b`` in frame ``a``
(4x4, metres); quaternions ``[x, y, z, w]``; ``rpy`` is URDF's ``Rz(yaw) Ry(pitch) Rx(roll)``;
a pose error is the twist ``xi = [v, w]`` applied on the right, ``aMb_true = aMb @ exp(xi)``.
"""

from .calibration import CalibrationResult, calibrate
from .errors import CamtipError, EstimationError, InputError, MeasurementError, RobotModelError, SetupError
from .model import LocalizationNoise, Measurements, Setup

__version__ = "0.1.0"

__all__ = [
    "CalibrationResult", "calibrate", "CamtipError", "EstimationError", "InputError",
    "MeasurementError", "RobotModelError", "SetupError", "LocalizationNoise", "Measurements", "Setup",
]
