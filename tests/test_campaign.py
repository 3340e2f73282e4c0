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
    spec = load_spec(_write(tmp_path, SPEC.replace('tires = ["contact"]', 'tires = ["contact", "bonded"]')
                            + "[designs.stiff]\nKT = 9e5\n"))
    runs = spec.runs()
    by_coords = {}
    for r in runs:
        by_coords.setdefault(r.coords, set()).add(r.scenario.seed)
        assert r.scenario.seed == run_seed(11, r.coords)
    assert all(len(s) == 1 for s in by_coords.values())       # designs paired, tires paired
    assert len(runs) == 2 * 2 * 2 * 2                          # designs x tires x terrains x seeds
    again = load_spec(_write(tmp_path, SPEC.replace('tires = ["contact"]', 'tires = ["contact", "bonded"]')
                             + "[designs.stiff]\nKT = 9e5\n", "again.toml")).runs()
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
    for r in rows:
        # one band-rms integrator for both sides and the ratio (analytic.band_rms): exact
        for ch in ("z", "theta", "phi"):
            assert r[f"ratio_contact_{ch}"] == r[f"rms_contact_{ch}"] / r[f"rms_analytic_{ch}"]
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
    # stderr unread: a pipe that fills would block the scheduler
    return subprocess.Popen([str(exe), *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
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
        assert sched_file.exists(), "the dask scheduler wrote no scheduler file in 30 s"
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


# ----------------------------------------------------------------------------- hostile input
# (old, new, match): each refused with one line naming the field, the value, what is expected
HOSTILE = [
    ('name = "t"', 'name = "../../escaped"', r"campaign\.name: '\.\./\.\./escaped'; expected a name"),
    ('name = "t"', 'name = "a/b"', r"campaign\.name: 'a/b'; expected a name of 1 to 64"),
    ('name = "t"', 'name = "tab\\there"', r"campaign\.name: 'tab\\there'; expected a name"),
    ('name = "t"', 'name = "' + "n" * 65 + '"', r"campaign\.name: 'n{65}'; expected a name of 1 to 64"),
    ('speeds_kmh = [5.0]', 'speeds_kmh = [5.0, 5.0]', r"campaign\.speeds_kmh: \[5\.0, 5\.0\]; expected each value once \('5' twice\)"),
    ('tires = ["contact"]', 'tires = ["both", "bonded"]', r"campaign\.tires: \['both', 'bonded'\]; expected each value once \('bonded' twice\)"),
    ('vehicles = ["3dof"]', 'vehicles = ["3dof", "3dof"]', r"campaign\.vehicles: .*each value once"),
    ('seeds = 2', 'seeds = 1000000000000', r"campaign\.seeds: 1000000000000; expected a count in 1 \.\. 100,000"),
    ('speeds_kmh = [5.0]\nseeds = 2', 'seeds = 1000\nspeeds_kmh = [' + ", ".join(f"{1 + i * 0.1:.1f}" for i in range(1000)) + ']',
     r"campaign: 2,000,000 runs \(.*\); expected at most 100,000"),
]
HOSTILE_TAIL = [  # appended to SPEC after [campaign]
    ("[sample]\nn = 3\nspeed_kmh = [2, 9]\nalpha = [1e-5, 1e-3]\n",
     r"sample: .*; expected it alone: a sampled design replaces terrains and campaign\.speeds_kmh "
     r"\(remove terrains and campaign\.speeds_kmh\)"),
    ("[designs]\nfront = [0]\n", r"designs\.front: \[0\]; expected it only beside designs\.optimize"),
    ("[designs.nominal]\nKT = 9e5\n", r"designs\.nominal: \{'KT': 900000\.0\}; expected a design name other than nominal"),
    ("[designs.compromise]\nKT = 9e5\n", r"designs\.compromise: .*reserved"),
    ("[designs.soft]\nkz = 1.5e5\n", r"designs\.soft\.kz: 150000\.0; expected a field the 3-DOF vehicle has: kz "
     r"belongs to the 13-DOF suspension"),
    ("[designs.soft]\nKTT = 9e5\n", r"designs\.soft\.KTT: 900000\.0; expected a field of analytic\.Params; did you mean 'KT'\?"),
    ("[designs]\noptimise = 'o.json'\n", r"designs\.optimise: 'o\.json'; expected a table .*; did you mean 'optimize'\?"),
]


@pytest.mark.parametrize("old, new, match", HOSTILE, ids=[h[2].split(":")[0].replace("\\", "") + f"-{i}"
                                                          for i, h in enumerate(HOSTILE)])
def test_hostile_spec_values_are_refused(tmp_path, old, new, match):
    assert old in SPEC
    with pytest.raises(CampaignError, match=match):
        load_spec(_write(tmp_path, SPEC.replace(old, new, 1)))


@pytest.mark.parametrize("tail, match", HOSTILE_TAIL, ids=[h[1].split(":")[0].replace("\\", "")
                                                          for h in HOSTILE_TAIL])
def test_hostile_design_tables_are_refused(tmp_path, tail, match):
    with pytest.raises(CampaignError, match=match):
        load_spec(_write(tmp_path, SPEC + tail))


def test_sample_keys_are_checked(tmp_path):
    text = SPEC.replace("terrains = [", "#").replace("speeds_kmh = [5.0]\n", "") + \
        "[sample]\nn = 5\nspeeds_kmh = [3.0, 9.0]\nalpha = [1e-5, 1e-3]\n"
    with pytest.raises(CampaignError, match=r"sample\.speeds_kmh: \[3\.0, 9\.0\]; expected one of "
                       r"alpha, beta, n, speed_kmh; did you mean 'speed_kmh'\?"):
        load_spec(_write(tmp_path, text))


def test_a_huge_value_is_quoted_short(tmp_path):
    import tomllib

    from skidder.bridge.campaign import spec_from_dict
    raw = tomllib.loads(SPEC)               # a file that big is refused unread (its size)
    raw["campaign"]["name"] = "x" * 50_000_000
    with pytest.raises(CampaignError) as exc:
        spec_from_dict(raw)
    msg = str(exc.value)
    assert len(msg) < 300 and msg.startswith("campaign.name: 'xxx") and "…" in msg


def test_spec_files_that_are_not_campaign_files(tmp_path):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    big = tmp_path / "big.toml"
    big.write_text(SPEC + "#" * (1 << 20))
    latin = tmp_path / "latin.toml"
    latin.write_bytes(SPEC.encode() + "# m\xe4\xdfig\n".encode("latin-1"))
    deep = tmp_path / "deep.toml"
    deep.write_text(SPEC.replace("seeds = 2", "seeds = " + "[" * 5000 + "]" * 5000))
    deep_ok = tmp_path / "deep-ok.toml"      # parses, but deeper than a campaign needs
    deep_ok.write_text(SPEC.replace("seeds = 2", "seeds = " + "[" * 40 + "]" * 40))
    cases = [(fifo, r"spec: '.*fifo\.toml' is not a regular file"),
             (big, r"spec: '.*big\.toml' has 1,04\d,\d{3} bytes; expected at most 1,048,576"),
             (latin, r"spec: '.*latin\.toml' is not UTF-8 text \(byte \d+"),
             (deep, r"spec: '.*deep\.toml' nests tables or lists too deeply"),
             (deep_ok, r"spec: tables or lists nested more than 16 deep"),
             (tmp_path, r"is a folder; expected a campaign file")]
    for path, match in cases:
        t0 = time.monotonic()
        with pytest.raises(CampaignError, match=match):
            load_spec(path)
        assert time.monotonic() - t0 < 2.0           # a FIFO is not waited on


def test_dry_run_counts_without_expanding_and_speaks_json(tmp_path, capsys):
    from skidder.bridge.cli import main
    p = _write(tmp_path, SPEC.replace("seeds = 2", "seeds = 50000"))
    t0 = time.monotonic()
    assert main(["campaign", str(p), "--dry-run", "--json"]) == 0
    assert time.monotonic() - t0 < 1.0
    doc = json.loads(capsys.readouterr().out)
    assert doc["n_runs"] == 100_000 and doc["n_distinct"] == 100_000 and doc["estimate_s"] > 0
    # the count from the axes is the expansion's
    small = load_spec(_write(tmp_path, SPEC + "[designs.same]\nKT = 4e5\n", "s.toml"))
    runs = small.runs()
    assert small.n_runs == len(runs) and small.n_distinct() == len({r.scenario.key for r in runs})


BAD_SCHEDULERS = [("garbage", r"--scheduler: 'garbage'; expected tcp://HOST:PORT"),
                  ("http://127.0.0.1:8786", r"--scheduler: 'http://127\.0\.0\.1:8786'; .*only tcp"),
                  ("tcp://[::1", r"--scheduler: 'tcp://\[::1'; expected tcp://HOST:PORT"),
                  ("tcp://127.0.0.1:99999", r"--scheduler: 'tcp://127\.0\.0\.1:99999'; expected"),
                  ("tcp://127.0.0.1", r"--scheduler: 'tcp://127\.0\.0\.1'; expected")]


@pytest.mark.parametrize("address, match", BAD_SCHEDULERS, ids=[b[0] for b in BAD_SCHEDULERS])
def test_scheduler_address_is_checked_first(tmp_path, capsys, address, match):
    import re

    from skidder.bridge.cli import main
    p = _write(tmp_path, SPEC)
    assert main(["campaign", str(p), "--scheduler", address, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(match, err[0]), err
    assert not (tmp_path / "o").exists()


def _server(mode):
    import socket
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    held = []

    def loop():
        while True:
            try:
                c, _ = s.accept()
            except OSError:
                return
            held.append(c)
            if mode == "garbage":
                c.sendall(b"SSH-2.0-OpenSSH_9.6\r\n" * 4)
    threading.Thread(target=loop, daemon=True).start()
    return s, f"tcp://127.0.0.1:{s.getsockname()[1]}"


def test_a_scheduler_that_is_not_one_is_one_line_in_bounded_time():
    import socket

    from skidder.bridge.campaign._runner import _probe
    free = socket.socket()
    free.bind(("127.0.0.1", 0))
    closed = f"tcp://127.0.0.1:{free.getsockname()[1]}"
    free.close()
    silent, silent_addr = _server("silent")
    garbage, garbage_addr = _server("garbage")
    try:
        for address, match in ((closed, "nothing listens there"),
                               (silent_addr, "no Dask scheduler answered within 1 s"),
                               (garbage_addr, "something listens there, but not a Dask scheduler")):
            t0 = time.monotonic()
            with pytest.raises(CampaignError, match=match):
                _probe(address, timeout_s=1.0)
            assert time.monotonic() - t0 < 3.0
    finally:
        silent.close()
        garbage.close()


def _fake_rows(spec):
    from skidder.bridge.campaign import result_columns
    return [{**{c: None for c in result_columns()}, "key": r.scenario.key, "error": "fake"}
            for r in spec.runs()]


def test_a_folder_belongs_to_one_campaign(tmp_path):
    from skidder.bridge.campaign._runner import _same_campaign
    from skidder.bridge.io import to_json
    from skidder.bridge.campaign._table import write_batch
    first = load_spec(_write(tmp_path, SPEC))
    out = tmp_path / "out"
    write_batch(out, _fake_rows(first)[:3])
    (out / "campaign.json").write_text(to_json({"name": "t", "seed": 11, "spec": first.source}))
    longer = load_spec(_write(tmp_path, SPEC.replace("duration_s = 16.0", "duration_s = 20.0"), "b.toml"))
    t0 = time.monotonic()
    with pytest.raises(CampaignError, match=r"out: '.*out' holds campaign 't'; campaign 't' is another spec "
                       r"\(campaign\.duration_s: 16\.0 there, 20\.0 here\) and 3 of the 3 finished runs "
                       r"there are not among its runs; use another --out"):
        run_campaign(longer, out, n_workers=1, progress=False)
    assert time.monotonic() - t0 < 5.0                        # before any cluster
    assert len(read_results(out)) == 3 and json.loads((out / "campaign.json").read_text())["spec"] \
        == json.loads(to_json(first.source))
    # an extended axis keeps every finished run (seeds depend on coordinates only): it continues
    wider = load_spec(_write(tmp_path, SPEC.replace("speeds_kmh = [5.0]", "speeds_kmh = [5.0, 8.0]"), "c.toml"))
    done = read_results(out)
    _same_campaign(out, wider, {r.scenario.key for r in wider.runs()}, done)


def test_a_second_campaign_on_the_same_folder_is_refused_at_once(tmp_path):
    from skidder.bridge.campaign._runner import _folder_lock
    spec = load_spec(_write(tmp_path, SPEC))
    with _folder_lock(tmp_path / "out"):
        t0 = time.monotonic()
        with pytest.raises(CampaignError, match=rf"out: '.*out' is in use by another campaign "
                           rf"\(process {os.getpid()}\); wait for it to end"):
            run_campaign(spec, tmp_path / "out", n_workers=1, progress=False)
        assert time.monotonic() - t0 < 5.0
    with _folder_lock(tmp_path / "out"):      # released with its holder
        pass


def test_foreign_parts_and_tables_are_refused_naming_the_file(tmp_path, capsys):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from skidder.bridge.campaign import result_columns
    from skidder.bridge.cli import main
    from skidder.bridge.io import OutputError
    out = tmp_path / "out"
    (out / "results").mkdir(parents=True)
    pq.write_table(pa.Table.from_pylist([{"key": "a", "x": 1.0}]), out / "results" / "part-a.parquet")
    with pytest.raises(OutputError, match=r"part-a\.parquet': not a campaign result part of this "
                       r"version \(missing vehicle, params_name, terrain \.\.\.\)"):
        read_results(out, columns=result_columns())
    (out / "campaign.json").write_text('{"seed": 1}')
    tables = {"empty": b"", "truncated": None, "foreign": None, "folder": None}
    buf = tmp_path / "t.parquet"
    pq.write_table(pa.Table.from_pylist([{"a": 1}]), buf)
    for kind in tables:
        table = out / "campaign.parquet"
        if table.is_dir():
            table.rmdir()
        elif table.exists():
            table.unlink()
        if kind == "empty":
            table.write_bytes(b"")
        elif kind == "truncated":
            table.write_bytes(buf.read_bytes()[:-20])
        elif kind == "foreign":
            table.write_bytes(buf.read_bytes())
        else:
            table.mkdir()
        assert main(["campaign", "report", str(out)]) == 2, kind
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "campaign.parquet" in err[0], (kind, err)
        assert {"empty": "not a readable campaign table", "truncated": "not a readable campaign table",
                "foreign": "not a campaign table of this version", "folder": "is a folder"}[kind] in err[0]


def test_workers_and_batch_size_have_bounds(tmp_path, capsys):
    from skidder.bridge.cli import main
    p = _write(tmp_path, SPEC)
    for argv, match in ((["--workers", "1000"], rf"--workers: 1000; expected 1 \.\. {4 * os.cpu_count()}"),
                        (["--batch-size", "1000000"], r"--batch-size: 1000000; expected 1 \.\. 1000")):
        assert main(["campaign", str(p), "--out", str(tmp_path / "o"), *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        import re
        assert len(err) == 1 and re.search(match, err[0]), err


# ----------------------------------------------------------------------------- honest intervals
@pytest.mark.parametrize("n", [1, 2, 7])
def test_a_cell_has_an_interval_only_from_two_seeds(n):
    from scipy import stats
    from skidder.bridge.campaign._report import _validity
    rng = np.random.default_rng(5)
    e = rng.uniform(0.2, 0.4, n)            # |errors| well above zero: the plain t interval
    z = _validity(_cell_rows(5.0, list(e), [0.0] * n))[0]["channels"]["z"]
    assert z["mean"][0][0] == pytest.approx(e.mean(), rel=1e-12)
    if n == 1:
        assert np.isnan(z["lo"][0][0]) and np.isnan(z["hi"][0][0])
        assert z["verdict"][0][0] == "undecided" and z["why"][0][0].startswith("1 seed: no interval")
    else:
        h = stats.t.ppf(0.975, n - 1) * e.std(ddof=1) / np.sqrt(n)
        assert (z["lo"][0][0], z["hi"][0][0]) == pytest.approx((e.mean() - h, e.mean() + h), rel=1e-12)


def test_copies_of_a_run_are_not_seeds(tmp_path):
    from scipy import stats
    rows = _cell_rows(5.0, [0.2, 0.3, 0.25], [0.0] * 3)
    for i, r in enumerate(rows):
        r.update(key=f"k{i}", replicate=i, run=i, design_values="{}", scenario=None)
    s = campaign_report(rows + [dict(rows[0]), dict(rows[1])], table4_draws=0)
    assert s["duplicates_dropped"] == 2 and s["n_runs"] == 3
    m = s["validity_map"][0]
    assert m["n_seeds"] == [[3]]
    e = np.array([0.2, 0.3, 0.25])
    h = stats.t.ppf(0.975, 2) * e.std(ddof=1) / np.sqrt(3)
    assert m["channels"]["z"]["hi"][0][0] == pytest.approx(e.mean() + h, rel=1e-9)


def test_summary_json_is_strict(tmp_path):
    from skidder.bridge.display import write_campaign_report
    rows = _cell_rows(5.0, [0.2], [0.0])            # one seed, contact only
    rows[0].update(key="k0", replicate=0, run=0, design_values="{}", scenario=None)
    s = campaign_report(rows, table4_draws=0)
    write_campaign_report(s, tmp_path)

    def no_constant(name):
        raise AssertionError(f"{name} in summary.json")
    doc = json.loads((tmp_path / "summary.json").read_text(), parse_constant=no_constant)
    z = doc["validity_map"][0]["channels"]["z"]
    assert z["bonded_mean"] == [[None]] and z["bonded_why"] == "no bonded run (tires contact)"
    assert z["lo"] == [[None]] and z["verdict"] == [["undecided"]]


# ----------------------------------------------------------------------------- processes
def _cli(tmp_path, *argv):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.Popen([sys.executable, "-m", "skidder.bridge.cli", "campaign", *argv],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


def _parts(out):
    return sorted((out / "results").glob("part-*.parquet")) if (out / "results").is_dir() else []


@pytest.mark.slow
@pytest.mark.engine
def test_a_killed_campaign_keeps_its_finished_runs_whatever_the_batch(tmp_path):
    # 16 runs on one worker (1-3 s each): with a batch of 1000, the first part must appear
    # within FLUSH_S of the first finished run, while most runs are still to come
    _write(tmp_path, SPEC.replace("seeds = 2", "seeds = 8"))
    p = _cli(tmp_path, "spec.toml", "--out", "o", "--workers", "1", "--batch-size", "1000")
    try:
        deadline = time.monotonic() + 90
        while not _parts(tmp_path / "o") and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        assert p.poll() is None, "the campaign ended before any part was written"
        hosts = children(p.pid)       # the embedded cluster's host, in a session of its own
        assert hosts, "no cluster host under the campaign"
        for h in list(hosts):         # and its scheduler's nannies and workers
            hosts += [c for c in children(h)] + [g for c in children(h) for g in children(c)]
        os.killpg(p.pid, signal.SIGKILL)
        p.wait(timeout=10)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    kept = read_results(tmp_path / "o")
    assert 1 <= len(kept) < 16
    # the host sees its stdin close and takes the cluster down: no process outlives the
    # campaign (the host's cluster.close is bounded at 5 s, then its session is ended)
    def alive(pid):                   # a zombie waiting for its reaper has ended
        try:
            return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
        except OSError:
            return False
    deadline = time.monotonic() + 20
    while any(alive(h) for h in hosts) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not [h for h in hosts if alive(h)], "the cluster outlived the campaign"


@pytest.mark.slow
@pytest.mark.engine
@pytest.mark.parametrize("when", ["start-up", "mid-run"])
def test_ctrl_c_is_one_line_and_exit_130(tmp_path, when):
    _write(tmp_path, SPEC.replace("seeds = 2", "seeds = 3"))
    p = _cli(tmp_path, "spec.toml", "--out", "o", "--workers", "1", "--batch-size", "1")
    try:
        if when == "start-up":
            time.sleep(1.0)                   # importing, or starting the cluster
        else:
            deadline = time.monotonic() + 90
            while not _parts(tmp_path / "o") and time.monotonic() < deadline:
                time.sleep(0.2)
        os.killpg(p.pid, signal.SIGINT)       # as a terminal's Ctrl-C: the whole group
        _, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    lines = [x for x in err.splitlines() if x.strip()]
    # 130 from main(); -SIGINT when the interrupt lands in the interpreter's own start-up
    # imports (CPython then ends by re-raising the signal; seen under a load of 8): both
    # are the shell's status 130, and both print the one line (as tests/test_bad_input.py)
    assert p.returncode in (130, -signal.SIGINT), err[-2000:]
    assert lines == ["skidder campaign: interrupted"], err[-2000:]
    if when == "mid-run":
        assert 1 <= len(read_results(tmp_path / "o")) < 6      # finished rows kept


@pytest.mark.slow
def test_a_scheduler_without_workers_is_reported_while_waiting(tmp_path):
    sched_file = tmp_path / "scheduler.json"
    sched = _dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                  "--scheduler-file", str(sched_file))
    p = None
    try:
        deadline = time.monotonic() + 30
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        _write(tmp_path, SPEC)
        p = _cli(tmp_path, "spec.toml", "--out", "o", "--scheduler", address)
        import select
        line, deadline = "", time.monotonic() + 40
        while "waiting for workers" not in line and time.monotonic() < deadline:
            # bounded: a campaign that prints nothing must not hang the test
            if select.select([p.stderr], [], [], 0.5)[0]:
                line = p.stderr.readline()
        assert f"waiting for workers: the scheduler at {address} has none" in line
        os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=30)
        assert p.returncode == 130 and err.strip() == "skidder campaign: interrupted", err[-1000:]
    finally:
        for proc in (p, sched):
            if proc is not None and proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)
