"""Levels 3 and 4 of the cross-check: the engine twin over a heightfield vs the linear model.

Tolerances (docs/twin.md, 'Error budget' and 'Confidence band'):
- Level 3 (same realisation): normalised rms error of the 0.5-20 Hz band-passed
  engine signals against the linear model driven by the wheel paths the engine
  traversed <= 10 % (issue 3). Budget, measured here at 2-7 % (1-4 % before the contact change): integrator
  (implicitfast, ~ w dt / 2 near each lightly damped peak: < 1.5 %), contact
  compliance and the 20 kg tire bodies (the difference between driving the linear
  model with the traversed path and with the spheres' own motion: 1-5 % with the
  contact time constant 4 dt, d = 0.8), the
  sphere's enveloping (in the traversed path by construction; ignoring it costs
  4-7 %), the first-order joint -> q map (second order in mrad angles).
- Level 4 (spectra): 300 s of 8 s Hann segments at 75 % overlap, K = 147, nu = 153,
  95 % band [0.79, 1.24] x the analytic PSD as Welch estimates it; >= 90 % of the
  bins in 0.5-20 Hz inside, band rms within 5 %. The profile's period equals the
  analysed duration, so the cosines are orthogonal over the window and one
  realisation's band power is its expectation up to Welch's segmentation (~1 %).
"""

import numpy as np
import pytest

from skidder import analytic
from skidder.bridge import cli
from skidder.bridge.compare import analytic_reference, compare
from skidder.bridge.terrain import synthesize
from skidder.bridge.engine import build
from skidder.bridge.engine import EngineError, RunSpec, simulate

pytestmark = pytest.mark.engine

KMH = 1 / 3.6
DURATION_S = 300.0
L3_MAX = 0.10
L4_IN_BAND_MIN = 0.90
L4_RMS_TOL = 0.05
FORESTRY = analytic.terrain("forestry")


def _vehicle(name, **changes):
    p = analytic.load_params("table3" if name == "13dof" else "table3-unsuspended")
    if changes:
        p = p.replace(**changes)
    return p, (analytic.model13(p) if name == "13dof" else analytic.model3(p))


def _cases(cases, *, duration_s=DURATION_S, psd=FORESTRY):
    """Run (vehicle, tires, speed, changes) cases in parallel; return comparisons."""
    specs, lins, hfs = [], [], []
    for vehicle, tires, speed, changes in cases:
        p, lin = _vehicle(vehicle, **changes)
        hf = synthesize(psd, p, speed_mps=speed, duration_s=duration_s, seed=3)
        specs.append(RunSpec(build(p, vehicle=vehicle, tires=tires, hfield=hf, speed_mps=speed),
                             hf, speed))
        lins.append(lin)
        hfs.append(hf)
    results = simulate(specs, duration_s=duration_s, progress=False)
    return [compare(r, analytic_reference(lin, hf, s.speed_mps, r.dt_s))
            for r, lin, hf, s in zip(results, lins, hfs, specs)]


CASES = {
    "3dof-5kmh": ("3dof", "bonded", 5 * KMH, {}),
    "13dof-5kmh": ("13dof", "bonded", 5 * KMH, {}),
    "3dof-10kmh": ("3dof", "bonded", 10 * KMH, {}),
    "13dof-10kmh": ("13dof", "bonded", 10 * KMH, {}),
    "3dof-loaded": ("3dof", "bonded", 5 * KMH, {"ms": 12000.0}),
    "13dof-loaded": ("13dof", "bonded", 5 * KMH, {"ms": 11000.0}),
}


@pytest.fixture(scope="module")
def bonded():
    names = list(CASES)
    return dict(zip(names, _cases([CASES[n] for n in names])))


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_level3_same_realisation(bonded, case):
    c = bonded[case]
    for name, ch in c.channels.items():
        assert ch.nrms_error <= L3_MAX, (case, name, ch.budget)
        b = ch.budget
        # the integrator's predicted share is small, and the traversed path explains the
        # engine at least as well as the bare surface does: bonded, the two are the same
        # surface (the record's from the track line, np.interp; the budget's from the
        # triangle formula at the wheel centres: 1e-13 m apart), equal to rounding
        assert b["integrator_predicted"] < 0.03, (case, name, b)
        assert b["vs_traversed_path"] <= b["vs_surface_without_enveloping"] * (1 + 1e-9), (case, name, b)


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_level4_spectra(bonded, case):
    c = bonded[case]
    assert c.segments == 147 and c.band_factors[0] == pytest.approx(0.789, abs=2e-3)
    for name, ch in c.channels.items():
        assert ch.in_band_fraction >= L4_IN_BAND_MIN, (case, name, ch.in_band_fraction)
        assert abs(ch.ratio - 1) <= L4_RMS_TOL, (case, name, ch.ratio)
    # bonded mode keeps the tires down: with the contact time constant 4 dt and d = 0.8
    # (docs/twin.md, 'Contact on the heightfield') no step of 300 s loses contact at
    # 5 km/h. At 10 km/h the 13-DOF rear tires still lose it in 33 and 48 of 324 k
    # steps (1.1e-4, 1.6e-4): single-step drops of the residual prism-edge chatter,
    # which grows with speed (edge approach velocity ~ V a / r); bound 5e-4.
    loss = np.asarray(c.contact_loss_fraction)
    if case.endswith("10kmh"):
        assert np.all(loss < 5e-4), loss
    else:
        assert np.all(loss == 0.0), loss


