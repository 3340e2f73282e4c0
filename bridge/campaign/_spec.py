"""A campaign file: the axes of many rollouts, expanded to one `Scenario` per run.

A campaign names its axes in TOML (docs/campaigns.md): terrains (presets, ISO 8608
classes, or alpha/beta tables), speeds, seeds (a count or a list of replicate
numbers), parameter sets, designs (named overrides, or the nominal, compromise and
Pareto points of an ``optimize.json``), vehicles, tire modes, duration; as a full
grid, or as a sampled design over speed and roughness ranges.

Seeds: a run's terrain seed is drawn from
``numpy.random.SeedSequence(entropy=campaign_seed, spawn_key=coords)`` where
``coords`` are the run's terrain, speed and replicate coordinates. It does not depend
on the run's place in the list, on the worker that runs it, or on the design, the
parameter set, the vehicle or the tire mode: two designs at the same coordinates
drive the same terrain realisation, so their difference is paired.
"""

from __future__ import annotations

import difflib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from skidder import analytic
from skidder.analytic import SkidderError
from skidder.bridge.scenario import (DEFAULT_DT_S, MAX_DT_S, MAX_DURATION_S, MAX_SPEED_KMH,
                                     MIN_DURATION_S, TIRE_MODES, VEHICLES, Scenario, ScenarioError)

__all__ = ["CampaignError", "CampaignSpec", "CampaignRun", "load_spec", "run_seed",
           "SAMPLE_STREAM"]

# spawn_key of the stream that draws a sampled design's points (distinct from every
# grid coordinate, which has three entries)
SAMPLE_STREAM = (2**32 - 1,)
# the flat lead-in, the roughness ramp and the settling before the analysed window
# (bridge.terrain: 10 s + 10 s + the wheelbase's travel; measured 23.7 s at 5 km/h)
EST_LEAD_IN_S = 24.0
TOP_KEYS = {"campaign", "terrains", "designs", "sample"}
CAMPAIGN_KEYS = {"name", "seed", "duration_s", "dt_s", "speeds_kmh", "seeds", "vehicles", "tires",
                 "params", "track_model", "est_steps_per_s"}
DESIGN_FIELDS = ("ky", "kz", "kt", "cz")


class CampaignError(SkidderError):
    """A campaign file's value is invalid; the message names the field."""


@dataclass(frozen=True)
class CampaignRun:
    """One run of a campaign: where it sits on the axes and the Scenario it is.

    index : place in the expanded list (the table's order)
    coords : (terrain, speed, replicate) coordinates that seed it
    design : design label ("nominal", "compromise", "front-3", or a user's name)
    params_set : the parameter set's name
    """

    index: int
    coords: tuple
    replicate: int
    design: str
    params_set: str
    design_values: tuple
    scenario: Scenario


