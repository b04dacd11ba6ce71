"""camtip.vision: boards, rendered images -> detected corners -> board pose and its covariance."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from camtip import se3
from camtip.io.camera_model import CameraIntrinsics
from camtip.vision import detect as detect_module
from camtip.vision.boards import DICTIONARIES, BoardError, BoardSpec, dictionary_name, make_board, parse_board_size
from camtip.vision.detect import Detection, detect_board
from camtip.vision.pnp import board_pose, project_points, projection_jacobian
from camtip.vision.render import look_at, render_board

pytestmark = pytest.mark.unit

CAMERA = CameraIntrinsics.from_values(606.6, 605.5, 320.6, 243.5, width=640, height=480)
SMALL = CameraIntrinsics.from_values(303.3, 302.75, 160.3, 121.75, width=320, height=240)
CHESSBOARD = BoardSpec.chessboard(9, 6, 0.027)
CHARUCO = BoardSpec.charuco(7, 5, 0.04, 0.03, "DICT_5X5_100")
CHI2_6_999 = stats.chi2.ppf(0.999, 6)  # 22.46: a pose error beyond this Mahalanobis distance is a failure


def _centre(board: BoardSpec) -> np.ndarray:
    low, high = board.extent()
    return np.r_[(low + high) / 2, 0.0]


def _views(board: BoardSpec, rng, count: int, distance=(0.45, 0.6)):
    """``count`` camera poses looking at the board's centre from up to ~20 degrees off its normal, any roll."""
    centre = _centre(board)
    for _ in range(count):
        offset = np.r_[rng.uniform(-0.15, 0.15, size=2), -rng.uniform(*distance)]
        yield look_at(centre + np.r_[rng.normal(size=2) * 0.01, 0.0], centre + offset, rng.uniform(-np.pi, np.pi))


def _pose_error(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """``d`` with ``truth = estimate @ exp(d)``: the convention of BoardPose.covariance."""
    return se3.log_se3(se3.inverse(estimate) @ truth)


# --- boards ---------------------------------------------------------------------------

def test_chessboard_object_points_are_opencv_row_major_from_the_first_corner():
    points = CHESSBOARD.object_points()
    assert points.shape == (54, 3)
    assert np.allclose(points[1], [0.027, 0, 0]) and np.allclose(points[9], [0, 0.027, 0])
    assert np.allclose(points[53], [8 * 0.027, 5 * 0.027, 0])


def test_charuco_object_points_are_opencv_s():
    import cv2

    board = cv2.aruco.CharucoBoard((7, 5), 0.04, 0.03, cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_5X5_100))
    assert np.allclose(CHARUCO.object_points(), board.getChessboardCorners(), atol=1e-12)


def test_dictionary_table_is_opencv_s():
    import cv2

    for name, count in DICTIONARIES.items():
        assert cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name)).bytesList.shape[0] == count


def test_board_options_are_validated_with_clear_messages():
    assert make_board("chessboard", "9x6", 0.027) == CHESSBOARD
    assert make_board("charuco", "7x5", 0.04, marker_m=0.03, dictionary="dict_5x5_100") == CHARUCO
    assert parse_board_size(" 9 X 6 ") == (9, 6)
    with pytest.raises(BoardError, match="DICT_5X5_100"):
        dictionary_name("DICT_5x5_10O")
    with pytest.raises(BoardError, match="COLUMNSxROWS"):
        make_board("chessboard", "9-6", 0.027)
    with pytest.raises(BoardError, match="did you mean chessboard"):
        make_board("chesboard", "9x6", 0.027)
    with pytest.raises(BoardError, match="marker must be smaller"):
        make_board("charuco", "7x5", 0.04, marker_m=0.04, dictionary="DICT_5X5_100")
    with pytest.raises(BoardError, match="charuco needs --marker-size, --dictionary"):
        make_board("charuco", "7x5", 0.04)
    with pytest.raises(BoardError, match="has only 50"):
        make_board("charuco", "11x11", 0.02, marker_m=0.015, dictionary="DICT_4X4_50")
    with pytest.raises(BoardError, match="square side"):
        make_board("chessboard", "9x6", 27)
    with pytest.raises(BoardError, match="--dictionary does not apply to --board chessboard"):
        make_board("chessboard", "9x6", 0.027, dictionary="DICT_5X5_100")
    assert BoardSpec.chessboard(8, 6, 0.03).half_turn_symmetric and not CHESSBOARD.half_turn_symmetric


# --- projection and its Jacobian -------------------------------------------------------

