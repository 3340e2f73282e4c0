"""NSGA-II optimisation, checkpoint/resume, local confirmation, and the CLI
(skidder.bridge.studies, skidder.bridge.cli._design)."""

import json
import pickle

import numpy as np
import pytest

from skidder import analytic
from skidder.analytic import PAPER_BOUNDS, design_inputs
from skidder.bridge import cli
from skidder.bridge.studies import (CHECKPOINT_FORMAT, CONFIRM_RTOL, OptimizeError, optimize,
                              scalarise)

SPEED = 5 / 3.6
SMALL = dict(pop=16, gen=6, seed=3)        # 96 designs: enough to exercise every path


@pytest.fixture(scope="module")
def params():
    return analytic.load_params("table3")


@pytest.fixture(scope="module")
def inputs(params):
    return design_inputs(params, analytic.terrain("forestry"), SPEED)


@pytest.fixture(scope="module")
def small(params, inputs):
    return optimize(params, inputs, **SMALL)


def _same(a, b):
    """Two results are the same run: identical fronts, archives and compromise."""
    np.testing.assert_array_equal(a.front_X, b.front_X)
    np.testing.assert_array_equal(a.front_F, b.front_F)
    np.testing.assert_array_equal(a.archive_X, b.archive_X)
    np.testing.assert_array_equal(a.archive_F, b.archive_F)
    np.testing.assert_array_equal(a.compromise_X, b.compromise_X)


def test_reproducible_with_seed(params, inputs, small):
    _same(small, optimize(params, inputs, **SMALL))
    other = optimize(params, inputs, **(SMALL | {"seed": 4}))
    assert not np.array_equal(other.archive_X, small.archive_X)
    assert len(small.archive_X) == SMALL["pop"] * SMALL["gen"]


def test_resume_from_checkpoint_equals_uninterrupted(params, inputs, small, tmp_path):
    ck = tmp_path / "run.ckpt"
    half = optimize(params, inputs, **(SMALL | {"gen": 3}), checkpoint=ck)
    data = pickle.loads(ck.read_bytes())
    assert data["format"] == CHECKPOINT_FORMAT and data["n_gen"] == 3
    np.testing.assert_array_equal(data["archive_X"], half.archive_X)
    resumed = optimize(params, inputs, **SMALL, checkpoint=ck, resume=True)
    _same(resumed, small)


def test_interrupted_run_keeps_designs_and_resumes(params, inputs, small, tmp_path):
    ck = tmp_path / "run.ckpt"
    # the evaluator is called once per generation; fail on the 5th call
    with pytest.raises(KeyboardInterrupt):
        optimize(params, inputs, **SMALL, checkpoint=ck, _fail_at_call=5)
    data = pickle.loads(ck.read_bytes())
    assert data["n_gen"] == 4
    assert len(data["archive_X"]) == 4 * SMALL["pop"]       # nothing evaluated is lost
    np.testing.assert_array_equal(data["archive_X"], small.archive_X[:4 * SMALL["pop"]])
    _same(optimize(params, inputs, **SMALL, checkpoint=ck, resume=True), small)


def test_interrupted_before_first_generation_resumes(params, inputs, small, tmp_path):
    ck = tmp_path / "run.ckpt"
    with pytest.raises(KeyboardInterrupt):
        optimize(params, inputs, **SMALL, checkpoint=ck, _fail_at_call=1)
    assert pickle.loads(ck.read_bytes())["n_gen"] == 0
    _same(optimize(params, inputs, **SMALL, checkpoint=ck, resume=True), small)


def test_checkpoint_of_another_run_is_refused(params, inputs, tmp_path):
    ck = tmp_path / "run.ckpt"
    optimize(params, inputs, **(SMALL | {"gen": 2}), checkpoint=ck)
    with pytest.raises(OptimizeError, match="checkpoint: .* pop = 16; this run has pop = 20"):
        optimize(params, inputs, **(SMALL | {"pop": 20}), checkpoint=ck, resume=True)
    with pytest.raises(OptimizeError, match="vehicle/terrain/grid"):
        optimize(params.replace(CT=5000.0), inputs, **SMALL, checkpoint=ck, resume=True)
    with pytest.raises(OptimizeError, match="gen: 1 is below the 2 generations"):
        optimize(params, inputs, **(SMALL | {"gen": 1}), checkpoint=ck, resume=True)
    bad = tmp_path / "bad.ckpt"
    bad.write_bytes(b"not a pickle")
    with pytest.raises(OptimizeError, match="not a readable checkpoint"):
        optimize(params, inputs, **SMALL, checkpoint=bad, resume=True)


