"""SE(3) helpers on numpy arrays: pure math, no I/O.

Conventions (the same everywhere in camtip, see ``docs/conventions.md``):

- ``aMb`` is a 4x4 homogeneous matrix, the pose of frame ``b`` in frame ``a``: a point
  ``p_b`` in ``b`` is ``aMb @ [p_b, 1]`` in ``a``, and frames cancel in
  ``aMc = aMb @ bMc``.
- A twist ``xi = [v, w]`` puts translation first, as pinocchio orders a motion; ``exp``
  maps it to SE(3) and ``log`` back. A small pose error is applied on the right:
  ``aMb_true = aMb_est @ exp(xi)`` (``xi`` is expressed in frame ``b``).
- Quaternions are ``[x, y, z, w]`` (the ROS tf order), returned with ``w >= 0``.
- ``rpy`` is the URDF convention ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
- Metres and radians.

pinocchio provides all of this too (``pin.exp6``, ``pin.log6``, ``pin.rpy``); camtip keeps
a numpy version so that ``camtip solve`` starts without importing pinocchio (about
60 ms), and the tests check every function here against pinocchio.
"""

from __future__ import annotations

import math

import numpy as np

_SMALL_ANGLE = 1e-6


def skew(w: np.ndarray) -> np.ndarray:
    """Cross-product matrix ``[w]x`` such that ``skew(w) @ p == cross(w, p)``.

    Parameters
    ----------
    w : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    w = np.asarray(w, dtype=float)
    if w.shape == (3,):
        x, y, z = w.tolist()
        return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    out = np.zeros(w.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def make_pose(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Stack a rotation (..., 3, 3) and a translation (..., 3) into poses (..., 4, 4)."""
    rotation = np.asarray(rotation, dtype=float)
    translation = np.asarray(translation, dtype=float)
    out = np.zeros(np.broadcast_shapes(rotation.shape[:-2], translation.shape[:-1]) + (4, 4))
    out[..., :3, :3] = rotation
    out[..., :3, 3] = translation
    out[..., 3, 3] = 1.0
    return out


def inverse(aMb: np.ndarray) -> np.ndarray:
    """Inverse pose: ``inverse(aMb)`` is ``bMa``. Shape (..., 4, 4)."""
    aMb = np.asarray(aMb, dtype=float)
    if aMb.shape == (4, 4):  # the solver's hot path: no batch machinery
        out = np.zeros((4, 4))
        rotation_t = aMb[:3, :3].T
        out[:3, :3] = rotation_t
        out[:3, 3] = -(rotation_t @ aMb[:3, 3])
        out[3, 3] = 1.0
        return out
    rotation_t = np.swapaxes(aMb[..., :3, :3], -1, -2)
    return make_pose(rotation_t, -np.einsum("...ij,...j->...i", rotation_t, aMb[..., :3, 3]))


def transform_points(aMb: np.ndarray, p_b: np.ndarray) -> np.ndarray:
    """Map points of frame ``b`` into frame ``a``.

    Parameters
    ----------
    aMb : ndarray, shape (..., 4, 4)
    p_b : ndarray, shape (..., 3)

    Returns
    -------
    p_a : ndarray, shape (..., 3)
    """
    aMb = np.asarray(aMb, dtype=float)
    if aMb.shape == (4, 4) and np.ndim(p_b) == 2:  # one pose, many points: one BLAS product
        return np.asarray(p_b, dtype=float) @ np.ascontiguousarray(aMb[:3, :3].T) + aMb[:3, 3]
    return np.einsum("...ij,...j->...i", aMb[..., :3, :3], p_b) + aMb[..., :3, 3]


def exp_so3(w: np.ndarray) -> np.ndarray:
    """Rotation matrix of the rotation vector ``w`` (axis times angle, rad). (..., 3) -> (..., 3, 3)."""
    w = np.asarray(w, dtype=float)
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    k = skew(w)
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, 2.0 * np.sin(0.5 * safe) ** 2 / safe**2)  # 1 - cos cancels
    return np.eye(3) + a * k + b * (k @ k)


