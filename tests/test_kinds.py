"""The calibration kinds: chosen once from what was read, and the pipeline's last stage building one
immutable result."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from camtip import api
from camtip.errors import EstimationError
from camtip.io.result_reader import KINDS as JSON_KINDS
from camtip.io.widget_csv import read_measurements
from camtip.kinds import KINDS, calibrate, completed, kind_of
from camtip.kinds.fused import FUSED
from camtip.kinds.hand_eye import EYE_IN_HAND, EYE_TO_HAND
from camtip.kinds.points import POINTS
from camtip.model import Measurements
from camtip.result import CalibrationWarning

pytestmark = pytest.mark.unit

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
POSES = np.broadcast_to(np.eye(4), (4, 4, 4)).copy()


def _measurements(offsets: bool, robot: bool) -> Measurements:
    return Measurements(np.zeros((4, 3)) if offsets else None, POSES, [("f", k) for k in range(4)], [],
                        bMe=POSES if robot else None)


def test_the_kind_is_chosen_once_from_what_was_read():
    assert kind_of(_measurements(True, False)) is POINTS
    assert kind_of(_measurements(True, True)) is FUSED
    assert kind_of(_measurements(False, True)) is EYE_IN_HAND
    assert kind_of(_measurements(False, True), "eye_to_hand") is EYE_TO_HAND
    with pytest.raises(EstimationError, match="eye_to_hand configuration takes robot and board poses only"):
        kind_of(_measurements(True, True), "eye_to_hand")
    with pytest.raises(ValueError, match="configuration"):
        kind_of(_measurements(False, True), "on_the_ceiling")


def test_every_kind_of_the_json_has_its_object_and_says_what_it_estimates():
    assert set(KINDS) == set(JSON_KINDS)
    assert [KINDS[k].hand_eye for k in ("points", "fused", "handeye", "eye_to_hand")] == [False, False, True, True]
    assert EYE_TO_HAND.unknowns == ("bMc", "eMo") and EYE_IN_HAND.unknowns == ("eMc", "bMo")
    assert POINTS.unknowns[0] == FUSED.unknowns[0] == "eMc" and "bMo" in FUSED.unknowns


@pytest.fixture(scope="module")
def points_result():
    setup = api.load_setup(EXAMPLES / "ur10e" / "setup.yaml")
    return calibrate(read_measurements([EXAMPLES / "ur10e" / "measurements.csv"]), setup)


def test_the_last_stage_builds_a_new_frozen_result_and_changes_nothing_it_was_given(points_result):
    before = list(points_result.diagnostics.warnings)
    note = CalibrationWarning("input", "a note found beside the fit")
    final = completed(points_result, warnings=[note], cross_validation="a record")
    assert final is not points_result and final.cross_validation == "a record"
    assert list(final.diagnostics.warnings) == before + [note]
    assert list(points_result.diagnostics.warnings) == before and points_result.cross_validation is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        final.robot_outputs = object()


def test_the_robot_outputs_are_a_stage_of_the_pipeline():
    """With a robot model in the setup and a determined answer, the last stage adds the kind's robot outputs."""
    pytest.importorskip("pinocchio")
    setup = api.load_setup(EXAMPLES / "robot" / "setup.yaml")
    result = calibrate(read_measurements([EXAMPLES / "robot" / "measurements.csv"]), setup)
    assert result.determined and result.robot_outputs is None
    final = completed(result)
    assert final.robot_outputs is not None
    direct = api.robot_outputs(result)  # a result not through the last stage: computed, not stored
    assert direct is not final.robot_outputs and direct.to_dict() == final.robot_outputs.to_dict()
    assert result.robot_outputs is None
    assert api.robot_outputs(final) is final.robot_outputs
