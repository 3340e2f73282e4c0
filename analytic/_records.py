"""Measured cab-accelerometer records: reading, checks, Eqs. (6), (7), (16), Welch PSDs, exposure.

A record holds the six cab-floor accelerometers of the paper's Fig. 5 as a
time-major array ``(n_time, 6)`` in m/s², gravity removed, in the model's frame
(x forward, y to the left, z up), columns `CHANNELS`. From it come the motions
(`MOTIONS`): the seat fore-aft and lateral accelerations (Eq. 7), the vertical
at the seat (acc4_z), the cab pitch and roll (Eq. 6) and the vertical at the
cg (Eq. 16); their Welch PSDs (one-sided, per Hz: (m/s²)²/Hz, (rad/s²)²/Hz;
rms² = ∫ PSD df) and the ISO 2631-1 exposure figures (:func:`exposure`).

Sign conventions are the models' (docs/model.md): theta positive nose down, phi
positive lifting the right side. Eq. (6) as printed, (z5 - z6)/B, is minus this
phi; the printed signs of Eq. (7) are those of a frame with x rearward and y to
the right. The relations used here are rigid-body kinematics in the models'
frame, checked against the models' output rows (docs/records.md, 'Kinematics').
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
from scipy import signal, stats

from ._iso2631 import (K_FACTORS, a8_eq19, a8_eu, a_v, band_rms, crest_factor, eu_class, mtvv, vdv,
                       vdv_exposure, weighting)
from ._params import Params

__all__ = [
    "RecordError", "CHANNELS", "TIME_COLUMN", "MOTIONS", "AXES", "AXIS_WEIGHTING", "UNITS",
    "Geometry", "geometry_from_params", "load_geometry",
    "ColumnMap", "load_column_map",
    "Record", "read_record", "record_from_array", "record_to_csv", "record_to_npz",
    "motion_matrix", "motions",
    "WelchPSD", "welch_psd", "welch_dof", "welch_band", "welch_expectation",
    "AxisExposure", "Exposure", "exposure", "compare_exposures",
    "weighted_band_signal", "synthesize_record",
]

G_STD = 9.80665  # m/s², standard gravity (unit "g")

#: Accelerometer columns of a record (Fig. 5), m/s², in this order.
CHANNELS = ("acc1_x", "acc2_y", "acc3_z", "acc4_z", "acc5_z", "acc6_z")
TIME_COLUMN = "time_s"
_VERTICAL = ("acc3_z", "acc4_z", "acc5_z", "acc6_z")

#: Motions derived from a record (rows of :func:`motion_matrix`).
MOTIONS = ("x", "y", "z", "pitch", "roll", "z_cg")
#: Axes of the exposure summary: translations at the seat, rotations of the cab.
AXES = ("x", "y", "z", "pitch", "roll")
#: ISO 2631-1 weighting of each axis (Wd horizontal, Wk vertical, We rotational).
AXIS_WEIGHTING = {"x": "Wd", "y": "Wd", "z": "Wk", "pitch": "We", "roll": "We"}
AXIS_UNIT = {"x": "m/s^2", "y": "m/s^2", "z": "m/s^2", "pitch": "rad/s^2", "roll": "rad/s^2",
             "z_cg": "m/s^2"}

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


class RecordError(ValueError):
    """A record, its column map or its geometry is invalid; the message names the
    file, the column and the row where they apply."""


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

    columns maps each channel of `CHANNELS` to the file's column (or .npz key);
    time_column names the time column (None: none, give fs_hz); time_unit "s" or
    "ms"; fs_hz a stated sample rate, Hz; units maps channels to a unit of
    `UNITS`; ignore lists the file's columns that are deliberately not used.
    """

    columns: Mapping = field(default_factory=lambda: {c: c for c in CHANNELS})
    time_column: str | None = TIME_COLUMN
    time_unit: str = "s"
    fs_hz: float | None = None
    units: Mapping = field(default_factory=lambda: {c: "m/s^2" for c in CHANNELS})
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
            out = _replace_map(out, units={c: units for c in CHANNELS})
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
    columns = {c: c for c in CHANNELS}
    raw = doc.get("columns", {})
    if not isinstance(raw, dict):
        raise RecordError(f"{where}: [columns] must be a table channel = \"column\"")
    for ch, name in raw.items():
        if ch not in CHANNELS:
            raise RecordError(f"{where}: [columns] key {ch!r} is not a channel; expected "
                              f"{', '.join(CHANNELS)}")
        if not isinstance(name, str) or not name:
            raise RecordError(f"{where}: [columns] {ch} = {name!r} must be a column name")
        columns[ch] = name
    if len(set(columns.values())) != len(columns):
        raise RecordError(f"{where}: [columns] maps two channels to one column")
    unit = doc.get("unit", "m/s^2")
    _check_unit(unit, f"{where}: unit")
    units = {c: unit for c in CHANNELS}
    raw = doc.get("units", {})
    if not isinstance(raw, dict):
        raise RecordError(f"{where}: [units] must be a table channel = \"unit\"")
    for ch, u in raw.items():
        if ch not in CHANNELS:
            raise RecordError(f"{where}: [units] key {ch!r} is not a channel; expected "
                              f"{', '.join(CHANNELS)}")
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
    acc : (n_time, 6) array, m/s², columns `CHANNELS`.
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
        return self.acc[:, CHANNELS.index(name)]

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
    acc : (n_time, 6) array, m/s², columns `CHANNELS`, gravity removed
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
    if a.ndim != 2 or a.shape[1] != len(CHANNELS):
        raise RecordError(f"{source}: acc has shape {a.shape}; expected (n_time, 6) for "
                          f"{', '.join(CHANNELS)}")
    if a.shape[0] < 2:
        raise RecordError(f"{source}: {a.shape[0]} sample(s); expected a record of many")
    bad = ~np.isfinite(a)
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        n_bad = int(bad[:, j].sum())
        raise RecordError(f"{source}: column {CHANNELS[j]}, {_row_label(_lines, i)}: "
                          f"{float(a[i, j])} is not a finite number ({n_bad} such sample(s) in "
                          "the column); nothing is dropped: repair or cut the record")
    removed = None
    if remove_mean:
        means = a.mean(axis=0)
        a = a - means
        removed = {c: float(m) for c, m in zip(CHANNELS, means)}
    big = np.abs(a) > MAX_ABS_MPS2
    if big.any():
        i, j = (int(v) for v in np.argwhere(big)[0])
        raise RecordError(f"{source}: column {CHANNELS[j]}, {_row_label(_lines, i)}: "
                          f"{a[i, j]:g} m/s^2 is implausible for a cab (> {MAX_ABS_MPS2:g}); "
                          "wrong units (mm/s^2, raw counts)? declare them (--units, mapping file)")
    for j, ch in enumerate(CHANNELS):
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
    for ch in CHANNELS:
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
                          f"{', '.join(CHANNELS)}; list it under 'ignore' in a mapping file "
                          "(--map) to leave it out deliberately")
    acc = np.column_stack([get(cmap.columns[ch]) * UNITS[cmap.units[ch]] for ch in CHANNELS])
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
        for ch in CHANNELS:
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
                          f"{','.join([TIME_COLUMN, *CHANNELS])}")
    names = [c.strip() for c in raw[k].split(",")]
    if _is_number(names[0]):
        raise RecordError(f"{where}: line {k + 1} is data, not a header; expected "
                          f"{','.join([TIME_COLUMN, *CHANNELS])}")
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
        buf.write("# meta: " + json.dumps(meta, sort_keys=True) + "\n")
    buf.write(",".join([TIME_COLUMN, *CHANNELS]) + "\n")
    data = np.column_stack([record.time_s(), record.acc])
    np.savetxt(buf, data, delimiter=",", fmt="%.9g")
    return buf.getvalue()