DISTORTED = CameraIntrinsics.from_values(606.6, 605.5, 320.6, 243.5,
                                         [-0.12, 0.05, 0.002, -0.001, -0.01, 0.03, -0.02, 0.01,
                                          0.001, -0.0005, 0.0008, 0.0002])


def test_projection_is_opencv_s(rng):
    import cv2

    cMo = look_at(_centre(CHESSBOARD), np.array([0.2, -0.1, -0.5]), 0.7)
    points = CHESSBOARD.object_points()
    for camera in (CAMERA, DISTORTED):
        expected, _ = cv2.projectPoints(points, se3.log_so3(cMo[:3, :3]), cMo[:3, 3], camera.K, camera.distortion)
        assert np.allclose(project_points(cMo, points, camera), expected.reshape(-1, 2), atol=1e-9)


def test_jacobian_against_central_differences(rng):
    cMo = look_at(_centre(CHESSBOARD), np.array([0.25, 0.1, -0.45]), -2.0)
    points = CHESSBOARD.object_points()
    for camera in (CAMERA, DISTORTED):
        analytic = projection_jacobian(cMo, points, camera)
        step = 1e-6
        numeric = np.empty_like(analytic)
        for k in range(6):
            d = np.zeros(6)
            d[k] = step
            plus = project_points(cMo @ se3.exp_se3(d), points, camera)
            minus = project_points(cMo @ se3.exp_se3(-d), points, camera)
            numeric[:, k] = ((plus - minus) / (2 * step)).reshape(-1)
        # central differences err by ~step^2 x third derivative and rounding ~1e-13 / step: far below 1e-6 relative
        assert np.allclose(analytic, numeric, rtol=1e-6, atol=1e-7 * np.abs(analytic).max())


# --- rendered images: detection and pose ----------------------------------------------

@pytest.mark.parametrize("method, bias_px", [("classic", 0.02), ("sb", 0.05)])
def test_rendered_chessboard_gives_back_its_pose(rng, method, bias_px):
    """Corners unbiased (mean error per image below ``bias_px``; a pixel-centre slip would
    be 0.5 px), the board's centre within 0.2 mm and its orientation within 0.1 deg, at
    any roll; with the classic detector, the pose within the 99.9% chi-square(6)
    ellipsoid of its covariance.

    The sector-based detector's corners are biased by 0.015-0.03 px along u on these
    images (the classic ones by less than 0.005 px, measured on 12 images): against
    corner noise of 0.03 px that bias is many sigmas, so its NEES is not tested here.
    Rolls over the full turn check that the corner order (hence the board frame) does
    not depend on how the camera is turned: a frame turned by half a turn would be 0.2 m
    off.
    """
    for cMo in _views(CHESSBOARD, rng, 3):
        image = render_board(CHESSBOARD, cMo, CAMERA, blur_sigma_px=0.7, noise_std=2.0, rng=rng, supersample=3)
        detection = detect_board(image, CHESSBOARD, method=method)
        assert detection.found, detection.reason
        error = detection.image_points - project_points(cMo, detection.object_points, CAMERA)
        assert np.abs(error.mean(axis=0)).max() < bias_px
        assert np.sqrt(np.mean(error**2)) < 0.1
        pose = board_pose(detection, CAMERA)
        centre = _centre(CHESSBOARD)[None]
        assert np.linalg.norm(se3.transform_points(pose.cMo, centre) - se3.transform_points(cMo, centre)) < 2e-4
        assert np.degrees(se3.rotation_angle(pose.cMo[:3, :3].T @ cMo[:3, :3])) < 0.1
        d = _pose_error(pose.cMo, cMo)
        assert method == "sb" or d @ np.linalg.solve(pose.covariance, d) < CHI2_6_999
        assert pose.reprojection_rms_px < 0.15 and pose.residuals_px.shape == (54, 2)


def test_corner_order_is_restored_whatever_order_the_detector_gives(rng):
    cMo = next(_views(CHESSBOARD, rng, 1))
    image = render_board(CHESSBOARD, cMo, SMALL, supersample=2)
    truth = project_points(cMo, CHESSBOARD.object_points(), SMALL).reshape(6, 9, 2)
    for scrambled in (truth, truth[::-1, ::-1], truth[:, ::-1], truth[::-1, :]):
        restored = detect_module._canonical_order(image, scrambled.copy(), CHESSBOARD)
        assert np.allclose(restored, truth)


