"""The live design explorer: its numbers, its export, its server, and the page in Chromium.

The browser tests drive Debian's Chromium through Playwright (``executable_path``:
`playwright install` cannot download browsers here). They skip only where
Chromium or Playwright is absent and ``CI`` is unset; under CI they fail.
"""

from __future__ import annotations

import json
import os
import re
import select
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from skidder import analytic
from skidder.bridge import explorer
from skidder.bridge.explorer import Design, ExplorerError

from _proc import children

ROOT = Path(__file__).resolve().parents[1]
KMH = 1 / 3.6
CH = ("z", "theta", "phi")


def _grid():
    # `skidder response`'s grid: 0.01 Hz steps from 0.1 Hz to 30 Hz
    return 0.1 + 0.01 * np.arange(2991)


def _reference_rms(p: analytic.Params, *, track_model="paper-mean", speed_kmh=5.0):
    """Table 4's six values straight from analytic, as `skidder response` computes them."""
    inputs = analytic.wheel_input(_grid(), analytic.terrain("forestry"), speed_kmh * KMH,
                                  wheelbase_m=p.WB, half_track_m=p.T, track_model=track_model, seed=0)
    return analytic.ride_rms(analytic.model13(p), inputs)


# ------------------------------------------------------------------ numbers
@pytest.mark.parametrize("track_model", ["paper-mean", "paper"])
def test_evaluate_equals_ride_rms(track_model):
    p = analytic.load_params("table3").replace(kz=150e3, CT=5000.0)
    ev = explorer.evaluate(Design(p, track_model=track_model))
    ref = _reference_rms(p, track_model=track_model)
    for kind in ("unweighted", "weighted"):
        for ch in ("z", "theta", "phi"):
            # the same PSD and band integral; only the order of the weighting product
            # differs (|W|² times the PSD inside or outside band_rms): round-off
            assert ev.rms[kind][ch] == pytest.approx(ref[kind][ch], rel=1e-12), (kind, ch)


def test_exposure_figures():
    p = analytic.load_params("table3")
    ev8 = explorer.evaluate(Design(p, exposure_h=8.0))
    ev2 = explorer.evaluate(Design(p, exposure_h=2.0))
    awx, awy = ev8.seat_xy_weighted["x"], ev8.seat_xy_weighted["y"]
    awz = ev8.rms["weighted"]["z"]
    # a_v = sqrt((1.4 awx)² + (1.4 awy)² + awz²) (Eq. 18, health); A(8) = a_v sqrt(T/8 h)
    assert ev8.a_v == pytest.approx(np.sqrt((1.4 * awx) ** 2 + (1.4 * awy) ** 2 + awz ** 2), rel=1e-14)
    assert ev8.a8_eq19 == pytest.approx(ev8.a_v, rel=1e-14)
    assert ev2.a8_eq19 == pytest.approx(ev8.a_v / 2, rel=1e-14)
    assert ev2.a8_eu == pytest.approx(max(1.4 * awx, 1.4 * awy, awz) / 2, rel=1e-14)
    assert ev8.eu_class == analytic.eu_class(a8=ev8.a8_eu)
    assert len(ev8.modes) >= 9 and ev8.tensile.shape == (4,)


def test_tensile_on_the_coarse_grid_agrees():
    # the smooth track models evaluate the tensile fraction on the design grid
    # (analytic.design_grid over 0.1-30 Hz); against the 0.01 Hz grid the Gaussian
    # tail moves by 2e-4 relative on table3 (measured 1.2e-4): 1e-3 leaves room
    p = analytic.load_params("table3")
    ev = explorer.evaluate(Design(p))
    inputs = analytic.wheel_input(_grid(), analytic.terrain("forestry"), 5 * KMH, wheelbase_m=p.WB,
                                  half_track_m=p.T, track_model="paper-mean")
    full = analytic.tensile_fraction(analytic.model13(p), inputs)
    np.testing.assert_allclose(ev.tensile, full, rtol=1e-3)


