"""The setup YAML (docs/formats.md), validated key by key with line numbers.

::

    hole_in_part: [0.1075, 0.0, 1.32]      # o_h, m, part frame
    tooltip_nominal: [0.0, 0.0, 0.25]      # e_t, m, end-effector frame
    hole_in_part_std_m: 0.002              # optional: drawing tolerance of o_h (1 sigma per axis):
    tooltip_nominal_std_m: 0.002           # optional: ... of e_t; either makes that point an unknown
    camera_nominal:                        # eMc: camera pose in the end-effector frame (bMc, in the
                                           # robot base, for camtip handeye --eye-to-hand)
      translation: [0.0023, 0.1175, -0.0101]
      quaternion_xyzw: [qx, qy, qz, qw]    # or   rpy: [roll, pitch, yaw]  (URDF order)
    prior_std: {translation_m: 0.01, rotation_rad: 0.035}
    localization_noise: {translation_m: [0.003, 0.001, 0.001], rotation_rad: 0.0035}
    offset_resolution_m: 0.001           # the slider step; 0: the offsets are known exactly
    robot_pose_noise: {translation_m: 0.0005, rotation_rad: 0.0005}   # optional: 1-sigma of
                                           # a recorded end-effector pose (used with oMe/joints)
    robot_repeatability: {translation_m: 0.0005, rotation_rad: 0.001}  # optional (these defaults): the
                                           # largest robot-pose noise; a hand-eye robot noise estimated above it warns
    plan_poses:                            # optional, needs robot_model: camtip plan --poses
      part_in_base: {translation_m: [x, y, z], quaternion_xyzw: [qx, qy, qz, qw]}  # or rpy
      approach_in_part: [0, 0, -1]         # optional (this default): the tooltip enters along it
      max_tilt_deg: 25                     # optional (this default): tooltip axis vs approach
      start_configuration: [q1, ..., qn]   # optional: the inverse kinematics' first start
    board_views:                           # optional, needs robot_model: camtip plan --board-views
      board_in_base: {translation_m: [x, y, z], quaternion_xyzw: [qx, qy, qz, qw]}  # or rpy
      camera_intrinsics: camera.xml        # ViSP XML, ROS camera_info or OpenCV YAML (default: cell's)
      optical_frame: camera_color_optical_frame   # optional: the URDF frame of the images (default: cell's)
      start_configuration: [q1, ..., qn]   # optional: where the robot starts
      image_margin_px: 20                  # optional: corners this far inside the image (and the detector window)
      distance_range_m: [0.4, 0.7]         # optional: or distances_m: [0.4, 0.55, 0.7]
      max_tilt_deg: 35                     # optional: line of sight vs board normal (default by target)
      max_roll_deg: 180                    # optional: camera turn about the line of sight (default by target)
      corner_noise_px: 0.25                # optional: corner noise for the prediction, px
    cell:                                  # optional: the checks of every stop and waypoint
      camera_intrinsics: camera_info.yaml  # ViSP XML, ROS camera_info or OpenCV file: check the view
      optical_frame: camera_color_optical_frame   # the URDF frame of the image (default: the camera frame)
      part_points: [[x, y, z], ...]        # part frame, m: what the localisation must see (default: the hole)
      image_margin_px: 20                  # how far inside the image border
      depth_range_m: [0.2, 1.5]            # along the optical axis
      joint_limits: {shoulder_pan_joint: [-2.5, 2.5], ...}   # replace the URDF's
      obstacles: [{name: table, centre_m: [x, y, z], size_m: [sx, sy, sz], rpy: [r, p, y]}]  # base frame
      package_dirs: [meshes]               # for package:// meshes of the collision geometry
      max_joint_step_rad: 1.5              # a larger joint move between stops is warned about
      standoff_m: 0.05                     # retreat along the tool axis around each stop
      min_clearance_m: 0.005               # to the obstacles, the part's plane and between links
      part_radius_m: 0.5                   # the part's plane is checked within this of the hole
      joint_speed_rad_s: 0.5               # joint moves (URScript, trajectory times)
      tool_speed_m_s: 0.05                 # moves along the tool axis
"""

from __future__ import annotations

