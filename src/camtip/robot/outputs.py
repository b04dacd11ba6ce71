"""The calibration written back into the robot model: joint origins, URDF, YAML, xacro, tf.

The calibrated frame ``k`` (the camera frame, or the tooltip) may sit below the joint that
can be edited (parent ``a``, child ``r``), with fixed model transforms around it. The
joint's new origin is (docs/solve.md)::

    aMr_new = inverse(eMa) @ eMk_calibrated @ inverse(rMk)

every other transform taken from the model, so that ``k`` lands where the calibration says
and nothing else moves. For the tooltip only a position is calibrated: the joint keeps its
rotation ``aRr`` and its translation becomes ``inverse(eMa) @ e_t - aRr @ r_t``.

``camtip handeye`` (:class:`HandEyeOutputs`, :func:`handeye_outputs`): the same formula with the
frame the camera is calibrated in. Eye-in-hand, the camera joint hangs from the end effector and
the board fixed to the base link (``bMo``) is a snippet. Eye-to-hand, the camera is fixed in the
cell, its joint hangs from the base or world link ``a``, and the calibration is ``bMc`` in the base
link ``b``: ``aMr_new = inverse(bMa) @ bMc @ inverse(rMc)``; the board on the flange (``eMo``) is a snippet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import se3
from ..errors import CamtipError
from .model import RobotModel, link_placements
from .urdf_text import edit_joint_origins, format_number

VERIFY_TOLERANCE_M = 1e-9
"""A written URDF must place the calibrated frames this close (m, and rad for rotations)."""

FRAME_MIXUP_ROTATION_RAD = np.deg2rad(45.0)
"""``camtip handeye``: a camera frame turned this far from the model's is likely another frame (the board poses
of images are in the optical frame; a camera link differs from it by 90 deg or more), not a mounting error."""


@dataclass
class CameraJointOutputs:
    """The calibrated origin of the model's camera joint, and the snippets that carry it.

    Attributes
    ----------
    model : RobotModel
    camera_origin : ndarray, shape (4, 4)
        New origin ``aMr`` of the camera joint (child link in parent link, m).
    """

    model: RobotModel
    camera_origin: np.ndarray

    @property
    def camera_joint(self):
        """The camera joint of the URDF (name, parent, child, line)."""
        return self.model.document.joints[self.model.spec.camera_joint]

    def joint_origins(self) -> dict[str, np.ndarray]:
        """Joint name -> new origin, for the joints the calibration edits."""
        return {self.model.spec.camera_joint: self.camera_origin}

    def urdf_bytes(self) -> bytes:
        """The input URDF with only the calibrated joints' origins changed."""
        return edit_joint_origins(self.model.document, self.joint_origins())

    def camera_yaml(self) -> str:
        """``camera: {x, y, z, roll, pitch, yaw}`` of the camera joint origin (the cell's xacro input)."""
        joint = self.camera_joint
        xyz = self.camera_origin[:3, 3]
        rpy = se3.matrix_to_rpy(self.camera_origin[:3, :3])
        values = dict(zip(("x", "y", "z", "roll", "pitch", "yaw"), [*xyz, *rpy]))
        header = (f"# camtip: origin of joint {joint.name} ({joint.child} in {joint.parent}); m, rad, "
                  "URDF rpy R = Rz(yaw) Ry(pitch) Rx(roll)\n")
        return header + "camera:\n" + "".join(f"  {k}: {format_number(v)}\n" for k, v in values.items())

    def tf_command(self, digits: int | None = None) -> str:
        """A ROS 2 ``static_transform_publisher`` line publishing the camera joint's origin (parent to child).

        The flag syntax of ROS 2 Humble and later (``--x --y --z --qx --qy --qz --qw --frame-id
        --child-frame-id``; the positional form is deprecated there).
        """
        joint = self.camera_joint
        text = (lambda v: f"{v:.{digits}f}") if digits is not None else format_number
        q = se3.matrix_to_quaternion(self.camera_origin[:3, :3])
        values = [*self.camera_origin[:3, 3], *q]
        names = ("x", "y", "z", "qx", "qy", "qz", "qw")
        return ("ros2 run tf2_ros static_transform_publisher "
                + " ".join(f"--{n} {text(v)}" for n, v in zip(names, values))
                + f" --frame-id {joint.parent} --child-frame-id {joint.child}")

    def _joint_dicts(self) -> dict:
        joints = {}
        for name, origin in self.joint_origins().items():
            joint = self.model.document.joints[name]
            joints[name] = {"parent": joint.parent, "child": joint.child, "translation": origin[:3, 3].tolist(),
                            "quaternion_xyzw": se3.matrix_to_quaternion(origin[:3, :3]).tolist(),
                            "rpy": se3.matrix_to_rpy(origin[:3, :3]).tolist()}
        return joints

    def _origin_text(self) -> str:
        from .urdf_text import origin_attributes

        xyz, rpy = origin_attributes(self.camera_origin)
        return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


