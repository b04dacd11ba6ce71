"""ROS 1 and ROS 2 bags in: tf, a pose topic, images and camera_info.

Read with ``rosbags`` (pure Python, no ROS installation needed): ROS 1 ``.bag`` files
and ROS 2 bag folders with sqlite3 (``.db3``) or MCAP storage, or one such storage file
alone. ``rosbags`` is an optional dependency (``pip install 'camtip[bags]'``), imported
inside the functions only.

Everything converts here to the forms of :mod:`camtip.recording`: times in float seconds
from ``origin_ns`` (the earliest stamp read), poses 4x4 in metres. A message's time is its
``header.stamp``, or the time the bag recorded it when the stamp is zero (unset).

Topics read:

- every ``tf2_msgs/msg/TFMessage`` (or ROS 1 ``tf/tfMessage``) topic named ``/tf`` or
  ``/tf_static``, or ending with ``/tf`` or ``/tf_static`` (a namespaced robot); the
  latter are static;
- the pose topic: ``geometry_msgs/msg/PoseStamped``, ``PoseWithCovarianceStamped`` or
  ``TransformStamped``;
- images: ``sensor_msgs/msg/Image`` (mono8, mono16, rgb8, bgr8, rgba8, bgra8 and their
  ``8UC1``/``8UC3``/``8UC4``/``16UC1`` aliases) or ``sensor_msgs/msg/CompressedImage``,
  with a ``sensor_msgs/msg/CameraInfo`` topic.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._extras import require
from ..errors import RecordingError
from ..recording import FRAMES_LISTED, PoseSamples, TfTree, rank_closest

TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
POSE_TYPES = ("geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseWithCovarianceStamped",
              "geometry_msgs/msg/TransformStamped")
IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
CAMERA_INFO_TYPES = ("sensor_msgs/msg/CameraInfo",)
EXPECTED_BAG = "a ROS 1 .bag file, or a ROS 2 bag folder (sqlite3 or mcap)"

_ENCODINGS = {  # encoding: (numpy type, channels, indices giving BGR order)
    "mono8": (np.uint8, 1, None), "8uc1": (np.uint8, 1, None),
    "mono16": (np.uint16, 1, None), "16uc1": (np.uint16, 1, None),
    "bgr8": (np.uint8, 3, None), "8uc3": (np.uint8, 3, None), "rgb8": (np.uint8, 3, [2, 1, 0]),
    "bgra8": (np.uint8, 4, [0, 1, 2]), "8uc4": (np.uint8, 4, [0, 1, 2]), "rgba8": (np.uint8, 4, [2, 1, 0]),
}


@dataclass
class CameraInfo:
    """The intrinsics of a ``sensor_msgs/CameraInfo`` message.

    Attributes
    ----------
    width, height : int
        Image size, px.
    camera_name : str
        The message's frame (camera_info carries no name of its own).
    distortion_model : str
        ``plumb_bob``, ``rational_polynomial``, ``equidistant``, ... as recorded.
    K : ndarray, shape (3, 3)
        Camera matrix, px.
    D : ndarray, shape (N,)
        Distortion coefficients.
    R : ndarray, shape (3, 3)
        Rectification matrix.
    P : ndarray, shape (3, 4)
        Projection matrix, px.
    """

    width: int
    height: int
    camera_name: str
    distortion_model: str
    K: np.ndarray
    D: np.ndarray
    R: np.ndarray
    P: np.ndarray

    def same_as(self, other: CameraInfo) -> bool:
        """True when both describe the same camera model (size, model and matrices)."""
        return (self.width, self.height, self.distortion_model) == (other.width, other.height, other.distortion_model) \
            and self.D.shape == other.D.shape and all(
                np.array_equal(a, b) for a, b in ((self.K, other.K), (self.D, other.D), (self.R, other.R), (self.P, other.P)))


@dataclass
class Recording:
    """What :func:`read_recording` took from a bag.

    Attributes
    ----------
    path : str
    ros_version : int
        1 or 2.
    origin_ns : int
        The time all other times count from, ns (the earliest stamp read).
    tf : TfTree
    tf_topics : list of str
    poses : PoseSamples or None
        The pose topic's messages; None without a pose topic.
    pose_topic, pose_type : str or None
    camera_info : CameraInfo or None
        The first message of the camera_info topic, when images are asked for.
    camera_info_topic : str or None
    image_topic, image_type : str or None
        Checked to exist; the images are read by :func:`read_sharpest_images`.
    warnings : list of str
    """

    path: str
    ros_version: int
    origin_ns: int
    tf: TfTree
    tf_topics: list[str]
    poses: PoseSamples | None = None
    pose_topic: str | None = None
    pose_type: str | None = None
    camera_info: CameraInfo | None = None
    camera_info_topic: str | None = None
    image_topic: str | None = None
    image_type: str | None = None
    warnings: list[str] | None = None


@dataclass
class StillImage:
    """The image kept for one time window.

    Attributes
    ----------
    stamp : float
        s from the recording's origin.
    image : ndarray, shape (H, W) or (H, W, 3)
        uint8 or uint16; colour in OpenCV's BGR order.
    sharpness : float
        The score it won with.
    """

    stamp: float
    image: np.ndarray
    sharpness: float


def _import_rosbags():
    typesys = require("rosbags.typesys", "bags")
    return require("rosbags.highlevel", "bags").AnyReader, typesys.Stores, typesys.get_typestore


def import_cv2():
    """OpenCV, or a MissingDependencyError saying how to install it (images need it)."""
    return require("cv2", "bags", "writing the images of a bag (--image-topic)")


@contextmanager
def open_bag(path: str | Path):
    """An open ``rosbags`` ``AnyReader`` on a bag; any failure to open it is a RecordingError.

    ROS 2 sqlite3 bags of Humble and older store no message definitions: the standard
    definitions of ROS 2 Humble are used for them.
    """
    AnyReader, Stores, get_typestore = _import_rosbags()
    path = Path(path)
    if not path.exists():
        raise RecordingError("no such file or folder", path=str(path), expected=EXPECTED_BAG)
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as exc:  # noqa: BLE001 - whatever the parser trips on, the file is not a readable bag
        raise RecordingError(f"cannot be read as a bag ({_reason(exc)})", path=str(path), expected=EXPECTED_BAG) from exc
    try:
        yield reader
    finally:
        reader.close()


def _reason(exc: Exception) -> str:
    text = " ".join(str(exc).split())
    return (text[:200] + "...") if len(text) > 200 else (text or type(exc).__name__)


def _messages(reader, connections: list, path: str) -> Iterator[tuple[object, int, object]]:
    """``(connection, bag time ns, message)`` in bag order; a damaged message is a RecordingError."""
    if not connections:  # rosbags reads every topic for an empty list
        return
    stream = reader.messages(connections=connections)
    while True:
        try:
            connection, bag_time, raw = next(stream)
        except StopIteration:
            return
        except Exception as exc:  # noqa: BLE001 - a truncated or corrupt bag
            raise RecordingError(f"cannot be read: damaged data ({_reason(exc)})", path=path,
                                 expected=EXPECTED_BAG) from exc
        try:
            message = reader.deserialize(raw, connection.msgtype)
        except Exception as exc:  # noqa: BLE001
            raise RecordingError(f"a message on {connection.topic} cannot be decoded ({_reason(exc)})",
                                 path=path, expected=f"a valid {connection.msgtype}") from exc
        yield connection, bag_time, message


def _stamp_ns(header, bag_time: int) -> int:
    """The header stamp in ns, or the bag's time when the stamp is zero (unset)."""
    stamp = int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
    return stamp if stamp != 0 else int(bag_time)


