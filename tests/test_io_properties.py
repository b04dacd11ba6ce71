"""Property-based tests of every reader and writer (hypothesis).

- Arbitrary text, bytes and numbers into a reader raise nothing but camtip's own errors
  (``CamtipError``; the readers raise its ``InputError`` subclasses), and what a reader
  accepts is finite and well formed.
- Every writer round-trips through its reader: measurements, setup, result JSON.

Example counts are modest so that the file runs in a few seconds on two cores.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from camtip import se3
from camtip.calibration import calibrate
from camtip.errors import MeasurementError, SetupError
from camtip.io.result_json import result_to_dict, write_result_json
from camtip.io.setup_yaml import read_setup, write_setup
from camtip.io.widget_csv import format_line, read_measurements, write_measurements
from camtip.model import LocalizationNoise, Measurements, Setup
from camtip.simulate import Scenario, simulate

pytestmark = pytest.mark.unit

# CAMTIP_HYPOTHESIS_SCALE=50 for a long hunt; the default keeps CI fast.
SCALE = float(os.environ.get("CAMTIP_HYPOTHESIS_SCALE", "1"))
FEW = settings(max_examples=int(40 * SCALE), deadline=None, suppress_health_check=[HealthCheck.too_slow])
SOME = settings(max_examples=int(80 * SCALE), deadline=None, suppress_health_check=[HealthCheck.too_slow])
GOOD_SETUP = Path(__file__).resolve().parent / "data" / "hostile" / "good_setup.yaml"
GOOD_CSV = Path(__file__).resolve().parent / "data" / "hostile" / "good.csv"


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("properties")


def write_bytes(folder: Path, name: str, data: bytes) -> Path:
    path = folder / name
    path.write_bytes(data)
    return path


def check_measurements(measurements: Measurements) -> None:
    """What a reader accepted is finite, the poses rigid, the sources one per measurement."""
    assert measurements.offsets.shape == (len(measurements), 3)
    assert measurements.cMo.shape == (len(measurements), 4, 4)
    assert len(measurements.sources) == len(measurements)
    assert np.all(np.isfinite(measurements.offsets)) and np.all(np.isfinite(measurements.cMo))
    se3.check_pose(measurements.cMo, tolerance=1e-9)


def read_or_refuse_measurements(path: Path) -> Measurements | None:
    try:
        measurements = read_measurements(path)
    except MeasurementError as error:
        assert error.path == str(path)
        return None
    check_measurements(measurements)
    return measurements


# ------------------------------------------------------------------ measurement reader

@SOME
@given(st.text(max_size=400))
def test_arbitrary_text_into_the_csv_reader(folder, text):
    read_or_refuse_measurements(write_bytes(folder, "text.csv", text.encode("utf-8", "surrogatepass")))


@SOME
@given(st.binary(max_size=400))
def test_arbitrary_bytes_into_the_csv_reader(folder, data):
    read_or_refuse_measurements(write_bytes(folder, "bytes.csv", data))


NUMBER_TEXT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(allow_nan=True, allow_infinity=True).map(str),
    st.integers(min_value=-10**30, max_value=10**30).map(str),
    st.sampled_from(["", " ", "nan", "-inf", "+-nan", "--1", "Infinity", "1e999", "1_0", "0x1p3", "1e", ".",
                     "+.5", "5.", "1,5", "\u0661"]),
    st.text(alphabet="0123456789.eE+- _", max_size=12),
)


@SOME
@given(st.lists(NUMBER_TEXT, min_size=10, max_size=10), st.booleans(), st.integers(0, 3))
def test_arbitrary_numbers_into_a_widget_line(folder, numbers, trailing_comma, line_index):
    """Any numbers in the widget's layout: a clean refusal naming the line, or finite values."""
    good = GOOD_CSV.read_text().splitlines()[1:5]
    line = "offsets," + ",".join(numbers[:3]) + ",cMo," + ",".join(numbers[3:]) + ("," if trailing_comma else "")
    good[line_index] = line
    path = write_bytes(folder, "numbers.csv", ("\n".join(good) + "\n").encode())
    try:
        measurements = read_measurements(path)
    except MeasurementError as error:
        assert (error.path, error.line) == (str(path), line_index + 1)
        return
    check_measurements(measurements)
    values = [float(v) for v in numbers]  # accepted: every field was a plain finite number
    np.testing.assert_array_equal(measurements.offsets[line_index], values[:3])
    np.testing.assert_array_equal(measurements.cMo[line_index, :3, 3], values[3:6])


