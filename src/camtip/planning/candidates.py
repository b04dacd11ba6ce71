"""The candidate stops of a planner: arrays of one length, chosen from by index. Pure math."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TypeVar

import numpy as np

Self = TypeVar("Self", bound="Candidates")


@dataclass
class Candidates:
    """Base of a planner's candidate set: every field an array whose first axis is the candidate (K, ...).

    :class:`camtip.planning.poses.Orientations` (robot orientations at the hole) and
    :class:`camtip.planning.board_views.Viewpoints` (camera poses looking at the board).
    """

    def __len__(self) -> int:
        return len(getattr(self, fields(self)[0].name))

    def subset(self: Self, indices) -> Self:
        """The candidates ``indices`` (int array, repeats allowed), in that order."""
        indices = np.asarray(indices, dtype=int)
        return type(self)(**{f.name: getattr(self, f.name)[indices] for f in fields(self)})
