"""Measured cab-accelerometer records: file formats (CSV, .npz), column maps,
instrument geometry, and the checks a record must pass.

A record holds the six cab-floor accelerometers of the paper's Fig. 5 as a
time-major array ``(n_time, 6)`` in m/s², gravity removed, in the model's frame
(x forward, y to the left, z up), columns `ACC_CHANNELS`. Motions and exposure:
`_exposure`; Welch PSDs: `_welch`.
"""

from __future__ import annotations

import io
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._errors import RecordError
from ._json import strict_json
from ._params import Params

__all__ = ["ACC_CHANNELS", "TIME_COLUMN", "UNITS", "Geometry", "geometry_from_params",
           "load_geometry", "ColumnMap", "load_column_map", "Record", "read_record",
           "record_from_array", "record_to_csv", "record_to_npz"]

G_STD = 9.80665  # m/s², standard gravity (unit "g")

#: Accelerometer columns of a record (Fig. 5), m/s², in this order.
ACC_CHANNELS = ("acc1_x", "acc2_y", "acc3_z", "acc4_z", "acc5_z", "acc6_z")
TIME_COLUMN = "time_s"
_VERTICAL = ("acc3_z", "acc4_z", "acc5_z", "acc6_z")


#: Acceleration units a record may be declared in, and their factor to m/s².
UNITS = {"m/s^2": 1.0, "m/s2": 1.0, "g": G_STD, "mm/s^2": 1e-3, "mm/s2": 1e-3}
TIME_UNITS = {"s": 1.0, "ms": 1e-3}

# Plausibility limits (docs/records.md, 'Checks'). Over minutes a cab cannot keep a
# mean vertical acceleration, and more than 0.5 g of mean fore-aft or lateral would be
# a 30 degree slope; no skidder cab sees 20 g.
MAX_ABS_MPS2 = 200.0
MAX_MEAN_Z_MPS2 = 1.0
MAX_MEAN_XY_MPS2 = 0.5 * G_STD
TIME_STEP_RTOL = 0.01   # each step within 1 % of the median step
TIME_DRIFT_STEPS = 0.5  # and no sample more than half a step off the uniform grid
FS_RTOL = 1e-3          # a stated rate and a time column must agree to 0.1 %


# --------------------------------------------------------------------------
# instrument geometry
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Geometry:
    """Instrument geometry of Fig. 5 and Eqs. (6), (7), (16), m.

    B lateral spacing of accelerometers 5 and 6; L longitudinal spacing of 3 and 5;
    seat_height the seat surface above the cab floor (h of Eq. 7); lx, ly the seat
    base ahead of and to the right of the vehicle cg (Eq. 16).
    """

    B: float
    L: float
    seat_height: float
    lx: float
    ly: float
    source: str = field(default="", compare=False)


_GEOMETRY_KIND = {"B": "pos", "L": "pos", "seat_height": "nonneg", "lx": "any", "ly": "any"}


def _check_geometry(values: Mapping, where: str) -> dict[str, float]:
    out = {}
    for key, kind in _GEOMETRY_KIND.items():
        if key not in values:
            raise RecordError(f"{where}: missing {key!r} (m); expected B, L, seat_height, lx, ly")
        v = values[key]
        if isinstance(v, Mapping):
            v = v.get("value")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise RecordError(f"{where}: {key} = {v!r} must be a finite number (m)")
        if (kind == "pos" and v <= 0) or (kind == "nonneg" and v < 0):
            raise RecordError(f"{where}: {key} = {v!r} must be {'> 0' if kind == 'pos' else '>= 0'} m")
        out[key] = float(v)
    return out


def geometry_from_params(p: Params) -> Geometry:
    """The instrument geometry recorded in a parameter set."""
    return Geometry(B=p.B, L=p.L, seat_height=p.seat_height, lx=p.lx, ly=p.ly,
                    source=f"params {p.name}")


