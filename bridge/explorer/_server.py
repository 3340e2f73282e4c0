"""The explorer's server: Bokeh on Tornado, bound to 127.0.0.1 only.

The listening socket is bound here (IPv4 loopback, nothing else) and handed to
Bokeh's Tornado application, whose websocket origin allow-list is then exactly
``127.0.0.1:PORT`` and ``localhost:PORT``; BokehJS is served by this server
(resources mode "server"), so the page needs no network. Engine checks run as
worker processes (`EngineJob`); their playback pages are served from
``/engine/<id>/playback.html`` by the same server. See docs/explorer.md.
"""

from __future__ import annotations

import errno
import shutil
import signal
import socket
import sys
import tempfile
import threading
from pathlib import Path

from skidder import analytic
from ._design import CONTROLS, KMH, ExplorerError, load_pareto, measured_terrain
from ._engine import DEFAULT_ENGINE_DURATION_S, EngineJob

__all__ = ["ExplorerApp", "serve", "HOST", "DEFAULT_PORT"]

HOST = "127.0.0.1"
DEFAULT_PORT = 5006


class ExplorerApp:
    """Everything the sessions share: the loaded set, the front, the engine jobs, the server.

    Parameters
    ----------
    params : a shipped set's name or a TOML path (as --params)
    port : TCP port on 127.0.0.1; 0 picks a free one (see `port`)
    pareto : optional optimize.json path
    terrain, speed_kmh, exposure_h : the conditions the page starts with
    engine_duration_s : analysed seconds of an engine check

    Raises
    ------
    ExplorerError, analytic.ParameterError
        The port is taken, or a bad parameter set / front file; the message names it.
    """

    def __init__(self, params: str = "table3", *, port: int = DEFAULT_PORT, pareto=None,
                 terrain: str = "forestry", speed_kmh: float = 5.0, exposure_h: float = 8.0,
                 engine_duration_s: float = DEFAULT_ENGINE_DURATION_S):
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise ExplorerError(f"--port: {port!r} must be an integer 0..65535")
        self.params = analytic.load_params(params)
        p = Path(params)
        # a shipped name stays a name; a file becomes an absolute path, so the
        # export loads wherever it is saved
        self.base = str(p.resolve()) if (p.suffix == ".toml" or p.exists() or "/" in params) else params
        self.initial_speed_mps = CONTROLS["speed_kmh"].check(float(speed_kmh)) * KMH
        if Path(terrain).suffix.lower() in (".crg", ".csv"):     # a terrain file: its spectra
            self.initial_terrain = measured_terrain(terrain, self.params,
                                                    speed_mps=self.initial_speed_mps)
        else:
            self.initial_terrain = analytic.terrain(terrain)
        self.exposure_h = CONTROLS["exposure_h"].check(float(exposure_h))
        self.engine_duration_s = float(engine_duration_s)
        self.pareto = load_pareto(pareto) if pareto is not None else None
        values = {n: getattr(self.params, n) for n in CONTROLS if hasattr(self.params, n)}
        self.controls = {n: (c.widened(values[n]) if n in values else c) for n, c in CONTROLS.items()}
        self.jobs: dict[str, EngineJob] = {}
        self._jobs_lock = threading.Lock()
        self._work = Path(tempfile.mkdtemp(prefix="skidder-explore-"))
        self._closed = False
        try:
            self._sockets = _bind(port)
        except BaseException:
            shutil.rmtree(self._work, ignore_errors=True)
            raise
        self.port = self._sockets[0].getsockname()[1]
        self._server = None

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.port}/"

    # ---- engine jobs (called from session callbacks on the server loop)
    def start_job(self, job_id: str, scenario, on_update) -> EngineJob:
        job = EngineJob(self._work / job_id, scenario, on_update)
        with self._jobs_lock:
            self.jobs[job_id] = job
        return job

    def make_document(self, doc):
        from ._app import ExplorerPage
        ExplorerPage(doc, self)

    # ---- server
    def start(self, io_loop=None):
        """Install the server on ``io_loop`` (default: the current one); does not block."""
        from bokeh.application import Application
        from bokeh.application.handlers.function import FunctionHandler
        from bokeh.server.server import BaseServer
        from bokeh.server.tornado import BokehTornado
        from bokeh.settings import settings
        from tornado.httpserver import HTTPServer
        from tornado.ioloop import IOLoop

        from skidder.viz import BoundedLog, own_hosts   # not at start-up: viz loads matplotlib

        settings.resources.set_value("server")      # BokehJS from this server, never a CDN
        io_loop = io_loop or IOLoop.current()
        hosts = sorted(own_hosts(HOST, self.port))
        # refusals and malformed messages: one line each, a bounded number a minute
        self._log = BoundedLog("skidder explore").attach(*_LIBRARY_LOGGERS)
        app = _guarded_tornado(self._log, frozenset(hosts))(
            {"/": Application(FunctionHandler(self.make_document))},
            extra_websocket_origins=hosts,
            extra_patterns=[(r"/engine/([0-9a-f]+)/playback\.html", _playback_handler(),
                             {"explorer": self, "hosts": set(hosts)})],
            absolute_url=self.url,
            # a closed tab's session (and its engine job) goes within ~10 s
            check_unused_sessions_milliseconds=2000, unused_session_lifetime_milliseconds=5000)
        http = HTTPServer(app, xheaders=False)
        http.add_sockets(self._sockets)
        self._server = BaseServer(io_loop, app, http)
        self._server.start()

    def close(self):
        """Cancel every engine job (their processes end), stop serving, remove the work folder."""
        if self._closed:
            return
        self._closed = True
        with self._jobs_lock:
            jobs = list(self.jobs.values())
        for j in jobs:
            j.cancel()
        if self._server is not None:
            self._server.stop(wait=False)
        for s in self._sockets:
            s.close()
        if getattr(self, "_log", None) is not None:
            self._log.detach()
        shutil.rmtree(self._work, ignore_errors=True)


