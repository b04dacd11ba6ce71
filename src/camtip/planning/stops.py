"""What the robot-pose and board-view planners share about their stops: the start configuration and the orders.

Robot glue on :class:`camtip.robot.inverse_kinematics.Chain` (no pinocchio of its own: the
chain is built by the caller).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

import numpy as np

from .. import se3
from ..errors import SetupError
from ..robot.inverse_kinematics import Chain

Item = TypeVar("Item")


def start_configuration(start: Sequence[float] | None, chain: Chain, *, section: str, path: str | None,
                        line: int | None, urdf: str | Path) -> np.ndarray | None:
    """The setup's ``{section}.start_configuration`` (nv,) checked against the model, or None when it gives none.

    Parameters
    ----------
    start : sequence of float or None
        The joint values the setup gives, rad (m for a prismatic joint), in the chain's order.
    chain : Chain
        The robot model, with the cell's joint limits.
    section : str
        ``plan_poses`` or ``board_views``: the setup section, for the message.
    path, line
        Where the section is (the setup file and its line), for the message.
    urdf : str or Path
        The model's file, for the message.

    Raises
    ------
    SetupError
        When the count of values is not the chain's or a value is outside its joint limits.
    """
    if start is None:
        return None
    where = dict(path=path, line=line)
    if len(start) != chain.nv:
        raise SetupError(f"{section}.start_configuration does not match the robot model", **where,
                         expected=f"{chain.nv} joint values ({', '.join(chain.joint_names)})",
                         found=f"{len(start)} values")
    if not chain.within_limits(start):
        outside = [f"{n} = {v:.6g} {'rad' if angle else 'm'} outside [{lo:.6g}, {hi:.6g}]"
                   for n, v, lo, hi, angle in zip(chain.joint_names, start, chain.lower, chain.upper, chain.revolute)
                   if not lo <= v <= hi]
        raise SetupError(f"{section}.start_configuration is outside the joint limits", **where,
                         expected=f"values within the limits of {urdf}", found="; ".join(outside))
    return np.asarray(start, dtype=float)


def nearest_first(items: np.ndarray, home: Item, distance: Callable[[Item, Item], float]) -> np.ndarray:
    """An order (N,) of ``items``: each the nearest by ``distance`` to the one before, the first to ``home``.

    Ties go to the earlier item (``argmin``): the order does not depend on anything but the inputs.
    """
    left, order, current = list(range(len(items))), [], home
    while left:
        k = left.pop(int(np.argmin([distance(current, items[k]) for k in left])))
        order.append(k)
        current = items[k]
    return np.array(order, dtype=int)


def rotation_distance(aRb: np.ndarray, aRc: np.ndarray) -> float:
    """The angle (rad) of the rotation between two orientations (3, 3) of the same frame."""
    return se3.rotation_angle(aRb.T @ aRc)


def pose_distance(aMb: np.ndarray, aMc: np.ndarray, metres_per_radian: float) -> float:
    """The distance between two poses (4, 4): translation (m) plus ``metres_per_radian`` times the rotation angle."""
    return float(np.linalg.norm(aMc[:3, 3] - aMb[:3, 3]) + metres_per_radian * rotation_distance(aMb[:3, :3],
                                                                                                 aMc[:3, :3]))


def joint_sequence(configurations: np.ndarray, start: np.ndarray) -> np.ndarray:
    """An order of configurations (N, nv) from ``start`` of small joint steps.

    The greedy nearest (largest joint move) first, then 2-opt reversals while they lower the
    sum of the squared largest joint moves (which splits one long move into shorter ones).
    """
    left, order, current = list(range(len(configurations))), [], start
    while left:
        k = left.pop(int(np.argmin([np.max(np.abs(configurations[k] - current)) for k in left])))
        order.append(k)
        current = configurations[k]
    path = np.vstack([start, configurations])
    cost = lambda o: float(np.sum(np.max(np.abs(np.diff(path[[0] + [k + 1 for k in o]], axis=0)), axis=1) ** 2))  # noqa: E731
    best, improved = cost(order), len(order) <= 30  # 2-opt only for short plans (quadratic passes)
    while improved:
        improved = False
        for i in range(len(order) - 1):
            for j in range(i + 1, len(order)):
                trial = order[:i] + order[i:j + 1][::-1] + order[j + 1:]
                value = cost(trial)
                if value < best - 1e-12:
                    order, best, improved = trial, value, True
    return np.array(order, dtype=int)
