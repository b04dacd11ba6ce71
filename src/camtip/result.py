"""The one result of every calibration: pose estimates with covariances, and diagnostics.

``camtip solve`` (points only or fused with robot poses) and ``camtip handeye`` return the
same :class:`CalibrationResult`; :mod:`camtip.io.result_json` serialises it and
:mod:`camtip.report.summary` prints it. Conventions: ``aMb`` is the pose of frame ``b`` in
frame ``a`` (m); a covariance is of the right twist ``[v, w]``, ``aMb_true = aMb @ exp(xi)``
(m, rad), in frame ``b`` (``docs/conventions.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from . import se3
from .estimation.observability import Direction
from .estimation.tooltip import TooltipEstimate
from .model import Measurements, Setup


class CalibrationWarning(str):
    """A warning: its text (a ``str``, printable and comparable as before) and a ``code``.

    Codes let a caller filter: ``[w for w in result.warnings if w.code != "input"]``.
    ``input`` (the readers), ``setup``, ``gross_errors``, ``outlier_share``,
    ``few_measurements``, ``iteration_cap``, ``noise_estimated``, ``noise_model``,
    ``camera_shift``, ``tooltip_disagreement``, ``tooltip_spread``, ``unobservable``,
    ``camera_uncertain``, ``start_far``, ``images``, ``camera_frame``, ``board_scale`` (the robot's motion
    and the board poses disagree on their scale: not determined), ``intrinsics_same_images``
    (``--refine-intrinsics`` with a prior calibrated from the same images).
    """

    code: str

    def __new__(cls, code: str, message: str) -> "CalibrationWarning":
        warning = super().__new__(cls, message)
        warning.code = code
        return warning

    @property
    def message(self) -> str:
        return str(self)

    def __reduce__(self):
        return CalibrationWarning, (self.code, str(self))


def as_warnings(code: str, messages) -> list[CalibrationWarning]:
    """Plain messages (readers' strings) as warnings of ``code``; warnings keep their own."""
    return [m if isinstance(m, CalibrationWarning) else CalibrationWarning(code, m) for m in messages]


def _checked(item) -> CalibrationWarning:
    if not isinstance(item, CalibrationWarning):
        raise TypeError(f"a warning needs its code: CalibrationWarning(code, text) or add_warning(code, text), "
                        f"not the {type(item).__name__} {item!r}")
    return item


class Warnings(list):
    """The warnings of a result: a list that refuses anything but a :class:`CalibrationWarning`.

    A plain string (no code) raises ``TypeError`` on ``append``, ``extend``, ``insert``,
    ``+=`` and item assignment; :meth:`add` makes the warning from its code and text.
    """

    def __init__(self, items=()) -> None:
        super().__init__(_checked(item) for item in items)

    def append(self, item) -> None:
        super().append(_checked(item))

    def extend(self, items) -> None:
        super().extend([_checked(item) for item in items])

    def insert(self, index, item) -> None:
        super().insert(index, _checked(item))

    def __iadd__(self, items):
        self.extend(items)
        return self

    def __setitem__(self, index, value) -> None:
        super().__setitem__(index, [_checked(v) for v in value] if isinstance(index, slice) else _checked(value))

    def add(self, code: str, text: str) -> CalibrationWarning:
        """Append the warning ``text`` with ``code``; returns it."""
        warning = CalibrationWarning(code, text)
        self.append(warning)
        return warning


@dataclass
class PoseEstimate:
    """A pose ``aMb`` of frame ``child`` in frame ``parent`` with the covariance of its right twist.

    Attributes
    ----------
    aMb : ndarray, shape (4, 4)
        m.
    covariance : ndarray, shape (6, 6)
        Of ``[v, w]`` in ``aMb_true = aMb @ exp(xi)``, frame ``child``, m and rad.
    parent, child : str
        Frame names: ``"end_effector"`` and ``"camera"`` for the camera; ``"base"`` and
        ``"part"`` (solve) or ``"target"`` (the chessboard of hand-eye) for the target.
    """

    aMb: np.ndarray
    covariance: np.ndarray
    parent: str
    child: str

    @property
    def std(self) -> np.ndarray:
        """1-sigma (6,) of the twist: translation (m) then rotation (rad)."""
        return np.sqrt(np.diag(self.covariance))


@dataclass
class IntrinsicsEstimate:
    """The camera's intrinsics estimated jointly with the hand-eye (``camtip handeye --refine-intrinsics``).

    Attributes
    ----------
    names : tuple of str
        ``fx fy cx cy`` then the distortion coefficients ``k1 k2 p1 p2 k3 ...`` (OpenCV's order).
    start : ndarray, shape (p,)
        The intrinsics the refinement started from (the file's, or those calibrated first).
    value : ndarray, shape (p,)
        The estimate: pixels for the first four, unitless for the distortion.
    covariance : ndarray, shape (p, p)
        Of ``value`` (``true = value + d``).
    prior : bool
        Whether ``start`` with its covariance entered as a prior (else the images alone decide).
    pixel_sigma : float
        The corner noise of the joint fit, pixels per coordinate.
    rms_px : float
        RMS distance between the detected and the reprojected corners of the images used, pixels.
    source : str
        Where ``start`` came from.
    """

    names: tuple
    start: np.ndarray
    value: np.ndarray
    covariance: np.ndarray
    prior: bool
    pixel_sigma: float
    rms_px: float
    source: str

    @property
    def std(self) -> np.ndarray:
        """1-sigma per parameter (p,)."""
        return np.sqrt(np.diag(self.covariance))

    @property
    def K(self) -> np.ndarray:
        """The refined camera matrix (3, 3), pixels."""
        fx, fy, cx, cy = self.value[:4]
        return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])

    @property
    def distortion(self) -> np.ndarray:
        """The refined distortion coefficients (n,)."""
        return self.value[4:].copy()


