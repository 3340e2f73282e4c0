"""Heightfield terrains for the engine twin.

Grid convention (shared by the MJCF builder, the synthesis and the viewer):
world x is the direction of travel, y to the left, z up. ``z_m[iy, ix]`` is the
elevation at ``x = x0_m + ix * dx_m``, ``y = y0_m + iy * dy_m`` (row 0 the -y
edge, as MuJoCo's hfield rows). Right wheels run at y = -T, left at y = +T.

Two-track synthesis (`synthesize`, derivation in docs/twin.md, 'Terrain'):
each track is a sum of cosines at the spatial frequencies ``n_k = k / P`` of
one period P = V D of the profile (D the analysed duration, so that the cosines are
orthogonal over the analysis window and one realisation's band power is its
expectation),

    z_R(x) = sum_k A_k cos(2 pi n_k x + psi_k),   A_k = sqrt(2 G(n_k) dn),  dn = 1/P
    z_L(x) = sum_k A_k cos(2 pi n_k (x - chi_k) + psi_k)      (Eq. 10, paper model)

with deterministic amplitudes, phases psi_k uniform from ``default_rng([seed, 1])``
and the cross-slope delays chi_k = ``analytic.cross_slope(n_components, T, seed)``,
i.e. exactly the draws ``analytic.wheel_input(freq_hz, ..., seed=seed)`` makes on the
frequency grid ``f_k = n_k V`` (`TrackComponents.freq_hz`). Rear wheels follow the
front ones on the same tracks, so the wheelbase delay WB/V comes from the geometry.

MuJoCo interpolates the grid linearly between vertices (cells split along the
(ix, iy)-(ix+1, iy+1) diagonal). Along a line of constant y inside a cell that is
flat in y, that is linear interpolation in x, which passes a cosine of spatial
frequency n with amplitude ``sinc²(n dx)`` (plus images at m/dx ± n). The grid
values are therefore synthesised with amplitudes ``A_k / sinc²(n_k dx)``, so the
surface the wheels roll on carries exactly ``A_k`` at ``n_k``. The sphere's
enveloping is not linear; `wheel_path` gives the exact elevation the sphere centre
follows, for the same-realisation comparison.

Each track lies in the middle of a cell row that is flat across y (rows at
y = -1.5T, -0.5T, 0.5T, 1.5T: right track constant on rows 0-1, left on rows 2-3,
the middle cell row a linear blend), so a wheel sphere samples the track line
only, meets one cell row (cheap collisions), and sees no lateral slope.
"""

from __future__ import annotations

import zipfile

import dataclasses
import functools
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from skidder import analytic
from skidder.analytic import SkidderError

from ..io import load_npz, save_npz, save_npz_columns
from ..scenario import TERRAIN_PERIOD_MAX_S, Obstacle, parse_obstacle

__all__ = ["Heightfield", "HeightfieldError", "TrackComponents", "HFieldArgs",
           "synthesize", "track_components", "wheel_phasors", "default_dx",
           "interpolation_gain", "analysis_start_s", "LEAD_RAMP_S", "LEAD_SETTLE_S",
           "PERIOD_MAX_S", "WRAP_GUARD_M", "WRAP_SPARE_S", "WINDOW_MIN_M", "WINDOW_M",
           "WINDOW_S", "windowed", "window_columns"]

# Lead-in (docs/twin.md, 'Lead-in'): the vehicle starts at rest on a flat stretch,
# the roughness fades in over LEAD_RAMP_S seconds of travel (raised cosine, slow
# against the ~1 s body periods, so the ramp transient is small), and the analysis
# starts LEAD_SETTLE_S later, when the rear wheels have been on the full profile
# for >= 2.5 time constants 1/(zeta w) of the slowest lightly damped mode.
LEAD_RAMP_S = 10.0
LEAD_SETTLE_S = 10.0
FLAT_MARGIN_M = 2.0     # flat ground ahead of the front wheels and behind the rear at t=0
END_MARGIN_M = 2.0      # grid left over ahead of the front wheels at the end of a run
SYNTH_BAND_HZ = (0.1, 25.0)  # component band at the design speed (covers 0.5-20 Hz with
                             # the Hann window's +-0.25 Hz main lobe to spare)
# A long run repeats one period of at most PERIOD_MAX_S of travel (docs/twin.md, 'Long
# runs'): the analysed window holds a whole number of periods, so the cosines stay
# orthogonal over it, and the grid holds one period whatever the duration (an 8-hour
# shift held whole took ~1.3 GB). 600 s keeps every run up to the default 300 s, and
# 600 s itself, on the terrain it always had.
PERIOD_MAX_S = TERRAIN_PERIOD_MAX_S    # the scenario's, which hashes it (Scenario.key)
WRAP_GUARD_M = 2.0      # a wrapped grid's margin past the ramp and before its end (> R)
WRAP_SPARE_S = 12.0     # a wrapped grid's travel beyond one period: the engine's chunk room
# The moving window (docs/engine.md, 'The moving heightfield window'): a grid that does not
# repeat and is longer than WINDOW_MIN_M is synthesised block by block (`_stream`), the
# engine's hfield holding WINDOW_M + WINDOW_S of travel at the design speed of it; shorter
# grids stay whole, exactly as before
WINDOW_MIN_M = 5000.0
WINDOW_M = 64.0
WINDOW_S = 10.0


class HeightfieldError(SkidderError):
    """Bad heightfield input or a file that is not a heightfield; names the argument."""


@dataclass(frozen=True)
class HFieldArgs:
    """What ``MjSpec.add_hfield`` and the hfield geom need for a `Heightfield`.

    nrow, ncol; size [rx, ry, elevation_z, base_z], m; pos (3,) of the geom centre,
    m (z = the lowest elevation); data (nrow, ncol) float32 normalised to [0, 1].
    World elevation = pos[2] + data * size[2].
    """

    nrow: int
    ncol: int
    size: tuple[float, float, float, float]
    pos: tuple[float, float, float]
    data: np.ndarray


