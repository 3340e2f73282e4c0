"""The engine check in the background: a worker process per run, with progress and cancel.

`EngineJob` starts ``python -m <package>._worker JOB_DIR`` (see _worker.py), reads
its progress lines on a thread and hands each state to a callback. `cancel`
sends SIGTERM, then SIGKILL after CANCEL_GRACE_S, and waits: when it returns no
process of the job is left. The worker also exits when the explorer's end of
its stdin pipe closes, so even an explorer killed with SIGKILL leaves none.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["EngineJob", "EngineState", "DEFAULT_ENGINE_DURATION_S", "CANCEL_GRACE_S"]

#: Analysed seconds of the check: 7 Welch segments of 8 s at 75 % overlap give
#: nu ~ 27 (95 % band about x0.6-x1.8): enough to see a gross disagreement or
#: lift-off, in about 10 s of wall time; `skidder rollout` gives the 300 s verdict.
DEFAULT_ENGINE_DURATION_S = 32.0
CANCEL_GRACE_S = 2.0


@dataclass
class EngineState:
    """What the page shows: phase ("starting", "terrain", "build", "rollout",
    "compare", "playback", "done", "failed", "cancelled"), fraction 0..1, error
    text, and the result (result.json's content) once done."""

    phase: str = "starting"
    fraction: float = 0.0
    error: str | None = None
    result: dict | None = None
    errors: dict = field(default_factory=dict)

    @property
    def finished(self) -> bool:
        return self.phase in ("done", "failed", "cancelled")


class EngineJob:
    """One engine check of a design, running in its own process.

    Parameters
    ----------
    job_dir : folder for scenario.json, result.json, playback.html (created)
    scenario : the `skidder.bridge.scenario.Scenario` to run (`engine_scenario` of a
        design): every parameter value, the terrain, speed, duration, seed, record
    on_update : called with an EngineState from the reader thread on every change
    """

    def __init__(self, job_dir: Path, scenario, on_update):
        self.dir = Path(job_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        (self.dir / "scenario.json").write_text(scenario.to_json(), encoding="utf-8")
        self.state = EngineState()
        self._on_update = on_update
        self._cancelled = False
        module = __name__.rsplit(".", 1)[0] + "._worker"   # the same installed package
        self._stderr = open(self.dir / "worker.log", "wb")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", module, str(self.dir)], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=self._stderr, cwd=str(self.dir))
        self._reader = threading.Thread(target=self._read, daemon=True,
                                        name=f"skidder-engine-{self.proc.pid}")
        self._reader.start()

    @property
    def playback_path(self) -> Path:
        return self.dir / "playback.html"

    def _set(self, **kw):
        for k, v in kw.items():
            setattr(self.state, k, v)
        self._on_update(EngineState(**vars(self.state)))

    def _read(self):
        for line in self.proc.stdout:
            try:
                msg = json.loads(line)
            except ValueError:
                continue
            phase = msg.get("phase")
            if phase == "done":
                result = json.loads((self.dir / "result.json").read_text())
                self._set(phase="done", fraction=1.0, result=result, errors=msg.get("errors", {}))
            elif phase == "failed":
                self._set(phase="failed", error=msg.get("error"))
            elif phase:
                self._set(phase=phase, fraction=float(msg.get("fraction", self.state.fraction)))
        self.proc.wait()
        if self._cancelled:
            self._set(phase="cancelled")
        elif not self.state.finished:
            self._set(phase="failed", error=f"the engine process ended with code {self.proc.returncode}"
                      f" (see {self.dir / 'worker.log'})")
        self._stderr.close()

    def cancel(self) -> None:
        """Stop the run; on return its process has ended. Idempotent."""
        if self.proc.poll() is None:
            self._cancelled = True
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(CANCEL_GRACE_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        self._reader.join(CANCEL_GRACE_S)

    def wait(self, timeout_s: float | None = None) -> EngineState:
        """Block until the run ends (tests, scripts)."""
        self.proc.wait(timeout_s)
        self._reader.join(timeout_s)
        return self.state
