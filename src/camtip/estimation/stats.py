"""Chi-square quantiles for any integer number of degrees of freedom, without importing scipy.

``camtip solve`` must start fast; scipy.stats alone costs more than numpy. The CDF of a
chi-square with an integer number of degrees of freedom has a closed form in ``erf`` and
``exp`` (Abramowitz & Stegun 26.4.4-26.4.5); the quantile is found by bisection. Beyond
6 degrees of freedom (the overall test of ``camtip verify``, 3 per check line) the upper
tail is summed term by term in logarithms, a sum of positive terms that neither cancels
nor overflows.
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
    if dof > 6:
        return _quantile_from_survival(probability, int(dof))
    if not 1 <= dof <= 6:
        raise ValueError(f"expected a positive integer number of degrees of freedom, got {dof}")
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
    half = x / 2.0
    if dof % 2 == 0:
        logs = [-half + k * math.log(half) - math.lgamma(k + 1) for k in range(dof // 2)]
        return min(1.0, math.fsum(math.exp(v) for v in logs))
    # log(3 5 ... (2k+1)) = lgamma(2k+2) - k log 2 - lgamma(k+1)
    logs = [0.5 * math.log(2.0 * x / math.pi) - half + k * math.log(x)
            - (math.lgamma(2 * k + 2) - k * math.log(2.0) - math.lgamma(k + 1)) for k in range(dof // 2)]
    return min(1.0, math.erfc(math.sqrt(half)) + math.fsum(math.exp(v) for v in logs))


def _quantile_from_survival(probability: float, dof: int) -> float:
    tail = 1.0 - probability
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
