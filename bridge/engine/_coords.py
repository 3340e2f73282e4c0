"""Tables read off a compiled model: its degrees of freedom, elastic matrices, q map, sensors.

What the other modules need to read the engine as the analytic model: which dofs are
the vehicle's and the tires', the fixed tendons' coefficients and the elastic K, C
in qvel coordinates, the map from joints to the analytic q (docs/engine.md, 'Joint
-> q map') and the sensor tables of `EngineModel` (docs/engine.md, 'Sensors').
"""

from __future__ import annotations

import mujoco
import numpy as np

from skidder import analytic

from ._model import KIN_PREFIX, TIRE_BODIES

__all__: list[str] = []


def _vehicle_dofs(m) -> np.ndarray:
    names = [m.joint(m.dof_jntid[j]).name for j in range(m.nv)]
    return np.array([j for j, n in enumerate(names)
                     if n != "carriage_x" and not n.startswith("tire")], dtype=int)


def _tire_dofs(m) -> np.ndarray:
    return np.array([m.joint(f"{t}_z").dofadr[0] for t in TIRE_BODIES], dtype=int)


def _tendon_matrix(m) -> np.ndarray:
    """(ntendon, nv) fixed-tendon coefficients from the compiled model."""
    Jt = np.zeros((m.ntendon, m.nv))
    for t in range(m.ntendon):
        for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t]):
            Jt[t, m.jnt_dofadr[m.wrap_objid[w]]] += m.wrap_prm[w]
    return Jt


def elastic_matrices(m) -> tuple[np.ndarray, np.ndarray]:
    """Joint + fixed-tendon stiffness and damping in qvel coordinates, (nv, nv)."""
    Jt = _tendon_matrix(m)
    K = np.diag(m.jnt_stiffness[m.dof_jntid, 0] if m.jnt_stiffness.ndim == 2
                else m.jnt_stiffness[m.dof_jntid])
    C = np.diag(m.dof_damping[:, 0] if m.dof_damping.ndim == 2 else m.dof_damping)
    ks = m.tendon_stiffness[:, 0] if m.tendon_stiffness.ndim == 2 else m.tendon_stiffness
    cs = m.tendon_damping[:, 0] if m.tendon_damping.ndim == 2 else m.tendon_damping
    return K + Jt.T @ (ks[:, None] * Jt), C + Jt.T @ (cs[:, None] * Jt)


def _qmap(m, vehicle, qpos_design, coords=None) -> np.ndarray:
    """analytic q from engine joint displacements: the body-cg Jacobians at the design pose.

    z, y: world z, y of the body's cg; theta: rotation about +y (nose down, as the
    Appendix); phi: rotation about -x (the Appendix's phi lifts the right side). The
    seat's z_seat and z_occupant (``coords`` holding them) are the world z of the
    ``seat_top`` and ``occupant`` bodies.
    """
    d = mujoco.MjData(m)
    d.qpos[:] = qpos_design
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    def jac(body):
        jp = np.zeros((3, m.nv))
        jr = np.zeros((3, m.nv))
        mujoco.mj_jacBodyCom(m, d, jp, jr, m.body(body).id)
        return jp, jr
    rows = {}
    bodies = {"s": "sprung"}
    if vehicle == "13dof":
        bodies.update({"ur": "axle", "3": "link_right", "4": "link_left"})
    for suf, body in bodies.items():
        jp, jr = jac(body)
        rows[f"z{'_' if suf in ('s', 'ur') else ''}{suf}"] = jp[2]
        rows[f"y{'_' if suf in ('s', 'ur') else ''}{suf}"] = jp[1]
        rows[f"phi{'_' if suf in ('s', 'ur') else ''}{suf}"] = -jr[0]
        if suf == "s":
            rows["theta_s"] = jr[1]
    if coords is None:
        coords = analytic.COORDS13 if vehicle == "13dof" else analytic.COORDS3
    for c, body in (("z_seat", "seat_top"), ("z_occupant", "occupant")):
        if c in coords:
            rows[c] = jac(body)[0][2]
    Q = np.array([rows[c] for c in coords])
    keep = np.zeros(m.nv, dtype=bool)
    keep[_vehicle_dofs(m)] = True
    Q[:, ~keep] = 0.0      # carriage and tire slides are not part of q
    Q[np.abs(Q) < 1e-14] = 0.0
    return Q


def _kinematic_table(m) -> dict:
    """The KIN_PREFIX sensors, name (prefix removed) -> (adr, dim)."""
    return {m.sensor(i).name[len(KIN_PREFIX):]: (int(m.sensor_adr[i]), int(m.sensor_dim[i]))
            for i in range(m.nsensor) if m.sensor(i).name.startswith(KIN_PREFIX)}


def _sensor_table(m) -> dict:
    out = {}
    for i in range(m.nsensor):
        if not m.sensor(i).name.startswith(KIN_PREFIX):
            out[m.sensor(i).name] = (int(m.sensor_adr[i]), int(m.sensor_dim[i]))
    def comp(src, k, name):
        adr, _ = out[src]
        out[name] = (adr + k, 1)
    comp("seat_acc", 0, "seat_x"); comp("seat_acc", 1, "seat_y"); comp("seat_acc", 2, "seat_z")
    comp("acc_rear_left", 0, "acc1_x"); comp("acc_rear_left", 1, "acc2_y")
    comp("acc_rear_left", 2, "acc3_z")
    comp("acc_under_seat", 2, "acc4_z")
    comp("acc_front_left", 2, "acc5_z"); comp("acc_front_right", 2, "acc6_z")
    comp("cab_angacc", 1, "theta_acc"); comp("cab_angacc", 0, "minus_phi_acc")
    for i in range(1, 5):
        comp(f"path{i}", 2, f"path{i}_z")
    return out
