"""viz: data types, pose resampling and exaggeration, terrain mesh, the offline
HTML playback, the live viewer (loopback only, clean shutdown) and figures."""

from __future__ import annotations

import base64
import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from skidder import viz
from skidder.viz import BodyShape, Playback, ViewerError, VizError
from _proc import children, served_address

REPO = Path(__file__).resolve().parents[1]


# --- helpers --------------------------------------------------------------------

def _box_playback(n=201, duration_s=4.0, k=1.0, **kw):
    """One box driving along x at 1 m/s over a tilted plane, bouncing 1 cm at 1 Hz."""
    t = np.linspace(0.0, duration_s, n)
    pose = np.zeros((n, 7))
    pose[:, 0] = t
    pose[:, 2] = 0.5 + 0.01 * np.sin(2 * np.pi * t)
    pose[:, 3] = 1.0
    x = np.linspace(-5, 10, 151)
    y = np.linspace(-3, 3, 61)
    z = 0.02 * x[None, :] + 0.0 * y[:, None]
    return Playback(times_s=t, poses={"box": pose}, shapes=[BodyShape("box", "box", (2.0, 1.0, 0.5), 0xFF8800)],
                    terrain=(x, y, z), vertical_exaggeration=k, **kw)


def _html_commands(html_text):
    """The packed meshcat commands inlined in an exported page, decoded."""
    import umsgpack

    m = re.search(r"var skidderCommands = (\[.*?\]);", html_text, re.S)
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(m.group(1))]


def _animation(cmds):
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    return anim


def _quat_angle(a, b):
    """Angle between unit quaternions (..., 4), rad."""
    return 2 * np.arccos(np.clip(np.abs(np.sum(a * b, axis=-1)), 0, 1))


def _rot_y(theta):
    return np.column_stack([np.cos(theta / 2), 0 * theta, np.sin(theta / 2), 0 * theta])


# --- data types -----------------------------------------------------------------

@pytest.mark.parametrize("kwargs, match", [
    (dict(name="", kind="box", size=(1, 1, 1), color=0), "BodyShape.name"),
    (dict(name="a/b", kind="box", size=(1, 1, 1), color=0), "BodyShape.name"),
    (dict(name="a", kind="cone", size=(1, 1), color=0), "BodyShape.kind.*cone"),
    (dict(name="a", kind="box", size=(1, 1), color=0), "box needs 3"),
    (dict(name="a", kind="cylinder", size=(1, -1), color=0), "cylinder needs 2 positive"),
    (dict(name="a", kind="sphere", size=(0,), color=0), "sphere needs 1"),
    (dict(name="a", kind="box", size=(1, 1, 1), color=0x1000000), "BodyShape.color"),
    (dict(name="a", kind="box", size=(1, 1, 1), color=0, opacity=0), "BodyShape.opacity"),
], ids=["empty-name", "slash-name", "kind", "box-size", "cyl-size", "sphere-size", "color", "opacity"])
def test_body_shape_rejects(kwargs, match):
    with pytest.raises(VizError, match=match):
        BodyShape(**kwargs)


def test_body_shape_normalises_size():
    assert BodyShape("w", "sphere", 0.5, 0x000000).size == (0.5,)
    assert BodyShape("w", "cylinder", [0.7, 0.6], 0x000000).size == (0.7, 0.6)


def _pb_args(**over):
    t = np.linspace(0, 1, 11)
    pose = np.tile([0, 0, 1, 1, 0, 0, 0], (11, 1)).astype(float)
    args = dict(times_s=t, poses={"a": pose}, shapes=[BodyShape("a", "sphere", (0.5,), 0xFF0000)],
                terrain=(np.arange(3.0), np.arange(2.0), np.zeros((2, 3))))
    args.update(over)
    return args


