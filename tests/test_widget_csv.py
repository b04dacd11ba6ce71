"""The widget's CSV reader: the documented format, its tolerated variants, its errors."""

import numpy as np
import pytest

from camtip import se3
from camtip.errors import MeasurementError
from camtip.io.widget_csv import read_measurements, write_measurements
from camtip.model import Measurements

pytestmark = pytest.mark.unit

LINE = "offsets,0.001,-0.002,0.003,cMo,0.5,0.1,1.2,0.0,0.0,0.0,1.0,"


def write(tmp_path, text, name="m.csv", mode="w"):
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


def test_reads_the_widgets_line(tmp_path):
    m = read_measurements(write(tmp_path, LINE + "\n"))
    np.testing.assert_allclose(m.offsets, [[0.001, -0.002, 0.003]])
    np.testing.assert_allclose(m.cMo[0], se3.make_pose(np.eye(3), [0.5, 0.1, 1.2]))
    assert m.sources == [(str(tmp_path / "m.csv"), 1)]


def test_tolerated_variants(tmp_path):
    text = "\ufeff# a comment\r\n\r\n" + LINE + "\r\n" + LINE.rstrip(",") + "\r\n"
    m = read_measurements(write(tmp_path, text.encode("utf-8")))
    assert len(m) == 2 and [line for _, line in m.sources] == [3, 4]
    assert m.warnings == []


def test_several_files_are_numbered_in_order(tmp_path):
    a = write(tmp_path, LINE + "\n", "a.csv")
    b = write(tmp_path, LINE.replace("0.001", "0.005") + "\n" + LINE + "\n", "b.csv")
    m = read_measurements([a, b])
    assert [src for src, _ in m.sources] == [str(a), str(b), str(b)]
    assert m.offsets[1, 0] == 0.005


def test_quaternion_order_is_xyzw(tmp_path):
    quarter_turn_z = LINE.replace("0.0,0.0,0.0,1.0", f"0.0,0.0,{np.sqrt(0.5)},{np.sqrt(0.5)}")
    m = read_measurements(write(tmp_path, quarter_turn_z))
    np.testing.assert_allclose(m.cMo[0, :3, :3], se3.exp_so3([0, 0, np.pi / 2]), atol=1e-12)


@pytest.mark.parametrize("line, message", [
    ("offset,0,0,0,cMo,0,0,1,0,0,0,1,", r"line 2: field 1 should be the tag 'offsets'.*found 'offset'"),
    ("offsets,0,0,0,cMo,0,0,1,0,0,0,", r"line 2: the line ends early; expected 7 numbers for cMo"),
    ("offsets,0,x,0,cMo,0,0,1,0,0,0,1,", r"line 2: field 3 \(offsets\) is not a number.*found 'x'"),
    ("offsets,0,0,0,cMo,nan,0,1,0,0,0,1,", r"line 2: field 6 \(cMo\) is not finite"),
    ("offsets,0,0,0,cMo,0,0,1,0,0,0,0,", r"line 2: the cMo quaternion is not a rotation.*found \|q\| = 0"),
    ("offsets,0,0,0,cMo,0,0,1,0,0,0,1.5,", r"line 2: the cMo quaternion is not a rotation.*\|q\| = 1.5"),
    ("offsets,0,0,0,pose,0,0,1,0,0,0,1,", r"line 2: field 5 should be the tag 'cMo'"),
    ("offsets,0,0,0,cMo,0,0,1,0,0,0,1,7,", r"line 2: unexpected fields after the cMo quaternion"),
])
def test_errors_name_file_line_expected_and_found(tmp_path, line, message):
    path = write(tmp_path, LINE + "\n" + line + "\n")
    with pytest.raises(MeasurementError, match=message) as info:
        read_measurements(path)
    assert info.value.path == str(path) and info.value.line == 2


def test_empty_missing_and_binary_files(tmp_path):
    with pytest.raises(MeasurementError, match="no measurement in the file"):
        read_measurements(write(tmp_path, "# only a comment\n"))
    with pytest.raises(MeasurementError, match="no such file"):
        read_measurements(tmp_path / "absent.csv")
    with pytest.raises(MeasurementError, match="is a directory"):
        read_measurements(tmp_path)
    with pytest.raises(MeasurementError, match="not a text file"):
        read_measurements(write(tmp_path, b"\x00\x01\x02garbage", "bin.csv"))


def test_suspicious_units_and_near_unit_quaternions_are_warned(tmp_path):
    text = (LINE.replace("0.001,-0.002", "1.0,-0.002") + "\n"
            + LINE.replace("0.0,0.0,0.0,1.0", "0.0,0.0,0.0,1.001") + "\n"
            + LINE.replace("0.5,0.1,1.2", "500,100,1200") + "\n")
    m = read_measurements(write(tmp_path, text))
    assert len(m) == 3
    assert any("line 1" in w and "millimetres" in w for w in m.warnings)
    assert any("line 2" in w and "normalised" in w for w in m.warnings)
    assert any("line 3" in w and "from the camera" in w for w in m.warnings)


def test_writer_round_trips(tmp_path, rng):
    offsets = np.round(rng.uniform(-0.1, 0.1, size=(7, 3)), 3)
    cMo = se3.exp_se3(rng.normal(size=(7, 6)))
    path = tmp_path / "out.csv"
    write_measurements(path, Measurements(offsets, cMo), header="simulated")
    back = read_measurements(path)
    np.testing.assert_allclose(back.offsets, offsets, atol=1e-15)
    np.testing.assert_allclose(back.cMo, cMo, atol=1e-14)
    assert path.read_text().splitlines()[1].startswith("offsets,") and path.read_text().endswith(",\n")


def test_a_file_in_millimetres_warns_a_few_times_then_counts(tmp_path):
    line = LINE.replace("0.001,-0.002,0.003", "1.0,-2.0,3.0")
    m = read_measurements(write(tmp_path, (line + "\n") * 50))
    unit = [w for w in m.warnings if "outside the widget's" in w]
    assert len(unit) == 4 and unit[-1].startswith("... and 47 more lines")
    assert "line 1:" in unit[0] and "line 3:" in unit[2]
