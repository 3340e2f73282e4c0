"""The operating envelope of the twin: every terrain x speed x vehicle x tire mode.

Each case is a short rollout of the 13-DOF and 3-DOF skidders in bonded and contact
mode; `envelope_row` reduces it to the numbers of docs/engine.md ('Envelope'):
lift-off, tensile fractions, rms ratios with their Welch intervals, peak motions,
airborne time, tip-over.
"""

from __future__ import annotations

import numpy as np

from skidder import analytic
from skidder.analytic import RIDE_CHANNELS
from skidder.bridge.compare import analytic_reference, band_rms_interval, compare
from skidder.bridge.engine import RunSpec, build, simulate
from skidder.bridge.terrain import synthesize

__all__ = ["envelope_row", "envelope_table", "envelope_sweep", "ENVELOPE_TERRAINS",
           "ENVELOPE_SPEEDS_KMH"]


def envelope_row(terrain: str, speed_kmh: float, vehicle: str, results: dict,
                 comparisons: dict) -> dict:
    """One row of the envelope table from a bonded and a contact run of one case.

    results, comparisons : tires mode -> RolloutResult, Comparison. Fractions are of
    the analysed window; findings (peaks, airborne time, tip-over) of the whole run.
    """
    row = {"terrain": terrain, "speed_kmh": speed_kmh, "vehicle": vehicle}
    any_c = next(iter(comparisons.values()))
    row["tensile_linear"] = float(np.max(any_c.tensile_fraction_linear))
    for mode, c in comparisons.items():
        r = results[mode]
        f = r.findings
        row[mode] = {
            "ratio": {k: ch.ratio for k, ch in c.channels.items()},
            "in_band": {k: ch.in_band_fraction for k, ch in c.channels.items()},
            "interval": {k: band_rms_interval(c, k) for k in c.channels},
            "lift_off": float(np.max(c.contact_loss_fraction)),
            "tensile_engine": float(np.max(r.window_stats.tensile_fraction)),
            "peak_pitch_deg": float(np.degrees(f.peak_pitch_rad)),
            "peak_roll_deg": float(np.degrees(f.peak_roll_rad)),
            "airborne_s": float(np.max(f.airborne_s)),
            "all_airborne_s": f.all_airborne_s,
            "rollover": f.as_dict()["rollover"],
            "peak_energy_ratio": f.peak_energy_ratio,
            "finite": bool(np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.tire_force_n))
                           and all(np.isfinite(ch.rms_engine) for ch in c.channels.values())),
        }
    return row


def envelope_table(rows) -> str:
    """Markdown table of envelope rows (`envelope_row`): per terrain, speed and vehicle."""
    head = ("| terrain | km/h | vehicle | lift-off % | linear tensile % | bonded tensile % "
            "| contact/analytic z, θ, φ | bonded/analytic z, θ, φ | bonded in band (min) "
            "| peak pitch / roll ° | airborne s (worst wheel; all four) | tip-over |")
    lines = [head, "|" + "---|" * 12]
    for r in rows:
        c, b = r.get("contact", {}), r.get("bonded", {})
        def ratios(d):
            return "/".join(f"{d['ratio'][k]:.2f}" for k in RIDE_CHANNELS) if d else "-"
        tip = c.get("rollover") if c else None
        lines.append(
            f"| {r['terrain']} | {r['speed_kmh']:g} | {r['vehicle']} "
            f"| {100 * c['lift_off']:.1f} | {100 * r['tensile_linear']:.1f} "
            f"| {100 * b['tensile_engine']:.1f} | {ratios(c)} | {ratios(b)} "
            f"| {min(b['in_band'].values()):.2f} "
            f"| {c['peak_pitch_deg']:.1f} / {c['peak_roll_deg']:.1f} "
            f"| {c['airborne_s']:.1f}; {c['all_airborne_s']:.2f} "
            f"| {'-' if tip is None else tip['axis'] + ' at ' + format(tip['time_s'], '.1f') + ' s'} |")
    return "\n".join(lines)


ENVELOPE_TERRAINS = ("forestry", "pasture", "plowed", "mvee",
                     "iso-A", "iso-B", "iso-C", "iso-D", "iso-E")
ENVELOPE_SPEEDS_KMH = (2.0, 5.0, 10.0, 15.0)


def envelope_sweep(*, terrains=ENVELOPE_TERRAINS, speeds_kmh=ENVELOPE_SPEEDS_KMH,
                   vehicles=("13dof", "3dof"), duration_s: float = 24.0, seed: int = 7,
                   progress=None) -> list[dict]:
    """Both vehicles x both tire modes over terrains x speeds; one `envelope_row` each.

    table3 (13-DOF) and table3-unsuspended (3-DOF), the paper-mean track relation,
    one heightfield per terrain, speed and vehicle (seed ``seed``). Runs of one speed
    and vehicle go through `simulate` together; results are reduced to rows at once
    (a full RolloutResult holds ~0.1 kB per step). Raises what `simulate` raises: a
    numerical failure is an EngineError, never a row.
    """
    rows = []
    for vehicle in vehicles:
        p = analytic.load_params("table3" if vehicle == "13dof" else "table3-unsuspended")
        lin = analytic.model13(p) if vehicle == "13dof" else analytic.model3(p)
        for kmh in speeds_kmh:
            V = kmh / 3.6
            specs, hfs = [], []
            for name in terrains:
                hf = synthesize(analytic.terrain(name), p, speed_mps=V, duration_s=duration_s,
                                seed=seed, track_model="paper-mean")
                for tires in ("bonded", "contact"):
                    specs.append(RunSpec(build(p, vehicle=vehicle, tires=tires, hfield=hf,
                                               speed_mps=V), hf, V, label=f"{name} {tires}"))
                    hfs.append(hf)
            results = simulate(specs, duration_s=duration_s, progress=progress)
            for i, name in enumerate(terrains):
                pair = results[2 * i:2 * i + 2]
                res = dict(zip(("bonded", "contact"), pair))
                ref = analytic_reference(lin, hfs[2 * i], V, pair[0].dt_s)   # both tire modes
                comps = {t: compare(r, ref, budget=False) for t, r in res.items()}
                rows.append(envelope_row(name, kmh, vehicle, res, comps))
            del results
    return rows
