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
import os
import stat
import uuid
from pathlib import Path

from skidder.analytic import quoted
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


def _parquet(path: Path, what: str):
    """A Parquet file's table, or one line naming the file: a folder, a FIFO, an empty,
    truncated or foreign file is refused, not read (a folder would read as 0 rows)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    shown = quoted(str(path), tail=True)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise OutputError(f"{shown}: no {what} (run the campaign first)") from None
    except OSError as exc:
        raise OutputError(f"{shown}: cannot read it ({exc.strerror})") from None
    if not stat.S_ISREG(mode):
        kind = "a folder" if stat.S_ISDIR(mode) else "not a regular file"
        raise OutputError(f"{shown}: is {kind}; expected a {what} (a Parquet file)")
    try:
        return pq.read_table(path)
    except (pa.ArrowException, OSError, ValueError) as exc:   # empty, truncated, not Parquet
        raise OutputError(f"{shown}: not a readable {what} ({type(exc).__name__}: "
                          f"{quoted(str(exc), 60)[1:-1]})") from None


def _check_columns(table, path: Path, columns, what: str, *, exact: bool) -> None:
    names = set(table.schema.names)
    missing = [c for c in columns if c not in names]
    extra = sorted(names - set(columns)) if exact else []
    if missing or extra or "key" in columns and str(table.schema.field("key").type) != "string":
        said = (f"missing {', '.join(missing[:3])}{' ...' if len(missing) > 3 else ''}" if missing
                else f"unknown {', '.join(extra[:3])}{' ...' if len(extra) > 3 else ''}" if extra
                else "key is not text")
        raise OutputError(f"{quoted(str(path), tail=True)}: not a {what} of this version ({said}); move it "
                          "out of the folder")


def read_results(out: Path, columns=None, *, optional=()) -> dict[str, dict]:
    """Every finished result under ``out``, by scenario key (the first part in name order wins
    where a key was written twice, e.g. by a campaign killed after writing).

    ``columns``: the columns a part must have, exactly (`_runner.result_columns`); a part of
    another schema is refused with its name, not read. ``optional``: columns of ``columns``
    that a part written before them may lack (the seat's); its rows get None there."""
    found: dict[str, dict] = {}
    folder = Path(out) / RESULTS_DIR
    if not folder.is_dir():
        return found
    for part in sorted(folder.glob("part-*.parquet")):
        table = _parquet(part, "campaign result part")
        if columns is not None:
            names = set(table.schema.names)
            need = [c for c in columns if c not in optional or c in names]
            _check_columns(table, part, need, "campaign result part", exact=True)
        for r in table.to_pylist():
            for c in optional:
                r.setdefault(c, None)
            found.setdefault(r["key"], r)
    return found


def write_table(out: Path, rows: list[dict]) -> Path:
    """The whole table (rows in the campaign's order), atomically."""
    return write_atomic(Path(out) / TABLE_NAME, _bytes(rows))


def read_table(path: Path, columns=None) -> list[dict]:
    """Rows of a campaign table (``OUT`` or ``OUT/campaign.parquet``); ``columns``, if given,
    must all be there (a foreign Parquet file is refused, naming it)."""
    path = Path(path)
    if path.is_dir() and path.name != TABLE_NAME:
        path = path / TABLE_NAME
    table = _parquet(path, "campaign table")
    if columns is not None:
        _check_columns(table, path, columns, "campaign table", exact=False)
    return table.to_pylist()