def test_3dof_is_the_rigid_equivalent():
    p = analytic.load_params("table3")
    m = explorer.vehicle_model(Design(p, vehicle="3dof"))
    welded = analytic.load_params("table3-unsuspended")
    # table3-unsuspended records rigid_equivalent(table3) with positions to 0.1 mm and
    # inertias to 1e-4 kg m²: relative to the largest entry that is below 1e-5
    for a, b in ((m.M, analytic.model3(welded).M), (m.K, analytic.model3(welded).K)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-5 * np.abs(b).max())


@pytest.mark.parametrize("name, text, match", [
    ("kz", "abc", r"k_z: 'abc' is not a number; expected 70000 to 300000 N/m"),
    ("kz", "5e6", r"k_z: 5e\+06 is outside 70000 to 300000 N/m \(the paper's bounds"),
    ("CT", "nan", r"C_T: nan is outside 0 to 20000 N\*s/m"),
    ("cy", "-1", r"c_y: -1 is outside 0 to 20000"),
], ids=["not-a-number", "above-bound", "nan", "negative"])
def test_typed_values_refused(name, text, match):
    with pytest.raises(ExplorerError, match=match):
        explorer.parse_value(explorer.CONTROLS[name], text)


def test_controls_use_the_paper_bounds():
    for name, (lo, hi) in analytic.PAPER_BOUNDS.items():
        c = explorer.CONTROLS[name]
        assert (c.lo, c.hi) == (lo, hi)
    for name in ("ky", "kz", "kt", "cy", "cz", "ct", "KT", "CT", "speed_kmh", "beta"):
        assert name in explorer.CONTROLS


def test_log_range_fits_and_holds():
    from skidder.bridge.explorer import _app
    log_range = _app.log_range
    y = np.geomspace(1e-4, 1e1, 500)
    start, end = log_range([y])
    assert start < 1e-4 and end > 1e1
    assert np.log10(1e-4 / start) == pytest.approx(_app.Y_PAD_DEC[0], abs=0.05)
    assert log_range([y * 1.5], (start, end)) is None          # inside: the axis stays
    assert log_range([y * 10], (start, end))[1] > 10 * end / 2  # the peak left it: refit
    assert log_range([y * 1e-3], (start, end)) is not None      # 3 decades unused: refit
    # a deep notch of a few points may leave the axis; the rest of the curve may not
    notched = y.copy()
    notched[200:202] = 1e-12
    assert log_range([notched])[0] > 1e-6
    assert log_range([np.zeros(3), [np.nan, -1.0]]) is None     # nothing positive to show


# ------------------------------------------------------------------ export
def test_export_round_trip_shipped_base(tmp_path):
    loaded = analytic.load_params("table3")
    current = loaded.replace(kz=150e3, CT=4321.5, ct=1234.0)
    text = explorer.export_toml(loaded, current, base="table3", conditions="13dof, 5 km/h")
    path = tmp_path / "mine.toml"
    path.write_text(text)
    back = analytic.load_params(path)
    assert back == current                       # every field, exactly (repr round-trips floats)
    assert "was 185000.0" in back.notes["kz"]
    assert back.notes["ky"] == loaded.notes["ky"]   # unchanged values keep the base's note
    assert text.count(" = { value = ") == 3


def test_export_round_trip_file_base(tmp_path, monkeypatch):
    own = tmp_path / "own.toml"
    own.write_text('base = "table3"\n[values]\nkz = 120000.0\n')
    app_base = str(own.resolve())
    loaded = analytic.load_params(own)
    current = loaded.replace(ky=90e3)
    out = tmp_path / "elsewhere" / "x.toml"
    out.parent.mkdir()
    out.write_text(explorer.export_toml(loaded, current, base=app_base))
    monkeypatch.chdir(out.parent)
    assert analytic.load_params(out) == current


