"""A hand-eye image folder: board images paired with robot poses, each turned into ``cMo``.

The layout of :mod:`camtip.io.handeye_folder` (listed there): ``image-k.png`` (or .jpg, .jpeg) paired by number
with the robot pose files ``pose_fPe_k.yaml`` (or ``pose_rPe_k``), the intrinsics in ``camera.xml`` /
``camera_info.yaml``. Numbers may have gaps; ``pose_cPo_k.yaml`` files (poses ViSP computed from the images)
are ignored, and so is any other file. Images are read in grayscale (:func:`camtip.io.image_files.read_grey_image`).

The target is any :class:`camtip.vision.boards.BoardSpec` (chessboard, ChArUco, circle
grid, AprilGrid, single marker: its features are corners or circle centres); a single
marker adds a warning on its accuracy.

Each image is skipped, with a warning naming the file, when it cannot be read, its size
is not the intrinsics', the board is not (wholly) found in it, or no robot pose file has
its number; a robot pose file without an image is a warning too. The others give a
:class:`BoardView`: ``bMe``, ``cMo`` and the covariance of ``cMo`` (see
:mod:`camtip.vision.pnp`).

Corner noise (``pixel_sigma``): by default **pooled** over the usable images,
``sigma^2 = sum_i sum_k |r_ik|^2 / sum_i (2 M_i - 6)``: every image comes from the same
camera, detector and board, so one noise level serves all, and 20 images of 54 corners
estimate it to about 3% where one image leaves 14% (``sqrt(2 / 102)``), a scatter that
would make some images' covariances too small by chance. ``"per-image"`` uses each
image's own residuals; a number is taken as given.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._extras import require
from .image_files import read_grey_image
from ..errors import InputError
from .camera_model import CameraIntrinsics, default_intrinsics_path, read_intrinsics
from .handeye_folder import HandEyeFiles, list_handeye_folder
from .handeye_names import IMAGE_NAME
from .visp_yaml import read_pose_vector

if TYPE_CHECKING:  # annotations only
    from ..vision.boards import BoardSpec


class ImageFolderError(InputError):
    """A hand-eye image folder cannot be used."""


SIZE_CHECKS = 5
"""Images without a board searched for a chessboard of any size when too few are usable (0.3 s each). The size
most of them show is suggested: OpenCV's search sometimes takes the board's outer edge for one more row."""


@dataclass
class ImageRecord:
    """What became of one image file.

    Attributes
    ----------
    file : str
        The image's path.
    index : int
        Its number ``k``.
    found : bool
        Whether the board was found in it.
    used : bool
        Whether it gave a pose (found, and a robot pose file has its number).
    reprojection_rms_px : float or None
        RMS distance of the detected corners from those predicted by its ``cMo``, pixels.
    reason : str
        Why it was not used ("" when used).
    """

    file: str
    index: int
    found: bool
    used: bool
    reprojection_rms_px: float | None
    reason: str = ""

    def as_dict(self) -> dict:
        """``{file, index, found, used, reprojection_rms_px, reason}``: the result JSON's ``images`` entry."""
        return {"file": self.file, "index": self.index, "found": self.found, "used": self.used,
                "reprojection_rms_px": self.reprojection_rms_px, "reason": self.reason}


