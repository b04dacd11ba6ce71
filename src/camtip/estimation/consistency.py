"""Is the whole fit consistent with its noise model, and if not, which constant explains it?

Frame-free tests over the keyed solver (:mod:`camtip.estimation.solver`):

- :func:`whole_fit_test`: the data cost of the measurements used, ``sum_i r_i^T S_i^-1 r_i``,
  is a chi-square with the fit's redundancy ``m - tr(H_data C)`` degrees of freedom when the
  noise model holds (``m`` residual rows; the priors take part of the unknowns).
- :func:`score_test`: Rao's score test of freeing constants of the model (e.g. the hole of the
  setup) at the fit: with ``g`` the gradient of half the cost and ``H`` the information, both
  at the fit extended by the new unknowns at their constant values, the statistic
  ``g_t^T (H_tt - H_tx H_xx^-1 H_xt)^-1 g_t`` is a chi-square with ``dim t`` dof if the
  constants are right; ``-(...)^-1 g_t`` is the one Gauss-Newton step they would take.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .solver import SCHUR_RCOND, BlockSet, Fit, Prior, Values, layout_of, normal_equations, schur_complement
from .stats import chi2_survival

FIT_TEST_PROBABILITY = 0.999
"""The whole-fit test fails above this quantile of its chi-square (a false alarm in 1000 good fits)."""


@dataclass
class FitTest:
    """The whole-fit chi-square test.

    Attributes
    ----------
    statistic : float
        Data cost of the measurements used.
    dof : int
        Its degrees of freedom (the redundancy, rounded, at least 1).
    p_value : float
        Probability of a cost at least this large under the noise model.
    passed : bool
        ``p_value >= 1 - FIT_TEST_PROBABILITY``; with the noise estimated, whether the scale found
        is plausible (the caller's rule: the chi-square then fits by construction).
    noise_scale : float or None
        With the noise estimated: the largest variance scale found, relative to the start.
    """

    statistic: float
    dof: int
    p_value: float
    passed: bool
    noise_scale: float | None = None

    @property
    def scale(self) -> float:
        """``statistic / dof``: how much larger than the noise model the residuals are, in variance."""
        return self.statistic / self.dof


def whole_fit_test(fit: Fit, *, probability: float = FIT_TEST_PROBABILITY) -> FitTest:
    """The chi-square test of the data cost of ``fit`` against its redundancy."""
    dof = max(1, int(round(fit.redundancy)))
    p_value = chi2_survival(fit.data_cost, dof)
    return FitTest(float(fit.data_cost), dof, p_value, p_value >= 1.0 - probability)


@dataclass
class ScoreTest:
    """Rao's score test of freeing some constants of a block set.

    Attributes
    ----------
    keys : tuple of str
        The constants freed.
    statistic : float
    dof : int
        The rank of their efficient information.
    p_value : float
    step : ndarray
        The first Gauss-Newton step of the freed keys (stacked), in their units.
    """

    keys: tuple[str, ...]
    statistic: float
    dof: int
    p_value: float
    step: np.ndarray


def score_test(extended: BlockSet, values: Values, weights: np.ndarray, priors: list[Prior],
               keys: tuple[str, ...]) -> ScoreTest:
    """Score test of the keys ``keys`` that ``extended`` has beyond the fit's.

    Parameters
    ----------
    extended : BlockSet
        The block set with ``keys`` as unknowns (no prior on them).
    values : dict of str to ndarray
        The fit's values, with ``keys`` at their constant values.
    weights : ndarray, shape (N, d, d)
        Of the measurements used.
    priors : list of Prior
        The fit's priors.
    keys : tuple of str

    Returns
    -------
    ScoreTest
    """
    layout = layout_of(extended)
    data_information, prior_information, gradient = normal_equations(extended, values, weights, priors)
    index = layout.indices(keys)
    efficient = schur_complement(data_information + prior_information, index)
    magnitudes = np.abs(np.linalg.eigvalsh(efficient))
    rank = int(np.sum(magnitudes > 1e-9 * max(magnitudes.max(), SCHUR_RCOND)))
    inverse = np.linalg.pinv(efficient, rcond=1e-9, hermitian=True)
    score = gradient[index]
    statistic = float(score @ inverse @ score)
    dof = max(rank, 1)
    return ScoreTest(tuple(keys), statistic, dof, chi2_survival(statistic, dof), -inverse @ score)
