"""camtip.planning.exchange: the one exchange optimiser against brute force, on random informations."""

from itertools import combinations_with_replacement

import numpy as np
import pytest

from camtip.planning.exchange import best_design, exchange, greedy

pytestmark = pytest.mark.unit


def _problem(rng, candidates=10, size=3):
    roots = rng.normal(size=(candidates, size, 2))  # rank 2 each: one alone never determines all
    return roots @ np.swapaxes(roots, 1, 2), 0.01 * np.eye(size)


def _minus_log_det(totals):
    return -np.linalg.slogdet(totals)[1]


def _better(new, old):
    return new < old - 1e-9


def test_best_design_is_the_brute_force_optimum(rng):
    infos, base = _problem(rng)
    value = lambda choice: float(_minus_log_det(infos[list(choice)].sum(axis=0) + base))  # noqa: E731
    best = min(combinations_with_replacement(range(len(infos)), 3), key=value)
    starts = [greedy(infos, 3, base, _minus_log_det), *(rng.choice(len(infos), 3) for _ in range(4))]
    found, found_value = best_design(infos, starts, base, _minus_log_det, _better)
    assert found_value == pytest.approx(value(best), abs=1e-9)
    assert found_value == pytest.approx(value(found), abs=1e-12)


def test_exchange_ends_where_no_allowed_swap_improves(rng):
    infos, base = _problem(rng)
    allowed = np.arange(len(infos)) % 2 == 0
    value_of = lambda choice: float(_minus_log_det(infos[choice].sum(axis=0) + base))  # noqa: E731
    start = np.array([0, 0, 0])
    choice, value = exchange(infos, start.copy(), base, _minus_log_det, _better, allowed)
    assert allowed[choice].all() and value < value_of(start)
    for i in range(3):
        for k in np.flatnonzero(allowed):
            swapped = choice.copy()
            swapped[i] = k
            assert value_of(swapped) >= value - 1e-9
    assert allowed[greedy(infos, 4, base, _minus_log_det, allowed)].all()