@pytest.mark.parametrize("over, match", [
    (dict(times_s=np.r_[0, 0, np.linspace(0.1, 1, 9)]), "times_s: expected at least 2 strictly increasing"),
    (dict(times_s=[0.0]), "times_s"),
    (dict(poses={"a": np.zeros((11, 6))}), r"poses\['a'\]: expected shape \(11, 7\)"),
    (dict(poses={"a": np.zeros((11, 7))}), "zero norm"),
    (dict(poses={"a": np.full((11, 7), np.nan)}), "finite"),
    (dict(poses={}), "poses: expected a non-empty dict"),
    (dict(shapes=[]), r"without a shape: \['a'\]"),
    (dict(shapes=[BodyShape("a", "sphere", (1,), 0), BodyShape("b", "sphere", (1,), 0)]),
     r"without poses: \['b'\]"),
    (dict(terrain=(np.arange(3.0), np.arange(2.0), np.zeros((3, 2)))), r"terrain z_m: expected shape \(2, 3\)"),
    (dict(terrain=(np.array([0.0, 2, 1]), np.arange(2.0), np.zeros((2, 3)))), "terrain x_m"),
    (dict(vertical_exaggeration=0.0), "vertical_exaggeration"),
    (dict(vertical_exaggeration=math.inf), "vertical_exaggeration"),
], ids=["times-repeat", "times-short", "pose-shape", "quat-zero", "pose-nan", "poses-empty", "shape-missing",
        "pose-missing", "terrain-shape", "terrain-order", "exag-zero", "exag-inf"])
def test_playback_rejects(over, match):
    with pytest.raises(VizError, match=match):
        Playback(**_pb_args(**over))


def test_playback_normalises_and_freezes():
    pose = np.tile([0, 0, 1, 2, 0, 0, 0], (11, 1)).astype(float)
    pb = Playback(**_pb_args(poses={"a": pose}))
    np.testing.assert_array_equal(pb.poses["a"][:, 3], 1.0)
    assert pose[0, 3] == 2.0                       # the caller's array is not touched
    with pytest.raises(ValueError):
        pb.poses["a"][0, 0] = 5.0
    assert pb.duration_s == pytest.approx(1.0)


# --- poses ----------------------------------------------------------------------

def test_resample_steady_rate_and_interpolation():
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 2.0, 400))             # irregular samples
    t[0], t[-1] = 0.0, 2.0
    omega = 1.0                                       # rad/s about y
    pose = np.column_stack([3.0 * t, 0 * t, 1 + 0.5 * t, _rot_y(omega * t)])
    pose[1::2, 3:] *= -1                              # same attitudes, alternating sign
    tf, out = viz.resample_poses(t, pose, fps=30)
    assert len(tf) == 61
    np.testing.assert_allclose(np.diff(tf), 1 / 30, rtol=1e-12)
    # Linear in t: interpolation is exact up to rounding.
    np.testing.assert_allclose(out[:, 0], 3.0 * tf, atol=1e-12)
    np.testing.assert_allclose(out[:, 2], 1 + 0.5 * tf, atol=1e-12)
    # nlerp departs from the exact rotation by O(dθ³) per step; the largest
    # gap here is < 0.05 s (dθ < 0.05 rad): error < 1e-5 rad.
    assert np.max(_quat_angle(out[:, 3:], _rot_y(omega * tf))) < 1e-5
    np.testing.assert_allclose(np.linalg.norm(out[:, 3:], axis=1), 1.0, rtol=1e-12)


@pytest.mark.parametrize("rate_hz", [100.0, 30.0, 7.0])      # finer, as fine, coarser
def test_resample_slerps_only_the_samples_it_reads(rate_hz):
    # the attitudes are exactly scipy's Slerp over the whole record: frames on samples
    # (t = 0, 1, 2 ... s at every rate) and between them
    from scipy.spatial.transform import Rotation, Slerp

    t = np.arange(0.0, 4.0 + 1e-9, 1 / rate_hz)
    q = Rotation.random(t.size, random_state=4).as_quat(scalar_first=True)
    pose = np.column_stack([t, 0 * t, 0 * t, q])
    tf, out = viz.resample_poses(t, pose, fps=30)
    full = Slerp(t, Rotation.from_quat(q, scalar_first=True))(tf).as_quat(scalar_first=True)
    assert np.array_equal(out[:, 3:], full)


def test_resample_rejects_bad_fps():
    with pytest.raises(VizError, match="fps"):
        viz.resample_poses([0, 1], np.tile([0, 0, 0, 1, 0, 0, 0], (2, 1)), fps=0)


