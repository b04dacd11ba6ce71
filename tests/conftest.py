import os

from camtip.cli import use_one_blas_thread

# One BLAS thread per test process, as the command line runs (unless the user chose a number,
# e.g. OPENBLAS_NUM_THREADS=2 to run the suite multi-threaded): camtip's matrices are small, and
# under -n auto a pool of BLAS threads per worker outnumbers the cores and spins (the hand-eye
# tests with intrinsics ran 3 x slower with two threads on the 2-core machine). Before numpy loads.
use_one_blas_thread()

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

pytest_plugins = ["pytester"]  # tests/test_tiers.py runs pytest on this conftest

# Property-based tests draw the same examples on every run, so that CI is reproducible;
# HYPOTHESIS_PROFILE=random (with CAMTIP_HYPOTHESIS_SCALE=50) hunts with fresh examples.
settings.register_profile("reproducible", derandomize=True, database=None)
settings.register_profile("random")
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "reproducible"))


@pytest.fixture
def rng():
    """A fresh seeded generator per test: the same data on every run."""
    return np.random.default_rng(20261213)


TIERS = ("unit", "statistical", "end_to_end")
TIER_HELP = ("`pytestmark = pytest.mark.unit` (fast, deterministic, no Monte Carlo loop), "
             "`pytest.mark.statistical` (seeded Monte Carlo against a computed bound) or "
             "`pytest.mark.end_to_end` (CLI subprocess runs, whole pipelines on files) at the top of "
             "the test module; a test of another tier than its module's carries its own mark "
             "(docs/testing.md)")


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Every test has exactly one tier (``-m unit`` is the fast tier), then the xdist groups.

    Runs before pytest's own ``-m`` selection, so that a test's own tier mark replaces its
    module's for that selection too."""
    problems = [problem for item in items if (problem := _settle_tier(item)) is not None]
    if problems:
        raise pytest.UsageError(
            f"{len(problems)} test(s) without exactly one tier marker ({', '.join(TIERS)}):\n  "
            + "\n  ".join(problems) + f"\nGive each module {TIER_HELP}.")
    _group_shared_fixtures(items)


def _settle_tier(item) -> str | None:
    """Check that the closest node carrying a tier mark (the test, its class, its module)
    carries exactly one; hide the tier marks of the nodes above it. A problem as text, or None."""
    chain = item.listchain()[::-1]  # the test first, then its class(es), its module, ...
    for depth, node in enumerate(chain):
        names = sorted({mark.name for mark in node.own_markers if mark.name in TIERS})
        if names:
            break
    else:
        return f"{item.nodeid}: no tier marker"
    if len(names) > 1:
        return f"{item.nodeid}: {' and '.join(names)} on one node"
    overridden = {id(node) for node in chain[depth + 1:]}
    if any(mark.name in TIERS for node in chain[depth + 1:] for mark in node.own_markers):
        _hide_tier_marks_of(item, overridden)
    return None


def _hide_tier_marks_of(item, node_ids: set[int]) -> None:
    """pytest's ``-m``/``-k`` read ``item.iter_markers()``, which inherits every parent's marks:
    drop the parents' tier marks that the test's own tier replaces."""
    inherited = item.iter_markers_with_node

    def iter_markers_with_node(name=None):
        for node, mark in inherited(name):
            if not (mark.name in TIERS and id(node) in node_ids):
                yield node, mark

    item.iter_markers_with_node = iter_markers_with_node


def _group_shared_fixtures(items):
    """Under ``-n`` (``--dist=loadgroup``, pyproject.toml), the tests of a module that share a
    module-scoped fixture run in one worker: the fixture (a Monte Carlo, bags, a plan) is then
    computed once instead of once per worker. The other tests are spread one by one."""
    for item in items:
        definitions = getattr(item, "_fixtureinfo", None)
        if definitions is None:
            continue
        if any(defs and defs[-1].scope == "module" for defs in definitions.name2fixturedefs.values()):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
