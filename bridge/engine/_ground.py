"""The ground under the wheels during a run: the bonded ground schedule (docs/engine.md,
'Tire modes')."""

from __future__ import annotations

import numpy as np

from ._model import GROUND_FOLLOW_HZ, EngineError

__all__ = ["ground_schedule"]


def ground_schedule(em: "EngineModel", z0_m: np.ndarray, dt_s: float) -> np.ndarray:
    """Bonded mode: the control that moves each ground point along its path, m/s².

    z0_m : (n + 1, 4) ground elevation under wheels 1-4 at t_k = k dt (k = 0..n),
    with z0_m[0] the design pose's (the point starts at rest). Returns ctrl (n, 4):
    ctrl_k = (z0_{k+1} - 2 z0_k + z0_{k-1}) / dt² + w_f² z0_k. The actuator's force is
    A ctrl + support - A w_f² z (A = ``ground_mass_kg``, the slide's inertia; the
    gain carries A because MuJoCo rejects controls above 1e10), so the slide's
    acceleration is the path's second difference plus w_f² (z0 - z); MuJoCo's
    update v' = v + dt a, z' = z + dt v' then puts the point on z0_k at every
    step, exactly up to the tire forces / (A w_f²) (< 1e-7 m).
    """
    if em.tires != "bonded":
        raise EngineError(f"tires: {em.tires!r}; a ground schedule is for 'bonded' models")
    z = np.asarray(z0_m, dtype=float)
    if z.ndim != 2 or z.shape[1] != 4 or z.shape[0] < 2:
        raise EngineError(f"z0_m: shape {z.shape}, expected (n + 1, 4) with n >= 1")
    prev = np.vstack([z[:1], z[:-2]])            # z0_{-1} = z0_0: at rest at t = 0
    acc = (z[1:] - 2 * z[:-1] + prev) / dt_s**2
    w = 2 * np.pi * GROUND_FOLLOW_HZ
    return acc + w * w * z[:-1]
