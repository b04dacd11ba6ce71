"""The manual: every relative link of README.md and docs/*.md resolves, README is a landing page,
each command has its page, and nothing cites a file that is not in the repository."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]



def _commands() -> tuple[str, ...]:
    """Every subcommand of the console script, read from its parser (a new one needs its docs)."""
    from camtip.cli import build_parser

    actions = [action for action in build_parser()._actions if action.dest == "command"]
    return tuple(actions[0].choices)


COMMANDS = _commands()
README_MAX_LINES = 200

AWAITED = {"docs/extract.md", "docs/plan-poses.md", "docs/handeye-images.md"}
"""Pages written in other branches at the same time as this one. While such a page is
missing, a link to it (without an anchor) is accepted; once it exists it is checked like
any other page, anchors included, so nothing is skipped after the merge."""

# Files outside the repository must not be cited; the names are assembled so that this
# file does not cite them itself.
OUTSIDE = re.compile("|".join(re.escape(name) for name in ("FACTS" + ".md", "CONTRACT" + ".md", "seed" + "/")),
                     re.IGNORECASE)
NOT_SCANNED = {".git", ".venv", "build", "dist", "__pycache__", ".pytest_cache", ".hypothesis"}

_FENCE = re.compile(r"^\s*(```|~~~)")
_LINK = re.compile(r"!?\[(?:[^\]\\]|\\.)*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_REFERENCE = re.compile(r"^\s*\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+.*)?$")
_CODE_SPAN = re.compile(r"(`+).*?\1")
_HEADING = re.compile(r"^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$")


def prose_lines(text: str, *, keep_code_spans: bool = False) -> list[tuple[int, str]]:
    """(line number, line) outside fenced code blocks; inline code spans blanked unless kept."""
    lines, fenced = [], False
    for number, line in enumerate(text.splitlines(), start=1):
        if _FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            lines.append((number, line if keep_code_spans else _CODE_SPAN.sub("", line)))
    return lines


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link keeps its text
    text = re.sub(r"[^\w\- ]", "", text.strip().lower())
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """Every heading anchor of a Markdown file, duplicates numbered as GitHub does."""
    seen: dict[str, int] = {}
    result = set()
    for _, line in prose_lines(path.read_text(encoding="utf-8"), keep_code_spans=True):
        match = _HEADING.match(line)
        if match:
            base = slug(match.group(2))
            count = seen.get(base, 0)
            seen[base] = count + 1
            result.add(base if count == 0 else f"{base}-{count}")
    return result


def links(path: Path) -> list[tuple[int, str]]:
    """(line, target) of every link and image of a Markdown file, outside code."""
    found = []
    for number, line in prose_lines(path.read_text(encoding="utf-8")):
        found += [(number, target) for target in _LINK.findall(line)]
        reference = _REFERENCE.match(line)
        if reference:
            found.append((number, reference.group(1)))
    return found


def _is_external(target: str) -> bool:
    return re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target) is not None  # https:, mailto:, ...


def broken_links(page: Path) -> list[str]:
    """What is wrong with the relative links of ``page`` (empty when every one resolves)."""
    problems = []
    for number, target in links(page):
        if _is_external(target):
            continue
        location, _, anchor = target.partition("#")
        file = (page.parent / location).resolve() if location else page
        where = f"{page.relative_to(ROOT)}:{number}: {target}"
        try:
            relative = file.relative_to(ROOT).as_posix()
        except ValueError:
            problems.append(f"{where}: points outside the repository")
            continue
        if not file.exists():
            if relative in AWAITED and not anchor:
                continue
            problems.append(f"{where}: no such file")
        elif anchor and (file.suffix != ".md" or anchor not in anchors(file)):
            problems.append(f"{where}: no heading with the anchor #{anchor}")
    return problems


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(page):
    assert broken_links(page) == []


def test_the_link_check_can_fail(tmp_path, monkeypatch):
    """A missing file, a missing anchor and a link out of the repository are each reported;
    links inside code are not links."""
    monkeypatch.setattr(f"{__name__}.ROOT", tmp_path)
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "a.md").write_text("# Title: `the` one\n\n## Twice\n\n## Twice\n")
    page = tmp_path / "README.md"
    page.write_text("[ok](docs/a.md#title-the-one) [ok](docs/a.md#twice-1) [ok](#top)\n# Top\n"
                    "[gone](docs/b.md) [no anchor](docs/a.md#nope) [out](../x.md)\n"
                    "`[code](docs/c.md)`\n```\n[fenced](docs/d.md)\n# not a heading\n```\n"
                    "[web](https://example.org/x.md) [awaited](docs/extract.md)\n")
    problems = broken_links(page)
    assert [p.split(": ")[1] for p in problems] == ["docs/b.md", "docs/a.md#nope", "../x.md"]


def test_readme_is_a_landing_page():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES
    targets = {target.partition("#")[0] for _, target in links(ROOT / "README.md")}
    assert {f"docs/{name}.md" for name in ("solve", "plan", "verify", "handeye", "simulate")} <= targets


TEST_COMMAND = "python3 -m venv .venv && .venv/bin/pip install -q '.[test]' && .venv/bin/python -m pytest -q -n auto"
QUICK_START = ("python3 -m venv .venv && .venv/bin/pip install -q . && .venv/bin/camtip solve "
               "examples/ur10e/measurements.csv --setup examples/ur10e/setup.yaml --json result.json")


def test_readme_keeps_the_ci_test_command():
    """.ci/run calls exactly the README's test command, then its tests again on another BLAS kernel."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    lines = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert TEST_COMMAND in readme and "set -euo pipefail" in lines
    tests = TEST_COMMAND.rpartition(" && ")[2]
    assert lines[-2:] == [TEST_COMMAND, "OPENBLAS_CORETYPE=Sandybridge " + tests]
    assert "OPENBLAS_CORETYPE=Sandybridge" in readme


