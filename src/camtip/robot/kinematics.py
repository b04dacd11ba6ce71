"""Robot poses from joint positions: pinocchio forward kinematics of the setup's URDF.

The widget's lines may carry ``joints,<q1>,...,<qn>,`` instead of ``oMe``; the fused
estimate needs the end-effector pose in the robot base, ``bMe_i``. Here ``b`` is the root
of the URDF (pinocchio's universe frame) and ``e`` the setup's
``robot_model.end_effector_frame``. The joint values are the model's velocity-space
coordinates in joint order (one per revolute or prismatic joint, rad or m; a continuous
joint takes its angle), mapped onto a configuration by ``pin.integrate`` from the
neutral one.

Only this module imports pinocchio, inside its functions.
"""

from __future__ import annotations

import difflib
from pathlib import Path

import numpy as np

from .._extras import require
from ..errors import InputError, MeasurementError, RobotModelError, SetupError
from ..model import Measurements, Setup


def urdf_path_of(setup: Setup) -> tuple[Path, str]:
    """The URDF path (resolved against the setup file) and the end-effector frame name."""
    model = setup.robot_model or {}
    urdf, frame = model.get("urdf"), model.get("end_effector_frame")
    if not isinstance(urdf, str) or not isinstance(frame, str):
        raise SetupError("the measurements carry joint values: the setup needs a robot model",
                         path=setup.path, expected="robot_model: {urdf: FILE, end_effector_frame: NAME}",
                         found="robot_model " + ("missing" if setup.robot_model is None else "incomplete"))
    base = Path(setup.path).parent if setup.path else Path(".")
    return base / urdf, frame


def load_model(urdf_path: str | Path, end_effector_frame: str):
    """The pinocchio model of a URDF that has ``end_effector_frame``.

    Raises
    ------
    RobotModelError
        When the URDF cannot be read or has no such frame (the closest name suggested).
    """
    pin = require("pinocchio", "robot")

    urdf_path = Path(urdf_path)
    if not urdf_path.is_file():
        raise RobotModelError("no such URDF file", path=str(urdf_path))
    try:
        model = pin.buildModelFromUrdf(str(urdf_path))
    except (RuntimeError, ValueError) as exc:
        raise RobotModelError(f"the URDF cannot be read ({str(exc).splitlines()[0][:120]})",
                              path=str(urdf_path)) from exc
    if not model.existFrame(end_effector_frame):
        close = difflib.get_close_matches(end_effector_frame, [frame.name for frame in model.frames], n=1)
        raise RobotModelError(f"no frame {end_effector_frame!r} in the URDF"
                              + (f" (did you mean {close[0]!r}?)" if close else ""), path=str(urdf_path),
                              expected="robot_model.end_effector_frame naming a link of the URDF",
                              found=end_effector_frame)
    return model


def configuration(model, joints: np.ndarray, neutral: np.ndarray | None = None) -> np.ndarray:
    """pinocchio's configuration (nq,) of joint values (nv,): ``pin.integrate`` from the neutral one.

    ``neutral`` is ``pin.neutral(model)``, passed by callers that evaluate many poses.
    """
    pin = require("pinocchio", "robot")

    neutral = pin.neutral(model) if neutral is None else neutral
    return pin.integrate(model, neutral, np.asarray(joints, dtype=float))


def frame_placement(model, data, frame_id: int, joints: np.ndarray, neutral: np.ndarray | None = None):
    """The forward kinematics of camtip: the pose ``bMe`` of frame ``frame_id`` at joint values (nv,).

    Fills ``data`` (every frame's placement, ``data.oMf``) and returns the frame's, a
    ``pinocchio.SE3`` (``.homogeneous`` is the 4x4 matrix, m) owned by ``data``.
    """
    pin = require("pinocchio", "robot")

    pin.framesForwardKinematics(model, data, configuration(model, joints, neutral))
    return data.oMf[frame_id]


