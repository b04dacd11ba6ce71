"""Speed of camtip extract on synthetic recordings (tests/bag_fixtures.py).

Writes recordings of 10 and 40 stops (tf at 50 Hz in two edges, a localiser at 10 Hz,
64x48 images at 5 Hz) as ROS 2 sqlite3, ROS 2 mcap and ROS 1 bags, then times
``camtip.api.extract`` with the pose topic alone and with images too. Prints a table:
messages in the bag, seconds, messages per second.

    PYTHONPATH=src python bench/extract.py [--stops 10 40] [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import bag_fixtures as bags  # noqa: E402
from camtip.api import extract  # noqa: E402

FORMATS = {
    "ROS 2 sqlite3": lambda path, truth, rng: bags.write_ros2_bag(path, truth, rng, storage="sqlite3"),
    "ROS 2 mcap": lambda path, truth, rng: bags.write_ros2_bag(path, truth, rng, storage="mcap"),
    "ROS 1": lambda path, truth, rng: bags.write_ros1_bag(path.with_suffix(".bag"), truth, rng),
}


def _messages(path: Path) -> int:
    from camtip.io.rosbag import open_bag

    with open_bag(path) as reader:
        return int(reader.message_count)


def _best_time(repeat: int, run) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stops", type=int, nargs="+", default=[10, 40])
    parser.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    args = parser.parse_args()
    print("| stops | format | messages | poses only s | msg/s | with images s |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as scratch:
        for stops in args.stops:
            truth = bags.make_truth(np.random.default_rng(stops), stops)
            for name, write in FORMATS.items():
                path = write(Path(scratch) / f"{stops}-{name.replace(' ', '_')}", truth, np.random.default_rng(1))
                count = _messages(path)
                common = dict(base="base_link", end_effector="tool0", pose_topic=bags.POSE_TOPIC)
                poses = _best_time(args.repeat, lambda: extract(path, **common))
                images = _best_time(args.repeat, lambda: extract(path, image_topic=bags.IMAGE_TOPIC, **common))
                print(f"| {stops} | {name} | {count} | {poses:.2f} | {count / poses:,.0f} | {images:.2f} |")


if __name__ == "__main__":
    main()
