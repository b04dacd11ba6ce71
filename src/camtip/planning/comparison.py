"""The comparison of a plan with random ones: the draw of median camera-rotation uncertainty. Pure math."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass
class RandomComparison:
    """The predicted uncertainty of random designs of the plan's size: the draw of median camera-rotation uncertainty.

    Attributes
    ----------
    predicted : camtip.planning.poses.PredictedStd or camtip.planning.views.ViewPrediction
        That of the median draw (anything with a ``rotation_total_rad``).
    rotation_totals_rad : ndarray, shape (draws,)
        ``sqrt(trace)`` of the camera-rotation covariance of every draw.
    seed : int
        Of the draws.
    description : str
        What was drawn, for the plan's text and JSON.
    turn_range_rad : float
        Robot poses: random turns about the tooltip axis within +-this (0: tilts about random axes only).
    bMe : ndarray, shape (N, 4, 4), or None
        Board views: the end-effector poses of the median draw (robot base, m).
    """

    predicted: object
    rotation_totals_rad: np.ndarray
    seed: int
    description: str
    turn_range_rad: float = 0.0
    bMe: np.ndarray | None = None

    @property
    def draws(self) -> int:
        return len(self.rotation_totals_rad)


def median_draw(predictions: Sequence) -> tuple[int, np.ndarray]:
    """The index of the draw of median ``rotation_total_rad`` (the upper of an even count) and every draw's (draws,)."""
    totals = np.array([p.rotation_total_rad for p in predictions])
    return int(np.argsort(totals)[len(totals) // 2]), totals
