"""The analytic reference of a scenario: built once, one Hann kernel, one band-rms integrator.

Every tire mode, the passages, the campaign and the explorer compare against the same
`AnalyticReference`; its band rms and the engine's are both `analytic.band_rms`, so a
printed ratio is the quotient of the rms values beside it.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from skidder import analytic
from skidder.bridge.compare import CompareError, analytic_reference, compare
from skidder.bridge.scenario import Scenario
from skidder.bridge.terrain import synthesize

V = 5 / 3.6


@pytest.fixture(scope="module")
def reference():
    p = analytic.load_params("table3-unsuspended")
    hf = synthesize(analytic.terrain("forestry"), p, speed_mps=V, duration_s=16.0, seed=2)
    return analytic_reference(analytic.model3(p), hf, V, 1e-3)


def test_band_rms_is_the_trapezoid_over_the_band(reference):
    """rms² = ∫ S df over 0.5-20 Hz by the trapezoid rule: the band's edges are Welch bins
    (0.125 Hz), so the integral is the sum of bins with the two edge bins halved; the
    rectangle sum of before counted both edges whole."""
    f, S = reference.welch_freq_hz, reference.psd[:, :3]
    assert f[1] - f[0] == 0.125 and reference.nperseg == 8000
    i0, i1 = np.searchsorted(f, 0.5), np.searchsorted(f, 20.0)
    wts = np.full(i1 - i0 + 1, 0.125)
    wts[[0, -1]] /= 2
    expected = np.sqrt(wts @ S[i0:i1 + 1])
    # both sum ~160 positive terms in another order: rounding only
    np.testing.assert_allclose(reference.rms, expected, rtol=1e-13)
    assert reference.rms.shape == (3,) and reference.tensile_fraction.shape == (4,)


def test_the_reference_refuses_runs_of_another_step(reference):
    class _R:                       # what compare reads first of a result
        dt_s, speed_mps = 5e-4, V
    from skidder.bridge.compare import compare
    with pytest.raises(CompareError, match=r"dt 0\.0005 s .* made for dt 0\.001 s"):
        compare(_R(), reference)


def test_a_heightfield_for_another_speed_is_refused(reference):
    with pytest.raises(CompareError, match="does not cover the band"):
        analytic_reference(reference.model, reference.hfield, V / 4, 1e-3)


@pytest.mark.engine
def test_both_modes_share_one_reference_and_every_ratio_is_its_quotient(capsys, tmp_path):
    from skidder.bridge.cli._rollout import _print_table
    from skidder.bridge.studies import run_twin

    s = Scenario.create(vehicle="3dof", duration_s=16.0, seed=5)
    run = run_twin(s, progress=False)
    b, c = run.comparisons["bonded"], run.comparisons["contact"]
    for ch in ("z", "theta", "phi"):
        assert b.channels[ch].psd_analytic is not None
        # the same arrays, not equal copies: one analytic side for both modes
        assert np.shares_memory(b.channels[ch].psd_analytic, run.reference.psd)
        assert np.shares_memory(c.channels[ch].psd_analytic, run.reference.psd)
    assert b.tensile_fraction_linear is c.tensile_fraction_linear is run.reference.tensile_fraction
    # both rms are analytic.band_rms of the PSDs the comparison keeps (one integrator;
    # the former rectangle sum over the Welch bins differed by up to 1.7e-4): exact
    from skidder.analytic import band_rms
    from skidder.bridge.compare import BAND_HZ
    for comp in (b, c):
        for ch, cc in comp.channels.items():
            assert cc.rms_engine == band_rms(cc.freq_hz, cc.psd_engine, band_hz=BAND_HZ)
            assert cc.rms_analytic == band_rms(cc.freq_hz, cc.psd_analytic, band_hz=BAND_HZ)
    summary = run.summary()
    for ch, d in summary["channels"].items():
        # identical arithmetic on both sides: exact
        assert d["ratio"] == d["rms_engine"] / d["rms_analytic"]
        assert d["ratio_contact"] == d["rms_engine_contact"] / d["rms_analytic"]
    _print_table(summary, tmp_path, run)
    rows = {ln.split()[0]: ln.split() for ln in capsys.readouterr().out.splitlines()
            if re.match(r"(z|theta|phi) ", ln)}
    for ch, d in summary["channels"].items():
        analytic_, bonded, ratio, _, contact, ratio_c = rows[ch][1:7]
        assert ratio == f"{d['ratio']:.3f}" and ratio_c == f"{d['ratio_contact']:.3f}"
        # the printed rms carry 3 decimals: their quotient within that rounding
        for rms, r in ((bonded, ratio), (contact, ratio_c)):
            q, a = float(rms), float(analytic_)
            assert abs(q / a - float(r)) <= 0.0005 * (1 / a + q / a ** 2) + 0.0005


@pytest.mark.engine
def test_findings_have_one_set_of_names_in_summary_table_and_campaign_row(capsys, tmp_path):
    # the engine's findings are one record (engine.Findings): the summary JSON, the
    # command-line table and the campaign's Parquet columns all name them by its fields
    # (the campaign adds the tire mode, and the tire for per-tire findings)
    import dataclasses

    from skidder.bridge.campaign._runner import TABLE_FINDINGS, _outputs, findings_columns
    from skidder.bridge.cli._rollout import _print_table
    from skidder.bridge.engine import PER_TIRE_FINDINGS, Findings
    from skidder.bridge.studies import run_twin

    names = [f.name for f in dataclasses.fields(Findings)]
    run = run_twin(Scenario.create(vehicle="3dof", duration_s=16.0, seed=5), progress=False,
                   budget=False)
    summary = run.summary()
    for mode, f in run.findings().items():
        assert isinstance(f, Findings)
        got = summary["findings"][mode]
        assert [k for k in got if k in names] == names
        assert list(got) == names                  # the record's fields, nothing added
        np.testing.assert_array_equal(got["airborne_s"], f.airborne_s)
        # the window statistics likewise by WindowStats' own field names
        stats = run.results[mode].window_stats
        ws = summary["window_stats"][mode]
        assert list(ws) == list(stats.as_dict())
        np.testing.assert_array_equal(ws["tensile_fraction"], stats.tensile_fraction)
        np.testing.assert_array_equal(ws["contact_loss_fraction"], stats.contact_loss_fraction)
    _print_table(summary, tmp_path, run)
    lines = [ln for ln in capsys.readouterr().out.splitlines() if " findings: " in ln]
    assert [ln.split(" findings: ")[0] for ln in lines] == list(run.findings())
    for ln in lines:
        assert [item.split(" ")[0] for item in ln.split(" findings: ")[1].split("; ")] == names
    row = _outputs(run)
    assert set(TABLE_FINDINGS) <= set(names)
    assert {n for n, per_tire in TABLE_FINDINGS.items() if per_tire} <= set(PER_TIRE_FINDINGS)
    for mode, f in run.findings().items():
        cols = findings_columns(f, mode)
        assert all(k in row and row[k] == v for k, v in cols.items())
        stems = {k.replace(f"_{mode}", "", 1).rsplit("_", 1)[0] if k.count(f"_{mode}_")
                 else k.replace(f"_{mode}", "", 1) for k in cols}
        assert stems - set(names) == {"rollover_axis", "rollover_time_s"}   # the rollover, flat
        assert row[f"peak_pitch_rad_{mode}"] == f.peak_pitch_rad
        assert row[f"airborne_s_{mode}_tire2"] == f.airborne_s[1]


@pytest.mark.engine
def test_comparisons_made_beside_the_stepping_equal_those_made_after_it():
    # run_twin compares each tire mode on a side thread as soon as it finishes (while the
    # other still steps): the same arithmetic on the same arrays as comparing after
    # simulate returns, so equal to the bit; a callback handed a run's result before its
    # last chunk was processed would give a shorter Welch sum and differ
    from skidder.bridge.engine import RunSpec, build, simulate
    from skidder.bridge.studies import run_twin, scenario_heightfield

    s = Scenario.create(vehicle="3dof", duration_s=16.0, seed=5)
    loaded = []
    run = run_twin(s, progress=False, meanwhile=lambda: loaded.append(True))
    assert loaded == [True]                     # the caller's work ran, once
    hf = scenario_heightfield(s)
    specs = [RunSpec(build(s.params, vehicle=s.vehicle, tires=t, hfield=hf, speed_mps=s.speed_mps,
                           timestep_s=s.dt_s), hf, s.speed_mps, label=t) for t in s.tires]
    seen = {}
    results = simulate(specs, duration_s=s.duration_s, progress=False, record_s=s.record_kept_s,
                       on_result=lambda i, r: seen.setdefault(i, r))
    assert [seen[i] for i in range(len(specs))] == results        # the very objects returned
    ref = analytic_reference(s.linear_model(), hf, s.speed_mps, results[0].dt_s)
    for t, r in zip(s.tires, results):
        assert r.total_steps == run.results[t].total_steps
        # run_twin hands its linear model to the energy monitor; built anew here: the same
        assert r.findings.peak_energy_ratio == run.results[t].findings.peak_energy_ratio
        after, beside = compare(r, ref), run.comparisons[t]
        for ch in ("z", "theta", "phi"):
            np.testing.assert_array_equal(after.channels[ch].psd_engine, beside.channels[ch].psd_engine)
            assert after.channels[ch].rms_engine == beside.channels[ch].rms_engine


@pytest.mark.engine
def test_the_playback_written_beside_the_stepping_is_the_one_written_after_it(tmp_path):
    # skidder rollout writes the playback's files from each run's record as soon as it is
    # complete (engine.simulate's on_record), on run_twin's side thread: the record is the
    # result's own arrays, so the files are the bytes written from the finished result; a
    # record handed over before its last step was processed would hold unwritten poses
    from skidder.bridge.display import write_record_outputs
    from skidder.bridge.engine import RunSpec, build, simulate
    from skidder.bridge.studies import run_twin, scenario_heightfield

    s = Scenario.create(vehicle="3dof", duration_s=24.0, seed=5, record_s=8.0)
    got = {}

    def record_files(mode, record, engine_model, hfield):
        got[mode] = record
        write_record_outputs(record, engine_model, hfield, tmp_path / mode)

    run = run_twin(s, progress=False, budget=False, on_record=record_files)
    assert sorted(got) == sorted(s.tires)
    for mode, record in got.items():
        res = run.results[mode]
        assert record.body_pos is res.body_pos and record.body_quat is res.body_quat
        np.testing.assert_array_equal(record.pose_time_s, res.pose_time_s)
        assert (record.analysis_start_s, record.meta["hfield"]) == (res.analysis_start_s,
                                                                   res.meta["hfield"])
        write_record_outputs(res, run.engines[mode], run.hfield, tmp_path / f"{mode}-after")
        for f in ("terrain.npz", "playback.html", "scene.npz"):
            assert ((tmp_path / mode / f).read_bytes()
                    == (tmp_path / f"{mode}-after" / f).read_bytes()), (mode, f)
    # and the record is handed over while its run still steps, before its result
    hf = scenario_heightfield(s)
    specs = [RunSpec(build(s.params, vehicle=s.vehicle, tires=t, hfield=hf, speed_mps=s.speed_mps,
                           timestep_s=s.dt_s), hf, s.speed_mps, label=t) for t in s.tires]
    done, events = [0], []
    simulate(specs, duration_s=s.duration_s, record_s=s.record_kept_s,
             progress=lambda n, total: done.__setitem__(0, n),
             on_record=lambda i, r: events.append(("record", i, done[0])),
             on_result=lambda i, r: events.append(("result", i, done[0])))
    for i in range(len(specs)):
        (rec,) = [e for e in events if e[:2] == ("record", i)]
        (fin,) = [e for e in events if e[:2] == ("result", i)]
        assert events.index(rec) < events.index(fin) and rec[2] < fin[2]


@pytest.mark.engine
def test_a_run_ended_before_scipy_signal_has_loaded_is_finished_beside_the_others(monkeypatch):
    # two runs on two cores: scipy.signal loads when the first one ends (on the core it
    # frees) and that run, whose window waits for it, is finished on a thread of
    # simulate's own while the other keeps stepping; its statistics are those of the
    # same runs with the library there from the start (the same sums, in order)
    import os
    import threading
    import time
    import types

    from skidder.bridge.engine import RunSpec, _window, build, simulate
    from skidder.bridge.studies import scenario_heightfield

    s = Scenario.create(vehicle="3dof", duration_s=16.0, seed=5)
    hf = scenario_heightfield(s)
    specs = [RunSpec(build(s.params, vehicle=s.vehicle, tires=t, hfield=hf, speed_mps=s.speed_mps,
                           timestep_s=s.dt_s), hf, s.speed_mps, label=t) for t in s.tires]
    before = simulate(specs, duration_s=s.duration_s, progress=False, nthread=2)
    loaded = threading.Event()

    def slow_load():               # a load still under way when the first run ends
        time.sleep(0.5)
        loaded.set()
    monkeypatch.setattr(_window, "_LOADED", loaded)
    monkeypatch.setattr(_window, "_LOADER", [])
    monkeypatch.setattr(_window, "_load_signal", slow_load)
    monkeypatch.setattr(_window, "sys", types.SimpleNamespace(modules={}))   # "not imported"
    monkeypatch.setattr(os, "cpu_count", lambda: 2)     # two runs leave no core free
    where = {}
    after = simulate(specs, duration_s=s.duration_s, progress=False, nthread=2,
                     on_result=lambda i, r: where.setdefault(i, threading.current_thread().name))
    assert any(name.startswith("skidder-finish-run-") for name in where.values()), where
    for a, b in zip(before, after):
        assert a.window_stats.ride_vdv == b.window_stats.ride_vdv
        np.testing.assert_array_equal(a.window_stats.ride_welch.psd, b.window_stats.ride_welch.psd)
        np.testing.assert_array_equal(a.q, b.q)


@pytest.mark.engine
def test_a_failing_record_callback_raises_through_run_twin():
    from skidder.bridge.studies import run_twin

    def fails(mode, record, engine_model, hfield):
        raise RuntimeError(f"playback of {mode} failed")

    with pytest.raises(RuntimeError, match="playback of .* failed"):
        run_twin(Scenario.create(vehicle="3dof", duration_s=16.0, seed=5), progress=False,
                 budget=False, on_record=fails)


@pytest.mark.engine
def test_the_callers_work_beside_the_stepping_raises_through_run_twin():
    from skidder.bridge.studies import run_twin

    def fails():
        raise RuntimeError("display failed to load")

    with pytest.raises(RuntimeError, match="display failed to load"):
        run_twin(Scenario.create(vehicle="3dof", duration_s=16.0, seed=5), progress=False,
                 budget=False, meanwhile=fails)


@pytest.mark.engine
def test_a_linear_model_of_another_vehicle_is_refused_by_the_run():
    from skidder.bridge.engine import EngineError, RunSpec, build, simulate
    from skidder.bridge.studies import scenario_heightfield

    s = Scenario.create(vehicle="3dof", duration_s=16.0, seed=5, tires="bonded")
    hf = scenario_heightfield(s)
    em = build(s.params, vehicle="3dof", tires="bonded", hfield=hf, speed_mps=s.speed_mps)
    other = analytic.model3(s.params.replace(ms=2 * s.params.ms))
    with pytest.raises(EngineError, match="expected the engine's own"):
        simulate(RunSpec(em, hf, s.speed_mps, linear=other), duration_s=16.0, progress=False)
