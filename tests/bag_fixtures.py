"""Synthetic calibration recordings with their ground truth, written as ROS 1 and ROS 2 bags.

The robot visits ``stops`` poses, still for ``STILL_S`` each, moving for ``MOVE_S`` in
between along a minimum-jerk profile. tf: ``base_link -> link0`` on /tf_static, the
dynamic chain ``link0 -> link1 -> tool0`` on /tf at 50 Hz (the two edges in separate
messages, 7 ms apart), and unrelated frames. A localiser publishes ``cMo`` at 10 Hz: the
true, noise-free value while the robot is still, wild values (and a few invalid ones)
while it moves. A camera publishes images at 5 Hz: in each stop, one sharp frame among
blurred ones; while moving, frames even sharper than that (a checkerboard of pixels), so
that picking one of them would show.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from camtip import se3

ORIGIN_NS = 1_700_000_000_123_456_789  # epoch stamps, as a real recording has
STILL_S = 2.0
MOVE_S = 1.5
TF_PERIOD_S = 0.02
TF_SECOND_EDGE_DELAY_S = 0.007
POSE_PERIOD_S = 0.1
POSE_PHASE_S = 0.05  # localiser stamps never fall near a stop's margin (see expected_messages)
IMAGE_PERIOD_S = 0.2
IMAGE_PHASE_S = 0.03
IMAGE_SIZE = (48, 64)  # rows, columns
INTRINSICS = np.array([[60.66, 0.0, 32.06], [0.0, 60.55, 24.35], [0.0, 0.0, 1.0]])
POSE_TOPIC = "/localiser/pose"
IMAGE_TOPIC = "/camera/color/image_raw"
COMPRESSED_TOPIC = "/camera/color/image_raw/compressed"
INFO_TOPIC = "/camera/color/camera_info"
CAMERA_FRAME = "camera_color_optical_frame"


def random_pose(rng: np.random.Generator, translation: float = 0.3, angle: float = 1.0) -> np.ndarray:
    """A pose with translation in +-``translation`` m and rotation vector in +-``angle`` rad per axis."""
    return se3.make_pose(se3.exp_so3(rng.uniform(-angle, angle, 3)), rng.uniform(-translation, translation, 3))


def min_jerk(s: np.ndarray) -> np.ndarray:
    """The minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 on [0, 1] (zero speed and acceleration at both ends)."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def blend(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """Translation linearly, rotation along the geodesic, from ``a`` (s=0) to ``b`` (s=1)."""
    rotation = a[:3, :3] @ se3.exp_so3(s * se3.log_so3(a[:3, :3].T @ b[:3, :3]))
    return se3.make_pose(rotation, a[:3, 3] + s * (b[:3, 3] - a[:3, 3]))


@dataclass
class Truth:
    """The ground truth of a synthetic recording (times in s from ORIGIN_NS)."""

    stops: list[tuple[float, float]]
    static: np.ndarray  # base_link -> link0
    first: np.ndarray  # (K, 4, 4) link0 -> link1 at each stop
    second: np.ndarray  # (K, 4, 4) link1 -> tool0 at each stop
    bMe: np.ndarray  # (K, 4, 4)
    cMo: np.ndarray  # (K, 4, 4)
    eMc: np.ndarray
    bMo: np.ndarray
    duration: float
    sharp_images: list[np.ndarray] = field(default_factory=list)  # grey: the frame to pick in each stop (see colour)
    camera_parent: str = "tool0"  # eye-to-hand: base_link (the camera fixed, eMc then holds bMc, bMo eMo)

    def edge_at(self, which: int, t: float) -> np.ndarray:
        """link0 -> link1 (``which`` 0) or link1 -> tool0 (1) at time ``t``."""
        values = self.first if which == 0 else self.second
        for k, (start, end) in enumerate(self.stops):
            if t <= end:
                if t >= start or k == 0:
                    return values[k]
                return blend(values[k - 1], values[k], float(min_jerk((t - self.stops[k - 1][1]) / MOVE_S)))
        return values[-1]

    def still(self, t: float) -> int | None:
        """The index of the stop at time ``t``, or None while moving."""
        for k, (start, end) in enumerate(self.stops):
            if start <= t <= end:
                return k
        return None


def make_truth(rng: np.random.Generator, stops: int = 10, *, eye_to_hand: bool = False) -> Truth:
    """A random cell: stop intervals, tf edge values at each stop, the hand-eye truth.

    With ``eye_to_hand`` the camera is fixed (``camera_link`` under ``base_link``): ``eMc`` holds ``bMc``
    and ``bMo`` holds ``eMo``, the board on the flange, and ``cMo = inverse(bMc) bMe eMo``.
    """
    starts = [k * (STILL_S + MOVE_S) for k in range(stops)]
    intervals = [(s, s + STILL_S) for s in starts]
    static = random_pose(rng)
    first = np.array([random_pose(rng) for _ in range(stops)])
    second = np.array([random_pose(rng, 0.2, 0.8) for _ in range(stops)])
    bMe = static @ first @ second
    eMc, bMo = random_pose(rng, 0.1, 1.5), random_pose(rng, 1.0, 2.0)
    if eye_to_hand:
        cMo = se3.inverse(eMc) @ bMe @ bMo
        return Truth(intervals, static, first, second, bMe, cMo, eMc, bMo, intervals[-1][1], camera_parent="base_link")
    cMo = se3.inverse(eMc) @ se3.inverse(bMe) @ bMo
    return Truth(intervals, static, first, second, bMe, cMo, eMc, bMo, intervals[-1][1])


def expected_messages(truth: Truth, margin: float, period: float = POSE_PERIOD_S, phase: float = POSE_PHASE_S) -> list[int]:
    """Localiser messages per stop that lie inside the stop, ``margin`` away from both ends.

    Asserts that none lies within 0.03 s of a window boundary: the detected boundary may
    move by one tf period (20 ms) from the true one, and the count must not depend on it.
    """
    stamps = np.arange(phase, truth.duration, period)
    counts = []
    for start, end in truth.stops:
        lo, hi = start + margin, end - margin
        assert not np.any((np.abs(stamps - lo) < 0.03) | (np.abs(stamps - hi) < 0.03))
        counts.append(int(np.sum((stamps > lo) & (stamps < hi))))
    return counts


def _texture(rng: np.random.Generator) -> np.ndarray:
    return rng.integers(0, 256, IMAGE_SIZE).astype(np.uint8)


def _blur(image: np.ndarray) -> np.ndarray:
    padded = np.pad(image.astype(float), 2, mode="edge")
    out = sum(padded[i:i + image.shape[0], j:j + image.shape[1]] for i in range(5) for j in range(5)) / 25.0
    return np.round(out).astype(np.uint8)


class _Messages:
    """Builds messages of one typestore (ROS 1 headers carry a ``seq``)."""

    def __init__(self, typestore, ros1: bool) -> None:
        self.store, self.ros1 = typestore, ros1
        self.types = typestore.types

    def _t(self, name: str):
        return self.types[name]

    def header(self, stamp_ns: int, frame: str):
        time = self._t("builtin_interfaces/msg/Time")(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
        if self.ros1:
            return self._t("std_msgs/msg/Header")(seq=0, stamp=time, frame_id=frame)
        return self._t("std_msgs/msg/Header")(stamp=time, frame_id=frame)

    def vector(self, xyz):
        return self._t("geometry_msgs/msg/Vector3")(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))

    def point(self, xyz):
        return self._t("geometry_msgs/msg/Point")(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))

    def quaternion(self, q):
        return self._t("geometry_msgs/msg/Quaternion")(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))

    def transform(self, stamp_ns, parent, child, translation, q):
        transform = self._t("geometry_msgs/msg/Transform")(translation=self.vector(translation), rotation=self.quaternion(q))
        return self._t("geometry_msgs/msg/TransformStamped")(header=self.header(stamp_ns, parent),
                                                            child_frame_id=child, transform=transform)

    def pose_message(self, msgtype, stamp_ns, frame, translation, q):
        if msgtype.endswith("TransformStamped"):
            return self.transform(stamp_ns, frame, "part", translation, q)
        pose = self._t("geometry_msgs/msg/Pose")(position=self.point(translation), orientation=self.quaternion(q))
        if msgtype.endswith("PoseWithCovarianceStamped"):
            pose = self._t("geometry_msgs/msg/PoseWithCovariance")(pose=pose, covariance=np.zeros(36))
        return self._t(msgtype)(header=self.header(stamp_ns, frame), pose=pose)

    def tf(self, transforms):
        return self._t("tf2_msgs/msg/TFMessage")(transforms=transforms)

    def image(self, stamp_ns, pixels: np.ndarray):
        encoding = "mono8" if pixels.ndim == 2 else "rgb8"
        channels = 1 if pixels.ndim == 2 else 3
        return self._t("sensor_msgs/msg/Image")(
            header=self.header(stamp_ns, CAMERA_FRAME), height=pixels.shape[0], width=pixels.shape[1],
            encoding=encoding, is_bigendian=0, step=pixels.shape[1] * channels,
            data=np.ascontiguousarray(pixels).reshape(-1))

    def compressed(self, stamp_ns, pixels: np.ndarray):
        import cv2

        bgr = pixels if pixels.ndim == 2 else pixels[:, :, ::-1]
        data = np.frombuffer(cv2.imencode(".png", bgr)[1].tobytes(), dtype=np.uint8)
        return self._t("sensor_msgs/msg/CompressedImage")(header=self.header(stamp_ns, CAMERA_FRAME), format="png",
                                                         data=data)

    def camera_info(self, stamp_ns):
        projection = np.hstack([INTRINSICS, np.zeros((3, 1))])
        names = ("D", "K", "R", "P") if self.ros1 else ("d", "k", "r", "p")
        values = (np.array([0.1, -0.05, 0.001, 0.002, 0.0]), INTRINSICS.reshape(-1), np.eye(3).reshape(-1),
                  projection.reshape(-1))
        roi = self._t("sensor_msgs/msg/RegionOfInterest")(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        return self._t("sensor_msgs/msg/CameraInfo")(
            header=self.header(stamp_ns, CAMERA_FRAME), height=IMAGE_SIZE[0], width=IMAGE_SIZE[1],
            distortion_model="plumb_bob", **dict(zip(names, values)), binning_x=0, binning_y=0, roi=roi)


def _events(truth: Truth, rng: np.random.Generator, msgs: _Messages, pose_type: str, colour: bool, slash: str,
            images: bool, compressed: bool = False, blind: frozenset = frozenset(), zero_pose_stamps: bool = False):
    """``(stamp_ns, topic, message)`` of the whole recording, unsorted.

    The localiser publishes nothing during the stops in ``blind`` (it lost the target);
    with ``zero_pose_stamps`` its header stamps are left unset (0).
    """
    events = []
    qs = se3.matrix_to_quaternion
    static = [msgs.transform(ORIGIN_NS, f"{slash}base_link", "link0", truth.static[:3, 3], qs(truth.static[:3, :3])),
              msgs.transform(ORIGIN_NS, (slash if truth.camera_parent == "base_link" else "") + truth.camera_parent,
                             "camera_link", [0.0, 0.05, 0.02], [0.0, 0.0, 0.0, 1.0])]
    events.append((ORIGIN_NS, "/tf_static", msgs.tf(static)))
    for which, (parent, child), delay in ((0, ("link0", f"{slash}link1"), 0.0),
                                          (1, (f"{slash}link1", "tool0"), TF_SECOND_EDGE_DELAY_S)):
        for t in np.arange(delay, truth.duration, TF_PERIOD_S):
            pose = truth.edge_at(which, t)
            ns = ORIGIN_NS + int(round(t * 1e9))
            transforms = [msgs.transform(ns, parent, child, pose[:3, 3], qs(pose[:3, :3]))]
            if which == 0:  # an unrelated moving frame in the same messages
                transforms.append(msgs.transform(ns, "map", "odom", [t, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]))
            events.append((ns, "/tf", msgs.tf(transforms)))
    for j, t in enumerate(np.arange(POSE_PHASE_S, truth.duration, POSE_PERIOD_S)):
        k = truth.still(t)
        if k in blind:
            continue
        if k is not None:
            translation, q = truth.cMo[k][:3, 3], qs(truth.cMo[k][:3, :3])
        elif j % 7 == 0:  # a failed detection while moving: not a pose at all
            translation, q = [np.nan, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]
        else:
            wild = random_pose(rng, 2.0, 3.0)
            translation, q = wild[:3, 3], qs(wild[:3, :3])
        ns = ORIGIN_NS + int(round(t * 1e9))
        header_ns = 0 if zero_pose_stamps else ns
        events.append((ns, POSE_TOPIC, msgs.pose_message(pose_type, header_ns, "camera_link", translation, q)))
    if images:
        events += _image_events(truth, rng, msgs, colour, compressed)
    return events


def colour_of(grey: np.ndarray) -> np.ndarray:
    """The rgb8 frame the colour recordings hold for a grey one: three different channels."""
    return np.stack([grey, grey[::-1], 255 - grey], axis=-1)


def _image_events(truth: Truth, rng: np.random.Generator, msgs: _Messages, colour: bool, compressed: bool):
    events = []
    stamps = np.arange(IMAGE_PHASE_S, truth.duration, IMAGE_PERIOD_S)
    stop_of = [truth.still(t) for t in stamps]
    sharp_at = {}
    for k, (start, end) in enumerate(truth.stops):  # the sharp frame: one well inside each stop
        candidates = [i for i, t in enumerate(stamps) if start + 0.3 < t < end - 0.3]
        sharp_at[k] = candidates[int(rng.integers(len(candidates)))]
    truth.sharp_images = [None] * len(truth.stops)
    checker = (np.indices(IMAGE_SIZE).sum(axis=0) % 2 * 255).astype(np.uint8)
    for i, t in enumerate(stamps):
        k = stop_of[i]
        if k is None:
            grey = checker
        else:
            texture = _texture(np.random.default_rng(1000 + k))
            grey = texture if sharp_at[k] == i else _blur(texture)
        pixels = colour_of(grey) if colour else grey
        if k is not None and sharp_at[k] == i:
            truth.sharp_images[k] = grey
        ns = ORIGIN_NS + int(round(t * 1e9))
        if compressed:
            events.append((ns, COMPRESSED_TOPIC, msgs.compressed(ns, pixels)))
        else:
            events.append((ns, IMAGE_TOPIC, msgs.image(ns, pixels)))
        events.append((ns, INFO_TOPIC, msgs.camera_info(ns)))
    return events


BAG_TIME_LAG_NS = {POSE_TOPIC: 300_000_000}
"""The bag records a message this long after its stamp (5 ms for the others): the localiser
takes 0.3 s per image, so using the bag's time instead of the stamp would pull motion
messages into the stops."""


def _lag(topic: str, zero_pose_stamps: bool) -> int:
    if topic == POSE_TOPIC and zero_pose_stamps:
        return 0  # the bag's time is then the only time, and the true one
    return BAG_TIME_LAG_NS.get(topic, 5_000_000)


TYPES = {"/tf": "tf2_msgs/msg/TFMessage", "/tf_static": "tf2_msgs/msg/TFMessage",
         IMAGE_TOPIC: "sensor_msgs/msg/Image", COMPRESSED_TOPIC: "sensor_msgs/msg/CompressedImage",
         INFO_TOPIC: "sensor_msgs/msg/CameraInfo"}


def write_ros2_bag(path: Path, truth: Truth, rng: np.random.Generator, *, storage: str = "sqlite3",
                   pose_type: str = "geometry_msgs/msg/PoseStamped", images: bool = True, compressed: bool = False,
                   blind: frozenset = frozenset(), zero_pose_stamps: bool = False) -> Path:
    """A ROS 2 bag folder (``storage`` sqlite3 or mcap) of ``truth`` (bag times: see BAG_TIME_LAG_NS)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    msgs = _Messages(store, ros1=False)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    events = sorted(_events(truth, rng, msgs, pose_type, True, "", images, compressed, blind, zero_pose_stamps),
                    key=lambda e: e[0] + _lag(e[1], zero_pose_stamps))
    types = dict(TYPES, **{POSE_TOPIC: pose_type})
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        connections = {}
        for stamp, topic, message in events:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, types[topic], typestore=store)
            writer.write(connections[topic], stamp + _lag(topic, zero_pose_stamps),
                         store.serialize_cdr(message, types[topic]))
    return path


def write_ros1_bag(path: Path, truth: Truth, rng: np.random.Generator, *,
                   pose_type: str = "geometry_msgs/msg/PoseWithCovarianceStamped", images: bool = True) -> Path:
    """A ROS 1 ``.bag`` of ``truth``: mono8 images, leading slashes on some frame names."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
    msgs = _Messages(store, ros1=True)
    events = sorted(_events(truth, rng, msgs, pose_type, False, "/", images), key=lambda e: e[0] + _lag(e[1], False))
    types = dict(TYPES, **{POSE_TOPIC: pose_type})
    with Writer(path) as writer:
        connections = {}
        for stamp, topic, message in events:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, types[topic], typestore=store)
            writer.write(connections[topic], stamp + _lag(topic, False), store.serialize_ros1(message, types[topic]))
    return path