def test_distorted_camera(rng):
    camera = CameraIntrinsics.from_values(303.3, 302.75, 160.3, 121.75, [-0.15, 0.06, 0.001, -0.001, 0.0],
                                          width=320, height=240)
    cMo = look_at(_centre(CHESSBOARD), _centre(CHESSBOARD) + np.array([0.12, 0.05, -0.42]), 2.5)
    image = render_board(CHESSBOARD, cMo, camera, blur_sigma_px=0.5, noise_std=1.0, rng=rng, supersample=3)
    detection = detect_board(image, CHESSBOARD)
    assert detection.found, detection.reason
    error = detection.image_points - project_points(cMo, detection.object_points, camera)
    assert np.abs(error.mean(axis=0)).max() < 0.03 and np.sqrt(np.mean(error**2)) < 0.1
    pose = board_pose(detection, camera)
    d = _pose_error(pose.cMo, cMo)
    assert d @ np.linalg.solve(pose.covariance, d) < CHI2_6_999
    ignored = board_pose(detection, CameraIntrinsics(camera.K, np.zeros(5)))  # the test can see distortion
    assert ignored.reprojection_rms_px > 5 * pose.reprojection_rms_px


def test_partly_hidden_or_absent_chessboard_is_not_found_with_a_reason(rng):
    """A rectangle over the first corner: OpenCV's detectors complete the grid with a corner
    invented on the rectangle's edge (7-10 px off); the neighbour check refuses it."""
    cMo = look_at(_centre(CHESSBOARD), _centre(CHESSBOARD) + np.array([0.0, 0.0, -0.5]), 0.2)
    corners = project_points(cMo, CHESSBOARD.object_points(), SMALL)
    u, v = corners[0]
    hidden = render_board(CHESSBOARD, cMo, SMALL, occlusion=(u - 30, v - 30, u + 12, v + 12), blur_sigma_px=0.5,
                          noise_std=2.0, rng=rng, supersample=2)
    visible = render_board(CHESSBOARD, cMo, SMALL, blur_sigma_px=0.5, noise_std=2.0, rng=rng, supersample=2)
    assert detect_board(visible, CHESSBOARD).found  # the same view without the rectangle is found
    for method in ("classic", "sb"):
        detection = detect_board(hidden, CHESSBOARD, method=method)
        assert not detection.found and "partly hidden" in detection.reason and detection.image_points.shape == (0, 2)
    middle = corners[27]
    cut = render_board(CHESSBOARD, cMo, SMALL, occlusion=(middle[0] - 15, middle[1] - 15, middle[0] + 15,
                                                          middle[1] + 15), supersample=2)
    empty = np.full((240, 320), 120, dtype=np.uint8)
    for image in (cut, empty):
        detection = detect_board(image, CHESSBOARD)
        assert not detection.found and "no complete 9x6 grid" in detection.reason


def test_charuco_full_and_partial_views(rng):
    cMo = look_at(_centre(CHARUCO), _centre(CHARUCO) + np.array([0.1, -0.05, -0.5]), 2.8)
    image = render_board(CHARUCO, cMo, CAMERA, blur_sigma_px=0.6, noise_std=2.0, rng=rng, supersample=3)
    full = detect_board(image, CHARUCO)
    assert full.found and len(full.ids) == CHARUCO.corner_count
    corners = project_points(cMo, CHARUCO.object_points(), CAMERA)
    left = corners[:, 0].min() + 0.55 * np.ptp(corners[:, 0])
    half = render_board(CHARUCO, cMo, CAMERA, blur_sigma_px=0.6, noise_std=2.0, rng=rng, supersample=3,
                        occlusion=(0, 0, left, 480) if corners[0, 0] < left else (left, 0, 640, 480))
    partial = detect_board(half, CHARUCO)
    assert partial.found and 6 <= len(partial.ids) < CHARUCO.corner_count
    for detection in (full, partial):
        error = detection.image_points - project_points(cMo, detection.object_points, CAMERA)
        assert np.abs(error.mean(axis=0)).max() < 0.03 and np.sqrt(np.mean(error**2)) < 0.1
        pose = board_pose(detection, CAMERA)
        d = _pose_error(pose.cMo, cMo)
        assert d @ np.linalg.solve(pose.covariance, d) < CHI2_6_999
    assert np.trace(board_pose(partial, CAMERA).covariance) > np.trace(board_pose(full, CAMERA).covariance)
    too_few = detect_board(half, CHARUCO, min_corners=len(partial.ids) + 1)
    assert not too_few.found and f"fewer than {len(partial.ids) + 1}" in too_few.reason
    nothing = detect_board(render_board(CHARUCO, cMo, CAMERA, supersample=2, occlusion=(0, 0, 640, 480)), CHARUCO)
    assert not nothing.found and "0 ChArUco corners" in nothing.reason