def normalise_topic(name: str) -> str:
    """A topic name with exactly one leading slash."""
    return "/" + str(name).lstrip("/")


def topic_types(reader) -> dict[str, str]:
    """Every topic of the bag and its message type."""
    return {topic: str(info.msgtype) for topic, info in reader.topics.items()}


def find_topic(reader, name: str, types: tuple[str, ...], what: str, path: str) -> tuple[str, str, list]:
    """The bag's topic ``name`` (leading slash optional): its name, type and connections.

    Raises
    ------
    RecordingError
        When there is no such topic (listing the bag's topics of a usable type, closest
        first) or it has another type.
    """
    topics = topic_types(reader)
    matches = [topic for topic in topics if normalise_topic(topic) == normalise_topic(name)]
    usable = {topic: kind for topic, kind in topics.items() if kind in types}
    names = [kind.rsplit("/", 1)[-1] for kind in types]
    short = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]
    if not matches:
        if usable:
            ranked = rank_closest(name, list(usable))
            found = f"{what} topics (closest first): " + ", ".join(
                f"{topic} ({usable[topic]})" for topic in ranked[:FRAMES_LISTED])
            found += f", ... ({len(ranked) - FRAMES_LISTED} more)" if len(ranked) > FRAMES_LISTED else ""
        else:
            found = "no topic of such a type; the bag's topics: " + (", ".join(sorted(topics)) or "none")
        raise RecordingError(f"no {what} topic '{name}' in the bag", path=path,
                             expected=f"a topic of type {short}", found=found)
    topic = matches[0]
    if topics[topic] not in types:
        others = ", ".join(sorted(usable)) or "none"
        raise RecordingError(f"the {what} topic '{topic}' has type {topics[topic]}", path=path,
                             expected=f"a topic of type {short}", found=f"{topics[topic]}; topics of a usable type: {others}")
    return topic, topics[topic], [c for c in reader.connections if c.topic == topic]


