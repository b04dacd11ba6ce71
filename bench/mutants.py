"""Mutation testing of the estimation core against a fast subset of the test suite.

Each mutant is one small change of the source made through Python's ``ast`` (an operator
swapped, a comparison loosened, a number scaled, a boolean flipped, a return value
dropped), applied to a temporary copy of ``src/`` (the worktree is never modified). The
tests run against the copy (``PYTHONPATH``, which the CLI tests' subprocesses inherit);
a mutant is *killed* when they fail, *survives* when they pass, and times out when they
run past ``--timeout``. The table gives, per file, the mutants run, killed, survived,
timed out, and the kill rate ``(killed + timeouts) / run``; the survivors are listed as
``file:line: change`` for a person to judge (equivalent, harmless, or a missing test).

    python bench/mutants.py [--max 80] [--seed 0] [--files 'src/camtip/noise.py']
                            [--tests tests/test_calibrate.py ...] [--timeout 120]
                            [--jobs 1] [--only FILE:LINE[:COLUMN] ...] [--list]

Targets (globbed at run time): ``src/camtip/estimation/*.py``, ``src/camtip/noise.py``,
``src/camtip/kinds/*.py``, ``src/camtip/validation.py``; ``--files`` names any others
instead (``src/camtip/io/safe_yaml.py``, with its ``--tests``). Docstrings, f-strings (the
text of messages) and ``__future__`` imports are never mutated. Not part of CI: a
mutant's test run takes seconds, a full sweep hours.
"""

from __future__ import annotations

import argparse
import ast
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from queue import Queue

ROOT = Path(__file__).resolve().parent.parent
TARGETS = ("src/camtip/estimation/*.py", "src/camtip/noise.py", "src/camtip/kinds/*.py",
           "src/camtip/validation.py")
DEFAULT_TESTS = (
    "tests/test_baselines.py", "tests/test_camera_fit.py", "tests/test_calibrate.py",
    "tests/test_calibration_thresholds.py", "tests/test_gross_errors.py", "tests/test_tooltip_check.py", "tests/test_observability.py",
    "tests/test_contract_definitions.py", "tests/test_weighting.py", "tests/test_stats.py",
    "tests/test_handeye.py", "tests/test_handeye_refinement.py", "tests/test_design.py",
    "tests/test_verify.py", "tests/test_fused.py", "tests/test_estimation_statistics.py",
)
"""Fast first, so that ``-x`` stops early on most mutants; the slowest Monte Carlo tests are deselected."""
DESELECT = (
    "tests/test_fused.py::test_done_when_rotation_rms_within_1_15_of_the_map_optimum_and_the_bound",
)
PYTEST_OPTIONS = ("-x", "-q", "-p", "no:cacheprovider")

SWAPS: dict[type, type] = {
    ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult, ast.Pow: ast.Mult,
    ast.FloorDiv: ast.Div, ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt,
    ast.Eq: ast.NotEq, ast.NotEq: ast.Eq, ast.Is: ast.IsNot, ast.IsNot: ast.Is, ast.In: ast.NotIn,
    ast.NotIn: ast.In, ast.And: ast.Or, ast.Or: ast.And,
}
SYMBOLS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**", ast.FloorDiv: "//",
           ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!=",
           ast.Is: "is", ast.IsNot: "is not", ast.In: "in", ast.NotIn: "not in", ast.And: "and", ast.Or: "or"}


class _Identity(ast.UAdd):
    """A unary operator that ``ast.unparse`` writes as nothing: ``not x`` becomes ``(x)``."""


def _unparse_identity(self, node):  # noqa: ANN001 - hooks ast's private unparser for _Identity
    if isinstance(node.op, _Identity):
        self.write("(")
        self.traverse(node.operand)
        self.write(")")
        return
    _ORIGINAL_UNARY(self, node)


_ORIGINAL_UNARY = ast._Unparser.visit_UnaryOp
ast._Unparser.visit_UnaryOp = _unparse_identity


@dataclass(frozen=True)
class Mutant:
    """One change: the ``option``-th mutation of the ``node``-th node of ``ast.walk`` of ``path``."""

    path: str
    node: int
    option: int
    line: int
    column: int
    change: str


@dataclass
class Outcome:
    mutant: Mutant
    status: str  # "killed", "survived", "timeout"
    seconds: float
    detail: str = ""


# --- generating mutants ---------------------------------------------------------------------

def _protected(tree: ast.Module) -> set[int]:
    """ids of nodes never mutated: docstrings, f-strings (message text), __future__ imports."""
    protected: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                protected.add(id(body[0].value))
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str):
            protected.add(id(node.value))  # attribute docstrings
        if isinstance(node, (ast.JoinedStr, ast.ImportFrom)):
            protected.update(id(inner) for inner in ast.walk(node))
    return protected


def _in_subscripts(tree: ast.Module) -> set[int]:
    return {id(inner) for node in ast.walk(tree) if isinstance(node, ast.Subscript) for inner in ast.walk(node.slice)}


