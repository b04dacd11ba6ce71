"""camtip.recording: tf interpolation and chains against pinocchio, stop detection on synthetic motion.

Tolerances: interpolation and composition are a handful of float64 products (1e-12 m and
rotation-matrix entries); detected stop boundaries may differ from the true ones by one tf
period (20 ms at 50 Hz) plus the stretch of a minimum-jerk start slower than the speed
limit (a few ms for these motions), so they are checked to 25 ms.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from camtip import se3
from camtip.errors import InputError, RecordingError
from camtip.recording import (PoseSamples, StopCriteria, StopSearch, TfTree, find_stops, interpolate_poses,
                              sharpness, still_intervals)

from bag_fixtures import blend, min_jerk, random_pose

pytestmark = pytest.mark.unit

TIGHT = 1e-12
BOUNDARY_S = 0.025
PERIOD = 0.02


def _q(pose: np.ndarray) -> np.ndarray:
    return se3.matrix_to_quaternion(pose[:3, :3])


# --- interpolation -----------------------------------------------------------------------


def test_interpolation_is_linear_in_translation_and_slerp_in_rotation(rng):
    a, b = random_pose(rng, 0.5, 1.2), random_pose(rng, 0.5, 1.2)
    s = rng.uniform(0, 1, 20)
    got = interpolate_poses(np.array([2.0, 2.5]), np.array([a, b]), 2.0 + 0.5 * s)
    qa, qb = pin.Quaternion(a[:3, :3]), pin.Quaternion(b[:3, :3])
    for pose, si in zip(got, s):
        assert np.abs(pose[:3, :3] - qa.slerp(si, qb).matrix()).max() < TIGHT  # Eigen's slerp, the shorter way
        assert np.abs(pose[:3, 3] - ((1 - si) * a[:3, 3] + si * b[:3, 3])).max() < TIGHT
    ends = interpolate_poses(np.array([2.0, 2.5]), np.array([a, b]), np.array([2.0, 2.5]))
    assert np.abs(ends[0] - a).max() < TIGHT and np.abs(ends[1] - b).max() < TIGHT


def test_interpolation_picks_the_right_interval_of_many_samples(rng):
    stamps = np.cumsum(rng.uniform(0.01, 0.05, 30))
    poses = np.array([random_pose(rng) for _ in stamps])
    i = rng.integers(0, 29, 10)
    s = rng.uniform(0, 1, 10)
    got = interpolate_poses(stamps, poses, stamps[i] + s * (stamps[i + 1] - stamps[i]))
    for pose, k, sk in zip(got, i, s):
        truth = pin.SE3(pin.Quaternion(poses[k][:3, :3]).slerp(sk, pin.Quaternion(poses[k + 1][:3, :3])).matrix(),
                        (1 - sk) * poses[k][:3, 3] + sk * poses[k + 1][:3, 3])
        assert np.abs(pose - truth.homogeneous).max() < TIGHT


def test_interpolation_does_not_extrapolate(rng):
    poses = np.array([random_pose(rng), random_pose(rng)])
    got = interpolate_poses(np.array([1.0, 2.0]), poses, np.array([0.999, 2.001, 1.5]))
    assert np.isnan(got[0]).all() and np.isnan(got[1]).all() and np.isfinite(got[2]).all()
    one = interpolate_poses(np.array([1.0]), poses[:1], np.array([1.0, 1.1]))
    assert np.abs(one[0] - poses[0]).max() == 0 and np.isnan(one[1]).all()


# --- tree and chains ---------------------------------------------------------------------


def _tree(edges: list[tuple[str, str, bool, np.ndarray, np.ndarray]]) -> TfTree:
    """Edges (parent, child, static, stamps (N,), poses (N,4,4)) flattened into tf rows."""
    stamps, parents, children, translations, quaternions, static = [], [], [], [], [], []
    for parent, child, is_static, times, poses in edges:
        for t, pose in zip(times, poses):
            stamps.append(t)
            parents.append(parent)
            children.append(child)
            translations.append(pose[:3, 3])
            quaternions.append(_q(pose))
            static.append(is_static)
    return TfTree.from_transforms(np.array(stamps), parents, children, np.array(translations),
                                  np.array(quaternions), np.array(static))


def test_a_chain_goes_up_to_the_common_ancestor_and_down_as_pinocchio_composes(rng):
    times = np.arange(0.0, 1.0, 0.1)
    values = {name: np.array([random_pose(rng) for _ in times]) for name in ("ab", "bc", "ad")}
    world_a, d_e = random_pose(rng), random_pose(rng)
    tree = _tree([("world", "/a", True, [0.0], [world_a]), ("/a", "b", False, times, values["ab"]),
                  ("b", "c", False, times, values["bc"]), ("a", "d", False, times, values["ad"]),
                  ("/d", "e", True, [0.0], [d_e])])
    chain = tree.chain("/c", "e")
    assert chain.frames == ["c", "b", "a", "d", "e"]
    assert chain.describe() == "c <- b <- a -> d -> e (static)"
    got = chain.poses(times)
    for k in range(len(times)):
        se = {name: pin.SE3(values[name][k]) for name in values}
        truth = (se["ab"] * se["bc"]).inverse() * se["ad"] * pin.SE3(d_e)
        assert np.abs(got[k] - truth.homogeneous).max() < TIGHT
    assert chain.span == (0.0, times[-1]) and np.array_equal(chain.stamps(), times)


def test_a_static_edge_keeps_its_last_value_and_equal_stamps_keep_the_later_sample(rng):
    old, new, first, second = (random_pose(rng) for _ in range(4))
    tree = _tree([("a", "b", True, [0.0, 5.0], [old, new]), ("b", "c", False, [1.0, 1.0, 2.0], [first, second, old])])
    chain = tree.chain("a", "c")
    assert np.abs(chain.poses(np.array([1.0]))[0] - new @ second).max() < TIGHT


def test_transforms_that_are_not_poses_are_refused_and_counted(rng):
    pose = random_pose(rng)
    translations = np.array([pose[:3, 3], [np.nan, 0, 0], pose[:3, 3], pose[:3, 3]])
    quaternions = np.array([_q(pose), _q(pose), [0.0, 0.0, 0.0, 0.0], 1.2 * _q(pose)])
    tree = TfTree.from_transforms(np.arange(4.0), ["a"] * 4, ["b"] * 4, translations, quaternions, np.zeros(4, bool))
    assert tree.refused == 3
    assert np.array_equal(tree.chain("a", "b").stamps(), [0.0])
    slightly = TfTree.from_transforms(np.zeros(1), ["a"], ["b"], pose[None, :3, 3], 1.004 * _q(pose)[None],
                                      np.ones(1, bool))  # |q|^2 off by 0.008: normalised, as tf2 does
    assert slightly.refused == 0 and np.abs(slightly.chain("a", "b").poses(np.zeros(1))[0] - pose).max() < TIGHT


def test_an_unknown_frame_lists_the_frames_closest_first(rng):
    tree = _tree([("base_link", "shoulder_link", True, [0.0], [random_pose(rng)]),
                  ("shoulder_link", "tool0", True, [0.0], [random_pose(rng)])])
    with pytest.raises(RecordingError) as info:
        tree.chain("base_link", "/tool_0")
    assert "unknown frame 'tool_0'" in str(info.value)
    assert info.value.found.split(": ")[1].split(", ") == ["tool0", "shoulder_link", "base_link"]


def test_a_broken_chain_names_both_frames_and_the_roots_they_reach(rng):
    tree = _tree([("world", "base", True, [0.0], [random_pose(rng)]),
                  ("flange", "tool", False, [0.0, 1.0], [random_pose(rng), random_pose(rng)])])
    with pytest.raises(RecordingError, match=r"no tf chain from 'base' to 'tool': the recording has world -> base "
                                             r"and flange -> tool, and no transform joins 'world' and 'flange'"):
        tree.chain("base", "tool")


@pytest.mark.parametrize("edges, message", [
    ([("a", "b", True), ("c", "b", False), ("a", "d", True)], "more than one parent"),
    ([("a", "b", True), ("a", "b", False), ("a", "d", True)], r"'a' \(/tf_static\) and 'a' \(/tf\)"),
    ([("a", "b", True), ("b", "c", True), ("c", "a", True), ("x", "d", True)], "loop"),
])
def test_trees_that_are_not_trees_are_refused_on_the_way(rng, edges, message):
    tree = _tree([(p, c, s, [0.0, 1.0][: 1 if s else 2], [random_pose(rng)] * (1 if s else 2)) for p, c, s in edges])
    with pytest.raises(RecordingError, match=message):
        tree.chain("b", "d")


def test_the_same_frame_twice_is_refused(rng):
    tree = _tree([("a", "b", True, [0.0], [random_pose(rng)])])
    with pytest.raises(RecordingError, match="same frame"):
        tree.chain("/b", "b")


# --- stops -------------------------------------------------------------------------------


class Track:
    """A synthetic end-effector motion: still segments joined by minimum-jerk moves, 50 Hz tf."""

    def __init__(self, rng, plan: list[tuple[str, float]], *, creep=None, start: float = 0.0):
        """``plan``: ("still", seconds) and ("move", seconds) in order; ``creep`` (index, v m/s, w rad/s)
        makes that still segment drift at constant speed."""
        self.segments, t, pose = [], start, random_pose(rng)
        self.creep = creep
        for index, (kind, length) in enumerate(plan):
            target = pose if kind == "still" else random_pose(rng)
            self.segments.append((kind, t, t + length, pose, target))
            pose, t = target, t + length
        self.end = t

    def pose(self, t: float) -> np.ndarray:
        for index, (kind, start, end, a, b) in enumerate(self.segments):
            if t <= end or index == len(self.segments) - 1:
                if kind == "move":
                    return blend(a, b, float(min_jerk((t - start) / (end - start))))
                if self.creep and self.creep[0] == index:
                    _, v, w = self.creep
                    return a @ se3.exp_se3(np.array([v * (t - start), 0, 0, 0, 0, w * (t - start)]))
                return a

    def still(self) -> list[tuple[float, float, np.ndarray]]:
        return [(start, end, a) for kind, start, end, a, _ in self.segments if kind == "still"]

    def chain(self, gap: tuple[float, float] | None = None):
        times = np.arange(self.segments[0][1], self.end + 1e-9, PERIOD)
        if gap is not None:
            times = times[(times < gap[0]) | (times > gap[1])]
        poses = np.array([self.pose(t) for t in times])
        return _tree([("base", "ee", False, times, poses)]).chain("base", "ee")


def _still_poses(track: Track, rng, period: float = 0.1, phase: float = 0.05, wild_in=()) -> PoseSamples:
    """A localiser: a fixed cMo per still segment, wild while moving and at the times in ``wild_in``."""
    values = [random_pose(rng) for _ in track.still()]
    stamps = np.arange(track.segments[0][1] + phase, track.end, period)
    poses = []
    for t in stamps:
        k = next((i for i, (s, e, _) in enumerate(track.still()) if s <= t <= e), None)
        wild = k is None or any(abs(t - w) < 1e-9 for w in wild_in)
        poses.append(random_pose(rng, 3.0, 3.0) if wild else values[k])
    poses = np.array(poses)
    return PoseSamples(stamps, poses[:, :3, 3], se3.matrix_to_quaternion(poses[:, :3, :3]),
                       ["camera"] * len(stamps)), values


def test_stops_are_found_where_the_robot_is_still_and_average_its_pose(rng):
    plan = [("still", 2.0), ("move", 1.0), ("still", 1.5), ("move", 1.2), ("still", 3.0)]
    track = Track(rng, plan, start=100.0)
    poses, values = _still_poses(track, rng)
    search = find_stops(track.chain(), StopCriteria(), poses)
    assert [s.number for s in search.stops] == [1, 2, 3] and search.skipped == []
    for stop, (start, end, bMe), cMo in zip(search.stops, track.still(), values):
        assert abs(stop.start - start) < BOUNDARY_S and abs(stop.end - end) < BOUNDARY_S
        assert np.abs(stop.bMe - bMe).max() < TIGHT and np.abs(stop.cMo - cMo).max() < TIGHT
        assert stop.frames == ("camera",) and stop.spread_m < TIGHT


def test_messages_in_the_margins_are_never_used(rng):
    track = Track(rng, [("move", 1.0), ("still", 2.0), ("move", 1.0)])
    still_start, still_end, _ = track.still()[0]
    # a message stamped 50 ms into the stop (a late localiser: it saw the robot moving) is wild
    poses, values = _still_poses(track, rng, wild_in=(still_start + 0.05, still_end - 0.05))
    stop = find_stops(track.chain(), StopCriteria(margin=0.1), poses).stops[0]
    assert np.abs(stop.cMo - values[0]).max() < TIGHT
    inside = (poses.stamps > still_start + 0.1) & (poses.stamps < still_end - 0.1)
    assert stop.messages == int(inside.sum())


def test_too_short_and_creeping_stops_are_skipped_with_their_reason(rng):
    plan = [("still", 2.0), ("move", 1.0), ("still", 0.3), ("move", 1.0), ("still", 3.0), ("move", 1.0),
            ("still", 3.0), ("move", 1.0), ("still", 2.0)]
    # 0.8 mm/s is below the 1 mm/s limit, but over 3 s the pose drifts 1.2 mm from its mean (> 1 mm)
    track = Track(rng, plan, creep=(4, 0.0008, 0.0))
    poses, _ = _still_poses(track, rng)
    search = find_stops(track.chain(), StopCriteria(), poses)
    starts = [start for start, _, _ in track.still()]
    assert [round(s.start) for s in search.stops] == [round(starts[i]) for i in (0, 3, 4)]
    reasons = {round(s.start): s.reason for s in search.skipped}
    assert reasons[round(starts[1])].startswith("too short (0.3")
    assert 0.0008 * (3.0 - 2 * StopCriteria().margin) / 2 > 0.001  # the drift from the window's mean
    assert reasons[round(starts[2])].startswith("robot moving (drifts 1.1")


@pytest.mark.parametrize("v, w, outcome", [
    (0.0012, 0.0, "nothing"),   # faster than 1 mm/s: not still at all
    (0.0, 0.006, "nothing"),    # faster than 0.005 rad/s
    (0.0, 0.004, "moving"),     # slower, but 0.012 rad in 3 s: drifts 0.006 rad from the mean (> 0.0035)
    (0.0002, 0.0005, "stop"),   # 0.3 mm and 0.00075 rad from the mean: a stop
])
def test_speed_and_drift_limits(rng, v, w, outcome):
    track = Track(rng, [("move", 1.0), ("still", 3.0), ("move", 1.0)], creep=(1, v, w))
    search = find_stops(track.chain(), StopCriteria())
    if outcome == "nothing":
        assert search.stops == [] and all(s.duration < 0.1 for s in search.skipped)
    elif outcome == "moving":
        assert search.stops == [] and [s.reason.split(" (")[0] for s in search.skipped] == ["robot moving"]
    else:
        assert len(search.stops) == 1 and search.stops[0].drift_m < 0.001


def test_a_gap_in_tf_breaks_a_stop(rng):
    track = Track(rng, [("move", 1.0), ("still", 4.0), ("move", 1.0)])
    start, end, _ = track.still()[0]
    gap = (start + 1.5, start + 2.8)  # no tf for 1.3 s > max_gap 1 s: the motion there is unknown
    search = find_stops(track.chain(gap), StopCriteria())
    assert len(search.stops) == 2
    assert all(s.end <= gap[0] + PERIOD or s.start >= gap[1] - PERIOD for s in search.stops)
    assert len(find_stops(track.chain(gap), StopCriteria(max_gap=2.0)).stops) == 1


def test_a_stop_without_a_valid_pose_message_is_skipped_and_invalid_ones_are_counted(rng):
    track = Track(rng, [("still", 2.0), ("move", 1.0), ("still", 2.0), ("move", 1.0), ("still", 2.0)])
    poses, values = _still_poses(track, rng)
    (s0, e0, _), (s1, e1, _), (s2, e2, _) = track.still()
    in_first = (poses.stamps > s0 + 0.2) & (poses.stamps < e0 - 0.2)  # inside the window
    poses.quaternions[np.flatnonzero(in_first)[:3]] = 0.0  # three failed detections in the first stop
    in_second = (poses.stamps > s1) & (poses.stamps < e1)
    poses.translations[in_second] = np.nan  # all of the second: refused
    in_third = (poses.stamps > s2) & (poses.stamps < e2)
    keep = ~in_third  # and none at all in the third
    poses = PoseSamples(poses.stamps[keep], poses.translations[keep], poses.quaternions[keep],
                        [f for f, k in zip(poses.frames, keep) if k])
    search = find_stops(track.chain(), StopCriteria(), poses)
    assert len(search.stops) == 1 and search.stops[0].refused == 3
    assert np.abs(search.stops[0].cMo - values[0]).max() < TIGHT
    assert [s.reason.split(" (")[0] for s in search.skipped] == ["no pose message", "no pose message"]
    assert "refused" in search.skipped[0].reason and "refused" not in search.skipped[1].reason


def test_the_average_of_noisy_messages_is_the_chordal_mean(rng):
    from scipy.spatial.transform import Rotation

    track = Track(rng, [("move", 1.0), ("still", 3.0), ("move", 1.0)])
    still_start, still_end, _ = track.still()[0]
    stamps = np.arange(0.05, track.end, 0.1)
    centre = random_pose(rng)
    noisy = np.array([centre @ se3.exp_se3(rng.normal(0, [0.003, 0.001, 0.001, 0.01, 0.01, 0.01])) for _ in stamps])
    poses = PoseSamples(stamps, noisy[:, :3, 3], se3.matrix_to_quaternion(noisy[:, :3, :3]), ["c"] * len(stamps))
    stop = find_stops(track.chain(), StopCriteria(), poses).stops[0]
    used = (stamps >= stop.window[0]) & (stamps <= stop.window[1])
    assert stop.messages == used.sum()
    # scipy's Rotation.mean is the chordal L2 mean (Markley et al. 2007), computed another way
    assert np.abs(stop.cMo[:3, :3] - Rotation.from_matrix(noisy[used, :3, :3]).mean().as_matrix()).max() < 1e-9
    assert np.abs(stop.cMo[:3, 3] - noisy[used, :3, 3].mean(axis=0)).max() < TIGHT
    assert stop.spread_m == pytest.approx(np.linalg.norm(noisy[used, :3, 3] - stop.cMo[:3, 3], axis=1).max())


def test_a_recording_that_starts_and_ends_still_has_stops_at_both_ends(rng):
    track = Track(rng, [("still", 1.0), ("move", 1.0), ("still", 1.0)])
    search = find_stops(track.chain(), StopCriteria())
    assert len(search.stops) == 2
    assert search.stops[0].start == track.segments[0][1] and abs(search.stops[1].end - track.end) < PERIOD


def test_a_static_chain_is_an_error(rng):
    chain = _tree([("a", "b", True, [0.0], [random_pose(rng)])]).chain("a", "b")
    with pytest.raises(RecordingError, match="all static"):
        find_stops(chain)


@pytest.mark.parametrize("criteria", [StopCriteria(max_speed=0.0), StopCriteria(min_duration=float("nan")),
                                      StopCriteria(margin=0.25, min_duration=0.5), StopCriteria(margin=-0.1)])
def test_bad_criteria_are_refused(criteria):
    with pytest.raises(InputError):
        criteria.check()


def test_dropping_stops_renumbers_the_rest_and_keeps_time_order(rng):
    track = Track(rng, [("still", 1.0), ("move", 1.0), ("still", 1.0), ("move", 1.0), ("still", 1.0)])
    search = find_stops(track.chain(), StopCriteria())
    dropped = search.without({1: "no image"})
    assert isinstance(dropped, StopSearch)
    assert [s.number for s in dropped.stops] == [1, 2] and dropped.stops[1].start == search.stops[2].start
    assert [s.reason for s in dropped.skipped] == ["no image"]


def test_still_intervals_are_maximal_runs_of_slow_steps():
    times = np.arange(0.0, 1.0, 0.1)
    poses = np.broadcast_to(np.eye(4), (10, 4, 4)).copy()
    poses[5:, 0, 3] = 0.01  # one jump between 0.4 and 0.5
    assert still_intervals(times, poses, StopCriteria()) == [(0.0, times[4]), (times[5], times[9])]


# --- images ------------------------------------------------------------------------------


def test_sharpness_is_the_variance_of_opencvs_laplacian(rng):
    import cv2

    image = rng.integers(0, 256, (30, 40)).astype(np.uint8)
    reference = cv2.Laplacian(image.astype(float), cv2.CV_64F, ksize=1)[1:-1, 1:-1].var()
    assert sharpness(image) == pytest.approx(reference, rel=1e-12)
    blurred = cv2.blur(image, (5, 5))
    assert sharpness(blurred) < sharpness(image)
    colour = np.stack([image, image, image], axis=-1)
    assert sharpness(colour) == pytest.approx(sharpness(image), rel=1e-12)


def test_edges_published_apart_keep_the_robot_still_despite_tf_noise(rng):
    """Two nodes publish the two edges 0.2 ms apart, each with 2 um of noise, the robot still.

    The chain is interpolated between samples, so the 0.2 ms steps move at the slope of
    the interpolation (noise / 20 ms, ~0.3 mm/s), under the 1 mm/s limit.
    """
    times = np.arange(0.0, 3.0, PERIOD)
    still_a, still_b = random_pose(rng), random_pose(rng)
    noise = lambda: se3.exp_se3(np.concatenate([rng.normal(0, 2e-6, 3), np.zeros(3)]))  # noqa: E731
    tree = _tree([("base", "link", False, times, [still_a @ noise() for _ in times]),
                  ("link", "ee", False, times + 0.0002, [still_b @ noise() for _ in times])])
    search = find_stops(tree.chain("base", "ee"), StopCriteria())
    assert len(search.stops) == 1 and search.stops[0].duration > 2.9


def test_edges_never_known_at_the_same_time_are_an_error(rng):
    tree = _tree([("a", "b", False, [0.0, 1.0], [random_pose(rng)] * 2),
                  ("b", "c", False, [2.0, 3.0], [random_pose(rng)] * 2)])
    with pytest.raises(RecordingError, match="never known at the same time"):
        find_stops(tree.chain("a", "c"))
