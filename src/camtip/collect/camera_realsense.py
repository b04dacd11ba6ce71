"""``--camera realsense[:SERIAL]``: the colour stream of an Intel RealSense camera through
``pyrealsense2`` (the extra ``camtip[realsense]``).

The documented calls (librealsense's Python wrapper, ``pyrealsense2``: "pipeline", "config"):
``rs.pipeline()``, ``rs.config()`` with ``enable_device(serial)`` and ``enable_stream(rs.stream.color,
width, height, rs.format.bgr8, fps)``, ``pipeline.start(config)``, ``pipeline.wait_for_frames(timeout_ms)``
and its ``get_color_frame()``, whose ``get_data()`` is the image buffer; ``pipeline.stop()``.
The auto-exposure queue is flushed: :data:`FLUSH_FRAMES` framesets are dropped before the one kept.
"""

from __future__ import annotations

import numpy as np

from .._extras import require
from .backends import CameraError

FLUSH_FRAMES = 5
FPS = 30
TIMEOUT_MS = 5000


class RealSenseCamera:
    """The colour stream (``width`` x ``height``, the plan's image size) of the camera ``serial``
    (any one when empty)."""

    def __init__(self, serial: str, width: int, height: int) -> None:
        rs = require("pyrealsense2", "realsense", "--camera realsense (an Intel RealSense camera)")
        self.serial = serial
        self.pipeline = rs.pipeline()
        config = rs.config()
        if serial:
            config.enable_device(serial)
        config.enable_stream(rs.stream.color, int(width), int(height), rs.format.bgr8, FPS)
        try:
            self.pipeline.start(config)
        except RuntimeError as exc:
            raise CameraError(f"cannot start the RealSense camera {serial or '(any)'} at {width} x {height}: "
                              f"{exc}") from exc

    def grab(self) -> np.ndarray:
        try:
            for _ in range(FLUSH_FRAMES + 1):
                frames = self.pipeline.wait_for_frames(TIMEOUT_MS)
        except RuntimeError as exc:
            raise CameraError(f"the RealSense camera {self.serial or '(any)'} gave no frame: {exc}") from exc
        colour = frames.get_color_frame()
        if not colour:
            raise CameraError(f"the RealSense camera {self.serial or '(any)'} gave no colour frame")
        return np.asanyarray(colour.get_data()).copy()

    def close(self) -> None:
        self.pipeline.stop()
