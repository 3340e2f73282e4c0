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
from skidder.bridge.compare import BAND_HZ, bandpass, engine_channels
from skidder.bridge.scenario import Obstacle
from skidder.bridge.terrain import obstacle_extent

__all__ = ["Passage", "passage_analysis", "PASSAGE_UNITS", "PRE_S", "TAIL_S",
           "LINEAR_USABLE_REL", "SOURCES"]

PRE_S = 1.0      # before the first wheel can touch: the pre-passage state
TAIL_S = 5.0     # after the last wheel leaves: > 2 time constants 1/(zeta w) of the
                 # lightly damped body modes (zeta ~ 0.035 at 1.9 Hz: 2.4 s)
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


def passage_analysis(results: dict, reference) -> list[Passage]:
    """The passages of every obstacle laid on the heightfield (its ``obstacles``; module
    docstring).

    results : {tire mode: RolloutResult} of one scenario (same heightfield, step, length)
    reference : the scenario's `compare.AnalyticReference` (its linear model, heightfield
        and the record's linear filter, shared with the comparison)
    """
    model, hf = reference.model, reference.hfield
    obstacles = hf.obstacles
    if not obstacles:
        return []
    first = next(iter(results.values()))
    t, dt = first.time_s, first.dt_s
    fs = 1.0 / dt
    n = t.size
    lf = reference.linear_filter(n)
    drive = results["bonded"] if "bonded" in results else first
    raw = {src: engine_channels(results[src], model) for src in ("contact", "bonded") if src in results}
    raw["linear"] = lf.outputs(drive.wheel_path_m)
    F_lin = lf.tire_forces(drive.wheel_path_m)
    tensile = F_lin > analytic.static_tire_loads(model)[None]
    bp = {s: bandpass(y, dt, BAND_HZ) for s, y in raw.items()}
    wtd = {s: np.column_stack([analytic.weight_signal(y[:, j], fs, WEIGHTING[ch])
                               for j, ch in enumerate(RIDE_CHANNELS)]) for s, y in raw.items()}
    # reach of a wheel ahead of its centre: the disc radius, else the contact sphere's
    reach = float(hf.wheel_radius_m or first.sphere_radius_m)
    T = float(hf.half_track_m)
    origin = float(hf.obstacle_origin_m)
    wx = drive.wheel_x_m
    out = []
    for ob in obstacles:
        lo, hi = obstacle_extent(ob, T, origin)
        touch = np.flatnonzero(wx.max(axis=1) >= lo - reach)
        left = np.flatnonzero(wx.min(axis=1) > hi + reach)
        t_first = float(t[touch[0]]) if touch.size else float(t[-1])
        t_last = float(t[left[0]]) if left.size else float(t[-1])
        sel = slice(int(np.searchsorted(t, t_first - PRE_S)),
                    int(np.searchsorted(t, t_last + TAIL_S)))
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
        air = ([_intervals(results["contact"].contact_lost[sel, i], tw, dt) for i in range(4)]
               if "contact" in results else [[] for _ in range(4)])
        tens = [_intervals(tensile[sel, i], tw, dt) for i in range(4)]
        out.append(Passage(ob, t_first, t_last, tw, {s: bp[s][sel] for s in SOURCES if s in bp},
                           {s: wtd[s][sel] for s in SOURCES if s in wtd}, metrics, air, tens))
    return out
