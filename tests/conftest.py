import numpy as np
import pytest


@pytest.fixture
def rng():
    """A fresh seeded generator per test: the same data on every run."""
    return np.random.default_rng(20261213)
