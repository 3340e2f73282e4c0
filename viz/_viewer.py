"""The live viewer: a playback served to a browser from 127.0.0.1 only.

meshcat 0.3.2's own server (``ZMQWebSocketBridge``) runs as a subprocess whose
tornado web server listens on every interface and has no host option, and
``Visualizer.close()`` raises. So this module does not start it: a tornado
server of our own, in one background thread of this process, binds
127.0.0.1 and speaks meshcat's websocket protocol (one binary message per
packed command, the same commands that `write_playback_html` inlines). Closing
it stops the thread; no process is started. See ``docs/viewer.md``.
"""

from __future__ import annotations

import asyncio
import errno
import json
import signal
import socket
import sys
import threading
import time
import webbrowser

from ._scene import Playback, _page, _Scene, _viewer_js, build_scene
from ._served import BoundedLog, own_hosts
from ._util import PortInUseError, ViewerError, VizError

__all__ = ["LiveViewer", "serve", "HOST"]

HOST = "127.0.0.1"
_CLOSE_TIMEOUT_S = 5.0

_CLIENT_JS = """
(function () {
  var ws = new WebSocket("ws://" + location.host + "/ws");
  ws.binaryType = "arraybuffer";
  ws.onmessage = function (ev) {
    if (typeof ev.data === "string") {
      if (JSON.parse(ev.data).reload) location.reload();
    } else {
      viewer.handle_command_bytearray(new Uint8Array(ev.data));
    }
  };
  ws.onclose = function () { window.skidderStopped = true; };
})();
"""


