"""Chi-square distribution for any integer number of degrees of freedom, without scipy.

``camtip solve`` must start fast; scipy.stats alone costs more than numpy. The upper tail
of a chi-square with an integer number of degrees of freedom has a closed form in
``erfc`` and ``exp`` (Abramowitz & Stegun 26.4.4-26.4.5), summed term by term in
logarithms (positive terms: no cancellation, no overflow); the quantile is found by
bisection. The tests compare both with ``scipy.stats.chi2``.
"""

from __future__ import annotations

import math


WILSON_HILFERTY_DOF = 2000
"""Above this many dof the upper tail is Wilson and Hilferty's cube-root normal approximation: the exact
sum has dof/2 terms (the whole-fit test of 1e5 measurements has 3e5), and there the approximation is
within 0.1 % of the exact tail at 1e-3, 1 % at 1e-9 (``tests/test_stats.py``, against scipy)."""


def _wilson_hilferty_survival(x: float, dof: int) -> float:
    z = ((x / dof) ** (1.0 / 3.0) - (1.0 - 2.0 / (9.0 * dof))) / math.sqrt(2.0 / (9.0 * dof))
    return 0.5 * math.erfc(z / math.sqrt(2.0))


def chi2_cdf(x: float, dof: int) -> float:
    """CDF of the chi-square distribution with any integer ``dof >= 1`` at ``x``."""
    return 1.0 - chi2_survival(x, dof)


def chi2_quantile(probability: float, dof: int) -> float:
    """The ``x`` with ``chi2_cdf(x, dof) == probability`` (to 1e-12 relative), any integer ``dof >= 1``.

    Bisection on the upper tail, which keeps its precision where the CDF is close to 1.
    """
    if not 0.0 < probability < 1.0:
        raise ValueError(f"expected a probability in (0, 1), got {probability}")
    if dof < 1 or int(dof) != dof:
        raise ValueError(f"expected a positive integer number of degrees of freedom, got {dof}")
    dof, tail = int(dof), 1.0 - probability
    low, high = 0.0, float(dof)
    while chi2_survival(high, dof) > tail:
        high *= 2.0
    for _ in range(200):
        middle = 0.5 * (low + high)
        if chi2_survival(middle, dof) > tail:
            low = middle
        else:
            high = middle
        if high - low < 1e-12 * high:
            break
    return 0.5 * (low + high)


def chi2_survival(x: float, dof: int) -> float:
    """``1 - CDF`` of the chi-square distribution with any integer ``dof >= 1`` at ``x``.

    Even ``dof = 2m``: ``exp(-x/2) sum_{k<m} (x/2)^k / k!``; odd ``dof = 2m + 1``:
    ``erfc(sqrt(x/2)) + sqrt(2x/pi) exp(-x/2) sum_{k<m} x^k / (1 3 5 ... (2k+1))``.
    """
    if dof < 1 or int(dof) != dof:
        raise ValueError(f"expected a positive integer number of degrees of freedom, got {dof}")
    dof = int(dof)
    if x <= 0.0:
        return 1.0
    if dof > WILSON_HILFERTY_DOF:
        return _wilson_hilferty_survival(x, dof)
    half = x / 2.0
    if dof % 2 == 0:
        logs = [-half + k * math.log(half) - math.lgamma(k + 1) for k in range(dof // 2)]
        return min(1.0, math.fsum(math.exp(v) for v in logs))
    # log(3 5 ... (2k+1)) = lgamma(2k+2) - k log 2 - lgamma(k+1)
    logs = [0.5 * math.log(2.0 * x / math.pi) - half + k * math.log(x)
            - (math.lgamma(2 * k + 2) - k * math.log(2.0) - math.lgamma(k + 1)) for k in range(dof // 2)]
    return min(1.0, math.erfc(math.sqrt(half)) + math.fsum(math.exp(v) for v in logs))
