"""Circle grids, Kalibr's AprilGrid and single markers (issue 23, part 1): layouts, rendered
images -> features -> board pose and covariance, the target YAML and the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from camtip import se3
from camtip.cli import main
from camtip.io.camera_model import CameraIntrinsics, write_visp_camera_xml
from camtip.io.target_yaml import TargetFileError, read_target
from camtip.io.visp_yaml import write_pose_vector
from camtip.vision import detect as detect_module
from camtip.vision.boards import MARKER_WARNING, BoardError, BoardSpec, make_board
from camtip.vision.detect import Detection, detect_board
from camtip.vision.pnp import board_pose, ellipse_centres, project_points, projection_jacobian
from camtip.vision.render import look_at, render_board

pytestmark = pytest.mark.unit

CAMERA = CameraIntrinsics.from_values(606.6, 605.5, 320.6, 243.5, width=640, height=480)
SMALL = CameraIntrinsics.from_values(303.3, 302.75, 160.3, 121.75, width=320, height=240)
CIRCLES = BoardSpec.circles(9, 6, 0.027)
ACIRCLES = BoardSpec.circles(4, 11, 0.02, asymmetric=True)  # OpenCV's acircles_pattern layout
APRILGRID = BoardSpec.aprilgrid(4, 3, 0.044, 0.3)
MARKER = BoardSpec.marker(0.1, "DICT_5X5_100", 7)
CHI2_6_999 = stats.chi2.ppf(0.999, 6)


def _view(board: BoardSpec, offset=(0.1, -0.05), distance=0.5, roll=0.3) -> np.ndarray:
    """``cMo`` looking at the pattern's centre from the side its printed face looks to."""
    low, high = board.extent()
    centre = np.r_[(low + high) / 2, 0.0]
    side = -1.0 if board.faces_negative_z else 1.0
    return look_at(centre, centre + np.array([offset[0], offset[1], side * distance]), roll)


