"""Pareto optimisation of the torsio-elastic suspension (Sec. 6.1, Eq. 20, Table 6).

NSGA-II (pymoo) over the paper's design vector X = {k_y, k_z, k_t, c_z} within
its bounds, with the three weighted (or unweighted) rms accelerations as the
objectives; every population is evaluated in one `analytic.RideBatch` call.

The compromise is the front member that minimises Eq. (20),
``F(X) = K1 a_z + K2 a_theta + K3 a_phi``, with each objective *normalised by its
nominal value* (``a_i(X) / a_i(X_nominal)``): the paper adds m/s² and rad/s²
as they come, which lets the unit choice weigh the axes; normalised, F is the
weighted mean relative change and F(nominal) = 1. It is then refined by
L-BFGS-B on the same scalarised objective, started from the NSGA-II point, and
the NSGA-II value is *confirmed* when it lies within 1 % of the refined one.

Checkpoints: after every generation the whole algorithm state (population,
its random generator) and the archive of every design evaluated so far are
written atomically to the checkpoint file (a pickle — load only files you
wrote). An interrupted run keeps the archive including the unfinished
generation; resuming restores the state of the last finished generation and
serves already-evaluated designs from the archive, so a resumed run gives the
same result as an uninterrupted one, bit for bit. Method and results:
docs/optimisation.md.
"""

from __future__ import annotations

import hashlib
import io
import pickle
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from skidder.analytic import LazyModule, Params, SkidderError, WheelInput, model13
from skidder.analytic import PAPER_BOUNDS, RMS_CHANNELS, RMS_KINDS, RideBatch

from skidder.bridge.io import write_atomic

sopt = LazyModule("scipy.optimize")     # at first use: not with the package

__all__ = ["OptimizeError", "ParetoResult", "optimize", "confirm_engine", "check_weights", "scalarise", "refine",
           "OBJECTIVES", "DEFAULT_WEIGHTS", "CONFIRM_RTOL", "CHECKPOINT_FORMAT"]

OBJECTIVES = RMS_KINDS                     # ("unweighted", "weighted")
DEFAULT_WEIGHTS = (0.6, 0.3, 0.1)          # K1, K2, K3 of Eq. (20), the paper's choice
CONFIRM_RTOL = 0.01                        # the 1 % confirmation
CHECKPOINT_FORMAT = "skidder-optimize-checkpoint/1"


class OptimizeError(SkidderError):
    """Bad optimisation input or checkpoint; the message names the argument."""


def check_weights(weights) -> np.ndarray:
    """K1..K3: three finite values >= 0 summing to 1 (Eq. 20)."""
    w = np.asarray(weights, dtype=float)
    if w.shape != (3,) or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise OptimizeError(f"weights: {' '.join(f'{x:g}' for x in np.ravel(w))} must be three "
                            "finite values >= 0")
    if abs(w.sum() - 1.0) > 1e-6:
        raise OptimizeError(f"weights: {' '.join(f'{x:g}' for x in w)} sum to {w.sum():g}; "
                            "Eq. (20) needs K1+K2+K3 = 1")
    return w


def scalarise(F, weights, reference) -> np.ndarray:
    """Eq. (20) on normalised objectives: Σ K_i F_i / reference_i.

    F : (..., 3) rms values (z, theta, phi); reference : (3,) the nominal's.
    Returns (...,), dimensionless (1 at the reference).
    """
    return (np.asarray(F) / np.asarray(reference)) @ np.asarray(weights)


# ----------------------------------------------------------------------------- evaluation
class _Evaluator:
    """The batched objective with an archive of every design evaluated (and a cache)."""

    def __init__(self, batch: RideBatch, kind: int):
        self.batch = batch
        self.kind = kind
        self.X: list[np.ndarray] = []
        self.F: list[np.ndarray] = []
        self.cache: dict[bytes, np.ndarray] = {}
        self.calls = 0
        self.fail_at_call: int | None = None      # tests: simulate an interruption

    def load(self, X, F) -> None:
        for x, f in zip(X, F):
            self.cache[np.ascontiguousarray(x).tobytes()] = f
        self.X = [np.asarray(X)]
        self.F = [np.asarray(F)]

    def __call__(self, X) -> np.ndarray:
        self.calls += 1
        if self.fail_at_call is not None and self.calls >= self.fail_at_call:
            raise KeyboardInterrupt("simulated interruption")
        X = np.ascontiguousarray(X, dtype=float)
        keys = [x.tobytes() for x in X]
        todo = [i for i, k in enumerate(keys) if k not in self.cache]
        if todo:
            Fn = self.batch.rms(X[todo])[:, self.kind, :]
            for i, f in zip(todo, Fn):
                self.cache[keys[i]] = f
            self.X.append(X[todo])
            self.F.append(Fn)
        return np.array([self.cache[k] for k in keys])

    def archive(self) -> tuple[np.ndarray, np.ndarray]:
        n = self.batch.nominal().size
        if not self.X:
            return np.empty((0, n)), np.empty((0, 3))
        return np.concatenate(self.X), np.concatenate(self.F)


