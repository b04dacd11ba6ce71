"""The URDF text of a :class:`camtip.arm.SerialArm`: its chain as pinocchio reads it.

A zero offset has no URDF element: it is written into the joint origin,
``parentMjoint @ Rot(axis, zero)`` (the joint rotation commutes with a rotation about its
own axis), so the text's forward kinematics at the controller's joint values is the arm's.
Numbers are written as exact doubles (:func:`camtip.robot.urdf_text.format_number`).
"""

from __future__ import annotations

from .. import se3
from ..arm import SerialArm
from .urdf_text import format_number, origin_attributes

_LIMIT = '<limit lower="-6.283185307179586" upper="6.283185307179586" effort="1" velocity="1"/>'


def _link_name(arm: SerialArm, k: int) -> str:
    """The child link of joint ``k`` (``shoulder_pan_joint`` -> ``shoulder_pan_link``)."""
    name = arm.joints[k].name
    return (name[: -len("_joint")] if name.endswith("_joint") else name) + "_link"


def urdf_text(arm: SerialArm, robot_name: str = "arm") -> str:
    """A URDF of the arm: ``base_frame`` -> the revolute joints -> a fixed joint to ``end_effector_frame``."""
    links = [arm.base_frame] + [_link_name(arm, k) for k in range(arm.dof)] + [arm.end_effector_frame]
    out = ['<?xml version="1.0"?>', f'<robot name="{robot_name}">']
    out += [f'  <link name="{link}"/>' for link in links]
    for k, joint in enumerate(arm.joints):
        origin = joint.parentMjoint @ se3.make_pose(se3.exp_so3(joint.axis * arm.zero_offsets[k]), [0.0, 0.0, 0.0])
        xyz, rpy = origin_attributes(origin)
        axis = " ".join(format_number(v) for v in joint.axis)
        out += [f'  <joint name="{joint.name}" type="revolute">', f'    <parent link="{links[k]}"/>',
                f'    <child link="{links[k + 1]}"/>', f'    <origin xyz="{xyz}" rpy="{rpy}"/>',
                f'    <axis xyz="{axis}"/>', f"    {_LIMIT}", "  </joint>"]
    xyz, rpy = origin_attributes(arm.lastMe)
    out += [f'  <joint name="{arm.end_effector_frame}_joint" type="fixed">', f'    <parent link="{links[-2]}"/>',
            f'    <child link="{links[-1]}"/>', f'    <origin xyz="{xyz}" rpy="{rpy}"/>', "  </joint>",
            "</robot>", ""]
    return "\n".join(out)
