"""The engine check's process: one short MuJoCo rollout of a design, bonded and contact.

Run as ``python -m <this module> JOB_DIR`` by `EngineJob`; reads the `Scenario`
JOB_DIR/scenario.json (every parameter value of the design: the engine sees exactly
what the page shows), runs it through `studies.run_twin` (one heightfield, one analytic
reference for both tire modes), writes JOB_DIR/result.json and JOB_DIR/playback.html,
and reports progress as one JSON object per line on stdout (from run_twin's progress
callback). It is a process of its own so that cancelling is a signal (the native
rollout cannot be interrupted from Python) and so that the page's server keeps its
interpreter for the sliders. When its stdin closes (the explorer ended, however it
ended) it exits at once.
"""

from __future__ import annotations

import os
import sys
import threading
from pathlib import Path

import numpy as np

from skidder.analytic import strict_json

# the share of the progress bar each phase fills
PHASES = {"terrain": 0.0, "rollout": 0.10, "compare": 0.85, "playback": 0.92}

# the heightfield's cosines end at 25 Hz (skidder.bridge.terrain.SYNTH_BAND_HZ) and Hann
# leakage from that edge shows above ~22 Hz: plot the compared band only
PLOT_MAX_HZ = 20.0

_out_lock = threading.Lock()


def emit(**msg) -> None:
    with _out_lock:
        sys.__stdout__.write(strict_json(msg) + "\n")
        sys.__stdout__.flush()


def _rollout_progress(done: int, total: int) -> None:
    """run_twin's progress callback: the rollout's share of the bar."""
    frac = min(done / total, 1.0) if total > 0 else 0.0
    emit(phase="rollout", fraction=PHASES["rollout"] + (PHASES["compare"] - PHASES["rollout"]) * frac)


def _watch_parent():
    # stdin is a pipe from the explorer: EOF means it is gone
    try:
        while sys.stdin.buffer.read(1024):
            pass
    finally:
        os._exit(3)


def _twins(scenario) -> tuple[dict, dict]:
    """{tire mode: TwinRun} and {tire mode: error}. Both modes run in one run_twin; a
    numerical failure of one stops both, so then each runs alone: the one that fails is
    a finding for the page, the other is still shown."""
    from skidder.bridge.engine import EngineError
    from skidder.bridge.studies import run_twin

    try:
        tw = run_twin(scenario, progress=_rollout_progress, budget=False)
        return {m: tw for m in scenario.tires}, {}
    except EngineError:
        pass
    twins, errors = {}, {}
    for m in scenario.tires:
        try:
            twins[m] = run_twin(scenario.replace(tires=(m,)), progress=_rollout_progress,
                                budget=False)
        except EngineError as exc:
            errors[m] = f"{type(exc).__name__}: {exc}"
    return twins, errors


def _seat_result(s, twins) -> dict | None:
    """The engine seat of each mode (`analytic.SeatStats.as_dict`) and the linear seat's
    interface figures on the same terrain, speed, seed and track model
    (`analytic.seat_exposure` on `skidder response`'s grid); None without a seat."""
    from skidder import analytic
    seat = s.seat
    if seat is None:
        return None
    runs = {m: tw.results[m].seat_stats.as_dict() for m, tw in twins.items()
            if getattr(tw.results[m], "seat_stats", None) is not None}
    p = s.params
    f = np.arange(0.1, 30.0 + 0.005, 0.01)
    inputs = analytic.wheel_input(f, s.terrain_psd, s.speed_mps, wheelbase_m=p.WB,
                                  half_track_m=p.T, track_model=s.track_model, seed=s.seed)
    e = analytic.seat_exposure(s.linear_model(), inputs)
    return {"name": seat.name, "runs": runs,
            "linear": {"a8": e["interface"]["a8_eu"], "z_weighted": e["interface"]["z_weighted"],
                       "stop_crossings_per_h": e["stop_crossings_per_h"]}}


def run(job_dir: Path) -> dict:
    from skidder.analytic import RIDE_CHANNELS as CHANNELS
    from skidder.bridge.display import write_playback
    from skidder.bridge.scenario import Scenario

    s = Scenario.from_json((job_dir / "scenario.json").read_text(encoding="utf-8"))
    emit(phase="terrain", fraction=PHASES["terrain"])
    twins, errors = _twins(s)
    emit(phase="compare", fraction=PHASES["compare"])
    band = next(iter(twins.values())).band_hz if twins else None
    out = {"channels": {}, "errors": errors, "duration_s": s.duration_s,
           "band_hz": list(band) if band else None, "seed": s.seed,
           "contact_loss_fraction": None, "playback": None}
    comps = {m: tw.comparisons[m] for m, tw in twins.items()}
    for ch in CHANNELS:
        d = {}
        for m, c in comps.items():
            cc = c.channels[ch]
            keep = (cc.freq_hz >= band[0]) & (cc.freq_hz <= PLOT_MAX_HZ)   # rms: over the band
            d.update(freq_hz=cc.freq_hz[keep].tolist(),
                     psd_analytic_welch=cc.psd_analytic[keep].tolist(),
                     rms_analytic_welch=cc.rms_analytic)
            d[f"psd_{m}"] = cc.psd_engine[keep].tolist()
            d[f"rms_{m}"] = cc.rms_engine
            d[f"in_band_{m}"] = cc.in_band_fraction
        out["channels"][ch] = d
    if "contact" in comps:
        out["contact_loss_fraction"] = np.asarray(comps["contact"].contact_loss_fraction).tolist()
    # the engine's findings by their field names (studies.Findings), as the summary's
    out["findings"] = {m: tw.results[m].findings.as_dict() for m, tw in twins.items()}
    out["seat"] = _seat_result(s, twins)
    if twins:
        emit(phase="playback", fraction=PHASES["playback"])
        mode = "contact" if "contact" in twins else "bonded"
        tw = twins[mode]
        write_playback(tw.results[mode], tw.engines[mode], tw.hfield, job_dir,
                       title=f"skidder explore: {mode} tires, {s.speed_kmh:.3g} km/h")
        out["playback"] = mode
    (job_dir / "result.json").write_text(strict_json(out))
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    threading.Thread(target=_watch_parent, daemon=True, name="watch-parent").start()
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