@dataclass(frozen=True)
class CampaignSpec:
    """A parsed campaign file (see `load_spec`); `runs()` expands it."""

    name: str
    seed: int
    duration_s: float
    dt_s: float
    terrains: tuple          # ((label, TerrainPSD), ...)
    speeds_kmh: tuple
    replicates: tuple
    vehicles: tuple
    tires: tuple             # tuple of tire-mode tuples
    params: tuple            # ((label, Params | None), ...); None: the vehicle's shipped set
    designs: tuple           # ((label, ((field, value), ...)), ...)
    track_model: str = "paper"
    sample: dict | None = None
    est_steps_per_s: float = 20e3
    source: dict = field(default_factory=dict, compare=False)

    def runs(self) -> list[CampaignRun]:
        """Every run, in a fixed order: vehicles, parameter sets, designs, tire modes,
        then the (terrain, speed) points, then replicates."""
        points = self._points()
        out = []
        for vehicle in self.vehicles:
            for pname, params in self.params:
                base = params if params is not None else analytic.load_params(
                    "table3" if vehicle == "13dof" else "table3-unsuspended")
                for dname, values in self.designs:
                    p = base.replace(**dict(values)) if values else base
                    for tires in self.tires:
                        for (ti, vi), psd, speed_kmh in points:
                            for r in self.replicates:
                                coords = (ti, vi, r)
                                try:
                                    sc = Scenario.create(
                                        p, vehicle=vehicle, terrain=psd, speed_mps=speed_kmh / 3.6,
                                        duration_s=self.duration_s, dt_s=self.dt_s,
                                        seed=run_seed(self.seed, coords),
                                        track_model=self.track_model, tires=tires)
                                except ScenarioError as exc:
                                    raise CampaignError(f"run {len(out)} ({dname}, {vehicle}): "
                                                        f"{exc}") from None
                                out.append(CampaignRun(len(out), coords, r, dname, pname,
                                                       tuple(values), sc))
        return out

    def _points(self):
        """((terrain coord, speed coord), TerrainPSD, speed km/h) of the grid or the sample."""
        if self.sample is None:
            return [((ti, vi), psd, v) for ti, (_, psd) in enumerate(self.terrains)
                    for vi, v in enumerate(self.speeds_kmh)]
        from scipy.stats import qmc
        s = self.sample
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=SAMPLE_STREAM))
        u = qmc.LatinHypercube(d=2, rng=rng).random(s["n"])
        (v0, v1), (a0, a1) = s["speed_kmh"], s["alpha"]
        speeds = v0 + u[:, 0] * (v1 - v0)
        alphas = 10 ** (math.log10(a0) + u[:, 1] * (math.log10(a1) - math.log10(a0)))
        # a sampled point is its own terrain and speed coordinate: (i, i)
        return [((i, i), analytic.TerrainPSD(float(a), s["beta"], f"sample-{i}"), float(v))
                for i, (v, a) in enumerate(zip(speeds, alphas))]

    def estimate_s(self, n_workers: int) -> float:
        """Rough wall time, s: simulated steps (lead-in included) over the measured
        engine rate of one single-threaded worker, spread over ``n_workers``."""
        total = 0.0
        for r in self.runs():
            steps = (r.scenario.duration_s + EST_LEAD_IN_S) / r.scenario.dt_s * len(r.scenario.tires)
            total += steps * (1.0 if r.scenario.vehicle == "13dof" else 0.6)
        return total / self.est_steps_per_s / max(1, n_workers)


def run_seed(campaign_seed: int, coords) -> int:
    """The terrain seed of the run at ``coords`` (non-negative ints), 63 bits.

    ``SeedSequence(entropy=campaign_seed, spawn_key=coords)``: independent streams
    for distinct coordinates, whatever order the runs are made in.
    """
    ss = np.random.SeedSequence(entropy=int(campaign_seed), spawn_key=tuple(int(c) for c in coords))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


# ----------------------------------------------------------------------------- parsing
def _fail(name, value, expected):
    raise CampaignError(f"{name}: {value!r}; expected {expected}")


