"""Measured terrain files in and out: OpenCRG (.crg) and two-track CSV profiles.

Reading an OpenCRG file goes through ASAM's C API (`pycrg`, the reference evaluator):
the file is loaded as it stands, its missing values under the wheel tracks are looked for
in the stored grid (before the modifiers fill any), then the file's own modifiers are
applied (OpenCRG's defaults where the file has no ``$ROAD_CRG_MODS`` section) and each
wheel track is evaluated along the reference line at v = -T (right) and +T (left) with
a contact point, which carries the file's ``$ROAD_CRG_OPTS``: the heights the C API gives
there are the reference line's elevation and slope, the banking times v and the grid,
interpolated as the format defines. docs/terrain-files.md.

The two-track CSV format (defined here): ``#`` comment lines, then a header naming a
distance column and one or two track columns, each with its unit, ``m`` or ``mm``:
``distance_m,left_m,right_m`` (or ``distance_m,right_mm``, ...), then one row per evenly
spaced distance. Empty fields or ``nan`` are missing values.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from skidder.analytic import SkidderError, quoted

__all__ = ["TerrainFileError", "TerrainProfile", "MeasuredSurface", "read_profile",
           "read_surface", "write_crg", "CRG_FORMATS", "CSV_UNITS", "READER"]

CRG_FORMATS = ("KRBI", "KDBI", "LRFI", "LDFI")
#: the largest elevation a track may have, m: beyond any terrain (Everest's summit is
#: 8.8 km above sea level), and far inside float64's range for squares and spectra
HEIGHT_MAX_M = 1e4
CSV_UNITS = {"m": 1.0, "mm": 1e-3}
READER = "pycrg (bindings to ASAM's OpenCRG C API)"
#: points of a wheel track the C API evaluates a call (its float64 inputs and output:
#: 6 MB a block, whatever the file's length)
EVAL_BLOCK = 1 << 18


class TerrainFileError(SkidderError):
    """A terrain file that cannot be read or does not fit the vehicle; the message names
    the file and what is wrong."""


@dataclass(frozen=True)
class TerrainProfile:
    """The two wheel tracks of a measured surface, evenly spaced along it.

    distance_m (n,) along the reference line (u), m; dx_m its step, m; z_m (n, n_track)
    track elevations, m, columns named by ``tracks``: ("right", "left") (wheels at v = -T,
    +T), or one of them for a one-track CSV; half_track_m T, m (None for a CSV read without one); path, kind ("crg" or
    "csv"); provenance: the file's header, modifiers, options and the reader, for JSON.
    """

    distance_m: np.ndarray
    dx_m: float
    z_m: np.ndarray
    tracks: tuple[str, ...]
    half_track_m: float | None
    path: str
    kind: str
    provenance: dict = field(default_factory=dict)

    @property
    def length_m(self) -> float:
        return float(self.dx_m * (self.distance_m.size - 1))

    def track(self, name: str) -> np.ndarray:
        """(n,) elevations of the track "right" or "left", m."""
        if name not in self.tracks:
            raise TerrainFileError(f"{self.path}: has no {name} track; it has {', '.join(self.tracks)}")
        return self.z_m[:, self.tracks.index(name)]

    def as_dict(self) -> dict:
        return {"path": self.path, "kind": self.kind, "tracks": list(self.tracks),
                "half_track_m": self.half_track_m, "n_samples": int(self.distance_m.size),
                "dx_m": self.dx_m, "distance_m": [float(self.distance_m[0]), float(self.distance_m[-1])],
                "provenance": self.provenance}


@dataclass(frozen=True)
class MeasuredSurface:
    """An OpenCRG grid as the C API evaluates it after the file's modifiers.

    u_m (nu,), v_m (nv,), m; z_m (nu, nv) absolute elevation at the nodes (grid +
    reference-line elevation + banking v), m; x_m, y_m, phi_rad (nu,) the reference
    line; path; provenance.
    """

    u_m: np.ndarray
    v_m: np.ndarray
    z_m: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    phi_rad: np.ndarray
    path: str
    provenance: dict = field(default_factory=dict)


# --------------------------------------------------------------------------
# OpenCRG
# --------------------------------------------------------------------------

def _sniff(p: Path, kind: str) -> None:
    """Refuse a file whose content is not what its extension says."""
    try:
        with open(p, "rb") as f:
            head = f.read(512)
    except IsADirectoryError:
        raise TerrainFileError(f"{p}: is a folder; expected a .{kind} file") from None
    except FileNotFoundError:
        raise TerrainFileError(f"{p}: no such file") from None
    # OpenCRG allows '*' comment lines before the first section
    lines = [ln.strip() for ln in head.split(b"\n") if ln.strip()]
    first = next((ln for ln in lines if not ln.startswith(b"*")), lines[0] if lines else b"")
    is_crg = first.startswith(b"$")
    if kind == "crg" and not is_crg:
        raise TerrainFileError(f"{p}: is not an OpenCRG file: it begins {quoted(first[:40].decode('latin-1'))}; "
                               "expected a header section such as '$CT' or '$ROAD_CRG'")
    if kind == "csv":
        if is_crg:
            raise TerrainFileError(f"{p}: is an OpenCRG file, not CSV; name it .crg")
        if b"\0" in head:
            raise TerrainFileError(f"{p}: is binary, not a CSV text file")


class _Messages:
    """OpenCRG writes its messages to C stderr; collect them instead (one-line errors)."""

    def __enter__(self):
        import pycrg
        self.lines = []
        pycrg.set_message_callback(lambda level, text: self.lines.append(text.strip()))
        return self

    def __exit__(self, *exc):
        import pycrg
        pycrg.clear_message_callback()


def _open_crg(p: Path):
    import pycrg
    try:
        return pycrg.DataSet.open(p, apply_modifiers=False)
    except pycrg.OpenCRGError as exc:
        why = [t.strip() for lvl, t in getattr(exc, "messages", ()) if lvl <= pycrg.MSG_LEVEL_FATAL]
        why = [w for w in why if "released data set" not in w] or [str(exc)]
        raise TerrainFileError(f"{p}: OpenCRG cannot load it: {quoted(why[-1], 160)}") from None


def _provenance(ds, messages) -> dict:
    import pycrg
    h = ds.header
    return {"reader": f"{READER} {pycrg.__version__}", "data_format": h.data_format,
            "comment": h.comment, "modifiers": h.modifiers if h.modifiers is not None
            else "none in the file: OpenCRG's defaults applied (start of the reference line "
            "moved to x = y = z = 0, heading 0; NaN at the borders filled)",
            "options": h.options, "remarks": list(h.remarks),
            "road": {k: v for k, v in h.road.items()}, "messages": messages[-20:]}


class _Stored:
    """The stored grid of a data set before its modifiers, as the gap check reads it:
    v (nv,) its long sections, m; z (nu, nv) float64 the stored heights (NaN where missing),
    m; u (nu,) the cross sections, m.

    pycrg's `DataSet.grid` fills nine float64 arrays (z and eight of the reference line:
    337 MB for 40 km at 1 cm, 4 long sections); the check needs z alone, which pycrg's
    native layer fills by itself (`dataset_grid_fill` of its private `_native` module, what
    `grid` calls per array): 128 MB there. A pycrg without it gives `grid`'s z, the same
    values (tested both ways)."""

    def __init__(self, ds):
        import pycrg
        fill = getattr(getattr(pycrg, "_native", None), "dataset_grid_fill", None)
        if fill is None:
            g = ds.grid()
            self.v, self.z, self._u = g.v, g.z, g.u
            return
        nu, nv = (int(n) for n in pycrg._native.dataset_grid_shape(ds.dataset_id))
        self.v, self.z = np.empty(nv), np.empty((nu, nv))
        fill(ds.dataset_id, "v", self.v)
        fill(ds.dataset_id, "z", self.z)
        self._u = (float(ds.u_range()[0]), float(ds.increments()[0]))

    @property
    def u(self) -> np.ndarray:
        if isinstance(self._u, tuple):          # made when a message needs it
            u0, du = self._u
            return u0 + du * np.arange(self.z.shape[0], dtype=np.float64)   # as CrgGrid.u
        return self._u


def _gap_check(p: Path, raw, T: float, v) -> None:
    """Missing values in the stored long sections a wheel track is interpolated from
    (v (nv,): where the modifiers put them, m)."""
    for side, vt in (("right", -T), ("left", T)):
        j = int(np.searchsorted(v, vt))
        if j < v.size and abs(v[j] - vt) <= 1e-9 * max(1.0, abs(vt)):
            cols = [j]                  # on a long section: the track is that section
        else:
            cols = [max(j - 1, 0), min(j, v.size - 1)]
        bad = np.isnan(raw.z[:, cols[0]])         # column by column: no copy of the grid
        for c in cols[1:]:
            bad |= np.isnan(raw.z[:, c])
        if bad.any():
            u = raw.u[bad]
            raise TerrainFileError(
                f"{p}: gaps under the {side} wheel track (v = {vt:+.4g} m): {int(bad.sum())} "
                f"cross sections with missing values from u = {u[0]:.6g} m to {u[-1]:.6g} m; "
                "expected none under a wheel track")


def _crg_dataset(p: Path, T: float | None):
    """The data set with its modifiers applied, after the vehicle's checks: the width
    against the modified v range (a file may scale its width), the gaps in the stored
    grid (before the modifiers fill border NaN), at the stored v the tracks map to."""
    import pycrg
    ds = _open_crg(p)
    try:
        raw = _Stored(ds) if T is not None else None
        try:
            ds.modifiers_apply()
        except pycrg.OpenCRGError as exc:
            raise TerrainFileError(f"{p}: its modifiers are invalid: {quoted(str(exc), 160)}") from None
        if T is not None:
            vlo, vhi = (float(v) for v in ds.v_range())
            if not (vlo <= -T and vhi >= T):
                raise TerrainFileError(
                    f"{p}: too narrow for the vehicle: its long sections span v = {vlo:.4g} .. "
                    f"{vhi:.4g} m; the wheel tracks at +-{T:.4g} m (the half-track) need "
                    f"v <= {-T:.4g} and v >= {T:.4g}")
            span = float(raw.v[-1] - raw.v[0])
            scale = (vhi - vlo) / span if span > 0 else 1.0      # scale_width, if any
            _gap_check(p, raw, T, vlo + (raw.v - raw.v[0]) * scale)
            del raw                 # before the tracks are evaluated
    except BaseException:
        ds.close()
        raise
    return ds


def _read_crg(p: Path, T: float) -> TerrainProfile:
    with _Messages() as msgs:
        ds = _crg_dataset(p, T)
        try:
            u0, _ = ds.u_range()
            du = float(ds.increments()[0])
            nu = int(round((ds.u_range()[1] - u0) / du)) + 1
            u = u0 + du * np.arange(nu)          # the cross sections, as CrgGrid.u
            cp = ds.create_contact_point()
            z = np.empty((nu, 2))
            for a in range(0, nu, EVAL_BLOCK):   # the C API's inputs and outputs a block at a time
                ub = u[a:a + EVAL_BLOCK]
                for k, v in enumerate((-T, T)):
                    z[a:a + ub.size, k] = cp.uv_to_z_many(ub, np.full(ub.shape, v))
            prov = _provenance(ds, msgs.lines)
        finally:
            ds.close()
    bad = ~np.isfinite(z).all(axis=1)
    if bad.any():
        raise TerrainFileError(f"{p}: the C API gives no height at {int(bad.sum())} points of the "
                               f"wheel tracks (first at u = {u[bad][0]:.6g} m); expected a "
                               "height everywhere under them")
    prov["track_v_m"] = {"right": -T, "left": T}
    return TerrainProfile(u, du, z, ("right", "left"), float(T), str(p), "crg", prov)


def read_surface(path) -> MeasuredSurface:
    """The whole OpenCRG grid after the file's modifiers, as the C API evaluates it
    at the nodes (for driving the engine over it)."""
    p = Path(path)
    _sniff(p, "crg")
    with _Messages() as msgs:
        ds = _crg_dataset(p, None)
        try:
            g = ds.grid()
            prov = _provenance(ds, msgs.lines)
        finally:
            ds.close()
    return MeasuredSurface(g.u, g.v, g.elevation, g.x, g.y, g.phi, str(p), prov)


# --------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------

_COL = re.compile(r"^(distance|left|right)_(m|mm)$")


class _CsvLines:
    """A CSV profile's lines read one at a time (a 40 km profile at 1 cm is 160 MB of text:
    held whole, with its lines and their numbers, it took 1.3 GB): ``body()`` yields the
    lines that are neither blank nor comments, the comments collected on the way."""

    def __init__(self, p: Path):
        self.p = p
        self.comments: list[str] = []

    def body(self):
        """(line number, line) of the body lines, the header first; a pass read to the end
        sets ``comments``."""
        comments = []
        with open(self.p, encoding="utf-8") as f:
            for i, ln in enumerate(f):
                ln = ln.rstrip("\r\n")
                if ln.lstrip().startswith("#"):
                    comments.append(ln[1:].strip())
                elif ln.strip():
                    yield i + 1, ln
        self.comments = comments

    def line_of_row(self, r: int) -> int:
        """The line number of data row r (0 the first after the header), for a message."""
        for k, (lineno, _) in enumerate(self.body()):
            if k == r + 1:
                return lineno
        raise IndexError(r)


def _read_csv(p: Path) -> TerrainProfile:
    src = _CsvLines(p)
    try:
        return _parse_csv(p, src)
    except UnicodeDecodeError:
        raise TerrainFileError(f"{p}: is not UTF-8 text; expected a CSV profile") from None


def _csv_rows_slow(p: Path, src: _CsvLines, names, header) -> np.ndarray:
    """The data rows one by one, for the message of the first bad one (or NaN where a
    field is empty: a gap, reported after): what np.loadtxt refused."""
    n = sum(1 for _ in src.body()) - 1
    if n < 3:
        raise TerrainFileError(f"{p}: {n} data rows; expected evenly spaced distances, "
                               "at least 3 rows")
    data = np.full((n, len(names)), np.nan)
    body = src.body()
    next(body)                                   # the header
    for r, (lineno, ln) in enumerate(body):     # find the bad field, for the message
        fields = ln.split(",")
        if len(fields) != len(names):
            raise TerrainFileError(f"{p}: line {lineno}: {len(fields)} fields; expected "
                                   f"{len(names)} ({header.strip()})") from None
        for c, fv in enumerate(fields):
            fv = fv.strip()
            if fv == "":
                continue              # a missing value
            try:
                data[r, c] = float(fv)
            except ValueError:
                raise TerrainFileError(f"{p}: line {lineno}: {names[c]} = {quoted(fv, 40)} is "
                                       "not a number") from None
    return data


def _parse_csv(p: Path, src: _CsvLines) -> TerrainProfile:
    import warnings
    body = src.body()
    first = next(body, None)
    if first is None:
        raise TerrainFileError(f"{p}: no header line; expected e.g. 'distance_m,left_m,right_m'")
    hline, header = first
    names = [c.strip().lower() for c in header.split(",")]
    parsed = [_COL.match(n) for n in names]
    expect = "expected 'distance_m' (or _mm) then one or two of left_m, right_m (or _mm)"
    if not all(parsed) or parsed[0].group(1) != "distance" or not 2 <= len(names) <= 3:
        raise TerrainFileError(f"{p}: line {hline}: header {quoted(header, 60)}; {expect}")
    tracks = tuple(m.group(1) for m in parsed[1:])
    if len(set(tracks)) != len(tracks) or "distance" in tracks:
        raise TerrainFileError(f"{p}: line {hline}: header {quoted(header, 60)} repeats a column; {expect}")
    scale = np.array([CSV_UNITS[m.group(2)] for m in parsed])
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)      # "input contained no data"
            data = np.loadtxt((ln for _, ln in body), delimiter=",", ndmin=2)
        if data.shape[0] >= 3 and data.shape[1] != len(names):
            raise ValueError("fields")
    except UnicodeDecodeError:
        raise
    except ValueError:
        data = _csv_rows_slow(p, src, names, header)
    if data.shape[0] < 3:
        raise TerrainFileError(f"{p}: {data.shape[0]} data rows; expected evenly spaced "
                               "distances, at least 3 rows")
    data *= scale
    d = data[:, 0].copy()           # not a view: the rows are let go once the tracks are taken
    if data.shape[0] < 3 or not np.all(np.isfinite(d)):
        bad = "fewer than 3 rows" if data.shape[0] < 3 else "a missing distance"
        raise TerrainFileError(f"{p}: {bad}; expected evenly spaced distances")
    step = np.diff(d)
    dx = float((d[-1] - d[0]) / (d.size - 1))
    tol = 1e-6 * abs(dx) + 1e-9
    if not dx > 0 or np.any(np.abs(step - dx) > max(tol, 1e-4 * dx)):
        i = int(np.argmax(np.abs(step - dx)))
        raise TerrainFileError(f"{p}: line {src.line_of_row(i + 1)}: distance step {step[i]:.6g} m differs "
                               f"from the spacing {dx:.6g} m; expected evenly increasing distances")
    z = data[:, 1:]
    if np.isinf(z).any():
        r, c = (int(i) for i in np.argwhere(np.isinf(z))[0])
        raise TerrainFileError(f"{p}: line {src.line_of_row(r)}: {names[c + 1]} = {z[r, c]:g}; expected a "
                               "finite height")
    for c, t in enumerate(tracks):
        bad = ~np.isfinite(z[:, c])
        if bad.any():
            raise TerrainFileError(f"{p}: gaps under the {t} wheel track: {int(bad.sum())} "
                                   f"missing values in {names[c + 1]} from distance "
                                   f"{d[bad][0]:.6g} m to {d[bad][-1]:.6g} m (first at line "
                                   f"{src.line_of_row(int(np.argmax(bad)))}); expected none")
    prov = {"reader": "skidder CSV profile (docs/terrain-files.md)", "columns": names,
            "comment": src.comments}
    order = [tracks.index(t) for t in ("right", "left") if t in tracks]   # right first, always
    return TerrainProfile(d, dx, z[:, order], tuple(tracks[i] for i in order), None, str(p),
                          "csv", prov)


def _check_heights(prof: TerrainProfile) -> TerrainProfile:
    big = np.abs(prof.z_m) > HEIGHT_MAX_M
    if big.any():
        r, c = (int(i) for i in np.argwhere(big)[0])
        raise TerrainFileError(f"{prof.path}: the {prof.tracks[c]} track's height "
                               f"{prof.z_m[r, c]:.4g} m at distance {prof.distance_m[r]:.6g} m; "
                               f"expected |z| <= {HEIGHT_MAX_M:g} m")
    return prof


def read_profile(path, *, half_track_m: float | None = None) -> TerrainProfile:
    """The wheel-track profiles of a terrain file, by its extension.

    Parameters
    ----------
    path : a ``.crg`` (OpenCRG, any of the four data formats) or ``.csv`` (two-track
        profile) file
    half_track_m : T, m: the wheel tracks of a .crg file are read at v = -T and +T
        (required for .crg; for .csv it is recorded for the coherence models)

    Returns
    -------
    TerrainProfile

    Raises
    ------
    TerrainFileError
        The file is missing, not what its extension says, too narrow for +-T, has
        missing values under a wheel track, or is not evenly spaced (CSV).
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if p.exists() and not p.is_file():
        what = "a folder" if p.is_dir() else "not a regular file"
        raise TerrainFileError(f"{p}: is {what}; expected a .crg or .csv file")
    if half_track_m is not None and not (math.isfinite(half_track_m) and half_track_m > 0):
        raise TerrainFileError(f"half_track_m: {half_track_m!r}; expected a length > 0 m")
    if suffix == ".crg":
        if half_track_m is None:
            raise TerrainFileError(f"{p}: an OpenCRG file needs the half-track to place the "
                                   "wheel tracks; give half_track_m")
        _sniff(p, "crg")
        return _check_heights(_read_crg(p, float(half_track_m)))
    if suffix == ".csv":
        _sniff(p, "csv")
        prof = _read_csv(p)
        if half_track_m is not None:
            prof = TerrainProfile(prof.distance_m, prof.dx_m, prof.z_m, prof.tracks,
                                  float(half_track_m), prof.path, prof.kind, prof.provenance)
        return _check_heights(prof)
    raise TerrainFileError(f"{p}: extension {suffix or '(none)'!r}; expected .crg (OpenCRG) or "
                           ".csv (two-track profile)")


# --------------------------------------------------------------------------
# Writing OpenCRG
# --------------------------------------------------------------------------

def write_crg(path, z_m, *, u0_m: float, du_m: float, v_m, fmt: str = "KRBI",
              comment=(), ) -> None:
    """Write a grid as an OpenCRG file with pycrg's writer (the rules the C loader
    relies on checked), straight reference line along x from (u0, 0), heading 0, and
    an empty ``$ROAD_CRG_MODS`` section: readers that apply modifiers keep the data
    where it is (skidder's world x = u, y = v).

    z_m (nu, nv) elevations, m, at u = u0 + i du and v = v_m[j] (increasing, m).
    The file is written where ``path`` says (callers write to a staging folder and
    move it, skidder.bridge.io).
    """
    import pycrg
    if fmt not in CRG_FORMATS:
        raise TerrainFileError(f"format: {fmt!r}; expected one of {', '.join(CRG_FORMATS)}")
    with _Messages():
        pycrg.write(str(path), np.asarray(z_m, float), float(du_m), np.asarray(v_m, float),
                    u0=float(u0_m), x0=float(u0_m), y0=0.0, z0=0.0, fmt=fmt,
                    comment=list(comment), mods={})
