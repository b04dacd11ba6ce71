"""Board images read from disk and written as PNG: through a byte buffer, so that no file name can crash the codec.

``cv2.imread`` takes the path as a C string: a name that is not UTF-8 (``x\\xff.png``, or a folder
``dat\\xffa``) crashed it (SIGSEGV). Here the bytes are read by Python (any name the file system
holds, as a ``Path`` with its undecodable bytes kept) and decoded by ``cv2.imdecode``; PNGs are encoded by
``cv2.imencode`` and written by Python, atomically (:func:`write_png`, the one PNG writer).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._extras import require
from ..errors import InputError
from .files import atomic_write_bytes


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


def png_bytes(image: np.ndarray, name: str = "an image") -> bytes:
    """``image`` (H, W) or (H, W, 3) BGR, uint8 or uint16, encoded as PNG (lossless).

    Raises
    ------
    InputError
        When OpenCV cannot encode it (``name`` says which image).
    """
    cv2 = require("cv2", "images")
    expected, found = "uint8 or uint16 pixels, 1, 3 or 4 channels", f"{image.dtype} of shape {image.shape}"
    try:
        ok, encoded = cv2.imencode(".png", image)
    except cv2.error as exc:  # an empty image, or a channel count PNG has not
        raise InputError(f"{name} cannot be encoded as PNG", expected=expected, found=found) from exc
    if not ok:
        raise InputError(f"{name} cannot be encoded as PNG", expected=expected, found=found)
    return encoded.tobytes()


def write_png(path: str | Path, image: np.ndarray) -> None:
    """``image`` as PNG at ``path`` (:func:`png_bytes`), atomically: a complete file or none."""
    atomic_write_bytes(path, png_bytes(image, Path(path).name))
