"""camtip handeye --board --refine-intrinsics: the intrinsics and the hand-eye jointly from every corner."""

from __future__ import annotations

import json

import numpy as np
import pytest

from camtip import se3
from camtip.calibration import calibrate, calibrate_hand_eye_with_intrinsics
from camtip.cli import main
from camtip.estimation.reprojection import (INTRINSICS, CornerData, CornerNoise, Pinhole, ReprojectionModel,
                                            refit_board_poses)
from camtip.estimation.solver import layout_of, retract
from camtip.io.camera_model import CameraIntrinsics, read_intrinsics, write_visp_camera_xml
from camtip.io.visp_yaml import read_pose_vector, write_pose_vector
from camtip.model import Measurements, RobotPoseNoise
from camtip.vision.boards import BoardSpec
from camtip.vision.pnp import intrinsics_jacobian, project_points
from camtip.vision.render import look_at
from file_fixtures import BOARD_FLAGS, FORMATS, documented, section, write_board_dataset
from file_fixtures import BOARD as IMAGES_BOARD
from file_fixtures import CAMERA as IMAGES_CAMERA

pytestmark = pytest.mark.end_to_end

TRUE = np.array([606.6, 605.5, 320.6, 243.5, 0.04, -0.08, 0.0005, -0.0004, 0.01])
"""fx fy cx cy (px) and plumb_bob's k1 k2 p1 p2 k3."""
OFF = np.array([606.6 * 1.01, 605.5 * 0.99, 325.6, 238.5, 0.0, 0.0, 0.0, 0.0, 0.0])
"""1 % in the focal lengths, 5 px in the principal point, no distortion."""
BOARD = BoardSpec.chessboard(5, 4, 0.04)


@pytest.mark.unit
def test_several_views_project_at_once_as_one_by_one(rng):
    points = np.stack([BOARD.object_points()] * 2)
    cMo = np.stack([look_at(np.zeros(3), np.array([0.1 * k, 0.05, -0.5]), 0.2 * k) for k in (1, 2)])
    camera = Pinhole.from_vector(TRUE)
    for function in (project_points, intrinsics_jacobian):
        np.testing.assert_allclose(function(cMo, points, camera), [function(m, p, camera) for m, p in zip(cMo, points)])
    from camtip.vision.pnp import projection_jacobian

    np.testing.assert_allclose(projection_jacobian(cMo, points, camera),
                               [projection_jacobian(m, p, camera) for m, p in zip(cMo, points)])


def _numeric(function, x0: np.ndarray, step: float = 1e-6) -> np.ndarray:
    columns = []
    for j in range(len(x0)):
        delta = np.zeros_like(x0)
        delta[j] = step * max(1.0, abs(x0[j]))
        columns.append((function(x0 + delta) - function(x0 - delta)) / (2 * delta[j]))
    return np.stack(columns, axis=-1)


@pytest.mark.unit
@pytest.mark.parametrize("count", [0, 4, 5, 8, 12])
def test_the_intrinsics_jacobian_is_the_derivative_of_the_projection(rng, count):
    points = BOARD.object_points()
    cMo = look_at(np.array([0.09, 0.06, 0.0]), np.array([0.2, 0.0, -0.45]), 0.3)
    x0 = np.r_[TRUE[:4], rng.normal(size=count) * 0.03]
    analytic = intrinsics_jacobian(cMo, points, Pinhole.from_vector(x0))
    numeric = _numeric(lambda x: project_points(cMo, points, Pinhole.from_vector(x)).reshape(-1), x0)
    np.testing.assert_allclose(analytic, numeric, atol=1e-5 * np.abs(numeric).max())


def _cell(rng, views: int = 8, pixel_sigma: float = 0.05, robot=(0.0005, 0.0005)):
    """Corners projected through the true intrinsics with noise, the robot poses with noise (no images)."""
    eMc = se3.make_pose(se3.exp_so3(np.array([0.1, -0.2, 1.5])), np.array([0.03, 0.11, 0.02]))
    bMo = se3.make_pose(se3.exp_so3(np.array([np.pi, 0.0, 0.7])), np.array([0.7, -0.1, 0.0]))
    points = BOARD.object_points()
    centre = np.r_[points[:, :2].mean(axis=0), 0.0]
    camera = Pinhole.from_vector(TRUE)
    bMe, detected = [], []
    for _ in range(views):
        tilt, azimuth = rng.uniform(0.15, 0.5), rng.uniform(-np.pi, np.pi)
        direction = np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.cos(tilt)])
        cMo = look_at(centre, centre + rng.uniform(0.4, 0.55) * direction, rng.uniform(-1.0, 1.0))
        detected.append(project_points(cMo, points, camera) + pixel_sigma * rng.normal(size=(len(points), 2)))
        noise = se3.exp_se3(rng.normal(size=6) * np.repeat(robot, 3))
        bMe.append(bMo @ se3.inverse(cMo) @ se3.inverse(eMc) @ noise)
    corners = CornerData(np.array(bMe), np.array(detected), np.broadcast_to(points, (views, *points.shape)).copy())
    return eMc, corners


