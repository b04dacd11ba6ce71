"""The robot model through pinocchio: forward kinematics at the neutral configuration,
the checks on the named frames and joints, and the nominal values of a setup.

Frames are URDF links. ``w`` is pinocchio's world (the URDF root); ``wMf`` is the
placement of link ``f`` at the neutral configuration (every joint at zero), metres.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

import numpy as np

from .. import se3
from .._extras import require
from ..errors import RobotModelError
from ..io.robot_model_spec import RobotModelSpec, parse_spec
from .urdf_text import UrdfDocument, read_urdf


def link_placements(document: UrdfDocument, data: bytes | None = None) -> dict[str, np.ndarray]:
    """``wMf`` (4x4) of every link at pinocchio's neutral configuration.

    Parameters
    ----------
    document : UrdfDocument
        For the error message's path.
    data : bytes, optional
        The URDF text to load (default: ``document.data``).

    Raises
    ------
    RobotModelError
        When pinocchio cannot build a model from the file.
    """
    pin = require("pinocchio", "robot")

    text = (document.data if data is None else data).decode("utf-8-sig")
    try:
        model = pin.buildModelFromXML(text)
    except (RuntimeError, ValueError) as exc:
        raise RobotModelError(f"pinocchio cannot build a model from it ({str(exc).strip()[:200]})",
                              path=str(document.path), expected="a URDF pinocchio reads") from exc
    frames = model.createData()
    pin.framesForwardKinematics(model, frames, pin.neutral(model))
    return {frame.name: frames.oMf[index].homogeneous.copy()
            for index, frame in enumerate(model.frames) if frame.type == pin.FrameType.BODY}


@dataclass
class RobotModel:
    """A robot model resolved for a calibration.

    Attributes
    ----------
    spec : RobotModelSpec
        The setup's ``robot_model`` section.
    document : UrdfDocument
        The URDF's bytes and tree.
    placements : dict of str to ndarray, shape (4, 4)
        ``wMf`` of every link at the neutral configuration (pinocchio).
    hole_in_part : ndarray, shape (3,), or None
        ``o_h`` from the SRDF handle (part frame, m), when the setup names one.
    """

    spec: RobotModelSpec
    document: UrdfDocument
    placements: dict[str, np.ndarray]
    hole_in_part: np.ndarray | None = None

    def pose(self, a: str, b: str) -> np.ndarray:
        """``aMb``: link ``b`` in link ``a`` (4x4, m)."""
        return se3.inverse(self.placements[a]) @ self.placements[b]

    @property
    def base_frame(self) -> str:
        """The link of the robot poses' base: the setup's ``base_frame``, else the URDF root."""
        return self.spec.base_frame or self.document.root

    @property
    def bMc_nominal(self) -> np.ndarray:
        """Eye-to-hand: the camera frame in the robot base from the model (4x4, m)."""
        return self.pose(self.base_frame, self.spec.camera_frame)

    @property
    def eMc_nominal(self) -> np.ndarray:
        """Camera frame in the end-effector frame from the model (4x4, m)."""
        return self.pose(self.spec.end_effector_frame, self.spec.camera_frame)

    @property
    def tooltip_nominal(self) -> np.ndarray | None:
        """Position of the tooltip frame in the end-effector frame (3,), m; None without one."""
        if self.spec.tooltip_frame is None:
            return None
        return self.pose(self.spec.end_effector_frame, self.spec.tooltip_frame)[:3, 3].copy()


def _missing(spec: RobotModelSpec, key: str, name: str, known: list[str], kind: str, document) -> RobotModelError:
    close = difflib.get_close_matches(name, known, n=3, cutoff=0.5)
    listing = close or sorted(known)[:12]
    label = "similar" if close else f"{kind}s in it"
    return spec.error(key, f"no {kind} {name!r} in {document.path.name}", expected=f"a {kind} name",
                      found=f"no such {kind} ({label}: {', '.join(listing)})")


def _check_names(spec: RobotModelSpec, document: UrdfDocument) -> None:
    links, joints = list(document.links), list(document.joints)
    for key in ("end_effector_frame", "camera_frame", "tooltip_frame", "base_frame"):
        name = getattr(spec, key)
        if name is not None and name not in document.links:
            if name in document.joints:
                raise spec.error(key, f"{name!r} is a joint of {document.path.name}; name a link",
                                 expected="a link name", found=f"joint {name!r} (its child: {document.joints[name].child!r})")
            raise _missing(spec, key, name, links, "link", document)
    for key in ("camera_joint", "tooltip_joint"):
        name = getattr(spec, key)
        if name is None:
            continue
        if name not in document.joints:
            raise _missing(spec, key, name, joints, "joint", document)
        joint = document.joints[name]
        if joint.type != "fixed":
            raise spec.error(key, f"joint {name!r} ({document.path.name}, line {joint.line}) is {joint.type!r}, "
                             "not fixed: its origin would not be a mounting", expected='type="fixed"',
                             found=f'type="{joint.type}"')


def _rigid_path(spec: RobotModelSpec, document: UrdfDocument, key: str,
                expected: str = "only fixed joints between the two frames") -> None:
    """The frame ``key`` and the end effector must be linked by fixed joints only."""
    a, b = spec.end_effector_frame, getattr(spec, key)
    moving = _moving_between(document, a, b)
    if moving:
        raise spec.error(key, f"{b!r} is not rigidly attached to the end effector {a!r}: joint(s) "
                         + ", ".join(f"{j.name!r} ({j.type})" for j in moving) + " move between them",
                         expected=expected)


def _check_below(spec: RobotModelSpec, document: UrdfDocument, frame_key: str, joint_key: str) -> None:
    frame, joint = getattr(spec, frame_key), getattr(spec, joint_key)
    if not document.is_below(frame, joint):
        chain = " <- ".join([frame] + [j.parent for j in document.joints_above(frame)][:6])
        raise spec.error(frame_key, f"{frame!r} is not below {joint_key} {joint!r} (whose child is "
                         f"{document.joints[joint].child!r}), so that joint cannot move it",
                         expected=f"a link in the subtree of {joint!r}", found=f"the chain {chain}")


def _refuse_moving(spec: RobotModelSpec, document: UrdfDocument, joint_key: str, frame_keys: tuple[str, ...]) -> None:
    joint = getattr(spec, joint_key)
    for key in frame_keys:
        frame = getattr(spec, key)
        if frame is not None and document.is_below(frame, joint):
            raise spec.error(joint_key, f"correcting {joint!r} would also move {key} {frame!r}, which hangs below it",
                             expected=f"a joint with the {joint_key.split('_')[0]} frame below it and not the {key}")


def _check_tree(spec: RobotModelSpec, document: UrdfDocument) -> None:
    """The joints to edit move what they should and nothing the calibration holds fixed."""
    _rigid_path(spec, document, "camera_frame")
    _check_below(spec, document, "camera_frame", "camera_joint")
    _refuse_moving(spec, document, "camera_joint", ("end_effector_frame", "tooltip_frame"))
    if spec.tooltip_frame is not None:
        _rigid_path(spec, document, "tooltip_frame")
    if spec.tooltip_joint is not None:  # (the camera joint itself is refused above: it would move the tooltip)
        _check_below(spec, document, "tooltip_frame", "tooltip_joint")
        _refuse_moving(spec, document, "tooltip_joint", ("end_effector_frame", "camera_frame"))


def _hole_from_srdf(spec: RobotModelSpec) -> np.ndarray:
    """``o_h``: the SRDF handle's position mapped into the part frame (m)."""
    from .srdf import read_handles

    handles = read_handles(spec.srdf)
    if spec.handle is not None:
        chosen = [h for h in handles if h.name == spec.handle]
        if not chosen:
            close = difflib.get_close_matches(spec.handle, [h.name for h in handles], n=3, cutoff=0.5)
            raise spec.error("handle", f"no handle {spec.handle!r} in {spec.srdf.name}", expected="a handle name",
                             found="handles: " + ", ".join(close or [h.name for h in handles][:12] or ["none"]))
    elif len(handles) != 1:
        raise spec.error("srdf", f"{spec.srdf.name} has {len(handles)} handles; say which is the hole",
                         expected="robot_model.handle: <name>", found=", ".join(h.name for h in handles) or "none")
    handle = chosen[0] if spec.handle is not None else handles[0]
    if spec.part_urdf is None:
        return handle.position.copy()
    document = read_urdf(spec.part_urdf)
    placements = link_placements(document)
    roots = [link for link in document.links if document.parent_joint(link) is None]
    frame = spec.part_frame or (roots[0] if roots else None)
    for key, name in (("part_frame", frame), ("handle", handle.link)):
        if name not in placements:
            raise _missing(spec, key, name, list(document.links), "link", document)
    oMl = se3.inverse(placements[frame]) @ placements[handle.link]
    return se3.transform_points(oMl, handle.position)