def test_exaggerate_scales_vertical_motion_and_tilt():
    n = 200
    phase = 2 * np.pi * np.arange(n) / n
    theta = 0.02 * np.sin(phase)                      # pitch, rad, symmetric about 0
    yaw = 0.3
    q_yaw = np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)])

    def _qmul(a, b):      # the Hamilton product, written out here: independent of viz's scipy
        aw, ax, ay, az = np.moveaxis(np.asarray(a, float), -1, 0)
        bw, bx, by, bz = np.moveaxis(np.asarray(b, float), -1, 0)
        return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                         aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw],
                        axis=-1)

    pose = np.column_stack([np.arange(n) * 0.1, 0.5 + 0 * phase, 1.0 + 0.01 * np.cos(phase),
                            _qmul(_rot_y(theta), np.broadcast_to(q_yaw, (n, 4)))])
    out = viz.exaggerate_poses(pose, 4.0)
    np.testing.assert_array_equal(out[:, :2], pose[:, :2])
    zc = pose[:, 2].mean()
    np.testing.assert_allclose(out[:, 2] - zc, 4.0 * (pose[:, 2] - zc), rtol=1e-12, atol=1e-15)
    # World-frame pitch about the mean attitude (yaw 0.3) is scaled, yaw kept.
    # Mean attitude by eigenvector: exact up to rounding for symmetric samples.
    expected = _qmul(_rot_y(4.0 * theta), np.broadcast_to(q_yaw, (n, 4)))
    assert np.max(_quat_angle(out[:, 3:], expected)) < 1e-7
    np.testing.assert_array_equal(viz.exaggerate_poses(pose, 1.0), pose)


# --- terrain --------------------------------------------------------------------

def test_terrain_mesh_crop_decimate_plane():
    x = np.linspace(0, 100, 2001)                     # 5 cm grid, 2001 x 161 points
    y = np.linspace(-4, 4, 161)
    z = 0.03 * x[None, :] - 0.1 * y[:, None] + 2.0
    mesh = viz.terrain_mesh(x, y, z, bounds_m=(10, 60, -2, 2), max_vertices=5000)
    v = mesh.vertices
    assert len(v) <= 5000
    ny = len(np.unique(v[:, 1]))
    nx = len(np.unique(v[:, 0]))
    assert nx * ny == len(v) and len(mesh.faces) == 2 * (nx - 1) * (ny - 1)
    # Crop: the box plus at most one decimated cell (< 1 m here) around it.
    eps = 1e-9                                        # block means of grid coordinates round
    assert 9.0 < v[:, 0].min() <= 10 + eps and 60 - eps <= v[:, 0].max() < 61
    assert -3.0 < v[:, 1].min() <= -2 + eps and 2 - eps <= v[:, 1].max() < 3
    # Block means of a plane stay on it (averaging is linear).
    np.testing.assert_allclose(v[:, 2], 0.03 * v[:, 0] - 0.1 * v[:, 1] + 2.0, atol=1e-12)
    assert np.all(mesh.face_normals[:, 2] > 0)        # wound counter-clockwise seen from above
    colors = mesh.visual.vertex_colors
    assert colors.shape == (len(v), 4) and colors.dtype == np.uint8
    assert len(np.unique(colors[:, :3], axis=0)) > 50  # coloured by height


def test_terrain_mesh_exaggeration_about_reference():
    x = np.linspace(0, 10, 11)
    y = np.linspace(0, 5, 6)
    z = 0.1 * x[None, :] + 0 * y[:, None]
    mesh = viz.terrain_mesh(x, y, z, exaggeration=3.0, z_ref_m=0.2)
    np.testing.assert_allclose(mesh.vertices[:, 2] - 0.2, 3.0 * (0.1 * mesh.vertices[:, 0] - 0.2), atol=1e-12)


def test_terrain_mesh_rejects_empty_crop():
    with pytest.raises(VizError, match="bounds_m"):
        viz.terrain_mesh(np.arange(5.0), np.arange(5.0), np.zeros((5, 5)), bounds_m=(20, 30, 0, 1))


# --- offline HTML playback ------------------------------------------------------

