"""The exported playback in a real browser: headless Chromium renders the WebGL
scene through SwiftShader, the animation plays in real time, nothing is fetched
over the network.

Chromium is driven through the DevTools protocol over ``--remote-debugging-pipe``
(NUL-separated JSON on file descriptors 3 and 4), so the test needs no package
beyond the standard library and Pillow (a meshcat dependency) to read the PNGs.
Skips only where Chromium is absent and ``CI`` is unset; under CI it fails.
"""

from __future__ import annotations

import base64
import io
import json
import os
import select
import shutil
import signal
import subprocess
import time
from urllib.parse import urlparse

import numpy as np
import pytest

from skidder import viz
pytestmark = pytest.mark.browser

FLAGS = [
    "--headless",
    "--no-sandbox",                  # root in a container: no user namespaces
    "--use-angle=swiftshader",       # WebGL on the CPU, no GPU needed
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--disable-default-apps",
    "--disable-extensions",
    "--no-first-run",
    "--no-default-browser-check",
    "--mute-audio",
    "--remote-debugging-pipe",
]
WIDTH, HEIGHT = 1024, 700


def _in_ci() -> bool:
    # Any value counts: the skip is only for machines where CI is not set at all.
    return bool(os.environ.get("CI", "").strip())


def _chromium() -> str:
    exe = os.environ.get("CHROMIUM") or shutil.which("chromium")
    if exe is None:
        if _in_ci():
            pytest.fail("CI is set but Chromium is missing: install Debian's `chromium` package")
        pytest.skip("Chromium not found (apt-get install chromium); this test must run under CI")
    return exe


class _DevTools:
    """A Chromium process and a DevTools session over its debugging pipe."""

    def __init__(self, exe: str, profile_dir, log_path):
        cmd_r, self._cmd_w = os.pipe()
        self._out_r, out_w = os.pipe()
        self._log = open(log_path, "wb")
        # The browser reads commands on fd 3 and answers on fd 4: hand it the
        # pipes as stdin/stdout and let the shell move them there.
        self.proc = subprocess.Popen(
            ["/bin/sh", "-c", 'exec "$0" "$@" 3<&0 4>&1 </dev/null >/dev/null',
             exe, *FLAGS, f"--user-data-dir={profile_dir}", f"--window-size={WIDTH},{HEIGHT}", "about:blank"],
            stdin=cmd_r, stdout=out_w, stderr=self._log, start_new_session=True)
        os.close(cmd_r)
        os.close(out_w)
        self._buf = b""
        self._next_id = 0
        self.events: list[dict] = []
        self.session = None

    def _read_message(self, deadline: float) -> dict:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no answer from Chromium over the DevTools pipe")
            ready, _, _ = select.select([self._out_r], [], [], left)
            if ready:
                chunk = os.read(self._out_r, 1 << 20)
                if not chunk:
                    raise RuntimeError(f"Chromium closed its DevTools pipe (exit code {self.proc.poll()})")
                self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method: str, params: dict | None = None, *, timeout_s: float = 30.0, session=True) -> dict:
        self._next_id += 1
        msg = {"id": self._next_id, "method": method, "params": params or {}}
        if session and self.session is not None:
            msg["sessionId"] = self.session
        os.write(self._cmd_w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout_s
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def wait_event(self, method: str, *, timeout_s: float = 30.0) -> dict:
        deadline = time.monotonic() + timeout_s
        for ev in self.events:
            if ev.get("method") == method:
                return ev
        while True:
            ev = self._read_message(deadline)
            self.events.append(ev)
            if ev.get("method") == method:
                return ev

    def pump(self, seconds: float):
        """Collect events for ``seconds`` of wall time (the page keeps running)."""
        deadline = time.monotonic() + seconds
        try:
            while True:
                self.events.append(self._read_message(deadline))
        except TimeoutError:
            pass

    def evaluate(self, expression: str):
        res = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True})
        if "exceptionDetails" in res:
            raise RuntimeError(f"page script failed: {res['exceptionDetails']}")
        return res["result"].get("value")

    def screenshot(self) -> np.ndarray:
        from PIL import Image   # Pillow comes with meshcat

        data = self.call("Page.captureScreenshot", {"format": "png"})["data"]
        png = base64.b64decode(data)
        self.last_png = png
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))

    def close(self):
        try:
            if self.proc.poll() is None:
                try:
                    self.call("Browser.close", timeout_s=5.0, session=False)
                except (OSError, RuntimeError, TimeoutError):
                    pass
                try:
                    self.proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    pass
        finally:
            # Whatever is left of the browser's own process group (renderer,
            # GPU process, zygote) goes with it.
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait(timeout=10)
            os.close(self._cmd_w)
            os.close(self._out_r)
            self._log.close()


@pytest.fixture
def browser(tmp_path):
    devtools = _DevTools(_chromium(), tmp_path / "profile", tmp_path / "chromium.log")
    try:
        yield devtools
    finally:
        devtools.close()


def _scene_region(img: np.ndarray) -> np.ndarray:
    # Below the overlay (top-left) and the controls bar (top-right).
    return img[int(0.2 * img.shape[0]):].astype(int)