import reprlib
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .. import se3
from ..errors import SetupError
from ..model import (DEFAULT_MAX_JOINT_STEP_RAD, DEFAULT_MIN_CLEARANCE_M, DEFAULT_OFFSET_RESOLUTION_M,
                     DEFAULT_PRIOR_ROTATION_RAD, DEFAULT_PRIOR_TRANSLATION_M, DEFAULT_REPEATABILITY_ROTATION_RAD,
                     DEFAULT_REPEATABILITY_TRANSLATION_M, DEFAULT_ROBOT_ROTATION_RAD, DEFAULT_ROBOT_TRANSLATION_M,
                     DEFAULT_STANDOFF_M, BoardViews, Cell, LocalizationNoise, Obstacle,
                     PlanPoses, RobotPoseNoise, Setup)
from . import safe_yaml
from .files import atomic_write_text, comment_rows
from .safe_yaml import LineDict

QUATERNION_TOLERANCE = 1e-3
"""A setup quaternion must have a norm within this of 1 (it is typed by hand)."""

MAX_ABS_VALUE = 1e6
"""No number in a setup may exceed this in magnitude (metres or radians): it is garbage."""

MIN_POSITIVE = 1e-12
"""A standard deviation or step below this (a picometre) would overflow its inverse square."""

TOP_LEVEL_KEYS = {"hole_in_part", "tooltip_nominal", "camera_nominal", "prior_std",
                  "localization_noise", "offset_resolution_m", "robot_model", "robot_pose_noise", "robot_repeatability",
                  "plan_poses",
                  "board_views",
                  "hole_in_part_std_m", "tooltip_nominal_std_m", "cell"}


DEFAULT_APPROACH_IN_PART = (0.0, 0.0, -1.0)
"""``plan_poses.approach_in_part`` by default: the tooltip enters the hole down the part's z axis."""
DEFAULT_MAX_TILT_DEG = 25.0
"""``plan_poses.max_tilt_deg`` by default (the tilt ``camtip simulate`` uses)."""


_LineDict = LineDict  # the shared loader's line-aware mapping


class _ShortRepr(reprlib.Repr):
    """``repr`` bounded in depth and length, also for the loader's mappings (aliases can nest deep)."""

    def repr_LineDict(self, x, level):  # noqa: N802 - reprlib's naming scheme
        return self.repr_dict(x, level)


_short_repr = _ShortRepr()
_short_repr.maxlevel, _short_repr.maxstring, _short_repr.maxother = 3, 50, 50


def _found(value: Any) -> str:
    """What was found, for an error message: short whatever the value."""
    return _short_repr.repr(value)[:60]


