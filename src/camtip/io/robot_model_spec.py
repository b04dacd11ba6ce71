"""The ``robot_model`` section of a setup file: which files, frames and joints.

::

    robot_model:
      urdf: cell.urdf                        # required; relative to the setup file
      end_effector_frame: ur10e_d435_mount_link   # required: the frame e of eMc and of the offsets
      camera_frame: ref_camera_link          # required: the frame c in which cMo is expressed
      camera_joint: ref_camera_joint         # required: fixed joint whose origin takes the camera correction
      tooltip_frame: ur10e_tooltip_link      # optional: the nominal tooltip e_t (else tooltip_nominal)
      tooltip_joint: ur10e_tooltip_joint     # optional (needs tooltip_frame): takes the tooltip correction
      srdf: part.srdf                        # optional: HPP-style SRDF with the hole as a <handle>
      handle: part/hole                      # the handle's name (needed when the SRDF has several)
      part_urdf: part.urdf                   # optional: the part's URDF, for the pose of the handle's link
      part_frame: part/base_link             # optional: the part frame o of cMo (default: part_urdf's root)
      base_frame: base_link                  # optional, eye-to-hand: the frame b of the robot poses (default: the root)

With ``--eye-to-hand`` the camera is fixed in the cell: ``camera_joint`` may be omitted (it is found
above ``camera_frame``: the fixed joint whose parent is the base or world link).

Frames are URDF link names. Validation only; nothing here reads the URDF.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import RobotModelError

REQUIRED_KEYS = ("urdf", "end_effector_frame", "camera_frame", "camera_joint")
OPTIONAL_KEYS = ("tooltip_frame", "tooltip_joint", "srdf", "handle", "part_urdf", "part_frame", "base_frame")
PATH_KEYS = ("urdf", "srdf", "part_urdf")


@dataclass
class RobotModelSpec:
    """The validated ``robot_model`` section.

    Attributes
    ----------
    urdf : Path
        The robot URDF, resolved against the setup file's folder.
    end_effector_frame, camera_frame, camera_joint : str
        Link, link and fixed-joint names in ``urdf`` (``camera_joint`` None until found, eye-to-hand).
    base_frame : str or None
        Eye-to-hand: the link of the robot poses' base (None: the URDF root).
    tooltip_frame, tooltip_joint : str or None
    srdf, part_urdf : Path or None
    handle, part_frame : str or None
    setup_path : str or None
        The setup file (for error messages).
    lines : dict of str to int
        1-based line of each key in the setup file; ``line`` is the section's own line.
    """

    urdf: Path
    end_effector_frame: str
    camera_frame: str
    camera_joint: str | None = None
    tooltip_frame: str | None = None
    tooltip_joint: str | None = None
    srdf: Path | None = None
    handle: str | None = None
    part_urdf: Path | None = None
    part_frame: str | None = None
    base_frame: str | None = None
    setup_path: str | None = None
    lines: dict[str, int] = field(default_factory=dict)
    line: int | None = None

    def line_of(self, key: str) -> int | None:
        """Line of ``key`` in the setup file, or of the section when unknown."""
        return self.lines.get(key, self.line)

    def error(self, key: str, message: str, **details) -> RobotModelError:
        """A RobotModelError pointing at ``robot_model.<key>`` in the setup file."""
        return RobotModelError(f"robot_model.{key}: {message}", path=self.setup_path, line=self.line_of(key),
                               **details)


def parse_spec(mapping: dict, setup_path: str | Path | None, required: tuple[str, ...] = REQUIRED_KEYS) -> RobotModelSpec:
    """Validate the ``robot_model`` mapping of a setup file.

    Parameters
    ----------
    mapping : dict
        As read by :func:`camtip.io.setup_yaml.read_setup`; when it has ``lines`` (key ->
        1-based line) and ``line`` attributes, errors name those lines.
    setup_path : str or Path or None
        Relative paths are resolved against its folder (else the working directory).
    required : tuple of str
        The keys that must be there (eye-to-hand: without ``camera_joint``).

    Raises
    ------
    RobotModelError
        Unknown or missing key, a value that is not a non-empty string, a tooltip joint
        without a tooltip frame, a handle or part without an SRDF.
    """
    import difflib

    lines = dict(getattr(mapping, "lines", {}))
    line = getattr(mapping, "line", None)
    where = dict(path=None if setup_path is None else str(setup_path))
    if not isinstance(mapping, dict):
        raise RobotModelError("robot_model should be a mapping", line=line, expected="urdf: ..., camera_frame: ...",
                              found=type(mapping).__name__, **where)
    allowed = REQUIRED_KEYS + OPTIONAL_KEYS
    for key in mapping:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise RobotModelError(f"unknown key robot_model.{key}{hint}", line=lines.get(str(key), line),
                                  expected="one of " + ", ".join(allowed), found=repr(key), **where)
    for key in required:
        if key not in mapping:
            raise RobotModelError(f"missing key robot_model.{key}", line=line, expected=f"{key}: ...",
                                  found="no such key", **where)
    for key, value in mapping.items():
        if not isinstance(value, str) or not value.strip():
            raise RobotModelError(f"robot_model.{key} should be a name or a path", line=lines.get(key, line),
                                  expected="a non-empty string", found=repr(value)[:60], **where)
    folder = Path(setup_path).parent if setup_path is not None else Path(".")
    values = {key: (folder / mapping[key] if key in PATH_KEYS else mapping[key].strip())
              for key in mapping}
    spec = RobotModelSpec(**values, setup_path=where["path"], lines=lines, line=line)
    if spec.tooltip_joint is not None and spec.tooltip_frame is None:
        raise spec.error("tooltip_joint", "needs robot_model.tooltip_frame too",
                         expected="tooltip_frame: <the link of the tooltip>")
    for key in ("handle", "part_urdf", "part_frame"):
        if getattr(spec, key) is not None and spec.srdf is None:
            raise spec.error(key, "needs robot_model.srdf (the hole is read from an SRDF handle)",
                             expected="srdf: <file with the <handle>>")
    return spec
