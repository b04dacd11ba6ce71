"""The calibration kinds: one module each, each declaring its unknowns and running its pipeline.

:func:`kind_of` chooses the kind once, from what was read; :func:`calibrate` dispatches on it.

- :data:`~camtip.kinds.points.POINTS`: offsets and part poses only, the holes in the camera frame;
- :data:`~camtip.kinds.fused.FUSED`: with robot poses ``bMe_i``, part pose and hole rows;
- :data:`~camtip.kinds.hand_eye.EYE_IN_HAND`, :data:`~camtip.kinds.hand_eye.EYE_TO_HAND`: robot and board
  poses without offsets, the camera on the end effector or fixed in the cell;
- :func:`~camtip.kinds.with_intrinsics.calibrate_hand_eye_with_intrinsics`: eye-in-hand from every
  image's corners, the intrinsics estimated with the camera and the board.
"""

from __future__ import annotations

from typing import Protocol

from ..errors import EstimationError
from ..estimation.solver import DEFAULT_ALPHA
from ..model import Measurements, Setup
from ..result import CalibrationResult
from .checks import guarded, require_measurements
from .fused import FUSED
from .hand_eye import CONFIGURATIONS
from .points import POINTS

__all__ = ["CalibrationKind", "kind_of", "calibrate"]


class CalibrationKind(Protocol):
    """A calibration kind: the result's ``kind``, the keys it estimates, and its pipeline."""

    kind: str

    @property
    def unknowns(self) -> tuple[str, ...]: ...

    def calibrate(self, measurements: Measurements, setup: Setup | None, alpha: float) -> CalibrationResult: ...


def kind_of(measurements: Measurements, configuration: str = "eye_in_hand") -> CalibrationKind:
    """The kind of calibration the measurements call for: the one place where it is chosen.

    Parameters
    ----------
    measurements : Measurements
        With offsets and robot poses: fused; offsets only: points; robot and target poses without offsets:
        hand-eye in ``configuration``.
    configuration : str
        ``"eye_in_hand"`` or ``"eye_to_hand"`` (robot and board poses only).
    """
    if configuration not in CONFIGURATIONS:
        raise ValueError(f"expected configuration among {sorted(CONFIGURATIONS)}, got {configuration!r}")
    if configuration != "eye_in_hand" and measurements.offsets is not None:
        raise EstimationError(f"the {configuration} configuration takes robot and board poses only, no offsets")
    if measurements.offsets is None:
        return CONFIGURATIONS[configuration]
    return FUSED if measurements.bMe is not None else POINTS


def calibrate(measurements: Measurements, setup: Setup | None, *, alpha: float = DEFAULT_ALPHA,
              configuration: str = "eye_in_hand") -> CalibrationResult:
    """The calibration of the kind :func:`kind_of` chooses (:func:`camtip.calibration.calibrate`)."""
    require_measurements(measurements)
    kind = kind_of(measurements, configuration)
    return guarded(kind.calibrate, measurements, setup, alpha)