def _unknown_key(prefix, key, value, known, what="one of"):
    close = difflib.get_close_matches(key, sorted(known), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    _fail(f"{prefix}{key}", value, f"{what} " + ", ".join(sorted(known)) + hint)


def _number(name, v, *, lo=None, hi=None, positive=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        _fail(name, v, "a finite number")
    if (positive and v <= 0) or (lo is not None and v < lo) or (hi is not None and v > hi):
        bounds = (["> 0"] if positive else []) + ([f">= {lo:g}"] if lo is not None else []) \
            + ([f"<= {hi:g}"] if hi is not None else [])
        _fail(name, v, "a number " + " and ".join(bounds))
    return float(v)


def _list(name, v):
    if not isinstance(v, list) or not v:
        _fail(name, v, "a non-empty list")
    return v


def _terrain(name, t):
    if isinstance(t, str):
        try:
            return t, analytic.terrain(t)
        except SkidderError as exc:
            raise CampaignError(f"{name}: {exc}") from None
    if isinstance(t, dict):
        unknown = sorted(set(t) - {"name", "alpha", "beta"})
        if unknown:
            _fail(f"{name}.{unknown[0]}", t[unknown[0]], "only name, alpha, beta")
        if "alpha" not in t or "beta" not in t:
            _fail(name, t, "a table with alpha (m³) and beta")
        a = _number(f"{name}.alpha", t["alpha"], positive=True)
        b = _number(f"{name}.beta", t["beta"])
        label = t.get("name", f"alpha={a:.3g},beta={b:.4g}")
        if not isinstance(label, str):
            _fail(f"{name}.name", label, "a string")
        return label, analytic.TerrainPSD(a, b, label)
    _fail(name, t, "a preset or ISO 8608 name, or a table {alpha, beta}")


def _designs(d, base_dir: Path):
    """((label, ((field, value), ...)), ...); the nominal first."""
    if d is None:
        return (("nominal", ()),)
    if not isinstance(d, dict):
        _fail("designs", d, "a table")
    out = {"nominal": ()}
    opt = d.get("optimize")
    if opt is not None:
        if not isinstance(opt, str):
            _fail("designs.optimize", opt, "the path of an optimize.json")
        path = (base_dir / opt) if not Path(opt).is_absolute() else Path(opt)
        try:
            o = json.loads(path.read_text())
            nominal = o["nominal"]["design"]
            out["nominal"] = tuple((k, float(nominal[k])) for k in sorted(nominal))
            out["compromise"] = tuple((k, float(v)) for k, v in sorted(o["optimum"]["design"].items()))
            pick = d.get("front", "all")
            front = o.get("front", [])
            idx = range(len(front)) if pick == "all" else pick
            if not isinstance(idx, (range, list)) or not all(
                    isinstance(i, int) and 0 <= i < len(front) for i in idx):
                _fail("designs.front", pick, f"'all' or a list of indices within 0..{len(front) - 1}")
            for i in idx:
                out[f"front-{i}"] = tuple((k, float(v)) for k, v in sorted(front[i]["design"].items()))
        except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
            raise CampaignError(f"designs.optimize: {str(path)!r} is not a readable optimize.json "
                                f"({type(exc).__name__}: {exc})") from None
    for label, values in d.items():
        if label in ("optimize", "front"):
            continue
        if not isinstance(values, dict) or not values:
            _fail(f"designs.{label}", values, "a table of parameter values, e.g. {kz = 1.5e5}")
        for k, v in values.items():
            if k not in analytic.FIELDS:
                _fail(f"designs.{label}.{k}", v, "a field of analytic.Params")
            _number(f"designs.{label}.{k}", v)
        out[label] = tuple((k, float(v)) for k, v in sorted(values.items()))
    return tuple(out.items())


def load_spec(path: str | Path) -> CampaignSpec:
    """Read and check a campaign file (TOML). `CampaignError` names the bad field."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except OSError as exc:
        raise CampaignError(f"spec: cannot read {str(path)!r} ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"spec: {str(path)!r} is not TOML ({exc})") from None
    return spec_from_dict(raw, base_dir=path.parent)


def spec_from_dict(raw: dict, *, base_dir: Path = Path(".")) -> CampaignSpec:
    """A `CampaignSpec` from the parsed TOML tables."""
    unknown = sorted(set(raw) - TOP_KEYS)
    if unknown:
        _unknown_key("", unknown[0], raw[unknown[0]], TOP_KEYS, "one of the keys")
    c = raw.get("campaign")
    if not isinstance(c, dict):
        _fail("campaign", c, "a [campaign] table")
    unknown = sorted(set(c) - CAMPAIGN_KEYS)
    if unknown:
        _unknown_key("campaign.", unknown[0], c[unknown[0]], CAMPAIGN_KEYS)
    name = c.get("name", "campaign")
    if not isinstance(name, str) or not name:
        _fail("campaign.name", name, "a non-empty string")
    seed = c.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        _fail("campaign.seed", seed, "an integer >= 0")
    duration = _number("campaign.duration_s", c.get("duration_s", 300.0), lo=MIN_DURATION_S,
                       hi=MAX_DURATION_S)
    dt = _number("campaign.dt_s", c.get("dt_s", DEFAULT_DT_S), positive=True)
    if dt > MAX_DT_S:
        _fail("campaign.dt_s", dt, f"a step in (0, {MAX_DT_S:g}] s")
    seeds = c.get("seeds", 1)
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        if seeds < 1:
            _fail("campaign.seeds", seeds, "a count >= 1 or a list of replicate numbers")
        replicates = tuple(range(seeds))
    else:
        seeds = _list("campaign.seeds", seeds)
        if not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds) \
                or len(set(seeds)) != len(seeds):
            _fail("campaign.seeds", seeds, "distinct integers >= 0")
        replicates = tuple(seeds)
    vehicles = tuple(_list("campaign.vehicles", c.get("vehicles", ["13dof"])))
    for v in vehicles:
        if v not in VEHICLES:
            _fail("campaign.vehicles", v, "one of " + ", ".join(VEHICLES))
    tires = []
    for t in _list("campaign.tires", c.get("tires", ["both"])):
        if t == "both":
            tires.append(TIRE_MODES)
        elif t in TIRE_MODES:
            tires.append((t,))
        else:
            _fail("campaign.tires", t, "bonded, contact or both")
    params = c.get("params", [None])
    params = params if isinstance(params, list) else [params]
    psets = []
    for p in params:
        if p is None:
            psets.append(("shipped", None))
            continue
        if not isinstance(p, str):
            _fail("campaign.params", p, "a shipped set name or a TOML path")
        q = base_dir / p if p.endswith(".toml") and not Path(p).is_absolute() else p
        try:
            psets.append((p, analytic.load_params(q)))
        except SkidderError as exc:
            raise CampaignError(f"campaign.params: {exc}") from None
    track = c.get("track_model", "paper")
    if track not in analytic.TRACK_MODELS:
        _fail("campaign.track_model", track, "one of " + ", ".join(analytic.TRACK_MODELS))
    est = _number("campaign.est_steps_per_s", c.get("est_steps_per_s", 20e3), positive=True)
    sample = raw.get("sample")
    if sample is None:
        speeds = tuple(_number("campaign.speeds_kmh", v, positive=True, hi=MAX_SPEED_KMH)
                       for v in _list("campaign.speeds_kmh", c.get("speeds_kmh", [5.0])))
        terrains = tuple(_terrain(f"terrains[{i}]", t)
                         for i, t in enumerate(_list("terrains", raw.get("terrains", ["forestry"]))))
        labels = [t[0] for t in terrains]
        if len(set(labels)) != len(labels):
            _fail("terrains", labels, "distinct terrains")
    else:
        if not isinstance(sample, dict):
            _fail("sample", sample, "a table {n, speed_kmh = [lo, hi], alpha = [lo, hi], beta}")
        n = sample.get("n")
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            _fail("sample.n", n, "an integer >= 1")
        rng = {}
        for k in ("speed_kmh", "alpha"):
            r = sample.get(k)
            if not (isinstance(r, list) and len(r) == 2):
                _fail(f"sample.{k}", r, "[lo, hi]")
            lo, hi = (_number(f"sample.{k}", x, positive=True,
                              hi=MAX_SPEED_KMH if k == "speed_kmh" else None) for x in r)
            if not lo <= hi:
                _fail(f"sample.{k}", r, "lo <= hi")
            rng[k] = (lo, hi)
        sample = {"n": n, **rng, "beta": _number("sample.beta", sample.get("beta", 1.7528))}
        speeds, terrains = (), ()
    return CampaignSpec(name=name, seed=seed, duration_s=duration, dt_s=dt, terrains=terrains,
                        speeds_kmh=speeds, replicates=replicates, vehicles=vehicles,
                        tires=tuple(tires), params=tuple(psets),
                        designs=_designs(raw.get("designs"), base_dir), track_model=track,
                        sample=sample, est_steps_per_s=est, source=raw)