def log_so3(rotation: np.ndarray) -> np.ndarray:
    """Rotation vector (axis times angle in [0, pi]) of rotation matrices (..., 3, 3) -> (..., 3)."""
    rotation = np.asarray(rotation, dtype=float)
    if rotation.shape == (3, 3):
        return _log_so3_single(rotation)
    m = rotation
    axis = np.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], axis=-1)
    sine2 = np.linalg.norm(axis, axis=-1)  # 2 sin(angle)
    cosine = 0.5 * (m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2] - 1.0)
    angle = np.arctan2(sine2, 2.0 * cosine)
    small = sine2 < 1e-12
    out = axis * np.where(small, 0.5, angle / np.where(small, 1.0, sine2))[..., None]
    near_pi = cosine <= -0.99  # there the axis form loses precision; the quaternion form does not
    if np.any(near_pi):
        out[near_pi] = _log_so3_quaternion(m[near_pi])
    return out


def _log_so3_quaternion(rotation: np.ndarray) -> np.ndarray:
    """:func:`log_so3` through the quaternion, well conditioned at every angle, pi included."""
    q = matrix_to_quaternion(rotation)
    vector_norm = np.linalg.norm(q[..., :3], axis=-1)
    angle = 2.0 * np.arctan2(vector_norm, q[..., 3])
    small = vector_norm < 1e-12
    scale = np.where(small, 2.0, angle / np.where(small, 1.0, vector_norm))
    return q[..., :3] * scale[..., None]


def _log_so3_single(m: np.ndarray) -> np.ndarray:
    """:func:`log_so3` of one matrix without the batch machinery (the solver's hot path)."""
    axis = np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])
    sine2 = float(np.sqrt(axis @ axis))  # 2 sin(angle)
    cosine = 0.5 * (m[0, 0] + m[1, 1] + m[2, 2] - 1.0)
    if cosine > -0.99:
        angle = np.arctan2(sine2, 2.0 * cosine)
        return axis * (0.5 if sine2 < 1e-12 else angle / sine2)
    return _log_so3_quaternion(m[None])[0]  # near pi: the quaternion form is well conditioned


def _v_matrix(w: np.ndarray) -> np.ndarray:
    """Left Jacobian of SO(3): the matrix ``V`` with ``exp([v, w]).t = V @ v``."""
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    k = skew(w)
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    b = np.where(small, 0.5 - theta**2 / 24.0, 2.0 * np.sin(0.5 * safe) ** 2 / safe**2)
    t2 = theta**2
    series = 1.0 / 6.0 - t2 / 120.0 + t2**2 / 5040.0 - t2**3 / 362880.0
    c = np.where(t2 < _SERIES_THETA2, series, (safe - np.sin(safe)) / safe**3)
    return np.eye(3) + b * k + c * (k @ k)


def exp_se3(xi: np.ndarray) -> np.ndarray:
    """Pose of the twist ``xi = [v, w]`` (translation first). (..., 6) -> (..., 4, 4)."""
    xi = np.asarray(xi, dtype=float)
    if xi.shape == (6,):
        return _exp_se3_single(xi)
    v, w = xi[..., :3], xi[..., 3:]
    return make_pose(exp_so3(w), np.einsum("...ij,...j->...i", _v_matrix(w), v))


_SERIES_THETA2 = 1e-2
"""Below this squared angle, ``(t - sin t) / t^3`` and the ``V^-1`` coefficient use their
series (to 1e-16); above it their cancellation costs at most ~1e-14."""


def _so3_coefficients(theta2: float) -> tuple[float, float, float]:
    """``sin(t)/t``, ``(1-cos(t))/t^2``, ``(t-sin(t))/t^3`` at ``t = sqrt(theta2)``, without cancellation."""
    if theta2 < _SMALL_ANGLE**2:
        return 1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0
    theta = math.sqrt(theta2)
    sine, half_sine = math.sin(theta), math.sin(0.5 * theta)
    if theta2 < _SERIES_THETA2:
        c = 1.0 / 6.0 - theta2 / 120.0 + theta2**2 / 5040.0 - theta2**3 / 362880.0
    else:
        c = (theta - sine) / (theta2 * theta)
    return sine / theta, 2.0 * half_sine * half_sine / theta2, c


