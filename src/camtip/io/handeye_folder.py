"""The hand-eye folder: the one listing of a folder by number, and its readers (names: :mod:`camtip.io.handeye_names`).

The layout that ViSP's and the cell's grabbers write (and ``camtip simulate``, ``extract``), one view per
number ``k``, numbers with gaps allowed::

    pose_fPe_k.yaml (or pose_rPe_k)  the end effector in the robot base (a ViSP pose vector, camtip.io.visp_yaml)
    pose_cPo_k.yaml                  the board in the camera frame (a ViSP pose vector)
    image-k.png (or .jpg, .jpeg)     the camera's view of the board
    configuration_k                  the joint values at view k: one line, comma- or space-separated,
                                     in the URDF's joint order (rad, m for a prismatic joint)
    camera.xml / camera_info.yaml    the intrinsics (camtip.io.camera_model)

:func:`list_handeye_folder` lists a folder once; :func:`read_handeye_folder` (the pose-file path) and
:func:`camtip.io.image_folder.read_image_folder` (the image path) both pair its files by number.
Two files of one pose (``pose_fPe_3.yml`` beside ``pose_fPe_3.yaml``) are refused; two images of one number
are a warning, the PNG kept.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from .files import read_text
from .handeye_names import (BOARD_POSE_NAME, CONFIGURATION_NAME, CONFIGURATION_PATTERN, IMAGE_PATTERN, POSE_PATTERN,
                            ROBOT_POSE_NAME)
from .setup_yaml import MAX_ABS_VALUE
from .visp_yaml import HandEyeFileError, poses_of_vectors, read_pose_values

_POSE_FILE = re.compile(rf"^{POSE_PATTERN}$")
_IMAGE_FILE = re.compile(rf"^{IMAGE_PATTERN}$", re.IGNORECASE)
_CONFIGURATION_FILE = re.compile(rf"^{CONFIGURATION_PATTERN}$")
_IMAGE_PREFERENCE = {"png": 0, "jpg": 1, "jpeg": 2}


@dataclass(frozen=True)
class HandEyeFiles:
    """The numbered files of a hand-eye folder, by kind and number.

    Attributes
    ----------
    folder : Path
    robot : dict of int to Path
        The robot pose files of :attr:`robot_frame`.
    robot_frame : str
        ``"fPe"`` or ``"rPe"`` (``"fPe"`` when there is neither).
    board : dict of int to Path
        The ``pose_cPo`` files.
    images : dict of int to Path
        One image per number (the PNG when there are several).
    configurations : dict of int to Path
    warnings : list of str
        One per image left out for another of its number, naming both.
    """

    folder: Path
    robot: dict[int, Path]
    robot_frame: str
    board: dict[int, Path]
    images: dict[int, Path]
    configurations: dict[int, Path]
    warnings: list[str] = field(default_factory=list)

    @property
    def robot_name(self) -> str:
        """``pose_fPe`` or ``pose_rPe``: how the robot pose files are named, for a message."""
        return f"pose_{self.robot_frame}"

    def configurations_of(self, numbers: list[int], error: type[InputError] = HandEyeFileError) -> np.ndarray | None:
        """The joint values of the views ``numbers``, shape (N, n), or None when none of them has a configuration file.

        Raises
        ------
        InputError (or the subclass ``error``)
            When only some of the views have one, a file is not one line of finite numbers, or two files hold a
            different number of joints: naming the file and the line.
        """
        present = [k for k in numbers if k in self.configurations]
        if not present:
            return None
        missing = [k for k in numbers if k not in self.configurations]
        if missing:
            raise error("some views have no joint configuration", path=str(self.folder),
                        expected=f"{CONFIGURATION_NAME.format('N')} beside every view or none",
                        found=f"none for view(s) {_listed(missing)}, one for {_listed(present)}")
        rows = [read_configuration(self.configurations[k], error) for k in numbers]
        for k, row in zip(numbers, rows):
            if len(row) != len(rows[0]):
                raise error("a configuration has another number of joints", path=str(self.configurations[k]), line=1,
                            expected=f"{len(rows[0])} joint values, as {self.configurations[numbers[0]].name}",
                            found=f"{len(row)} values")
        return np.array(rows)


def list_handeye_folder(folder: str | Path, error: type[InputError] = HandEyeFileError, *,
                        board_poses: bool = True) -> HandEyeFiles:
    """List the numbered files of an existing hand-eye folder (module notes), once.

    Parameters
    ----------
    board_poses : bool
        Whether the ``pose_cPo`` files are read (a board pose with two files refused); the image path
        ignores them.

    Raises
    ------
    HandEyeFileError
        When a pose has two files (the first found, in name order).
    InputError (or the subclass ``error``)
        When the folder holds both ``fPe`` and ``rPe`` files.
    """
    folder = Path(folder)
    poses: dict[str, dict[int, Path]] = {"fPe": {}, "rPe": {}, "cPo": {}}
    images: dict[int, Path] = {}
    configurations: dict[int, Path] = {}
    warnings: list[str] = []
    for entry in sorted(folder.iterdir()):
        pose, image, configuration = (pattern.match(entry.name) for pattern in
                                      (_POSE_FILE, _IMAGE_FILE, _CONFIGURATION_FILE))
        if pose:
            kind, number = pose.group(1), int(pose.group(2))
            if number in poses[kind] and (board_poses or kind != "cPo"):
                _refuse_duplicate(number, poses[kind][number], entry)
            poses[kind][number] = entry
        elif image:
            _add_image(images, int(image.group(1)), entry, warnings)
        elif configuration:
            configurations[int(configuration.group(1))] = entry
    if poses["fPe"] and poses["rPe"]:
        raise error("both pose_fPe_*.yaml and pose_rPe_*.yaml files: which robot frame?",
                    path=str(folder), expected="one of the two", found="both")
    frame = "rPe" if poses["rPe"] else "fPe"
    return HandEyeFiles(folder, poses[frame], frame, poses["cPo"] if board_poses else {}, images, configurations,
                        warnings)


def _refuse_duplicate(number: int, first: Path, second: Path) -> None:
    """Which of two files holds the pose is not for camtip to guess (a stale copy is likely)."""
    raise HandEyeFileError(f"two files of pose {number}: {first.name} and {second.name}", path=str(second),
                           expected="one pose file per number (remove the stale one)", found=f"{first} too")


def _add_image(images: dict[int, Path], number: int, entry: Path, warnings: list[str]) -> None:
    """``images[number] = entry``, or the preferred of two images of one number (PNG, then JPEG), with a warning."""
    if number in images:
        kept, other = sorted([images[number], entry], key=lambda p: _IMAGE_PREFERENCE[p.suffix[1:].lower()])
        warnings.append(f"{other}: another image has number {number} ({kept.name}); using {kept.name}")
        entry = kept
    images[number] = entry


def read_configuration(path: str | Path, error: type[InputError] = HandEyeFileError) -> list[float]:
    """The joint values of one ``configuration_N`` file: one line, comma- or space-separated (rad, m).

    A trailing separator, surrounding blanks and a final newline are accepted (a grabber's line).

    Raises
    ------
    InputError (or the subclass ``error``)
        Naming the file and the line, what was expected and what was found.
    """
    path = str(path)
    lines = [(number, text) for number, text in enumerate(read_text(path, error).splitlines(), 1) if text.strip()]
    expected = "one line of joint values, comma- or space-separated (rad, m for a prismatic joint)"
    if len(lines) != 1:
        raise error("not one line of joint values", path=path, line=lines[1][0] if lines else 1, expected=expected,
                    found=f"{len(lines)} non-blank lines")
    line, text = lines[0]
    values = []
    for token in _joint_fields(text):
        try:
            value = float(token)
        except ValueError as exc:
            raise error("a joint value is not a number", path=path, line=line, expected=expected,
                        found=repr(token)[:40]) from exc
        if not np.isfinite(value) or abs(value) > MAX_ABS_VALUE:
            raise error("a joint value is not finite or beyond any plausible range", path=path, line=line,
                        expected=f"finite values, |value| <= {MAX_ABS_VALUE:g}", found=repr(token)[:40])
        values.append(value)
    return values


def _joint_fields(text: str) -> list[str]:
    """The fields of a configuration line: comma-separated (one trailing comma allowed, an empty field kept to
    be refused) or, without a comma, blank-separated."""
    if "," not in text:
        return text.split()
    fields = [token.strip() for token in text.strip().split(",")]
    return fields[:-1] if len(fields) > 1 and not fields[-1] else fields


@dataclass
class HandEyeData:
    """The pose pairs of a ViSP hand-eye folder.

    Attributes
    ----------
    bMe : ndarray, shape (N, 4, 4)
        End effector in the robot base (``fPe`` / ``rPe``).
    cMo : ndarray, shape (N, 4, 4)
        Target in the camera frame (``cPo``).
    indices : list of int
        The pose numbers ``k`` of the file names, ascending.
    robot_files, camera_files : list of str
    skipped : list of int
        The numbers of the pose files without their partner (robot pose without board pose
        or the reverse), ascending: not read.
    warnings : list of str
        One per skipped file, naming it.
    files : HandEyeFiles or None
        The folder's listing.
    """

    bMe: np.ndarray
    cMo: np.ndarray
    indices: list[int]
    robot_files: list[str]
    camera_files: list[str]
    skipped: list[int] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    files: HandEyeFiles | None = None

    def tally(self) -> str:
        """What the folder held, for a message: the pairs and the poses skipped."""
        text = f"{len(self.indices)} pose pair(s)"
        if self.skipped:
            text += f"; pose(s) {', '.join(map(str, self.skipped))} skipped, a file without its partner"
        return text

    def configurations(self) -> np.ndarray | None:
        """The joint values of the pairs, shape (N, n), or None (:meth:`HandEyeFiles.configurations_of`)."""
        return None if self.files is None else self.files.configurations_of(self.indices)


def read_handeye_folder(folder: str | Path) -> HandEyeData:
    """Read every ``pose_fPe_k``/``pose_rPe_k`` + ``pose_cPo_k`` pair of a folder.

    A file without its partner (a robot pose without its board pose, as a grabber leaves
    when the board was not seen, or the reverse) is skipped with a warning naming it, as
    :func:`camtip.io.image_folder.read_image_folder` skips an image without a board; the
    caller counts the pairs left.

    Raises
    ------
    HandEyeFileError
        When the folder is missing, holds both ``fPe`` and ``rPe`` files or no pair, or a
        file is malformed.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise HandEyeFileError("no such folder", path=str(folder), expected="a folder of ViSP pose files")
    files = list_handeye_folder(folder)
    robot, camera, robot_name = files.robot, files.board, files.robot_name
    if not robot or not camera:
        raise HandEyeFileError("no hand-eye pose files in the folder", path=str(folder),
                               expected=f"{ROBOT_POSE_NAME.format('%d')} (or pose_rPe_%d.yaml) and "
                                        f"{BOARD_POSE_NAME.format('%d')}",
                               found=f"{len(robot)} robot and {len(camera)} camera files")
    skipped = sorted(set(robot) ^ set(camera))
    warnings = [f"{robot[k]}: no {BOARD_POSE_NAME.format(k)} for this robot pose; skipped" if k in robot
                else f"{camera[k]}: no {robot_name}_{k}.yaml for this board pose; skipped" for k in skipped]
    indices = sorted(set(robot) & set(camera))
    if not indices:
        raise HandEyeFileError("no pose has both its files", path=str(folder),
                               expected=f"{robot_name}_%d.yaml and {BOARD_POSE_NAME.format('%d')} of the same numbers",
                               found=f"robot poses {_listed(sorted(robot))}, board poses {_listed(sorted(camera))}")
    return HandEyeData(poses_of_vectors(np.array([read_pose_values(robot[k]) for k in indices])),
                       poses_of_vectors(np.array([read_pose_values(camera[k]) for k in indices])), indices,
                       [str(robot[k]) for k in indices], [str(camera[k]) for k in indices], skipped, warnings, files)


def _listed(numbers: list[int]) -> str:
    """The file numbers, for a message: ``1, 2, 5`` (at most 10, then how many more)."""
    return ", ".join(map(str, numbers[:10])) + (f" and {len(numbers) - 10} more" if len(numbers) > 10 else "")