@pytest.mark.slow
def test_contact_agrees_with_bonded_where_the_linear_tires_never_pull():
    # forestry / 100 in PSD: sigma_F is 10x smaller, W/sigma ~ 20: P(tensile) ~ 1e-87
    smooth = analytic.TerrainPSD(FORESTRY.alpha / 100, FORESTRY.beta, "smooth")
    cb, cc = _cases([("3dof", "bonded", 5 * KMH, {}), ("3dof", "contact", 5 * KMH, {})],
                    psd=smooth)
    assert np.all(cc.tensile_fraction_linear < 1e-12)
    # no lift-off where the linear tires never pull: the one-sided contact holds (measured
    # 0 of 324 k steps; before the contact fix it chattered off ~4 % of the time at the
    # 139 Hz vertex rate, docs/twin.md, 'Contact on the heightfield'); bound 0.1 %
    assert np.all(cc.contact_loss_fraction < 1e-3), cc.contact_loss_fraction
    for name in cb.channels:
        b, c = cb.channels[name], cc.channels[name]
        assert c.nrms_error <= L3_MAX and c.in_band_fraction >= L4_IN_BAND_MIN, name
        assert abs(c.ratio - 1) <= L4_RMS_TOL, (name, c.ratio)
        assert abs(c.rms_engine / b.rms_engine - 1) <= L4_RMS_TOL, name


@pytest.mark.slow
def test_lift_off_is_reported_on_the_forestry_terrain(tmp_path, capsys):
    # the paper's terrain at 5 km/h: the unsuspended vehicle's linear tire forces go
    # tensile a few per cent of the time, and the one-sided engine loses contact
    rc = cli.main(["rollout", "--model", "3dof", "--tires", "contact", "--duration-s", "24",
                   "--out", str(tmp_path)])
    assert rc == 0
    table = capsys.readouterr().out      # without --json: the table (summary.json is written)
    import json
    s = json.loads((tmp_path / "summary.json").read_text())
    # real lift-off (the contact no longer chatters, test above): measured over 300 s
    # 4.3-4.7 % front, 7.6-7.8 % rear against the linear tensile 2.2 % / 4.5 %: the
    # engine counts the whole flight of the tire body after the tire force reaches zero
    assert s["contact_loss_fraction"] > 0.01
    assert 0.005 < s["tensile_fraction_linear"] < 0.2
    assert s["linear_model_valid"] is False
    for ch in ("z", "theta", "phi"):
        assert {"rms_analytic", "rms_engine_contact", "ratio_contact"} <= set(s["channels"][ch])
    assert {"steps_per_s", "terrain_seed", "parameters", "scenario", "units"} <= set(s)
    assert (tmp_path / "spectra.csv").is_file() and (tmp_path / "terrain.npz").is_file()
    # the table's NOTE says the assumption fails and how far the rms went with it
    note = [line for line in table.splitlines() if line.startswith("NOTE:")]
    worst = max(abs(s["channels"][ch]["ratio_contact"] - 1) for ch in ("z", "theta", "phi"))
    assert len(note) == 1 and "the engine's tires lift off" in note[0]
    assert f"differs from the linear model's by up to {worst:.1%} here" in note[0]


def test_terrain_too_short_is_an_error():
    p, _ = _vehicle("3dof")
    hf = synthesize(FORESTRY, p, speed_mps=5 * KMH, duration_s=20.0, seed=0)
    em = build(p, vehicle="3dof", hfield=hf, speed_mps=5 * KMH)
    with pytest.raises(EngineError, match="terrain: too short"):
        simulate(RunSpec(em, hf, 5 * KMH), duration_s=60.0)


def test_wheels_off_the_tracks_is_an_error():
    p, _ = _vehicle("3dof")
    hf = synthesize(FORESTRY, p.replace(T=1.2), speed_mps=5 * KMH, duration_s=20.0, seed=0)
    em = build(p, vehicle="3dof", hfield=hf, speed_mps=5 * KMH)
    with pytest.raises(EngineError, match="not on the tracks"):
        simulate(RunSpec(em, hf, 5 * KMH), duration_s=20.0)


