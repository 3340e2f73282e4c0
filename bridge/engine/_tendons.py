"""The elastic elements that are not joints: fixed tendons and site springs.

The closing bushing of the 13-DOF loop and the tire springs are fixed tendons whose
coefficients are the engine's own site Jacobians at the design pose (``mj_jacSite``),
so MuJoCo's kinematics, not a transcription of the Appendix, makes the couplings
(docs/engine.md, 'Topology'). Geometric elements replace some by site springs on the
true relative positions (docs/obstacles.md, 'Elements along the real geometry').
"""

from __future__ import annotations

import mujoco
import numpy as np

from ._model import TIRE_BODIES, _r6

__all__: list[str] = []


def _jac_site(m, d, name):
    jp = np.zeros((3, m.nv))
    jr = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jp, jr, m.site(name).id)
    return jp, jr


def _add_fixed(spec, m, name, coef, k, c):
    """A fixed tendon sum_j coef_j qpos_j over the nonzero coefficients."""
    t = spec.add_tendon(name=name)
    t.stiffness = [_r6(k), 0.0, 0.0]
    t.damping = [_r6(c), 0.0, 0.0]
    t.springlength = [0.0, 0.0]
    for j in np.flatnonzero(np.abs(coef) > 1e-12):
        t.wrap_joint(m.joint(m.dof_jntid[j]).name, _r6(coef[j]))
    return t


def _add_tendons(spec, p, vehicle, elements="linear"):
    """Tendons from the engine's own site Jacobians at qpos0 (the design pose).

    Geometric elements: the tire tendons are only the deflection sensors (minus the
    tire slide, no stiffness); the spring-damper is the slide joint's."""
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    if vehicle == "13dof":
        ps, rs = _jac_site(m, d, "bush4s_sprung")
        pl, rl = _jac_site(m, d, "bush4s_link")
        # child minus parent, as a joint coordinate: link4 point relative to the sprung point
        if elements == "geometric":
            # the link point's displacement in the sprung frame, exactly (site transmission)
            _add_site_spring(spec, "bush4s_z", "bush4s_link", "bush4s_sprung", 2, p.kz, p.cz)
            _add_site_spring(spec, "bush4s_y", "bush4s_link", "bush4s_sprung", 1, p.ky, p.cy)
        else:
            _add_fixed(spec, m, "bush4s_z", pl[2] - ps[2], p.kz, p.cz)
            _add_fixed(spec, m, "bush4s_y", pl[1] - ps[1], p.ky, p.cy)
        # the relative roll is exact as a fixed tendon at any pose: every joint between the
        # sprung body and link_left turns about the same x axis, so the angles add
        _add_fixed(spec, m, "bush4s_t", rl[0] - rs[0], p.kt, p.ct)
    for i in range(4):
        jp, _ = _jac_site(m, d, f"tire{i + 1}_attach")
        coef = jp[2].copy()
        coef[m.joint(f"{TIRE_BODIES[i]}_z").dofadr[0]] = -1.0     # minus the tire body (ground)
        if elements == "geometric":
            coef[:] = 0.0
            coef[m.joint(f"{TIRE_BODIES[i]}_z").dofadr[0]] = -1.0
            _add_fixed(spec, m, f"tire{i + 1}", coef, 0.0, 0.0)
        else:
            _add_fixed(spec, m, f"tire{i + 1}", coef, p.KT, p.CT)
    if vehicle == "13dof":
        for i in range(4):
            jp, _ = _jac_site(m, d, f"tire{i + 1}_attach")
            kty = p.KTY_front if i < 2 else p.KTY_rear
            if elements == "geometric":
                # the contact point's world y (carriage frame): the frame's or axle's
                # real lateral motion, not its design-pose Jacobian
                _add_site_spring(spec, f"tire{i + 1}_y", f"tire{i + 1}_attach",
                                 f"{TIRE_BODIES[i]}_yref", 1, kty, p.CTY)
            else:
                _add_fixed(spec, m, f"tire{i + 1}_y", jp[1], kty, p.CTY)


def _add_site_spring(spec, name, site, refsite, axis, k, c):
    """A linear spring-damper on a site's displacement relative to a reference site.

    MuJoCo's site transmission with ``refsite``: the length is the site's position in
    the reference site's frame along ``axis`` (0 x, 1 y, 2 z), exactly at any pose, and
    the force acts along that axis between the two sites. An actuator with no gain and
    an affine bias b0 + b1 L + b2 dL/dt, b1 = -k, b2 = -c: the force is
    -k (L - L_rest) - c dL/dt with b0 = k L_rest (set by the preload). implicitfast
    integrates its damping implicitly where its sites lie on one kinematic branch; from
    MuJoCo 4.2 a cross-branch one is explicit (docs/engine.md, 'MuJoCo releases';
    `implicit_damping` covers the linear elements only)."""
    a = spec.add_actuator(name=name, target=site, trntype=mujoco.mjtTrn.mjTRN_SITE)
    a.refsite = refsite
    gear = [0.0] * 6
    gear[axis] = 1.0
    a.gear = gear
    a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    a.gainprm[0] = 0.0
    a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    a.biasprm[0] = 0.0
    a.biasprm[1] = _r6(-k)
    a.biasprm[2] = _r6(-c)
    return a
