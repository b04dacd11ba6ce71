"""The setup reader: defaults, conventions, and an error naming file, line and key."""

import numpy as np
import pytest

from camtip import se3
from camtip.errors import SetupError
from camtip.io.setup_yaml import read_setup, write_setup
from camtip.simulate import cell_setup

pytestmark = pytest.mark.unit

GOOD = """\
hole_in_part: [0.1075, 0.0, 1.32]
tooltip_nominal: [0.0, 0.0, 0.25]
camera_nominal:
  translation: [0.0023, 0.1175, -0.0101]
  rpy: [-0.0128, -1.0544, -1.5579]
"""


def write(tmp_path, text):
    path = tmp_path / "setup.yaml"
    path.write_text(text)
    return path


def test_minimal_setup_and_documented_defaults(tmp_path):
    setup = read_setup(write(tmp_path, GOOD))
    np.testing.assert_allclose(setup.eMc_nominal[:3, :3], se3.rpy_to_matrix([-0.0128, -1.0544, -1.5579]))
    np.testing.assert_allclose(setup.eMc_nominal[:3, 3], [0.0023, 0.1175, -0.0101])
    assert (setup.prior_std_translation_m, setup.prior_std_rotation_rad) == (0.01, 0.035)
    assert setup.offset_resolution_m == 0.001 and setup.localization_noise is None


def test_quaternion_form_equals_rpy_form(tmp_path):
    q = se3.matrix_to_quaternion(se3.rpy_to_matrix([-0.0128, -1.0544, -1.5579]))
    text = GOOD.replace("rpy: [-0.0128, -1.0544, -1.5579]", f"quaternion_xyzw: {q.tolist()}")
    np.testing.assert_allclose(read_setup(write(tmp_path, text)).eMc_nominal,
                               read_setup(write(tmp_path, GOOD)).eMc_nominal, atol=1e-12)


@pytest.mark.parametrize("text, line, message", [
    (GOOD.replace("hole_in_part", "hole_in_prat"), 1, r"unknown key 'hole_in_prat' \(did you mean 'hole_in_part'\?\)"),
    (GOOD.replace("hole_in_part: [0.1075, 0.0, 1.32]\n", ""), 1, r"missing key 'hole_in_part'"),
    (GOOD.replace("[0.0, 0.0, 0.25]", "[0.0, 0.25]"), 2, r"tooltip_nominal has the wrong shape; expected a list of 3 numbers"),
    (GOOD.replace("rpy: [-0.0128, -1.0544, -1.5579]", "quaternion_xyzw: [0, 0, 0, 2]"), 5,
     r"camera_nominal.quaternion_xyzw: expected a unit quaternion.*got \|q\| = 2"),
    (GOOD + "  quaternion_xyzw: [0, 0, 0, 1]\n", 3, r"exactly one orientation.*found both"),
    (GOOD + "prior_std: {translation_m: -1}\n", 6, r"prior_std.translation_m should be a positive number"),
    (GOOD + "localization_noise: {translation_m: [1, 2], rotation_rad: 0.1}\n", 6,
     r"localization_noise.translation_m has the wrong shape"),
    (GOOD + "offset_resolution_m: -0.001\n", 6,
     r"offset_resolution_m should be a number >= 0; expected a number >= 0, found -0.001"),
    (GOOD + "offset_resolution_m: .nan\n", 6, r"offset_resolution_m should be a number >= 0"),
    (GOOD + "offset_resolution_m: 0\nlocalization_noise: {translation_m: [0.003, 0, 0.001], rotation_rad: 0.01}\n",
     7, r"localization_noise.translation_m is 0 on an axis while offset_resolution_m is 0"),
    (GOOD + "camera_nominal: [\n", 7, r"YAML syntax error"),
    ("", None, r"the setup file is empty"),
    ("robot_model: {}\n", 1, r"robot_model lacks urdf, end_effector_frame, camera_frame, camera_joint; "
                             r"expected robot_model with .*found an empty mapping"),
    (GOOD + "robot_model:\n  urdf: cell.urdf\n  camera_frame: c\n", 6,
     r"robot_model lacks end_effector_frame, camera_joint;.*found keys \['urdf', 'camera_frame'\]"),
    ("robot_model: cell.urdf\n", 1, r"robot_model should be a mapping"),
])
def test_errors_name_the_line_and_what_was_expected(tmp_path, text, line, message):
    with pytest.raises(SetupError, match=message) as info:
        read_setup(write(tmp_path, text))
    assert info.value.line == line and info.value.path == str(tmp_path / "setup.yaml")


def test_a_zero_step_means_exact_offsets(tmp_path):
    """offset_resolution_m: 0 (offsets set by the robot, known exactly) is read as 0 and round-trips."""
    setup = read_setup(write(tmp_path, GOOD + "offset_resolution_m: 0\n"))
    assert setup.offset_resolution_m == 0.0
    path = tmp_path / "written.yaml"
    write_setup(path, setup)
    assert read_setup(path).offset_resolution_m == 0.0


def test_writer_round_trips(tmp_path):
    setup = cell_setup()
    path = tmp_path / "written.yaml"
    write_setup(path, setup, header="test")
    back = read_setup(path)
    np.testing.assert_allclose(back.eMc_nominal, setup.eMc_nominal, atol=1e-15)
    np.testing.assert_allclose(back.localization_noise.translation_m, setup.localization_noise.translation_m)
    assert back.localization_noise.rotation_rad == setup.localization_noise.rotation_rad
    np.testing.assert_allclose(back.hole_in_part, setup.hole_in_part)