def end_effector_poses(urdf_path: str | Path, end_effector_frame: str, joints: np.ndarray) -> np.ndarray:
    """``bMe`` (N, 4, 4) of joint positions (N, nv) by forward kinematics.

    Parameters
    ----------
    urdf_path : path
        The robot's URDF.
    end_effector_frame : str
        A frame (link or joint) of the URDF.
    joints : ndarray, shape (N, nv)
        Joint positions in the model's joint order (rad, m).

    Returns
    -------
    ndarray, shape (N, 4, 4)
        The frame's pose in the URDF root, m.

    Raises
    ------
    RobotModelError
        When the URDF cannot be read or has no such frame.
    ValueError
        When a row of ``joints`` does not have ``nv`` values.
    """
    pin = require("pinocchio", "robot")

    model = load_model(urdf_path, end_effector_frame)
    frame_id = model.getFrameId(end_effector_frame)
    joints = np.asarray(joints, dtype=float)
    if joints.ndim != 2 or joints.shape[1] != model.nv:
        raise ValueError(f"expected {model.nv} joint values per pose, got shape {joints.shape}")
    data = model.createData()
    neutral = pin.neutral(model)
    poses = np.empty((len(joints), 4, 4))
    for i, q in enumerate(joints):
        poses[i] = frame_placement(model, data, frame_id, q, neutral).homogeneous
    return poses


def with_robot_poses(measurements: Measurements, setup: Setup) -> Measurements:
    """The measurements with ``bMe`` computed from their ``joints`` (unchanged without joints).

    Raises
    ------
    SetupError
        When the setup has no ``robot_model`` with ``urdf`` and ``end_effector_frame``.
    RobotModelError
        When the URDF or the frame cannot be used.
    MeasurementError
        When the lines carry a different number of joint values than the model has,
        naming the first measurement's file and line.
    """
    if measurements.joints is None:
        return measurements
    urdf, frame = urdf_path_of(setup)
    joints = np.array(measurements.joints, dtype=float)
    try:
        bMe = end_effector_poses(urdf, frame, joints)
    except InputError:
        raise
    except ValueError as exc:
        path, line = measurements.sources[0] if measurements.sources else (None, None)
        raise MeasurementError("the number of joint values does not match the robot model", path=path,
                               line=line, expected=f"the joints of {urdf.name}",
                               found=f"{joints.shape[1]} values") from exc
    return Measurements(measurements.offsets, measurements.cMo, measurements.sources, measurements.warnings,
                        bMe=bMe, joints=measurements.joints)


class PinocchioChain:
    """A URDF's chain from its root to ``end_effector_frame`` through pinocchio: a
    :class:`camtip.estimation.forward_kinematics.ForwardKinematics` (joint values in the model's order)."""

    def __init__(self, urdf_path: str | Path, end_effector_frame: str):
        pin = require("pinocchio", "robot")

        self.model = load_model(urdf_path, end_effector_frame)
        self.data = self.model.createData()
        self.frame_id = self.model.getFrameId(end_effector_frame)
        self.neutral = pin.neutral(self.model)

    @property
    def dof(self) -> int:
        return int(self.model.nv)

    def forward(self, q: np.ndarray) -> np.ndarray:
        """``bMe`` in the URDF's root: (nv,) -> (4, 4), (N, nv) -> (N, 4, 4)."""
        rows = np.atleast_2d(np.asarray(q, dtype=float))
        poses = np.stack([frame_placement(self.model, self.data, self.frame_id, row, self.neutral).homogeneous
                          for row in rows])
        return poses[0] if np.ndim(q) == 1 else poses

    def joint_jacobian(self, q: np.ndarray) -> np.ndarray:
        """pinocchio's frame Jacobian in the LOCAL frame: rows ``[v, w]`` in ``e``, the right twist of ``bMe``."""
        pin = require("pinocchio", "robot")

        rows = np.atleast_2d(np.asarray(q, dtype=float))
        out = np.stack([pin.computeFrameJacobian(self.model, self.data, configuration(self.model, row, self.neutral),
                                                 self.frame_id, pin.ReferenceFrame.LOCAL) for row in rows])
        return out[0] if np.ndim(q) == 1 else out