def record_to_npz(record: Record) -> bytes:
    """The record as .npz bytes: one array per channel, ``time_s``, ``fs_hz``, ``meta_json``."""
    buf = io.BytesIO()
    arrays = {ch: record.acc[:, j] for j, ch in enumerate(CHANNELS)}
    np.savez(buf, time_s=record.time_s(), **arrays,
             meta_json=np.array(json.dumps(record.meta, sort_keys=True)))
    return buf.getvalue()


# --------------------------------------------------------------------------
# kinematics: Eqs. (6), (7), (16)
# --------------------------------------------------------------------------

def motion_matrix(geometry: Geometry) -> np.ndarray:
    """The linear map from the six channels to `MOTIONS`, (6 motions, 6 channels).

    pitch = (z3 - z5)/L (Eq. 6, nose down positive); roll = (z6 - z5)/B (right side
    up positive: minus Eq. 6's printed (z5 - z6)/B); x = x1 + h pitch and
    y = y2 + h roll at the seat (Eq. 7 by rigid-body kinematics in the models'
    frame); z = z4 (the seat base); z_cg = z4 + lx pitch - ly roll (Eq. 16, whose
    + ly term is written with Eq. 6's roll). Units: m/s² and rad/s².
    """
    g = geometry
    c = {ch: i for i, ch in enumerate(CHANNELS)}
    M = np.zeros((len(MOTIONS), len(CHANNELS)))
    pitch = np.zeros(6)
    pitch[c["acc3_z"]], pitch[c["acc5_z"]] = 1 / g.L, -1 / g.L
    roll = np.zeros(6)
    roll[c["acc6_z"]], roll[c["acc5_z"]] = 1 / g.B, -1 / g.B
    M[MOTIONS.index("pitch")] = pitch
    M[MOTIONS.index("roll")] = roll
    M[MOTIONS.index("x"), c["acc1_x"]] = 1.0
    M[MOTIONS.index("x")] += g.seat_height * pitch
    M[MOTIONS.index("y"), c["acc2_y"]] = 1.0
    M[MOTIONS.index("y")] += g.seat_height * roll
    M[MOTIONS.index("z"), c["acc4_z"]] = 1.0
    M[MOTIONS.index("z_cg"), c["acc4_z"]] = 1.0
    M[MOTIONS.index("z_cg")] += g.lx * pitch - g.ly * roll
    return M


