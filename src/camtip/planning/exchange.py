"""Exchange design on a candidate set: the optimiser of the offset and the pose planners. Pure math.

A design is ``N`` indices into ``K`` candidates (repeats allowed). Candidate ``k`` adds the
information ``I_k`` (P, P) to the design's total ``base + sum_i I_choice[i]`` (``base`` the
prior's information, zero-padded to ``P``). A criterion ``cost`` of the total, lower better,
is minimised by Fedorov exchange (Fedorov, *Theory of Optimal Experiments*, 1972): each
design point in turn is replaced by the candidate that lowers the cost most, until a sweep
changes nothing; from several starts, the best end wins. The D-optimal offsets
(:mod:`camtip.planning.offsets`, ``cost = -log det``) and the planned robot poses
(:mod:`camtip.planning.poses`, the rotation-first trace criterion) both use it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np

Cost = Callable[[np.ndarray], np.ndarray]
"""Criterion of total informations (..., P, P) -> (...,), lower is better."""
Better = Callable[[float, float], bool]
"""``better(new, old)``: whether the cost ``new`` improves on ``old`` beyond the tolerance."""


def _costs(cost: Cost, totals: np.ndarray, allowed: np.ndarray | None) -> np.ndarray:
    values = cost(totals)
    return values if allowed is None else np.where(allowed, values, np.inf)


def _others_excluded(allowed: np.ndarray | None, count: int, others: np.ndarray) -> np.ndarray:
    """``allowed`` (all candidates when None) without the candidates ``others``: a design without repeats."""
    mask = np.ones(count, dtype=bool) if allowed is None else np.array(allowed, dtype=bool)
    mask[others] = False
    return mask


def greedy(infos: np.ndarray, count: int, base: np.ndarray, cost: Cost,
           allowed: np.ndarray | None = None, distinct: bool = False) -> np.ndarray:
    """Indices (count,): each in turn the allowed candidate that lowers ``cost`` most.

    Parameters
    ----------
    infos : ndarray, shape (K, P, P)
        Information of one measurement at each candidate.
    count : int
        Design size.
    base : ndarray, shape (P, P)
        Information before any measurement (the prior's).
    cost : callable
        :data:`Cost`.
    allowed : ndarray of bool, shape (K,), optional
        Candidates that may be chosen; all by default.
    distinct : bool
        Choose each candidate at most once (then ``count`` must not exceed the allowed candidates).
    """
    total = base
    choice = []
    for _ in range(count):
        mask = _others_excluded(allowed, len(infos), np.array(choice, dtype=int)) if distinct else allowed
        k = int(np.argmin(_costs(cost, total[None] + infos, mask)))
        choice.append(k)
        total = total + infos[k]
    return np.array(choice, dtype=int)


def exchange(infos: np.ndarray, choice: np.ndarray, base: np.ndarray, cost: Cost, better: Better,
             allowed: np.ndarray | None = None, max_sweeps: int = 20,
             distinct: bool = False) -> tuple[np.ndarray, float]:
    """Fedorov exchange from one design; ``choice`` (N,) is changed in place.

    Parameters are those of :func:`greedy`, plus ``better`` (:data:`Better`) and the sweep
    cap ``max_sweeps``; with ``distinct`` a point is only exchanged for a candidate the rest
    of the design does not hold (a start without repeats stays without).

    Returns
    -------
    choice : ndarray of int, shape (N,)
    value : float
        Its cost.
    """
    total = infos[choice].sum(axis=0) + base
    value = float(cost(total))
    for _ in range(max_sweeps):
        changed = False
        for i in range(len(choice)):
            rest = total - infos[choice[i]]
            mask = _others_excluded(allowed, len(infos), np.delete(choice, i)) if distinct else allowed
            values = _costs(cost, rest[None] + infos, mask)
            k = int(np.argmin(values))
            if better(values[k], value) and k != choice[i]:
                choice[i], total, value, changed = k, rest + infos[k], float(values[k]), True
        if not changed:
            break
    return choice, value


def best_design(infos: np.ndarray, starts: Iterable[np.ndarray], base: np.ndarray, cost: Cost, better: Better,
                allowed: np.ndarray | None = None, max_sweeps: int = 20,
                distinct: bool = False) -> tuple[np.ndarray, float]:
    """The best of :func:`exchange` from each start (the first of equals), and its cost.

    Parameters
    ----------
    infos, base, cost, better, allowed, max_sweeps, distinct
        As for :func:`exchange`.
    starts : iterable of ndarray of int, shape (N,)
        Start designs (e.g. a greedy one and seeded random picks).
    """
    best, best_value = None, np.inf
    for start in starts:
        choice, value = exchange(infos, np.array(start, dtype=int), base, cost, better, allowed, max_sweeps, distinct)
        if better(value, best_value):
            best, best_value = choice.copy(), value
    return best, best_value
