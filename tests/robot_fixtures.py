"""URDF/SRDF text of a small cell like the public UR10e pointing demo's cell, for the robot-model tests.

Tree: world -> base_link -> shoulder ... wrist_3_link (revolute, UR10e constants) ->
ur10e_d435_mount_link (rotated pi about z) -> ref_camera_joint -> ref_camera_link ->
camera_link -> camera_color_optical_frame (D435 optical offset), and mount ->
ur10e_tool_link -> ur10e_tooltip_joint -> ur10e_tooltip_link (0.25 m along z).
"""

from __future__ import annotations

import math
from pathlib import Path

# The demo's published camera joint origin and the D435 colour optical frame.
CAMERA_XYZ = (0.0023, 0.1175, -0.0101)
CAMERA_RPY = (-0.0128, -1.0544, -1.5579)
OPTICAL_XYZ = (0.011, 0.033, 0.013)
OPTICAL_RPY = (-math.pi / 2, 0.0, -math.pi / 2)  # quaternion (x,y,z,w) = (-0.5, 0.5, -0.5, 0.5)
TOOLTIP_Z = 0.25

_UR10E = [  # (joint, parent, child, xyz, rpy): the public UR10e kinematic constants, zero pose
    ("shoulder_pan_joint", "base_link", "shoulder_link", "0 0 0.1807", "0 0 0"),
    ("shoulder_lift_joint", "shoulder_link", "upper_arm_link", "0 0 0", "1.570796327 0 0"),
    ("elbow_joint", "upper_arm_link", "forearm_link", "-0.6127 0 0", "0 0 0"),
    ("wrist_1_joint", "forearm_link", "wrist_1_link", "-0.57155 0 0.17415", "0 0 0"),
    ("wrist_2_joint", "wrist_1_link", "wrist_2_link", "0 -0.11985 0", "1.570796327 0 0"),
    ("wrist_3_joint", "wrist_2_link", "wrist_3_link", "0 0.11655 0", "1.570796326589793 3.141592653589793 3.141592653589793"),
]


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def cell_urdf(*, camera_origin: str | None = None, tooltip_origin: str | None = None,
              camera_joint_type: str = "fixed", extra: str = "") -> str:
    """The cell's URDF text; ``camera_origin``/``tooltip_origin`` replace those joints' origin lines
    ('' drops the element)."""
    if camera_origin is None:
        camera_origin = f'<origin xyz="{_fmt(CAMERA_XYZ)}" rpy="{_fmt(CAMERA_RPY)}"/>'
    if tooltip_origin is None:
        tooltip_origin = f'<origin xyz="0 0 {TOOLTIP_Z}" rpy="0 0 0"/>'
    links = ["world", "base_link"] + [j[2] for j in _UR10E] + [
        "ur10e_d435_mount_link", "ref_camera_link", "camera_link", "camera_color_optical_frame",
        "ur10e_tool_link", "ur10e_tooltip_link"]
    out = ['<?xml version="1.0"?>', "<!-- a cell like the UR10e pointing cell -->", '<robot name="cell">']
    for link in links:
        if link.endswith("_link") and link.startswith(("shoulder", "upper", "fore", "wrist")):
            out += [f'  <link name="{link}">',
                    '    <inertial><mass value="2.0"/><origin xyz="0 0 0"/>'
                    '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>',
                    "  </link>"]
        else:
            out.append(f'  <link name="{link}"/>')
    out += ['  <joint name="world_joint" type="fixed">', '    <parent link="world"/>',
            '    <child link="base_link"/>', '    <origin xyz="0.5 -0.2 0.8" rpy="0 0 0.3"/>', "  </joint>"]
    for name, parent, child, xyz, rpy in _UR10E:
        out += [f'  <joint name="{name}" type="revolute">', f'    <parent link="{parent}"/>',
                f'    <child link="{child}"/>', f'    <origin xyz="{xyz}" rpy="{rpy}"/>',
                '    <axis xyz="0 0 1"/>', '    <limit lower="-6.28" upper="6.28" effort="100" velocity="3"/>',
                "  </joint>"]
    fixed = [
        ("wrist_3_mount_joint", "wrist_3_link", "ur10e_d435_mount_link", f'<origin xyz="0 0 0" rpy="0 0 {math.pi!r}"/>',
         "fixed"),
        ("ref_camera_joint", "ur10e_d435_mount_link", "ref_camera_link", camera_origin, camera_joint_type),
        ("camera_joint", "ref_camera_link", "camera_link", '<origin xyz="0 0 0" rpy="0 0 0"/>', "fixed"),
        ("camera_color_optical_joint", "camera_link", "camera_color_optical_frame",
         f'<origin xyz="{_fmt(OPTICAL_XYZ)}" rpy="{_fmt(OPTICAL_RPY)}"/>', "fixed"),
        ("ur10e_tool_joint", "ur10e_d435_mount_link", "ur10e_tool_link", '<origin xyz="0 0 0" rpy="0 0 0"/>', "fixed"),
        ("ur10e_tooltip_joint", "ur10e_tool_link", "ur10e_tooltip_link", tooltip_origin, "fixed"),
    ]
    for name, parent, child, origin, kind in fixed:
        out += [f'  <joint name="{name}" type="{kind}">', f'    <parent link="{parent}"/>',
                f'    <child link="{child}"/>']
        if origin:
            out.append(f"    {origin}")
        if kind != "fixed":
            out += ['    <axis xyz="0 0 1"/>', '    <limit lower="-1" upper="1" effort="1" velocity="1"/>']
        out.append("  </joint>")
    out += [extra, "</robot>", ""] if extra else ["</robot>", ""]
    return "\n".join(out)


