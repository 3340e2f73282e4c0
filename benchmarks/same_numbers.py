"""Same seeds, same numbers: every JSON leaf of the analysis commands, before and after a change.

``capture DIR --skidder PATH`` runs, with the ``skidder`` executable of one install,
`modes`, `response`, `reproduce`, `sensitivity` (13-DOF and 3-DOF where they take
``--model``), a 60 s `rollout` (both tire modes) and a four-run campaign, and writes
each command's JSON (the campaign's Parquet table as rows) into DIR. ``compare A B``
walks the two captures leaf by leaf and prints every leaf that differs, with its
relative size, and the leaves present on one side only. Timings, paths and
versions are listed apart (they differ between any two runs).

    python benchmarks/same_numbers.py capture before --skidder /path/to/old/venv/bin/skidder
    python benchmarks/same_numbers.py capture after --skidder .venv/bin/skidder
    python benchmarks/same_numbers.py compare before after
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

COMMANDS = {
    "modes-13dof": ["modes", "--json"],
    "modes-3dof": ["modes", "--model", "3dof", "--json"],
    "response-13dof": ["response", "--json"],
    "response-3dof": ["response", "--model", "3dof", "--json"],
    "response-pasture-10": ["response", "--terrain", "pasture", "--speed-kmh", "10", "--json"],
    "reproduce": ["reproduce", "--json"],
    "sensitivity": ["sensitivity", "--json"],
    "rollout-60s": ["rollout", "--duration-s", "60", "--json"],
    "rollout-3dof-60s": ["rollout", "--model", "3dof", "--duration-s", "60", "--json"],
}

CAMPAIGN = """\
terrains = ["forestry", "pasture"]

[campaign]
name = "same-numbers"
seed = 7
duration_s = 24.0
speeds_kmh = [5.0]
seeds = 2
vehicles = ["13dof"]
tires = ["both"]
track_model = "paper"
"""

# leaves that differ between any two runs of the same code
VOLATILE = ("wall", "time_s_per", "elapsed", "version", "path", "out", "written", "host",
            "steps_per_s", "created", "engine_s", "_dir", "worker")


def capture(folder: Path, skidder: str) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for name, args in COMMANDS.items():
            extra = ["--out", str(Path(tmp) / name)] if args[0] == "rollout" else []
            out = subprocess.run([skidder, *args, *extra], check=True, capture_output=True,
                                 text=True, cwd=tmp).stdout
            (folder / f"{name}.json").write_text(out)
            print(f"captured {name}", file=sys.stderr)
        spec = Path(tmp) / "c.toml"
        spec.write_text(CAMPAIGN)
        subprocess.run([skidder, "campaign", str(spec), "--out", str(Path(tmp) / "camp"),
                        "--workers", "2"], check=True, capture_output=True, text=True, cwd=tmp)
        import pyarrow.parquet as pq
        rows = pq.read_table(Path(tmp) / "camp" / "campaign.parquet").to_pylist()
        rows.sort(key=lambda r: json.dumps({k: r[k] for k in sorted(r) if "key" in k or k in
                                            ("terrain", "seed", "tires", "speed_kmh")}, default=str))
        (folder / "campaign.json").write_text(json.dumps(rows, default=str, indent=1))
        print("captured campaign", file=sys.stderr)


def _leaves(obj, prefix=""):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _leaves(v, f"{prefix}[{i}]")
    else:
        yield prefix, obj


def _load(path: Path):
    text = path.read_text()
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return {"text": text}


def compare(a: Path, b: Path) -> int:
    n_diff = 0
    for fa in sorted(a.glob("*.json")):
        fb = b / fa.name
        if not fb.exists():
            print(f"{fa.name}: only in {a}")
            continue
        la, lb = dict(_leaves(_load(fa))), dict(_leaves(_load(fb)))
        volatile = [k for k in la.keys() | lb.keys() if any(v in k.lower() for v in VOLATILE)]
        diffs = []
        for k in sorted(la.keys() & lb.keys()):
            if k in volatile:
                continue
            x, y = la[k], lb[k]
            if isinstance(x, (int, float)) and isinstance(y, (int, float)) and not isinstance(x, bool):
                if x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y)):
                    continue
                rel = abs(y - x) / max(abs(x), abs(y), 1e-300)
                diffs.append(f"  {k}: {x!r} -> {y!r} (rel {rel:.2e})")
            elif x != y:
                diffs.append(f"  {k}: {str(x)[:60]!r} -> {str(y)[:60]!r}")
        only = sorted((la.keys() ^ lb.keys()) - set(volatile))
        print(f"{fa.name}: {len(la)} leaves, {len(diffs)} differ, {len(only)} on one side only, "
              f"{len(volatile)} volatile")
        for line in diffs[:200]:
            print(line)
        for k in only[:50]:
            print(f"  only in {'A' if k in la else 'B'}: {k}")
        n_diff += len(diffs) + len(only)
    return 0 if n_diff == 0 else 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("capture")
    c.add_argument("folder", type=Path)
    c.add_argument("--skidder", default="skidder", help="the skidder executable of the install")
    d = sub.add_parser("compare")
    d.add_argument("a", type=Path)
    d.add_argument("b", type=Path)
    a = ap.parse_args(argv)
    if a.cmd == "capture":
        capture(a.folder, a.skidder)
        return 0
    return compare(a.a, a.b)


if __name__ == "__main__":
    sys.exit(main())