@dataclass(eq=False)
class BoardView:
    """One usable image: the robot pose and the board pose it was taken at.

    Attributes
    ----------
    index : int
        The file number ``k``.
    image_file, robot_file : str
    bMe : ndarray, shape (4, 4)
        The end effector in the robot base (from the robot pose file).
    cMo : ndarray, shape (4, 4)
        The board in the camera's optical frame, from the image.
    covariance : ndarray, shape (6, 6)
        Of the right twist ``d`` of ``cMo`` (board frame, m and rad) at ``pixel_sigma``.
    reprojection_rms_px : float
    pixel_sigma : float
        The corner noise the covariance assumes, pixels.
    image_points : ndarray, shape (M, 2)
        The detected corners, pixels.
    residuals_px : ndarray, shape (M, 2)
        Detected minus predicted corners, pixels.
    object_points : ndarray, shape (M, 3)
        The same corners in the board frame, m.
    ids : ndarray of int, shape (M,)
    information : ndarray, shape (6, 6)
        ``J^T J`` of the pose fit: ``covariance = pixel_sigma^2 inv(information)``.
    own_sigma : float
        The noise this image's residuals alone give, pixels.
    freedom : float
        The degrees of freedom of ``own_sigma`` (``2M - 6`` for M independent corners).
    """

    index: int
    image_file: str
    robot_file: str
    bMe: np.ndarray
    cMo: np.ndarray
    covariance: np.ndarray
    reprojection_rms_px: float
    pixel_sigma: float
    image_points: np.ndarray
    residuals_px: np.ndarray
    object_points: np.ndarray
    ids: np.ndarray
    information: np.ndarray
    own_sigma: float
    freedom: float = float("inf")

    @property
    def covariance_bound(self) -> float:
        """The largest factor on ``covariance`` this image's own corner residuals allow: its corner variance's
        99.9 % upper confidence limit, ``own_sigma^2 freedom / chi2_0.001(freedom)``, over ``pixel_sigma^2``."""
        from ..estimation.stats import chi2_quantile

        if not np.isfinite(self.freedom) or self.freedom < 1:
            return float("inf")
        dof = int(round(self.freedom))
        return float((self.own_sigma / self.pixel_sigma) ** 2 * dof / chi2_quantile(COVARIANCE_BOUND_P, dof))


COVARIANCE_BOUND_P = 0.001
"""The lower chi-square quantile of :attr:`BoardView.covariance_bound`: a board pose's covariance inflated beyond
it is more than its image's corner residuals allow (p < 0.001)."""


@dataclass
class ImageFolder:
    """The board poses of a hand-eye image folder.

    Attributes
    ----------
    folder : str
    board : camtip.vision.boards.BoardSpec
    intrinsics : CameraIntrinsics
    views : list of BoardView
        The usable images, by number.
    records : list of ImageRecord
        Every image file, by number.
    warnings : list of str
        One per skipped image or lonely robot pose file, naming the file.
    pixel_sigma : float or None
        The corner noise every covariance assumes (pooled or given), pixels; None per image.
    noise : str
        ``"pooled"``, ``"per-image"`` or ``"given"``.
    robot_frame : str
        ``"fPe"`` or ``"rPe"``.
    files : HandEyeFiles or None
        The folder's listing.
    """

    folder: str
    board: BoardSpec
    intrinsics: CameraIntrinsics
    views: list[BoardView]
    records: list[ImageRecord]
    warnings: list[str] = field(default_factory=list)
    pixel_sigma: float | None = None
    noise: str = "pooled"
    robot_frame: str = "fPe"
    files: HandEyeFiles | None = None

    def tally(self, *, size_checks: int = SIZE_CHECKS) -> str:
        """What the images gave, for a message: in how many the board was found and used, and for a
        chessboard found in too few, the inner-corner count the images show (tried on at most
        ``size_checks`` of the images without a board)."""
        found = sum(record.found for record in self.records)
        text = (f"the board was found in {found} of {len(self.records)} images, {len(self.views)} of them used "
                "(with a robot pose and a board pose)")
        unusable = Counter(r.reason for r in self.records if not r.found and not _board_missed(r))
        text += "".join(f"; {count} {'image' if count == 1 else 'images'}: {reason}"
                        for reason, count in unusable.items())  # unreadable, or another size than the intrinsics
        if self.board.kind != "chessboard" or not any(_board_missed(r) for r in self.records):
            return text
        given = f"{self.board.columns}x{self.board.rows}"
        text += (f"; --board-size {given} counts the INNER corners of a chessboard, columns x rows "
                 f"(a board of {self.board.columns + 1} x {self.board.rows + 1} squares is {given})")
        shown = self._chessboard_size_shown(size_checks)
        if shown is not None and sorted(shown) != sorted((self.board.columns, self.board.rows)):
            columns, rows = shown if self.board.columns >= self.board.rows else shown[::-1]
            text += f"; the images show {columns}x{rows} inner corners: try --board-size {columns}x{rows}"
        return text

    def _chessboard_size_shown(self, checks: int) -> tuple[int, int] | None:
        """The inner corners (more, fewer) that most of ``checks`` images without a board show (ties: the first
        image's), or None when none shows a chessboard."""
        require("cv2", "images")  # a missing OpenCV is said before any file is read

        from ..vision.detect import chessboard_size_in

        sizes = []
        for record in [r for r in self.records if _board_missed(r)][:checks]:
            image = read_grey_image(record.file)
            size = None if image is None else chessboard_size_in(image)
            if size is not None:
                sizes.append(size)
        return max(sizes, key=sizes.count) if sizes else None

    def configurations(self) -> np.ndarray | None:
        """The joint values of the usable images, shape (N, n), or None
        (:meth:`camtip.io.handeye_folder.HandEyeFiles.configurations_of`)."""
        return None if self.files is None else self.files.configurations_of(self.indices, ImageFolderError)

    @property
    def indices(self) -> list[int]:
        """The file numbers of the usable images, ascending."""
        return [view.index for view in self.views]

    @property
    def bMe(self) -> np.ndarray:
        """(N, 4, 4)."""
        return np.array([view.bMe for view in self.views]).reshape(-1, 4, 4)

    @property
    def cMo(self) -> np.ndarray:
        """(N, 4, 4)."""
        return np.array([view.cMo for view in self.views]).reshape(-1, 4, 4)

    @property
    def covariances(self) -> np.ndarray:
        """(N, 6, 6)."""
        return np.array([view.covariance for view in self.views]).reshape(-1, 6, 6)

    @property
    def covariance_bounds(self) -> np.ndarray:
        """(N,) :attr:`BoardView.covariance_bound` of each view."""
        return np.array([view.covariance_bound for view in self.views], dtype=float)