def test_html_scene_commands_and_animation(tmp_path):
    pb = _box_playback(k=3.0, title="box <test> & co")
    text = viz.playback_html(pb, fps=25)
    cmds = _html_commands(text)
    paths = [c["path"] for c in cmds if c["type"] == "set_object"]
    assert paths == ["/meshcat/skidder/terrain", "/meshcat/skidder/bodies/box"]
    anim = _animation(cmds)
    assert anim["options"] == {"play": True, "repetitions": math.inf}   # starts at once, loops
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    clip = clips["/meshcat/skidder/bodies/box"]
    assert clip["fps"] == 25                          # key times are frames: real-time playback
    tracks = {tr["name"]: tr for tr in clip["tracks"]}
    keys = tracks[".position"]["keys"]
    assert [k["time"] for k in keys] == list(range(101))                # 4 s at 25 fps
    pos = np.array([k["value"] for k in keys])
    tf = np.arange(101) / 25
    z = 0.5 + 0.01 * np.sin(2 * np.pi * tf)
    # Exaggerated about the mean height; packed as float32 (~1e-7 relative).
    np.testing.assert_allclose(pos[:, 0], tf, atol=1e-5)
    np.testing.assert_allclose(pos[:, 2], z.mean() + 3.0 * (z - z.mean()), atol=2e-6)
    quat = np.array([k["value"] for k in tracks[".quaternion"]["keys"]])
    np.testing.assert_allclose(quat, np.tile([0, 0, 0, 1], (101, 1)), atol=1e-7)   # three.js x,y,z,w
    # The follow frame moves by minus the vehicle's horizontal position.
    root = np.array([k["value"] for k in clips["/meshcat/skidder"]["tracks"][0]["keys"]])
    np.testing.assert_allclose(root[:, 0], -tf, atol=1e-5)
    # Scale and title on screen, escaped.
    assert "vertical motion and terrain relief exaggerated \u00d73" in text
    assert "box &lt;test&gt; &amp; co" in text and "<test>" not in text


def test_html_without_terrain():
    pb = Playback(**_pb_args(terrain=None))
    cmds = _html_commands(viz.playback_html(pb))
    assert [c["path"] for c in cmds if c["type"] == "set_object"] == ["/meshcat/skidder/bodies/a"]


def test_html_true_scale_label():
    assert ">true scale<" in viz.playback_html(_box_playback(k=1.0))


def test_html_is_offline():
    text = viz.playback_html(_box_playback())
    # meshcat's script holds the XHTML namespace name (an identifier, never
    # fetched) and the same-origin default of viewer.connect(), which the
    # exported page never calls; nothing else may name a remote URL, and
    # nothing is loaded by src/href. test_browser.py watches the requests.
    urls = set(re.findall(r"(?:https?|wss?|ftp)://[^\s\"'`)<>]*", text))
    assert urls <= {"http://www.w3.org/1999/xhtml", "ws://${location.host}"}, urls
    assert "viewer.connect(" not in text
    assert not re.search(r"<(?:script|img|iframe)[^>]*\ssrc=|<link\b", text, re.I)


def test_html_is_deterministic():
    assert viz.playback_html(_box_playback()) == viz.playback_html(_box_playback())


def test_packed_commands_match_umsgpack(monkeypatch):
    # the compiled msgpack packer must write what meshcat's own packer (umsgpack, float32)
    # writes, byte for byte: the front end decodes these bytes; every command kind of a
    # scene (terrain mesh with typed-array ext records, boxes, cylinders, transforms,
    # properties, the animation with repetitions = inf)
    import umsgpack
    from skidder.viz import _scene

    lowered = []
    pack = _scene._pack_command

    def spy(cmd):
        lowered.append(cmd.lower())
        return pack(cmd)

    monkeypatch.setattr(_scene, "_pack_command", spy)
    scene = _scene.build_scene(viz.demo_playback(5.0, vertical_exaggeration=2.0))
    kinds = {c["type"] for c in lowered}
    assert kinds == {"set_object", "set_transform", "set_property", "set_animation"}, kinds
    assert len(scene.commands) == len(lowered) > 20
    for got, obj in zip(scene.commands, lowered):
        assert got == umsgpack.packb(obj, force_float_precision="single")


def test_sixty_second_playback_under_10_mb(tmp_path):
    pb = viz.demo_playback(60.0, rate_hz=200.0, vertical_exaggeration=2.0)
    assert len(pb.shapes) == 10
    size = len(viz.playback_html(pb, fps=30).encode("utf-8"))
    print(f"60 s, 10 bodies, 30 fps: {size / 1e6:.2f} MB")
    assert size < 10e6


