"""Obstacle passages measured three ways: engine with contact, engine bonded, linear model.

For each obstacle laid on a scenario's heightfield (skidder.bridge.terrain
`lay_obstacles`) the passage window runs from PRE_S before the first wheel can touch
it to TAIL_S after the last wheel has left it. In that window, for the seat vertical
acceleration z (m/s²) and the pitch and roll accelerations theta, phi (rad/s²):

* time histories of the three sources: the contact-mode engine run, the bonded run,
  and the linear model driven in the time domain (`compare.LinearFilter`) by the
  bonded run's ground-point path (the same wheel-path profile the bonded engine
  follows; without a bonded run, the contact run's traversed path);
* peaks of the band-passed signals (the level-3 band, `compare.BAND_HZ`, zero-phase),
  and ISO 2631-1 §6.3 measures of the weighted signals (Wk for z, We for theta and phi,
  `analytic.weight_signal` over the whole record, then windowed): VDV, MTVV (1 s),
  crest factor;
* airborne intervals per wheel (contact run) and the intervals where the linear
  tire force would be tensile (the linear model's prediction of lift-off);
* the linear model's verdict: relative error of its peak and VDV against the
  contact run, per channel.

docs/obstacles.md gives the derivations and the measured tables.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skidder import analytic
from skidder.analytic import RIDE_CHANNELS
from skidder.bridge.compare import BAND_HZ, CompareError, bandpass, bandpass_sos, engine_channels
from skidder.bridge.scenario import Obstacle
from skidder.bridge.terrain import obstacle_extent

__all__ = ["Passage", "passage_analysis", "PASSAGE_UNITS", "PRE_S", "TAIL_S",
           "LINEAR_USABLE_REL", "SOURCES", "passage_pads_s", "passage_windows_x",
           "PASSAGE_WINDOW_TOL", "SPEED_MARGIN"]

PRE_S = 1.0      # before the first wheel can touch: the pre-passage state
TAIL_S = 5.0     # after the last wheel leaves: > 2 time constants 1/(zeta w) of the
                 # lightly damped body modes (zeta ~ 0.035 at 1.9 Hz: 2.4 s)
# a long run's passages come from windows kept about them (docs/obstacles.md, 'Long
# runs: the passages' windows'): their pads let the filters started at a window's edge
# forget it to this fraction (exp(-pad / tau) of the slowest pole, `passage_pads_s`)
PASSAGE_WINDOW_TOL = 1e-3
SPEED_MARGIN = 1.1    # the windows' travel at 1.1 V: room for a vehicle 10 % fast (a slow
                      # one, as a contact carriage over hours, ~1 %, only lengthens the pads)
MTVV_WINDOW_S = 1.0                   # ISO 2631-1 §6.3.1 running r.m.s., 1 s
LINEAR_USABLE_REL = 0.10              # the verdict's threshold on |peak| and |VDV| error
SOURCES = ("contact", "bonded", "linear")
WEIGHTING = {ch: w for ch, (_, w) in RIDE_CHANNELS.items()}    # z: Wk, theta, phi: We
PASSAGE_UNITS = {"peak": {"z": "m/s^2", "theta": "rad/s^2", "phi": "rad/s^2"},
                 "vdv": {"z": "m/s^1.75", "theta": "rad/s^1.75", "phi": "rad/s^1.75"},
                 "mtvv": {"z": "m/s^2", "theta": "rad/s^2", "phi": "rad/s^2"},
                 "crest_factor": "1", "times": "s", "linear_error": "relative, (linear - contact) / contact"}


@dataclass(frozen=True, eq=False)
class Passage:
    """One obstacle passage.

    obstacle : the `Obstacle` (skidder.bridge.scenario); its dict in `summary`
    t_first_s, t_last_s : first wheel may touch, last wheel has left, s
    time_s (n,) : the window's sample times, s
    series : {source: (n, 3)} band-passed z, theta, phi accelerations (m/s², rad/s², rad/s²)
    weighted : {source: (n, 3)} ISO-weighted (Wk, We, We) accelerations
    metrics : {source: {channel: {"peak", "vdv", "mtvv", "crest_factor"}}}
    airborne : (4,) list of [t0, t1] intervals per wheel (contact run; empty without one)
    tensile_linear : (4,) list of [t0, t1] intervals of tensile linear tire force
    """

    obstacle: Obstacle
    t_first_s: float
    t_last_s: float
    time_s: np.ndarray
    series: dict
    weighted: dict
    metrics: dict
    airborne: list
    tensile_linear: list

    def linear_error(self, reference: str = "contact") -> dict:
        """{channel: {"peak", "vdv"}}: (linear - reference) / reference."""
        if reference not in self.metrics:
            return {}
        out = {}
        for ch in RIDE_CHANNELS:
            r, lin = self.metrics[reference][ch], self.metrics["linear"][ch]
            out[ch] = {k: (lin[k] - r[k]) / r[k] if r[k] > 0 else float("nan")
                       for k in ("peak", "vdv")}
        return out

    def excited_channels(self, lever_m: float) -> list[str]:
        """Channels the obstacle excites: z, and theta / phi where their contact-run peak
        times ``lever_m`` (a half track: the acceleration they add at a wheel) is at least
        5 % of the z peak (a square log or a two-track ditch excites no roll; the engine's
        few-per-mille asymmetry there is no measure of the linear model)."""
        ref = self.metrics.get("contact") or self.metrics["bonded"]
        z = ref["z"]["peak"]
        return ["z"] + [ch for ch in ("theta", "phi") if ref[ch]["peak"] * lever_m >= 0.05 * z]

    def linear_usable(self, lever_m: float) -> bool | None:
        """True where the linear model's peak and VDV are within LINEAR_USABLE_REL of the
        contact run on every excited channel and no wheel left the ground; None without a
        contact run."""
        err = self.linear_error()
        if not err:
            return None
        worst = max(abs(v) for ch in self.excited_channels(lever_m) for v in err[ch].values())
        return bool(worst <= LINEAR_USABLE_REL and not any(self.airborne))

    def summary(self, lever_m: float) -> dict:
        """JSON-ready numbers (units in PASSAGE_UNITS); lever_m as `excited_channels`."""
        return {"obstacle": self.obstacle.as_dict(), "t_first_s": self.t_first_s, "t_last_s": self.t_last_s,
                "window_s": [float(self.time_s[0]), float(self.time_s[-1])],
                "metrics": self.metrics,
                "airborne_intervals_s_per_wheel": self.airborne,
                "airborne_s_per_wheel": [float(sum(b - a for a, b in iv)) for iv in self.airborne],
                "tensile_linear_intervals_s_per_wheel": self.tensile_linear,
                "linear_error_vs_contact": self.linear_error("contact"),
                "linear_error_vs_bonded": self.linear_error("bonded"),
                "excited_channels": self.excited_channels(lever_m),
                "linear_usable": self.linear_usable(lever_m),
                "linear_usable_threshold": LINEAR_USABLE_REL}

    def csv(self, *, stride: int = 5) -> str:
        """The time histories (every ``stride``-th sample), band-passed, one column per
        source and channel."""
        cols = ["time_s"] + [f"{ch}_{src}" for src in self.series for ch in RIDE_CHANNELS]
        data = np.column_stack([self.time_s] + [self.series[s] for s in self.series])[::stride]
        head = (f"# {self.obstacle.spec}: band-passed {BAND_HZ[0]}-{BAND_HZ[1]} Hz "
                "accelerations, z m/s^2, theta and phi rad/s^2\n")
        return head + "\n".join([",".join(cols)] + [",".join(f"{v:.6e}" for v in r) for r in data]) + "\n"


def _intervals(mask: np.ndarray, t: np.ndarray, dt: float) -> list:
    x = np.concatenate([[0], mask.astype(np.int8), [0]])
    e = np.flatnonzero(np.diff(x))
    return [[float(t[a]), float(t[b - 1] + dt)] for a, b in zip(e[::2], e[1::2])]


def _decay_s(sos: np.ndarray, fs_hz: float) -> float:
    """The slowest time constant of a digital filter's poles, s (-1 / Re(log(z) fs))."""
    z = np.concatenate([np.roots(sec[3:]) for sec in np.atleast_2d(sos)]).astype(complex)
    return float(np.max(-1.0 / (np.log(z).real * fs_hz)))


