"""``camtip extract``: hand-eye pose pairs (and images) from a ROS 2 recording."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError

if TYPE_CHECKING:
    from ..io.rosbag import CameraInfo
    from ..model import StopCriteria
    from ..recording import Chain, SkippedStop, Stop


@dataclass
class ExtractResult:
    """What :func:`extract` found in a recording, and the files it wrote.

    Attributes
    ----------
    bag : str
    ros_version : int
        1 or 2.
    chain : camtip.recording.Chain
        The tf chain from the base to the end effector.
    stops : list of camtip.recording.Stop
        Kept, numbered 1, 2, ... in time order (the ``k`` of the files); times in s from
        ``origin_ns``.
    skipped : list of camtip.recording.SkippedStop
        Still intervals not used, with the reason.
    criteria : camtip.recording.StopCriteria
    origin_ns : int
        The earliest stamp of tf and the pose topic, ns: times count from it.
    pose_topic, pose_type : str or None
    image_topic, camera_info_topic : str or None
    camera_info : camtip.io.rosbag.CameraInfo or None
        As written to ``camera_info.yaml``.
    out : Path or None
        The folder written, None when nothing was written.
    files : list of Path
    warnings : list of str
    configuration : str
        ``"eye_in_hand"`` or ``"eye_to_hand"`` (the camera fixed in the cell, the board on the flange):
        the same files, the next command and the frame check differ.
    """

    bag: str
    ros_version: int
    chain: Chain
    stops: list[Stop]
    skipped: list[SkippedStop]
    criteria: StopCriteria
    origin_ns: int
    pose_topic: str | None = None
    pose_type: str | None = None
    image_topic: str | None = None
    camera_info_topic: str | None = None
    camera_info: CameraInfo | None = None
    out: Path | None = None
    files: list[Path] | None = None
    warnings: list[str] | None = None
    configuration: str = "eye_in_hand"

    @property
    def pose_frames(self) -> list[str]:
        """The frames the pose messages used are expressed in (one, unless the warnings say otherwise)."""
        return sorted({frame for stop in self.stops for frame in stop.frames})


def extract(bag: str | Path, *, base: str, end_effector: str, pose_topic: str | None = None,
            image_topic: str | None = None, camera_info_topic: str | None = None, out: str | Path | None = None,
            criteria: StopCriteria | None = None, configuration: str = "eye_in_hand") -> ExtractResult:
    """Hand-eye pose pairs from a recording: one per stop of the robot.

    Reads the bag's tf, composes the chain from ``base`` to ``end_effector``, finds the
    stops (:func:`camtip.recording.find_stops`) and, for each, averages the end-effector
    pose and the pose topic's messages stamped in the stop (margins excluded), and picks
    the sharpest image. See ``docs/extract.md``.

    Parameters
    ----------
    bag : path
        A ROS 1 ``.bag`` file or a ROS 2 bag folder (sqlite3 or mcap).
    base, end_effector : str
        tf frames (leading slashes ignored).
    pose_topic : str, optional
        ``geometry_msgs`` PoseStamped, PoseWithCovarianceStamped or TransformStamped: the
        target in the camera (``cMo``). A stop without a valid message in it is skipped.
    image_topic : str, optional
        ``sensor_msgs`` Image or CompressedImage; a stop without an image is skipped.
    camera_info_topic : str, optional
        Default ``<image namespace>/camera_info``.
    out : path, optional
        Folder to write into (created); nothing is written without it.
    criteria : camtip.recording.StopCriteria, optional
    configuration : str
        ``"eye_in_hand"`` (default): the camera on the end effector, the pose topic the target in it;
        ``"eye_to_hand"``: the camera fixed in the cell, the pose topic the board on the flange in the
        camera frame. The files are the same (``camtip handeye [--eye-to-hand]`` reads them); a warning
        says when the pose messages' frame hangs in tf where the other configuration puts the camera.

    Returns
    -------
    ExtractResult

    Raises
    ------
    RecordingError
        Unreadable bag, unknown frame or topic, broken chain, no usable stop; nothing is written.
    InputError
        Bad criteria, neither topic, or an output folder that already holds extracted files.
    MissingDependencyError
        rosbags (or, for images, OpenCV) is not installed.
    """
    from ..errors import RecordingError
    from ..io.extract_files import check_output_folder, extraction_writers, write_files
    from ..io.rosbag import import_cv2, read_recording, read_sharpest_images
    from ..recording import StopCriteria, find_stops, sharpness

    criteria = criteria or StopCriteria()
    criteria.check()
    if pose_topic is None and image_topic is None:
        raise InputError("nothing to extract", expected="a pose topic, an image topic, or both")
    if image_topic is not None:
        import_cv2()  # before reading anything
    if out is not None:
        check_output_folder(out, [bag])
    recording = read_recording(bag, pose_topic=pose_topic, image_topic=image_topic,
                               camera_info_topic=camera_info_topic)
    try:
        chain = recording.tf.chain(base, end_effector)
        search = find_stops(chain, criteria, recording.poses)
    except RecordingError as exc:
        raise _located(exc, bag)
    warnings = list(recording.warnings) + _clock_warnings(chain, recording)
    images = []
    if image_topic is not None and search.stops:
        images = read_sharpest_images(bag, recording.image_topic, [s.window for s in search.stops],
                                      recording.origin_ns, sharpness)
        for stop, image in zip(search.stops, images):
            if image is not None:
                stop.image_stamp, stop.sharpness = image.stamp, image.sharpness
        search = search.without({i: "no image" for i, image in enumerate(images) if image is None})
        images = [image for image in images if image is not None]
    if not search.stops:
        raise RecordingError("no usable stop in the recording", path=str(bag),
                             expected=f"the end effector still for at least {criteria.min_duration:g} s with "
                                      "the messages asked for", found=_skipped_counts(search.skipped))
    result = ExtractResult(str(bag), recording.ros_version, chain, search.stops, search.skipped, criteria,
                           recording.origin_ns, recording.pose_topic, recording.pose_type, recording.image_topic,
                           recording.camera_info_topic, warnings=warnings)
    if recording.camera_info is not None:
        result.camera_info = _camera_info_to_write(recording.camera_info, images, warnings)
    if len(result.pose_frames) > 1:
        warnings.append(f"the pose messages used are in different frames ({', '.join(result.pose_frames)}): "
                        "the pose_cPo files mix them")
    result.configuration = configuration
    warnings += _camera_mount_warnings(recording.tf, result.pose_frames, base, end_effector, configuration)
    if out is not None:
        result.out = Path(out)
        result.files = write_files(out, extraction_writers(result.stops, images, result.camera_info, str(bag),
                                                           configuration))
    return result


def _camera_mount_warnings(tf, frames: list[str], base: str, end_effector: str, configuration: str) -> list[str]:
    """A warning per pose-message frame that tf puts where the other configuration has the camera: rigidly on
    the end effector (only static edges from it) for eye-to-hand, rigidly on the base for eye-in-hand."""
    from ..errors import RecordingError
    from ..recording import normalise_frame

    warnings = []
    for frame in frames:
        try:
            on_hand, fixed = (not tf.chain(end_effector, frame).dynamic), (not tf.chain(base, frame).dynamic)
        except RecordingError:  # not in tf, or the base or the end effector itself: nothing to compare
            continue
        if configuration == "eye_to_hand" and on_hand and not fixed:
            warnings.append(f"the pose messages' frame {frame} moves with the end effector in tf (only static "
                            f"transforms from {normalise_frame(end_effector)}): the camera looks mounted on the robot; "
                            "if so, extract and run camtip handeye without --eye-to-hand")
        elif configuration == "eye_in_hand" and fixed and not on_hand:
            warnings.append(f"the pose messages' frame {frame} is fixed to the base in tf (only static transforms "
                            f"from {normalise_frame(base)}): the camera looks fixed in the cell; if so, extract and "
                            "run camtip handeye with --eye-to-hand")
    return warnings


def _located(exc: InputError, path: str | Path) -> InputError:
    """``exc`` naming ``path`` when it names no file yet."""
    if exc.path is None:
        exc.path = str(path)
        exc.args = (str(exc),)
    return exc


def _skipped_counts(skipped) -> str:
    """``2 still intervals skipped: 1 too short, 1 no pose message`` (or that none was still)."""
    if not skipped:
        return "no interval in which the end effector was still"
    reasons: dict[str, int] = {}
    for item in skipped:
        key = item.reason.split(" (")[0]
        reasons[key] = reasons.get(key, 0) + 1
    longest = max(item.duration for item in skipped)
    return (f"{len(skipped)} still intervals, all skipped: "
            + ", ".join(f"{n} {reason}" for reason, n in reasons.items()) + f"; the longest lasts {longest:.2f} s")


def _clock_warnings(chain, recording) -> list[str]:
    """A warning when the pose messages' stamps fall outside the tf stamps (two clocks?)."""
    poses = recording.poses
    if poses is None or poses.stamps.size == 0:
        return [f"the pose topic {recording.pose_topic} has no message"] if poses is not None else []
    start, end = chain.span
    if poses.stamps.max() < start or poses.stamps.min() > end:
        return [f"the stamps of {recording.pose_topic} ({poses.stamps.min():.3f} to {poses.stamps.max():.3f} s) "
                f"do not overlap those of the tf chain ({start:.3f} to {end:.3f} s): two clocks (sim time?)"]
    return []


def _camera_info_to_write(info, images, warnings: list[str]):
    """The camera_info to write: a recording without distortion gets plumb_bob zeros; size checked."""
    from dataclasses import replace

    if info.D.size == 0 and not info.distortion_model:
        warnings.append("camera_info records no distortion: written as plumb_bob with zero coefficients")
        info = replace(info, distortion_model="plumb_bob", D=np.zeros(5))
    sizes = {image.image.shape[1::-1] for image in images}
    if sizes and sizes != {(info.width, info.height)}:
        warnings.append(f"camera_info says {info.width}x{info.height} px but the images are "
                        + ", ".join(f"{w}x{h}" for w, h in sorted(sizes)) + " px")
    return info


def extract_text(result) -> str:
    from ..report.extract import format_extract

    return format_extract(result)