class LiveViewer:
    """Serve playbacks at ``http://127.0.0.1:<port>/`` from a background thread.

    Parameters
    ----------
    port : int
        TCP port on 127.0.0.1; 0 picks a free one (see `port`).
    fps : float
        Frame rate of the animation, frames/s.

    Raises
    ------
    ViewerError
        The port is taken or cannot be bound; the message names it.

    Notes
    -----
    Use as a context manager or call `close`; both stop the server thread and
    close every connection. Requests whose ``Host`` header is not this address
    are refused (a web page elsewhere cannot reach the viewer by DNS rebinding),
    and tornado refuses cross-origin websockets.
    """

    def __init__(self, *, port: int = 7000, fps: float = 30.0):
        import tornado.netutil

        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise VizError(f"port: expected an integer 0..65535, got {port!r}")
        if not (0 < float(fps) <= 240):
            raise VizError(f"fps: expected 0 < fps <= 240 frames per second, got {fps!r}")
        self._fps = float(fps)
        try:
            self._sockets = tornado.netutil.bind_sockets(port, address=HOST, family=socket.AF_INET)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise PortInUseError(f"port {port} on {HOST} is already in use (another viewer?); "
                                     f"choose another port, or port=0 for any free one") from None
            raise ViewerError(f"port {port} on {HOST} cannot be bound: {exc.strerror}") from None
        self.port = self._sockets[0].getsockname()[1]
        self._hosts = own_hosts(HOST, self.port)
        self._log = BoundedLog("skidder viewer").attach("tornado.access", "tornado.application",
                                                          "tornado.general")
        self._lock = threading.Lock()
        self._commands: list[bytes] = []
        self._page = ""
        self._clients: set = set()
        self._closed = threading.Event()
        self._started = threading.Event()
        self._error: BaseException | None = None
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._run, name=f"skidder-viewer-{self.port}", daemon=True)
        self._thread.start()
        self._started.wait(_CLOSE_TIMEOUT_S)
        if self._error is not None:
            self.close()
            raise ViewerError(f"viewer on {HOST}:{self.port} failed to start: {self._error}")
        self.show(None)

    @property
    def url(self) -> str:
        """``http://127.0.0.1:<port>/``"""
        return f"http://{HOST}:{self.port}/"

    # --- server thread --------------------------------------------------------

    def _run(self):
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._start())
        except BaseException as exc:   # reported to the constructor
            self._error = exc
            self._started.set()
            return
        self._started.set()
        self._loop.run_forever()
        self._loop.run_until_complete(self._loop.shutdown_asyncgens())
        self._loop.close()

    async def _start(self):
        import tornado.httpserver

        self._server = tornado.httpserver.HTTPServer(_make_app(self))
        self._server.add_sockets(self._sockets)

    async def _stop(self):
        self._server.stop()                   # closes the listening socket
        # Close handshake with each page (it then shows "viewer stopped"); a
        # page that does not answer in 1 s has its connection dropped, so no
        # socket outlives close().
        conns = {ws: ws.ws_connection for ws in self._clients}   # close() forgets it
        for ws in conns:
            ws.close(1001, "viewer stopped")
        deadline = self._loop.time() + 1.0
        while self._clients and self._loop.time() < deadline:
            await asyncio.sleep(0.01)
        for ws in list(self._clients):
            conn = conns.get(ws)
            if conn is not None and conn.stream is not None:
                conn.stream.close()
        self._clients.clear()
        try:
            await asyncio.wait_for(self._server.close_all_connections(), _CLOSE_TIMEOUT_S)
        except asyncio.TimeoutError:
            pass

    def _broadcast(self, messages):
        for ws in list(self._clients):
            for m in messages:
                ws.write_message(m, binary=isinstance(m, bytes))

    # --- public ---------------------------------------------------------------

    def show(self, playback: Playback | None):
        """Show ``playback`` (None: an empty scene); open pages reload to it."""
        if self._closed.is_set():
            raise ViewerError(f"viewer on {HOST}:{self.port} is closed")
        if playback is None:
            scene = None
        elif isinstance(playback, Playback):
            scene = build_scene(playback, fps=self._fps)
        else:
            raise VizError(f"playback: expected a Playback, got {type(playback).__name__}")
        if scene is None:
            scene = _Scene(commands=[], title="skidder viewer", label="no playback loaded", t0_s=0.0,
                           duration_s=0.0)
        commands = scene.commands
        page = _page(scene, body_script=_CLIENT_JS, viewer_js_tag='<script src="/main.min.js"></script>')
        with self._lock:
            self._commands, self._page = commands, page
        self._loop.call_soon_threadsafe(self._broadcast, [json.dumps({"reload": True})])

    @property
    def closed(self) -> bool:
        """Whether `close` has been called."""
        return self._closed.is_set()

    def wait(self):
        """Block until `close` is called (from another thread or a signal)."""
        # Short waits, so the main thread still runs signal handlers promptly.
        while not self._closed.wait(0.2):
            pass

    def close(self):
        """Stop serving, close all connections, end the server thread. Idempotent."""
        if self._closed.is_set():
            return
        self._closed.set()
        if self._thread.is_alive() and self._started.is_set() and self._error is None:
            fut = asyncio.run_coroutine_threadsafe(self._stop(), self._loop)
            try:
                fut.result(_CLOSE_TIMEOUT_S + 1.0)
            finally:
                self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(_CLOSE_TIMEOUT_S)
        for s in self._sockets:
            s.close()
        self._log.detach()
        if self._thread.is_alive():
            raise RuntimeError(f"viewer thread on {HOST}:{self.port} did not stop in {_CLOSE_TIMEOUT_S} s")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self):
        state = "closed" if self._closed.is_set() else "serving"
        return f"<LiveViewer {self.url} {state}>"