# --- the covariance, statistically -----------------------------------------------------

def _monte_carlo(rng, pixel_sigma, trials=300, given=True):
    cMo = look_at(_centre(CHESSBOARD), _centre(CHESSBOARD) + np.array([0.1, -0.08, -0.5]), 0.4)
    truth = project_points(cMo, CHESSBOARD.object_points(), CAMERA)
    nees, centre_errors, covariances = [], [], []
    centre_o = _centre(CHESSBOARD)
    for _ in range(trials):
        noisy = Detection(True, truth + rng.normal(scale=pixel_sigma, size=truth.shape), CHESSBOARD.object_points(),
                          np.arange(54))
        pose = board_pose(noisy, CAMERA, pixel_sigma=pixel_sigma if given else None)
        d = _pose_error(pose.cMo, cMo)
        nees.append(d @ np.linalg.solve(pose.covariance, d))
        centre_errors.append(se3.transform_points(pose.cMo, centre_o[None])[0] - se3.transform_points(cMo, centre_o[None])[0])
        covariances.append(pose.covariance)
    return cMo, np.array(nees), np.array(centre_errors), np.array(covariances)


@pytest.mark.statistical
def test_covariance_is_honest_monte_carlo(rng):
    """Mean NEES of 300 noisy corner sets: chi-square(6) has mean 6, the mean of 300 a std of 0.2.

    Accepted: within 3.29 standard deviations (two-sided 99.9%), [5.34, 6.66].
    """
    _, nees, _, _ = _monte_carlo(rng, 0.3)
    half_width = stats.norm.ppf(0.9995) * np.sqrt(2 * 6 / len(nees))
    assert abs(nees.mean() - 6) < half_width
    assert abs(np.mean(nees > stats.chi2.ppf(0.9, 6)) - 0.1) < 0.06  # the tail too, not only the mean


@pytest.mark.statistical
def test_covariance_with_the_noise_estimated_from_residuals(rng):
    """With sigma from the residuals (102 degrees of freedom) NEES / 6 is F(6, 102) distributed."""
    _, nees, _, _ = _monte_carlo(rng, 0.3, given=False)
    distribution = stats.f(6, 2 * 54 - 6)
    expected, spread = 6 * distribution.mean(), 6 * distribution.std() / np.sqrt(len(nees))
    assert abs(nees.mean() - expected) < stats.norm.ppf(0.9995) * spread


@pytest.mark.statistical
def test_depth_is_the_least_certain_direction(rng):
    """Of the board centre's position in the camera: predicted and Monte Carlo, along z (optical axis) largest."""
    cMo, _, centre_errors, covariances = _monte_carlo(rng, 0.3, trials=150)
    centre_o = _centre(CHESSBOARD)
    lever = np.hstack([np.eye(3), -se3.skew(centre_o)])  # d p_c = R [I, -[c]x] d
    predicted = cMo[:3, :3] @ lever @ covariances.mean(axis=0) @ lever.T @ cMo[:3, :3].T
    std = np.sqrt(np.diag(predicted))
    assert std[2] > 3 * max(std[0], std[1])
    measured = centre_errors.std(axis=0)
    assert measured[2] > 3 * max(measured[0], measured[1])
    # the predicted std per axis agrees with the Monte Carlo within the sampling error of 150 draws (~6%, 4 sigma)
    assert np.allclose(measured, std, rtol=0.25)


def test_rescaling_the_pixel_noise(rng):
    cMo = next(_views(CHESSBOARD, rng, 1))
    truth = project_points(cMo, CHESSBOARD.object_points(), CAMERA)
    pose = board_pose(Detection(True, truth + rng.normal(scale=0.2, size=truth.shape), CHESSBOARD.object_points(),
                                np.arange(54)), CAMERA)
    assert pose.degrees_of_freedom == 102
    assert np.isclose(pose.pixel_sigma, np.sqrt(np.sum(pose.residuals_px**2) / 102))
    assert np.isclose(pose.reprojection_rms_px, np.sqrt(np.mean(np.sum(pose.residuals_px**2, axis=1))))
    scaled = pose.with_pixel_sigma(2 * pose.pixel_sigma)
    assert np.allclose(scaled.covariance, 4 * pose.covariance) and scaled.pixel_sigma == 2 * pose.pixel_sigma


def test_board_pose_refuses_what_it_cannot_solve():
    with pytest.raises(ValueError, match="at least 4"):
        board_pose(Detection.not_found("nothing"), CAMERA)
    with pytest.raises(ValueError, match="8-bit"):
        detect_board(np.zeros((10, 10)), CHESSBOARD)