@dataclass
class PointEstimate:
    """A setup point estimated with the camera, given a drawing tolerance in the setup.

    Attributes
    ----------
    name : str
        The setup key: ``"hole_in_part"`` (``o_h``) or ``"tooltip_nominal"`` (``e_t``).
    frame : str
        The frame it is expressed in: ``"part"`` or ``"end_effector"``.
    nominal : ndarray, shape (3,)
        The setup's value, m.
    value : ndarray, shape (3,)
        The estimate, m.
    covariance : ndarray, shape (3, 3)
        Of ``value`` (``true = value + d``), in ``frame``, m^2.
    prior_std_m : float
        The setup's 1-sigma tolerance (``hole_in_part_std_m`` or ``tooltip_nominal_std_m``).
    """

    name: str
    frame: str
    nominal: np.ndarray
    value: np.ndarray
    covariance: np.ndarray
    prior_std_m: float

    @property
    def std(self) -> np.ndarray:
        """1-sigma per axis (3,), m."""
        return np.sqrt(np.diag(self.covariance))


@dataclass
class Diagnostics:
    """What the estimate rests on and what it could not do.

    Attributes
    ----------
    residuals : dict of str to ndarray
        Per block kind, one row per measurement in input order: ``hole_in_camera`` (N, 3),
        camera frame, m; ``target_pose`` (N, 6), ``log(inverse(bMo) bMe_i eMc cMo_i)``, target
        frame, m and rad; ``hole_in_base`` (N, 3), ``bMe_i p_i - bMo o_h``, base frame, m.
    mahalanobis2 : ndarray, shape (N,)
        Leave-one-out squared Mahalanobis residual per measurement.
    outlier_threshold : float
        The chi-square quantile of the gross-error test.
    outlier_dof : int
        Its degrees of freedom (rows of one measurement: 3 for the points, 9 fused, 6 hand-eye).
    outliers : list of int
        Indices (from 0, input order) of the measurements not trusted.
    unobservable : list of Direction
    warnings : list of CalibrationWarning
    iterations : int
    converged : bool
    data_information, prior_information : ndarray, shape (6, 6)
        On the camera's ``xi``: the data's (other unknowns eliminated) and the prior's (the
        reference of the undetermined-direction test).
    noise : dict
        The noise model used, with ``estimated`` True when it came from the residuals
        (``isotropic_sigma_m``: the one sigma estimated for the points, m).
    residual_covariances : dict of str to ndarray
        The noise model's covariance of the residuals of ``residuals`` under the same key,
        where the estimator gives it: ``hole_in_camera`` (N, 3, 3), camera frame, m^2.
    fit_rejected : str or None
        Why the fit cannot be right (far from the nominal with the whole-fit test failing), in
        one sentence; None when it may be trusted.
    scale_tests : list of dict
        Hand-eye: the robot's tests of the board poses' scale
        (:meth:`camtip.estimation.board_scale.ScaleCheck.as_dict`); empty otherwise.
    """

    residuals: dict[str, np.ndarray]
    mahalanobis2: np.ndarray
    outlier_threshold: float
    outlier_dof: int
    outliers: list[int]
    unobservable: list[Direction]
    warnings: list[CalibrationWarning]
    iterations: int
    converged: bool
    data_information: np.ndarray
    prior_information: np.ndarray
    noise: dict = field(default_factory=dict)
    residual_covariances: dict[str, np.ndarray] = field(default_factory=dict)
    fit_rejected: str | None = None
    scale_tests: list[dict] = field(default_factory=list)

    def __setattr__(self, name: str, value) -> None:
        if name == "warnings":  # every assignment too: no plain string can enter
            value = Warnings(value)
        super().__setattr__(name, value)