def _camera_joint(spec: RobotModelSpec, document: UrdfDocument, parents: tuple[str, ...], what: str) -> str:
    """The fixed joint above the camera frame whose parent is one of ``parents`` (a link name; ``what`` names them).

    Given as ``camera_joint``, it is checked; omitted, it is the first joint above ``camera_frame`` whose
    parent is one of ``parents`` (the caller has checked that only fixed joints lie on that path), and
    ``spec.camera_joint`` is set to it. Eye-to-hand: the base or world link; eye-in-hand ``camtip
    handeye``: the end effector. Raises RobotModelError otherwise.
    """
    chain = document.joints_above(spec.camera_frame)
    if spec.camera_joint is None:
        found = next((j for j in chain if j.parent in parents), None)
        if found is None:
            raise spec.error("camera_frame", f"no joint above {spec.camera_frame!r} has {what} as its parent",
                             expected="robot_model.camera_joint: <the fixed joint that holds the camera>",
                             found=" <- ".join([spec.camera_frame] + [j.parent for j in chain]))
        spec.camera_joint = found.name
        return found.name
    joint = document.joints[spec.camera_joint]
    if joint.parent not in parents:
        raise spec.error("camera_joint", f"the parent of {joint.name!r} is {joint.parent!r}, not {what}: its origin "
                         "is not the camera's pose there", expected=f"a fixed joint whose parent is {what}",
                         found=f"parent {joint.parent!r} ({document.path.name}, line {joint.line})")
    return joint.name


