"""Chi-square quantiles for 1 to 6 degrees of freedom, without importing scipy.

``camtip solve`` must start fast; scipy.stats alone costs more than numpy. The CDF of a
chi-square with an integer number of degrees of freedom has a closed form in ``erf`` and
``exp`` (Abramowitz & Stegun 26.4.4-26.4.5); the quantile is found by bisection.
The tests compare it with ``scipy.stats.chi2.ppf``.
"""

from __future__ import annotations

import math


def chi2_cdf(x: float, dof: int) -> float:
    """CDF of the chi-square distribution with ``dof`` (1 to 6) degrees of freedom at ``x``."""
    if x <= 0.0:
        return 0.0
    half = x / 2.0
    if dof % 2 == 0:
        term, total = 1.0, 1.0
        for k in range(1, dof // 2):
            term *= half / k
            total += term
        return 1.0 - math.exp(-half) * total
    cdf = math.erf(math.sqrt(half))
    term = math.sqrt(x) * math.exp(-half) * math.sqrt(2.0 / math.pi)
    for k in range(1, (dof + 1) // 2):
        cdf -= term
        term *= x / (2 * k + 1)
    return cdf


def chi2_quantile(probability: float, dof: int) -> float:
    """The ``x`` with ``chi2_cdf(x, dof) == probability`` (to 1e-12 relative)."""
    if not 0.0 < probability < 1.0:
        raise ValueError(f"expected a probability in (0, 1), got {probability}")
    if not 1 <= dof <= 6:
        raise ValueError(f"expected 1 to 6 degrees of freedom, got {dof}")
    low, high = 0.0, 1.0
    while chi2_cdf(high, dof) < probability:
        high *= 2.0
    for _ in range(200):
        middle = 0.5 * (low + high)
        if chi2_cdf(middle, dof) < probability:
            low = middle
        else:
            high = middle
        if high - low < 1e-12 * high:
            break
    return 0.5 * (low + high)