class _Section:
    """Validation of one mapping of the setup: every error names the file, the line and the key."""

    def __init__(self, mapping: Any, name: str, path: str, line: int | None) -> None:
        if not isinstance(mapping, _LineDict):
            raise SetupError(f"{name or 'the setup'} should be a mapping", path=path, line=1 if line is None else line,
                             expected="key: value pairs", found=type(mapping).__name__)
        self.mapping, self.name, self.path = mapping, name, path
        self.header_line = mapping.line if line is None else line

    def line(self, key: str) -> int:
        return self.mapping.lines.get(key, self.mapping.line)

    def label(self, key: str) -> str:
        return f"{self.name}.{key}" if self.name else key

    def check_keys(self, allowed: set[str], required: set[str] = frozenset()) -> None:
        for key in self.mapping:
            if key not in allowed:
                import difflib  # here: only a misspelt key needs it

                close = difflib.get_close_matches(str(key), sorted(allowed), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise SetupError(f"unknown key {self.label(str(key))!r}{hint}", path=self.path,
                                 line=self.line(str(key)), expected="one of " + ", ".join(sorted(allowed)),
                                 found=_found(key))
        for key in sorted(required - set(self.mapping)):
            raise SetupError(f"missing key {self.label(key)!r}", path=self.path, line=self.header_line,
                             expected=f"{self.label(key)}: ...", found="no such key")

    def vector(self, key: str, size: int, *, positive: bool = False, scalar_ok: bool = False) -> np.ndarray:
        value = self.mapping[key]
        if scalar_ok and isinstance(value, (int, float)) and not isinstance(value, bool):
            value = [value] * size
        if (not isinstance(value, list) or len(value) != size
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
            shape = f"a list of {size} numbers" + (" or one number" if scalar_ok else "")
            raise SetupError(f"{self.label(key)} has the wrong shape", path=self.path, line=self.line(key),
                             expected=shape, found=_found(value))
        array = np.array([self._finite(key, v, value) for v in value], dtype=float)
        if positive and np.any(array < 0):
            raise SetupError(f"{self.label(key)} is negative", path=self.path, line=self.line(key),
                             expected="values >= 0", found=_found(value))
        return array

    def _finite(self, key: str, number: int | float, shown: Any) -> float:
        """``float(number)``, refusing NaN, infinity and magnitudes beyond :data:`MAX_ABS_VALUE`."""
        try:
            value = float(number)
        except OverflowError:  # an integer of hundreds of digits
            value = 10.0 * MAX_ABS_VALUE
        if not np.isfinite(value):
            raise SetupError(f"{self.label(key)} is not finite", path=self.path, line=self.line(key),
                             expected="finite numbers", found=_found(shown))
        if abs(value) > MAX_ABS_VALUE:
            raise SetupError(f"{self.label(key)} is out of any plausible range", path=self.path,
                             line=self.line(key), expected=f"|value| <= {MAX_ABS_VALUE:g} (metres, radians)",
                             found=_found(shown))
        return value

    def angle(self, key: str, default: float) -> float:
        """:meth:`positive`, at most pi: a standard deviation of an angle beyond it means nothing."""
        value = self.positive(key, default)
        if value > np.pi:
            raise SetupError(f"{self.label(key)} is larger than pi", path=self.path, line=self.line(key),
                             expected="a standard deviation in radians, 0 < value <= pi", found=_found(value))
        return value

    def positive(self, key: str, default: float) -> float:
        if key not in self.mapping:
            return default
        value = self.mapping[key]
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not value > 0:
            raise SetupError(f"{self.label(key)} should be a positive number", path=self.path,
                             line=self.line(key), expected="a number > 0", found=_found(value))
        value = self._finite(key, value, value)
        if value < MIN_POSITIVE:
            raise SetupError(f"{self.label(key)} is too small to be a tolerance", path=self.path,
                             line=self.line(key), expected=f"a number >= {MIN_POSITIVE:g}", found=_found(value))
        return value

    def non_negative(self, key: str, default: float) -> float:
        """A finite number >= 0 (0 allowed: a step of zero means exact values)."""
        if key not in self.mapping:
            return default
        value = self.mapping[key]
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not value >= 0:
            raise SetupError(f"{self.label(key)} should be a number >= 0", path=self.path,
                             line=self.line(key), expected="a number >= 0", found=_found(value))
        return self._finite(key, value, value)

    def section(self, key: str) -> "_Section":
        return _Section(self.mapping[key], self.label(key), self.path, self.line(key))


def _pose_section(section: _Section, translation_key: str) -> np.ndarray:
    """A pose ``{<translation_key>, quaternion_xyzw | rpy}`` (4, 4)."""
    section.check_keys({translation_key, "quaternion_xyzw", "rpy"}, {translation_key})
    translation = section.vector(translation_key, 3)
    if ("quaternion_xyzw" in section.mapping) == ("rpy" in section.mapping):
        raise SetupError(f"{section.name} needs exactly one orientation", path=section.path,
                         line=section.header_line, expected="quaternion_xyzw: [x, y, z, w] or rpy: [r, p, y]",
                         found="both" if "rpy" in section.mapping else "neither")
    if "rpy" in section.mapping:
        return se3.make_pose(se3.rpy_to_matrix(section.vector("rpy", 3)), translation)
    quaternion = section.vector("quaternion_xyzw", 4)
    norm = float(np.linalg.norm(quaternion))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise SetupError(f"{section.label('quaternion_xyzw')}: expected a unit quaternion, got |q| = {norm:.6g}",
                         path=section.path, line=section.line("quaternion_xyzw"),
                         expected=f"[x, y, z, w] of norm 1 (within {QUATERNION_TOLERANCE})", found=f"norm {norm:.6g}")
    return se3.pose_from_translation_quaternion(translation, quaternion / norm)


def _needs_robot_model(top: _Section, key: str) -> None:
    if "robot_model" not in top.mapping:
        raise SetupError(f"{key} needs a robot_model (the poses are reached by the URDF's joints)",
                         path=top.path, line=top.line(key),
                         expected="a robot_model section naming the URDF and its end-effector frame",
                         found="no robot_model")


def _start_configuration(section: _Section) -> np.ndarray | None:
    """``start_configuration`` of a plan section (its length is checked against the model later), or None."""
    if "start_configuration" not in section.mapping:
        return None
    value = section.mapping["start_configuration"]
    if not isinstance(value, list) or not value:
        raise SetupError(f"{section.label('start_configuration')} has the wrong shape", path=section.path,
                         line=section.line("start_configuration"),
                         expected="a list of joint values (rad, m), the model's joint order", found=_found(value))
    return section.vector("start_configuration", len(value))


def _plan_poses(top: _Section) -> PlanPoses:
    """The ``plan_poses`` section (``camtip plan --poses``); it needs a ``robot_model``."""
    section = top.section("plan_poses")
    _needs_robot_model(top, "plan_poses")
    section.check_keys({"part_in_base", "approach_in_part", "max_tilt_deg", "start_configuration"},
                       {"part_in_base"})
    bMo = _pose_section(section.section("part_in_base"), "translation_m")
    approach = np.array(DEFAULT_APPROACH_IN_PART)
    if "approach_in_part" in section.mapping:
        approach = section.vector("approach_in_part", 3)
        if np.linalg.norm(approach) < 1e-9:
            raise SetupError("plan_poses.approach_in_part has no direction", path=top.path,
                             line=section.line("approach_in_part"), expected="a non-zero vector, e.g. [0, 0, -1]",
                             found=_found(approach.tolist()))
    tilt = section.positive("max_tilt_deg", DEFAULT_MAX_TILT_DEG)
    if tilt >= 90.0:
        raise SetupError("plan_poses.max_tilt_deg is 90 or more", path=top.path, line=section.line("max_tilt_deg"),
                         expected="0 < max_tilt_deg < 90 (degrees)", found=_found(tilt))
    return PlanPoses(bMo, approach / np.linalg.norm(approach), float(np.deg2rad(tilt)),
                     _start_configuration(section), top.line("plan_poses"))


DISTANCES_IN_RANGE = 3
"""``board_views.distance_range_m: [near, far]`` gives candidates at this many distances, evenly spaced."""


def _distances(section: _Section) -> np.ndarray | None:
    """The candidate distances (D,) from ``distance_range_m`` or ``distances_m``, or None (the default)."""
    given = [key for key in ("distance_range_m", "distances_m") if key in section.mapping]
    if len(given) == 2:
        raise SetupError("board_views gives both distance_range_m and distances_m", path=section.path,
                         line=section.line("distances_m"), expected="one of them", found="both")
    if not given:
        return None
    key = given[0]
    value = section.mapping[key]
    size = 2 if key == "distance_range_m" else (len(value) if isinstance(value, list) and value else 1)
    distances = section.vector(key, size, positive=True)
    if key == "distance_range_m":
        if not 0 < distances[0] <= distances[1]:
            raise SetupError("board_views.distance_range_m is not [near, far]", path=section.path,
                             line=section.line(key), expected="0 < near <= far (m)", found=_found(distances.tolist()))
        distances = np.unique(np.linspace(distances[0], distances[1], DISTANCES_IN_RANGE))
    if np.any(distances <= 0):
        raise SetupError(f"{section.label(key)} has a distance <= 0", path=section.path, line=section.line(key),
                         expected="distances > 0 (m)", found=_found(distances.tolist()))
    return np.unique(distances)


def _board_views(top: _Section) -> BoardViews:
    """The ``board_views`` section (``camtip plan --board-views``); it needs a ``robot_model``."""
    section = top.section("board_views")
    _needs_robot_model(top, "board_views")
    section.check_keys({"board_in_base", "camera_intrinsics", "optical_frame", "start_configuration",
                        "image_margin_px", "distance_range_m", "distances_m", "max_tilt_deg", "max_roll_deg",
                        "corner_noise_px"}, {"board_in_base"})
    intrinsics = section.mapping.get("camera_intrinsics")
    if intrinsics is not None and (not isinstance(intrinsics, str) or not intrinsics.strip()):
        raise SetupError("board_views.camera_intrinsics is not a file name", path=top.path,
                         line=section.line("camera_intrinsics"),
                         expected="a path (relative to the setup file) to camera.xml, camera_info.yaml or an "
                                  "OpenCV YAML", found=_found(intrinsics))
    values: dict[str, Any] = dict(
        bMo=_pose_section(section.section("board_in_base"), "translation_m"),
        camera_intrinsics=None if intrinsics is None else str(Path(top.path).parent / intrinsics),
        start_configuration=_start_configuration(section), line=top.line("board_views"))
    if "optical_frame" in section.mapping:
        values["optical_frame"] = str(section.mapping["optical_frame"])
    for key, name in (("image_margin_px", "image_margin_px"), ("corner_noise_px", "corner_noise_px")):
        if key in section.mapping:
            values[name] = section.positive(key, None)
    for key, name, limit in (("max_tilt_deg", "max_tilt_rad", 80.0), ("max_roll_deg", "max_roll_rad", 180.0)):
        if key in section.mapping:
            degrees = section.non_negative(key, None)
            if degrees > limit:
                raise SetupError(f"board_views.{key} is above {limit:g}", path=top.path, line=section.line(key),
                                 expected=f"0 <= {key} <= {limit:g} (degrees)", found=_found(degrees))
            values[name] = float(np.deg2rad(degrees))
    distances = _distances(section)
    if distances is not None:
        values["distances_m"] = distances
    return BoardViews(**values)


def _board_views_from_cell(views: BoardViews, cell: Cell, top: _Section) -> None:
    """``board_views.camera_intrinsics`` and ``optical_frame`` default to the ``cell`` section's."""
    if views.camera_intrinsics is None:
        if cell.intrinsics is None:
            raise SetupError("board_views has no camera_intrinsics", path=top.path, line=top.line("board_views"),
                             expected="board_views.camera_intrinsics or cell.camera_intrinsics (a camera.xml, "
                                      "camera_info.yaml or OpenCV YAML)", found="neither")
        views.camera_intrinsics = cell.intrinsics.source
    if views.optical_frame is None:
        views.optical_frame = cell.optical_frame


def _wrong(section: _Section, key: str, expected: str, value: Any = None) -> SetupError:
    """The error of a ``cell`` key of the wrong form."""
    return SetupError(f"{section.label(key)} has the wrong form", path=section.path, line=section.line(key),
                      expected=expected, found=_found(section.mapping[key] if value is None else value))


def _points(section: _Section, key: str) -> np.ndarray:
    """A list of points ``[[x, y, z], ...]`` (M, 3), m."""
    value = section.mapping[key]
    if (not isinstance(value, list) or not value or not all(isinstance(p, list) and len(p) == 3 for p in value)
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for p in value for v in p)):
        raise _wrong(section, key, "a list of points [[x, y, z], ...] (m)")
    return np.array([[section._finite(key, v, value) for v in p] for p in value], dtype=float)


def _range(section: _Section, key: str, positive: bool = False) -> tuple[float, float]:
    """``[lower, upper]`` with lower < upper (and ``positive``: 0 <= lower)."""
    lower, upper = section.vector(key, 2, positive=positive)
    if not lower < upper:
        raise _wrong(section, key, "[lower, upper] with lower < upper")
    return float(lower), float(upper)


def _joint_limits(section: _Section) -> dict[str, tuple[float, float]]:
    limits = section.section("joint_limits")
    return {str(name): _range(limits, name) for name in limits.mapping}


def _obstacle(section: _Section, index: int, value: Any) -> Obstacle:
    item = _Section(value, f"{section.label('obstacles')}[{index}]", section.path, section.line("obstacles"))
    item.check_keys({"name", "centre_m", "size_m", "quaternion_xyzw", "rpy"}, {"centre_m", "size_m"})
    size = item.vector("size_m", 3)
    if np.any(size <= 0):
        raise _wrong(item, "size_m", "three edge lengths > 0 (m)")
    pose = {k: v for k, v in item.mapping.items() if k in ("centre_m", "quaternion_xyzw", "rpy")}
    if "quaternion_xyzw" not in pose and "rpy" not in pose:
        pose["rpy"] = [0.0, 0.0, 0.0]
    pose = _LineDict(pose)
    pose.lines, pose.line = item.mapping.lines, item.mapping.line
    bMx = _pose_section(_Section(pose, item.name, item.path, item.header_line), "centre_m")
    return Obstacle(str(item.mapping.get("name", f"obstacle {index + 1}")), bMx, size)


def _cell(top: _Section) -> Cell:
    """The ``cell`` section (the checks of a plan's stops and motion)."""
    section = top.section("cell")
    section.check_keys({"camera_intrinsics", "optical_frame", "part_points", "image_margin_px", "depth_range_m",
                        "joint_limits", "obstacles", "package_dirs", "max_joint_step_rad", "standoff_m",
                        "min_clearance_m", "part_radius_m", "joint_speed_rad_s", "tool_speed_m_s"})
    get = section.mapping.get
    base = Path(top.path).parent
    cell = Cell(line=top.line("cell"))
    if "camera_intrinsics" in section.mapping:
        from .camera_model import read_intrinsics  # here: only a cell with a camera reads it

        if not isinstance(get("camera_intrinsics"), str):
            raise _wrong(section, "camera_intrinsics", "a file name (ViSP XML, ROS camera_info YAML, OpenCV)")
        cell.intrinsics = read_intrinsics(base / get("camera_intrinsics"))
        if not cell.intrinsics.width or not cell.intrinsics.height:
            raise _wrong(section, "camera_intrinsics", "intrinsics with the image size (width, height)",
                         cell.intrinsics.describe())
    if "optical_frame" in section.mapping:
        if not isinstance(get("optical_frame"), str):
            raise _wrong(section, "optical_frame", "a frame name of the URDF")
        cell.optical_frame = get("optical_frame")
    if "part_points" in section.mapping:
        cell.part_points = _points(section, "part_points")
    if "depth_range_m" in section.mapping:
        cell.depth_range_m = _range(section, "depth_range_m", positive=True)  # a depth is in front of the camera
    if "joint_limits" in section.mapping:
        cell.joint_limits = _joint_limits(section)
    if "obstacles" in section.mapping:
        if not isinstance(get("obstacles"), list):
            raise _wrong(section, "obstacles", "a list of boxes {name, centre_m, size_m, rpy | quaternion_xyzw}")
        cell.obstacles = [_obstacle(section, i, v) for i, v in enumerate(get("obstacles"))]
    if "package_dirs" in section.mapping:
        dirs = get("package_dirs")
        if not isinstance(dirs, list) or not all(isinstance(d, str) for d in dirs):
            raise _wrong(section, "package_dirs", "a list of folder names")
        cell.package_dirs = [str(base / d) for d in dirs]
    cell.image_margin_px = section.non_negative("image_margin_px", 0.0)
    check_image_margin(cell.image_margin_px, cell.intrinsics, "cell.image_margin_px", top.path,
                       section.line("image_margin_px"))
    cell.max_joint_step_rad = section.positive("max_joint_step_rad", DEFAULT_MAX_JOINT_STEP_RAD)
    cell.standoff_m = section.non_negative("standoff_m", DEFAULT_STANDOFF_M)
    cell.min_clearance_m = section.non_negative("min_clearance_m", DEFAULT_MIN_CLEARANCE_M)
    cell.part_radius_m = section.positive("part_radius_m", cell.part_radius_m)
    cell.joint_speed_rad_s = section.positive("joint_speed_rad_s", cell.joint_speed_rad_s)
    cell.tool_speed_m_s = section.positive("tool_speed_m_s", cell.tool_speed_m_s)
    return cell


def _robot_model(top: _Section, optional: tuple[str, ...] = ()) -> _LineDict:
    """The ``robot_model`` mapping (its keys checked by :func:`camtip.io.robot_model_spec.parse_spec`), refused
    here when it lacks a required key (but those ``optional``): the nominal values would otherwise be
    left unset (NaN)."""
    from .robot_model_spec import REQUIRED_KEYS as ROBOT_MODEL_REQUIRED_KEYS  # only a setup with a robot model

    section = top.section("robot_model")
    missing = [key for key in ROBOT_MODEL_REQUIRED_KEYS if key not in section.mapping and key not in optional]
    if missing:
        found = f"keys {_found(list(section.mapping))}" if section.mapping else "an empty mapping"
        raise SetupError(f"robot_model lacks {', '.join(missing)}", path=top.path, line=section.header_line,
                         expected="robot_model with " + ", ".join(ROBOT_MODEL_REQUIRED_KEYS)
                                  + " (the URDF, and its link and joint names)", found=found)
    return section.mapping


def load_yaml(path: str | Path) -> _LineDict:
    """Parse a YAML file into mappings that remember their lines (:mod:`camtip.io.safe_yaml`); SetupError on bad
    syntax, a duplicate key or an alias bomb."""
    document = safe_yaml.load(path, SetupError)
    if document is None:
        raise SetupError("the setup file is empty", path=str(path), expected="a YAML mapping",
                         found="nothing")
    return document


def read_setup(path: str | Path, *, purpose: str = "solve") -> Setup:
    """Read and validate a setup YAML file.

    Parameters
    ----------
    path : path
    purpose : str
        ``"solve"``: ``hole_in_part``, ``tooltip_nominal`` and ``camera_nominal`` are required
        (unless a robot model gives them); ``"handeye"``: every key is optional (the noise
        model and the camera prior are what hand-eye uses).

    Returns
    -------
    Setup
        ``hole_in_part`` (part frame), ``tooltip_nominal`` (end-effector frame), ``eMc_nominal``
        (camera pose in the end-effector frame), the prior, the noise model; metres, radians.

    Raises
    ------
    SetupError
        Naming the file, the line, the key, what was expected and what was found.
    """
    path = str(path)
    top = _Section(load_yaml(path), "", path, None)
    has_model = "robot_model" in top.mapping
    # With a robot model, the nominal values and the hole may come from the model (camtip.robot).
    required = set() if has_model or purpose == "handeye" else {"hole_in_part", "tooltip_nominal", "camera_nominal"}
    top.check_keys(TOP_LEVEL_KEYS, required)
    setup = Setup(
        hole_in_part=top.vector("hole_in_part", 3) if "hole_in_part" in top.mapping else np.full(3, np.nan),
        tooltip_nominal=top.vector("tooltip_nominal", 3) if "tooltip_nominal" in top.mapping else np.full(3, np.nan),
        eMc_nominal=_pose_section(top.section("camera_nominal"), "translation") if "camera_nominal" in top.mapping
        else np.full((4, 4), np.nan),
        offset_resolution_m=top.non_negative("offset_resolution_m", DEFAULT_OFFSET_RESOLUTION_M),
        path=path,
        # hand-eye: an eye-to-hand camera joint may be found in the model (camtip.robot.model.resolve_setup)
        robot_model=_robot_model(top, ("camera_joint",) if purpose == "handeye" else ()) if has_model else None,
    )
    if "prior_std" in top.mapping:
        prior = top.section("prior_std")
        prior.check_keys({"translation_m", "rotation_rad"})
        setup.prior_std_translation_m = prior.positive("translation_m", DEFAULT_PRIOR_TRANSLATION_M)
        setup.prior_std_rotation_rad = prior.angle("rotation_rad", DEFAULT_PRIOR_ROTATION_RAD)
    if "localization_noise" in top.mapping:
        noise = top.section("localization_noise")
        noise.check_keys({"translation_m", "rotation_rad"}, {"translation_m", "rotation_rad"})
        rotation = noise.vector("rotation_rad", 1, positive=True, scalar_ok=True)[0]
        if rotation > np.pi:
            raise SetupError("localization_noise.rotation_rad is larger than pi", path=path,
                             line=noise.line("rotation_rad"), expected="a standard deviation in radians, <= pi",
                             found=_found(float(rotation)))
        translation = noise.vector("translation_m", 3, positive=True, scalar_ok=True)
        if setup.offset_resolution_m == 0 and np.any(translation == 0):
            raise SetupError("localization_noise.translation_m is 0 on an axis while offset_resolution_m is 0",
                             path=path, line=noise.line("translation_m"),
                             expected="a standard deviation > 0 on every axis when the offsets are exact "
                                      "(else a measured hole would be claimed exact along that axis)",
                             found=_found(translation.tolist()))
        setup.localization_noise = LocalizationNoise(translation, float(rotation))
    if "robot_pose_noise" in top.mapping:
        robot = top.section("robot_pose_noise")
        robot.check_keys({"translation_m", "rotation_rad"})
        setup.robot_pose_noise = RobotPoseNoise(robot.positive("translation_m", DEFAULT_ROBOT_TRANSLATION_M),
                                                robot.positive("rotation_rad", DEFAULT_ROBOT_ROTATION_RAD))
        setup.robot_pose_noise_given = True
    if "robot_repeatability" in top.mapping:
        repeatability = top.section("robot_repeatability")
        repeatability.check_keys({"translation_m", "rotation_rad"})
        rotation = repeatability.positive("rotation_rad", DEFAULT_REPEATABILITY_ROTATION_RAD)
        if rotation > np.pi:
            raise SetupError("robot_repeatability.rotation_rad is larger than pi", path=path,
                             line=repeatability.line("rotation_rad"), expected="a standard deviation in radians, <= pi",
                             found=_found(float(rotation)))
        setup.robot_repeatability = RobotPoseNoise(
            repeatability.positive("translation_m", DEFAULT_REPEATABILITY_TRANSLATION_M), rotation)
    if "plan_poses" in top.mapping:
        setup.plan_poses = _plan_poses(top)
    if "board_views" in top.mapping:
        setup.board_views = _board_views(top)
    if "cell" in top.mapping:
        setup.cell = _cell(top)
    if setup.board_views is not None:
        _board_views_from_cell(setup.board_views, setup.cell, top)
    for key in ("hole_in_part_std_m", "tooltip_nominal_std_m"):
        if key in top.mapping:
            setattr(setup, key, top.positive(key, None))
    return setup


def setup_to_dict(setup: Setup) -> dict:
    """The YAML mapping of a setup (quaternion form), the inverse of :func:`read_setup`."""
    document = {
        "hole_in_part": setup.hole_in_part.tolist(),
        "tooltip_nominal": setup.tooltip_nominal.tolist(),
        "camera_nominal": {
            "translation": setup.eMc_nominal[:3, 3].tolist(),
            "quaternion_xyzw": se3.matrix_to_quaternion(setup.eMc_nominal[:3, :3]).tolist(),
        },
        "prior_std": {"translation_m": setup.prior_std_translation_m,
                      "rotation_rad": setup.prior_std_rotation_rad},
        "offset_resolution_m": setup.offset_resolution_m,
    }
    if setup.localization_noise is not None:
        document["localization_noise"] = {
            "translation_m": np.asarray(setup.localization_noise.translation_m).tolist(),
            "rotation_rad": float(setup.localization_noise.rotation_rad)}
    for key in ("hole_in_part_std_m", "tooltip_nominal_std_m"):
        if getattr(setup, key) is not None:
            document[key] = float(getattr(setup, key))
    document["robot_pose_noise"] = {"translation_m": float(setup.robot_pose_noise.translation_m),
                                    "rotation_rad": float(setup.robot_pose_noise.rotation_rad)}
    document["robot_repeatability"] = {"translation_m": float(setup.robot_repeatability.translation_m),
                                       "rotation_rad": float(setup.robot_repeatability.rotation_rad)}
    return document


def write_setup(path: str | Path, setup: Setup, *, header: str = "", keys: tuple[str, ...] | None = None) -> None:
    """Write a setup YAML atomically; :func:`read_setup` reads it back to the same values.

    ``keys``: write only these top-level keys (e.g. the hand-eye ones: ``camera_nominal``,
    ``prior_std``, ``robot_pose_noise``); all by default.
    """
    document = setup_to_dict(setup)
    if keys is not None:
        document = {key: value for key, value in document.items() if key in keys}
    comment = "".join(f"# {row}\n" for row in comment_rows(header))
    atomic_write_text(path, comment + yaml.safe_dump(document, sort_keys=False))


def referenced_files(path: str | Path | None) -> list[Path]:
    """The files a setup names (robot model URDF/SRDF, intrinsics), relative to its folder; the setup itself first.

    For the check of a command's outputs against its inputs (:func:`camtip.io.files.check_outputs`),
    before any work: a setup that cannot be read gives only itself (its reader names the error later).
    """
    if path is None:
        return []
    files = [Path(path)]
    try:
        document = load_yaml(path)
    except SetupError:
        return files
    if not isinstance(document, dict):
        return files
    named = [(section, key) for section in ("robot_model",) for key in ("urdf", "srdf", "part_urdf")]
    named += [(section, "camera_intrinsics") for section in ("board_views", "cell")]
    for section, key in named:
        value = document.get(section)
        value = value.get(key) if isinstance(value, dict) else None
        if isinstance(value, str) and value.strip():
            files.append(Path(path).parent / value.strip())
    return files


def check_image_margin(margin_px: float, intrinsics, label: str, path: str | Path | None, line: int | None) -> None:
    """Refuse an image margin (pixels) that leaves no image of ``intrinsics`` (None: not known yet, not checked).

    Raises
    ------
    SetupError
        Naming the setup file, the line and the largest margin the image allows.
    """
    sizes = [size for size in (getattr(intrinsics, "width", None), getattr(intrinsics, "height", None)) if size]
    if len(sizes) == 2 and 2 * margin_px >= min(sizes):
        raise SetupError(f"{label} leaves no image", path=None if path is None else str(path), line=line,
                         expected=f"a margin below half the image's smaller side ({min(sizes) / 2:g} px of "
                                  f"{sizes[0]}x{sizes[1]})", found=f"{margin_px:g} px")
