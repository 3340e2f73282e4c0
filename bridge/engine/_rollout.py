"""Native MuJoCo rollouts of the engine twin over a heightfield (docs/twin.md, 'Rollouts').

One run = one `EngineModel` (skidder.bridge.engine.build) driven from its design pose at
constant speed for the lead-in plus the analysed duration. The time loop is
MuJoCo's own (``mujoco.rollout.Rollout``, implicitfast), in chunks so that a
progress bar can move and a divergence stops the run early. The chunks of all runs
share the native threads first come, first served, each run's in order and each from
the last state and warm start of the one before (a chunked run is one continuous
integration); the main thread processes them beside the native calls, which release
the GIL.

Time alignment: the sample n of every output belongs to the state before step n
(t_n = n dt): MuJoCo evaluates the sensors at that state and the step's
acceleration is qacc_n = (qvel_{n+1} - qvel_n) / dt exactly (implicitfast updates
the velocity by dt qacc).
"""

from __future__ import annotations

import copy
import functools
import queue
import sys
import threading
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import mujoco
import mujoco.rollout
import numpy as np
from scipy import signal
from threadpoolctl import ThreadpoolController

from skidder import analytic
from skidder.bridge.scenario import DEFAULT_DURATION_S
from skidder.bridge.terrain import WRAP_GUARD_M, Heightfield, analysis_start_s

from ._ground import ground_schedule
from ._model import EngineError

__all__ = ["RolloutResult", "RunSpec", "simulate", "initial_state",
           "POSE_STRIDE_S", "ENERGY_LIMIT", "STREAM_CHANNELS"]

# the channels a rollout accumulates Welch sums of over its whole window: the ride
# channels (analytic.RIDE_CHANNELS, z theta phi), then the seat's fore-aft and lateral
# accelerations (Wd-weighted for the daily exposure A(8))
STREAM_CHANNELS = ("z", "theta", "phi", "seat_x", "seat_y")

POSE_STRIDE_S = 0.01        # kinematics (poses, site frames, wheel x) every 10 ms
# simulated seconds per native call (progress, early stop): an interrupt waits for the
# call in flight, ~0.04-0.1 s of wall time a run on this machine. Each chunk costs ~100
# numpy calls of fixed overhead: 4 s against 2 s cut the Python time per step in place by
# a fifth (benchmarks/rollout.py --chunk-s, docs/campaigns.md)
CHUNK_S = 4.0
TAIL_STEPS = 500   # a run's last chunk, whose processing nothing runs beside
PROGRESS_MIN_STEPS = 50_000  # no bar for runs shorter than ~1 s of wall time

# Numerical failure, told from honest motion by energy: the vehicle's energy in q,
# E = 1/2 qdot' M qdot + 1/2 q' K q (the linear model's M, K), against what the
# ground and gravity can put in, E_ref = m (g (H + terrain span) + V²/2): dropping
# the whole vehicle from its cg height off the highest point, or throwing it up at
# the travel speed. A blow-up grows exponentially through any multiple of it;
# the roughest honest runs of the envelope reach < 2 E_ref (docs/engine.md, 'Envelope').
ENERGY_LIMIT = 100.0


@dataclass(frozen=True)
class RunSpec:
    """One run: an engine model over its heightfield at constant speed.

    engine : skidder.bridge.engine.EngineModel built with ``hfield=hfield``
    hfield : the Heightfield the model was built over (for the traversed path)
    speed_mps : carriage speed, m/s (sets the initial velocity)
    label : free text carried into the result (e.g. "bonded seed 3")
    """

    engine: object
    hfield: Heightfield
    speed_mps: float
    label: str = ""


@dataclass(frozen=True)
class RolloutResult:
    """Time-major outputs of one run (n_t samples at t_n = n dt, from t = 0).

    The series are the run's record: its first n_t of ``total_steps`` samples (all of
    them unless `simulate` was given ``record_s``). What covers the whole analysed
    window, accumulated while the run went: ``ride_welch`` (analytic.WelchPSD of the
    STREAM_CHANNELS: the seat accelerometer's z, the step accelerations of theta_s and
    phi_s, the seat accelerometer's x and y, gravity removed; None under one Welch
    segment), ``ride_vdv`` ({z, theta, phi}: VDV of the ISO-weighted signals, Wk, We,
    We, weighted from rest at t = 0 and summed over the window, m/s^1.75 and
    rad/s^1.75), `contact_loss_fraction`, `tensile_fraction`, `findings`.

    time_s (n_t,); dt_s; analysis_start_s: first time of the analysed window, s.
    q (n_t, n_q): analytic coordinates, qmap @ (qpos - qpos_design), m / rad;
    qdot, qacc (n_t, n_q): their rates, m/s / rad/s, m/s² / rad/s² (qacc is the
    engine's own step acceleration mapped by vmap).
    sensors: name -> (n_t,) or (n_t, dim) sensor data; accelerometers with gravity
    removed (the gravity vector expressed in the site frame subtracted), m/s².
    tire_force_n (n_t, 4): ground force on wheels 1-4, N, compression positive:
    contact mode the touch sensors (0 when lost); bonded the tire spring's force
    on its prescribed ground point (negative where the linear tire would pull).
    contact_lost (n_t, 4) bool: contact mode, tire force <= 0 for at least
    FLIGHT_MIN_STEPS steps (the tire left the ground; shorter losses are the contact
    passing a prism edge, counted as ``findings()["contact_chatter_fraction"]``);
    bonded, never (the ground point cannot be left).
    wheel_x_m, wheel_y_m (n_t, 4): sphere centres, m (the engine's own, every step).
    wheel_path_m (n_t, 4): elevation traversed, m: contact mode under each sphere
    (Heightfield.wheel_path, the sphere-dilated profile); bonded the surface under
    the wheel point (Heightfield.elevation), which the ground points follow.
    tire_z_m (n_t, 4): elevation of the ground point the sphere traces (sphere centre z
    - ``contact_centre_m``: r, the sphere bottom; R with geometric elements), m (includes
    the contact penetration).
    pose_time_s (n_f,), body_names (nb,), body_pos (n_f, nb, 3) m, body_quat
    (n_f, nb, 4) (w, x, y, z): poses for playback, every POSE_STRIDE_S of the record.
    Every kinematic quantity comes out of the native rollout itself, as sensors
    (EngineModel.kinematic_sensors): no pose is recomputed in Python.
    """

    time_s: np.ndarray
    dt_s: float
    analysis_start_s: float
    q: np.ndarray
    qdot: np.ndarray
    qacc: np.ndarray
    sensors: dict
    tire_force_n: np.ndarray
    contact_lost: np.ndarray
    wheel_x_m: np.ndarray
    wheel_y_m: np.ndarray
    wheel_path_m: np.ndarray
    tire_z_m: np.ndarray
    pose_time_s: np.ndarray
    body_names: tuple
    body_pos: np.ndarray
    body_quat: np.ndarray
    vehicle: str
    tires: str
    speed_mps: float
    sphere_radius_m: float
    steps_per_s: float
    label: str = ""
    meta: dict = field(default_factory=dict)
    total_steps: int = 0
    ride_welch: object = None
    ride_vdv: dict | None = None
    loss_fraction: np.ndarray | None = None
    tensile_fraction_window: np.ndarray | None = None

    @property
    def window(self) -> slice:
        """Samples of the analysed window that the record holds."""
        return slice(int(round(self.analysis_start_s / self.dt_s)), self.time_s.size)

    @property
    def recorded_all(self) -> bool:
        """Whether the record holds the whole run (else its first part only)."""
        return self.time_s.size >= self.total_steps

    def contact_loss_fraction(self) -> np.ndarray:
        """(4,) fraction of the analysed time each tire is off the ground (whole window)."""
        return np.asarray(self.loss_fraction, float)

    def tensile_fraction(self) -> np.ndarray:
        """(4,) fraction of the analysed time the engine's tire force pulls (bonded only;
        0 in contact mode, whose contact cannot pull; whole window)."""
        return np.asarray(self.tensile_fraction_window, float)

    def findings(self) -> dict:
        """Large physical motion over the whole run: reported, never an error.

        peak_pitch_rad, peak_roll_rad: max |theta_s|, |phi_s|; airborne_s (4,): time
        each wheel is off the ground; all_airborne_s: time all four are;
        longest_flight_s (4,); contact_chatter_fraction (4,): analysed time in contact
        losses too short to be flights (numerical, reported apart); rollover: None or {"axis", "time_s", "angle_rad",
        "limit_rad"} the first time the sprung mass tips past its static stability
        angle (roll atan(T/H), pitch atan(WB1/H) nose down, atan(WB2/H) nose up, H
        the cg height, T the wheel arm); peak_energy_ratio: max E / E_ref (ENERGY_LIMIT).
        """
        return dict(self.meta.get("findings", {}))


