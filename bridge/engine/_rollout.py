"""Native MuJoCo rollouts of the engine twin over a heightfield (docs/twin.md, 'Rollouts').

One run = one `EngineModel` (skidder.bridge.engine.build) driven from its design pose at
constant speed for the lead-in plus the analysed duration. The time loop is
MuJoCo's own (``mujoco.rollout.Rollout``, implicitfast), in chunks so that a
progress bar can move and a divergence stops the run early (`_scheduler`). `_Run`
puts together what one run needs, each part built once a run: the columns it reads
(`_layout`), the ground under its wheels (`_ground`), its checks and peaks
(`_monitor`), the window's statistics (`_window`) and flights (`_flights`); it keeps
the record, the full-rate series of its first part.

Time alignment: the sample n of every output belongs to the state before step n
(t_n = n dt): MuJoCo evaluates the sensors at that state and the step's
acceleration is qacc_n = (qvel_{n+1} - qvel_n) / dt exactly (implicitfast updates
the velocity by dt qacc).
"""

from __future__ import annotations

import functools
import sys
import threading
from collections.abc import Sequence

import mujoco
import numpy as np
from threadpoolctl import ThreadpoolController

from skidder.bridge.scenario import DEFAULT_DURATION_S
from skidder.bridge.terrain import analysis_start_s

from ._flights import _FlightCounter
from ._ground import _Ground, _Slide, _Wrap, check_length, check_start
from ._kept import _KeptWindows
from ._layout import _carriage_dof, _Columns, _sphere_geoms, _tire_force_sensors
from ._model import EngineError
from ._monitor import _Monitor
from ._result import Findings, RolloutResult, Rollover, RunRecord, RunSpec, WindowStats
from ._scheduler import CHUNK_S, _advance, _Stream
from ._seatseries import _SeatSeries
from ._window import _Window, start_loading

__all__ = ["simulate", "initial_state", "POSE_STRIDE_S"]

POSE_STRIDE_S = 0.01        # kinematics (poses, site frames, wheel x) every 10 ms
PROGRESS_MIN_STEPS = 50_000  # no bar for runs shorter than ~1 s of wall time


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


