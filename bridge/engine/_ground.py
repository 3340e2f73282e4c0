"""The ground under the wheels during a run.

`ground_schedule`, the control that moves a bonded ground point along its path
(docs/engine.md, 'Tire modes'); `_Ground`, the elevation each wheel traverses and each
bonded ground point follows; `_Wrap`, a terrain that repeats past its grid (the hfield
moved a period ahead between chunks); the checks that the wheels start on the lead-in
and the grid is long enough.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from skidder.bridge.terrain import WRAP_GUARD_M, Heightfield

from ._model import GROUND_FOLLOW_HZ, EngineError, EngineModel

__all__ = ["ground_schedule"]


def ground_schedule(em: EngineModel, z0_m: np.ndarray, dt_s: float) -> np.ndarray:
    """Bonded mode: the control that moves each ground point along its path, m/s².

    z0_m : (n + 1, 4) ground elevation under wheels 1-4 at t_k = k dt (k = 0..n),
    with z0_m[0] the design pose's (the point starts at rest). Returns ctrl (n, 4):
    ctrl_k = (z0_{k+1} - 2 z0_k + z0_{k-1}) / dt² + w_f² z0_k. The actuator's force is
    A ctrl + support - A w_f² z (A = ``ground_mass_kg``, the slide's inertia; the
    gain carries A because MuJoCo rejects controls above 1e10), so the slide's
    acceleration is the path's second difference plus w_f² (z0 - z); MuJoCo's
    update v' = v + dt a, z' = z + dt v' then puts the point on z0_k at every
    step, exactly up to the tire forces / (A w_f²) (< 1e-7 m).
    """
    if em.tires != "bonded":
        raise EngineError(f"tires: {em.tires!r}; a ground schedule is for 'bonded' models")
    z = np.asarray(z0_m, dtype=float)
    if z.ndim != 2 or z.shape[1] != 4 or z.shape[0] < 2:
        raise EngineError(f"z0_m: shape {z.shape}, expected (n + 1, 4) with n >= 1")
    prev = np.vstack([z[:1], z[:-2]])            # z0_{-1} = z0_0: at rest at t = 0
    acc = (z[1:] - 2 * z[:-1] + prev) / dt_s**2
    w = 2 * np.pi * GROUND_FOLLOW_HZ
    return acc + w * w * z[:-1]


def check_start(hf: Heightfield, wx: np.ndarray, wy: np.ndarray, r: float) -> None:
    """The wheels (sphere centres wx, wy (4,), radius r) start on the flat lead-in, on the tracks."""
    T, flat = hf.half_track_m, hf.flat_end_m
    if flat is None or T is None:
        raise EngineError("terrain: not a synthesised two-track heightfield (no half_track_m "
                          "and flat_end_m: no lead-in)")
    if np.any(wx - r < hf.x0_m + hf.dx_m) or np.any(wx + r > flat):
        raise EngineError(f"terrain: the wheels start at x = {np.round(wx, 2).tolist()} m, "
                          f"not on the flat lead-in [{hf.x0_m:.2f}, {flat:.2f}] m "
                          "(synthesize with the vehicle's x_start_m)")
    want = np.array([-T, T, -T, T])
    if np.any(np.abs(wy - want) > 1e-6):
        raise EngineError(f"terrain: the wheels start at y = {np.round(wy, 4).tolist()} m, "
                          f"not on the tracks y = -T, +T = {-T}, {T} m")


def check_length(hf: Heightfield, wx: np.ndarray, r: float, V: float, total_s: float,
                 duration_s: float) -> None:
    """A grid that does not repeat holds the run: the front wheels stay on it."""
    x_need = float(max(wx)) + V * total_s + r
    x_have = hf.x_end_m - (np.ceil(r / hf.dx_m) + 1) * hf.dx_m
    if x_need > x_have:
        raise EngineError(
            f"terrain: too short for {duration_s:g} s analysed at {V:g} m/s: the front "
            f"wheels reach x = {x_need:.2f} m, the grid ends at {hf.x_end_m:.2f} m; "
            f"synthesize it with duration_s >= {duration_s + (x_need - x_have) / V:.1f}")


class _Ground:
    """The elevation under the wheels: what the record's path reads and the bonded ground
    points follow (made per chunk, beside the native calls).

    wx0, wy0 (4,): the wheels' centres at the design pose; ymax: a wheel's allowed
    lateral offset from its track; track_y (4,): the tracks' y; flat_ribbons: whether
    each ribbon is flat across y (the path is then the line along the track).
    """

    def __init__(self, hf: Heightfield, em, r: float, wx: np.ndarray, wy: np.ndarray,
                 V: float, dt: float):
        self.hf, self.em, self.r, self.V, self.dt = hf, em, r, V, dt
        # bonded: the ground points' schedule along the surface under each wheel point
        # (the carriage holds V exactly: no contact acts on it in this mode), made per chunk
        self.bonded = em.tires == "bonded"
        # disc tires (docs/obstacles.md): the grid carries the rolling-disc profile of
        # radius R - r, so the contact sphere (r) traces the R-disc's; the bonded ground
        # point follows that same traced profile, not the grid itself
        self.disc = hf.disc_radius_m is not None
        self.ymax = 0.5 * hf.dy_m - self.r      # a wheel's allowed lateral offset
        T = hf.half_track_m
        self.track_y = np.array([-T, T, -T, T])
        self.flat_ribbons = False
        self.windowed = hf.source is not None
        if self.bonded and not self.disc:
            # the wheels on one line (front and rear of a track) interpolated together; a
            # windowed terrain's lines are taken per chunk from its view (`along_lines`)
            self.line_y = list(dict.fromkeys(wy.tolist()))
            self.line_cols = [np.array([i for i, yi in enumerate(wy.tolist()) if yi == y])
                              for y in self.line_y]
            if not self.windowed:
                self.lines = [(c, hf.elevation_line(y)) for c, y in zip(self.line_cols, self.line_y)]
            # the record's path, the surface under the wheel centres: where each ribbon
            # (its track +- the allowed lateral offset, _monitor) lies between two
            # equal grid rows, the surface does not vary across y there and is the line
            # along the track (3x cheaper than the general triangle interpolation)
            z, ymax = hf.quantised(), self.ymax
            rows = [int(np.clip(np.floor((y - hf.y0_m) / hf.dy_m), 0, z.shape[0] - 2))
                    for y in self.track_y.tolist()]
            # (a windowed terrain: its rows along the whole grid, not the first window's)
            same = ((lambda r: hf.source.rows_equal(r, r + 1)) if self.windowed
                    else (lambda r: np.array_equal(z[r], z[r + 1])))
            self.flat_ribbons = all(
                hf.y0_m + r * hf.dy_m <= y - ymax and y + ymax <= hf.y0_m + (r + 1) * hf.dy_m
                and same(r) for r, y in zip(rows, self.track_y.tolist()))
        self.wx0, self.wy0 = wx, wy

    def wheel_paths(self, x: np.ndarray) -> np.ndarray:
        """The sphere-dilated profile under each wheel's sphere at centre x (n, 4), m."""
        return self.hf.wheel_path(x, ("right", "left", "right", "left"), self.r)

    def ground(self, x, y):
        """Bonded: the elevation each ground point follows (n, 4), m."""
        return self.wheel_paths(x) if self.disc else self.hf.elevation(x, y)

    def path(self, wx: np.ndarray, wy: np.ndarray) -> np.ndarray:
        """The elevation traversed at sphere centres (wx, wy) (n, 4): bonded the surface
        under the wheel points, which the ground points follow; contact the sphere-dilated
        profile under each sphere (RolloutResult.wheel_path_m)."""
        if self.flat_ribbons:
            return self.along_lines(wx)
        return self.ground(wx, wy) if self.bonded else self.wheel_paths(wx)

    def along_lines(self, x: np.ndarray) -> np.ndarray:
        """Bonded: the surface along each wheel point's start line at x (n, 4), m."""
        out = np.empty(x.shape)
        if self.hf.wrap is not None:
            x = self.hf.wrap_x(x)
        lines = self.lines if not self.windowed else [
            (c, v.elevation_line(y)) for v in [self.hf.view(float(x.min()), float(x.max()))]
            for c, y in zip(self.line_cols, self.line_y)]
        for cols, (xl, zl) in lines:
            # wheel by wheel (the transpose): np.interp starts each search from the last
            # point's interval, so sorted x costs O(1) a point; front and rear wheels
            # interleaved jump a wheelbase each point, a full search (4x slower)
            out[:, cols] = np.interp(x[:, cols].T, xl, zl).T
        return out

    def ctrl_chunk(self, i0: int, k: int) -> np.ndarray:
        """Bonded: the ground schedule's controls of steps i0 .. i0 + k - 1 (k, 4)."""
        a = max(i0 - 1, 0)                       # the second difference needs z0_{i0 - 1}
        tk = np.arange(a, i0 + k + 1) * self.dt
        xk = self.wx0[None, :] + self.V * tk[:, None]
        # the wheel points keep their y: the disc's traced profile, or the surface along
        # each line, interpolated
        z0 = (self.ground(xk, np.broadcast_to(self.wy0, xk.shape)) if self.disc
              else self.along_lines(xk))
        u = ground_schedule(self.em, z0, self.dt)
        return u[i0 - a:]