# A loss of contact shorter than the contact's own time constant (solref 4 dt) plus a
# step is the solver passing a prism edge, not a flight: on iso-B at 15 km/h (13-DOF,
# linear tire forces never tensile) all 1239 losses of a rear tire lasted one step.
FLIGHT_MIN_STEPS = 5


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(starts, ends) of the True runs of a 1-D bool array, ends exclusive."""
    _, a, b = _column_runs(mask[:, None])
    return a, b


def _column_runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(column, start, end) of the True runs of each column of a (n, k) bool array, ends
    exclusive, column by column: one pass for all columns (a chunk's chatter has
    hundreds of runs)."""
    n, k = mask.shape
    if n == 0:
        return (np.zeros(0, dtype=np.intp),) * 3
    edge = np.zeros((k, n + 1), dtype=np.int8)
    m = mask.T.astype(np.int8)
    edge[:, 0] = m[:, 0]
    np.subtract(m[:, 1:], m[:, :-1], out=edge[:, 1:n])
    edge[:, n] = -m[:, -1]
    col, at = np.nonzero(edge)        # row-major: column by column, each in time order
    return col[0::2], at[0::2], at[1::2]


def _flights(lost: np.ndarray, min_steps: int) -> np.ndarray:
    """``lost`` (n, k) bool with the runs shorter than min_steps cleared."""
    col, a, b = _column_runs(lost)
    keep = b - a >= min_steps
    mark = np.zeros((lost.shape[0] + 1, lost.shape[1]), dtype=np.int8)
    mark[a[keep], col[keep]] = 1      # runs are apart: no start is another's end
    mark[b[keep], col[keep]] = -1
    return np.cumsum(mark[:-1], axis=0, dtype=np.int32) > 0


def _sphere_geoms(model: mujoco.MjModel, tire_bodies) -> tuple[list[int], float]:
    ids, radii = [], []
    for name in tire_bodies:
        b = model.body(name).id
        # contact mode: the colliding sphere; bonded: the sphere marks the ground point
        gs = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b
              and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
              and model.geom_group[g] == 0]
        if not gs:
            raise EngineError(f"engine: tire body {name!r} carries no sphere geom")
        ids.append(gs[0])
        radii.append(float(model.geom_size[gs[0], 0]))
    if max(radii) - min(radii) > 1e-12:
        raise EngineError(f"engine: tire spheres differ in radius {radii}")
    return ids, radii[0]


def _tire_force_sensors(em) -> list[str]:
    """The contact normal force sensors of wheels 1-4 (skidder.bridge.engine: ``tire{i}_touch``)."""
    names = [f"tire{i}_touch" for i in range(1, 5)]
    missing = [n for n in names if n not in em.sensors]
    if missing:
        raise EngineError(f"engine: no tire contact force sensor {missing[0]!r}")
    return names


def _carriage_dof(model: mujoco.MjModel) -> int:
    for j in range(model.njnt):
        if (model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE and model.jnt_bodyid[j] != 0
                and "carriage" in (model.joint(j).name + model.body(model.jnt_bodyid[j]).name)):
            return int(model.jnt_dofadr[j])
    raise EngineError("engine: no carriage slide joint (a slide joint named '*carriage*')")


def initial_state(em, speed_mps: float) -> tuple[np.ndarray, np.ndarray]:
    """Full-physics initial state and the constant control of a run.

    The design pose (qpos_design, qvel_design) with the carriage moving at
    speed_mps; the control is the default one (zero). A bonded run's control is
    its ground schedule (`ground_schedule`), made per run by `simulate`.
    """
    m = em.model
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    d.qpos[:] = em.qpos_design
    qv = getattr(em, "qvel_design", None)
    if qv is not None:
        d.qvel[:] = qv
    d.qvel[_carriage_dof(m)] = speed_mps
    d.time = 0.0
    state = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    return state, d.ctrl.copy()


def _layout(m: mujoco.MjModel) -> tuple[int, int, int]:
    """Offsets of qpos and qvel inside a FULLPHYSICS state row."""
    # FULLPHYSICS = time, qpos, qvel, act, history, plugin, plastic (in that order)
    return 1, 1 + m.nq, 1 + m.nq + m.nv


def _as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """An arithmetic progression of column indices as a slice (a strided view, no gather;
    3x faster on a chunk's accelerometer columns), else the index array itself."""
    idx = np.asarray(idx, dtype=np.intp)
    if idx.size == 0:
        return idx
    step = int(idx[1] - idx[0]) if idx.size > 1 else 1
    if step > 0 and np.array_equal(idx, idx[0] + step * np.arange(idx.size)):
        return slice(int(idx[0]), int(idx[-1]) + 1, step)
    return idx


def _block(items, width: int) -> slice:
    """The sensordata columns of sensors (adr, dim) of one width, laid one after another
    (as `_add_sensors` adds them): one slice, so that a chunk's values are a view."""
    adr = [a for a, _ in items]
    if not adr or any(d != width for _, d in items) or adr != list(range(adr[0], adr[0] + width * len(adr), width)):
        raise EngineError("engine: kinematic sensors not laid out as built (skidder.bridge.engine.build)")
    return slice(adr[0], adr[0] + width * len(adr))