# ------------------------------------------------------------------ Pareto front
def _front_file(tmp_path) -> tuple[Path, np.ndarray]:
    p = analytic.load_params("table3")
    psd = analytic.terrain("forestry")
    inputs = analytic.design_inputs(p, psd, 5 * KMH, track_model="paper-mean", seed=0)
    batch = analytic.RideBatch(p, ("ky", "kz", "kt", "cz"), inputs)
    X = np.array([[185e3, 185e3, 125e3, 4000.0], [60e3, 100e3, 80e3, 6000.0],
                  [100e3, 90e3, 200e3, 8000.0]])
    F = batch.rms(X)[:, 1, :]                               # weighted, like the optimiser's
    item = lambda x, f: {"design": dict(zip(("ky", "kz", "kt", "cz"), map(float, x))),  # noqa: E731
                         "objectives": dict(zip(("z", "theta", "phi"), map(float, f)))}
    doc = {"optimum": item(X[1], F[1]), "nominal": item(X[0], F[0]),
           "front": [item(x, f) for x, f in zip(X[1:], F[1:])], "objective": "weighted",
           "terrain": {"name": "forestry", "alpha": psd.alpha, "beta": psd.beta},
           "speed_kmh": 5.0, "track_model": "paper-mean", "terrain_seed": 0,
           "band_hz": [0.5, 20.0], "params": "table3"}
    path = tmp_path / "optimize.json"
    path.write_text(json.dumps(doc))
    return path, F


def test_pareto_point_like_for_like(tmp_path):
    path, F = _front_file(tmp_path)
    front = explorer.load_pareto(path)
    assert front.front.shape == (2, 3) and front.objective == "weighted"
    pt = explorer.pareto_point(front, analytic.load_params("table3"))
    # ride_rms and RideBatch on the same design_inputs: the same sums, batched or not
    np.testing.assert_allclose(pt, F[0], rtol=1e-9)


@pytest.mark.parametrize("content, match", [
    (None, "does not exist"), ("{", "is not an optimize.json"), ('{"front": []}', "is not an optimize.json"),
], ids=["missing", "not-json", "no-keys"])
def test_bad_pareto_file(tmp_path, content, match):
    path = tmp_path / "optimize.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(ExplorerError, match=match):
        explorer.load_pareto(path)


# ------------------------------------------------------------------ server process
def _start(tmp_path, *args, port="0"):
    err = open(tmp_path / f"server-{time.monotonic_ns()}.log", "w+")
    proc = subprocess.Popen([sys.executable, "-m", "skidder.bridge.cli", "explore", "--port", port, *args],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=err, text=True)
    ready, _, _ = select.select([proc.stdout], [], [], 60)
    line = proc.stdout.readline() if ready else ""
    if "http://127.0.0.1:" not in line:
        proc.kill()
        err.seek(0)
        pytest.fail(f"explorer did not start: {line!r} {err.read()[-2000:]}")
    url = line.split()[2]
    return proc, url, int(url.rsplit(":", 1)[1].strip("/"))


def _stop(proc, timeout_s=5.0) -> float:
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        pytest.fail(f"explorer did not stop within {timeout_s} s of SIGTERM")
    return time.monotonic() - t0


def test_port_taken_exits_2():
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.bind(("127.0.0.1", 0))
    s.listen()
    port = s.getsockname()[1]
    try:
        r = subprocess.run([sys.executable, "-m", "skidder.bridge.cli", "explore", "--port", str(port)],
                           cwd=ROOT, capture_output=True, text=True, timeout=60)
    finally:
        s.close()
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and f"--port: {port} on 127.0.0.1 is already in use" in lines[0], r.stderr


