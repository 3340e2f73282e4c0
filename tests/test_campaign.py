"""Campaigns: seeds from coordinates, bad spec fields, dask runs that lose nothing.

The engine campaigns are small (4 runs of the unsuspended vehicle, contact tires,
16 s analysed: about 2-3 s each) and share one uninterrupted reference table; a
resumed campaign and one on an external cluster with a SIGKILLed worker must give
that table exactly (the same Scenario gives identical arithmetic on any worker),
apart from the columns that time the machine.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from skidder.bridge.campaign import (CampaignError, campaign_report, comparable, load_spec,
                                     mean_ci, paired_change, read_results, read_table, run_campaign,
                                     run_one, run_seed)

from _proc import children

SPEC = """\
terrains = ["forestry", {alpha = 4e-4, beta = 1.75, name = "rough"}]
[campaign]
name = "t"
seed = 11
duration_s = 16.0
vehicles = ["3dof"]
tires = ["contact"]
speeds_kmh = [5.0]
seeds = 2
"""


def _write(tmp_path, text, name="spec.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


# ----------------------------------------------------------------------------- seeds
def test_seed_is_the_seedsequence_of_the_coordinates():
    for coords in [(0, 0, 0), (1, 2, 3), (5, 0, 17)]:
        ss = np.random.SeedSequence(entropy=11, spawn_key=coords)
        assert run_seed(11, coords) == int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))
    seeds = {run_seed(11, (t, v, r)) for t in range(4) for v in range(4) for r in range(4)}
    assert len(seeds) == 64                       # distinct coordinates, distinct streams
    assert run_seed(11, (0, 0, 1)) != run_seed(11, (0, 0, 0)) + 1   # not root + i


def test_seeds_do_not_depend_on_order_designs_or_tires(tmp_path):
    spec = load_spec(_write(tmp_path, SPEC.replace('tires = ["contact"]', 'tires = ["contact", "both"]')
                            + "[designs.soft]\nkz = 1.5e5\n"))
    runs = spec.runs()
    by_coords = {}
    for r in runs:
        by_coords.setdefault(r.coords, set()).add(r.scenario.seed)
        assert r.scenario.seed == run_seed(11, r.coords)
    assert all(len(s) == 1 for s in by_coords.values())       # designs paired, tires paired
    assert len(runs) == 2 * 2 * 2 * 2                          # designs x tires x terrains x seeds
    again = load_spec(_write(tmp_path, SPEC.replace('tires = ["contact"]', 'tires = ["contact", "both"]')
                             + "[designs.soft]\nkz = 1.5e5\n", "again.toml")).runs()
    assert [r.scenario.key for r in runs] == [r.scenario.key for r in again]


def test_sampled_design_is_reproducible(tmp_path):
    text = SPEC.replace("terrains = [", "#").replace("speeds_kmh = [5.0]\n", "") + \
        "[sample]\nn = 5\nspeed_kmh = [3.0, 9.0]\nalpha = [1e-5, 1e-3]\n"
    a = load_spec(_write(tmp_path, text)).runs()
    b = load_spec(_write(tmp_path, text, "b.toml")).runs()
    assert len(a) == 10 and [r.scenario for r in a] == [r.scenario for r in b]
    v = np.array([r.scenario.speed_kmh for r in a])
    assert v.min() >= 3.0 and v.max() <= 9.0
    # Latin hypercube: each fifth of the speed range holds one point
    assert sorted(np.floor((v[::2] - 3.0) / 6.0 * 5).astype(int)) == [0, 1, 2, 3, 4]


def test_sampled_speeds_above_the_limit_are_refused(tmp_path):
    text = SPEC.replace("terrains = [", "#").replace("speeds_kmh = [5.0]\n", "") + \
        "[sample]\nn = 5\nspeed_kmh = [3.0, 250.0]\nalpha = [1e-5, 1e-3]\n"
    with pytest.raises(CampaignError, match=r"sample\.speed_kmh: 250\.0; expected a number > 0 and <= 200"):
        load_spec(_write(tmp_path, text))


# ----------------------------------------------------------------------------- bad specs
BAD = [
    ('seed = 11', 'seed = -1', r"campaign\.seed: -1"),
    ('seeds = 2', 'seeds = 0', r"campaign\.seeds: 0"),
    ('duration_s = 16.0', 'duration_s = 3.0', r"campaign\.duration_s: 3\.0"),
    # the limits the CLI and the Scenario hold: an 8 h shift, 200 km/h
    ('duration_s = 16.0', 'duration_s = 30000.0', r"campaign\.duration_s: 30000\.0; expected a number >= 16 and <= 28800"),
    ('speeds_kmh = [5.0]', 'speeds_kmh = [-5.0]', r"campaign\.speeds_kmh: -5\.0"),
    ('speeds_kmh = [5.0]', 'speeds_kmh = [5.0, 250.0]', r"campaign\.speeds_kmh: 250\.0; expected a number > 0 and <= 200"),
    ('vehicles = ["3dof"]', 'vehicles = ["tank"]', r"campaign\.vehicles: 'tank'"),
    ('tires = ["contact"]', 'tires = ["slick"]', r"campaign\.tires: 'slick'"),
    ('name = "t"', 'name = "t"\nspeed = 3', r"campaign\.speed: 3; expected one of"),
    ('speeds_kmh = [5.0]', 'speed_kmh = [5.0]',
     r"campaign\.speed_kmh: \[5\.0\]; expected one of .*; did you mean 'speeds_kmh'\?$"),
    ('terrains = [', 'terrain = [', r"terrain: .*; expected one of the keys campaign, designs, "
     r"sample, terrains; did you mean 'terrains'\?$"),
    ('"forestry"', '"moon"', r"terrains\[0\]: .*moon"),
    ('alpha = 4e-4', 'alpha = -4e-4', r"terrains\[1\]\.alpha: -0\.0004"),
]


@pytest.mark.parametrize("old, new, match", BAD, ids=[b[2].split(":")[0].replace("\\", "") for b in BAD])
def test_bad_spec_names_the_field(tmp_path, old, new, match):
    assert old in SPEC
    with pytest.raises(CampaignError, match=match):
        load_spec(_write(tmp_path, SPEC.replace(old, new, 1))).runs()


def test_bad_spec_is_one_line_and_exit_2(tmp_path, capsys):
    from skidder.bridge.cli import main
    p = _write(tmp_path, SPEC.replace("seeds = 2", "seeds = [1, 1]"))
    assert main(["campaign", str(p), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "campaign.seeds: [1, 1]" in err[0]


def test_dry_run_counts_runs(tmp_path, capsys):
    from skidder.bridge.cli import main
    p = _write(tmp_path, SPEC.replace("speeds_kmh = [5.0]", "speeds_kmh = [3.0, 5.0, 8.0]"))
    assert main(["campaign", str(p), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "12 runs" in out and "estimated" in out


# ----------------------------------------------------------------------------- statistics
def test_intervals_are_student_t():
    from scipy import stats
    x = np.array([0.1, 0.3, 0.2, 0.25])
    m, lo, hi = mean_ci(x)
    h = stats.t.ppf(0.975, 3) * x.std(ddof=1) / 2
    assert (m, lo, hi) == pytest.approx((x.mean(), x.mean() - h, x.mean() + h), rel=1e-12)
    d = [1.1, 2.2, 2.9]
    n = [1.0, 2.0, 3.0]
    m, lo, hi, k = paired_change(d, n)
    assert k == 3 and m == pytest.approx(np.mean([0.1, 0.1, -1 / 30]), rel=1e-12)


def _cell_rows(speed, errors, liftoff):
    """Validity rows of one terrain x speed cell: contact rms = (1 + e) x analytic."""
    return [{"error": None, "design": "nominal", "vehicle": "13dof", "params_set": "shipped",
             "tires": "contact", "speed_kmh": speed, "alpha": 1e-4, "beta": 1.75,
             "terrain": "forestry", "liftoff_contact_max": lf,
             **{f"rms_analytic_{c}": 2.0 for c in ("z", "theta", "phi")},
             **{f"rms_contact_{c}": 2.0 * (1 + e) for c in ("z", "theta", "phi")}}
            for e, lf in zip(errors, liftoff)]


def test_validity_intervals_stay_in_range_and_give_a_verdict():
    from scipy import stats
    from skidder.bridge.campaign._report import _validity
    straddle, below, above = [0.01, -0.19], [0.02, 0.03, -0.025], [0.30, 0.32, -0.31]
    rows = (_cell_rows(2.0, straddle, [0.0, 0.0]) + _cell_rows(5.0, below, [0.0, 0.0, 0.01])
            + _cell_rows(10.0, above, [0.9, 1.0, 0.95]))
    z = _validity(rows)[0]["channels"]["z"]

    def t_interval(x):
        x = np.abs(x)
        h = stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / np.sqrt(x.size)
        return x.mean(), x.mean() - h, x.mean() + h
    m, lo, hi = t_interval(np.array(straddle))
    assert lo < 0                      # the t interval of |e| reaches below zero here
    assert (z["mean"][0][0], z["lo"][0][0], z["hi"][0][0]) == pytest.approx((m, 0.0, hi), rel=1e-12)
    for j, x in ((1, below), (2, above)):     # inside the range: the plain t interval
        assert (z["lo"][0][j], z["hi"][0][j]) == pytest.approx(t_interval(np.array(x))[1:], rel=1e-12)
    # mean 10 % with a wide interval: not decided; 2.5 % +- 1 %: holds; 31 % +- 2.5 %: fails
    assert z["verdict"][0] == ["undecided", "holds", "fails"]
    lift = _validity(rows)[0]["liftoff"]
    assert lift["lo"][0][1] == 0.0 and lift["hi"][0][2] == 1.0    # a fraction stays in [0, 1]


def test_an_engine_error_is_a_row(monkeypatch):
    from skidder.bridge import studies
    from skidder.bridge.engine import EngineError
    from skidder.bridge.scenario import Scenario

    def boom(*a, **k):
        raise EngineError("engine: NaN in qacc at t = 3.2 s")
    monkeypatch.setattr(studies, "run_twin", boom)
    row = run_one(Scenario.create(vehicle="3dof", duration_s=16.0, tires="contact"))
    assert row["error"] == "EngineError: engine: NaN in qacc at t = 3.2 s"
    assert row["rms_contact_z"] is None and "rms_analytic_phi" in row


# ----------------------------------------------------------------------------- dask runs
@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted campaign on an embedded LocalCluster of two workers."""
    d = tmp_path_factory.mktemp("reference")
    spec = load_spec(_write(d, SPEC))
    res = run_campaign(spec, d / "out", n_workers=2, batch_size=1, progress=False)
    assert res.complete and res.ran == 4 and res.errors == 0
    return spec, read_table(d / "out")