class _Wrap:
    """A terrain that repeats one period past its grid (Heightfield.wrap): the run gets
    its own copy of the model (``model``), whose hfield geom `place_ground` moves a whole
    number of periods ahead before each chunk, so that the grid lies under the wheels;
    chunks are cut short enough to stay on it (``max_chunk_steps``)."""

    def __init__(self, hf: Heightfield, m: mujoco.MjModel, V: float, r: float, dt: float,
                 wx: np.ndarray, duration_s: float, centre_cols: slice):
        self.V, self.r, self.dt = V, r, dt
        from_m, n_cells = hf.wrap
        # the terrain serves the distance it was synthesised for, as a whole grid would
        have_m = float(hf.speed_mps) * float(hf.duration_s)
        need_m = self.V * duration_s
        if need_m > have_m * (1 + 1e-9):
            raise EngineError(
                f"terrain: synthesised for {have_m:.1f} m analysed, {duration_s:g} s at "
                f"{self.V:g} m/s need {need_m:.1f} m; synthesize it with "
                f"duration_s >= {need_m / float(hf.speed_mps):.1f}")
        # a wheel that reaches past the guard would read the ramp or the grid's end where
        # the surface is periodic: the disc profile's R - r plus the sphere, or the sphere
        reach = self.r + float(hf.disc_radius_m or 0.0) + hf.dx_m
        if reach > WRAP_GUARD_M:
            raise EngineError(f"terrain: a wheel reaching {reach:.2f} m does not fit a repeating "
                              f"grid's {WRAP_GUARD_M:g} m guard; synthesize it with period_max_s=None")
        self.model = copy.copy(m)           # the caller's model is never moved
        g = [i for i in range(self.model.ngeom) if self.model.geom_type[i] == mujoco.mjtGeom.mjGEOM_HFIELD]
        if len(g) != 1 or self.model.body_bvhnum[0] > 1:
            # several world geoms share one compiled bounding-volume tree, which a moved
            # hfield would leave behind
            raise EngineError(f"engine: a repeating terrain needs the hfield as the world's one "
                              f"geom; the model has {len(g)} hfield geom(s) and "
                              f"{int(self.model.body_bvhnum[0])} world volumes")
        self.ground_geom, self.ground_x = g[0], float(self.model.geom_pos[g[0], 0])
        self.period_m = n_cells * hf.dx_m
        self.wrap_lo = from_m + self.r      # the wheels' centres stay in [lo, hi] + k period
        self.wrap_hi = hf.x_end_m - WRAP_GUARD_M - self.r
        self.shift = 0
        # the room a chunk has: the wheels' rear end placed at most one period past lo, the
        # front at most hi; at 1.25 V (a carriage holds V within a few % on honest ground)
        room = self.wrap_hi - (self.wrap_lo + self.period_m) - float(np.ptp(wx))
        self.max_chunk_steps = int(room / (1.25 * self.V) / self.dt)
        if self.max_chunk_steps < 1:
            raise EngineError(f"terrain: its wrapped grid leaves {room:.2f} m of room for a chunk "
                              f"at {self.V:g} m/s (synthesize it with this vehicle and speed)")
        self.centre_x = np.arange(centre_cols.start, centre_cols.stop, 3)

    def place_ground(self, x: np.ndarray) -> None:
        """Before a chunk, wheels at centre x (4,): the hfield geom as many whole periods
        ahead as the rear wheel has gone past its first period (the surface under every
        wheel is unchanged: it is periodic there)."""
        k = max(int(np.floor((float(x.min()) - self.wrap_lo) / self.period_m)), 0)
        if k != self.shift:
            self.model.geom_pos[self.ground_geom, 0] = self.ground_x + k * self.period_m
            self.shift = k

    def check_window(self, x: np.ndarray, i1: int) -> None:
        """After a chunk, wheels at centre x (4,): still on the grid as placed."""
        if float(x.max()) > self.wrap_hi + self.shift * self.period_m:
            raise EngineError(f"engine: the vehicle outran its terrain's grid near t = {i1 * self.dt:.1f} s "
                              f"(front wheel at x = {float(x.max()):.2f} m, the grid placed to "
                              f"{self.wrap_hi + self.shift * self.period_m:.2f} m): its speed rose "
                              f"25 % over {self.V:g} m/s")