@SOME
@given(st.integers(0, 10**6), st.sampled_from(["delete", "insert", "replace"]),
       st.characters(codec="utf-8"), st.integers(0, 11))
def test_one_character_changed_in_a_good_file(folder, where, how, character, line_index):
    """A single typo anywhere: a clean refusal naming that line, or a valid read."""
    lines = GOOD_CSV.read_text().splitlines()
    target = lines[line_index + 1]
    position = where % (len(target) + 1)
    if how == "delete":
        target = target[:position] + target[position + 1:]
    elif how == "insert":
        target = target[:position] + character + target[position:]
    else:
        target = target[:position] + character + target[position + 1:]
    assume("\n" not in target and "\r" not in target)
    lines[line_index + 1] = target
    path = write_bytes(folder, "typo.csv", ("\n".join(lines) + "\n").encode("utf-8", "surrogatepass"))
    try:
        measurements = read_measurements(path)
    except MeasurementError as error:
        assert (error.path, error.line) == (str(path), line_index + 2)
        return
    check_measurements(measurements)


# ------------------------------------------------------------------ setup reader

def read_or_refuse_setup(path: Path) -> Setup | None:
    try:
        setup = read_setup(path)
    except SetupError as error:
        assert error.path == str(path)
        return None
    assert np.all(np.isfinite(setup.hole_in_part))
    return setup


@SOME
@given(st.text(max_size=300))
def test_arbitrary_text_into_the_setup_reader(folder, text):
    read_or_refuse_setup(write_bytes(folder, "text.yaml", text.encode("utf-8", "surrogatepass")))


@FEW
@given(st.binary(max_size=300))
def test_arbitrary_bytes_into_the_setup_reader(folder, data):
    read_or_refuse_setup(write_bytes(folder, "bytes.yaml", data))


KEYS = st.sampled_from(["hole_in_part", "tooltip_nominal", "camera_nominal", "translation", "quaternion_xyzw",
                        "rpy", "prior_std", "translation_m", "rotation_rad", "localization_noise",
                        "offset_resolution_m", "robot_model", "hole_in_prat"])
SCALARS = st.one_of(st.none(), st.booleans(), st.integers(min_value=-10**400, max_value=10**400),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8))
DOCUMENTS = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=5), st.dictionaries(st.one_of(KEYS, st.text(max_size=5)), inner, max_size=6)),
    max_leaves=25)


@SOME
@given(DOCUMENTS)
def test_arbitrary_yaml_documents_into_the_setup_reader(folder, document):
    text = yaml.safe_dump(document, allow_unicode=True)
    read_or_refuse_setup(write_bytes(folder, "document.yaml", text.encode("utf-8", "surrogatepass")))


NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.integers(min_value=-10**400, max_value=10**400))


@SOME
@given(st.lists(NUMBERS, min_size=19, max_size=19))
def test_arbitrary_numbers_in_a_good_setup(folder, numbers):
    """Every number of a valid setup replaced: a clean refusal, or finite values read back."""
    document = {
        "hole_in_part": numbers[0:3], "tooltip_nominal": numbers[3:6],
        "camera_nominal": {"translation": numbers[6:9], "quaternion_xyzw": numbers[9:13]},
        "prior_std": {"translation_m": numbers[13], "rotation_rad": numbers[14]},
        "localization_noise": {"translation_m": numbers[15:18], "rotation_rad": numbers[18]},
    }
    path = write_bytes(folder, "numbers.yaml", yaml.safe_dump(document).encode())
    setup = read_or_refuse_setup(path)
    if setup is not None:
        assert np.all(np.isfinite(setup.eMc_nominal))
        se3.check_pose(setup.eMc_nominal, tolerance=1e-9)
        assert setup.prior_information.max() < math.inf


# ------------------------------------------------------------------ round trips

unit = st.floats(-1.0, 1.0, allow_nan=False)
metres = st.floats(-2.5, 2.5, allow_nan=False, allow_subnormal=False)


@st.composite
def measurement_sets(draw) -> Measurements:
    count = draw(st.integers(1, 6))
    offsets = np.array(draw(st.lists(st.lists(st.floats(-0.1, 0.1, allow_subnormal=False), min_size=3, max_size=3),
                                     min_size=count, max_size=count)))
    quaternions = np.array(draw(st.lists(st.lists(unit, min_size=4, max_size=4), min_size=count, max_size=count)))
    assume(np.all(np.linalg.norm(quaternions, axis=1) > 0.1))
    translations = np.array(draw(st.lists(st.lists(metres, min_size=3, max_size=3), min_size=count,
                                          max_size=count)))
    return Measurements(offsets, se3.pose_from_translation_quaternion(translations, quaternions))


