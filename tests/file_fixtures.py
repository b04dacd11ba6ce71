"""Files that several test modules write or read: the docs' sections, hand-eye pose folders,
rendered chessboard datasets, PNG sizes (helpers, not tests: no test module imports another).
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

import numpy as np

from camtip import se3
from camtip.io.camera_model import CameraIntrinsics, write_visp_camera_xml
from camtip.io.visp_yaml import write_pose_vector
from camtip.vision.boards import BoardSpec
from camtip.vision.render import look_at, render_board

ROOT = Path(__file__).resolve().parents[1]
FORMATS = ROOT / "docs" / "formats.md"

# The cell's RealSense colour camera and 9 x 6 chessboard of 27 mm, and the flags that name the board.
CAMERA = CameraIntrinsics.from_values(606.6, 605.5, 320.6, 243.5, width=640, height=480)
BOARD = BoardSpec.chessboard(9, 6, 0.027)
BOARD_FLAGS = ["--board", "chessboard", "--board-size", "9x6", "--square", "0.027"]
POSES = 8
NO_BOARD = 5


def section(path: Path, heading: str) -> str:
    """The text of the ``## heading`` section of a page, its subsections included."""
    text = path.read_text(encoding="utf-8")
    match = re.search(rf"^## {re.escape(heading)}\s*$(.*?)(?=^## |\Z)", text, re.M | re.S)
    assert match, f"{path.name} has no section '## {heading}'"
    return match.group(1)


def documented(key: str, text: str) -> bool:
    """``key`` is named in ``text``: as a code span (alone or opening one, `key: ...`), or as a YAML key."""
    return bool(re.search(rf"`{re.escape(key)}(?=[`: ])|^\s*{re.escape(key)}:", text, re.M))


def write_pose_folder(folder: Path, sim, robot: str = "fPe") -> None:
    """ViSP pose files of a :func:`camtip.simulate.simulate_hand_eye` run: ``pose_<robot>_k.yaml``
    (its ``bMe``) and ``pose_cPo_k.yaml`` (its ``cMo``), k from 0."""
    folder.mkdir(exist_ok=True)
    for k in range(len(sim.bMe)):
        write_pose_vector(folder / f"pose_{robot}_{k}.yaml", sim.bMe[k])
        write_pose_vector(folder / f"pose_cPo_{k}.yaml", sim.cMo[k])


def write_board_dataset(folder: Path, rng: np.random.Generator, count: int = POSES,
                        no_board: tuple[int, ...] = (NO_BOARD,)) -> np.ndarray:
    """``count`` rendered views of :data:`BOARD` (``image-k.png``, k from 1; the ``no_board`` ones
    blank), exact robot poses ``pose_fPe_k.yaml`` and ``camera.xml``: views from up to ~25 deg off
    the board's normal, turned about the optical axis. Returns the true ``eMc`` (4, 4)."""
    import cv2

    folder.mkdir()
    eMc = se3.make_pose(se3.exp_so3(np.array([0.1, -0.2, 1.5])), np.array([0.03, 0.11, 0.02]))
    bMo = se3.make_pose(se3.exp_so3(np.array([0.0, 0.0, 0.7])), np.array([0.7, -0.1, 0.0]))
    centre = np.array([4 * 0.027, 2.5 * 0.027, 0.0])
    for k in range(1, count + 1):
        azimuth, tilt = rng.uniform(0, 2 * np.pi), rng.uniform(0.2, 0.45)
        direction = np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.cos(tilt)])
        cMo = look_at(centre, centre + 0.5 * direction, rng.uniform(-0.6, 0.6))
        image = render_board(BOARD, cMo, CAMERA, blur_sigma_px=0.7, noise_std=2.0, rng=rng, supersample=2)
        if k in no_board:
            image = np.full_like(image, 120)
        assert cv2.imwrite(str(folder / f"image-{k}.png"), image)
        write_pose_vector(folder / f"pose_fPe_{k}.yaml", bMo @ se3.inverse(cMo) @ se3.inverse(eMc))
    write_visp_camera_xml(folder / "camera.xml", CAMERA)
    return eMc


def png_size(path: Path) -> tuple[int, int]:
    """Width and height from a PNG's signature and IHDR chunk (no image library)."""
    data = path.read_bytes()[:24]
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])
