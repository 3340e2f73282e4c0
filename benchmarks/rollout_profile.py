"""Where `skidder rollout` spends its wall time: the engine's native stepping against the rest.

Runs ``skidder rollout`` (its defaults, or the options given after ``--``) in one fresh
child process per repeat, under cProfile, and prints the shares of that run's wall time:

engine    the engine's native stepping: wall time during which a native rollout
          (mujoco's ``Rollout.rollout``) runs on at least one of the engine's threads
          (the union of the calls' intervals, recorded by a wrapper around that
          method: no cost on any other call; cProfile itself sees only the main thread)
before    from the command's start to the first native call: imports, synthesis, model
          building (the wall time nothing overlaps)
after     from the end of the last native call to the command's end: the last tire
          mode's comparison, the figures, the playback, the summary, the table
gaps      inside the stepping, wall time with no native call running (the main thread
          late with a chunk's controls)

engine + before + after + gaps = the total. Beside them, what the main thread's profile
says of three kinds of work, wherever it ran (before, after or beside the stepping, on
the side thread's core: those are cumulative times of the main thread and of the side
thread's calls that cProfile sees, so they do not add up to the total):
playback  playback.html and scene.npz: the scene, its meshcat commands, packing, writing
figures   psd_comparison.png/svg (and the passage figures with --obstacle)
imports   the modules loaded during the command (cProfile's ``_find_and_load``)

The child imports only what the installed ``skidder`` script imports before it parses
the command line (``skidder.bridge.cli``); everything else loads where the command
loads it. The total runs from that import to the end of the command (the interpreter's
own start, ~20 ms, is not in it). cProfile's per-call cost inflates pure-Python work,
not the native stepping: each repeat also runs the command once without cProfile (the
engine's intervals still timed) and prints that engine share beside the profiled one.
Repeats alternate the two kinds of child; medians at the end (the machine's cores are
shared: single runs scatter). To compare two trees, run this script under each in
turn (e.g. PYTHONPATH pointing at a copy's namespace, as benchmarks/mutation.py does).

    python benchmarks/rollout_profile.py [--repeats 3] [--top 0] [-- --duration-s 60]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SHARES = ("engine", "before", "after", "gaps")
KINDS = ("playback", "figures", "imports")


def _time_native_calls(intervals: list):
    """(start, end) of each native rollout appended to ``intervals``: mujoco's
    ``Rollout.rollout`` (its own checks in Python are microseconds around the pybind11
    call) wrapped once in this process; returns the undo. A profile hook on every thread
    (``threading.setprofile``, which this replaced) also ran on each Python call of the
    side threads (the reference, the display's imports, the playback) and slowed them
    several-fold, a cost no user's run has."""
    from mujoco.rollout import Rollout

    native = Rollout.rollout

    def timed(self, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return native(self, *args, **kwargs)
        finally:
            intervals.append((t0, time.perf_counter()))
    Rollout.rollout = timed
    return lambda: setattr(Rollout, "rollout", native)


def _union_s(intervals) -> float:
    total, end = 0.0, -float("inf")
    for a, b in sorted(intervals):
        if b > end:
            total += b - max(a, end)
            end = b
    return total


def _span(intervals) -> tuple[float, float]:
    return min(a for a, _ in intervals), max(b for _, b in intervals)


def child(rollout_args: list[str], top: int, profile: bool = True) -> dict:
    """One `skidder rollout` in this process, under cProfile unless ``profile`` is false
    (then only the total and the engine's intervals); its shares (seconds)."""
    import cProfile
    import pstats

    intervals: list = []
    running = cProfile.Profile()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        from skidder.bridge.cli import main
        undo = _time_native_calls(intervals)     # imports mujoco: timed from t0 as the run's
        if profile:
            running.enable()
        rc = main(["rollout", "--out", str(Path(tmp) / "out"), *rollout_args])
        if profile:
            running.disable()
        t1 = time.perf_counter()
        undo()
    first, last = _span(intervals)
    engine = _union_s(intervals)
    out = {"rc": rc, "total_s": t1 - t0, "engine_s": engine, "native_calls": len(intervals),
           "before_s": first - t0, "after_s": t1 - last, "gaps_s": (last - first) - engine}
    if not profile:
        return out
    st = pstats.Stats(running)
    by_name: dict = {}
    loads = 0.0
    for func, (_cc, _nc, _tt, ct, _callers) in st.stats.items():
        by_name.setdefault(func[2], []).append(func)
        if func[2] == "_find_and_load":     # cProfile counts a recursive call's outermost
            loads += ct

    def cumulative(names) -> float:
        return sum(st.stats[func][3] for name in names for func in by_name.get(name, ()))

    out.update(playback_s=cumulative(("write_playback", "save_rollout_scene")),
               figures_s=cumulative(("figures", "passage_figure")), imports_s=loads)
    if top:
        st.sort_stats("cumulative").print_stats(top)
    return out


def _line(r: dict) -> str:
    t = r["total_s"]
    line = (f"total {t:6.2f} s | " + " | ".join(f"{k} {r[f'{k}_s']:5.2f} s {r[f'{k}_s'] / t:5.1%}"
                                                for k in SHARES))
    if "imports_s" in r:
        line += " || main thread: " + ", ".join(f"{k} {r[f'{k}_s']:.2f} s" for k in KINDS)
    return line


def _run_child(args: list[str], top: int, profile: bool) -> tuple[dict, list[str]]:
    cmd = [sys.executable, __file__, "--child", "--top", str(top)]
    if not profile:
        cmd.append("--no-profile")
    lines = subprocess.run([*cmd, "--", *args], capture_output=True, text=True,
                           check=True).stdout.strip().splitlines()
    return json.loads(lines[-1]), lines[:-1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3,
                    help="pairs of child runs, profiled and not, alternated (default 3)")
    ap.add_argument("--top", type=int, default=0,
                    help="also print the N largest cumulative entries of each child's profile")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--no-profile", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("rollout_args", nargs="*", help="options of `skidder rollout` (after --)")
    a = ap.parse_args(argv)
    if a.child:
        print(json.dumps(child(a.rollout_args, a.top, profile=not a.no_profile)))
        return 0
    runs, bare = [], []
    for i in range(a.repeats):
        r, lines = _run_child(a.rollout_args, a.top, True)
        if a.top:
            print("\n".join(lines))
        runs.append(r)
        print(f"run {i + 1}, profiled: {_line(r)}", flush=True)
        b, _ = _run_child(a.rollout_args, 0, False)
        bare.append(b)
        print(f"run {i + 1}, without cProfile: {_line(b)}", flush=True)
    cmd = " ".join(["skidder rollout", *a.rollout_args])
    for name, rs in (("profiled", runs), ("without cProfile", bare)):
        med = {k: statistics.median(r[k] for r in rs) for k in rs[0] if k.endswith("_s")}
        print(f"`{cmd}`, medians of {len(rs)} runs {name} (each share: its median over the "
              f"median total):\n  {_line(med)}")
    shares = ", ".join(f"{r['engine_s'] / r['total_s']:.1%}" for r in runs)
    bare_shares = ", ".join(f"{r['engine_s'] / r['total_s']:.1%}" for r in bare)
    print(f"  engine share per run, profiled: {shares}; without cProfile: {bare_shares} "
          f"(target >= 80 %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
