"""The paper's eigenfrequencies, Table 4 and Table 5's trends against ours.

`build_report` makes docs/reproduction.md (markdown) and its numbers: every number
in it is computed here (``skidder reproduce``).
"""

from __future__ import annotations

import numpy as np

from skidder import analytic

optimize = analytic.LazyModule("scipy.optimize")     # at first use: not with the package

__all__ = ["build_report", "sprung_modes", "calibrate_tire_damping", "variants", "PAPER_FREQ",
           "PAPER_T4", "MEASURED_T4"]

PAPER_FREQ = {"bounce (z_s)": 2.0, "pitch (theta_s)": 1.1, "roll (phi_s)": 0.9}
PAPER_T4 = {"unweighted": {"z": 1.28, "theta": 0.77, "phi": 1.71},
            "weighted": {"z": 0.98, "theta": 0.41, "phi": 0.49}}
MEASURED_T4 = {"unweighted": {"z": 1.00, "theta": 0.82, "phi": 2.00},
               "weighted": {"z": 0.62, "theta": 0.43, "phi": 0.44}}
SPEED = 5 / 3.6
FREQ = np.arange(0.1, 30.0 + 0.005, 0.01)
N_SEEDS = 20


def _rms(p: analytic.Params, track_model="paper-mean", seed=0) -> dict:
    psd = analytic.terrain("forestry")
    if track_model.endswith(":rad"):      # G per rad/m -> per cycles/m: G_n = 2 pi G_Omega(2 pi n)
        track_model = track_model[:-4]
        psd = analytic.TerrainPSD(psd.alpha * (2 * np.pi) ** (1 - psd.beta), psd.beta, "forestry/rad")
    wi = analytic.wheel_input(FREQ, psd, SPEED, wheelbase_m=p.WB,
                              half_track_m=p.T, track_model=track_model, seed=seed)
    return analytic.ride_rms(analytic.model13(p), wi)


def sprung_modes(p: analytic.Params) -> dict[str, float]:
    """Frequencies of the modes with the largest energy share of z_s, theta_s, phi_s."""
    ms = analytic.modes(analytic.model13(p))
    out = {}
    for label, coord in (("bounce (z_s)", "z_s"), ("pitch (theta_s)", "theta_s"),
                         ("roll (phi_s)", "phi_s"), ("sway (y_s)", "y_s")):
        j = analytic.COORDS13.index(coord)
        best = max(ms, key=lambda m: m.energy[j])
        out[label] = best.freq_hz
    return out


SWAY = "sway (y_s)"


def _flat(r: dict) -> np.ndarray:
    return np.array([r[k][c] for k in ("unweighted", "weighted") for c in ("z", "theta", "phi")])


def calibrate_tire_damping(p: analytic.Params) -> float:
    """The C_T that brings the six Table 4 values closest (least squares in log ratio)."""
    target = _flat(PAPER_T4)

    def cost(log_ct):
        return float(np.sum(np.log(_flat(_rms(p.replace(CT=float(np.exp(log_ct))))) / target) ** 2))

    res = optimize.minimize_scalar(cost, bounds=(np.log(p.CT), np.log(20 * p.CT)),
                                   method="bounded", options={"xatol": 1e-3})
    return float(np.exp(res.x))


def variants(base: analytic.Params) -> list[tuple[str, str, analytic.Params, str]]:
    """(label, what it tests, params, track model)."""
    behind = base.replace(lx=-base.lx)
    ct_cal = calibrate_tire_damping(behind)
    return [
        ("printed", "Table 3 as read in table3.toml; paper-mean track model", base, "paper-mean"),
        ("isotropic tracks", "left/right coherence of an isotropic surface instead of Eq. (10)",
         base, "isotropic"),
        ("seat behind cg", "l_x = -0.291 m: the other sign of Eq. (16)", behind, "paper-mean"),
        ("T full track", "T = 0.905 m as the moment arm (1.81 m as the full track)",
         base.replace(T=base.T / 2), "paper-mean"),
        ("terrain per rad/m", "G(Omega) of Eq. (17) read per rad/m: alpha x (2 pi)^(1 - beta) per "
         "cycles/m", base, "paper-mean:rad"),
        ("m_s total", "m_s = 8016 kg as the whole vehicle: sprung 6430.8 kg",
         base.replace(ms=base.ms - base.mur - base.m3 - base.m4), "paper-mean"),
        ("links 0.35 kg m2", "I_3 = I_4 = 3500 kg cm^2 = 0.35 kg m^2",
         base.replace(I3=0.35, I4=0.35), "paper-mean"),
        (f"calibrated C_T = {ct_cal:.0f}",
         f"seat behind cg and tire damping fitted to Table 4 ({ct_cal / base.CT:.2f} x printed) "
         "- CALIBRATED, not the printed data", behind.replace(CT=ct_cal), "paper-mean"),
    ]


