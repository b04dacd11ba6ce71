"""The arm's kinematic parameters as unknowns with the camera and the board (issue 30's block set).

Frames: ``b`` robot base, ``e`` end effector, ``c`` camera, ``o`` board. Data per view ``i``:
the controller's joint values ``q_i`` and the board pose ``cMo_i`` with its covariance
``C_i`` (board frame, from the corners). Unknowns (keys): ``eMc`` and ``bMo`` (poses, right
perturbations ``xi``, ``eta``) and :data:`KINEMATICS` ``theta`` (a vector, ``theta + d``):
per joint of the arm ``[zero, tx, ty, tz, ru, rv]`` (:func:`camtip.arm.corrected`), of which
only the ``free`` entries are unknowns; the others stay at their nominal value 0.

Parameter set: per joint a zero offset, a translation (3) of the joint's placement and its
rotations about the two axes perpendicular to the joint axis (the rotation about the axis
is the zero offset); the prototype of issue 30 used this set on the real cell. It is
complete (any placement error and zero offset, :func:`camtip.arm.correction_of`) but not
minimal: the base joint's six are the board's pose, the last joint's zero and translation
along its axis are the camera's, translations along parallel axes (the UR's shoulder lift,
elbow and wrist 1) are one. The minimal identifiable subset is chosen from the data as in
Khalil, Gautier and Enguehard, "Identifiable parameters and optimum configurations for
robots calibration", Robotica 9 (1991): the observation matrix's columns are taken in a
fixed order (board, camera, then joint by joint from the base) and a column that the
columns before it explain is dropped (a QR decomposition without pivoting, here on the
information matrix: :func:`identifiable_parameters`).

Residual (the hand-eye pose pair of :mod:`camtip.estimation.fused`, with the robot pose the
forward kinematics ``bMe(q_i; theta)``):

    r_i = log(inverse(bMo) @ bMe(q_i; theta) @ eMc @ cMo_i)                 (6, board frame)
    d r_i / d xi    = Jr^-1(r_i) Ad(inverse(cMo_i))
    d r_i / d eta   = -Jr^-1(-r_i)
    d r_i / d theta = Jr^-1(r_i) Ad(inverse(eMc @ cMo_i)) K_i

with ``K_i`` (6, 6n) :func:`camtip.arm.correction_jacobian` (``bMe(q; theta + d) = bMe @
exp(K d)``). The pose pair rather than the corners reprojected through the forward
kinematics: the solver's robot-pose block (:class:`camtip.estimation.fused.RobotPoseModel`)
already takes each image's board pose with its corner covariance (the image's corners
summarised to first order), so the kinematics add one key and one Jacobian to a block the
solver, the gating and the noise estimation already accept; the corner residual of
:mod:`camtip.estimation.reprojection` can take the same ``K_i`` when the intrinsics are
fitted too. Noise: ``cov(r_i) = C_i + Ad(inverse(eMc cMo_i)) diag(s_t^2, s_r^2) Ad^T``, the
second term the arm's repeatability (white, :data:`REPEATABILITY`), not its kinematic error.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import arm as arm_model
from .. import se3
from ..model import RobotPoseNoise
from .fused import FusedData, FusedNoise, residual_covariances, residual_group_covariances, start_part_pose
from .fused import jacobians as pose_pair_jacobians
from .fused import residuals as pose_pair_residuals
from .solver import POSE, Fit, Prior, gauss_newton, vector_kind
from .unknowns import CAMERA, TARGET

KINEMATICS = "kinematics"
"""The key of the free kinematic parameters (a vector, :class:`ArmPoseModel` ``free`` order)."""
REPEATABILITY = RobotPoseNoise(0.00005, 0.00005)
"""White robot-pose noise beside the kinematic model: a UR's 0.05 mm repeatability (and 0.05 mrad)."""
IDENTIFIABLE_SHARE = 0.25
"""A parameter whose data information (given the parameters before it) is below this share of its
prior's is not identifiable: the data alone would leave it more than twice as uncertain as the prior
(the rule of the camera's ``unobservable`` directions, docs/formats.md)."""
NAMED_SHARE = 0.3
"""Confounders named in a description: those explaining at least this share of the largest's part."""
LEVER_M = 1.0
"""Describing a confounding twist: its rotation is named when ``|w| * LEVER_M >= |v|``."""


