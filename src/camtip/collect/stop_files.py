"""A stop's files written as one complete set, or not at all.

A stop ``N`` is ``image-N.png``, ``pose_fPe_N.yaml`` (ViSP's pose vector of the end effector in the
robot base) and ``configuration_N`` (one line: the joint values, comma-separated, in the URDF's
order). Each is written to a temporary file in the folder and flushed to disk; then they are renamed
into place, the image last. An error or Ctrl-C before the last rename removes what was already renamed,
so a stop is in the folder with its three files or not at all; :func:`complete_stops` is what
``--resume`` takes as done.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from ..errors import OutputError
from ..io.handeye_names import CONFIGURATION_NAME, IMAGE_NAME, ROBOT_POSE_NAME


def stop_names(number: int) -> list[str]:
    """The file names of stop ``number``, in the order they are renamed into place (the image last)."""
    return [CONFIGURATION_NAME.format(number), ROBOT_POSE_NAME.format(number), IMAGE_NAME.format(number)]


def configuration_text(joints: np.ndarray) -> str:
    """``configuration_N``: one line of joint values, comma-separated (``repr`` of each float: exact)."""
    return ",".join(repr(float(v)) for v in joints) + "\n"


def pose_text(bMe: np.ndarray, header: str) -> str:
    """``pose_fPe_N.yaml``: as :func:`camtip.io.visp_yaml.write_pose_vector` writes it."""
    from ..io.visp_yaml import pose_vector_text

    return pose_vector_text(bMe, header=header)


def png_bytes(image: np.ndarray) -> bytes:
    """The PNG of an 8-bit image."""
    from .._extras import require

    cv2 = require("cv2", "images")
    ok, data = cv2.imencode(".png", image)
    if not ok:
        raise OutputError("OpenCV cannot encode the image as PNG")
    return data.tobytes()


def write_stop(folder: Path, number: int, image: np.ndarray, bMe: np.ndarray, joints: np.ndarray,
               header: str) -> list[Path]:
    """Write stop ``number`` into ``folder`` as one set (module notes); returns the three paths."""
    contents = [configuration_text(joints).encode(), pose_text(bMe, header).encode(), png_bytes(image)]
    targets = [folder / name for name in stop_names(number)]
    temporaries: list[Path] = []
    renamed: list[Path] = []
    try:
        for target, data in zip(targets, contents):
            handle, name = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".tmp")
            temporaries.append(Path(name))
            with os.fdopen(handle, "wb") as stream:
                stream.write(data)
                stream.flush()
                os.fsync(stream.fileno())
        for temporary, target in zip(temporaries, targets):
            os.replace(temporary, target)
            renamed.append(target)
    except BaseException as exc:
        for path in temporaries + renamed:
            path.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise OutputError(f"cannot write stop {number} ({exc.strerror or exc})", path=str(folder)) from exc
        raise
    return targets


def complete_stops(folder: Path, numbers: list[int]) -> list[int]:
    """The stops of ``numbers`` whose three files are all in ``folder``."""
    return [n for n in numbers if all((folder / name).is_file() for name in stop_names(n))]


def remove_partial(folder: Path, number: int) -> None:
    """Remove the files of a stop that is not complete (left by a crash of the system itself)."""
    for name in stop_names(number):
        (folder / name).unlink(missing_ok=True)
