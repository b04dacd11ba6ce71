"""HPP-style SRDF handles: where a hole sits on the part.

::

    <robot name="part">
      <handle name="part/hole" clearance="0.005">
        <position xyz="0.1075 0 0.02" rpy="0 0 0"/>   <!-- in the link's frame, m -->
        <link name="part/plate_link"/>
      </handle>
    </robot>

Only the handle's position matters for a hole (a point); its orientation is ignored. The
older form with the pose as text, ``<position>x y z qx qy qz qw</position>``, is read too.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import RobotModelError


@dataclass
class Handle:
    """One ``<handle>``: its name, its link and its position in that link's frame (m)."""

    name: str
    link: str
    position: np.ndarray
    line: int


def _position(element, path: Path, line: int, name: str) -> np.ndarray:
    text = element.get("xyz")
    if text is None:
        numbers = (element.text or "").split()
        text = " ".join(numbers[:3]) if len(numbers) in (3, 7) else ("0 0 0" if not numbers else None)
    try:
        values = np.array([float(v) for v in (text or "").split()])
    except ValueError:
        values = np.zeros(0)
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise RobotModelError(f"the position of handle {name!r} is not three numbers", path=str(path), line=line,
                              expected='<position xyz="x y z"/>', found=repr(text))
    return values


def read_handles(path: str | Path) -> list[Handle]:
    """Every ``<handle>`` of an SRDF file, in file order.

    Raises
    ------
    RobotModelError
        Missing file, malformed XML (with its line), a handle without a name, a link or a
        readable position.
    """
    from xml.etree import ElementTree
    from xml.parsers import expat

    path = Path(path)
    if not path.is_file():
        raise RobotModelError("no such file", path=str(path), expected="an SRDF file")
    data = path.read_bytes()
    # expat gives each start tag's line; ElementTree does not, so record them on the way.
    lines: list[int] = []
    parser = expat.ParserCreate()
    parser.StartElementHandler = lambda name, attrs: lines.append(parser.CurrentLineNumber)
    try:
        parser.Parse(data, True)
        root = ElementTree.fromstring(data)
    except expat.ExpatError as exc:
        raise RobotModelError(f"malformed XML ({expat.ErrorString(exc.code)})", path=str(path), line=exc.lineno,
                              expected="well-formed XML") from exc
    line_of = dict(zip(root.iter(), lines))
    handles = []
    for element in root.iter("handle"):
        line = line_of.get(element)
        name = element.get("name")
        link = element.find("link")
        position = element.find("position")
        if not name or link is None or not link.get("name"):
            raise RobotModelError("a handle lacks its name or its link", path=str(path), line=line,
                                  expected='<handle name=".."> with <link name=".."/>')
        xyz = np.zeros(3) if position is None else _position(position, path, line_of.get(position, line), name)
        handles.append(Handle(name, link.get("name"), xyz, line))
    return handles