def _tf_topics(reader) -> dict[str, bool]:
    """The tf topics: name -> static."""
    chosen = {}
    for topic, kind in topic_types(reader).items():
        name = normalise_topic(topic)
        if kind in TF_TYPES and (name.endswith("/tf") or name.endswith("/tf_static")):
            chosen[topic] = name.endswith("/tf_static")
    return chosen


def default_camera_info_topic(image_topic: str, image_type: str) -> str:
    """``<namespace>/camera_info`` of an image topic, as image_transport names it.

    ``/camera/color/image_raw`` -> ``/camera/color/camera_info``; a compressed image's
    transport suffix is dropped first (``/camera/color/image_raw/compressed``).
    """
    name = normalise_topic(image_topic).rstrip("/")
    if image_type.endswith("CompressedImage") and name.count("/") > 1:
        name = name.rsplit("/", 1)[0]
    namespace = name.rsplit("/", 1)[0]
    return f"{namespace}/camera_info"


def read_recording(path: str | Path, *, pose_topic: str | None = None, image_topic: str | None = None,
                   camera_info_topic: str | None = None) -> Recording:
    """Read a bag's tf, pose topic and camera_info (one pass; images are read later).

    Parameters
    ----------
    path : path
        A ROS 1 ``.bag`` file, a ROS 2 bag folder (with ``metadata.yaml``) or its storage file.
    pose_topic : str, optional
        The localiser's or board detector's pose topic.
    image_topic : str, optional
        Checked to exist with an image type; its camera_info topic is read.
    camera_info_topic : str, optional
        Default: :func:`default_camera_info_topic` of the image topic.

    Returns
    -------
    Recording

    Raises
    ------
    RecordingError
        The bag cannot be read; it has no tf topic; a topic named is missing or of another
        type (the message lists the bag's topics of a usable type); camera_info has no message.
    MissingDependencyError
        rosbags is not installed.
    """
    path = str(path)
    with open_bag(path) as reader:
        tf_topics = _tf_topics(reader)
        if not tf_topics:
            raise RecordingError("no tf topic in the bag", path=path,
                                 expected="/tf or /tf_static of type tf2_msgs/msg/TFMessage",
                                 found="topics: " + (", ".join(sorted(topic_types(reader))) or "none"))
        recording = Recording(path, 2 if reader.is2 else 1, 0, TfTree([]), sorted(tf_topics), warnings=[])
        wanted = [c for c in reader.connections if c.topic in tf_topics]
        if pose_topic is not None:
            recording.pose_topic, recording.pose_type, connections = find_topic(reader, pose_topic, POSE_TYPES, "pose", path)
            wanted += connections
        if image_topic is not None:
            recording.image_topic, recording.image_type, _ = find_topic(reader, image_topic, IMAGE_TYPES, "image", path)
            info_topic = camera_info_topic or default_camera_info_topic(recording.image_topic, recording.image_type)
            recording.camera_info_topic, _, connections = find_topic(reader, info_topic, CAMERA_INFO_TYPES,
                                                                     "camera_info", path)
            wanted += connections
        collected = _collect(reader, wanted, tf_topics, recording, path)
    _finish(recording, collected, path)
    return recording