@dataclass
class CameraShift:
    """How far the estimate moved from ``camera_nominal``: norms, and in prior sigmas."""

    translation_m: float
    rotation_rad: float
    translation_sigmas: float
    rotation_sigmas: float


def camera_shift(eMc: np.ndarray, setup: Setup) -> CameraShift:
    """The shift ``log(inverse(eMc_nominal) @ eMc)`` of the estimate, m and rad."""
    xi = se3.log_se3(se3.inverse(setup.eMc_nominal) @ eMc)
    translation, rotation = float(np.linalg.norm(xi[:3])), float(np.linalg.norm(xi[3:]))
    return CameraShift(translation, rotation, translation / setup.prior_std_translation_m,
                       rotation / setup.prior_std_rotation_rad)


@runtime_checkable
class Calibration(Protocol):
    """What a :class:`CalibrationResult` shares with one read back from its JSON.

    :class:`camtip.io.result_reader.StoredCalibration` is the other kind; verification
    (:func:`camtip.validation.verify_measurements`) takes either.

    Attributes
    ----------
    camera : PoseEstimate
        ``eMc`` and the covariance of its right twist (camera frame, m and rad).
    isotropic_sigma_m : float or None
        The isotropic noise the calibration estimated (no ``localization_noise`` in the
        setup), m; None when the setup gave a noise model.
    """

    camera: PoseEstimate

    @property
    def isotropic_sigma_m(self) -> float | None: ...