# ------------------------------------------------------------------ the run
class _Run:
    """Buffers and per-chunk processing of one run.

    What the run measures over its whole analysed window is accumulated chunk by chunk
    (the ride channels' Welch sums, lift-off and tensile counts, flights, peaks,
    energy); the full-rate series are kept for the record only, the first ``n_rec``
    steps. Past the record, memory does not grow with the simulated time.
    """

    def __init__(self, spec: RunSpec, duration_s: float, record_s: float | None = None):
        em = spec.engine
        self.spec, self.em, self.m = spec, em, em.model
        m = self.m
        if m.opt.integrator != mujoco.mjtIntegrator.mjINT_IMPLICITFAST:
            raise EngineError("engine: integrator must be implicitfast (docs/engine.md, 'Measured facts': 'discrete' "
                              "damps, RK4 is ~3x slower)")
        if m.nq != m.nv:
            raise EngineError("engine: the twin has hinge and slide joints only (nq == nv); "
                              f"got nq = {m.nq}, nv = {m.nv}")
        kin = getattr(em, "kinematic_sensors", None) or {}
        if "centre1" not in kin:
            raise EngineError("engine: the model has no kinematic sensors (build it with "
                              "skidder.bridge.engine.build)")
        self.dt = float(m.opt.timestep)
        self.V = float(spec.speed_mps)
        self.state0, self.ctrl = initial_state(em, self.V)
        _, self.r = _sphere_geoms(m, em.tire_bodies)
        # the sphere centre's height above the ground point it traces: r, or R where the
        # sphere sits at the wheel centre (geometric elements, EngineModel.contact_centre_m)
        self.above = float(getattr(em, "contact_centre_m", self.r))
        self.force_names = _tire_force_sensors(em)
        hf = spec.hfield
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, self.state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        mujoco.mj_forward(m, d)
        self.centre_cols = _block([kin[f"centre{i}"] for i in range(1, 5)], 3)    # (4, 3)
        c0 = d.sensordata[None, self.centre_cols].reshape(4, 3)
        wx, wy = c0[:, 0].copy(), c0[:, 1].copy()
        self._check_start(hf, wx, wy)
        x_rear0 = float(min(wx[2], wx[3]))
        self.t_start = analysis_start_s(hf, x_rear0, self.V)
        self.total_s = self.t_start + duration_s
        self.nstep = int(round(self.total_s / self.dt))
        self.n0 = int(round(self.t_start / self.dt))
        if record_s is None:
            self.n_rec = self.nstep
        else:
            if not (np.isfinite(record_s) and record_s > 0):
                raise EngineError(f"record_s: {record_s!r} must be finite and > 0 s")
            self.n_rec = min(self.nstep, int(round((self.t_start + record_s) / self.dt)))
        x_need = float(max(wx)) + self.V * self.total_s + self.r
        x_have = hf.x_end_m - (np.ceil(self.r / hf.dx_m) + 1) * hf.dx_m
        self.wrap = hf.wrap
        self.max_chunk_steps = None
        if self.wrap is not None:
            self._setup_wrap(hf, wx, float(duration_s))
        elif x_need > x_have:
            raise EngineError(
                f"terrain: too short for {duration_s:g} s analysed at {self.V:g} m/s: the front "
                f"wheels reach x = {x_need:.2f} m, the grid ends at {hf.x_end_m:.2f} m; "
                f"synthesize it with duration_s >= {duration_s + (x_need - x_have) / self.V:.1f}")
        # bonded: the ground points' schedule along the surface under each wheel point
        # (the carriage holds V exactly: no contact acts on it in this mode), made per chunk
        self.bonded = em.tires == "bonded"
        # disc tires (docs/obstacles.md): the grid carries the rolling-disc profile of
        # radius R - r, so the contact sphere (r) traces the R-disc's; the bonded ground
        # point follows that same traced profile, not the grid itself
        self.disc = hf.meta.get("disc_radius_m") is not None
        self.ymax = 0.5 * hf.dy_m - self.r      # a wheel's allowed lateral offset
        T = hf.meta["half_track_m"]
        self.track_y = np.array([-T, T, -T, T])
        self.flat_ribbons = False
        if self.bonded and not self.disc:
            lines = {y: hf.elevation_line(y) for y in dict.fromkeys(wy.tolist())}
            # the wheels on one line (front and rear of a track) interpolated together
            self.lines = [(np.array([i for i, yi in enumerate(wy.tolist()) if yi == y]), line)
                          for y, line in lines.items()]
            # the record's path, the surface under the wheel centres: where each ribbon
            # (its track +- the allowed lateral offset, _check_motion) lies between two
            # equal grid rows, the surface does not vary across y there and is the line
            # along the track (3x cheaper than the general triangle interpolation)
            z, ymax = hf.quantised(), self.ymax
            rows = [int(np.clip(np.floor((y - hf.y0_m) / hf.dy_m), 0, z.shape[0] - 2))
                    for y in self.track_y.tolist()]
            self.flat_ribbons = all(
                hf.y0_m + r * hf.dy_m <= y - ymax and y + ymax <= hf.y0_m + (r + 1) * hf.dy_m
                and np.array_equal(z[r], z[r + 1]) for r, y in zip(rows, self.track_y.tolist()))
        self.wx0, self.wy0 = wx, wy
        # energy scale for telling a blow-up from honest motion (ENERGY_LIMIT)
        p = em.params
        lin = analytic.model13(p) if em.vehicle == "13dof" else analytic.model3(p)
        self.coords = tuple(em.coords)
        self.Mq, self.Kq = np.asarray(lin.M, float), np.asarray(lin.K, float)
        # E from Cholesky factors, M = L L': qd' M qd = |qd L|^2, one square-and-sum pass
        # for both terms (1/4 less than two products and two einsums); K only positive
        # semi-definite (a free coordinate) keeps the products
        try:
            self.E_factors = (np.linalg.cholesky(self.Mq), np.linalg.cholesky(self.Kq))
        except np.linalg.LinAlgError:
            self.E_factors = None
        mass = float(np.sum(np.diag(lin.M)[[self.coords.index(c) for c in self.coords
                                            if c.startswith("z")]]))
        H = p.R + p.h1 + p.h
        span = float(np.ptp(np.asarray(hf.z_m)))
        self.E_ref = mass * (9.81 * (H + span) + 0.5 * self.V ** 2)
        self.E_peak = 0.0
        ith = self.coords.index("theta_s")
        iph = self.coords.index("phi_s")
        self.i_angle = (ith, iph)
        self.tip = {"roll": np.arctan2(p.T, H), "pitch_down": np.arctan2(p.WB1, H),
                    "pitch_up": np.arctan2(p.WB2, H)}
        self.peak = np.zeros(2)
        self.rollover = None
        self.qpos_design = np.asarray(em.qpos_design, float)
        self.qmap = np.asarray(em.qmap, float)
        self.vmap = np.asarray(em.vmap, float)
        # the sensors proper come first in sensordata, the kinematic ones after them
        self.nphys = min(adr for adr, _ in kin.values())
        if max(adr + dim for adr, dim in em.sensors.values()) > self.nphys:
            raise EngineError("engine: kinematic sensors must follow the model's own sensors")
        # accelerometers read gravity at rest, R^T up (up = -g = G e_z as built): G times
        # the world's z axis in the site's frame, the site's kin_worldz sensor
        up = -np.asarray(m.opt.gravity, float)
        if up[0] != 0.0 or up[1] != 0.0:
            raise EngineError(f"engine: gravity must point along -z as built; got "
                              f"{m.opt.gravity.tolist()} m/s^2")
        self.g_up = float(up[2])
        acc_cols, z_cols = [], []
        for i in range(m.nsensor):
            if m.sensor_type[i] == mujoco.mjtSensor.mjSENS_ACCELEROMETER:
                adr, _ = kin[f"worldz_site_{m.site(int(m.sensor_objid[i])).name}"]
                acc_cols += [int(m.sensor_adr[i]) + k for k in range(3)]
                z_cols += [adr + k for k in range(3)]
        self.g_cols = np.array(acc_cols, dtype=np.intp)
        # as built both are adjacent blocks: views, no gather (3x cheaper a chunk)
        self._g_at, self._g_from = _as_slice(self.g_cols), _as_slice(z_cols)
        # the streamed channels (STREAM_CHANNELS): seat z, theta_s'', phi_s'', seat x, y;
        # past the record only the seat's columns get gravity removed
        self.stream = None
        if all(n in em.sensors for n in ("seat_z", "seat_x", "seat_y")):
            cols = [em.sensors[n][0] for n in ("seat_z", "seat_x", "seat_y")]
            rows = [r for r, c in zip((0, 3, 4), cols) if c in acc_cols]
            src = [z_cols[acc_cols.index(c)] for c in cols if c in acc_cols]
            self.stream = {"cols": cols, "g_rows": rows, "g_src": src}
        self.names = tuple(m.body(i).name for i in range(1, m.nbody))
        # pos (3) then quat (4) of each body, body after body: one (nb, 7) block
        if any(kin[f"quat_{b}"][0] != kin[f"pos_{b}"][0] + 3 for b in self.names):
            raise EngineError("engine: kinematic sensors not laid out as built "
                              "(skidder.bridge.engine.build)")
        self.pose_cols = _block([(kin[f"pos_{b}"][0], 7) for b in self.names], 7)
        if self.bonded:
            self.defl = np.array([em.sensors[f"tire{i}_defl"][0] for i in range(1, 5)])
            self.rate = np.array([em.sensors[f"tire{i}_defl_rate"][0] for i in range(1, 5)])
        else:
            self.touch = np.array([em.sensors[nm][0] for nm in self.force_names])
        # the record: full-rate series of the first n_rec steps
        self.stride = max(1, int(round(POSE_STRIDE_S / self.dt)))
        n = self.n_rec
        nq = self.qmap.shape[0]
        self.q = np.empty((n, nq))
        self.qdot = np.empty((n, nq))
        self.qacc = np.empty((n, nq))
        self.sens = np.empty((n, self.nphys))
        self.centre = np.empty((n, 4, 3))
        self.path = np.empty((n, 4))
        self.F = np.empty((n, 4))
        self.lost = np.zeros((n, 4), dtype=bool)
        self.pose_idx = np.arange(0, n, self.stride)
        self.bpos = np.empty((self.pose_idx.size, len(self.names), 3))
        self.bquat = np.empty((self.pose_idx.size, len(self.names), 4))
        # the whole analysed window, accumulated: ride channels z, theta, phi (Welch)
        self.welch = analytic.WelchStream(1.0 / self.dt, len(STREAM_CHANNELS), where="engine rollout")
        # VDV (ISO 2631-1 §6.3.2) of z, theta, phi: weighted causally from rest at t = 0 (as
        # analytic.weight_signal on the whole record), fourth powers summed over the window
        self.vdv_sos = {w: _weighting_sos(w, 1.0 / self.dt)
                        for w in dict.fromkeys(w for _, w in analytic.RIDE_CHANNELS.values())}
        self.vdv_rows = {w: [j for j, (_, wj) in enumerate(analytic.RIDE_CHANNELS.values()) if wj == w]
                         for w in self.vdv_sos}
        self.vdv_zi = {w: np.zeros((sos.shape[0], len(self.vdv_rows[w]), 2))
                       for w, sos in self.vdv_sos.items()}
        self.vdv4 = np.zeros(len(analytic.RIDE_CHANNELS))
        self.tensile = np.zeros(4)
        self.fl = _FlightCounter(self.n0, self.n_rec)
        self.done = 0
        _, self.iq, self.iv = _layout(m)
        self.q_prev = (self.state0[1:self.iq] - self.qpos_design) @ self.qmap.T
        self.qdot_prev = self.state0[self.iq:self.iv] @ self.vmap.T
        self._last_q = None            # q of the last processed step (error messages)
        self.wall = 0.0

    def _setup_wrap(self, hf: Heightfield, wx: np.ndarray, duration_s: float) -> None:
        """A terrain that repeats one period past its grid (Heightfield.wrap): the run gets
        its own copy of the model, whose hfield geom `place_ground` moves a whole number of
        periods ahead before each chunk, so that the grid lies under the wheels; chunks
        are cut short enough to stay on it."""
        from_m, n_cells = self.wrap
        # the terrain serves the distance it was synthesised for, as a whole grid would
        have_m = float(hf.meta["speed_mps"]) * float(hf.meta["duration_s"])
        need_m = self.V * duration_s
        if need_m > have_m * (1 + 1e-9):
            raise EngineError(
                f"terrain: synthesised for {have_m:.1f} m analysed, {duration_s:g} s at "
                f"{self.V:g} m/s need {need_m:.1f} m; synthesize it with "
                f"duration_s >= {need_m / float(hf.meta['speed_mps']):.1f}")
        # a wheel that reaches past the guard would read the ramp or the grid's end where
        # the surface is periodic: the disc profile's R - r plus the sphere, or the sphere
        reach = self.r + float(hf.meta.get("disc_radius_m") or 0.0) + hf.dx_m
        if reach > WRAP_GUARD_M:
            raise EngineError(f"terrain: a wheel reaching {reach:.2f} m does not fit a repeating "
                              f"grid's {WRAP_GUARD_M:g} m guard; synthesize it with period_max_s=None")
        self.m = copy.copy(self.m)          # the caller's model is never moved
        g = [i for i in range(self.m.ngeom) if self.m.geom_type[i] == mujoco.mjtGeom.mjGEOM_HFIELD]
        if len(g) != 1 or self.m.body_bvhnum[0] > 1:
            # several world geoms share one compiled bounding-volume tree, which a moved
            # hfield would leave behind
            raise EngineError(f"engine: a repeating terrain needs the hfield as the world's one "
                              f"geom; the model has {len(g)} hfield geom(s) and "
                              f"{int(self.m.body_bvhnum[0])} world volumes")
        self.ground_geom, self.ground_x = g[0], float(self.m.geom_pos[g[0], 0])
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
        self.centre_x = np.arange(self.centre_cols.start, self.centre_cols.stop, 3)

    def place_ground(self, x: np.ndarray) -> None:
        """Before a chunk, wheels at centre x (4,): the hfield geom as many whole periods
        ahead as the rear wheel has gone past its first period (the surface under every
        wheel is unchanged: it is periodic there)."""
        k = max(int(np.floor((float(x.min()) - self.wrap_lo) / self.period_m)), 0)
        if k != self.shift:
            self.m.geom_pos[self.ground_geom, 0] = self.ground_x + k * self.period_m
            self.shift = k

    def check_window(self, x: np.ndarray, i1: int) -> None:
        """After a chunk, wheels at centre x (4,): still on the grid as placed."""
        if float(x.max()) > self.wrap_hi + self.shift * self.period_m:
            raise EngineError(f"engine: the vehicle outran its terrain's grid near t = {i1 * self.dt:.1f} s "
                              f"(front wheel at x = {float(x.max()):.2f} m, the grid placed to "
                              f"{self.wrap_hi + self.shift * self.period_m:.2f} m): its speed rose "
                              f"25 % over {self.V:g} m/s")

    def _wheel_paths(self, x: np.ndarray) -> np.ndarray:
        """The sphere-dilated profile under each wheel's sphere at centre x (n, 4), m."""
        hf = self.spec.hfield
        return hf.wheel_path(x, ("right", "left", "right", "left"), self.r)

    def _ground(self, x, y):
        """Bonded: the elevation each ground point follows (n, 4), m."""
        return self._wheel_paths(x) if self.disc else self.spec.hfield.elevation(x, y)

    def _path(self, wx: np.ndarray, wy: np.ndarray) -> np.ndarray:
        """The elevation traversed at sphere centres (wx, wy) (n, 4): bonded the surface
        under the wheel points, which the ground points follow; contact the sphere-dilated
        profile under each sphere (RolloutResult.wheel_path_m)."""
        if self.flat_ribbons:
            return self._along_lines(wx)
        return self._ground(wx, wy) if self.bonded else self._wheel_paths(wx)

    def _along_lines(self, x: np.ndarray) -> np.ndarray:
        """Bonded: the surface along each wheel point's start line at x (n, 4), m."""
        out = np.empty(x.shape)
        if self.wrap is not None:
            x = self.spec.hfield.wrap_x(x)
        for cols, (xl, zl) in self.lines:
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
        z0 = (self._ground(xk, np.broadcast_to(self.wy0, xk.shape)) if self.disc
              else self._along_lines(xk))
        u = ground_schedule(self.em, z0, self.dt)
        return u[i0 - a:]

    def _check_start(self, hf, wx, wy):
        T = hf.meta.get("half_track_m")
        flat = hf.meta.get("flat_end_m")
        if flat is None or T is None:
            raise EngineError("terrain: not a synthesised two-track heightfield (no lead-in meta)")
        if np.any(wx - self.r < hf.x0_m + hf.dx_m) or np.any(wx + self.r > flat):
            raise EngineError(f"terrain: the wheels start at x = {np.round(wx, 2).tolist()} m, "
                              f"not on the flat lead-in [{hf.x0_m:.2f}, {flat:.2f}] m "
                              "(synthesize with the vehicle's x_start_m)")
        want = np.array([-T, T, -T, T])
        if np.any(np.abs(wy - want) > 1e-6):
            raise EngineError(f"terrain: the wheels start at y = {np.round(wy, 4).tolist()} m, "
                              f"not on the tracks y = -T, +T = {-T}, {T} m")

    def _diverged(self, i0, bad, why):
        last = self._state_text(self._last_q) if self._last_q is not None else "the initial one"
        return EngineError(
            f"engine: diverged{why} near t = {(i0 + bad) * self.dt:.3f} s; last "
            f"{'finite ' if 'NaN' in why else ''}state {last} (m, rad). {self._remedy()}")

    def _remedy(self) -> str:
        """What to try after a divergence: over an obstacle with point tires, the disc first
        (a 3 cm sphere struck by a log's face diverges at any step, docs/obstacles.md)."""
        dt = f"a smaller time step (--dt-s / timestep_s {self.dt / 2:g}) or a finer terrain grid"
        if self.spec.hfield.meta.get("obstacles") and not self.disc:
            return (f"Over an obstacle, point tires meet faces taller than their sphere: try "
                    f"disc tires (--tire-shape disc, docs/obstacles.md), then {dt}")
        return f"Try {dt}"

    def chunk(self, nstep: int, state: np.ndarray, sens: np.ndarray) -> None:
        """Process the outputs of one native call (state, sens: (nstep, ...)).

        Row j of the outputs is the state after step i0 + j and the sensors at the state
        before it: sample n's state is the previous row's (the last chunk's last row for
        n = i0). Every pass here runs on every step of a run, beside MuJoCo's own work
        on the other core(s), so each one counts (benchmarks/rollout.py).
        """
        i0 = self.done
        i1 = i0 + nstep
        dt = self.dt
        iq, iv = self.iq, self.iv
        if not np.isfinite(state.sum()):     # NaN and inf propagate; sensors follow the state
            bad = int(np.argmax(~np.isfinite(state).all(axis=1)))
            raise self._diverged(i0, bad, " (NaN)")
        # MuJoCo stops (or resets) a rollout on bad accelerations: time no longer advances
        # by dt a step, so the last row's time tells; the whole column only finds where
        if abs(state[-1, 0] - i1 * dt) > 0.5 * dt:
            late = np.abs(state[:, 0] - (i0 + 1 + np.arange(nstep)) * dt) > 0.5 * dt
            raise self._diverged(i0, int(np.argmax(late)),
                                 " (MuJoCo stopped the rollout: bad accelerations)")
        # a chunk inside the record is computed into the record itself (no second copy);
        # BLAS products (one thread: simulate limits it), ~1/5 of numpy's einsum loop
        inside = i1 <= self.n_rec
        rec = slice(i0, i1)
        nq = self.qmap.shape[0]
        q = self.q[rec] if inside else np.empty((nstep, nq))
        qdot = self.qdot[rec] if inside else np.empty((nstep, nq))
        qacc = self.qacc[rec] if inside else np.empty((nstep, nq))
        q[0], qdot[0] = self.q_prev, self.qdot_prev
        np.matmul(state[:-1, 1:iq] - self.qpos_design, self.qmap.T, out=q[1:])
        np.matmul(state[:-1, iq:iv], self.vmap.T, out=qdot[1:])
        self.q_prev = (state[-1, 1:iq] - self.qpos_design) @ self.qmap.T
        self.qdot_prev = state[-1, iq:iv] @ self.vmap.T
        # qacc_n = (qvel_{n+1} - qvel_n) / dt, mapped: the difference of the mapped rates
        np.subtract(qdot[1:], qdot[:-1], out=qacc[:-1])
        np.subtract(self.qdot_prev, qdot[-1], out=qacc[-1])
        qacc /= dt
        # the accelerometers with gravity, R^T (-g), removed, from each site's exact frame:
        # the record keeps all of them; past it, only the streamed seat columns are made
        r = min(i1, self.n_rec) - i0                 # steps of this chunk in the record
        if r > 0:
            phys = self.sens[i0:i0 + r]
            phys[...] = sens[:r, :self.nphys]
            self._remove_gravity(phys, sens[:r])
        centre = sens[:, self.centre_cols].reshape(nstep, 4, 3)
        if self.bonded:
            # the tire spring on its ground point, compression positive: static minus the
            # dynamic force (tension positive, docs/engine.md 'Sensors')
            p = self.em.params
            F = self.em.tire_static_n - (p.KT * (sens[:, self.defl] - self.em.tire_defl_design)
                                         + p.CT * sens[:, self.rate])
        else:
            F = sens[:, self.touch]
        self._check_motion(i0, q, qdot, centre)
        # the analysed window, accumulated
        a = min(max(self.n0 - i0, 0), nstep)
        if self.stream is not None:
            # channel-major (STREAM_CHANNELS): filters and FFTs run along contiguous rows
            ride = np.empty((len(STREAM_CHANNELS), nstep))
            ride[1] = qacc[:, self.i_angle[0]]
            ride[2] = qacc[:, self.i_angle[1]]
            seat = self.stream
            if r == nstep:
                ride[[0, 3, 4]] = phys[:, seat["cols"]].T
            else:
                ride[[0, 3, 4]] = sens[:, seat["cols"]].T
                if seat["g_rows"]:
                    ride[seat["g_rows"]] -= self.g_up * sens[:, seat["g_src"]].T
            for w, sos in self.vdv_sos.items():
                rows = self.vdv_rows[w]
                y, self.vdv_zi[w] = signal.sosfilt(sos, ride[rows], axis=-1, zi=self.vdv_zi[w])
                y2 = np.square(y[:, a:])
                self.vdv4[rows] += np.sum(y2 * y2, axis=1)
            if a < nstep:
                self.welch.push(ride[:, a:].T)
        if a < nstep:
            self.tensile += np.count_nonzero(F[a:] < 0.0, axis=0)
        if not self.bonded:            # a bonded ground point cannot be left: no flights
            self.fl.push(i0, F <= 0.0, self.lost)
        # the record
        if r > 0:
            if not inside:
                self.q[i0:i0 + r] = q[:r]
                self.qdot[i0:i0 + r] = qdot[:r]
                self.qacc[i0:i0 + r] = qacc[:r]
            self.centre[i0:i0 + r] = centre[:r]
            # the traversed path, chunk by chunk: beside the native call, not after the run
            self.path[i0:i0 + r] = self._path(centre[:r, :, 0], centre[:r, :, 1])
            self.F[i0:i0 + r] = F[:r]
            j0, j1 = np.searchsorted(self.pose_idx, [i0, i0 + r])
            pose = sens[self.pose_idx[j0:j1] - i0, self.pose_cols].reshape(j1 - j0, -1, 7)
            self.bpos[j0:j1] = pose[..., :3]
            self.bquat[j0:j1] = pose[..., 3:]
        self._last_q = q[-1].copy()
        self.done = i1

    def _remove_gravity(self, phys: np.ndarray, sens: np.ndarray) -> None:
        """The accelerometers' columns of phys less what each reads at rest, in place."""
        if self.g_cols.size:
            phys[:, self._g_at] -= self.g_up * sens[:, self._g_from]

    def _state_text(self, q) -> str:
        top = np.argsort(-np.abs(q))[:4]
        return ", ".join(f"{self.coords[j]} = {q[j]:.3g}" for j in top)

    def _check_motion(self, i0, q, qd, centre):
        # cheap reductions on every step; the step itself is looked for only past a limit
        if self.E_factors is not None:
            nq = q.shape[1]
            y = np.empty((q.shape[0], 2 * nq))
            np.matmul(qd, self.E_factors[0], out=y[:, :nq])
            np.matmul(q, self.E_factors[1], out=y[:, nq:])
            E = 0.5 * np.einsum("ij,ij->i", y, y)
        else:    # row sums by einsum: numpy's sum along a 13-wide axis costs twice as much
            E = 0.5 * (np.einsum("ij,ij->i", qd @ self.Mq, qd) + np.einsum("ij,ij->i", q @ self.Kq, q))
        self.E_peak = max(self.E_peak, float(E.max()) / self.E_ref)
        if self.E_peak > ENERGY_LIMIT:
            ratio = E / self.E_ref
            j = int(np.argmax(ratio > ENERGY_LIMIT))
            t = (i0 + j) * self.dt
            raise EngineError(
                f"engine: diverged near t = {t:.3f} s: the vehicle's energy {E[j]:.3g} J is "
                f"{ratio[j]:.3g} x what gravity and the ground can supply ({self.E_ref:.3g} J; "
                f"limit {ENERGY_LIMIT:g} x): numerical, not physical; state {self._state_text(q[j])}"
                f" (m, rad). {self._remedy()}")
        th, ph = q[:, self.i_angle[0]], q[:, self.i_angle[1]]
        th_hi, th_lo, ph_hi, ph_lo = th.max(), th.min(), ph.max(), ph.min()
        self.peak = np.maximum(self.peak, [max(th_hi, -th_lo), max(ph_hi, -ph_lo)])
        if self.rollover is None:
            for axis, x, top, lim in (("roll", ph, max(ph_hi, -ph_lo), self.tip["roll"]),
                                      ("pitch_down", th, th_hi, self.tip["pitch_down"]),
                                      ("pitch_up", th, -th_lo, self.tip["pitch_up"])):
                if top <= lim:
                    continue
                x = np.abs(x) if axis == "roll" else (-x if axis == "pitch_up" else x)
                j = int(np.argmax(x > lim))
                if self.rollover is None or i0 + j < self.rollover["step"]:
                    self.rollover = {"axis": axis, "step": int(i0 + j),
                                     "time_s": float((i0 + j) * self.dt),
                                     "angle_rad": float(x[j]), "limit_rad": float(lim)}
        dev = centre[:, :, 1] - self.track_y
        if dev.max() > self.ymax or dev.min() < -self.ymax:
            off = np.abs(dev).max(axis=1)
            j = int(np.argmax(off > self.ymax))
            raise EngineError(f"engine: a wheel left its track ribbon near t = "
                              f"{(i0 + j) * self.dt:.1f} s (lateral offset {off[j]:.3f} m, "
                              f"ribbon half-width {self.ymax:.3f} m): the vehicle left the terrain")

    def result(self) -> RolloutResult:
        em, hf = self.em, self.spec.hfield
        self.fl.finish(self.lost)
        n = self.n_rec
        t = np.arange(n) * self.dt
        wx, wy = self.centre[..., 0], self.centre[..., 1]
        tz = self.centre[..., 2] - self.above
        path = self.path
        sensors = {name: (self.sens[:, adr] if dim == 1 else self.sens[:, adr:adr + dim])
                   for name, (adr, dim) in em.sensors.items()}
        n_win = self.nstep - self.n0
        fl = self.fl
        roll = None if self.rollover is None else {k: v for k, v in self.rollover.items()
                                                   if k != "step"}
        findings = {"peak_pitch_rad": float(self.peak[0]), "peak_roll_rad": float(self.peak[1]),
                    "airborne_s": fl.airborne * self.dt, "all_airborne_s": float(fl.all_airborne * self.dt),
                    "longest_flight_s": fl.longest * self.dt, "rollover": roll,
                    "contact_chatter_fraction": fl.chatter / n_win,
                    "peak_energy_ratio": self.E_peak}
        welch = self.welch.result() if self.welch.n_segments else None
        vdv = (dict(zip(analytic.RIDE_CHANNELS, (self.vdv4 * self.dt) ** 0.25))
               if self.stream is not None and self.welch.n_samples else None)
        return RolloutResult(
            time_s=t, dt_s=self.dt, analysis_start_s=self.t_start, q=self.q, qdot=self.qdot,
            qacc=self.qacc, sensors=sensors, tire_force_n=self.F, contact_lost=self.lost,
            wheel_x_m=wx, wheel_y_m=wy, wheel_path_m=path, tire_z_m=tz,
            pose_time_s=self.pose_idx * self.dt, body_names=self.names, body_pos=self.bpos,
            body_quat=self.bquat, vehicle=em.vehicle, tires=em.tires, speed_mps=self.V,
            sphere_radius_m=self.r,
            steps_per_s=self.nstep / self.wall if self.wall > 0 else float("nan"),
            label=self.spec.label, total_steps=self.nstep, ride_welch=welch, ride_vdv=vdv,
            loss_fraction=fl.lost_window / n_win, tensile_fraction_window=self.tensile / n_win,
            meta={"nstep": self.nstep, "record_steps": n, "wall_s": self.wall,
                  "tire_force_sensors": self.force_names,
                  "hfield": dict(hf.meta), "findings": findings})