@dataclass
class _Collected:
    tf_stamps: list
    parents: list
    children: list
    translations: list
    quaternions: list
    static: list
    pose_stamps: list
    pose_translations: list
    pose_quaternions: list
    pose_frames: list
    infos: list


def _collect(reader, connections: list, tf_topics: dict[str, bool], recording: Recording, path: str) -> _Collected:
    data = _Collected(*([] for _ in range(11)))
    for connection, bag_time, message in _messages(reader, connections, path):
        if connection.topic in tf_topics:
            for transform in message.transforms:
                data.tf_stamps.append(_stamp_ns(transform.header, bag_time))
                data.parents.append(transform.header.frame_id)
                data.children.append(transform.child_frame_id)
                data.translations.append(_xyz(transform.transform.translation))
                data.quaternions.append(_xyzw(transform.transform.rotation))
                data.static.append(tf_topics[connection.topic])
        elif connection.topic == recording.pose_topic:
            translation, quaternion = _pose_of(message, connection.msgtype)
            data.pose_stamps.append(_stamp_ns(message.header, bag_time))
            data.pose_translations.append(translation)
            data.pose_quaternions.append(quaternion)
            data.pose_frames.append(message.header.frame_id.lstrip("/"))
        else:
            data.infos.append(_camera_info(message))
    return data


def _finish(recording: Recording, data: _Collected, path: str) -> None:
    """Convert the collected messages to seconds from the origin and build the tf tree."""
    static = np.array(data.static, dtype=bool)
    tf_ns = np.array(data.tf_stamps, dtype=np.int64)
    times = [tf_ns[~static]] if static.size else []
    times.append(np.array(data.pose_stamps, dtype=np.int64))
    every = np.concatenate(times) if times else np.zeros(0, dtype=np.int64)
    recording.origin_ns = int(every.min()) if every.size else 0

    def seconds(ns: np.ndarray) -> np.ndarray:
        return (np.asarray(ns, dtype=np.int64) - recording.origin_ns).astype(float) * 1e-9

    recording.tf = TfTree.from_transforms(seconds(tf_ns), data.parents, data.children,
                                          np.array(data.translations, dtype=float).reshape(-1, 3),
                                          np.array(data.quaternions, dtype=float).reshape(-1, 4), static)
    if recording.tf.refused:
        recording.warnings.append(f"{recording.tf.refused} tf transforms refused (not finite, or a quaternion "
                                  "far from unit length), as tf2 refuses them")
    if recording.pose_topic is not None:
        recording.poses = PoseSamples(seconds(np.array(data.pose_stamps, dtype=np.int64)),
                                      np.array(data.pose_translations, dtype=float).reshape(-1, 3),
                                      np.array(data.pose_quaternions, dtype=float).reshape(-1, 4), data.pose_frames)
    if recording.camera_info_topic is not None:
        if not data.infos:
            raise RecordingError(f"the camera_info topic '{recording.camera_info_topic}' has no message", path=path,
                                 expected="at least one sensor_msgs/msg/CameraInfo message")
        recording.camera_info = data.infos[0]
        if any(not info.same_as(data.infos[0]) for info in data.infos[1:]):
            recording.warnings.append(f"the camera_info on {recording.camera_info_topic} changes during the "
                                      "recording: its first message is used")


def _xyz(vector) -> list[float]:
    return [float(vector.x), float(vector.y), float(vector.z)]


def _xyzw(quaternion) -> list[float]:
    return [float(quaternion.x), float(quaternion.y), float(quaternion.z), float(quaternion.w)]


def _pose_of(message, msgtype: str) -> tuple[list[float], list[float]]:
    """Translation and quaternion ``[x, y, z, w]`` of a pose message of one of :data:`POSE_TYPES`."""
    if msgtype.endswith("TransformStamped"):
        return _xyz(message.transform.translation), _xyzw(message.transform.rotation)
    pose = message.pose.pose if msgtype.endswith("PoseWithCovarianceStamped") else message.pose
    return _xyz(pose.position), _xyzw(pose.orientation)


