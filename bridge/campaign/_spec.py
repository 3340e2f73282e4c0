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
import functools
import json
import math
import os
import stat
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from skidder import analytic
from skidder.analytic import QUOTE_MAX, SkidderError, quoted
from skidder.bridge.scenario import (DEFAULT_DT_S, MAX_DT_S, MAX_DURATION_S, MAX_SPEED_KMH,
                                     MIN_DURATION_S, TIRE_MODES, VEHICLES, Scenario, ScenarioError)

__all__ = ["CampaignError", "CampaignSpec", "CampaignRun", "load_spec", "spec_from_dict", "run_seed",
           "SAMPLE_STREAM", "MAX_RUNS", "MAX_SPEC_BYTES", "MAX_NAME_CHARS",
           "RESERVED_DESIGNS"]

# spawn_key of the stream that draws a sampled design's points (distinct from every
# grid coordinate, which has three entries)
SAMPLE_STREAM = (2**32 - 1,)
# the flat lead-in, the roughness ramp and the settling before the analysed window
# (bridge.terrain: 10 s + 10 s + the wheelbase's travel; measured 23.7 s at 5 km/h)
EST_LEAD_IN_S = 24.0
TOP_KEYS = {"campaign", "terrains", "designs", "sample"}
CAMPAIGN_KEYS = {"name", "seed", "duration_s", "dt_s", "speeds_kmh", "seeds", "vehicles", "tires",
                 "params", "track_model", "est_steps_per_s"}
SAMPLE_KEYS = {"n", "speed_kmh", "alpha", "beta"}
DESIGN_FIELDS = ("ky", "kz", "kt", "cz")
# the 13-DOF vehicle's rear axle, links and torsio-elastic suspension: the 3-DOF vehicle has
# these fields (inherited from its base set) but no part they act on, so a design changing
# them would rerun the same vehicle under another name
SUSPENSION_FIELDS = ("mur", "Ir", "m3", "m4", "I3", "I4", "kz", "ky", "kt", "cz", "cy", "ct",
                     "h", "h1", "L0", "L1")
