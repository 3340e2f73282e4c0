"""Hostile use of the served pages, the outputs and the obstacle language.

Each case here failed on the code before it: an explorer answering any Host header,
a websocket flood logged as tracebacks, a user's file in an --out folder replaced
without a word, ``log:x=1_0`` read as 10 m, three hundred overlapping logs, a known
diverging combination run to the end, explorer options beyond the rollout's limits,
non-strict JSON, and 50 MB values echoed whole in messages.
"""

from __future__ import annotations

import base64
import http.client
import json
import math
import os
import re
import select
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from skidder.analytic import quoted
from skidder.bridge.cli import main
from skidder.bridge.scenario import (MAX_OBSTACLES, ObstacleError, Scenario, ScenarioError,
                                     parse_obstacle)


def _rc(argv) -> int:
    try:
        return main(argv)
    except SystemExit as exc:          # argparse's refusals
        return exc.code


def _one_line(capsys, argv, match):
    """Run the command line in-process: exit 2, one stderr line that matches."""
    rc = _rc(argv)
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert rc == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert match in lines[0], lines[0]
    return lines[0]


# ------------------------------------------------------------------ messages cut what they quote
def test_quoted_cuts_a_long_value_and_states_its_length():
    s = quoted("x" * 50_000_000)
    assert len(s) < 100 and "50,000,000 characters" in s
    assert quoted(0.3) == "0.3" and quoted("abc") == "'abc'"


