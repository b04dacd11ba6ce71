"""The file names of a hand-eye folder, defined once (the layout: :mod:`camtip.io.handeye_folder`).

One view per number ``k``: ``pose_fPe_k.yaml`` (or ``pose_rPe_k``), ``pose_cPo_k.yaml``, ``image-k.png``
(or .jpg, .jpeg) and ``configuration_k``; once, the intrinsics (``camera.xml``, ``camera_info.yaml`` or
``camera_opencv.yaml``). A leaf module (``re`` only), so that the output checks of
:mod:`camtip.io.files` and the folder readers share it.
"""

from __future__ import annotations

import re

ROBOT_POSE_NAME = "pose_fPe_{}.yaml"
"""The robot pose file of view ``k`` as camtip writes it (``pose_rPe_{}.yaml`` is read too)."""
BOARD_POSE_NAME = "pose_cPo_{}.yaml"
IMAGE_NAME = "image-{}.png"
CONFIGURATION_NAME = "configuration_{}"
CAMERA_XML_NAME = "camera.xml"
CAMERA_INFO_NAME = "camera_info.yaml"
CAMERA_OPENCV_NAME = "camera_opencv.yaml"
INTRINSICS_FILE_NAMES = (CAMERA_XML_NAME, CAMERA_INFO_NAME, CAMERA_OPENCV_NAME)
"""The intrinsics files of a folder: ViSP's, ROS's, OpenCV's (camtip.io.camera_model reads each)."""

POSE_PATTERN = r"pose_(fPe|rPe|cPo)_(\d+)\.ya?ml"
"""A pose file: groups the frame (``fPe``, ``rPe``, ``cPo``) and the number."""
IMAGE_PATTERN = r"image-(\d+)\.(png|jpe?g)"
"""An image of the board (any case): groups the number and the extension."""
CONFIGURATION_PATTERN = r"configuration_(\d+)"
DATASET_FILE = re.compile(rf"^(?:{POSE_PATTERN}|{CONFIGURATION_PATTERN}|{IMAGE_PATTERN})$", re.IGNORECASE)
"""Any numbered file of a hand-eye folder: a reader pairs them by number, so old ones mix with new ones."""