@dataclass(frozen=True)
class KinematicsPrior:
    """1-sigma of each kinematic parameter around its nominal value (``kinematics_prior`` in a setup).

    Defaults: the prototype of issue 30 (2 mm, 5 mrad), which covers a UR's nominal model
    against the real arm (0.5 mm / 2 mrad per joint in the simulated cells, about 1.7 mm /
    3.4 mrad of pose disagreement on the real cell, issue 30).
    """

    translation_m: float = 0.002
    rotation_rad: float = 0.005
    joint_offset_rad: float = 0.005

    def std(self, dof: int) -> np.ndarray:
        """Per parameter (6 dof,): per joint ``[zero, tx, ty, tz, ru, rv]``, rad and m."""
        return np.tile([self.joint_offset_rad] + [self.translation_m] * 3 + [self.rotation_rad] * 2, dof)

    def prior(self, dof: int, free: np.ndarray) -> Prior:
        """The prior block on the free parameters (:data:`KINEMATICS`), mean 0."""
        std = self.std(dof)[free]
        return Prior(KINEMATICS, np.zeros(len(std)), np.diag(1.0 / std**2))


def parameter_name(arm: arm_model.SerialArm, index: int) -> str:
    """Words for parameter ``index`` of a correction, e.g. "the zero of elbow_joint"."""
    joint = arm.joints[index // arm_model.PARAMETERS_PER_JOINT]
    which = index % arm_model.PARAMETERS_PER_JOINT
    if which == 0:
        return f"the zero of {joint.name}"
    if which <= 3:
        return f"the {'xyz'[which - 1]} translation of {joint.name}'s placement"
    axis = arm_model.perpendicular_axes(joint.axis)[which - 4]
    return f"the rotation of {joint.name}'s placement about its {_axis_words(axis, '', bare=True)}"


def parameter_key(arm: arm_model.SerialArm, index: int) -> str:
    """A short identifier of parameter ``index``, e.g. ``elbow_joint.tz``."""
    joint = arm.joints[index // arm_model.PARAMETERS_PER_JOINT]
    return f"{joint.name}.{arm_model.PARAMETER_NAMES[index % arm_model.PARAMETERS_PER_JOINT]}"


class ArmPoseModel:
    """Eye-in-hand board views with the robot pose from the arm's forward kinematics (module docstring).

    Parameters
    ----------
    arm : camtip.arm.SerialArm
        The nominal arm, base ``b`` to end effector ``e``.
    configurations : ndarray, shape (N, n)
        The controller's joint values per view, rad.
    cMo : ndarray, shape (N, 4, 4)
        The board in the camera per view.
    board_covariances : ndarray, shape (N, 6, 6)
        Of each ``cMo`` (right twist, board frame, m and rad).
    free : ndarray of int, optional
        The parameters of the correction (indices into 6n) that are unknowns; all by default.
    robot_noise : RobotPoseNoise
        White robot-pose noise beside the kinematics (:data:`REPEATABILITY`).
    """

    residual_size = 6
    minimal_subset = 3
    subset_iterations = 5
    state_dependent_noise = True

    def __init__(self, arm: arm_model.SerialArm, configurations: np.ndarray, cMo: np.ndarray,
                 board_covariances: np.ndarray, *, free: np.ndarray | None = None,
                 robot_noise: RobotPoseNoise = REPEATABILITY):
        self.arm = arm
        self.configurations = np.asarray(configurations, dtype=float)
        self.cMo = np.asarray(cMo, dtype=float)
        self.board_covariances = np.asarray(board_covariances, dtype=float)
        size = arm.dof * arm_model.PARAMETERS_PER_JOINT
        self.free = np.arange(size) if free is None else np.asarray(free, dtype=int)
        self.robot_noise = robot_noise
        self.noise = FusedNoise(None, robot_noise, target_covariances=self.board_covariances)
        self.keys = (CAMERA, TARGET, KINEMATICS) if len(self.free) else (CAMERA, TARGET)
        self.kinds = (POSE, POSE, vector_kind(len(self.free))) if len(self.free) else (POSE, POSE)

    def __len__(self) -> int:
        return len(self.cMo)

    def subset(self, indices) -> "ArmPoseModel":
        return ArmPoseModel(self.arm, self.configurations[indices], self.cMo[indices],
                            self.board_covariances[indices], free=self.free, robot_noise=self.robot_noise)

    def with_free(self, free: np.ndarray) -> "ArmPoseModel":
        return ArmPoseModel(self.arm, self.configurations, self.cMo, self.board_covariances, free=free,
                            robot_noise=self.robot_noise)

    def theta(self, values) -> np.ndarray:
        """The whole correction (6n,): the free parameters from ``values``, the others 0."""
        theta = np.zeros(self.arm.dof * arm_model.PARAMETERS_PER_JOINT)
        if len(self.free):
            theta[self.free] = values[KINEMATICS]
        return theta

    def end_effector_poses(self, values) -> np.ndarray:
        """``bMe(q_i; theta)`` (N, 4, 4)."""
        return arm_model.corrected(self.arm, self.theta(values)).forward(self.configurations)

    def _data(self, values) -> FusedData:
        return FusedData(self.end_effector_poses(values), self.cMo)

    def start(self, guess):
        """``eMc`` from the guess (or the hand-eye closed form on the nominal arm), ``bMo`` the mean of the views."""
        from .handeye import closed_form

        bMe = self.arm.forward(self.configurations)
        eMc = guess[CAMERA] if CAMERA in guess else closed_form(bMe, self.cMo)
        values = {CAMERA: eMc, TARGET: guess.get(TARGET, start_part_pose(FusedData(bMe, self.cMo), eMc))}
        if len(self.free):
            values[KINEMATICS] = np.asarray(guess.get(KINEMATICS, np.zeros(len(self.free))), dtype=float)
        return values

    def closed_form_starts(self) -> list:
        return []

    def residuals(self, values) -> np.ndarray:
        return pose_pair_residuals(values[CAMERA], values[TARGET], self._data(values))

    def jacobians(self, values, r: np.ndarray) -> np.ndarray:
        data = self._data(values)
        out = pose_pair_jacobians(values[CAMERA], values[TARGET], data, r)
        if not len(self.free):
            return out
        kinematic = arm_model.correction_jacobian(self.arm, self.theta(values), self.configurations)[..., self.free]
        to_board = se3.right_jacobian_inverse(r) @ se3.adjoint(se3.inverse(values[CAMERA] @ self.cMo))
        return np.concatenate([out, to_board @ kinematic], axis=2)

    def covariances(self, values) -> np.ndarray:
        return residual_covariances(values[CAMERA], self._data(values), self.noise)

    def group_covariances(self, values) -> dict[str, np.ndarray]:
        return residual_group_covariances(values[CAMERA], self._data(values), self.noise)


# --- what the data determine ------------------------------------------------------------------


@dataclass
class Undetermined:
    """A kinematic parameter the data do not determine.

    Attributes
    ----------
    index : int
        Into the correction (6n,).
    key : str
        E.g. ``shoulder_pan_joint.zero``.
    information_share : float
        The data's information on it, given the parameters kept before it, over its prior's.
    confounded_with : list of str
        What explains it: ``board``, ``camera`` or parameter keys (those named in the description),
        in the fixed order board, camera, then the chain from the base.
    description : str
        In words, e.g. "the zero of shoulder_pan_joint is confounded with the board's rotation
        about the base z".
    """

    index: int
    key: str
    information_share: float
    confounded_with: list[str] = field(default_factory=list)
    description: str = ""


@dataclass
class Identifiability:
    """:func:`identifiable_parameters`' answer: the free parameters and the undetermined ones."""

    free: np.ndarray
    undetermined: list[Undetermined]


def _axis_words(direction: np.ndarray, frame: str, *, bare: bool = False) -> str:
    """"the base z" for a direction (3,) along an axis of ``frame`` (sign ignored), else its components."""
    unit = direction / np.linalg.norm(direction)
    k = int(np.argmax(np.abs(unit)))
    if abs(unit[k]) > 0.99:
        return f"{'xyz'[k]} axis" if bare else f"the {frame} {'xyz'[k]}"
    unit = unit * np.sign(unit[k])  # a deterministic sign: the largest component positive
    text = "(" + ", ".join(f"{x:.2f}" for x in unit) + ")"
    return f"axis {text}" if bare else f"{text} in the {frame} frame"


def _describe_pose_twist(owner: str, twist: np.ndarray, frame: str) -> str:
    """"the board's rotation about the base z" for a twist (6,) expressed in ``frame``."""
    v, w = twist[:3], twist[3:]
    if np.linalg.norm(w) * LEVER_M >= np.linalg.norm(v):
        return f"{owner}'s rotation about {_axis_words(w, frame)}"
    return f"{owner}'s translation along {_axis_words(v, frame)}"


def identifiable_parameters(information: np.ndarray, arm: arm_model.SerialArm, values, *,
                            prior: KinematicsPrior = KinematicsPrior()) -> Identifiability:
    """The kinematic parameters the data determine, and the others named with what they are confounded with.

    ``information`` (12 + 6n, 12 + 6n) is the data's information on ``[xi, eta, theta]`` (every
    parameter free, e.g. ``gauss_newton``'s ``data_information`` of an :class:`ArmPoseModel` with
    ``free`` all). In a fixed order — the board ``eta``, the camera ``xi`` (both always kept),
    then ``theta`` joint by joint from the base — each parameter's information given the
    parameters kept so far is ``H_kk - H_kK H_KK^+ H_Kk``; below :data:`IDENTIFIABLE_SHARE` of its
    prior's it is dropped and described by ``alpha = H_KK^+ H_Kk``, the combination of the kept
    parameters that moves the residuals as it does. No eigenvectors: the answer does not depend
    on an eigen-solver's order or signs (only a parameter within rounding of the threshold could).

    Parameters
    ----------
    information : ndarray
        Columns ``[xi (6), eta (6), theta (6n)]`` (the :class:`ArmPoseModel` key order).
    arm : camtip.arm.SerialArm
    values : dict
        The estimate (``eMc``, ``bMo``) the information was computed at: the frames of the words.
    prior : KinematicsPrior
    """
    size = arm.dof * arm_model.PARAMETERS_PER_JOINT
    information = np.asarray(information, dtype=float)
    if information.shape != (12 + size, 12 + size):
        raise ValueError(f"expected the information on [eMc, bMo, theta] ({12 + size} columns), "
                         f"got {information.shape}")
    prior_information = 1.0 / prior.std(arm.dof) ** 2
    kept = list(range(6, 12)) + list(range(6))  # board first, then the camera
    free, undetermined = [], []
    for index in range(size):
        column = 12 + index
        block = information[np.ix_(kept, kept)]
        cross = information[kept, column]
        alpha = np.linalg.pinv(block, rcond=1e-12, hermitian=True) @ cross
        conditional = float(information[column, column] - cross @ alpha)
        share = conditional / prior_information[index]
        if share >= IDENTIFIABLE_SHARE:
            kept.append(column)
            free.append(index)
            continue
        undetermined.append(_undetermined(arm, index, share, kept, alpha, information, values))
    return Identifiability(np.array(free, dtype=int), undetermined)


def _undetermined(arm, index: int, share: float, kept: list[int], alpha: np.ndarray, information: np.ndarray,
                  values) -> Undetermined:
    """Name what explains parameter ``index``: the kept groups whose part ``alpha_g`` is large in the data's metric."""
    groups: dict[str, list[int]] = {"board": [], "camera": []}
    for position, column in enumerate(kept):
        name = "board" if 6 <= column < 12 else "camera" if column < 6 else parameter_key(arm, column - 12)
        groups.setdefault(name, []).append(position)
    parts = {}
    for name, positions in groups.items():
        if positions:
            a = alpha[positions]
            columns = [kept[p] for p in positions]
            parts[name] = float(np.sqrt(max(a @ information[np.ix_(columns, columns)] @ a, 0.0)))
    largest = max(parts.values(), default=0.0)
    # ties broken by the fixed group order (board, camera, then the chain's), never by rounding
    named = [name for name in groups if parts.get(name, 0.0) >= NAMED_SHARE * largest and largest > 0.0]
    words = []
    for name in named:
        if name in ("board", "camera"):
            positions = groups[name]
            twist = np.zeros(6)
            for p in positions:
                twist[kept[p] % 6] = alpha[p]
            if name == "board":
                words.append(_describe_pose_twist("the board", se3.adjoint(values[TARGET]) @ twist, "base"))
            else:
                words.append(_describe_pose_twist("the camera", se3.adjoint(values[CAMERA]) @ twist, "end-effector"))
        else:
            words.append(parameter_name(arm, kept[groups[name][0]] - 12))
    subject = parameter_name(arm, index)
    if not words:
        description = (f"{subject} is too weakly seen by these views "
                       f"({100 * max(share, 0.0):.0f} % of its prior's information)")
    else:
        description = f"{subject} is confounded with " + " and ".join(words)
    return Undetermined(index, parameter_key(arm, index), share, named, description)


# --- the joint fit ------------------------------------------------------------------------------


@dataclass
class KinematicFit:
    """Camera, board and kinematics fitted together.

    Attributes
    ----------
    fit : camtip.estimation.solver.Fit
        Keys ``eMc``, ``bMo`` and :data:`KINEMATICS` (the free parameters).
    blocks : ArmPoseModel
        With the free parameters.
    theta : ndarray, shape (6n,)
        The whole correction, the undetermined parameters at 0.
    identifiability : Identifiability
    arm : camtip.arm.SerialArm
        The corrected arm.
    """

    fit: Fit
    blocks: ArmPoseModel
    theta: np.ndarray
    identifiability: Identifiability
    arm: arm_model.SerialArm

    @property
    def eMc(self) -> np.ndarray:
        return self.fit.values[CAMERA]

    @property
    def bMo(self) -> np.ndarray:
        return self.fit.values[TARGET]

    def camera_covariance(self) -> np.ndarray:
        """Of ``xi`` (6, 6), m and rad, camera frame."""
        return self.fit.covariance(CAMERA)


def fit_kinematics(blocks: ArmPoseModel, camera_prior: Prior | None = None, *,
                   prior: KinematicsPrior = KinematicsPrior(), guess=None) -> KinematicFit:
    """Fit ``eMc``, ``bMo`` and the identifiable kinematic parameters of ``blocks`` (all its parameters).

    1. The rigid-arm fit (no kinematic unknowns), for a start; 2. the data's information on
    every parameter there, and :func:`identifiable_parameters`; 3. Gauss-Newton on the
    identifiable ones with the camera's prior (if any) and ``prior``; the undetermined stay at 0.
    """
    priors = [camera_prior] if camera_prior is not None else []
    rigid = blocks.with_free(np.array([], dtype=int))
    start = rigid.start(guess or {})
    weights = np.linalg.inv(rigid.covariances(start))
    rigid_fit = gauss_newton(rigid, weights, start, priors)
    everything = blocks.with_free(np.arange(blocks.arm.dof * arm_model.PARAMETERS_PER_JOINT))
    at = everything.start(rigid_fit.values)
    from .solver import normal_equations

    information = normal_equations(everything, at, weights)[0]
    identifiability = identifiable_parameters(information, blocks.arm, at, prior=prior)
    chosen = blocks.with_free(identifiability.free)
    fit = gauss_newton(chosen, weights, chosen.start(rigid_fit.values),
                       priors + [prior.prior(blocks.arm.dof, identifiability.free)])
    theta = chosen.theta(fit.values)
    return KinematicFit(fit, chosen, theta, identifiability, arm_model.corrected(blocks.arm, theta))