def _problem(evaluator: _Evaluator, xl, xu):
    from pymoo.core.problem import Problem

    class RideProblem(Problem):
        def __init__(self):
            super().__init__(n_var=len(xl), n_obj=3, xl=np.asarray(xl), xu=np.asarray(xu))

        def _evaluate(self, x, out, *args, **kwargs):
            out["F"] = evaluator(x)

    return RideProblem()


# ----------------------------------------------------------------------------- checkpoint
def _fingerprint(batch: RideBatch, objective: str, pop: int, seed: int, bounds) -> dict:
    h = hashlib.sha256()
    for a in (batch.inputs.freq_hz, batch.inputs.L):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(repr(sorted(batch.params.as_dict().items())).encode())
    return {"objective": objective, "pop": pop, "seed": seed, "names": list(batch.names),
            "bounds": [list(map(float, b)) for b in bounds], "band_hz": list(batch.band_hz),
            "model": h.hexdigest()}


def _dump_algorithm(algorithm) -> bytes:
    problem = algorithm.problem
    algorithm.problem = None           # the problem holds the evaluator; rebuilt on resume
    try:
        return pickle.dumps(algorithm, protocol=pickle.HIGHEST_PROTOCOL)
    finally:
        algorithm.problem = problem


def _write_checkpoint(path: Path, fingerprint: dict, state: bytes, n_gen: int,
                      evaluator: _Evaluator) -> None:
    X, F = evaluator.archive()
    buf = io.BytesIO()
    pickle.dump({"format": CHECKPOINT_FORMAT, "fingerprint": fingerprint, "n_gen": n_gen,
                 "algorithm": state, "archive_X": X, "archive_F": F}, buf,
                protocol=pickle.HIGHEST_PROTOCOL)
    write_atomic(path, buf.getvalue())


def _read_checkpoint(path: Path, fingerprint: dict) -> dict:
    if not path.is_file():
        raise OptimizeError(f"checkpoint: {str(path)!r} does not exist (nothing to resume)")
    try:
        data = pickle.loads(path.read_bytes())
    except Exception as exc:  # noqa: BLE001 - any unpickling failure is a bad file
        raise OptimizeError(f"checkpoint: {str(path)!r} is not a readable checkpoint "
                            f"({type(exc).__name__})") from None
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise OptimizeError(f"checkpoint: {str(path)!r} is not a {CHECKPOINT_FORMAT} file")
    old = data["fingerprint"]
    for key in fingerprint:
        if old.get(key) != fingerprint[key]:
            shown = "the vehicle/terrain/grid" if key == "model" else f"{old.get(key)!r}"
            raise OptimizeError(f"checkpoint: {str(path)!r} was written for {key} = {shown}; "
                                f"this run has {key} = {fingerprint[key]!r}")
    return data


# ----------------------------------------------------------------------------- NSGA-II
def _run_nsga2(batch, evaluator, *, pop, gen, seed, bounds, checkpoint, resume,
               fingerprint, progress):
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.termination.max_gen import MaximumGenerationTermination

    xl, xu = np.array(bounds).T
    problem = _problem(evaluator, xl, xu)
    if resume:
        data = _read_checkpoint(checkpoint, fingerprint)
        if data["n_gen"] > gen:
            raise OptimizeError(f"gen: {gen} is below the {data['n_gen']} generations the "
                                "checkpoint already holds")
        evaluator.load(data["archive_X"], data["archive_F"])
        algorithm = pickle.loads(data["algorithm"]) if data["algorithm"] else None
    else:
        algorithm = None
    if algorithm is None:
        algorithm = NSGA2(pop_size=pop, eliminate_duplicates=True)
        algorithm.setup(problem, termination=MaximumGenerationTermination(gen), seed=seed,
                        verbose=False)
    else:
        algorithm.problem = problem
        algorithm.termination = MaximumGenerationTermination(gen)
    def generations_done():            # pymoo's n_gen is the *next* generation's number
        return algorithm.n_gen - 1 if algorithm.is_initialized else 0

    state = _dump_algorithm(algorithm) if algorithm.is_initialized else b""
    done = generations_done()
    try:
        while algorithm.has_next():
            algorithm.next()
            done = generations_done()
            if checkpoint is not None:
                state = _dump_algorithm(algorithm)
                _write_checkpoint(checkpoint, fingerprint, state, done, evaluator)
            if progress is not None:
                progress(done, gen, evaluator)
    except BaseException:
        # keep every design evaluated so far, with the last whole generation's state
        if checkpoint is not None:
            _write_checkpoint(checkpoint, fingerprint, state, done if state else 0, evaluator)
        raise
    opt = algorithm.opt
    return opt.get("X"), opt.get("F")