def _read_toml(path: Path, what: str) -> dict:
    """A small TOML file, with every failure as a RecordError naming the file."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RecordError(f"{path}: {what} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordError(f"{path}: cannot read the {what}: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise RecordError(f"{path}: not valid TOML: {exc}") from None


def load_geometry(path: str | Path) -> Geometry:
    """Read a geometry TOML file: top-level B, L, seat_height, lx, ly in m.

    Each value is a number or ``{value = .., note = ".."}``; ``name`` and
    ``description`` are allowed, nothing else.
    """
    path = Path(path)
    where = str(path)
    doc = _read_toml(path, "geometry file")
    extra = set(doc) - set(_GEOMETRY_KIND) - {"name", "description"}
    if extra:
        raise RecordError(f"{where}: unknown key {sorted(extra)[0]!r}; expected B, L, "
                          "seat_height, lx, ly (m), name, description")
    return Geometry(**_check_geometry(doc, where), source=where)


# --------------------------------------------------------------------------
# column maps
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class ColumnMap:
    """How a file's columns become the six channels.

    columns maps each channel of `ACC_CHANNELS` to the file's column (or .npz key);
    time_column names the time column (None: none, give fs_hz); time_unit "s" or
    "ms"; fs_hz a stated sample rate, Hz; units maps channels to a unit of
    `UNITS`; ignore lists the file's columns that are deliberately not used.
    """

    columns: Mapping = field(default_factory=lambda: {c: c for c in ACC_CHANNELS})
    time_column: str | None = TIME_COLUMN
    time_unit: str = "s"
    fs_hz: float | None = None
    units: Mapping = field(default_factory=lambda: {c: "m/s^2" for c in ACC_CHANNELS})
    ignore: tuple[str, ...] = ()
    source: str = field(default="default", compare=False)

    def with_options(self, *, fs_hz: float | None = None, units: str | None = None) -> "ColumnMap":
        """A copy with a stated sample rate and/or one unit for every channel."""
        out = self
        if fs_hz is not None:
            _check_fs(fs_hz, "fs_hz")
            out = _replace_map(out, fs_hz=float(fs_hz))
        if units is not None:
            _check_unit(units, "units")
            out = _replace_map(out, units={c: units for c in ACC_CHANNELS})
        return out


def _replace_map(m: ColumnMap, **kw) -> ColumnMap:
    import dataclasses
    return dataclasses.replace(m, **kw)


def _check_fs(fs, where):
    if isinstance(fs, bool) or not isinstance(fs, (int, float)) or not math.isfinite(fs) or fs <= 0:
        raise RecordError(f"{where}: sample rate {fs!r} must be a finite number > 0 Hz")


def _check_unit(unit, where):
    if unit not in UNITS:
        raise RecordError(f"{where} = {unit!r}: not a known unit; expected one of "
                          f"{', '.join(UNITS)}")


def load_column_map(path: str | Path) -> ColumnMap:
    """Read a mapping TOML file (docs/records.md, 'Column maps').

    Keys: ``time_column`` (a name, or "" for none), ``time_unit`` ("s", "ms"),
    ``fs_hz``, ``unit`` (all channels), ``ignore`` (list of column names), and the
    tables ``[columns]`` (channel = "file column") and ``[units]`` (channel = unit).
    """
    path = Path(path)
    where = str(path)
    doc = _read_toml(path, "mapping file")
    allowed = {"time_column", "time_unit", "fs_hz", "unit", "ignore", "columns", "units",
               "description"}
    extra = set(doc) - allowed
    if extra:
        raise RecordError(f"{where}: unknown key {sorted(extra)[0]!r}; expected "
                          f"{', '.join(sorted(allowed))}")
    columns = {c: c for c in ACC_CHANNELS}
    raw = doc.get("columns", {})
    if not isinstance(raw, dict):
        raise RecordError(f"{where}: [columns] must be a table channel = \"column\"")
    for ch, name in raw.items():
        if ch not in ACC_CHANNELS:
            raise RecordError(f"{where}: [columns] key {ch!r} is not a channel; expected "
                              f"{', '.join(ACC_CHANNELS)}")
        if not isinstance(name, str) or not name:
            raise RecordError(f"{where}: [columns] {ch} = {name!r} must be a column name")
        columns[ch] = name
    if len(set(columns.values())) != len(columns):
        raise RecordError(f"{where}: [columns] maps two channels to one column")
    unit = doc.get("unit", "m/s^2")
    _check_unit(unit, f"{where}: unit")
    units = {c: unit for c in ACC_CHANNELS}
    raw = doc.get("units", {})
    if not isinstance(raw, dict):
        raise RecordError(f"{where}: [units] must be a table channel = \"unit\"")
    for ch, u in raw.items():
        if ch not in ACC_CHANNELS:
            raise RecordError(f"{where}: [units] key {ch!r} is not a channel; expected "
                              f"{', '.join(ACC_CHANNELS)}")
        _check_unit(u, f"{where}: [units] {ch}")
        units[ch] = u
    fs = doc.get("fs_hz")
    if fs is not None:
        _check_fs(fs, f"{where}: fs_hz")
        fs = float(fs)
    time_column = doc.get("time_column", None if fs is not None else TIME_COLUMN)
    if not isinstance(time_column, str):
        raise RecordError(f"{where}: time_column = {time_column!r} must be a name or \"\"")
    time_column = time_column or None
    if time_column is None and fs is None:
        raise RecordError(f"{where}: no time column and no fs_hz; give one of them")
    time_unit = doc.get("time_unit", "s")
    if time_unit not in TIME_UNITS:
        raise RecordError(f"{where}: time_unit = {time_unit!r}; expected one of "
                          f"{', '.join(TIME_UNITS)}")
    ignore = doc.get("ignore", [])
    if not isinstance(ignore, list) or not all(isinstance(x, str) for x in ignore):
        raise RecordError(f"{where}: ignore = {ignore!r} must be a list of column names")
    return ColumnMap(columns=columns, time_column=time_column, time_unit=time_unit, fs_hz=fs,
                     units=units, ignore=tuple(ignore), source=where)


# --------------------------------------------------------------------------
# records
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Record:
    """Six cab accelerometers, gravity removed, in the models' frame.

    Attributes
    ----------
    acc : (n_time, 6) array, m/s², columns `ACC_CHANNELS`.
    fs_hz : sample rate, Hz.
    source : where it came from (file name).
    t0_s : time of the first sample, s.
    mean_removed : per-channel means subtracted on request (m/s²), or None.
    meta : free-form provenance (e.g. the seed of a synthetic record).
    """

    acc: np.ndarray
    fs_hz: float
    source: str = "array"
    t0_s: float = 0.0
    mean_removed: dict | None = None
    meta: dict = field(default_factory=dict, compare=False)

    @property
    def n_time(self) -> int:
        return self.acc.shape[0]

    @property
    def duration_s(self) -> float:
        """n_time / fs_hz, s."""
        return self.n_time / self.fs_hz

    def channel(self, name: str) -> np.ndarray:
        """One accelerometer, (n_time,), m/s²."""
        return self.acc[:, ACC_CHANNELS.index(name)]

    def time_s(self) -> np.ndarray:
        """Sample times, (n_time,), s."""
        return self.t0_s + np.arange(self.n_time) / self.fs_hz


def _row_label(rows, i: int) -> str:
    """'row N (line L)' for a CSV, 'row N' for an array (N 1-based data row)."""
    if rows is None:
        return f"row {i + 1}"
    return f"row {i + 1} (line {rows[i]})"


def record_from_array(acc, *, fs_hz: float, source: str = "array", t0_s: float = 0.0,
                      remove_mean: bool = False, meta: Mapping | None = None,
                      _lines=None) -> Record:
    """Check six accelerometer columns and wrap them in a `Record`.

    Parameters
    ----------
    acc : (n_time, 6) array, m/s², columns `ACC_CHANNELS`, gravity removed
    fs_hz : sample rate, Hz
    source : name used in messages
    remove_mean : subtract each channel's mean (recorded in ``mean_removed``) before
        the plausibility checks, e.g. for gravity left in the vertical channels

    Raises
    ------
    RecordError
        Wrong shape, NaN or infinite samples (first row named), values beyond
        200 m/s², a vertical mean near 1 g or 1 (gravity left in, m/s² or g) or
        above 1 m/s², a horizontal mean above 0.5 g.
    """
    _check_fs(fs_hz, f"{source}: fs_hz")
    a = np.asarray(acc, dtype=float)
    if a.ndim != 2 or a.shape[1] != len(ACC_CHANNELS):
        raise RecordError(f"{source}: acc has shape {a.shape}; expected (n_time, 6) for "
                          f"{', '.join(ACC_CHANNELS)}")
    if a.shape[0] < 2:
        raise RecordError(f"{source}: {a.shape[0]} sample(s); expected a record of many")
    bad = ~np.isfinite(a)
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        n_bad = int(bad[:, j].sum())
        raise RecordError(f"{source}: column {ACC_CHANNELS[j]}, {_row_label(_lines, i)}: "
                          f"{float(a[i, j])} is not a finite number ({n_bad} such sample(s) in "
                          "the column); nothing is dropped: repair or cut the record")
    removed = None
    if remove_mean:
        means = a.mean(axis=0)
        a = a - means
        removed = {c: float(m) for c, m in zip(ACC_CHANNELS, means)}
    big = np.abs(a) > MAX_ABS_MPS2
    if big.any():
        i, j = (int(v) for v in np.argwhere(big)[0])
        raise RecordError(f"{source}: column {ACC_CHANNELS[j]}, {_row_label(_lines, i)}: "
                          f"{a[i, j]:g} m/s^2 is implausible for a cab (> {MAX_ABS_MPS2:g}); "
                          "wrong units (mm/s^2, raw counts)? declare them (--units, mapping file)")
    for j, ch in enumerate(ACC_CHANNELS):
        m = float(a[:, j].mean())
        if ch in _VERTICAL:
            if abs(abs(m) - G_STD) < 0.25 * G_STD:
                raise RecordError(
                    f"{source}: column {ch}: mean {m:.4g} m/s^2 is near g: gravity left in? "
                    "subtract it (--remove-mean) or remove it at the source")
            if abs(abs(m) - 1.0) < 0.25 and float(a[:, j].std()) < 1.0:
                raise RecordError(
                    f"{source}: column {ch}: mean {m:.4g} near 1 with std "
                    f"{float(a[:, j].std()):.3g}: a record in g with gravity left in? "
                    "declare --units g and --remove-mean")
            if abs(m) > MAX_MEAN_Z_MPS2:
                raise RecordError(
                    f"{source}: column {ch}: mean {m:.4g} m/s^2 is implausible for a "
                    f"vertical channel (|mean| > {MAX_MEAN_Z_MPS2:g}): offset or wrong units? "
                    "--remove-mean subtracts it")
        elif abs(m) > MAX_MEAN_XY_MPS2:
            raise RecordError(
                f"{source}: column {ch}: mean {m:.4g} m/s^2 is implausible (more than "
                f"0.5 g; gravity or wrong units?); --remove-mean subtracts it")
    a.setflags(write=False)
    return Record(acc=a, fs_hz=float(fs_hz), source=source, t0_s=float(t0_s),
                  mean_removed=removed, meta=dict(meta or {}))


def _time_to_fs(t: np.ndarray, where: str, lines) -> tuple[float, float]:
    """Sample rate and start time from a time column; checks it is uniform."""
    if t.size < 2:
        raise RecordError(f"{where}: {t.size} sample(s); expected a record of many")
    bad = ~np.isfinite(t)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise RecordError(f"{where}: {_row_label(lines, i)}: time {float(t[i])} is not finite")
    dt = np.diff(t)
    back = np.flatnonzero(dt <= 0)
    if back.size:
        i = int(back[0]) + 1
        raise RecordError(f"{where}: {_row_label(lines, i)}: time {t[i]:.9g} s is not after "
                          f"{t[i - 1]:.9g} s (time must increase)")
    step = float(np.median(dt))
    off = np.flatnonzero(np.abs(dt - step) > TIME_STEP_RTOL * step)
    if off.size:
        i = int(off[0]) + 1
        raise RecordError(f"{where}: {_row_label(lines, i)}: irregular time step "
                          f"{dt[i - 1]:.6g} s (median {step:.6g} s, tolerance "
                          f"{TIME_STEP_RTOL:.0%}): gaps or a resampled clock? nothing is "
                          "interpolated: resample the record or cut it")
    mean_step = float((t[-1] - t[0]) / (t.size - 1))
    drift = np.abs(t - t[0] - mean_step * np.arange(t.size))
    i = int(np.argmax(drift))
    if drift[i] > TIME_DRIFT_STEPS * mean_step:
        raise RecordError(f"{where}: {_row_label(lines, i)}: time {t[i]:.9g} s is "
                          f"{drift[i] / mean_step:.2f} steps off a uniform grid (irregular "
                          "sampling)")
    return 1.0 / mean_step, float(t[0])


def _assemble_columns(names, get, where, cmap: ColumnMap, lines, remove_mean, meta):
    """Map named columns to a Record; names is the file's column list."""
    seen = set()
    for name in names:
        if name in seen:
            raise RecordError(f"{where}: column {name!r} appears twice")
        seen.add(name)
    wanted = list(cmap.columns.values())
    for ch in ACC_CHANNELS:
        col = cmap.columns[ch]
        if col not in seen:
            hint = "" if col == ch else f" (channel {ch})"
            expected = ([cmap.time_column] if cmap.time_column else []) + wanted
            raise RecordError(f"{where}: missing column {col!r}{hint}; got {', '.join(names)}; "
                              f"expected {', '.join(expected)} (other names: a mapping file, "
                              "--map)")
    if cmap.time_column is not None and cmap.time_column not in seen:
        if cmap.fs_hz is not None:  # a stated rate stands in for the time column
            cmap = _replace_map(cmap, time_column=None)
        else:
                raise RecordError(f"{where}: missing time column {cmap.time_column!r}; got "
                              f"{', '.join(names)} (no time column: give the sample rate, "
                              "--fs-hz)")
    used = set(wanted) | ({cmap.time_column} if cmap.time_column else set()) | set(cmap.ignore)
    extra = [n for n in names if n not in used]
    if extra:
        raise RecordError(f"{where}: extra column {extra[0]!r} is not a channel; expected "
                          f"{', '.join(ACC_CHANNELS)}; list it under 'ignore' in a mapping file "
                          "(--map) to leave it out deliberately")
    acc = np.column_stack([get(cmap.columns[ch]) * UNITS[cmap.units[ch]] for ch in ACC_CHANNELS])
    fs, t0 = cmap.fs_hz, 0.0
    if cmap.time_column is not None:
        t = get(cmap.time_column) * TIME_UNITS[cmap.time_unit]
        fs_t, t0 = _time_to_fs(t, f"{where}: column {cmap.time_column}", lines)
        if fs is not None and abs(fs_t - fs) > FS_RTOL * fs:
            raise RecordError(f"{where}: the time column gives {fs_t:.6g} Hz but the stated "
                              f"sample rate is {fs:.6g} Hz")
        fs = fs_t if fs is None else fs
    try:
        rec = record_from_array(acc, fs_hz=fs, source=where, t0_s=t0,
                                remove_mean=remove_mean, meta=meta, _lines=lines)
    except RecordError as exc:
        # name the file's own column where a map renamed it
        msg = str(exc)
        for ch in ACC_CHANNELS:
            col = cmap.columns[ch]
            if col != ch:
                msg = msg.replace(f"column {ch},", f"column {col!r} ({ch}),").replace(
                    f"column {ch}:", f"column {col!r} ({ch}):")
        raise RecordError(msg) from None
    return rec


