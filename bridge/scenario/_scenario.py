"""One unit of engine work: a typed, frozen, serialisable `Scenario`.

A Scenario says everything a rollout needs — the vehicle's every parameter value,
the model, the terrain PSD, speed, duration, time step, seed, track model, tire
modes — as plain numbers and strings. It round-trips through JSON and TOML,
pickles in a few hundred bytes, carries no MuJoCo object, and hashes to a stable
`key` (what a campaign uses to skip finished runs). The command line builds it
from its arguments; the engine, the comparison, the figures and the playback take
it and never see argparse. Imports skidder.analytic only.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from skidder import analytic

from ._errors import ScenarioError
from ._obstacles import MAX_OBSTACLES, ObstacleError, check_obstacles, parse_obstacle

__all__ = ["Scenario", "SCENARIO_FORMAT", "VEHICLES", "TIRE_MODES",
           "TIRE_SHAPES", "ELEMENTS", "FLAT_TERRAIN", "DEFAULT_DT_S", "DEFAULT_DURATION_S", "RECORD_S", "MIN_RECORD_S", "MIN_DURATION_S", "MAX_DT_S",
           "MAX_DURATION_S", "MAX_SPEED_KMH", "TERRAIN_PERIOD_MAX_S", "kept_record_s"]
__all__ += ["keeps_passage_windows", "OBSTACLE_WHOLE_RECORD_MAX_S"]
__all__ += ["file_sha256"]

SCENARIO_FORMAT = "skidder-scenario/1"
VEHICLES = analytic.VEHICLES
TIRE_MODES = ("bonded", "contact")
TIRE_SHAPES = ("point", "disc")       # docs/obstacles.md, 'Tires with a size'
ELEMENTS = ("linear", "geometric")    # docs/obstacles.md, 'Elements along the real geometry'
# "flat": the terrain PSD scaled so far down (1e-10 of forestry's alpha: 1e-5 of its
# relief, sub-micrometre) that the ground is flat for any obstacle, while the spectral
# comparison still has a (tiny) reference to divide by
FLAT_TERRAIN = analytic.TerrainPSD(1.0e-14, 1.7528, "flat")
DEFAULT_PARAMS = {"13dof": "table3", "3dof": "table3-unsuspended"}
DEFAULT_DT_S = 1e-3          # implicitfast mode errors ~ -zeta w dt / 2 (docs/engine.md)
DEFAULT_DURATION_S = 300.0   # 147 Welch segments of 8 s at 75 % overlap: nu ~ 153
# analysed seconds a rollout keeps at full rate (level 3, the time-domain tensile
# fraction, the playback); spectra, rms, VDV, lift-off and findings cover the whole
# duration. 30 s holds 15 cycles of the band's lowest frequency (0.5 Hz), 600 of its
# centre (20 Hz band: the level-3 error is dominated above 1 Hz), and keeps a both-mode
# rollout of an hour under 0.5 GB (benchmarks/memory.py; 60 s measured 0.50 GiB)
RECORD_S = 30.0
MIN_RECORD_S = 1.0           # two cycles of the band's lowest frequency
# A run longer than this repeats one terrain period of at most this much travel
# (skidder.bridge.terrain.PERIOD_MAX_S, docs/twin.md 'Long runs'): it decides the result,
# so it is part of such a scenario's key
TERRAIN_PERIOD_MAX_S = 600.0
MIN_DURATION_S = 16.0        # two 8 s Welch segments
MAX_DT_S = 5e-3              # the tire-contact time constant is 4 dt: coarser steps miss it
MAX_DURATION_S = 28_800.0    # an 8 h working shift, the A(8) reference duration
MAX_SPEED_KMH = 200.0        # terrain PSDs are of rough ground; no skidder goes faster


# A run with obstacles up to this long keeps its whole record, as every obstacle run did
# before (their tests and tables stay what they were; the boundary past which a run
# without obstacles repeats its terrain); a longer one keeps the first record_s and, for
# each obstacle, a window of its passage's columns (docs/obstacles.md, 'Long runs')
OBSTACLE_WHOLE_RECORD_MAX_S = TERRAIN_PERIOD_MAX_S


def kept_record_s(record_s: float, *, duration_s: float, obstacles) -> float | None:
    """The analysed seconds a rollout keeps at full rate, s; None: the whole run (a
    record_s at least as long as the run, or obstacles on a run of at most
    OBSTACLE_WHOLE_RECORD_MAX_S, whose passages are cut from it). The one rule;
    `Scenario.record_kept_s` applies it, `keeps_passage_windows` follows from it."""
    if record_s >= duration_s or (obstacles and duration_s <= OBSTACLE_WHOLE_RECORD_MAX_S):
        return None
    return float(record_s)


def keeps_passage_windows(record_s: float, *, duration_s: float, obstacles) -> bool:
    """Whether a rollout keeps a window of each obstacle passage's columns beside its
    record: with obstacles, where the record is not the whole run (`kept_record_s`)."""
    return bool(obstacles) and kept_record_s(record_s, duration_s=duration_s,
                                             obstacles=obstacles) is not None


def _num(name: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"params.{name}: {v!r}; expected a number")
    return float(v)


def _params_tuple(p: analytic.Params) -> tuple[tuple[str, float], ...]:
    return tuple((k, float(v)) for k, v in p.as_dict().items())


def _seat_tuple(seat) -> tuple:
    """A seat's values as ((field, value), ...) in `analytic.SEAT_FIELDS` order; () for none."""
    if seat is None:
        return ()
    return tuple((k, getattr(seat, k)) for k in analytic.SEAT_FIELDS)