def test_bad_params_exit_2():
    r = subprocess.run([sys.executable, "-m", "skidder.bridge.cli", "explore", "--params", "table9"],
                       cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "'table9' is neither a file nor a shipped set" in r.stderr


# ------------------------------------------------------------------ engine job
def _scenario(duration_s):
    p = analytic.load_params("table3")
    return explorer.engine_scenario(explorer.Design(p, track_model="paper-mean"), duration_s)


def test_the_engine_check_is_a_scenario_of_the_design():
    """What the worker runs: the design's every value, both tire modes, the whole record
    (the playback), the 3-DOF vehicle as its rigid equivalent, as the analytic side."""
    p = analytic.load_params("table3").replace(kz=2.0e5)
    for vehicle in ("13dof", "3dof"):
        d = explorer.Design(p, vehicle=vehicle, terrain=analytic.terrain("pasture"),
                            speed_mps=7 * KMH, track_model="isotropic", seed=4)
        s = explorer.engine_scenario(d, 32.0)
        assert s.params.as_dict() == explorer.vehicle_model(d).params.as_dict()
        assert (s.vehicle, s.terrain, s.seed, s.track_model, s.tires) == (
            vehicle, "pasture", 4, "isotropic", ("bonded", "contact"))
        assert s.speed_mps == 7 * KMH and s.record_kept_s is None
        assert type(s).from_json(s.to_json()) == s


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.engine
def test_engine_job_cancel(tmp_path):
    seen = []
    job = explorer.EngineJob(tmp_path / "job", _scenario(300.0), seen.append)
    deadline = time.monotonic() + 60
    while not any(s.phase == "rollout" for s in seen) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert any(s.phase == "rollout" for s in seen), [s.phase for s in seen]
    t0 = time.monotonic()
    job.cancel()
    # SIGTERM ends the native rollout at once; CANCEL_GRACE_S bounds it otherwise
    assert time.monotonic() - t0 < explorer._engine.CANCEL_GRACE_S + 1
    assert not _alive(job.proc.pid)
    assert seen[-1].phase == "cancelled"


@pytest.mark.engine
@pytest.mark.slow
def test_engine_job_runs(tmp_path):
    seen = []
    job = explorer.EngineJob(tmp_path / "job", _scenario(16.0), seen.append)
    st = job.wait(240)
    assert st.phase == "done", (st.error, (tmp_path / "job" / "worker.log").read_text()[-2000:])
    assert (tmp_path / "job" / "playback.html").stat().st_size > 100_000
    # progress from run_twin's callback: rising fractions inside the rollout's share
    frac = [s.fraction for s in seen if s.phase == "rollout"]
    assert len(frac) >= 2 and frac == sorted(frac) and 0.1 <= frac[0] and frac[-1] <= 0.85 + 1e-12
    for ch, d in st.result["channels"].items():
        # 16 s: 5 Welch segments (nu ~ 11 per bin), summed over ~160 bins of the band;
        # the check exists to show gross disagreement, so a 25 % window is generous
        for mode in ("bonded", "contact"):
            assert 0.75 < d[f"rms_{mode}"] / d["rms_analytic_welch"] < 1.33, (ch, mode, d[f"rms_{mode}"])


# ------------------------------------------------------------------ in the browser
FLAGS = [
    "--no-sandbox",                  # root in a container: no user namespaces
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--no-first-run",
    # software compositing: the SwiftShader GPU path repaints a canvas in ~0.8 s
    # here, the CPU one in ~30 ms (docs/explorer.md, 'Latency')
    "--disable-gpu",
]
READY = """() => { const d = window.Bokeh && Bokeh.documents[0];
  const s = d && d.get_model_by_name('stamp'); return !!(s && s.data.json[0].length > 0) }"""
STAMP = "JSON.parse(Bokeh.documents[0].get_model_by_name('stamp').data.json[0])"


def _in_ci() -> bool:
    return bool(os.environ.get("CI", "").strip())


def _need_browser():
    exe = os.environ.get("CHROMIUM") or shutil.which("chromium")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        exe = None
    if exe is None:
        if _in_ci():
            pytest.fail("CI is set but Chromium or playwright is missing")
        pytest.skip("Chromium or playwright not found; this test must run under CI")
    return exe


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    _need_browser()
    tmp = tmp_path_factory.mktemp("explore")
    pareto, _ = _front_file(tmp)
    proc, url, port = _start(tmp, "--pareto", str(pareto))
    yield proc, url, port
    if proc.poll() is None:
        _stop(proc)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    exe = _need_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("profile")), executable_path=exe, headless=True, args=FLAGS,
            viewport={"width": 1400, "height": 1200}, accept_downloads=True)
        try:
            yield ctx
        finally:
            ctx.close()


