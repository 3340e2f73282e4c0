"""The design question (issue 28, item 5): the seat together with the axle suspension.

- `optimize_seat`: NSGA-II (pymoo, as `optimize`) over the axle's k_y, k_z, k_t, c_z and
  the seat's stiffness and damping (``seat_k``, ``seat_c``), every population in one
  `analytic.SeatBatch` call. Two objectives, both minimised: the Wk-weighted rms at the
  seat-occupant interface (m/s²) and the linear model's probability of being beyond an
  end-stop, P = Phi(-up/sigma) + Phi(-down/sigma) from the travel variance (1). The
  chosen design: the front member of lowest interface rms whose P is at most
  ``stop_cap`` (if none is, the member of lowest P, flagged).
- `four_way`: axle suspension alone, seat alone, both, neither, on terrains and speeds:
  A(8) (EU) at the operator and end-stop impacts per hour from the linear model (Rice's
  crossings of both stop levels). "No axle suspension" is the conventional vehicle
  (``table3-unsuspended``, 3-DOF), "no suspension seat" the shipped cushion seat.
- `engine_confirmation`: the same cases measured by a ``run(case, seed)`` callable
  (the engine twin's seat once it has one) with Student-t 95 % intervals over seeds.

Method and numbers: docs/seat.md, 'The design question'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from skidder import analytic
from skidder.analytic import (PAPER_BOUNDS, SEAT_BOUNDS, Params, SeatBatch, SkidderError,
                              WheelInput)

__all__ = ["SeatDesignResult", "SeatCase", "optimize_seat", "four_way", "four_way_cases",
           "engine_confirmation", "SEAT_DESIGN_OBJECTIVES", "DEFAULT_STOP_CAP",
           "FOUR_WAY_CELLS", "FOUR_WAY_LABELS"]

#: The two objectives, keys of `SeatBatch.evaluate`.
SEAT_DESIGN_OBJECTIVES = ("interface_z_weighted", "stop_fraction")
#: Default cap on the linear fraction of time beyond a stop for the chosen design.
DEFAULT_STOP_CAP = 0.05
#: The headline table's terrains and speeds (km/h).
FOUR_WAY_CELLS = (("forestry", 5.0), ("forestry", 10.0), ("pasture", 5.0), ("pasture", 10.0))
#: (label, vehicle parameter set, seat) of the four cases.
FOUR_WAY_LABELS = (("neither", "table3-unsuspended", "cushion"),
                   ("axle suspension alone", "table3", "cushion"),
                   ("seat alone", "table3-unsuspended", "suspension"),
                   ("both", "table3", "suspension"))


class SeatDesignError(SkidderError):
    """Bad input to the seat design study; the message names the argument."""


@dataclass(frozen=True)
class SeatDesignResult:
    """Outcome of `optimize_seat`. Designs SI (N/m, N m/rad, N s/m), objectives
    interface Wk rms (m/s²) and P beyond a stop (1).

    names (d,); bounds (d, 2); front_X (m, d), front_F (m, 2); nominal_X, chosen_X (d,);
    nominal, chosen: `SeatBatch.evaluate` of each ({key: float}); cap_met: whether the
    chosen design's P is within ``stop_cap``; archive_n: designs evaluated.
    """

    names: tuple[str, ...]
    bounds: np.ndarray
    pop: int
    gen: int
    seed: int
    stop_cap: float
    front_X: np.ndarray
    front_F: np.ndarray
    nominal_X: np.ndarray
    nominal: dict
    chosen_X: np.ndarray
    chosen: dict
    cap_met: bool
    archive_n: int
    rule: str = field(default="")

    def as_dict(self) -> dict:
        d = lambda x: {n: float(v) for n, v in zip(self.names, x)}        # noqa: E731
        return {"names": list(self.names), "pop": self.pop, "gen": self.gen, "seed": self.seed,
                "objectives": list(SEAT_DESIGN_OBJECTIVES), "stop_cap": self.stop_cap,
                "rule": self.rule, "cap_met": self.cap_met,
                "bounds": {n: [float(a), float(b)] for n, (a, b) in zip(self.names, self.bounds)},
                "nominal": {"design": d(self.nominal_X), "values": self.nominal},
                "chosen": {"design": d(self.chosen_X), "values": self.chosen},
                "front": [{"design": d(x), "objectives": dict(zip(SEAT_DESIGN_OBJECTIVES,
                                                                  map(float, f)))}
                          for x, f in zip(self.front_X, self.front_F)],
                "n_evaluated": self.archive_n}


def _choose(F, stop_cap):
    """Index of the chosen front member and whether the cap was met."""
    ok = np.flatnonzero(F[:, 1] <= stop_cap)
    if ok.size:
        return int(ok[np.argmin(F[ok, 0])]), True
    return int(np.argmin(F[:, 1])), False


def optimize_seat(params: Params, inputs: WheelInput, *, pop: int = 100, gen: int = 100,
                  seed: int = 0, bounds=None, stop_cap: float = DEFAULT_STOP_CAP,
                  band_hz=(0.5, 20.0), exposure_h: float = 8.0) -> SeatDesignResult:
    """NSGA-II over axle and seat: interface weighted rms against the stop probability.

    Parameters
    ----------
    params : Params with a seat (the nominal design)
    inputs : WheelInput (see `analytic.design_inputs`)
    pop, gen : population and generations; seed : NSGA-II's
    bounds : {name: (low, high)} SI, names fields of Params or ``seat_k``/``seat_c``;
        default the paper's box for k_y, k_z, k_t, c_z and `analytic.SEAT_BOUNDS`
    stop_cap : the chosen design's largest P beyond a stop, in (0, 1)
    band_hz, exposure_h : as `SeatBatch`

    Returns
    -------
    SeatDesignResult
    """
    if params.seat is None:
        raise SeatDesignError(f"params: {params.name!r} has no seat; expected a set with a seat "
                              "(e.g. --seat suspension)")
    for name, v, low in (("pop", pop, 4), ("gen", gen, 1)):
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            raise SeatDesignError(f"{name}: {v!r} must be an integer >= {low}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SeatDesignError(f"seed: {seed!r} must be an integer >= 0")
    if not (isinstance(stop_cap, (int, float)) and 0 < stop_cap < 1):
        raise SeatDesignError(f"stop_cap: {stop_cap!r} must be in (0, 1) (a fraction of time)")
    bounds = dict({**PAPER_BOUNDS, **SEAT_BOUNDS} if bounds is None else bounds)
    names = tuple(bounds)
    b = np.array([bounds[n] for n in names], dtype=float)
    if b.ndim != 2 or b.shape[1] != 2 or np.any(~np.isfinite(b)) or np.any(b[:, 0] >= b[:, 1]):
        raise SeatDesignError(f"bounds: {bounds!r} must map names to (low, high), low < high")
    batch = SeatBatch(params, names, inputs, band_hz=band_hz, exposure_h=exposure_h)

    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    count = [0]

    class SeatProblem(Problem):
        def __init__(self):
            super().__init__(n_var=len(names), n_obj=2, xl=b[:, 0], xu=b[:, 1])

        def _evaluate(self, x, out, *args, **kwargs):
            ev = batch.evaluate(x)
            count[0] += len(x)
            out["F"] = np.column_stack([ev[k] for k in SEAT_DESIGN_OBJECTIVES])

    res = minimize(SeatProblem(), NSGA2(pop_size=pop, eliminate_duplicates=True),
                   ("n_gen", gen), seed=seed, verbose=False)
    X, F = np.atleast_2d(res.X), np.atleast_2d(res.F)
    order = np.argsort(F[:, 0], kind="stable")
    X, F = X[order], F[order]
    i, met = _choose(F, stop_cap)
    x_nom = batch.nominal()
    ev = batch.evaluate(np.stack([x_nom, X[i]]))
    row = lambda j: {k: float(v[j]) for k, v in ev.items()}              # noqa: E731
    rule = (f"lowest interface weighted rms on the front with P(beyond a stop) <= {stop_cap:g}"
            + ("" if met else "; no front member met the cap: the lowest P instead"))
    return SeatDesignResult(names=names, bounds=b, pop=pop, gen=gen, seed=seed,
                            stop_cap=float(stop_cap), front_X=X, front_F=F, nominal_X=x_nom,
                            nominal=row(0), chosen_X=X[i], chosen=row(1), cap_met=met,
                            archive_n=count[0], rule=rule)


# ----------------------------------------------------------------------------- four-way
@dataclass(frozen=True)
class SeatCase:
    """One cell of the headline table: a vehicle with its seat on a terrain at a speed.

    label : the case ("both", ...); params : Params with a seat; terrain : preset name;
    speed_kmh : km/h.
    """

    label: str
    params: Params
    terrain: str
    speed_kmh: float


def four_way_cases(*, cells=FOUR_WAY_CELLS, extra=None) -> list[SeatCase]:
    """The four cases of `FOUR_WAY_LABELS` (and ``extra``: {label: Params with a seat}) on
    every (terrain, km/h) of ``cells``."""
    variants = [(lab, analytic.load_params(vs).replace(seat=seat)) for lab, vs, seat in FOUR_WAY_LABELS]
    variants += list((extra or {}).items())
    return [SeatCase(lab, p, t, float(v)) for t, v in cells for lab, p in variants]


def _linear(case: SeatCase, *, track_model, seed, freq_hz, band_hz, exposure_h) -> dict:
    p = case.params
    model = analytic.model13(p) if p.vehicle == "13dof" else analytic.model3(p)
    inputs = analytic.wheel_input(freq_hz, analytic.terrain(case.terrain), case.speed_kmh / 3.6,
                                  wheelbase_m=p.WB, half_track_m=p.T, track_model=track_model,
                                  seed=seed)
    e = analytic.seat_exposure(model, inputs, band_hz=band_hz, exposure_h=exposure_h)
    return {"label": case.label, "params": p.name, "vehicle": p.vehicle, "seat": p.seat.name,
            "terrain": case.terrain, "speed_kmh": case.speed_kmh,
            "a8_operator": e["interface"]["a8_eu"], "a8_floor": e["floor"]["a8_eu"],
            "interface_z_weighted": e["interface"]["z_weighted"],
            "floor_z_weighted": e["floor"]["z_weighted"],
            "x_weighted": e["x_weighted"], "y_weighted": e["y_weighted"],
            "travel_rms_m": e["travel_rms_m"], "stop_fraction": e["stop_fraction"],
            "impacts_per_h": e["stop_crossings_per_h"]}


def four_way(*, cases=None, track_model: str = "paper-mean", seed: int = 0, freq_hz=None,
             band_hz=(0.5, 20.0), exposure_h: float = 8.0) -> list[dict]:
    """The headline table from the linear models, one row per case and cell.

    Parameters
    ----------
    cases : list of SeatCase (default `four_way_cases()`)
    track_model, seed : the wheel input's (default the expectation over Eq. 10's draws)
    freq_hz : grid, Hz (default 0.1-30 Hz at 0.01 Hz, `skidder response`'s)
    band_hz : weighted-rms band, Hz; exposure_h : T_e for A(8), h

    Returns
    -------
    list of dict: label, params, vehicle, seat, terrain, speed_kmh; a8_operator (EU A(8)
    at the seat-occupant interface), a8_floor, interface_z_weighted, floor_z_weighted,
    x_weighted, y_weighted (m/s²); travel_rms_m (m); stop_fraction (1); impacts_per_h
    (Rice's crossings of either stop level, the linear model's end-stop impacts, 1/h).
    """
    f = np.arange(0.1, 30.0 + 1e-9, 0.01) if freq_hz is None else np.asarray(freq_hz, float)
    return [_linear(c, track_model=track_model, seed=seed, freq_hz=f, band_hz=band_hz,
                    exposure_h=exposure_h) for c in (four_way_cases() if cases is None else cases)]


# ----------------------------------------------------------------------------- engine hook
def _t_interval(x, level):
    from scipy import stats
    x = np.asarray(x, dtype=float)
    m = float(x.mean())
    if x.size < 2:
        return m, None, None
    lo, hi = stats.t.interval(level, x.size - 1, loc=m, scale=stats.sem(x))
    return m, float(lo), float(hi)


def engine_confirmation(cases, run, *, seeds=(0, 1, 2, 3), level: float = 0.95) -> list[dict]:
    """The headline table measured: each case on each seed through ``run``, with intervals.

    Parameters
    ----------
    cases : iterable of SeatCase
    run : callable (case, seed) -> {"a8": m/s², "impacts_per_h": 1/h}: one measured run
        (the engine twin with the seat's stops and friction, on the heightfield of
        ``seed``). Until the engine has a seat this is a hook: tests pass a fake.
    seeds : terrain realisations (independent draws: a Student-t interval of the mean)
    level : the interval's confidence

    Returns
    -------
    list of dict per case: label, terrain, speed_kmh, n, and for "a8" and "impacts_per_h"
    {"mean", "lo", "hi", "values"} (lo, hi None for one seed).
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise SeatDesignError("seeds: give at least one seed")
    if not (0 < level < 1):
        raise SeatDesignError(f"level: {level!r} must be in (0, 1)")
    out = []
    for case in cases:
        got = [run(case, s) for s in seeds]
        row = {"label": case.label, "terrain": case.terrain, "speed_kmh": case.speed_kmh,
               "seat": case.params.seat.name if case.params.seat else None,
               "params": case.params.name, "n": len(seeds), "seeds": seeds}
        for key in ("a8", "impacts_per_h"):
            vals = [float(g[key]) for g in got]
            if not all(math.isfinite(v) for v in vals):
                raise SeatDesignError(f"run: {key} of case {case.label!r} is not finite: {vals}")
            m, lo, hi = _t_interval(vals, level)
            row[key] = {"mean": m, "lo": lo, "hi": hi, "values": vals}
        out.append(row)
    return out