# Types of the meta keys that the readers of a record act on (the rest is
# free-form provenance): a record whose meta says speed_mps = "fast" is refused
# when read, not when a command later does arithmetic with it.
META_KINDS = {
    "speed_mps": "pos", "alpha": "pos", "beta": "pos", "duration_s": "pos", "dt_s": "pos",
    "f_max_hz": "pos", "seed": "seed", "contact_loss_fraction": "fractions",
    "terrain_band_hz": "band", "vehicle": "vehicle", "model": "vehicle",
}


def _check_meta(meta: dict, where: str) -> dict:
    for key, kind in META_KINDS.items():
        if key not in meta:
            continue
        v = meta[key]
        num = isinstance(v, (int, float)) and not isinstance(v, bool)
        if kind == "pos":
            ok, want = num and math.isfinite(v) and v > 0, "a finite number > 0"
        elif kind == "seed":
            ok, want = isinstance(v, int) and not isinstance(v, bool) and v >= 0, \
                "an integer >= 0"
        elif kind == "fractions":
            ok = isinstance(v, list) and len(v) > 0 and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and 0 <= x <= 1
                for x in v)
            want = "a list of fractions in [0, 1]"
        elif kind == "band":
            ok = (isinstance(v, list) and len(v) == 2 and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                for x in v) and 0 <= v[0] < v[1])
            want = "[LO, HI] in Hz with 0 <= LO < HI"
        else:
            ok, want = v in ("13dof", "3dof"), "'13dof' or '3dof'"
        if not ok:
            raise RecordError(f"{where}: meta {key} = {json.dumps(v)}; expected {want}")
    return meta


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _read_csv(path: Path, cmap: ColumnMap, remove_mean: bool) -> Record:
    where = str(path)
    try:
        # utf-8-sig: a spreadsheet's CSV starts with a byte-order mark; newlines
        # are universal, so CRLF files read as LF ones
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise RecordError(f"{where}: file does not exist") from None
    except IsADirectoryError:
        raise RecordError(f"{where}: is a directory; expected a record file") from None
    except UnicodeDecodeError as exc:
        raise RecordError(f"{where}: not a UTF-8 text file (byte {exc.start}); expected a CSV "
                          "record") from None
    except OSError as exc:
        raise RecordError(f"{where}: cannot read the record: {exc.strerror}") from None
    raw = text.splitlines()
    meta = {}
    k = 0
    while k < len(raw) and (raw[k].startswith("#") or not raw[k].strip()):
        line = raw[k][1:].strip()
        if line.startswith("meta:"):
            try:
                meta = json.loads(line[5:])
            except json.JSONDecodeError as exc:
                raise RecordError(f"{where}: line {k + 1}: the '# meta:' comment is not valid "
                                  f"JSON ({exc.msg}); fix it or delete the line") from None
            if not isinstance(meta, dict):
                raise RecordError(f"{where}: line {k + 1}: the '# meta:' comment must be a JSON "
                                  "object")
        k += 1
    _check_meta(meta, where)
    if k == len(raw):
        raise RecordError(f"{where}: no header line; expected "
                          f"{','.join([TIME_COLUMN, *ACC_CHANNELS])}")
    names = [c.strip() for c in raw[k].split(",")]
    if _is_number(names[0]):
        raise RecordError(f"{where}: line {k + 1} is data, not a header; expected "
                          f"{','.join([TIME_COLUMN, *ACC_CHANNELS])}")
    lines = [i + 1 for i in range(k + 1, len(raw)) if raw[i].strip()]
    body = [raw[i - 1] for i in lines]
    if not body:
        raise RecordError(f"{where}: header but no data rows")
    try:
        data = np.loadtxt(body, delimiter=",", ndmin=2, dtype=float)
        if data.shape[1] != len(names):
            raise ValueError
    except ValueError:
        # find the first bad cell, to name it
        for r, line in enumerate(body):
            cells = line.split(",")
            if len(cells) != len(names):
                raise RecordError(f"{where}: {_row_label(lines, r)}: {len(cells)} fields; "
                                  f"the header has {len(names)}") from None
            for name, cell in zip(names, cells):
                if not _is_number(cell):
                    raise RecordError(f"{where}: column {name!r}, {_row_label(lines, r)}: "
                                      f"{cell.strip()!r} is not a number")
        raise RecordError(f"{where}: could not parse the data rows") from None
    index = {n: i for i, n in enumerate(names)}
    return _assemble_columns(names, lambda n: data[:, index[n]], where, cmap, lines,
                             remove_mean, meta)