def motions(record: Record, geometry: Geometry) -> np.ndarray:
    """Seat and cab motions of a record, (n_time, 6), columns `MOTIONS`, m/s² and rad/s²."""
    return record.acc @ motion_matrix(geometry).T


# --------------------------------------------------------------------------
# Welch PSDs
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class WelchPSD:
    """Welch estimate: freq_hz (n_freq,), psd (n_freq, n_channel) one-sided per Hz
    (units² of the signal per Hz; rms² = ∫ psd df); nperseg, noverlap samples;
    n_segments; dof the equivalent chi-square degrees of freedom per bin."""

    freq_hz: np.ndarray
    psd: np.ndarray
    fs_hz: float
    nperseg: int
    noverlap: int
    n_segments: int
    dof: float

    @property
    def resolution_hz(self) -> float:
        return self.fs_hz / self.nperseg


def _segment(fs_hz, resolution_hz, overlap, where):
    if not (isinstance(resolution_hz, (int, float)) and math.isfinite(resolution_hz)
            and resolution_hz > 0):
        raise RecordError(f"{where}: resolution_hz = {resolution_hz!r} must be > 0 Hz")
    if not (isinstance(overlap, (int, float)) and 0 <= overlap < 1):
        raise RecordError(f"{where}: overlap = {overlap!r} must be in [0, 1)")
    nperseg = int(round(fs_hz / resolution_hz))
    if nperseg < 8:
        raise RecordError(f"{where}: resolution {resolution_hz:g} Hz at {fs_hz:g} Hz gives "
                          f"{nperseg} samples per segment; expected a finer resolution")
    noverlap = int(round(overlap * nperseg))
    return nperseg, min(noverlap, nperseg - 1)


def welch_dof(n_segments: int, nperseg: int, noverlap: int) -> float:
    """Equivalent degrees of freedom of a Hann-window Welch estimate.

    ``nu = 2K / (1 + 2 sum_j (1 - j/K) rho_j^2)`` with rho_j the window's overlap
    correlation at a shift of j steps (0.659, 0.167, 0.0075 at 75 %).
    """
    K = int(n_segments)
    w = signal.get_window("hann", nperseg)
    step = nperseg - noverlap
    s = 0.0
    j = 1
    while j < K and j * step < nperseg:
        rho = float(np.dot(w[:-j * step], w[j * step:]) / np.dot(w, w))
        s += (1 - j / K) * rho**2
        j += 1
    return 2 * K / (1 + 2 * s)


