"""The design pose as the equilibrium under gravity: spring rest values and preloads.

docs/engine.md, 'Elements' (preloads) and 'Tire modes' (the bonded ground support).
Each function takes the spec and its compiled model and writes the rest values into
the spec; the builds they start from (the flat-ground or the linear-element model)
are made by `build` and passed in.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ._coords import _tendon_matrix, _tire_dofs, _vehicle_dofs, elastic_matrices
from ._model import TIRE_BODIES, _r6, _v6

__all__: list[str] = []


def _preload(spec, m, tires="contact"):
    """Spring rest values so that the design pose is the equilibrium under gravity.

    The rest configuration x is where the linear structure would be unloaded:
    K_vv x_v = gravity's generalised force on the vehicle joints (tire bodies held),
    i.e. the preloads are those gravity puts into the linear structure. Each tire
    body then sinks into the ground until its contact force balances tire spring,
    own weight (s0, about 1 mm); bonded ground points have no contact and stay at
    the surface (s0 = 0). Returns qpos_design, the static tire
    spring forces (N) and the tire tendon lengths at the design pose (m).
    """
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    Kel, _ = elastic_matrices(m)
    veh, tir = _vehicle_dofs(m), _tire_dofs(m)
    gvec = d.qfrc_bias.copy()                       # gravity at qvel = 0
    x = np.zeros(m.nv)
    x[veh] = np.linalg.solve(Kel[np.ix_(veh, veh)], gvec[veh])
    x = np.array(_v6(x))
    Jt = _tendon_matrix(m)
    joints = {spec.joint(m.joint(m.dof_jntid[j]).name): j for j in veh}
    for jspec, j in joints.items():
        jspec.springref = float(x[j])
    tendon_rest = Jt @ x                            # tire bodies at 0 for now
    ks = m.tendon_stiffness[:, 0] if m.tendon_stiffness.ndim == 2 else m.tendon_stiffness
    tire_t = [m.tendon(f"tire{i}").id for i in range(1, 5)]
    # compression at the design pose, N: the rest configuration lies above the design one
    tire_static = ks[tire_t] * tendon_rest[tire_t]
    # solve the tire-body sinkage s0 with the tendon force held (rest length shifts with s0)
    for t in range(m.ntendon):
        m.tendon_lengthspring[t] = tendon_rest[t]
    m.qpos_spring[:] = m.qpos0
    for j in veh:
        m.qpos_spring[m.jnt_qposadr[m.dof_jntid[j]]] = x[j]
    s0 = np.full(4, -1e-4) if tires == "contact" else np.zeros(4)
    for it in range(3 if tires == "contact" else 0):      # the contact is linear in depth (constant impedance): secant converges
        acc = []
        for trial in (s0 - 1e-5, s0):
            _set_tires(m, d, tir, tire_t, tendon_rest, trial)
            mujoco.mj_forward(m, d)
            acc.append(d.qacc[tir].copy())
        slope = (acc[1] - acc[0]) / 1e-5
        s0 = s0 - acc[1] / slope
    s0 = np.array(_v6(s0))
    qpos = np.zeros(m.nq)
    qpos[[m.jnt_qposadr[m.dof_jntid[j]] for j in tir]] = s0
    for k, t in enumerate(tire_t):
        tendon_rest[t] -= s0[k]        # coefficient -1 on the tire slide
    for t in range(m.ntendon):
        L = _r6(tendon_rest[t])
        spec.tendon(m.tendon(t).name).springlength = [L, L]
    defl = Jt[tire_t] @ qpos[:m.nv] if m.nq == m.nv else None
    return qpos, tire_static, np.array(_v6(defl))


def _preload_geometric(spec, m, ref, p):
    """Geometric elements: the linear model's equilibrium, the tire springs moved into slides.

    The vehicle joints' rest values and the bushing / lateral tendons are the linear
    contact model's; each tire slide starts at that model's sinkage s0 (the design pose
    has zero vehicle angles, so the body's z is the world's) and its spring rest value is
    s0 - F_static / K_T, so the slide pushes the wheel down with the static tire load and
    the frame or axle up with it, at the same point as the linear tendon did. ``ref`` is
    that linear contact model on flat ground (`build`).
    """
    rm = ref.model
    qpos = np.zeros(m.nq)
    for j in range(rm.njnt):
        name = rm.joint(j).name
        qpos[m.joint(name).qposadr[0]] = ref.qpos_design[rm.jnt_qposadr[j]]
        if not name.startswith("tire"):
            spec.joint(name).springref = float(rm.qpos_spring[rm.jnt_qposadr[j]])
    # the design-pose force of each linear tendon: kept by the tendon (bush4s_t) or by the
    # site spring that replaces it (bush4s_z, bush4s_y, tire*_y): b0 = F0 + k L_design
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    rd = mujoco.MjData(rm)
    rd.qpos[:] = ref.qpos_design
    mujoco.mj_forward(rm, rd)
    names = {m.actuator(a).name: a for a in range(m.nu)}
    for t in range(rm.ntendon):
        name = rm.tendon(t).name
        if name in ("tire1", "tire2", "tire3", "tire4"):
            continue
        L = float(rm.tendon_lengthspring[t, 0])
        if name in names:
            ks = rm.tendon_stiffness
            k = float(ks[t, 0] if ks.ndim == 2 else ks[t])
            F0 = -k * (float(rd.ten_length[t]) - L)
            spec.actuator(name).biasprm[0] = F0 + k * float(d.actuator_length[names[name]])
        else:
            spec.tendon(name).springlength = [L, L]
    defl = np.zeros(4)
    for i, name in enumerate(TIRE_BODIES):
        s0 = float(qpos[m.joint(f"{name}_z").qposadr[0]])
        spec.joint(f"{name}_z").springref = s0 - float(ref.tire_static_n[i]) / p.KT
        defl[i] = -s0
    return qpos, ref.tire_static_n, defl


def _preload_from_flat(spec, m, flat, hf):
    """Rest values from the flat-ground model; tire bodies at the terrain under them.

    The design pose (vehicle joints) is the flat-ground equilibrium; each tire
    body starts at its flat sinkage plus the grid's bilinear height at its (x, y).
    The vehicle is exactly at equilibrium where the terrain under the wheels at
    x = 0 is level at z = 0 (a lead-in); otherwise it starts with that offset. ``flat`` is
    this model built on flat ground (`build`).
    """
    for j in range(flat.model.njnt):
        name = flat.model.joint(j).name
        spec.joint(name).springref = float(flat.model.qpos_spring[flat.model.jnt_qposadr[j]])
    for t in range(flat.model.ntendon):
        name = flat.model.tendon(t).name
        L = float(flat.model.tendon_lengthspring[t, 0])
        spec.tendon(name).springlength = [L, L]
    for a in range(flat.model.nu):       # geometric site springs: their preload
        if flat.model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_SITE:
            spec.actuator(flat.model.actuator(a).name).biasprm[0] = float(flat.model.actuator_biasprm[a, 0])
    qpos = flat.qpos_design.copy()
    z = np.asarray(hf.z_m, dtype=float)
    d = mujoco.MjData(flat.model)
    d.qpos[:] = flat.qpos_design
    mujoco.mj_kinematics(flat.model, d)
    for i, name in enumerate(TIRE_BODIES):
        x, y = d.xpos[flat.model.body(name).id][:2]
        qpos[m.joint(f"{name}_z").qposadr[0]] += _bilinear(hf.x_m, hf.y_m, z, float(x), float(y))
    return qpos, flat.tire_static_n, flat.tire_defl_design


def _bilinear(xg: np.ndarray, yg: np.ndarray, z: np.ndarray, x: float, y: float) -> float:
    """z (ny, nx) on the grid xg, yg at one point, bilinear (extrapolated from the edge
    cell outside): scipy's RegularGridInterpolator did this, but its import (~0.17 s,
    scipy.optimize with it) stood before a rollout's first step, for four points."""
    c = int(np.clip(np.searchsorted(xg, x) - 1, 0, xg.size - 2))
    r = int(np.clip(np.searchsorted(yg, y) - 1, 0, yg.size - 2))
    u = (x - xg[c]) / (xg[c + 1] - xg[c])
    v = (y - yg[r]) / (yg[r + 1] - yg[r])
    return float((z[r, c] * (1 - u) + z[r, c + 1] * u) * (1 - v)
                 + (z[r + 1, c] * (1 - u) + z[r + 1, c + 1] * u) * v)


def _set_tires(m, d, tir, tire_t, tendon_rest, s):
    d.qpos[:] = 0.0
    d.qvel[:] = 0.0
    for k, j in enumerate(tir):
        d.qpos[m.jnt_qposadr[m.dof_jntid[j]]] = s[k]
        m.tendon_lengthspring[tire_t[k]] = tendon_rest[tire_t[k]] - s[k]


def ground_support(spec, acts, qpos_design) -> np.ndarray:
    """Bonded: the static load on each ground point at the design pose, N, set as its
    actuator's bias: tire spring preload plus tire weight (qfrc_passive - qfrc_bias on
    the tire slides, actuators off)."""
    m = spec.compile()
    d = mujoco.MjData(m)
    d.qpos[:] = qpos_design
    d.ctrl[:] = 0.0
    m.actuator_biasprm[:, 1] = 0.0
    mujoco.mj_forward(m, d)
    tir = _tire_dofs(m)
    support = np.array(_v6(-(d.qfrc_passive - d.qfrc_bias)[tir]))
    for a, F in zip(acts, support):
        a.biasprm[0] = float(F)
    return support
