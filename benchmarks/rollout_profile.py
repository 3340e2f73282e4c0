"""Where `skidder rollout` spends its wall time: the engine's native stepping against the rest.

Runs ``skidder rollout`` (its defaults, or the options given after ``--``) in one fresh
child process per repeat, under cProfile, and prints the shares of that run's wall time:

engine    the engine's native stepping: wall time during which a native rollout
          (mujoco's ``Rollout.rollout``) runs on at least one of the engine's threads
          (the union of the calls' intervals, recorded by a profile hook on each
          thread the run starts; cProfile itself sees only the main thread)
playback  playback.html and scene.npz: the scene, its meshcat commands, packing, writing
figures   psd_comparison.png/svg (and the passage figures with --obstacle)
imports   the modules the command loads, skidder's and the libraries' it loads lazily
          (meshcat, msgpack, trimesh, matplotlib's backends), loaded first
other     the rest: synthesis, model building, the main thread's chunk mapping while
          no native call runs, the comparison, the summary, the other files, the table

playback and figures are the cProfile cumulative times of ``write_rollout_outputs``'
calls into them (so the same functions count before and after a change of their
insides); imports is the wall time of the import phase; "imports during the run"
(cProfile's ``_find_and_load``, counted in its category already) checks that
the phase left nothing out. The total runs from the first import to the end of the
command (the interpreter's own start, ~20 ms, is not in it). cProfile's per-call
cost inflates pure-Python work (a pure-Python packer most), not the native stepping:
each repeat also runs the command once without cProfile (the engine's intervals and
the import phase still timed) and prints that engine share beside the profiled one.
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

SHARES = ("engine", "playback", "figures", "imports", "other")
PLAYBACK = ("write_playback", "save_rollout_scene", "rollout_scene")
FIGURES = ("figures", "passage_figure", "save_figure", "save_figures", "figure_bytes")
# what the command loads when it gets there (in the command's functions, not at start-up)
LAZY_IMPORTS = ("skidder.bridge.cli", "skidder.bridge.cli._rollout", "skidder.bridge.studies",
                "skidder.bridge.display", "skidder.bridge.engine", "mujoco.rollout", "tqdm",
                "trimesh", "meshcat", "umsgpack", "msgpack", "matplotlib.backends.backend_agg",
                "matplotlib.backends.backend_svg", "PIL.PngImagePlugin", "skidder.viz._scene")


def _native_hook(intervals: list):
    """A profile function for the engine's threads: (start, end) of each native rollout,
    the calls of mujoco's ``Rollout.rollout`` (its own checks in Python are microseconds;
    the pybind11 method it calls raises no c_call event)."""
    from mujoco.rollout import Rollout

    code = Rollout.rollout.__code__
    starts: dict = {}

    def hook(frame, event, arg):
        if frame.f_code is code:
            if event == "call":
                starts[id(frame)] = time.perf_counter()
            elif event == "return":
                intervals.append((starts.pop(id(frame)), time.perf_counter()))
    return hook


def _union_s(intervals) -> float:
    total, end = 0.0, -float("inf")
    for a, b in sorted(intervals):
        if b > end:
            total += b - max(a, end)
            end = b
    return total


def child(rollout_args: list[str], top: int, profile: bool = True) -> dict:
    """One `skidder rollout` in this process, under cProfile unless ``profile`` is false
    (then only the total, the imports and the engine's intervals); its shares (seconds)."""
    import cProfile
    import importlib
    import pstats
    import threading
    import warnings

    intervals: list = []
    running = cProfile.Profile()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with warnings.catch_warnings():       # meshcat's pyzmq deprecation, as viz mutes it
            warnings.simplefilter("ignore", DeprecationWarning)
            for name in LAZY_IMPORTS:
                importlib.import_module(name)
        t_imports = time.perf_counter() - t0
        from skidder.bridge.cli import main
        threading.setprofile(_native_hook(intervals))
        if profile:
            running.enable()
        rc = main(["rollout", "--out", str(Path(tmp) / "out"), *rollout_args])
        if profile:
            running.disable()
        total = time.perf_counter() - t0
        threading.setprofile(None)
    out = {"rc": rc, "total_s": total, "engine_s": _union_s(intervals),
           "native_calls": len(intervals), "imports_s": t_imports}
    if not profile:
        return out
    st = pstats.Stats(running)
    by_name: dict = {}
    writer = None
    run_loads = 0.0
    for func, (_cc, _nc, _tt, ct, _callers) in st.stats.items():
        by_name.setdefault(func[2], []).append(func)
        if func[2] == "write_rollout_outputs":
            writer = func
        if func[2] == "_find_and_load":     # cProfile counts a recursive call's outermost
            run_loads += ct

    def from_writer(names) -> float:
        s = 0.0
        for name in names:
            for func in by_name.get(name, ()):
                edge = st.stats[func][4].get(writer)
                if edge is not None:
                    s += edge[3]
        return s

    out.update(playback_s=from_writer(PLAYBACK), figures_s=from_writer(FIGURES),
               imports_during_run_s=run_loads)
    out["other_s"] = total - sum(out[f"{k}_s"] for k in SHARES if k != "other")
    if top:
        st.sort_stats("cumulative").print_stats(top)
    return out


def _line(r: dict) -> str:
    t = r["total_s"]
    return (f"total {t:6.2f} s | " + " | ".join(f"{k} {r[f'{k}_s']:5.2f} s {r[f'{k}_s'] / t:5.1%}"
                                                for k in SHARES)
            + f" | imports during the run {r['imports_during_run_s']:.2f} s")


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
        print(f"run {i + 1}, without cProfile: total {b['total_s']:6.2f} s | engine "
              f"{b['engine_s']:5.2f} s {b['engine_s'] / b['total_s']:5.1%} | imports "
              f"{b['imports_s']:5.2f} s {b['imports_s'] / b['total_s']:5.1%}", flush=True)
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0] if k.endswith("_s")}
    cmd = " ".join(["skidder rollout", *a.rollout_args])
    print(f"`{cmd}`, medians of {len(runs)} profiled runs (each share: its median over the "
          f"median total):")
    print(f"  {_line(med)}")
    shares = ", ".join(f"{r['engine_s'] / r['total_s']:.1%}" for r in runs)
    bare_shares = ", ".join(f"{r['engine_s'] / r['total_s']:.1%}" for r in bare)
    print(f"  engine share per run, profiled: {shares}; without cProfile: {bare_shares} "
          f"(target >= 80 %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
