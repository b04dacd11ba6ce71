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

The directions below the threshold span the *undetermined subspace*. When it has two or
more dimensions (hand-eye turns all about one axis: the translation along the axis and
the rotation about it) the eigenvectors inside it are arbitrary mixtures that depend on
the eigen-solver, so :func:`unobservable_directions` reports a canonical basis of the
subspace instead, the same on every machine: first the pure translations it contains, then
rotations (see there for the rule).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import se3
from .solver import schur_complement

UNOBSERVABLE_RATIO = 0.25
ROTATION_INDICES = np.arange(3, 6)  # where w sits in a twist [v, w]
# A direction counts as a translation when the rotation in it is less than 1/11 of its
# squared length in the prior metric (its rotation information below a tenth of its
# translation information): the Lambda-angle to the pure translations below 17.5 deg.
TRANSLATION_SHARE = 1.0 / 11.0
# Ratios closer than this inside a part form one cluster, whose eigenvectors are arbitrary
# mixtures (an exact null space): it gets the canonical basis of the end-effector axes.
CLUSTER_GAP = 1e-3
# Canonical basis: a candidate axis is taken when its remaining projection is at least this
# share of the longest remaining one (exact ties go to the first axis, x before y before z).
PIVOT_SHARE = 0.5


@dataclass
class Direction:
    """One direction of ``xi`` that the data do not determine.

    Attributes
    ----------
    twist : ndarray, shape (6,)
        ``[v, w]`` in the camera frame, one prior standard deviation long.
    information_ratio : float
        Data information over prior information along it (``u^T H u / u^T Lambda u``).
    kind : str
        ``"translation"`` (rotation share below :data:`TRANSLATION_SHARE`) or ``"rotation"``.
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


def _rotation_metric(prior_information: np.ndarray) -> np.ndarray:
    """``S_w`` (3x3): ``w^T S_w w`` is the squared Lambda-distance of ``[v, w]`` to the pure translations.

    The Schur complement ``Lambda_ww - Lambda_wv Lambda_vv^-1 Lambda_vw``; ``Lambda_ww`` when
    the prior does not couple translation and rotation.
    """
    return schur_complement(prior_information, ROTATION_INDICES, rest_invertible=True)


def _split(basis: np.ndarray, prior_information: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split a Lambda-orthonormal basis (6, k) into translations (6, t) and rotations (6, k - t).

    The rotation share of ``u = basis @ a`` (``|a| = 1``) is ``a^T Q a`` with
    ``Q = W^T S_w W`` (``W`` the rotation rows of ``basis``); the eigenvectors of ``Q`` below
    :data:`TRANSLATION_SHARE` span the translations, the others (Lambda-orthogonal to them)
    the rotations. Only the two subspaces are used, not the eigenvectors.
    """
    rotation = basis[3:]
    shares, coefficients = np.linalg.eigh(rotation.T @ _rotation_metric(prior_information) @ rotation)
    is_translation = shares < TRANSLATION_SHARE
    return basis @ coefficients[:, is_translation], basis @ coefficients[:, ~is_translation]


