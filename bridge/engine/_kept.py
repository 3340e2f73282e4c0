"""The windows of a long run kept at full rate past its record: a passage's columns
(`RecordWindow`), from where its front sphere reaches x_lo to where its rear one leaves
x_hi (docs/obstacles.md, 'Long runs: the passages' windows')."""

from __future__ import annotations

import numpy as np

from ._flights import FLIGHT_MIN_STEPS, _flights
from ._model import EngineError
from ._result import WINDOW_COORDS, WINDOW_SENSORS, RecordWindow

__all__: list[str] = []


class _KeptWindows:
    """A run's kept windows: `push` each chunk, `results` at the end.

    windows_x: (x_lo, x_hi) pairs, m; sensors: the model's sensor table
    (`EngineModel.sensors`); cols: the run's `_layout._Columns`; i_angle: the columns of
    theta_s, phi_s in q; path: the traversed path of wheel centres (`_Ground.path`);
    V, dt: speed, m/s, and step, s; bonded: whether the run's tires are bonded.
    """

    def __init__(self, windows_x, sensors, cols, i_angle, path, V: float, dt: float,
                 bonded: bool):
        self.sensors, self.cols, self.i_angle, self.path = sensors, cols, i_angle, path
        self.V, self.dt, self.bonded = V, dt, bonded
        self.windows = self._windows(windows_x)

    def __bool__(self) -> bool:
        return bool(self.windows)

    def _windows(self, windows_x) -> list[dict]:
        """The windows kept at full rate (`RecordWindow`), each (x_lo, x_hi), m: the steps
        from the first whose front sphere centre is at x_lo or past it, while the rear
        one is not past x_hi (contiguous: the wheels move forward). Their buffers are
        made when a window starts, for its way at the speed (5 % spare), grown if the
        vehicle is slower."""
        out = []
        for k, w in enumerate(windows_x):
            lo, hi = (float(v) for v in w)
            if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
                raise EngineError(f"windows_x_m[{k}]: {w!r}; expected (x_lo, x_hi) m with x_lo < x_hi")
            out.append({"lo": lo, "hi": hi, "s0": None, "n": 0, "closed": False, "buf": None})
        missing = [name for name in WINDOW_SENSORS if out and name not in self.sensors]
        if missing:
            raise EngineError(f"windows_x_m: the model has no {missing[0]!r} sensor to keep")
        return out

    def _window_buffers(self, n: int) -> dict:
        return {"qacc": np.empty((n, len(WINDOW_COORDS))), "x": np.empty((n, 4)), "path": np.empty((n, 4)),
                "F": np.empty((n, 4)), **{name: np.empty(n) for name in WINDOW_SENSORS}}

    def push(self, i0: int, qacc, sens, centre, F) -> None:
        """A chunk's steps from i0 into the kept windows it meets (the record's gravity
        removal and traversed path, for the window's rows only)."""
        x = centre[:, :, 0]
        front, rear = x.max(axis=1), x.min(axis=1)
        for w in self.windows:
            if w["closed"]:
                continue
            a = 0
            if w["s0"] is None:
                past = np.flatnonzero(front >= w["lo"])
                if not past.size:
                    continue
                a = int(past[0])
                w["s0"] = i0 + a
                way = w["hi"] - w["lo"] + float(front[a] - rear[a])
                w["buf"] = self._window_buffers(int(1.05 * way / (self.V * self.dt)) + 16)
            out = np.flatnonzero(rear[a:] > w["hi"])
            b = a + int(out[0]) if out.size else qacc.shape[0]
            w["closed"] = bool(out.size)
            if a >= b:
                continue
            n0, n1 = w["n"], w["n"] + b - a
            buf = w["buf"]
            if n1 > buf["F"].shape[0]:          # slower than the speed: room for as much again
                buf = w["buf"] = {k: np.concatenate([v[:n0], np.empty((max(n1, 2 * n0) - n0,)
                                                                     + v.shape[1:])])
                                  for k, v in buf.items()}
            phys = sens[a:b, :self.cols.nphys].copy()
            self.cols.remove_gravity(phys, sens[a:b])
            for name in WINDOW_SENSORS:
                buf[name][n0:n1] = phys[:, self.sensors[name][0]]
            buf["qacc"][n0:n1] = qacc[a:b][:, list(self.i_angle)]     # WINDOW_COORDS
            buf["x"][n0:n1] = x[a:b]
            buf["path"][n0:n1] = self.path(x[a:b], centre[a:b, :, 1])
            buf["F"][n0:n1] = F[a:b]
            w["n"] = n1

    def _result(self, w: dict) -> RecordWindow:
        n = w["n"]
        buf = w["buf"] or self._window_buffers(0)
        F = buf["F"][:n]
        s0 = 0 if w["s0"] is None else w["s0"]
        # contact lost as the record's (flights of >= FLIGHT_MIN_STEPS): decided on the
        # window's own steps, the same as the whole run's but where a flight meets the
        # window's ends (inside its pad)
        lost = (_flights(F <= 0.0, FLIGHT_MIN_STEPS) if not self.bonded and n
                else np.zeros(F.shape, dtype=bool))
        return RecordWindow(first_step=s0, time_s=(s0 + np.arange(n)) * self.dt,
                            dt_s=self.dt, qacc=buf["qacc"][:n],
                            sensors={name: buf[name][:n] for name in WINDOW_SENSORS},
                            wheel_x_m=buf["x"][:n], wheel_path_m=buf["path"][:n],
                            tire_force_n=F, contact_lost=lost)

    def results(self) -> tuple:
        """The `RecordWindow` of each window, in the order given."""
        return tuple(self._result(w) for w in self.windows)
