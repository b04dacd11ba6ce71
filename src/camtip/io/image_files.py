"""Board images read from disk: through a byte buffer, so that no file name can crash the decoder.

``cv2.imread`` takes the path as a C string: a name that is not UTF-8 (``x\\xff.png``, or a folder
``dat\\xffa``) crashed it (SIGSEGV). Here the bytes are read by Python (any name the file system
holds, as a ``Path`` with its undecodable bytes kept) and decoded by ``cv2.imdecode``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._extras import require


def read_grey_image(path: str | Path) -> np.ndarray | None:
    """The image at ``path`` in grayscale (H, W) uint8, or None when it cannot be read or decoded."""
    cv2 = require("cv2", "images")
    try:
        data = np.fromfile(Path(path), dtype=np.uint8)
    except (OSError, ValueError):
        return None
    if data.size == 0:
        return None  # imdecode asserts on an empty buffer
    return cv2.imdecode(data, cv2.IMREAD_GRAYSCALE)