def welch_band(dof: float, *, confidence: float = 0.95) -> tuple[float, float]:
    """Factors (lo, hi) with P(lo <= estimate/PSD <= hi) = confidence (chi-square, dof)."""
    a = (1 - confidence) / 2
    return float(stats.chi2.ppf(a, dof) / dof), float(stats.chi2.ppf(1 - a, dof) / dof)


def welch_psd(x, fs_hz: float, *, resolution_hz: float = 0.125, overlap: float = 0.75,
              where: str = "record") -> WelchPSD:
    """Welch PSDs of time-major samples (Hann window, mean removed per segment).

    Parameters
    ----------
    x : (n_time,) or (n_time, n_channel) array
    fs_hz : sample rate, Hz
    resolution_hz : segment length fs/resolution (default 0.125 Hz: 8 s segments)
    overlap : fraction of a segment shared with the next (default 0.75)

    Returns
    -------
    WelchPSD, psd (n_freq, n_channel) one-sided per Hz; rms² = ∫ psd df.

    Raises
    ------
    RecordError
        A record shorter than one segment.
    """
    x = np.asarray(x, dtype=float)
    x2 = x[:, None] if x.ndim == 1 else x
    nperseg, noverlap = _segment(fs_hz, resolution_hz, overlap, where)
    n = x2.shape[0]
    if n < nperseg:
        raise RecordError(f"{where}: {n / fs_hz:.4g} s is too short for a {fs_hz / nperseg:g} Hz "
                          f"resolution: one Welch segment needs {nperseg / fs_hz:g} s "
                          f"({nperseg} samples, got {n})")
    f, p = signal.welch(x2, fs=fs_hz, window="hann", nperseg=nperseg, noverlap=noverlap,
                        detrend="constant", scaling="density", axis=0)
    K = 1 + (n - nperseg) // (nperseg - noverlap)
    return WelchPSD(freq_hz=f, psd=p, fs_hz=float(fs_hz), nperseg=nperseg, noverlap=noverlap,
                    n_segments=K, dof=welch_dof(K, nperseg, noverlap))


def welch_expectation(psd_fn, freq_hz, fs_hz: float, nperseg: int, *, half_width_bins: int = 8,
                      sub: int = 16) -> np.ndarray:
    """What a Hann-window Welch estimate of a PSD converges to at ``freq_hz``.

    ``E[P(f)] = ∫_0^∞ S(f') [K(f - f') + K(f + f')] df'`` with the window's spectral
    kernel ``K = |W(f)|² / (fs Σ w²)`` (unit integral), truncated at
    ± half_width_bins bins and renormalised, on ``sub`` points per bin.

    Parameters
    ----------
    psd_fn : callable, (m,) Hz -> (m, n_channel) one-sided PSD per Hz
    freq_hz : (n_freq,) array, Hz (> 0)

    Returns
    -------
    (n_freq, n_channel) array, same units as psd_fn.
    """
    f = np.asarray(freq_hz, dtype=float)
    df = fs_hz / nperseg
    delta = np.arange(-half_width_bins * sub, half_width_bins * sub + 1) * (df / sub)
    w = signal.get_window("hann", nperseg)
    nn = np.arange(nperseg)
    W = np.exp(-2j * np.pi * np.outer(delta, nn) / fs_hz) @ w
    kern = np.abs(W) ** 2
    kern /= kern.sum()
    fp = np.abs(f[:, None] - delta[None, :])                # (n_freq, n_delta)
    fp = np.maximum(fp, 1e-9 * df)
    vals = np.asarray(psd_fn(fp.ravel()), dtype=float)
    vals = vals.reshape(fp.shape + vals.shape[1:])
    return np.einsum("fd...,d->f...", vals, kern)