def _cluster_children():
    """Our child processes other than multiprocessing's resource tracker (started with the
    first worker process; it lives as long as this process and holds no work)."""
    def cmd(pid):
        try:
            return Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            return b""
    return [p for p in children(os.getpid()) if b"multiprocessing.resource_tracker" not in cmd(p)]


def _no_children():
    # the embedded cluster's processes are ours; none may outlive the campaign
    deadline = time.monotonic() + 10
    while _cluster_children() and time.monotonic() < deadline:
        time.sleep(0.2)
    return _cluster_children()


@pytest.mark.slow
@pytest.mark.engine
def test_table_is_tidy_and_reports(reference, tmp_path):
    spec, rows = reference
    assert [r["run"] for r in rows] == [0, 1, 2, 3]
    assert [r["seed"] for r in rows] == [r.scenario.seed for r in spec.runs()]
    r0 = rows[0]
    for col in ("scenario", "mujoco_version", "skidder_version", "wall_s", "rms_analytic_z",
                "rms_contact_theta", "ratio_contact_phi", "in_band_contact_z",
                "liftoff_contact_tire4", "tensile_linear_tire1"):
        assert col in r0
    assert r0["ratio_contact_z"] == pytest.approx(r0["rms_contact_z"] / r0["rms_analytic_z"],
                                                  rel=0.02)   # compare's Welch vs band_rms sums
    for r in rows:
        # eVDV, ISO 2631-1 6.3.3: 1.4 a_w,rms T^(1/4) over the analysed duration
        assert r["evdv_analytic_z"] == pytest.approx(1.4 * r["wrms_analytic_z"] * 16.0 ** 0.25,
                                                     rel=1e-12)
        # the measured VDV against the engine's own eVDV: Gaussian motion gives
        # 3^(1/4) / 1.4 = 0.94 (measured 0.88-0.97 here); lift-off peaks raise it, a 16 s
        # window scatters it. Against the analytic eVDV it also carries the linear model's
        # error (0.67 on the rough terrain with 24 % lift-off), so not that one
        assert 0.75 < r["vdv_contact_z"] / (1.4 * r["wrms_contact_z"] * 16.0 ** 0.25) < 1.25
        # A(8) over 8 h is the highest of 1.4 awx, 1.4 awy, awz: never below awz (here the
        # unsuspended vehicle's lateral axis leads)
        for src in ("analytic", "contact"):
            assert r[f"a8_{src}"] >= r[f"wrms_{src}_z"] * (1 - 1e-12)
        # (engine against analytic seat x, y: tests/test_streaming.py, bonded)
        assert r["vdv_bonded_z"] is None and r["a8_bonded"] is None      # contact-only campaign
    s = campaign_report(rows, campaign_seed=spec.seed, table4_draws=8)
    m = s["validity_map"][0]
    assert m["terrains"] == ["forestry", "rough"] and m["n_seeds"] == [[2], [2]]
    e = [abs(r["rms_contact_z"] / r["rms_analytic_z"] - 1) for r in rows if r["terrain"] == "rough"]
    assert m["channels"]["z"]["mean"][1][0] == pytest.approx(np.mean(e), rel=1e-12)
    # the rougher terrain lifts the wheels more (4x alpha: rms forces x2)
    assert m["liftoff"]["mean"][1][0] > m["liftoff"]["mean"][0][0]
    from skidder.bridge.display import write_campaign_report
    names = {p.name for p in write_campaign_report(s, tmp_path)}
    assert {"validity_map.png", "validity_map.svg", "table4_spread.svg", "summary.json"} <= names