@dataclass(frozen=True)
class Heightfield:
    """A regular elevation grid, m, and what the rooms that read it need, typed.

    ``meta`` is the provenance record: every generation parameter and the seed, saved
    with the grid (`save`) and copied into every summary; no room reads a value it needs
    from it. What they read are the fields below (keyword-only; None or empty on a bare
    grid):

    half_track_m : T, the tracks' half spacing (right at y = -T, left at +T), m
    track_rows : (right, left) grid rows the tracks run on (`wheel_path`)
    components : the terrain's cosines (`TrackComponents`; `track_components`)
    wrap : (from_m, period_cells) of a terrain that repeats past its grid, else None:
        from x = from_m on, the surface is periodic with period_cells grid steps, and the
        grid holds a little more than one period of it; `elevation` and `wheel_path` read
        a point x past it at x - k period (`synthesize`'s period_max_s)
    speed_mps, duration_s : the speed and analysed duration it was synthesised for, m/s, s
    flat_end_m, ramp_end_m : end of the flat lead-in and of the roughness ramp, world x, m
    lead_settle_s : time from the ramp's end to the analysis start (LEAD_SETTLE_S), s
    disc_radius_m : the rolling-disc profile's radius on the track ribbons, m
        (`disc_profile_heightfield`), else None
    wheel_radius_m : the wheel radius that profile stands for, m (a disc tire), else None
    obstacles : the `Obstacle` objects laid on the tracks (`lay_obstacles`)
    obstacle_origin_m : world x of the obstacles' distance 0, m, else None
    """

    x0_m: float
    dx_m: float
    y0_m: float
    dy_m: float
    z_m: np.ndarray
    meta: dict = field(default_factory=dict)
    half_track_m: float | None = field(default=None, kw_only=True)
    track_rows: tuple[int, int] | None = field(default=None, kw_only=True)
    components: TrackComponents | None = field(default=None, kw_only=True, repr=False)
    wrap: tuple[float, int] | None = field(default=None, kw_only=True)
    speed_mps: float | None = field(default=None, kw_only=True)
    duration_s: float | None = field(default=None, kw_only=True)
    flat_end_m: float | None = field(default=None, kw_only=True)
    ramp_end_m: float | None = field(default=None, kw_only=True)
    lead_settle_s: float | None = field(default=None, kw_only=True)
    disc_radius_m: float | None = field(default=None, kw_only=True)
    wheel_radius_m: float | None = field(default=None, kw_only=True)
    obstacles: tuple[Obstacle, ...] = field(default=(), kw_only=True)
    obstacle_origin_m: float | None = field(default=None, kw_only=True)
    # a windowed terrain (docs/engine.md, 'The moving heightfield window'): z_m holds the
    # first window only, the source every column (`view`); z_range pins the quantisation
    source: object | None = field(default=None, kw_only=True, repr=False, compare=False)
    z_range: tuple[float, float] | None = field(default=None, kw_only=True)

    def __post_init__(self):
        z = np.array(self.z_m, dtype=float)   # our own copy, read-only: the cached views below stay true
        if z.ndim != 2 or z.shape[0] < 2 or z.shape[1] < 2:
            raise HeightfieldError(f"z_m: shape {z.shape} must be (ny >= 2, nx >= 2)")
        if not np.all(np.isfinite(z)):
            raise HeightfieldError("z_m: contains non-finite elevations")
        for k in ("dx_m", "dy_m"):
            v = getattr(self, k)
            if not (np.isfinite(v) and v > 0):
                raise HeightfieldError(f"{k}: {v!r} must be finite and > 0 m")
        z.flags.writeable = False
        object.__setattr__(self, "z_m", z)
        if self.track_rows is not None:
            r = tuple(int(v) for v in self.track_rows)
            if len(r) != 2 or not all(0 <= v < z.shape[0] for v in r):
                raise HeightfieldError(f"track_rows: {self.track_rows!r}; expected (right, left) "
                                       f"rows of the {z.shape[0]}-row grid")
            object.__setattr__(self, "track_rows", r)
        if self.wrap is not None:
            object.__setattr__(self, "wrap", (float(self.wrap[0]), int(self.wrap[1])))
        if self.z_range is not None:
            object.__setattr__(self, "z_range", (float(self.z_range[0]), float(self.z_range[1])))
        if self.source is not None and self.wrap is not None:
            raise HeightfieldError("source: a windowed terrain cannot also repeat (wrap)")
        object.__setattr__(self, "obstacles", tuple(parse_obstacle(o) for o in self.obstacles))

    @property
    def x_m(self) -> np.ndarray:
        """(nx,) grid x coordinates of z_m, m (a windowed terrain's: its first window's)."""
        return self.x0_m + self.dx_m * np.arange(self.z_m.shape[1])

    @property
    def y_m(self) -> np.ndarray:
        """(ny,) grid y coordinates, m."""
        return self.y0_m + self.dy_m * np.arange(self.z_m.shape[0])

    @property
    def x_end_m(self) -> float:
        """Last grid x, m (a windowed terrain's: its source's last column)."""
        return self.x0_m + self.dx_m * (self.n_columns - 1)

    @property
    def n_columns(self) -> int:
        """Columns of the whole grid (a windowed terrain's source, not its first window)."""
        return int(self.source.nx) if self.source is not None else int(self.z_m.shape[1])

    def elevation_range(self) -> tuple[float, float]:
        """(lowest, highest) elevation of the whole grid, m."""
        if self.z_range is not None:
            return float(self.z_range[0]), float(self.z_range[1])
        return float(self.z_m.min()), float(self.z_m.max())

    def columns(self, c0: int, c1: int) -> np.ndarray:
        """Elevations of grid columns c0 .. c1 - 1 (ny, c1 - c0), m (a windowed terrain
        reads them from its source)."""
        if self.source is not None:
            return self.source.columns(c0, c1)
        return np.array(self.z_m[:, c0:c1])

    def view(self, x_lo_m: float, x_hi_m: float, *, pad_cols: int = 2) -> "Heightfield":
        """The grid's columns covering [x_lo_m, x_hi_m] (plus pad_cols each side, clipped
        to the grid) as a plain Heightfield with this one's fields and quantisation (its
        z_range): what a windowed terrain's readers use. Itself where not windowed."""
        if self.source is None:
            return self
        nx = self.n_columns
        c0 = max(int(np.floor((float(x_lo_m) - self.x0_m) / self.dx_m)) - pad_cols, 0)
        c1 = min(int(np.ceil((float(x_hi_m) - self.x0_m) / self.dx_m)) + pad_cols + 1, nx)
        if c1 - c0 < 2:
            raise HeightfieldError(f"view: x [{x_lo_m}, {x_hi_m}] m outside the grid "
                                   f"[{self.x0_m}, {self.x_end_m}]")
        return dataclasses.replace(self, x0_m=self.x0_m + c0 * self.dx_m, z_m=self.columns(c0, c1),
                                   source=None, z_range=self.elevation_range())

    def _wrap_u(self, u: np.ndarray) -> np.ndarray:
        """Grid coordinates u = (x - x0) / dx mapped onto the grid: whole periods off,
        in index space (exact: only u itself is rounded)."""
        w = self.wrap
        if w is None:
            return u
        ua = (w[0] - self.x0_m) / self.dx_m
        return u - np.maximum(np.floor((u - ua) / w[1]), 0.0) * w[1]

    def wrap_x(self, x_m) -> np.ndarray:
        """x mapped onto the grid: itself, or on a wrapped terrain the point whole periods
        back that carries the same surface (`wrap`), m."""
        x = np.asarray(x_m, dtype=float)
        if self.wrap is None:
            return x
        return self.x0_m + self._wrap_u((x - self.x0_m) / self.dx_m) * self.dx_m

    # ------------------------------------------------------------------ MuJoCo
    def mujoco_hfield(self, *, base_m: float = 0.5) -> HFieldArgs:
        """The hfield asset and geom placement that realise this grid in MuJoCo.

        base_m is the depth of the hfield box below its lowest point (MuJoCo's
        size[3]); it only matters for objects below the surface.
        """
        z = self.z_m
        zmin, zmax = self.elevation_range()
        span = max(zmax - zmin, 1e-6)   # MuJoCo needs elevation_z > 0 (as skidder.bridge.engine)
        ny, nx = z.shape
        rx = 0.5 * self.dx_m * (nx - 1)
        ry = 0.5 * self.dy_m * (ny - 1)
        data = ((z - zmin) / span).astype(np.float32)
        if self.source is not None:
            # MuJoCo's compiler rescales an hfield's data to [0, 1]: the window's last
            # column (never under a wheel: the engine rewrites the window before its first
            # chunk) carries 0 and 1, so that the rest compiles exactly as given
            data[0, -1], data[-1, -1] = 0.0, 1.0
        return HFieldArgs(ny, nx, (rx, ry, span, max(float(base_m), span)),
                          (self.x0_m + rx, self.y0_m + ry, zmin), data)

    def window_data(self, c0: int) -> np.ndarray:
        """A windowed terrain: the hfield data (float32, normalised as `mujoco_hfield`)
        of the window from grid column c0, (ny, window columns)."""
        zmin, zmax = self.elevation_range()
        span = max(zmax - zmin, 1e-6)
        z = self.columns(c0, c0 + self.z_m.shape[1])
        return ((z - zmin) / span).astype(np.float32)

    def quantised(self) -> np.ndarray:
        """The elevations exactly as MuJoCo stores them (float32 normalised), m (read-only)."""
        return self._quantised

    @cached_property
    def _quantised(self) -> np.ndarray:
        # computed once: a rollout asks for it every chunk (the bonded ground schedule),
        # and an hour's grid takes ~40 ms to convert
        a = self.mujoco_hfield()
        q = a.pos[2] + a.data.astype(float) * a.size[2]
        q.flags.writeable = False
        return q

    def elevation(self, x_m, y_m) -> np.ndarray:
        """Surface elevation with MuJoCo's triangle interpolation, m.

        Cell (ix, iy) is split along the diagonal from vertex (ix, iy) to (ix+1, iy+1)
        (mjc_ConvexHField). x_m, y_m broadcast; points outside the grid raise (on a
        wrapped terrain, `wrap`, x past the grid is read whole periods back).
        """
        x, y = np.broadcast_arrays(np.asarray(x_m, float), np.asarray(y_m, float))
        if self.source is not None:
            if not x.size:
                return np.empty(x.shape)
            return self.view(float(x.min()), float(x.max())).elevation(x, y)
        z = self.quantised()
        ny, nx = z.shape
        u = self._wrap_u((x - self.x0_m) / self.dx_m)
        v = (y - self.y0_m) / self.dy_m
        if np.any((u < 0) | (u > nx - 1) | (v < 0) | (v > ny - 1)):
            raise HeightfieldError("elevation: point outside the grid "
                                   f"x [{self.x0_m}, {self.x_end_m}], y [{self.y0_m}, {self.y_m[-1]}]")
        c = np.minimum(np.floor(u).astype(int), nx - 2)
        r = np.minimum(np.floor(v).astype(int), ny - 2)
        fu, fv = u - c, v - r
        z00, z10 = z[r, c], z[r, c + 1]
        z01, z11 = z[r + 1, c], z[r + 1, c + 1]
        upper = fv >= fu   # triangle (c,r), (c,r+1), (c+1,r+1)
        return np.where(upper, z00 + (z11 - z01) * fu + (z01 - z00) * fv,
                        z00 + (z10 - z00) * fu + (z11 - z10) * fv)

    def elevation_line(self, y_m: float) -> tuple[np.ndarray, np.ndarray]:
        """The surface along the line y = y_m as breakpoints (x, z), m.

        Along a line of constant y, MuJoCo's triangle interpolation is linear between
        the grid columns and the points where the line crosses the cells' diagonals
        (u - c = v - r), so ``np.interp(x, *line)`` equals ``elevation(x, y_m)`` on the
        whole grid, for a fraction of its cost (a bonded rollout asks every chunk).
        A windowed terrain has no whole line in memory: ask its `view` of the x needed.
        """
        if self.source is not None:
            raise HeightfieldError("elevation_line: a windowed terrain (source) holds no whole "
                                   "line; take the line of its view(x_lo, x_hi)")
        z = self.quantised()
        ny, nx = z.shape
        v = (float(y_m) - self.y0_m) / self.dy_m
        if not (0 <= v <= ny - 1):
            raise HeightfieldError(f"elevation_line: y = {y_m} m outside the grid "
                                   f"[{self.y0_m}, {self.y_m[-1]}]")
        r = int(min(np.floor(v), ny - 2))
        fv = v - r
        lo, hi = z[r], z[r + 1]
        cols = np.arange(nx, dtype=float)
        z_col = lo + (hi - lo) * fv                # on the columns: the cell edges' own line
        if not 0.0 < fv < 1.0:   # on a grid row: the diagonals cross it at the columns
            return self.x0_m + cols * self.dx_m, z_col
        u, zl = np.empty(2 * nx - 1), np.empty(2 * nx - 1)
        u[0::2], zl[0::2] = cols, z_col
        u[1::2] = cols[:-1] + fv                   # the diagonal crossings, fu = fv:
        zl[1::2] = lo[:-1] + (hi[1:] - lo[:-1]) * fv   # z00 + (z11 - z00) fv
        return self.x0_m + u * self.dx_m, zl

    def wheel_path(self, x_m, track, radius_m: float) -> np.ndarray:
        """Elevation the bottom of a wheel sphere follows along a track, m.

        The centre of a sphere of radius r resting on the surface at x is at
        h(x) = max over the grid's segments and vertices within r of the height at
        which the sphere touches them (the surface is flat across y on the track
        ribbons, so this is a disk on the polyline); the result is h - r, which on
        flat ground is the ground elevation. This is the profile the engine's
        wheels actually traverse: the interpolation and the sphere's enveloping
        (bridging of valleys narrower than the sphere, the r z'^2/2 rise on slopes).

        x_m : (...) sphere-centre x, m (on a wrapped terrain, `wrap`, read whole periods
        back past the grid); track : "right" or "left", or one of them per entry of x_m's
        last axis (several wheels in one call); radius_m > 0.
        """
        several = not isinstance(track, str)
        tracks = list(track) if several else [track]
        for t in tracks:
            if t not in ("right", "left"):
                raise HeightfieldError(f"track: {t!r}; expected 'right' or 'left'")
        r = float(radius_m)
        if not (np.isfinite(r) and r > 0):
            raise HeightfieldError(f"radius_m: {radius_m!r} must be finite and > 0")
        x = np.asarray(x_m, dtype=float)
        if several and (x.ndim == 0 or x.shape[-1] != len(tracks)):
            raise HeightfieldError(f"track: {len(tracks)} tracks for x_m of shape {x.shape}; "
                                   "expected one per entry of its last axis")
        if self.source is not None and x.size:
            m = int(np.ceil(r / self.dx_m)) + 2
            return self.view(float(x.min()), float(x.max()), pad_cols=m).wheel_path(
                x_m, track, radius_m)
        zq = self.quantised()
        n_col = zq.shape[1]
        u = self._wrap_u((x - self.x0_m) / self.dx_m)
        m = int(np.ceil(r / self.dx_m)) + 1
        if np.any(u - m < 0) or np.any(u + m > n_col - 1):
            raise HeightfieldError(f"wheel_path: x outside the grid [{self.x0_m + m * self.dx_m}, "
                                   f"{self.x_end_m - m * self.dx_m}] m")
        if not x.size:
            return np.empty(x.shape)
        i0 = np.floor(u).astype(int)
        fu = u - i0
        dx = self.dx_m
        # the grid in reach of all points, each track's window laid end to end (one pass per
        # vertex offset for all wheels); per segment, once: its slope, where along x a sphere
        # touches it (tangent point - centre) and how high its centre then sits above its line
        lo = int(i0.min()) - m
        hi = int(i0.max()) + m + 2
        rows = [self._track_row(t) for t in tracks]
        used = list(dict.fromkeys(rows))
        # windows of equal length, so that track k's starts at k (hi - lo): at the grid's
        # end one padded column, beyond the reach of any point the bounds above admit
        prof = np.concatenate([np.pad(zq[row, lo:hi], (0, max(hi - n_col, 0)), mode="edge")
                               for row in used])
        i0 = i0 - lo + (np.array([used.index(row) for row in rows]) * (hi - lo) if several else 0)
        slope = np.diff(prof) / dx          # the segment joining two windows is never in reach
        root = np.sqrt(1.0 + slope * slope)
        touch = r * slope / root
        rise = r * root
        best = np.full(x.shape, -np.inf)
        # a vertex touches within |d| <= r and a segment's tangent point lies within (-r, r),
        # so offsets past floor(r / dx) + 1 cells never count (d = (j - fu) dx, 0 <= fu < 1)
        reach = int(np.floor(r / dx)) + 1
        # d's range at each offset, from fu's (rounding is monotone): an offset whose vertex
        # is in reach of every point needs no mask (nor the clip), one whose vertices or
        # tangent points are in reach of none is skipped, with the same maxima. A 3 cm
        # sphere over a 1 cm grid: 30-50 % less time a call (the record of a contact run
        # pays it beside the engine, docs/campaigns.md)
        fu_lo, fu_hi = float(fu.min()), float(fu.max())
        t_lo, t_hi = float(touch.min()), float(touch.max())
        for j in range(-reach, reach + 1):
            d_lo, d_hi = (j - fu_hi) * dx, (j - fu_lo) * dx
            vertex = d_hi >= -r and d_lo <= r
            segment = d_lo <= t_hi and d_hi + dx >= t_lo
            if not (vertex or segment):
                continue
            i = i0 + j
            d = (j - fu) * dx                      # vertex i's x - the centre's
            zi = prof[i]
            if -r <= d_lo and d_hi <= r:        # every point's vertex in reach
                np.maximum(best, zi + np.sqrt(r * r - d * d), out=best)
            elif vertex:
                hv = zi + np.sqrt(np.clip(r * r - d * d, 0.0, None))
                np.maximum(best, hv, out=best, where=np.abs(d) <= r)
            if segment:        # segment (i, i+1) candidates: tangent point inside the segment
                t = touch[i]
                hs = zi - slope[i] * d + rise[i]
                np.maximum(best, hs, out=best, where=(t >= d) & (t <= d + dx))
        return best - r

    def _track_row(self, track: str) -> int:
        rows = self.track_rows
        if rows is None:
            raise HeightfieldError("wheel_path: this heightfield has no two-track layout "
                                   "(no track_rows)")
        return rows[0] if track == "right" else rows[1]

    # --------------------------------------------------------------------- I/O
    def save(self, path: str | Path, *, blocks: bool = False) -> Path:
        """Write ``.npz`` (grid + JSON meta with every generation parameter), atomically.

        blocks : a windowed terrain (`source`) is written from its source a block of columns
            at a time, its whole grid in the file (`load` gives it back whole) in the memory
            of a block; without it a windowed terrain is refused (it is not held whole)
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
        grid = np.array([self.x0_m, self.dx_m, self.y0_m, self.dy_m])
        if self.source is not None:
            if not blocks:
                raise HeightfieldError("heightfield: a windowed terrain (source) is not held "
                                       "whole and cannot be saved; synthesize it with "
                                       "window=False, or save it with blocks=True")
            # its every column, from its source a block at a time (the grid is never held
            # whole); `load` gives it back whole
            return save_npz_columns(path, "z_m", (self.z_m.shape[0], self.n_columns), self.columns,
                                    {"grid": grid}, _meta_with_fields(self))
        return save_npz(path, {"z_m": self.z_m, "grid": grid}, _meta_with_fields(self))

    @classmethod
    def load(cls, path: str | Path) -> "Heightfield":
        """Read a heightfield written by `save`."""
        path = Path(path)
        if not path.is_file():
            raise HeightfieldError(f"heightfield: file {str(path)!r} does not exist")
        try:
            arrays, meta = load_npz(path)
            z, grid = arrays["z_m"], arrays["grid"]
        except (KeyError, ValueError, OSError, zipfile.BadZipFile) as exc:
            raise HeightfieldError(f"heightfield: {str(path)!r} is not a skidder heightfield "
                                   f"(.npz with z_m, grid, meta): {exc}") from None
        x0, dx, y0, dy = (float(v) for v in grid)
        return cls(x0, dx, y0, dy, z, meta, **_fields_from_meta(meta))


_SCALAR_FIELDS = ("half_track_m", "speed_mps", "duration_s", "flat_end_m", "ramp_end_m",
                  "lead_settle_s", "disc_radius_m", "wheel_radius_m", "obstacle_origin_m")


def _meta_with_fields(hf: "Heightfield") -> dict:
    """The meta a file keeps: the provenance record with the typed fields written over it,
    so that `load` gives back the fields as they are (a `dataclasses.replace` copy too),
    not as the record first said. A field that is unset and unrecorded stays out."""
    meta = dict(hf.meta)

    def put(key, value):
        if value is not None or key in meta:
            meta[key] = value
    put("track_rows", None if hf.track_rows is None else [int(r) for r in hf.track_rows])
    for k in _SCALAR_FIELDS:
        put(k, getattr(hf, k))
    old = meta.get("wrap")
    same = (hf.wrap is not None and bool(old)
            and (float(old["from_m"]), int(old["period_cells"])) == (float(hf.wrap[0]), int(hf.wrap[1])))
    if not same:       # keep the record's own wrap entry where it says the same
        put("wrap", None if hf.wrap is None else {"from_m": float(hf.wrap[0]),
                                                  "period_cells": int(hf.wrap[1])})
    put("obstacles", [o.as_dict() for o in hf.obstacles] or None)
    return meta


def _fields_from_meta(meta: dict) -> dict:
    """The typed fields of a saved heightfield, rebuilt from its provenance record (a
    file keeps the grid and the meta only; `synthesize`, `lay_obstacles` and
    `disc_profile_heightfield` record there every value they set)."""
    out: dict = {}
    if meta.get("track_rows") is not None:
        out["track_rows"] = tuple(meta["track_rows"])
    for k in _SCALAR_FIELDS:
        if meta.get(k) is not None:
            out[k] = float(meta[k])
    if meta.get("wrap"):
        out["wrap"] = (float(meta["wrap"]["from_m"]), int(meta["wrap"]["period_cells"]))
    if meta.get("kind") == "two-track":
        out["components"] = _components(meta)
    if meta.get("obstacles"):
        out["obstacles"] = tuple(parse_obstacle(o["spec"]) for o in meta["obstacles"])
    return out


# ------------------------------------------------------------------ synthesis
@dataclass(frozen=True)
class TrackComponents:
    """The cosines of a two-track terrain, as the wheels see them after interpolation.

    n_cpm (n_k,) spatial frequencies, cycles/m; amp_m (n_k,) cosine amplitudes A_k on
    the right track, m; phase_rad (n_k,) psi_k; psi2_rad the second (independent) phases
    of the coherence models; chi_m (n_k,) the cross-slope draws (paper model) or None;
    dn_cpm the grid step 1/P; track_model, half_track_m, beta: what the left track's
    coefficients are made from (`left_factor`).
    """

    n_cpm: np.ndarray
    amp_m: np.ndarray
    phase_rad: np.ndarray
    psi2_rad: np.ndarray
    chi_m: np.ndarray | None
    dn_cpm: float
    track_model: str
    half_track_m: float
    beta: float

    def freq_hz(self, speed_mps: float) -> np.ndarray:
        """Temporal frequencies f_k = n_k V, Hz."""
        return self.n_cpm * speed_mps

    def left_factor(self, components: slice = slice(None)) -> np.ndarray:
        """(n, 2) complex coefficients (c1, c2) of the cosines ``components``: the left
        track's component is Re[A_k (c1 e^{j psi_k} + c2 e^{j psi2_k}) e^{j 2 pi n x}]
        (`analytic.left_track_factor`, element by element). Made for the slice asked, not
        held: at an 8 h terrain's 7e5 cosines the whole array is 23 MB, and its users go
        through it in blocks (docs/engine.md, 'The moving heightfield window')."""
        chi = None if self.chi_m is None else self.chi_m[components]
        left, _ = analytic.left_track_factor(self.n_cpm[components], self.track_model,
                                             half_track_m=self.half_track_m, beta=self.beta,
                                             chi_m=chi)
        return left

    @property
    def left(self) -> np.ndarray:
        """`left_factor` of every cosine (n_k, 2)."""
        return self.left_factor()


def interpolation_gain(n_cpm, dx_m: float) -> np.ndarray:
    """Amplitude gain of linear interpolation between samples dx apart: sinc²(n dx)."""
    return np.sinc(np.asarray(n_cpm, float) * dx_m) ** 2


def default_dx(speed_mps: float, *, f_top_hz: float = 20.0) -> float:
    """Grid step: 10 mm, or finer so that n dx <= 0.15 at the top of the band.

    At n dx = 0.15 linear interpolation keeps sinc² = 0.93 of the amplitude (the
    synthesis divides it out) and the first image, at 1/dx - n, carries < 3 %.
    """
    return float(min(0.01, 0.15 * speed_mps / f_top_hz))


def _components(meta: dict) -> TrackComponents:
    P = meta["period_m"]
    k = np.arange(meta["k_lo"], meta["k_hi"] + 1)
    n = k / P
    dn = 1.0 / P
    psd = analytic.TerrainPSD(meta["alpha"], meta["beta"], meta.get("terrain", "custom"))
    amp = np.sqrt(2.0 * psd.spatial(n) * dn)
    rng = np.random.default_rng([int(meta["seed"]), 1])
    psi = rng.uniform(0.0, 2 * np.pi, n.size)
    psi2 = rng.uniform(0.0, 2 * np.pi, n.size)
    if meta["track_model"] not in analytic.TRACK_MODELS:
        raise HeightfieldError(f"track_model: {meta['track_model']!r}; expected one of "
                               f"{', '.join(analytic.TRACK_MODELS)}")
    chi = (analytic.cross_slope(n.size, meta["half_track_m"], int(meta["seed"]))
           if meta["track_model"] == "paper" else None)      # as left_track_factor draws them
    return TrackComponents(n, amp, psi, psi2, chi, dn, meta["track_model"],
                           float(meta["half_track_m"]), float(meta["beta"]))


def track_components(hf: Heightfield) -> TrackComponents:
    """The cosines of a synthesised heightfield (`Heightfield.components`)."""
    if hf.components is None:
        raise HeightfieldError("heightfield: not a synthesised two-track terrain "
                               "(no components)")
    return hf.components


def wheel_phasors(hf: Heightfield, speed_mps: float, *, wheelbase_m: float,
                  front_x_m: float = 0.0, components: slice = slice(None)
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Complex amplitudes of each wheel's elevation cosine, wheels 1-4.

    A wheel at x_w(t) = x_w0 + V t sees ``Re[U_kw exp(j 2 pi f_k t)]`` of the terrain's
    component k (after interpolation, before enveloping). components: the cosines k to
    give (a slice of the terrain's, ascending; default all): a long terrain's reference
    is made in blocks of them (`compare.analytic_reference`).

    Returns
    -------
    freq_hz (n_k,), Hz; U (n_k, 4) complex, m. Order front right, front left,
    rear right, rear left; front axle at front_x_m at t = 0, rear WB behind it.
    """
    c = track_components(hf)
    n, amp = c.n_cpm[components], c.amp_m[components]
    base = amp * np.exp(1j * (c.phase_rad[components] + 2 * np.pi * n * front_x_m))
    base2 = amp * np.exp(1j * (c.psi2_rad[components] + 2 * np.pi * n * front_x_m))
    right = base
    cl = c.left_factor(components)
    left = cl[:, 0] * base + cl[:, 1] * base2
    rear = np.exp(-2j * np.pi * n * wheelbase_m)
    return n * speed_mps, np.stack([right, left, right * rear, left * rear], axis=-1)


