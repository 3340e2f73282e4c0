"""The engine model linearised at its design pose and mapped to the analytic q.

Level 1 (structure) and level 2 (modes) of the cross-check (docs/engine.md):

* `linearise`: M from ``mj_fullM``; the elastic stiffness and damping by central
  differences of ``qfrc_spring`` / ``qfrc_damper`` (exactly linear elements, so the
  differences are exact to rounding); gravity's geometric stiffness by differences
  of ``qfrc_bias`` at rest. Mapped to q with T = qmap⁻¹ on the vehicle joints and
  the tire bodies held (they ride the ground in the analytic model). Geometric
  elements (docs/obstacles.md): the site springs' ``qfrc_actuator`` joins the
  elastic forces, differenced with their design-pose force removed (the elastic part
  k JᵀJ); what that force adds through the curvature of the true geometry is
  ``K_pre``; the tire slides ride the vehicle, so holding a tire body means moving
  its slide against its attachment point (T's tire rows).
* `engine_transition` / `predicted_transition`: the one-step map of the engine
  (centred differences of ``mj_step``) and the same map predicted from the *analytic* model
  (its a, b, k, c rows) plus the documented additions: the tire bodies on
  MuJoCo's soft contact and gravity's geometric stiffness, integrated as
  implicitfast does on the installed release (stiffness and constraint explicit;
  damping implicit, except, from MuJoCo 4.2.0 on, the damping of tendons that span
  two kinematic branches: `implicit_damping`). Eigenvalues are compared through
  z = exp(lam dt) (STYLE.md item 9).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from skidder import analytic

from ._coords import _tendon_matrix, _tire_dofs, _vehicle_dofs
from ._model import EngineModel, GROUND_FOLLOW_HZ, TIRE_BODIES, SOLIMP_D

__all__ = ["Linearisation", "linearise", "engine_transition", "predicted_transition",
           "contact_gains", "cross_branch_tendons", "implicit_damping", "explicit_damping_x",
           "CROSS_BRANCH_DAMPING_EXPLICIT"]


def _release(version: str) -> tuple[int, ...]:
    return tuple(int(x) for x in version.split(".")[:3] if x.isdigit())


# MuJoCo 4.2.0 stopped integrating the velocity forces of cross-branch tendons (and
# actuators) partly implicitly under implicit / implicitfast: they are explicit now
# (its changelog, bug fix 42). Our tire tendons span carriage -> tire body and
# carriage -> vehicle, two branches; docs/engine.md, 'MuJoCo releases'.
CROSS_BRANCH_DAMPING_EXPLICIT = _release(mujoco.__version__) >= (4, 2, 0)


@dataclass(frozen=True)
class Linearisation:
    """Engine matrices at the design pose.

    M, K, C, K_geo : (n_q, n_q) mapped to the analytic q (kg, N/m ..., N·s/m ...);
        K, C the elastic elements only, K_geo gravity's geometric stiffness.
    T : (nv, n_q) joint displacements per unit q (tire bodies and carriage held)
    M_full, K_full, C_full, K_grav_full : (nv, nv) in the engine's joint space
    K_pre : (n_q, n_q) geometric elements: the geometric stiffness of the site springs'
        design-pose forces (the closing bushing's preload acting along the moving
        geometry); zeros for linear elements, whose tendons have no curvature
    """

    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    K_geo: np.ndarray
    T: np.ndarray
    M_full: np.ndarray
    K_full: np.ndarray
    C_full: np.ndarray
    K_grav_full: np.ndarray
    K_pre: np.ndarray | None = None


def _data_at(em: EngineModel, *, moving: bool = False) -> mujoco.MjData:
    d = mujoco.MjData(em.model)
    d.qpos[:] = em.qpos_design
    d.qvel[:] = em.qvel_design if moving else 0.0
    mujoco.mj_forward(em.model, d)
    return d


def _forces(m, d, qpos, j, s, *, velocity: bool, actuators: bool):
    """Elastic (spring, damper, and the site springs where ``actuators``) and bias
    generalised forces after one perturbation of qpos (or qvel) j by s."""
    d.qpos[:] = qpos
    d.qvel[:] = 0.0
    if velocity:
        d.qvel[j] = s
    else:
        d.qpos[j] += s
    mujoco.mj_forward(m, d)
    el = d.qfrc_spring + d.qfrc_damper
    return (el + d.qfrc_actuator if actuators else el).copy(), d.qfrc_bias.copy()


def linearise(em: EngineModel, *, eps: float = 1e-6) -> Linearisation:
    """Linearise the engine at the design pose (at rest) and map it to q.

    Parameters
    ----------
    em : EngineModel
    eps : finite-difference step, m or rad (the elements are linear, so any small
        step gives the same result to rounding)

    Returns
    -------
    Linearisation
    """
    m = em.model
    geometric = getattr(em, "elements", "linear") == "geometric"
    d = _data_at(em)
    # geometric: the site springs (actuators) are elastic elements. A copy of the model
    # without their design-pose forces (b0 = -b1 L_design) gives the elastic part
    # k JᵀJ by differences; the rest is the preload's geometric stiffness K_pre.
    # Linear models' actuators (bonded ground drivers) act on the tire slides only,
    # which T holds, and stay out.
    m_el = m
    if geometric and m.nu:
        m_el = copy.copy(m)
        m_el.actuator_biasprm[:, 0] = -m.actuator_biasprm[:, 1] * d.actuator_length
    d_el = mujoco.MjData(m_el)
    Mf = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, Mf)
    Kf, Cf, Kg, Kp = (np.zeros((m.nv, m.nv)) for _ in range(4))
    dofs = np.concatenate([_vehicle_dofs(m), _tire_dofs(m)])
    for j in dofs:          # all joints are 1-dof: qpos index = dof index
        (fe_p, bias_p), (fe_m, bias_m) = (_forces(m_el, d_el, em.qpos_design, j, s, velocity=False, actuators=geometric)
                                          for s in (+eps, -eps))
        Kf[:, j] = -(fe_p - fe_m) / (2 * eps)
        Kg[:, j] = (bias_p - bias_m) / (2 * eps)
        if m_el is not m:
            (f_p, _), (f_m, _) = (_forces(m, d, em.qpos_design, j, s, velocity=False, actuators=geometric)
                                  for s in (+eps, -eps))
            Kp[:, j] = -(f_p - f_m) / (2 * eps) - Kf[:, j]
        (fv_p, _), (fv_m, _) = (_forces(m_el, d_el, em.qpos_design, j, s, velocity=True, actuators=geometric)
                                for s in (+eps, -eps))
        Cf[:, j] = -(fv_p - fv_m) / (2 * eps)
    veh = _vehicle_dofs(m)
    T = np.zeros((m.nv, len(em.coords)))
    T[veh] = np.linalg.inv(em.qmap[:, veh])
    if geometric:
        # a tire body held in the world while its attachment moves: its slide (along the
        # attachment body's z, world z at the design pose) takes minus the body's z motion
        d.qpos[:] = em.qpos_design
        mujoco.mj_forward(m, d)
        jp = np.zeros((3, m.nv))
        for name, j in zip(TIRE_BODIES, _tire_dofs(m)):
            mujoco.mj_jacBody(m, d, jp, None, m.body(name).id)
            T[j] = -jp[2, veh] @ T[veh]
    mp = lambda A: T.T @ A @ T
    return Linearisation(M=mp(Mf), K=mp(Kf), C=mp(Cf), K_geo=mp(Kg), T=T,
                         M_full=Mf, K_full=Kf, C_full=Cf, K_grav_full=Kg, K_pre=mp(Kp))


def engine_transition(em: EngineModel, *, eps: float = 1e-7, moving: bool = True) -> np.ndarray:
    """The engine's one-step map at the design state, carriage removed.

    Centred differences of full ``mj_step`` calls on the state (qpos, qvel) (all
    joints are 1-dof, so qpos is its own tangent space). ``mjd_transitionFD`` is
    not used: in mujoco 4.0.1 its velocity columns of the contact-held tire rows
    disagree with mj_step (dv'/dv = -26.4 against mj_step's 0.0199 on this model,
    an unstable-looking z = -26.7 that a simulation does not show); docs/engine.md.
    The carriage's rows and columns are deleted (its armature of 1e10 decouples it).

    Returns
    -------
    (2 (nv - 1), 2 (nv - 1)) array
    """
    m = em.model
    nv = m.nv
    d = _data_at(em, moving=moving)
    warm = d.qacc.copy()
    x0 = np.concatenate([em.qpos_design, d.qvel])
    def step(x):
        d.time = 0.0
        d.qpos[:] = x[:nv]
        d.qvel[:] = x[nv:]
        d.qacc_warmstart[:] = warm
        mujoco.mj_step(m, d)
        return np.concatenate([d.qpos, d.qvel])
    A = np.zeros((2 * nv, 2 * nv))
    for i in range(2 * nv):
        e = np.zeros(2 * nv)
        e[i] = eps
        A[:, i] = (step(x0 + e) - step(x0 - e)) / (2 * eps)
    c = m.joint("carriage_x").dofadr[0]
    keep = np.array([i for i in range(2 * nv) if i not in (c, nv + c)])
    return A[np.ix_(keep, keep)]


def contact_gains(em: EngineModel) -> tuple[float, float, float]:
    """MuJoCo's soft contact on a tire body, from solref/solimp and the model.

    A tire body on its vertical slide is decoupled in M (mass m_t); with constant
    impedance d the constraint force is f = (aref - a0) / (1/m_t + R),
    R = (1-d)/d · w (w the body's ``body_invweight0``), aref = -b v - k r,
    b = 2/(d_max tau), k = d/(d_max² tau² zeta²). Returns (kappa, b, k) with
    kappa = (1/m_t) / (1/m_t + R): the tire row then reads
    m_t a = (1 - kappa) f_smooth - kappa m_t (b v + k r).
    """
    m = em.model
    geom = m.geom(f"{TIRE_BODIES[0]}_sphere")
    tau, zeta = geom.solref
    dimp = SOLIMP_D
    body = m.body(TIRE_BODIES[0])
    mt = float(body.mass[0])
    w = float(m.body_invweight0[body.id, 0])
    R = (1 - dimp) / dimp * w
    kappa = (1 / mt) / (1 / mt + R)
    b = 2 / (dimp * tau)
    k = dimp / (dimp**2 * tau**2 * zeta**2)
    return kappa, b, k


def cross_branch_tendons(m: mujoco.MjModel) -> np.ndarray:
    """(ntendon,) bool: the fixed tendons whose dofs do not all lie on one path from the
    root of the kinematic tree (the tendon couples two branches, so its J^T c J falls
    outside the tree's mass-matrix sparsity). Measured to be the set MuJoCo 4.2
    integrates explicitly: with it, `predicted_transition` reproduces 4.2's bonded
    13-DOF one-step map to 1e-9."""
    Jt = _tendon_matrix(m)
    out = np.zeros(m.ntendon, dtype=bool)
    for t in range(m.ntendon):
        dofs = np.flatnonzero(Jt[t])
        path = set()
        j = int(max(dofs, key=lambda k: _depth(m, k)))
        while j >= 0:
            path.add(j)
            j = int(m.dof_parentid[j])
        out[t] = not set(dofs.tolist()) <= path
    return out


def _depth(m, dof: int) -> int:
    n = 0
    while dof >= 0:
        dof = int(m.dof_parentid[dof])
        n += 1
    return n


def implicit_damping(m: mujoco.MjModel, *, explicit_cross_branch: bool | None = None) -> np.ndarray:
    """(nv, nv) the damping implicitfast integrates implicitly, N·s/m (N·m·s/rad):
    joint damping plus the fixed tendons' J^T c J, less the cross-branch tendons where
    the release integrates those explicitly (``explicit_cross_branch`` None: the
    installed release, `CROSS_BRANCH_DAMPING_EXPLICIT`)."""
    if explicit_cross_branch is None:
        explicit_cross_branch = CROSS_BRANCH_DAMPING_EXPLICIT
    Jt = _tendon_matrix(m)
    cs = m.tendon_damping[:, 0] if m.tendon_damping.ndim == 2 else m.tendon_damping
    keep = ~cross_branch_tendons(m) if explicit_cross_branch else np.ones(m.ntendon, dtype=bool)
    C = np.diag(m.dof_damping[:, 0] if m.dof_damping.ndim == 2 else m.dof_damping)
    return C + Jt[keep].T @ (cs[keep, None] * Jt[keep])


def predicted_transition(em: EngineModel, *, K_geo: np.ndarray | None = None,
                         contact: bool | None = None, explicit_cross_branch: bool | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The one-step map predicted from the analytic model and the documented additions.

    Coordinates X = [q, z_t] (z_t the four tire-body heights): the analytic
    elements' rows with the wheel input z0 replaced by z_t, the tire masses, the
    soft contact of `contact_gains` (contact mode; ``contact`` None follows the
    model) or, bonded, the prescribed ground points (mass ``ground_mass_kg``, the
    drift correction A w_f² as an explicit stiffness), and optionally K_geo
    (n_q, n_q). Integrated as
    implicitfast: v' = v + h (M + h C_i)⁻¹ F(x, v), x' = x + h v', with C_i the part of
    C the installed release integrates implicitly (`implicit_damping`, mapped to X
    through the design-pose joint map; all of C before MuJoCo 4.2). ``explicit_cross_branch``
    overrides the release's rule (None: the installed one).

    Returns
    -------
    Phi : (2 (n_q + 4), 2 (n_q + 4)) one-step map
    M_aug, K_aug, C_aug : continuous-time matrices of the same system
        (the contact entered as its equivalent: M, K, C of
        M a = -K x - C v with the tire rows divided by (1 - kappa))
    """
    p = em.params
    lin = analytic.model13(p) if em.vehicle == "13dof" else analytic.model3(p)
    n = lin.n
    N = n + 4
    A = np.hstack([lin.a, -lin.b])                    # delta = a q - b z_t
    K = A.T @ (lin.k[:, None] * A)
    C = A.T @ (lin.c[:, None] * A)
    if K_geo is not None:
        K[:n, :n] += K_geo
    if contact is None:
        contact = em.tires == "contact"
    mt = float(em.model.body(TIRE_BODIES[0]).mass[0])
    if em.tires == "bonded":
        mt = em.ground_mass_kg
    M = np.zeros((N, N))
    M[:n, :n] = lin.M
    M[n:, n:] = mt * np.eye(4)
    h = float(em.model.opt.timestep)
    Kp, Cp = K.copy(), C.copy()
    if contact:
        kappa, b, k = contact_gains(em)
        t = np.arange(n, N)
        Kp[t] *= (1 - kappa)
        Cp[t] *= (1 - kappa)
        Kp[t, t] += kappa * mt * k
        Cp[t, t] += kappa * mt * b
    elif em.tires == "bonded":
        t = np.arange(n, N)
        Kp[t, t] += mt * (2 * np.pi * GROUND_FOLLOW_HZ) ** 2
    C_i = C - explicit_damping_x(em, explicit_cross_branch=explicit_cross_branch)
    B = np.linalg.inv(M + h * C_i)
    I = np.eye(N)
    Phi = np.block([[I - h * h * B @ Kp, h * (I - h * B @ Cp)],
                    [-h * B @ Kp, I - h * B @ Cp]])
    # continuous equivalent: the tire rows of M a = -Kp x - Cp v (mass unchanged)
    return Phi, M, Kp, Cp




def explicit_damping_x(em: EngineModel, *, explicit_cross_branch: bool | None = None) -> np.ndarray:
    """(n_q + 4, n_q + 4) the damping the release integrates explicitly, in the coordinates
    X = [q, z_t] of `predicted_transition` (zeros before MuJoCo 4.2): vehicle joints from
    q through the design-pose map, each tire slide its body's height (linear elements:
    the tire bodies ride the z-fixed carriage)."""
    m = em.model
    A_full = (implicit_damping(m, explicit_cross_branch=False)
              - implicit_damping(m, explicit_cross_branch=explicit_cross_branch))
    n = len(em.coords)
    veh, tire = _vehicle_dofs(m), _tire_dofs(m)
    T = np.zeros((m.nv, n + 4))
    T[veh, :n] = np.linalg.inv(em.qmap[:, veh])
    T[tire, n + np.arange(4)] = 1.0
    return T.T @ A_full @ T
