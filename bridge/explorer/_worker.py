"""The engine check's process: one short MuJoCo rollout of a design, bonded and contact.

Run as ``python -m <this module> JOB_DIR`` by `EngineJob`; reads JOB_DIR/job.json
and the parameter set JOB_DIR/design.toml (the page's export, so the engine sees
exactly what --params would load), writes JOB_DIR/result.json and
JOB_DIR/playback.html, and reports progress as one JSON object per line on
stdout. It is a process of its own so that cancelling is a signal (the native
rollout cannot be interrupted from Python) and so that the page's server keeps
its interpreter for the sliders. When its stdin closes (the explorer ended,
however it ended) it exits at once.
"""

from __future__ import annotations

import json
import os
import re
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from skidder.analytic import strict_json

MODES = ("bonded", "contact")
# the share of the progress bar each phase fills
PHASES = {"terrain": 0.0, "build": 0.05, "rollout": 0.10, "compare": 0.85, "playback": 0.92}

# the heightfield's cosines end at 25 Hz (skidder.bridge.terrain.SYNTH_BAND_HZ) and Hann
# leakage from that edge shows above ~22 Hz: plot the compared band only
PLOT_MAX_HZ = 20.0

_out_lock = threading.Lock()


def emit(**msg) -> None:
    with _out_lock:
        sys.__stdout__.write(strict_json(msg) + "\n")
        sys.__stdout__.flush()


class _Progress:
    """stderr that reads the rollouts' tqdm bars (TQDM_BAR_FORMAT="{n} {total}@",
    set by EngineJob) per rollout thread and reports the mean fraction."""

    _pat = re.compile(r"([\d.]+) ([\d.]+)@")

    def __init__(self, real):
        self.real = real
        self.done = {m: 0.0 for m in MODES}

    def write(self, s):
        m = None
        for m in self._pat.finditer(s):
            pass
        mode = threading.current_thread().name
        if m is not None and mode in self.done:
            n, total = float(m.group(1)), float(m.group(2))
            self.done[mode] = min(n / total, 1.0) if total > 0 else 0.0
            frac = sum(self.done.values()) / len(self.done)
            span = PHASES["compare"] - PHASES["rollout"]
            emit(phase="rollout", fraction=PHASES["rollout"] + span * frac)
        elif m is None and s.strip():
            self.real.write(s)
        return len(s)

    def flush(self):
        self.real.flush()


def _watch_parent():
    # stdin is a pipe from the explorer: EOF means it is gone
    try:
        while sys.stdin.buffer.read(1024):
            pass
    finally:
        os._exit(3)


def run(job_dir: Path) -> dict:
    from skidder import analytic
    from skidder.analytic import RIDE_CHANNELS as CHANNELS
    from skidder.bridge.compare import analytic_reference, compare
    from skidder.bridge.display import write_playback
    from skidder.bridge.engine import EngineError, RunSpec, build, simulate
    from skidder.bridge.terrain import synthesize
    from ._design import BAND_HZ, Design, vehicle_model

    spec = json.loads((job_dir / "job.json").read_text())
    params = analytic.load_params(job_dir / "design.toml")
    t = spec["terrain"]
    psd = analytic.TerrainPSD(t["alpha"], t["beta"], t["name"])
    design = Design(params, vehicle=spec["vehicle"], terrain=psd, speed_mps=spec["speed_mps"],
                    track_model=spec["track_model"], seed=spec["seed"])
    lin = vehicle_model(design)
    engine_params = lin.params            # the rigid equivalent for the 3-DOF vehicle
    V, dur = design.speed_mps, float(spec["duration_s"])
    emit(phase="terrain", fraction=PHASES["terrain"])
    hf = synthesize(psd, engine_params, speed_mps=V, duration_s=dur, seed=design.seed,
                    track_model=design.track_model)
    emit(phase="build", fraction=PHASES["build"])
    specs = {m: RunSpec(build(engine_params, vehicle=design.vehicle, tires=m, hfield=hf,
                              speed_mps=V), hf, V, label=m) for m in MODES}
    emit(phase="rollout", fraction=PHASES["rollout"])

    def one(mode):
        threading.current_thread().name = mode      # _Progress attributes the bar by thread
        try:
            return simulate(specs[mode], duration_s=dur, progress=True), None
        except EngineError as exc:        # a numerical failure of the engine is a finding
            return None, f"{type(exc).__name__}: {exc}"

    with ThreadPoolExecutor(max_workers=len(MODES)) as ex:
        outcomes = dict(zip(MODES, ex.map(one, MODES)))
    emit(phase="compare", fraction=PHASES["compare"])
    out = {"channels": {}, "errors": {m: e for m, (_, e) in outcomes.items() if e},
           "duration_s": dur, "band_hz": list(BAND_HZ), "seed": design.seed,
           "contact_loss_fraction": None, "playback": None}
    ok = {m: r for m, (r, _) in outcomes.items() if r is not None}
    ref = analytic_reference(lin, hf, V, next(iter(ok.values())).dt_s) if ok else None
    comps = {m: compare(r, ref, budget=False) for m, r in ok.items()}
    for ch in CHANNELS:
        d = {}
        for m, c in comps.items():
            cc = c.channels[ch]
            keep = (cc.freq_hz >= BAND_HZ[0]) & (cc.freq_hz <= PLOT_MAX_HZ)   # rms: over BAND_HZ
            d.update(freq_hz=cc.freq_hz[keep].tolist(),
                     psd_analytic_welch=cc.psd_analytic[keep].tolist(),
                     rms_analytic_welch=cc.rms_analytic)
            d[f"psd_{m}"] = cc.psd_engine[keep].tolist()
            d[f"rms_{m}"] = cc.rms_engine
            d[f"in_band_{m}"] = cc.in_band_fraction
        out["channels"][ch] = d
    if "contact" in comps:
        out["contact_loss_fraction"] = np.asarray(comps["contact"].contact_loss_fraction).tolist()
    if ok:
        emit(phase="playback", fraction=PHASES["playback"])
        mode = "contact" if "contact" in ok else "bonded"
        write_playback(ok[mode], specs[mode].engine, hf, job_dir,
                       title=f"skidder explore: {mode} tires, {V * 3.6:.3g} km/h")
        out["playback"] = mode
    (job_dir / "result.json").write_text(strict_json(out))
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    threading.Thread(target=_watch_parent, daemon=True, name="watch-parent").start()
    sys.stderr = _Progress(sys.stderr)
    try:
        out = run(Path(argv[0]))
    except Exception as exc:  # noqa: BLE001 - reported to the page as one line, then exit 1
        emit(phase="failed", error=f"{type(exc).__name__}: {exc}")
        return 1
    emit(phase="done", fraction=1.0, errors=out["errors"])
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    # not sys.exit: the interpreter's shutdown would wait on the stdin watcher's read
    os._exit(code)