def _field(message, name: str):
    """A CameraInfo field under its ROS 2 name (``k``) or its ROS 1 name (``K``)."""
    return getattr(message, name) if hasattr(message, name) else getattr(message, name.upper())


def _camera_info(message) -> CameraInfo:
    return CameraInfo(int(message.width), int(message.height), message.header.frame_id.lstrip("/"),
                      str(message.distortion_model),
                      np.array(_field(message, "k"), dtype=float).reshape(3, 3),
                      np.array(_field(message, "d"), dtype=float).reshape(-1),
                      np.array(_field(message, "r"), dtype=float).reshape(3, 3),
                      np.array(_field(message, "p"), dtype=float).reshape(3, 4))


def image_array(message, msgtype: str) -> np.ndarray:
    """The pixels of a ``sensor_msgs/Image`` or ``CompressedImage``: (H, W) or (H, W, 3), BGR.

    Raises
    ------
    RecordingError
        For an encoding not supported, or data shorter than the size the message states.
    """
    if msgtype.endswith("CompressedImage"):
        cv2 = import_cv2()
        image = cv2.imdecode(np.frombuffer(bytes(message.data), dtype=np.uint8), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise RecordingError("a compressed image cannot be decoded", expected="PNG or JPEG data",
                                 found=f"format '{message.format}'")
        return image[:, :, :3] if image.ndim == 3 else image
    encoding = str(message.encoding).lower()
    if encoding not in _ENCODINGS:
        raise RecordingError(f"image encoding '{message.encoding}' is not supported",
                             expected="one of " + ", ".join(_ENCODINGS))
    kind, channels, bgr = _ENCODINGS[encoding]
    dtype = np.dtype(kind).newbyteorder(">" if message.is_bigendian else "<")
    height, width, step = int(message.height), int(message.width), int(message.step)
    data = np.frombuffer(bytes(message.data), dtype=np.uint8)
    if step < width * channels * dtype.itemsize or data.size < height * step:
        raise RecordingError("an image message holds fewer bytes than its size says",
                             expected=f"{height} rows of {step} bytes, each at least {width * channels * dtype.itemsize}",
                             found=f"{data.size} bytes")
    rows = data[: height * step].reshape(height, step)[:, : width * channels * dtype.itemsize]
    pixels = rows.copy().view(dtype).reshape(height, width, channels).astype(dtype.newbyteorder("="))
    if channels == 1:
        return pixels[:, :, 0]
    return np.ascontiguousarray(pixels if bgr is None else pixels[:, :, bgr])


def read_sharpest_images(path: str | Path, topic: str, windows: list[tuple[float, float]], origin_ns: int,
                         score: Callable[[np.ndarray], float]) -> list[StillImage | None]:
    """For each time window, the image stamped in it with the highest ``score``.

    Images are decoded one at a time (the bag is streamed, never held in memory), and
    only those stamped inside a window.

    Parameters
    ----------
    windows : list of (start, end)
        s from ``origin_ns``, in time order, not overlapping.
    score : callable
        Image -> float, larger is better (:func:`camtip.recording.sharpness`); ties keep the
        earlier image.

    Returns
    -------
    list of StillImage or None
        One per window; None when no image is stamped in it.
    """
    path = str(path)
    starts = np.array([w[0] for w in windows], dtype=float)
    best: list[StillImage | None] = [None] * len(windows)
    with open_bag(path) as reader:
        _, _, connections = find_topic(reader, topic, IMAGE_TYPES, "image", path)
        for connection, bag_time, message in _messages(reader, connections, path):
            t = (_stamp_ns(message.header, bag_time) - origin_ns) * 1e-9
            k = int(np.searchsorted(starts, t, side="right")) - 1
            if k < 0 or t > windows[k][1]:
                continue
            try:
                image = image_array(message, connection.msgtype)
            except RecordingError as exc:
                exc.path = path
                raise
            value = score(image)
            if best[k] is None or value > best[k].sharpness:
                best[k] = StillImage(t, image, value)
    return best