def test_refinement_confirms_the_nsga2_compromise(params, inputs):
    """The issue's check: the NSGA-II point is within 1 % of the local optimum of
    the scalarised objective (L-BFGS-B from that point; it can only go down).

    The scalarised objective is smooth and its minimum lies on the bounds of k_z,
    k_t, c_z (docs/optimisation.md), so even 240 designs land within 0.1 % (measured
    0.04-0.07 % for seeds 0-2); 100 x 100 gives 3e-7."""
    res = optimize(params, inputs, pop=24, gen=10, seed=0)
    assert res.confirm_rel <= CONFIRM_RTOL
    assert res.confirmed
    # the compromise improves on the nominal design: F(nominal) = 1 by the normalisation
    assert res.compromise_J < 1.0
    # and lies within the paper's bounds
    lo, hi = res.bounds.T
    assert np.all(res.compromise_X >= lo) and np.all(res.compromise_X <= hi)
    # independent of the optimiser: no design of a 6^4 grid over the bounds beats the
    # refined optimum (L-BFGS-B stops within ~1e-7 relative of a minimum)
    from skidder.analytic import RideBatch
    from skidder.analytic import RMS_KINDS
    batch = RideBatch(params, res.names, inputs)
    axes = [np.linspace(a, b, 6) for a, b in res.bounds]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
    J_grid = scalarise(batch.rms(grid)[:, RMS_KINDS.index(res.objective)], res.weights, res.nominal_F)
    assert res.refined_J <= J_grid.min() * (1 + 1e-6)


def test_front_is_non_dominated(small):
    F = small.front_F
    for i in range(len(F)):
        dominated = np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1)
        assert not dominated.any()


def test_json_shape_of_the_issue(small):
    d = small.as_dict()
    design, objectives = {"ky", "kz", "kt", "cz"}, {"z", "theta", "phi"}
    for key in ("optimum", "nominal"):
        assert set(d[key]) == {"design", "objectives"}
        assert set(d[key]["design"]) == design and set(d[key]["objectives"]) == objectives
    assert d["front"] and all(set(e) == {"design", "objectives"} for e in d["front"])
    assert all(set(e["design"]) == design for e in d["front"])
    assert d["nominal"]["design"] == {"ky": 185e3, "kz": 185e3, "kt": 125e3, "cz": 4e3}
    assert d["seed"] == SMALL["seed"]
    json.dumps(d)                                    # plain JSON types only


@pytest.mark.parametrize("kwargs, match", [
    (dict(objective="comfort"), "objective: 'comfort'"),
    (dict(pop=2), "pop: 2 must be an integer >= 4"),
    (dict(gen=0), "gen: 0"),
    (dict(seed=-1), "seed: -1"),
    (dict(weights=(0.5, 0.5, 0.5)), "sum to 1.5"),
    (dict(weights=(1.2, -0.1, -0.1)), ">= 0"),
    (dict(weights=(1.0, 0.0)), "three"),
    (dict(bounds={"kz": (3e5, 7e4)}), "low < high"),
    (dict(bounds={}), "bounds: empty"),
    (dict(resume=True), "resume: needs a checkpoint"),
], ids=["objective", "pop", "gen", "seed", "weights-sum", "weights-negative",
        "weights-count", "bounds", "bounds-empty", "resume"])
def test_optimize_errors(params, inputs, kwargs, match):
    with pytest.raises(OptimizeError, match=match):
        optimize(params, inputs, **(SMALL | kwargs))


# ----------------------------------------------------------------------------- CLI
def _cli(argv, capsys):
    code = cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def existing(tmp_path):
    f = tmp_path / "exists.ckpt"
    f.write_bytes(b"x")
    return f