class _FlightCounter:
    """Flights (contact lost for >= FLIGHT_MIN_STEPS steps) counted chunk by chunk.

    Whether step s is in a flight is decided by the steps s - M + 1 .. s + M - 1
    (M = FLIGHT_MIN_STEPS): a run of M or more that contains s has M of its steps
    there, a shorter run has fewer. So a step is decided once M - 1 steps after it
    are known, with the M - 1 decided before it kept: exactly what `_flights` gives
    on the whole series, in memory of one chunk.
    """

    def __init__(self, n0: int, n_rec: int):
        self.n0, self.n_rec = n0, n_rec
        self.tail = np.zeros((0, 4), dtype=bool)    # the last M - 1 decided steps
        self.buf = np.zeros((0, 4), dtype=bool)     # steps not yet decided, from self.i0
        self.i0 = 0
        self.airborne = np.zeros(4, dtype=np.int64)
        self.all_airborne = 0
        self.longest = np.zeros(4, dtype=np.int64)
        self.run = np.zeros(4, dtype=np.int64)       # flight steps running at the decided end
        self.lost_window = np.zeros(4)
        self.chatter = np.zeros(4)

    def push(self, i0: int, raw: np.ndarray, record: np.ndarray) -> None:
        """raw (k, 4): tire force <= 0 at steps i0 .. i0 + k - 1 (contiguous pushes)."""
        if i0 != self.i0 + len(self.buf):
            raise EngineError(f"internal: flight steps pushed from {i0}, expected {self.i0 + len(self.buf)}")
        self.buf = np.concatenate([self.buf, raw])
        self._decide(len(self.buf) - (FLIGHT_MIN_STEPS - 1), record)

    def finish(self, record: np.ndarray) -> None:
        self._decide(len(self.buf), record)

    def _decide(self, k: int, record: np.ndarray) -> None:
        """Decide the first k buffered steps."""
        if k <= 0:
            return
        buf, i0, nt = self.buf, self.i0, len(self.tail)
        if buf.any() or self.tail.any():
            fl = _flights(np.concatenate([self.tail, buf]), FLIGHT_MIN_STEPS)[nt:nt + k]
        else:                                        # nothing lost (bonded, smooth ground)
            fl = np.zeros((k, 4), dtype=bool)
        pend = buf[:k]
        a = min(max(self.n0 - i0, 0), k)
        self.lost_window += fl[a:].sum(axis=0)
        self.chatter += (pend & ~fl)[a:].sum(axis=0)
        self.airborne += fl.sum(axis=0)
        self.all_airborne += int(fl.all(axis=1).sum())
        col, a_all, b_all = _column_runs(fl) if fl.any() else (np.zeros(0, dtype=np.intp),) * 3
        for i in range(4):
            starts, ends = a_all[col == i], b_all[col == i]
            if not starts.size:
                self.run[i] = 0
                continue
            lengths = ends - starts
            if starts[0] == 0:
                lengths[0] += self.run[i]
            self.longest[i] = max(self.longest[i], int(lengths.max()))
            self.run[i] = lengths[-1] if ends[-1] == k else 0
        r = min(i0 + k, self.n_rec) - i0
        if r > 0:
            record[i0:i0 + r] = fl[:r]
        self.tail = np.concatenate([self.tail, pend])[-(FLIGHT_MIN_STEPS - 1):]
        self.buf = buf[k:]
        self.i0 = i0 + k


