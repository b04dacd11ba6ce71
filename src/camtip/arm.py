"""A serial arm of revolute joints in numpy: forward kinematics, kinematic errors, a generator.

Pure math on numpy arrays (no file reading, no pinocchio). Frames: ``b`` the arm's base
(the URDF parent of the first joint), ``j`` the child frame of each joint, ``e`` the end
effector. The model is the URDF's:

    bMe(q) = prod_j  parentMjoint_j @ Rot(axis_j, q_j + zero_j)   @  lastMe

with ``parentMjoint_j`` the joint's ``<origin xyz rpy>`` (in the previous joint's child
frame), ``axis_j`` its ``<axis>`` (unit, in the joint frame), ``zero_j`` a zero offset (the
true joint angle is the controller's ``q_j`` plus ``zero_j``; 0 on a nominal arm) and
``lastMe`` the fixed end effector in the last joint's child frame.

Kinematic errors (what a real arm has and its nominal model has not, issue 27 item 6 and
issue 30): per joint a zero offset ``zero_j`` and a placement error, a right twist
``parentMjoint_true = parentMjoint @ exp(xi_j)``, ``xi_j = [v, w]`` in the joint frame
(:func:`draw_kinematic_errors`, :func:`perturbed`). The correction that a calibration fits
(6 per joint, :func:`corrected`, :func:`correction_jacobian`) is described in
``docs/kinematics.md`` and :mod:`camtip.estimation.kinematics`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from . import se3

DEFAULT_PLACEMENT_TRANSLATION_M = 0.0005
"""1-sigma per axis of a drawn joint placement error, m (issue 30's 0.5 mm per joint)."""
DEFAULT_PLACEMENT_ROTATION_RAD = 0.002
"""1-sigma per axis of a drawn joint placement rotation error, rad (issue 30's 2 mrad)."""
DEFAULT_ZERO_OFFSET_RAD = 0.002
"""1-sigma of a drawn joint zero offset, rad (the same 2 mrad)."""

PARAMETERS_PER_JOINT = 6
"""Of a correction: the zero offset, a translation (3) and two rotations perpendicular to the axis."""
PARAMETER_NAMES = ("zero", "tx", "ty", "tz", "ru", "rv")


@dataclass(frozen=True)
class RevoluteJoint:
    """One revolute joint.

    Attributes
    ----------
    name : str
    parentMjoint : ndarray, shape (4, 4)
        The joint frame in the previous joint's child frame (the URDF origin), m.
    axis : ndarray, shape (3,)
        Unit rotation axis in the joint frame.
    """

    name: str
    parentMjoint: np.ndarray
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    def __post_init__(self):
        axis = np.asarray(self.axis, dtype=float)
        norm = np.linalg.norm(axis)
        if not norm > 0:
            raise ValueError(f"joint {self.name}: expected a non-zero axis, got {axis.tolist()}")
        object.__setattr__(self, "axis", axis / norm)
        object.__setattr__(self, "parentMjoint", se3.check_pose(np.asarray(self.parentMjoint, dtype=float)))


@dataclass(frozen=True)
class SerialArm:
    """A chain of revolute joints from the base ``b`` to the end effector ``e``.

    Attributes
    ----------
    joints : tuple of RevoluteJoint
        From the base out.
    lastMe : ndarray, shape (4, 4)
        The end effector in the last joint's child frame.
    zero_offsets : ndarray, shape (n,)
        Added to the controller's joint values before the rotation, rad.
    base_frame, end_effector_frame : str
        Names, for messages and URDF text.
    """

    joints: tuple[RevoluteJoint, ...]
    lastMe: np.ndarray = field(default_factory=lambda: np.eye(4))
    zero_offsets: np.ndarray | None = None
    base_frame: str = "base_link"
    end_effector_frame: str = "tool0"

    def __post_init__(self):
        if not self.joints:
            raise ValueError("expected a chain of at least one joint")
        offsets = np.zeros(len(self.joints)) if self.zero_offsets is None else np.asarray(self.zero_offsets, float)
        if offsets.shape != (len(self.joints),):
            raise ValueError(f"expected {len(self.joints)} zero offsets, got shape {offsets.shape}")
        object.__setattr__(self, "zero_offsets", offsets)
        object.__setattr__(self, "joints", tuple(self.joints))

    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def joint_names(self) -> list[str]:
        return [joint.name for joint in self.joints]

    def forward(self, q: np.ndarray) -> np.ndarray:
        """``bMe`` at joint values ``q`` (rad): (n,) -> (4, 4), (N, n) -> (N, 4, 4)."""
        pose = self._joint_frames(self._configurations(q))[-1] @ self.lastMe
        return pose[0] if np.ndim(q) == 1 else pose

    def joint_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Right-twist Jacobians of ``bMe`` w.r.t. the joint values: (n,) -> (6, n), (N, n) -> (N, 6, n).

        ``bMe(q + dq) = bMe(q) @ exp(J dq)``, rows ``[v, w]`` in the end-effector frame: joint
        ``k``'s column is ``Ad(eMb @ F_k) [0, axis_k]``, ``F_k`` the chain up to its rotation
        (the zero-offset columns of :func:`correction_jacobian`, without the placement factors).
        """
        frames = self._joint_frames(self._configurations(q))
        eMb = se3.inverse(frames[-1] @ self.lastMe)
        out = np.stack([se3.adjoint(eMb @ frame) @ _rotation_twist(joint.axis)
                        for frame, joint in zip(frames, self.joints)], axis=-1)
        return out[0] if np.ndim(q) == 1 else out

    def _joint_frames(self, configurations: np.ndarray) -> list[np.ndarray]:
        """Each joint's child frame in the base (N, 4, 4) at ``configurations`` (N, n), from the base out."""
        pose, frames = np.broadcast_to(np.eye(4), (len(configurations), 4, 4)), []
        for k, joint in enumerate(self.joints):
            pose = pose @ joint.parentMjoint @ _rotation_pose(joint.axis, configurations[:, k] + self.zero_offsets[k])
            frames.append(pose)
        return frames

    def _configurations(self, q: np.ndarray) -> np.ndarray:
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if q.ndim != 2 or q.shape[1] != self.dof:
            raise ValueError(f"expected configurations of {self.dof} joint values, got shape {np.shape(q)}")
        return q


def _rotation_pose(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Poses (N, 4, 4) of rotations by ``angles`` (N,) about the unit ``axis`` (3,) (Rodrigues)."""
    angles = np.asarray(angles, dtype=float)
    k = se3.skew(axis)
    out = np.zeros((len(angles), 4, 4))
    out[:, :3, :3] = np.eye(3) + np.sin(angles)[:, None, None] * k + (1.0 - np.cos(angles))[:, None, None] * (k @ k)
    out[:, 3, 3] = 1.0
    return out


def perpendicular_axes(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit axes ``u, v`` with ``(u, v, axis)`` right-handed; ``(x, y)`` for the axis z.

    Deterministic: ``u`` is the basis vector least aligned with the axis (the first such),
    made perpendicular to it; ``v = axis x u``.
    """
    axis = np.asarray(axis, dtype=float)
    basis = np.eye(3)[int(np.argmin(np.abs(axis)))]
    u = basis - axis * float(axis @ basis)
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


@dataclass
class KinematicErrors:
    """The difference between a real arm and its nominal model.

    Attributes
    ----------
    zero_offsets : ndarray, shape (n,)
        Per joint, rad: the true angle is the controller's plus this.
    placement_twists : ndarray, shape (n, 6)
        Per joint, ``parentMjoint_true = parentMjoint @ exp(xi)``, ``xi = [v, w]`` (m, rad),
        in the joint frame.
    """

    zero_offsets: np.ndarray
    placement_twists: np.ndarray


def draw_kinematic_errors(dof: int, rng: np.random.Generator, *,
                          translation_m: float = DEFAULT_PLACEMENT_TRANSLATION_M,
                          rotation_rad: float = DEFAULT_PLACEMENT_ROTATION_RAD,
                          zero_offset_rad: float = DEFAULT_ZERO_OFFSET_RAD) -> KinematicErrors:
    """Independent Gaussian kinematic errors: per joint a zero offset and a placement twist.

    Drawn in this order from ``rng``: the ``(dof, 6)`` placement twists (1-sigma
    ``translation_m`` per translation axis, ``rotation_rad`` per rotation axis), then the
    ``dof`` zero offsets (1-sigma ``zero_offset_rad``).
    """
    sigma = np.array([translation_m] * 3 + [rotation_rad] * 3)
    twists = rng.normal(size=(dof, 6)) * sigma
    return KinematicErrors(rng.normal(size=dof) * zero_offset_rad, twists)


def perturbed(arm: SerialArm, errors: KinematicErrors) -> SerialArm:
    """The arm with ``errors``: each joint origin ``@ exp(xi_j)``, the zero offsets added."""
    joints = tuple(replace(joint, parentMjoint=joint.parentMjoint @ se3.exp_se3(twist))
                   for joint, twist in zip(arm.joints, np.asarray(errors.placement_twists, dtype=float)))
    return replace(arm, joints=joints, zero_offsets=arm.zero_offsets + errors.zero_offsets)


def pose_error_covariance(arm: SerialArm, q: np.ndarray, *,
                          translation_m: float = DEFAULT_PLACEMENT_TRANSLATION_M,
                          rotation_rad: float = DEFAULT_PLACEMENT_ROTATION_RAD,
                          zero_offset_rad: float = DEFAULT_ZERO_OFFSET_RAD) -> np.ndarray:
    """First-order covariance (N, 6, 6) of ``log(inverse(bMe_nominal) @ bMe_true)`` at ``q`` (N, n).

    Of the errors :func:`draw_kinematic_errors` draws with these sizes (the end-effector
    frame, ``[v, w]``, m and rad): ``J S J^T`` with ``J`` :func:`correction_jacobian` at 0,
    whose columns per joint are the placement twist's translations, its rotations about
    ``u, v`` and (the zero offset's column) about the axis, which the zero offset adds to.
    """
    per_joint = np.array([zero_offset_rad**2 + rotation_rad**2] + [translation_m**2] * 3 + [rotation_rad**2] * 2)
    jacobian = correction_jacobian(arm, np.zeros(arm.dof * PARAMETERS_PER_JOINT), np.atleast_2d(q))
    return jacobian @ (np.tile(per_joint, arm.dof)[:, None] * np.swapaxes(jacobian, -1, -2))


# --- the correction a calibration fits -------------------------------------------------------


def corrected(arm: SerialArm, theta: np.ndarray) -> SerialArm:
    """The arm with a correction ``theta`` (6n,): per joint ``[zero, tx, ty, tz, ru, rv]``.

    Joint ``j``'s origin becomes ``parentMjoint_j @ T(t_j) @ Rot(u_j, ru_j) @ Rot(v_j, rv_j)``
    (``u_j, v_j`` :func:`perpendicular_axes` of its axis; ``t_j`` in the joint frame, m; rad)
    and its zero offset grows by ``zero_j``.
    """
    theta = np.asarray(theta, dtype=float).reshape(arm.dof, PARAMETERS_PER_JOINT)
    joints = tuple(replace(joint, parentMjoint=_corrected_origin(joint, values)[0][0])
                   for joint, values in zip(arm.joints, theta))
    return replace(arm, joints=joints, zero_offsets=arm.zero_offsets + theta[:, 0])


def correction_of(arm: SerialArm, errors: KinematicErrors) -> np.ndarray:
    """The correction ``theta`` (6n,) with ``corrected(arm, theta)`` the same arm as ``perturbed(arm, errors)``.

    Exact: joint ``j``'s placement error ``exp(xi_j) = T(t) R`` with ``R = Rot(u, a) Rot(v, b)
    Rot(axis, c)`` (Euler angles about ``u, v, axis``), and ``Rot(axis, c)`` commutes with the
    joint's rotation: it adds ``c`` to the zero offset. (The decomposition needs ``|b| < pi/2``,
    true of any error a calibration meets.)
    """
    theta = np.zeros((arm.dof, PARAMETERS_PER_JOINT))
    for k, (joint, twist) in enumerate(zip(arm.joints, np.asarray(errors.placement_twists, dtype=float))):
        error = se3.exp_se3(twist)
        basis = np.column_stack([*perpendicular_axes(joint.axis), joint.axis])
        r = basis.T @ error[:3, :3] @ basis  # = Rx(a) Ry(b) Rz(c) in the (u, v, axis) coordinates
        a, b, c = np.arctan2(-r[1, 2], r[2, 2]), np.arcsin(np.clip(r[0, 2], -1, 1)), np.arctan2(-r[0, 1], r[0, 0])
        theta[k] = [errors.zero_offsets[k] + c, *error[:3, 3], a, b]
    return theta.reshape(-1)


def _corrected_origin(joint: RevoluteJoint, values: np.ndarray, pose: np.ndarray | None = None):
    """``pose @ parentMjoint @ T(t) @ Rot(u, ru) @ Rot(v, rv)`` (..., 4, 4), with the frames after
    ``T(t)``, ``Rot(u)`` and ``Rot(v)`` (where the generators of ``t``, ``ru``, ``rv`` act) and ``u, v``."""
    u, v = perpendicular_axes(joint.axis)
    pose = joint.parentMjoint[None] if pose is None else pose @ joint.parentMjoint
    after_t = pose @ se3.make_pose(np.eye(3), values[1:4])
    after_u = after_t @ _rotation_pose(u, values[4:5])
    after_v = after_u @ _rotation_pose(v, values[5:6])
    return after_v, (after_t, after_u, after_v), (u, v)


def _rotation_twist(axis: np.ndarray) -> np.ndarray:
    return np.concatenate([np.zeros(3), axis])


def correction_jacobian(arm: SerialArm, theta: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Right-twist Jacobians of ``bMe(q)`` of :func:`corrected` ``(arm, theta)`` w.r.t. ``theta``.

    ``bMe(q; theta + d) = bMe(q; theta) @ exp(J d)`` to first order, exactly at any ``theta``:
    each parameter ``p`` enters one factor ``exp(p S)`` of the chain (``S`` a unit twist), so
    its column is ``Ad(eMb @ F) S`` with ``F`` the chain's product up to and including that
    factor (a product-of-exponentials Jacobian). A translation ``t_k`` has ``S = [e_k, 0]``
    after ``T(t)``, a rotation ``[0, u]`` or ``[0, v]``, the zero offset ``[0, axis]`` after
    the joint rotation.

    Parameters
    ----------
    arm : SerialArm
    theta : ndarray, shape (6n,)
    q : ndarray, shape (n,) or (N, n)
        Joint values, rad.

    Returns
    -------
    ndarray, shape (6, 6n) or (N, 6, 6n)
        Rows ``[v, w]`` in the end-effector frame; columns per joint ``[zero, tx, ty, tz, ru, rv]``.
    """
    configurations = arm._configurations(q)
    theta = np.asarray(theta, dtype=float).reshape(arm.dof, PARAMETERS_PER_JOINT)
    offsets = arm.zero_offsets + theta[:, 0]
    pose = np.broadcast_to(np.eye(4), (len(configurations), 4, 4))
    generators = []  # (frame F (N, 4, 4), unit twist S (6,) or None for the three translations)
    for k, joint in enumerate(arm.joints):
        pose, (after_t, after_u, after_v), (u, v) = _corrected_origin(joint, theta[k], pose)
        pose = pose @ _rotation_pose(joint.axis, configurations[:, k] + offsets[k])
        generators += [(pose, _rotation_twist(joint.axis)), (after_t, None),
                       (after_u, _rotation_twist(u)), (after_v, _rotation_twist(v))]
    eMb = se3.inverse(pose @ arm.lastMe)
    columns = []
    for frame, twist in generators:
        adjoint = se3.adjoint(eMb @ frame)
        columns.append(adjoint[..., :3] if twist is None else (adjoint @ twist)[..., None])
    out = np.concatenate(columns, axis=-1)
    return out[0] if np.ndim(q) == 1 else out


# --- the UR10e ------------------------------------------------------------------------------

UR10E_JOINT_NAMES = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                     "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
_HALF_PI = 0.5 * np.pi
# The joint origins (xyz, rpy) of ur_description's UR10e (Universal_Robots_ROS2_Description,
# config/ur10e/default_kinematics.yaml, as its generated ur10e URDF writes them; the
# public UR10e constants: d1 0.1807, a2 -0.6127, a3 -0.57155, d4 0.17415, d5 0.11985,
# d6 0.11655). The yaml's rounded 1.570796327 and its ~2e-11 m z terms are written exactly
# (pi/2, 0) here.
_UR10E_ORIGINS = (
    ((0.0, 0.0, 0.1807), (0.0, 0.0, 0.0)),
    ((0.0, 0.0, 0.0), (_HALF_PI, 0.0, 0.0)),
    ((-0.6127, 0.0, 0.0), (0.0, 0.0, 0.0)),
    ((-0.57155, 0.0, 0.17415), (0.0, 0.0, 0.0)),
    ((0.0, -0.11985, 0.0), (_HALF_PI, 0.0, 0.0)),
    ((0.0, 0.11655, 0.0), (_HALF_PI, np.pi, np.pi)),
)
UR10E_MOUNT_IN_WRIST_3 = se3.make_pose(se3.rpy_to_matrix(np.array([0.0, 0.0, np.pi])), np.zeros(3))
"""The cell's end effector ``ur10e_d435_mount_link`` on ``wrist_3_link``: rotated pi about z (the public cell model)."""
UR10E_HOME = np.array([0.0, -_HALF_PI, _HALF_PI, -_HALF_PI, -_HALF_PI, 0.0])
"""A configuration with the flange pointing down, elbow up: the start of :func:`inverse_kinematics`."""


def ur10e() -> SerialArm:
    """The UR10e's nominal chain from ``base_link`` to the cell's ``ur10e_d435_mount_link``."""
    joints = tuple(RevoluteJoint(name, se3.make_pose(se3.rpy_to_matrix(np.array(rpy)), np.array(xyz)))
                   for name, (xyz, rpy) in zip(UR10E_JOINT_NAMES, _UR10E_ORIGINS))
    return SerialArm(joints, UR10E_MOUNT_IN_WRIST_3.copy(), base_frame="base_link",
                     end_effector_frame="ur10e_d435_mount_link")


# --- inverse kinematics and the generator ------------------------------------------------------

IK_TOLERANCE = 1e-12
"""Convergence of :func:`inverse_kinematics`: ``|log(inverse(bMe(q)) @ target)|`` below this."""
IK_ITERATIONS = 100
IK_DAMPING = 1e-6


def inverse_kinematics(arm: SerialArm, bMe_target: np.ndarray, start: np.ndarray) -> np.ndarray | None:
    """Joint values (n,) with ``arm.forward(q) == bMe_target`` from ``start``, or None.

    Damped least squares (Levenberg-Marquardt) on ``err = log(inverse(bMe(q)) @ target)``
    with the right-twist joint Jacobian; deterministic, no joint limits. None when the
    iteration does not reach :data:`IK_TOLERANCE`.
    """
    q = np.asarray(start, dtype=float).copy()
    for _ in range(IK_ITERATIONS):
        error = se3.log_se3(se3.inverse(arm.forward(q)) @ bMe_target)
        if np.linalg.norm(error) < IK_TOLERANCE:
            return (q + np.pi) % (2 * np.pi) - np.pi
        jacobian = arm.joint_jacobian(q)
        q = q + jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + IK_DAMPING * np.eye(6), error)
    return None


def _start_towards(arm: SerialArm, bMe_target: np.ndarray) -> np.ndarray:
    """:data:`UR10E_HOME` turned about the base z towards the target (one elbow-up, wrist-down branch)."""
    if arm.dof != len(UR10E_HOME):
        return np.zeros(arm.dof)
    start = UR10E_HOME.copy()
    home = arm.forward(UR10E_HOME)[:2, 3]
    start[0] += np.arctan2(bMe_target[1, 3], bMe_target[0, 3]) - np.arctan2(home[1], home[0])
    return start


BRANCH_RAD = 1.5
"""A generated configuration's shoulder lift, elbow and wrist 1 stay within this of the start's."""


def _same_branch(q: np.ndarray, start: np.ndarray) -> bool:
    step = (q[1:4] - start[1:4] + np.pi) % (2 * np.pi) - np.pi if len(q) >= 4 else np.zeros(1)
    return bool(np.all(np.abs(step) < BRANCH_RAD))


@dataclass
class ArmViews:
    """Eye-in-hand board views taken by an arm with kinematic errors, with the truth.

    Attributes
    ----------
    configurations : ndarray, shape (N, n)
        The joint values the controller reports at each view, rad.
    bMe_recorded : ndarray, shape (N, 4, 4)
        The end effector by the nominal arm at the configurations (what the controller reports).
    bMe_true : ndarray, shape (N, 4, 4)
        The end effector by the true (perturbed) arm at the same configurations.
    cMo_true : ndarray, shape (N, 4, 4)
        The board in the camera, ``inverse(bMe_true @ eMc_true) @ bMo_true`` (what the images show).
    eMc_true, bMo_true : ndarray, shape (4, 4)
    nominal, true_arm : SerialArm
    errors : KinematicErrors
    """

    configurations: np.ndarray
    bMe_recorded: np.ndarray
    bMe_true: np.ndarray
    cMo_true: np.ndarray
    eMc_true: np.ndarray
    bMo_true: np.ndarray
    nominal: SerialArm
    true_arm: SerialArm
    errors: KinematicErrors


def simulate_arm_views(count: int, rng: np.random.Generator, *, arm: SerialArm | None = None,
                       errors: KinematicErrors | None = None, eMc_true: np.ndarray | None = None,
                       tilt_rad: float = np.deg2rad(30.0)) -> ArmViews:
    """``count`` board views of the UR10e cell taken by an arm with kinematic errors.

    In this order from ``rng``: the kinematic errors (:func:`draw_kinematic_errors` with its
    defaults, unless ``errors`` is given), then the views of
    :func:`camtip.simulate.simulate_hand_eye` (the board on the table 0.5-0.8 m in front of
    the base, the camera 0.4-0.7 m from it, up to ``tilt_rad`` off its normal; the cell's
    nominal camera perturbed by its mounting tolerance unless ``eMc_true`` is given) as the
    poses the controller is sent to. Each is reached on the nominal arm by
    :func:`inverse_kinematics` (a view it does not reach, or reaches
    on another branch, is replaced by the next one drawn), started from :data:`UR10E_HOME` turned towards the view
    (one elbow-up branch); the true arm then stands at the same configuration, a few
    millimetres away.
    """
    from .model import LocalizationNoise, RobotPoseNoise
    from .simulate import simulate_hand_eye

    nominal = ur10e() if arm is None else arm
    errors = draw_kinematic_errors(nominal.dof, rng) if errors is None else errors
    true_arm = perturbed(nominal, errors)
    exact = dict(noise=LocalizationNoise(np.zeros(3), 0.0), robot_noise=RobotPoseNoise(0.0, 0.0))
    configurations, eMc, bMo = [], eMc_true, None
    while len(configurations) < count:
        views = simulate_hand_eye(count, rng, tilt_rad=tilt_rad, eMc_true=eMc, **exact)
        eMc = views.eMc_true
        bMo = views.bMo_true if bMo is None else bMo
        # later batches keep the first batch's board: the targets are relative to it
        targets = bMo @ se3.inverse(views.bMo_true) @ views.bMe
        for target in targets:
            start = _start_towards(nominal, target)
            q = inverse_kinematics(nominal, target, start)
            if q is not None and _same_branch(q, start) and len(configurations) < count:
                configurations.append(q)
    configurations = np.array(configurations)
    bMe_true = true_arm.forward(configurations)
    return ArmViews(configurations, nominal.forward(configurations), bMe_true,
                    se3.inverse(bMe_true @ eMc) @ bMo, eMc, bMo, nominal, true_arm, errors)