class _Run:
    """Buffers and per-chunk processing of one run.

    What the run measures over its whole analysed window is accumulated chunk by chunk
    (the ride channels' Welch sums, lift-off and tensile counts, flights, peaks,
    energy); the full-rate series are kept for the record only, the first ``n_rec``
    steps. Past the record, memory does not grow with the simulated time.
    """

    def __init__(self, spec: RunSpec, duration_s: float, record_s: float | None = None,
                 windows_x_m=()):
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
        self.cols = cols = _Columns(m, em, kin, self.force_names)
        hf = spec.hfield
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, self.state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        mujoco.mj_forward(m, d)
        c0 = d.sensordata[None, cols.centre_cols].reshape(4, 3)
        wx, wy = c0[:, 0].copy(), c0[:, 1].copy()
        check_start(hf, wx, wy, self.r)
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
        self.wrap = None
        self.max_chunk_steps = None
        if hf.wrap is not None:
            self._setup_wrap(hf, wx, float(duration_s))
        else:
            check_length(hf, wx, self.r, self.V, self.total_s, duration_s)
            if hf.source is not None:    # a windowed terrain: its hfield moves with the vehicle
                self.wrap = _Slide(hf, self.m, self.V, self.r, self.dt, wx, cols.centre_cols)
                self.m = self.wrap.model
                self.max_chunk_steps = self.wrap.max_chunk_steps
        self.bonded = em.tires == "bonded"
        self.ground = _Ground(hf, em, self.r, wx, wy, self.V, self.dt)
        self.monitor = _Monitor(em, hf, self.V, self.dt, self.ground.ymax, self.ground.track_y,
                                self.ground.disc, linear=spec.linear)
        self.qpos_design = np.asarray(em.qpos_design, float)
        self.qmap = np.asarray(em.qmap, float)
        self.vmap = np.asarray(em.vmap, float)
        self.names = cols.names
        # the record: full-rate series of the first n_rec steps
        self.stride = max(1, int(round(POSE_STRIDE_S / self.dt)))
        n = self.n_rec
        nq = self.qmap.shape[0]
        self.q = np.empty((n, nq))
        self.qdot = np.empty((n, nq))
        self.qacc = np.empty((n, nq))
        self.sens = np.empty((n, cols.nphys))
        self.centre = np.empty((n, 4, 3))
        self.path = np.empty((n, 4))
        self.F = np.empty((n, 4))
        self.lost = np.zeros((n, 4), dtype=bool)
        self.pose_idx = np.arange(0, n, self.stride)
        self.bpos = np.empty((self.pose_idx.size, len(self.names), 3))
        self.bquat = np.empty((self.pose_idx.size, len(self.names), 4))
        self.window = _Window(self.dt, cols.stream, cols.g_up, self.monitor.i_angle)
        self.kept = _KeptWindows(windows_x_m, em.sensors, cols, self.monitor.i_angle,
                                 self.ground.path, self.V, self.dt, em.tires == "bonded")
        self.fl = _FlightCounter(self.n0, self.n_rec)
        self.seat = _SeatSeries(em, kin, cols.g_up, self.nstep)     # inactive without a seat
        self.done = 0
        self.iq, self.iv = cols.iq, cols.iv
        self.q_prev = (self.state0[1:self.iq] - self.qpos_design) @ self.qmap.T
        self.qdot_prev = self.state0[self.iq:self.iv] @ self.vmap.T
        self.wall = 0.0

    def _setup_wrap(self, hf, wx: np.ndarray, duration_s: float) -> None:
        """A repeating terrain: the run's own model copy, its hfield moved between chunks (`_Wrap`)."""
        self.wrap = _Wrap(hf, self.m, self.V, self.r, self.dt, wx, duration_s, self.cols.centre_cols)
        self.m = self.wrap.model
        self.max_chunk_steps = self.wrap.max_chunk_steps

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
        cols, mon = self.cols, self.monitor
        mon.check_state(i0, nstep, state)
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
            phys[...] = sens[:r, :cols.nphys]
            cols.remove_gravity(phys, sens[:r])
        centre = sens[:, cols.centre_cols].reshape(nstep, 4, 3)
        if self.bonded:
            # the tire spring on its ground point, compression positive: static minus the
            # dynamic force (tension positive, docs/engine.md 'Sensors')
            p = self.em.params
            F = self.em.tire_static_n - (p.KT * (sens[:, cols.defl] - self.em.tire_defl_design)
                                         + p.CT * sens[:, cols.rate])
        else:
            F = sens[:, cols.touch]
        mon.check_motion(i0, q, qdot, centre)
        # the analysed window, accumulated
        a = min(max(self.n0 - i0, 0), nstep)
        self.window.push(a, qacc, phys if r == nstep else None, sens, F)
        if not self.bonded:            # a bonded ground point cannot be left: no flights
            self.fl.push(i0, F <= 0.0, self.lost)
        self.seat.push(i0, sens)
        if self.kept:
            self.kept.push(i0, qacc, sens, centre, F)
        # the record
        if r > 0:
            if not inside:
                self.q[i0:i0 + r] = q[:r]
                self.qdot[i0:i0 + r] = qdot[:r]
                self.qacc[i0:i0 + r] = qacc[:r]
            self.centre[i0:i0 + r] = centre[:r]
            # the traversed path, chunk by chunk: beside the native call, not after the run
            self.path[i0:i0 + r] = self.ground.path(centre[:r, :, 0], centre[:r, :, 1])
            self.F[i0:i0 + r] = F[:r]
            j0, j1 = np.searchsorted(self.pose_idx, [i0, i0 + r])
            pose = sens[self.pose_idx[j0:j1] - i0, cols.pose_cols].reshape(j1 - j0, -1, 7)
            self.bpos[j0:j1] = pose[..., :3]
            self.bquat[j0:j1] = pose[..., 3:]
        mon.last_q = q[-1].copy()
        self.done = i1

    def record_complete(self) -> bool:
        """Whether every step of the record has been processed."""
        return self.done >= self.n_rec

    def record(self) -> RunRecord:
        """The record once complete (`RunRecord`: the result's own arrays)."""
        n = self.n_rec
        return RunRecord(time_s=np.arange(n) * self.dt, dt_s=self.dt, analysis_start_s=self.t_start,
                         pose_time_s=self.pose_idx * self.dt, body_names=self.names,
                         body_pos=self.bpos, body_quat=self.bquat, vehicle=self.em.vehicle,
                         tires=self.em.tires, speed_mps=self.V, label=self.spec.label,
                         meta={"hfield": dict(self.spec.hfield.meta)})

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
        fl, mon = self.fl, self.monitor
        roll = None if mon.rollover is None else Rollover(
            **{k: v for k, v in mon.rollover.items() if k != "step"})
        findings = Findings(peak_pitch_rad=float(mon.peak[0]), peak_roll_rad=float(mon.peak[1]),
                            airborne_s=fl.airborne * self.dt,
                            all_airborne_s=float(fl.all_airborne * self.dt),
                            longest_flight_s=fl.longest * self.dt, rollover=roll,
                            contact_chatter_fraction=fl.chatter / n_win,
                            peak_energy_ratio=mon.E_peak)
        welch, vdv = self.window.result()
        return RolloutResult(
            time_s=t, dt_s=self.dt, analysis_start_s=self.t_start, q=self.q, qdot=self.qdot,
            qacc=self.qacc, sensors=sensors, tire_force_n=self.F, contact_lost=self.lost,
            wheel_x_m=wx, wheel_y_m=wy, wheel_path_m=path, tire_z_m=tz,
            pose_time_s=self.pose_idx * self.dt, body_names=self.names, body_pos=self.bpos,
            body_quat=self.bquat, vehicle=em.vehicle, tires=em.tires, speed_mps=self.V,
            sphere_radius_m=self.r,
            steps_per_s=self.nstep / self.wall if self.wall > 0 else float("nan"),
            label=self.spec.label, total_steps=self.nstep, wall_s=self.wall,
            window_stats=WindowStats(contact_loss_fraction=fl.lost_window / n_win,
                                     tensile_fraction=self.window.tensile / n_win,
                                     ride_welch=welch, ride_vdv=vdv),
            findings=findings, seat_stats=self.seat.stats(self.n0, 1.0 / self.dt),
            windows=self.kept.results(),
            meta={"nstep": self.nstep, "record_steps": n,
                  "tire_force_sensors": self.force_names, "hfield": dict(hf.meta)})