def _open(b: _DevTools, url: str) -> float:
    """Attach to the browser's page, load ``url``; return the load time, s."""
    target = next((t for t in b.call("Target.getTargets")["targetInfos"] if t["type"] == "page"), None)
    target_id = target["targetId"] if target else b.call("Target.createTarget", {"url": "about:blank"})["targetId"]
    b.session = b.call("Target.attachToTarget", {"targetId": target_id, "flatten": True})["sessionId"]
    for domain in ("Page", "Runtime", "Network"):
        b.call(f"{domain}.enable")
    b.call("Emulation.setDeviceMetricsOverride",
           {"width": WIDTH, "height": HEIGHT, "deviceScaleFactor": 1, "mobile": False})
    t_load = time.monotonic()
    b.call("Page.navigate", {"url": url})
    b.wait_event("Page.loadEventFired", timeout_s=60)
    return time.monotonic() - t_load


def _assert_rendered(shot: np.ndarray):
    # meshcat's background is a blue gradient (blue > red everywhere); the
    # terrain's earth colours and the yellow frame have red > blue.
    region = _scene_region(shot)
    scene_px = np.mean(region[..., 0] > region[..., 2] + 10)
    colours = len(np.unique(region.reshape(-1, 3), axis=0))
    assert scene_px > 0.05, f"only {scene_px:.1%} of the view shows terrain/vehicle"
    assert colours > 1000, f"only {colours} distinct colours: blank or flat render"


@pytest.mark.slow
def test_playback_renders_and_plays_offline(browser, tmp_path):
    playback = viz.demo_playback(12.0, speed_m_s=2.0, vertical_exaggeration=3.0, seed=1)
    html_path = tmp_path / "playback.html"
    html_path.write_text(viz.playback_html(playback), encoding="utf-8")
    b = browser
    load_s = _open(b, html_path.resolve().as_uri())

    assert b.evaluate("!!document.createElement('canvas').getContext('webgl2')"), "no WebGL in this Chromium"
    b.pump(1.0)
    shot_a = b.screenshot()
    wall_a, anim_a = time.monotonic(), b.evaluate("viewer.animator.actions[0].time")
    (tmp_path / "shot_a.png").write_bytes(b.last_png)
    b.pump(2.5)
    shot_b = b.screenshot()
    wall_b, anim_b = time.monotonic(), b.evaluate("viewer.animator.actions[0].time")
    (tmp_path / "shot_b.png").write_bytes(b.last_png)
    label = b.evaluate("document.getElementById('skidder-scale').textContent")
    print(f"load {load_s:.2f} s; animation time {anim_a:.2f} -> {anim_b:.2f} s over "
          f"{wall_b - wall_a:.2f} s wall; screenshots in {tmp_path}")

    # Nothing but the file itself and inline data may be requested.
    urls = [ev["params"]["request"]["url"] for ev in b.events if ev.get("method") == "Network.requestWillBeSent"]
    remote = [u for u in urls if urlparse(u).scheme not in ("file", "data", "blob", "about")]
    assert remote == [], f"the offline page requested {remote}"
    errors = [ev["params"] for ev in b.events if ev.get("method") == "Runtime.exceptionThrown"]
    assert errors == [], f"script errors in the page: {errors}"
    assert "\u00d73" in label

    _assert_rendered(shot_a)
    _assert_rendered(shot_b)

    # Plays: the frames differ (the terrain scrolls under the vehicle) and the
    # animation clock runs at real-time speed. The clock is three.js's
    # wall-clock delta, so slow software rendering lowers the frame rate but
    # not the speed; the bounds leave room for the gaps between our reads.
    changed = np.mean(np.any(np.abs(_scene_region(shot_a) - _scene_region(shot_b)) > 24, axis=-1))
    assert changed > 0.05, f"only {changed:.1%} of pixels changed between screenshots"
    rate = (anim_b - anim_a) / (wall_b - wall_a)
    assert 0.7 < rate < 1.3, f"animation ran at {rate:.2f}x real time"


@pytest.mark.slow
def test_live_viewer_renders(browser, tmp_path):
    """The live page gets its scene over the websocket and plays it."""
    with viz.LiveViewer(port=0) as viewer:
        viewer.show(viz.demo_playback(6.0, seed=2))
        b = browser
        _open(b, viewer.url)
        b.pump(1.5)
        shot = b.screenshot()
        (tmp_path / "live.png").write_bytes(b.last_png)
        n_actions = b.evaluate("viewer.animator.actions.length")
        t_anim = b.evaluate("viewer.animator.actions[0].time")
    errors = [ev["params"] for ev in b.events if ev.get("method") == "Runtime.exceptionThrown"]
    assert errors == [], f"script errors in the page: {errors}"
    assert n_actions == 11                     # 10 bodies and the follow frame
    assert t_anim > 0.5
    _assert_rendered(shot)
    # After the viewer stops, the page says so instead of freezing silently.
    b.pump(0.5)
    assert b.evaluate("document.getElementById('skidder-time').textContent") == "viewer stopped"
