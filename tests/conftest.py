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


def pytest_collection_modifyitems(items):
    """Under ``-n`` (``--dist=loadgroup``, pyproject.toml), the tests of a module that share a
    module-scoped fixture run in one worker: the fixture (a Monte Carlo, bags, a plan) is then
    computed once instead of once per worker. The other tests are spread one by one."""
    for item in items:
        definitions = getattr(item, "_fixtureinfo", None)
        if definitions is None:
            continue
        if any(defs and defs[-1].scope == "module" for defs in definitions.name2fixturedefs.values()):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