def test_readme_quick_start_installs_no_extra():
    """Its example is widget lines without a robot model: numpy and PyYAML are all it needs."""
    assert QUICK_START in (ROOT / "README.md").read_text(encoding="utf-8")
    assert "robot_model" not in (ROOT / "examples" / "ur10e" / "setup.yaml").read_text(encoding="utf-8")


@pytest.mark.parametrize("command", COMMANDS)
def test_each_command_has_a_heading_in_docs(command):
    headings = {slug(match.group(2)) for page in DOCS.glob("*.md")
                for _, line in prose_lines(page.read_text(encoding="utf-8"), keep_code_spans=True)
                if (match := _HEADING.match(line))}
    pattern = re.compile(rf"(^|-)camtip-{command}($|-)")
    if command == "extract" and "docs/extract.md" in AWAITED and not (DOCS / "extract.md").exists():
        return  # its page comes with its own branch (see AWAITED)
    assert any(pattern.search(heading) for heading in headings), f"no heading for camtip {command} in docs/"


def _repository_files(root: Path = ROOT) -> list[Path]:
    """The repository's own files: ``git ls-files`` (tracked and new, ignored ones left out),
    or, without git, a walk that skips virtual environments, build output and VCS folders."""
    try:
        listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                                cwd=root, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return list(_walk(root))
    return [root / name for name in os.fsdecode(listed).split("\0") if name and (root / name).is_file()]


def _walk(root: Path):
    for folder, subfolders, files in os.walk(root):
        subfolders[:] = [s for s in subfolders if not _outside_the_sources(Path(folder) / s)]
        for name in files:
            yield Path(folder) / name


def _outside_the_sources(folder: Path) -> bool:
    """A virtual environment (any name), VCS metadata, build output or a cache."""
    return (folder.name in NOT_SCANNED or folder.name.endswith(".egg-info")
            or (folder / "pyvenv.cfg").exists())


