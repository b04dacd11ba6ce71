"""The calibration stops of a recording: tf tree, end-effector stops, still averages.

Pure math on numpy arrays; no file is read here (:mod:`camtip.io.rosbag` reads bags into
these forms). Times are float seconds from an origin the caller chooses; poses ``aMb``
are 4x4, metres (see ``docs/conventions.md``); quaternions ``[x, y, z, w]``.

- :class:`TfTree` holds tf's edges (parent -> child, the pose ``parentMchild``). A static
  edge (``/tf_static``) has one value for all times. A dynamic edge (``/tf``) is
  interpolated between its samples as tf2 does — translation linearly, rotation by slerp
  — and is undefined outside its first and last stamp (tf2 does not extrapolate).
- :meth:`TfTree.chain` composes the transforms from a base frame to an end-effector frame
  through their common ancestor; :meth:`Chain.poses` evaluates ``baseMend`` at any times.
- :func:`find_stops` finds the intervals in which the end effector is still, drops their
  first and last ``margin`` seconds, and averages the robot pose and the pose messages
  (a localiser's or a board detector's ``cMo``) of what is left. Messages taken while the
  robot moves are never used.

See ``docs/extract.md`` for the criteria and their defaults.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field, replace

import numpy as np

from . import se3
from .errors import RecordingError
from .model import StopCriteria

QUATERNION_NORM2_TOLERANCE = 0.01
"""A quaternion with ``|q|^2`` farther than this from 1 is refused, as tf2's ``BufferCore``
refuses it (``TF_DENORMALIZED_QUATERNION``); closer ones are normalised."""

FRAMES_LISTED = 12
"""At most this many frame or topic names in an error message, closest first."""


def normalise_frame(name: str) -> str:
    """A tf frame name without its leading slashes (tf2 ignores them: ``/base`` is ``base``)."""
    return str(name).lstrip("/")


def rank_closest(name: str, names: list[str]) -> list[str]:
    """The distinct ``names``, the most similar to ``name`` first (difflib's ratio)."""
    unique = sorted(set(names))
    return difflib.get_close_matches(name, unique, n=len(unique) or 1, cutoff=0.0)


def closest_first(name: str, names: list[str], limit: int = FRAMES_LISTED) -> str:
    """:func:`rank_closest` as one comma-separated string of at most ``limit`` names."""
    ranked = rank_closest(name, names)
    shown = ", ".join(ranked[:limit])
    return shown + (f", ... ({len(ranked) - limit} more)" if len(ranked) > limit else "")


def valid_quaternions(q_xyzw: np.ndarray) -> np.ndarray:
    """True for each quaternion (..., 4) that is finite with ``|q|^2`` within tolerance of 1."""
    q = np.asarray(q_xyzw, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        norm2 = np.sum(q * q, axis=-1)
        return np.all(np.isfinite(q), axis=-1) & (np.abs(norm2 - 1.0) <= QUATERNION_NORM2_TOLERANCE)


def interpolate_poses(stamps: np.ndarray, poses: np.ndarray, times: np.ndarray) -> np.ndarray:
    """tf2's interpolation of a pose sampled at ``stamps``, evaluated at ``times``.

    Between two samples ``A`` (at ``t0``) and ``B`` (at ``t1``), with
    ``s = (t - t0) / (t1 - t0)``: translation ``(1 - s) tA + s tB``, rotation
    ``RA exp(s log(RA^T RB))`` (slerp, the shorter way).

    Parameters
    ----------
    stamps : ndarray, shape (N,)
        Strictly increasing sample times, s.
    poses : ndarray, shape (N, 4, 4)
        The samples.
    times : ndarray, shape (T,)
        Where to evaluate, s.

    Returns
    -------
    ndarray, shape (T, 4, 4)
        NaN outside ``[stamps[0], stamps[-1]]`` (no extrapolation); one sample is valid at
        its own stamp only.
    """
    stamps = np.asarray(stamps, dtype=float)
    poses = np.asarray(poses, dtype=float)
    times = np.asarray(times, dtype=float)
    out = np.full(times.shape + (4, 4), np.nan)
    if stamps.size == 0:
        return out
    inside = (times >= stamps[0]) & (times <= stamps[-1])
    if stamps.size == 1 or not inside.any():
        out[inside] = poses[0]
        return out
    t = times[inside]
    i = np.clip(np.searchsorted(stamps, t, side="right") - 1, 0, stamps.size - 2)
    s = (t - stamps[i]) / (stamps[i + 1] - stamps[i])
    a, b = poses[i], poses[i + 1]
    translation = a[:, :3, 3] + s[:, None] * (b[:, :3, 3] - a[:, :3, 3])
    step = se3.log_so3(np.swapaxes(a[:, :3, :3], -1, -2) @ b[:, :3, :3])
    out[inside] = se3.make_pose(a[:, :3, :3] @ se3.exp_so3(s[:, None] * step), translation)
    return out


@dataclass
class TfEdge:
    """One edge of the tf tree: the pose of ``child`` in ``parent``.

    Attributes
    ----------
    parent, child : str
        Frame names without leading slashes.
    stamps : ndarray, shape (N,)
        Strictly increasing times of the samples, s; ``[0.0]`` for a static edge.
    poses : ndarray, shape (N, 4, 4)
        ``parentMchild`` at each stamp, m.
    static : bool
        From ``/tf_static``: valid at all times.
    """

    parent: str
    child: str
    stamps: np.ndarray
    poses: np.ndarray
    static: bool

    @property
    def span(self) -> tuple[float, float]:
        """First and last time at which the edge is known, s (infinite for a static edge)."""
        if self.static:
            return -np.inf, np.inf
        return float(self.stamps[0]), float(self.stamps[-1])

    def at(self, times: np.ndarray) -> np.ndarray:
        """``parentMchild`` at ``times`` (T,), shape (T, 4, 4); NaN where unknown."""
        times = np.asarray(times, dtype=float)
        if self.static:
            return np.broadcast_to(self.poses[0], times.shape + (4, 4)).copy()
        return interpolate_poses(self.stamps, self.poses, times)


@dataclass
class ChainStep:
    """One edge of a chain, walked from parent to child (``forward``) or back."""

    edge: TfEdge
    forward: bool

    @property
    def target(self) -> str:
        """The frame this step arrives at."""
        return self.edge.child if self.forward else self.edge.parent


@dataclass
class Chain:
    """The tf transforms from ``base`` to ``end``: ``baseMend`` as a function of time.

    Attributes
    ----------
    base, end : str
    steps : list of ChainStep
        From ``base`` up to the common ancestor, then down to ``end``.
    """

    base: str
    end: str
    steps: list[ChainStep]

    @property
    def frames(self) -> list[str]:
        """``[base, ..., end]``: every frame the chain passes through."""
        return [self.base] + [step.target for step in self.steps]

    @property
    def dynamic(self) -> list[TfEdge]:
        """The edges of the chain that come from ``/tf`` (interpolated)."""
        return [step.edge for step in self.steps if not step.edge.static]

    @property
    def span(self) -> tuple[float, float]:
        """The times at which every dynamic edge is known, s.

        ``(-inf, inf)`` for an all-static chain; start > end when the edges never overlap.
        """
        spans = [edge.span for edge in self.dynamic]
        return max((s[0] for s in spans), default=-np.inf), min((s[1] for s in spans), default=np.inf)

    def stamps(self) -> np.ndarray:
        """Every stamp of a dynamic edge within :attr:`span`, sorted and unique, shape (G,).

        Edges published apart (by different nodes) interleave their stamps; the chain
        between them is interpolated, so a short step between two of them moves at the
        slope of the interpolation, not by the tf's noise over a tiny time.
        """
        start, end = self.span
        if not self.dynamic or start > end:
            return np.zeros(0)
        every = np.unique(np.concatenate([edge.stamps for edge in self.dynamic]))
        return every[(every >= start) & (every <= end)]

    def poses(self, times: np.ndarray) -> np.ndarray:
        """``baseMend`` at ``times`` (T,), shape (T, 4, 4), m; NaN outside :attr:`span`."""
        times = np.asarray(times, dtype=float)
        out = np.broadcast_to(np.eye(4), times.shape + (4, 4)).copy()
        for step in self.steps:
            edge = step.edge.at(times)
            out = out @ (edge if step.forward else se3.inverse(edge))  # NaN stays NaN
        return out

    def describe(self) -> str:
        """``base -> link (static) <- other -> end``: arrows from parent to child."""
        text = self.base
        for step in self.steps:
            kind = " (static)" if step.edge.static else ""
            text += f" -> {step.edge.child}{kind}" if step.forward else f" <- {step.edge.parent}{kind}"
        return text


class TfTree:
    """tf's tree as recorded: every edge, keyed by its child frame.

    Build it with :meth:`from_transforms`. A frame with two different parents, or
    published on both ``/tf`` and ``/tf_static``, is an error only when a chain passes
    through it (tf2 would let the latest message win; a calibration should not guess).
    """

    def __init__(self, edges: list[TfEdge], refused: int = 0) -> None:
        self.edges = edges
        self.refused = refused
        """Transforms refused: not finite, or a quaternion far from unit length."""
        self._by_child: dict[str, list[TfEdge]] = {}
        for edge in edges:
            self._by_child.setdefault(edge.child, []).append(edge)
        self.frames = sorted({e.parent for e in edges} | {e.child for e in edges})

    @classmethod
    def from_transforms(cls, stamps: np.ndarray, parents: list[str], children: list[str],
                        translations: np.ndarray, quaternions: np.ndarray, static: np.ndarray) -> TfTree:
        """Group tf transforms, one row each, into edges.

        Parameters
        ----------
        stamps : ndarray, shape (M,)
            Header stamp of each transform, s (ignored for static ones).
        parents, children : list of str, length M
            ``header.frame_id`` and ``child_frame_id``; leading slashes are ignored.
        translations : ndarray, shape (M, 3)
            m.
        quaternions : ndarray, shape (M, 4)
            ``[x, y, z, w]``; normalised, refused when not finite or ``|q|^2`` is off 1 by
            more than :data:`QUATERNION_NORM2_TOLERANCE` (counted in :attr:`refused`).
        static : ndarray of bool, shape (M,)
            From ``/tf_static``.

        Notes
        -----
        A static edge keeps its last value in the order given (a republished static
        transform replaces the old one, as in tf2). Samples of a dynamic edge are sorted by
        stamp; of two samples with the same stamp, the later given wins. Transforms from a
        frame to itself are dropped (tf2 refuses them).
        """
        stamps = np.asarray(stamps, dtype=float)
        translations = np.asarray(translations, dtype=float).reshape(-1, 3)
        quaternions = np.asarray(quaternions, dtype=float).reshape(-1, 4)
        ok = valid_quaternions(quaternions) & np.all(np.isfinite(translations), axis=1) & np.isfinite(stamps)
        poses = np.zeros((len(stamps), 4, 4))
        if ok.any():
            poses[ok] = se3.pose_from_translation_quaternion(translations[ok], quaternions[ok])
        groups: dict[tuple[str, str, bool], list[int]] = {}
        for row, (parent, child, is_static) in enumerate(zip(parents, children, np.asarray(static, dtype=bool))):
            parent, child = normalise_frame(parent), normalise_frame(child)
            if ok[row] and parent != child:
                groups.setdefault((parent, child, bool(is_static)), []).append(row)
        edges = [_edge(parent, child, is_static, np.array(rows), stamps, poses)
                 for (parent, child, is_static), rows in groups.items()]
        return cls(edges, refused=int((~ok).sum()))

    def chain(self, base: str, end: str) -> Chain:
        """The chain of transforms from ``base`` to ``end`` (leading slashes ignored).

        Raises
        ------
        RecordingError
            An unknown frame (naming it and the recorded frames, closest first); the same
            frame twice; two frames in trees that no transform joins (naming the root each
            frame reaches); a frame on the way with two parents, or a loop.
        """
        base, end = normalise_frame(base), normalise_frame(end)
        for name in (base, end):
            if name not in self.frames:
                raise RecordingError(f"unknown frame '{name}'", expected="a frame of the recorded tf tree",
                                     found=(f"the frames (closest first): {closest_first(name, self.frames)}"
                                            if self.frames else "no tf frame at all"))
        if base == end:
            raise RecordingError(f"the base and the end effector are the same frame '{base}'",
                                 expected="two different frames")
        up_base, up_end = self._ancestry(base), self._ancestry(end)
        frames_base = [base] + [edge.parent for edge in up_base]
        frames_end = [end] + [edge.parent for edge in up_end]
        common = next((frame for frame in frames_base if frame in set(frames_end)), None)
        if common is None:
            raise RecordingError(
                f"no tf chain from '{base}' to '{end}': the recording has {_path(frames_base)} and "
                f"{_path(frames_end)}, and no transform joins '{frames_base[-1]}' and '{frames_end[-1]}'",
                expected="both frames in one tf tree (is a /tf_static transform or a node missing from the bag?)")
        i, j = frames_base.index(common), frames_end.index(common)
        steps = [ChainStep(edge, False) for edge in up_base[:i]] + [ChainStep(edge, True) for edge in reversed(up_end[:j])]
        return Chain(base, end, steps)

    def _ancestry(self, frame: str) -> list[TfEdge]:
        """The edges from ``frame`` up to the root of its tree, nearest first."""
        edges, seen = [], {frame}
        while frame in self._by_child:
            candidates = self._by_child[frame]
            if len(candidates) > 1:
                described = " and ".join(f"'{e.parent}' ({'/tf_static' if e.static else '/tf'})" for e in candidates)
                raise RecordingError(f"frame '{frame}' has more than one parent in the recording: {described}",
                                     expected="one parent per frame, from either /tf or /tf_static (a tf tree)")
            edge = candidates[0]
            if edge.parent in seen:
                raise RecordingError(f"the tf transforms form a loop through '{edge.parent}'",
                                     expected="a tf tree")
            edges.append(edge)
            seen.add(edge.parent)
            frame = edge.parent
        return edges


def _edge(parent: str, child: str, static: bool, rows: np.ndarray, stamps: np.ndarray, poses: np.ndarray) -> TfEdge:
    if static:
        return TfEdge(parent, child, np.zeros(1), poses[rows[-1:]], True)
    order = rows[np.argsort(stamps[rows], kind="stable")]
    sorted_stamps = stamps[order]
    last = np.append(sorted_stamps[1:] != sorted_stamps[:-1], True)  # the later of equal stamps
    return TfEdge(parent, child, sorted_stamps[last], poses[order[last]], False)


def _path(frames_up: list[str]) -> str:
    """``root -> ... -> frame`` of a frame's ancestry list ``[frame, parent, ..., root]``."""
    return " -> ".join(reversed(frames_up))


@dataclass
class PoseSamples:
    """The messages of a pose topic (a localiser's or a board detector's ``cMo``).

    Attributes
    ----------
    stamps : ndarray, shape (K,)
        s, same origin as the tf stamps.
    translations : ndarray, shape (K, 3)
        m, as recorded (may be anything while the robot moves).
    quaternions : ndarray, shape (K, 4)
        ``[x, y, z, w]``, as recorded; checked only for the messages used.
    frames : list of str, length K
        ``header.frame_id`` of each message: the frame the pose is expressed in.
    """

    stamps: np.ndarray
    translations: np.ndarray
    quaternions: np.ndarray
    frames: list[str]


@dataclass
class Stop:
    """A stop of the end effector, and what was taken from it.

    Attributes
    ----------
    number : int
        1, 2, ... in time order over the stops kept (the ``k`` of the file names).
    start, end : float
        The still interval, s.
    window : tuple of float
        The part used: ``(start + margin, end - margin)``, s.
    bMe : ndarray, shape (4, 4)
        Mean end-effector pose in the base over the window (tf samples and window ends), m.
    drift_m, drift_rad : float
        Largest distance and angle of a robot pose in the window from ``bMe``.
    cMo : ndarray, shape (4, 4) or None
        Mean of the pose messages stamped in the window, in their frame; None without a
        pose topic.
    messages : int
        Pose messages averaged into ``cMo``.
    refused : int
        Pose messages in the window refused (not finite, or not a unit quaternion).
    spread_m, spread_rad : float
        Largest distance and angle of a pose message used from ``cMo`` (0 with one message).
    frames : tuple of str
        The distinct frames of the messages used.
    image_stamp, sharpness : float or None
        The image kept for the stop, when there is an image topic (see :func:`sharpness`).
    """

    number: int
    start: float
    end: float
    window: tuple[float, float]
    bMe: np.ndarray
    drift_m: float
    drift_rad: float
    cMo: np.ndarray | None = None
    messages: int = 0
    refused: int = 0
    spread_m: float = 0.0
    spread_rad: float = 0.0
    frames: tuple[str, ...] = ()
    image_stamp: float | None = None
    sharpness: float | None = None

    @property
    def duration(self) -> float:
        """Length of the still interval, s."""
        return self.end - self.start


@dataclass
class SkippedStop:
    """A still interval not used, and why (too short, robot moving, no pose message, ...)."""

    start: float
    end: float
    reason: str

    @property
    def duration(self) -> float:
        """Length of the still interval, s."""
        return self.end - self.start


@dataclass
class StopSearch:
    """The stops kept (numbered from 1) and the still intervals skipped, both in time order."""

    stops: list[Stop] = field(default_factory=list)
    skipped: list[SkippedStop] = field(default_factory=list)

    def without(self, reasons: dict[int, str]) -> StopSearch:
        """This search with the stops at the given list positions skipped for the given reasons.

        The stops left are numbered 1, 2, ... again.
        """
        kept = [stop for i, stop in enumerate(self.stops) if i not in reasons]
        dropped = [SkippedStop(self.stops[i].start, self.stops[i].end, reason) for i, reason in reasons.items()]
        return StopSearch([replace(stop, number=k) for k, stop in enumerate(kept, start=1)],
                          sorted(self.skipped + dropped, key=lambda s: s.start))


def still_intervals(times: np.ndarray, poses: np.ndarray, criteria: StopCriteria) -> list[tuple[float, float]]:
    """The maximal intervals in which every step between tf samples is slow.

    A step from sample ``i`` to ``i + 1`` is still when ``t[i+1] - t[i] <= max_gap``, the
    origin moved slower than ``max_speed`` and the frame turned slower than
    ``max_angular_speed``.

    Parameters
    ----------
    times : ndarray, shape (G,)
        Strictly increasing, s.
    poses : ndarray, shape (G, 4, 4)
        ``baseMend`` at ``times``.

    Returns
    -------
    list of (start, end)
        s, in time order; each spans at least one step.
    """
    times = np.asarray(times, dtype=float)
    if times.size < 2:
        return []
    dt = np.diff(times)
    speed = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1) / dt
    turn = se3.rotation_angle(np.swapaxes(poses[:-1, :3, :3], -1, -2) @ poses[1:, :3, :3]) / dt
    still = (dt <= criteria.max_gap) & (speed <= criteria.max_speed) & (turn <= criteria.max_angular_speed)
    changes = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
    return [(float(times[a]), float(times[b])) for a, b in zip(changes[::2], changes[1::2])]


def deviation(poses: np.ndarray, mean: np.ndarray) -> tuple[float, float]:
    """Largest distance (m) and angle (rad) of poses (N, 4, 4) from a pose (4, 4)."""
    distance, angle = se3.pose_distances(poses, mean)
    return float(distance.max()), float(angle.max())


def find_stops(chain: Chain, criteria: StopCriteria | None = None, poses: PoseSamples | None = None) -> StopSearch:
    """The stops of the end effector along ``chain``, with the pose messages they hold.

    Each still interval (:func:`still_intervals` on the chain's tf stamps) is, in order:
    skipped when shorter than ``min_duration``; cut to its window (``margin`` off each
    end); skipped as "robot moving" when a robot pose in the window drifts from their mean
    by more than ``max_drift`` or ``max_drift_angle``; with ``poses``, skipped when no
    valid pose message is stamped in the window, else ``cMo`` is their mean
    (:func:`camtip.se3.mean_pose`).

    Parameters
    ----------
    chain : Chain
        From the base to the end effector; needs at least one dynamic edge.
    criteria : StopCriteria, optional
        The defaults of :class:`StopCriteria` when omitted.
    poses : PoseSamples, optional
        The pose topic's messages.

    Returns
    -------
    StopSearch

    Raises
    ------
    RecordingError
        When the chain has no dynamic edge (nothing in the recording moves the end effector).
    InputError
        For bad criteria.
    """
    criteria = criteria or StopCriteria()
    criteria.check()
    if not chain.dynamic:
        raise RecordingError(f"the tf chain {chain.describe()} is all static: the recording shows no motion "
                             "of the end effector", expected="an end-effector frame moved by /tf")
    start, end = chain.span
    if start > end:
        spans = ", ".join(f"{e.parent} -> {e.child} {e.span[0]:.3f} to {e.span[1]:.3f} s" for e in chain.dynamic)
        raise RecordingError(f"the /tf edges of the chain {chain.describe()} are never known at the same time",
                             expected="overlapping stamps", found=spans)
    times = chain.stamps()
    track = chain.poses(times)
    search = StopSearch()
    for start, end in still_intervals(times, track, criteria):
        outcome = _examine(chain, times, start, end, criteria, poses)
        if isinstance(outcome, SkippedStop):
            search.skipped.append(outcome)
        else:
            outcome.number = len(search.stops) + 1
            search.stops.append(outcome)
    return search


def _examine(chain: Chain, times: np.ndarray, start: float, end: float, criteria: StopCriteria,
             poses: PoseSamples | None) -> Stop | SkippedStop:
    """One still interval: the stop it gives, or why it is skipped."""
    duration = end - start
    if duration < criteria.min_duration:
        return SkippedStop(start, end, f"too short ({duration:.2f} s < {criteria.min_duration:g} s)")
    window = (start + criteria.margin, end - criteria.margin)
    inside = times[(times >= window[0]) & (times <= window[1])]
    samples = chain.poses(np.unique(np.concatenate([list(window), inside])))
    bMe = se3.mean_pose(samples)
    drift_m, drift_rad = deviation(samples, bMe)
    if drift_m > criteria.max_drift or drift_rad > criteria.max_drift_angle:
        return SkippedStop(start, end, f"robot moving (drifts {1e3 * drift_m:.2f} mm and "
                                       f"{np.degrees(drift_rad):.3f} deg below the speed limits)")
    stop = Stop(0, start, end, window, bMe, drift_m, drift_rad)
    if poses is None:
        return stop
    picked = np.flatnonzero((poses.stamps >= window[0]) & (poses.stamps <= window[1]))
    usable = valid_quaternions(poses.quaternions[picked]) & np.all(np.isfinite(poses.translations[picked]), axis=1)
    used, refused = picked[usable], int((~usable).sum())
    if used.size == 0:
        detail = f" ({refused} refused: not finite or not a unit quaternion)" if refused else ""
        return SkippedStop(start, end, "no pose message" + detail)
    messages = se3.pose_from_translation_quaternion(poses.translations[used], poses.quaternions[used])
    stop.cMo = se3.mean_pose(messages)
    stop.messages, stop.refused = int(used.size), refused
    stop.spread_m, stop.spread_rad = deviation(messages, stop.cMo)
    stop.frames = tuple(sorted({poses.frames[i] for i in used}))
    return stop


def sharpness(image: np.ndarray) -> float:
    """Variance of the 4-neighbour Laplacian of an image: larger is sharper.

    The focus measure of Pech-Pacheco et al. (2000), "Diatom autofocusing in brightfield
    microscopy: a comparative study" (ICPR). A colour image (H, W, C) is averaged over its
    channels first. Images smaller than 3x3 score 0.

    Parameters
    ----------
    image : ndarray, shape (H, W) or (H, W, C)

    Returns
    -------
    float
        In squared grey levels.
    """
    grey = np.asarray(image, dtype=float)
    if grey.ndim == 3:
        grey = grey.mean(axis=2)
    if min(grey.shape) < 3:
        return 0.0
    laplacian = (grey[:-2, 1:-1] + grey[2:, 1:-1] + grey[1:-1, :-2] + grey[1:-1, 2:]) - 4.0 * grey[1:-1, 1:-1]
    return float(laplacian.var())
