"""The engine's ground from a measured terrain file: `file_heightfield`.

The file's two wheel tracks (`read_profile` at the vehicle's half-track) are laid on the
engine's two-track grid as the synthetic terrains are (rows y = -1.5T, -0.5T, 0.5T, 1.5T,
right track on rows 0-1, left on 2-3; `synthesize`), behind the same lead-in: flat
ground under the vehicle at rest, then a raised-cosine ramp over LEAD_RAMP_S of travel
from 0 onto each track's first height, then the file from its first sample, the analysis
starting LEAD_SETTLE_S after the rear wheels reach it. docs/terrain-files.md, 'Both
models over the file'.

The file's surface between its samples is their linear interpolation (OpenCRG's
evaluation along u; the CSV format's definition). Where the file's step is coarser than
the engine's grid needs (`default_dx`: n dx <= 0.15 at 20 Hz), the grid is the file's
step divided by a whole number m, each new node on the line between two samples: along
a track MuJoCo's interpolation is linear in x, so the surface the wheels roll on is the
file's own interpolant, and the only resampling error is the grid's float32 storage
(measured and recorded: ``meta["resampling"]``).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from skidder import analytic

from ..scenario import file_sha256
from ._files import TerrainFileError, TerrainProfile
from ._heightfield import (END_MARGIN_M, FLAT_MARGIN_M, LEAD_RAMP_S, LEAD_SETTLE_S, WINDOW_MIN_M,
                           Heightfield, default_dx, window_columns, windowed)
from . import _stream
from ._stream import _Blocks

__all__ = ["file_heightfield", "check_file_length", "file_length_needed_m", "detrended_tracks",
           "FileTrackSource"]


def file_length_needed_m(params, *, speed_mps: float, duration_s: float) -> float:
    """The length of file a run needs, m: from the file's start (where the ramp ends) the
    rear wheels settle LEAD_SETTLE_S, the analysis lasts duration_s, the front wheels are
    WB ahead, and END_MARGIN_M of grid is left in front of them."""
    return params.WB1 + params.WB2 + speed_mps * (LEAD_SETTLE_S + duration_s) + END_MARGIN_M


def check_file_length(profile: TerrainProfile, params, *, speed_mps: float,
                      duration_s: float) -> float:
    """The file length a run needs (`file_length_needed_m`), m; TerrainFileError naming the
    file, its length and the length needed if it is shorter."""
    need = file_length_needed_m(params, speed_mps=speed_mps, duration_s=duration_s)
    have = profile.length_m
    if have < need:
        raise TerrainFileError(
            f"{profile.path}: {have:.2f} m long; {duration_s:g} s at {speed_mps * 3.6:g} km/h "
            f"needs {need:.2f} m of it ({LEAD_SETTLE_S:g} s of settling + {duration_s:g} s "
            f"analysed + the wheelbase + {END_MARGIN_M:g} m; the flat lead-in and the ramp "
            "come before it); give a shorter --duration-s or a longer file")
    return need


def detrended_tracks(profile: TerrainProfile) -> np.ndarray:
    """(n, 2) [right, left] tracks of a two-track profile with each track's least-squares
    line removed (the grade and the banking: the linear model has neither, and the
    spectra are those of the detrended tracks), m."""
    if tuple(profile.tracks) != ("right", "left"):
        raise TerrainFileError(f"{profile.path}: has the tracks {', '.join(profile.tracks)}; "
                               "driving it needs both (right and left)")
    return analytic.detrend_linear(profile.z_m)


class FileTrackSource(_Blocks):
    """A file's grid (`file_heightfield`'s, rows right, right, left, left) made block by
    block from its detrended tracks: a long file's heightfield without the grid whole.

    z_t (2, n) [right, left] detrended tracks (each contiguous: np.interp reads it whole),
    m, at distances d (n,) from the file's first sample, m; nx columns from x0_m every dx_m, m; the file's first sample at column
    i_r (the ramp's end, world x ramp_end_m), the raised-cosine ramp from flat_end_m. The
    columns are those `file_heightfield` lays whole, to the bit: the same np.interp of the
    same points, the same ramp (tested).
    """

    def __init__(self, z_t: np.ndarray, d: np.ndarray, nx: int, i_r: int, x0_m: float,
                 dx_m: float, flat_end_m: float, ramp_end_m: float):
        super().__init__(4, nx)
        self.z_t, self.d = z_t, d
        self.i_r, self.x0, self.dx = int(i_r), float(x0_m), float(dx_m)
        self.flat_end, self.ramp_end = float(flat_end_m), float(ramp_end_m)

    def rows_equal(self, r0: int, r1: int) -> bool:
        """Rows (right, right, left, left): equal within a track's pair, by construction."""
        return r0 == r1 or {r0, r1} in ({0, 1}, {2, 3})

    def _block(self, b: int) -> np.ndarray:
        c0 = b * _stream.BLOCK_COLS
        c1 = min(c0 + _stream.BLOCK_COLS, self.nx)
        return _file_tracks(self.z_t, self.d, c0, c1, self.i_r, self.x0, self.dx,
                            self.flat_end, self.ramp_end)


def _file_tracks(z_t, d, c0: int, c1: int, i_r: int, x0: float, dx: float, flat_end: float,
                 ramp_end: float) -> np.ndarray:
    """Columns c0 .. c1 - 1 of a file's grid (4, c1 - c0), m: the ramp before column i_r,
    the file's tracks (linear between its samples) from it."""
    tracks = np.empty((2, c1 - c0))
    r1 = min(max(i_r, c0), c1)                       # the ramp's columns: c0 .. r1 - 1
    if r1 > c0:
        x = x0 + dx * np.arange(c0, r1)
        w = np.clip((x - flat_end) / (ramp_end - flat_end), 0.0, 1.0)
        w = 0.5 - 0.5 * np.cos(np.pi * w)
    if c1 > r1:
        u = np.arange(r1 - i_r, c1 - i_r) * dx      # distance along the file, m
    for k in range(2):
        if r1 > c0:
            tracks[k, :r1 - c0] = w * z_t[k, 0]
        if c1 > r1:
            tracks[k, r1 - c0:] = np.interp(u, d, z_t[k])
    return np.stack([tracks[0], tracks[0], tracks[1], tracks[1]])


def file_heightfield(profile: TerrainProfile, params, *, speed_mps: float, duration_s: float,
                     dx_m: float | None = None, sha256: str | None = None,
                     x_start_m: float = 0.0, window: bool | None = False,
                     window_min_m: float = WINDOW_MIN_M) -> Heightfield:
    """The heightfield of a measured file's tracks behind the engine's lead-in.

    Parameters
    ----------
    profile : the file's two tracks (`read_profile` at half_track_m = params.T)
    params : the vehicle (T, WB1, WB2)
    speed_mps, duration_s : the run, m/s and s (the analysed time after the lead-in)
    dx_m : the largest grid step the engine may use, m (default `default_dx`); the grid
        is the file's step / m with m the smallest whole number that meets it
    sha256 : the file's content hash, recorded in the meta (computed when None)
    x_start_m : cg x of the vehicle at t = 0, m
    window : a windowed terrain (`Heightfield.source`, a `FileTrackSource`: the grid made
        block by block, the engine's hfield a window moving with the vehicle, docs/engine.md
        'The moving heightfield window'): True, False (the grid whole), or None: when the
        grid is longer than window_min_m, m

    Returns
    -------
    Heightfield, 4 rows (y = -1.5T .. 1.5T), track_rows (0, 3), no components; meta with
    kind "file", the path and hash, the resampling factor and its measured error.

    Raises
    ------
    TerrainFileError
        The file has one track, or is shorter than the run needs
        (`file_length_needed_m`).
    """
    z_f = detrended_tracks(profile)
    track_rms = float(np.sqrt(np.mean(z_f ** 2)))
    # the tracks one after the other (np.interp copies a strided column at every call)
    z_t = np.ascontiguousarray(z_f.T)
    del z_f
    V = float(speed_mps)
    T = float(params.T)
    need = check_file_length(profile, params, speed_mps=V, duration_s=duration_s)
    have = profile.length_m
    dx_need = default_dx(V) if dx_m is None else float(dx_m)
    m = max(1, math.ceil(profile.dx_m / dx_need * (1 - 1e-12)))
    dx = profile.dx_m / m
    x_front0 = x_start_m + params.WB1
    x_rear0 = x_start_m - params.WB2
    flat_end = x_front0 + FLAT_MARGIN_M
    ramp_end = flat_end + LEAD_RAMP_S * V            # the file's first sample
    # grid nodes on the file's samples: ramp_end is node i_r, x0 at or before the margin
    i_r = math.ceil((ramp_end - (x_rear0 - FLAT_MARGIN_M)) / dx)
    x0 = ramp_end - i_r * dx
    n_file = int(math.floor(need / dx + 1e-9)) + 1   # nodes from ramp_end on, within the file
    n_file = min(n_file, (profile.distance_m.size - 1) * m + 1)
    nx = i_r + n_file
    d = (profile.distance_m - profile.distance_m[0])
    if window is None:
        window = (x0 + dx * (nx - 1)) - x0 > window_min_m      # as Heightfield.x_end_m - x0_m
    cols = min(window_columns(dx, V, params), nx) if window else nx
    # the whole grid, or its first window (the rest made block by block, `FileTrackSource`)
    z = _file_tracks(z_t, d, 0, cols, i_r, x0, dx, flat_end, ramp_end)
    used_m = float((n_file - 1) * dx)                # as np.arange(n_file) * dx's last
    meta = {
        "kind": "file", "terrain": "file", "path": profile.path, "file_kind": profile.kind,
        "sha256": sha256 or file_sha256(profile.path), "half_track_m": T,
        "speed_mps": V, "duration_s": float(duration_s), "dx_m": dx,
        "file_dx_m": float(profile.dx_m), "file_length_m": have, "file_used_m": used_m,
        "file_length_needed_m": need, "detrend": "each track's least-squares line over the "
        "whole file (grade and banking removed)", "x_start_m": float(x_start_m),
        "wb1_m": params.WB1, "wb2_m": params.WB2, "flat_end_m": flat_end, "ramp_end_m": ramp_end,
        "lead_ramp_s": LEAD_RAMP_S, "lead_settle_s": LEAD_SETTLE_S, "track_rows": [0, 3],
        "rows_y_m": [-1.5 * T, -0.5 * T, 0.5 * T, 1.5 * T], "params": params.name,
        "lead_in": "flat, then a raised-cosine ramp from 0 onto each track's first height",
    }
    hf = Heightfield(float(x0), dx, -1.5 * T, T, z, meta, half_track_m=T, track_rows=(0, 3),
                     speed_mps=V, duration_s=float(duration_s), flat_end_m=flat_end,
                     ramp_end_m=ramp_end, lead_settle_s=LEAD_SETTLE_S)
    if not window:
        return dataclasses.replace(hf, meta={**meta, "resampling": resampling_error(
            hf, z_t, d, m, track_rms)})
    src = FileTrackSource(z_t, d, nx, i_r, x0, dx, flat_end, ramp_end)
    hf = windowed(hf, src, window_cols=cols)
    return dataclasses.replace(hf, meta={**meta, "resampling": resampling_error(
        hf, z_t, d, m, track_rms), "window": hf.meta["window"]})


def resampling_error(hf: Heightfield, z_t: np.ndarray, d: np.ndarray, m: int,
                     track_rms_m: float) -> dict:
    """The surface the engine stores against the file's own (linear between its samples),
    along both tracks at the file's samples and half-way between them, over the grid's
    span of the file, m."""
    ramp_end = hf.ramp_end_m
    du = hf.dx_m * m
    # up to the last whole file step short of the grid's end (its last node's x, recomputed,
    # may round past the grid)
    n = int(math.floor((hf.x_end_m - ramp_end) / du + 1e-9)) - 1
    if hf.source is None:
        u = np.arange(2 * n + 1) * (du / 2)
        errs = []
        for k, y in enumerate((-hf.half_track_m, hf.half_track_m)):
            want = np.interp(u, d, z_t[k])
            errs.append(hf.elevation(ramp_end + u, np.full(u.shape, y)) - want)
        e = np.concatenate(errs)
        max_abs, rms = float(np.max(np.abs(e))), float(np.sqrt(np.mean(e * e)))
    else:
        # a windowed terrain: the same points a block at a time (the sum of squares in
        # blocks: the whole-array value to rounding, tested)
        max_abs, sq = 0.0, 0.0
        for a in range(0, 2 * n + 1, _stream.BLOCK_COLS):
            u = np.arange(a, min(a + _stream.BLOCK_COLS, 2 * n + 1)) * (du / 2)
            for k, y in enumerate((-hf.half_track_m, hf.half_track_m)):
                e = hf.elevation(ramp_end + u, np.full(u.shape, y)) - np.interp(u, d, z_t[k])
                max_abs, sq = max(max_abs, float(np.max(np.abs(e)))), sq + float(np.sum(e * e))
        rms = math.sqrt(sq / (2 * (2 * n + 1)))
    return {"factor": int(m), "file_dx_m": float(du), "grid_dx_m": float(hf.dx_m),
            "max_abs_m": max_abs, "rms_m": rms,
            "track_rms_m": track_rms_m,
            "method": "the file's step divided by a whole number: every grid node on the line "
            "between two samples; error = MuJoCo's stored surface (float32) - the file's "
            "linear interpolant, at the samples and half-way between them"}
