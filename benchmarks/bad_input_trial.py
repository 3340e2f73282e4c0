"""A new user's bad-input trial of the ``skidder`` command line.

Runs each case as its own process (the command line as a user types it), in a
fresh temporary folder, bounded in time (``--timeout``, default 20 s) and in
memory (``--mem-gb``, default 4: address-space limit, so a runaway allocation
fails fast instead of taking the machine), and sorts the outcome:

clean     exit 2, exactly one line on stderr, no traceback or warning, no new file
          (for the few valid inputs in the list: exit 0 and the check passes)
traceback a Python traceback on stderr (MemoryError included)
accepted  exit 0 for an input that should have been refused (or a valid input's
          check failed)
hang      ran past the time limit
noisy     refused, but not cleanly: more lines, warnings, partial output, another
          exit code, or (for an output-path refusal) after the work

Cases that need a folder the command may not write run without root's permission
bypass (``setpriv``; the trial runs as root, for whom permissions do not bind). Interrupts send
SIGINT to a rollout at several moments and measure how long it takes to act.

    python benchmarks/bad_input_trial.py                   # -m skidder.bridge.cli
    python benchmarks/bad_input_trial.py --cli ".venv/bin/skidder" -v
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shlex
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LONG = "x" * 300            # longer than NAME_MAX (255) on every common file system
SUBCOMMANDS = ("modes", "response", "reproduce", "sensitivity", "optimize", "exposure",
               "identify", "record", "mjcf", "rollout", "view", "explore")
NOBODY = 65534            # owner of the read-only fixtures


@dataclass
class Case:
    id: str
    argv: list[str]
    setup: tuple = ()          # fixture names to create in the temp folder (see FIXTURES)
    valid: bool = False        # a valid input: expected exit 0
    nobody: bool = False       # run without root's permission bypass (DROP_CAPS)
    check: str | None = None   # extra check for valid inputs (see CHECKS)
    out_path: bool = False     # an output-path refusal: must come before the work (< 3 s)
    left: str | None = None    # known and not fixed: why (counted apart, still run)


# a small campaign file and its hostile variants (the campaign cases' "spec:<name>" fixtures)
SPEC = """\
terrains = ["forestry"]
[campaign]
name = "t"
seed = 11
duration_s = 16.0
vehicles = ["3dof"]
tires = ["contact"]
speeds_kmh = [5.0]
seeds = 2
"""
SPECS = {
    "ok": SPEC,
    "escape": SPEC.replace('name = "t"', 'name = "../../escaped"'),
    "ctrl-name": SPEC.replace('name = "t"', 'name = "a\\u0007b"'),
    "long-name": SPEC.replace('name = "t"', 'name = "' + "n" * 500_000 + '"'),
    "seeds-1e12": SPEC.replace("seeds = 2", "seeds = 1000000000000"),
    "seeds-1e6": SPEC.replace("seeds = 2", "seeds = 1000000"),
    "grid-1e6": SPEC.replace("speeds_kmh = [5.0]\nseeds = 2", "seeds = 1000\nspeeds_kmh = ["
                             + ", ".join(f"{1 + i * 0.1:.1f}" for i in range(1000)) + "]"),
    "cap": SPEC.replace("seeds = 2", "seeds = 100000"),
    "dup-speeds": SPEC.replace("speeds_kmh = [5.0]", "speeds_kmh = [5.0, 5.0]"),
    "both-bonded": SPEC.replace('tires = ["contact"]', 'tires = ["both", "bonded"]'),
    "sample-unknown": SPEC.replace('terrains = ["forestry"]\n', "").replace("speeds_kmh = [5.0]\n", "")
    + "[sample]\nn = 4\nspeeds_kmh = [2, 9]\nalpha = [1e-5, 1e-3]\n",
    "sample-beside": SPEC + "[sample]\nn = 4\nspeed_kmh = [2, 9]\nalpha = [1e-5, 1e-3]\n",
    "design-unknown": SPEC + "[designs.soft]\nKTT = 9e5\n",
    "front-alone": SPEC + "[designs]\nfront = [0]\n",
    "design-nominal": SPEC + "[designs.nominal]\nKT = 9e5\n",
    "kz-on-3dof": SPEC + "[designs.soft]\nkz = 1.5e5\n",
    "deep": SPEC.replace("seeds = 2", "seeds = " + "[" * 5000 + "]" * 5000),
}


def _cases() -> list[Case]:
    C = Case
    rec, rec3 = "rec13.csv", "rec3.csv"
    cases = [
        # ---- modes
        C("modes-params-missing", ["modes", "--params", "nope.toml"]),
        C("modes-params-binary", ["modes", "--params", "bin.toml"], ("bin.toml",)),
        C("modes-params-dir", ["modes", "--params", "adir/"], ("adir",)),
        C("modes-params-unreadable", ["modes", "--params", "secret.toml"], ("secret.toml",), nobody=True),
        C("modes-params-latin1", ["modes", "--params", "latin1.toml"], ("latin1.toml",)),
        C("modes-params-wrong-vehicle", ["modes", "--model", "3dof", "--params", "table3"]),
        C("modes-params-kz-1e300", ["modes", "--params", "kz1e300.toml"], ("kz1e300.toml",)),
        C("modes-plot-is-dir", ["modes", "--plot", "adir"], ("adir",), out_path=True),
        C("modes-plot-no-suffix", ["modes", "--plot", "fig.bogus"]),
        C("modes-plot-long-name", ["modes", "--plot", LONG + ".png"], out_path=True),
        C("modes-plot-readonly", ["modes", "--plot", "ro/m.png"], ("ro",), nobody=True, out_path=True),
        C("modes-plot-missing-parent", ["modes", "--plot", "no/such/m.png"], out_path=True),
        C("modes-unknown-option", ["modes", "--bogus"]),
        # ---- response
        C("response-seed-negative", ["response", "--seed", "-1"]),
        C("response-seed-huge", ["response", "--terrain-seed", str(2**70)]),
        C("response-speed-nan", ["response", "--speed-kmh", "nan"]),
        C("response-speed-zero", ["response", "--speed-kmh", "0"]),
        C("response-speed-1e300", ["response", "--speed-kmh", "1e300"]),
        C("response-speed-1e6", ["response", "--speed-kmh", "1e6"]),
        C("response-band-reversed", ["response", "--band-hz", "20", "0.5"]),
        C("response-band-huge", ["response", "--band-hz", "0.5", "1e12"]),
        C("response-band-tiny", ["response", "--band-hz", "1e-300", "20"]),
        C("response-alpha-alone", ["response", "--alpha", "1e-4"]),
        C("response-alpha-negative", ["response", "--alpha", "-1", "--beta", "2"]),
        C("response-alpha-1e300", ["response", "--alpha", "1e300", "--beta", "2"]),
        C("response-beta-huge", ["response", "--alpha", "1e-4", "--beta", "1e6"]),
        C("response-terrain-unknown", ["response", "--terrain", "moon"]),
        C("response-params-kz-1e300", ["response", "--params", "kz1e300.toml"], ("kz1e300.toml",)),
        C("response-params-ms-tiny", ["response", "--params", "ms-tiny.toml"], ("ms-tiny.toml",)),
        C("response-params-3dof-for-13", ["response", "--model", "13dof", "--params", "table3-unsuspended"]),
        C("response-plot-is-file", ["response", "--plot", "afile"], ("afile",), out_path=True),
        C("response-plot-readonly", ["response", "--plot", "ro"], ("ro",), nobody=True, out_path=True),
        C("response-plot-long", ["response", "--plot", LONG], out_path=True),
        C("response-unknown-option", ["response", "--sped-kmh", "5"]),
        # ---- reproduce
        # --out DIR is the one spelling now (README): an existing folder takes the file
        C("reproduce-out-dir", ["reproduce", "--out", "adir"], ("adir",), valid=True, check="in-adir"),
        C("reproduce-out-readonly", ["reproduce", "--out", "ro/r.md"], ("ro",), nobody=True, out_path=True),
        C("reproduce-out-long", ["reproduce", "--out", LONG + ".md"], out_path=True),
        C("reproduce-params-missing", ["reproduce", "--params", "nope"]),
        C("reproduce-params-3dof", ["reproduce", "--params", "table3-unsuspended"]),
        C("reproduce-out-symlink", ["reproduce", "--out", "link.md"], ("link.md",), out_path=True),
        # ---- sensitivity
        C("sensitivity-step-2", ["sensitivity", "--step", "2"]),
        C("sensitivity-step-nan", ["sensitivity", "--step", "nan"]),
        C("sensitivity-vary-unknown", ["sensitivity", "--vary", "kzz"]),
        C("sensitivity-n-huge", ["sensitivity", "--global", "--n", str(2**30)]),
        C("sensitivity-n-not-pow2", ["sensitivity", "--global", "--n", "100"]),
        C("sensitivity-seed-negative", ["sensitivity", "--global", "--n", "8", "--seed", "-1"]),
        C("sensitivity-bootstrap-huge", ["sensitivity", "--global", "--n", "8", "--bootstrap", str(10**9)]),
        C("sensitivity-n-without-global", ["sensitivity", "--n", "8"]),
        C("sensitivity-terrain-seed-neg", ["sensitivity", "--terrain-seed", "-3"]),
        C("sensitivity-params-kz-1e300", ["sensitivity", "--params", "kz1e300.toml"], ("kz1e300.toml",)),
        # ---- optimize
        C("optimize-pop-huge", ["optimize", "--pop", "100000000", "--gen", "2"]),
        C("optimize-gen-huge", ["optimize", "--pop", "8", "--gen", str(10**9)]),
        C("optimize-pop-zero", ["optimize", "--pop", "0"]),
        C("optimize-seed-negative", ["optimize", "--seed", "-1"]),
        C("optimize-weights-bad", ["optimize", "--weights", "1", "1", "1"]),
        C("optimize-weights-nan", ["optimize", "--weights", "nan", "0.5", "0.5"]),
        C("optimize-plot-no-out", ["optimize", "--plot", "--pop", "8", "--gen", "1"]),
        C("optimize-out-file", ["optimize", "--out", "afile", "--pop", "8", "--gen", "1"], ("afile",), out_path=True),
        C("optimize-out-readonly", ["optimize", "--out", "ro/o", "--pop", "8", "--gen", "1"], ("ro",), nobody=True, out_path=True),
        C("optimize-resume-missing", ["optimize", "--checkpoint", "ck.pkl", "--resume"]),
        C("optimize-checkpoint-dir", ["optimize", "--checkpoint", "adir", "--pop", "8", "--gen", "1"], ("adir",), out_path=True),
        C("optimize-checkpoint-garbage", ["optimize", "--checkpoint", "afile", "--resume", "--pop", "8", "--gen", "1"], ("afile",)),
        C("optimize-engine-duration-short", ["optimize", "--confirm-engine", "--engine-duration-s", "1"]),
        # ---- exposure
        C("exposure-missing", ["exposure", "nope.csv"]),
        C("exposure-dir", ["exposure", "adir"], ("adir",)),
        C("exposure-three-files", ["exposure", rec, rec, rec], (rec,)),
        C("exposure-empty-file", ["exposure", "empty.csv"], ("empty.csv",)),
        C("exposure-binary-csv", ["exposure", "bin.csv"], ("bin.csv",)),
        C("exposure-wrong-suffix", ["exposure", "rec.txt"], ("rec.txt",)),
        C("exposure-nan-cell", ["exposure", "nan.csv"], ("nan.csv",)),
        C("exposure-complex-npz", ["exposure", "complex.npz"], ("complex.npz",)),
        C("exposure-object-npz", ["exposure", "object.npz"], ("object.npz",)),
        C("exposure-meta-wrong-type", ["exposure", "badmeta.csv"], ("badmeta.csv",)),
        C("exposure-h-1e300", ["exposure", rec, "--exposure-h", "1e300"], (rec,)),
        C("exposure-h-zero", ["exposure", rec, "--exposure-h", "0"], (rec,)),
        C("exposure-resolution-tiny", ["exposure", rec, "--resolution-hz", "1e-9"], (rec,)),
        C("exposure-resolution-huge", ["exposure", rec, "--resolution-hz", "1e9"], (rec,)),
        C("exposure-overlap-1", ["exposure", rec, "--overlap", "1"], (rec,)),
        C("exposure-band-reversed", ["exposure", rec, "--band-hz", "20", "1"], (rec,)),
        C("exposure-band-nan", ["exposure", rec, "--band-hz", "nan", "20"], (rec,)),
        C("exposure-fs-mismatch", ["exposure", rec, "--fs-hz", "50"], (rec,)),
        C("exposure-map-missing", ["exposure", rec, "--map", "nope.toml"], (rec,)),
        C("exposure-geometry-binary", ["exposure", rec, "--geometry", "bin.toml"], (rec, "bin.toml")),
        C("exposure-params-3dof", ["exposure", rec, "--params", "table3-unsuspended"], (rec,), valid=True),
        C("exposure-out-dir", ["exposure", rec, "--out", "adir"], (rec, "adir"), valid=True, check="in-adir"),
        C("exposure-out-readonly", ["exposure", rec, "--out", "ro/e.json"], (rec, "ro"), nobody=True, out_path=True),
        C("exposure-out-long", ["exposure", rec, "--out", LONG + ".json"], (rec,), out_path=True),
        C("exposure-out-symlink", ["exposure", rec, "--out", "link.json"], (rec, "link.json"), out_path=True),
        C("exposure-out-fifo", ["exposure", rec, "--out", "fifo.json"], (rec, "fifo.json"), out_path=True),
        C("exposure-out-device", ["exposure", rec, "--out", "dev.json"], (rec, "dev.json"), out_path=True),
        C("exposure-plot-file", ["exposure", rec, "--plot", "afile"], (rec, "afile"), out_path=True),
        C("exposure-bom-csv", ["exposure", "bom.csv"], ("bom.csv",), valid=True),
        C("exposure-crlf-csv", ["exposure", "crlf.csv"], ("crlf.csv",), valid=True),
        C("exposure-json-shape", ["exposure", rec, "--json"], (rec,), valid=True, check="json-records"),
        # ---- identify
        C("identify-params-13dof", ["identify", rec3, "--params", "table3"], (rec3,)),
        C("identify-params-file-13dof", ["identify", rec3, "--params", "my-unsuspended.toml"],
          (rec3, "my-unsuspended.toml")),
        C("identify-n-freq-huge", ["identify", rec3, "--n-freq", str(10**9)], (rec3,)),
        C("identify-n-freq-2", ["identify", rec3, "--n-freq", "2"], (rec3,)),
        C("identify-band-beyond-nyquist", ["identify", rec3, "--band-hz", "0.5", "1000"], (rec3,)),
        C("identify-speed-nan", ["identify", rec3, "--speed-kmh", "nan"], (rec3,)),
        C("identify-meta-wrong-type", ["identify", "badmeta.csv"], ("badmeta.csv",)),
        C("identify-plot-dir", ["identify", rec3, "--plot", "adir"], (rec3, "adir"), out_path=True),
        C("identify-plot-readonly", ["identify", rec3, "--plot", "ro/i.png"], (rec3, "ro"), nobody=True, out_path=True),
        C("identify-out-dir", ["identify", rec3, "--out", "adir"], (rec3, "adir"), valid=True, check="in-adir"),
        C("identify-short-record", ["identify", "short.csv"], ("short.csv",)),
        # ---- record
        C("record-seed-negative", ["record", "--csv", "r.csv", "--seed", "-1", "--duration-s", "16"]),
        C("record-duration-1", ["record", "--csv", "r.csv", "--duration-s", "1"]),
        C("record-duration-1e300", ["record", "--csv", "r.csv", "--duration-s", "1e300"]),
        C("record-csv-empty", ["record", "--csv", "", "--duration-s", "16"]),
        C("record-csv-npz-name", ["record", "--csv", "r.npz", "--duration-s", "16"]),
        C("record-csv-dir", ["record", "--csv", "adir", "--duration-s", "16"], ("adir",), out_path=True),
        C("record-csv-readonly", ["record", "--csv", "ro/r.csv"], ("ro",), nobody=True, out_path=True),
        C("record-csv-long", ["record", "--csv", LONG + ".csv"], out_path=True),
        C("record-speed-1e6", ["record", "--csv", "r.csv", "--speed-kmh", "1e6"]),
        C("record-no-output", ["record", "--duration-s", "16"]),
        # the vehicle is the one --params describes (README): a 13-DOF record
        C("record-params-13-for-3", ["record", "--csv", "r.csv", "--params", "table3", "--duration-s", "16"],
          valid=True),
        # ---- mjcf
        C("mjcf-unknown-set", ["mjcf", "nope", "--out", "m"]),
        # a file's name says nothing: its vehicle key decides (the 13-DOF here)
        C("mjcf-name-says-unsuspended", ["mjcf", "my-unsuspended.toml", "--out", "m"], ("my-unsuspended.toml",),
          valid=True),
        C("mjcf-out-file", ["mjcf", "--out", "afile"], ("afile",), out_path=True),
        C("mjcf-out-readonly", ["mjcf", "--out", "ro"], ("ro",), nobody=True, out_path=True),
        C("mjcf-out-long", ["mjcf", "--out", LONG], out_path=True),
        C("mjcf-default-not-in-package", ["mjcf"], valid=True, check="mjcf-cwd"),
        # ---- rollout
        C("rollout-seed-negative", ["rollout", "--seed", "-1", "--duration-s", "16"]),
        C("rollout-duration-1e300", ["rollout", "--duration-s", "1e300"]),
        C("rollout-duration-1", ["rollout", "--duration-s", "1"]),
        C("rollout-dt-1e-9", ["rollout", "--dt-s", "1e-9", "--duration-s", "16"]),
        C("rollout-dt-nan", ["rollout", "--dt-s", "nan"]),
        C("rollout-speed-1e6", ["rollout", "--speed-kmh", "1e6", "--duration-s", "16"]),
        C("rollout-speed-1e300", ["rollout", "--speed-kmh", "1e300", "--duration-s", "16"]),
        C("rollout-params-3dof-for-13", ["rollout", "--model", "13dof", "--params", "table3-unsuspended", "--duration-s", "16"]),
        C("rollout-params-kz-1e300", ["rollout", "--params", "kz1e300.toml", "--duration-s", "16"], ("kz1e300.toml",)),
        C("rollout-out-file", ["rollout", "--out", "afile"], ("afile",), out_path=True),
        C("rollout-out-readonly", ["rollout", "--out", "ro/o"], ("ro",), nobody=True, out_path=True),
        C("rollout-out-long", ["rollout", "--out", LONG], out_path=True),
        # a link to a folder is written through (the link stays); a link to a file is refused
        C("rollout-out-symlink", ["rollout", "--out", "linkdir", "--duration-s", "16"], ("linkdir",),
          valid=True, check="link-kept"),
        C("rollout-tires-bad", ["rollout", "--tires", "square"]),
        # ---- view
        C("view-missing-dir", ["view", "nope"]),
        C("view-file", ["view", "afile"], ("afile",)),
        C("view-empty-dir", ["view", "adir"], ("adir",)),
        C("view-port-bad", ["view", "adir", "--port", "70000"], ("adir",)),
        C("view-exaggeration-1e300", ["view", "scene", "--exaggeration", "1e300"], ("scene",)),
        C("view-exaggeration-neg", ["view", "scene", "--exaggeration", "-1"], ("scene",)),
        C("view-max-duration-1e300", ["view", "scene", "--max-duration-s", "1e300", "--port", "1"], ("scene",)),
        C("view-corrupt-scene", ["view", "badscene"], ("badscene",)),
        # ---- hostile use: served pages, outputs, obstacles (issue: campaigns, folders, pages)
        C("view-empty-scene", ["view", "emptyscene"], ("emptyscene",)),
        C("view-text-scene", ["view", "textscene"], ("textscene",)),
        C("view-zero-quat-scene", ["view", "zeroquat", "--port", "0"], ("zeroquat",)),
        C("rollout-obstacle-underscore", ["rollout", "--obstacle", "log:x=1_0,d=0.3"]),
        C("rollout-obstacles-300", ["rollout", "--terrain", "flat", "--tire-shape", "disc"]
          + [a for i in range(300) for a in ("--obstacle", f"log:x={i},d=0.3")]),
        C("rollout-obstacles-overlap", ["rollout", "--terrain", "flat", "--tire-shape", "disc",
                                        "--duration-s", "60", "--obstacle", "log:x=10,d=0.3",
                                        "--obstacle", "log:x=10.1,d=0.3"]),
        C("rollout-point-tires-log", ["rollout", "--terrain", "flat", "--duration-s", "60",
                                      "--elements", "geometric", "--obstacle", "log:x=10,d=0.3"]),
        C("rollout-out-users-summary", ["rollout", "--duration-s", "16", "--out", "userout"],
          ("userout",), out_path=True),
        C("modes-out-users-file", ["modes", "--out", "userout"], ("userout",), out_path=True),
        C("explore-engine-duration-1e9", ["explore", "--engine-duration-s", "1e9"]),
        C("explore-port-underscore", ["explore", "--port", "1_0"]),
        C("explore-pareto-nan", ["explore", "--pareto", "nanfront.json"], ("nanfront.json",)),
        C("explore-note-not-text", ["explore", "--params", "note5.toml"], ("note5.toml",)),
        C("response-speed-100kb", ["response", "--speed-kmh", "9" * 100_000 + "x"]),
        # ---- campaign: its folder, its size, its scheduler, its file (docs/campaigns.md)
        C("campaign-name-escapes", ["campaign", "spec.toml"], ("spec:escape",)),
        C("campaign-name-control-char", ["campaign", "spec.toml", "--dry-run"], ("spec:ctrl-name",)),
        C("campaign-name-500k", ["campaign", "spec.toml", "--dry-run"], ("spec:long-name",)),
        C("campaign-seeds-1e12", ["campaign", "spec.toml", "--dry-run"], ("spec:seeds-1e12",)),
        C("campaign-seeds-1e6-dry-run", ["campaign", "spec.toml", "--dry-run"], ("spec:seeds-1e6",)),
        C("campaign-grid-1e6-dry-run", ["campaign", "spec.toml", "--dry-run"], ("spec:grid-1e6",)),
        C("campaign-at-cap-dry-run-json", ["campaign", "spec.toml", "--dry-run", "--json"], ("spec:cap",),
          valid=True, check="json-dry-run"),
        C("campaign-duplicate-speeds", ["campaign", "spec.toml", "--dry-run"], ("spec:dup-speeds",)),
        C("campaign-tires-both-bonded", ["campaign", "spec.toml", "--dry-run"], ("spec:both-bonded",)),
        C("campaign-sample-unknown-key", ["campaign", "spec.toml", "--dry-run"], ("spec:sample-unknown",)),
        C("campaign-sample-beside-terrains", ["campaign", "spec.toml", "--dry-run"], ("spec:sample-beside",)),
        C("campaign-design-unknown-field", ["campaign", "spec.toml", "--dry-run"], ("spec:design-unknown",)),
        C("campaign-front-without-optimize", ["campaign", "spec.toml", "--dry-run"], ("spec:front-alone",)),
        C("campaign-design-named-nominal", ["campaign", "spec.toml", "--dry-run"], ("spec:design-nominal",)),
        C("campaign-suspension-design-3dof", ["campaign", "spec.toml", "--dry-run"], ("spec:kz-on-3dof",)),
        C("campaign-spec-deep", ["campaign", "spec.toml", "--dry-run"], ("spec:deep",)),
        C("campaign-spec-fifo", ["campaign", "fifo.toml", "--dry-run"], ("fifo.toml",)),
        C("campaign-spec-big", ["campaign", "big.toml", "--dry-run"], ("big.toml",)),
        C("campaign-spec-latin1", ["campaign", "latin1-spec.toml", "--dry-run"], ("latin1-spec.toml",)),
        C("campaign-scheduler-garbage", ["campaign", "spec.toml", "--scheduler", "garbage"], ("spec:ok",)),
        C("campaign-scheduler-http", ["campaign", "spec.toml", "--scheduler", "http://127.0.0.1:8786"], ("spec:ok",)),
        C("campaign-scheduler-ipv6-open", ["campaign", "spec.toml", "--scheduler", "tcp://[::1"], ("spec:ok",)),
        C("campaign-scheduler-closed-port", ["campaign", "spec.toml", "--scheduler", "tcp://127.0.0.1:1"], ("spec:ok",)),
        C("campaign-workers-1000", ["campaign", "spec.toml", "--workers", "1000"], ("spec:ok",)),
        C("campaign-batch-1e6", ["campaign", "spec.toml", "--batch-size", "1000000"], ("spec:ok",)),
        C("campaign-other-spec-into-folder", ["campaign", "spec.toml", "--out", "fold"], ("spec:ok", "fold")),
        C("campaign-foreign-part", ["campaign", "spec.toml", "--out", "parts"], ("spec:ok", "parts")),
        C("campaign-report-empty", ["campaign", "report", "rep-empty"], ("rep-empty",)),
        C("campaign-report-truncated", ["campaign", "report", "rep-truncated"], ("rep-truncated",)),
        C("campaign-report-foreign", ["campaign", "report", "rep-foreign"], ("rep-foreign",)),
        C("campaign-report-folder", ["campaign", "report", "rep-folder"], ("rep-folder",)),
        # ---- the top level
        C("top-no-command", []),
        C("top-unknown-command", ["frobnicate"]),
    ]
    return cases


# ----------------------------------------------------------------------------- fixtures
def _make_records(fix: Path, src: Path) -> None:
    code = (
        "import sys\n"
        "from skidder import analytic as a\n"
        "from pathlib import Path\n"
        "recs = a\n"
        "psd = a.terrain('forestry')\n"
        "for name, m in (('rec13', a.model13(a.load_params('table3'))),\n"
        "                ('rec3', a.model3(a.load_params('table3-unsuspended')))):\n"
        "    r = a.synthesize_record(m, psd, 5 / 3.6, duration_s=64.0, fs_hz=200.0, seed=1)\n"
        "    Path(sys.argv[1], name + '.csv').write_text(recs.record_to_csv(r))\n"
        "    Path(sys.argv[1], name + '.npz').write_bytes(recs.record_to_npz(r))\n")
    subprocess.run([sys.executable, "-c", code, str(fix)], cwd=src, check=True,
                   env=dict(os.environ, PYTHONPATH=str(src)))


def _make_scene(fix: Path, cli: list[str], env) -> None:
    subprocess.run(cli + ["rollout", "--duration-s", "16", "--tires", "bonded", "--out",
                          str(fix / "scene")], cwd=fix, env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=300)


def _setup(name: str, tmp: Path, fix: Path) -> None:
    p = tmp / name
    src13 = (fix / "rec13.csv").read_text()
    if name in ("rec13.csv", "rec3.csv"):
        shutil.copy(fix / name, p)
    elif name == "bin.toml" or name == "bin.csv":
        p.write_bytes(bytes(range(256)) * 4)
    elif name in ("adir", "ro"):
        p.mkdir()
        if name == "ro":
            os.chown(p, NOBODY, NOBODY)
            p.chmod(0o555)     # another user's, read-only: see DROP_CAPS
    elif name == "afile":
        p.write_text("not what you think\n")
    elif name == "secret.toml":
        p.write_text('base = "table3"\n')
        os.chown(p, NOBODY, NOBODY)
        p.chmod(0o600)
    elif name == "latin1.toml":
        p.write_bytes('base = "table3"\n# m\xe4\xdfig\n'.encode("latin-1"))
    elif name == "kz1e300.toml":
        p.write_text('base = "table3"\n[values]\nkz = 1e300\n')
    elif name == "ms-tiny.toml":
        p.write_text('base = "table3"\n[values]\nms = 1e-300\n')
    elif name == "my-unsuspended.toml":
        p.write_text('base = "table3"\n[values]\nkz = 160000.0\n')
    elif name == "empty.csv":
        p.write_text("")
    elif name == "rec.txt":
        p.write_text(src13)
    elif name == "nan.csv":
        lines = src13.splitlines()
        i = next(k for k, x in enumerate(lines) if x and x[0].isdigit()) + 5
        cells = lines[i].split(",")
        cells[2] = "nan"
        lines[i] = ",".join(cells)
        p.write_text("\n".join(lines) + "\n")
    elif name in ("complex.npz", "object.npz"):
        import numpy as np
        with np.load(fix / "rec13.npz") as z:
            arrays = {k: z[k] for k in z.files}
        if name == "complex.npz":
            arrays["acc3_z"] = arrays["acc3_z"] * (1 + 1j)
        else:
            arrays["acc3_z"] = np.array([str(x) for x in arrays["acc3_z"]])
        np.savez(p, **arrays)
    elif name == "badmeta.csv":
        lines = src13.splitlines()
        for k, x in enumerate(lines):
            if x.startswith("# meta:"):
                meta = json.loads(x[7:])
                meta["speed_mps"] = "fast"
                meta["contact_loss_fraction"] = "none"
                lines[k] = "# meta: " + json.dumps(meta)
        p.write_text("\n".join(lines) + "\n")
    elif name == "short.csv":
        lines = src13.splitlines()
        head = [x for x in lines if x.startswith("#") or not x[:1].isdigit()]
        body = [x for x in lines if x[:1].isdigit()]
        p.write_text("\n".join(head + body[:400]) + "\n")   # 2 s
    elif name == "bom.csv":
        p.write_bytes(b"\xef\xbb\xbf" + "\n".join(x for x in src13.splitlines()
                                                  if not x.startswith("#")).encode() + b"\n")
    elif name == "crlf.csv":
        p.write_bytes(src13.replace("\n", "\r\n").encode())
    elif name in ("link.json", "link.md"):
        target = tmp / ("target-" + name)
        target.write_text("keep me\n")
        p.symlink_to(target.name)
    elif name == "linkdir":
        (tmp / "realdir").mkdir()
        p.symlink_to("realdir")
    elif name == "fifo.json":
        os.mkfifo(p)
    elif name == "dev.json":
        os.mknod(p, stat.S_IFCHR | 0o666, os.makedev(1, 3))    # a /dev/null of our own
    elif name == "scene":
        shutil.copytree(fix / "scene", p)
    elif name in ("emptyscene", "textscene", "zeroquat"):
        p.mkdir()
        if name == "zeroquat":
            import numpy as np
            with np.load(fix / "scene" / "scene.npz") as z:
                arrays = {k: z[k] for k in z.files}
            arrays["body_quat"] = np.zeros_like(arrays["body_quat"])
            np.savez(p / "scene.npz", **arrays)
        else:
            (p / "scene.npz").write_bytes(b"" if name == "emptyscene" else b"not a scene\n" * 40)
    elif name == "userout":
        p.mkdir()
        for f in ("summary.json", "modes.json"):
            (p / f).write_text('{"the user\'s": "own"}\n')
    elif name == "nanfront.json":
        o = '{"z": 1.0, "theta": 0.5, "phi": 0.5}'
        p.write_text('{"objective": "weighted", "front": [{"design": {"kz": NaN}, "objectives": %s}], '
                     '"nominal": {"objectives": %s}, "optimum": {"objectives": %s}, "terrain": '
                     '{"alpha": 1e-4, "beta": 1.75, "name": "forestry"}, "speed_kmh": 5, '
                     '"track_model": "paper-mean", "band_hz": [0.5, 20]}' % (o, o, o))
    elif name == "note5.toml":
        p.write_text('base = "table3"\n[values]\nkz = { value = 160000.0, note = 5 }\n')
    elif name.startswith("spec:"):
        (tmp / "spec.toml").write_text(SPECS[name[5:]])
    elif name == "fifo.toml":
        os.mkfifo(p)
    elif name == "big.toml":
        p.write_text(SPEC + "#" * (2 << 20))
    elif name == "latin1-spec.toml":
        p.write_bytes(SPEC.encode() + "# m\xe4\xdfig\n".encode("latin-1"))
    elif name in ("fold", "parts") or name.startswith("rep-"):
        _campaign_folder(name, tmp)
    elif name == "badscene":
        p.mkdir()
        (p / "scene.npz").write_bytes(b"PK\x03\x04 broken")
    else:
        raise KeyError(name)


def _campaign_folder(name: str, tmp: Path) -> None:
    """A campaign folder as a hostile user leaves it (made by skidder's own writers)."""
    code = (
        "import sys, json\n"
        "from pathlib import Path\n"
        "import pyarrow as pa, pyarrow.parquet as pq\n"
        "from skidder.bridge.campaign import spec_from_dict, result_columns, label_columns\n"
        "from skidder.bridge.campaign._table import write_batch\n"
        "import tomllib\n"
        "name, tmp, spec = sys.argv[1], Path(sys.argv[2]), sys.argv[3]\n"
        "out = tmp / name\n"
        "out.mkdir()\n"
        "raw = tomllib.loads(spec.replace('duration_s = 16.0', 'duration_s = 20.0'))\n"
        "s = spec_from_dict(raw)\n"
        "rows = [{**{c: None for c in result_columns()}, 'key': r.scenario.key, 'error': 'x'}\n"
        "        for r in s.runs()]\n"
        "if name == 'fold':\n"
        "    write_batch(out, rows)\n"
        "    (out / 'campaign.json').write_text(json.dumps({'name': 't', 'seed': 11, 'spec': raw}))\n"
        "elif name == 'parts':\n"
        "    (out / 'results').mkdir()\n"
        "    pq.write_table(pa.Table.from_pylist([{'key': 'a', 'x': 1}]), out / 'results' / 'part-a.parquet')\n"
        "else:\n"
        "    (out / 'campaign.json').write_text('{\"seed\": 1}')\n"
        "    t = out / 'campaign.parquet'\n"
        "    buf = tmp / 'x.parquet'\n"
        "    pq.write_table(pa.Table.from_pylist([{'a': 1}]), buf)\n"
        "    kind = name[4:]\n"
        "    if kind == 'empty': t.write_bytes(b'')\n"
        "    elif kind == 'truncated': t.write_bytes(buf.read_bytes()[:-20])\n"
        "    elif kind == 'foreign': t.write_bytes(buf.read_bytes())\n"
        "    else: t.mkdir()\n"
        "    buf.unlink()\n")
    subprocess.run([sys.executable, "-c", code, name, str(tmp), SPEC], check=True,
                   env=dict(os.environ, PYTHONPATH=str(ROOT)))


# ----------------------------------------------------------------------------- running
# root without the capabilities that bypass file permissions: folders owned by
# another user with mode 555 are then read-only to the command, as for a user
DROP_CAPS = ["setpriv", "--bounding-set", "-dac_override,-dac_read_search,-fowner"]


def _interruptible():
    # a shell's background job starts with SIGINT ignored, and Python then installs
    # no KeyboardInterrupt handler: restore the default so SIGINT acts as Ctrl-C
    os.setsid()
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _limits(mem_gb: float, nobody: bool):
    def pre():
        _interruptible()
        lim = int(mem_gb * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (lim, lim))
    return pre


def _snapshot(tmp: Path) -> set[str]:
    return {str(p.relative_to(tmp)) for p in tmp.rglob("*")}


def _check(name: str, tmp: Path, stdout: str, t0: float, src: Path) -> str | None:
    """None if a valid input's result is right, else what is wrong."""
    if name == "json-records":
        try:
            doc = json.loads(stdout)
        except json.JSONDecodeError:
            return "stdout is not JSON"
        ok = isinstance(doc, dict) and isinstance(doc.get("records"), list)
        return None if ok else "one record's --json is not {'records': [...]}, as two records' is"
    if name == "json-dry-run":
        try:
            doc = json.loads(stdout)
        except json.JSONDecodeError:
            return "--dry-run --json did not print JSON"
        late = time.time() - t0 > 1.5     # the process's start-up included
        return ("no n_runs" if "n_runs" not in doc else "took over 1.5 s" if late else None)
    if name == "in-adir":
        return None if any((tmp / "adir").iterdir()) else "nothing written into the folder"
    if name == "link-kept":
        link = tmp / "linkdir"
        if not link.is_symlink():
            return "the link was replaced"
        return None if (tmp / "realdir" / "summary.json").is_file() else "no summary.json behind the link"
    if name == "mjcf-cwd":
        changed = [p.name for p in (src / "mjcf").glob("*.xml") if p.stat().st_mtime > t0]
        if changed:
            return f"wrote inside the package: {', '.join(changed)}"
        xml = list(tmp.glob("*.xml"))
        return None if xml else "no XML written in the current folder"
    return None


def run_case(case: Case, cli: list[str], fix: Path, env: dict, timeout: float,
             mem_gb: float, src: Path) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix="skidder-trial-"))
    tmp.chmod(0o777)
    try:
        for name in case.setup:
            _setup(name, tmp, fix)
        before = _snapshot(tmp)
        t0 = time.monotonic()
        t_wall0 = time.time()
        pre = DROP_CAPS if case.nobody else []
        proc = subprocess.Popen(pre + cli + case.argv, cwd=tmp, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True,
                                preexec_fn=_limits(mem_gb, case.nobody))
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, err = proc.communicate()
            return dict(id=case.id, outcome="hang", rc=None, wall_s=timeout, stderr=err[-300:])
        wall = time.monotonic() - t0
        new = sorted(_snapshot(tmp) - before)
        lines = [x for x in err.splitlines() if x.strip()]
        rc = proc.returncode
        sub = case.argv[0] if case.argv and case.argv[0] in SUBCOMMANDS else None
        res = dict(id=case.id, rc=rc, wall_s=round(wall, 2), stderr=err[-400:], new=new[:5])
        if "Traceback" in err or "MemoryError" in err:
            res["outcome"] = "hang" if "MemoryError" in err else "traceback"
        elif case.valid:
            problem = _check(case.check, tmp, out, t_wall0, src) if (rc == 0 and case.check) else None
            res["outcome"] = "clean" if rc == 0 and problem is None else "accepted"
            if problem:
                res["why"] = problem
            elif rc != 0:
                res["why"] = "a valid input refused"
        elif rc == 0:
            res["outcome"] = "accepted"
        elif (rc == 2 and len(lines) == 1 and not new and "Warning" not in err
              and (not sub or lines[0].startswith(f"skidder {sub}:"))):
            res["outcome"] = "clean"
        else:
            res["outcome"] = "noisy"
            res["why"] = ("partial output" if new else f"{len(lines)} stderr lines"
                          if len(lines) != 1 else "warning" if "Warning" in err
                          else f"exit {rc}" if rc != 2 else "message does not name the command")
        return res
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def run_interrupt(cli: list[str], env: dict, delay_s: float, argv: list[str]) -> dict:
    """SIGINT after ``delay_s``: time to exit, exit code, stderr, leftovers."""
    tmp = Path(tempfile.mkdtemp(prefix="skidder-int-"))
    try:
        proc = subprocess.Popen(cli + argv, cwd=tmp, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, preexec_fn=_interruptible)
        time.sleep(delay_s)
        if proc.poll() is not None:
            return dict(id=f"interrupt-{argv[0]}-{delay_s:g}s", outcome="finished-first")
        t0 = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)     # like Ctrl-C: the whole process group
        try:
            out, err = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            return dict(id=f"interrupt-{argv[0]}-{delay_s:g}s", outcome="hang")
        act = time.monotonic() - t0
        left = sorted(_snapshot(tmp))
        lines = [x for x in err.splitlines() if x.strip()]
        ok = (act < 1.0 and proc.returncode == 130 and len(lines) == 1
              and "Traceback" not in err and not left)
        return dict(id=f"interrupt-{argv[0]}-{delay_s:g}s", act_s=round(act, 2),
                    rc=proc.returncode, left=left[:5], stderr=err[-300:],
                    outcome="clean" if ok else ("traceback" if "Traceback" in err else "noisy"))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cli", default=f"{shlex.quote(sys.executable)} -m skidder.bridge.cli",
                    help="the command line to try (default: this Python, -m skidder.bridge.cli, "
                    "run from the checkout)")
    ap.add_argument("--src", default=str(ROOT), metavar="DIR",
                    help="source tree on PYTHONPATH (default this checkout; e.g. a `git "
                    "archive` of an older commit, to compare)")
    ap.add_argument("--timeout", type=float, default=20.0, help="seconds per case")
    ap.add_argument("--mem-gb", type=float, default=4.0, help="address-space limit per case")
    ap.add_argument("-k", default=None, help="only cases whose id contains this")
    ap.add_argument("--no-interrupts", action="store_true")
    ap.add_argument("--json", default=None, metavar="FILE", help="write every outcome to FILE")
    ap.add_argument("-v", action="store_true", help="print each case")
    args = ap.parse_args(argv)
    cli = shlex.split(args.cli)
    src = Path(args.src).resolve()
    env = dict(os.environ, PYTHONPATH=str(src), MPLBACKEND="Agg", PYTHONWARNINGS="default")
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    fix = Path(tempfile.mkdtemp(prefix="skidder-fix-"))
    fix.chmod(0o755)
    mpl = fix / "mpl"
    mpl.mkdir()
    mpl.chmod(0o777)
    env["MPLCONFIGDIR"] = str(mpl)
    cases = [c for c in _cases() if args.k is None or args.k in c.id]
    results = []
    try:
        _make_records(fix, src)
        if any({"scene", "zeroquat"} & set(c.setup) for c in cases):
            _make_scene(fix, cli, env)
        for c in cases:
            r = run_case(c, cli, fix, env, args.timeout, args.mem_gb, src)
            if c.out_path and r["outcome"] == "clean" and r["wall_s"] > 5.0:
                r["outcome"], r["why"] = "noisy", f"refused after {r['wall_s']} s (after the work)"
            results.append(r)
            if args.v:
                print(f"{r['outcome']:9} {r.get('wall_s', 0):6.1f}s  {c.id}  "
                      f"{r.get('why', '')}  {r.get('stderr', '').strip().splitlines()[-1:] }",
                      flush=True)
        if not args.no_interrupts and args.k is None:
            for delay in (0.3, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0):
                r = run_interrupt(cli, env, delay, ["rollout", "--duration-s", "60", "--out", "o"])
                results.append(r)
                if args.v:
                    print(f"{r['outcome']:9} act {r.get('act_s', '-')}s  {r['id']}  "
                          f"left {r.get('left')}  {r.get('stderr', '').strip()[-120:]!r}", flush=True)
            for delay in (1.0, 3.0):
                for cmd in (["optimize", "--pop", "200", "--gen", "200"],
                            ["record", "--csv", "r.csv"]):
                    r = run_interrupt(cli, env, delay, cmd)
                    results.append(r)
                    if args.v:
                        print(f"{r['outcome']:9} act {r.get('act_s', '-')}s  {r['id']}  "
                              f"left {r.get('left')}", flush=True)
    finally:
        shutil.rmtree(fix, ignore_errors=True)
    by_id = {c.id: c for c in cases}
    counts = {k: sum(r["outcome"] == k for r in results)
              for k in ("clean", "traceback", "accepted", "hang", "noisy")}
    valid = sum(1 for r in results if r["outcome"] == "clean" and r["id"] in by_id
                and by_id[r["id"]].valid)
    left = [(r["id"], by_id[r["id"]].left) for r in results
            if r["id"] in by_id and by_id[r["id"]].left]
    counts["finished-first"] = sum(r["outcome"] == "finished-first" for r in results)
    print(f"attempts {len(results)} / clean refusals {counts['clean'] - valid} / by design "
          f"(valid inputs doing what they should) {valid} / left with reason {len(left)}"
          + "".join(f"\n  left: {i}: {why}" for i, why in left))
    print(f"tried {len(results)} / clean {counts['clean']} / tracebacks {counts['traceback']} / "
          f"accepted {counts['accepted']} / hangs {counts['hang']} / noisy {counts['noisy']}"
          + (f" / finished before the interrupt {counts['finished-first']}"
             if counts["finished-first"] else ""))
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
