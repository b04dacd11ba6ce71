"""The one YAML loader of every camtip reader (setup, target, camera_info/OpenCV, ViSP pose files).

It is PyYAML's safe loader (its C parser when libyaml is there: the hand-eye pose files of a
long recording are thousands of small files) with three changes:

- every mapping remembers the line of each key and of itself (:class:`LineDict`), so an
  error names the line;
- a key given twice in one mapping is an error naming the key and both lines (PyYAML
  would keep the last silently);
- ``1e-05``, ``2E3`` (a number without a dot or without a signed exponent, as ViSP's C++
  and people write it) is a number, as in YAML 1.2, not a string;

and one limit: a document whose aliases would expand to more than
:data:`MAX_EXPANDED_NODES` values (an "alias bomb", a few hundred bytes that expand to
billions of values) is refused before anything is built from it.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from ..errors import InputError
from .files import read_text

MAX_EXPANDED_NODES = 1_000_000
"""A document may hold at most this many values once its aliases are expanded (a setup holds ~100)."""

_Base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class LineDict(dict):
    """A mapping that remembers the line of each key (1-based, ``lines``) and of itself (``line``)."""

    lines: dict[str, int]
    line: int


class Loader(_Base):
    """The safe loader of :mod:`camtip.io.safe_yaml` (line-aware mappings, no duplicate keys, YAML 1.2 floats)."""


Loader.add_implicit_resolver("tag:yaml.org,2002:float",
                             re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
                             list("-+0123456789."))


def _construct_mapping(loader: Loader, node: yaml.MappingNode) -> LineDict:
    keys: dict[str, int] = {}
    for key_node, _ in node.value:
        if isinstance(key_node, yaml.ScalarNode):
            if key_node.value in keys:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key_node.value!r} (first on line {keys[key_node.value]})",
                    key_node.start_mark)
            keys[key_node.value] = key_node.start_mark.line + 1
    mapping = LineDict(loader.construct_mapping(node, deep=True))
    mapping.lines = {str(k.value): k.start_mark.line + 1 for k, _ in node.value}
    mapping.line = node.start_mark.line + 1
    return mapping


Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def expanded_size(node: yaml.Node, sizes: dict[int, int] | None = None) -> int:
    """How many values ``node`` holds once its aliases are expanded (each shared node counted once per use).

    Linear in the number of distinct nodes: the size of a node met again through an alias is remembered.
    """
    sizes = {} if sizes is None else sizes
    known = sizes.get(id(node))
    if known is not None:
        return known
    size = 1
    if isinstance(node, yaml.SequenceNode):
        size += sum(expanded_size(child, sizes) for child in node.value)
    elif isinstance(node, yaml.MappingNode):
        size += sum(expanded_size(key, sizes) + expanded_size(value, sizes) for key, value in node.value)
    sizes[id(node)] = min(size, MAX_EXPANDED_NODES + 1)
    return sizes[id(node)]


def parse(text: str, path: str | Path, error: type[InputError] = InputError, *, expected: str = "valid YAML",
          all_documents: bool = False):
    """The YAML document of ``text`` (the first non-empty one of several with ``all_documents``), or None.

    Raises
    ------
    InputError (or the subclass ``error``)
        Naming ``path`` and the line: bad syntax, a duplicate key, nesting too deep, aliases that
        expand beyond :data:`MAX_EXPANDED_NODES` values.
    """
    loader = Loader(text)
    try:
        documents = []
        while loader.check_node():
            node = loader.get_node()
            if expanded_size(node) > MAX_EXPANDED_NODES:
                raise error("the YAML's aliases expand to too many values", path=str(path),
                            line=node.start_mark.line + 1, expected=f"at most {MAX_EXPANDED_NODES} values",
                            found="aliases nested into an ever larger document")
            document = loader.construct_document(node)
            if document is not None:
                documents.append(document)
            if documents and not all_documents:
                break
        return documents[0] if documents else None
    except RecursionError as exc:
        raise error("the YAML nests too deeply", path=str(path), expected=expected,
                    found="deeply nested brackets") from exc
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        if "nesting depth" in str(getattr(exc, "problem", "")):  # libyaml's own limit on nesting
            raise error("the YAML nests too deeply", path=str(path), line=None if mark is None else mark.line + 1,
                        expected=expected, found="deeply nested brackets") from exc
        syntax = isinstance(exc, (yaml.scanner.ScannerError, yaml.parser.ParserError))
        kind = "YAML syntax error" if syntax else "YAML error"  # e.g. a duplicate key
        raise error(f"{kind}: {getattr(exc, 'problem', None) or exc}", path=str(path),
                    line=None if mark is None else mark.line + 1, expected=expected) from exc
    finally:
        loader.dispose()


def parse_opencv(text: str, path: str | Path, error: type[InputError] = InputError, *, expected: str = "valid YAML",
                 all_documents: bool = False):
    """:func:`parse` of a YAML file that OpenCV's ``FileStorage`` may have written: its ``%YAML:1.0`` directive
    (not YAML 1.1 syntax) is blanked, keeping the line numbers, and its ``!!opencv-matrix`` tag dropped."""
    text = "\n".join("" if line.lstrip().startswith("%YAML") else line for line in text.splitlines())
    return parse(text.replace("!!opencv-matrix", ""), path, error, expected=expected, all_documents=all_documents)


def load(path: str | Path, error: type[InputError] = InputError, *, expected: str = "valid YAML"):
    """:func:`parse` of the text of the file ``path`` (:func:`camtip.io.files.read_text`)."""
    return parse(read_text(path, error), path, error, expected=expected)