def _make_app(viewer: LiveViewer):
    import tornado.web
    import tornado.websocket

    js = _viewer_js().encode("utf-8")

    class _Guard:
        def prepare(self):
            # a page elsewhere cannot reach the viewer by DNS rebinding: it sends its own Host
            if self.request.host.lower() not in viewer._hosts:
                raise tornado.web.HTTPError(403, f"unexpected Host header {self.request.host[:100]!r}")

    class PageHandler(_Guard, tornado.web.RequestHandler):
        def get(self):
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.set_header("Cache-Control", "no-store")
            with viewer._lock:
                self.write(viewer._page)

    class ScriptHandler(_Guard, tornado.web.RequestHandler):
        def get(self):
            self.set_header("Content-Type", "application/javascript; charset=utf-8")
            self.write(js)

    class SceneSocket(_Guard, tornado.websocket.WebSocketHandler):
        def open(self):
            viewer._clients.add(self)
            with viewer._lock:
                commands = list(viewer._commands)
            for c in commands:
                self.write_message(c, binary=True)

        def on_message(self, message):
            # the page only listens: a message from it is malformed by definition
            if not getattr(self, "_refused", False):
                self._refused = True
                viewer._log.line(f"websocket closed: unexpected {len(message)}-byte message", kind="session")
                self.close(1008, "the viewer takes no messages")

        def on_close(self):
            viewer._clients.discard(self)

    class NoIcon(_Guard, tornado.web.RequestHandler):
        def get(self):
            self.set_status(204)

    class NotFound(_Guard, tornado.web.RequestHandler):
        def prepare(self):
            super().prepare()                   # a foreign Host gets 403 on every path
            raise tornado.web.HTTPError(404)

    def log_request(handler):
        # Quiet by default (a viewer is not a web service); refusals are worth a line,
        # a bounded number of them a minute
        if handler.get_status() >= 400:
            viewer._log.line(f"{handler.get_status()} {handler.request.method} "
                             f"{handler.request.uri[:100]} (Host {handler.request.host[:100]!r})")

    return tornado.web.Application([
        (r"/", PageHandler),
        (r"/main\.min\.js", ScriptHandler),
        (r"/ws", SceneSocket),
        (r"/favicon\.ico", NoIcon),
    ], log_function=log_request, default_handler_class=NotFound)


def serve(playback: Playback, *, port: int = 7000, open_browser: bool = False, fps: float = 30.0,
          stream=None) -> None:
    """Serve ``playback`` on 127.0.0.1 until Ctrl-C or SIGTERM, then stop cleanly.

    Prints the address to ``stream`` (default stdout). On return the port is
    closed and the server thread has ended.

    Parameters
    ----------
    playback : Playback
    port : int
        TCP port on 127.0.0.1; 0 picks a free one.
    open_browser : bool
        Also open the address in the default web browser.
    fps : float
        Animation frame rate, frames/s.

    Raises
    ------
    ViewerError
        The port is taken; the message names it.
    """
    if not isinstance(playback, Playback):
        raise VizError(f"playback: expected a Playback, got {type(playback).__name__}")
    stream = sys.stdout if stream is None else stream
    viewer = LiveViewer(port=port, fps=fps)
    in_main = threading.current_thread() is threading.main_thread()
    old_int = signal.getsignal(signal.SIGINT) if in_main else None
    old_term = signal.getsignal(signal.SIGTERM) if in_main else None
    asked = []
    try:
        if in_main:
            # Ctrl-C and SIGTERM only note the request: an exception raised at an arbitrary
            # point could land inside threading's own lock handling (Event.wait) and leave
            # a lock held, and close() would then hang on it (seen once in CI)
            def on_signal(signum, frame):
                asked.append(signum)
            signal.signal(signal.SIGINT, on_signal)
            signal.signal(signal.SIGTERM, on_signal)
        viewer.show(playback)
        print(f"skidder viewer: {viewer.url}  (127.0.0.1 only; Ctrl-C to stop)", file=stream, flush=True)
        if open_browser:
            webbrowser.open(viewer.url, new=2)
        if in_main:
            while not asked and not viewer.closed:
                time.sleep(0.1)         # a signal handler runs between sleeps, lock-free
        else:
            viewer.wait()
    except KeyboardInterrupt:           # before the handler was in place
        pass
    finally:
        if in_main:
            # A second Ctrl-C must not cut the shutdown short.
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        try:
            viewer.close()
        finally:
            if in_main:
                signal.signal(signal.SIGINT, old_int)
                signal.signal(signal.SIGTERM, old_term)
        print("skidder viewer: stopped", file=stream, flush=True)