@dataclass(frozen=True)
class Scenario:
    """A rollout of the engine twin against the linear model, fully specified.

    Attributes
    ----------
    params_name, params_source : where the parameter values came from (recorded)
    param_values : ((field, SI value), ...) every field of `analytic.Params`
    vehicle : "13dof" (suspended) or "3dof" (unsuspended)
    terrain : preset or ISO 8608 name ("forestry", "iso-C", ...) or "custom"
    alpha : roughness coefficient of G(n) = alpha n^-beta, m³ (n in cycles/m)
    beta : waviness, dimensionless
    speed_mps : forward speed, m/s
    duration_s : analysed duration after the lead-in, s
    dt_s : integrator step, s
    seed : terrain seed (cosine phases and the Eq. 10 cross-slope draws), >= 0
    track_model : left/right relation, one of `analytic.TRACK_MODELS`
    tires : tire modes run side by side, from ("bonded", "contact")
    obstacles : canonical SPEC texts of the discrete obstacles (skidder.bridge.terrain
        `parse_obstacle`; x from the front axle at the analysis start), laid in order
    tire_shape : "point" (the paper's point contact) or "disc" (a wheel of radius R:
        the rolling-disc effective profile under the engine's and the linear model's wheels)
    elements : "linear" (fixed tendons at the design pose: the level-1 twin) or
        "geometric" (contact runs: the wheels ride frame and axle, the ground normal acts
        through the wheel centre, the closing bushing and the lateral tire springs act on
        the true relative positions; docs/obstacles.md)
    record_s : analysed seconds kept at full rate, s (level 3, the time-domain tensile
        fraction, the playback); a record as long as the run, or a run with obstacles of
        at most OBSTACLE_WHOLE_RECORD_MAX_S, keeps the whole run (`record_kept_s`); a longer
        one with obstacles keeps the passages' windows beside it (`passage_windows`)
    seat_values : the operator's seat, ((field, value), ...) over every field of
        `analytic.SEAT_FIELDS` (numbers SI, ``kind`` and ``occupant`` strings), or ()
        for none (the floor model); `params` carries it as ``Params.seat``, `seat` is it
        as an `analytic.Seat`; JSON and TOML write it as a "seat" table
    seat_name : the seat's name (provenance: not in the key)
    terrain_file : a measured terrain file (.crg or two-track .csv) the engine drives and
        whose measured spectra the linear model takes, as an absolute path, or "" (the
        synthesised terrain of alpha, beta); alpha and beta are then the file's own fit,
        for the record (docs/terrain-files.md, 'Both models over the file')
    terrain_sha256 : the file's content hash (hex), or "": part of the key, and checked
        against the file when a run reads it
    """

    params_name: str
    param_values: tuple
    vehicle: str = "13dof"
    terrain: str = "forestry"
    alpha: float = 1.0e-4
    beta: float = 1.7528
    speed_mps: float = 5 / 3.6
    duration_s: float = DEFAULT_DURATION_S
    dt_s: float = DEFAULT_DT_S
    seed: int = 0
    track_model: str = "paper"
    tires: tuple = TIRE_MODES
    obstacles: tuple = ()
    tire_shape: str = "point"
    elements: str = "linear"
    record_s: float = RECORD_S
    params_source: str = field(default="", compare=False)
    seat_values: tuple = ()
    seat_name: str = field(default="", compare=False)
    terrain_file: str = ""
    terrain_sha256: str = ""

    def __post_init__(self):
        # canonical order (analytic.FIELDS): equal values make equal scenarios
        order = {k: i for i, k in enumerate(analytic.FIELDS)}
        pv = sorted(((str(k), v) for k, v in self.param_values), key=lambda kv: order.get(kv[0], len(order)))
        object.__setattr__(self, "param_values", tuple((k, _num(k, v)) for k, v in pv))
        object.__setattr__(self, "tires", tuple(self.tires))
        if isinstance(self.obstacles, str):
            object.__setattr__(self, "obstacles", (self.obstacles,))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        if isinstance(self.seat_values, dict):
            object.__setattr__(self, "seat_values", tuple(self.seat_values.items()))
        object.__setattr__(self, "seat_values", tuple((str(k), v) for k, v in self.seat_values))
        self._check()

    # ----------------------------------------------------------- construction
    @classmethod
    def create(cls, params: analytic.Params | str | None = None, *, vehicle: str = "13dof",
               terrain: analytic.TerrainPSD | str | None = None, speed_mps: float = 5 / 3.6,
               duration_s: float = DEFAULT_DURATION_S, dt_s: float = DEFAULT_DT_S,
               seed: int = 0, track_model: str = "paper",
               tires: tuple | list | str = TIRE_MODES, obstacles=(), tire_shape: str = "point",
               elements: str = "linear", record_s: float = RECORD_S,
               terrain_file: str | Path | None = None) -> "Scenario":
        """A Scenario from a parameter set (object, shipped name or TOML path; default the
        vehicle's shipped set) and a terrain (a `TerrainPSD` or a preset name; default
        forestry)."""
        if vehicle not in VEHICLES:
            raise ScenarioError(f"vehicle: {vehicle!r}; expected one of {', '.join(VEHICLES)}")
        if params is None or isinstance(params, (str, Path)):
            params = analytic.load_params(params or DEFAULT_PARAMS[vehicle])
        if not isinstance(params, analytic.Params):
            raise ScenarioError(f"params: expected analytic.Params or a set name, got "
                                f"{type(params).__name__}")
        params.require(vehicle, f"a {vehicle} scenario")
        if isinstance(terrain, analytic.TerrainPSD):
            psd = terrain
        else:
            psd = FLAT_TERRAIN if terrain == "flat" else analytic.terrain(terrain or "forestry")
        if isinstance(tires, str):
            tires = TIRE_MODES if tires == "both" else (tires,)
        file_kw = {}
        if terrain_file is not None:
            file_kw = _terrain_file_fields(terrain_file)
        return cls(params_name=params.name, params_source=params.source,
                   param_values=_params_tuple(params), vehicle=vehicle,
                   terrain=psd.name or "custom", alpha=float(psd.alpha), beta=float(psd.beta),
                   speed_mps=float(speed_mps), duration_s=float(duration_s), dt_s=float(dt_s),
                   seed=seed, track_model=track_model, tires=tuple(tires),
                   obstacles=tuple(obstacles), tire_shape=tire_shape, elements=elements,
                   record_s=float(record_s), seat_values=_seat_tuple(params.seat),
                   seat_name=params.seat.name if params.seat is not None else "", **file_kw)

    def replace(self, **changes) -> "Scenario":
        """A copy with some fields changed, checked like a new one."""
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------ parts
    @property
    def params(self) -> analytic.Params:
        """The vehicle as an `analytic.Params` (the same values, whatever machine builds it)."""
        return analytic.Params(**dict(self.param_values), vehicle=self.vehicle,
                               name=self.params_name, source=self.params_source or "scenario",
                               seat=self.seat)

    @property
    def seat(self) -> analytic.Seat | None:
        """The seat as an `analytic.Seat` (None: no seat)."""
        if not self.seat_values:
            return None
        return analytic.Seat(name=self.seat_name or "scenario", source="scenario",
                             **dict(self.seat_values))

    @property
    def terrain_psd(self) -> analytic.TerrainPSD:
        return analytic.TerrainPSD(self.alpha, self.beta, self.terrain)

    def linear_model(self) -> analytic.LinearModel:
        p = self.params
        return analytic.model13(p) if self.vehicle == "13dof" else analytic.model3(p)

    @property
    def speed_kmh(self) -> float:
        return self.speed_mps * 3.6

    @property
    def record_kept_s(self) -> float | None:
        """The analysed seconds the rollout keeps at full rate, s; None: the whole run
        (`kept_record_s`)."""
        return self._kept(self.record_s)

    def _kept(self, record_s: float) -> float | None:
        return kept_record_s(record_s, duration_s=self.duration_s, obstacles=self.obstacles)

    @property
    def passage_windows(self) -> bool:
        """Whether the rollout keeps a window of each obstacle passage beside its record
        (`keeps_passage_windows`)."""
        return keeps_passage_windows(self.record_s, duration_s=self.duration_s,
                                     obstacles=self.obstacles)

    # ------------------------------------------------------------ validation
    def _check(self) -> None:
        def fail(name, value, expected):
            raise ScenarioError(f"{name}: {value!r}; expected {expected}")

        if not isinstance(self.params_name, str):
            fail("params_name", self.params_name, "a string")
        names = [k for k, _ in self.param_values]
        if sorted(names) != sorted(analytic.FIELDS):
            missing = sorted(set(analytic.FIELDS) - set(names))
            extra = sorted(set(names) - set(analytic.FIELDS))
            fail("param_values", (missing or extra)[0],
                 "every field of analytic.Params once (" + ("missing" if missing else "unknown") + ")")
        if self.seat_values:
            names = [k for k, _ in self.seat_values]
            if sorted(names) != sorted(analytic.SEAT_FIELDS):
                missing = sorted(set(analytic.SEAT_FIELDS) - set(names))
                extra = sorted(set(names) - set(analytic.SEAT_FIELDS))
                fail("seat", (missing or extra)[0], "every field of analytic.SEAT_FIELDS once ("
                     + ("missing" if missing else "unknown") + "), or no seat at all")
            order = {k: i for i, k in enumerate(analytic.SEAT_FIELDS)}
            object.__setattr__(self, "seat_values",
                               tuple(sorted(self.seat_values, key=lambda kv: order[kv[0]])))
            try:
                seat = self.seat              # Seat validates each value (one line, SeatError)
            except analytic.SeatError as exc:
                raise ScenarioError(f"seat: {exc}") from None
            object.__setattr__(self, "seat_values", _seat_tuple(seat))   # numbers as floats
        if not isinstance(self.seat_name, str):
            fail("seat_name", self.seat_name, "a string")
        try:
            self.params       # Params validates each value against its physical kind
        except analytic.ParameterError as exc:
            raise ScenarioError(f"param_values: {exc}") from None
        if self.vehicle not in VEHICLES:
            fail("vehicle", self.vehicle, "one of " + ", ".join(VEHICLES))
        if not isinstance(self.terrain, str):
            fail("terrain", self.terrain, "a name")
        if not (isinstance(self.alpha, float) and math.isfinite(self.alpha) and self.alpha > 0):
            fail("alpha", self.alpha, "a finite number > 0 (m³)")
        if not (isinstance(self.beta, float) and math.isfinite(self.beta)):
            fail("beta", self.beta, "a finite number")
        # km/h -> m/s -> km/h may round 200 up by an ulp: the limit allows for it
        if not (math.isfinite(self.speed_mps) and 0 < self.speed_mps * 3.6 <= MAX_SPEED_KMH * (1 + 1e-12)):
            fail("speed_mps", self.speed_mps, f"finite, in (0, {MAX_SPEED_KMH / 3.6:.4g}] m/s "
                 f"(0 .. {MAX_SPEED_KMH:g} km/h)")
        if not (math.isfinite(self.duration_s) and MIN_DURATION_S <= self.duration_s <= MAX_DURATION_S):
            fail("duration_s", self.duration_s, f"{MIN_DURATION_S:g} .. {MAX_DURATION_S:g} s (two 8 s "
                 "Welch segments .. an 8 h shift)")
        if not (math.isfinite(self.dt_s) and 0 < self.dt_s <= MAX_DT_S):
            fail("dt_s", self.dt_s, f"in (0, {MAX_DT_S:g}] s")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            fail("seed", self.seed, "an integer >= 0")
        if self.track_model not in analytic.TRACK_MODELS:
            fail("track_model", self.track_model, "one of " + ", ".join(analytic.TRACK_MODELS))
        if not self.tires or len(set(self.tires)) != len(self.tires) or \
                any(t not in TIRE_MODES for t in self.tires):
            fail("tires", self.tires, "one or both of " + ", ".join(TIRE_MODES) + ", each once")
        if self.tire_shape not in TIRE_SHAPES:
            fail("tire_shape", self.tire_shape, "one of " + ", ".join(TIRE_SHAPES))
        if self.elements not in ELEMENTS:
            fail("elements", self.elements, "one of " + ", ".join(ELEMENTS))
        if isinstance(self.record_s, bool) or not isinstance(self.record_s, float) or not (
                math.isfinite(self.record_s) and MIN_RECORD_S <= self.record_s <= MAX_DURATION_S):
            fail("record_s", self.record_s, f"a number {MIN_RECORD_S:g} .. {MAX_DURATION_S:g} s "
                 "(at least the run's duration_s keeps the whole run)")
        if not isinstance(self.terrain_file, str) or not isinstance(self.terrain_sha256, str):
            fail("terrain_file", self.terrain_file, "a path (str) with its terrain_sha256 (str)")
        if bool(self.terrain_file) != bool(self.terrain_sha256) or (self.terrain_sha256 and not (
                len(self.terrain_sha256) == 64
                and all(c in "0123456789abcdef" for c in self.terrain_sha256))):
            fail("terrain_sha256", self.terrain_sha256, "the file's sha256 (64 hex digits) with "
                 "terrain_file, or both empty")
        if len(self.obstacles) > MAX_OBSTACLES:
            fail("obstacles", f"{len(self.obstacles)} obstacles", f"at most {MAX_OBSTACLES} (each "
                 "adds a passage analysis and three files)")
        canon = []
        for i, o in enumerate(self.obstacles):
            try:
                canon.append(parse_obstacle(o).spec)
            except ObstacleError as exc:
                raise ScenarioError(f"obstacles[{i}]: {exc}") from None
        check_obstacles(canon, self.params.T)          # overlap (ObstacleError names both)
        object.__setattr__(self, "obstacles", tuple(canon))
        if canon:
            # the rear wheels must leave the farthest obstacle (x from the front axle at
            # the analysis start) with time for the passage's decay (studies: TAIL_S = 5 s)
            p = self.params
            obs = [parse_obstacle(o) for o in canon]
            far = max(o.x + 0.5 * o.length_m()                   # + an angled log's shift
                      + (p.T * abs(math.tan(math.radians(o.get("angle")))) if o.kind == "log" else 0.0)
                      for o in obs)
            need = (far + p.WB + p.R) / self.speed_mps + 5.0
            if self.duration_s < need:
                fail("duration_s", self.duration_s, f">= {need:.1f} s for the obstacles (the rear "
                     f"wheels leave the farthest, {far:.1f} m ahead, at {need - 5:.1f} s; 5 s "
                     "of decay after)")

    # ------------------------------------------------------------ round trips
    def to_dict(self) -> dict:
        """JSON- and TOML-ready: scalars, a list of tire modes, a table of parameters."""
        return {"format": SCENARIO_FORMAT, "params_name": self.params_name,
                "params_source": self.params_source, "vehicle": self.vehicle,
                "terrain": self.terrain, "alpha": self.alpha, "beta": self.beta,
                "speed_mps": self.speed_mps, "duration_s": self.duration_s, "dt_s": self.dt_s,
                "seed": self.seed, "track_model": self.track_model, "tires": list(self.tires),
                "obstacles": list(self.obstacles), "tire_shape": self.tire_shape,
                "elements": self.elements, "record_s": self.record_s,
                "params": dict(self.param_values),
                **({"seat": dict(self.seat_values, name=self.seat_name)} if self.seat_values else {}),
                **({"terrain_file": self.terrain_file, "terrain_sha256": self.terrain_sha256}
                   if self.terrain_file else {})}

    @classmethod
    def from_dict(cls, d: dict) -> "Scenario":
        if not isinstance(d, dict):
            raise ScenarioError(f"scenario: expected a table, got {type(d).__name__}")
        if d.get("format") != SCENARIO_FORMAT:
            raise ScenarioError(f"format: {d.get('format')!r}; expected {SCENARIO_FORMAT!r}")
        fields = {f.name for f in dataclasses.fields(cls)} - {"param_values"}
        unknown = sorted(set(d) - fields - {"format", "params", "seat"})
        if unknown:
            raise ScenarioError(f"{unknown[0]}: unknown scenario field; expected one of "
                                + ", ".join(sorted(fields | {"params"})))
        params = d.get("params")
        if not isinstance(params, dict):
            raise ScenarioError("params: missing table of parameter values")
        kw = {k: v for k, v in d.items() if k in fields}
        if "seat" in d:
            seat = d["seat"]
            if not isinstance(seat, dict):
                raise ScenarioError(f"seat: {seat!r}; expected a table of seat values")
            seat = dict(seat)
            kw["seat_name"] = str(seat.pop("name", ""))
            kw["seat_values"] = tuple((k, float(v) if isinstance(v, int) and not isinstance(v, bool)
                                       else v) for k, v in seat.items())
        for k in ("alpha", "beta", "speed_mps", "duration_s", "dt_s", "record_s"):
            if k in kw and isinstance(kw[k], int) and not isinstance(kw[k], bool):
                kw[k] = float(kw[k])      # TOML and JSON may write 5.0 as 5
        return cls(param_values=tuple(params.items()), **kw)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True, allow_nan=False)  # strict JSON

    @classmethod
    def from_json(cls, text: str) -> "Scenario":
        try:
            return cls.from_dict(json.loads(text))
        except json.JSONDecodeError as exc:
            raise ScenarioError(f"scenario JSON: {exc}") from None

    def to_toml(self) -> str:
        """TOML text (scalars, one array, one [params] table); `from_toml` reads it back."""
        d = self.to_dict()
        params = d.pop("params")
        seat = d.pop("seat", None)
        lines = [f"{k} = {_toml_value(v)}" for k, v in d.items()]
        lines += ["", "[params]"] + [f"{k} = {_toml_value(v)}" for k, v in params.items()]
        if seat is not None:
            lines += ["", "[seat]"] + [f"{k} = {_toml_value(v)}" for k, v in seat.items()]
        return "\n".join(lines) + "\n"

    @classmethod
    def from_toml(cls, text: str) -> "Scenario":
        try:
            return cls.from_dict(tomllib.loads(text))
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"scenario TOML: {exc}") from None

    @property
    def key(self) -> str:
        """A stable hash of everything that decides the result (not the provenance text).
        A scenario without obstacles, point tires and linear elements hashes as before
        those fields existed (campaign keys stay valid); one whose terrain repeats a
        period (longer than TERRAIN_PERIOD_MAX_S, no obstacles) hashes that period too, so
        that its rows from before terrains repeated are not taken for its own. The record
        enters as what it keeps (`record_kept_s`), and only where that differs from what
        the default RECORD_S keeps: every scenario from before record_s was a field ran
        with the default and keeps its key; a run whose passages come from windows
        (`passage_windows`) says so, apart from a whole-record run of before. A seat
        enters only when there is one (its values, not its name): a scenario without a
        seat hashes as before seats existed."""
        d = self.to_dict()
        d.pop("params_source")
        if "seat" in d:
            d["seat"] = dict(self.seat_values)
        d.pop("record_s")
        if self.record_kept_s != self._kept(RECORD_S):
            d["record_s"] = self.record_kept_s          # None (JSON null): the whole run
        if self.passage_windows:        # not a whole record, as such a run kept before
            d["passage_windows"] = True
        for k, default in (("obstacles", []), ("tire_shape", "point"), ("elements", "linear")):
            if d[k] == default:
                d.pop(k)
        # a terrain file enters as its content (the hash), not where it lies; a run on one
        # is held whole (no repeated period)
        d.pop("terrain_file", None)
        if self.duration_s > TERRAIN_PERIOD_MAX_S and not self.obstacles and not self.terrain_file:
            d["terrain_period_max_s"] = TERRAIN_PERIOD_MAX_S
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


def _terrain_file_fields(path) -> dict:
    """terrain_file (absolute) and terrain_sha256 of a terrain file; ScenarioError if it
    cannot be read."""
    p = Path(path).expanduser()
    try:
        digest = file_sha256(p)
    except OSError as exc:
        raise ScenarioError(f"terrain_file: {str(p)!r} cannot be read ({exc.strerror}); "
                            "expected a .crg or .csv terrain file") from None
    return {"terrain_file": str(p.resolve()), "terrain_sha256": digest}


def file_sha256(path) -> str:
    """The sha256 of a file's bytes (hex): what a Scenario records of a terrain file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)            # shortest round-trip repr; TOML reads it back exactly
    if isinstance(v, str):
        return json.dumps(v)      # a JSON string is a valid TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise ScenarioError(f"cannot write {type(v).__name__} to TOML")
