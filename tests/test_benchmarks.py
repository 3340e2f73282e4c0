"""benchmarks/: every script is described in benchmarks/README.md, results apart."""

from __future__ import annotations

import re
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def test_every_script_has_its_row_and_results_live_apart():
    text = (BENCH / "README.md").read_text(encoding="utf-8")
    rows = set(re.findall(r"^\| `([a-z_]+\.py)` \|", text, re.M))
    scripts = {p.name for p in BENCH.glob("*.py")}
    assert rows == scripts, (f"without a row: {sorted(scripts - rows)}; "
                             f"a row without a script: {sorted(rows - scripts)}")
    for name in scripts:    # each row names the command that regenerates the result
        assert f"python benchmarks/{name}" in text, name
    assert [p.name for p in BENCH.iterdir() if p.is_file() and p.suffix not in (".py", ".md")] == []
