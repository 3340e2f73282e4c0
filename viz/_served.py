"""What a page served on 127.0.0.1 refuses, and a log that a flood cannot grow.

Both servers (the viewer here, the explorer in skidder.bridge.explorer) answer only
requests whose ``Host`` is their own address, ``127.0.0.1:PORT`` or ``localhost:PORT``:
a page elsewhere that rebinds its DNS name to 127.0.0.1 sends its own name as Host and
is refused, so it cannot read the page or open a session. Refusals and malformed
messages are logged one line each, at most `BoundedLog.max_lines` per window; past that
one line says how many were left out.
"""

from __future__ import annotations

import logging
import sys
import threading
import time

__all__ = ["own_hosts", "BoundedLog"]


def own_hosts(host: str, port: int) -> frozenset[str]:
    """The Host header values a server on ``host``:``port`` answers (lower case)."""
    return frozenset({f"{host}:{port}", f"localhost:{port}"})


class BoundedLog:
    """One-line log records, at most ``max_lines`` per ``window_s``, to ``stream``.

    Also a `logging.Filter`: attached to a library's loggers (tornado's, Bokeh's), it
    lets their records through under the same budget and drops the traceback they
    would attach (a flood of malformed frames was logged as one traceback each).
    """

    def __init__(self, prefix: str, *, max_lines: int = 20, window_s: float = 60.0, stream=None):
        self.prefix, self.max_lines, self.window_s = prefix, int(max_lines), float(window_s)
        self.stream = stream
        self._lock = threading.Lock()
        # one budget per kind of line: a flood of refused requests must not hide the line
        # that says a session was closed. kind -> [window start, lines used, lines dropped]
        self._budget: dict[str, list] = {}
        self._filtered: list[logging.Logger] = []

    def _admit(self, kind: str) -> tuple[bool, int]:
        """(whether a line may go out, lines of its kind dropped since the last that went)."""
        with self._lock:
            now = time.monotonic()
            b = self._budget.setdefault(kind, [now, 0, 0])
            if now - b[0] >= self.window_s:
                b[0], b[1] = now, 0
            if b[1] >= self.max_lines:
                b[2] += 1
                return False, 0
            b[1] += 1
            dropped, b[2] = b[2], 0
            return True, dropped

    def line(self, text: str, kind: str = "refused") -> None:
        ok, dropped = self._admit(kind)
        if not ok:
            return
        stream = self.stream or sys.stderr
        if dropped:
            print(f"{self.prefix}: {dropped} more like the above not logged", file=stream)
        print(f"{self.prefix}: {_one_line(text)}", file=stream, flush=True)

    # ---- as a logging.Filter
    def filter(self, record: logging.LogRecord) -> bool:
        ok, dropped = self._admit(record.name)
        if not ok:
            return False
        msg = _one_line(record.getMessage())
        if dropped:
            msg = f"({dropped} more like the above not logged) {msg}"
        record.msg, record.args = msg, None
        record.exc_info = record.exc_text = record.stack_info = None
        return True

    def attach(self, *logger_names: str) -> "BoundedLog":
        for name in logger_names:
            lg = logging.getLogger(name)
            lg.addFilter(self)
            self._filtered.append(lg)
        return self

    def detach(self) -> None:
        for lg in self._filtered:
            lg.removeFilter(self)
        self._filtered.clear()


def _one_line(text, limit: int = 300) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit] + f"... ({len(text) - limit} more characters)"