PLATE_Z = 1.30
HANDLE_XYZ = (0.1075, 0.0, 0.02)  # with PLATE_Z: the demo's published hole (0.1075, 0, 1.32)


def part_urdf() -> str:
    """The part: part/base_link -> part/plate_link, 1.30 m up (and turned, which must not matter)."""
    return "\n".join([
        '<?xml version="1.0"?>', '<robot name="part">', '  <link name="part/base_link"/>',
        '  <link name="part/plate_link"/>', '  <joint name="part/plate_joint" type="fixed">',
        '    <parent link="part/base_link"/>', '    <child link="part/plate_link"/>',
        f'    <origin xyz="0 0 {PLATE_Z}" rpy="0 0 0"/>', "  </joint>", "</robot>", ""])


def part_srdf() -> str:
    """An HPP-style SRDF with two handles; the hole is ``part/hole``."""
    return "\n".join([
        '<?xml version="1.0"?>', '<robot name="part">',
        '  <handle name="part/grasp" clearance="0.05">', '    <position xyz="0 0 0.5"/>',
        '    <link name="part/base_link"/>', "  </handle>",
        '  <handle name="part/hole" clearance="0.005">', f'    <position xyz="{_fmt(HANDLE_XYZ)}" rpy="0 1.2 0"/>',
        '    <link name="part/plate_link"/>', "  </handle>", "</robot>", ""])


def tf_line_and_camera_yaml(tf_path, yaml_path):
    """What ``--write-tf-command`` and ``--write-camera-yaml`` wrote: the tf line's words, its flags
    (``--x`` ... ``--child-frame-id``), the joint origin (4, 4) it carries and the one the YAML carries."""
    import shlex

    import numpy as np
    import yaml

    from camtip import se3

    words = shlex.split(tf_path.read_text())
    flags = dict(zip(words[4::2], words[5::2]))
    origin = se3.pose_from_translation_quaternion(np.array([float(flags[f"--{k}"]) for k in "xyz"]),
                                                  np.array([float(flags[f"--q{k}"]) for k in "xyzw"]))
    values = yaml.safe_load(yaml_path.read_text())["camera"]
    from_yaml = se3.make_pose(se3.rpy_to_matrix(np.array([values[k] for k in ("roll", "pitch", "yaw")])),
                              np.array([values[k] for k in "xyz"]))
    return words, flags, origin, from_yaml


MODEL_KEYS = {
    "urdf": "cell.urdf", "end_effector_frame": "ur10e_d435_mount_link", "camera_frame": "ref_camera_link",
    "tooltip_frame": "ur10e_tooltip_link", "camera_joint": "ref_camera_joint", "tooltip_joint": "ur10e_tooltip_joint",
}
NOISE = "localization_noise: {translation_m: [0.003, 0.001, 0.001], rotation_rad: 0.0035}\n"


def write_cell(folder: Path, *, text: str | None = None, extra: str = "", hole: bool = True, **keys) -> Path:
    """cell.urdf (``text``) and setup.yaml in ``folder``; ``keys`` override robot_model keys."""
    (folder / "cell.urdf").write_text(cell_urdf() if text is None else text)
    model = {**MODEL_KEYS, **keys}
    text = ("hole_in_part: [0.1075, 0.0, 1.32]\n" if hole else "") + extra + NOISE + "robot_model:\n"
    text += "".join(f"  {k}: {v}\n" for k, v in model.items() if v is not None)
    (folder / "setup.yaml").write_text(text)
    return folder / "setup.yaml"