def _read_npz(path: Path, cmap: ColumnMap, remove_mean: bool) -> Record:
    where = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: np.asarray(z[k]) for k in z.files}
    except FileNotFoundError:
        raise RecordError(f"{where}: file does not exist") from None
    except IsADirectoryError:
        raise RecordError(f"{where}: is a directory; expected a record file") from None
    except OSError as exc:
        raise RecordError(f"{where}: cannot read the record: {exc.strerror or exc}") from None
    except ValueError as exc:
        # numpy's words for a pickled (object) array, a bad zip, a bad header
        why = ("it holds object arrays (pickled), which are not read"
               if "allow_pickle" in str(exc) else str(exc))
        raise RecordError(f"{where}: not a readable .npz record: {why}") from None
    except Exception as exc:   # zipfile.BadZipFile and friends: a corrupt file
        raise RecordError(f"{where}: not a readable .npz record ({type(exc).__name__})") from None
    meta = {}
    if "meta_json" in arrays:
        try:
            meta = json.loads(str(arrays.pop("meta_json")))
        except json.JSONDecodeError:
            raise RecordError(f"{where}: meta_json is not valid JSON") from None
        if not isinstance(meta, dict):
            raise RecordError(f"{where}: meta_json must be a JSON object")
        _check_meta(meta, where)
    if "fs_hz" in arrays:
        fs = arrays.pop("fs_hz")
        if fs.shape != () or not np.issubdtype(fs.dtype, np.number):
            raise RecordError(f"{where}: fs_hz must be a scalar number (Hz)")
        fs = float(fs)
        if cmap.fs_hz is not None and abs(cmap.fs_hz - fs) > FS_RTOL * fs:
            raise RecordError(f"{where}: fs_hz = {fs:g} Hz in the file but {cmap.fs_hz:g} Hz stated")
        cmap = _replace_map(cmap, fs_hz=fs)
    n = None
    for key, arr in arrays.items():
        if np.issubdtype(arr.dtype, np.complexfloating):
            raise RecordError(f"{where}: array {key!r} is complex ({arr.dtype}); expected real "
                              "samples (its imaginary part would be lost)")
        if arr.ndim != 1 or not (np.issubdtype(arr.dtype, np.floating)
                                 or np.issubdtype(arr.dtype, np.integer)):
            raise RecordError(f"{where}: array {key!r} has shape {arr.shape} and dtype "
                              f"{arr.dtype}; expected a 1-D numeric array per column")
        if n is None:
            n = arr.shape[0]
        elif arr.shape[0] != n:
            raise RecordError(f"{where}: array {key!r} has {arr.shape[0]} samples; the "
                              f"others have {n}")
    return _assemble_columns(list(arrays), lambda k: arrays[k].astype(float), where, cmap,
                             None, remove_mean, meta)


