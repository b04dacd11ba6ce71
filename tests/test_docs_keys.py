"""The manual names everything a user can type or read: each option of each command, each key of
the result and hand-eye JSON, each key of the setup file.

The lists come from the code, never from this file: the options from the argparse parser of
``camtip.cli``, the JSON keys from what ``camtip solve --json`` and ``camtip handeye --json``
write on the shipped examples and on simulated folders, the setup keys from the reader's
``TOP_LEVEL_KEYS``, the key sets its sections check (read from its source) and the
``robot_model`` keys of ``camtip.io.robot_model_spec``. A key or option added to the code without its
line in the manual fails here.
"""

from __future__ import annotations

import argparse
import ast
import json
import re
from pathlib import Path

import numpy as np
import pytest

from camtip.cli import build_parser, main
from file_fixtures import (BOARD_FLAGS, FORMATS, documented, section, write_board_dataset,
                           write_pose_folder)

pytestmark = pytest.mark.unit

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
EXAMPLES = ROOT / "examples"


# ------------------------------------------------------------------ (a) options of the commands

def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def command_pages(command: str) -> list[Path]:
    """``docs/<command>.md`` and its companion pages ``docs/<command>-*.md`` (plan-poses, handeye-images)."""
    return [DOCS / f"{command}.md", *sorted(DOCS.glob(f"{command}-*.md"))]


OPTIONS = [(command, option) for command, parser in _subcommands().items() for action in parser._actions
           for option in action.option_strings if option.startswith("--") and option != "--help"]


def test_every_command_has_options_and_a_page():
    assert {command for command, _ in OPTIONS} == set(_subcommands())
    for command in _subcommands():
        assert (DOCS / f"{command}.md").exists(), f"camtip {command} has no page docs/{command}.md"


@pytest.mark.parametrize("command, option", OPTIONS)
def test_every_option_is_a_row_of_its_command_page(command, option):
    """A row of an options table (``| `--option ...` |``) or an item of a list (``- `--option ...` ``)."""
    row = re.compile(rf"^\s*(?:\|\s*|[-*]\s+)`{re.escape(option)}(?![\w-])", re.M)
    pages = command_pages(command)
    assert any(row.search(page.read_text(encoding="utf-8")) for page in pages), (
        f"camtip {command} {option} is not documented in {', '.join(p.name for p in pages)}")


# ------------------------------------------------------------------ (b) keys of the JSON results

def _run(argv: list[str], allowed=(0,)) -> None:
    assert main(argv) in allowed, argv


@pytest.fixture(scope="module")
def solve_documents(tmp_path_factory) -> list[dict]:
    """``camtip solve --json`` on the shipped examples (widget lines with --cross-validate; robot model and
    robot poses), and on lines in one hole (undetermined directions, whose entries have keys too)."""
    folder = tmp_path_factory.mktemp("solve")
    runs = [
        [str(EXAMPLES / "ur10e" / "measurements.csv"), "--setup", str(EXAMPLES / "ur10e" / "setup.yaml"),
         "--cross-validate"],
        [str(EXAMPLES / "robot" / "plan_lines.csv"), "--setup", str(EXAMPLES / "robot" / "setup.yaml"),
         "--robot-poses", str(EXAMPLES / "robot" / "plan.json")],
    ]
    _run(["simulate", "--out", str(folder / "same"), "--seed", "1", "--layout", "same", "--measurements", "6"])
    runs.append([str(folder / "same" / "measurements.csv"), "--setup", str(folder / "same" / "setup.yaml")])
    documents = []
    for k, run in enumerate(runs):
        out = folder / f"result{k}.json"
        _run(["solve", *run, "--json", str(out)], allowed=(0, 3))  # the same-hole run is NOT DETERMINED
        documents.append(json.loads(out.read_text()))
    assert documents[-1]["unobservable"], "lines in one hole should leave directions undetermined"
    return documents


@pytest.fixture(scope="module")
def handeye_documents(tmp_path_factory) -> list[dict]:
    """``camtip handeye --json`` on ViSP pose files and on rendered board images (tests' fixtures)."""
    from camtip.simulate import simulate_hand_eye

    folder = tmp_path_factory.mktemp("handeye")
    write_pose_folder(folder / "poses", simulate_hand_eye(6, np.random.default_rng(3)))
    write_board_dataset(folder / "images", np.random.default_rng(4), count=4, no_board=())
    documents = []
    for name, flags in (("poses", []), ("images", BOARD_FLAGS)):
        out = folder / f"{name}.json"
        _run(["handeye", str(folder / name), *flags, "--json", str(out)])
        documents.append(json.loads(out.read_text()))
    assert "images" in documents[-1]
    return documents


def _keys(documents: list[dict]) -> set[str]:
    """Top-level keys, and the keys of the entries of the lists of records (``unobservable``, ``images``)."""
    keys = set()
    for document in documents:
        keys |= set(document)
        for name in ("unobservable", "images"):
            for entry in document.get(name) or []:
                keys |= set(entry)
    return keys


@pytest.mark.end_to_end
def test_every_solve_json_key_is_in_the_result_table(solve_documents):
    text = section(FORMATS, "Result (JSON)")
    missing = sorted(k for k in _keys(solve_documents) if not documented(k, text))
    assert not missing, f"docs/formats.md#result-json lacks {missing}"


@pytest.mark.end_to_end
def test_every_handeye_json_key_is_in_the_hand_eye_section(handeye_documents):
    text = section(FORMATS, "Hand-eye JSON")
    missing = sorted(k for k in _keys(handeye_documents) if not documented(k, text))
    assert not missing, f"docs/formats.md#hand-eye-json lacks {missing}"


# ------------------------------------------------------------------ (c) keys of the setup file

def setup_keys() -> tuple[set[str], set[str]]:
    """(top-level keys, keys of the sections) that the setup reader accepts."""
    from camtip.io import setup_yaml
    from camtip.io import robot_model_spec as spec

    tree = ast.parse(Path(setup_yaml.__file__).read_text(encoding="utf-8"))
    nested = set(spec.REQUIRED_KEYS) | set(spec.OPTIONAL_KEYS)
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "attr", None) == "check_keys" and node.args:
            if isinstance(node.args[0], ast.Set):
                nested |= {e.value for e in node.args[0].elts if isinstance(e, ast.Constant)}
            elif isinstance(node.args[0], ast.Name):  # the top level: TOP_LEVEL_KEYS
                assert node.args[0].id == "TOP_LEVEL_KEYS"
    return set(setup_yaml.TOP_LEVEL_KEYS), nested - set(setup_yaml.TOP_LEVEL_KEYS)


def test_the_setup_keys_are_found_in_the_reader():
    top, nested = setup_keys()
    assert {"hole_in_part", "plan_poses"} <= top and {"rotation_rad", "max_tilt_deg", "urdf"} <= nested


def test_every_top_level_setup_key_is_a_row_of_the_setup_table():
    text = section(FORMATS, "Setup (YAML)")
    top, _ = setup_keys()
    missing = sorted(k for k in top if not re.search(rf"^\|\s*`{re.escape(k)}`", text, re.M))
    assert not missing, f"the setup key table of docs/formats.md lacks {missing}"


def test_every_setup_section_key_is_in_the_setup_section():
    text = section(FORMATS, "Setup (YAML)")
    _, nested = setup_keys()
    missing = sorted(k for k in nested if not documented(k, text))
    assert not missing, f"docs/formats.md#setup-yaml lacks {missing}"