@dataclass(frozen=True)
class CalibrationResult:
    """What a calibration found, with its uncertainty and what it could not determine.

    Immutable: the last stage of the pipeline (:func:`camtip.kinds.completed`) builds it once, with the robot
    outputs and the warnings found beside the fit; nothing changes it afterwards.

    Attributes
    ----------
    kind : str
        ``"points"`` (offsets and holes only), ``"fused"`` (with robot poses) or ``"handeye"``.
    camera : PoseEstimate
        ``eMc``, the camera frame ``c`` in the end-effector frame ``e``.
    diagnostics : Diagnostics
    measurements : Measurements
        The inputs, numbered from 0.
    setup : Setup or None
        None for a hand-eye calibration run without a setup.
    tooltip : TooltipEstimate or None
        The tooltip in the end-effector frame (not for hand-eye).
    target : PoseEstimate or None
        With robot poses: ``bMo``, the part (or the chessboard) in the robot base.
    setup_points : list of PointEstimate
        The setup points estimated with the camera (a drawing tolerance given in the setup).
    spread : camtip.estimation.handeye.Spread or None
        With robot poses: per measurement, the target ``bMe_i eMc cMo_i`` away from ``bMo``.
    start_eMc : ndarray, shape (4, 4), or None
        The closed-form start of a hand-eye calibration.
    cross_validation : camtip.validation.CrossValidation or None
        When leave-one-out was asked for.
    images : camtip.io.image_folder.ImageFolder or None
        Hand-eye from images: every image file's record and the usable views.
    robot_outputs : camtip.robot.outputs.RobotOutputs or None
        The joint origins for the setup's robot model, a stage of the pipeline
        (:func:`camtip.kinds.completed`) when the setup has one and the result is :attr:`determined`.
    intrinsics : IntrinsicsEstimate or None
        ``camtip handeye --board --refine-intrinsics``: the intrinsics estimated with the camera.
    intrinsics_used : dict or None
        ``camtip handeye --board``: the intrinsics the board poses were computed with: ``file`` (None
        when ``calibrated_from_images``), ``model`` (which of the file's models, e.g. ``ViSP
        perspectiveProjWithDistortion``), ``calibrated_from_images``, ``description`` (one line).
    """

    kind: str
    camera: PoseEstimate
    diagnostics: Diagnostics
    measurements: Measurements
    setup: Setup | None
    tooltip: TooltipEstimate | None = None
    target: PoseEstimate | None = None
    spread: object | None = None
    start_eMc: np.ndarray | None = None
    cross_validation: object | None = None
    images: object | None = None
    setup_points: list[PointEstimate] = field(default_factory=list)
    robot_outputs: object | None = None
    intrinsics: IntrinsicsEstimate | None = None
    intrinsics_used: dict | None = None

    @property
    def undetermined_reasons(self) -> list[str]:
        """Why the data do not determine the answer, one sentence each; empty when they do."""
        diagnostics = self.diagnostics
        reasons = []
        if not diagnostics.converged:
            reasons.append(f"the fit did not converge (it stopped at its iteration cap, "
                           f"{diagnostics.iterations} iterations)")
        if diagnostics.fit_rejected is not None:
            reasons.append(diagnostics.fit_rejected)
        reasons += [direction.description for direction in diagnostics.unobservable]
        return reasons

    @property
    def robot_model_withheld(self) -> str | None:
        """Why a determined result does not go into the robot model unasked, or None.

        A ``model_mismatch`` warning (the whole-fit test failed: the data and the setup disagree)
        withholds every robot-model output (``--write-urdf``, ``--in-place``, ``--write-camera-yaml``,
        ``--write-xacro-args``, ``--write-tf-command``, ``--write-board-snippet``): they are written only
        with ``--accept-mismatch``, the user's word that the estimate is usable as it is. A result
        that is not :attr:`determined` writes nothing in any case.
        """
        if not self.determined:
            return None
        mismatch = [w for w in self.diagnostics.warnings if w.code == "model_mismatch"]
        if not mismatch:
            return None
        return ("the data and the setup disagree (model_mismatch: the residuals do not fit the noise model); "
                "fix the setup or the data, or pass --accept-mismatch to write the robot model anyway")

    @property
    def determined(self) -> bool:
        """True when the fit converged, may be right, and the data determine every direction of the camera."""
        diagnostics = self.diagnostics
        return diagnostics.converged and diagnostics.fit_rejected is None and not diagnostics.unobservable

    @property
    def isotropic_sigma_m(self) -> float | None:
        """The isotropic noise estimated from the residuals when the setup gave none (points), m."""
        return self.diagnostics.noise.get("isotropic_sigma_m")

    @property
    def inliers(self) -> np.ndarray:
        """Boolean mask (N,) of the measurements kept."""
        mask = np.ones(len(self.measurements), dtype=bool)
        mask[self.diagnostics.outliers] = False
        return mask

    @property
    def numbers(self) -> list[int]:
        """The number of each measurement as the summary prints it: the pose file number for
        hand-eye data, else the index from 0 in input order."""
        numbers = self.measurements.numbers
        return list(range(len(self.measurements))) if numbers is None else list(numbers)

    @property
    def outlier_numbers(self) -> list[int]:
        """The :attr:`numbers` of the measurements not trusted."""
        numbers = self.numbers
        return [numbers[i] for i in self.diagnostics.outliers]

    @property
    def hole_residuals(self) -> np.ndarray | None:
        """The contract's ``residuals_m``: hole residuals (N, 3), camera frame, m; None for hand-eye."""
        return self.diagnostics.residuals.get("hole_in_camera")

    @property
    def residual_rms_m(self) -> float:
        """RMS norm of the hole residuals of the measurements kept, m (hand-eye: of the target-pose
        residuals' translation)."""
        rows = self.hole_residuals
        if rows is None:
            rows = self.diagnostics.residuals["target_pose"][:, :3]
        kept = rows[self.inliers]
        return float(np.sqrt(np.mean(np.sum(kept**2, axis=1))))

    def shift_from_nominal(self) -> CameraShift | None:
        """How far the camera moved from ``camera_nominal``; None without a nominal camera."""
        if self.setup is None or not np.all(np.isfinite(self.setup.eMc_nominal)):
            return None
        return camera_shift(self.camera.aMb, self.setup)

    def tip_offsets(self) -> dict[str, float]:
        """The xacro arguments ``tip_offset_x/y/z``: calibrated tooltip minus ``tooltip_nominal`` (m)."""
        offset = self.tooltip.in_end_effector - self.setup.tooltip_nominal
        return {f"tip_offset_{axis}": float(v) for axis, v in zip("xyz", offset)}