@SOME
@given(measurement_sets(), st.text(max_size=30))
def test_measurements_round_trip(folder, measurements, header):
    path = folder / "round_trip.csv"
    write_measurements(path, measurements, header=header)
    back = read_measurements(path)
    assert len(back) == len(measurements)
    # offsets are written rounded to 1e-12 m (format_line), the rest with 17 digits
    np.testing.assert_allclose(back.offsets, measurements.offsets, rtol=0, atol=1e-12)
    np.testing.assert_allclose(back.cMo, measurements.cMo, rtol=0, atol=1e-12)
    assert back.warnings == []


@SOME
@given(st.lists(metres, min_size=9, max_size=9), st.lists(unit, min_size=4, max_size=4),
       st.lists(st.floats(1e-6, 1.0), min_size=7, max_size=7), st.booleans(), st.text(max_size=30))
def test_setup_round_trip(folder, vectors, quaternion, positives, with_noise, header):
    assume(np.linalg.norm(quaternion) > 0.1)
    setup = Setup(
        hole_in_part=np.array(vectors[:3]), tooltip_nominal=np.array(vectors[3:6]),
        eMc_nominal=se3.pose_from_translation_quaternion(np.array(vectors[6:]), np.array(quaternion)),
        prior_std_translation_m=positives[0], prior_std_rotation_rad=positives[1],
        localization_noise=LocalizationNoise(np.array(positives[2:5]), positives[5]) if with_noise else None,
        offset_resolution_m=positives[6])
    path = folder / "round_trip.yaml"
    write_setup(path, setup, header=header)
    back = read_setup(path)
    np.testing.assert_array_equal(back.hole_in_part, setup.hole_in_part)
    np.testing.assert_array_equal(back.tooltip_nominal, setup.tooltip_nominal)
    # matrix -> quaternion -> matrix costs a few ulps of 1
    np.testing.assert_allclose(back.eMc_nominal, setup.eMc_nominal, rtol=0, atol=1e-14)
    assert (back.prior_std_translation_m, back.prior_std_rotation_rad, back.offset_resolution_m) == (
        setup.prior_std_translation_m, setup.prior_std_rotation_rad, setup.offset_resolution_m)
    assert (back.localization_noise is None) == (not with_noise)
    if with_noise:
        np.testing.assert_array_equal(back.localization_noise.translation_m, setup.localization_noise.translation_m)
        assert back.localization_noise.rotation_rad == setup.localization_noise.rotation_rad


def _reject_constant(name):
    raise ValueError(f"not standard JSON: {name}")


@settings(max_examples=int(8 * SCALE), deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(4, 15), st.integers(0, 2))
def test_result_json_round_trip(folder, seed, count, gross):
    simulation = simulate(Scenario(measurements=count, gross_errors=min(gross, count // 4)),
                          np.random.default_rng(seed))
    result = calibrate(simulation.measurements, simulation.setup)
    path = folder / "result.json"
    write_result_json(path, result)
    back = json.loads(path.read_text(), parse_constant=_reject_constant)  # no NaN or Infinity
    assert back == json.loads(json.dumps(result_to_dict(result)))
    camera = back["camera_in_end_effector"]
    eMc = se3.pose_from_translation_quaternion(np.array(camera["translation"]), np.array(camera["quaternion_xyzw"]))
    np.testing.assert_allclose(eMc, result.camera.aMb, rtol=0, atol=1e-12)
    np.testing.assert_allclose(se3.make_pose(se3.rpy_to_matrix(np.array(camera["rpy"])), camera["translation"]),
                               result.camera.aMb, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(np.array(camera["covariance"]), result.camera.covariance)
    np.testing.assert_array_equal(np.array(back["residuals_m"]), result.diagnostics.residuals["hole_in_camera"])
    assert back["outliers"] == result.diagnostics.outliers


def test_format_line_is_what_the_reader_reads():
    offset, cMo = np.array([0.001, -0.02, 0.1]), se3.exp_se3(np.array([1.0, 2.0, 3.0, 0.1, -0.2, 0.3]))
    line = format_line(offset, cMo)
    assert line.startswith("offsets,0.001,-0.02,0.1,cMo,") and line.endswith(",")
    assert line.count(",") == 12