def passage_pads_s(model, dt_s: float) -> tuple[float, float]:
    """(before, after): the pads a passage's window keeps either side of the passage
    window (PRE_S before the first touch to TAIL_S after the last wheel left), s, so that
    the passage measured from the window equals the one cut from the whole record to
    PASSAGE_WINDOW_TOL of the transient the window's edges start (docs/obstacles.md,
    'Long runs: the passages' windows').

    Before: the linear model driven from rest at the window's start (`compare.LinearFilter`),
    the ISO weightings and the band-pass's forward pass, all started from rest there, forget
    their start as exp(-t / tau) of their slowest pole: tau the largest of the model's
    1 / (zeta omega) (4.2 s for table3's 13-DOF, its 1.08 Hz pitch mode at zeta 0.035),
    the weightings' (0.56 s, the 0.4 Hz high-pass) and the band-pass's (0.86 s), times
    ln(1 / PASSAGE_WINDOW_TOL). After: the band-pass's backward pass only (the rest is
    causal), its 0.86 s times the same log.
    """
    fs = 1.0 / float(dt_s)
    lam = [m.freq_hz * 2 * np.pi * m.damping_ratio for m in analytic.modes(model)]
    tau_model = 1.0 / min(lam)
    tau_w = max(_decay_s(analytic.weighting_sos(w, fs), fs) for w in set(WEIGHTING.values()))
    tau_bp = _decay_s(bandpass_sos(dt_s), fs)
    k = np.log(1.0 / PASSAGE_WINDOW_TOL)
    return max(tau_model, tau_w, tau_bp) * k, tau_bp * k


