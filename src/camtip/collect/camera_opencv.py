"""``--camera opencv:N``: a camera through OpenCV's ``cv2.VideoCapture(N)``.

The documented calls (OpenCV's ``cv::VideoCapture`` reference): the constructor with a device
index, ``isOpened()``, ``read()`` returning ``(ok, frame)`` (BGR, uint8) and ``release()``.
A capture device queues frames: :data:`FLUSH_FRAMES` are read and dropped first, so that the image
kept was taken after the robot settled.
"""

from __future__ import annotations

import numpy as np

from .._extras import require
from .backends import CameraError

FLUSH_FRAMES = 5
"""Frames read and dropped before the one kept (a driver's queue holds a few)."""


class OpenCVCamera:
    """The capture device ``index``."""

    def __init__(self, index: int) -> None:
        cv2 = require("cv2", "images", "--camera opencv:N")
        self.index = int(index)
        self.capture = cv2.VideoCapture(self.index)
        if not self.capture.isOpened():
            raise CameraError(f"OpenCV cannot open the camera {self.index} (cv2.VideoCapture({self.index}))")

    def grab(self) -> np.ndarray:
        for _ in range(FLUSH_FRAMES + 1):
            ok, frame = self.capture.read()
            if not ok or frame is None:
                raise CameraError(f"the camera {self.index} gave no image (cv2.VideoCapture.read)")
        return frame

    def close(self) -> None:
        self.capture.release()
