"""Synthetic grayscale images of a calibration board at a known pose (tests and benches).

The board's texture (:func:`board_texture`) is mapped into the image by the plane's
homography ``K [r1 r2 t]`` (``cMo = [r1 r2 r3 t]``), rendered ``supersample`` times
finer than the image and averaged down (``cv2.INTER_AREA``), which models each pixel as
the mean of the light falling on it. Pixel centres follow OpenCV: the centre of pixel
``(0, 0)`` is at ``u = v = 0``; texture pixel ``i`` covers ``[i - 0.5, i + 0.5]``; the
fine image's pixel ``U`` sits at ``u = (U + 0.5) / s - 0.5``. With these conventions the
corners OpenCV detects in a rendered image are unbiased to a few hundredths of a pixel
(``tests/test_vision.py`` checks it). A camera with distortion is rendered by remapping
each fine pixel through OpenCV's undistortion.

Then, optionally: a rectangle painted over the image (``occlusion``: a partly hidden
board), Gaussian blur, additive Gaussian noise (seeded), rounding to 8 bits.
"""

from __future__ import annotations

import numpy as np

from .. import se3
from .._extras import require
from .boards import BoardSpec

PAPER = 235
INK = 20
BACKGROUND = 120


def board_texture(board: BoardSpec, pixels_per_square: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """The printed target as an 8-bit image, with the map from its pixels to the board frame.

    A white margin surrounds the pattern (half a square; a circle spacing; a tenth of the
    tag or marker side plus the tag's white ring). ``pixels_per_square`` is the
    resolution per ``board.square_m`` (square, circle spacing, tag or marker side).

    Returns
    -------
    texture : ndarray of uint8, shape (H, W)
    texture_to_board : ndarray, shape (3, 3)
        Homogeneous map of texture pixel coordinates ``(tx, ty, 1)`` (pixel centres at
        integers, ``ty`` down the image) to board-frame coordinates ``(x, y, 1)`` (m) on the
        plane ``z = 0`` of ``o``.
    """
    n = _texture_resolution(board, int(pixels_per_square))
    painter = {"chessboard": _chessboard_image, "charuco": _charuco_image, "circles": _circles_image,
               "aprilgrid": _aprilgrid_image, "marker": _marker_image}[board.kind]
    texture, origin_px, y_up = painter(board, n)
    scale = board.square_m / n
    sign = -1.0 if y_up else 1.0
    texture_to_board = np.array([[scale, 0.0, -(origin_px[0] - 0.5) * scale],
                                 [0.0, sign * scale, -sign * (origin_px[1] - 0.5) * scale],
                                 [0.0, 0.0, 1.0]])
    return texture, texture_to_board


def _texture_resolution(board: BoardSpec, n: int) -> int:
    """``n``, or for an AprilGrid the next resolution that puts the tags a whole number of pixels apart."""
    if board.kind != "aprilgrid":
        return n
    for candidate in range(n, n + 1000):
        pitch = (1.0 + board.spacing_ratio) * candidate
        if abs(pitch - round(pitch)) < 1e-6 * pitch:
            return candidate
    raise ValueError(f"no texture resolution places the tags {board.spacing_ratio} tag sides apart on whole pixels")


def _chessboard_image(board: BoardSpec, n: int):
    """The texture, where the board origin falls in it (texture pixel edges, px), and whether ``y`` is up."""
    margin = n // 2
    squares_x, squares_y = board.columns + 1, board.rows + 1
    i = np.arange(squares_x * n) // n
    j = np.arange(squares_y * n) // n
    black = (i[None, :] + j[:, None]) % 2 == 0
    texture = np.full((squares_y * n + 2 * margin, squares_x * n + 2 * margin), PAPER, dtype=np.uint8)
    texture[margin:margin + squares_y * n, margin:margin + squares_x * n] = np.where(black, INK, PAPER)
    return texture, (margin + n, margin + n), False


def _charuco_image(board: BoardSpec, n: int):
    from .detect import charuco_board

    margin = n // 2
    size = (board.columns * n + 2 * margin, board.rows * n + 2 * margin)
    image = charuco_board(board).generateImage(size, marginSize=margin, borderBits=1)
    return np.where(image > 127, PAPER, INK).astype(np.uint8), (margin, margin), False


def _circles_image(board: BoardSpec, n: int):
    """Dark discs, anti-aliased by their exact distance (each texture pixel's ink is the disc's share of a
    one-pixel ramp across the rim)."""
    low, high = board.extent()
    width, height = (np.ceil((high - low) / board.square_m * n)).astype(int)
    texture = np.full((height, width), float(PAPER), dtype=np.float32)
    origin = -low / board.square_m * n  # the board origin in texture pixel edges
    radius = board.circle_radius_m / board.square_m * n
    reach = int(np.ceil(radius)) + 2
    for x, y in board.object_points()[:, :2] / board.square_m * n + origin:
        cu, cv = x - 0.5, y - 0.5  # the centre in pixel-centre coordinates
        u0, v0 = int(np.floor(cu)) - reach, int(np.floor(cv)) - reach
        v, u = np.mgrid[v0:v0 + 2 * reach + 2, u0:u0 + 2 * reach + 2]
        ink = np.clip(radius - np.hypot(u - cu, v - cv) + 0.5, 0.0, 1.0)
        patch = texture[v0:v0 + ink.shape[0], u0:u0 + ink.shape[1]]
        patch -= ink[:patch.shape[0], :patch.shape[1]] * (PAPER - INK)
    return np.clip(np.rint(texture), 0, 255).astype(np.uint8), tuple(origin), False


def _marker_cells(board: BoardSpec, marker_id: int, side_px: int) -> np.ndarray:
    """One marker (its black border included) as INK/PAPER, ``side_px`` square, upright as printed."""
    from .detect import aruco_dictionary, marker_image_turns

    cv2 = require("cv2", "images")

    image = cv2.aruco.generateImageMarker(aruco_dictionary(board.dictionary), int(marker_id), int(side_px),
                                          borderBits=board.border_bits)
    image = np.rot90(image, marker_image_turns(board.dictionary))
    return np.where(image > 127, PAPER, INK).astype(np.uint8)


def _aprilgrid_image(board: BoardSpec, n: int):
    """Kalibr's print: tag ``t`` at column ``t % columns`` from the left, row ``t // columns`` from the bottom,
    and a black square of the gap's side at every crossing of the gaps (outer ones too), touching the
    tags' corners (``kalibr_create_target_pdf``; it makes each tag corner a chessboard-like crossing)."""
    pitch = int(round((1.0 + board.spacing_ratio) * n))
    gap = pitch - n
    margin = max(n // 2, 2 * gap)
    width = board.columns * pitch - gap + 2 * margin
    height = board.rows * pitch - gap + 2 * margin
    texture = np.full((height, width), PAPER, dtype=np.uint8)
    for tag in range(board.columns * board.rows):
        left = margin + (tag % board.columns) * pitch
        top = height - margin - (tag // board.columns) * pitch - n
        texture[top:top + n, left:left + n] = _marker_cells(board, tag, n)
    for column in range(board.columns + 1):
        for row in range(board.rows + 1):
            left = margin + column * pitch - gap
            top = height - margin - row * pitch
            texture[top:top + gap, left:left + gap] = INK
    return texture, (margin, height - margin), True


def _marker_image(board: BoardSpec, n: int):
    margin = max(n // 4, 4)
    texture = np.full((n + 2 * margin, n + 2 * margin), PAPER, dtype=np.uint8)
    texture[margin:margin + n, margin:margin + n] = _marker_cells(board, board.marker_id or 0, n)
    centre = margin + 0.5 * n
    return texture, (centre, centre), True


def render_board(board: BoardSpec, cMo: np.ndarray, intrinsics, *, size: tuple[int, int] | None = None,
                 blur_sigma_px: float = 0.0, noise_std: float = 0.0, rng: np.random.Generator | None = None,
                 occlusion: tuple[float, float, float, float] | None = None, supersample: int = 4,
                 background: int = BACKGROUND, pixels_per_square: int | None = None) -> np.ndarray:
    """An 8-bit grayscale image of ``board`` seen at ``cMo`` by a camera.

    Parameters
    ----------
    board : BoardSpec
    cMo : ndarray, shape (4, 4)
        The board frame in the camera's optical frame (``z`` along the optical axis), m.
    intrinsics : camtip.io.camera_model.CameraIntrinsics
    size : (width, height), optional
        Pixels; by default the intrinsics' size.
    blur_sigma_px : float
        Standard deviation of a Gaussian blur, pixels (0: none).
    noise_std : float
        Standard deviation of additive Gaussian noise, grey levels (0: none); needs ``rng``.
    rng : numpy.random.Generator, optional
    occlusion : (u_min, v_min, u_max, v_max), optional
        A rectangle (pixels) painted in the background grey before blur and noise.
    supersample : int
        Fine pixels per image pixel along each axis.
    background : int
        Grey level around the board.
    pixels_per_square : int, optional
        Texture resolution; by default about twice the fine image's resolution.

    Returns
    -------
    ndarray of uint8, shape (height, width)
    """
    cv2 = require("cv2", "images")

    width, height = size if size is not None else (intrinsics.width, intrinsics.height)
    if not width or not height:
        raise ValueError("render_board needs an image size: give size= or intrinsics with width and height")
    s = int(supersample)
    cMo = np.asarray(cMo, dtype=float)
    if pixels_per_square is None:
        depth = max(float(cMo[2, 3]), 1e-3)
        pixels_per_square = int(np.clip(2 * s * intrinsics.K[0, 0] * board.square_m / depth, 16, 512))
    texture, texture_to_board = board_texture(board, pixels_per_square)
    plane = cMo[:3][:, [0, 1, 3]]  # (x, y, 1) on the board -> camera coordinates
    fine = (s * width, s * height)
    if intrinsics.has_distortion:
        fine_image = _remap_distorted(texture, texture_to_board, plane, intrinsics, fine, s, background)
    else:
        to_fine = np.array([[s, 0.0, 0.5 * (s - 1)], [0.0, s, 0.5 * (s - 1)], [0.0, 0.0, 1.0]])
        homography = to_fine @ intrinsics.K @ plane @ texture_to_board
        fine_image = cv2.warpPerspective(texture, homography, fine, flags=cv2.INTER_LINEAR,
                                         borderMode=cv2.BORDER_CONSTANT, borderValue=int(background))
    image = cv2.resize(fine_image.astype(np.float32), (width, height), interpolation=cv2.INTER_AREA)
    if occlusion is not None:
        u0, v0, u1, v1 = (int(round(c)) for c in occlusion)
        image[max(v0, 0):max(v1, 0), max(u0, 0):max(u1, 0)] = background
    if blur_sigma_px > 0:
        image = cv2.GaussianBlur(image, (0, 0), blur_sigma_px)
    if noise_std > 0:
        if rng is None:
            raise ValueError("noise_std > 0 needs a seeded rng")
        image = image + rng.normal(scale=noise_std, size=image.shape).astype(np.float32)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def _remap_distorted(texture, texture_to_board, plane, intrinsics, fine, s, background) -> np.ndarray:
    """The fine image of a distorted camera: each fine pixel looked up in the texture.

    The rays are undistorted at the image's pixel centres and interpolated bilinearly to
    the fine pixels (``cv2.resize`` aligns pixel centres as this module does); the
    undistortion is smooth, so the interpolation error is negligible.
    """
    cv2 = require("cv2", "images")

    width, height = fine[0] // s, fine[1] // s
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    grid = np.stack([u, v], axis=-1).reshape(-1, 1, 2)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)
    normalised = cv2.undistortPoints(grid, intrinsics.K, intrinsics.distortion, criteria=criteria)
    normalised = normalised.reshape(height, width, 2)
    x = cv2.resize(normalised[..., 0], fine, interpolation=cv2.INTER_LINEAR).ravel()
    y = cv2.resize(normalised[..., 1], fine, interpolation=cv2.INTER_LINEAR).ravel()
    to_texture = np.linalg.inv(texture_to_board) @ np.linalg.inv(plane)
    w = to_texture[2, 0] * x + to_texture[2, 1] * y + to_texture[2, 2]
    in_front = w > 0  # the ray meets the plane ahead of the camera (the ray is the camera point / w)
    safe = np.where(in_front, w, 1.0)
    tx = np.where(in_front, (to_texture[0, 0] * x + to_texture[0, 1] * y + to_texture[0, 2]) / safe, -1e6)
    ty = np.where(in_front, (to_texture[1, 0] * x + to_texture[1, 1] * y + to_texture[1, 2]) / safe, -1e6)
    return cv2.remap(texture, tx.reshape(fine[1], fine[0]).astype(np.float32),
                     ty.reshape(fine[1], fine[0]).astype(np.float32), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_CONSTANT, borderValue=int(background))


def look_at(target_o: np.ndarray, camera_o: np.ndarray, roll_rad: float = 0.0) -> np.ndarray:
    """``cMo`` of an optical frame at ``camera_o`` (board frame, m) looking at ``target_o``.

    ``z`` points at the target, ``x`` is as close as it gets to the board's ``x`` (image
    rows along the board's rows), then the camera turns by ``roll_rad`` about ``z``.
    """
    z = np.asarray(target_o, dtype=float) - np.asarray(camera_o, dtype=float)
    z /= np.linalg.norm(z)
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, 1.0, 0.0]) - z[1] * z
    x /= np.linalg.norm(x)
    oRc = np.column_stack([x, np.cross(z, x), z]) @ se3.exp_so3(np.array([0.0, 0.0, roll_rad]))
    return se3.inverse(se3.make_pose(oRc, camera_o))