def _exp_se3_single(xi: np.ndarray) -> np.ndarray:
    """:func:`exp_se3` of one twist in scalar arithmetic (the solver calls it every step).

    With ``K = [w]x``, ``K^2 = w w^T - |w|^2 I``: ``R = I + a K + b K^2`` and
    ``t = (I + b K + c K^2) v``.
    """
    v0, v1, v2, x, y, z = (float(value) for value in xi)
    theta2 = x * x + y * y + z * z
    a, b, c = _so3_coefficients(theta2)
    # K^2 entries
    xx, yy, zz = x * x - theta2, y * y - theta2, z * z - theta2
    xy, xz, yz = x * y, x * z, y * z
    rotation = [[1.0 + b * xx, -a * z + b * xy, a * y + b * xz],
                [a * z + b * xy, 1.0 + b * yy, -a * x + b * yz],
                [-a * y + b * xz, a * x + b * yz, 1.0 + b * zz]]
    v_matrix = [[1.0 + c * xx, -b * z + c * xy, b * y + c * xz],
                [b * z + c * xy, 1.0 + c * yy, -b * x + c * yz],
                [-b * y + c * xz, b * x + c * yz, 1.0 + c * zz]]
    translation = [row[0] * v0 + row[1] * v1 + row[2] * v2 for row in v_matrix]
    return np.array([rotation[0] + [translation[0]], rotation[1] + [translation[1]],
                     rotation[2] + [translation[2]], [0.0, 0.0, 0.0, 1.0]])


def log_se3(aMb: np.ndarray) -> np.ndarray:
    """Twist ``[v, w]`` with ``exp_se3(log_se3(aMb)) == aMb``. (..., 4, 4) -> (..., 6)."""
    aMb = np.asarray(aMb, dtype=float)
    w = log_so3(aMb[..., :3, :3])
    if aMb.shape == (4, 4):
        return np.concatenate([_v_inverse_apply_single(w, aMb[:3, 3]), w])
    v = np.linalg.solve(_v_matrix(w), aMb[..., :3, 3][..., None])[..., 0]
    return np.concatenate([v, w], axis=-1)


