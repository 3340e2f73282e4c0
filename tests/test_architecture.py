"""The rooms and the arrows between them (docs/architecture.md), read from the source.

Every import statement of every module is parsed (top level and inside functions:
a lazy import is still a dependency) and resolved to the room it points at. A
wrong arrow fails with the file, the line and the rule it breaks.
"""

from __future__ import annotations

import ast
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

import skidder.analytic
import skidder.bridge
import skidder.viz

REPO = Path(__file__).resolve().parents[1]
FOLDERS = {"analytic": "skidder.analytic", "viz": "skidder.viz", "bridge": "skidder.bridge",
           "mjcf": "skidder.mjcf"}


def _module_name(path: Path) -> str:
    rel = path.relative_to(REPO).with_suffix("")
    parts = list(rel.parts)
    parts[0] = FOLDERS[parts[0]]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in a file, relative ones resolved."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    # imports under `if TYPE_CHECKING:` name a type for annotations, not a run-time arrow
    typing_only = {id(n) for block in ast.walk(tree) if isinstance(block, ast.If)
                   and isinstance(block.test, ast.Name) and block.test.id == "TYPE_CHECKING"
                   for stmt in block.body for n in ast.walk(stmt)}
    out = []
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = importlib.util.resolve_name("." * node.level + (node.module or ""), package) \
                if node.level else node.module
            out.append((node.lineno, base))
            # `from skidder.bridge import engine` imports the room skidder.bridge.engine
            out += [(node.lineno, f"{base}.{a.name}") for a in node.names
                    if f"{base}.{a.name}".startswith("skidder.")]
    return out


def _sources():
    for folder in FOLDERS:
        yield from sorted((REPO / folder).rglob("*.py"))


SOURCES = list(_sources())


def _room(module: str) -> str:
    """skidder.bridge.engine._mjcf -> skidder.bridge.engine; skidder.analytic._x -> skidder.analytic."""
    parts = module.split(".")
    if parts[:2] == ["skidder", "bridge"] and len(parts) > 2 and not parts[2].startswith("_"):
        return ".".join(parts[:3])
    return ".".join(parts[:2]) if parts[0] == "skidder" else parts[0]


# room -> rooms (and third-party top-level packages) it must not import
FORBIDDEN = {
    "skidder.analytic": {"mujoco", "matplotlib", "meshcat", "trimesh", "tornado", "skidder.viz",
                         "skidder.bridge", "skidder.mjcf"},
    "skidder.viz": {"mujoco", "skidder.bridge"},
    "skidder.bridge.io": {"mujoco", "matplotlib", "skidder.viz"} | {
        f"skidder.bridge.{r}" for r in ("scenario", "terrain", "engine", "compare", "studies",
                                        "display", "cli")},
    "skidder.bridge.scenario": {"mujoco", "skidder.viz"} | {
        f"skidder.bridge.{r}" for r in ("terrain", "engine", "compare", "studies", "display", "cli")},
    "skidder.bridge.terrain": {"mujoco", "skidder.viz"} | {
        f"skidder.bridge.{r}" for r in ("engine", "compare", "studies", "display", "cli")},
    "skidder.bridge.engine": {"skidder.viz"} | {
        f"skidder.bridge.{r}" for r in ("compare", "studies", "display", "cli")},
    "skidder.bridge.compare": {"mujoco", "skidder.viz"} | {
        f"skidder.bridge.{r}" for r in ("engine", "studies", "display", "cli")},
    "skidder.bridge.studies": {"skidder.viz", "skidder.bridge.display", "skidder.bridge.cli"},
    "skidder.bridge.display": {"mujoco", "skidder.bridge.studies", "skidder.bridge.campaign",
                               "skidder.bridge.cli", "skidder.bridge.explorer"},
    # the campaign runner ships Scenarios and reads results; figures are display's
    "skidder.bridge.campaign": {"skidder.viz", "matplotlib", "skidder.bridge.explorer"} | {
        f"skidder.bridge.{r}" for r in ("terrain", "engine", "compare", "display", "cli")},
}
# the explorer is a front end beside the command line: only the command line imports it
FRONT_ENDS = ("skidder.bridge.cli", "skidder.bridge.explorer")


def _violations():
    bad = []
    for path in SOURCES:
        me = _room(_module_name(path))
        for line, target in _imports(path):
            there = _room(target)
            where = f"{path.relative_to(REPO)}:{line}"
            if there == "skidder.bridge.cli" and me != "skidder.bridge.cli":
                bad.append(f"{where}: {me} imports the command line ({target}); nothing may")
            if there == "skidder.bridge.explorer" and me not in FRONT_ENDS:
                bad.append(f"{where}: {me} imports the explorer ({target}); only the CLI may")
            top = target.split(".")[0]      # third parties by their top-level package
            for f in FORBIDDEN.get(me, ()):
                if top == f or there == f or there.startswith(f + "."):
                    bad.append(f"{where}: {me} imports {target}, which it must not ({f})")
    return bad


def test_every_arrow_points_the_right_way():
    assert _violations() == []


def test_the_checker_sees_a_wrong_arrow(tmp_path, monkeypatch):
    # a planted violation must be found: analytic reaching up into the engine
    planted = REPO / "analytic" / "_planted_for_test.py"
    monkeypatch.setattr(sys.modules[__name__], "SOURCES", SOURCES + [planted])
    original = Path.read_text

    def fake_read(self, *a, **k):
        if self == planted:
            return "def f():\n    from skidder.bridge.engine import build\n"
        return original(self, *a, **k)

    monkeypatch.setattr(Path, "read_text", fake_read)
    found = _violations()
    assert found == ["analytic/_planted_for_test.py:2: skidder.analytic imports "
                     "skidder.bridge.engine, which it must not (skidder.bridge)",
                     "analytic/_planted_for_test.py:2: skidder.analytic imports "
                     "skidder.bridge.engine.build, which it must not (skidder.bridge)"]


