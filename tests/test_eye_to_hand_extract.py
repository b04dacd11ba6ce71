"""camtip extract --eye-to-hand: a bag of a fixed camera watching the board on the flange, in eye-to-hand files."""

from __future__ import annotations

import numpy as np
import pytest

import bag_fixtures as bags
from camtip.api import extract, handeye
from camtip.cli import main
from camtip.io.handeye_folder import read_handeye_folder

pytestmark = pytest.mark.end_to_end

pytest.importorskip("rosbags")

STOPS = 4
POSE_TOL = 1e-6  # as tests/test_rosbag.py: the pipeline interpolates equal samples and averages equal messages


@pytest.fixture(scope="module")
def bags_written(tmp_path_factory):
    """A ROS 2 bag of each configuration (the fixed camera's camera_link under base_link), 4 stops, no images."""
    folder = tmp_path_factory.mktemp("e2h-bags")
    truths = {name: bags.make_truth(np.random.default_rng(15), STOPS, eye_to_hand=name == "eye_to_hand")
              for name in ("eye_to_hand", "eye_in_hand")}
    return {name: (bags.write_ros2_bag(folder / name, truth, np.random.default_rng(7), images=False), truth)
            for name, truth in truths.items()}


def test_the_extraction_gives_the_eye_to_hand_folder_and_handeye_the_truth(bags_written, tmp_path, capsys):
    bag, truth = bags_written["eye_to_hand"]
    out = tmp_path / "out"
    assert main(["extract", str(bag), "--base", "base_link", "--end-effector", "tool0", "--pose-topic",
                 bags.POSE_TOPIC, "--out", str(out), "--eye-to-hand"]) == 0
    printed = capsys.readouterr().out
    assert f"next: camtip handeye {out} --eye-to-hand" in printed and "Warnings" not in printed
    data = read_handeye_folder(out)
    assert data.indices == list(range(1, STOPS + 1))
    assert np.abs(data.bMe - truth.bMe).max() < POSE_TOL and np.abs(data.cMo - truth.cMo).max() < POSE_TOL
    assert "the board on the flange in the fixed camera" in (out / "pose_cPo_1.yaml").read_text()
    result = handeye(out, configuration="eye_to_hand")
    assert np.abs(result.camera.aMb - truth.eMc).max() < POSE_TOL  # bMc
    assert np.abs(result.target.aMb - truth.bMo).max() < POSE_TOL  # eMo


@pytest.mark.parametrize("name, configuration, words", [
    ("eye_in_hand", "eye_to_hand", "moves with the end effector"),
    ("eye_to_hand", "eye_in_hand", "is fixed to the base"),
])
def test_a_camera_frame_where_the_other_configuration_puts_it_is_warned(bags_written, name, configuration, words):
    bag, _ = bags_written[name]
    result = extract(bag, base="base_link", end_effector="tool0", pose_topic=bags.POSE_TOPIC,
                     configuration=configuration)
    assert len(result.warnings) == 1 and words in result.warnings[0] and "camera_link" in result.warnings[0]
    right = extract(bag, base="base_link", end_effector="tool0", pose_topic=bags.POSE_TOPIC, configuration=name)
    assert right.warnings == []