@dataclass
class RobotOutputs(CameraJointOutputs):
    """What the calibration changes in the robot model (the camera on the end effector).

    Attributes
    ----------
    model : RobotModel
    camera_origin : ndarray, shape (4, 4)
        New origin ``aMr`` of the camera joint (child link in parent link, m).
    tooltip_origin : ndarray, shape (4, 4), or None
        New origin of the tooltip joint; None when the setup names no tooltip joint.
    eMc, tooltip : ndarray
        The calibrated camera pose (4, 4) and tooltip (3,), end-effector frame, m.
    tip_offsets : dict of str to float
        xacro arguments ``tip_offset_x/y/z``: calibrated minus the model's nominal tooltip
        (end-effector frame, m).
    """

    tooltip_origin: np.ndarray | None
    eMc: np.ndarray
    tooltip: np.ndarray
    tip_offsets: dict[str, float]

    def joint_origins(self) -> dict[str, np.ndarray]:
        """Joint name -> new origin, for the joints the calibration edits."""
        origins = {self.model.spec.camera_joint: self.camera_origin}
        if self.tooltip_origin is not None:
            origins[self.model.spec.tooltip_joint] = self.tooltip_origin
        return origins

    def urdf_bytes(self) -> bytes:
        """The input URDF with only the two joints' origins changed."""
        tooltip = () if self.tooltip_origin is None else (self.model.spec.tooltip_joint,)
        return edit_joint_origins(self.model.document, self.joint_origins(), translation_only=tooltip)

    def placement_error(self, placements: dict[str, np.ndarray]) -> float:
        """The largest gap (m, rad) of the camera frame and the tooltip of ``placements`` from the calibration."""
        spec = self.model.spec
        e = se3.inverse(placements[spec.end_effector_frame])
        errors = [np.abs(se3.inverse(self.eMc) @ e @ placements[spec.camera_frame] - np.eye(4)).max()]
        if spec.tooltip_joint is not None:
            errors.append(np.abs(se3.transform_points(e, placements[spec.tooltip_frame][:3, 3]) - self.tooltip).max())
        return float(max(errors))

    def to_dict(self) -> dict:
        """Keys of the result JSON: ``camera_joint_origin``, ``xacro_args`` and ``robot_model``."""
        spec = self.model.spec
        return {
            "camera_joint_origin": self._origin_text(),
            "xacro_args": dict(self.tip_offsets),
            "robot_model": {
                "description": "new origins (child link in parent link) of the joints that take the calibration",
                "urdf": str(spec.urdf), "end_effector_frame": spec.end_effector_frame,
                "camera_frame": spec.camera_frame, "tooltip_frame": spec.tooltip_frame,
                "joints": self._joint_dicts(), "static_transform_publisher": self.tf_command(),
            },
        }

    def xacro_args(self, digits: int | None = None) -> str:
        """``tip_offset_x:=.. tip_offset_y:=.. tip_offset_z:=..`` (m)."""
        text = (lambda v: f"{v:.{digits}f}") if digits is not None else format_number
        return " ".join(f"{k}:={text(v)}" for k, v in self.tip_offsets.items())