def _measurements(corners: CornerData, intrinsics: np.ndarray) -> Measurements:
    """The board poses PnP gives through ``intrinsics`` (started at a rough pose in front of the camera)."""
    rough = np.broadcast_to(se3.make_pose(np.eye(3), np.array([-0.09, -0.06, 0.5])), (len(corners), 4, 4))
    cMo = refit_board_poses(corners, intrinsics, rough)[0]
    return Measurements(None, cMo, [("synthetic", i) for i in range(len(corners))], [], bMe=corners.bMe,
                        numbers=list(range(len(corners))))


@pytest.mark.unit
def test_the_block_set_jacobians_are_the_derivatives_of_its_residuals(rng):
    _, corners = _cell(rng, views=3)
    model = ReprojectionModel(corners, CornerNoise(np.full(3, 0.05), RobotPoseNoise(0.0005, 0.0005)), TRUE.size)
    values = {"eMc": se3.exp_se3(rng.normal(size=6) * 0.1), "bMo": se3.exp_se3(rng.normal(size=6) * 0.1),
              INTRINSICS: TRUE.copy()}
    values["bMo"] = corners.bMe[0] @ values["eMc"] @ se3.make_pose(np.eye(3), np.array([-0.09, -0.06, 0.5]))
    layout = layout_of(model)
    analytic = model.jacobians(values, model.residuals(values))
    numeric = _numeric(lambda step: model.residuals(retract(values, layout, step)), np.zeros(layout.size))
    np.testing.assert_allclose(analytic, numeric, atol=1e-5 * np.abs(numeric).max())


def _camera_error(result, eMc: np.ndarray) -> tuple[float, float]:
    xi = se3.log_se3(se3.inverse(result.camera.aMb) @ eMc)
    return float(np.linalg.norm(result.camera.aMb[:3, 3] - eMc[:3, 3])), float(xi @ np.linalg.solve(
        result.camera.covariance, xi))


def test_wrong_intrinsics_are_refined_and_the_camera_is_recovered(rng):
    """Intrinsics 1 % and 5 px off: the board-pose hand-eye is millimetres off; refined, the camera and the
    intrinsics lie within their own covariance (chi-square 6 dof < 22.5 and 4 dof < 18.5, p = 0.999)."""
    eMc, corners = _cell(rng)
    measurements = _measurements(corners, OFF)
    plain = calibrate(measurements, None)
    refined = calibrate_hand_eye_with_intrinsics(measurements, None, corners, Pinhole.from_vector(OFF).K, OFF[4:],
                                                 0.05)
    plain_error, _ = _camera_error(plain, eMc)
    error, nees = _camera_error(refined, eMc)
    assert plain_error > 0.003 and error < plain_error / 3 and nees < 22.5
    estimate = refined.intrinsics
    gap = estimate.value[:4] - TRUE[:4]
    assert gap @ np.linalg.solve(estimate.covariance[:4, :4], gap) < 18.5
    assert not refined.diagnostics.outliers and estimate.names[4:] == ("k1", "k2", "p1", "p2", "k3")
    np.testing.assert_array_equal(estimate.start, OFF)


def test_a_wrong_robot_pose_is_rejected_and_a_noisier_image_weighted_down(rng):
    """Image 6's robot pose 1 cm / 1 deg off: rejected, the camera within its ±. Image 3 with four times
    the corner noise of the others: kept (each image's own noise is its weight; one pooled sigma rejects it)."""
    eMc, corners = _cell(rng)
    corners.image_points[3] += 0.2 * rng.normal(size=corners.image_points[3].shape)
    corners.bMe[6] = corners.bMe[6] @ se3.exp_se3(np.array([0.01, 0.0, 0.0, 0.0, 0.02, 0.0]))
    refined = calibrate_hand_eye_with_intrinsics(_measurements(corners, TRUE), None, corners,
                                                 Pinhole.from_vector(TRUE).K, TRUE[4:], 0.05)
    assert refined.diagnostics.outliers == [6] and _camera_error(refined, eMc)[1] < 22.5


