"""What a run takes (`RunSpec`) and what it gives (`RolloutResult`)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from skidder.bridge.terrain import Heightfield

__all__ = ["RolloutResult", "RunRecord", "RunSpec", "Findings", "Rollover", "WindowStats",
           "PER_TIRE_FINDINGS", "RecordWindow", "WINDOW_SENSORS", "WINDOW_COORDS"]

# the sensors a kept window holds (what the passage analysis reads: the seat's vertical
# accelerometer, gravity removed; the step accelerations come from qacc)
WINDOW_SENSORS = ("seat_z",)
WINDOW_COORDS = ("theta_s", "phi_s")

# the findings with one value per tire 1-4 (front right, front left, rear right, rear left)
PER_TIRE_FINDINGS = ("airborne_s", "longest_flight_s", "contact_chatter_fraction")


@dataclass(frozen=True)
class Rollover:
    """The first time the sprung mass tipped past a static stability angle.

    axis : "roll", "pitch_down" or "pitch_up"; time_s : when, s (from t = 0);
    angle_rad : the angle then; limit_rad : the stability angle it passed (roll
    atan(T/H), pitch atan(WB1/H) nose down, atan(WB2/H) nose up, H the cg height).
    """

    axis: str
    time_s: float
    angle_rad: float
    limit_rad: float

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class Findings:
    """Large physical motion over a whole run: reported, never an error
    (docs/engine.md, 'Envelope'). The field names are the names everywhere: the
    summary JSON, the command-line table and the campaign's columns (stem + tire mode).

    peak_pitch_rad, peak_roll_rad : max |theta_s|, |phi_s| over the run, rad
    airborne_s (4,) : time each tire is off the ground (flights: >= FLIGHT_MIN_STEPS), s
    all_airborne_s : time all four are at once, s
    longest_flight_s (4,) : each tire's longest flight, s
    rollover : the first tip-over (`Rollover`), or None
    contact_chatter_fraction (4,) : analysed time in contact losses too short to be
        flights (numerical, reported apart), 0-1
    peak_energy_ratio : max E / E_ref of the run (ENERGY_LIMIT stops it), 1
    """

    peak_pitch_rad: float
    peak_roll_rad: float
    airborne_s: np.ndarray
    all_airborne_s: float
    longest_flight_s: np.ndarray
    rollover: Rollover | None
    contact_chatter_fraction: np.ndarray
    peak_energy_ratio: float

    def as_dict(self) -> dict:
        """{field name: value}, the rollover as its dict (or None); arrays stay arrays."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["rollover"] = None if self.rollover is None else self.rollover.as_dict()
        return out


@dataclass(frozen=True)
class WindowStats:
    """What a run measures over its whole analysed window, accumulated while it went.

    contact_loss_fraction (4,) : fraction of the analysed time each tire is in a flight
        (0 bonded), 0-1
    tensile_fraction (4,) : fraction the engine's tire force pulls (bonded only; 0 in
        contact mode, whose contact cannot pull), 0-1
    ride_welch : analytic.WelchPSD of the STREAM_CHANNELS (the seat accelerometer's z, the
        step accelerations of theta_s and phi_s, the seat accelerometer's x and y,
        gravity removed), None under one Welch segment
    ride_vdv : {z, theta, phi}: VDV of the ISO-weighted signals (Wk, We, We, weighted
        from rest at t = 0, summed over the window), m/s^1.75 and rad/s^1.75, or None
        without the seat's channels
    """

    contact_loss_fraction: np.ndarray
    tensile_fraction: np.ndarray
    ride_welch: object = None
    ride_vdv: dict | None = None

    def as_dict(self) -> dict:
        """The fractions and the VDV by field name (the Welch estimate is arrays: apart)."""
        return {"contact_loss_fraction": self.contact_loss_fraction,
                "tensile_fraction": self.tensile_fraction, "ride_vdv": self.ride_vdv}


@dataclass(frozen=True, eq=False)
class RecordWindow:
    """A stretch of a run kept at full rate beside (or past) the record: the columns an
    obstacle passage is measured from (`simulate`'s ``windows_x_m``; docs/obstacles.md,
    'Long runs: the passages' windows'). Its samples are the run's own, n_w of them from
    step ``first_step`` (t = first_step dt), aligned as `RolloutResult`'s.

    time_s (n_w,), s; dt_s; qacc (n_w, 2), the step accelerations of theta_s and phi_s
    (WINDOW_COORDS), rad/s²; sensors {name: (n_w,)} of WINDOW_SENSORS (accelerometers with gravity
    removed), m/s²; wheel_x_m (n_w, 4) sphere-centre x, m; wheel_path_m (n_w, 4) the
    elevation traversed, m; tire_force_n (n_w, 4), N; contact_lost (n_w, 4) bool: as the
    record's (flights decided on the window's own steps: a flight that meets its ends may
    differ there, never inside).
    """

    first_step: int
    time_s: np.ndarray
    dt_s: float
    qacc: np.ndarray
    sensors: dict
    wheel_x_m: np.ndarray
    wheel_path_m: np.ndarray
    tire_force_n: np.ndarray
    contact_lost: np.ndarray


