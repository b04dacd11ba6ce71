"""A folder of board images for the camera's own calibration (``camtip intrinsics``).

Every file of the folder whose name ends in ``.png``, ``.jpg``, ``.jpeg``, ``.bmp``,
``.tif`` or ``.tiff`` (any case) is an image, taken in natural order (``image-2`` before
``image-10``); other files are ignored, so a hand-eye folder (``image-%d.png`` with its
pose files) serves as it is. Images are read in grayscale
(:func:`camtip.io.image_files.read_grey_image`); all must have the size of the first. The board is found by
:func:`camtip.vision.detect.detect_board`: an image without it is named in a warning and
skipped.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from .._extras import require
from .image_files import read_grey_image
from ..errors import InputError

if TYPE_CHECKING:  # annotations only
    from ..vision.boards import BoardSpec

SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


class CalibrationImagesError(InputError):
    """A folder of calibration images cannot be used."""


@dataclass
class CalibrationImages:
    """The board's features in each image of a folder.

    Attributes
    ----------
    folder : str
    image_size : (int, int)
        Width, height, pixels.
    views : list of camtip.vision.intrinsics.CalibrationView
        One per image where the board was found, named by the file.
    files : list of str
        Every image file, in order.
    warnings : list of str
        One per image skipped, naming it and saying why.
    """

    folder: str
    image_size: tuple
    views: list
    files: list
    warnings: list = field(default_factory=list)


def _natural_key(path: Path):
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path.name)]


def image_files(folder: str | Path) -> list[Path]:
    """The image files of ``folder`` in natural order (module notes).

    Raises
    ------
    CalibrationImagesError
        When the folder does not exist or holds no image.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise CalibrationImagesError("no such folder", path=str(folder), expected="a folder of board images")
    files = sorted((p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in SUFFIXES), key=_natural_key)
    if not files:
        raise CalibrationImagesError("no images in the folder", path=str(folder),
                                     expected=f"image files ({', '.join(SUFFIXES)})", found="none")
    return files


def read_calibration_images(folder: str | Path, board: BoardSpec, *, method: str = "auto") -> CalibrationImages:
    """Detect ``board`` in every image of ``folder``.

    Parameters
    ----------
    folder : str or Path
    board : camtip.vision.boards.BoardSpec
    method : str
        The chessboard detector (:func:`camtip.vision.detect.detect_board`).

    Returns
    -------
    CalibrationImages
        Possibly without any view: counting them is the caller's job.

    Raises
    ------
    CalibrationImagesError
        For a missing or empty folder, or an image whose size is not the first one's.
    """
    require("cv2", "images")  # a missing OpenCV is said before any file is read

    from ..vision.detect import detect_board
    from ..vision.intrinsics import CalibrationView

    files = image_files(folder)
    size, views, warnings = None, [], []
    for path in files:
        image = read_grey_image(path)
        if image is None:
            warnings.append(f"{path}: cannot be read as an image; skipped")
            continue
        shape = (image.shape[1], image.shape[0])
        if size is None:
            size = shape
        elif shape != size:
            raise CalibrationImagesError("the images do not all have the same size", path=str(path),
                                         expected=f"{size[0]}x{size[1]} pixels (as {files[0].name})",
                                         found=f"{shape[0]}x{shape[1]}")
        detection = detect_board(image, board, method=method)
        if detection.found:
            views.append(CalibrationView(str(path), detection.image_points, detection.object_points))
        else:
            warnings.append(f"{path}: board not found: {detection.reason}; skipped")
    if size is None:
        raise CalibrationImagesError("no image in the folder can be read", path=str(folder),
                                     expected="PNG or JPEG images", found=f"{len(files)} unreadable files")
    return CalibrationImages(str(folder), size, views, [str(p) for p in files], warnings)