def _options(node: ast.AST, in_subscript: bool) -> Iterator[tuple[str, Callable[[ast.AST], None]]]:
    """(description, in-place mutation) pairs for one node."""
    if isinstance(node, (ast.BinOp, ast.AugAssign)) and type(node.op) in SWAPS:
        old, new = type(node.op), SWAPS[type(node.op)]
        yield f"{SYMBOLS[old]} -> {SYMBOLS[new]}", lambda n, new=new: setattr(n, "op", new())
    elif isinstance(node, ast.BoolOp):
        old, new = type(node.op), SWAPS[type(node.op)]
        yield f"{SYMBOLS[old]} -> {SYMBOLS[new]}", lambda n, new=new: setattr(n, "op", new())
    elif isinstance(node, ast.Compare):
        for k, op in enumerate(node.ops):
            if type(op) in SWAPS:
                new = SWAPS[type(op)]

                def swap(n, k=k, new=new):
                    n.ops[k] = new()
                yield f"{SYMBOLS[type(op)]} -> {SYMBOLS[new]}", swap
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        yield "drop unary -", lambda n: setattr(n, "op", ast.UAdd())
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
        yield "drop not", lambda n: setattr(n, "op", _Identity())
    elif isinstance(node, ast.Constant) and isinstance(node.value, bool):
        yield f"{node.value} -> {not node.value}", lambda n: setattr(n, "value", not n.value)
    elif isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        value = node.value
        if value != 0 and not in_subscript:
            yield f"{value!r} -> {value * 10!r}", lambda n: setattr(n, "value", n.value * 10)
        yield f"{value!r} -> {value + 1!r}", lambda n: setattr(n, "value", n.value + 1)
    elif isinstance(node, ast.Return) and node.value is not None \
            and not (isinstance(node.value, ast.Constant) and node.value.value is None):
        yield "return value -> return None", lambda n: setattr(n, "value", None)


def _walk(source: str) -> tuple[ast.Module, list[ast.AST], set[int], set[int]]:
    tree = ast.parse(source)
    return tree, list(ast.walk(tree)), _protected(tree), _in_subscripts(tree)


def mutants_of(path: Path) -> list[Mutant]:
    """Every mutant of one file, in a stable order."""
    _, nodes, protected, subscripts = _walk(path.read_text())
    found = []
    for index, node in enumerate(nodes):
        if id(node) in protected:
            continue
        for option, (change, _) in enumerate(_options(node, id(node) in subscripts)):
            found.append(Mutant(str(path.relative_to(ROOT)), index, option, getattr(node, "lineno", 0),
                                getattr(node, "col_offset", 0), change))
    return found


def mutated_source(mutant: Mutant) -> str:
    """The source of ``mutant.path`` with the change applied (re-parsed: the indices are stable)."""
    tree, nodes, _, subscripts = _walk((ROOT / mutant.path).read_text())
    node = nodes[mutant.node]
    _, mutate = list(_options(node, id(node) in subscripts))[mutant.option]
    mutate(node)
    tree = ast.fix_missing_locations(tree)
    text = ast.unparse(tree)
    compile(text, mutant.path, "exec")
    return text


# --- running ---------------------------------------------------------------------------------

def _copy_tree(destination: Path) -> Path:
    target = destination / "src"
    shutil.copytree(ROOT / "src", target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return target


def _run_tests(source_root: Path, tests: list[str], timeout: float) -> tuple[str, float, str]:
    env = dict(os.environ, PYTHONPATH=str(source_root), PYTHONDONTWRITEBYTECODE="1")
    command = [sys.executable, "-m", "pytest", *PYTEST_OPTIONS, *tests]
    command += [f"--deselect={node}" for node in DESELECT if node.split("::")[0] in tests]
    start = time.perf_counter()
    process = subprocess.Popen(command, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, start_new_session=True)
    try:
        output, _ = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)  # the pytest we started, and its children
        process.communicate()
        return "timeout", time.perf_counter() - start, ""
    lines = [line for line in output.splitlines() if line.strip()]
    tail = lines[-1] if lines else ""
    return ("killed" if process.returncode else "survived"), time.perf_counter() - start, tail


def run_mutant(mutant: Mutant, source_root: Path, tests: list[str], timeout: float) -> Outcome:
    relative = Path(mutant.path).relative_to("src")
    target = source_root / relative
    original = target.read_text()
    try:
        text = mutated_source(mutant)
    except SyntaxError as exc:
        return Outcome(mutant, "invalid", 0.0, str(exc))
    try:
        target.write_text(text)
        status, seconds, tail = _run_tests(source_root, tests, timeout)
    finally:
        target.write_text(original)
    return Outcome(mutant, status, seconds, tail)


def _targets(patterns: list[str] | None) -> list[Path]:
    if patterns:  # any file of the package, not only the default targets (io/, collect/, report/ ...)
        globs = patterns
    else:
        globs = list(TARGETS)
    return sorted({p for glob in globs for p in ROOT.glob(glob) if p.name != "__init__.py" and p.suffix == ".py"})