def _pct(ours, paper):
    return 100.0 * (ours / paper - 1.0)


def _findings(v: dict, paper: np.ndarray, lo: np.ndarray, hi: np.ndarray,
              modes_hz: dict) -> list[str]:
    """What the table shows, with its numbers (z, theta, phi unweighted first)."""
    d = {k: _pct(x, paper) for k, x in v.items()}
    pr, rad, cal = d["printed"], d["terrain per rad/m"], d["calibrated"]
    spread = 100 * (hi - lo) / (hi + lo)
    return [
        "", "## Findings", "",
        f"1. **Frequencies agree; the roll does not exist as printed.** Bounce "
        f"({modes_hz['bounce (z_s)']:.2f} Hz) and pitch ({modes_hz['pitch (theta_s)']:.2f} Hz) "
        f"are within a few per cent of 2 and 1.1 Hz. No sprung roll mode lies near 0.9 Hz: the "
        f"roll-dominated mode is at {modes_hz['roll (phi_s)']:.2f} Hz, and the lowest "
        f"roll-carrying mode is the sway ({modes_hz[SWAY]:.2f} Hz).",
        f"2. **Roll rms is right, vertical and pitch are about twice too high** with the printed "
        f"data: z {pr[0]:+.0f} %, theta {pr[1]:+.0f} %, phi {pr[2]:+.0f} % (unweighted).",
        f"3. **The input level cannot be the cause.** The model is linear, so every rms scales "
        f"with sqrt(alpha): any terrain normalisation (one- vs two-sided, per rad/m instead of "
        f"per cycles/m) moves all six values together. Read per rad/m, z and theta come within "
        f"{rad[0]:+.0f} % and {rad[1]:+.0f} %, but roll falls to {rad[2]:+.0f} %. The "
        f"cross-slope model (Eq. 10 draws, their expectation, an isotropic surface) changes "
        f"nothing beyond the seed scatter of the draws, about +/-{spread[:3].max():.0f} %.",
        "4. **No reading of an open value fixes both z and theta.** The seat position (the sign "
        "of l_x in Eq. 16) changes z only; T, m_s and the link inertia change roll or move z "
        "and theta the wrong way (rows above).",
        f"5. **The vertical response needs more damping than Table 3 prints.** The sprung "
        f"bounce and pitch modes (zeta ~ 0.035 and 0.06 with C_T = 1935 N s/m) carry most of "
        f"the response. With the seat behind the cg and C_T fitted ({cal[0]:+.0f} %, "
        f"{cal[1]:+.0f} %, {cal[2]:+.0f} % unweighted; {cal[3]:+.0f} %, {cal[4]:+.0f} %, "
        f"{cal[5]:+.0f} % weighted), four of six values fall within 10 %; pitch stays high. "
        "This is a calibration, not the printed data, and is labelled so. Conclusion: the "
        "printed Table 3 cannot give Table 4's vertical and pitch values under any reading "
        "tried here; the paper's model must have had substantially more tire (or "
        "bounce/pitch) damping than printed.",
    ]


def _table5_section(sets: dict) -> list[str]:
    """Table 5's trend signs, ours against the paper's (issue 6), for each parameter set."""
    sign = {-1: "-", 0: "0", 1: "+"}
    md = ["", "## Table 5: trend signs of the one-at-a-time +/-50 % variations", "",
          "Sign of (value at +50 %) - (value at -50 %) per column; 0 where the change is "
          "below the paper's print resolution (0.01). Paper / ours.", ""]
    for label, p in sets.items():
        inputs = analytic.design_inputs(p, analytic.terrain("forestry"), SPEED)
        cmp = analytic.compare_table5(analytic.one_at_a_time(p, inputs))
        md += [f"**{label}**: {cmp['agree']}/{cmp['total']} cells agree; "
               f"{cmp['agree_nonzero']}/{cmp['total_nonzero']} of those where the paper shows "
               "a trend.", "",
               "| parameter | " + " | ".join(cmp["columns"]) + " |",
               "|---|" + "---|" * len(cmp["columns"])]
        for name, d in cmp["parameters"].items():
            md.append(f"| {name} | " + " | ".join(
                f"{sign[a]} / {sign[b]}{'' if ok else ' **x**'}"
                for a, b, ok in zip(d["paper"], d["ours"], d["agree"])) + " |")
        md.append("")
    return md


