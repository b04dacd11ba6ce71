"""A URDF read as text: its tree with line numbers and byte spans, and a byte-preserving edit.

The tree (links, joints, parent/child, origins) is read with expat so that every element
keeps its line and the byte span of its ``<origin>`` start tag. :func:`edit_joint_origins`
rewrites only the ``xyz``/``rpy`` attribute values of the named joints' ``<origin>`` (or
inserts one where a joint has none); every other byte of the file stays as it was.
No pinocchio here.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import se3
from ..errors import RobotModelError


@dataclass
class Joint:
    """One ``<joint>`` of the robot (a direct child of ``<robot>``).

    Attributes
    ----------
    name, type, parent, child : str
    line : int
        1-based line of the ``<joint`` start tag.
    tag_end : int
        Byte offset just after the joint's start tag (where an ``<origin>`` is inserted).
    origin_span : tuple of int or None
        Byte span ``[start, end)`` of the ``<origin .../>`` start tag; ``None`` if absent.
    origin_line : int or None
    xyz, rpy : ndarray, shape (3,)
        The origin as written (zeros when absent): pose of the child in the parent link.
    """

    name: str
    type: str
    parent: str | None
    child: str | None
    line: int
    tag_end: int
    origin_span: tuple[int, int] | None = None
    origin_line: int | None = None
    xyz: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rpy: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def origin(self) -> np.ndarray:
        """``parentMchild`` (4x4) at the joint's zero value."""
        return se3.make_pose(se3.rpy_to_matrix(self.rpy), self.xyz)


@dataclass
class UrdfDocument:
    """The bytes of a URDF file and its kinematic tree.

    Attributes
    ----------
    path : Path
    data : bytes
        The file exactly as read.
    links : dict of str to int
        Link name -> 1-based line.
    joints : dict of str to Joint
    """

    path: Path
    data: bytes
    links: dict[str, int]
    joints: dict[str, Joint]

    @property
    def root(self) -> str:
        """The root link (the one without a parent joint; :func:`read_urdf` checks there is one)."""
        return next(link for link in self.links if self.parent_joint(link) is None)

    def parent_joint(self, link: str) -> Joint | None:
        """The joint whose child is ``link`` (``None`` for the root)."""
        for joint in self.joints.values():
            if joint.child == link:
                return joint
        return None

    def joints_above(self, link: str) -> list[Joint]:
        """The joints from ``link`` up to the root, nearest first."""
        chain, seen = [], set()
        joint = self.parent_joint(link)
        while joint is not None and joint.name not in seen:
            seen.add(joint.name)
            chain.append(joint)
            joint = self.parent_joint(joint.parent)
        return chain

    def is_below(self, link: str, joint_name: str) -> bool:
        """Whether ``link`` is the child of ``joint_name`` or further down its subtree."""
        return any(j.name == joint_name for j in self.joints_above(link))

    def children(self, link: str) -> list[str]:
        """Links attached directly below ``link``."""
        return [j.child for j in self.joints.values() if j.parent == link]


def _tag_end(data: bytes, start: int) -> int:
    """Offset just after the ``>`` closing the tag that starts at ``start`` (quotes respected)."""
    quote = None
    for index in range(start, len(data)):
        char = data[index:index + 1]
        if quote is not None:
            if char == quote:
                quote = None
        elif char in (b'"', b"'"):
            quote = char
        elif char == b">":
            return index + 1
    return len(data)


def _numbers(text: str, path: Path, line: int, what: str) -> np.ndarray:
    try:
        values = np.array([float(v) for v in text.split()])
    except ValueError as exc:
        raise RobotModelError(f"{what} is not three numbers", path=str(path), line=line,
                              expected="three numbers", found=repr(text)) from exc
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise RobotModelError(f"{what} is not three finite numbers", path=str(path), line=line,
                              expected="three numbers", found=repr(text))
    return values


def _refuse_xacro(path: Path, data: bytes) -> None:
    if path.name.endswith(".xacro") or b"xmlns:xacro" in data or b"<xacro:" in data:
        target = path.name[: -len(".xacro")] if path.name.endswith(".xacro") else path.stem + ".urdf"
        if not target.endswith(".urdf"):
            target += ".urdf"
        raise RobotModelError(
            "is a xacro file, not a URDF; expand it first: "
            f"run `xacro {path.name} > {target}` and name {target} in the setup", path=str(path),
            expected="a plain URDF", found="xacro macros")