class _Finisher(threading.Thread):
    """fn(i) on a thread of its own; `join` raises what it raised."""

    def __init__(self, fn, i: int):
        super().__init__(name=f"skidder-finish-run-{i}", daemon=True)
        self.fn, self.i, self.exc = fn, i, None
        self.start()

    def run(self) -> None:
        try:
            self.fn(self.i)
        except BaseException as exc:       # raised in the calling thread by join
            self.exc = exc

    def join(self, timeout=None) -> None:
        super().join(timeout)
        if self.exc is not None:
            raise self.exc


@functools.cache
def _blas() -> ThreadpoolController:
    """The process's thread pools, found once (~10 ms; a limit through it then costs µs)."""
    return ThreadpoolController()


class _Callback:
    """In place of the tqdm bar: calls progress(done_steps, total_steps) as chunks finish."""

    def __init__(self, fn, total: int):
        self.fn, self.total, self.n = fn, total, 0

    def update(self, steps: int) -> None:
        self.n += steps
        self.fn(self.n, self.total)

    def close(self) -> None:
        pass


def simulate(runs: RunSpec | Sequence[RunSpec], *, duration_s: float = DEFAULT_DURATION_S,
             nthread: int | None = None, chunk_s: float = CHUNK_S,
             progress=None, record_s: float | None = None,
             on_result=None, on_record=None,
             windows_x_m=()) -> RolloutResult | list[RolloutResult]:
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
    progress : True/False: a tqdm bar on stderr (default: when the runs total >
        PROGRESS_MIN_STEPS steps); a callable: called as progress(done_steps, total_steps),
        all runs together, from the calling thread as each chunk is processed
    record_s : analysed seconds whose full-rate series the results keep (after the
        lead-in; default all). The Welch PSDs of the ride channels, the lift-off and
        tensile fractions and the findings cover the whole window regardless; the
        memory past the record does not grow with duration_s.
    on_result : callable, optional
        on_result(i, result): called as soon as run i (its index in ``runs``) has
        finished, while the others may still be stepping (from the calling thread; from
        a thread of simulate's own when the run's window still waits for scipy.signal,
        which then loads on the core the run has freed), so that its
        analysis can overlap theirs (`studies.run_twin` compares a finished tire mode on a
        core the engine no longer needs); the same RolloutResult is returned at the end.
    on_record : callable, optional
        on_record(i, record): called from the calling thread as soon as run i's record
        (the first record_s, `RunRecord`) is complete, before its on_result, while it
        may still be stepping: what depends on the record alone (the playback) can be
        made meanwhile.
    windows_x_m : sequence of (x_lo, x_hi), m: stretches of the way whose passage columns
        each result also keeps at full rate (`RecordWindow`, ``RolloutResult.windows``),
        inside or past the record: from the step the front sphere centre reaches x_lo to
        the last before the rear one passes x_hi (an obstacle run past its record:
        `studies.passage_windows_x`)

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
    objs = [_Run(s, duration_s, record_s, windows_x_m) for s in specs]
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
        if callable(progress):
            bar = _Callback(progress, total)
        elif show:
            from tqdm import tqdm
            # drawn on a terminal only: in a log, each redraw would be a line of its own
            bar = tqdm(total=total, unit="step", unit_scale=True, file=sys.stderr,
                       desc=f"rollout x{len(objs)}", leave=False, disable=None)
        # numpy's BLAS on one thread: a chunk's small products gain nothing from a second,
        # whose spinning worker took a core from MuJoCo (4 runs on 2 threads: 1.3x -> 1.6x)
        blas = _blas().limit(limits=1, user_api="blas")
        streams = [_Stream(r, chunk_s) for r in objs]
        finished: dict[int, RolloutResult] = {}
        recorded: set[int] = set()
        finishers: list = []
        if min(nthr, len(objs)) < cpu:     # a core the native threads leave free from the start
            start_loading()

        def chunk(stream) -> None:
            i = streams.index(stream)
            if on_record is not None and i not in recorded and objs[i].record_complete():
                recorded.add(i)
                on_record(i, objs[i].record())

        def finish(i: int) -> None:
            finished[i] = objs[i].result()
            if on_result is not None:
                on_result(i, finished[i])

        def done(stream) -> None:
            i = streams.index(stream)
            start_loading()        # this run's core is free: the window's library loads on it
            if objs[i].window.ready:
                finish(i)
            else:
                # its window waits for that import: finished on a thread of its own, so that
                # the main thread keeps feeding the runs still stepping
                finishers.append(_Finisher(finish, i))
        _advance(streams, nthr, bar, on_done=done, on_chunk=chunk)
        for f in finishers:
            f.join()
    finally:
        if blas is not None:
            blas.restore_original_limits()
        if bar is not None:
            bar.close()
    out = [finished[i] for i in range(len(objs))]
    return out[0] if single else out
