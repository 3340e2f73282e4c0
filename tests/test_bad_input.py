"""Every bad input to the command line is one line on stderr and exit code 2.

One row per class of bad input and per subcommand, run in-process through
``main(argv)`` (fast); a few subprocess cases check interrupts. Each row is
``(argv, match)``: ``match`` is a regex the single stderr line must contain.
Placeholders in ``argv``: ``{rec}`` a valid 13-DOF record, ``{rec3}`` a 3-DOF one,
``{file}`` an existing regular file, ``{dir}`` an existing folder, ``{ro}`` a
folder nobody may write (on /proc, read-only even for root), ``{long}`` a name
longer than the file system allows, ``{link}`` a symbolic link, ``{fifo}`` a FIFO.
"""

from __future__ import annotations

import json
import re
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from skidder import analytic
from skidder import analytic as R
from skidder.bridge.cli import main

ROOT = Path(__file__).resolve().parent.parent
LONG = "x" * 300
RO = "/proc/skidder-no-write"        # /proc refuses new files, root included

BAD = [
    # ---- the parameter set: unreadable, binary, for the other vehicle, absurd values
    (["modes", "--params", "{bin}.toml"], r"bin\.toml: not a UTF-8 text file"),
    (["modes", "--params", "{dir}"], r"does not exist"),
    (["modes", "--model", "3dof", "--params", "table3"], r"'table3' describes the 13dof vehicle"),
    (["modes", "--params", "{kz1e300}"], r"kz = 1e\+300 N/m is outside the physical range"),
    (["response", "--params", "{mstiny}"], r"ms = 1e-300 kg is outside the physical range"),
    (["response", "--model", "13dof", "--params", "table3-unsuspended"],
     r"describes the 3dof vehicle; --model is 13dof"),
    (["reproduce", "--params", "table3-unsuspended"], r"reproduce .* needs a 13dof set"),
    (["identify", "{rec3}", "--params", "table3"], r"identify .* needs a 3dof set"),
    (["identify", "{rec3}", "--params", "{mine_unsusp}"], r"describes the 13dof vehicle"),
    (["mjcf", "{mine_unsusp}", "--model", "3dof"], r"unrecognized arguments: --model"),
    (["rollout", "--params", "{kz1e300}"], r"kz = 1e\+300"),
    # ---- seeds
    (["response", "--terrain-seed", "-1"], r"--terrain-seed: -1 must be an integer in 0 \.\. 2\^63-1"),
    (["response", "--seed", "-1"], r"--seed: -1 must be an integer in 0"),
    (["rollout", "--terrain-seed", "-1"], r"--terrain-seed: -1"),
    (["record", "--csv", "r.csv", "--terrain-seed", "-5"], r"--terrain-seed: -5"),
    (["optimize", "--sampler-seed", "-1"], r"--sampler-seed: -1"),
    (["sensitivity", "--global", "--sampler-seed", "-1"], r"--sampler-seed: -1"),
    (["response", "--terrain-seed", str(2**70)], r"must be an integer in 0 \.\. 2\^63-1"),
    # ---- numbers: non-finite, out of range, huge (allocations checked up front)
    (["response", "--speed-kmh", "1e300"], r"--speed-kmh: 1e300 must be in \(0, 200\] km/h"),
    (["response", "--speed-kmh", "0"], r"--speed-kmh: 0 must be in \(0, 200\]"),
    (["response", "--band-hz", "0.5", "1e12"], r"--band-hz: 1e12 must be in \[0\.01, 200\] Hz"),
    (["response", "--band-hz", "1e-300", "20"], r"--band-hz: 1e-300 must be in \[0\.01, 200\] Hz"),
    (["response", "--band-hz", "20", "1"], r"--band-hz: 20.0 1.0 must satisfy 0 < LO < HI"),
    (["response", "--alpha", "1e300", "--beta", "2"], r"--alpha: 1e300 must be in \(0, 1\]"),
    (["response", "--alpha", "1e-4", "--beta", "1e6"], r"--beta: 1e6 must be in \(0, 6\]"),
    (["response", "--alpha", "1e-4"], r"--beta: missing"),
    (["rollout", "--duration-s", "1e300"], r"--duration-s: 1e300 must be in \[16, 28800\] s"),
    (["rollout", "--duration-s", "1"], r"--duration-s: 1 must be in \[16, 28800\]"),
    (["rollout", "--record-s", "0"], r"--record-s: 0 must be in \[1, 28800\] s"),
    # a record longer than the run is refused, not cut to it (obstacle runs too)
    (["rollout", "--record-s", "100", "--duration-s", "20"],
     r"--record-s: 100 s is longer than the run; expected at most --duration-s \(20 s\)"),
    (["rollout", "--record-s", "100", "--duration-s", "20", "--obstacle", "log:x=10,d=0.1"],
     r"--record-s: 100 s is longer than the run"),
    (["rollout", "--dt-s", "1e-9"], r"--dt-s: 1e-9 must be in \[1e-05, 0\.005\] s"),
    (["rollout", "--speed-kmh", "1e6"], r"--speed-kmh: 1e6 must be in \(0, 200\]"),
    # (a terrain without obstacles holds one period of at most 600 s: never this large)
    (["rollout", "--speed-kmh", "200", "--duration-s", "3600", "--obstacle", "log:x=40,d=0.3"],
     r"heightfield would have .* cells .* held whole for the obstacles\); at most 5e\+07"),
    (["rollout", "--duration-s", "3600", "--dt-s", "1e-5"], r"recorded values .* GiB\); at most 5e\+08"),
    (["record", "--csv", "r.csv", "--duration-s", "1"], r"--duration-s: 1 must be in \[16, 3600\] s"),
    (["record", "--csv", "r.csv", "--speed-kmh", "1e6"], r"--speed-kmh: 1e6"),
    (["sensitivity", "--global", "--n", str(2**30)], r"--n: 1073741824 must be an integer in 4"),
    (["sensitivity", "--global", "--n", str(2**18)], r"262144 gives 1,572,864 designs .* at most 1,000,000"),
    (["sensitivity", "--global", "--n", "8", "--bootstrap", str(10**9)], r"--bootstrap: 1000000000"),
    (["sensitivity", "--step", "2"], r"--step: 2 must be in \(0, 0\.99\]"),
    (["sensitivity", "--n", "8"], r"--n: only used with --global"),
    (["optimize", "--pop", "100000000"], r"--pop: 100000000 must be an integer in 4 \.\. 20,000"),
    (["optimize", "--pop", "1000", "--gen", "10000"], r"10,000,000 evaluations; at most 2,000,000"),
    (["optimize", "--weights", "1", "1", "1"], r"--weights"),
    (["exposure", "{rec}", "--exposure-h", "1e300"], r"--exposure-h: 1e300 must be in \(0, 24\] h"),
    (["identify", "{rec3}", "--n-freq", str(10**9)], r"--n-freq: 1000000000 must be an integer"),
    (["view", "{dir}", "--exaggeration", "1e300"], r"--exaggeration: 1e300 must be in \(0, 1000\]"),
    (["view", "{dir}", "--port", "70000"], r"--port: 70000 must be an integer in 0 \.\. 65,535"),
    (["view", "{dir}"], r"holds no rollout scene"),
    # ---- output paths: kind, parent, permission, name length, special files
    (["modes", "--out", "{file}"], r"--out: '.*afile' is a file; expected a folder"),
    (["modes", "--out", "{ro}", "--plot"], r"--out: cannot write in '/proc'"),
    (["modes", "--plot"], r"--plot: needs --out DIR"),
    (["response", "--out", "{file}", "--plot"], r"is a file; expected a folder"),
    (["response", "--plot", "{file}"], r"--out: '.*afile' is a file"),
    (["response", "--out", "{long}"], r"--out: name 'x+'\.\.\. is 300 bytes; the file system allows"),
    (["reproduce", "--out", "{file}"], r"is a file; expected a folder"),
    (["reproduce", "--out", "{ro}"], r"cannot write in"),
    (["reproduce", "--out", "{link}.md"], r"is a symbolic link"),
    (["optimize", "--out", "{file}"], r"is a file; expected a folder"),
    (["optimize", "--out", "{ro}"], r"cannot write in"),
    (["optimize", "--checkpoint", "{dir}"], r"--checkpoint: .* is a folder; expected a file name"),
    (["exposure", "{rec}", "--out", "{file}"], r"is a file; expected a folder"),
    (["exposure", "{rec}", "--out", "{ro}"], r"cannot write in"),
    (["exposure", "{rec}", "--out", "{long}"], r"300 bytes"),
    (["exposure", "{rec}", "--out", "{link}.json"], r"is a symbolic link .* give the target's path"),
    (["exposure", "{rec}", "--out", "{fifo}.json"], r"is a FIFO; expected a regular file"),
    (["exposure", "{rec}", "--out", "{dir}.json"], r"is a folder; expected a file name"),
    (["exposure", "{rec}", "--plot"], r"--plot: needs --out DIR"),
    (["identify", "{rec3}", "--out", "{file}"], r"is a file; expected a folder"),
    (["identify", "{rec3}", "--plot", "{dir}"], r"--plot: .* has suffix '\(none\)'; expected \.png or \.svg"),
    (["record", "--csv", ""], r"--csv: empty; expected a file name"),
    (["record", "--csv", "r.npz"], r"--csv: 'r\.npz' has suffix '\.npz'; expected \.csv"),
    (["record", "--npz", "{dir}/x.csv"], r"expected \.npz"),
    (["record", "--csv", "{dir}"], r"suffix"),
    (["record", "--csv", "/proc/r.csv"], r"cannot write in '/proc'"),
    (["record", "--csv", "no/such/r.csv"], r"folder 'no/such' does not exist"),
    (["mjcf", "--out", "{file}"], r"is a file; expected a folder"),
    (["mjcf", "--out", "{ro}"], r"cannot write in"),
    (["mjcf", "nope", "--out", "{dir}"], r"'nope' is neither a file nor a shipped set"),
    (["rollout", "--out", "{file}"], r"is a file; expected a folder"),
    (["rollout", "--out", "{ro}/o"], r"cannot write in"),
    (["rollout", "--out", "{long}"], r"300 bytes"),
    # ---- records: binary, complex, object, mistyped meta, wrong type of file
    (["exposure", "{bin}.csv"], r"not a UTF-8 text file"),
    (["exposure", "{complex}"], r"array 'acc3_z' is complex \(complex128\); expected real samples"),
    (["exposure", "{object}"], r"holds object arrays \(pickled\)"),
    (["exposure", "{badmeta}"], r'meta speed_mps = "fast"; expected a finite number > 0'),
    (["identify", "{badmeta}"], r"meta speed_mps"),
    (["exposure", "{dir}"], r"unknown record format|is a directory"),
    (["exposure", "{rec}", "{rec}", "{rec}"], r"3 files given; expected one or two"),
    # ---- unknown options name the subcommand
    (["modes", "--bogus"], r"^skidder modes: error: unrecognized arguments: --bogus"),
    (["rollout", "--sped-kmh", "5"], r"^skidder rollout: error: unrecognized arguments"),
    (["view"], r"^skidder view: error: the following arguments are required: DIR"),
]


