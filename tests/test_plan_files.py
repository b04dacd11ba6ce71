"""Tests of camtip.io.plan_files and of the ``camtip plan`` command."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from camtip.api import simulate_to_directory
from camtip.cli import main
from camtip.errors import MeasurementError
from camtip.io.plan_files import format_operator_csv, read_offsets

pytestmark = pytest.mark.unit


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_plain_rows_are_metres(tmp_path):
    offsets, warnings = read_offsets(_write(tmp_path, "o.csv", "# plan\n0.01,0.02,-0.03\n\n-0.1,0,0.1\n"))
    np.testing.assert_allclose(offsets, [[0.01, 0.02, -0.03], [-0.1, 0.0, 0.1]])
    assert warnings == []


def test_header_in_millimetres_with_extra_columns(tmp_path):
    text = "measurement,x_mm,y_mm,z_mm\n1,-100,20,5\n2,3,-4,100\n"
    offsets, _ = read_offsets(_write(tmp_path, "o.csv", text))
    np.testing.assert_allclose(offsets, [[-0.1, 0.02, 0.005], [0.003, -0.004, 0.1]])


def test_widget_lines_give_their_offsets(tmp_path):
    text = "offsets,0.01,0.0,-0.02,cMo,0.3,0.0,0.1,0,0,0,1,\noffsets,0.0,0.05,0.0,cMo,0.3,0.0,0.1,0,0,0,1\n"
    offsets, _ = read_offsets(_write(tmp_path, "o.csv", text))
    np.testing.assert_allclose(offsets, [[0.01, 0.0, -0.02], [0.0, 0.05, 0.0]])


@settings(max_examples=40, deadline=None)
@given(arrays(float, st.tuples(st.integers(1, 12), st.just(3)), elements=st.floats(-0.1, 0.1)))
def test_any_plan_in_the_box_reads_back_as_its_slider_values(tmp_path_factory, offsets):
    path = tmp_path_factory.mktemp("plan") / "plan.csv"
    path.write_text(format_operator_csv(offsets, 0.001))
    back, warnings = read_offsets(path)
    np.testing.assert_allclose(back, np.round(offsets / 0.001) * 0.001, atol=1e-12)
    assert np.all(np.abs(back) <= 0.1 + 1e-12) and warnings == []


def test_operator_csv_reads_back_rounded_to_the_step(tmp_path):
    offsets = np.array([[0.0996, -0.1, 0.0004], [0.0123, 0.05, -0.0731]])
    text = format_operator_csv(offsets, 0.001, "a header")
    assert text.splitlines()[1] == "measurement,x_mm,y_mm,z_mm"
    assert text.splitlines()[2] == "1,100,-100,0"
    back, _ = read_offsets(_write(tmp_path, "plan.csv", text))
    np.testing.assert_allclose(back, np.round(offsets, 3), atol=1e-12)


@pytest.mark.parametrize("text, line, words", [
    ("0.01,0.02\n", 1, "three offsets"),
    ("0.01,0.02,0.03\n0.01,abc,0.03\n", 2, "not a number"),
    ("# mm without a header\n10,20,30\n", 2, "millimetres"),
    ("x_mm,y_mm,z_mm\n1,2\n", 2, "shorter"),
    ("a,b,c\n1,2,3\n", 1, "header"),
])
def test_bad_offsets_name_the_line(tmp_path, text, line, words):
    path = _write(tmp_path, "o.csv", text)
    with pytest.raises(MeasurementError) as caught:
        read_offsets(path)
    assert caught.value.line == line and caught.value.path == str(path)
    assert words in str(caught.value)


def test_offsets_beyond_the_sliders_warn(tmp_path):
    _, warnings = read_offsets(_write(tmp_path, "o.csv", "0.2,0,0\n"))
    assert len(warnings) == 1 and "line 1" in warnings[0]


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    return simulate_to_directory(tmp_path_factory.mktemp("cell"), seed=1)


@pytest.mark.end_to_end
def test_plan_command_writes_the_issue_json_and_csv(cell, tmp_path, capsys):
    json_path, csv_path = tmp_path / "plan.json", tmp_path / "plan.csv"
    assert main(["plan", "--setup", str(cell.setup), "--measurements", "5",
                 "--json", str(json_path), "--csv", str(csv_path)]) == 0
    plan = json.loads(json_path.read_text())
    assert np.array(plan["offsets"]).shape == (5, 3)
    assert np.max(np.abs(plan["offsets"])) <= 0.1 + 1e-12
    for key in ("camera_rotation_rad", "camera_translation_m", "tooltip_m"):
        values = plan["predicted_std"][key]
        assert len(values) == 3 and all(0 < v < 0.05 for v in values)
    assert plan["unobservable"] == []
    offsets, _ = read_offsets(csv_path)
    np.testing.assert_allclose(offsets, plan["offsets"], atol=1e-12)
    assert "Offsets to set on the sliders" in capsys.readouterr().out


@pytest.mark.end_to_end
def test_plan_for_given_offsets_names_undetermined_directions(cell, tmp_path, capsys):
    offsets = _write(tmp_path, "same.csv", "dx,dy,dz\n0.01,0,0\n0.01,0.001,0\n0.01,0,0.001\n0.011,0,0\n")
    json_path = tmp_path / "plan.json"
    assert main(["plan", "--setup", str(cell.setup), "--offsets", str(offsets), "--json", str(json_path)]) == 0
    plan = json.loads(json_path.read_text())
    assert len(plan["unobservable"]) >= 2
    out = capsys.readouterr().out
    assert "Would stay undetermined" in out and "D-optimal design of 4 measurements would give" in out


@pytest.mark.parametrize("extra", [["--measurements", "3"], ["--measurements", "0"]])
def test_plan_bad_input_exits_2_without_output(cell, tmp_path, capsys, extra):
    offsets = _write(tmp_path, "o.csv", "0.01,0,0\n0,0.01,0\n0,0,0.01\n0.01,0.01,0\n")
    json_path = tmp_path / "plan.json"
    status = main(["plan", "--setup", str(cell.setup), "--offsets", str(offsets), "--json", str(json_path), *extra])
    assert status == 2
    assert not json_path.exists()
    err = capsys.readouterr().err
    assert err.startswith("camtip: error:") and len(err.strip().splitlines()) == 1


def test_plan_refuses_to_overwrite_its_input(cell, capsys):
    assert main(["plan", "--setup", str(cell.setup), "--csv", str(cell.setup)]) == 2
    assert "refusing to overwrite" in capsys.readouterr().err
