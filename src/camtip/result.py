"""The one result of every calibration: pose estimates with covariances, and diagnostics.

``camtip solve`` (points only or fused with robot poses) and ``camtip handeye`` return the
same :class:`CalibrationResult`; :mod:`camtip.io.result_json` serialises it and
:mod:`camtip.report.summary` prints it. Conventions: ``aMb`` is the pose of frame ``b`` in
frame ``a`` (m); a covariance is of the right twist ``[v, w]``, ``aMb_true = aMb @ exp(xi)``
(m, rad), in frame ``b`` (``docs/conventions.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .estimation.observability import Direction
from .estimation.tooltip import TooltipEstimate
from .model import Measurements, Setup


class CalibrationWarning(str):
    """A warning: its text (a ``str``, printable and comparable as before) and a ``code``.

    Codes let a caller filter: ``[w for w in result.warnings if w.code != "input"]``.
    ``input`` (the readers), ``setup``, ``gross_errors``, ``outlier_share``,
    ``few_measurements``, ``iteration_cap``, ``noise_estimated``, ``noise_model``,
    ``camera_shift``, ``tooltip_disagreement``, ``tooltip_spread``, ``unobservable``,
    ``camera_uncertain``, ``start_far``, ``images``.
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
        Frame names, e.g. ``"end_effector"`` and ``"camera"``.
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
class PartInBase:
    """The target pose in the robot base found from robot poses.

    Attributes
    ----------
    bMo : ndarray, shape (4, 4)
        Pose of the part (or chessboard) frame ``o`` in the robot base ``b``, m.
    covariance : ndarray, shape (6, 6)
        Of ``eta = [v, w]`` in ``bMo_true = bMo @ exp(eta)`` (target frame, m, rad).
    cross_covariance : ndarray, shape (6, 6)
        ``E[xi eta^T]`` with the camera's ``xi``.
    """

    bMo: np.ndarray
    covariance: np.ndarray
    cross_covariance: np.ndarray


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
        Its degrees of freedom (rows of one measurement).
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
        The noise model used, with ``estimated`` True when it came from the residuals.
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
    fit_rejected: str | None = None
    """Why the fit cannot be right (not converged, or far from the nominal with the whole-fit test
    failing), in one sentence; None when it may be trusted."""


@dataclass
class CalibrationResult:
    """What a calibration found, with its uncertainty and what it could not determine.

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
    target : PartInBase or None
        With robot poses: the part (or chessboard) in the robot base.
    spread : camtip.estimation.handeye.Spread or None
        With robot poses: per measurement, the target ``bMe_i eMc cMo_i`` away from ``bMo``.
    start_eMc : ndarray, shape (4, 4), or None
        The closed-form start of a hand-eye calibration.
    cross_validation : camtip.validation.CrossValidation or None
        When leave-one-out was asked for.
    images : camtip.io.image_folder.ImageFolder or None
        Hand-eye from images: every image file's record and the usable views.
    """

    kind: str
    camera: PoseEstimate
    diagnostics: Diagnostics
    measurements: Measurements
    setup: Setup | None
    tooltip: TooltipEstimate | None = None
    target: PartInBase | None = None
    spread: object | None = None
    start_eMc: np.ndarray | None = None
    cross_validation: object | None = None
    images: object | None = None
    setup_points: list[PointEstimate] = field(default_factory=list)

    # The estimate and the diagnostics under the names of camtip 0.1.
    @property
    def eMc(self) -> np.ndarray:
        """Pose of the camera in the end-effector frame (4x4, m)."""
        return self.camera.aMb

    @eMc.setter
    def eMc(self, value: np.ndarray) -> None:
        self.camera.aMb = value

    @property
    def covariance(self) -> np.ndarray:
        """Covariance of ``xi = [v, w]`` in ``eMc_true = eMc @ exp(xi)`` (camera frame, m, rad)."""
        return self.camera.covariance

    @covariance.setter
    def covariance(self, value: np.ndarray) -> None:
        self.camera.covariance = value

    @property
    def std(self) -> np.ndarray:
        """1-sigma of ``xi`` (6,): translation (m) then rotation (rad), camera frame."""
        return self.camera.std

    @property
    def part_in_base(self) -> PartInBase | None:
        return self.target

    @property
    def residuals(self) -> np.ndarray:
        """The contract's ``residuals_m``: hole residuals (N, 3), camera frame; target-pose ones for hand-eye."""
        residuals = self.diagnostics.residuals
        return residuals["hole_in_camera"] if "hole_in_camera" in residuals else residuals["target_pose"]

    @property
    def fused_residuals(self) -> np.ndarray | None:
        """With robot poses and holes: ``[target_pose, hole_in_base]`` (N, 9)."""
        residuals = self.diagnostics.residuals
        if "hole_in_base" not in residuals:
            return None
        return np.concatenate([residuals["target_pose"], residuals["hole_in_base"]], axis=1)

    @property
    def mahalanobis2(self) -> np.ndarray:
        return self.diagnostics.mahalanobis2

    @property
    def outliers(self) -> list[int]:
        return self.diagnostics.outliers

    @property
    def unobservable(self) -> list[Direction]:
        return self.diagnostics.unobservable

    @property
    def warnings(self) -> list[CalibrationWarning]:
        return self.diagnostics.warnings

    @property
    def outlier_dof(self) -> int:
        return self.diagnostics.outlier_dof

    @property
    def outlier_threshold(self) -> float:
        return self.diagnostics.outlier_threshold

    @property
    def iterations(self) -> int:
        return self.diagnostics.iterations

    @property
    def data_information(self) -> np.ndarray:
        return self.diagnostics.data_information

    @property
    def prior_information(self) -> np.ndarray:
        return self.diagnostics.prior_information

    @property
    def noise_sigma_m(self) -> float | None:
        """The isotropic noise estimated from the residuals when the setup gave none (points only)."""
        return self.diagnostics.noise.get("isotropic_sigma_m")

    @property
    def determined(self) -> bool:
        """True when the data determine every direction of the camera pose."""
        return not self.diagnostics.unobservable

    @property
    def inliers(self) -> np.ndarray:
        """Boolean mask (N,) of the measurements kept."""
        mask = np.ones(len(self.measurements), dtype=bool)
        mask[self.outliers] = False
        return mask

    @property
    def residual_rms_m(self) -> float:
        """RMS norm of the hole residuals of the measurements kept, m (translation part for hand-eye)."""
        kept = self.residuals[self.inliers][:, :3]
        return float(np.sqrt(np.mean(np.sum(kept**2, axis=1))))

    @property
    def tooltip_in_camera(self) -> np.ndarray:
        """The mean of the measured holes (the published procedure's tooltip), camera frame, m."""
        return self.tooltip.in_camera