@pytest.mark.slow
@pytest.mark.engine
def test_interrupted_then_resumed_gives_the_same_table(reference, tmp_path):
    spec, ref_rows = reference
    seen = []

    def stop_after_one(row):
        seen.append(row)
        raise KeyboardInterrupt      # as Ctrl-C would, inside the loop over finished runs

    with pytest.raises(KeyboardInterrupt):
        run_campaign(spec, tmp_path, n_workers=2, batch_size=10, on_row=stop_after_one,
                     progress=False)
    assert _no_children() == []
    kept = read_results(tmp_path)
    assert 1 <= len(kept) < 4 and seen[0]["key"] in kept      # the finished run was written
    res = run_campaign(spec, tmp_path, n_workers=2, batch_size=1, progress=False)
    assert res.skipped == len(kept) and res.ran == 4 - len(kept)
    assert comparable(read_table(tmp_path)) == comparable(ref_rows)
    assert _no_children() == []


def _dask(*args):
    exe = Path(sys.executable).with_name("dask")
    return subprocess.Popen([str(exe), *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)


@pytest.mark.slow
@pytest.mark.engine
def test_external_cluster_survives_a_killed_worker(reference, tmp_path):
    from dask.distributed import Client

    spec, ref_rows = reference
    sched_file = tmp_path / "scheduler.json"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                   "--scheduler-file", str(sched_file))]
    try:
        deadline = time.monotonic() + 30
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert sched_file.exists(), procs[0].stderr.read1().decode()[-2000:]
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for _ in range(2):
            procs.append(_dask("worker", "--scheduler-file", str(sched_file), "--nthreads", "1",
                               "--host", "127.0.0.1", "--no-dashboard"))
        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
            result = {}
            t = threading.Thread(target=lambda: result.setdefault("r", run_campaign(
                spec, tmp_path / "out", scheduler=address, batch_size=1, progress=False)))
            t.start()
            # kill the worker process (not its nanny) that is running a task, mid-run
            victim = None
            deadline = time.monotonic() + 60
            while victim is None and time.monotonic() < deadline:
                busy = [w for w, ks in client.processing().items() if ks]
                if busy:
                    time.sleep(1.0)                # inside the rollout (each takes seconds)
                    victim = client.run(os.getpid, workers=[busy[0]])[busy[0]]
                time.sleep(0.1)
            assert victim is not None
            os.kill(victim, signal.SIGKILL)
            t.join(timeout=120)
            assert not t.is_alive()
        res = result["r"]
        assert res.complete and res.ran == 4
        assert comparable(read_table(tmp_path / "out")) == comparable(ref_rows)
    finally:
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        for p in procs:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=5)
    # nothing of theirs left: their process groups empty out (a resource tracker follows
    # its parent within moments)
    def alive(pgid):
        try:
            os.killpg(pgid, 0)
            return True
        except ProcessLookupError:
            return False
    deadline = time.monotonic() + 15
    while any(alive(p.pid) for p in procs) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert [p.pid for p in procs if alive(p.pid)] == []