def read_record(path: str | Path, *, column_map: ColumnMap | None = None,
                fs_hz: float | None = None, units: str | None = None,
                remove_mean: bool = False) -> Record:
    """Read a record from CSV (``.csv``) or NumPy (``.npz``).

    CSV: optional leading ``#`` comment lines, a header, comma-separated numbers;
    by default the header ``time_s,acc1_x,acc2_y,acc3_z,acc4_z,acc5_z,acc6_z`` in s
    and m/s². NPZ: one 1-D array per column under the same names, optionally a
    scalar ``fs_hz`` instead of ``time_s``.

    Parameters
    ----------
    path : str or Path
    column_map : ColumnMap, optional (`load_column_map`)
    fs_hz : stated sample rate, Hz: without a time column, or checked against it
    units : one unit of `UNITS` for every channel (overrides the map)
    remove_mean : subtract each channel's mean (e.g. gravity), recorded

    Returns
    -------
    Record

    Raises
    ------
    RecordError
        Missing, extra or duplicated columns, unparsable cells, NaN or infinite
        samples, non-increasing or irregular time, implausible values or means;
        the message names the file, the column and the row.
    """
    path = Path(path)
    cmap = (column_map or ColumnMap()).with_options(fs_hz=fs_hz, units=units)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return _read_csv(path, cmap, remove_mean)
    if suffix == ".npz":
        return _read_npz(path, cmap, remove_mean)
    raise RecordError(f"{path}: unknown record format {path.suffix!r}; expected .csv or .npz")


def record_to_csv(record: Record, *, comments: Mapping | None = None) -> str:
    """The record as CSV text (default header, s and m/s², %.9g), with a ``# meta:`` line."""
    buf = io.StringIO()
    meta = dict(record.meta) | dict(comments or {})
    if meta:
        buf.write("# meta: " + strict_json(meta, sort_keys=True) + "\n")
    buf.write(",".join([TIME_COLUMN, *ACC_CHANNELS]) + "\n")
    data = np.column_stack([record.time_s(), record.acc])
    np.savetxt(buf, data, delimiter=",", fmt="%.9g")
    return buf.getvalue()


def record_to_npz(record: Record) -> bytes:
    """The record as .npz bytes: one array per channel, ``time_s``, ``fs_hz``, ``meta_json``."""
    buf = io.BytesIO()
    arrays = {ch: record.acc[:, j] for j, ch in enumerate(ACC_CHANNELS)}
    np.savez(buf, time_s=record.time_s(), **arrays,
             meta_json=np.array(strict_json(record.meta, sort_keys=True)))
    return buf.getvalue()


