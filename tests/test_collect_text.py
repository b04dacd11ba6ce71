"""What ``camtip collect`` prints at the end (camtip.collect.session.collect_text), from a hand-made result."""

from __future__ import annotations

from pathlib import Path

import pytest

from camtip.collect.session import CollectResult, StopOutcome, collect_text

pytestmark = pytest.mark.unit


def test_the_summary_counts_the_stops_taken_of_all_planned_and_names_the_rest():
    """Stops 1, 3 taken, 2 skipped, 4 and 5 not reached: 2 of 5 (taken + skipped + missing)."""
    stops = [StopOutcome(1, True), StopOutcome(2, False, "board not found"), StopOutcome(3, True)]
    result = CollectResult(Path("d"), stops, already=[1], missing=[4, 5], handeye_command="camtip handeye d")
    text = collect_text(result).splitlines()
    assert text[0] == "camtip collect: 2 of 5 stop(s) in d (1 from an earlier run)"
    assert "  skipped stop 2: board not found" in text
    assert "  not taken yet: 4, 5 (--resume continues)" in text
    assert text[-2:] == ["Next:", "  camtip handeye d"]