def read_image_folder(folder: str | Path, board: BoardSpec, *, intrinsics: CameraIntrinsics | str | Path | None = None,
                      pixel_sigma: float | str = "pooled", method: str = "auto") -> ImageFolder:
    """Detect the board in every image of a hand-eye folder and compute each ``cMo``.

    Parameters
    ----------
    folder : str or Path
    board : camtip.vision.boards.BoardSpec
    intrinsics : CameraIntrinsics, or a path, optional
        By default :func:`camtip.io.camera_model.default_intrinsics_path` of the folder.
    pixel_sigma : float, "pooled" or "per-image"
        The corner noise for the covariances (module notes).
    method : str
        The chessboard detector (:func:`camtip.vision.detect.detect_board`).

    Returns
    -------
    ImageFolder
        With the usable images in ``views`` (possibly none: counting them is the caller's
        job) and one record per image file.

    Raises
    ------
    ImageFolderError
        When the folder does not exist, holds no image, or holds both ``fPe`` and
        ``rPe`` files.
    camtip.io.camera_model.CameraModelError, camtip.io.visp_yaml.HandEyeFileError
        For a bad intrinsics file or robot pose file.
    """
    require("cv2", "images")  # a missing OpenCV is said before any file is read

    from ..vision.detect import detect_board
    from ..vision.pnp import board_pose

    folder = Path(folder)
    if not folder.is_dir():
        raise ImageFolderError("no such folder", path=str(folder), expected="a folder of image-%d.png files")
    noise = _noise_mode(pixel_sigma)
    camera = _intrinsics(folder, intrinsics)
    files = list_handeye_folder(folder, ImageFolderError, board_poses=False)
    images, robot, frame, warnings = files.images, files.robot, files.robot_frame, list(files.warnings)
    if board.kind == "marker":
        from ..vision.boards import MARKER_WARNING

        warnings.insert(0, MARKER_WARNING)
    if not images:
        raise ImageFolderError("no images in the folder", path=str(folder),
                               expected="image-%d.png (or .jpg) files paired by number with pose_fPe_%d.yaml",
                               found="none")
    poses, records = [], []
    for k, path in sorted(images.items()):
        image = read_grey_image(path)
        reason = _unusable_image(image, camera)
        detection = None
        if not reason:
            detection = detect_board(image, board, method=method)
            reason = "" if detection.found else f"{BOARD_MISSED}: {detection.reason}"
        pose = None
        if detection is not None and detection.found:
            try:
                pose = board_pose(detection, camera)
            except ValueError as exc:
                reason = f"no board pose: {exc}"
        if pose is not None and k not in robot:
            reason = f"no robot pose file pose_{frame}_{k}.yaml"
        used = pose is not None and not reason
        records.append(ImageRecord(str(path), k, bool(detection is not None and detection.found), used,
                                   None if pose is None else pose.reprojection_rms_px, reason))
        if used:
            poses.append((k, path, detection, pose))
        else:
            warnings.append(f"{path}: {reason}; skipped")
    for k in sorted(set(robot) - set(images)):
        warnings.append(f"{robot[k]}: no image {IMAGE_NAME.format(k)} for this robot pose; skipped")
    sigma = _pooled_sigma([pose for *_, pose in poses]) if noise == "pooled" else \
        float(pixel_sigma) if noise == "given" else None
    views = [_view(k, path, robot[k], read_pose_vector(robot[k]), detection, pose, sigma)
             for k, path, detection, pose in poses]
    return ImageFolder(str(folder), board, camera, views, records, warnings, sigma, noise, frame, files)


