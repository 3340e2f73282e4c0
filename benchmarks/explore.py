"""Latency of the live explorer, measured in a real browser.

From a slider change (the k_z slider's model value set in the page, as a drag
sets it) to the page showing the updated figures: the server's answer applied
(the hidden stamp Div, written after the spectra and the tables, names the new
k_z) and two animation frames later, so the canvases have been repainted.
Prints the median and 95th percentile over N changes; the targets are a median
<= 100 ms and a p95 <= 250 ms.

A check on the end point: a hook on BokehJS's plot paint records when the last
figure paint of each change ended (paints with something to draw); the benchmark prints that time too and counts
the changes where a paint ended after the "repainted" mark (which would mean the
mark comes too early). It waits 50 ms after each change to see such late paints.

    python benchmarks/explore.py [--n 200] [--port 0]
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FLAGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--no-first-run", "--disable-quic",
         # software compositing: see the module docstring
         "--disable-gpu"]

READY_JS = """() => { const d = window.Bokeh && Bokeh.documents[0];
  const s = d && d.get_model_by_name('stamp'); return !!(s && s.data.json[0].length > 0) }"""

# the end of every figure paint (BokehJS internals: false where they differ)
PAINT_HOOK_JS = """() => { try {
  const pv = Bokeh.index.find_one(Bokeh.documents[0].get_model_by_name('fig_z'));
  let p = Object.getPrototypeOf(pv);
  while (p && !Object.prototype.hasOwnProperty.call(p, '_actual_paint')) p = Object.getPrototypeOf(p);
  const paint = p._actual_paint;
  window.__sk_paints = [];
  p._actual_paint = function (...a) {
    // a paint with nothing invalidated draws nothing: not counted
    const work = this._invalidate_all || this._invalidated_painters.size > 0;
    const r = paint.apply(this, a);
    if (work) window.__sk_paints.push(performance.now());
    return r };
  return true } catch (e) { return false } }"""

# one change: resolve when the stamp names the new value, then two frames; then
# 50 ms more to see whether any figure paint came after that mark
CHANGE_JS = """async ([name, value]) => {
  const doc = Bokeh.documents[0];
  const stamp = doc.get_model_by_name('stamp');
  const slider = doc.get_model_by_name(name);
  const paints = window.__sk_paints;
  if (paints) paints.length = 0;
  const t0 = performance.now();
  await new Promise((resolve) => {
    const check = () => { if (JSON.parse(stamp.data.json[0]).values[name] === value) resolve(); };
    stamp.change.connect(check);
    slider.value = value;
  });
  const t1 = performance.now();
  await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
  const t2 = performance.now();
  await new Promise((r) => setTimeout(r, 50));
  const before = paints ? paints.filter((t) => t <= t2) : [];
  return [t1 - t0, t2 - t0, before.length ? Math.max(...before) - t0 : NaN,
          paints ? paints.filter((t) => t > t2).length : NaN];
}"""


def start_server(port: int = 0):
    sys.path.insert(0, str(ROOT / "tests"))
    from _proc import served_address

    proc = subprocess.Popen([sys.executable, "-m", "skidder.bridge.cli", "explore", "--port", str(port)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    url, _ = served_address(proc, 60)
    return proc, url


def measure(url: str, n: int, *, name: str = "kz", seed: int = 0) -> np.ndarray:
    """(n, 4): ms to the answer applied, to the repaint after it, to the end of the
    last figure paint before that mark (NaN: none, or no hook); figure paints after it."""
    from playwright.sync_api import sync_playwright

    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory() as profile, sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            profile, executable_path=shutil.which("chromium"), headless=True, args=FLAGS,
            viewport={"width": 1400, "height": 1100})
        try:
            page = ctx.new_page()
            page.goto(url)
            page.wait_for_function(READY_JS, timeout=60_000)
            page.evaluate(PAINT_HOOK_JS)
            lo, hi = page.evaluate(f"[Bokeh.documents[0].get_model_by_name('{name}').start, "
                                   f"Bokeh.documents[0].get_model_by_name('{name}').end]")
            vals = np.round(rng.uniform(lo, hi, n + 5) / 1000) * 1000
            out = [page.evaluate(CHANGE_JS, [name, float(v)]) for v in vals]
        finally:
            ctx.close()
    return np.array(out[5:])          # the first few warm caches and JIT


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=200, help="slider changes to time (default 200)")
    ap.add_argument("--port", type=int, default=0)
    ap.add_argument("--seed", type=int, default=0, help="seed of the k_z values (default 0)")
    args = ap.parse_args(argv)
    proc, url = start_server(args.port)
    try:
        t = measure(url, args.n, seed=args.seed)
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(10)
    for j, what in enumerate(("answer applied", "figures repainted")):
        med, p95 = np.median(t[:, j]), np.percentile(t[:, j], 95)
        print(f"slider change -> {what:18}: median {med:6.1f} ms, p95 {p95:6.1f} ms, "
              f"max {t[:, j].max():6.1f} ms  (n = {len(t)}, cpus {os.cpu_count()}, "
              f"load {os.getloadavg()[0]:.1f})")
    if np.all(np.isnan(t[:, 3])):
        print("figure paints: no hook (BokehJS internals differ); the end point is unchecked")
    else:
        print(f"figure paints: the last one ended {np.nanmedian(t[:, 2]):.1f} ms after the change "
              f"(median); changes with a paint after the 'repainted' mark: "
              f"{int(np.sum(t[:, 3] > 0))} of {len(t)}")
    med, p95 = np.median(t[:, 1]), np.percentile(t[:, 1], 95)
    ok = med <= 100 and p95 <= 250
    print(f"target median <= 100 ms, p95 <= 250 ms: {'met' if ok else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