def _bind(port: int):
    import tornado.netutil
    try:
        return tornado.netutil.bind_sockets(port, address=HOST, family=socket.AF_INET)
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            raise ExplorerError(f"--port: {port} on {HOST} is already in use; choose another with "
                                "--port N, or --port 0 for any free one") from None
        raise ExplorerError(f"--port: {port} on {HOST} cannot be bound: {exc.strerror}") from None


# the loggers through which tornado and Bokeh report refused or malformed requests
_LIBRARY_LOGGERS = ("tornado.access", "tornado.application", "tornado.general",
                    "bokeh.server.views.ws", "bokeh.server.protocol_handler", "bokeh.server.tornado")


def _guarded_tornado(log, hosts: frozenset):
    """BokehTornado answering only its own Host, with a websocket handler that closes
    a session on its first malformed message (one log line, no traceback)."""
    import tornado.web
    from bokeh.server.tornado import BokehTornado
    from bokeh.server.views.ws import WSHandler

    class Refused(tornado.web.RequestHandler):
        def initialize(self, status_code):
            self.status_code = status_code

        def prepare(self):
            log.line(f"refused {self.request.method} {self.request.uri[:100]!r}: Host "
                     f"{self.request.host[:100]!r} is not this server's ({', '.join(sorted(hosts))})")
            raise tornado.web.HTTPError(self.status_code)

        def log_exception(self, *args):
            pass                                 # the line above said it

    class StrictWS(WSHandler):
        _refused = False

        def _refuse(self, why: str) -> None:
            if not self._refused:
                self._refused = True
                log.line(f"websocket session closed: {why}", kind="session")
                self.close(1008, "malformed message")      # policy violation

        def open(self):
            try:
                super().open()
            except Exception as exc:            # noqa: BLE001 - a refused handshake, said once
                self._refuse(f"handshake refused ({type(exc).__name__}: {exc})")

        async def on_message(self, fragment):
            if self._refused:
                return None                     # frames after the refusal are dropped unread
            if self.receiver is None or self.connection is None:
                return self._refuse("a message before the session opened")
            try:
                message = await self.receiver.consume(fragment)
            except Exception as exc:            # noqa: BLE001 - any malformed message closes it
                return self._refuse(f"malformed message ({type(exc).__name__}: {exc})")
            if message is None:
                return None                     # more fragments to come
            try:
                work = await self.handler.handle(message, self.connection)
                if work:
                    await self._schedule(work)
            except Exception as exc:            # noqa: BLE001
                return self._refuse(f"message {message.msgtype!r} not handled "
                                    f"({type(exc).__name__}: {exc})")
            return None

        def _protocol_error(self, message):
            self._refuse(f"protocol error: {message}")

        def _internal_error(self, message):
            self._refuse(f"error: {message}")

    class Guarded(BokehTornado):
        def find_handler(self, request, **kwargs):
            # a page elsewhere cannot reach the server by DNS rebinding: it sends its own Host
            if request.host.lower() not in hosts:
                return self.get_handler_delegate(request, Refused, {"status_code": 403})
            delegate = super().find_handler(request, **kwargs)
            if getattr(delegate, "handler_class", None) is WSHandler:
                delegate.handler_class = StrictWS
            return delegate

    return Guarded


def _playback_handler():
    import tornado.web

    class PlaybackHandler(tornado.web.RequestHandler):
        """An engine check's playback.html (self-contained: meshcat's JS inlined)."""

        def initialize(self, explorer, hosts):
            self.explorer, self.hosts = explorer, hosts

        def prepare(self):
            # a page elsewhere cannot reach the server by DNS rebinding
            if self.request.host not in self.hosts:
                raise tornado.web.HTTPError(403)

        def get(self, job_id):
            job = self.explorer.jobs.get(job_id)
            if job is None or not job.playback_path.is_file():
                raise tornado.web.HTTPError(404)
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.write(job.playback_path.read_bytes())

    return PlaybackHandler


def serve(params: str = "table3", *, port: int = DEFAULT_PORT, pareto=None, stream=None,
          open_browser: bool = False, **kw) -> None:
    """Serve the explorer until Ctrl-C or SIGTERM, then stop cleanly (engine jobs included).

    Prints the address to ``stream`` (default stdout) once listening.
    """
    from tornado.ioloop import IOLoop

    stream = sys.stdout if stream is None else stream
    explorer = ExplorerApp(params, port=port, pareto=pareto, **kw)
    loop = IOLoop.current()
    in_main = threading.current_thread() is threading.main_thread()
    old = {}

    def stop(*_):
        loop.add_callback_from_signal(loop.stop)

    try:
        explorer.start(loop)
        if in_main:
            for sig in (signal.SIGINT, signal.SIGTERM):
                old[sig] = signal.signal(sig, stop)
        print(f"skidder explore: {explorer.url}  (127.0.0.1 only; Ctrl-C to stop)", file=stream,
              flush=True)
        if open_browser:
            import webbrowser
            webbrowser.open(explorer.url, new=2)
        loop.start()
    finally:
        if in_main:
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, signal.SIG_IGN)     # a second Ctrl-C must not cut it short
        try:
            explorer.close()
        finally:
            for sig, h in old.items():
                signal.signal(sig, h)
        print("skidder explore: stopped", file=stream, flush=True)
