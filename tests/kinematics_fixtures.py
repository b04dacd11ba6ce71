"""Simulated UR10e cells with kinematic errors for the kinematic tests (camtip.simulate_arm), cached views."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from camtip import arm
from camtip.simulate_arm import ArmCell, arm_cell, with_new_errors


@lru_cache(maxsize=8)
def _views(count: int, seed: int) -> arm.ArmViews:
    return arm.simulate_arm_views(count, np.random.default_rng(seed))


def simulated_cell(count: int, seed: int, *, views_seed: int | None = None) -> ArmCell:
    """``count`` views of the UR10e cell, board poses with 0.3 px corner noise.

    The configurations, the board and the camera are :func:`camtip.arm.simulate_arm_views`'
    with ``views_seed`` (``seed`` by default; cached: its inverse kinematics is the slow part);
    the arm's kinematic errors (issue 30's 0.5 mm / 2 mrad) and the corner noise are drawn
    afresh from ``seed``.
    """
    views = _views(count, seed if views_seed is None else views_seed)
    rng = np.random.default_rng(seed)
    return arm_cell(with_new_errors(views, arm.draw_kinematic_errors(views.nominal.dof, rng)), rng)