def test_the_walk_skips_virtual_environments_and_build_output(tmp_path):
    for folder in ("src", "env", ".git", "build", "camtip.egg-info", "deep/venv2"):
        (tmp_path / folder).mkdir(parents=True)
        (tmp_path / folder / "x.md").write_text("x")
    (tmp_path / "env" / "pyvenv.cfg").write_text("home = /usr\n")
    (tmp_path / "deep" / "venv2" / "pyvenv.cfg").write_text("home = /usr\n")
    assert sorted(p.relative_to(tmp_path).as_posix() for p in _walk(tmp_path)) == ["src/x.md"]


def test_the_repository_files_are_gits_own(tmp_path):
    """Not ignored, not a venv's site-packages: only what git tracks (or would add)."""
    files = {p.relative_to(ROOT).as_posix() for p in _repository_files()}
    assert {"README.md", "pyproject.toml", "tests/test_docs.py"} <= files
    assert not any("site-packages" in name or name.startswith(".git/") for name in files)


def test_nothing_cites_files_outside_the_repository():
    offenders = []
    for path in _repository_files():
        text = path.read_bytes()[:1_000_000].decode("utf-8", errors="replace")
        for number, line in enumerate(text.splitlines(), start=1):
            if OUTSIDE.search(line):
                offenders.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()[:80]}")
    assert offenders == []


# ------------------------------------------------------------------ the quoted outputs, run again

def _docs_outputs():
    """bench/docs_outputs.py, the one code that checks and refreshes the pages' quoted outputs."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("docs_outputs", ROOT / "bench" / "docs_outputs.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


DOCS_OUTPUTS = _docs_outputs()
CHECKED_PAGES = [page for page in PAGES if DOCS_OUTPUTS.marked_blocks(page)]


def test_the_pages_that_quote_outputs_are_marked():
    """The pages whose figures this branch regenerated; a marker that lost its block would raise above."""
    names = {page.relative_to(ROOT).as_posix() for page in CHECKED_PAGES}
    assert {"docs/handeye.md", "docs/solve.md", "docs/formats.md", "docs/verify.md", "docs/simulate.md"} <= names


@pytest.mark.end_to_end
@pytest.mark.parametrize("page", CHECKED_PAGES, ids=lambda p: p.name)
def test_every_quoted_output_is_what_its_commands_print(page, tmp_path):
    """The marked console blocks run in a scratch folder (the checkout's inputs linked in); every quoted line
    must be printed again, figures included. Refresh: PYTHONPATH=src python bench/docs_outputs.py --write."""
    _, _, differences = DOCS_OUTPUTS.check_page(page, DOCS_OUTPUTS.scratch_folder(tmp_path))
    assert not differences, "\n".join(d.describe() for d in differences)


def test_the_output_check_fails_on_a_changed_figure_and_write_refreshes_it(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("Text.\n\n<!-- checked output -->\n```console\n$ printf 'a 1.25 mm\\nb\\nc\\nd 7\\n'\n"
                    "a 1.24 mm\n...\nd 7\n```\nMore text.\n")
    (tmp_path / "run").mkdir()
    folder = DOCS_OUTPUTS.scratch_folder(tmp_path / "run")
    blocks, expected, differences = DOCS_OUTPUTS.check_page(page, folder)
    assert len(differences) == 1 and "1.24 mm" in differences[0].describe() and "1.25 mm" in differences[0].describe()
    DOCS_OUTPUTS.rewrite_page(page, blocks, expected)
    assert "a 1.25 mm\n...\nd 7\n```\nMore text.\n" in page.read_text()
    assert not DOCS_OUTPUTS.check_page(page, folder)[2]


@pytest.mark.parametrize("quoted, printed, same", [
    ("x: -0.007294271023269052", "x: -0.007294271023269038", True),  # 17 digits: the machine's last ones
    ("+1309.24 ± 1.63 mm", "+1309.15 ± 1.64 mm", False),  # a figure as printed must be the same
    ("89c89", "99c99", False),
    ("exit 2", "exit 3", False),
    ("found in 3 images", "found in 3 image", False),
])
def test_a_quoted_line_says_the_same_within_the_digits_it_shows(quoted, printed, same):
    assert DOCS_OUTPUTS.same_line(quoted, printed) is same