def test_a_prior_from_the_intrinsics_std_enters(rng):
    """A prior of 0.1 px on fx fy cx cy: their ± falls below it (the images alone leave ~0.4 px on fx, fy)."""
    _, corners = _cell(rng)
    covariance = np.diag(np.r_[np.full(4, 0.1), np.full(5, 1e-3)] ** 2)
    refined = calibrate_hand_eye_with_intrinsics(_measurements(corners, TRUE), None, corners,
                                                 Pinhole.from_vector(TRUE).K, TRUE[4:], 0.05,
                                                 intrinsics_covariance=covariance)
    assert refined.intrinsics.prior and np.all(refined.intrinsics.std[:4] < 0.1)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """8 rendered chessboard images (test_handeye_images' cell, exact robot poses) and a camera 1 % / 5 px off."""
    folder = tmp_path_factory.mktemp("refine") / "d"
    rng = np.random.default_rng(7)
    eMc = write_board_dataset(folder, rng, no_board=())
    for path in folder.glob("pose_fPe_*.yaml"):  # the robot's noise, 0.2 mm and 0.2 mrad
        write_pose_vector(path, read_pose_vector(path) @ se3.exp_se3(rng.normal(size=6) * 0.0002))
    K = IMAGES_CAMERA.K
    wrong = folder.parent / "wrong.xml"
    write_visp_camera_xml(wrong, CameraIntrinsics.from_values(K[0, 0] * 1.01, K[1, 1] * 0.99, K[0, 2] + 5,
                                                              K[1, 2] - 5, width=640, height=480))
    return folder, wrong, eMc, IMAGES_CAMERA


def test_refine_intrinsics_end_to_end_writes_them(rendered, tmp_path, capsys):
    folder, wrong, eMc, camera = rendered
    out, written = tmp_path / "r.json", tmp_path / "intrinsics"
    assert main(["handeye", str(folder), *BOARD_FLAGS, "--camera", str(wrong), "--refine-intrinsics",
                 "--json", str(out), "--out-intrinsics", str(written)]) == 0
    printed = capsys.readouterr().out
    assert "Intrinsics estimated with the camera" in printed
    document = json.loads(out.read_text())
    refined = document["intrinsics"]
    truth = np.array([camera.K[0, 0], camera.K[1, 1], camera.K[0, 2], camera.K[1, 2]])
    gap = np.array(refined["value"])[:4] - truth
    assert refined["names"] == ["fx", "fy", "cx", "cy"] and not refined["prior"]
    assert gap @ np.linalg.solve(np.array(refined["covariance"]), gap) < 18.5
    camera_document = document["camera_in_end_effector"]
    xi = se3.log_se3(se3.inverse(np.array(camera_document["matrix"])) @ eMc)
    assert xi @ np.linalg.solve(np.array(camera_document["covariance"]), xi) < 22.5
    manual = section(FORMATS, "Hand-eye JSON")
    assert "corner_sigma_px" in document["noise"]
    missing = [key for key in ["intrinsics", *refined, "corner_sigma_px"] if not documented(key, manual)]
    assert not missing, f"docs/formats.md#hand-eye-json lacks {missing}"
    back = read_intrinsics(written / "camera_info.yaml")
    np.testing.assert_allclose([back.K[0, 0], back.K[1, 1], back.K[0, 2], back.K[1, 2]], refined["value"][:4])
    assert "parameter_std" in (written / "camera_opencv.yaml").read_text() and (written / "camera.xml").exists()


def test_a_parameter_std_in_the_intrinsics_file_is_a_prior(rendered, tmp_path, capsys):
    from camtip import api
    from camtip.io.camera_model import write_opencv_yaml

    folder, _, _, camera = rendered
    good, bad = tmp_path / "good.yaml", tmp_path / "bad.yaml"
    write_opencv_yaml(good, camera, matrices={"parameter_std": np.array([[0.05, 0.05, 0.05, 0.05]])})
    write_opencv_yaml(bad, camera, matrices={"parameter_std": np.array([[0.05, 0.05, 0.05]])})
    result = api.handeye(folder, board=IMAGES_BOARD, camera_path=good, refine_intrinsics=True)
    assert result.intrinsics.prior and np.all(result.intrinsics.std < 0.05)
    assert main(["handeye", str(folder), *BOARD_FLAGS, "--camera", str(bad), "--refine-intrinsics"]) == 2
    assert "bad parameter_std" in capsys.readouterr().err


@pytest.mark.parametrize("flags, message", [
    (["--refine-intrinsics"], "--refine-intrinsics needs the images"),
    (["--board", "chessboard", "--board-size", "9x6", "--square", "0.027", "--refine-intrinsics", "--eye-to-hand"],
     "for a camera on the end effector"),
    (["--board", "chessboard", "--board-size", "9x6", "--square", "0.027", "--out-intrinsics", "x"],
     "--out-intrinsics writes the refined intrinsics"),
])
def test_refine_intrinsics_refuses_what_it_cannot_do(tmp_path, capsys, flags, message):
    assert main(["handeye", str(tmp_path), *flags]) == 2
    assert message in capsys.readouterr().err