def passage_windows_x(hf, model, speed_mps: float, dt_s: float, *,
                      reach_m: float) -> list[tuple[float, float]]:
    """The stretches of the way an obstacle run keeps at full rate, one per obstacle on
    hf (its ``obstacles``), m: (x_lo, x_hi) for `engine.simulate`'s ``windows_x_m``.

    From the front wheel's centre, reach_m (the wheel's reach ahead of its centre, as
    `passage_analysis`) before the obstacle's start, less (PRE_S + the pad before) of
    travel, to the rear wheel's reach_m past its end plus (TAIL_S + the pad after) of
    travel (`passage_pads_s`), the travel at SPEED_MARGIN times the speed: known before the
    run (wheel x = x0 + V t).
    """
    before, after = passage_pads_s(model, dt_s)
    T, origin = float(hf.half_track_m), float(hf.obstacle_origin_m)
    v = SPEED_MARGIN * float(speed_mps)
    out = []
    for ob in hf.obstacles:
        lo, hi = obstacle_extent(ob, T, origin)
        out.append((lo - reach_m - v * (PRE_S + before), hi + reach_m + v * (TAIL_S + after)))
    return out


def _signals(runs: dict, drive, lf, model) -> tuple[dict, dict, dict, np.ndarray]:
    """Raw, band-passed and ISO-weighted z, theta, phi of every source (n, 3) and the
    linear model's tensile mask (n, 4), over one stretch of samples."""
    raw = {src: engine_channels(runs[src], model) for src in ("contact", "bonded") if src in runs}
    raw["linear"] = lf.outputs(drive.wheel_path_m)
    F_lin = lf.tire_forces(drive.wheel_path_m)
    tensile = F_lin > analytic.static_tire_loads(model)[None]
    dt = drive.dt_s
    fs = 1.0 / dt
    bp = {s: bandpass(y, dt, BAND_HZ) for s, y in raw.items()}
    wtd = {s: _weighted(y, fs) for s, y in raw.items()}
    return raw, bp, wtd, tensile


