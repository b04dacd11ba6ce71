"""Eye-to-hand from rendered images: camtip simulate --eye-to-hand --images, then camtip handeye --board --eye-to-hand."""

from __future__ import annotations

import json

import numpy as np
import pytest

from camtip import se3
from camtip.cli import main

pytestmark = pytest.mark.end_to_end

pytest.importorskip("cv2")

POSES = 20
CHI2_6_3SIGMA = 20.06
"""chi-square(6) at 0.9973, the probability of 3 sigma."""


def _pose(entry: dict) -> np.ndarray:
    return se3.pose_from_translation_quaternion(np.array(entry["translation"]), np.array(entry["quaternion_xyzw"]))


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """20 rendered poses (seed 3) and their handeye --board --eye-to-hand JSON, with its report."""
    root = tmp_path_factory.mktemp("e2h-images")
    folder, out, report = root / "sim", root / "result.json", root / "report"
    assert main(["simulate", "--eye-to-hand", "--images", "--out", str(folder), "--seed", "3",
                 "--measurements", str(POSES)]) == 0
    truth = json.loads((folder / "truth.json").read_text())
    assert main(["handeye", str(folder), *truth["handeye_flags"], "--json", str(out), "--report", str(report)]) == 0
    return folder, truth, json.loads(out.read_text()), report


def test_simulate_images_writes_images_robot_poses_intrinsics_and_no_board_poses(rendered):
    folder, truth, _, _ = rendered
    names = {p.name for p in folder.iterdir()}
    assert {f"image-{k}.png" for k in range(POSES)} <= names and {f"pose_fPe_{k}.yaml" for k in range(POSES)} <= names
    assert "camera.xml" in names and not any(name.startswith("pose_cPo") for name in names)
    assert truth["handeye_flags"][0] == "--eye-to-hand" and "--board" in truth["handeye_flags"]


def test_rendered_images_give_the_camera_and_the_board_within_3_sigma(rendered):
    """The board poses detected in the images, with their covariances, through the eye-to-hand fit: the camera
    (optical frame) in the base and the board (pattern frame) on the flange within 3 sigma of the truth
    (bench/handeye_images.py --eye-to-hand: 20 of 20 seeds within 3 sigma at 20 poses, mean NEES 5.5)."""
    _, truth, result, _ = rendered
    assert result["kind"] == "eye_to_hand" and result["determined"]
    assert len(result["images"]) == POSES and all(entry["found"] for entry in result["images"])
    for key in ("camera_in_base", "target_in_end_effector"):
        estimate = result[key]
        xi = se3.log_se3(se3.inverse(_pose(estimate)) @ _pose(truth[key]))
        assert xi @ np.linalg.solve(np.array(estimate["covariance"]), xi) < CHI2_6_3SIGMA, key
        assert np.all(np.abs(xi) < 3 * np.sqrt(np.diag(estimate["covariance"]))), key


def test_setup_with_simulate_images_without_eye_to_hand_is_refused(tmp_path, capsys):
    assert main(["simulate", "--images", "--out", str(tmp_path / "x")]) == 2
    assert "--eye-to-hand" in capsys.readouterr().err and not (tmp_path / "x").exists()


def test_report_has_the_spread_the_reprojection_and_the_worst_image_predicted_through_the_robot(rendered):
    _, _, _, report = rendered
    pngs = sorted(p.name for p in report.glob("*.png"))
    assert pngs == ["outlier_test.png", "reprojection.png", "spread.png", "uncertainty.png", "worst_image.png"]
    text = (report / "report.md").read_text()
    assert "# camtip calibration report (eye_to_hand)" in text and "camera in the robot base" in text
    assert "inverse(bMc)·bMe_i·eMo" in text and "inverse(bMe_i)·bMc·cMo_i" in text and "bMo" not in text
    assert text.count("| used |") + text.count("**rejected**") == POSES and "static_transform_publisher" in text
    import base64
    import re

    page = (report / "report.html").read_text(encoding="utf-8")  # every figure embedded, in the document's order
    embedded = [base64.b64decode(data) for data in re.findall(r'src="data:image/png;base64,([^"]+)"', page)]
    order = re.findall(r"\]\(([a-z_]+\.png)\)", text)
    assert embedded == [(report / name).read_bytes() for name in order] and len(order) == len(pngs)


def test_the_worst_image_is_predicted_within_a_few_pixels_through_bMc_bMe_eMo(rendered):
    """Through inverse(bMc) bMe_i eMo the corners land within a few pixels (robot noise 0.5 mm at 1.2 m is
    about 0.3 px); moving one robot pose by 5 mm makes its image the worst, by about 2.5 px."""
    from camtip import api
    from camtip.report.document import worst_prediction

    folder, truth, _, _ = rendered
    result = api.handeye(folder, board=api.make_board("chessboard", "9x6", 0.04), configuration="eye_to_hand")
    view, _, rms = worst_prediction(result)
    assert rms < 1.5
    shifted = result.images.views[4]
    shifted.bMe = shifted.bMe @ se3.exp_se3(np.array([0.005, 0.0, 0.0, 0.0, 0.0, 0.0]))
    view, _, rms = worst_prediction(result)
    assert view is shifted and rms > 2.0
