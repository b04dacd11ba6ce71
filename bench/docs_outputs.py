"""The outputs that the pages of docs/ quote, run again: checked (the default) or rewritten (``--write``).

A page marks a quoted output by the line ``<!-- checked output -->`` just before a
```` ```console ```` block. The block's ``$ `` lines are the commands; the lines under each,
up to the next ``$ `` line, are what it printed (standard output and error, in order). A
line ``...`` in a quote stands for the lines left out: the quote is then the first lines
of the output, ``...``, and its last lines (as many as the page shows on each side); a part
between two ``...`` is found again by its first line, numbers aside (:func:`expected_quote`).

Every marked block of a page runs, in the page's order, in one scratch folder per page in
which ``src``, ``bench``, ``examples`` and ``tests`` link to the checkout's (so a page's
relative paths work and what the commands write stays out of the checkout); ``camtip`` and
``python`` there are this interpreter with ``PYTHONPATH`` on ``src``.

    PYTHONPATH=src python bench/docs_outputs.py            # one line per block: agrees or differs
    PYTHONPATH=src python bench/docs_outputs.py --write    # refresh every marked block in place

tests/test_docs.py runs the same check (end_to_end); after a merge that moves the figures,
``--write`` regenerates every quoted output in one command. Exit status of the check: 0 when
every block agrees, 1 when one differs.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
MARKER = "<!-- checked output -->"
ELISION = "..."
LINKED = ("src", "bench", "examples", "tests")
"""The checkout's folders a page's commands may read, linked into the scratch folder."""
TIMEOUT_S = 300


@dataclass
class Command:
    """One ``$ `` line of a marked block and the output the page quotes for it."""

    text: str
    quoted: list[str]
    line: int
    """The 1-based line of the ``$ `` line in its page."""


@dataclass
class Block:
    """A marked ``console`` block: its fence lines (0-based, the closing one excluded) and its commands."""

    page: Path
    start: int
    end: int
    commands: list[Command] = field(default_factory=list)


def marked_blocks(page: Path) -> list[Block]:
    """The blocks of ``page`` that follow a :data:`MARKER` line."""
    lines = page.read_text(encoding="utf-8").splitlines()
    blocks = []
    for i, line in enumerate(lines):
        if line.strip() != MARKER:
            continue
        if i + 1 >= len(lines) or not lines[i + 1].startswith("```console"):
            raise ValueError(f"{page}:{i + 1}: {MARKER} is not followed by a ```console block")
        end = next((k for k in range(i + 2, len(lines)) if lines[k].startswith("```")), None)
        if end is None:
            raise ValueError(f"{page}:{i + 2}: the console block is not closed")
        block = Block(page, i + 1, end)
        for k in range(i + 2, end):
            if lines[k].startswith("$ "):
                block.commands.append(Command(lines[k][2:], [], k + 1))
            elif not block.commands:
                raise ValueError(f"{page}:{k + 1}: output before the block's first $ line")
            else:
                block.commands[-1].quoted.append(lines[k])
        blocks.append(block)
    return blocks


def _shape(line: str) -> str:
    """``line`` with its numbers blanked: how a quoted line is found again in an output whose figures moved."""
    return re.sub(r"[-+]?\d[\d.]*(?:e[-+]?\d+)?", "#", line.strip())


NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")
RELATIVE_TOLERANCE = 1e-9
"""Full-precision figures (the robot-model files' 17 digits) may differ in their last digits between machines
(BLAS kernels, summation order); a figure printed to fewer digits must be the same."""


def same_line(quoted: str, printed: str) -> bool:
    """True when ``printed`` says what ``quoted`` says: the same words, each figure equal to the digits shown
    (within :data:`RELATIVE_TOLERANCE` for a long one)."""
    quoted, printed = quoted.rstrip(), printed.rstrip()
    if quoted == printed:
        return True
    if NUMBER.sub("#", quoted) != NUMBER.sub("#", printed):
        return False
    for a, b in zip(NUMBER.findall(quoted), NUMBER.findall(printed)):
        mantissa = a.lower().split("e")[0]
        decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
        if "e" in a.lower() or decimals < 12:
            if a != b:
                return False
        elif abs(float(a) - float(b)) > RELATIVE_TOLERANCE * abs(float(a)):
            return False
    return True


def expected_quote(output: list[str], quoted: list[str]) -> list[str]:
    """What the page should quote of ``output``.

    Without an elision, all of it. With ``...`` lines, the quote's parts between them: the first is the
    output's first lines, the last (unless the quote ends with ``...``) its last lines, and each part in
    between the lines from where its first line (numbers aside) next occurs, as many as the page shows.
    """
    cuts = [i for i, line in enumerate(quoted) if line.strip() == ELISION]
    if not cuts:
        return output
    parts = [quoted[a + 1:b] for a, b in zip([-1, *cuts], [*cuts, len(quoted)])]
    result, position = list(output[:len(parts[0])]), len(parts[0])
    for k, part in enumerate(parts[1:], start=1):
        result.append(quoted[cuts[k - 1]])
        if not part:
            continue
        if k == len(parts) - 1:  # the output's last lines
            start = max(position, len(output) - len(part))
        else:
            start = next((j for j in range(position, len(output)) if _shape(output[j]) == _shape(part[0])), position)
        result += output[start:start + len(part)]
        position = start + len(part)
    return result


def scratch_folder(parent: Path) -> Path:
    """A folder where the pages' relative paths work: the checkout's inputs linked, ``camtip`` and ``python``
    on the PATH."""
    for name in LINKED:
        (parent / name).symlink_to(ROOT / name, target_is_directory=True)
    bin_dir = parent / ".bin"
    bin_dir.mkdir()
    (bin_dir / "camtip").write_text(f'#!/bin/sh\nexec "{sys.executable}" -m camtip "$@"\n')
    (bin_dir / "python").write_text(f'#!/bin/sh\nexec "{sys.executable}" "$@"\n')
    for script in bin_dir.iterdir():
        script.chmod(0o755)
    return parent


def run(command: str, folder: Path) -> list[str]:
    """The lines ``command`` prints (stdout and stderr interleaved) run by bash in ``folder``."""
    env = {**os.environ, "PATH": f"{folder / '.bin'}{os.pathsep}{os.environ.get('PATH', '')}",
           "PYTHONPATH": str(ROOT / "src")}
    done = subprocess.run(["bash", "-c", command], cwd=folder, env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=TIMEOUT_S)
    return [line.rstrip() for line in done.stdout.splitlines()]


def _name(page: Path) -> str:
    return str(page.relative_to(ROOT)) if page.is_relative_to(ROOT) else str(page)


@dataclass
class Difference:
    command: Command
    page: Path
    quoted: list[str]
    expected: list[str]

    def describe(self) -> str:
        where = f"{_name(self.page)}:{self.command.line}"
        first = next((i for i, (a, b) in enumerate(zip(self.quoted, self.expected)) if not same_line(a, b)), None)
        if first is None:
            return f"{where}: $ {self.command.text}: {len(self.quoted)} lines quoted, {len(self.expected)} printed"
        return (f"{where}: $ {self.command.text}: quoted line {first + 1} differs:\n"
                f"  page:    {self.quoted[first]}\n  printed: {self.expected[first]}")


def check_page(page: Path, folder: Path) -> tuple[list[Block], dict[int, list[str]], list[Difference]]:
    """Run every marked block of ``page`` in ``folder``: the blocks, the expected quote by command line, the
    differences."""
    blocks, expected, differences = marked_blocks(page), {}, []
    for block in blocks:
        for command in block.commands:
            wanted = expected_quote(run(command.text, folder), command.quoted)
            if len(wanted) == len(command.quoted):  # a line that says the same is kept as the page has it
                wanted = [q.rstrip() if same_line(q, w) else w for q, w in zip(command.quoted, wanted)]
            expected[command.line] = wanted
            if [line.rstrip() for line in command.quoted] != wanted:
                differences.append(Difference(command, page, command.quoted, wanted))
    return blocks, expected, differences


def rewrite_page(page: Path, blocks: list[Block], expected: dict[int, list[str]]) -> None:
    """Put the expected quotes into ``page`` (the ``$`` lines and everything else unchanged)."""
    lines = page.read_text(encoding="utf-8").splitlines()
    out, k = [], 0
    for block in blocks:
        out += lines[k:block.start + 1]
        for command in block.commands:
            out += [f"$ {command.text}", *expected[command.line]]
        k = block.end
    out += lines[k:]
    page.write_text("\n".join(out) + "\n", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--write", action="store_true", help="rewrite the quoted outputs that differ")
    parser.add_argument("pages", nargs="*", type=Path, help="only these pages (default: README.md and docs/*.md)")
    args = parser.parse_args(argv)
    pages = [p.resolve() for p in args.pages] or PAGES
    failed = 0
    print(f"{'page':<28} {'blocks':>6} {'commands':>8} {'differ':>6} {'s':>6}")
    for page in pages:
        if not marked_blocks(page):
            continue
        start = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="camtip-docs-") as tmp:
            blocks, expected, differences = check_page(page, scratch_folder(Path(tmp)))
        print(f"{_name(page):<28} {len(blocks):>6} {sum(len(b.commands) for b in blocks):>8} "
              f"{len(differences):>6} {time.perf_counter() - start:>6.1f}")
        for difference in differences:
            print("  " + difference.describe().replace("\n", "\n  "))
        if differences and args.write:
            rewrite_page(page, blocks, expected)
            print(f"  rewrote {_name(page)}")
        elif differences:
            failed = 1
    return failed


if __name__ == "__main__":
    sys.exit(main())