def test_a_50_mb_value_is_not_echoed(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    huge = "9" * 5_000_000 + "x"
    for argv in (["rollout", "--obstacle", f"log:x={huge},d=0.3"], ["modes", "--params", huge],
                 ["response", "--speed-kmh", huge]):
        assert _rc(argv) == 2
        _, err = capsys.readouterr()
        assert len(err) < 2000 and len(err.splitlines()) == 1, err[:300]


# ------------------------------------------------------------------ obstacles
OBSTACLE_BAD = [
    ("log:x=1_0,d=0.3", ObstacleError, "log.x: '1_0'; expected a number (m) in plain decimal"),
    ("log:x=10,d=0_3", ObstacleError, "log.d: '0_3'"),
    ("log:x=10,d=0x1", ObstacleError, "log.d: '0x1'"),
]


@pytest.mark.parametrize("spec, exc, match", OBSTACLE_BAD, ids=["underscore-x", "underscore-d", "hex"])
def test_obstacle_numbers_are_plain_decimals(spec, exc, match):
    with pytest.raises(exc) as e:
        parse_obstacle(spec)
    assert match in str(e.value)


SCENARIO_BAD = [
    ([f"log:x={10 + 20 * i},d=0.3" for i in range(MAX_OBSTACLES + 1)], ScenarioError,
     f"expected at most {MAX_OBSTACLES}"),
    (["log:x=10,d=0.3", "log:x=10.1,d=0.3"], ObstacleError,
     "obstacles[1]: log:x=10.1,d=0.3,angle=0.0 overlaps obstacles[0]"),
    (["stump:x=10,h=0.2,l=0.4,side=left", "ditch:x=10.3,depth=0.1,w=0.6,tracks=left"], ObstacleError,
     "on the left track"),
]


@pytest.mark.parametrize("obstacles, exc, match", SCENARIO_BAD, ids=["count", "overlap", "overlap-one-track"])
def test_scenario_caps_count_and_overlap(obstacles, exc, match):
    with pytest.raises(exc) as e:
        Scenario.create(terrain="flat", obstacles=obstacles, duration_s=600, tire_shape="disc")
    assert match in str(e.value)


def test_obstacles_on_different_tracks_or_apart_are_kept():
    s = Scenario.create(terrain="flat", duration_s=90, tire_shape="disc",
                        obstacles=["stump:x=10,h=0.2,l=0.4,side=left",
                                   "rock:x=10,h=0.1,l=0.5,side=right", "log:x=10.4,d=0.3"])
    assert len(s.obstacles) == 3


ROLLOUT_BAD = [
    (["--obstacle", "log:x=1_0,d=0.3"], "argument --obstacle: log.x: '1_0'"),
    ([a for i in range(300) for a in ("--obstacle", f"log:x={i},d=0.3")],
     f"more than {MAX_OBSTACLES} obstacles"),
    (["--obstacle", "log:x=10,d=0.3", "--obstacle", "log:x=10.2,d=0.3", "--tire-shape", "disc"],
     "overlaps obstacles[0]"),
    (["--obstacle", "log:x=10,d=0.3"], "point tires with linear elements over log:x=10.0,d=0.3"),
    (["--obstacle", "log:x=10,d=0.1", "--elements", "geometric"],
     "point tires with geometric elements over log:x=10.0,d=0.1"),
]


@pytest.mark.parametrize("extra, match", ROLLOUT_BAD,
                         ids=["underscore", "300-logs", "overlap", "point-linear-0.3", "point-geometric-0.1"])
def test_rollout_refuses_obstacles_before_the_run(extra, match, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _one_line(capsys, ["rollout", "--terrain", "flat", "--duration-s", "60", *extra], match)
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------ explorer options
EXPLORE_BAD = [
    (["--engine-duration-s", "1e9"], "must be in [16, 28800] s"),
    (["--engine-duration-s", "20000"], "beyond the rollout's limits"),
    (["--port", "1_0"], "'1_0' is not an integer"),
    (["--speed-kmh", "1e6"], "must be in (0, 200] km/h"),
    (["--pareto", "{nan}"], "NaN is not a number of strict JSON"),
    (["--pareto", "{inf}"], "front[0].design.kz = inf; expected a finite number"),
    (["--params", "{note}"], "kz.note: 5 (int); expected text"),
]


def _front_doc(design_kz="160000.0"):
    o = '{"z": 1.0, "theta": 0.5, "phi": 0.5}'
    return ('{"objective": "weighted", "front": [{"design": {"kz": %s}, "objectives": %s}], '
            '"nominal": {"objectives": %s}, "optimum": {"objectives": %s}, '
            '"terrain": {"alpha": 1e-4, "beta": 1.75, "name": "forestry"}, "speed_kmh": 5, '
            '"track_model": "paper-mean", "band_hz": [0.5, 20]}' % (design_kz, o, o, o))


@pytest.mark.parametrize("extra, match", EXPLORE_BAD, ids=["duration-1e9", "duration-memory", "port-underscore",
                                                           "speed", "pareto-nan", "pareto-inf", "note-not-text"])
def test_explore_options_share_the_rollout_limits(extra, match, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "nan.json").write_text(_front_doc("NaN"))
    (tmp_path / "inf.json").write_text(_front_doc("1e999"))
    (tmp_path / "note.toml").write_text('base = "table3"\n[values]\nkz = { value = 160000.0, note = 5 }\n')
    extra = [a.replace("{nan}", "nan.json").replace("{inf}", "inf.json").replace("{note}", "note.toml")
             for a in extra]
    _one_line(capsys, ["explore", *extra], match)


def test_a_clean_front_still_loads(tmp_path):
    from skidder.bridge.explorer import load_pareto
    (tmp_path / "f.json").write_text(_front_doc())
    assert load_pareto(tmp_path / "f.json").names == ("kz",)


# ------------------------------------------------------------------ a small rollout's folder
@pytest.fixture(scope="module")
def rollout_dir(tmp_path_factory):
    """One small rollout, as a user runs it (16 s, bonded tires): ~6 s here."""
    d = tmp_path_factory.mktemp("rollout") / "out"
    r = subprocess.run([sys.executable, "-m", "skidder.bridge.cli", "rollout", "--duration-s", "16",
                        "--tires", "bonded", "--out", str(d)], capture_output=True, text=True,
                       timeout=300, env=dict(os.environ, MPLBACKEND="Agg"))
    assert r.returncode == 0, r.stderr
    return d


def _scene_variant(src: Path, dst: Path, kind: str) -> Path:
    dst.mkdir()
    data = (src / "scene.npz").read_bytes()
    if kind == "truncated":
        (dst / "scene.npz").write_bytes(data[: len(data) // 2])
    elif kind == "not-a-zip":
        (dst / "scene.npz").write_bytes(b"hello, not a scene\n" * 50)
    elif kind == "empty":
        (dst / "scene.npz").write_bytes(b"")
    elif kind == "bad-crc":
        (dst / "scene.npz").write_bytes(data[:1000] + bytes(1000) + data[2000:])
    else:
        with np.load(src / "scene.npz") as f:
            a = {k: f[k] for k in f.files}
        if kind == "missing-array":
            del a["body_pos"]
        elif kind == "wrong-shape":
            a["body_pos"] = a["body_pos"][:, :2]
        elif kind == "zero-quaternion":
            a["body_quat"] = np.zeros_like(a["body_quat"])
        elif kind == "text-times":
            a["times_s"] = np.array(["t"] * a["times_s"].size)
        elif kind == "bad-meta":
            a["meta"] = np.array("{not json")
        elif kind == "unknown-part":
            a["part_kind"] = np.array(["blob"] * a["part_kind"].size)
        np.savez(dst / "scene.npz", **a)
    return dst


SCENE_BAD = ["truncated", "not-a-zip", "empty", "bad-crc", "missing-array", "wrong-shape",
             "zero-quaternion", "text-times", "bad-meta", "unknown-part"]


@pytest.mark.engine
@pytest.mark.parametrize("kind", SCENE_BAD)
def test_view_refuses_a_corrupt_scene_in_one_line(kind, rollout_dir, tmp_path, capsys):
    d = _scene_variant(rollout_dir, tmp_path / kind, kind)
    line = _one_line(capsys, ["view", str(d), "--port", "0"], "scene.npz: not a")
    assert "rollout scene" in line


# ------------------------------------------------------------------ the served pages
def _serve(argv, log_path: Path):
    """Start a server as a user does; (process, port, log file)."""
    err = open(log_path, "w+")
    proc = subprocess.Popen([sys.executable, "-m", "skidder.bridge.cli", *argv, "--port", "0"],
                            stdout=subprocess.PIPE, stderr=err, text=True,
                            env=dict(os.environ, MPLBACKEND="Agg"))
    ready, _, _ = select.select([proc.stdout], [], [], 60)
    line = proc.stdout.readline() if ready else ""
    if "http://127.0.0.1:" not in line:
        proc.kill()
        err.seek(0)
        pytest.fail(f"server did not start: {line!r} {err.read()[-2000:]}")
    return proc, int(line.split()[2].rsplit(":", 1)[1].strip("/")), err


def _stop(proc):
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _get(port, host, path="/"):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        c.putrequest("GET", path, skip_host=True)
        c.putheader("Host", host)
        c.endheaders()
        r = c.getresponse()
        return r.status, r.read()
    finally:
        c.close()


def _ws(port, host, origin, *, protocol=None):
    """A raw websocket handshake; (socket, status line)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    key = base64.b64encode(os.urandom(16)).decode()
    head = (f"GET /ws HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\nOrigin: {origin}\r\n")
    if protocol:
        head += f"Sec-WebSocket-Protocol: {protocol}\r\n"
    s.sendall((head + "\r\n").encode())
    resp = b""
    while b"\r\n\r\n" not in resp:
        chunk = s.recv(65536)
        if not chunk:
            break
        resp += chunk
    return s, resp.split(b"\r\n", 1)[0].decode()


def _frame(payload: bytes, opcode: int = 1) -> bytes:
    mask = os.urandom(4)
    return (bytes([0x80 | opcode, 0x80 | len(payload)]) + mask
            + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))


def _flood(s, n: int, time_s: float = 10.0) -> int:
    """Send up to n one-byte text frames within time_s; how many went."""
    t_end = time.monotonic() + time_s
    sent = 0
    try:
        for _ in range(n):
            if time.monotonic() > t_end:
                break
            s.sendall(_frame(b"x"))
            sent += 1
    except OSError:               # the server closed the session: that is the point
        pass
    return sent


def _token(page: bytes) -> str:
    m = re.search(rb'"token":\s*"([^"]+)"', page)
    assert m, "no session token in the page"
    return m.group(1).decode()


FOREIGN_HOSTS = ["evil.example:{port}", "evil.example", "127.0.0.1", "localhost:1", "127.0.0.1.evil:{port}"]


def _check_hosts_and_flood(proc, port, err, paths, ws_protocol):
    own = [f"127.0.0.1:{port}", f"localhost:{port}"]
    for path in paths:
        for host in FOREIGN_HOSTS:
            status, _ = _get(port, host.format(port=port), path)
            assert status in (400, 403), (path, host, status)
    for host in own:
        assert _get(port, host, "/")[0] == 200
    # websocket: a foreign Origin or Host is refused in the handshake
    for host, origin in ((own[0], "http://evil.example"), (f"evil.example:{port}", f"http://evil.example:{port}")):
        s, status = _ws(port, host, origin)
        s.close()
        assert " 403 " in status, (host, origin, status)
    # a flood of malformed frames: one session closed, a bounded log, the others served
    size0 = os.path.getsize(err.name)
    s, status = _ws(port, own[0], f"http://{own[0]}", protocol=ws_protocol(port))
    assert " 101 " in status, status
    _flood(s, 2000)
    s.close()
    for _ in range(200):                         # bounded: 200 more refused requests
        _get(port, "evil.example", "/")
    time.sleep(0.5)
    growth = os.path.getsize(err.name) - size0
    log = Path(err.name).read_text()
    assert "Traceback" not in log, log[-3000:]
    # per kind of line (refused, session, each library logger) 20 a minute of ~200 characters
    assert growth < 20_000, (growth, log[-2000:])
    assert proc.poll() is None
    s2, status = _ws(port, own[1], f"http://{own[1]}", protocol=ws_protocol(port))
    s2.close()
    assert " 101 " in status
    assert _get(port, own[0], "/")[0] == 200


@pytest.mark.engine
def test_explorer_answers_only_its_own_host_and_survives_a_flood(tmp_path):
    proc, port, err = _serve(["explore"], tmp_path / "explore.log")
    try:
        def protocol(port):
            return "bokeh, " + _token(_get(port, f"127.0.0.1:{port}", "/")[1])
        _check_hosts_and_flood(proc, port, err, ["/", "/autoload.js", "/ws", "/static/js/bokeh.min.js",
                                                 "/engine/00/playback.html", "/nope"], protocol)
        # a handshake without Bokeh's subprotocol: one line, no traceback
        s, status = _ws(port, f"127.0.0.1:{port}", f"http://127.0.0.1:{port}")
        s.close()
    finally:
        _stop(proc)
    log = Path(err.name).read_text()
    assert "Traceback" not in log and "websocket session closed" in log, log[-2000:]


@pytest.mark.engine
def test_viewer_answers_only_its_own_host_and_survives_a_flood(rollout_dir, tmp_path):
    proc, port, err = _serve(["view", str(rollout_dir)], tmp_path / "view.log")
    try:
        _check_hosts_and_flood(proc, port, err, ["/", "/main.min.js", "/ws", "/favicon.ico", "/nope"],
                               lambda port: None)
    finally:
        _stop(proc)
    assert "websocket closed: unexpected" in Path(err.name).read_text()


# ------------------------------------------------------------------ --out replaces only skidder's files
def test_out_replaces_only_what_skidder_wrote(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    d = tmp_path / "d"
    d.mkdir()
    (d / "modes.json").write_text('{"mine": true}\n')
    _one_line(capsys, ["modes", "--out", "d"], "'d/modes.json' exists and was not written by skidder")
    assert (d / "modes.json").read_text() == '{"mine": true}\n'          # kept
    assert _rc(["modes", "--out", "d", "--force"]) == 0
    capsys.readouterr()
    assert "mine" not in (d / "modes.json").read_text()
    manifest = json.loads((d / ".skidder-manifest.json").read_text())
    assert set(manifest["files"]) == {"modes.json"}
    assert _rc(["modes", "--out", "d"]) == 0                            # its own: replaced
    capsys.readouterr()
    with open(d / "modes.json", "a") as f:
        f.write(" ")
    _one_line(capsys, ["modes", "--out", "d"], "was changed since skidder wrote it")
    # a single-file output: the folder's manifest decides too
    (tmp_path / "r.md").write_text("my notes\n")
    _one_line(capsys, ["reproduce", "--out", "r.md"], "'r.md' exists and was not written by skidder")
    assert (tmp_path / "r.md").read_text() == "my notes\n"


def test_rollout_refuses_a_users_summary_before_the_work(tmp_path, capsys):
    (tmp_path / "summary.json").write_text('{"my": "results"}\n')
    _one_line(capsys, ["rollout", "--duration-s", "16", "--out", str(tmp_path)],
              "summary.json' exists and was not written by skidder")
    assert json.loads((tmp_path / "summary.json").read_text()) == {"my": "results"}


def _strict(text):
    def refuse(c):
        raise ValueError(f"{c} is not strict JSON")
    return json.loads(text, parse_constant=refuse)


@pytest.mark.engine
def test_every_json_file_a_rollout_writes_is_strict(rollout_dir):
    files = [p for p in rollout_dir.iterdir() if p.suffix == ".json"]
    assert {"summary.json", ".skidder-manifest.json"} <= {p.name for p in files}
    for p in files:
        _strict(p.read_text())
    with np.load(rollout_dir / "scene.npz") as f:
        _strict(str(f["meta"]))


def test_json_writers_turn_missing_values_into_null(tmp_path):
    """Non-finite floats anywhere (nested, numpy, inside an object written through its
    as_dict) come out as null; a writer that passed NaN through would fail the strict parse.
    The record formats' meta too: a CSV record's '# meta:' line and an npz record's
    meta_json."""
    from dataclasses import dataclass

    from skidder.analytic import ACC_CHANNELS, Record, record_to_csv, record_to_npz
    from skidder.bridge.io import load_npz, save_npz, to_json

    @dataclass
    class Holder:
        x: float

        def as_dict(self):
            return {"x": self.x}

    doc = {"a": float("nan"), "b": [1.0, np.inf], "c": np.array([2.0, -np.inf]),
           "d": np.float64("nan"), "e": Holder(float("nan")), "f": "text"}
    parsed = _strict(to_json(doc))
    assert parsed == {"a": None, "b": [1.0, None], "c": [2.0, None], "d": None,
                      "e": {"x": None}, "f": "text"}
    save_npz(tmp_path / "s.npz", {"z": np.zeros(2)}, {"ratio": float("nan"), "n": 3})
    _, meta = load_npz(tmp_path / "s.npz")
    assert meta == {"ratio": None, "n": 3}
    rec = Record(acc=np.zeros((8, len(ACC_CHANNELS))), fs_hz=100.0, meta={"speed_kmh": float("nan"), "seed": 1})
    line = record_to_csv(rec).splitlines()[0]
    assert _strict(line.removeprefix("# meta: ")) == {"seed": 1, "speed_kmh": None}
    (tmp_path / "r.npz").write_bytes(record_to_npz(rec))
    with np.load(tmp_path / "r.npz") as f:
        assert _strict(str(f["meta_json"])) == {"seed": 1, "speed_kmh": None}


def test_a_failed_command_claims_nothing(tmp_path, capsys, monkeypatch):
    """A refused --resume of a user's fresh file: no manifest is written, so the file does
    not become skidder's (it was written within the manifest's clock slack, and a later run
    could then replace it without --force)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("not a checkpoint\n")
    _one_line(capsys, ["optimize", "--checkpoint", "afile", "--resume", "--pop", "8", "--gen", "1"],
              "is not a readable checkpoint")
    assert not (tmp_path / ".skidder-manifest.json").exists()
    assert (tmp_path / "afile").read_text() == "not a checkpoint\n"