def _candidates(eMc: np.ndarray, prior_information: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lambda-unit twists (6, 3) each: translations along and rotations about the end-effector axes.

    A rotation candidate is the pure rotation made Lambda-orthogonal to the translations
    (``v = -Lambda_vv^-1 Lambda_vw w``; ``v = 0`` for an uncoupled prior).
    """
    axes_c = eMc[:3, :3].T  # column j: end-effector axis j in the camera frame
    translations = np.vstack([axes_c, np.zeros((3, 3))])
    rotations = np.vstack([-np.linalg.solve(prior_information[:3, :3], prior_information[:3, 3:] @ axes_c), axes_c])
    unit = lambda c: c / np.sqrt(np.einsum("ij,ik,kj->j", c, prior_information, c))  # noqa: E731
    return unit(translations), unit(rotations)


def _canonical_basis(part: np.ndarray, candidates: np.ndarray, prior_information: np.ndarray) -> np.ndarray:
    """The canonical Lambda-orthonormal basis (6, m) of the subspace spanned by ``part`` (6, m).

    Pivoted Gram-Schmidt, in the Lambda metric, of the candidates' projections on the
    subspace: each step takes the first candidate (in the order x, y, z) whose remaining
    projection is at least :data:`PIVOT_SHARE` of the longest, normalises it, and removes it
    from the others. The result depends on the subspace only, not on the basis ``part``
    comes in, and each vector has a positive Lambda-product with its candidate (its sign).
    """
    projections = part.T @ prior_information @ candidates  # (m, 3), coordinates in part
    chosen = np.zeros((part.shape[1], part.shape[1]))
    for k in range(part.shape[1]):
        lengths = np.linalg.norm(projections, axis=0)
        pick = int(np.flatnonzero(lengths >= PIVOT_SHARE * lengths.max())[0])
        chosen[:, k] = projections[:, pick] / lengths[pick]
        projections = projections - np.outer(chosen[:, k], chosen[:, k] @ projections)
    return part @ chosen


def _part_basis(part: np.ndarray, candidates: np.ndarray, data_information: np.ndarray,
                prior_information: np.ndarray) -> np.ndarray:
    """The basis (6, m) of one part (6, m): weakest first, canonical inside each cluster.

    The stationary directions of the ratio ``u^T H u / u^T Lambda u`` inside the part, in
    ascending ratio, are grouped where consecutive ratios differ by less than
    :data:`CLUSTER_GAP`; each group is replaced by its :func:`_canonical_basis` (one
    direction alone keeps its line and takes its sign from the candidates).
    """
    restricted = part.T @ data_information @ part
    values, coefficients = np.linalg.eigh(0.5 * (restricted + restricted.T))
    bounds = np.flatnonzero(np.diff(values) >= CLUSTER_GAP) + 1
    clusters = np.split(part @ coefficients, bounds, axis=1)
    return np.hstack([_canonical_basis(c, candidates, prior_information) for c in clusters])


def _as_screw(twist_c: np.ndarray, kind: str, eMc: np.ndarray):
    """A point (or NaN) and the unit direction of the screw of a camera-frame twist, end-effector frame."""
    v, w = twist_c[:3], twist_c[3:]
    eRc = eMc[:3, :3]
    if kind == "rotation":
        point_c = np.cross(w, v) / (w @ w)
        return se3.transform_points(eMc, point_c), eRc @ w / np.linalg.norm(w)
    return np.full(3, np.nan), eRc @ v / np.linalg.norm(v)


def _offset_layout(points_e: np.ndarray) -> tuple[str, np.ndarray]:
    """'point', 'line', 'plane' or 'volume' and the RMS extents (m) of the points."""
    centred = points_e - points_e.mean(axis=0)
    extents = np.linalg.svd(centred, compute_uv=False) / np.sqrt(max(len(points_e), 1))
    extents = np.pad(extents, (0, 3 - len(extents)))
    spread = int(np.sum(extents > 2e-3))  # 2 mm: twice the slider step
    return ["point", "line", "plane", "volume"][spread], extents


def format_vector(values: np.ndarray) -> str:
    """``(+0.1234, ...)``: four decimals, no ``-0.0000``."""
    return "(" + ", ".join(f"{(x if abs(x) >= 5e-5 else 0.0):+.4f}" for x in values) + ")"


def describe_direction(direction: Direction, hint: str, *, reference: str = "prior's", carrier: str = "the data",
                       verb: str = "is not determined", frame: str = "end-effector") -> str:
    """The one wording of an undetermined camera direction: the screw in the camera's parent frame (``frame``:
    the end effector, or the robot base for a camera fixed in the cell), the share of information
    ``carrier`` carry along it against the ``reference``, and ``hint`` (what to do)."""
    if direction.kind == "translation":
        what = f"translation of the camera along {format_vector(direction.axis_direction_e)}"
    else:
        what = (f"rotation of the camera about the axis through {format_vector(direction.axis_point_e)} m "
                f"along {format_vector(direction.axis_direction_e)}")
    return (f"{what} in the {frame} frame {verb} ({carrier} carry {direction.information_ratio:.0%} of "
            f"the {reference} information along it): {hint}")


def _describe(direction: Direction, layout: str, extents: np.ndarray) -> str:
    return describe_direction(direction, _layout_hint(layout, extents))


def _layout_hint(layout: str, extents: np.ndarray) -> str:
    if layout == "point":
        return (f"all offsets are nearly equal (RMS spread {1e3 * extents[0]:.1f} mm): the camera "
                "rotation comes from the robot model, not from these data; only the tooltip is "
                "calibrated — spread the offsets over several centimetres in 3D")
    if layout == "line":
        return "the offsets lie on a line — spread them in a plane, better in 3D"
    if layout == "plane":
        return "the offsets lie in a plane — spread them out of it too"
    return ("the offsets are too close together for the localisation noise — spread them "
            "further (the slider allows +-0.1 m) or take more measurements")


def unobservable_directions(
    data_information: np.ndarray,
    prior_information: np.ndarray,
    eMc: np.ndarray,
    points_e: np.ndarray,
    *,
    ratio: float = UNOBSERVABLE_RATIO,
) -> list[Direction]:
    """A canonical basis of the subspace of ``xi`` the data leave undetermined.

    The subspace is spanned by the generalised eigenvectors of ``(H, Lambda)`` with a ratio
    below ``ratio``. It does not depend on the eigen-solver; its eigenvectors do when it has
    two or more dimensions, so it is described by a basis that depends on it only:

    1. It is split in two Lambda-orthogonal parts: the *translations*, the part whose
       rotation share (squared Lambda-distance to the pure translations ``w = 0`` of a
       Lambda-unit twist) is below :data:`TRANSLATION_SHARE` -- its intersection with
       ``w = 0`` to that tolerance -- and the *rotations*, the rest.
    2. Inside each part the directions are the stationary ones of the ratio
       ``u^T H u / u^T Lambda u``, weakest first, except where ratios differ by less than
       :data:`CLUSTER_GAP`: such a cluster (an exact null space has one) is given the basis
       of the end-effector axes -- the translations along x, y, z (first part) or the
       rotations about them (second part) projected on it in the Lambda metric, taken by
       pivoted Gram-Schmidt: at each step the first axis whose remaining projection is at
       least :data:`PIVOT_SHARE` of the longest, normalised, then removed from the others.
    3. Signs: each direction has a positive Lambda-product with the axis that gave it (a
       single direction: with the first axis projecting at least half the longest).

    The result is the same, to rounding, whatever basis or order the eigen-solver returns.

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
        The translations, then the rotations, each part in the order above; each twist is
        one prior standard deviation long (``u^T Lambda u = 1``) and its
        ``information_ratio`` is ``u^T H u``, below ``ratio`` (the subspace's largest ratio
        bounds it). Together they span the subspace; empty when the data determine ``xi``.
    """
    ratios, vectors = information_ratios(data_information, prior_information)
    subspace = vectors[:, ratios < ratio]
    if subspace.shape[1] == 0:
        return []
    layout, extents = _offset_layout(points_e)
    translation_candidates, rotation_candidates = _candidates(eMc, prior_information)
    translations, rotations = _split(subspace, prior_information)
    directions = []
    for kind, part, candidates in (("translation", translations, translation_candidates),
                                   ("rotation", rotations, rotation_candidates)):
        if part.shape[1] == 0:
            continue
        for twist in _part_basis(part, candidates, data_information, prior_information).T:
            point, axis = _as_screw(twist, kind, eMc)
            direction = Direction(twist, float(max(twist @ data_information @ twist, 0.0)), kind, point, axis)
            direction.description = _describe(direction, layout, extents)
            directions.append(direction)
    return directions


def undetermined_point_axes(data_information: np.ndarray, std: float, ratio: float = UNOBSERVABLE_RATIO):
    """Unit axes of a point's directions where the data carry less than ``ratio`` of the information
    of an isotropic prior of ``std`` (m), with the data's share along each: ``[(axis (3,), share)]``.

    The same canonical basis as the camera's (:func:`_part_basis`: weakest first, inside a group of
    equal shares the frame's axes projected and orthonormalised), whatever the eigen-solver's order.
    """
    prior_information = np.eye(3) / std**2
    shares, vectors = information_ratios(data_information, prior_information)
    weak = vectors[:, shares < ratio]
    if weak.shape[1] == 0:
        return []
    basis = _part_basis(weak, std * np.eye(3), data_information, prior_information)
    return [(u / np.linalg.norm(u), float(max(u @ data_information @ u, 0.0))) for u in basis.T]