def _times(ob, wx: np.ndarray, t: np.ndarray, reach: float, T: float, origin: float):
    """(t_first, t_last, sel): first touch, last wheel left, and the passage window's
    samples of t (PRE_S before to TAIL_S after)."""
    lo, hi = obstacle_extent(ob, T, origin)
    touch = np.flatnonzero(wx.max(axis=1) >= lo - reach)
    left = np.flatnonzero(wx.min(axis=1) > hi + reach)
    t_first = float(t[touch[0]]) if touch.size else float(t[-1])
    t_last = float(t[left[0]]) if left.size else float(t[-1])
    sel = slice(int(np.searchsorted(t, t_first - PRE_S)),
                int(np.searchsorted(t, t_last + TAIL_S)))
    return t_first, t_last, sel


def _passage(ob, t, t_first, t_last, sel, raw, bp, wtd, tensile, lost, dt) -> Passage:
    fs = 1.0 / dt
    tw = t[sel]
    metrics = {}
    for s in raw:
        m = {}
        for j, ch in enumerate(RIDE_CHANNELS):
            w = wtd[s][sel, j]
            rms = float(np.sqrt(np.mean(w ** 2)))
            m[ch] = {"peak": float(np.max(np.abs(bp[s][sel, j]))),
                     "vdv": float(analytic.vdv(w, fs)),
                     "mtvv": float(analytic.mtvv(w, fs, window_s=min(MTVV_WINDOW_S, tw.size / fs))),
                     "crest_factor": float(np.max(np.abs(w)) / rms) if rms > 0 else float("nan")}
        metrics[s] = m
    air = ([_intervals(lost[sel, i], tw, dt) for i in range(4)]
           if lost is not None else [[] for _ in range(4)])
    tens = [_intervals(tensile[sel, i], tw, dt) for i in range(4)]
    return Passage(ob, t_first, t_last, tw, {s: bp[s][sel] for s in SOURCES if s in bp},
                   {s: wtd[s][sel] for s in SOURCES if s in wtd}, metrics, air, tens)