def test_every_source_file_belongs_to_a_room():
    rooms = {_room(_module_name(p)) for p in SOURCES}
    assert rooms == {"skidder.analytic", "skidder.viz", "skidder.mjcf", "skidder.bridge"} | {
        f"skidder.bridge.{r}" for r in ("io", "scenario", "terrain", "engine", "compare",
                                        "studies", "campaign", "display", "explorer", "cli")}


@pytest.mark.parametrize("command", [["modes"], ["response"], ["--help"], ["campaign", "--help"],
                                     ["terrain", "--help"]],
                         ids=" ".join)
def test_analysis_commands_do_not_load_the_engine(command):
    code = ("import sys\nfrom skidder.bridge.cli import main\n"
            f"try:\n    main({command!r})\nexcept SystemExit:\n    pass\n"
            "print('MUJOCO', 'mujoco' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.stdout.strip().splitlines()[-1] == "MUJOCO False", r.stderr[-2000:]


@pytest.mark.engine
def test_a_rollout_steps_before_scipy_signal_has_loaded():
    """What `skidder rollout` imports up to the engine's first step does not import
    scipy.signal (~0.6 s with the scipy.stats, .integrate, .interpolate it loads): the
    analytic room and the others load it at first use (analytic.LazyModule), the engine's
    window filters on a thread of its own (docs/viewer.md, 'Where a rollout's time goes').
    A module-level `from scipy import signal` anywhere on that path fails this."""
    code = ("import sys\n"
            "import skidder.bridge.studies._twin as tw\n"
            "from skidder.bridge.cli import main\n"
            "def first_step(*a, **k):\n"
            "    print('LOADED', sorted(m for m in ('scipy.signal', 'scipy.stats', 'scipy.optimize',"
            " 'scipy.integrate', 'matplotlib', 'meshcat') if m in sys.modules))\n"
            "    raise SystemExit(0)\n"
            "tw.simulate = first_step\n"
            "main(['rollout', '--out', sys.argv[1], '--force', '--duration-s', '20'])\n")
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        r = subprocess.run([sys.executable, "-c", code, d], capture_output=True, text=True,
                           timeout=120)
    assert r.stdout.strip().splitlines()[-1] == "LOADED []", (r.stdout[-1000:], r.stderr[-2000:])


def test_the_package_is_installed_not_read_from_the_checkout():
    # `skidder` is a namespace package mapped onto the user's folders; no generic
    # top-level `analytic`, `bridge`, `viz` or `mjcf` is importable from site-packages
    import site
    for top in ("analytic", "bridge", "viz", "mjcf"):
        for d in site.getsitepackages():
            assert not (Path(d) / top).exists(), f"{d}/{top} installed at the top level"
    # and a generic top-level name is not what the package answers to: if one imports
    # at all, it is the checkout's folder on the current directory, not an install
    for top in ("analytic", "bridge", "viz"):
        spec = importlib.util.find_spec(top)
        assert spec is None or Path(spec.origin).resolve().parent.parent == REPO, spec


@pytest.mark.parametrize("package", ["skidder.analytic", "skidder.viz", "skidder.bridge.io",
                                     "skidder.bridge.scenario", "skidder.bridge.terrain",
                                     "skidder.bridge.engine", "skidder.bridge.compare",
                                     "skidder.bridge.studies", "skidder.bridge.campaign",
                                     "skidder.bridge.display"])
def test_public_names_are_listed_and_exist(package):
    mod = importlib.import_module(package)
    assert mod.__all__, f"{package} lists no public names"
    assert len(set(mod.__all__)) == len(mod.__all__), "a name listed twice"
    missing = [n for n in mod.__all__ if not hasattr(mod, n)]
    assert missing == []
    assert not [n for n in mod.__all__ if n.startswith("_")]


def test_one_error_family():
    # every error class of ours derives from SkidderError (a ValueError)
    base = skidder.analytic.SkidderError
    assert issubclass(base, ValueError)
    found = []
    for package in ("skidder.analytic", "skidder.viz", "skidder.bridge.io", "skidder.bridge.scenario",
                    "skidder.bridge.terrain", "skidder.bridge.engine", "skidder.bridge.compare",
                    "skidder.bridge.studies", "skidder.bridge.display"):
        mod = importlib.import_module(package)
        for n in mod.__all__:
            obj = getattr(mod, n)
            if isinstance(obj, type) and issubclass(obj, Exception):
                found.append(obj)
                assert issubclass(obj, base), f"{package}.{n} is not a SkidderError"
    assert len(found) >= 12


def test_the_cli_decides_by_type_not_by_module_or_message():
    # no `str(exc)` tests, no module-name checks in the command line
    for path in (REPO / "bridge" / "cli").rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert "__module__" not in text, path
        assert "in str(exc)" not in text, path


def test_no_two_paths_differ_only_in_case():
    files = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True,
                           check=True).stdout.splitlines()
    seen = {}
    for f in files:
        for i in range(1, len(Path(f).parts) + 1):
            p = "/".join(Path(f).parts[:i])
            seen.setdefault(p.lower(), set()).add(p)
    clashes = {k: v for k, v in seen.items() if len(v) > 1}
    assert clashes == {}