def _line_coefs(comp: TrackComponents, x0_m: float, dx_m: float | None,
                components: slice) -> tuple[np.ndarray, np.ndarray]:
    """The inverse FFT's lines of the right and left tracks for the cosines ``components``
    (z(x0 + i dx) = Re sum_k coef_k exp(j 2 pi k i / N)), m: the amplitudes divided by
    the interpolation gain at dx_m (None: not compensated), the phases, the left track's
    factor and the shift to the grid's first x. Element by element, so a slice's lines
    are those of the whole, bit for bit (`CosineSource` makes them a slice at a time)."""
    n = comp.n_cpm[components]
    amp = comp.amp_m[components]
    if dx_m is not None:
        amp = amp / interpolation_gain(n, dx_m)
    left = comp.left_factor(components)
    e1 = np.exp(1j * comp.phase_rad[components])
    shift = np.exp(2j * np.pi * n * x0_m)
    coef_r = amp * e1 * shift
    coef_l = amp * (left[:, 0] * e1 + left[:, 1] * np.exp(1j * comp.psi2_rad[components])) * shift
    return coef_r, coef_l


def next_fast_len(target: int) -> int:
    """The least n >= target whose prime factors are all <= 11: scipy.fft.next_fast_len's
    answer for a complex transform (pocketfft's radices; tested equal to it). Written
    out because importing scipy.fft (its array-API layer loads numpy.testing and f2py,
    ~0.15 s) stood before a rollout's first step, for this and one inverse FFT, which
    numpy.fft (the same pocketfft) gives to the bit."""
    target = int(target)
    if target <= 1:
        return 1
    best = 1 << (target - 1).bit_length()          # a power of two always qualifies
    p11 = 1
    while p11 < best:
        p7 = p11
        while p7 < best:
            p5 = p7
            while p5 < best:
                p3 = p5
                while p3 < best:
                    # the least power of two taking p3 to target or past it
                    n = p3 << max(0, (-(-target // p3) - 1).bit_length())
                    best = min(best, n)
                    p3 *= 3
                p5 *= 5
            p7 *= 7
        p11 *= 11
    return best


def synthesize(psd: analytic.TerrainPSD, params: analytic.Params, *, speed_mps: float,
               duration_s: float, seed: int = 0, track_model: str = "paper",
               dx_m: float | None = None, band_hz: tuple[float, float] = SYNTH_BAND_HZ,
               x_start_m: float = 0.0, compensate: bool = True,
               lead_in: bool = True,
               period_max_s: float | None = PERIOD_MAX_S,
               window: bool | None = None) -> Heightfield:
    """A two-track heightfield for a run of ``duration_s`` analysed seconds at ``speed_mps``.

    Parameters
    ----------
    psd : terrain PSD G(n) (Eq. 14), m³
    params : the vehicle (T: track half-spacing, WB1/WB2: axle positions)
    speed_mps : design speed, m/s; sets the component band (band_hz / V in cycles/m),
        the default grid step and the length
    duration_s : analysed time after the lead-in (LEAD_RAMP_S + LEAD_SETTLE_S), s
    seed : seed of the cross-slope draws (analytic.cross_slope) and of the phases
    track_model : "paper" (Eq. 10 draws), "paper-mean" or "isotropic" (coherence)
    dx_m : grid step along x, m (default `default_dx`)
    band_hz : (lo, hi) component band at speed_mps, Hz
    x_start_m : cg x of the vehicle at t = 0, m (front axle at + WB1, rear at - WB2)
    compensate : divide the amplitudes by the interpolation gain sinc²(n dx)
    lead_in : flat start and raised-cosine ramp (False: the bare periodic profile,
        exactly one period long plus the closing vertex; for checks)
    period_max_s : longest period of the profile, s of travel (None: one period whatever
        the duration; the grid then holds the whole run)
    window : a windowed terrain (`Heightfield.source`: the heights synthesised block by
        block, the same as the whole grid's to ~1e-15 of their amplitude; docs/engine.md,
        'The moving heightfield window'); None: when the grid does not repeat and is longer
        than WINDOW_MIN_M

    The profile's period is ``speed_mps * duration_s / n``, n = ceil(duration_s /
    period_max_s) whole periods in the analysed window: over it the cosines (spacing
    n/duration_s in time) are orthogonal. With n > 1 the grid holds the lead-in, one
    period and WRAP_SPARE_S of travel (`Heightfield.wrap`): its memory does not grow
    with the duration. The grid step is the largest <= dx_m that fits the period an
    integer (FFT-friendly) number of times.

    Returns
    -------
    Heightfield, 4 rows (y = -1.5T, -0.5T, 0.5T, 1.5T), meta with every parameter.
    """
    for name, v in (("speed_mps", speed_mps), ("duration_s", duration_s)):
        if not (np.isfinite(v) and v > 0):
            raise HeightfieldError(f"{name}: {v!r} must be finite and > 0")
    if track_model not in analytic.TRACK_MODELS:
        raise HeightfieldError(f"track_model: {track_model!r}; expected one of "
                               f"{', '.join(analytic.TRACK_MODELS)}")
    lo, hi = band_hz
    if not (0 < lo < hi):
        raise HeightfieldError(f"band_hz: {band_hz!r} must satisfy 0 < lo < hi")
    if period_max_s is not None and not (np.isfinite(period_max_s) and period_max_s > 0):
        raise HeightfieldError(f"period_max_s: {period_max_s!r} must be finite and > 0 s, or None")
    dx = default_dx(speed_mps) if dx_m is None else float(dx_m)
    if not (np.isfinite(dx) and dx > 0):
        raise HeightfieldError(f"dx_m: {dx_m!r} must be finite and > 0")
    if hi / speed_mps * dx >= 0.5:
        raise HeightfieldError(f"dx_m: {dx} m is too coarse for {hi} Hz at {speed_mps} m/s "
                               f"(n dx = {hi / speed_mps * dx:.2f}, must be < 0.5)")
    T = params.T
    x_front0 = x_start_m + params.WB1
    x_rear0 = x_start_m - params.WB2
    x0 = x_rear0 - FLAT_MARGIN_M
    flat_end = x_front0 + FLAT_MARGIN_M
    ramp_end = flat_end + LEAD_RAMP_S * speed_mps
    total_s = (ramp_end - x_rear0) / speed_mps + LEAD_SETTLE_S + duration_s
    x_need = x_front0 + speed_mps * total_s + END_MARGIN_M
    # the analysed duration at the design speed is a whole number of periods of the
    # profile: the cosines are then orthogonal over the analysis window, so a
    # realisation's band power equals its expectation (no cross terms), up to Welch's
    # segmentation
    n_per = 1
    if lead_in and period_max_s is not None:     # (a whole multiple's rounding is not one more)
        n_per = max(1, int(np.ceil(duration_s / period_max_s * (1 - 1e-12))))
    if n_per > 1 and duration_s / n_per < 1.0 / lo:
        # the repeated period would drop the band's low end (its first component is 1/period)
        raise HeightfieldError(f"period_max_s: {period_max_s:g} s repeats a period of "
                               f"{duration_s / n_per:g} s, shorter than 1 / the band's {lo:g} Hz; "
                               f"give period_max_s >= {1.0 / lo:g} s or None")
    P = speed_mps * duration_s / n_per
    N = next_fast_len(int(np.ceil(P / dx)))
    dx = P / N
    wrap = None
    if n_per > 1:
        # from a guard past the ramp the surface is periodic: the grid holds one period
        # from there, the vehicle's length and WRAP_SPARE_S of travel (the engine moves
        # the hfield a period ahead between its chunks, skidder.bridge.engine)
        wrap = {"from_m": ramp_end + WRAP_GUARD_M, "period_cells": N}
        x_need = (wrap["from_m"] + P + params.WB1 + params.WB2 + speed_mps * WRAP_SPARE_S
                  + 2 * WRAP_GUARD_M)
    M = N if not lead_in else int(np.ceil((x_need - x0) / dx))
    k_lo = max(1, int(np.ceil(lo / speed_mps * P)))
    k_hi = int(np.floor(hi / speed_mps * P))
    if k_hi >= N // 2:
        raise HeightfieldError(f"dx_m: {dx} m cannot carry {hi} Hz at {speed_mps} m/s")
    meta = {
        "kind": "two-track", "terrain": psd.name, "alpha": psd.alpha, "beta": psd.beta,
        "seed": int(seed), "phase_rng": "numpy default_rng([seed, 1]).uniform(0, 2pi) x2",
        "cross_slope": "analytic.cross_slope(n_components, half_track_m, seed)",
        "track_model": track_model, "half_track_m": T, "speed_mps": float(speed_mps),
        "duration_s": float(duration_s), "band_hz": [float(lo), float(hi)],
        "period_m": P, "k_lo": k_lo, "k_hi": k_hi, "n_components": k_hi - k_lo + 1,
        "dx_m": dx, "interpolation": "MuJoCo piecewise-planar; along a track linear in x",
        "compensated": bool(compensate), "lead_in": bool(lead_in), "x_start_m": float(x_start_m),
        "wb1_m": params.WB1, "wb2_m": params.WB2,
        "flat_end_m": flat_end, "ramp_end_m": ramp_end, "lead_ramp_s": LEAD_RAMP_S,
        "lead_settle_s": LEAD_SETTLE_S, "track_rows": [0, 3],
        "rows_y_m": [-1.5 * T, -0.5 * T, 0.5 * T, 1.5 * T], "params": params.name,
        "periods": n_per, "wrap": wrap,
    }
    comp = _components(meta)
    coefs = functools.partial(_line_coefs, comp, x0, dx if compensate else None)

    def track(coef):
        # z(x_i) = Re sum_k coef_k exp(j 2 pi k (x0 + i dx) / P): one period by an
        # inverse FFT, repeated over the grid (i = 0..M)
        spec = np.zeros(N, dtype=complex)
        spec[k_lo:k_hi + 1] = coef
        z = np.real(np.fft.ifft(spec)) * N
        return z[np.arange(M + 1) % N]

    fields = dict(half_track_m=T, track_rows=(0, 3), components=comp,
                  wrap=None if wrap is None else (wrap["from_m"], N),
                  speed_mps=float(speed_mps), duration_s=float(duration_s),
                  flat_end_m=flat_end, ramp_end_m=ramp_end, lead_settle_s=LEAD_SETTLE_S)
    if window is None:
        window = wrap is None and lead_in and (M + 1) * dx > WINDOW_MIN_M
    if window:
        if wrap is not None or not lead_in:
            raise HeightfieldError("window: a windowed terrain needs the lead-in and a grid "
                                   "that does not repeat (period_max_s=None or a short run)")
        from ._stream import CosineSource
        # the lines' coefficients exactly as track() puts them into the inverse FFT, made
        # by the source a slice at a time (not held: 23 MB at an 8 h terrain's cosines)
        src = CosineSource(coefs, comp.n_cpm.size, k_lo, N, M + 1, x0, dx, (flat_end, ramp_end))
        cols = min(M + 1, window_columns(dx, speed_mps, params))
        meta["window"] = {"columns": cols, "source": "CosineSource (block-wise chirp-z)"}
        return windowed(Heightfield(float(x0), dx, -1.5 * T, T, src.columns(0, cols), meta,
                                    **fields), src)
    x = x0 + dx * np.arange(M + 1)
    coef_r, coef_l = coefs(slice(None))
    z_r, z_l = track(coef_r), track(coef_l)
    del coef_r, coef_l
    if lead_in:
        w = np.clip((x - flat_end) / (ramp_end - flat_end), 0.0, 1.0)
        w = 0.5 - 0.5 * np.cos(np.pi * w)
        z_r, z_l = w * z_r, w * z_l
    z = np.stack([z_r, z_r, z_l, z_l])
    # rows -1.5T, -0.5T (right, flat across y), 0.5T, 1.5T (left): the middle cell
    # row blends linearly between the tracks
    return Heightfield(float(x0), dx, -1.5 * T, T, z, meta, **fields)


def window_columns(dx_m: float, speed_mps: float, params) -> int:
    """Columns of the engine's moving window: WINDOW_M + WINDOW_S of travel at speed_mps
    + the wheelbase (params.WB1 + WB2), m, on a grid of step dx_m."""
    return int(np.ceil((WINDOW_M + WINDOW_S * speed_mps + params.WB1 + params.WB2) / dx_m)) + 1


def windowed(hf: Heightfield, source=None, *, window_cols: int | None = None) -> Heightfield:
    """hf as a windowed terrain: z_m its first window_cols columns, the rest read from
    source (a `_stream` source of the whole grid; default an `ArraySource` of hf.z_m, e.g.
    a long file's grid), the quantisation pinned to the whole grid's range (one pass over
    the source's blocks). The engine moves the window with the vehicle
    (docs/engine.md, 'The moving heightfield window')."""
    from ._stream import ArraySource
    if hf.wrap is not None:
        raise HeightfieldError("window: a repeating terrain (wrap) is bounded already")
    src = ArraySource(hf.z_m) if source is None else source
    cols = hf.z_m.shape[1] if window_cols is None else int(window_cols)
    if not (2 <= cols <= src.nx):
        raise HeightfieldError(f"window_cols: {window_cols!r} must be in [2, {src.nx}]")
    meta = dict(hf.meta)
    meta["window"] = dict(meta.get("window") or {}, columns=cols)
    return dataclasses.replace(hf, z_m=hf.z_m[:, :cols] if hf.z_m.shape[1] != cols else hf.z_m,
                               meta=meta, source=src, z_range=src.z_range())


def analysis_start_s(hf: Heightfield, x_rear0_m: float, speed_mps: float) -> float:
    """Time from which the rear wheels are LEAD_SETTLE_S past the ramp, s."""
    if hf.ramp_end_m is None or hf.lead_settle_s is None:
        raise HeightfieldError("heightfield: no lead-in (ramp_end_m, lead_settle_s); "
                               "synthesize it with lead_in=True")
    return (hf.ramp_end_m - x_rear0_m) / speed_mps + hf.lead_settle_s