def test_viz_writes_no_files(tmp_path, monkeypatch):
    # viz returns pages and image bytes; skidder.bridge.display writes them atomically
    monkeypatch.chdir(tmp_path)
    html = viz.playback_html(_box_playback())
    assert html.startswith("<!DOCTYPE html>")
    fig = viz.plot_spectra(F, {"a": PEAK})
    assert viz.figure_bytes(fig, "png")[:8] == b"\x89PNG\r\n\x1a\n"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_viz_imports_nothing_of_the_engine_or_bridge():
    code = ("import sys, numpy as np, matplotlib\nfrom skidder import viz\n"
            "viz.playback_html(viz.demo_playback(1.0))\n"
            "viz.plot_spectra(np.arange(1.0, 5), {'a': np.ones(4)})\n"
            "print(sorted({m for m in sys.modules if m == 'mujoco' or m.startswith('skidder.bridge')}))\n"
            "print('matplotlib.pyplot' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[:2] == ["[]", "False"]        # and no pyplot global state


# --- live viewer ----------------------------------------------------------------

def _listening(port):
    """(local address, family) of LISTEN sockets on ``port`` from /proc/net/tcp{,6}."""
    found = []
    for fam in ("tcp", "tcp6"):
        for line in Path(f"/proc/net/{fam}").read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if int(p, 16) == port and state == "0A":     # 0A: LISTEN
                found.append((fam, addr))
    return found


def _outward_ipv4():
    """A non-loopback IPv4 address of this machine, or None."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.connect(("192.0.2.1", 9))                     # TEST-NET-1: routing only, nothing is sent
        addr = s.getsockname()[0]
    except OSError:
        return None
    finally:
        s.close()
    return None if addr.startswith("127.") else addr


def _viewer_threads():
    return [t for t in threading.enumerate() if t.name.startswith("skidder-viewer")]


@pytest.fixture
def viewer():
    v = viz.LiveViewer(port=0)
    try:
        yield v
    finally:
        v.close()


def test_viewer_listens_on_loopback_only(viewer):
    assert _listening(viewer.port) == [("tcp", "0100007F")]            # 127.0.0.1, no IPv6
    addr = _outward_ipv4()
    if addr is None:
        pytest.skip("no non-loopback IPv4 address to try")
    # Control: a socket on all interfaces is reachable at that address ...
    with socket.create_server(("0.0.0.0", 0)) as control:
        with socket.create_connection((addr, control.getsockname()[1]), timeout=2):
            pass
    # ... and the viewer is not.
    with pytest.raises(OSError):
        socket.create_connection((addr, viewer.port), timeout=2).close()


def test_viewer_serves_page_script_and_scene(viewer):
    import asyncio

    import tornado.websocket
    import umsgpack

    viewer.show(_box_playback(k=2.0, title="live box"))
    page = urllib.request.urlopen(viewer.url, timeout=5).read().decode()
    assert "live box" in page and "\u00d72" in page and '<script src="/main.min.js">' in page
    js = urllib.request.urlopen(viewer.url + "main.min.js", timeout=5).read()
    assert b"MeshCat" in js
    n_expected = len(viewer._commands)

    async def scene():
        ws = await tornado.websocket.websocket_connect(f"ws://127.0.0.1:{viewer.port}/ws")
        msgs = [await asyncio.wait_for(ws.read_message(), 5) for _ in range(n_expected)]
        ws.close()
        return msgs

    msgs = asyncio.run(scene())
    types = [umsgpack.unpackb(m)["type"] for m in msgs]
    assert types.count("set_object") == 2 and types[-1] == "set_animation"
    # A page elsewhere that renamed itself to point at 127.0.0.1 (DNS
    # rebinding) sends its own Host header: refused.
    req = urllib.request.Request(viewer.url, headers={"Host": f"attacker.example:{viewer.port}"})
    with pytest.raises(urllib.error.HTTPError, match="403"):
        urllib.request.urlopen(req, timeout=5)


@pytest.mark.parametrize("bind", ["127.0.0.1", "0.0.0.0"])
def test_viewer_port_taken(bind):
    with socket.create_server((bind, 0)) as taken:
        port = taken.getsockname()[1]
        t0 = time.monotonic()
        with pytest.raises(ViewerError, match=f"port {port} on 127.0.0.1 is already in use"):
            viz.LiveViewer(port=port)
        with pytest.raises(ValueError, match=f"port {port}"):          # ViewerError is a ValueError
            viz.serve(_box_playback(), port=port)
        assert time.monotonic() - t0 < 5
    assert _viewer_threads() == []


@pytest.mark.parametrize("port", [-1, 70000, 7.5, True])
def test_viewer_rejects_bad_port(port):
    with pytest.raises(VizError, match="port"):
        viz.LiveViewer(port=port)


def _server_sockets(port):
    """TCP states of sockets whose local port is ``port`` (from /proc/net/tcp)."""
    states = []
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        if int(local.split(":")[1], 16) == port:
            states.append(state)
    return states


def test_viewer_close_leaves_nothing():
    import asyncio

    import tornado.websocket

    viz.LiveViewer(port=0).close()                   # imports (meshcat's zmq contexts) hold fds of their own
    before = set(threading.enumerate())
    fds_before = len(os.listdir("/proc/self/fd"))
    v = viz.LiveViewer(port=0)
    v.show(_box_playback())
    port = v.port
    urllib.request.urlopen(v.url, timeout=5).read()

    async def close_with_page_open():
        ws = await tornado.websocket.websocket_connect(f"ws://127.0.0.1:{port}/ws")
        await asyncio.wait_for(ws.read_message(), 5)
        t0 = time.monotonic()
        await asyncio.get_running_loop().run_in_executor(None, v.close)
        close_s = time.monotonic() - t0
        while await asyncio.wait_for(ws.read_message(), 5) is not None:
            pass                                      # drain to the close frame
        return close_s, ws.close_code

    close_s, code = asyncio.run(close_with_page_open())
    # This client reads nothing while the viewer closes, so the close
    # handshake waits out its 1 s grace before the connection is dropped.
    assert close_s < 2.0
    assert code == 1001                               # "going away": the page is told
    # No server socket left open: none listening (0A), established (01) or
    # half-closed by the peer and forgotten (08 CLOSE_WAIT). TIME_WAIT is the
    # kernel's, not a file descriptor.
    assert not set(_server_sockets(port)) & {"0A", "01", "08"}
    v.close()                                         # idempotent
    assert set(threading.enumerate()) <= before
    assert len(os.listdir("/proc/self/fd")) == fds_before
    assert _listening(port) == []
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", port), timeout=1).close()
    with pytest.raises(ViewerError, match="closed"):
        v.show(_box_playback())


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_serve_stops_cleanly_on_signal(sig):
    code = "from skidder import viz; viz.serve(viz.demo_playback(2.0), port=0)"
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        url, port = served_address(proc, 30)
        assert urllib.request.urlopen(url, timeout=5).status == 200
        assert children(proc.pid) == []              # a thread, not a server process
        t0 = time.monotonic()
        proc.send_signal(sig)
        rc = proc.wait(timeout=10)
        assert time.monotonic() - t0 < 5
        out, err = proc.stdout.read(), proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert rc == 0, err
    assert "Traceback" not in err
    assert "stopped" in out
    assert _listening(port) == []


# --- figures --------------------------------------------------------------------

F = np.linspace(0.1, 20, 300)
PEAK = 1e-2 / ((1 - (F / 2) ** 2) ** 2 + (0.2 * F / 2) ** 2)


def _check_saved(fig, tmp_path, stem):
    for suffix in (".png", ".svg"):
        data = viz.figure_bytes(fig, viz.figure_format(tmp_path / f"{stem}{suffix}"))
        if suffix == ".png":
            assert data[:8] == b"\x89PNG\r\n\x1a\n"
        else:
            ET.fromstring(data)                        # well-formed SVG
            assert b"<svg" in data


def test_psd_comparison_panels_units_band(tmp_path):
    chans = ["vertical", "pitch", "roll"]
    mk = lambda s: {c: PEAK * s / (i + 1) for i, c in enumerate(chans)}
    fig = viz.plot_psd_comparison(F, mk(1.0), mk(1.05), mk(0.79), mk(1.24),
                                  unit={"vertical": "m/s²", "pitch": "rad/s²", "roll": "rad/s²"},
                                  psd_contact=mk(1.3))
    axes = fig.axes
    assert len(axes) == 3
    assert axes[0].get_ylabel() == "PSD vertical ((m/s²)²/Hz)"
    assert axes[1].get_ylabel() == "PSD pitch ((rad/s²)²/Hz)"
    assert axes[-1].get_xlabel() == "frequency (Hz)"
    assert all(ax.get_xscale() == "log" and ax.get_yscale() == "log" for ax in axes)
    assert all(len(ax.collections) == 1 for ax in axes)          # the shaded band
    assert all(len(ax.lines) == 3 for ax in axes)
    assert "95 % confidence band" in [t.get_text() for t in axes[0].get_legend().get_texts()]
    # the frequency axis reads in plain numbers on 1-2-5 within the data's range, its
    # minor ticks unlabelled; the PSD axis ticks its decades only (F spans > 3 of them)
    fig.canvas.draw()
    lo, hi = F[F > 0].min(), F[F > 0].max()
    want = [m * 10.0 ** d for d in range(-3, 4) for m in (1, 2, 5) if lo <= m * 10.0 ** d <= hi]
    np.testing.assert_allclose(axes[-1].get_xticks(), want)
    assert [t.get_text() for t in axes[-1].get_xticklabels()] == [f"{x:g}" for x in want]
    assert all(t.get_text() == "" for t in axes[-1].get_xticklabels(minor=True))
    for ax in axes:
        assert len(ax.get_yticks(minor=True)) == 0
        logs = np.log10(ax.get_yticks())
        np.testing.assert_allclose(logs, np.round(logs), atol=1e-9)
    _check_saved(fig, tmp_path, "psd")


def test_formats_laid_out_once_render_what_each_alone_renders():
    chans = ["vertical", "pitch", "roll"]
    mk = lambda s: {c: PEAK * s / (i + 1) for i, c in enumerate(chans)}

    def fig():
        return viz.plot_psd_comparison(F, mk(1.0), mk(1.05), mk(0.79), mk(1.24), psd_contact=mk(1.3),
                                       title="laid out once")

    f = fig()
    engine = f.get_layout_engine()
    both = viz.figure_bytes_formats(f, ["png", "svg"])
    assert f.get_layout_engine() is engine                  # the figure's own engine again
    assert both["png"] == viz.figure_bytes(fig(), "png")    # the first format: byte for byte
    # the second reuses the first's layout, placed at 150 dpi instead of 72: the same
    # elements, every coordinate within a point of where its own layout puts it (0.28 pt
    # measured: the margins differ by text extents rounded at each dpi; ids of markers
    # hash their paths, so they differ)
    alone = viz.figure_bytes(fig(), "svg")
    a, b = ET.fromstring(both["svg"]), ET.fromstring(alone)
    assert [e.tag for e in a.iter()] == [e.tag for e in b.iter()]
    num = re.compile(rb"-?\d+\.\d+")
    xa = np.array([float(v) for v in num.findall(both["svg"])])
    xb = np.array([float(v) for v in num.findall(alone)])
    assert xa.shape == xb.shape and np.max(np.abs(xa - xb)) < 1.0      # pt (1/72 in)
    with pytest.raises(VizError, match="formats"):
        viz.figure_bytes_formats(fig(), [])


def test_psd_comparison_single_and_2d():
    fig = viz.plot_psd_comparison(F, PEAK, PEAK, PEAK * 0.8, PEAK * 1.2, channel="vertical", unit="m/s²")
    assert len(fig.axes) == 1 and fig.axes[0].get_ylabel() == "PSD vertical ((m/s²)²/Hz)"
    two = np.column_stack([PEAK, PEAK / 2])
    fig = viz.plot_psd_comparison(F, two, two, two * 0.8, two * 1.2, channel=["z", "roll"],
                                  unit={"z": "m/s²", "roll": "rad/s²"})
    assert [ax.get_ylabel() for ax in fig.axes] == ["PSD z ((m/s²)²/Hz)", "PSD roll ((rad/s²)²/Hz)"]


def test_spectra_and_terrain(tmp_path):
    fig = viz.plot_spectra(F, {"suspended": {"vertical": PEAK, "roll": PEAK / 3},
                               "unsuspended": {"vertical": 3 * PEAK, "roll": PEAK}},
                           unit={"vertical": "m/s²", "roll": "rad/s²"})
    assert len(fig.axes) == 2 and all(len(ax.lines) == 2 for ax in fig.axes)
    assert fig.axes[1].get_ylabel() == "PSD roll ((rad/s²)²/Hz)"
    ET.fromstring(viz.figure_bytes(fig, "svg"))
    n = np.geomspace(0.05, 10, 50)
    fig = viz.plot_terrain_psds(n, {"plowed field": 6.5e-4 * n ** -1.6, "forest": 1e-4 * n ** -1.75,
                                    "measured": (n[::5], 1.1e-4 * n[::5] ** -1.7)})
    ax = fig.axes[0]
    assert (ax.get_xscale(), ax.get_yscale()) == ("log", "log")
    assert ax.get_xlabel() == "spatial frequency n (cycles/m)" and "(m³)" in ax.get_ylabel()
    assert len(ax.lines) == 3
    _check_saved(fig, tmp_path, "fig7")


def test_modes_figure(tmp_path):
    names = ["z_s", "phi_s", "y_s", "theta_s", "z_ur", "phi_ur", "y_ur", "z3", "phi3", "y3", "z4", "phi4", "y4"]
    rng = np.random.default_rng(0)
    fig = viz.plot_modes([0.9, 1.09, 1.94, 6.5], [0.05, 0.1, 0.2, 0.3], rng.normal(size=(4, 13)), names)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 4
    assert axes[2].get_title() == "mode 3: 1.94 Hz, ζ = 0.2"
    assert [t.get_text() for t in axes[0].get_xticklabels()] == names
    heights = [abs(p.get_height()) for p in axes[0].patches]
    assert max(heights) == pytest.approx(1.0)            # each shape scaled to its largest component
    _check_saved(fig, tmp_path, "modes")


def test_pareto_and_identification(tmp_path):
    rng = np.random.default_rng(1)
    obj = rng.uniform(0.2, 1.0, (40, 3))
    fig = viz.plot_pareto(obj, ["a_wz (m/s²)", "a_wθ (rad/s²)", "a_wφ (rad/s²)"], highlight=5)
    assert len(fig.axes) == 3
    assert (fig.axes[0].get_xlabel(), fig.axes[0].get_ylabel()) == ("a_wz (m/s²)", "a_wθ (rad/s²)")
    assert all(len(ax.collections) == 2 for ax in fig.axes)      # points + highlighted choice
    _check_saved(fig, tmp_path, "fig10")
    n = np.geomspace(0.05, 10, 60)
    fig = viz.plot_identification(n, 1e-4 * n ** -1.75 * rng.lognormal(0, 0.5, n.size), 1e-4, 1.75, 0.6425)
    ax = fig.axes[0]
    assert (ax.get_xscale(), ax.get_yscale()) == ("log", "log")
    legend = " ".join(t.get_text() for t in ax.get_legend().get_texts())
    assert "α = 0.0001 m³" in legend and "β = 1.75" in legend and "r² = 0.6425" in legend
    _check_saved(fig, tmp_path, "fig6")


@pytest.mark.parametrize("call, match", [
    (lambda: viz.plot_psd_comparison(F[:10], PEAK, PEAK, PEAK, PEAK, channel="z"),
     r"psd_analytic: expected shape \(10,\)"),
    (lambda: viz.plot_psd_comparison(F, {"z": PEAK}, {"roll": PEAK}, {"z": PEAK}, {"z": PEAK}),
     r"psd_engine: expected channels \['z'\]"),
    (lambda: viz.plot_psd_comparison(F, {"z": PEAK}, PEAK, PEAK, PEAK, unit={"roll": "rad/s²"}),
     "unit: no unit for channel 'z'"),
    (lambda: viz.plot_psd_comparison(F, np.column_stack([PEAK, PEAK]), PEAK, PEAK, PEAK, channel="z"),
     "channel: expected 2 names"),
    (lambda: viz.plot_spectra(F, {}), "spectra: expected a non-empty mapping"),
    (lambda: viz.plot_spectra(F, {"a": PEAK}, xscale="lin"), "xscale"),
    (lambda: viz.plot_modes([1.0], [0.1], np.ones((1, 3), complex), ["a", "b", "c"]), "shapes: expected real"),
    (lambda: viz.plot_modes([1.0, 2.0], [0.1], np.ones((2, 3)), ["a", "b", "c"]), r"damping_ratio: expected shape \(2,\)"),
    (lambda: viz.plot_modes([1.0], [0.1], np.ones((1, 3)), ["a", "b"]), "coord_names: expected 3 names"),
    (lambda: viz.plot_pareto(np.ones((5, 3)), ["a", "b"]), "names: expected 3 names"),
    (lambda: viz.plot_pareto(np.ones((5, 3)), ["a", "b", "c"], highlight=9), "highlight"),
    (lambda: viz.plot_identification([0.0, 1.0], [1.0, 1.0], 1.0, 2.0, 0.5), "n_cpm: expected spatial frequencies > 0"),
    (lambda: viz.figure_format("out.pdf"), r"path: expected a \.png or \.svg"),
], ids=["psd-shape", "psd-channels", "psd-unit", "psd-2d-names", "spectra-empty", "spectra-scale",
        "modes-complex", "modes-zeta", "modes-names", "pareto-names", "pareto-highlight", "ident-n", "suffix"])
def test_figure_errors(call, match):
    with pytest.raises(VizError, match=match):
        call()
