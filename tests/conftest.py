import os

import numpy as np
import pytest
from hypothesis import settings

# Property-based tests draw the same examples on every run, so that CI is reproducible;
# HYPOTHESIS_PROFILE=random (with CAMTIP_HYPOTHESIS_SCALE=50) hunts with fresh examples.
settings.register_profile("reproducible", derandomize=True, database=None)
settings.register_profile("random")
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "reproducible"))


@pytest.fixture
def rng():
    """A fresh seeded generator per test: the same data on every run."""
    return np.random.default_rng(20261213)
