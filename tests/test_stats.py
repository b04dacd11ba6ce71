import pytest
from scipy.stats import chi2

from camtip.estimation.stats import chi2_cdf, chi2_quantile

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("dof", range(1, 7))
def test_chi2_matches_scipy(dof):
    for probability in (0.01, 0.5, 0.9, 0.99, 0.999):
        assert chi2_quantile(probability, dof) == pytest.approx(chi2.ppf(probability, dof), rel=1e-9)
    for x in (0.1, 1.0, 5.0, 20.0):
        assert chi2_cdf(x, dof) == pytest.approx(chi2.cdf(x, dof), abs=1e-12)


def test_chi2_quantile_refuses_bad_arguments():
    with pytest.raises(ValueError, match="probability"):
        chi2_quantile(1.0, 3)
    with pytest.raises(ValueError, match="degrees of freedom"):
        chi2_quantile(0.5, 0)


@pytest.mark.parametrize("dof", [2001, 5000, 60000])
def test_the_tail_of_many_dof_is_the_cube_root_approximation_within_its_stated_error(dof):
    from camtip.estimation.stats import chi2_survival

    for tail, relative in ((0.5, 1e-5), (1e-3, 1e-3), (1e-9, 1.2e-2)):
        assert chi2_survival(chi2.isf(tail, dof), dof) == pytest.approx(tail, rel=relative)