@dataclass
class HandEyeOutputs(CameraJointOutputs):
    """``camtip handeye``: the camera joint under the frame the camera is calibrated in, and the board as a snippet.

    Eye-in-hand: the camera joint hangs from the end effector (``aMc`` is ``eMc``) and the board is fixed
    to the base link (``board_pose`` is ``bMo``). Eye-to-hand: the camera joint hangs from the base or
    world link (``aMc`` is ``bMc``, in the base link) and the board is on the end effector (``eMo``).

    Attributes
    ----------
    model : RobotModel
    camera_origin : ndarray, shape (4, 4)
        New origin ``aMr`` of the camera joint (child link in parent link, m).
    reference : str
        The link ``aMc`` is in: the end effector, or the base link (:attr:`RobotModel.base_frame`).
    aMc : ndarray, shape (4, 4)
        The calibrated camera frame in ``reference``, m.
    board_parent : str
        The link the board is fixed to: the base link (eye-in-hand) or the end effector (eye-to-hand).
    board_pose : ndarray, shape (4, 4)
        The calibrated board in ``board_parent``, m.
    """

    reference: str
    aMc: np.ndarray
    board_parent: str
    board_pose: np.ndarray

    @property
    def eye_to_hand(self) -> bool:
        """True when the camera is fixed in the cell (its reference is not the end effector)."""
        return self.reference != self.model.spec.end_effector_frame

    def rotation_from_model(self) -> float:
        """The angle (rad) between the calibrated camera frame and the model's (both in ``reference``)."""
        aMc_model = self.model.pose(self.reference, self.model.spec.camera_frame)
        return float(se3.rotation_angle(aMc_model[:3, :3].T @ self.aMc[:3, :3]))

    def placement_error(self, placements: dict[str, np.ndarray]) -> float:
        """The gap (m, rad) of the camera frame of ``placements`` (in ``reference``) from the calibration."""
        a = se3.inverse(placements[self.reference])
        return float(np.abs(se3.inverse(self.aMc) @ a @ placements[self.model.spec.camera_frame] - np.eye(4)).max())

    def board_snippet(self, name: str = "calibration_board") -> str:
        """A URDF fixed joint (and its link) putting the board in ``board_parent`` (m, URDF rpy)."""
        from .urdf_text import origin_attributes

        xyz, rpy = origin_attributes(self.board_pose)
        where = "on the end effector (eMo)" if self.eye_to_hand else "fixed to the robot base (bMo)"
        return (f"<!-- camtip: the calibration board {where}; m, rad -->\n"
                f'<link name="{name}_link"/>\n<joint name="{name}_joint" type="fixed">\n'
                f'  <parent link="{self.board_parent}"/>\n  <child link="{name}_link"/>\n'
                f'  <origin xyz="{xyz}" rpy="{rpy}"/>\n</joint>\n')

    def to_dict(self) -> dict:
        """Keys of the result JSON: ``camera_joint_origin``, ``board_joint`` and ``robot_model``."""
        spec = self.model.spec
        parent = "base or world link (eye-to-hand)" if self.eye_to_hand else "end effector (eye-in-hand)"
        return {
            "camera_joint_origin": self._origin_text(),
            "board_joint": self.board_snippet(),
            "robot_model": {
                "description": f"new origin (child link in parent link) of the camera joint, whose parent is the "
                               f"{parent}",
                "urdf": str(spec.urdf), "base_frame": self.model.base_frame, "camera_frame": spec.camera_frame,
                "end_effector_frame": spec.end_effector_frame, "joints": self._joint_dicts(),
                "static_transform_publisher": self.tf_command(),
            },
        }


