"""Hand-eye data whose recorded robot poses carry an arm's systematic error (its kinematics), not white noise.

The UR10e of :mod:`camtip.arm` with per-joint zero offsets and placement errors drawn at twice
:func:`camtip.arm.draw_kinematic_errors`' defaults (1 mm, 4 mrad per axis, 4 mrad zero offsets:
the recorded poses then disagree by a few millimetres and milliradians, as on the real cell);
the recorded ``bMe`` from the NOMINAL forward kinematics at the configurations, the truth from the
perturbed arm; the board poses in the D435 optical frame with the covariance of 0.3 px corners
(:func:`camtip.simulate_arm.arm_cell`).
"""

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from camtip import arm
from camtip.estimation.stats import chi2_quantile
from camtip.io.image_folder import COVARIANCE_BOUND_P
from camtip.model import Measurements
from camtip.simulate_arm import ArmCell, arm_cell

CORNER_FREEDOM = 102
"""Degrees of freedom of an image's corner noise (54 corners of the 9 x 6 chessboard: 2 x 54 - 6)."""
ERROR_SCALE = 2.0
"""The kinematic errors over camtip.arm's defaults (0.5 mm, 2 mrad)."""


@dataclass
class SystematicHandEye:
    measurements: Measurements
    eMc_true: np.ndarray
    cell: ArmCell


@lru_cache(maxsize=8)
def systematic_hand_eye(count: int, seed: int) -> SystematicHandEye:
    """``count`` eye-in-hand views of the arm with kinematic errors (cached: the inverse kinematics is slow)."""
    rng = np.random.default_rng(seed)
    errors = arm.draw_kinematic_errors(6, rng, translation_m=ERROR_SCALE * arm.DEFAULT_PLACEMENT_TRANSLATION_M,
                                       rotation_rad=ERROR_SCALE * arm.DEFAULT_PLACEMENT_ROTATION_RAD,
                                       zero_offset_rad=ERROR_SCALE * arm.DEFAULT_ZERO_OFFSET_RAD)
    cell = arm_cell(arm.simulate_arm_views(count, rng, errors=errors), rng)
    bound = np.full(count, CORNER_FREEDOM / chi2_quantile(COVARIANCE_BOUND_P, CORNER_FREEDOM))  # as BoardView's
    measurements = Measurements(None, cell.cMo, bMe=cell.views.bMe_recorded, cMo_covariance=cell.covariances,
                                numbers=list(range(1, count + 1)), cMo_covariance_bound=bound)
    return SystematicHandEye(measurements, cell.eMk_true, cell)