def _v_inverse_apply_single(w: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``V(w)^-1 @ t`` for one rotation vector ``w`` of angle <= pi, in closed form.

    ``V^-1 = I - K/2 + d K^2`` with ``d = (1 - a / (2 b)) / theta^2`` (``a``, ``b`` of
    :func:`_so3_coefficients`; its series below ``_SERIES_THETA2``), and
    ``K^2 t = w (w . t) - theta^2 t``.
    """
    x, y, z = w.tolist()
    t0, t1, t2 = t.tolist()
    theta2 = x * x + y * y + z * z
    if theta2 < _SERIES_THETA2:
        d = 1.0 / 12.0 + theta2 / 720.0 + theta2**2 / 30240.0 + theta2**3 / 1209600.0
    else:
        a, b, _ = _so3_coefficients(theta2)
        d = (1.0 - a / (2.0 * b)) / theta2
    dot = x * t0 + y * t1 + z * t2
    return np.array([t0 - 0.5 * (y * t2 - z * t1) + d * (x * dot - theta2 * t0),
                     t1 - 0.5 * (z * t0 - x * t2) + d * (y * dot - theta2 * t1),
                     t2 - 0.5 * (x * t1 - y * t0) + d * (z * dot - theta2 * t2)])


def quaternion_to_matrix(q_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions ``[x, y, z, w]``. (..., 4) -> (..., 3, 3).

    The quaternion is normalised first; checking that it is close to unit length is the
    caller's job (see :func:`check_quaternion`).
    """
    q = np.asarray(q_xyzw, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - z * w)
    out[..., 0, 2] = 2 * (x * z + y * w)
    out[..., 1, 0] = 2 * (x * y + z * w)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - x * w)
    out[..., 2, 0] = 2 * (x * z - y * w)
    out[..., 2, 1] = 2 * (y * z + x * w)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def matrix_to_quaternion(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternions ``[x, y, z, w]`` with ``w >= 0`` of rotation matrices (..., 3, 3)."""
    m = np.asarray(rotation, dtype=float)
    trace = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    # Four algebraically equal forms; each row takes the one with the largest pivot.
    candidates = np.stack(
        [
            np.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0],
                      m[..., 1, 0] - m[..., 0, 1], 1 + trace], axis=-1),
            np.stack([1 + 2 * m[..., 0, 0] - trace, m[..., 0, 1] + m[..., 1, 0],
                      m[..., 0, 2] + m[..., 2, 0], m[..., 2, 1] - m[..., 1, 2]], axis=-1),
            np.stack([m[..., 0, 1] + m[..., 1, 0], 1 + 2 * m[..., 1, 1] - trace,
                      m[..., 1, 2] + m[..., 2, 1], m[..., 0, 2] - m[..., 2, 0]], axis=-1),
            np.stack([m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1],
                      1 + 2 * m[..., 2, 2] - trace, m[..., 1, 0] - m[..., 0, 1]], axis=-1),
        ],
        axis=-2,
    )
    pivots = np.stack([candidates[..., 0, 3], candidates[..., 1, 0],
                       candidates[..., 2, 1], candidates[..., 3, 2]], axis=-1)
    best = np.argmax(pivots, axis=-1)
    q = np.take_along_axis(candidates, best[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0, -q, q)


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """Rotation ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (URDF) of ``[roll, pitch, yaw]``. (..., 3) -> (..., 3, 3)."""
    rpy = np.asarray(rpy, dtype=float)
    rx = exp_so3(rpy[..., 0:1] * np.array([1.0, 0.0, 0.0]))
    ry = exp_so3(rpy[..., 1:2] * np.array([0.0, 1.0, 0.0]))
    rz = exp_so3(rpy[..., 2:3] * np.array([0.0, 0.0, 1.0]))
    return rz @ ry @ rx


def matrix_to_rpy(rotation: np.ndarray) -> np.ndarray:
    """URDF ``[roll, pitch, yaw]`` of rotation matrices, pitch in [-pi/2, pi/2]. (..., 3, 3) -> (..., 3)."""
    m = np.asarray(rotation, dtype=float)
    pitch = np.arctan2(-m[..., 2, 0], np.hypot(m[..., 0, 0], m[..., 1, 0]))
    roll = np.arctan2(m[..., 2, 1], m[..., 2, 2])
    yaw = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    gimbal = np.hypot(m[..., 0, 0], m[..., 1, 0]) < 1e-9
    # At gimbal lock only roll - yaw (or roll + yaw) is defined: put it all in roll.
    roll = np.where(gimbal, np.arctan2(-m[..., 1, 2], m[..., 1, 1]), roll)
    yaw = np.where(gimbal, 0.0, yaw)
    return np.stack([roll, pitch, yaw], axis=-1)


def pose_from_translation_quaternion(translation: np.ndarray, q_xyzw: np.ndarray) -> np.ndarray:
    """Poses (..., 4, 4) from translations (..., 3) and quaternions ``[x, y, z, w]`` (..., 4)."""
    return make_pose(quaternion_to_matrix(q_xyzw), translation)


def rotation_angle(rotation: np.ndarray) -> np.ndarray:
    """Angle in [0, pi] of rotation matrices (..., 3, 3)."""
    return np.linalg.norm(log_so3(rotation), axis=-1)


def check_quaternion(q_xyzw: np.ndarray, *, tolerance: float = 1e-3) -> np.ndarray:
    """Validate quaternions ``[x, y, z, w]`` and return them normalised.

    Raises
    ------
    ValueError
        If the shape is not (..., 4), a value is not finite, or a norm differs from 1 by
        more than ``tolerance``; the message says what was expected and what was found.
    """
    q = np.asarray(q_xyzw, dtype=float)
    if q.shape[-1:] != (4,):
        raise ValueError(f"expected a quaternion of 4 values [x, y, z, w], got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"expected finite quaternion values, got {q.tolist()}")
    norms = np.linalg.norm(q, axis=-1)
    worst = float(np.max(np.abs(norms - 1.0))) if norms.size else 0.0
    if worst > tolerance:
        raise ValueError(
            f"expected a unit quaternion (|q| within {tolerance} of 1), got |q| = "
            f"{float(norms.flat[np.argmax(np.abs(norms - 1.0))]):.6g}"
        )
    return q / norms[..., None]


def check_pose(aMb: np.ndarray, *, tolerance: float = 1e-6) -> np.ndarray:
    """Validate homogeneous poses (..., 4, 4): orthonormal rotation, det +1, last row 0 0 0 1.

    Raises
    ------
    ValueError
        Saying what was expected and what was found.
    """
    aMb = np.asarray(aMb, dtype=float)
    if aMb.shape[-2:] != (4, 4):
        raise ValueError(f"expected a 4x4 pose, got shape {aMb.shape}")
    if not np.all(np.isfinite(aMb)):
        raise ValueError("expected finite pose values, got NaN or infinity")
    rotation = aMb[..., :3, :3]
    orthogonality = np.abs(rotation @ np.swapaxes(rotation, -1, -2) - np.eye(3)).max()
    if orthogonality > tolerance:
        raise ValueError(f"expected an orthonormal rotation (R R^T = I), got an error of {orthogonality:.3g}")
    if np.any(np.linalg.det(rotation) < 0):
        raise ValueError("expected a rotation with determinant +1, got a reflection")
    if np.abs(aMb[..., 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max() > tolerance:
        raise ValueError("expected a last row of 0 0 0 1")
    return aMb


def adjoint(aMb: np.ndarray) -> np.ndarray:
    """Adjoints (..., 6, 6) of poses (..., 4, 4) for twists ``[v, w]``.

    ``aMb @ exp(xi) == exp(adjoint(aMb) @ xi) @ aMb``: a twist in frame ``b`` seen in frame
    ``a``. The matrix is ``[[R, [t]x R], [0, R]]`` with ``R, t`` the rotation and
    translation of ``aMb`` (pinocchio's ``SE3.action``).
    """
    aMb = np.asarray(aMb, dtype=float)
    rotation, translation = aMb[..., :3, :3], aMb[..., :3, 3]
    out = np.zeros(aMb.shape[:-2] + (6, 6))
    out[..., :3, :3] = out[..., 3:, 3:] = rotation
    out[..., :3, 3:] = skew(translation) @ rotation
    return out


def point_jacobian(rotation: np.ndarray, points_b: np.ndarray) -> np.ndarray:
    """Jacobians of ``aMb @ exp(xi) @ p_b`` w.r.t. the right twist ``xi`` at ``xi = 0``.

    ``d(aMb exp(xi) p_b) / d xi = aRb [I, -[p_b]x]``: a point fixed in frame ``b`` moved by
    a right perturbation ``xi = [v, w]`` of the pose (``xi`` in frame ``b``, m and rad).

    Parameters
    ----------
    rotation : array_like, shape (..., 3, 3)
        ``aRb``, the rotation of ``aMb``.
    points_b : array_like, shape (..., 3)
        ``p_b``, the points in frame ``b``, m; broadcast against ``rotation``.

    Returns
    -------
    ndarray, shape (..., 3, 6)
        Rows in frame ``a`` (m); columns ``[v, w]`` (m per m, m per rad).
    """
    rotation = np.asarray(rotation, dtype=float)
    points_b = np.asarray(points_b, dtype=float)
    out = np.empty(np.broadcast_shapes(rotation.shape[:-2], points_b.shape[:-1]) + (3, 6))
    out[..., :3] = rotation
    out[..., 3:] = rotation @ -skew(points_b)
    return out


def inverse_point_jacobian(points_b: np.ndarray) -> np.ndarray:
    """Jacobians of ``inverse(aMb @ exp(xi)) @ p_a`` w.r.t. the right twist ``xi`` at ``xi = 0``.

    ``inverse(aMb exp(xi)) p_a = exp(-xi) q_b`` with ``q_b = inverse(aMb) @ p_a``, so the
    Jacobian is ``[-I, [q_b]x]``: a point fixed in frame ``a`` seen from a perturbed frame
    ``b`` (``xi = [v, w]`` in frame ``b``, m and rad).

    Parameters
    ----------
    points_b : array_like, shape (..., 3)
        ``q_b = inverse(aMb) @ p_a``, the points in frame ``b`` at ``xi = 0``, m.

    Returns
    -------
    ndarray, shape (..., 3, 6)
        Rows in frame ``b`` (m); columns ``[v, w]``.
    """
    points_b = np.asarray(points_b, dtype=float)
    out = np.empty(points_b.shape[:-1] + (3, 6))
    out[..., :3] = -np.eye(3)
    out[..., 3:] = skew(points_b)
    return out


def point_covariance(aMb: np.ndarray, covariance_xi: np.ndarray, points_b: np.ndarray,
                     covariance_b: np.ndarray) -> np.ndarray:
    """Covariances of ``aMb @ exp(xi) @ (p_b + n)`` in frame ``a``, to first order: ``J C J^T + R N R^T``.

    ``J`` is :func:`point_jacobian` and ``R`` the rotation of ``aMb``; the pose error ``xi``
    and the point noise ``n`` are independent.

    Parameters
    ----------
    aMb : array_like, shape (4, 4)
        The pose, at ``xi = 0``.
    covariance_xi : array_like, shape (6, 6)
        ``C``, of the right twist ``xi = [v, w]`` (frame ``b``, m and rad).
    points_b : array_like, shape (..., 3)
        ``p_b``, frame ``b``, m.
    covariance_b : array_like, shape (..., 3, 3)
        ``N``, of the noise ``n`` of each point, frame ``b``, m^2.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Frame ``a``, m^2.
    """
    rotation = np.asarray(aMb, dtype=float)[:3, :3]
    jacobian = point_jacobian(rotation, points_b)
    return (jacobian @ np.asarray(covariance_xi, dtype=float) @ np.swapaxes(jacobian, -1, -2)
            + rotation @ np.asarray(covariance_b, dtype=float) @ rotation.T)


def covariances_in_parent(aMb: np.ndarray, covariance_xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Covariances of the translation and the rotation of ``aMb @ exp(xi)``, both in frame ``a``.

    To first order ``aMb exp(xi)`` moves by ``aRb v`` and turns by ``aRb w`` (``exp(aRb w) aRb``).

    Parameters
    ----------
    aMb : array_like, shape (4, 4)
    covariance_xi : array_like, shape (6, 6)
        Of the right twist ``xi = [v, w]`` (frame ``b``, m and rad).

    Returns
    -------
    translation : ndarray, shape (3, 3)
        m^2, frame ``a``.
    rotation : ndarray, shape (3, 3)
        rad^2, about the axes of frame ``a``.
    """
    rotation = np.asarray(aMb, dtype=float)[:3, :3]
    covariance_xi = np.asarray(covariance_xi, dtype=float)
    return rotation @ covariance_xi[:3, :3] @ rotation.T, rotation @ covariance_xi[3:, 3:] @ rotation.T


_EYE6 = np.eye(6)


def right_jacobian_inverse(xi: np.ndarray) -> np.ndarray:
    """Inverse right Jacobians (..., 6, 6) of SE(3) at twists ``[v, w]`` (..., 6).

    ``log(exp(xi) @ exp(d)) = xi + Jr^-1(xi) d + O(|d|^2)``. The series
    ``I + ad/2 + ad^2/12 - ad^4/720`` (``ad`` the adjoint of the twist) is exact to
    ``|xi|^5 / 720``, ample for the small residuals and prior errors it serves; see
    Barfoot, *State Estimation for Robotics* (2017), section 7.1.5, or Sola, Deray and
    Atchuthan, *A micro Lie theory for state estimation in robotics* (2018), appendix D.
    """
    xi = np.asarray(xi, dtype=float)
    if xi.shape == (6,):  # one twist (the prior's, every solver step): the matrix in one literal
        a, b, c, x, y, z = xi.tolist()
        ad = np.array([[0.0, -z, y, 0.0, -c, b], [z, 0.0, -x, c, 0.0, -a], [-y, x, 0.0, -b, a, 0.0],
                       [0.0, 0.0, 0.0, 0.0, -z, y], [0.0, 0.0, 0.0, z, 0.0, -x], [0.0, 0.0, 0.0, -y, x, 0.0]])
    else:
        ad = np.zeros(xi.shape[:-1] + (6, 6))
        ad[..., :3, :3] = ad[..., 3:, 3:] = skew(xi[..., 3:])
        ad[..., :3, 3:] = skew(xi[..., :3])
    ad2 = ad @ ad
    return _EYE6 + 0.5 * ad + ad2 / 12.0 - ad2 @ ad2 / 720.0


def nearest_rotation(matrix: np.ndarray) -> np.ndarray:
    """The rotation (3, 3) nearest a 3x3 matrix in the Frobenius norm (SVD, det +1).

    Serves the chordal mean of rotations, Kabsch/Umeyama point registration (pass the
    cross-covariance ``sum_i a_i b_i^T``: the result maps the ``b`` onto the ``a``) and the
    rotation of Park and Martin's hand-eye closed form.
    """
    u, _, vt = np.linalg.svd(np.asarray(matrix, dtype=float))
    sign = np.sign(np.linalg.det(u @ vt)) or 1.0
    return u @ np.diag([1.0, 1.0, sign]) @ vt


def pose_distances(poses: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) and rotation angle (rad) of each pose (N, 4, 4) away from a pose (4, 4)."""
    poses = np.asarray(poses, dtype=float)
    distance = np.linalg.norm(poses[:, :3, 3] - reference[:3, 3], axis=1)
    return distance, rotation_angle(reference[:3, :3].T @ poses[:, :3, :3])


def mean_pose(poses: np.ndarray) -> np.ndarray:
    """Chordal mean of poses (N, 4, 4): mean translation, rotation nearest the mean matrix."""
    poses = np.asarray(poses, dtype=float)
    return make_pose(nearest_rotation(poses[:, :3, :3].mean(axis=0)), poses[:, :3, 3].mean(axis=0))
