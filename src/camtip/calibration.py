"""The one calibration entry: measurements and setup in, a :class:`CalibrationResult` out.

>>> from camtip.api import solve
>>> result = solve(["examples/ur10e/measurements.csv"], "examples/ur10e/setup.yaml")  # doctest: +SKIP
>>> result.camera.aMb         # eMc: the camera in the end-effector frame, 4x4, metres
>>> result.camera.covariance  # of xi, eMc_true = eMc @ exp(xi), 6x6, [v, w], m and rad

:func:`calibrate` chooses the calibration kind from the data once (:func:`camtip.kinds.kind_of`) and runs
that kind's pipeline (:mod:`camtip.kinds`, one module per kind), every one over the robust solver of
:mod:`camtip.estimation.solver`:

- offsets and part poses only: the holes in the camera frame (:mod:`camtip.estimation.points`);
- with robot poses ``bMe_i``: the fused estimate, part pose and hole rows
  (:mod:`camtip.estimation.fused`);
- robot and target poses without offsets (chessboard data): hand-eye, the part-pose rows alone.
"""

from __future__ import annotations

from .estimation.solver import DEFAULT_ALPHA
from .kinds import calibrate, kind_of
from .kinds.checks import (MAX_OUTLIER_SHARE, REJECT_SHIFT_SIGMAS, SHIFT_WARNING_SIGMAS, TOOLTIP_CHECK_PROBABILITY,
                           TOOLTIP_SPREAD_WARNING_M)
from .kinds.hand_eye import CONFIGURATIONS
from .kinds.with_intrinsics import calibrate_hand_eye_with_intrinsics
from .result import CalibrationResult, CameraShift, camera_shift

__all__ = ["calibrate", "kind_of", "calibrate_hand_eye_with_intrinsics", "CalibrationResult", "camera_shift",
           "CameraShift", "CONFIGURATIONS", "DEFAULT_ALPHA", "MAX_OUTLIER_SHARE", "REJECT_SHIFT_SIGMAS",
           "SHIFT_WARNING_SIGMAS", "TOOLTIP_CHECK_PROBABILITY", "TOOLTIP_SPREAD_WARNING_M"]
