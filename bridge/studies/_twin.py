"""One scenario through the engine twin and the linear model: `run_twin`.

The path of a rollout's data (docs/architecture.md): Scenario -> heightfield
synthesis (the same cosines and cross-slope draws as the analytic input) -> one
MuJoCo model per tire mode -> native rollouts in parallel -> levels 3 and 4 of the
comparison -> `TwinRun`, whose `summary` is the JSON every output records.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from skidder import analytic
from skidder.analytic import RIDE_CHANNELS
from skidder.bridge.compare import (BAND_HZ, WELCH_OVERLAP, WELCH_SEG_S, AnalyticReference,
                                    analytic_reference, compare)
from skidder.bridge.engine import SPHERE_RADIUS_M, RunSpec, build, simulate
from skidder.bridge.scenario import Scenario

from ._passage import PASSAGE_UNITS, passage_analysis, passage_windows_x
from skidder.bridge.terrain import (PERIOD_MAX_S, default_dx, disc_profile_heightfield,
                                    lay_obstacles, min_feature_m, synthesize)
from skidder.bridge.terrain import file_heightfield
from skidder.bridge.terrain import WINDOW_MIN_M, window_columns, windowed

from ._terrain_file import file_wheel_input, scenario_terrain_profile

__all__ = ["TwinRun", "run_twin", "RIDE_UNITS", "scenario_heightfield", "obstacle_origin_m",
           "CELLS_PER_FEATURE"]


# the shortest obstacle spans at least this many grid cells along the path (a 0.1 m
# log: 5 mm cells; its circular top is then within (dx/2)²/(2 r) = 0.1 mm of the circle)
CELLS_PER_FEATURE = 20

RIDE_UNITS = {"z": "m/s^2", "theta": "rad/s^2", "phi": "rad/s^2"}


@dataclass(frozen=True, eq=False)
class TwinRun:
    """A finished scenario: its inputs, the engine models and results, the comparisons.

    engines, results, comparisons : {tire mode: EngineModel | RolloutResult | Comparison}
    passages : the obstacle passages (skidder.bridge.studies.Passage), empty without obstacles
    reference : the analytic side every tire mode and passage was compared with
        (`compare.AnalyticReference`, built once)
    """

    scenario: Scenario
    model: analytic.LinearModel
    hfield: object
    engines: dict
    results: dict
    comparisons: dict
    passages: tuple = ()
    reference: AnalyticReference | None = None

    def summary(self) -> dict:
        """JSON-ready summary: per-channel band rms (analytic, bonded, contact), ratios,
        in-band fractions, the same-realisation error, lift-off and tensile fractions,
        the Welch settings, the heightfield, the scenario and the units."""
        s = self.scenario
        comps = self.comparisons
        bonded, contact = comps.get("bonded"), comps.get("contact")
        chans = {}
        for ch in RIDE_CHANNELS:
            ref = (bonded or contact).channels[ch]
            d = {"rms_analytic": ref.rms_analytic}
            if bonded:
                b = bonded.channels[ch]
                d.update(rms_engine=b.rms_engine, ratio=b.ratio, in_band_fraction=b.in_band_fraction,
                         nrms_error_same_realisation=b.nrms_error, error_budget=b.budget)
            if contact:
                c = contact.channels[ch]
                d.update(rms_engine_contact=c.rms_engine, ratio_contact=c.ratio,
                         in_band_fraction_contact=c.in_band_fraction)
            chans[ch] = d
        any_c = bonded or contact
        tens = any_c.tensile_fraction_linear
        loss = contact.contact_loss_fraction if contact else None
        valid = bool(np.all(tens < 1e-3)) and (loss is None or bool(np.all(loss < 1e-3)))
        p = s.params
        out = {
            "channels": chans,
            # worst tire, like tensile_fraction_linear; per tire below
            "contact_loss_fraction": float(np.max(loss)) if loss is not None else None,
            "contact_loss_fraction_per_tire": loss,
            "tensile_fraction_linear": float(np.max(tens)),
            "tensile_fraction_linear_per_tire": tens,
            "tensile_fraction_linear_method": "Gaussian, from the linear tire-force spectrum over "
            "the heightfield's cosines: Phi(-W_static / sigma_F) per tire",
            "tensile_fraction_linear_timeseries_per_tire": any_c.tensile_fraction_linear_timeseries,
            "linear_model_valid": valid,
            "steps_per_s": float(np.mean([c.steps_per_s for c in comps.values()])),
            "terrain_seed": s.seed,
            "params": s.params_name, "params_source": s.params_source, "model": s.vehicle,
            "terrain": {"name": s.terrain, "alpha": s.alpha, "beta": s.beta,
                        **({"file": s.terrain_file, "sha256": s.terrain_sha256,
                            "resampling": self.hfield.meta.get("resampling")}
                           if s.terrain_file else {})},
            "track_model": s.track_model, "speed_kmh": s.speed_kmh, "duration_s": s.duration_s,
            "dt_s": s.dt_s, "tires": list(comps), "band_hz": list(BAND_HZ),
            # level 3 (same realisation), the time-domain tensile fraction and the
            # playback use the record; everything else the whole duration
            "record_s": any_c.record_s,
            "welch": {"segment_s": WELCH_SEG_S, "overlap": WELCH_OVERLAP, "window": "hann",
                      "segments": any_c.segments, "nu": any_c.nu, "band_factors": any_c.band_factors},
            "heightfield": dict(self.hfield.meta),
            "parameters": p.as_dict(),
            "findings": {t: r.findings.as_dict() for t, r in self.results.items()},
            # each mode's statistics over its whole window, by WindowStats' field names
            "window_stats": {t: r.window_stats.as_dict() for t, r in self.results.items()},
            "obstacles": list(s.obstacles), "tire_shape": s.tire_shape, "elements": s.elements,
            "passages": [ps.summary(s.params.T) for ps in self.passages],
            "scenario": s.to_dict(),
            "units": {"rms": RIDE_UNITS, "fractions": "of the analysed time, 0-1",
                      "speed_kmh": "km/h", "duration_s": "s", "dt_s": "s",
                      "alpha": "m^3 (n in cycles/m)", "steps_per_s": "engine steps per wall second",
                      "record_s": "s (analysed seconds kept at full rate)",
                      "parameters": "SI (analytic.FIELDS)",
                      "findings": "angles rad, times s, energy ratio to the reference energy",
                      "window_stats": "fractions of the analysed time, 0-1, per tire 1-4; "
                      "ride_vdv m/s^1.75 (z), rad/s^1.75 (theta, phi)",
                      "passages": PASSAGE_UNITS},
        }
        if p.seat is not None:           # no seat: the summary of before, key for key
            out["seat"] = _seat_summary(p.seat, self.results)
        return out

    @property
    def band_hz(self) -> tuple[float, float]:
        """The band of the band rms and the in-band fractions, Hz."""
        return BAND_HZ

    def findings(self) -> dict:
        """{tire mode: `Findings` of its run (peaks, airborne time, tip-over)}."""
        return {t: r.findings for t, r in self.results.items()}

    def spectra_csv(self) -> str:
        """The Welch PSDs, analytic (as Welch sees it), its 95 % band and each engine run."""
        comps = self.comparisons
        first = next(iter(comps.values()))
        f = first.channels["z"].freq_hz
        cols, data = ["freq_hz"], [f]
        for ch in RIDE_CHANNELS:
            c0 = first.channels[ch]
            cols += [f"{ch}_analytic", f"{ch}_band_lo", f"{ch}_band_hi"]
            data += [c0.psd_analytic, c0.band_lo, c0.band_hi]
            for mode, c in comps.items():
                cols.append(f"{ch}_engine_{mode}")
                data.append(c.channels[ch].psd_engine)
        head = ("# one-sided PSDs per Hz: z (m/s^2)^2/Hz, theta and phi (rad/s^2)^2/Hz; analytic "
                "= as Welch estimates it; band = 95 % confidence band\n")
        lines = [",".join(cols)] + [",".join(f"{v:.6e}" for v in row) for row in np.column_stack(data)]
        return head + "\n".join(lines) + "\n"


def _seat_summary(seat, results) -> dict | None:
    """The seat section of the summary: the seat and each run's `analytic.SeatStats`
    (docs/seat.md, 'In the engine'); None without a seat."""
    if seat is None:
        return None
    runs = {}
    for mode, r in results.items():
        st = getattr(r, "seat_stats", None)
        if st is not None:
            runs[mode] = dict(st.as_dict(), verdict=st.verdict)
    return {"name": seat.name, "occupant": seat.occupant, "travel_up_m": seat.travel_up_m,
            "travel_down_m": seat.travel_down_m, "exposure_h": 8.0, "runs": runs,
            "units": {"travel": "m", "impact_peak_acc_m_s2": "m/s^2 (unweighted, gravity removed)",
                      "rms, mtvv, a8": "m/s^2 (Wk vertical; A(8) EU form with the seat surface's "
                      "Wd x, y)", "vdv": "m/s^1.75", "fractions": "of the analysed time, 0-1",
                      "impacts_per_h": "entries into an end-stop per analysed hour"}}


def run_twin(scenario: Scenario, *, progress=None,
             nthread: int | None = None, budget: bool = True, meanwhile=None,
             on_record=None) -> TwinRun:
    """Roll the scenario's tire modes out over one heightfield, in parallel, and compare.

    The record kept at full rate is the scenario's (`Scenario.record_kept_s`). The
    analytic reference and each tire mode's comparison are made on a side thread as soon
    as that mode has finished: the bonded run ends well before the contact run (about
    half its native time), and its core would idle meanwhile (docs/engine.md, 'Where a
    rollout's time goes').
    progress : as `engine.simulate`: True/False/None for its tqdm bar, or a callable
        progress(done_steps, total_steps) over all tire modes together
    nthread : as `engine.simulate` (1: one core, the tire modes one after the other)
    budget : level 3's error budget (`compare`), two more linear responses per mode; a
        campaign's table does not carry it
    meanwhile : callable, optional
        The caller's own work to overlap with the last mode's stepping (e.g. loading the
        display's libraries), run on the side thread after the first mode's comparison;
        its exception is raised here
    on_record : callable, optional
        on_record(mode, record, engine_model, hfield) for each tire mode, on the side thread,
        as soon as that mode's record (`engine.RunRecord`, complete long before its run
        ends) is and a core is spare (after the first mode's comparison and ``meanwhile``):
        the files that depend on the record alone, written while the last mode steps
        (`skidder rollout`'s playback); its exception is raised here

    Raises
    ------
    EngineError
        A numerical failure of the engine (NaN, divergence), a wheel off its track.
    """
    from concurrent.futures import ThreadPoolExecutor

    s = scenario
    params = s.params
    lin = s.linear_model()
    ref_kw = {}
    if s.terrain_file:         # the linear model takes the file's measured spectra (read
        # before the ground is made: a long file's tracks are not held twice)
        ref_kw["inputs"] = file_wheel_input(scenario_terrain_profile(s), params, s.speed_mps)
    hf = scenario_heightfield(s)
    # geometric elements are a contact-model option: a bonded ground point is prescribed
    # in world z and keeps the linear tire tendon
    specs = [RunSpec(build(params, vehicle=s.vehicle, tires=t, hfield=hf, speed_mps=s.speed_mps,
                           timestep_s=s.dt_s,
                           elements=s.elements if t == "contact" else "linear"),
                     hf, s.speed_mps, label=t, linear=lin) for t in s.tires]
    side = ThreadPoolExecutor(max_workers=1, thread_name_prefix="twin-side")
    jobs: dict = {}
    waiting: list = []       # records complete before a core was spare
    lock = threading.Lock()  # simulate may call finished from a thread of its own

    def record_job(i: int, record) -> None:
        jobs[("record", i)] = side.submit(on_record, s.tires[i], record, specs[i].engine, hf)

    def recorded(i: int, record) -> None:
        with lock:
            if "ref" in jobs:          # a mode has finished: the side thread has a core
                record_job(i, record)
            else:                      # both cores still step: it waits for one
                waiting.append((i, record))

    def finished(i: int, result) -> None:
        with lock:
            if "ref" not in jobs:     # one reference for every mode
                jobs["ref"] = side.submit(analytic_reference, lin, hf, s.speed_mps, result.dt_s,
                                          **ref_kw)
            ref = jobs["ref"]
            jobs[i] = side.submit(lambda: compare(result, ref.result(), budget=budget))
            if meanwhile is not None and "meanwhile" not in jobs:
                jobs["meanwhile"] = side.submit(meanwhile)
            while waiting:
                record_job(*waiting.pop(0))

    # a long obstacle run keeps its record's first part and a window about each passage
    # (Scenario.passage_windows; docs/obstacles.md, 'Long runs: the passages' windows')
    keep = (passage_windows_x(hf, lin, s.speed_mps, s.dt_s,
                              reach_m=float(hf.wheel_radius_m or SPHERE_RADIUS_M))
            if s.passage_windows else ())
    try:
        results = simulate(specs, duration_s=s.duration_s, progress=progress,
                           record_s=s.record_kept_s, nthread=nthread, on_result=finished,
                           on_record=recorded if on_record is not None else None,
                           windows_x_m=keep)
        ref = jobs["ref"].result()
        comps = {t: jobs[i].result() for i, t in enumerate(s.tires)}
        for key in ("meanwhile",) + tuple(("record", i) for i in range(len(s.tires))):
            if key in jobs:
                jobs[key].result()
    finally:
        side.shutdown(wait=True, cancel_futures=True)
    res = dict(zip(s.tires, results))
    passages = tuple(passage_analysis(res, ref)) if s.obstacles else ()
    return TwinRun(scenario=s, model=lin, hfield=hf,
                   engines={sp.label: sp.engine for sp in specs},
                   results=res, comparisons=comps, passages=passages, reference=ref)


def obstacle_origin_m(params, speed_mps: float, hf) -> float:
    """World x of obstacle distance 0 on the heightfield ``hf``: the front axle at the
    analysis start, m.

    The analysis starts LEAD_SETTLE_S after the rear wheels (x = -WB2 at t = 0) reach
    the end of the lead-in ramp (skidder.bridge.terrain.analysis_start_s)."""
    t0 = (hf.ramp_end_m + params.WB2) / speed_mps + hf.lead_settle_s
    return params.WB1 + speed_mps * t0


def scenario_heightfield(s: Scenario):
    """The heightfield a scenario's wheels run on: the synthesised two-track terrain
    (grid fine enough for its obstacles), its obstacles, and for disc tires the
    rolling-disc profile of radius R - r under the engine's contact sphere of radius r
    (so that the sphere traces the R-disc's profile; docs/obstacles.md)."""
    params = s.params
    dx = None
    if s.obstacles:
        dx = min(default_dx(s.speed_mps), min_feature_m(s.obstacles) / CELLS_PER_FEATURE)
    if s.terrain_file:         # the file's own tracks behind the lead-in; a long file's grid
        # made block by block, the engine's hfield a window moving with the vehicle
        # (docs/engine.md, 'The moving heightfield window'), obstacles and a disc profile
        # made in its blocks as on a synthesised one
        hf = file_heightfield(scenario_terrain_profile(s), params, speed_mps=s.speed_mps,
                              duration_s=s.duration_s, dx_m=dx, sha256=s.terrain_sha256,
                              window=None, window_min_m=WINDOW_MIN_M)
    else:
        # obstacles are laid once along the whole run: its terrain is not repeated
        # (terrain.PERIOD_MAX_S); past WINDOW_MIN_M it is windowed, the obstacles and a disc
        # profile made in its blocks (terrain.ObstacleSource, DiscSource)
        hf = synthesize(s.terrain_psd, params, speed_mps=s.speed_mps, duration_s=s.duration_s,
                        seed=s.seed, track_model=s.track_model, dx_m=dx,
                        period_max_s=None if s.obstacles else PERIOD_MAX_S)
    if s.obstacles:
        hf = lay_obstacles(hf, s.obstacles, x_origin_m=obstacle_origin_m(params, s.speed_mps, hf))
    if s.tire_shape == "disc":
        hf = disc_profile_heightfield(hf, params.R - SPHERE_RADIUS_M, wheel_radius_m=params.R)
    return hf