# ----------------------------------------------------------------------------- refinement
def refine(batch: RideBatch, kind: int, x0, weights, reference, bounds, *,
           h: float = 1e-5):
    """Local minimum of the scalarised objective from x0 (L-BFGS-B in the unit box).

    The gradient is central differences with step ``h`` in box-normalised
    coordinates, all 2d + 1 designs in one batched call; the rms values are
    exact to ~1e-14 relative on the fixed grid, so its error is ~1e-9.

    Returns (x (d,), F (3,), J, scipy OptimizeResult).
    """
    lo, hi = np.array(bounds, dtype=float).T
    span = hi - lo
    d = lo.size
    w = check_weights(weights)

    def fg(u):
        U = np.tile(u, (2 * d + 1, 1))
        step = np.zeros(d)
        for i in range(d):
            up, dn = min(u[i] + h, 1.0), max(u[i] - h, 0.0)
            U[1 + 2 * i, i], U[2 + 2 * i, i] = up, dn
            step[i] = up - dn
        J = scalarise(batch.rms(lo + span * U)[:, kind, :], w, reference)
        return float(J[0]), (J[1::2] - J[2::2]) / step

    u0 = np.clip((np.asarray(x0, dtype=float) - lo) / span, 0.0, 1.0)
    res = sopt.minimize(fg, u0, jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * d,
                        options={"ftol": 1e-10, "gtol": 1e-7, "maxiter": 200})
    x = lo + span * res.x
    F = batch.rms(x)[0, kind, :]
    return x, F, float(scalarise(F, w, reference)), res


# ----------------------------------------------------------------------------- result
@dataclass(frozen=True)
class ParetoResult:
    """Outcome of `optimize`. Designs in SI (N/m, N·m/rad, N·s/m), objectives in
    m/s² (z) and rad/s² (theta, phi), of kind ``objective``.

    names (d,); bounds (d, 2); front_X (m, d), front_F (m, 3): the final
    population's non-dominated set; nominal_X, nominal_F; compromise_X,
    compromise_F, compromise_J: the front member minimising `scalarise`;
    refined_X, refined_F, refined_J: its L-BFGS-B refinement, confirmed when
    ``confirm_rel = (compromise_J − refined_J)/refined_J <= CONFIRM_RTOL``;
    other_kind_*: the other rms kind of nominal and compromise; deflection_*:
    rms rear vertical suspension deflection, m; archive_X, archive_F: every
    design evaluated; n_gen.
    """

    objective: str
    weights: tuple[float, float, float]
    seed: int
    pop: int
    gen: int
    names: tuple[str, ...]
    bounds: np.ndarray
    front_X: np.ndarray
    front_F: np.ndarray
    nominal_X: np.ndarray
    nominal_F: np.ndarray
    compromise_X: np.ndarray
    compromise_F: np.ndarray
    compromise_J: float
    refined_X: np.ndarray
    refined_F: np.ndarray
    refined_J: float
    confirm_rel: float
    other_kind_nominal: np.ndarray
    other_kind_compromise: np.ndarray
    deflection_nominal_m: float
    deflection_optimum_m: float
    archive_X: np.ndarray = field(repr=False)
    archive_F: np.ndarray = field(repr=False)

    @property
    def confirmed(self) -> bool:
        """NSGA-II compromise within CONFIRM_RTOL of the local refinement."""
        return self.confirm_rel <= CONFIRM_RTOL

    def _design(self, x) -> dict:
        short = {"ky": "ky", "kz": "kz", "kt": "kt", "cz": "cz"}
        return {short.get(n, n): float(v) for n, v in zip(self.names, x)}

    def _obj(self, f) -> dict:
        return {c: float(v) for c, v in zip(RMS_CHANNELS, f)}

    def as_dict(self) -> dict:
        """The issue's JSON shape ("optimum", "nominal", "front"), plus the run's record."""
        other = "unweighted" if self.objective == "weighted" else "weighted"
        return {
            "optimum": {"design": self._design(self.compromise_X),
                        "objectives": self._obj(self.compromise_F)},
            "nominal": {"design": self._design(self.nominal_X),
                        "objectives": self._obj(self.nominal_F)},
            "front": [{"design": self._design(x), "objectives": self._obj(f)}
                      for x, f in zip(self.front_X, self.front_F)],
            "objective": self.objective, "seed": self.seed, "pop": self.pop, "gen": self.gen,
            "weights": list(self.weights),
            "scalarisation": "Eq. (20) on objectives normalised by the nominal's: "
                             "sum K_i a_i(X) / a_i(X_nominal)",
            "scalarised": {"nominal": 1.0, "optimum": self.compromise_J,
                           "refined": self.refined_J},
            "refined": {"design": self._design(self.refined_X),
                        "objectives": self._obj(self.refined_F),
                        "relative_difference": self.confirm_rel,
                        "confirmed": self.confirmed, "rtol": CONFIRM_RTOL},
            "other_kind": {"kind": other, "nominal": self._obj(self.other_kind_nominal),
                           "optimum": self._obj(self.other_kind_compromise)},
            "deflection_rms_m": {"nominal": self.deflection_nominal_m,
                                 "optimum": self.deflection_optimum_m},
            "bounds": {n: [float(a), float(b)] for n, (a, b) in zip(self.names, self.bounds)},
            "n_evaluated": int(len(self.archive_X)),
        }