def calibrated_joint_origin(model: RobotModel, joint_name: str, eMk: np.ndarray, frame: str,
                            reference: str | None = None) -> np.ndarray:
    """``aMr_new = inverse(eMa) @ eMk @ inverse(rMk)`` for the joint ``a -> r`` above frame ``k``.

    ``eMk`` is the calibrated frame in ``reference`` (default the end effector; eye-to-hand: the base link).
    """
    joint = model.document.joints[joint_name]
    eMa = model.pose(reference or model.spec.end_effector_frame, joint.parent)
    rMk = model.pose(joint.child, frame)
    return se3.inverse(eMa) @ eMk @ se3.inverse(rMk)


def calibrated_tooltip_origin(model: RobotModel, tooltip_e: np.ndarray) -> np.ndarray:
    """The tooltip joint's origin, its rotation kept, so that the tooltip frame sits at ``tooltip_e``."""
    joint = model.document.joints[model.spec.tooltip_joint]
    eMa = model.pose(model.spec.end_effector_frame, joint.parent)
    r_t = model.pose(joint.child, model.spec.tooltip_frame)[:3, 3]
    aRr = joint.origin[:3, :3]  # the rotation as written, so that its rpy text can stay
    return se3.make_pose(aRr, se3.transform_points(se3.inverse(eMa), tooltip_e) - aRr @ r_t)


def robot_outputs(model: RobotModel, eMc: np.ndarray, tooltip_e: np.ndarray, tooltip_nominal=None) -> RobotOutputs:
    """The joint origins and snippets that put a calibration into ``model``.

    Parameters
    ----------
    model : RobotModel
    eMc : ndarray, shape (4, 4)
        Calibrated pose of the camera frame in the end-effector frame.
    tooltip_e : ndarray, shape (3,)
        Calibrated tooltip, end-effector frame, m.
    tooltip_nominal : ndarray, shape (3,), optional
        Reference of ``tip_offset_*`` when the model has no tooltip frame.
    """
    spec = model.spec
    camera = calibrated_joint_origin(model, spec.camera_joint, eMc, spec.camera_frame)
    tooltip = calibrated_tooltip_origin(model, tooltip_e) if spec.tooltip_joint is not None else None
    reference = model.tooltip_nominal if model.tooltip_nominal is not None else tooltip_nominal
    offsets = np.asarray(tooltip_e) - (np.zeros(3) if reference is None else reference)
    return RobotOutputs(model, camera, tooltip, np.asarray(eMc), np.asarray(tooltip_e),
                        {f"tip_offset_{axis}": float(v) for axis, v in zip("xyz", offsets)})


def handeye_outputs(model: RobotModel, aMc: np.ndarray, board_pose: np.ndarray, eye_to_hand: bool) -> HandEyeOutputs:
    """``camtip handeye``: the camera joint's origin that puts the camera frame at ``aMc`` (4x4, m), and the board.

    Eye-in-hand: ``aMc`` is ``eMc`` in the end effector and ``board_pose`` is ``bMo`` in the base link;
    eye-to-hand: ``aMc`` is ``bMc`` in the base link and ``board_pose`` is ``eMo`` on the end effector.
    The joint's new origin is ``inverse(eMa) @ aMc @ inverse(rMc)`` with ``e`` that reference frame.
    """
    end_effector, base = model.spec.end_effector_frame, model.base_frame
    reference, board_parent = (base, end_effector) if eye_to_hand else (end_effector, base)
    origin = calibrated_joint_origin(model, model.spec.camera_joint, aMc, model.spec.camera_frame, reference)
    return HandEyeOutputs(model, origin, reference, np.asarray(aMc), board_parent, np.asarray(board_pose))


def verify_urdf(outputs: CameraJointOutputs, data: bytes) -> None:
    """Reload ``data`` with pinocchio: the calibrated frames must land where the result says.

    Raises
    ------
    CamtipError
        (exit status 1: a bug, not bad input) when the camera frame or the tooltip is more
        than :data:`VERIFY_TOLERANCE_M` away from the calibration.
    """
    error = outputs.placement_error(link_placements(outputs.model.document, data))
    if error > VERIFY_TOLERANCE_M:
        raise CamtipError(f"internal error: the written URDF places the calibrated frames {error:.3g} "
                          "away from the result; nothing was written")
