"""Discrete obstacles on a two-track heightfield, and the rolling-disc tire profile (numpy).

Obstacles (docs/obstacles.md): a log across both tracks, a stump or a rock under
one track, a ditch or rut under one or both tracks, each at a distance along the
path. ``x`` is measured from where the **front axle** is at the start of the
analysed window (`analysis_start_s`), so an obstacle at x = 5 m is reached by the
front wheels 5 m / V after the analysis starts, on the flat or rough ground the
synthesis made there. The obstacle's section at each track line is extruded
across that track's ribbon (rows 0-1 right, 2-3 left), so the wheels see exactly
the section under their track and no lateral slope (as the synthesis' ribbons).

The SPEC language and the `Obstacle` type are skidder.bridge.scenario's
(`parse_obstacle`): a Scenario stores obstacles as canonical SPEC texts.

Rolling disc (`rolling_disc`): the profile the centre of a disc of radius rho
rolled over a profile z follows is the upper envelope of circles, D(x) =
max_s [z(s) + sqrt(rho² - (x - s)²)]; the disc's effective ground profile is
D - rho. A wheel of radius R cannot follow a feature shorter than its footprint.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from skidder.bridge.scenario import Obstacle, ObstacleError, parse_obstacle

__all__ = ["obstacle_heights", "obstacle_extent", "lay_obstacles", "rolling_disc",
           "disc_profile_heightfield", "min_feature_m", "ObstacleSource", "DiscSource"]


def obstacle_heights(ob: Obstacle, x_m, track: str, half_track_m: float,
                     x_origin_m: float) -> np.ndarray:
    """The obstacle's height above the local ground along one track line, m (nan: not there).

    x_m (n,) grid x, m; track "right" (y = -T) or "left" (y = +T); x_origin_m the
    world x of the obstacle's distance 0 (the front axle at the analysis start).
    A ditch returns negative heights (the trench floor below the ground).
    """
    x = np.asarray(x_m, float)
    out = np.full(x.shape, np.nan)
    if track not in ob.tracks():
        return out
    y = -half_track_m if track == "right" else half_track_m
    if ob.kind == "log":
        a = 0.5 * ob.get("d")
        ang = math.radians(ob.get("angle"))
        # axis through (x, 0) at angle to the y axis: at the track it crosses x + y tan(angle);
        # the vertical section along x is an ellipse with semi-axes a / cos(angle), a
        xc = x_origin_m + ob.x + y * math.tan(ang)
        u = (x - xc) * math.cos(ang) / a
        inside = np.abs(u) <= 1.0
        out[inside] = a + a * np.sqrt(1.0 - u[inside] ** 2)
        return out
    xc = x_origin_m + ob.x
    if ob.kind == "ditch":
        half = 0.5 * ob.get("w")
        out[np.abs(x - xc) <= half] = -ob.get("depth")
        return out
    half = 0.5 * ob.get("l")
    inside = np.abs(x - xc) <= half
    if ob.kind == "stump":
        out[inside] = ob.get("h")
    else:   # rock: a smooth (1 - cos) bump
        out[inside] = ob.get("h") * (0.5 + 0.5 * np.cos(np.pi * (x[inside] - xc) / half))
    return out


def obstacle_extent(ob: Obstacle, half_track_m: float, x_origin_m: float) -> tuple[float, float]:
    """World x range the obstacle covers on its tracks, m: (start, end).

    A log's section along the path is a / cos(angle) either side of its axis, which
    crosses the tracks (y = -T, +T) at x -+ T tan(angle); the others span their length
    (a ditch its width) about x. x_origin_m as `obstacle_heights`."""
    xc = x_origin_m + ob.x
    if ob.kind == "log":
        a = 0.5 * ob.get("d")
        ang = np.radians(ob.get("angle"))
        half = a / np.cos(ang)
        shift = half_track_m * abs(np.tan(ang))
        return xc - shift - half, xc + shift + half
    half = 0.5 * (ob.get("w") if ob.kind == "ditch" else ob.get("l"))
    return xc - half, xc + half


def min_feature_m(obstacles) -> float:
    """The shortest obstacle extent along the path, m (inf without obstacles)."""
    return min((parse_obstacle(o).length_m() for o in obstacles), default=math.inf)


def lay_obstacles(hf, obstacles, *, x_origin_m: float):
    """A copy of a two-track heightfield with the obstacles laid on its track ribbons.

    Logs, stumps and rocks rest on the ground at their centre (their top is the
    ground height there plus the section); ditches cut their depth below the local
    ground. Where obstacles overlap the highest (for ditches, the lowest) wins.
    The copy's ``obstacles`` are the `Obstacle` objects, ``obstacle_origin_m`` the origin;
    its meta records them (their dicts and the origin).

    A windowed terrain (``hf.source``; docs/engine.md, 'The moving heightfield window')
    gets a source that lays them into each block it gives (`ObstacleSource`): the obstacles
    are local, so only the columns about them change, and every column equals the whole
    grid's with the obstacles laid, value for value (its range, the quantisation's, too).
    """
    from ._heightfield import HeightfieldError
    obs = [parse_obstacle(o) for o in obstacles]
    if hf.track_rows is None:
        raise HeightfieldError("obstacles: this heightfield has no two-track layout")
    if hf.wrap is not None:     # an obstacle on it would come back every period
        raise HeightfieldError("obstacles: this heightfield repeats one period along the "
                               "run; synthesize it with period_max_s=None to lay obstacles on it")
    meta = dict(hf.meta)
    meta["obstacles"] = [o.as_dict() for o in obs]
    meta["obstacle_origin_m"] = float(x_origin_m)
    fields = dict(meta=meta, obstacles=tuple(obs), obstacle_origin_m=float(x_origin_m))
    if hf.source is not None:   # its z_m is the first window only
        src = ObstacleSource(hf, obs, x_origin_m=x_origin_m)
        cols = hf.z_m.shape[1]
        return dataclasses.replace(hf, z_m=src.columns(0, cols), source=src,
                                   z_range=src.z_range(), **fields)
    z = np.array(hf.z_m, float)
    _lay(z, hf.x_m, obs, hf, x_origin_m)
    return dataclasses.replace(hf, z_m=z, **fields)


def _lay(z: np.ndarray, x: np.ndarray, obs, hf, x_origin_m: float) -> None:
    """Lay the obstacles, in order, on the columns z (ny, n) at grid x (n,), m, in place
    (`lay_obstacles`; the whole grid, or an `ObstacleSource` patch holding every column
    each of its obstacles covers)."""
    from ._heightfield import HeightfieldError
    T = float(hf.half_track_m)
    ribbons = {"right": (0, 1), "left": (2, 3)}
    for ob in obs:
        for track in ob.tracks():
            r0, _ = ribbons[track]
            prof = z[r0].copy()
            h = obstacle_heights(ob, x, track, T, x_origin_m)
            sel = np.isfinite(h)
            if not np.any(sel):
                raise HeightfieldError(f"{ob.kind}.x: {ob.x:g} m lies outside the terrain "
                                       f"(grid x {hf.x0_m:.1f} .. {hf.x_end_m:.1f} m)")
            idx = np.flatnonzero(sel)
            base = prof[idx[len(idx) // 2]]
            if ob.kind == "ditch":
                new = np.where(sel, np.minimum(prof, prof + np.nan_to_num(h)), prof)
            else:
                new = np.where(sel, np.maximum(prof, base + np.nan_to_num(h)), prof)
            for r in ribbons[track]:
                z[r] = new


class ObstacleSource:
    """A windowed terrain's source (skidder.bridge.terrain._stream) with obstacles laid:
    the base source's columns, and where they meet an obstacle the patch that
    `lay_obstacles` lays there on the whole grid.

    Each obstacle covers the columns of its `obstacle_extent` (one more either side);
    obstacles whose columns meet are laid together, in order, on one patch (a later one
    reads the ground an earlier one left, as on the whole grid). A patch is made once
    (O(its columns)); blocks away from every patch are the base's own.

    hf : the windowed Heightfield (its ``source``, grid and half track)
    obs : the `Obstacle` objects; x_origin_m : world x of their distance 0, m
    """

    def __init__(self, hf, obs, *, x_origin_m: float):
        from ._heightfield import HeightfieldError
        self.base = hf.source
        self.ny, self.nx = int(self.base.ny), int(self.base.nx)
        T = float(hf.half_track_m)
        spans = []
        for ob in obs:
            lo, hi = obstacle_extent(ob, T, x_origin_m)
            c0 = max(int(np.floor((lo - hf.x0_m) / hf.dx_m)) - 1, 0)
            c1 = min(int(np.ceil((hi - hf.x0_m) / hf.dx_m)) + 2, self.nx)
            if c1 - c0 < 1:
                raise HeightfieldError(f"{ob.kind}.x: {ob.x:g} m lies outside the terrain "
                                       f"(grid x {hf.x0_m:.1f} .. {hf.x_end_m:.1f} m)")
            spans.append([c0, c1, [ob]])
        merged: list = []
        for c0, c1, o in sorted(spans, key=lambda s: s[0]):
            if merged and c0 <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], c1)
                merged[-1][2] += o
            else:
                merged.append([c0, c1, o])
        self.patches = []      # (c0, c1, heights (ny, c1 - c0)) in column order
        for c0, c1, group in merged:
            group = [ob for ob in obs if any(ob is g for g in group)]     # laid in order
            z = self.base.columns(c0, c1)
            _lay(z, hf.x0_m + hf.dx_m * np.arange(c0, c1), group, hf, x_origin_m)
            z.flags.writeable = False
            self.patches.append((c0, c1, z))

    def columns(self, c0: int, c1: int) -> np.ndarray:
        """Heights of columns c0 .. c1 - 1 (ny, c1 - c0), m (a new array)."""
        out = self.base.columns(c0, c1)
        for p0, p1, z in self.patches:
            a0, a1 = max(c0, p0), min(c1, p1)
            if a0 < a1:
                out[:, a0 - c0:a1 - c0] = z[:, a0 - p0:a1 - p0]
        return out

    def rows_equal(self, r0: int, r1: int) -> bool:
        """Whether grid rows r0 and r1 are equal along the whole grid: the base's, and
        each patch's (an obstacle is laid on both rows of its track's ribbon)."""
        return self.base.rows_equal(r0, r1) and all(np.array_equal(z[r0], z[r1])
                                                    for _, _, z in self.patches)

    def z_range(self) -> tuple[float, float]:
        """(min, max) of every height, m: the base's blocks' ranges (one pass over them,
        kept by the base) where no patch lies, the blocks with a patch again."""
        from ._stream import BLOCK_COLS
        lo, hi = np.inf, -np.inf
        hit = {b for p0, p1, _ in self.patches
               for b in range(p0 // BLOCK_COLS, (p1 - 1) // BLOCK_COLS + 1)}
        for b in range((self.nx - 1) // BLOCK_COLS + 1):
            if b in hit:
                z = self.columns(b * BLOCK_COLS, min((b + 1) * BLOCK_COLS, self.nx))
                blo, bhi = float(z.min()), float(z.max())
            elif hasattr(self.base, "block_range"):
                blo, bhi = self.base.block_range(b)
            else:                  # a source without block ranges (a DiscSource): read it
                z = self.base.columns(b * BLOCK_COLS, min((b + 1) * BLOCK_COLS, self.nx))
                blo, bhi = float(z.min()), float(z.max())
            lo, hi = min(lo, blo), max(hi, bhi)
        return lo, hi


def rolling_disc(z_m, dx_m: float, radius_m: float) -> np.ndarray:
    """The effective profile of a disc of radius rho rolled over a sampled profile, m.

    D(x_i) - rho with D(x_i) = max over samples j within rho of z_j + sqrt(rho² - (x_j - x_i)²):
    the height of the disc's lowest point when it rests on the profile above x_i.
    The samples stand for the polyline; between two samples the polyline can lie
    above the circles through them by at most dx²/(8 rho) (0.4 µm for dx = 5 mm,
    rho = 0.77 m). The ends are padded with their first and last values.

    z_m (n,) elevations at spacing dx_m, m; radius_m > 0. Returns (n,) m.
    """
    z = np.asarray(z_m, float)
    rho = float(radius_m)
    if not (math.isfinite(rho) and rho > 0):
        raise ObstacleError(f"radius_m: {radius_m!r}; expected a finite radius > 0 m")
    m = int(math.floor(rho / dx_m))
    pad = np.concatenate([np.full(m, z[0]), z, np.full(m, z[-1])])
    best = z + rho
    n = z.size
    for j in range(1, m + 1):
        cap = math.sqrt(max(rho * rho - (j * dx_m) ** 2, 0.0))
        best = np.maximum(best, np.maximum(pad[m + j:m + j + n], pad[m - j:m - j + n]) + cap)
    return best - rho


def disc_profile_heightfield(hf, radius_m: float, *, wheel_radius_m: float | None = None):
    """A copy of a two-track heightfield whose track ribbons carry the rolling-disc profile
    of radius ``radius_m`` (its ``disc_radius_m``); docs/obstacles.md says why the
    engine lays R - r under its contact sphere of radius r.

    wheel_radius_m : the disc tire's radius R the profile stands for, m (its
    ``wheel_radius_m``: a wheel's reach ahead of its centre), or None. The meta records
    both (and ``tire_shape`` "disc" with a wheel radius)."""
    meta = dict(hf.meta)
    meta["disc_radius_m"] = float(radius_m)
    if wheel_radius_m is not None:
        meta["tire_shape"] = "disc"
        meta["wheel_radius_m"] = wheel_radius_m
    fields = dict(meta=meta, disc_radius_m=float(radius_m),
                  wheel_radius_m=None if wheel_radius_m is None else float(wheel_radius_m))
    if hf.source is not None:   # its z_m is the first window only: the profile block by block
        src = DiscSource(hf, radius_m)
        return dataclasses.replace(hf, z_m=src.columns(0, hf.z_m.shape[1]), source=src,
                                   z_range=src.z_range(), **fields)
    z = np.array(hf.z_m, float)
    _disc_rows(z, hf.dx_m, radius_m)
    return dataclasses.replace(hf, z_m=z, **fields)


def _disc_rows(z: np.ndarray, dx_m: float, radius_m: float) -> None:
    """The track ribbons of z (4, n) replaced by their rolling-disc profile, in place."""
    for rows in ((0, 1), (2, 3)):
        prof = rolling_disc(z[rows[0]], dx_m, radius_m)
        for r in rows:
            z[r] = prof


class DiscSource:
    """A windowed terrain's source (skidder.bridge.terrain._stream) carrying the
    rolling-disc profile of radius rho on its track ribbons (`disc_profile_heightfield`).

    The profile at a column is a maximum over the columns within m = floor(rho / dx) of it
    (`rolling_disc`): columns c0 .. c1 - 1 are made from the base's c0 - m .. c1 + m - 1
    (clipped to the grid, whose ends `rolling_disc` pads with their values, as on the whole
    grid), so each equals the whole grid's profile value for value. The range (for the
    quantisation) is one pass over the grid at construction.
    """

    BLOCK = 1 << 17      # columns a pass reads at a time (the base's block size)

    def __init__(self, hf, radius_m: float):
        from ._heightfield import HeightfieldError
        rho = float(radius_m)
        if not (math.isfinite(rho) and rho > 0):
            raise ObstacleError(f"radius_m: {radius_m!r}; expected a finite radius > 0 m")
        if hf.disc_radius_m is not None:
            raise HeightfieldError("tire_shape: this terrain carries a disc profile already")
        self.base, self.dx, self.rho = hf.source, float(hf.dx_m), rho
        self.ny, self.nx = int(self.base.ny), int(self.base.nx)
        self.m = int(math.floor(rho / self.dx))
        self._range = None

    def columns(self, c0: int, c1: int) -> np.ndarray:
        """Heights of columns c0 .. c1 - 1 (ny, c1 - c0), m (a new array)."""
        c0, c1 = int(c0), int(c1)
        if not (0 <= c0 < c1 <= self.nx):
            raise ValueError(f"columns [{c0}, {c1}) outside the source's [0, {self.nx})")
        a0, a1 = max(c0 - self.m, 0), min(c1 + self.m, self.nx)
        z = self.base.columns(a0, a1)
        _disc_rows(z, self.dx, self.rho)
        return np.ascontiguousarray(z[:, c0 - a0:c1 - a0])

    def rows_equal(self, r0: int, r1: int) -> bool:
        """Rows equal along the whole grid: within a ribbon, by construction (both rows
        carry one profile); else the base's (two ribbons' profiles differ where their
        grounds do)."""
        return r0 == r1 or {r0, r1} in ({0, 1}, {2, 3}) or self.base.rows_equal(r0, r1)

    def z_range(self) -> tuple[float, float]:
        """(min, max) of every height, m (one pass, kept)."""
        if self._range is None:
            lo, hi = np.inf, -np.inf
            for c0 in range(0, self.nx, self.BLOCK):
                z = self.columns(c0, min(c0 + self.BLOCK, self.nx))
                lo, hi = min(lo, float(z.min())), max(hi, float(z.max()))
            self._range = (lo, hi)
        return self._range
