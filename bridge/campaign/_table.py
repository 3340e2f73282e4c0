"""The campaign's tidy table: one row per run, written as Parquet in completed batches.

Results land in ``OUT/results/part-*.parquet``, one file per completed batch, each
written whole or not at all (`skidder.bridge.io.write_atomic`). A result is keyed by
its `Scenario.key`: a rerun reads the parts, skips those keys, and the final table
``OUT/campaign.parquet`` joins the campaign's runs (their labels, in their fixed
order) with the results, so an interrupted-and-resumed campaign and an uninterrupted
one give the same table. Only `TIMING_COLUMNS` (what the machine measured, not what
the model says) differ between two such tables.
"""

from __future__ import annotations

import io
import uuid
from pathlib import Path

from skidder.bridge.io import OutputError, write_atomic

__all__ = ["TIMING_COLUMNS", "write_batch", "read_results", "write_table", "read_table",
           "RESULTS_DIR", "TABLE_NAME"]

RESULTS_DIR = "results"
TABLE_NAME = "campaign.parquet"
# measured on the machine that ran the row: they differ from run to run
TIMING_COLUMNS = ("wall_s", "engine_s", "steps_per_s", "worker")


def _bytes(rows: list[dict]) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pylist(rows), buf)
    return buf.getvalue()


def write_batch(out: Path, rows: list[dict]) -> Path | None:
    """One completed batch of result rows as one Parquet file (atomic); None if empty."""
    if not rows:
        return None
    first = min(r["key"] for r in rows)
    return write_atomic(Path(out) / RESULTS_DIR / f"part-{first}-{uuid.uuid4().hex[:8]}.parquet",
                        _bytes(rows))


def read_results(out: Path) -> dict[str, dict]:
    """Every finished result under ``out``, by scenario key (the first part in name order wins
    where a key was written twice, e.g. by a campaign killed after writing)."""
    import pyarrow.parquet as pq

    found: dict[str, dict] = {}
    folder = Path(out) / RESULTS_DIR
    if not folder.is_dir():
        return found
    for part in sorted(folder.glob("part-*.parquet")):
        try:
            rows = pq.read_table(part).to_pylist()
        except Exception as exc:   # pyarrow raises several types for a foreign file
            raise OutputError(f"{part}: not a campaign result part ({type(exc).__name__})") from None
        for r in rows:
            found.setdefault(r["key"], r)
    return found


def write_table(out: Path, rows: list[dict]) -> Path:
    """The whole table (rows in the campaign's order), atomically."""
    return write_atomic(Path(out) / TABLE_NAME, _bytes(rows))


def read_table(path: Path) -> list[dict]:
    """Rows of a campaign table (``OUT`` or ``OUT/campaign.parquet``)."""
    import pyarrow.parquet as pq

    path = Path(path)
    if path.is_dir():
        path = path / TABLE_NAME
    try:
        return pq.read_table(path).to_pylist()
    except FileNotFoundError:
        raise OutputError(f"{str(path)!r}: no campaign table (run the campaign first)") from None