@dataclass(frozen=True, eq=False)
class RunRecord:
    """A run's record as soon as it is complete, while the run goes on (`simulate`'s
    ``on_record``): the kinematics of its first part, the same arrays its `RolloutResult`
    will hold (not copies: the engine writes them no more), which is what the playback
    shows (skidder.bridge.display `rollout_scene` takes either).

    time_s (n,), dt_s, analysis_start_s : s; pose_time_s (n_p,) s, body_names, body_pos
    (n_p, n_b, 3) m, body_quat (n_p, n_b, 4) (w, x, y, z); vehicle, tires, speed_mps, label,
    meta (``"hfield"``: the heightfield's meta) as the result's.
    """

    time_s: np.ndarray
    dt_s: float
    analysis_start_s: float
    pose_time_s: np.ndarray
    body_names: list
    body_pos: np.ndarray
    body_quat: np.ndarray
    vehicle: str
    tires: str
    speed_mps: float
    label: str
    meta: dict


@dataclass(frozen=True)
class RunSpec:
    """One run: an engine model over its heightfield at constant speed.

    engine : skidder.bridge.engine.EngineModel built with ``hfield=hfield``
    hfield : the Heightfield the model was built over (for the traversed path)
    speed_mps : carriage speed, m/s (sets the initial velocity)
    label : free text carried into the result (e.g. "bonded seed 3")
    linear : the analytic LinearModel of the engine's parameters, when the caller holds it
        already (`studies.run_twin`); the run's energy monitor takes its M and K instead of
        building the model again (None: built from ``engine.params``)
    """

    engine: object
    hfield: Heightfield
    speed_mps: float
    label: str = ""
    linear: object = None


@dataclass(frozen=True)
class RolloutResult:
    """Time-major outputs of one run (n_t samples at t_n = n dt, from t = 0).

    The series are the run's record: its first n_t of ``total_steps`` samples (all of
    them unless `simulate` was given ``record_s``). What covers the whole analysed
    window, accumulated while the run went: ``window_stats`` (`WindowStats`: lift-off
    and tensile fractions, the ride channels' Welch estimate and VDV); over the whole
    run: ``findings`` (`Findings`).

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
    passing a prism edge, counted as ``findings.contact_chatter_fraction``);
    bonded, never (the ground point cannot be left).
    wheel_x_m, wheel_y_m (n_t, 4): sphere centres, m (the engine's own, every step).
    wheel_path_m (n_t, 4): elevation traversed, m: contact mode under each sphere
    (Heightfield.wheel_path, the sphere-dilated profile); bonded the surface under
    the wheel point (Heightfield.elevation), which the ground points follow.
    tire_z_m (n_t, 4): elevation of the ground point the sphere traces (sphere centre z
    - ``contact_centre_m``: r, the sphere bottom; R with geometric elements), m (includes
    the contact penetration).
    steps_per_s, wall_s: engine steps per wall second, and the wall seconds of the native
    calls and their chunk processing (timings: they differ between two runs).
    pose_time_s (n_f,), body_names (nb,), body_pos (n_f, nb, 3) m, body_quat
    (n_f, nb, 4) (w, x, y, z): poses for playback, every POSE_STRIDE_S of the record.
    Every kinematic quantity comes out of the native rollout itself, as sensors
    (EngineModel.kinematic_sensors): no pose is recomputed in Python.
    seat_stats: analytic.SeatStats of the operator's seat over the whole analysed window
    (travel, end-stop impacts, friction stick, exposure at the interface beside the
    floor's; docs/seat.md 'In the engine'), None without a seat.
    windows: the `RecordWindow`s kept at full rate (`simulate`'s ``windows_x_m``), in the
    order asked; () when none were asked.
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
    wall_s: float = 0.0
    meta: dict = field(default_factory=dict)
    total_steps: int = 0
    window_stats: WindowStats | None = None
    findings: Findings | None = None
    seat_stats: object = None
    windows: tuple = ()

    @property
    def window(self) -> slice:
        """Samples of the analysed window that the record holds."""
        return slice(int(round(self.analysis_start_s / self.dt_s)), self.time_s.size)

    @property
    def recorded_all(self) -> bool:
        """Whether the record holds the whole run (else its first part only)."""
        return self.time_s.size >= self.total_steps
