"""Factor sets that compose: one solve over any number of block sets, each with its own noise model.

As a GTSAM graph takes factors of any kind, :func:`solve_factors` takes a list of
:class:`FactorSet`: a block set (:class:`camtip.estimation.solver.BlockSet`: residuals per
measurement, their Jacobians on its keys) with a noise model (anything with
``covariances(values) -> (N, d, d)``; the block set's own by default). The sets may have different
residual sizes and different keys; the unknowns are the union of their keys (each key's kind the
same in every set that has it), and the priors are blocks by key as in the solver.

How: each set's residual rows are whitened by its noise at the start, ``L_i^-1 r_i`` with
``C_i = L_i L_i^T``, so the whole graph is one block set of scalar rows with unit weights, and
:func:`camtip.estimation.solver.gauss_newton` solves it unchanged: the cost is
``sum_s sum_i r_i^T C_i^-1 r_i`` and the information ``sum J_i^T C_i^-1 J_i``, the same normal
equations as one block set holding every measurement (up to the order of the sums). The
returned :class:`~camtip.estimation.solver.Fit` gives marginals by key; its ``residuals`` are the
whitened rows (R, 1). The noise is held at the start (as ``gauss_newton``'s weights are); the
robust gating of :func:`camtip.estimation.solver.robust_solve` works per block set.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .solver import BlockSet, Fit, Layout, Prior, Values, gauss_newton


class NoiseModel(Protocol):
    """The covariance of each residual of a block set at ``values``."""

    def covariances(self, values: Values) -> np.ndarray: ...


@dataclass(frozen=True)
class FactorSet:
    """A block set and its noise model (None: the block set's own ``covariances``)."""

    blocks: BlockSet
    noise: NoiseModel | None = None

    def covariances(self, values: Values) -> np.ndarray:
        return (self.blocks if self.noise is None else self.noise).covariances(values)


def union_layout(sets: list[FactorSet]) -> Layout:
    """The keys of every set, in order of first appearance, with their kinds (the same wherever a key is)."""
    kinds: dict[str, str] = {}
    for factor in sets:
        for key, kind in zip(factor.blocks.keys, factor.blocks.kinds):
            if kinds.setdefault(key, kind) != kind:
                raise ValueError(f"expected key {key!r} of one kind in every factor set, got {kinds[key]} and {kind}")
    return Layout(tuple(kinds), tuple(kinds.values()))


class _WhitenedGraph:
    """Every set's residual rows whitened, as one block set of scalar rows (module docstring)."""

    residual_size = 1
    state_dependent_noise = False

    def __init__(self, sets: list[FactorSet], values: Values):
        self.sets = sets
        layout = union_layout(sets)
        self.keys, self.kinds = layout.keys, layout.kinds
        self.size = layout.size
        self.columns = [layout.indices(factor.blocks.keys) for factor in sets]
        self.whiteners = [np.linalg.inv(np.linalg.cholesky(factor.covariances(values))) for factor in sets]

    def residuals(self, values: Values) -> np.ndarray:
        rows = [np.einsum("nij,nj->ni", w, f.blocks.residuals(values)).reshape(-1)
                for f, w in zip(self.sets, self.whiteners)]
        return np.concatenate(rows)[:, None]

    def jacobians(self, values: Values, residuals: np.ndarray) -> np.ndarray:
        out = []
        for factor, whitener, columns in zip(self.sets, self.whiteners, self.columns):
            own = factor.blocks.jacobians(values, factor.blocks.residuals(values))
            placed = np.zeros((own.shape[0], own.shape[1], self.size))
            placed[:, :, columns] = whitener @ own
            out.append(placed.reshape(-1, 1, self.size))
        return np.concatenate(out)


def solve_factors(sets: list[FactorSet], start: Values, priors: list[Prior] = (), **options) -> Fit:
    """Gauss-Newton over the union of the sets' keys (module docstring).

    Parameters
    ----------
    sets : list of FactorSet
    start : dict of str to ndarray
        A start value of every key of every set.
    priors : list of Prior
        On any of the keys.
    **options
        ``max_iterations``, ``step_tolerance`` of :func:`camtip.estimation.solver.gauss_newton`.
    """
    graph = _WhitenedGraph(list(sets), start)
    rows = graph.residuals(start).shape[0]
    return gauss_newton(graph, np.ones((rows, 1, 1)), start, list(priors), **options)
