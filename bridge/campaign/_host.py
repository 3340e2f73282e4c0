"""The embedded cluster, hosted in a process session of its own.

A terminal's Ctrl-C goes to its whole foreground process group. Worker processes in
that group get it too, and one still importing (before any code of ours can ignore
it) prints its own KeyboardInterrupt traceback over the campaign's one line. So the
embedded `local_cluster` runs in a child process started in a new session: the
Ctrl-C reaches the campaign alone, which then closes the cluster itself. The child
prints its scheduler address on stdout and lives while its stdin stays open: when
the campaign closes the pipe, or dies (even by SIGKILL), the cluster shuts down, so
no worker or scheduler process outlives the campaign.
"""

from __future__ import annotations

import os
import selectors
import signal
import subprocess
import sys
import tempfile
import time

from skidder.analytic import quoted

from ._spec import CampaignError

__all__ = ["HostedCluster", "HOST_START_S"]

HOST_START_S = 120.0    # the cluster's start-up (imports, scheduler, workers), generous
_CLOSE_S = 5.0          # the host's own cluster.close, then its session is ended


class HostedCluster:
    """`local_cluster` (``n_workers``) in a child process of its own session.

    ``scheduler_address`` is its scheduler's ``tcp://127.0.0.1:PORT``; `close` ends it
    (also on ``with`` exit). Raises `CampaignError` if the host fails to start, with
    the last line it printed."""

    def __init__(self, n_workers: int):
        self._err = tempfile.TemporaryFile(mode="w+")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "skidder.bridge.campaign._host", str(int(n_workers))],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._err, text=True,
            start_new_session=True)
        try:
            self.scheduler_address = self._read_address()
        except BaseException:
            self.close()
            raise

    def _read_address(self) -> str:
        sel = selectors.DefaultSelector()
        sel.register(self.proc.stdout, selectors.EVENT_READ)
        deadline = time.monotonic() + HOST_START_S
        while time.monotonic() < deadline:
            if sel.select(timeout=0.2):
                line = self.proc.stdout.readline().strip()
                if line.startswith("tcp://"):
                    return line
                break                       # EOF or garbage: the host failed
            if self.proc.poll() is not None:
                break
        self._err.seek(0)
        last = ([x for x in self._err.read().splitlines() if x.strip()] or ["(nothing)"])[-1]
        raise CampaignError(f"workers: the embedded cluster did not start within "
                            f"{HOST_START_S:g} s; it said {quoted(last)}")

    def close(self, timeout: float = _CLOSE_S + 2.0) -> None:
        p = self.proc
        if p.poll() is None:
            try:
                p.stdin.close()             # the host's signal to close its cluster
            except OSError:
                pass
            try:
                p.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                pass
        if p.poll() is None or _session_alive(p.pid):
            for sig in (signal.SIGTERM, signal.SIGKILL):
                try:
                    os.killpg(p.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    p.wait(timeout=2.0)
                except subprocess.TimeoutExpired:
                    continue
                if not _session_alive(p.pid):
                    break
        self._err.close()

    def __enter__(self) -> "HostedCluster":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _session_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    return True


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    # the host's session has no terminal; a stray SIGINT (e.g. kill -INT) is the
    # campaign's business, not ours
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from ._runner import local_cluster
    cluster = local_cluster(int(argv[0]))
    print(cluster.scheduler_address, flush=True)
    try:
        sys.stdin.read()                    # until the campaign closes the pipe, or dies
    finally:
        try:
            cluster.close(timeout=_CLOSE_S)
        except Exception:
            pass
        # whatever the close left (a worker inside a rollout cannot stop at once) ends
        # with the session this host leads, the host last
        os.killpg(os.getpgid(0), signal.SIGKILL)
    return 0


if __name__ == "__main__":
    sys.exit(main())
