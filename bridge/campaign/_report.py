"""Answers from a campaign table: the validity map, paired design changes, Table 4's spread.

Pure numbers (numpy, scipy.stats); the figures are made from these arrays by
skidder.bridge.display. Intervals are Student-t 95 % intervals of a mean over the
seeds (n - 1 degrees of freedom): the seeds are independent terrain realisations
(`run_seed`), so the runs of one cell are independent draws.
"""

from __future__ import annotations

import json
import math

import numpy as np

from skidder import analytic
from skidder.analytic import RIDE_CHANNELS

from ._spec import run_seed

__all__ = ["campaign_report", "mean_ci", "paired_change", "VALIDITY_THRESHOLD", "TABLE4_DRAWS"]

VALIDITY_THRESHOLD = 0.10   # the linear model "holds" while its band-rms error stays below 10 %
TABLE4_DRAWS = 64           # Eq. 10 draws per cell for the analytic spread (milliseconds each)
CHANNELS = tuple(RIDE_CHANNELS)


def mean_ci(x, level: float = 0.95) -> tuple[float, float, float]:
    """(mean, lo, hi): the Student-t interval of the mean of independent draws ``x``;
    lo, hi NaN for one draw (its spread is unknown: a zero-width interval would claim a
    certainty no single seed has), all NaN for none."""
    from scipy import stats
    x = np.asarray([v for v in x if v is not None and math.isfinite(v)], float)
    if x.size == 0:
        return (math.nan, math.nan, math.nan)
    m = float(x.mean())
    if x.size == 1:
        return (m, math.nan, math.nan)
    h = float(stats.t.ppf(0.5 + level / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
    return (m, m - h, m + h)


def _bounded(ci, lo: float, hi: float = math.inf) -> tuple[float, float, float]:
    """A mean's interval intersected with the range its quantity can take (an |error| is
    >= 0, a fraction in [0, 1]): the t interval of a few skewed draws can reach past it,
    and a bound no value can have says nothing (coverage is kept: the true mean is inside)."""
    m, a, b = ci
    return m, (max(a, lo) if math.isfinite(a) else a), (min(b, hi) if math.isfinite(b) else b)


def _verdict(lo: float, hi: float, threshold: float, n: int) -> tuple[str | None, str | None]:
    """(verdict, why): whether the 95 % interval of the error lies below the threshold,
    above it, or straddles it (the seeds cannot tell); undecided with fewer than two seeds
    (no interval); None for an empty cell."""
    if n == 0:
        return None, "no run"
    if n < 2:
        return "undecided", "1 seed: no interval (a t interval needs 2 or more)"
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return None, "no finite interval"
    if hi < threshold:
        return "holds", None
    if lo >= threshold:
        return "fails", None
    return "undecided", f"the interval straddles {threshold:.0%}: add seeds or lengthen the runs"


def paired_change(design, nominal) -> tuple[float, float, float, int]:
    """Mean relative change design/nominal - 1 over paired draws (the same terrain
    realisation for both), its 95 % interval, and the number of pairs."""
    d = [a / b - 1 for a, b in zip(design, nominal)
         if a is not None and b is not None and math.isfinite(a) and math.isfinite(b) and b != 0]
    m, lo, hi = mean_ci(d)
    return m, lo, hi, len(d)


def _group_key(r):
    return (r["vehicle"], r["params_set"], r["tires"])


def _validity(rows) -> list[dict]:
    ok = [r for r in rows if not r.get("error") and r.get(f"rms_contact_{CHANNELS[0]}") is not None
          and r["design"] == "nominal"]
    groups: dict = {}
    for r in ok:
        groups.setdefault(_group_key(r), []).append(r)
    maps = []
    for (vehicle, pset, tires), rs in sorted(groups.items()):
        speeds = sorted({round(r["speed_kmh"], 9) for r in rs})
        terr = sorted({(r["alpha"], r["beta"], r["terrain"]) for r in rs})
        nt, nv = len(terr), len(speeds)
        cell: dict = {}
        for r in rs:
            ti = terr.index((r["alpha"], r["beta"], r["terrain"]))
            cell.setdefault((ti, speeds.index(round(r["speed_kmh"], 9))), []).append(r)
        out = {"vehicle": vehicle, "params_set": pset, "tires": tires, "speeds_kmh": speeds,
               "terrains": [t[2] for t in terr], "alpha": [t[0] for t in terr],
               "beta": [t[1] for t in terr], "n_seeds": np.zeros((nt, nv), int).tolist(),
               "threshold": VALIDITY_THRESHOLD, "channels": {}, "liftoff": {}}
        n = np.zeros((nt, nv), int)
        for (ti, vi), cs in cell.items():
            n[ti, vi] = len(cs)
        for ch in CHANNELS:
            arr = {k: np.full((nt, nv), np.nan) for k in ("mean", "lo", "hi")}
            bonded = np.full((nt, nv), np.nan)
            for (ti, vi), cs in cell.items():
                errs = [abs(c[f"rms_contact_{ch}"] / c[f"rms_analytic_{ch}"] - 1) for c in cs]
                arr["mean"][ti, vi], arr["lo"][ti, vi], arr["hi"][ti, vi] = _bounded(mean_ci(errs), 0.0)
                b = [abs(c[f"rms_bonded_{ch}"] / c[f"rms_analytic_{ch}"] - 1) for c in cs
                     if c.get(f"rms_bonded_{ch}") is not None]
                bonded[ti, vi] = mean_ci(b)[0]
            verdicts = [[_verdict(arr["lo"][i, j], arr["hi"][i, j], VALIDITY_THRESHOLD, n[i, j])
                         for j in range(nv)] for i in range(nt)]
            out["channels"][ch] = {**{k: v.tolist() for k, v in arr.items()},
                                   "bonded_mean": bonded.tolist(),
                                   "holds": (arr["mean"] < VALIDITY_THRESHOLD).tolist(),
                                   "verdict": [[v for v, _ in row] for row in verdicts],
                                   "why": [[w for _, w in row] for row in verdicts]}
            if "bonded" not in tires.split("+"):
                out["channels"][ch]["bonded_why"] = f"no bonded run (tires {tires})"
        lift = {k: np.full((nt, nv), np.nan) for k in ("mean", "lo", "hi")}
        for (ti, vi), cs in cell.items():
            lift["mean"][ti, vi], lift["lo"][ti, vi], lift["hi"][ti, vi] = _bounded(mean_ci(
                [c["liftoff_contact_max"] for c in cs]), 0.0, 1.0)
        out["liftoff"] = {k: v.tolist() for k, v in lift.items()}
        out["end_stops"] = _end_stops(cell, nt, nv)
        out["n_seeds"] = n.tolist()
        maps.append(out)
    return maps


#: End-stop incidence in the validity map: key -> the row's column. Linear (the seat's
#: Gaussian travel, `_seatcols`) now; the engine's measured impacts per hour where a row
#: has them (the column the engine seat will write; absent or None until then).
END_STOP_COLUMNS = {"linear_fraction": "seat_stop_fraction_analytic",
                    "linear_per_h": "seat_stop_crossings_per_h_analytic",
                    "engine_per_h": "seat_impacts_per_h_contact"}


def _end_stops(cell, nt, nv) -> dict | None:
    """Per cell: the mean over seeds (and 95 % interval) of each `END_STOP_COLUMNS` value;
    None when no run of the map has a seat (rows without the columns: None)."""
    if not any(c.get(END_STOP_COLUMNS["linear_fraction"]) is not None
               for cs in cell.values() for c in cs):
        return None
    out = {}
    for key, col in END_STOP_COLUMNS.items():
        arr = {k: np.full((nt, nv), np.nan) for k in ("mean", "lo", "hi")}
        for (ti, vi), cs in cell.items():
            ci = mean_ci([c.get(col) for c in cs])
            arr["mean"][ti, vi], arr["lo"][ti, vi], arr["hi"][ti, vi] = (
                _bounded(ci, 0.0, 1.0) if key.endswith("fraction") else _bounded(ci, 0.0))
        out[key] = {k: v.tolist() for k, v in arr.items()}
    return out


OBJECTIVES = tuple((kind, ch) for kind in ("weighted", "unweighted") for ch in CHANNELS)


def _col(kind, src, ch):
    return f"{'wrms' if kind == 'weighted' else 'rms'}_{src}_{ch}"


def _designs(rows) -> list[dict]:
    ok = [r for r in rows if not r.get("error")]
    cells: dict = {}
    for r in ok:
        k = _group_key(r) + (r["terrain"], r["alpha"], r["beta"], round(r["speed_kmh"], 9))
        cells.setdefault(k, {}).setdefault(r["design"], {})[r["replicate"]] = r
    out = []
    for (vehicle, pset, tires, terrain, alpha, beta, speed), by_design in sorted(
            cells.items(), key=lambda kv: tuple(map(str, kv[0]))):
        nominal = by_design.get("nominal")
        if nominal is None:
            continue
        for d in sorted(by_design):
            if d == "nominal":
                continue
            reps = sorted(set(by_design[d]) & set(nominal))
            entry = {"design": d, "vehicle": vehicle, "params_set": pset, "tires": tires,
                     "terrain": terrain, "alpha": alpha, "beta": beta, "speed_kmh": speed,
                     "replicates": reps,
                     "design_values": json.loads(by_design[d][reps[0]]["design_values"]) if reps else {},
                     "change": {}}
            for kind, ch in OBJECTIVES:
                e = entry["change"].setdefault(kind, {}).setdefault(ch, {})
                for src in ("analytic", "bonded", "contact"):
                    dv = [by_design[d][r].get(_col(kind, src, ch)) for r in reps]
                    nv = [nominal[r].get(_col(kind, src, ch)) for r in reps]
                    m, lo, hi, npair = paired_change(dv, nv)
                    e[src] = {"mean": m, "lo": lo, "hi": hi, "n": npair}
            out.append(entry)
    return out


def _table4(rows, campaign_seed: int, draws: int) -> list[dict]:
    """Analytic ride rms (`analytic.ride_rms`, exact PSD) over ``draws`` Eq. 10 cross-slope
    draws per (vehicle, parameter set, design, terrain, speed) cell of the campaign; the
    draws' seeds are the campaign's own at that cell (replicates 0..draws-1), so they
    include the realisations the engine drove."""
    from skidder.bridge.scenario import Scenario

    if draws < 2:
        return []
    cells: dict = {}
    for r in rows:
        k = (r["vehicle"], r["params_set"], r["design"], r["terrain"], r["alpha"], r["beta"],
             round(r["speed_kmh"], 9))
        cells.setdefault(k, r)
    out = []
    for k, r in sorted(cells.items(), key=lambda kv: tuple(map(str, kv[0]))):
        s = Scenario.from_json(r["scenario"])
        model, p, psd = s.linear_model(), s.params, s.terrain_psd
        vals = {kind: {ch: [] for ch in CHANNELS} for kind in ("unweighted", "weighted")}
        for j in range(draws):
            seed = run_seed(campaign_seed, (r["coord_terrain"], r["coord_speed"], j))
            inp = analytic.design_inputs(p, psd, s.speed_mps, track_model="paper", seed=seed)
            rr = analytic.ride_rms(model, inp)
            for kind in vals:
                for ch in CHANNELS:
                    vals[kind][ch].append(rr[kind][ch])
        entry = {"vehicle": k[0], "params_set": k[1], "design": k[2], "terrain": k[3],
                 "alpha": k[4], "beta": k[5], "speed_kmh": k[6], "draws": draws, "rms": {}}
        for kind in vals:
            for ch in CHANNELS:
                v = np.asarray(vals[kind][ch])
                entry["rms"].setdefault(kind, {})[ch] = {
                    "mean": float(v.mean()), "std": float(v.std(ddof=1)),
                    "p2_5": float(np.percentile(v, 2.5)), "p97_5": float(np.percentile(v, 97.5)),
                    "values": v.tolist()}
        out.append(entry)
    return out


def _unique(rows) -> tuple[list[dict], int]:
    """Rows without repeats of a run (key, design, parameter set), and how many went."""
    seen, out = set(), []
    for r in rows:
        k = (r.get("key"), r.get("design"), r.get("params_set"))
        if k[0] is not None and k in seen:
            continue
        seen.add(k)
        out.append(r)
    return out, len(rows) - len(out)


def campaign_report(rows: list[dict], *, campaign_seed: int = 0,
                    table4_draws: int = TABLE4_DRAWS) -> dict:
    """The summary of a campaign table (JSON-ready).

    validity_map : per (vehicle, parameter set, tire modes), on the terrain x speed grid of
        the nominal design: the contact run's band-rms error |rms_contact/rms_analytic - 1|
        per channel (mean over seeds and its 95 % interval), the bonded run's, the
        worst tire's lift-off fraction, the end-stop incidence (``end_stops``: the linear
        seat's fraction of time beyond a stop and crossings per hour, the engine's impacts
        per hour where measured; None without a seat), whether the mean error stays below 10 % (``holds``)
        and what the interval says (``verdict``: "holds" wholly below, "fails" wholly at or
        above, "undecided" across it). Intervals of an |error| or a fraction are cut to the
        range the quantity can take ([0, inf), [0, 1])
    designs : per design other than the nominal and per cell, the paired relative change
        design/nominal - 1 over seeds of each objective (weighted and unweighted rms of
        z, theta, phi), from the contact and bonded engine runs and from the analytic
        reference over the same heightfields, with 95 % intervals
    table4_spread : analytic ride rms over Eq. 10 draws per cell (mean, std, 2.5-97.5 %)
    duplicates_dropped : rows that repeated a run (its scenario key, design and parameter
        set) already in the table: dropped, so that a copy is not counted as a seed

    A bound that cannot be had (one seed) is NaN here and null in the JSON files.
    """
    rows, dropped = _unique(rows)
    return {"n_runs": len(rows), "n_errors": sum(1 for r in rows if r.get("error")),
            "duplicates_dropped": dropped,
            "errors": [{"run": r["run"], "error": r["error"]} for r in rows if r.get("error")],
            "validity_map": _validity(rows), "designs": _designs(rows),
            "table4_spread": _table4(rows, campaign_seed, table4_draws),
            "units": {"rms": {"z": "m/s^2", "theta": "rad/s^2", "phi": "rad/s^2"},
                      "errors, changes and fractions": "relative, 0-1",
                      "speed_kmh": "km/h", "alpha": "m^3 (n in cycles/m)"},
            "intervals": "Student-t 95 % of the mean over seeds (paired over seeds for designs); "
                         "those of |errors| and fractions cut to [0, inf) and [0, 1]; none "
                         "(null) from one seed"}