def read_urdf(path: str | Path) -> UrdfDocument:
    """Read a URDF file's tree with line numbers and byte spans.

    Raises
    ------
    RobotModelError
        Missing or unreadable file, a xacro file (with the command that expands it),
        malformed XML (with its line), no ``<robot>`` root, a joint without name,
        parent or child, an origin that is not three numbers.
    """
    from xml.parsers import expat

    path = Path(path)
    if not path.is_file():
        raise RobotModelError("no such file" if not path.exists() else "is not a file", path=str(path),
                              expected="a URDF file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise RobotModelError(f"cannot be read ({exc.strerror})", path=str(path)) from exc
    _refuse_xacro(path, data)

    parser = expat.ParserCreate()
    stack: list[str] = []
    links: dict[str, int] = {}
    joints: dict[str, Joint] = {}
    current: list[Joint] = []

    def start(name: str, attrs: dict) -> None:
        line, offset = parser.CurrentLineNumber, parser.CurrentByteIndex
        depth = len(stack)
        stack.append(name)
        if depth == 0 and name != "robot":
            raise RobotModelError("is not a URDF", path=str(path), line=line, expected="a <robot> root element",
                                  found=f"<{name}>")
        if depth == 1 and name == "link":
            links[attrs.get("name", "")] = line
        elif depth == 1 and name == "joint":
            if not attrs.get("name"):
                raise RobotModelError("a joint has no name", path=str(path), line=line, expected='<joint name="..">')
            joint = Joint(attrs["name"], attrs.get("type", ""), None, None, line, _tag_end(data, offset))
            joints[joint.name] = joint
            current.append(joint)
        elif depth == 2 and stack[1] == "joint" and current:
            joint = current[-1]
            if name in ("parent", "child"):
                setattr(joint, name, attrs.get("link"))
            elif name == "origin":
                joint.origin_span = (offset, _tag_end(data, offset))
                joint.origin_line = line
                joint.xyz = _numbers(attrs.get("xyz", "0 0 0"), path, line, f"the origin xyz of joint {joint.name!r}")
                joint.rpy = _numbers(attrs.get("rpy", "0 0 0"), path, line, f"the origin rpy of joint {joint.name!r}")

    def end(name: str) -> None:
        stack.pop()
        if len(stack) == 1 and name == "joint":
            current.pop()

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        raise RobotModelError(f"malformed XML ({expat.ErrorString(exc.code)})", path=str(path), line=exc.lineno,
                              expected="well-formed XML") from exc
    _check_tree(path, links, joints)
    return UrdfDocument(path, data, links, joints)


def _check_tree(path: Path, links: dict[str, int], joints: dict[str, Joint]) -> None:
    """Every joint links two declared links, every link has at most one parent, one root, no loop."""
    parents: dict[str, Joint] = {}
    for joint in joints.values():
        if not joint.parent or not joint.child:
            raise RobotModelError(f"joint {joint.name!r} lacks a parent or child link", path=str(path),
                                  line=joint.line, expected='<parent link=".."/> and <child link=".."/>')
        for link in (joint.parent, joint.child):
            if link not in links:
                raise RobotModelError(f"joint {joint.name!r} names link {link!r}, which is not declared",
                                      path=str(path), line=joint.line, expected=f'<link name="{link}"/>')
        if joint.child in parents:
            raise RobotModelError(f"link {joint.child!r} is the child of two joints, "
                                  f"{parents[joint.child].name!r} and {joint.name!r}", path=str(path),
                                  line=joint.line, expected="a tree: one parent joint per link")
        parents[joint.child] = joint
    roots = [link for link in links if link not in parents]
    if len(roots) != 1:
        raise RobotModelError("the links do not form one tree", path=str(path),
                              expected="exactly one root link", found=f"{len(roots)} roots"
                              + (f": {', '.join(roots[:5])}" if roots else " (a loop)"))
    for link in links:  # with one parent each and one root, a link that cannot reach the root is in a loop
        seen = set()
        while link in parents:
            if link in seen:
                raise RobotModelError(f"the joints form a loop through link {link!r}", path=str(path),
                                      line=parents[link].line, expected="a tree")
            seen.add(link)
            link = parents[link].parent


def format_number(value: float) -> str:
    """The shortest text that reads back as the same double ('0' for zero)."""
    value = float(value)
    return "0" if value == 0.0 else repr(value)


def _format_triple(values: np.ndarray) -> str:
    return " ".join(format_number(v) for v in values)


def _set_attribute(tag: bytes, name: str, value: str) -> bytes:
    """``tag`` with attribute ``name`` set to ``value``: its value replaced in place, or appended."""
    pattern = re.compile(rb"(\s" + name.encode() + rb"\s*=\s*)([\"'])(.*?)\2", re.S)
    match = pattern.search(tag)
    if match:
        return tag[: match.start(3)] + value.encode() + tag[match.end(3):]
    close = re.search(rb"\s*/?>\s*$", tag)
    return tag[: close.start()] + f' {name}="{value}"'.encode() + tag[close.start():]


def origin_attributes(aMb: np.ndarray) -> tuple[str, str]:
    """The ``xyz`` and ``rpy`` attribute texts of a joint origin ``aMb`` (exact doubles)."""
    return _format_triple(aMb[:3, 3]), _format_triple(se3.matrix_to_rpy(aMb[:3, :3]))


def edit_joint_origins(document: UrdfDocument, origins: dict[str, np.ndarray],
                       translation_only: tuple[str, ...] = ()) -> bytes:
    """The URDF bytes with the origins of the named joints set; nothing else changes.

    Parameters
    ----------
    document : UrdfDocument
    origins : dict of str to ndarray, shape (4, 4)
        Joint name -> new ``parentMchild``.
    translation_only : tuple of str
        Joints whose ``rpy`` text is left as written (only ``xyz`` is set); their new
        origin must keep the joint's rotation.

    Returns
    -------
    bytes
        Only the ``xyz``/``rpy`` values of those joints' ``<origin>`` differ from the input
        (an ``<origin>`` line is inserted for a joint that had none).
    """
    edits = []  # (start, end, replacement)
    for name, aMb in origins.items():
        joint = document.joints[name]
        xyz, rpy = origin_attributes(aMb)
        keep_rpy = name in translation_only
        if joint.origin_span is not None:
            start, end = joint.origin_span
            tag = _set_attribute(document.data[start:end], "xyz", xyz)
            edits.append((start, end, tag if keep_rpy else _set_attribute(tag, "rpy", rpy)))
        else:
            tag = (f'<origin xyz="{xyz}"/>' if keep_rpy else f'<origin xyz="{xyz}" rpy="{rpy}"/>').encode()
            following = re.match(rb"(\r?\n)([ \t]*)<", document.data[joint.tag_end:])
            if following:
                tag = following.group(1) + following.group(2) + tag
            edits.append((joint.tag_end, joint.tag_end, tag))
    data = document.data
    for start, end, replacement in sorted(edits, reverse=True):
        data = data[:start] + replacement + data[end:]
    return data
