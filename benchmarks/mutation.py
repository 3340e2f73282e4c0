"""Mutation score of the numerics core: one-line bugs, applied one at a time.

Run by hand (not part of CI)::

    python benchmarks/mutation.py                       # seeded sample (120, seed 13), all targets
    python benchmarks/mutation.py --sample 0            # every mutant (hours on 2 cores)
    python benchmarks/mutation.py --only analytic/_exposure.py:12,analytic/_welch.py:3
    python benchmarks/mutation.py --list                # the mutants, no test runs

Why not mutmut: mutmut 3 copies the sources into ``mutants/`` and relies on the
tests importing that copy; this project installs editable under one namespace,
``skidder.*``, mapped onto the folders ``analytic/``, ``bridge/``, ``viz/``
(setuptools ``package-dir``), so the tests import the checkout through the
editable finder and never see mutmut's copy, and its trampolines rename every
function (which breaks ``dataclasses`` and ``functools.lru_cache`` users here).
This script is the small, explicit replacement the trade allows:

* operators (classic, as mutmut's): arithmetic swaps (+ -, * /, ** *, // /),
  comparison swaps (< <=, > >=, == !=, < >), boolean and/or, unary minus removed,
  numeric constants changed (0 -> 1, 1 -> 2, x -> x + 1, x -> 2 x), the ISO
  weighting names swapped ("Wd" -> "We" ...), ``True``/``False`` flipped, and
  statements removed (an assignment's value replaced by ``None``; an
  expression/augmented assignment replaced by ``pass``);
* not mutated: docstrings, the text of messages (f-strings), ``raise`` statements
  and type annotations: they change no number a user acts on;
* each mutant is applied to a private copy of the repository (``--workdir``),
  which a ``PYTHONPATH`` shadow of the namespace (``skidder/analytic`` ->
  the copy's ``analytic/`` ...) puts in front of the editable install; the
  script checks that the copy, not the checkout, is what the tests import;
* the tests: the fast tests (``-m "not slow"``) of the files that exercise the
  module (``TEST_FILES``), ``-x``, a timeout (a hung mutant counts as killed);
* sampling: ``--sample N`` mutants drawn with ``random.Random(seed)`` from the
  whole pool, stratified by file in proportion to its mutant count.

Results go to ``--out`` (JSON lines, one per mutant; default benchmarks/results/, named
by the run) so its survivors can be re-run (``--rerun FILE``); docs/testing.md lists
the survivors of the recorded runs (benchmarks/results/mutation-*.jsonl).
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Module -> the test files whose fast tests run against its mutants.
TEST_FILES = {
    "analytic/_models.py": ["tests/test_models.py", "tests/test_response.py",
                            "tests/test_ride_values.py", "tests/test_sensitivity.py"],
    "analytic/_iso2631.py": ["tests/test_iso2631_values.py", "tests/test_iso2631.py",
                             "tests/test_exposure_values.py", "tests/test_records.py"],
    "analytic/_exposure.py": ["tests/test_exposure_values.py", "tests/test_records.py",
                              "tests/test_cli_numbers.py"],
    "analytic/_welch.py": ["tests/test_exposure_values.py", "tests/test_records.py",
                           "tests/test_identify.py"],
    "analytic/_identify.py": ["tests/test_identify_values.py", "tests/test_identify.py",
                              "tests/test_cli_numbers.py"],
    "bridge/terrain/_heightfield.py": ["tests/test_heightfield_values.py",
                                       "tests/test_heightfield.py"],
    "analytic/_batch.py": ["tests/test_ride_values.py", "tests/test_sensitivity.py",
                           "tests/test_optimize.py"],
}
ROOMS = ("analytic", "bridge", "viz", "mjcf")
WEIGHTING_SWAP = {"Wk": "Wd", "Wd": "We", "We": "Wd", "Wc": "Wd", "Wj": "Wk", "Wf": "Wk"}
ARITH = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult,
         ast.Pow: ast.Mult, ast.FloorDiv: ast.Div, ast.Mod: ast.FloorDiv,
         ast.MatMult: ast.Mult}
COMPARE = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt,
           ast.Eq: ast.NotEq, ast.NotEq: ast.Eq, ast.Is: ast.IsNot, ast.IsNot: ast.Is,
           ast.In: ast.NotIn, ast.NotIn: ast.In}


@dataclass(frozen=True)
class Mutant:
    file: str
    index: int          # position in the file's list (stable for a given source)
    line: int
    op: str
    before: str
    after: str
    start: tuple[int, int]
    end: tuple[int, int]

    @property
    def key(self) -> str:
        return f"{self.file}:{self.index}"


def _skip_nodes(tree: ast.AST) -> set[int]:
    """ids of nodes not to mutate: docstrings, f-strings, raise statements, annotations."""
    skip = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(getattr(body[0], "value", None), ast.Constant) \
                and isinstance(body[0].value.value, str):
            skip.update(id(n) for n in ast.walk(body[0]))
        if isinstance(node, (ast.JoinedStr, ast.Raise)):
            skip.update(id(n) for n in ast.walk(node))
        for ann in (getattr(node, "annotation", None), getattr(node, "returns", None)):
            if ann is not None:
                skip.update(id(n) for n in ast.walk(ann))
    return skip


def _variants(node: ast.AST):
    """(op name, replacement node) for every mutation of one node."""
    if isinstance(node, ast.BinOp) and type(node.op) in ARITH:
        new = ast.BinOp(node.left, ARITH[type(node.op)](), node.right)
        yield f"{type(node.op).__name__}->{ARITH[type(node.op)].__name__}", new
    elif isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in COMPARE:
        op = type(node.ops[0])
        yield f"{op.__name__}->{COMPARE[op].__name__}", ast.Compare(node.left, [COMPARE[op]()],
                                                                   node.comparators)
        if op in (ast.Lt, ast.Gt):
            flip = ast.Gt if op is ast.Lt else ast.Lt
            yield f"{op.__name__}->{flip.__name__}", ast.Compare(node.left, [flip()],
                                                                 node.comparators)
    elif isinstance(node, ast.BoolOp):
        other = ast.Or if isinstance(node.op, ast.And) else ast.And
        yield f"{type(node.op).__name__}->{other.__name__}", ast.BoolOp(other(), node.values)
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.Not)):
        yield f"drop {type(node.op).__name__}", node.operand
    elif isinstance(node, ast.Constant):
        v = node.value
        if isinstance(v, bool):
            yield "flip bool", ast.Constant(not v)
        elif isinstance(v, (int, float)):
            if v == 0:
                yield "0->1", ast.Constant(type(v)(1))
            elif v == 1:
                yield "1->2", ast.Constant(type(v)(2))
            elif isinstance(v, int):
                yield "n->n+1", ast.Constant(v + 1)
            else:
                yield "x->2x", ast.Constant(2 * v)
        elif isinstance(v, str) and v in WEIGHTING_SWAP:
            yield "weighting swap", ast.Constant(WEIGHTING_SWAP[v])


def _statement_variants(node: ast.stmt):
    if isinstance(node, ast.Assign) and not (isinstance(node.value, ast.Constant)
                                             and node.value.value is None):
        yield "assign None", ast.Assign(node.targets, ast.Constant(None))
    elif isinstance(node, ast.AugAssign):
        yield "drop statement", ast.Pass()
    elif isinstance(node, ast.Expr) and isinstance(node.value, ast.Call):
        yield "drop statement", ast.Pass()


def _candidates(rel: str, source: str) -> list[tuple[Mutant, str]]:
    """Every mutant of a file with its full (possibly multi-line) replacement text."""
    tree = ast.parse(source)
    skip = _skip_nodes(tree)
    found = []
    for node in ast.walk(tree):
        if id(node) in skip or not hasattr(node, "lineno"):
            continue
        gen = _statement_variants(node) if isinstance(node, ast.stmt) else _variants(node)
        for op, new in gen:
            ast.copy_location(new, node)
            after = ast.unparse(ast.fix_missing_locations(new))
            if isinstance(node, ast.expr):
                after = f"({after})"
            before = ast.get_source_segment(source, node) or ""
            found.append((Mutant(rel, 0, node.lineno, op, before.splitlines()[0][:80],
                                 after.splitlines()[0][:80], (node.lineno, node.col_offset),
                                 (node.end_lineno, node.end_col_offset)), after))
    found.sort(key=lambda t: (t[0].start, t[0].end, t[0].op))
    return [(Mutant(**{**asdict(m), "index": i}), after) for i, (m, after) in enumerate(found)]


def mutants_of(rel: str, source: str) -> list[Mutant]:
    return [m for m, _ in _candidates(rel, source)]


def apply(source: str, m: Mutant) -> str:
    """The source with mutant ``m`` applied (its replacement recomputed from the AST)."""
    replacement = dict((c.index, r) for c, r in _candidates(m.file, source))[m.index]
    lines = source.splitlines(keepends=True)
    offs = [0]
    for ln in lines:
        offs.append(offs[-1] + len(ln.encode()))
    raw = source.encode()
    a = offs[m.start[0] - 1] + m.start[1]
    b = offs[m.end[0] - 1] + m.end[1]
    return (raw[:a] + replacement.encode() + raw[b:]).decode()


def sample(pool: list[Mutant], n: int, seed: int) -> list[Mutant]:
    if n <= 0 or n >= len(pool):
        return pool
    rng = random.Random(seed)
    by_file: dict[str, list[Mutant]] = {}
    for m in pool:
        by_file.setdefault(m.file, []).append(m)
    out = []
    for f, ms in by_file.items():
        k = max(1, round(n * len(ms) / len(pool)))
        out.extend(rng.sample(ms, min(k, len(ms))))
    return sorted(out, key=lambda m: (m.file, m.index))


def prepare_workdir(workdir: Path, rev: str | None) -> dict:
    """A copy of the repository (the working tree, or git revision ``rev``: the tests
    of an older commit against the same sources) and a PYTHONPATH shadow of the
    skidder namespace."""
    repo = workdir / "repo"
    if repo.exists():
        shutil.rmtree(repo)
    if rev is None:
        shutil.copytree(ROOT, repo, ignore=shutil.ignore_patterns(
            ".git", ".venv", "mutants", "__pycache__", "*.egg-info", ".pytest_cache"))
    else:
        repo.mkdir(parents=True)
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], capture_output=True,
                                 check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(repo)], input=archive, check=True)
    shadow = workdir / "shadow" / "skidder"
    if shadow.parent.exists():
        shutil.rmtree(shadow.parent)
    shadow.mkdir(parents=True)
    for room in ROOMS:
        (shadow / room).symlink_to(repo / room)
    env = dict(os.environ, PYTHONPATH=str(shadow.parent), PYTHONDONTWRITEBYTECODE="1")
    probe = subprocess.run([sys.executable, "-c", "import skidder.analytic as a; print(a.__file__)"],
                           cwd=repo, env=env, capture_output=True, text=True, check=True)
    if not probe.stdout.strip().startswith(str(shadow)):
        raise SystemExit(f"the copy is not what gets imported: {probe.stdout.strip()}")
    return {"repo": repo, "env": env}


def run_tests(ctx, files, timeout_s) -> tuple[str, float]:
    present = [f for f in files if (ctx["repo"] / f).exists()]
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-m", "not slow", "-p", "no:cacheprovider",
           "--no-header", "-o", "addopts=--strict-markers", *present]
    t0 = time.monotonic()
    try:
        r = subprocess.run(cmd, cwd=ctx["repo"], env=ctx["env"], capture_output=True, text=True,
                           timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return "timeout", time.monotonic() - t0
    # 0: all passed (survived); 1: a test failed (killed); 2-4: collection/usage error (killed:
    # the mutant broke the import)
    return ("survived" if r.returncode == 0 else "killed"), time.monotonic() - t0


def default_out(args) -> Path:
    """benchmarks/results/, named by what the run measures. The recorded results that
    docs/testing.md cites carry the commit or merge they mutated in their names, so a
    run with the default does not replace them."""
    if args.only:
        what = "only"
    elif args.rerun:
        what = f"{Path(args.rerun).stem.removeprefix('mutation-')}-survivors-rerun"
    else:
        what = f"seed{args.seed}-sample{args.sample or 'all'}"
    return ROOT / "benchmarks" / "results" / f"mutation-{what}.jsonl"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--targets", nargs="*", default=list(TEST_FILES))
    ap.add_argument("--sample", type=int, default=120, help="mutants to draw (0: all)")
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--timeout", type=float, default=240.0, help="per mutant, s")
    ap.add_argument("--out", default=None,
                    help="results file (default: benchmarks/results/, named by the run: "
                    "mutation-seed13-sample120.jsonl, mutation-<file>-survivors-rerun.jsonl, "
                    "mutation-only.jsonl)")
    ap.add_argument("--rerun", help="a results file: re-run only its survivors")
    ap.add_argument("--only", help="comma-separated file:index keys")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--workdir", default=None)
    ap.add_argument("--rev", default=None,
                    help="run the tests of this git revision (default: the working tree)")
    args = ap.parse_args(argv)

    workdir = Path(args.workdir or tempfile.mkdtemp(prefix="skidder-mut-"))
    ctx = prepare_workdir(workdir, args.rev)
    pool = []
    for rel in args.targets:
        pool.extend(mutants_of(rel, (ctx["repo"] / rel).read_text()))
    if args.only:
        keys = set(args.only.split(","))
        chosen = [m for m in pool if m.key in keys]
    elif args.rerun:
        keys = {r["key"] for r in map(json.loads, Path(args.rerun).read_text().splitlines())
                if r["status"] == "survived"}
        chosen = [m for m in pool if m.key in keys]
    else:
        chosen = sample(pool, args.sample, args.seed)
    print(f"{len(pool)} mutants in {len(args.targets)} files; running {len(chosen)}"
          f" (sample={args.sample}, seed={args.seed}, tests of {args.rev or 'the working tree'})",
          flush=True)
    if args.list:
        for m in chosen:
            print(f"{m.key:40s} L{m.line:<4d} {m.op:16s} {m.before!r} -> {m.after!r}")
        return 0

    status, dt = run_tests(ctx, sorted({f for fs in TEST_FILES.values() for f in fs}),
                           args.timeout * 4)
    if status != "survived":
        raise SystemExit(f"the unmutated tests do not pass ({status}); fix that first")
    print(f"baseline passes in {dt:.0f} s", flush=True)
    out = Path(args.out) if args.out else default_out(args)
    out.parent.mkdir(parents=True, exist_ok=True)
    counts = {"killed": 0, "survived": 0, "timeout": 0}
    t_start = time.monotonic()
    with out.open("w") as fh:
        for i, m in enumerate(chosen, 1):
            target = ctx["repo"] / m.file
            original = target.read_text()
            target.write_text(apply(original, m))
            try:
                st, dt = run_tests(ctx, TEST_FILES[m.file], args.timeout)
            finally:
                target.write_text(original)
            counts[st] += 1
            rec = {"key": m.key, "line": m.line, "op": m.op, "before": m.before,
                   "after": m.after, "status": st, "seconds": round(dt, 1)}
            fh.write(json.dumps(rec) + "\n")
            fh.flush()
            print(f"[{i}/{len(chosen)}] {st:8s} {dt:5.0f}s {m.key} L{m.line} {m.op}: "
                  f"{m.before!r} -> {m.after!r}", flush=True)
    n = len(chosen)
    killed = counts["killed"] + counts["timeout"]
    print(f"\n{killed}/{n} killed ({100 * killed / max(n, 1):.1f} %), "
          f"{counts['survived']} survived, {counts['timeout']} timeouts, "
          f"{time.monotonic() - t_start:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
