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

from dataclasses import replace
from typing import Protocol

from ..errors import EstimationError
from ..estimation.solver import DEFAULT_ALPHA
from ..model import Measurements, Setup
from ..result import CalibrationResult, CalibrationWarning, Warnings
from .checks import guarded, require_measurements
from .fused import FUSED
from .hand_eye import CONFIGURATIONS
from .points import POINTS

__all__ = ["CalibrationKind", "KINDS", "kind_of", "calibrate", "completed"]


class CalibrationKind(Protocol):
    """A calibration kind: the result's ``kind``, the keys it estimates, and its pipeline."""

    kind: str

    @property
    def unknowns(self) -> tuple[str, ...]: ...

    @property
    def hand_eye(self) -> bool:
        """True for the kinds of ``camtip handeye`` (a board estimated, no tooltip)."""

    def calibrate(self, measurements: Measurements, setup: Setup | None, alpha: float) -> CalibrationResult:
        """The kind's pipeline: build the problem, solve, check; the result before its robot outputs."""

    def robot_outputs(self, robot, result: CalibrationResult):
        """The joint origins that put ``result`` into the robot model ``robot`` (camtip.robot.outputs)."""

    def output_warnings(self, outputs) -> list[CalibrationWarning]:
        """The kind's checks of its robot outputs against the model."""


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


KINDS: dict[str, CalibrationKind] = {kind.kind: kind for kind in (POINTS, FUSED, *CONFIGURATIONS.values())}
"""Every kind under its result's ``kind`` (the JSON's)."""


def completed(result: CalibrationResult, *, warnings: list[CalibrationWarning] = (), **records) -> CalibrationResult:
    """The pipeline's last stage: the immutable result, built once from the kind's.

    With a robot model in the setup and a determined answer, the robot outputs of the result's kind
    (:attr:`CalibrationResult.robot_outputs`) and the kind's warnings on them (hand-eye: ``camera_frame``).

    Parameters
    ----------
    result : CalibrationResult
        What the kind's pipeline found (:func:`calibrate`).
    warnings : list of CalibrationWarning
        Found beside the fit (a skipped cross-validation, intrinsics calibrated from the same images); they
        come after the fit's, before those on the robot outputs.
    **records
        The result's fields that record the inputs and later checks: ``images``, ``intrinsics_used``,
        ``cross_validation``.
    """
    kind = KINDS[result.kind]
    base = replace(result, **records)
    notes, outputs = list(warnings), None
    setup = base.setup
    if setup is not None and setup.robot is not None and base.determined:
        outputs = kind.robot_outputs(setup.robot, base)
        notes += kind.output_warnings(outputs)
    diagnostics = replace(base.diagnostics, warnings=Warnings([*base.diagnostics.warnings, *notes]))
    return replace(base, diagnostics=diagnostics, robot_outputs=outputs)