def _pose_error(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return se3.log_se3(se3.inverse(estimate) @ truth)


# --- layouts --------------------------------------------------------------------------

def test_circle_grid_object_points_are_opencv_s():
    """OpenCV's calibration sample: symmetric (j, i) * s; asymmetric ((2 j + i % 2), i) * s, j along a row."""
    assert np.allclose(CIRCLES.object_points()[[1, 9, 53]], [[0.027, 0, 0], [0, 0.027, 0], [8 * 0.027, 5 * 0.027, 0]])
    points = ACIRCLES.object_points() / 0.02
    assert np.allclose(points[[0, 1, 3, 4, 5, 39, 43]], [[0, 0, 0], [2, 0, 0], [6, 0, 0], [1, 1, 0], [3, 1, 0],
                                                         [7, 9, 0], [6, 10, 0]])
    assert not ACIRCLES.half_turn_symmetric and CIRCLES.half_turn_symmetric


def test_aprilgrid_points_are_kalibr_s():
    """Kalibr's GridCalibrationTargetAprilgrid: 2 rows x 2 columns points; tag t's corners from base
    (t // cols) 4 cols + 2 (t % cols): bottom-left b, bottom-right b+1, top-right b+2cols+1, top-left b+2cols."""
    size, pitch = 0.044, 0.044 * 1.3
    points = APRILGRID.object_points()
    assert points.shape == (48, 3)
    assert np.allclose(points[[0, 1, 2, 8, 16]], [[0, 0, 0], [size, 0, 0], [pitch, 0, 0], [0, size, 0],
                                                  [0, pitch, 0]])
    corners = APRILGRID.tag_corner_ids()  # OpenCV's order: top-left, top-right, bottom-right, bottom-left
    assert corners[0].tolist() == [8, 9, 1, 0] and corners[5].tolist() == [26, 27, 19, 18]
    tag5 = points[corners[5]]  # tag 5: column 1, row 1 from the bottom
    assert np.allclose(tag5[3], [pitch, pitch, 0]) and np.allclose(tag5[1], [pitch + size, pitch + size, 0])


def test_marker_points_are_opencv_s_ippe_square_order():
    half = 0.05
    assert np.allclose(MARKER.object_points(), [[-half, half, 0], [half, half, 0], [half, -half, 0],
                                                [-half, -half, 0]])


def test_target_options_are_validated_with_clear_messages():
    assert make_board("circles", "4x11", spacing_m=0.02, asymmetric=True) == ACIRCLES
    assert make_board("marker", marker_m=0.1, dictionary="dict_5x5_100", marker_id=7) == MARKER
    with pytest.raises(BoardError, match="circles needs --spacing"):
        make_board("circles", "9x6", 0.027)
    with pytest.raises(BoardError, match="--asymmetric does not apply to --board chessboard"):
        make_board("chessboard", "9x6", 0.027, asymmetric=True)
    with pytest.raises(BoardError, match="marker needs --marker-size, --dictionary"):
        make_board("marker")
    with pytest.raises(BoardError, match="bad marker id"):
        make_board("marker", marker_m=0.1, dictionary="DICT_4X4_50", marker_id=50)
    with pytest.raises(BoardError, match="bad tag spacing"):
        BoardSpec.aprilgrid(6, 6, 0.088, 0.0)


# --- rendered images: detection and pose ----------------------------------------------

@pytest.mark.parametrize("board, roll, blur", [(CIRCLES, 0.4, 1.0), (ACIRCLES, 2.5, 1.0), (APRILGRID, -2.0, 1.0),
                                               (APRILGRID, 0.7, 2.0), (MARKER, 1.0, 1.0)])
def test_rendered_target_gives_back_its_pose(rng, board, roll, blur):
    """Features unbiased (mean error below 0.02 px), the pose within the 99.9 % ellipsoid of its covariance.

    The asymmetric grid is seen turned by 143 degrees: its frame must still be the board's (a
    frame turned by half a turn would be centimetres off); a symmetric grid has two frames
    that fit, and the one nearer the image's axes is taken. A blur of 2 px: the marker corners'
    edge profiles are then wider than their window (and OpenCV decodes fewer tags).
    """
    cMo = _view(board, roll=roll)
    image = render_board(board, cMo, CAMERA, blur_sigma_px=blur, noise_std=4.0, rng=rng, supersample=3)
    detection = detect_board(image, board)
    assert detection.found, detection.reason
    assert len(detection.ids) == board.corner_count or blur > 1  # OpenCV decodes 5 of 12 such blurred tags
    truth = ellipse_centres(cMo, detection.object_points, board.circle_radius_m, CAMERA) \
        if board.kind == "circles" else project_points(cMo, detection.object_points, CAMERA)
    error = detection.image_points - truth
    rms = np.sqrt(np.mean(error**2))
    assert np.abs(error.mean(axis=0)).max() < max(0.02, 3 * rms / np.sqrt(len(error))) and rms < 0.15
    pose = board_pose(detection, CAMERA)
    d = _pose_error(pose.cMo, cMo)
    assert d @ np.linalg.solve(pose.covariance, d) < CHI2_6_999
    assert np.linalg.norm(d[:3]) < 2e-3


def test_opencv_orders_an_upright_asymmetric_grid_as_its_object_points(rng):
    """The layout is OpenCV's own: on an upright view the order findCirclesGrid gives needs no change."""
    import cv2

    cMo = _view(ACIRCLES, offset=(0.0, 0.0), roll=0.0)
    image = render_board(ACIRCLES, cMo, CAMERA, blur_sigma_px=1.0, supersample=3)
    found, centres = cv2.findCirclesGrid(image, (4, 11), flags=cv2.CALIB_CB_ASYMMETRIC_GRID)
    assert found
    assert detect_module._grid_order(centres.reshape(-1, 2).astype(float), ACIRCLES).tolist() == list(range(44))


def test_partial_aprilgrid_and_too_few_tags(rng):
    cMo = _view(APRILGRID, roll=0.0)
    corners = project_points(cMo, APRILGRID.object_points(), CAMERA)
    cut = corners[:, 0].min() + 0.45 * np.ptp(corners[:, 0])
    half = render_board(APRILGRID, cMo, CAMERA, blur_sigma_px=1.0, noise_std=2.0, rng=rng, supersample=3,
                        occlusion=(cut, 0, 640, 480))
    partial = detect_board(half, APRILGRID)  # the tags cut through their border are left out
    assert partial.found and 8 <= len(partial.ids) < 48 and len(partial.ids) % 4 == 0
    assert np.allclose(partial.image_points, project_points(cMo, partial.object_points, CAMERA), atol=0.3)
    assert np.all(project_points(cMo, partial.object_points, CAMERA)[:, 0] < cut)
    d = _pose_error(board_pose(partial, CAMERA).cMo, cMo)
    assert np.linalg.norm(d[:3]) < 5e-3
    one = render_board(APRILGRID, cMo, CAMERA, supersample=2, occlusion=(corners[9, 0] + 3, 0, 640, 480))
    one[:int(corners[[8, 9], 1].min()) - 3] = 120  # only tag 0 left
    detection = detect_board(one, APRILGRID)
    assert not detection.found and "1 tags of the AprilGrid found" in detection.reason


def test_a_marker_among_others_needs_its_id(rng):
    other = BoardSpec.marker(0.1, "DICT_5X5_100", 3)
    facing = se3.exp_so3(np.array([np.pi, 0.0, 0.0]))  # the marker's z towards the camera
    first = render_board(MARKER, se3.make_pose(facing, np.array([0.12, 0.0, 0.5])), CAMERA, supersample=2)
    second = render_board(other, se3.make_pose(facing, np.array([-0.12, 0.0, 0.5])), CAMERA, supersample=2)
    both = np.where(second != 120, second, first)
    anyone = BoardSpec.marker(0.1, "DICT_5X5_100")
    detection = detect_board(both, anyone)
    assert not detection.found and "ids seen: 3, 7" in detection.reason and "--marker-id" in detection.reason
    assert detect_board(both, MARKER).found and detect_board(both, other).found
    assert detect_board(first, anyone).found


# --- the noise models -----------------------------------------------------------------

def test_ellipse_centre_is_the_centre_of_the_projected_circle():
    """Against a conic fitted to 400 projected rim points: the model to 1e-6 px, and the offset it
    corrects is real (hundredths of a pixel on a tilted view)."""
    cMo = look_at(np.zeros(3), np.array([0.25, 0.1, -0.4]), 0.3)
    centre, radius = np.array([0.1, 0.05, 0.0]), 0.02
    angle = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    rim = project_points(cMo, centre + radius * np.column_stack([np.cos(angle), np.sin(angle), 0 * angle]), CAMERA)
    u, v = (rim - rim.mean(axis=0)).T
    a, b, c, d, e, _ = np.linalg.svd(np.column_stack([u * u, u * v, v * v, u, v, np.ones_like(u)]))[2][-1]
    fitted = np.linalg.solve([[2 * a, b], [b, 2 * c]], [-d, -e]) + rim.mean(axis=0)
    model = ellipse_centres(cMo, centre[None], radius, CAMERA)[0]
    assert np.linalg.norm(model - fitted) < 1e-6
    assert np.linalg.norm(model - project_points(cMo, centre[None], CAMERA)[0]) > 0.02


@pytest.mark.statistical
def test_circle_pose_models_the_ellipse_centres(rng):
    """Features at the ellipse centres plus 0.02 px noise: mean NEES within its 99.9 % band
    of 6 with the ellipse model (100 poses); taking the centres for projected circle centres biases the pose."""
    board = BoardSpec.circles(9, 6, 0.027)
    cMo = look_at(np.array([0.108, 0.068, 0.0]), np.array([0.3, -0.1, -0.4]), 0.5)
    truth = ellipse_centres(cMo, board.object_points(), board.circle_radius_m, CAMERA)
    nees = {True: [], False: []}
    for _ in range(100):
        noisy = truth + rng.normal(scale=0.02, size=truth.shape)
        for modelled in nees:
            detection = Detection(True, noisy, board.object_points(), np.arange(54),
                                  circle_radius_m=board.circle_radius_m if modelled else 0.0)
            pose = board_pose(detection, CAMERA, pixel_sigma=0.02)
            d = _pose_error(pose.cMo, cMo)
            nees[modelled].append(d @ np.linalg.solve(pose.covariance, d))
    band = stats.norm.ppf(0.9995) * np.sqrt(12 / 100)
    assert abs(np.mean(nees[True]) - 6) < band
    assert np.mean(nees[False]) > 6 + 3 * band


@pytest.mark.statistical
def test_marker_corner_covariance_matches_monte_carlo(rng):
    """Edge points with unit noise -> corners by line intersection: the model's covariance within 10 %
    (2000 draws: the sampling error of a variance is 3 %)."""
    quad = np.array([[[100.0, 80.0], [190.0, 95.0], [180.0, 170.0], [95.0, 160.0]]])
    along = np.linspace(0.15, 0.85, 24)
    start, end = quad, np.roll(quad, -1, axis=1)
    direction = (end - start) / np.linalg.norm(end - start, axis=-1, keepdims=True)
    normal = np.stack([direction[..., 1], -direction[..., 0]], axis=-1)
    base = start[:, :, None] + along[None, None, :, None] * (end - start)[:, :, None]
    points = base + rng.normal(size=(2000, *base.shape[1:-1]))[..., None] * normal[:, :, None]
    measured = np.cov(detect_module._intersect_sides(points).reshape(2000, 8).T)
    model = detect_module._corner_covariance(quad, along)[0]
    assert np.allclose(np.diag(measured), np.diag(model), rtol=0.1)
    assert np.abs(measured - model).max() < 0.1 * np.abs(model).max()


@pytest.mark.statistical
def test_pose_covariance_with_correlated_features(rng):
    """Corners drawn from sigma^2 S (S the marker's line-fit shape): with sigma estimated from the residuals
    of 200 draws pooled, the mean NEES is within its 99.9 % band of 6 (widened by the pooled sigma's own
    scatter, 400 degrees of freedom); ignoring S (independent corners) is not."""
    cMo = _view(MARKER)
    truth = project_points(cMo, MARKER.object_points(), CAMERA)
    shape = detect_module._corner_covariance(truth[None], np.linspace(0.15, 0.85, 24))[0]
    root = np.linalg.cholesky(shape)
    fits = [board_pose(Detection(True, truth + (root @ rng.normal(size=8)).reshape(4, 2) * 0.3,
                                 MARKER.object_points(), np.arange(4), feature_covariance=shape), CAMERA)
            for _ in range(200)]
    errors = [_pose_error(pose.cMo, cMo) for pose in fits]
    band = stats.norm.ppf(0.9995) * np.sqrt(12 / 200 + 2 * 36 / 400)
    for modelled in (True, False):
        if modelled:
            informations, freedom = [pose.information for pose in fits], [pose.degrees_of_freedom for pose in fits]
        else:
            jacobians = [projection_jacobian(pose.cMo, MARKER.object_points(), CAMERA) for pose in fits]
            informations, freedom = [j.T @ j for j in jacobians], [2.0] * len(fits)
        variance = sum(np.sum(pose.residuals_px**2) for pose in fits) / sum(freedom)
        nees = [d @ information @ d / variance for d, information in zip(errors, informations)]
        assert (abs(np.mean(nees) - 6) < band) == modelled, (modelled, np.mean(nees))


def _aprilgrid_shape(cMo: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The AprilGrid's corners seen at ``cMo`` (48, 2), px, by id, and their covariance shape (96, 96) from the
    tags' line fits, as :func:`detect_board` gives them."""
    ids = APRILGRID.tag_corner_ids()
    quads = project_points(cMo, APRILGRID.object_points(), CAMERA)[ids]
    blocks = detect_module._corner_covariance(quads, np.linspace(0.15, 0.85, 24))
    order = np.argsort(ids.reshape(-1))
    rows = np.column_stack([2 * order, 2 * order + 1]).ravel()
    return quads.reshape(-1, 2)[order], detect_module._block_diagonal(list(blocks))[np.ix_(rows, rows)]


@pytest.mark.statistical
def test_correlated_features_are_weighted_by_their_covariance(rng):
    """AprilGrid corners drawn from sigma^2 S: the pose minimises r^T S^-1 r (the best linear estimate);
    its errors over 300 draws have the covariance it reports (mean NEES within its 99.9 % band of 6 with
    sigma given), and are smaller than plain least squares' (its sandwich covariance, the larger)."""
    cMo = _view(APRILGRID, offset=(0.15, 0.1), roll=0.5)
    truth, shape = _aprilgrid_shape(cMo)
    root = np.linalg.cholesky(shape)
    nees, plain = [], []
    for _ in range(300):
        points = truth + (root @ rng.normal(size=96)).reshape(-1, 2) * 0.3
        detection = Detection(True, points, APRILGRID.object_points(), np.arange(48), feature_covariance=shape)
        pose = board_pose(detection, CAMERA, pixel_sigma=0.3)
        d = _pose_error(pose.cMo, cMo)
        nees.append(d @ np.linalg.solve(pose.covariance, d))
        unweighted = board_pose(Detection(True, points, APRILGRID.object_points(), np.arange(48)), CAMERA)
        plain.append(_pose_error(unweighted.cMo, cMo))
    assert abs(np.mean(nees) - 6) < stats.norm.ppf(0.9995) * np.sqrt(12 / 300)
    jacobian = projection_jacobian(cMo, APRILGRID.object_points(), CAMERA)
    inverse = np.linalg.inv(jacobian.T @ jacobian)
    sandwich = inverse @ jacobian.T @ shape @ jacobian @ inverse
    weighted = np.linalg.inv(jacobian.T @ np.linalg.solve(shape, jacobian))
    assert np.trace(weighted[:3, :3]) < 0.9 * np.trace(sandwich[:3, :3])
    plain_nees = [d @ np.linalg.solve(0.09 * weighted, d) for d in plain]
    assert np.mean(plain_nees) > 6 + stats.norm.ppf(0.9995) * np.sqrt(12 / 300)


# --- the target YAML ------------------------------------------------------------------

KALIBR = "target_type: 'aprilgrid' #gridtype\ntagCols: 4\ntagRows: 3\ntagSize: 0.044\ntagSpacing: 0.3\n"


def test_kalibr_aprilgrid_and_charuco_yaml(tmp_path):
    path = tmp_path / "april.yaml"
    path.write_text(KALIBR)
    assert read_target(path) == APRILGRID
    charuco = tmp_path / "charuco.yaml"
    charuco.write_text("target_type: charuco\nsquareCols: 7\nsquareRows: 5\nsquareSize: 0.04\nmarkerSize: 0.03\n"
                       "dictionary: DICT_5X5_100\n")
    assert read_target(charuco) == BoardSpec.charuco(7, 5, 0.04, 0.03, "DICT_5X5_100")


@pytest.mark.parametrize("text, message", [
    (KALIBR.replace("tagSpacing", "tagSpace"), "line 5: unknown key tagSpace for target_type aprilgrid; expected "
                                               "tagCols, tagRows, tagSize, tagSpacing (did you mean tagSpacing?)"),
    (KALIBR.replace("tagSize: 0.044", "tagSize: -1"), "line 4: bad tagSize; expected a length in metres"),
    (KALIBR.replace("tagRows: 3", "tagRows: 2.5"), "line 3: bad tagRows; expected a whole number"),
    (KALIBR.replace("tagRows: 3", "tagRows: .inf"), "line 3: bad tagRows; expected a whole number"),
    (KALIBR.replace("tagSize: 0.044", "tagSize: .nan"), "line 4: bad tagSize"),
    (KALIBR.replace("tagCols: 4\n", ""), "target_type aprilgrid lacks tagCols"),
    (KALIBR.replace("'aprilgrid'", "checkerboard"), "line 1: unknown target_type"),
    ("tagCols: [4\n", "YAML syntax error"),
])
def test_bad_target_yaml_names_file_line_key(tmp_path, text, message):
    path = tmp_path / "target.yaml"
    path.write_text(text)
    with pytest.raises(TargetFileError, match=str(path)) as error:
        read_target(path)
    assert message in str(error.value)


# --- the command line -----------------------------------------------------------------

def _folder(tmp_path, board: BoardSpec, rng, poses=5):
    """``poses`` rendered SMALL images of ``board`` with exact robot poses, and camera.xml."""
    import cv2

    eMc = se3.make_pose(se3.exp_so3(np.array([0.1, -0.2, 0.3])), np.array([0.02, 0.1, 0.03]))
    bMo = se3.make_pose(se3.exp_so3(np.array([np.pi, 0.0, 0.4])), np.array([0.7, 0.1, 0.0]))
    for k in range(poses):
        cMo = _view(board, offset=rng.uniform(-0.12, 0.12, size=2), distance=rng.uniform(0.35, 0.45),
                    roll=rng.uniform(-0.8, 0.8))
        image = render_board(board, cMo, SMALL, blur_sigma_px=0.8, noise_std=3.0, rng=rng, supersample=2)
        cv2.imwrite(str(tmp_path / f"image-{k}.png"), image)
        write_pose_vector(tmp_path / f"pose_fPe_{k}.yaml", bMo @ se3.inverse(cMo) @ se3.inverse(eMc))
    write_visp_camera_xml(tmp_path / "camera.xml", SMALL)
    return eMc


@pytest.mark.end_to_end
def test_handeye_from_a_kalibr_aprilgrid(tmp_path, rng, capsys):
    board = BoardSpec.aprilgrid(4, 3, 0.045, 0.3)  # 3.4 px per bit: OpenCV misses smaller tags among Kalibr's squares
    eMc = _folder(tmp_path, board, rng)
    target = tmp_path / "april.yaml"
    target.write_text(KALIBR.replace("0.044", "0.045"))
    result = tmp_path / "result.json"
    assert main(["handeye", str(tmp_path), "--board", "aprilgrid", "--target", str(target), "--json",
                 str(result)]) == 0
    record = json.loads(result.read_text())
    assert all(image["used"] for image in record["images"])
    estimate = se3.pose_from_translation_quaternion(np.array(record["camera_in_end_effector"]["translation"]),
                                                    np.array(record["camera_in_end_effector"]["quaternion_xyzw"]))
    assert np.linalg.norm(estimate[:3, 3] - eMc[:3, 3]) < 2e-3


@pytest.mark.end_to_end
def test_handeye_from_one_marker_warns(tmp_path, rng):
    _folder(tmp_path, MARKER, rng)
    result = tmp_path / "result.json"
    assert main(["handeye", str(tmp_path), "--board", "marker", "--marker-size", "0.1", "--dictionary",
                 "DICT_5X5_100", "--json", str(result)]) == 0
    assert MARKER_WARNING in json.loads(result.read_text())["warnings"]


@pytest.mark.parametrize("flags, message", [
    (["--board", "circles", "--board-size", "9x6"], "--board circles needs --spacing"),
    (["--board", "aprilgrid"], "--board aprilgrid needs its target file"),
    (["--board", "marker", "--marker-size", "0.1"], "--board marker needs --dictionary"),
    (["--spacing", "0.02"], "--spacing without --board"),
    (["--board", "aprilgrid", "--target", "T.yaml", "--square", "0.03"], "--target with --board aprilgrid and "
                                                                         "--square"),
    (["--board", "charuco", "--target", "T.yaml"], "the target file describes another target"),
])
def test_bad_target_options_exit_2(tmp_path, flags, message, capsys):
    (tmp_path / "T.yaml").write_text(KALIBR)
    flags = [str(tmp_path / f) if f == "T.yaml" else f for f in flags]
    assert main(["handeye", str(tmp_path), *flags]) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1 and message in error


def test_report_figure_names_the_features():
    from camtip.report.images import worst_image_figure

    points = np.array([[10.0, 20.0], [30.0, 40.0]])
    figure = worst_image_figure(np.zeros((60, 80), dtype=np.uint8), points, points + 0.1, features="circle centres")
    axes = figure.axes[0]
    assert "detected circle centres" in [text.get_text() for text in axes.get_legend().get_texts()]
    assert "circle centre error RMS" in axes.get_title()


@pytest.mark.parametrize("board", [BoardSpec.chessboard(9, 6, 0.027),
                                   BoardSpec.charuco(7, 5, 0.04, 0.03, "DICT_5X5_100"),
                                   BoardSpec.circles(4, 11, 0.02, asymmetric=True), BoardSpec.circles(5, 4, 0.03),
                                   BoardSpec.aprilgrid(6, 6, 0.088, 0.3), BoardSpec.marker(0.1, "DICT_5X5_100", 7)],
                         ids=lambda b: f"{b.kind}{'-asymmetric' if b.asymmetric else ''}")
def test_board_options_build_the_same_board_and_the_target_file_reads_back(board, tmp_path):
    from camtip.io.target_yaml import read_target, target_to_text
    from camtip.vision.boards import board_options, make_board

    assert make_board(board.kind, **board_options(board)) == board
    if board.kind in ("aprilgrid", "charuco"):
        path = tmp_path / "target.yaml"
        path.write_text(target_to_text(board, "a header\nof two lines"))
        assert read_target(path) == board