@pytest.mark.slow
def test_embedded_workers_run_without_dasks_malloc_trim():
    """dask's MALLOC_TRIM_THRESHOLD_ stops glibc adapting its mmap threshold: every large
    numpy temporary is faulted in anew (a run's analysis 7x slower, docs/campaigns.md).
    The embedded cluster's workers must not have it, also after a restart by the nanny."""
    from dask.distributed import Client

    from skidder.bridge.campaign import local_cluster

    def env():
        return os.environ.get("MALLOC_TRIM_THRESHOLD_"), os.environ.get("OMP_NUM_THREADS")

    with local_cluster(1) as cluster, Client(cluster) as client:
        assert list(client.run(env).values()) == [(None, "1")]
        client.restart()
        assert list(client.run(env).values()) == [(None, "1")]
    assert _no_children() == []


def test_a_campaign_without_contact_runs_says_why_it_has_no_map(tmp_path, capsys):
    from skidder.bridge.cli._campaign import _print_summary
    _print_summary({"n_runs": 1, "n_errors": 0, "validity_map": [], "designs": []}, tmp_path, [])
    out = capsys.readouterr().out
    assert out.startswith("1 run, 0 with an engine error\nno validity map: ")
    # with contact rows there is a map and no such line; with only failed runs, nothing to explain
    _print_summary({"n_runs": 2, "n_errors": 2, "validity_map": [], "designs": []}, tmp_path, [])
    assert "no validity map" not in capsys.readouterr().out
