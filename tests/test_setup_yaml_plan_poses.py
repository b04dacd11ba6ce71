"""The setup's plan_poses section (camtip.io.setup_yaml): values, defaults, and errors naming file, line and key."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import se3
from camtip.errors import SetupError
from camtip.io.setup_yaml import DEFAULT_MAX_TILT_DEG, read_setup

pytestmark = pytest.mark.unit

MODEL = """\
robot_model:
  urdf: cell.urdf
  end_effector_frame: tool
  camera_frame: camera
  camera_joint: camera_joint
"""

PLAN = """\
plan_poses:
  part_in_base:
    translation_m: [0.7, 0.1, -0.4]
    quaternion_xyzw: [0.0, 0.0, 0.149438, 0.988771]
  approach_in_part: [0, 0, -2]
  max_tilt_deg: 20
  start_configuration: [3.1, -1.5, 1.5, -1.5, -1.5, 0]
"""


def write(tmp_path, text):
    path = tmp_path / "setup.yaml"
    path.write_text(text)
    return path


def test_values_and_defaults(tmp_path):
    plan = read_setup(write(tmp_path, MODEL + PLAN)).plan_poses
    assert np.allclose(plan.bMo[:3, 3], [0.7, 0.1, -0.4])
    assert np.allclose(plan.bMo[:3, :3], se3.exp_so3(np.array([0.0, 0.0, 2 * np.arcsin(0.149438)])), atol=1e-6)
    assert np.allclose(plan.approach_in_part, [0, 0, -1])  # normalised
    assert plan.max_tilt_rad == pytest.approx(np.deg2rad(20))
    assert np.allclose(plan.start_configuration, [3.1, -1.5, 1.5, -1.5, -1.5, 0])
    assert plan.line == 6
    minimal = MODEL + "plan_poses:\n  part_in_base: {translation_m: [1, 0, 0], rpy: [0, 0, 0.3]}\n"
    plan = read_setup(write(tmp_path, minimal)).plan_poses
    assert np.allclose(plan.approach_in_part, [0, 0, -1]) and plan.start_configuration is None
    assert plan.max_tilt_rad == pytest.approx(np.deg2rad(DEFAULT_MAX_TILT_DEG))
    assert np.allclose(plan.bMo[:3, :3], se3.rpy_to_matrix([0, 0, 0.3]))
    assert read_setup(write(tmp_path, MODEL)).plan_poses is None


@pytest.mark.parametrize("old, new, message, line", [
    ("  max_tilt_deg: 20", "  max_tilt_deg: 90", "max_tilt_deg is 90 or more", 11),
    ("  max_tilt_deg: 20", "  max_tilt_deg: -5", "max_tilt_deg should be a positive number", 11),
    ("  approach_in_part: [0, 0, -2]", "  approach_in_part: [0, 0, 0]", "approach_in_part has no direction", 10),
    ("  approach_in_part: [0, 0, -2]", "  approach_in_part: [0, 0]", "approach_in_part has the wrong shape", 10),
    ("    quaternion_xyzw: [0.0, 0.0, 0.149438, 0.988771]", "    quaternion_xyzw: [0, 0, 0, 2]",
     "plan_poses.part_in_base.quaternion_xyzw", 9),
    ("    quaternion_xyzw: [0.0, 0.0, 0.149438, 0.988771]", "", "needs exactly one orientation", 7),
    ("    translation_m: [0.7, 0.1, -0.4]", "    translation: [0.7, 0.1, -0.4]",
     "unknown key 'plan_poses.part_in_base.translation'", 8),
    ("  max_tilt_deg: 20", "  max_tilt: 20", "unknown key 'plan_poses.max_tilt'", 11),
    ("  start_configuration: [3.1, -1.5, 1.5, -1.5, -1.5, 0]", "  start_configuration: 3",
     "start_configuration has the wrong shape", 12),
])
def test_errors_name_file_line_and_key(tmp_path, old, new, message, line):
    text = (MODEL + PLAN).replace(old, new)
    assert text != MODEL + PLAN
    path = write(tmp_path, text)
    with pytest.raises(SetupError, match=message) as info:
        read_setup(path)
    assert info.value.path == str(path) and info.value.line == line
    assert info.value.expected


def test_plan_poses_needs_a_robot_model(tmp_path):
    text = "hole_in_part: [0, 0, 1]\ntooltip_nominal: [0, 0, 0.25]\ncamera_nominal: {translation: [0, 0, 0], " \
           "rpy: [0, 0, 0]}\n" + PLAN
    with pytest.raises(SetupError, match="plan_poses needs a robot_model") as info:
        read_setup(write(tmp_path, text))
    assert info.value.line == 4 and info.value.found == "no robot_model"
    with pytest.raises(SetupError, match="missing key 'plan_poses.part_in_base'"):
        read_setup(write(tmp_path, MODEL + "plan_poses:\n  max_tilt_deg: 20\n"))