def _noise_mode(pixel_sigma) -> str:
    if isinstance(pixel_sigma, str):
        if pixel_sigma not in ("pooled", "per-image"):
            raise ImageFolderError("bad pixel noise choice", expected="pooled, per-image or a number of pixels",
                                   found=repr(pixel_sigma))
        return pixel_sigma
    try:
        value = float(pixel_sigma)
    except (TypeError, ValueError):
        value = float("nan")
    if isinstance(pixel_sigma, bool) or not (np.isfinite(value) and value > 0):
        raise ImageFolderError("bad pixel noise", expected="a number of pixels > 0", found=repr(pixel_sigma))
    return "given"


def _intrinsics(folder: Path, intrinsics) -> CameraIntrinsics:
    if isinstance(intrinsics, CameraIntrinsics):
        return intrinsics
    return read_intrinsics(default_intrinsics_path(folder) if intrinsics is None else intrinsics)


BOARD_MISSED = "board not found"
"""How an image record's reason starts when the image was read but the board not detected in it."""


def _board_missed(record: ImageRecord) -> bool:
    return record.reason.startswith(BOARD_MISSED)


def _unusable_image(image, camera: CameraIntrinsics) -> str:
    """Why an image read by :func:`read_grey_image` cannot be used, or ""."""
    if image is None:
        return "cannot be read as an image"
    height, width = image.shape[:2]
    if camera.width and camera.height and (width, height) != (camera.width, camera.height):
        return (f"the image is {width}x{height} pixels but the intrinsics ({camera.source}) are for "
                f"{camera.width}x{camera.height}")
    return ""


def _pooled_sigma(poses) -> float | None:
    """``sqrt(sum of squared residuals / sum of degrees of freedom)`` over the images, pixels."""
    freedom = sum(pose.degrees_of_freedom for pose in poses)
    if not poses or freedom <= 0:
        return None
    return float(np.sqrt(sum(float(np.sum(pose.residuals_px**2)) for pose in poses) / freedom))


def _view(k, image_path, robot_path, bMe, detection, pose, sigma) -> BoardView:
    own = pose.pixel_sigma  # from the image's own residuals
    if sigma is not None:
        pose = pose.with_pixel_sigma(sigma)
    return BoardView(k, str(image_path), str(robot_path), bMe, pose.cMo, pose.covariance, pose.reprojection_rms_px,
                     pose.pixel_sigma, detection.image_points, pose.residuals_px, detection.object_points, detection.ids,
                     pose.information, float(own), float(pose.freedom))