@pytest.mark.parametrize("argv, match", [
    (["optimize", "--pop", "2"], "--pop: 2 must be an integer in 4 .. 20,000"),
    (["optimize", "--gen", "0"], "--gen: 0"),
    (["optimize", "--seed", "-1"], "--seed: -1"),
    (["optimize", "--weights", "0.5", "0.5", "0.5"], "--weights: .* sum to 1.5"),
    (["optimize", "--weights", "1.2", "-0.1", "-0.1"], "--weights: .* >= 0"),
    (["optimize", "--resume"], "--resume: needs --checkpoint"),
    (["optimize", "--checkpoint", "{tmp}/none.ckpt", "--resume"], "--checkpoint: .* does not exist"),
    (["optimize", "--checkpoint", "{existing}"], "--checkpoint: .* exists; add --resume"),
    (["optimize", "--checkpoint", "{tmp}"], "--checkpoint: .* is a folder"),
    (["optimize", "--plot"], "--plot: needs --out"),
    (["optimize", "--out", "{existing}"], "--out: .* is a file; expected a folder"),
    (["optimize", "--speed-kmh", "0"], "--speed-kmh: 0 must be in"),
    (["optimize", "--band-hz", "5", "1"], "--band-hz"),
    (["optimize", "--alpha", "1e-4"], "--beta: missing"),
    (["optimize", "--terrain-seed", "-2"], "--terrain-seed"),
    (["optimize", "--params", "nosuchset"], "params: 'nosuchset' is neither"),
    (["sensitivity", "--step", "0"], "--step: 0 must be in"),
    (["sensitivity", "--step", "1.5"], "--step: 1.5"),
    (["sensitivity", "--vary", "kz", "zz"], "--vary: 'zz' is not a parameter"),
    (["sensitivity", "--vary", "kz", "kz"], "--vary: .* repeats"),
    (["sensitivity", "--global", "--n", "100"], "--n: 100 must be a power of 2"),
    (["sensitivity", "--seed", "3"], "--sampler-seed: only used with --global"),
    (["optimize", "--weights", "0.5", "0.5", "0.5"], "0.5 0.5 0.5 sum to 1.5"),
    (["sensitivity", "--global", "--bootstrap", "-1"], "--bootstrap: -1"),
    (["optimize", "--confirm-engine", "--engine-duration-s", "5"], "--engine-duration-s: 5 must be in"),
    (["optimize", "--objective", "comfort"], "invalid choice"),
    (["optimize", "--pop", "ten"], "'ten' is not an integer"),
], ids=lambda v: "-".join(v) if isinstance(v, list) else None)
def test_cli_errors_are_one_line_exit_2(argv, match, capsys, tmp_path, existing):
    argv = [a.format(tmp=tmp_path, existing=existing) for a in argv]
    try:
        code, out, err = _cli(argv, capsys)
    except SystemExit as exc:             # argparse's own errors (exit 2 via _Parser)
        code, err = exc.code, capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    import re
    assert re.search(match, lines[0]), lines[0]


def test_cli_checkpoint_mismatch_names_the_option(capsys, tmp_path):
    ck = str(tmp_path / "a.ckpt")
    assert _cli(["optimize", "--pop", "8", "--gen", "2", "--checkpoint", ck], capsys)[0] == 0
    code, _, err = _cli(["optimize", "--pop", "10", "--gen", "2", "--checkpoint", ck,
                         "--resume"], capsys)
    assert code == 2 and err.startswith("skidder optimize: error: checkpoint:")


def test_cli_optimize_json_and_files(capsys, tmp_path):
    code, out, _ = _cli(["optimize", "--pop", "12", "--gen", "3", "--seed", "7", "--json",
                         "--out", str(tmp_path), "--plot"], capsys)
    assert code == 0
    d = json.loads(out)
    assert set(d["optimum"]) == {"design", "objectives"}
    assert d["seed"] == 7 and d["n_evaluated"] == 36 and d["track_model"] == "paper-mean"
    assert json.loads((tmp_path / "optimize.json").read_text())["optimum"] == d["optimum"]
    assert (tmp_path / "pareto_front.png").stat().st_size > 1000


def test_cli_sensitivity_json(capsys):
    code, out, _ = _cli(["sensitivity", "--json", "--vary", "kz", "ct"], capsys)
    assert code == 0
    d = json.loads(out)
    assert set(d["one_at_a_time"]["variations"]) == {"kz", "ct"}
    assert d["trend_agreement"]["parameters"]["ct"]["agree"] == [True] * 6
    assert d["paper_table5"]["nominal"] == [1.28, 0.77, 1.71, 0.98, 0.41, 0.49]


def test_cli_sensitivity_table_runs(capsys):
    code, out, _ = _cli(["sensitivity", "--vary", "L0", "kz"], capsys)
    assert code == 0
    assert "kz +50%" in out and "[1.40 0.88 1.70 1.05 0.48 0.49]" in out


def test_paper_bounds_are_the_papers():
    assert PAPER_BOUNDS == {"ky": (30e3, 300e3), "kz": (70e3, 300e3),
                            "kt": (50e3, 250e3), "cz": (3e3, 9e3)}


@pytest.mark.slow
@pytest.mark.engine
def test_confirm_engine_sees_the_predicted_changes(params, inputs):
    """The optimum's rms changes appear in the engine's spectra too.

    Both designs drive the same heightfield with bonded tires, and both sides are
    band rms of Welch estimates over it, so the realisation's scatter cancels in
    the change; what remains is the engine's contact compliance and integrator
    error (about 1-2 % on a band rms, docs/engine.md, 'Measured facts') differing between the designs.
    Measured at 32 s: <= 1.8 percentage points (weighted roll), 0.7 at 120 s.
    """
    from skidder.bridge.studies import confirm_engine

    res = optimize(params, inputs, pop=12, gen=3, seed=0)
    e = confirm_engine(params, res, analytic.terrain("forestry"), SPEED, duration_s=32.0)
    for kind in ("unweighted", "weighted"):
        for ch in ("z", "theta", "phi"):
            c = e["change"][kind][ch]
            assert abs(c["engine"] - c["analytic"]) < 0.03, (kind, ch, c)
        assert e["change"][kind]["theta"]["engine"] < -0.03     # pitch falls, as predicted