def passage_analysis(results: dict, reference, *, windows: bool | None = None) -> list[Passage]:
    """The passages of every obstacle laid on the heightfield (its ``obstacles``; module
    docstring).

    results : {tire mode: RolloutResult} of one scenario (same heightfield, step, length)
    reference : the scenario's `compare.AnalyticReference` (its linear model, heightfield
        and the record's linear filter, shared with the comparison)
    windows : measure each passage from the runs' kept windows (``RolloutResult.windows``,
        one per obstacle: `passage_windows_x`), the linear model, band-pass and weighting run
        on the padded window and the pad discarded, each run's passage at its own wheel x
        (laid on the drive's times); False: from the whole record, every source cut at the
        drive's times; None (default): the windows where the runs kept them

    Raises
    ------
    CompareError
        A window that does not hold its passage with the pads `passage_pads_s` asks (the
        vehicle went more than SPEED_MARGIN faster than its speed), or runs without one
        window per obstacle.
    """
    model, hf = reference.model, reference.hfield
    obstacles = hf.obstacles
    if not obstacles:
        return []
    first = next(iter(results.values()))
    if windows is None:
        windows = bool(first.windows)
    drive_src = "bonded" if "bonded" in results else next(iter(results))
    # reach of a wheel ahead of its centre: the disc radius, else the contact sphere's
    reach = float(hf.wheel_radius_m or first.sphere_radius_m)
    T = float(hf.half_track_m)
    origin = float(hf.obstacle_origin_m)
    dt = first.dt_s
    if not windows:
        t = first.time_s
        drive = results[drive_src]
        raw, bp, wtd, tensile = _signals(results, drive, reference.linear_filter(t.size), model)
        lost = results["contact"].contact_lost if "contact" in results else None
        out = []
        for ob in obstacles:
            t_first, t_last, sel = _times(ob, drive.wheel_x_m, t, reach, T, origin)
            out.append(_passage(ob, t, t_first, t_last, sel, raw, bp, wtd, tensile, lost, dt))
        return out
    for src, r in results.items():
        if len(r.windows) != len(obstacles):
            raise CompareError(f"{src}: {len(r.windows)} kept windows for {len(obstacles)} "
                               "obstacles; expected one per obstacle (passage_windows_x)")
    before, after = passage_pads_s(model, dt)
    out = []
    for k, ob in enumerate(obstacles):
        # each run's passage from its own wheel x: a contact run's carriage falls behind
        # the bonded one's (184 s over 8 h measured, docs/obstacles.md), so its
        # passage comes later; its samples are laid on the drive's passage times (the
        # whole record's analysis, kept as it was, cuts every source at the drive's times)
        drive = results[drive_src].windows[k]
        # the linear model over the window's path held at its last value out to the
        # record's length: the filter level 3 made of the record (kept, `LinearFilter`s of
        # ~25 MB at 1e5 bins) serves every window, and a causal response before the
        # window's end does not see what follows it (there the after-pad is cut anyway)
        m = drive.time_s.size
        lf = reference.linear_filter(max(m, first.time_s.size))
        z = np.concatenate([drive.wheel_path_m, np.repeat(drive.wheel_path_m[-1:], lf.n - m, axis=0)])
        y_lin = lf.outputs(z)[:m]
        tensile = lf.tire_forces(z)[:m] > analytic.static_tire_loads(model)[None]
        t_first, t_last, sel = _times(ob, drive.wheel_x_m, drive.time_s, reach, T, origin)
        n = sel.stop - sel.start
        own = {src: (r.windows[k], r.total_steps) for src, r in results.items()}
        raw_c, bp_c, wtd_c, lost = {}, {}, {}, None
        for src in list(own) + ["linear"]:
            w, total = own.get(src, own[drive_src])
            t = w.time_s
            tf, tl, sl = (t_first, t_last, sel) if src in ("linear", drive_src) else _times(
                ob, w.wheel_x_m, t, reach, T, origin)
            # the pads the window holds: none is needed at the run's first step (there the
            # whole record's filters start from rest as well) or at its last
            short_before = w.first_step > 0 and (tf - PRE_S) - t[0] < before
            short_after = (w.first_step + t.size < total and t[-1] - (tl + TAIL_S) < after)
            if short_before or short_after or sl.start + n > t.size:
                raise CompareError(f"{ob.spec}: the {src} run's kept window {t[0]:.2f}-{t[-1]:.2f} s "
                                   f"does not hold the passage {tf - PRE_S:.2f}-{tl + TAIL_S:.2f} s "
                                   f"with {before:.1f} s before and {after:.1f} s after; expected "
                                   f"a speed within {SPEED_MARGIN:g} x the scenario's")
            # the engine's z, theta, phi as engine_channels makes them of a record
            y = y_lin if src == "linear" else np.column_stack(
                [w.sensors["seat_z"], w.qacc[:, 0], w.qacc[:, 1]])
            cut = slice(sl.start, sl.start + n)
            raw_c[src] = y[cut]
            bp_c[src] = bandpass(y, dt, BAND_HZ)[cut]
            wtd_c[src] = _weighted(y, 1.0 / dt)[cut]
            if src == "contact":
                lost = w.contact_lost[cut]
        tw = drive.time_s[sel]
        out.append(_passage(ob, tw, t_first, t_last, slice(None), raw_c, bp_c, wtd_c,
                            tensile[sel], lost, dt))
    return out


def _weighted(y: np.ndarray, fs: float) -> np.ndarray:
    """(n, 3) z, theta, phi ISO-weighted (Wk, We, We), from rest."""
    return np.column_stack([analytic.weight_signal(y[:, j], fs, WEIGHTING[ch])
                            for j, ch in enumerate(RIDE_CHANNELS)])