def _fixed_camera_joint(spec: RobotModelSpec, document: UrdfDocument) -> str:
    """Eye-to-hand: the fixed joint above the camera frame whose parent is the base (or world) link.

    Only fixed joints may lie between the base and the camera frame; then :func:`_camera_joint`.
    """
    base, root = spec.base_frame or document.root, document.root
    moving = _moving_between(document, base, spec.camera_frame)
    if moving:
        chain = document.joints_above(spec.camera_frame)
        raise spec.error("camera_frame", f"{spec.camera_frame!r} moves with the robot: joint(s) "
                         + ", ".join(f"{j.name!r} ({j.type})" for j in moving) + f" lie between it and the base {base!r}",
                         expected="a camera fixed in the cell (only fixed joints from the base to the camera frame); "
                                  "a camera on the end effector is calibrated without --eye-to-hand",
                         found=" <- ".join([spec.camera_frame] + [j.parent for j in chain][:6]))
    return _camera_joint(spec, document, (base, root), f"the base {base!r} or the world {root!r}")


def _moving_between(document: UrdfDocument, a: str, b: str) -> list:
    """The joints that are not fixed on the tree path between links ``a`` and ``b``."""
    above_a = {j.name for j in document.joints_above(a)}
    above_b = {j.name for j in document.joints_above(b)}
    return [document.joints[n] for n in sorted(above_a ^ above_b) if document.joints[n].type != "fixed"]


def _check_fixed_camera(spec: RobotModelSpec, document: UrdfDocument) -> None:
    """Eye-to-hand: the camera joint holds the camera from the base and moves neither the robot nor its base."""
    _fixed_camera_joint(spec, document)
    _check_below(spec, document, "camera_frame", "camera_joint")
    _refuse_moving(spec, document, "camera_joint", ("end_effector_frame", "base_frame"))


def _check_hand_camera(spec: RobotModelSpec, document: UrdfDocument) -> None:
    """Eye-in-hand ``camtip handeye``: the camera joint hangs from the end effector and moves neither it nor the
    tooltip; only fixed joints between the end effector and the camera frame."""
    _rigid_path(spec, document, "camera_frame", expected="a camera on the end effector (only fixed joints between "
                "the two frames); a camera fixed in the cell is calibrated with --eye-to-hand")
    _camera_joint(spec, document, (spec.end_effector_frame,), f"the end effector {spec.end_effector_frame!r}")
    _check_below(spec, document, "camera_frame", "camera_joint")
    _refuse_moving(spec, document, "camera_joint", ("end_effector_frame", "tooltip_frame"))


def load_robot_model(spec: RobotModelSpec, configuration: str = "eye_in_hand", purpose: str = "solve") -> RobotModel:
    """Read and check the URDF (and SRDF) that a setup names.

    With ``configuration="eye_to_hand"`` the camera is fixed in the cell: its joint (found above
    ``camera_frame`` when the setup names none) must hang from the base or world link, with
    only fixed joints from the base to the camera. With ``purpose="handeye"`` (eye-in-hand) only the
    camera is checked: its joint (found above ``camera_frame`` when the setup names none) must hang
    from the end effector; no tooltip or SRDF is read.

    Raises
    ------
    RobotModelError
        A xacro file, malformed XML, a missing link or joint (with similar names), a joint to
        edit that is not fixed, a camera (tooltip) frame not below its joint, a joint whose
        correction would move the end effector or the other calibrated frame, a frame not
        rigidly attached to the end effector (eye-to-hand: a camera joint whose parent is not
        the base or world link, a camera that moves with the robot), a missing SRDF handle.
    """
    document = read_urdf(spec.urdf)
    _check_names(spec, document)
    if configuration == "eye_to_hand" or purpose == "handeye":
        (_check_fixed_camera if configuration == "eye_to_hand" else _check_hand_camera)(spec, document)
        return RobotModel(spec, document, link_placements(document))
    _check_tree(spec, document)
    model = RobotModel(spec, document, link_placements(document))
    if spec.srdf is not None:
        model.hole_in_part = _hole_from_srdf(spec)
    return model


