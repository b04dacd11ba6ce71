"""What the data do not determine: directions of ``xi`` the measurements barely inform.

A direction is *unobservable* (docs/formats.md, ``unobservable``) when the measurements carry less than a quarter
of the information the prior carries along it. With ``H`` the data information and
``Lambda`` the prior information (both 6x6 on ``xi``), the generalised eigenproblem
``H u = lambda Lambda u`` gives the ratio ``lambda`` per direction; ``lambda < 1/4`` means
the data alone would leave that direction more than twice as uncertain as the mounting
tolerance.

Each direction is a twist ``[v, w]`` in the camera frame (the right perturbation of
``eMc``), scaled to one prior standard deviation (``u^T Lambda u = 1``). For a technician
it is described as a screw in the end-effector frame: a rotation about an axis (a point
and a direction) or a translation along a direction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import se3

UNOBSERVABLE_RATIO = 0.25


@dataclass
class Direction:
    """One direction of ``xi`` that the data do not determine.

    Attributes
    ----------
    twist : ndarray, shape (6,)
        ``[v, w]`` in the camera frame, one prior standard deviation long.
    information_ratio : float
        Data information over prior information along it.
    kind : str
        ``"rotation"`` or ``"translation"``.
    axis_point_e, axis_direction_e : ndarray, shape (3,)
        For a rotation, a point of its axis and the unit axis, end-effector frame; for a
        translation, ``axis_point_e`` is NaN and ``axis_direction_e`` the unit direction.
    description : str
    """

    twist: np.ndarray
    information_ratio: float
    kind: str
    axis_point_e: np.ndarray
    axis_direction_e: np.ndarray
    description: str = ""


def information_ratios(data_information: np.ndarray, prior_information: np.ndarray):
    """Generalised eigenvalues (ascending) and eigenvectors (columns, ``u^T Lambda u = 1``)."""
    lower = np.linalg.cholesky(prior_information)
    lower_inv = np.linalg.inv(lower)
    whitened = lower_inv @ data_information @ lower_inv.T
    ratios, vectors = np.linalg.eigh(0.5 * (whitened + whitened.T))
    return ratios, lower_inv.T @ vectors


def _as_screw(twist_c: np.ndarray, eMc: np.ndarray, prior_information: np.ndarray):
    """Classify a camera-frame twist and express its axis in the end-effector frame."""
    v, w = twist_c[:3], twist_c[3:]
    rotation_share = w @ prior_information[3:, 3:] @ w
    translation_share = v @ prior_information[:3, :3] @ v
    eRc = eMc[:3, :3]
    if rotation_share >= 0.1 * translation_share and np.linalg.norm(w) > 0:
        point_c = np.cross(w, v) / (w @ w)
        return "rotation", se3.transform_points(eMc, point_c), eRc @ w / np.linalg.norm(w)
    return "translation", np.full(3, np.nan), eRc @ v / np.linalg.norm(v)


def _offset_layout(points_e: np.ndarray) -> tuple[str, np.ndarray]:
    """'point', 'line', 'plane' or 'volume' and the RMS extents (m) of the points."""
    centred = points_e - points_e.mean(axis=0)
    extents = np.linalg.svd(centred, compute_uv=False) / np.sqrt(max(len(points_e), 1))
    extents = np.pad(extents, (0, 3 - len(extents)))
    spread = int(np.sum(extents > 2e-3))  # 2 mm: twice the slider step
    return ["point", "line", "plane", "volume"][spread], extents


def _describe(direction: Direction, layout: str, extents: np.ndarray) -> str:
    ratio = f"(the data carry {direction.information_ratio:.0%} of the prior's information along it)"
    fmt = lambda a: "(" + ", ".join(f"{x:+.4f}" for x in a) + ")"  # noqa: E731
    if direction.kind == "translation":
        text = (f"translation of the camera along {fmt(direction.axis_direction_e)} in the "
                f"end-effector frame is not determined {ratio}")
    else:
        text = (f"rotation of the camera about the axis through {fmt(direction.axis_point_e)} m "
                f"along {fmt(direction.axis_direction_e)} in the end-effector frame is not "
                f"determined {ratio}")
    if layout == "point":
        text += (f": all offsets are nearly equal (RMS spread {1e3 * extents[0]:.1f} mm): the camera "
                 "rotation comes from the robot model, not from these data; only the tooltip is "
                 "calibrated — spread the offsets over several centimetres in 3D")
    elif layout == "line":
        text += ": the offsets lie on a line — spread them in a plane, better in 3D"
    elif layout == "plane":
        text += ": the offsets lie in a plane — spread them out of it too"
    else:
        text += (": the offsets are too close together for the localisation noise — spread them "
                 "further (the slider allows +-0.1 m) or take more measurements")
    return text


def unobservable_directions(
    data_information: np.ndarray,
    prior_information: np.ndarray,
    eMc: np.ndarray,
    points_e: np.ndarray,
    *,
    ratio: float = UNOBSERVABLE_RATIO,
) -> list[Direction]:
    """The directions of ``xi`` with data information below ``ratio`` times the prior's.

    Parameters
    ----------
    data_information, prior_information : ndarray, shape (6, 6)
        Information on ``xi`` (right perturbation of ``eMc``, ``[v, w]``, camera frame).
    eMc : ndarray, shape (4, 4)
        The estimate, to express the directions in the end-effector frame.
    points_e : ndarray, shape (N, 3)
        ``e_t + Delta_i`` of the measurements used, to say how the offsets are laid out.
    ratio : float
        The documented threshold, 1/4.

    Returns
    -------
    list of Direction
        Weakest first.
    """
    ratios, vectors = information_ratios(data_information, prior_information)
    layout, extents = _offset_layout(points_e)
    directions = []
    for value, vector in zip(ratios, vectors.T):
        if value >= ratio:
            continue
        largest = np.argmax(np.abs(vector))
        twist = vector * np.sign(vector[largest])
        kind, point, axis = _as_screw(twist, eMc, prior_information)
        direction = Direction(twist, float(max(value, 0.0)), kind, point, axis)
        direction.description = _describe(direction, layout, extents)
        directions.append(direction)
    return directions