def _table(outcomes: list[Outcome]) -> str:
    rows = {}
    for outcome in outcomes:
        row = rows.setdefault(outcome.mutant.path, {"run": 0, "killed": 0, "survived": 0, "timeout": 0})
        row["run"] += 1
        row[outcome.status] += 1
    total = {key: sum(row[key] for row in rows.values()) for key in ("run", "killed", "survived", "timeout")}
    width = max([len(p) for p in rows] + [5])
    lines = [f"{'file':<{width}} {'run':>5} {'killed':>7} {'survived':>9} {'timeouts':>9} {'kill rate':>10}"]
    for path, row in sorted(rows.items()) + [("total", total)]:
        rate = (row["killed"] + row["timeout"]) / row["run"] if row["run"] else float("nan")
        lines.append(f"{path:<{width}} {row['run']:>5} {row['killed']:>7} {row['survived']:>9} "
                     f"{row['timeout']:>9} {rate:>10.1%}")
    return "\n".join(lines)


def _source_line(mutant: Mutant) -> str:
    """The mutated statement as ``ast.unparse`` writes it (the line the change is on)."""
    original = ast.unparse(ast.parse((ROOT / mutant.path).read_text())).splitlines()
    changed = [line for line in mutated_source(mutant).splitlines()]
    differing = [new.strip() for old, new in zip(original, changed) if old != new]
    return differing[0] if differing else "(no textual change)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--max", type=int, default=None, help="run a seeded sample of this many mutants")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sample (default 0)")
    parser.add_argument("--files", nargs="+", default=None, metavar="GLOB",
                        help="these files instead of the default targets (globs, paths from the repository root)")
    parser.add_argument("--tests", nargs="+", default=list(DEFAULT_TESTS), help="test files or node ids to run")
    parser.add_argument("--timeout", type=float, default=None,
                        help="seconds per mutant (default: 3 times the unmutated run, at least 30)")
    parser.add_argument("--jobs", type=int, default=1, help="mutants run in parallel (default 1)")
    parser.add_argument("--only", nargs="+", default=None, metavar="FILE:LINE[:COLUMN]",
                        help="only the mutants at these places (as the listing names them)")
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    args = parser.parse_args(argv)

    mutants = [m for path in _targets(args.files) for m in mutants_of(path)]
    if args.only:
        places = {tuple(place.split(":")) for place in args.only}
        mutants = [m for m in mutants if (m.path, str(m.line)) in places or (m.path, str(m.line), str(m.column)) in places]
    if args.max is not None and args.max < len(mutants):
        mutants = sorted(random.Random(args.seed).sample(mutants, args.max), key=lambda m: (m.path, m.line, m.node))
    if args.list:
        for m in mutants:
            print(f"{m.path}:{m.line}:{m.column}: {m.change}    | {_source_line(m)}")
        print(f"{len(mutants)} mutants")
        return 0

    with tempfile.TemporaryDirectory(prefix="camtip-mutants-") as scratch:
        roots: Queue[Path] = Queue()
        for k in range(max(args.jobs, 1)):
            roots.put(_copy_tree(Path(scratch) / f"worker{k}"))
        reference = roots.get()
        status, seconds, tail = _run_tests(reference, args.tests, timeout=3600)
        roots.put(reference)
        if status != "survived":
            print(f"the unmutated tests do not pass ({tail}): nothing to measure", file=sys.stderr)
            return 1
        timeout = args.timeout if args.timeout is not None else max(3 * seconds, 30.0)
        print(f"{len(mutants)} mutants; unmutated run {seconds:.1f} s, timeout {timeout:.0f} s per mutant; "
              f"tests: {' '.join(args.tests)}", flush=True)

        def work(mutant: Mutant) -> Outcome:
            root = roots.get()
            try:
                outcome = run_mutant(mutant, root, args.tests, timeout)
            finally:
                roots.put(root)
            print(f"  {outcome.status:<8} {outcome.seconds:5.1f} s  {mutant.path}:{mutant.line}:{mutant.column}: "
                  f"{mutant.change}",
                  flush=True)
            return outcome

        start = time.perf_counter()
        with ThreadPoolExecutor(max_workers=max(args.jobs, 1)) as pool:
            outcomes = list(pool.map(work, mutants))
    invalid = [o for o in outcomes if o.status == "invalid"]
    outcomes = [o for o in outcomes if o.status != "invalid"]
    print()
    print(_table(outcomes))
    if invalid:
        print(f"({len(invalid)} mutants did not compile and are not counted)")
    print(f"\n{time.perf_counter() - start:.0f} s in all")
    survivors = [o.mutant for o in outcomes if o.status == "survived"]
    if survivors:
        print("\nsurvivors:")
        for m in survivors:
            print(f"  {m.path}:{m.line}:{m.column}: {m.change}    | {_source_line(m)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
