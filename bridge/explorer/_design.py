"""What the explorer computes: one design's analytic response, its controls, its export.

No web framework here: plain data in, plain data out, so the page, the tests and
the benchmark share one evaluation. Everything goes through public ``analytic``
names; the numbers equal ``skidder response`` for the exported parameter set
(same 0.01 Hz grid over 0.1-30 Hz, same band, same terrain input).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from skidder import analytic
from skidder.analytic import SkidderError, cut_message, quoted

__all__ = ["ExplorerError", "Control", "CONTROLS", "Design", "Evaluation", "evaluate",
           "vehicle_model", "engine_scenario", "export_toml", "ParetoFront", "load_pareto", "pareto_point",
           "parse_value", "FREQ_STEP_HZ", "BAND_HZ", "TENSILE_WARN", "KMH"]
__all__ += ["MeasuredTerrain", "measured_terrain"]

KMH = 1 / 3.6
FREQ_STEP_HZ = 0.01           # as `skidder response`: the displayed rms equal its output
BAND_HZ = (0.5, 20.0)
#: Above this fraction of time with a pulling tire the page warns: 1 %, as `skidder response`.
TENSILE_WARN = 0.01


class ExplorerError(SkidderError):
    """Bad input to the explorer; the message names the field, the value and what was expected."""


@dataclass(frozen=True)
class Control:
    """One numeric control: a `Params` field (or a condition), its label, unit and range.

    ``lo``, ``hi`` bound both the slider and a typed value; ``source`` says where
    the range comes from (the paper's bounds, Sec. 6.1, or a physical limit).
    """

    name: str
    label: str
    unit: str
    lo: float
    hi: float
    step: float
    source: str
    group: str = "suspension"

    def check(self, value: float) -> float:
        """``value`` as a float inside [lo, hi], or ExplorerError naming the control."""
        if not (math.isfinite(value) and self.lo <= value <= self.hi):
            raise ExplorerError(f"{self.label}: {value:g} is outside {self.lo:g} to {self.hi:g} "
                                f"{self.unit} ({self.source})")
        return float(value)

    def widened(self, value: float) -> "Control":
        """The same control with its range stretched to hold ``value`` (a loaded set's own)."""
        if self.lo <= value <= self.hi or not math.isfinite(value):
            return self
        lo, hi = min(self.lo, value), max(self.hi, value)
        return Control(self.name, self.label, self.unit, lo, hi, self.step,
                       self.source + "; widened to hold the loaded value", self.group)


def _paper(name, label, unit, step):
    lo, hi = analytic.PAPER_BOUNDS[name]
    return Control(name, label, unit, lo, hi, step, "the paper's bounds, Sec. 6.1")


#: The page's numeric controls, in display order. Ranges: the paper's bounds where it
#: gives them (k_y, k_z, k_t, c_z); elsewhere a physical envelope for a 10 t vehicle.
CONTROLS: dict[str, Control] = {c.name: c for c in (
    _paper("ky", "k_y", "N/m", 1000.0),
    _paper("kz", "k_z", "N/m", 1000.0),
    _paper("kt", "k_t", "N*m/rad", 1000.0),
    Control("cy", "c_y", "N*s/m", 0.0, 20e3, 100.0,
            "physical: undamped to about 5x Table 3"),
    _paper("cz", "c_z", "N*s/m", 50.0),
    Control("ct", "c_t", "N*m*s/rad", 0.0, 20e3, 100.0,
            "physical: undamped to about 5x Table 3"),
    Control("KT", "K_T", "N/m", 100e3, 1.5e6, 5e3,
            "physical: soft flotation to hard high-pressure forestry tires", "tires"),
    Control("CT", "C_T", "N*s/m", 0.0, 20e3, 50.0,
            "physical: undamped to ten times Table 3 (the calibrated readings use a few times it)",
            "tires"),
    Control("speed_kmh", "speed", "km/h", 1.0, 25.0, 0.5,
            "physical: a skidder's working speeds", "conditions"),
    Control("log10_alpha", "log10 alpha", "log10(m^3)", -7.0, -2.0, 0.01,
            "physical: smoother than ISO 8608 class A to rougher than class H", "conditions"),
    Control("beta", "beta", "-", 1.0, 3.5, 0.01,
            "physical: the waviness of measured roads and fields", "conditions"),
    Control("exposure_h", "daily exposure", "h", 0.5, 12.0, 0.5,
            "physical: up to a 12 h shift", "conditions"),
)}
PARAM_CONTROLS = tuple(n for n, c in CONTROLS.items() if c.group in ("suspension", "tires"))
TERRAIN_CHOICES = (tuple(analytic.TERRAIN_PRESETS) + tuple(f"iso-{c}" for c in analytic.ISO8608_CLASSES)
                   + ("custom",))
VEHICLES = ("13dof", "3dof")


def parse_value(control: Control, text: str) -> float:
    """A typed value: a number in the control's unit inside its range, else ExplorerError."""
    try:
        value = float(str(text).strip())
    except ValueError:
        raise ExplorerError(f"{control.label}: {str(text)!r} is not a number; expected "
                            f"{control.lo:g} to {control.hi:g} {control.unit}") from None
    return control.check(value)


@dataclass(frozen=True)
class Design:
    """One point of the design space and the conditions it is judged under.

    params: the vehicle (13-DOF set; the 3-DOF vehicle is its rigid equivalent);
    vehicle "13dof" | "3dof"; terrain: analytic.TerrainPSD; speed_mps; track_model
    (analytic.TRACK_MODELS); seed of the cross-slope draws; exposure_h, hours a day.
    """

    params: analytic.Params
    vehicle: str = "13dof"
    terrain: analytic.TerrainPSD = field(default_factory=lambda: analytic.terrain("forestry"))
    speed_mps: float = 5 * KMH
    track_model: str = "paper-mean"
    seed: int = 0
    exposure_h: float = 8.0

    def __post_init__(self):
        if self.vehicle not in VEHICLES:
            raise ExplorerError(f"vehicle: {self.vehicle!r}; expected one of {', '.join(VEHICLES)}")
        if self.track_model not in analytic.TRACK_MODELS:
            raise ExplorerError(f"track model: {self.track_model!r}; expected one of "
                                f"{', '.join(analytic.TRACK_MODELS)}")
        if not (math.isfinite(self.speed_mps) and self.speed_mps > 0):
            raise ExplorerError(f"speed: {self.speed_mps!r} m/s must be finite and > 0")
        if not (math.isfinite(self.exposure_h) and self.exposure_h > 0):
            raise ExplorerError(f"daily exposure: {self.exposure_h!r} h must be finite and > 0")

    def with_params(self, **changes) -> "Design":
        import dataclasses
        return dataclasses.replace(self, params=self.params.replace(**changes))


def vehicle_model(design: Design) -> analytic.LinearModel:
    """The linear model of a design: 13-DOF, or 3-DOF of the same vehicle with the
    suspension welded (analytic.rigid_equivalent), as table3-unsuspended is of table3."""
    if design.vehicle == "13dof":
        return analytic.model13(design.params)
    return analytic.model3(design.params.replace(vehicle="3dof",
                                                 **analytic.rigid_equivalent(design.params)))


def engine_scenario(design: Design, duration_s: float):
    """The `Scenario` of a design's engine check: both tire modes over ``duration_s``
    analysed seconds, the whole run recorded (its playback); the 3-DOF vehicle as its
    rigid equivalent (`vehicle_model`), the vehicle the analytic side uses."""
    from skidder.bridge.scenario import Scenario
    return Scenario.create(vehicle_model(design).params, vehicle=design.vehicle,
                           terrain=design.terrain, speed_mps=design.speed_mps,
                           duration_s=duration_s, seed=design.seed,
                           track_model=design.track_model, tires="both", record_s=duration_s,
                           terrain_file=getattr(design.terrain, "path", None) or None)


def response_grid(band_hz=BAND_HZ) -> np.ndarray:
    """The 0.01 Hz grid of `skidder response`: from min(0.1, lo) to max(30, hi), Hz."""
    f0, f1 = min(band_hz[0], 0.1), max(band_hz[1], 30.0)
    # integer steps, ending at or past HI: arange's float end can stop one step short
    return f0 + FREQ_STEP_HZ * np.arange(int(np.ceil((f1 - f0) / FREQ_STEP_HZ - 1e-9)) + 1)


_GRID = response_grid()
# The tensile fraction needs the full receptance (about 35 ms on the 0.01 Hz grid);
# on the design grid it costs 5 ms and agrees within 2e-4 (relative) for the
# smooth track models. The "paper" model draws one cross-slope per grid
# frequency, so there it keeps the 0.01 Hz grid (docs/explorer.md, 'Numbers').
_COARSE = analytic.design_grid((0.1, 30.0))


@dataclass(frozen=True)
class Evaluation:
    """The analytic response of one design.

    freq_hz (n_f,) Hz; psd (n_f, 3) one-sided acceleration PSDs of seat z
    ((m/s²)²/Hz), pitch and roll ((rad/s²)²/Hz); rms: ``analytic.ride_rms``'s
    {"unweighted": {z, theta, phi}, "weighted": {...}} over BAND_HZ (m/s², rad/s²);
    seat_xy_weighted: Wd-weighted seat fore-aft and lateral rms, m/s²; a_v (health
    factors), a8_eq19 (Eq. 19), a8_eu (the directive's highest axis), m/s², for
    exposure_h hours; eu_class from a8_eu; modes (analytic.Mode list); coords;
    tensile (4,) fraction of time each linear tire force pulls (wheels 1-4).
    """

    freq_hz: np.ndarray
    psd: np.ndarray
    rms: dict
    seat_xy_weighted: dict
    a_v: float
    a8_eq19: float
    a8_eu: float
    eu_class: str
    exposure_h: float
    modes: list
    coords: tuple
    tensile: np.ndarray
    seat: dict | None = None      # with a seat: `_seat.seat_block` (interface and floor)

    def table(self) -> dict[str, float]:
        """Flat view for display and comparison: '<kind>.<channel>', 'a_v', 'a8_eq19', 'a8_eu'."""
        out = {f"{k}.{c}": v for k, d in self.rms.items() for c, v in d.items()}
        out.update(a_v=self.a_v, a8_eq19=self.a8_eq19, a8_eu=self.a8_eu)
        return out


# Table 4's three channels (seat z, pitch, roll), then the seat's fore-aft and lateral
# accelerations, Wd-weighted for a_v (ISO 2631-1, seated, health)
_OUT_ROWS = tuple(r for r, _ in analytic.RIDE_CHANNELS.values()) + ("seat_x", "seat_y")
_OUT_WEIGHTS = tuple(w for _, w in analytic.RIDE_CHANNELS.values()) + ("Wd", "Wd")


@dataclass(frozen=True, eq=False)
class MeasuredTerrain(analytic.TerrainPSD):
    """A terrain file as the page's terrain: alpha, beta its own fit (the sliders' start),
    path the file, spectra its tracks' cross-spectra (`analytic.TrackSpectra`), which the
    linear model takes instead of G(n) (`analytic.measured_wheel_input`); an engine check
    drives the file itself (`engine_scenario`)."""

    path: str = ""
    spectra: object = None


def measured_terrain(path, params: analytic.Params, *, speed_mps: float) -> MeasuredTerrain:
    """The page's terrain from a terrain file (.crg, .csv) read at the vehicle's half-track;
    a TerrainFileError or ProfileError (SkidderError) names the file."""
    from skidder.bridge.studies import file_fit_psd, file_track_spectra
    from skidder.bridge.terrain import read_profile
    prof = read_profile(path, half_track_m=params.T)
    fit = file_fit_psd(prof)
    return MeasuredTerrain(fit.alpha, fit.beta, f"file:{Path(path).name}",
                           path=str(Path(path).resolve()),
                           spectra=file_track_spectra(prof, speed_mps))


@lru_cache(maxsize=16)
def _inputs(terrain, speed_mps, track_model, seed, wheelbase_m, half_track_m, coarse):
    # the terrain input depends on the conditions and two lengths only: cached, so a
    # stiffness slider costs the model and its response, not the input spectrum
    if isinstance(terrain, MeasuredTerrain):     # the file's measured 4 x 4 input
        return analytic.measured_wheel_input(_COARSE if coarse else _GRID, terrain.spectra,
                                             speed_mps, wheelbase_m=wheelbase_m,
                                             sample_dx_m=terrain.spectra.dx_m)
    return analytic.wheel_input(_COARSE if coarse else _GRID, terrain, speed_mps,
                                wheelbase_m=wheelbase_m, half_track_m=half_track_m,
                                track_model=track_model, seed=seed)


def design_inputs(design: Design, *, coarse: bool = False) -> analytic.WheelInput:
    """The four-wheel input of a design on the page's grid (or the coarse one)."""
    p = design.params
    return _inputs(design.terrain, float(design.speed_mps), design.track_model, int(design.seed),
                   p.WB, p.T, coarse)


def evaluate(design: Design) -> Evaluation:
    """Spectra, Table 4 rms, exposure, modes and linear validity of ``design`` (~10 ms).

    The six rms are ``analytic.ride_rms``'s arithmetic (output_psd, then band_rms
    with the channel's weighting) done once for five outputs, the seat fore-aft
    and lateral ones (Wd) added for a_v.
    """
    model = vehicle_model(design)
    inputs = design_inputs(design)
    mf = analytic.modal_form(model.M, model.C, model.K, model.CF, model.KF)
    psd = analytic.output_psd(mf, inputs, np.array([model.output_row(r) for r in _OUT_ROWS]))
    f = inputs.freq_hz
    un = analytic.band_rms(f, psd[:, :3], band_hz=BAND_HZ)
    # one band_rms per weighting, over the columns it weights (the same sums per column)
    w = [0.0] * len(_OUT_WEIGHTS)
    for wn in dict.fromkeys(_OUT_WEIGHTS):
        cols = [j for j, x in enumerate(_OUT_WEIGHTS) if x == wn]
        for j, v in zip(cols, np.atleast_1d(analytic.band_rms(f, psd[:, cols], band_hz=BAND_HZ,
                                                              weighting=wn))):
            w[j] = float(v)
    ch = tuple(analytic.RIDE_CHANNELS)
    rms = {"unweighted": {c: float(un[j]) for j, c in enumerate(ch)},
           "weighted": {c: w[j] for j, c in enumerate(ch)}}
    awx, awy, awz = w[3], w[4], w[0]
    av = float(analytic.a_v(awx, awy, awz, factors="health"))
    a8 = float(analytic.a8_eq19(av, exposure_h=design.exposure_h))
    a8eu = float(analytic.a8_eu(awx, awy, awz, exposure_h=design.exposure_h))
    tinputs = inputs if design.track_model == "paper" else design_inputs(design, coarse=True)
    tensile = np.asarray(analytic.tensile_fraction(model, tinputs), dtype=float)
    from ._seat import seat_block      # here: _seat imports this module
    return Evaluation(seat=seat_block(model, inputs, modal=mf, exposure_h=design.exposure_h,
                                      seat_xy_weighted=(awx, awy)),
                      freq_hz=f, psd=psd[:, :3], rms=rms, seat_xy_weighted={"x": awx, "y": awy},
                      a_v=av, a8_eq19=a8, a8_eu=a8eu, eu_class=analytic.eu_class(a8=a8eu),
                      exposure_h=design.exposure_h, modes=analytic.modes(model),
                      coords=tuple(model.coords), tensile=tensile)


# ------------------------------------------------------------------ export
def _toml_str(s: str) -> str:
    return json.dumps(s, ensure_ascii=False)      # a JSON string is a valid TOML basic string


def export_toml(loaded: analytic.Params, current: analytic.Params, *, base: str,
                conditions: str = "") -> str:
    """The current design as a parameter set that ``--params`` and analytic.load_params accept.

    Parameters
    ----------
    loaded : the set the page started from (``base`` names it)
    current : the design on the page
    base : a shipped set's name or an absolute path of the loaded file
    conditions : one line on the terrain, speed and vehicle, kept as a TOML comment
        (a parameter set holds the vehicle only)

    Returns
    -------
    TOML text: ``base`` and one ``{value, note}`` per changed field, SI units.
    """
    lines = ["# written by `skidder explore`"]
    if conditions:
        lines.append(f"# judged under: {conditions}")
    lines += [f"base = {_toml_str(base)}",
              f"description = {_toml_str('explored from ' + (loaded.name or base))}", "", "[values]"]
    changed = [k for k, v in current.as_dict().items() if v != getattr(loaded, k)]
    for k in changed:
        old = getattr(loaded, k)
        note = f"set in skidder explore (was {old!r} in {loaded.name or base})"
        lines.append(f"{k} = {{ value = {getattr(current, k)!r}, note = {_toml_str(note)} }}")
    if not changed:
        lines.append("# no value changed from the base")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ Pareto front
@dataclass(frozen=True)
class ParetoFront:
    """A `skidder optimize --out DIR` result (optimize.json), as the page needs it.

    objective "weighted" | "unweighted"; names: design variables; front (n, 3),
    nominal (3,), optimum (3,): rms of z (m/s²), theta, phi (rad/s²); and the
    conditions it was computed under (terrain, speed_mps, track_model, seed, band_hz).
    """

    path: str
    objective: str
    names: tuple
    front: np.ndarray
    nominal: np.ndarray
    optimum: np.ndarray
    terrain: analytic.TerrainPSD
    speed_mps: float
    track_model: str
    seed: int
    band_hz: tuple
    params: str


_CH = ("z", "theta", "phi")


def load_pareto(path: str | Path) -> ParetoFront:
    """Read optimize.json (skidder.bridge.studies.ParetoResult.as_dict plus the run's settings)."""
    path = Path(path)
    if not path.is_file():
        raise ExplorerError(f"--pareto: {str(path)!r} does not exist; expected an optimize.json "
                            "written by `skidder optimize --out DIR`")
    try:
        # strict JSON, as skidder writes it: NaN and Infinity are not numbers of a front
        doc = json.loads(path.read_text(encoding="utf-8"), parse_constant=_refuse_constant)
        if isinstance(doc, dict) and "stop_cap" in doc and "chosen" in doc:
            raise ExplorerError(f"--pareto: {str(path)!r} is the seat study's optimize.json "
                                "(skidder optimize --seat); expected the ride front of "
                                "`skidder optimize --out DIR` without --seat")
        obj = lambda d: np.array([float(d["objectives"][c]) for c in _CH])  # noqa: E731
        front = np.array([obj(d) for d in doc["front"]])
        t = doc["terrain"]
        for i, d in enumerate(doc["front"]):
            for k, v in d["design"].items():
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ExplorerError(f"--pareto: {str(path)!r}: front[{i}].design.{k} = "
                                        f"{quoted(v)}; expected a finite number")
        if doc["objective"] not in ("weighted", "unweighted"):
            raise ExplorerError(f"--pareto: {str(path)!r}: objective {quoted(doc['objective'])}; "
                                "expected 'weighted' or 'unweighted'")
        return _finite_front(path, ParetoFront(
            path=str(path), objective=str(doc["objective"]),
            names=tuple(doc["front"][0]["design"]) if doc["front"] else (),
            front=front.reshape(-1, 3), nominal=obj(doc["nominal"]), optimum=obj(doc["optimum"]),
            terrain=analytic.TerrainPSD(float(t["alpha"]), float(t["beta"]), str(t["name"])),
            speed_mps=float(doc["speed_kmh"]) * KMH, track_model=str(doc["track_model"]),
            seed=int(doc.get("terrain_seed", 0)), band_hz=tuple(float(b) for b in doc["band_hz"]),
            params=str(doc.get("params", ""))))
    except (json.JSONDecodeError, KeyError, TypeError, IndexError, ValueError, AttributeError) as exc:
        if isinstance(exc, SkidderError):
            raise
        raise ExplorerError(f"--pareto: {str(path)!r} is not an optimize.json "
                            f"({type(exc).__name__}: {cut_message(exc, 200)}); expected the file `skidder optimize "
                            "--out DIR` writes") from None


def _refuse_constant(name):
    raise ValueError(f"{name} is not a number of strict JSON")


def _finite_front(path: Path, front: ParetoFront) -> ParetoFront:
    for what, arr in (("front", front.front), ("nominal", front.nominal), ("optimum", front.optimum)):
        bad = ~np.isfinite(arr) | (arr < 0)
        if bad.any():
            where = np.argwhere(bad)[0]
            raise ExplorerError(f"--pareto: {str(path)!r}: {what} objective {arr[tuple(where)]!r} at "
                                f"{where.tolist()}; expected finite rms >= 0")
    for name, v in (("terrain alpha", front.terrain.alpha), ("speed_kmh", front.speed_mps / KMH)):
        if not (math.isfinite(v) and v > 0):
            raise ExplorerError(f"--pareto: {str(path)!r}: {name} {v!r}; expected finite and > 0")
    lo, hi = front.band_hz
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise ExplorerError(f"--pareto: {str(path)!r}: band_hz {list(front.band_hz)!r}; expected "
                            "0 < LO < HI, finite")
    return front


def pareto_point(front: ParetoFront, params: analytic.Params) -> np.ndarray:
    """The design's objectives as the optimiser computed its front, (3,): the
    13-DOF model on analytic.design_inputs under the front's own conditions."""
    model = analytic.model13(params)
    inputs = analytic.design_inputs(params, front.terrain, front.speed_mps,
                                    track_model=front.track_model, seed=front.seed,
                                    band_hz=front.band_hz)
    r = analytic.ride_rms(model, inputs, band_hz=front.band_hz)[front.objective]
    return np.array([r[c] for c in _CH])