def test_nan_and_stalled_rollouts_are_errors():
    from skidder.bridge.engine._rollout import _Run
    p, _ = _vehicle("3dof")
    hf = synthesize(FORESTRY, p, speed_mps=5 * KMH, duration_s=20.0, seed=0)
    em = build(p, vehicle="3dof", hfield=hf, speed_mps=5 * KMH)
    run = _Run(RunSpec(em, hf, 5 * KMH), 20.0)
    n = 10
    state = np.tile(run.state0, (n, 1))
    state[:, 0] = (1 + np.arange(n)) * run.dt
    sens = np.zeros((n, em.model.nsensordata))
    bad = state.copy()
    bad[4, 3] = np.nan
    with pytest.raises(EngineError, match="diverged \\(NaN\\)"):
        run.chunk(n, bad, sens)
    stalled = state.copy()
    stalled[6:, 0] = stalled[5, 0]          # MuJoCo stops a diverged rollout: time freezes
    with pytest.raises(EngineError, match="MuJoCo stopped the rollout"):
        run.chunk(n, stalled, sens)


def test_a_divergence_over_an_obstacle_with_point_tires_points_to_disc_tires():
    # point tires diverge on a log whatever the step (docs/obstacles.md): the error must say
    # so before it suggests a smaller step; without obstacles the step comes first
    from skidder.bridge.engine._rollout import _Run
    import dataclasses
    p, _ = _vehicle("3dof")
    plain = synthesize(FORESTRY, p, speed_mps=5 * KMH, duration_s=20.0, seed=0)
    logged = dataclasses.replace(plain, obstacles=("log:x=40,d=0.3",))
    for hf, want in ((plain, "Try a smaller time step"), (logged, "try disc tires \\(--tire-shape disc")):
        em = build(p, vehicle="3dof", hfield=hf, speed_mps=5 * KMH)
        run = _Run(RunSpec(em, hf, 5 * KMH), 20.0)
        state = np.tile(run.state0, (4, 1))
        state[:, 0] = (1 + np.arange(4)) * run.dt
        state[2, 3] = np.nan
        with pytest.raises(EngineError, match=want):
            run.chunk(4, state, np.zeros((4, em.model.nsensordata)))


@pytest.mark.parametrize("tires", ["bonded", "contact"])
def test_chained_chunks_are_one_native_call(tires):
    """The native threads run each run's chunks in order, each from the last state and
    (contact) the solver's warm start of the one before (_advance). The record must
    equal one mujoco.rollout call over the whole run from the same state with the same
    controls, bit for bit: a chunk started from a stale or the initial state, or cold
    (the contact forces then differ by ~1e-7 relative), controls shifted by a chunk, or
    a buffer refilled before it was processed breaks that. Short chunks, a shorter
    last one."""
    import mujoco
    import mujoco.rollout

    from skidder.bridge.engine._rollout import _Run

    p = analytic.load_params("table3")
    hf = synthesize(analytic.terrain("pasture"), p, speed_mps=5 * KMH, duration_s=3.0, seed=2)
    spec = RunSpec(build(p, vehicle="13dof", tires=tires, hfield=hf, speed_mps=5 * KMH),
                   hf, 5 * KMH)
    chunk_s = 0.35
    res = simulate(spec, duration_s=3.0, chunk_s=chunk_s, progress=False)
    assert res.time_s.size // int(round(chunk_s / res.dt_s)) >= 20
    assert res.time_s.size % int(round(chunk_s / res.dt_s)) != 0
    run = _Run(spec, 3.0)
    m = spec.engine.model
    ctrl = (run.ground.ctrl_chunk(0, run.nstep)[None] if tires == "bonded"
            else (run.ctrl[None, None] if m.nu else None))
    with mujoco.rollout.Rollout(nthread=0) as ro:
        _, sd = ro.rollout(m, mujoco.MjData(m), run.state0[None], ctrl, nstep=run.nstep)
    # the sensors the record keeps as MuJoCo gives them (accelerometers have gravity removed)
    names = ["cab_gyro", "carriage_v"] + [n for i in range(1, 5) for n in
                                          (f"path{i}", f"tire{i}_touch", f"tire{i}_defl",
                                           f"tire{i}_defl_rate")]
    for name in names:
        adr, dim = spec.engine.sensors[name]
        want = sd[0, :, adr] if dim == 1 else sd[0, :, adr:adr + dim]
        np.testing.assert_array_equal(res.sensors[name], want, err_msg=name)
    if tires == "contact":
        assert np.count_nonzero(res.contact_lost) > 0, "no lift-off: the solver is barely used"