def _explicit_wins(what: str, model_value: str, gap: str) -> str:
    return (f"{what} given in the setup is used; the robot model gives {model_value} "
            f"({gap} apart): remove it from the setup to take the model's value")


def _camera_nominal(setup, aMc: np.ndarray, where: str) -> None:
    """``setup.eMc_nominal`` from the model's ``aMc`` when the setup has none; else a warning that the setup's wins."""
    if np.all(np.isnan(setup.eMc_nominal)):
        setup.eMc_nominal = aMc
        return
    gap = se3.inverse(aMc) @ setup.eMc_nominal
    setup.warnings.append(_explicit_wins(
        "camera_nominal", f"{where} at " + " ".join(f"{1e3 * v:+.2f}" for v in aMc[:3, 3]) + " mm",
        f"{1e3 * np.linalg.norm(gap[:3, 3]):.2f} mm and {np.degrees(se3.rotation_angle(gap[:3, :3])):.3f} deg"))


def resolve_setup(setup, configuration: str = "eye_in_hand", purpose: str = "solve") -> RobotModel:
    """Fill a setup's missing nominal values from its ``robot_model`` and attach the model.

    ``setup.eMc_nominal``, ``setup.tooltip_nominal`` and ``setup.hole_in_part`` that are NaN
    (absent from the file) are taken from the model; explicit ones win, with a warning
    appended to ``setup.warnings``. Sets ``setup.robot``. With ``configuration="eye_to_hand"``
    the camera nominal is ``bMc``, the camera frame in the base link (:attr:`RobotModel.bMc_nominal`),
    and no tooltip or hole is read. With ``purpose="handeye"`` (eye-in-hand) likewise only the camera
    nominal ``eMc`` is taken (no tooltip or hole: hand-eye calibrates neither).

    Raises
    ------
    RobotModelError, SetupError
        As :func:`load_robot_model`; or a value that neither the setup nor the model gives.
    """
    if configuration == "eye_to_hand" or purpose == "handeye":
        return _resolve_camera_only(setup, configuration)
    from ..errors import SetupError

    spec = parse_spec(setup.robot_model, setup.path)
    model = load_robot_model(spec)
    _camera_nominal(setup, model.eMc_nominal, f"{spec.camera_frame} in {spec.end_effector_frame}")
    for key, value, source in (("tooltip_nominal", model.tooltip_nominal, spec.tooltip_frame),
                               ("hole_in_part", model.hole_in_part, "the SRDF handle")):
        current = getattr(setup, key)
        if value is None:
            if np.any(np.isnan(current)):
                raise SetupError(f"missing key {key!r}", path=setup.path, expected=f"{key}: [x, y, z] or the "
                                 + ("robot_model.tooltip_frame" if key == "tooltip_nominal" else "robot_model.srdf"),
                                 found="neither")
        elif np.any(np.isnan(current)):
            setattr(setup, key, value)
        else:
            setup.warnings.append(_explicit_wins(key, f"{source} at " + " ".join(f"{1e3 * v:+.2f}" for v in value)
                                                 + " mm", f"{1e3 * np.linalg.norm(current - value):.2f} mm"))
    setup.robot = model
    return model



def _resolve_camera_only(setup, configuration: str) -> RobotModel:
    """``camtip handeye``: ``camera_nominal`` from the model unless the setup gives it (``bMc`` eye-to-hand, ``eMc``
    eye-in-hand); ``camera_joint`` may be omitted (found in the model); ``setup.robot`` set."""
    from ..io.robot_model_spec import REQUIRED_KEYS

    spec = parse_spec(setup.robot_model, setup.path, required=tuple(k for k in REQUIRED_KEYS if k != "camera_joint"))
    model = load_robot_model(spec, configuration, purpose="handeye")
    if configuration == "eye_to_hand":
        _camera_nominal(setup, model.bMc_nominal, f"{spec.camera_frame} in {model.base_frame}")
    else:
        _camera_nominal(setup, model.eMc_nominal, f"{spec.camera_frame} in {spec.end_effector_frame}")
    if spec.tooltip_joint is not None:
        setup.warnings.append(f"robot_model.tooltip_joint {spec.tooltip_joint!r} is left as it is: hand-eye "
                              "calibrates no tooltip")
    setup.robot = model
    return model
