"""``--camera folder:PATH``: the newest image an external grabber writes into a folder.

At each grab the folder is polled (every :data:`POLL_S`) for an image file (``.png``, ``.jpg``,
``.jpeg``, ``.bmp``, ``.tif``) modified after the grab began, up to :data:`TIMEOUT_S`: the grabber
must keep writing images (a stream saved at a few frames per second, or one image per trigger), and
only an image written after the robot settled is taken. The file is read with OpenCV once its size
stops changing (a file still being written is not read).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .._extras import require
from .backends import CameraError

SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"}
POLL_S = 0.05
TIMEOUT_S = 10.0


class FolderCamera:
    """Images from ``folder``; ``clock`` and ``sleep`` are ``time.time`` and ``time.sleep`` (tests pass others)."""

    def __init__(self, folder: str | Path, *, timeout_s: float = TIMEOUT_S, clock=time.time, sleep=time.sleep) -> None:
        self.cv2 = require("cv2", "images", "--camera folder:PATH")
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise CameraError(f"{self.folder}: no such folder (--camera folder:PATH: the folder the grabber writes)")
        self.timeout_s, self.clock, self.sleep = timeout_s, clock, sleep
        self.taken: set[Path] = set()

    def _newest(self, after: float) -> Path | None:
        images = []
        for path in self.folder.iterdir():
            if path.suffix.lower() in SUFFIXES and path not in self.taken:
                try:
                    images.append((path.stat().st_mtime, path.name, path))
                except OSError:  # the grabber removed or replaced it meanwhile
                    continue
        fresh = [item for item in images if item[0] >= after]
        return max(fresh)[2] if fresh else None

    def grab(self) -> np.ndarray:
        began = self.clock()
        while self.clock() - began <= self.timeout_s:
            path = self._newest(began)
            if path is not None:
                size = path.stat().st_size
                self.sleep(POLL_S)
                if path.stat().st_size == size:
                    image = self.cv2.imread(str(path), self.cv2.IMREAD_UNCHANGED)
                    if image is None:
                        raise CameraError(f"{path}: not an image OpenCV can read")
                    self.taken.add(path)
                    return image
            self.sleep(POLL_S)
        raise CameraError(f"{self.folder}: no new image within {self.timeout_s:g} s (the grabber must keep writing "
                          "images into it)")

    def close(self) -> None:
        pass
