"""camtip: calibrate the camera pose and the tooltip of a robot end effector.

Conventions (docs/conventions.md): ``aMb`` is the pose of frame ``b`` in frame ``a``
(4x4, metres); quaternions ``[x, y, z, w]``; ``rpy`` is URDF's ``Rz(yaw) Ry(pitch) Rx(roll)``;
a pose error is the twist ``xi = [v, w]`` applied on the right, ``aMb_true = aMb @ exp(xi)``.

The names below are loaded on first use (PEP 562): ``import camtip.cli`` does not import
numpy, so that the command line can choose numpy's threads before numpy starts them
(:func:`camtip.cli.main`). Every command's call of :mod:`camtip.api` is a name of the package
too (``camtip.solve``, ``camtip.handeye``, ...), loaded on first use as well.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

from .errors import CamtipError, EstimationError, InputError, MeasurementError, RobotModelError, SetupError

__version__ = "0.2.0"

_LAZY = {"CalibrationResult": ".calibration", "calibrate": ".calibration",
         "LocalizationNoise": ".model", "Measurements": ".model", "Setup": ".model"}

__all__ = [
    "CalibrationResult", "calibrate", "CamtipError", "EstimationError", "InputError",
    "MeasurementError", "RobotModelError", "SetupError", "LocalizationNoise", "Measurements", "Setup",
]

if TYPE_CHECKING:
    from .calibration import CalibrationResult, calibrate
    from .model import LocalizationNoise, Measurements, Setup


def __getattr__(name: str):
    """Import a public name of :data:`_LAZY` or of :mod:`camtip.api` on first use; submodules are left to the
    import system."""
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name], __name__), name)
    elif name in _api_names():
        value = getattr(import_module(".api", __name__), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def _api_names() -> set[str]:
    """The names of :mod:`camtip.api`, but for those that are modules of the package too (``camtip.collect``)."""
    import os

    modules = {name.removesuffix(".py") for name in os.listdir(os.path.dirname(__file__))}
    return set(import_module(".api", __name__).__all__) - modules


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__) | _api_names())