@pytest.fixture(scope="module")
def page(server, browser):
    _, url, _ = server
    pg = browser.new_page()
    pg.requests, pg.errors = [], []
    pg.on("request", lambda r: pg.requests.append(r.url))
    pg.on("pageerror", lambda e: pg.errors.append(str(e)))
    pg.goto(url)
    pg.wait_for_function(READY, timeout=60_000)
    yield pg
    pg.close()


def _listening_addresses(pid: int) -> list[tuple[str, str]]:
    """(family, local address hex) of the LISTEN sockets that process ``pid`` holds."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = []
    for fam in ("tcp", "tcp6"):
        for line in Path(f"/proc/net/{fam}").read_text().splitlines()[1:]:
            f = line.split()
            if f[3] == "0A" and f[9] in inodes:          # 0A: LISTEN
                found.append((fam, f[1].split(":")[0]))
    return found


@pytest.mark.browser
def test_page_offline_and_loopback_only(server, page):
    proc, url, port = server
    hosts = {r.split("/")[2] for r in page.requests if r.startswith(("http:", "https:", "ws:"))}
    assert hosts == {f"127.0.0.1:{port}"}, hosts       # BokehJS from this server: no CDN
    assert page.errors == []
    addrs = _listening_addresses(proc.pid)
    assert addrs == [("tcp", "0100007F")], addrs           # 127.0.0.1 only, no IPv6, nothing else
    # the page's numbers are there, with the loaded set as their reference
    assert page.locator("[data-change='weighted-z']").inner_text() == "+0.0 %"


def _wait_for(page, name, value, timeout_s=20.0):
    page.wait_for_function(f"() => {STAMP}.values[{json.dumps(name)}] === {json.dumps(value)}",
                           timeout=timeout_s * 1000)


@pytest.mark.browser
def test_slider_shows_what_analytic_computes(page):
    handle = page.locator(".sk-kz .noUi-handle")
    handle.focus()
    for _ in range(7):
        handle.press("ArrowRight")                        # the slider's step: 1000 N/m
    kz = page.evaluate("Bokeh.documents[0].get_model_by_name('kz').value")
    assert kz == 192000.0
    _wait_for(page, "kz", kz)
    assert float(page.locator(".sk-kz-text input").input_value()) == kz
    ref = _reference_rms(analytic.load_params("table3").replace(kz=kz))
    for kind in ("unweighted", "weighted"):
        for ch in ("z", "theta", "phi"):
            shown = page.locator(f"[data-rms='{kind}-{ch}']").inner_text()
            # three decimals shown; the page's value equals analytic's to round-off (1e-12)
            assert shown == f"{ref[kind][ch]:.3f}", (kind, ch, shown, ref[kind][ch])


@pytest.mark.browser
def test_bad_value_refused(page):
    box = page.locator(".sk-kz-text input")
    before = box.input_value()
    seq = page.evaluate(STAMP)["seq"]
    box.fill("abc")
    box.press("Enter")
    status = page.locator("[data-status='error']")
    status.wait_for(timeout=10_000)
    assert status.inner_text() == ("refused: k_z: 'abc' is not a number; expected 70000 to "
                                   "300000 N/m")
    box.fill("1e9")
    box.press("Enter")
    page.locator("[data-status='error']", has_text="outside").wait_for(timeout=10_000)
    assert box.input_value() == before                   # the field goes back to the design's value
    assert page.evaluate(STAMP)["seq"] == seq            # and nothing was recomputed


@pytest.mark.browser
def test_export_from_the_page(page, tmp_path):
    kz = page.evaluate(STAMP)["values"]["kz"]
    with page.expect_download(timeout=20_000) as dl:
        page.locator(".bk-btn", has_text="Export TOML").click()
    path = tmp_path / "explored.toml"
    dl.value.save_as(path)
    back = analytic.load_params(path)
    assert back == analytic.load_params("table3").replace(kz=kz)


SET = "([n, v]) => { Bokeh.documents[0].get_model_by_name(n).value = v }"
Y_RANGE = """(c) => { const d = Bokeh.documents[0]; const r = d.get_model_by_name('fig_' + c).y_range;
  const y = d.get_model_by_name('cur').data[c].filter((v) => v > 0).sort((a, b) => a - b);
  return [r.start, r.end, y[Math.floor(y.length / 100)], y[y.length - 1]] }"""


@pytest.mark.browser
def test_axes_follow_the_data_until_zoomed(page):
    # the server fits the y axes (fixed ranges, not DataRange1d): two decades rougher
    # terrain moves every spectrum up two decades, and the axes with it (all of each
    # curve but the deepest points of its notches: from the 1st percentile to the peak)
    before = {c: page.evaluate(Y_RANGE, c) for c in CH}
    page.evaluate(SET, ["log10_alpha", -2.0])
    _wait_for(page, "log10_alpha", -2.0)
    for c in CH:
        start, end, lo, hi = page.evaluate(Y_RANGE, c)
        assert start <= lo and hi <= end, c
        assert end > 30 * before[c][1], c
    # a zoom (the range set in the browser, as the tools set it) is the user's: the
    # next move leaves it alone, and the reset tool gives the axis back to the data
    page.evaluate("Bokeh.documents[0].get_model_by_name('fig_z').y_range.setv({start: 1e-9, end: 1e-8})")
    page.wait_for_timeout(300)                        # the change reaches the server
    page.evaluate(SET, ["log10_alpha", -2.5])
    _wait_for(page, "log10_alpha", -2.5)
    assert page.evaluate(Y_RANGE, "z")[:2] == [1e-9, 1e-8]
    page.locator(".bk-tool-icon-reset").first.click()
    page.wait_for_function(f"() => {{ const r = ({Y_RANGE})('z'); return r[0] <= r[2] && r[3] <= r[1] }}",
                           timeout=10_000)
    page.locator(".bk-btn", has_text="Reset to table3").click()
    _wait_for(page, "log10_alpha", -4.0)


@pytest.mark.browser
def test_legend_hides_the_line_it_names(page):
    # the legend's items are stand-ins (so a move does not rebuild the legend): a
    # click hides the plotted line all the same, and a second click shows it again
    visible = "Bokeh.documents[0].get_model_by_name('psd_cur_z').visible"
    item = page.locator(".bk-item", has=page.locator(".bk-label", has_text=re.compile("^current$"))).first
    item.click()
    page.wait_for_function(f"() => {visible} === false", timeout=5_000)
    item.click()
    page.wait_for_function(f"() => {visible} === true", timeout=5_000)


@pytest.mark.browser
@pytest.mark.engine
def test_engine_check_cancel_in_page(server, page):
    proc, _, _ = server
    page.locator(".bk-btn", has_text="Check on the engine").click()
    page.locator("[data-engine='rollout']").wait_for(timeout=60_000)
    workers = children(proc.pid)
    assert len(workers) == 1, workers
    page.locator(".bk-btn", has_text="Cancel").click()
    page.locator("[data-engine='cancelled']").wait_for(timeout=10_000)
    assert not _alive(workers[0])


@pytest.mark.browser
@pytest.mark.engine
def test_sigterm_ends_server_and_engine(server, page):
    # last in the file: it ends the module's server
    proc, _, _ = server
    page.locator(".bk-btn", has_text="Check on the engine").click()
    page.locator("[data-engine='rollout']").wait_for(timeout=60_000)
    workers = children(proc.pid)
    assert len(workers) == 1, workers
    took = _stop(proc, timeout_s=5.0)
    assert proc.returncode == 0, proc.returncode
    assert took < 5.0
    assert not any(_alive(w) for w in workers)
    assert children(proc.pid) == []
