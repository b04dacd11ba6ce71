"""Propagate the covariance of the twist ``xi`` to the parameters users read: pure math.

The estimate is ``eMc``, its error ``eMc_true = eMc @ exp(xi)`` with ``xi ~ N(0, C)``
(``xi = [v, w]`` in the camera frame). Translation, URDF rpy and quaternion of
``eMc @ exp(xi)`` are differentiated numerically at ``xi = 0`` (central differences,
step 1e-7) and ``C`` is mapped through that Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import se3

_STEP = 1e-7


@dataclass
class PoseParameters:
    """A pose as the numbers users copy, each with its 1-sigma.

    Attributes
    ----------
    translation, translation_std : ndarray, shape (3,)
        m, in the parent frame (the end-effector frame for ``eMc``).
    rpy, rpy_std : ndarray, shape (3,)
        URDF roll, pitch, yaw, rad.
    quaternion_xyzw, quaternion_std : ndarray, shape (4,)
    """

    translation: np.ndarray
    translation_std: np.ndarray
    rpy: np.ndarray
    rpy_std: np.ndarray
    quaternion_xyzw: np.ndarray
    quaternion_std: np.ndarray


def _parameters(aMb: np.ndarray) -> np.ndarray:
    return np.concatenate([aMb[:3, 3], se3.matrix_to_rpy(aMb[:3, :3]),
                           se3.matrix_to_quaternion(aMb[:3, :3])])


def pose_parameters(aMb: np.ndarray, covariance_xi: np.ndarray) -> PoseParameters:
    """Translation, rpy and quaternion of ``aMb`` with their standard deviations.

    Parameters
    ----------
    aMb : ndarray, shape (4, 4)
    covariance_xi : ndarray, shape (6, 6)
        Of the right perturbation ``xi = [v, w]`` (m, rad).
    """
    centre = _parameters(aMb)
    jacobian = np.empty((10, 6))
    for k in range(6):
        step = np.zeros(6)
        step[k] = _STEP
        plus, minus = _parameters(aMb @ se3.exp_se3(step)), _parameters(aMb @ se3.exp_se3(-step))
        delta = plus - minus
        delta[3:6] = (delta[3:6] + np.pi) % (2 * np.pi) - np.pi  # angles wrap
        jacobian[:, k] = delta / (2 * _STEP)
    std = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", jacobian, covariance_xi, jacobian), 0.0))
    return PoseParameters(centre[:3], std[:3], centre[3:6], std[3:6], centre[6:], std[6:])