def _ids(rows):
    return [" ".join(a)[:60].replace("{", "").replace("}", "") or "(none)" for a, _ in rows]


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    d = tmp_path_factory.mktemp("records")
    psd = analytic.terrain("forestry")
    for name, m in (("rec13", analytic.model13(analytic.load_params("table3"))),
                    ("rec3", analytic.model3(analytic.load_params("table3-unsuspended")))):
        r = analytic.synthesize_record(m, psd, 5 / 3.6, duration_s=32.0, fs_hz=100.0, seed=1)
        (d / f"{name}.csv").write_text(R.record_to_csv(r))
        (d / f"{name}.npz").write_bytes(R.record_to_npz(r))
    return d


@pytest.fixture
def place(tmp_path, records, monkeypatch):
    """Fill the placeholders of a row in a fresh folder (the current one)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x\n")
    (tmp_path / "adir").mkdir()
    (tmp_path / "adir.json").mkdir()
    (tmp_path / "bin.toml").write_bytes(bytes(range(256)) * 4)
    (tmp_path / "bin.csv").write_bytes(bytes(range(256)) * 4)
    (tmp_path / "kz1e300.toml").write_text('base = "table3"\n[values]\nkz = 1e300\n')
    (tmp_path / "mstiny.toml").write_text('base = "table3"\n[values]\nms = 1e-300\n')
    (tmp_path / "my-unsuspended.toml").write_text('base = "table3"\n')
    (tmp_path / "target").write_text("keep me\n")
    for suffix in (".json", ".md"):
        (tmp_path / f"link{suffix}").symlink_to("target")
    os.mkfifo(tmp_path / "fifo.json")
    with np.load(records / "rec13.npz") as z:
        arrays = {k: z[k] for k in z.files}
    np.savez(tmp_path / "complex.npz", **{**arrays, "acc3_z": arrays["acc3_z"] * (1 + 1j)})
    np.savez(tmp_path / "object.npz", **{**arrays, "acc3_z": arrays["acc3_z"].astype(object)})
    lines = (records / "rec13.csv").read_text().splitlines()
    for k, x in enumerate(lines):
        if x.startswith("# meta:"):
            lines[k] = "# meta: " + json.dumps({**json.loads(x[7:]), "speed_mps": "fast"})
    (tmp_path / "badmeta.csv").write_text("\n".join(lines) + "\n")
    subs = {"{rec}": str(records / "rec13.csv"), "{rec3}": str(records / "rec3.csv"),
            "{file}": str(tmp_path / "afile"), "{dir}": "adir", "{ro}": RO, "{long}": LONG,
            "{link}": "link", "{fifo}": "fifo", "{bin}": "bin",
            "{kz1e300}": "kz1e300.toml", "{mstiny}": "mstiny.toml",
            "{mine_unsusp}": "my-unsuspended.toml", "{complex}": "complex.npz",
            "{object}": "object.npz", "{badmeta}": "badmeta.csv"}

    def fill(argv):
        out = []
        for a in argv:
            for k, v in subs.items():
                a = a.replace(k, v)
            out.append(a)
        return out
    return fill


def _snapshot(d: Path) -> set[str]:
    return {str(p.relative_to(d)) for p in d.rglob("*")}


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc for a read-only folder")
@pytest.mark.parametrize("argv, match", BAD, ids=_ids(BAD))
def test_bad_input_is_one_clean_line(argv, match, place, tmp_path, capsys, recwarn):
    args = place(argv)
    before = _snapshot(tmp_path)
    t0 = time.monotonic()
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(args))
    elapsed = time.monotonic() - t0
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert exc.value.code == 2, err
    assert len(lines) == 1, err
    sub = argv[0]
    assert lines[0].startswith(f"skidder {sub}: error: "), lines[0]
    assert re.search(match, lines[0]), lines[0]
    assert "Traceback" not in err and not out
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]
    assert _snapshot(tmp_path) == before, "partial output"
    # refused before the work: the slowest valid check (a parameter set, a record)
    # takes well under a second here
    assert elapsed < 5.0


GOOD = [
    (["exposure", "{bom}"], "records"),
    (["exposure", "{crlf}"], "records"),
]


@pytest.mark.parametrize("kind", ["bom", "crlf"])
def test_spreadsheet_csv_reads(kind, records, tmp_path, capsys):
    text = (records / "rec13.csv").read_text()
    if kind == "bom":
        data = b"\xef\xbb\xbf" + "\n".join(
            x for x in text.splitlines() if not x.startswith("#")).encode() + b"\n"
    else:
        data = text.replace("\n", "\r\n").encode()
    f = tmp_path / f"{kind}.csv"
    f.write_bytes(data)
    assert main(["exposure", str(f), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["records"]) == 1 and doc["change_percent"] is None


def test_exposure_json_has_one_shape(records, capsys):
    a = str(records / "rec13.csv")
    assert main(["exposure", a, "--json"]) == 0
    one = json.loads(capsys.readouterr().out)
    assert main(["exposure", a, a, "--json"]) == 0
    two = json.loads(capsys.readouterr().out)
    assert set(one) == set(two) and len(two["records"]) == 2


def test_old_spellings_work_with_a_warning(tmp_path, capsys):
    assert main(["response", "--seed", "3", "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["terrain_seed"] == 3
    assert "warning: --seed is deprecated; use --terrain-seed" in err
    assert main(["modes", "--plot", str(tmp_path / "m.png")]) == 0
    assert (tmp_path / "m.png").stat().st_size > 1000
    assert "--plot FILE is deprecated" in capsys.readouterr().err


def test_model_follows_the_set(capsys):
    assert main(["modes", "--params", "table3-unsuspended", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["model"] == "3dof"


def test_mjcf_writes_to_the_current_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    shipped = {p: p.stat().st_mtime_ns for p in (ROOT / "mjcf").glob("*.xml")}
    assert main(["mjcf", "table3-unsuspended"]) == 0
    assert (tmp_path / "table3-unsuspended.xml").is_file()
    assert {p: p.stat().st_mtime_ns for p in (ROOT / "mjcf").glob("*.xml")} == shipped


def _cli():
    return [sys.executable, "-m", "skidder.bridge.cli"]


@pytest.mark.slow
@pytest.mark.engine
@pytest.mark.parametrize("delay_s", [1.0, 1.8, 2.5, 3.5, 6.0])   # import, build, rollout
def test_interrupt_acts_within_a_second_and_leaves_no_folder(delay_s, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    # 240 s analysed: 14 s in all here, so that the last delay is well inside the run (a
    # 60 s one ended in 7.3 s, too near 6 s for a quicker machine)
    proc = subprocess.Popen(_cli() + ["rollout", "--duration-s", "240", "--out", "o"],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    time.sleep(delay_s)
    assert proc.poll() is None, "finished before the interrupt"
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    acted = time.monotonic() - t0
    # 130 from main(); -SIGINT when the interrupt lands in the interpreter's own
    # start-up imports (CPython then ends by re-raising the signal): both are the
    # shell's "interrupted" status 130, and both print the one line below
    assert proc.returncode in (130, -signal.SIGINT), err
    # the progress bar (tqdm, carriage returns) may precede the one line
    assert err.strip().splitlines()[-1].split("\r")[-1].strip() == "skidder rollout: interrupted", err
    assert "Traceback" not in err
    assert acted < 1.0, f"took {acted:.2f} s"
    assert not (tmp_path / "o").exists()



@pytest.mark.engine
def test_interrupt_line_stands_alone_after_the_bar(tmp_path, monkeypatch, capsys):
    """Ctrl-C just after the bar is drawn, while threadpoolctl scans the loaded
    libraries (the window where, in CI 1.8 s after start, the bar had no owner yet and
    the line came out glued to it, with the bar's clean-up after it)."""
    from skidder.bridge.engine import _rollout

    def interrupt(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr(_rollout, "_blas", interrupt)
    monkeypatch.chdir(tmp_path)
    import sys
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)   # the bar is drawn on a terminal only
    assert main(["rollout", "--duration-s", "60", "--out", "o"]) == 130
    err = capsys.readouterr().err
    assert "rollout x" in err, "no bar was drawn: the test does not test the case"
    # the bar's last write ends in \r (leave=False clears its line); the message follows
    # it and nothing follows the message
    assert err.endswith("\rskidder rollout: interrupted\n"), repr(err[-200:])
    assert not (tmp_path / "o").exists()


@pytest.mark.engine
def test_no_bar_into_a_pipe(tmp_path, monkeypatch, capsys):
    """Not on a terminal (a log, a pipe, the trial) the bar is not drawn: every redraw
    would be a line of its own above the one 'interrupted' line."""
    from skidder.bridge.engine import _rollout

    def interrupt(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr(_rollout, "_blas", interrupt)
    monkeypatch.chdir(tmp_path)
    assert main(["rollout", "--duration-s", "60", "--out", "o"]) == 130
    assert capsys.readouterr().err == "skidder rollout: interrupted\n"


def test_an_8_hour_shift_is_not_refused_for_a_grid_it_does_not_hold():
    """Without obstacles the terrain holds one period of at most 600 s: an 8 h shift at
    20 km/h allocates ~1.4e6 cells, not the 6.4e7 of the whole run (which the obstacles'
    whole grid would be, and is refused)."""
    from skidder.analytic import load_params
    from skidder.bridge.cli._common import CLIError
    from skidder.bridge.cli._rollout import check_engine_run
    p = load_params("table3")
    check_engine_run(p, "13dof", 20 / 3.6, 28800.0, 1e-3, 2, 30.0)
    with pytest.raises(CLIError, match=r"6\.4\de\+07 cells .* held whole for the obstacles"):
        check_engine_run(p, "13dof", 20 / 3.6, 28800.0, 1e-3, 2, None, whole_grid=True)