def test_results_do_not_depend_on_threads_or_chunks():
    """Three contact runs (different seeds and grids) on one native thread in 0.35 s
    chunks and on two in 0.5 s chunks: bit-identical. With the runs sharing the
    threads' MjData, each chunk began from another run's warm start."""
    p = analytic.load_params("table3")
    specs = []
    for seed, d in ((0, 10.0), (1, 12.0), (2, 10.0)):
        hf = synthesize(analytic.terrain("pasture"), p, speed_mps=5 * KMH, duration_s=d, seed=seed)
        specs.append(RunSpec(build(p, vehicle="13dof", tires="contact", hfield=hf,
                                   speed_mps=5 * KMH), hf, 5 * KMH))
    a = simulate(specs, duration_s=10.0, chunk_s=0.35, nthread=1, progress=False)
    b = simulate(specs, duration_s=10.0, chunk_s=0.5, nthread=2, progress=False)
    for x, y in zip(a, b):
        # MuJoCo's outputs, bit for bit
        np.testing.assert_array_equal(x.tire_force_n, y.tire_force_n)
        for name in ("path1", "path4", "cab_gyro"):
            np.testing.assert_array_equal(x.sensors[name], y.sensors[name])
        # q is mapped by a BLAS product over each chunk's rows, whose kernels round a
        # 13-term sum differently at different row counts: ~13 ulp of max |q|
        np.testing.assert_allclose(x.q, y.q, rtol=0, atol=1e-14 * np.abs(x.q).max())
        # the PSDs of theta'' and phi'' take qacc = diff(qdot) / dt: that rounding (1e-17
        # of qdot) over dt, ~1e-13 relative of each bin; 1e-9 leaves room for the sums
        np.testing.assert_allclose(x.window_stats.ride_welch.psd, y.window_stats.ride_welch.psd, rtol=1e-9)
    assert not np.array_equal(a[0].tire_force_n, a[2].tire_force_n)


@pytest.mark.slow
def test_different_models_in_one_call_match_separate_calls():
    # Regression (skidder.bridge.studies --confirm-engine): two models that differ only in
    # joint stiffness/damping went through one native group and "diverged near t = 55 s".
    # Cause: the last, shorter chunk of a multi-run group was written into a
    # non-contiguous slice of the chunk buffer, which the native rollout cannot fill in
    # place, so the group read the stale buffer and the time check tripped. A joint call
    # must give bit-identical results to separate calls, with a short last chunk.
    p = analytic.load_params("table3")
    opt = p.replace(ky=179.6e3, kz=70e3, kt=250e3, cz=9e3)
    hf = synthesize(FORESTRY, p, speed_mps=5 * KMH, duration_s=6.0, seed=0)
    specs = [RunSpec(build(q, vehicle="13dof", tires="bonded", hfield=hf, speed_mps=5 * KMH),
                     hf, 5 * KMH, label=k) for k, q in (("nominal", p), ("optimum", opt))]
    chunk_s = 1.3        # the run (lead-in + 6 s) is not a whole number of chunks
    joint = simulate(specs, duration_s=6.0, chunk_s=chunk_s, progress=False)
    assert joint[0].time_s.size % int(round(chunk_s / joint[0].dt_s)) != 0
    for spec, r in zip(specs, joint):
        alone = simulate(spec, duration_s=6.0, chunk_s=chunk_s, progress=False)
        np.testing.assert_array_equal(r.q, alone.q)
        np.testing.assert_array_equal(r.tire_force_n, alone.tire_force_n)
    assert not np.array_equal(joint[0].q, joint[1].q)


def test_hann_kernel_is_the_windows_own_dft():
    """Level 4's Welch expectation rests on hann_kernel; against |DFT of scipy's periodic Hann|²
    / (fs sum w²) summed directly, at random offsets and at the Dirichlet kernels' removable
    singularities (nu = 0, +-fs/N, 2 fs/N and just beside them), and its unit integral over
    one period. Tolerance: the direct sum's rounding, ~N ulps of the peak (8000 x 1e-16)."""
    from scipy import signal

    from skidder.analytic import hann_kernel

    fs, N = 1000.0, 8000
    rng = np.random.default_rng(4)
    d = fs / N
    nu = np.concatenate([rng.uniform(-6, 6, 400), [0.0, d, -d, 2 * d, 1e-13, d - 1e-13]])
    w = signal.get_window("hann", N)
    ref = np.abs(np.exp(-2j * np.pi * np.outer(nu, np.arange(N)) / fs) @ w) ** 2 / (fs * np.sum(w ** 2))
    got = hann_kernel(nu, fs, N)
    assert got.shape == nu.shape
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * ref.max())
    # over one period the trapezoid rule is exact for this trigonometric polynomial (grid
    # finer than 1/N of the period): only the rounding of 4e5 terms remains, ~4e-11
    grid = np.linspace(-fs / 2, fs / 2, 400_001)
    assert np.trapezoid(hann_kernel(grid, fs, N), grid) == pytest.approx(1.0, abs=1e-10)
    assert float(hann_kernel(0.0, fs, N)) == pytest.approx(ref[-6], rel=1e-12)
