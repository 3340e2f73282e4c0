"""The operating envelope of the engine twin: prints the table of docs/engine.md ('Envelope').

    python benchmarks/envelope.py [--duration-s 24] [--seed 7] [--json FILE]

Both vehicles x both tire modes over every shipped terrain preset and ISO 8608 A-E
at 2, 5, 10 and 15 km/h (skidder.bridge.studies.envelope_sweep).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


def main(argv=None) -> int:
    from skidder.bridge.studies import envelope_sweep, envelope_table

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration-s", type=float, default=24.0)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = envelope_sweep(duration_s=a.duration_s, seed=a.seed)
    print(envelope_table(rows))
    print(f"\n{2 * len(rows)} runs, {a.duration_s:g} s analysed each, seed {a.seed}, "
          f"{time.perf_counter() - t0:.0f} s wall")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
