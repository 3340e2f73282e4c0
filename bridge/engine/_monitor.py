"""Telling numerical failure from honest motion while a run goes, and saying which.

NaN, a stopped rollout, energy growth past ENERGY_LIMIT and a wheel off its track
ribbon stop the run (EngineError, with the state and a remedy); the peak pitch and
roll, the first tip-over past the static stability angles and the peak energy are
findings (docs/engine.md, 'Envelope'; DESIGN.md: a large pitch is a finding).
"""

from __future__ import annotations

import numpy as np

from skidder import analytic

from ._model import EngineError

__all__ = ["ENERGY_LIMIT"]

# Numerical failure, told from honest motion by energy: the vehicle's energy in q,
# E = 1/2 qdot' M qdot + 1/2 q' K q (the linear model's M, K), against what the
# ground and gravity can put in, E_ref = m (g (H + terrain span) + V²/2): dropping
# the whole vehicle from its cg height off the highest point, or throwing it up at
# the travel speed. A blow-up grows exponentially through any multiple of it;
# the roughest honest runs of the envelope reach < 2 E_ref (docs/engine.md, 'Envelope').
ENERGY_LIMIT = 100.0


class _Monitor:
    """The checks and peaks of one run, chunk by chunk.

    E_ref: the energy scale, J; E_peak: max E / E_ref so far; peak (2,): max |theta_s|,
    |phi_s|, rad; rollover: None or the first tip-over; last_q: q of the last processed
    step (error messages).
    """

    def __init__(self, em, hf, V: float, dt: float, ymax: float, track_y: np.ndarray,
                 disc: bool, *, linear=None):
        self.dt, self.V, self.ymax, self.track_y = dt, V, ymax, track_y
        # over an obstacle with point tires the remedy names the disc first
        self.obstacles = bool(hf.obstacles) and not disc
        # the energy scale for telling a blow-up from honest motion (ENERGY_LIMIT)
        p = em.params
        lin = linear
        if lin is None:
            lin = analytic.model13(p) if em.vehicle == "13dof" else analytic.model3(p)
        elif tuple(lin.coords) != tuple(em.coords) or lin.params != p:
            raise EngineError(f"linear: a model of {lin.params.name!r} over {len(lin.coords)} "
                              f"coordinates; expected the engine's own ({p.name!r}, "
                              f"{len(em.coords)} coordinates)")
        self.coords = tuple(em.coords)
        self.Mq, self.Kq = np.asarray(lin.M, float), np.asarray(lin.K, float)
        # E from Cholesky factors, M = L L': qd' M qd = |qd L|^2, one square-and-sum pass
        # for both terms (1/4 less than two products and two einsums); K only positive
        # semi-definite (a free coordinate) keeps the products
        try:
            self.E_factors = (np.linalg.cholesky(self.Mq), np.linalg.cholesky(self.Kq))
        except np.linalg.LinAlgError:
            self.E_factors = None
        mass = float(np.sum(np.diag(lin.M)[[self.coords.index(c) for c in self.coords
                                            if c.startswith("z")]]))
        H = p.R + p.h1 + p.h
        lo, hi = hf.elevation_range()       # the whole grid's (a windowed terrain's too)
        span = hi - lo
        self.E_ref = mass * (9.81 * (H + span) + 0.5 * self.V ** 2)
        self.E_peak = 0.0
        ith = self.coords.index("theta_s")
        iph = self.coords.index("phi_s")
        self.i_angle = (ith, iph)
        self.tip = {"roll": np.arctan2(p.T, H), "pitch_down": np.arctan2(p.WB1, H),
                    "pitch_up": np.arctan2(p.WB2, H)}
        self.peak = np.zeros(2)
        self.rollover = None
        self.last_q = None

    def check_state(self, i0: int, nstep: int, state: np.ndarray) -> None:
        """A chunk's states (nstep, nstate) are finite and advance by dt a step."""
        i1 = i0 + nstep
        dt = self.dt
        if not np.isfinite(state.sum()):     # NaN and inf propagate; sensors follow the state
            bad = int(np.argmax(~np.isfinite(state).all(axis=1)))
            raise self._diverged(i0, bad, " (NaN)")
        # MuJoCo stops (or resets) a rollout on bad accelerations: time no longer advances
        # by dt a step, so the last row's time tells; the whole column only finds where
        if abs(state[-1, 0] - i1 * dt) > 0.5 * dt:
            late = np.abs(state[:, 0] - (i0 + 1 + np.arange(nstep)) * dt) > 0.5 * dt
            raise self._diverged(i0, int(np.argmax(late)),
                                 " (MuJoCo stopped the rollout: bad accelerations)")

    def _diverged(self, i0, bad, why):
        last = self._state_text(self.last_q) if self.last_q is not None else "the initial one"
        return EngineError(
            f"engine: diverged{why} near t = {(i0 + bad) * self.dt:.3f} s; last "
            f"{'finite ' if 'NaN' in why else ''}state {last} (m, rad). {self._remedy()}")

    def _remedy(self) -> str:
        """What to try after a divergence: over an obstacle with point tires, the disc first
        (a 3 cm sphere struck by a log's face diverges at any step, docs/obstacles.md)."""
        dt = f"a smaller time step (--dt-s / timestep_s {self.dt / 2:g}) or a finer terrain grid"
        if self.obstacles:
            return (f"Over an obstacle, point tires meet faces taller than their sphere: try "
                    f"disc tires (--tire-shape disc, docs/obstacles.md), then {dt}")
        return f"Try {dt}"

    def _state_text(self, q) -> str:
        top = np.argsort(-np.abs(q))[:4]
        return ", ".join(f"{self.coords[j]} = {q[j]:.3g}" for j in top)

    def check_motion(self, i0, q, qd, centre):
        """A chunk's q, qdot (nstep, n_q) and sphere centres (nstep, 4, 3): energy, tip-over, track."""
        # cheap reductions on every step; the step itself is looked for only past a limit
        if self.E_factors is not None:
            nq = q.shape[1]
            y = np.empty((q.shape[0], 2 * nq))
            np.matmul(qd, self.E_factors[0], out=y[:, :nq])
            np.matmul(q, self.E_factors[1], out=y[:, nq:])
            E = 0.5 * np.einsum("ij,ij->i", y, y)
        else:    # row sums by einsum: numpy's sum along a 13-wide axis costs twice as much
            E = 0.5 * (np.einsum("ij,ij->i", qd @ self.Mq, qd) + np.einsum("ij,ij->i", q @ self.Kq, q))
        self.E_peak = max(self.E_peak, float(E.max()) / self.E_ref)
        if self.E_peak > ENERGY_LIMIT:
            ratio = E / self.E_ref
            j = int(np.argmax(ratio > ENERGY_LIMIT))
            t = (i0 + j) * self.dt
            raise EngineError(
                f"engine: diverged near t = {t:.3f} s: the vehicle's energy {E[j]:.3g} J is "
                f"{ratio[j]:.3g} x what gravity and the ground can supply ({self.E_ref:.3g} J; "
                f"limit {ENERGY_LIMIT:g} x): numerical, not physical; state {self._state_text(q[j])}"
                f" (m, rad). {self._remedy()}")
        th, ph = q[:, self.i_angle[0]], q[:, self.i_angle[1]]
        th_hi, th_lo, ph_hi, ph_lo = th.max(), th.min(), ph.max(), ph.min()
        self.peak = np.maximum(self.peak, [max(th_hi, -th_lo), max(ph_hi, -ph_lo)])
        if self.rollover is None:
            for axis, x, top, lim in (("roll", ph, max(ph_hi, -ph_lo), self.tip["roll"]),
                                      ("pitch_down", th, th_hi, self.tip["pitch_down"]),
                                      ("pitch_up", th, -th_lo, self.tip["pitch_up"])):
                if top <= lim:
                    continue
                x = np.abs(x) if axis == "roll" else (-x if axis == "pitch_up" else x)
                j = int(np.argmax(x > lim))
                if self.rollover is None or i0 + j < self.rollover["step"]:
                    self.rollover = {"axis": axis, "step": int(i0 + j),
                                     "time_s": float((i0 + j) * self.dt),
                                     "angle_rad": float(x[j]), "limit_rad": float(lim)}
        dev = centre[:, :, 1] - self.track_y
        if dev.max() > self.ymax or dev.min() < -self.ymax:
            off = np.abs(dev).max(axis=1)
            j = int(np.argmax(off > self.ymax))
            raise EngineError(f"engine: a wheel left its track ribbon near t = "
                              f"{(i0 + j) * self.dt:.1f} s (lateral offset {off[j]:.3f} m, "
                              f"ribbon half-width {self.ymax:.3f} m): the vehicle left the terrain")
