"""The folder ``camtip extract`` writes: hand-eye pose pairs, robot poses, images, intrinsics.

Per stop ``k`` (1, 2, ... in time order):

- ``pose_fPe_k.yaml``: the end effector in the robot base (ViSP's ``vpPoseVector``,
  :func:`camtip.io.visp_yaml.write_pose_vector`);
- ``pose_cPo_k.yaml``: the mean pose message of the stop, in the message's frame;
- ``image-k.png``: the sharpest still image of the stop;

and once ``robot_poses.csv`` (header ``tx,ty,tz,qx,qy,qz,qw``, one line per stop: the end
effector in the base, m, quaternion x y z w) and ``camera_info.yaml`` (ROS
camera_calibration_parsers' layout).

Every file is prepared in memory first (PNG images encoded); the folder is refused when it already holds a file
of these names (an old extraction with more stops would leave stale pairs); each file is
written atomically, and when one write fails the files already written are removed.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .. import se3
from ..errors import InputError
from .camera_model import camera_info_text
from .files import atomic_write_bytes, refuse_overwriting_inputs
from .image_files import png_bytes
from .handeye_names import BOARD_POSE_NAME, CAMERA_INFO_NAME, CAMERA_XML_NAME, IMAGE_NAME, POSE_PATTERN, ROBOT_POSE_NAME
from .visp_yaml import write_pose_vector

ROBOT_POSES_HEADER = "tx,ty,tz,qx,qy,qz,qw"
ROBOT_POSES_NAME = "robot_poses.csv"
_OUTPUT_NAMES = re.compile(rf"^({POSE_PATTERN}|image-\d+\.png|{re.escape(ROBOT_POSES_NAME)}"
                           rf"|{re.escape(CAMERA_INFO_NAME)}|{re.escape(CAMERA_XML_NAME)})$")


def existing_outputs(folder: str | Path) -> list[str]:
    """Names in ``folder`` that an extraction writes or that ``camtip handeye`` would read with them."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return sorted(entry.name for entry in folder.iterdir() if _OUTPUT_NAMES.match(entry.name))


def check_output_folder(folder: str | Path, inputs: list[str | Path]) -> None:
    """Raise InputError unless ``folder`` can take an extraction.

    It may be missing (it is created) or hold other files, but no file an extraction
    writes, nor ``pose_rPe_*``/``camera.xml`` (``camtip handeye`` would mix them in), and
    it must not be an input.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise InputError("is not a folder", path=str(folder), expected="a folder for the extracted files")
    refuse_overwriting_inputs([("--out", folder)], inputs)
    taken = existing_outputs(folder)
    if taken:
        shown = ", ".join(taken[:5]) + (f", ... ({len(taken) - 5} more)" if len(taken) > 5 else "")
        raise InputError("the folder already holds extracted files", path=str(folder),
                         expected="an empty or new folder (old pose pairs would mix with the new ones)",
                         found=shown)


def robot_poses_csv(bMe: np.ndarray) -> str:
    """``tx,ty,tz,qx,qy,qz,qw`` and one line per pose (N, 4, 4), full precision (``repr``)."""
    lines = [ROBOT_POSES_HEADER]
    for pose in np.asarray(bMe, dtype=float).reshape(-1, 4, 4):
        values = list(pose[:3, 3]) + list(se3.matrix_to_quaternion(pose[:3, :3]))
        lines.append(",".join(repr(float(v)) for v in values))
    return "\n".join(lines) + "\n"


def camera_info_yaml(info) -> str:
    """The ROS camera_info YAML (:func:`camtip.io.camera_model.camera_info_text`) of a
    :class:`~camtip.io.rosbag.CameraInfo`, its distortion model, rectification and projection as recorded."""
    return camera_info_text(info.width, info.height, info.camera_name or "camera", info.K, info.distortion_model,
                            info.D, info.R, info.P)


def pose_writer(aMb: np.ndarray, header: str = "") -> Callable[[Path], None]:
    """A writer of ``aMb`` (4, 4) as a ViSP pose vector (:func:`camtip.io.visp_yaml.write_pose_vector`)."""
    pose = np.array(aMb, dtype=float)
    return lambda path: write_pose_vector(path, pose, header=header)


def bytes_writer(data: bytes) -> Callable[[Path], None]:
    """A writer of ``data``, atomically."""
    return lambda path: atomic_write_bytes(path, data)


def write_files(folder: str | Path, files: dict[str, Callable[[Path], None]]) -> list[Path]:
    """Run ``{name: writer}`` into ``folder`` (created with its parents); each writer is atomic.

    The contents are computed before this call: what is left to fail is the disk.

    When a write fails, the files written so far (and the folder, if this call created it)
    are removed before the error propagates.

    Returns
    -------
    list of Path
        The files written, in the order given.
    """
    folder = Path(folder)
    created = not folder.exists()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder ({exc.strerror})", path=str(folder)) from exc
    written: list[Path] = []
    try:
        for name, write in files.items():
            write(folder / name)
            written.append(folder / name)
    except BaseException:
        for path in written:
            path.unlink(missing_ok=True)
        if created:
            try:
                folder.rmdir()
            except OSError:
                pass
        raise
    return written


def extraction_writers(stops: list, images: list, camera_info, source: str,
                       configuration: str = "eye_in_hand") -> dict[str, Callable[[Path], None]]:
    """The writers of an extraction, by file name; PNG and YAML texts are computed here.

    Parameters
    ----------
    stops : list of camtip.recording.Stop
        Numbered 1, 2, ...; ``cMo`` None writes no ``pose_cPo`` file.
    images : list of camtip.io.rosbag.StillImage
        One per stop, or empty.
    camera_info : camtip.io.rosbag.CameraInfo or None
    source : str
        Named in the pose files' header comment.
    configuration : str
        ``"eye_to_hand"``: the pose files' comment says the target is the board on the flange seen by
        the fixed camera (the files are the same).
    """
    from .files import comment_rows

    source = " ".join(comment_rows(source))
    files: dict[str, Callable[[Path], None]] = {}
    for stop in stops:
        k = stop.number
        when = f"camtip extract: stop {k} of {source}, still from {stop.start:.3f} s to {stop.end:.3f} s"
        files[ROBOT_POSE_NAME.format(k)] = pose_writer(stop.bMe, f"{when}\nthe end effector in the robot base (bMe)")
        if stop.cMo is not None:
            target = "the board on the flange in the fixed camera, " if configuration == "eye_to_hand" else ""
            files[BOARD_POSE_NAME.format(k)] = pose_writer(
                stop.cMo, f"{when}\n{target}mean of {stop.messages} pose messages, in frame {', '.join(stop.frames)}")
    for stop, image in zip(stops, images):
        files[IMAGE_NAME.format(stop.number)] = bytes_writer(png_bytes(image.image))
    files[ROBOT_POSES_NAME] = bytes_writer(robot_poses_csv(np.array([s.bMe for s in stops])).encode("utf-8"))
    if camera_info is not None:
        files[CAMERA_INFO_NAME] = bytes_writer(camera_info_yaml(camera_info).encode("utf-8"))
    return files