def build_report(base_name="table3") -> tuple[str, dict]:
    """The markdown report and the same numbers as a dict."""
    base = analytic.load_params(base_name)
    rows = []
    variants_by_label = {}
    for label, what, p, tm in variants(base):
        variants_by_label[label.split(" C_T")[0]] = p
        rows.append({"label": label, "what": what, "track_model": tm,
                     "rms": _rms(p, tm), "modes_hz": sprung_modes(p),
                     "changes": {k: v for k, v in p.as_dict().items() if v != getattr(base, k)}})
    seeds = [_flat(_rms(base, "paper", s)) for s in range(N_SEEDS)]
    lo, hi = np.min(seeds, axis=0), np.max(seeds, axis=0)

    md = ["# Reproduction of the paper's model results",
          "",
          f"Generated by `skidder reproduce` from parameter set `{base_name}`; do not edit by hand.",
          "Forestry terrain G(n) = 1e-4 n^-1.7528 (Eq. 17), 5 km/h, 13-DOF model, rms over",
          "0.5-20 Hz from PSDs on a 0.01 Hz grid; z at the seat base (Wk), theta and phi of the",
          "sprung mass (We). Deviation = ours / paper - 1. Readings and their physics:",
          "docs/model.md.", "",
          "## Sprung-mass natural frequencies (Hz)", "",
          "| variant | " + " | ".join(PAPER_FREQ) + f" | {SWAY} |",
          "|---|" + "---|" * (len(PAPER_FREQ) + 1),
          "| paper (Sec. 5.1) | " + " | ".join(f"{v:.2f}" for v in PAPER_FREQ.values()) + " | - |"]
    for r in rows:
        md.append(f"| {r['label']} | " + " | ".join(
            f"{r['modes_hz'][k]:.2f} ({_pct(r['modes_hz'][k], v):+.0f} %)"
            for k, v in PAPER_FREQ.items()) + f" | {r['modes_hz'][SWAY]:.2f} |")
    md += ["", "Each column is the mode with the largest energy share of that coordinate. The",
           "paper's 0.9 Hz roll is nearest to the coupled sway mode (lateral y_s with some roll),",
           "not to the sprung roll mode proper.", "",
           "## Table 4: rms accelerations (m/s², rad/s²)", "",
           "z is the cab floor under the seat (the paper's Eq. 6, accelerometer 4), not the",
           "seat-occupant interface: the paper has no seat (docs/seat.md gives the interface).", "",
           "| variant | z | theta | phi | z_w | theta_w | phi_w | within 10 % |",
           "|---|---|---|---|---|---|---|---|"]
    paper = _flat(PAPER_T4)
    md.append("| paper model (Table 4) | " + " | ".join(f"{v:.2f}" for v in paper) + " | |")
    md.append("| measured (Table 4) | " + " | ".join(f"{v:.2f}" for v in _flat(MEASURED_T4)) + " | |")
    for r in rows:
        v = _flat(r["rms"])
        dev = _pct(v, paper)
        md.append(f"| {r['label']} | " + " | ".join(
            f"{x:.2f} ({d:+.0f} %)" for x, d in zip(v, dev)) +
            f" | {int(np.sum(np.abs(dev) <= 10))}/6 |")
    md.append(f"| printed, Eq. (10) draws, {N_SEEDS} seeds (min-max) | " + " | ".join(
        f"{a:.2f}-{b:.2f}" for a, b in zip(lo, hi)) + " | |")
    md += _findings({r["label"].split(" C_T")[0]: _flat(r["rms"]) for r in rows}, paper, lo, hi,
                    rows[0]["modes_hz"])
    md += _table5_section({"printed": base, "calibrated": variants_by_label["calibrated"]})
    md += ["", "## Variants", ""]
    for r in rows:
        ch = ", ".join(f"{k} = {v:.6g}" for k, v in r["changes"].items()) or "none"
        md.append(f"- **{r['label']}**: {r['what']} (changed: {ch}).")
    md.append("")
    data = {"paper": {"modes_hz": PAPER_FREQ, "table4": PAPER_T4}, "variants": rows,
            "seed_spread": {"min": lo, "max": hi, "n_seeds": N_SEEDS}}
    return "\n".join(md), data