class _Slide:
    """A windowed terrain (Heightfield.source; docs/engine.md, 'The moving heightfield
    window'): the run's own model copy (``model``), whose compiled hfield holds a window
    of the grid's columns; before each chunk `place_ground` writes the columns ahead into
    ``model.hfield_data`` and moves the hfield geom over them when the chunk would leave
    the window, so the surface under every wheel is the whole grid's, value for value.
    Chunks are cut short enough to stay on the window (``max_chunk_steps``)."""

    BACK_M = 1.0        # grid kept behind the rear wheels' spheres

    def __init__(self, hf, m: mujoco.MjModel, V: float, r: float, dt: float,
                 wx: np.ndarray, centre_cols: slice):
        self.hf, self.V, self.r, self.dt = hf, V, r, dt
        self.model = copy.copy(m)           # the caller's model is never written to
        g = [i for i in range(self.model.ngeom) if self.model.geom_type[i] == mujoco.mjtGeom.mjGEOM_HFIELD]
        if len(g) != 1 or self.model.body_bvhnum[0] > 1:
            raise EngineError(f"engine: a windowed terrain needs the hfield as the world's one "
                              f"geom; the model has {len(g)} hfield geom(s) and "
                              f"{int(self.model.body_bvhnum[0])} world volumes")
        self.ground_geom = g[0]
        h = int(self.model.geom_dataid[g[0]])
        self.nrow, self.ncol = int(self.model.hfield_nrow[h]), int(self.model.hfield_ncol[h])
        if (self.nrow, self.ncol) != hf.z_m.shape:
            raise EngineError(f"engine: the model's hfield is {self.nrow} x {self.ncol}, the "
                              f"terrain's window {hf.z_m.shape[0]} x {hf.z_m.shape[1]}: build "
                              "the model from this terrain")
        self.adr = int(self.model.hfield_adr[h])
        self.ground_x = float(self.model.geom_pos[g[0], 0])      # the window at column 0
        self.c0 = None                                           # not yet written
        self.reach = self.r + float(hf.disc_radius_m or 0.0) + 2 * hf.dx_m
        # the room a chunk has: the window less the grid behind, the vehicle and the
        # sphere ahead; at 1.25 V (a carriage holds V within a few % on honest ground)
        room = (self.ncol - 3) * hf.dx_m - self.BACK_M - float(np.ptp(wx)) - 2 * self.reach
        self.max_chunk_steps = int(room / (1.25 * self.V) / self.dt)
        if self.max_chunk_steps < 1:
            raise EngineError(f"terrain: its window of {self.ncol} columns leaves {room:.2f} m "
                              f"of room for a chunk at {self.V:g} m/s (synthesize it with this "
                              "vehicle and speed)")
        self.centre_x = np.arange(centre_cols.start, centre_cols.stop, 3)

    def _covers(self, lo: float, hi: float) -> bool:
        if self.c0 is None:
            return False
        x0 = self.hf.x0_m + self.c0 * self.hf.dx_m
        return x0 + self.hf.dx_m <= lo and hi <= x0 + (self.ncol - 2) * self.hf.dx_m

    def place_ground(self, x: np.ndarray) -> None:
        """Before a chunk, wheels at centre x (4,): if the chunk's reach (the rear sphere
        less BACK_M to the front one at 1.25 V over a chunk) leaves the window, the window
        from BACK_M behind the rear sphere: its heights written, the geom moved there."""
        hf = self.hf
        lo = float(x.min()) - self.reach
        hi = float(x.max()) + self.reach + 1.25 * self.V * self.max_chunk_steps * self.dt
        if self._covers(lo, hi):
            return
        c0 = int(np.floor((lo - self.BACK_M - hf.x0_m) / hf.dx_m))
        c0 = min(max(c0, 0), hf.n_columns - self.ncol)
        if c0 != self.c0:
            data = hf.window_data(c0)
            self.model.hfield_data[self.adr:self.adr + data.size] = data.ravel()
            self.model.geom_pos[self.ground_geom, 0] = self.ground_x + c0 * hf.dx_m
            self.c0 = c0

    def check_window(self, x: np.ndarray, i1: int) -> None:
        """After a chunk, wheels at centre x (4,): still on the window as placed."""
        x_hi = self.hf.x0_m + (self.c0 + self.ncol - 1) * self.hf.dx_m - self.reach
        if float(x.max()) > x_hi:
            raise EngineError(f"engine: the vehicle outran its terrain's window near t = "
                              f"{i1 * self.dt:.1f} s (front wheel at x = {float(x.max()):.2f} m, "
                              f"the window placed to {x_hi:.2f} m): its speed rose 25 % over "
                              f"{self.V:g} m/s")
