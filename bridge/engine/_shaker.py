"""A seat alone on a shaker platform in MuJoCo: the engine half of `skidder seat`.

The standards' seat test (ISO 10326-1, docs/seat-tests.md) with what the linear run leaves
out: the end-stops and the dry friction (docs/seat.md, 'In the engine'). The platform is a
vertical slide with a huge armature driven by a force actuator, as the bonded ground points
are (docs/engine.md, 'Tire modes'): force A ctrl + support - A w_f² z, with
ctrl = a_p + w_f² z_p, so it follows the prescribed history z_p(t) whatever the seat does
(the seat's forces, < 1e4 N, move an armature of 1e12 kg by < 1e-8 m/s²). The seat is the
vehicle's (`_seat.add_seat_elements`): the same tendon, stops and friction. One native
rollout (``mujoco.rollout``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco
import numpy as np

from skidder import analytic
from skidder.analytic import GRAVITY as G

from ._model import EngineError, _r6
from ._seat import add_seat_elements, seat_limits, stick_threshold_mps

__all__ = ["ShakerRun", "seat_shaker_run", "shaker_model", "PLATFORM_ARMATURE"]

PLATFORM_ARMATURE = 1e12      # kg: the seat's forces move it < 1e-8 m/s² off its history
PLATFORM_FOLLOW_HZ = 0.5      # drift correction, far below the seat's modes (> 1 Hz)


@dataclass(frozen=True)
class ShakerRun:
    """The engine run of a seat on a shaker history (the first period discarded).

    seat_factor : Wk-weighted r.m.s. seat / platform (the engine's own accelerations)
    vdv_ratio : Wk-weighted VDV seat / platform
    stats : analytic.SeatStats (travel, impacts, stick, exposure; ``floor`` is the platform)
    fs_hz : the engine's rate, 1 / timestep, Hz;  wall_s : seconds of the native rollout
    platform_error_m : largest |platform z - history z_p|, m
    """

    seat_factor: float
    vdv_ratio: float
    stats: analytic.SeatStats
    fs_hz: float
    wall_s: float
    platform_error_m: float

    def as_dict(self) -> dict:
        return {"seat_factor": self.seat_factor, "vdv_ratio": self.vdv_ratio,
                "fs_hz": self.fs_hz, "platform_error_m": self.platform_error_m,
                **self.stats.as_dict()}


def shaker_model(seat: analytic.Seat, *, timestep_s: float = 1e-3) -> mujoco.MjModel:
    """The seat on a platform, at its static position with the platform at z = 0."""
    if not isinstance(seat, analytic.Seat):
        raise EngineError(f"seat: expected analytic.Seat, got {type(seat).__name__}")
    spec = mujoco.MjSpec()
    spec.modelname = f"shaker_{seat.name or 'seat'}"
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = _r6(timestep_s)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, -G]
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.tolerance = 1e-14           # the armature inflates the mean inertia (as the vehicle's)
    spec.option.iterations = 50
    plat = spec.worldbody.add_body(name="platform", pos=[0.0, 0.0, 0.0])
    plat.explicitinertial = True
    plat.mass = 1.0
    plat.inertia = [1.0, 1.0, 1.0]
    jp = plat.add_joint(name="platform_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, 1.0])
    jp.armature = PLATFORM_ARMATURE
    plat.add_site(name="platform", pos=[0.0, 0.0, 0.0])
    # the seat top rides the platform: its slide is the travel itself (one kinematic branch,
    # so implicitfast integrates the damper implicitly: a world-mounted top made the
    # suspension tendon cross-branch, explicit since MuJoCo 4.2, -3.9 % SEAT on the cushion
    # at 1 ms against -0.25 % now)
    add_seat_elements(spec, seat, ground_body=plat, base_body=plat,
                      base_pos=(0.0, 0.0, 0.0), top_pos=(0.0, 0.0, 0.5),
                      timestep_s=timestep_s, shapes={})
    spec.add_sensor(name="platform_acc", type=mujoco.mjtSensor.mjSENS_ACCELEROMETER,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="platform")
    spec.add_sensor(name="platform_z", type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                    objtype=mujoco.mjtObj.mjOBJ_JOINT, objname="platform_z")
    A = PLATFORM_ARMATURE + 1.0
    w = 2 * np.pi * PLATFORM_FOLLOW_HZ
    act = spec.add_actuator(name="shaker", target="platform_z", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.gainprm[0] = A
    act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    act.biasprm[0] = (1.0 + seat.supported_mass_kg) * G       # the platform bears it all
    act.biasprm[1] = -A * w * w
    # the static preload: the spring carries the whole supported weight at zero travel, the
    # occupant's spring its moving mass (the weight adjustment of docs/seat.md)
    m_rigid, m_moving, k_o, _ = analytic.occupant_elements(seat)
    L0 = seat.supported_mass_kg * G / seat.k_N_m
    spec.tendon("seat").springlength = [_r6(L0), _r6(L0)]
    if seat.occupant == "fairley-griffin":
        spec.joint("occupant_z").springref = _r6(m_moving * G / k_o)
    m = spec.compile()
    seat_limits(spec, m, seat)
    return spec.compile()


def _resample(x: np.ndarray, period_n: int, n_periods: int, fs_hz: float, fs_new: float):
    """A periodic history's one period at a new rate, with its displacement and velocity
    (exact for a band-limited multisine: its lines divided by (j w)² and j w)."""
    n_new = int(round(period_n * fs_new / fs_hz))
    X = np.fft.rfft(x[:period_n]) / period_n
    f = np.fft.rfftfreq(period_n, 1 / fs_hz)
    Y = np.zeros(n_new // 2 + 1, complex)
    Y[:X.size] = X
    if period_n % 2 == 0:          # the Nyquist line of the old rate, outside any class band
        Y[X.size - 1] = 0.0
    jw = np.zeros(Y.size, complex)
    jw[:f.size] = 2j * np.pi * f
    with np.errstate(divide="ignore", invalid="ignore"):
        V = np.where(jw != 0, Y / jw, 0.0)
        Z = np.where(jw != 0, Y / jw**2, 0.0)
    back = lambda S: np.tile(np.fft.irfft(S * n_new, n_new), n_periods)
    return back(Y), back(V), back(Z), n_new


def seat_shaker_run(seat: analytic.Seat, history: analytic.ShakerHistory, *,
                    timestep_s: float = 1e-3) -> ShakerRun:
    """Run the seat in the engine on a shaker history (stops and friction as the seat has).

    Parameters
    ----------
    seat : analytic.Seat
    history : analytic.ShakerHistory (periodic; its first period is the settling, not measured)
    timestep_s : s; a period must hold a whole number of steps

    Returns
    -------
    ShakerRun
    """
    fs_new = 1.0 / timestep_s
    period_n = int(round(history.period_s * history.fs_hz))
    if abs(history.period_s * fs_new - round(history.period_s * fs_new)) > 1e-9:
        raise EngineError(f"timestep_s: {timestep_s!r} s does not divide the period "
                          f"{history.period_s:g} s; expected a whole number of steps a period")
    a_p, v_p, z_p, n_new = _resample(np.asarray(history.accel_m_s2, float), period_n,
                                     history.n_periods, history.fs_hz, fs_new)
    m = shaker_model(seat, timestep_s=timestep_s)
    d = mujoco.MjData(m)
    d.qpos[m.joint("platform_z").qposadr[0]] = z_p[0]
    d.qvel[m.joint("platform_z").dofadr[0]] = v_p[0]
    state = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    w2 = (2 * np.pi * PLATFORM_FOLLOW_HZ) ** 2
    # the step from t_n to t_n+1 integrates the acceleration at t_n (implicitfast)
    ctrl = (a_p + w2 * z_p)[None, :, None]
    from mujoco import rollout
    t0 = time.perf_counter()
    st, sens = rollout.rollout(m, d, state[None], ctrl)
    wall = time.perf_counter() - t0
    st, sens = st[0], sens[0]

    def s(name):
        i = m.sensor(name).id
        adr, dim = int(m.sensor_adr[i]), int(m.sensor_dim[i])
        return sens[:, adr] if dim == 1 else sens[:, adr:adr + dim]
    acc_seat = s("seat_top_acc")[:, 2] - G
    acc_plat = s("platform_acc")[:, 2] - G
    if not (np.all(np.isfinite(acc_seat)) and np.all(np.isfinite(st))):
        raise EngineError("engine: the shaker run diverged (NaN); try a smaller timestep_s")
    stats = analytic.seat_stats(seat, s("seat_travel"), s("seat_travel_rate"), acc_seat, acc_plat,
                                fs_new, settle=n_new, stick_threshold_m_s=stick_threshold_mps(seat))
    err = float(np.max(np.abs(s("platform_z") - z_p)))
    # SEAT and the VDV ratio from the stats' own Wk-weighted interface and platform ("floor")
    return ShakerRun(seat_factor=stats.interface["rms"] / stats.floor["rms"],
                     vdv_ratio=stats.interface["vdv"] / stats.floor["vdv"],
                     stats=stats, fs_hz=fs_new, wall_s=wall, platform_error_m=err)
