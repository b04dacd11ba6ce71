"""The test tiers: every test carries exactly one of unit, statistical, end_to_end, or the run
stops at collection naming it (tests/conftest.py, pyproject.toml; docs/testing.md)."""

from __future__ import annotations

from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

TESTS = Path(__file__).resolve().parent
MODULE = """
import pytest

pytestmark = pytest.mark.unit


def test_fast():
    pass


@pytest.mark.statistical
def test_monte_carlo():
    pass
"""


@pytest.fixture
def project(pytester):
    """A project with this repository's pytest configuration and conftest, and one tidy module."""
    (pytester.path / "pyproject.toml").write_text((TESTS.parent / "pyproject.toml").read_text())
    folder = pytester.mkdir("tests")
    (folder / "conftest.py").write_text((TESTS / "conftest.py").read_text())
    (folder / "test_tidy.py").write_text(MODULE)
    return folder


def _selected(pytester, expression: str) -> set[str]:
    result = pytester.runpytest("-q", "--co", "-p", "no:cacheprovider", "-m", expression)
    assert result.ret == pytest.ExitCode.OK, result.stdout.str()
    return {line.split("::")[-1] for line in result.stdout.lines if "::" in line}


def test_a_test_without_a_tier_stops_the_run_at_collection_naming_it(project, pytester):
    (project / "test_new.py").write_text("def test_forgot_its_tier():\n    pass\n")
    result = pytester.runpytest("-q", "-p", "no:cacheprovider")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    errors = result.stderr.str()
    assert "tests/test_new.py::test_forgot_its_tier: no tier marker" in errors
    assert "pytestmark = pytest.mark.unit" in errors  # the message says how to mend it
    assert "test_tidy" not in errors and "passed" not in result.stdout.str()  # nothing ran


def test_two_tiers_on_one_test_are_refused_naming_both(project, pytester):
    (project / "test_both.py").write_text(
        "import pytest\n\n\n@pytest.mark.unit\n@pytest.mark.end_to_end\ndef test_undecided():\n    pass\n")
    result = pytester.runpytest("-q", "-p", "no:cacheprovider")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    assert "tests/test_both.py::test_undecided: end_to_end and unit on one node" in result.stderr.str()


def test_a_misspelt_tier_is_refused(project, pytester):
    (project / "test_typo.py").write_text("import pytest\n\npytestmark = pytest.mark.unti\n\n\ndef test_x():\n    pass\n")
    result = pytester.runpytest("-q", "-p", "no:cacheprovider")
    assert result.ret != pytest.ExitCode.OK
    assert "'unti' not found in `markers`" in result.stdout.str() + result.stderr.str()


def test_a_tests_own_tier_replaces_its_modules_in_the_selection(project, pytester):
    result = pytester.runpytest("-q", "-p", "no:cacheprovider")
    assert result.ret == pytest.ExitCode.OK
    result.assert_outcomes(passed=2)
    assert _selected(pytester, "unit") == {"test_fast"}
    assert _selected(pytester, "statistical") == {"test_monte_carlo"}
    assert _selected(pytester, "not unit") == {"test_monte_carlo"}
    assert _selected(pytester, "not statistical") == {"test_fast"}
