"""Eye-in-hand calibration from pose pairs (chessboard data): start, spread and hints.

Frames: ``b`` robot base, ``e`` end effector, ``c`` camera, ``o`` target (chessboard).
Data: ``bMe_i`` (robot) and ``cMo_i`` (camera) for poses ``i``. Unknowns: ``X = eMc`` and
the target in the base ``bMo``, with ``bMe_i @ X @ cMo_i == bMo`` for every pose. The
estimate itself is the target-pose block of :mod:`camtip.estimation.fused` over the one
solver; this module gives what is particular to pose pairs:

1. The closed form (AX = XB), the start of the solver. For each pair ``i < j``:
   ``A = inverse(bMe_j) @ bMe_i``, ``B = cMo_j @ inverse(cMo_i)`` satisfy ``A X = X B``.
   The rotation axes obey ``log(R_A) = R_X log(R_B)`` (Park and Martin, "Robot sensor
   calibration: solving AX = XB on the Euclidean group", IEEE T-RA 1994): ``R_X`` is the
   rotation that best maps the ``log(R_B)`` onto the ``log(R_A)``, and the translation solves
   ``(R_A - I) t_X = R_X t_B - t_A`` in least squares.
2. The spread (what ViSP prints): per pose, the translation (m, base frame) and rotation
   angle (rad) of ``bMe_i @ X @ cMo_i`` away from ``bMo``, and their RMS.
3. What the robot's motion leaves undetermined, in words an operator can act on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import se3

MIN_POSES = 3
MIN_MOTION_RAD = np.deg2rad(5.0)
"""Relative rotations below this carry little axis information (they are still used)."""
MIN_SINGULAR_VALUE = 1e-3
"""Of the stacked ``R_A - I`` (about the relative rotation angles, rad): below it a direction of
the translation is not determined by the closed form and is left at zero."""


@dataclass
class Spread:
    """How far each pose's target ``bMe_i @ eMc @ cMo_i`` lies from the estimated ``bMo``.

    Attributes
    ----------
    translation_m, rotation_rad : ndarray, shape (N,)
        Distance (m, base frame) and rotation angle (rad) per pose.
    """

    translation_m: np.ndarray
    rotation_rad: np.ndarray

    @property
    def translation_rms_m(self) -> float:
        return float(np.sqrt(np.mean(self.translation_m**2)))

    @property
    def rotation_rms_rad(self) -> float:
        return float(np.sqrt(np.mean(self.rotation_rad**2)))


MAX_ALL_PAIRS_POSES = 100
"""Up to this many poses the closed form and the motion hint use every pair ``i < j`` (4950 pairs at 100)."""
PAIR_STRIDES = 24
"""Above :data:`MAX_ALL_PAIRS_POSES`, each pose is paired with this many others: time and memory linear in N."""


def _pairs(count: int) -> tuple[np.ndarray, np.ndarray]:
    """The pose pairs ``(i, j)`` of the relative motions: all pairs up to :data:`MAX_ALL_PAIRS_POSES` poses.

    Beyond, every pose ``i`` with ``(i + s) mod N`` for :data:`PAIR_STRIDES` strides ``s`` spread
    geometrically from 1 to N // 2: neighbours (small motions of a recording) and far poses (large
    ones) alike, in a fixed order, ``PAIR_STRIDES * N`` pairs instead of N (N - 1) / 2.
    """
    if count <= MAX_ALL_PAIRS_POSES:
        return np.triu_indices(count, k=1)
    strides = np.unique(np.geomspace(1, count // 2, PAIR_STRIDES).round().astype(int))
    first = np.tile(np.arange(count), len(strides))
    return first, (first + np.repeat(strides, count)) % count


def closed_form(bMe: np.ndarray, cMo: np.ndarray) -> np.ndarray:
    """``eMc`` (4, 4) from the AX = XB pairs: rotation by axis alignment, translation by least squares.

    Parameters
    ----------
    bMe : ndarray, shape (N, 4, 4)
        End effector in the robot base.
    cMo : ndarray, shape (N, 4, 4)
        Target in the camera frame.
    """
    i, j = _pairs(len(bMe))
    a = se3.inverse(bMe[j]) @ bMe[i]
    b = cMo[j] @ se3.inverse(cMo[i])
    alpha, beta = se3.log_so3(a[:, :3, :3]), se3.log_so3(b[:, :3, :3])
    rotation = se3.nearest_rotation(alpha.T @ beta)
    lhs = (a[:, :3, :3] - np.eye(3)).reshape(-1, 3)
    rhs = (np.einsum("ij,nj->ni", rotation, b[:, :3, 3]) - a[:, :3, 3]).reshape(-1)
    # Directions that no relative rotation moves (singular values of R_A - I about the
    # rotation angle) are left at zero instead of being amplified from noise.
    u, values, vt = np.linalg.svd(lhs, full_matrices=False)
    inverse = np.divide(1.0, values, out=np.zeros_like(values), where=values > MIN_SINGULAR_VALUE)
    translation = vt.T @ (inverse * (u.T @ rhs))
    return se3.make_pose(rotation, translation)


def spread(bMe: np.ndarray, eMc: np.ndarray, cMo: np.ndarray, bMo: np.ndarray | None = None) -> Spread:
    """Per-pose distance and angle of the target away from ``bMo`` (their chordal mean by default)."""
    poses = bMe @ eMc @ cMo
    return Spread(*se3.pose_distances(poses, se3.mean_pose(poses) if bMo is None else bMo))


def motion_axes(bMe: np.ndarray) -> tuple[int, np.ndarray]:
    """How many independent rotation axes the robot's relative motions span, and the main one.

    Returns
    -------
    count : int
        0 (no motion above :data:`MIN_MOTION_RAD`), 1 (all about one axis) or 2 (at least two).
    axis_e : ndarray, shape (3,)
        The dominant rotation axis of the relative motions, end-effector frame (NaN for 0).
    """
    i, j = _pairs(len(bMe))
    relative = se3.log_so3(np.swapaxes(bMe[j, :3, :3], 1, 2) @ bMe[i, :3, :3])
    axes = relative[np.linalg.norm(relative, axis=1) > MIN_MOTION_RAD]
    if len(axes) == 0:
        return 0, np.full(3, np.nan)
    unit = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    _, values, vt = np.linalg.svd(unit, full_matrices=False)  # (P, 3): never the P x P basis
    second = values[1] / values[0] if len(values) > 1 else 0.0
    axis = vt[0] * (1.0 if vt[0][np.argmax(np.abs(vt[0]))] > 0 else -1.0)  # the solver's sign is arbitrary
    return (1 if second < 0.1 else 2), axis


def describe_motion(bMe: np.ndarray, frame: str = "end-effector") -> str:
    """The operator's hint for undetermined hand-eye directions, from the robot's motion.

    ``bMe`` (N, 4, 4) are the poses whose relative rotations carry the information: the end
    effector in the base for eye-in-hand; for eye-to-hand the base in the end effector
    (``eMb_i``), whose relative rotations have their axes in the robot base (``frame``).
    """
    count, axis = motion_axes(bMe)
    if count == 0:
        return (f"the robot poses are (nearly) identical, no rotation above {np.degrees(MIN_MOTION_RAD):.0f} deg "
                "between them: the camera translation is not determined at all (motions without rotation show "
                "the camera rotation at most) — take poses rotated about at least two different axes")
    if count == 1:
        text = "(" + ", ".join(f"{x:+.3f}" for x in axis) + ")"
        return (f"all rotations about one axis, {text} in the {frame} frame: the camera translation along "
                "that axis and its rotation about it are not determined — add poses rotated about another axis")
    return ("the rotations between the poses are too small or too few for the target-pose noise — "
            "take more poses, rotated further (20-40 deg) about different axes")