RESERVED_DESIGNS = ("nominal", "compromise", "front-N")
# Counted from the axis lengths before anything is expanded: expanding takes ~0.15 ms a
# run (15 s at the cap), and 10^5 rollouts of at least 16 s are days of a large cluster
MAX_RUNS = 100_000
MAX_SPEC_BYTES = 1 << 20        # a campaign file is a few hundred bytes
MAX_SPEC_DEPTH = 16             # tables and lists within each other (a spec needs 4)
MAX_NAME_CHARS = 64             # the name is a folder name: campaign-<name>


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
                                        track_model=self.track_model, tires=tires,
                                        terrain_file=getattr(psd, "path", None) or None)
                                    if sc.terrain_file:
                                        _check_file_run(sc)
                                except SkidderError as exc:
                                    raise CampaignError(f"run {len(out)} ({_key(dname)}, {vehicle}): "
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

    @property
    def n_points(self) -> int:
        """(terrain, speed) points: the grid's or the sample's."""
        return self.sample["n"] if self.sample is not None else len(self.terrains) * len(self.speeds_kmh)

    @property
    def n_runs(self) -> int:
        """Runs, counted from the axis lengths (nothing is expanded)."""
        return (len(self.vehicles) * len(self.params) * len(self.designs) * len(self.tires)
                * self.n_points * len(self.replicates))

    def n_distinct(self) -> int:
        """Distinct scenarios (`Scenario.key`) among the runs, without expanding them: runs
        that differ only in their label (a design equal to the nominal) are one scenario."""
        combos = 0
        for vehicle in self.vehicles:
            seen = set()
            for pname, params in self.params:
                base = params if params is not None else analytic.load_params(
                    "table3" if vehicle == "13dof" else "table3-unsuspended")
                for _, values in self.designs:
                    p = base.replace(**dict(values)) if values else base
                    seen.add((p.name, tuple(getattr(p, f) for f in analytic.FIELDS)))
            combos += len(seen)
        return combos * len(self.tires) * self.n_points * len(self.replicates)

    def estimate_s(self, n_workers: int) -> float:
        """Rough wall time, s: simulated steps (lead-in included) over the measured
        engine rate of one single-threaded worker, spread over ``n_workers``. From the
        axis lengths: nothing is expanded."""
        steps = (self.duration_s + EST_LEAD_IN_S) / self.dt_s * sum(len(t) for t in self.tires)
        per_vehicle = len(self.params) * len(self.designs) * self.n_points * len(self.replicates)
        total = sum(steps * per_vehicle * (1.0 if v == "13dof" else 0.6) for v in self.vehicles)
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
    raise CampaignError(f"{name}: {quoted(value)}; expected {expected}")


def _distinct(name, values, label=repr, *, shown=None):
    """Refuse a list that holds a value twice, naming the first repeated one."""
    seen = set()
    for v in values:
        if v in seen:
            _fail(name, values if shown is None else shown,
                  f"each value once ({quoted(label(v), 40)} twice)")
        seen.add(v)


def _unknown_key(prefix, key, value, known, what="one of", *, listed=True):
    close = difflib.get_close_matches(key[:QUOTE_MAX], sorted(known), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    _fail(f"{prefix}{_key(key)}", value,
          what + (" " + ", ".join(sorted(known)) if listed else "") + hint)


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


@dataclass(frozen=True)
class _FileTerrain(analytic.TerrainPSD):
    """A campaign's terrain file: its own fit (alpha, beta, for the table) and its path,
    which the runs' scenarios drive (`Scenario.terrain_file`)."""

    path: str = ""


FILE_SUFFIXES = (".crg", ".csv")


def _file_terrain(name, t: str, base_dir: Path) -> tuple:
    """A terrain file named in a spec (relative to the spec's folder): its label and a
    `_FileTerrain` with its fit, read at table3's half-track (the runs read it at their own)."""
    from skidder.bridge.studies import file_fit_psd
    p = Path(t).expanduser()
    p = p if p.is_absolute() else base_dir / p
    try:
        fit = file_fit_psd(_profile(str(p), analytic.load_params("table3").T))
        return t, _FileTerrain(fit.alpha, fit.beta, "file", path=str(p.resolve()))
    except SkidderError as exc:
        raise CampaignError(f"{name}: {exc}") from None


def _terrain(name, t, base_dir: Path = Path(".")):
    if isinstance(t, str) and Path(t).suffix.lower() in FILE_SUFFIXES:
        return _file_terrain(name, t, base_dir)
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
    _fail(name, t, "a preset or ISO 8608 name, a terrain file (.crg, .csv; relative to the "
          "spec), or a table {alpha, beta}")


def _check_file_run(s: Scenario) -> None:
    """A run over a terrain file: long enough for it (`terrain.check_file_length`), before
    any work."""
    from skidder.bridge.studies import check_terrain_file
    check_terrain_file(_profile(s.terrain_file, s.params.T), s.params,
                       speed_mps=s.speed_mps, duration_s=s.duration_s)


@functools.lru_cache(maxsize=8)
def _profile(path: str, half_track_m: float):
    """A terrain file's tracks, read once for all the runs of a spec that drive it."""
    from skidder.bridge.studies import read_terrain_file
    return read_terrain_file(path, half_track_m)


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
        quoted_path = quoted(str(path))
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
            raise CampaignError(f"designs.optimize: {quoted_path} is not a readable optimize.json "
                                f"({type(exc).__name__}: {quoted(str(exc))[1:-1]})") from None
    elif "front" in d:
        _fail("designs.front", d["front"], "it only beside designs.optimize (it picks that "
              "optimize.json's Pareto points)")
    for label, values in d.items():
        if label in ("optimize", "front"):
            continue
        where = f"designs.{_key(label)}"
        if not isinstance(values, dict) or not values:
            close = difflib.get_close_matches(label, ["optimize", "front"], n=1)
            _fail(where, values, "a table of parameter values, e.g. {kz = 1.5e5}"
                  + (f"; did you mean {close[0]!r}?" if close else ""))
        if label in ("nominal", "compromise") or label.startswith("front-"):
            _fail(where, values, "a design name other than " + ", ".join(RESERVED_DESIGNS)
                  + " (reserved: the campaign's nominal, an optimize.json's compromise and "
                  "Pareto points)")
        for k, v in values.items():
            if k not in analytic.FIELDS:
                _unknown_key(f"{where}.", k, v, analytic.FIELDS, "a field of analytic.Params",
                             listed=False)
            _number(f"{where}.{k}", v)
        out[label] = tuple((k, float(v)) for k, v in sorted(values.items()))
    return tuple(out.items())


def _key(k: str) -> str:
    """A TOML key as a message shows it (cut: a key can be as long as the file)."""
    return quoted(k)[1:-1]


def load_spec(path: str | Path) -> CampaignSpec:
    """Read and check a campaign file (TOML). `CampaignError` names the bad field.

    The file must be a regular file of at most `MAX_SPEC_BYTES`, UTF-8, nested at most
    `MAX_SPEC_DEPTH` deep; it is opened without blocking (a FIFO is refused, not waited on).
    """
    path = Path(path)
    shown = quoted(str(path))
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise CampaignError(f"spec: cannot read {shown} ({exc.strerror})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
            raise CampaignError(f"spec: {shown} is {kind}; expected a campaign file (TOML)")
        if st.st_size > MAX_SPEC_BYTES:
            raise CampaignError(f"spec: {shown} has {st.st_size:,} bytes; expected at most "
                                f"{MAX_SPEC_BYTES:,} (a campaign file is a few hundred)")
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(MAX_SPEC_BYTES + 1)
    except OSError as exc:
        raise CampaignError(f"spec: cannot read {shown} ({exc.strerror})") from None
    finally:
        os.close(fd)
    if len(data) > MAX_SPEC_BYTES:       # grew since fstat
        raise CampaignError(f"spec: {shown} has more than {MAX_SPEC_BYTES:,} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CampaignError(f"spec: {shown} is not UTF-8 text (byte {exc.start}: "
                            f"{data[exc.start:exc.start + 1]!r}); save it as UTF-8") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"spec: {shown} is not TOML ({quoted(str(exc))[1:-1]})") from None
    except RecursionError:
        raise CampaignError(f"spec: {shown} nests tables or lists too deeply; expected at most "
                            f"{MAX_SPEC_DEPTH} levels") from None
    return spec_from_dict(raw, base_dir=path.parent)


def _depth(obj) -> int:
    """How deep lists and tables nest in ``obj`` (iterative: the input may be deep)."""
    deepest, stack = 0, [(obj, 0)]
    while stack:
        o, d = stack.pop()
        deepest = max(deepest, d)
        if d > MAX_SPEC_DEPTH:
            break
        if isinstance(o, dict):
            stack.extend((v, d + 1) for v in o.values())
        elif isinstance(o, list):
            stack.extend((v, d + 1) for v in o)
    return deepest


def _name(name) -> str:
    """A campaign's name names its default folder, campaign-<name>, in the working folder."""
    ok = (isinstance(name, str) and 0 < len(name) <= MAX_NAME_CHARS and name.isprintable()
          and not any(c in name for c in "/\\") and ".." not in name)
    if not ok:
        _fail("campaign.name", name, f"a name of 1 to {MAX_NAME_CHARS} printable characters "
              "without '/', '\\' or '..' (it names the folder campaign-<name>)")
    return name


def spec_from_dict(raw: dict, *, base_dir: Path = Path(".")) -> CampaignSpec:
    """A `CampaignSpec` from the parsed TOML tables.

    Its size (`CampaignSpec.n_runs`, the product of the axis lengths) is checked against
    `MAX_RUNS` before anything is expanded."""
    if _depth(raw) > MAX_SPEC_DEPTH:
        raise CampaignError(f"spec: tables or lists nested more than {MAX_SPEC_DEPTH} deep; "
                            "a campaign file needs 4")
    unknown = sorted(set(raw) - TOP_KEYS)
    if unknown:
        _unknown_key("", unknown[0], raw[unknown[0]], TOP_KEYS, "one of the keys")
    c = raw.get("campaign")
    if not isinstance(c, dict):
        _fail("campaign", c, "a [campaign] table")
    unknown = sorted(set(c) - CAMPAIGN_KEYS)
    if unknown:
        _unknown_key("campaign.", unknown[0], c[unknown[0]], CAMPAIGN_KEYS)
    name = _name(c.get("name", "campaign"))
    seed = c.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        _fail("campaign.seed", seed, "an integer in 0 .. 2^63-1")
    duration = _number("campaign.duration_s", c.get("duration_s", 300.0), lo=MIN_DURATION_S,
                       hi=MAX_DURATION_S)
    dt = _number("campaign.dt_s", c.get("dt_s", DEFAULT_DT_S), positive=True)
    if dt > MAX_DT_S:
        _fail("campaign.dt_s", dt, f"a step in (0, {MAX_DT_S:g}] s")
    seeds = c.get("seeds", 1)
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        if not 1 <= seeds <= MAX_RUNS:
            _fail("campaign.seeds", seeds, f"a count in 1 .. {MAX_RUNS:,} (the cap on a "
                  "campaign's runs) or a list of replicate numbers")
        replicates = range(seeds)           # a tuple once the whole size is known
    else:
        seeds = _list("campaign.seeds", seeds)
        if len(seeds) > MAX_RUNS or not all(
                isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**32 for s in seeds):
            _fail("campaign.seeds", seeds, f"at most {MAX_RUNS:,} integers in 0 .. 2^32-1")
        _distinct("campaign.seeds", seeds)
        replicates = tuple(seeds)
    vehicles = tuple(_list("campaign.vehicles", c.get("vehicles", ["13dof"])))
    for v in vehicles:
        if v not in VEHICLES:
            _fail("campaign.vehicles", v, "one of " + ", ".join(VEHICLES))
    _distinct("campaign.vehicles", vehicles)
    tires = []
    tire_entries = _list("campaign.tires", c.get("tires", ["both"]))
    for t in tire_entries:
        if t == "both":
            tires.append(TIRE_MODES)
        elif t in TIRE_MODES:
            tires.append((t,))
        else:
            _fail("campaign.tires", t, "bonded, contact or both")
    # a mode in two entries ("both" and "bonded") would run it twice under one label
    _distinct("campaign.tires", [m for t in tires for m in t], label=str, shown=tire_entries)
    params = c.get("params", [None])
    params = params if isinstance(params, list) else [params]
    if not params:
        _fail("campaign.params", params, "a non-empty list")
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
    _distinct("campaign.params", [name for name, _ in psets], label=str)
    track = c.get("track_model", "paper")
    if track not in analytic.TRACK_MODELS:
        _fail("campaign.track_model", track, "one of " + ", ".join(analytic.TRACK_MODELS))
    est = _number("campaign.est_steps_per_s", c.get("est_steps_per_s", 20e3), positive=True)
    sample = raw.get("sample")
    if sample is None:
        speeds = tuple(_number("campaign.speeds_kmh", v, positive=True, hi=MAX_SPEED_KMH)
                       for v in _list("campaign.speeds_kmh", c.get("speeds_kmh", [5.0])))
        _distinct("campaign.speeds_kmh", list(speeds), label=lambda v: f"{v:g}")
        terrains = tuple(_terrain(f"terrains[{i}]", t, base_dir)
                         for i, t in enumerate(_list("terrains", raw.get("terrains", ["forestry"]))))
        _distinct("terrains", [t[0] for t in terrains], label=str)
        n_points = len(terrains) * len(speeds)
    else:
        if not isinstance(sample, dict):
            _fail("sample", sample, "a table {n, speed_kmh = [lo, hi], alpha = [lo, hi], beta}")
        beside = [k for k, there in (("terrains", raw), ("campaign.speeds_kmh", c))
                  if k.rsplit(".", 1)[-1] in there]
        if beside:
            _fail("sample", sample, f"it alone: a sampled design replaces terrains and "
                  f"campaign.speeds_kmh (remove {' and '.join(beside)})")
        unknown = sorted(set(sample) - SAMPLE_KEYS)
        if unknown:
            _unknown_key("sample.", unknown[0], sample[unknown[0]], SAMPLE_KEYS)
        n = sample.get("n")
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_RUNS:
            _fail("sample.n", n, f"an integer in 1 .. {MAX_RUNS:,}")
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
        n_points = n
    designs = _designs(raw.get("designs"), base_dir)
    if "3dof" in vehicles:
        for dname, values in designs:
            for k, v in values:
                if k in SUSPENSION_FIELDS:
                    _fail(f"designs.{_key(dname)}.{k}", v, "a field the 3-DOF vehicle has: "
                          f"{k} belongs to the 13-DOF suspension, and campaign.vehicles holds "
                          "3dof (run such designs on 13dof only)")
    n_runs = len(vehicles) * len(psets) * len(designs) * len(tires) * n_points * len(replicates)
    if n_runs > MAX_RUNS:
        raise CampaignError(
            f"campaign: {n_runs:,} runs ({len(vehicles)} vehicles x {len(psets)} parameter sets x "
            f"{len(designs)} designs x {len(tires)} tire entries x {n_points:,} points x "
            f"{len(replicates):,} seeds); expected at most {MAX_RUNS:,} (split it into campaigns)")
    return CampaignSpec(name=name, seed=seed, duration_s=duration, dt_s=dt, terrains=terrains,
                        speeds_kmh=speeds, replicates=tuple(replicates), vehicles=vehicles,
                        tires=tuple(tires), params=tuple(psets), designs=designs,
                        track_model=track, sample=sample, est_steps_per_s=est, source=raw)