def optimize(params: Params, inputs: WheelInput, *, objective: str = "weighted",
             pop: int = 100, gen: int = 100, seed: int = 0, weights=DEFAULT_WEIGHTS,
             bounds=None, band_hz=(0.5, 20.0), checkpoint=None, resume: bool = False,
             progress=None, _fail_at_call: int | None = None) -> ParetoResult:
    """NSGA-II Pareto set, Eq. (20) compromise and its local confirmation.

    Parameters
    ----------
    params : Params (the nominal vehicle; the design overrides ``bounds``' fields)
    inputs : WheelInput (see `analytic.design_inputs`)
    objective : "weighted" (ISO 2631-1 Wk, We) or "unweighted" rms
    pop, gen : population size and number of generations (pop·gen designs)
    seed : NSGA-II seed (sampling, mating, mutation)
    weights : K1, K2, K3 (>= 0, sum 1)
    bounds : {name: (low, high)} SI; default the paper's (Sec. 6.1)
    checkpoint : path written after every generation (or None)
    resume : continue the run stored in ``checkpoint``
    progress : optional callable (n_gen_done, gen, evaluator) per generation

    Returns
    -------
    ParetoResult
    """
    if objective not in OBJECTIVES:
        raise OptimizeError(f"objective: {objective!r}; expected one of {', '.join(OBJECTIVES)}")
    for name, v, low in (("pop", pop, 4), ("gen", gen, 1)):
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            raise OptimizeError(f"{name}: {v!r} must be an integer >= {low}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise OptimizeError(f"seed: {seed!r} must be an integer >= 0")
    w = check_weights(weights)
    bounds = dict(PAPER_BOUNDS if bounds is None else bounds)
    if not bounds:
        raise OptimizeError("bounds: empty; give {name: (low, high)} for at least one parameter")
    names = tuple(bounds)
    b = np.array([bounds[n] for n in names], dtype=float)
    if b.ndim != 2 or b.shape[1] != 2 or np.any(~np.isfinite(b)) or np.any(b[:, 0] >= b[:, 1]):
        raise OptimizeError(f"bounds: {bounds!r} must map names to (low, high), low < high")
    if resume and checkpoint is None:
        raise OptimizeError("resume: needs a checkpoint file")
    checkpoint = None if checkpoint is None else Path(checkpoint)
    kind = OBJECTIVES.index(objective)
    batch = RideBatch(params, names, inputs, band_hz=band_hz)
    evaluator = _Evaluator(batch, kind)
    evaluator.fail_at_call = _fail_at_call
    fp = _fingerprint(batch, objective, pop, seed, b)

    front_X, front_F = _run_nsga2(batch, evaluator, pop=pop, gen=gen, seed=seed, bounds=b,
                                  checkpoint=checkpoint, resume=resume, fingerprint=fp,
                                  progress=progress)
    # sort the front for a stable, readable output (by z, then theta)
    order = np.lexsort((front_F[:, 1], front_F[:, 0]))
    front_X, front_F = front_X[order], front_F[order]

    x_nom = batch.nominal()
    r_nom = batch.rms(x_nom)[0]
    F_nom = r_nom[kind]
    J = scalarise(front_F, w, F_nom)
    i = int(np.argmin(J))
    x_c, F_c, J_c = front_X[i], front_F[i], float(J[i])
    x_r, F_r, J_r, _ = refine(batch, kind, x_c, w, F_nom, b)
    if J_r > J_c:                       # L-BFGS-B never ends above its start; guard anyway
        x_r, F_r, J_r = x_c, F_c, J_c
    r_c = batch.rms(x_c)[0]
    defl = batch.deflection_rms(np.stack([x_nom, x_c]))
    X_all, F_all = evaluator.archive()
    return ParetoResult(
        objective=objective, weights=tuple(float(v) for v in w), seed=seed, pop=pop, gen=gen,
        names=names, bounds=b, front_X=front_X, front_F=front_F,
        nominal_X=x_nom, nominal_F=F_nom, compromise_X=x_c, compromise_F=F_c,
        compromise_J=J_c, refined_X=x_r, refined_F=F_r, refined_J=J_r,
        confirm_rel=(J_c - J_r) / J_r,
        other_kind_nominal=r_nom[1 - kind], other_kind_compromise=r_c[1 - kind],
        deflection_nominal_m=float(defl[0]), deflection_optimum_m=float(defl[1]),
        archive_X=X_all, archive_F=F_all)


# ----------------------------------------------------------------------------- engine check
def confirm_engine(params: Params, result: ParetoResult, psd, speed_mps: float, *,
                   duration_s: float = 300.0, seed: int = 0, track_model: str = "paper-mean",
                   band_hz=(0.5, 20.0)) -> dict:
    """Rerun the nominal and the optimum through the MuJoCo twin (bonded tires).

    Both designs drive over the *same* synthesised heightfield (seeded), so the
    change from nominal to optimum is compared like for like: engine Welch PSDs
    against the analytic PSD as Welch estimates it over that heightfield
    (`skidder.bridge.compare.compare`), both integrated by `band_rms` unweighted and
    with Wk (z) / We (theta, phi). Returns, per kind and channel, the rms of both
    designs from the engine and from the analytic reference and their relative
    changes.
    """
    from skidder.analytic import RIDE_CHANNELS, band_rms

    from skidder.bridge.compare import analytic_reference, compare
    from skidder.bridge.engine import RunSpec, build, simulate
    from skidder.bridge.terrain import synthesize

    designs = {"nominal": result.nominal_X, "optimum": result.compromise_X}
    variants = {k: params.replace(**dict(zip(result.names, x))) for k, x in designs.items()}
    hf = synthesize(psd, params, speed_mps=speed_mps, duration_s=duration_s, seed=seed,
                    track_model=track_model)
    specs = [RunSpec(build(p, vehicle="13dof", tires="bonded", hfield=hf, speed_mps=speed_mps),
                     hf, speed_mps, label=k) for k, p in variants.items()]
    runs = simulate(specs, duration_s=duration_s)     # both designs in parallel threads
    out = {"duration_s": duration_s, "seed": seed, "track_model": track_model,
           "tires": "bonded", "band_hz": list(band_hz)}
    rms = {}
    for (k, p), run in zip(variants.items(), runs):
        comp = compare(run, analytic_reference(model13(p), hf, speed_mps, run.dt_s), budget=False)
        rms[k] = {}
        for kind in RMS_KINDS:
            rms[k][kind] = {}
            for ch, (_, wname) in RIDE_CHANNELS.items():
                c = comp.channels[ch]
                w = wname if kind == "weighted" else None
                rms[k][kind][ch] = {
                    src: float(band_rms(c.freq_hz, getattr(c, f"psd_{src}"), band_hz=band_hz,
                                        weighting=w)) for src in ("engine", "analytic")}
    out["rms"] = rms
    out["change"] = {kind: {ch: {src: rms["optimum"][kind][ch][src] / rms["nominal"][kind][ch][src] - 1
                                 for src in ("engine", "analytic")}
                            for ch in RMS_CHANNELS} for kind in RMS_KINDS}
    return out