# --------------------------------------------------------------------------
# exposure
# --------------------------------------------------------------------------

def weighted_band_signal(x, fs_hz: float, weighting_name: str | None, *,
                         band_hz=(0.5, 20.0)) -> np.ndarray:
    """Band-limited, frequency-weighted samples (n_time, ...), units of x.

    The DFT of the mean-removed record is multiplied by the analogue ISO 2631-1
    weighting ``W(j 2 pi f)`` (`analytic.weighting`) and by the band's indicator,
    then transformed back: the weighting is exact on the record's frequency grid,
    at any sample rate, and its mean square equals the band-weighted rms² of the
    record's periodogram (Parseval). The record is treated as periodic; the join of
    its ends adds about one second of transient to minutes of record.
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    X = np.fft.rfft(x - x.mean(axis=0), axis=0)
    f = np.fft.rfftfreq(n, 1 / fs_hz)
    gain = ((f >= band_hz[0]) & (f <= band_hz[1])).astype(complex)
    if weighting_name is not None:
        gain *= weighting(weighting_name, f)
    X *= gain.reshape((-1,) + (1,) * (x.ndim - 1))
    return np.fft.irfft(X, n=n, axis=0)


@dataclass(frozen=True)
class AxisExposure:
    """One axis: rms, rms_weighted over the band from the Welch PSD (m/s² or rad/s²);
    vdv (m/s^1.75), mtvv (1 s running rms) and crest_factor of the weighted,
    band-limited signal."""

    rms: float
    rms_weighted: float
    vdv: float
    mtvv: float
    crest_factor: float
    weighting: str
    unit: str


@dataclass(frozen=True)
class Exposure:
    """The exposure summary of one record (Table 2 of the paper, plus ISO metrics).

    axes: {axis: AxisExposure} for `AXES`; a_v (Eq. 18, health factors 1.4, 1.4, 1),
    A8_eq19 (Eq. 19), A8_eu (EU 2002/44/EC: highest of 1.4 a_wx, 1.4 a_wy, a_wz),
    m/s²; eu_class from A8_eu; vdv_day (highest of 1.4 VDV_x, 1.4 VDV_y, VDV_z scaled
    to the daily exposure, m/s^1.75) and eu_class_vdv from it; welch the PSDs of all
    `MOTIONS`.
    """

    source: str
    fs_hz: float
    duration_s: float
    band_hz: tuple[float, float]
    exposure_h: float
    geometry: Geometry
    welch: WelchPSD
    axes: dict
    a_v: float
    A8_eq19: float
    A8_eu: float
    eu_class: str
    vdv_day: float
    eu_class_vdv: str
    mean_removed: dict | None = None

    def as_dict(self, *, spectra: bool = False) -> dict:
        """JSON-ready: ``{"axes": {axis: {"rms", "rms_weighted", "vdv", "crest_factor", ..}},
        "a_v", "A8_eq19", "A8_eu", "eu_class", ..}``; ``spectra`` adds the PSDs."""
        out = {
            "file": self.source,
            "axes": {k: {"rms": a.rms, "rms_weighted": a.rms_weighted, "vdv": a.vdv,
                         "crest_factor": a.crest_factor, "mtvv": a.mtvv,
                         "weighting": a.weighting, "unit": a.unit}
                     for k, a in self.axes.items()},
            "a_v": self.a_v, "A8_eq19": self.A8_eq19, "A8_eu": self.A8_eu,
            "eu_class": self.eu_class, "vdv_day": self.vdv_day,
            "eu_class_vdv": self.eu_class_vdv,
            "exposure_h": self.exposure_h, "band_hz": list(self.band_hz),
            "duration_s": self.duration_s, "fs_hz": self.fs_hz,
            "welch": {"resolution_hz": self.welch.resolution_hz, "overlap":
                      self.welch.noverlap / self.welch.nperseg,
                      "n_segments": self.welch.n_segments, "dof": self.welch.dof},
            "geometry": {"B": self.geometry.B, "L": self.geometry.L,
                         "seat_height": self.geometry.seat_height, "lx": self.geometry.lx,
                         "ly": self.geometry.ly, "source": self.geometry.source},
            "mean_removed": self.mean_removed,
        }
        if spectra:
            out["spectra"] = {"freq_hz": self.welch.freq_hz,
                              **{m: self.welch.psd[:, i] for i, m in enumerate(MOTIONS)}}
        return out


def exposure(record: Record, geometry: Geometry, *, band_hz=(0.5, 20.0),
             resolution_hz: float = 0.125, overlap: float = 0.75,
             exposure_h: float = 4.0) -> Exposure:
    """Exposure summary of a record: every axis's rms, weighted rms, VDV, MTVV, crest factor.

    rms and weighted rms over ``band_hz`` integrate the Welch PSD (band_rms, Wd for
    x and y, Wk for z, We for pitch and roll); VDV, MTVV and crest factor come from
    the band-limited weighted time signal (`weighted_band_signal`). Translational
    axes at the seat (Eq. 7, z at the seat base), rotational at the cab (Eq. 6).

    Raises
    ------
    RecordError
        A record too short for the resolution, or a band beyond its Nyquist frequency.
    """
    lo, hi = (float(v) for v in band_hz)
    if not (0 < lo < hi):
        raise RecordError(f"band_hz = {band_hz!r}: expected 0 < low < high (Hz)")
    if not (isinstance(exposure_h, (int, float)) and 0 < exposure_h <= 24):
        raise RecordError(f"exposure_h = {exposure_h!r}: a daily exposure duration T_e must be "
                          "in (0, 24] h")
    if hi > record.fs_hz / 2:
        raise RecordError(f"{record.source}: band up to {hi:g} Hz exceeds the Nyquist frequency "
                          f"{record.fs_hz / 2:g} Hz of a {record.fs_hz:g} Hz record")
    y = motions(record, geometry)
    wp = welch_psd(y, record.fs_hz, resolution_hz=resolution_hz, overlap=overlap,
                   where=record.source)
    if lo < wp.freq_hz[1]:
        raise RecordError(f"band_hz: low edge {lo:g} Hz is below the first Welch bin "
                          f"{wp.freq_hz[1]:g} Hz")
    axes = {}
    for ax in AXES:
        j = MOTIONS.index(ax)
        wname = AXIS_WEIGHTING[ax]
        yw = weighted_band_signal(y[:, j], record.fs_hz, wname, band_hz=(lo, hi))
        if not np.any(yw):
            raise RecordError(f"{record.source}: axis {ax} has no motion in {lo:g}-{hi:g} Hz; "
                              "crest factor undefined (a channel constant?)")
        axes[ax] = AxisExposure(
            rms=float(band_rms(wp.freq_hz, wp.psd[:, j], band_hz=(lo, hi))),
            rms_weighted=float(band_rms(wp.freq_hz, wp.psd[:, j], band_hz=(lo, hi),
                                        weighting=wname)),
            vdv=float(vdv(yw, record.fs_hz)),
            mtvv=float(mtvv(yw, record.fs_hz)) if record.duration_s >= 1.0 else float("nan"),
            crest_factor=float(crest_factor(yw)),
            weighting=wname, unit=AXIS_UNIT[ax])
    awx, awy, awz = (axes[k].rms_weighted for k in ("x", "y", "z"))
    av = float(a_v(awx, awy, awz))
    a8e = float(a8_eu(awx, awy, awz, exposure_h=exposure_h))
    kx, ky, kz = K_FACTORS["health"]
    vmax = max(kx * axes["x"].vdv, ky * axes["y"].vdv, kz * axes["z"].vdv)
    vday = float(vdv_exposure(vmax, record.duration_s, exposure_h))
    return Exposure(
        source=record.source, fs_hz=record.fs_hz, duration_s=record.duration_s,
        band_hz=(lo, hi), exposure_h=float(exposure_h), geometry=geometry, welch=wp,
        axes=axes, a_v=av, A8_eq19=float(a8_eq19(av, exposure_h=exposure_h)), A8_eu=a8e,
        eu_class=eu_class(a8=a8e), vdv_day=vday, eu_class_vdv=eu_class(vdv=vday),
        mean_removed=record.mean_removed)


def compare_exposures(a: Exposure, b: Exposure) -> dict:
    """Percentage change from a to b, 100 (b - a)/a, per axis and metric and overall.

    Returns
    -------
    {"axes": {axis: {"rms", "rms_weighted", "vdv", "crest_factor"}}, "a_v", "A8_eq19",
    "A8_eu"}, percent (None where a is 0).
    """
    def pct(x, y):
        return None if x == 0 else 100.0 * (y - x) / x
    keys = ("rms", "rms_weighted", "vdv", "crest_factor")
    out = {"axes": {ax: {k: pct(getattr(a.axes[ax], k), getattr(b.axes[ax], k)) for k in keys}
                    for ax in AXES}}
    for k in ("a_v", "A8_eq19", "A8_eu"):
        out[k] = pct(getattr(a, k), getattr(b, k))
    return out


# --------------------------------------------------------------------------
# synthetic records
# --------------------------------------------------------------------------

def synthesize_record(model, psd, speed_mps: float, *, duration_s: float = 300.0,
                      fs_hz: float = 200.0, seed: int = 0, track_model: str = "paper",
                      amplitudes: str = "rayleigh", f_max_hz: float | None = None,
                      source: str = "synthetic") -> Record:
    """A record made by the linear model: terrain as a sum of cosines through H(jw).

    At the record's harmonics f_j = j/duration (0 < f_j <= f_max, default 0.45 fs,
    at most 60 Hz) the six accelerometer rows of ``model.R`` respond to the
    factored wheel input (`analytic.wheel_input`, cross-slope draws seeded by
    ``seed`` for the paper model) with complex amplitudes Y_j; the record is
    ``sum_j Re(c_j Y_j sqrt(2 df) e^{j w_j t})``, gravity not included. With
    ``amplitudes="rayleigh"`` c_j is complex Gaussian with E|c|² = 1 (a Gaussian
    record: Welch estimates are chi-square), with "fixed" |c_j| = 1 (random
    phases only; they scatter less). Periodic over ``duration_s``.

    Returns
    -------
    Record, (n_time, 6) m/s², meta with the terrain, speed, seed and model.
    """
    from ._response import frf
    from ._terrain import wheel_input

    if amplitudes not in ("rayleigh", "fixed"):
        raise RecordError(f"amplitudes = {amplitudes!r}; expected 'rayleigh' or 'fixed'")
    n = int(round(duration_s * fs_hz))
    df = fs_hz / n
    fmax = min(0.45 * fs_hz, 60.0) if f_max_hz is None else f_max_hz
    j = np.arange(1, int(fmax / df) + 1)
    f = j * df
    p = model.params
    inputs = wheel_input(f, psd, speed_mps, wheelbase_m=p.WB, half_track_m=p.T,
                         track_model=track_model, seed=seed)
    rows = np.array([model.output_row(c) for c in CHANNELS])
    s = 2j * np.pi * f
    # each output's complex acceleration per input factor: rows · H(jw) · L, times s²
    Y = (rows @ frf(model, f) @ inputs.L) * (s**2)[:, None, None]       # (f, o, r)
    rng = np.random.default_rng([seed, 1])  # its own stream, apart from the cross-slope draws
    r = Y.shape[-1]
    if amplitudes == "rayleigh":
        c = (rng.standard_normal((f.size, r)) + 1j * rng.standard_normal((f.size, r))) / np.sqrt(2)
    else:
        c = np.exp(2j * np.pi * rng.random((f.size, r)))
    X = np.zeros((n // 2 + 1, len(CHANNELS)), dtype=complex)
    X[j] = np.einsum("for,fr->fo", Y, c) * np.sqrt(2 * df) * (n / 2)
    acc = np.fft.irfft(X, n=n, axis=0)
    meta = {"kind": "synthetic linear", "model": f"{model.n}dof", "params": p.name,
            "alpha": psd.alpha, "beta": psd.beta, "speed_mps": speed_mps, "seed": seed,
            "track_model": track_model, "amplitudes": amplitudes, "f_max_hz": fmax}
    return record_from_array(acc, fs_hz=fs_hz, source=source, meta=meta)