class _Stream:
    """One run's chunks on their way through the native threads (`_advance`)."""

    def __init__(self, run: _Run, chunk_s: float):
        self.run = run
        m = run.m
        k = max(1, int(round(chunk_s / run.dt)))             # steps a chunk
        if run.max_chunk_steps is not None:                  # a wrapped terrain's room
            k = min(k, run.max_chunk_steps)
        n = run.nstep
        self.chunks = [(i0, min(k, n - i0)) for i0 in range(0, n, k)]
        # the last chunk's processing is the one nothing runs beside: a short one
        i0, k_last = self.chunks[-1]
        tail = min(TAIL_STEPS, k_last // 2)
        if tail:
            self.chunks[-1:] = [(i0, k_last - tail), (i0 + k_last - tail, tail)]
        self.n = len(self.chunks)
        # its own MjData, and the contact solver's warm start handed from each chunk to
        # the next (the rollout starts a call cold otherwise): a run is one continuous
        # integration, bit for bit, whatever the chunks and the threads
        self.data = mujoco.MjData(m)
        self.warm = None
        self.start = run.state0[None].copy()    # the state the next chunk starts from
        self.x_now = run.wx0                    # the wheels' centre x there
        shape = (1, k, run.state0.size), (1, k, m.nsensordata)
        self.bufs = [tuple(np.empty(sh) for sh in shape) for _ in range(2)]
        self.ctrl: dict[int, np.ndarray | None] = {}
        self.launched = self.finished = self.processed = 0
        self.lock = threading.Lock()

    def make_controls(self, c: int) -> None:
        """Chunk c's controls (1, k, nu), ahead, in the main thread (it is Python work):
        the bonded ground schedule, or the constant control."""
        if c >= self.n or c in self.ctrl:
            return
        r = self.run
        if r.bonded:
            self.ctrl[c] = np.ascontiguousarray(r.ctrl_chunk(*self.chunks[c])[None])
        else:
            self.ctrl[c] = r.ctrl[None, None] if r.m.nu else None

    def buffers(self, c: int) -> tuple[np.ndarray, np.ndarray]:
        k = self.chunks[c][1]
        out = tuple(b[:, :k] for b in self.bufs[c % 2])
        # the rollout fills its outputs in place only when they are C-contiguous float64
        # (a prefix of one run's rows is); anything else it silently copies, and the run
        # would read stale data (issue: "diverged near t = 55 s")
        if not all(a.flags.c_contiguous and a.dtype == np.float64 for a in out):
            raise EngineError("internal: rollout output buffer is not C-contiguous float64")
        return out


def _advance(streams: list[_Stream], nthread: int, bar, poll_s: float = 0.1) -> None:
    """Run every stream's chunks, in order within each run, on nthread native threads.

    A run's next chunk is queued as soon as the engine has finished its previous one, the
    main thread has processed the one before that (whose buffer it takes: two a run) and
    its controls are made. The pool takes chunks first in, first out, so the runs advance
    together and the threads stay busy to the end: fixed lanes of runs, one a thread,
    ended up to 0.2 s apart in 1.2 s with one core idle meanwhile. The main thread maps
    and checks the chunks as they come while the engine runs the next ones (the native
    call releases the GIL; the GIL serialises the Python work of all runs anyway). It
    waits in poll_s steps, so a Ctrl-C is acted on at once.
    """
    done: queue.SimpleQueue = queue.SimpleQueue()
    stop = threading.Event()
    local = threading.local()
    engines: list = []
    pool = ThreadPoolExecutor(max_workers=max(1, nthread))

    def engine():
        ro = getattr(local, "ro", None)
        if ro is None:         # one per native thread: a Rollout is not shared between threads
            ro = local.ro = mujoco.rollout.Rollout(nthread=0)
            engines.append(ro)
        return ro

    def launch(s: _Stream) -> None:
        with s.lock:
            c = s.launched
            if (stop.is_set() or c >= s.n or s.finished < c or s.processed < c - 1
                    or c not in s.ctrl):
                return
            s.launched += 1
            ctrl = s.ctrl.pop(c)
        try:
            pool.submit(call, s, c, ctrl, s.buffers(c))
        except RuntimeError:   # the pool is shutting down: a chunk failed or Ctrl-C
            if not stop.is_set():
                raise

    def call(s: _Stream, c: int, ctrl, buf) -> None:
        try:
            run = s.run
            if run.wrap is not None:
                run.place_ground(s.x_now)
            t0 = time.perf_counter()
            st, sd = engine().rollout(run.m, s.data, s.start, ctrl, nstep=buf[0].shape[1],
                                      initial_warmstart=s.warm, state=buf[0], sensordata=buf[1])
            wall = time.perf_counter() - t0
            if run.wrap is not None:
                s.x_now = sd[0, -1, run.centre_x].copy()
                run.check_window(s.x_now, s.chunks[c][0] + buf[0].shape[1])
            s.start = np.ascontiguousarray(st[:, -1])
            s.warm = s.data.qacc_warmstart[None].copy()
            with s.lock:
                s.finished += 1
            done.put((s, c, wall, st[0], sd[0], None))
        except BaseException as exc:      # handed to the main thread, which raises it
            done.put((s, c, 0.0, None, None, exc))
            return
        launch(s)

    try:
        for s in streams:          # every run's first chunk under way, then the rest
            s.make_controls(0)
            launch(s)
        for s in streams:
            s.make_controls(1)
            launch(s)          # in case the first chunk ended before its successor's controls
        for _ in range(sum(s.n for s in streams)):
            while True:
                try:
                    s, c, wall, st, sd, exc = done.get(timeout=poll_s)
                    break
                except queue.Empty:
                    continue
            if exc is not None:
                raise exc
            s.run.wall += wall
            s.run.chunk(st.shape[0], st, sd)
            s.make_controls(c + 2)
            with s.lock:
                s.processed += 1
            launch(s)
            if bar is not None:
                bar.update(st.shape[0])
    finally:
        stop.set()
        # queued chunks are dropped; the running ones (one a thread) end first
        pool.shutdown(wait=True, cancel_futures=True)
        for ro in engines:
            ro.close()


@functools.lru_cache(maxsize=16)
def _weighting_sos(name: str, fs_hz: float) -> np.ndarray:
    """analytic.weighting_sos, designed once per process (~8 ms each; a campaign worker
    starts hundreds of runs at one rate). Shared: not to be written to (scipy's sosfilt
    takes no read-only array)."""
    return analytic.weighting_sos(name, fs_hz)


@functools.cache
def _blas() -> ThreadpoolController:
    """The process's thread pools, found once (~10 ms; a limit through it then costs µs)."""
    return ThreadpoolController()


def simulate(runs: RunSpec | Sequence[RunSpec], *, duration_s: float = DEFAULT_DURATION_S,
             nthread: int | None = None, chunk_s: float = CHUNK_S,
             progress: bool | None = None,
             record_s: float | None = None) -> RolloutResult | list[RolloutResult]:
    """Roll out one or several runs natively, in parallel threads.

    Parameters
    ----------
    runs : RunSpec or sequence of them (e.g. several seeds, or bonded and contact)
    duration_s : analysed duration after the lead-in, s (the run is longer by the
        lead-in, `RolloutResult.analysis_start_s`)
    nthread : native threads (default: one per run, at most os.cpu_count()); the runs'
        chunks share them first come, first served, so the runs advance together; 1 runs
        the engine on one core beside the Python work (a campaign worker)
    chunk_s : simulated seconds per native call
    progress : tqdm bar on stderr; default when the runs total > PROGRESS_MIN_STEPS steps
    record_s : analysed seconds whose full-rate series the results keep (after the
        lead-in; default all). The Welch PSDs of the ride channels, the lift-off and
        tensile fractions and the findings cover the whole window regardless; the
        memory past the record does not grow with duration_s.

    Returns
    -------
    RolloutResult (one run) or a list of them, in the order given.

    Raises
    ------
    EngineError
        NaN or divergence, a wheel leaving its track, a terrain too short for the
        duration, wheels not starting on the flat lead-in.
    """
    import os

    single = isinstance(runs, RunSpec)
    specs = [runs] if single else list(runs)
    if not specs:
        raise EngineError("runs: empty; give at least one RunSpec")
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise EngineError(f"duration_s: {duration_s!r} must be finite and > 0 s")
    objs = [_Run(s, duration_s, record_s) for s in specs]
    cpu = os.cpu_count() or 1
    nthr = min(cpu, len(objs)) if nthread is None else int(nthread)
    if nthr < 1:
        raise EngineError(f"nthread: {nthread!r} must be >= 1")
    if not (np.isfinite(chunk_s) and chunk_s > 0):
        raise EngineError(f"chunk_s: {chunk_s!r} must be finite and > 0 s")
    total = sum(r.nstep for r in objs)
    show = total > PROGRESS_MIN_STEPS if progress is None else progress
    bar = blas = None
    # the bar and the BLAS limit are made inside the try: a Ctrl-C while threadpoolctl
    # scans the loaded libraries left the bar open, and the CLI's "interrupted" line was
    # printed onto it
    try:
        if show:
            from tqdm import tqdm
            bar = tqdm(total=total, unit="step", unit_scale=True, file=sys.stderr,
                       desc=f"rollout x{len(objs)}", leave=False)
        # numpy's BLAS on one thread: a chunk's small products gain nothing from a second,
        # whose spinning worker took a core from MuJoCo (4 runs on 2 threads: 1.3x -> 1.6x)
        blas = _blas().limit(limits=1, user_api="blas")
        _advance([_Stream(r, chunk_s) for r in objs], nthr, bar)
    finally:
        if blas is not None:
            blas.restore_original_limits()
        if bar is not None:
            bar.close()
    out = [r.result() for r in objs]
    return out[0] if single else out
