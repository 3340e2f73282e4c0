"""The operator's seat in the engine: bodies, the suspension tendon, end-stops and friction.

docs/seat.md, 'In the engine'. Added by `build` only when ``params.seat`` is a seat: without
one nothing here runs and the model (and its MJCF text) is the floor model's, bit for bit.

* ``seat_top``: a body of mass_kg + the occupant's rigid part on a vertical slide
  (``seat_top_z``) of the carriage, at the seat position (lx ahead of the sprung cg, ly to
  the right, cab_floor_z + seat_height above it). The carriage does not rotate, so the
  slide is world-vertical, as the linear model's z_seat is; the body has no horizontal
  motion of its own (the linear model leaves the seat's horizontal inertia out too).
* ``seat``: a fixed tendon, seat_top_z minus the seat base's z (the floor point under the
  seat, coefficients from the engine's own site Jacobian at the design pose), carrying
  k_N_m and c_Ns_m (exactly linear), the static preload as its rest length (`_preload`
  solves it with the vehicle's), the end-stops as its limited ``range``
  [-travel_down_m, travel_up_m] with soft ``solref_limit``/``solimp_limit`` from
  stop_k_N_m/stop_c_Ns_m (`seat_limits`), and the dry friction as its ``frictionloss``.
* ``occupant`` (fairley-griffin): the moving mass m2 on a slide of the seat body
  (``occupant_z``, relative to the seat top) with k_o, c_o as the joint's stiffness and
  damping. A rigid occupant is mass on the seat body.
"""

from __future__ import annotations

import mujoco
import numpy as np

from skidder import analytic

from ._model import _r6, _v6

__all__ = ["SEAT_STOP_IMPEDANCE", "SEAT_FRICTION_IMPEDANCE", "SEAT_FRICTION_TIMECONST_STEPS",
           "seat_stop_mapping", "stick_threshold_mps"]

#: the end-stops' constant impedance d: MuJoCo's soft limit gives the seat
#: m a = (1 - d) F_smooth - m_eff (B v + K r) (docs/seat.md, 'In the engine'), so d is the
#: fraction of the smooth forces (spring, damper, gravity, friction) lost while on a stop
SEAT_STOP_IMPEDANCE = 0.01
#: the friction constraint: near-hard (d) with a time constant of 2 steps, so that the
#: creep velocity in stick, (F/m_eff)(1 - d)/(d b) with b = 2/(d tau), is ~1e-5 m/s
SEAT_FRICTION_IMPEDANCE = 0.99
SEAT_FRICTION_TIMECONST_STEPS = 2
SEAT_BODIES = ("seat_top", "occupant")
_INERTIA = 0.01      # kg·m², seat and occupant bodies (slides only: they never rotate)


def seat_stop_mapping(seat: analytic.Seat, m_eff_kg: float) -> tuple[list[float], list[float]]:
    """solref_limit, solimp_limit of the seat's end-stops.

    MuJoCo's "direct" solref (-K, -B) with constant impedance d gives the reference
    acceleration a1 = (1 - d) a0 - B v - K r on the constraint (r the penetration), i.e.
    a stop force m_eff (K r + B v) on the effective mass m_eff (1/``tendon_invweight0``):
    K = stop_k / m_eff, B = stop_c / m_eff reproduce the buffer's spring and damper, less
    d of the smooth forces along the tendon while on the stop (unilateral: it pushes only).

    Parameters
    ----------
    seat : analytic.Seat
    m_eff_kg : the tendon's effective mass at the design pose, kg

    Returns
    -------
    (solref [-K 1/s², -B 1/s], solimp [d, d, width m, mid, power])
    """
    K = seat.stop_k_N_m / m_eff_kg
    B = seat.stop_c_Ns_m / m_eff_kg
    d = SEAT_STOP_IMPEDANCE
    return [-_r6(K), -_r6(B)], [d, d, 0.001, 0.5, 2.0]


def stick_threshold_mps(seat: analytic.Seat) -> float:
    """Relative velocity below which the seat counts as stuck by its friction, m/s.

    The speed at which the viscous damper's force is 1 % of the friction force,
    0.01 friction_N / c_Ns_m: below it friction holds the seat against a force the damper
    would not notice. It lies two orders above the engine's creep velocity in stick
    (`SEAT_FRICTION_IMPEDANCE`). 0 without friction (nothing sticks); a seat without
    damping: 1 mm/s.
    """
    if seat.friction_N <= 0:
        return 0.0
    if seat.c_Ns_m <= 0:
        return 1e-3
    return 0.01 * seat.friction_N / seat.c_Ns_m


def add_seat(spec, p: analytic.Params, timestep_s: float, shapes: dict) -> None:
    """Add the seat bodies, joints, the suspension tendon and its sensors to the vehicle's
    ``spec`` (the seat top on the carriage, its base on the sprung body); nothing when
    ``p.seat`` is None."""
    if p.seat is None:
        return
    add_seat_elements(spec, p.seat, ground_body=spec.body("carriage"),
                      base_body=spec.body("sprung"), base_pos=(p.lx, -p.ly, p.cab_floor_z),
                      top_pos=(p.lx, -p.ly, p.cab_floor_z + p.seat_height),
                      timestep_s=timestep_s, shapes=shapes)


def add_seat_elements(spec, seat: analytic.Seat, *, ground_body, base_body, base_pos, top_pos,
                      timestep_s: float, shapes: dict) -> None:
    """The seat between a body that does not rotate (``ground_body``: the seat top's slide
    lives there, world-vertical) and the body it stands on (``base_body``, the site
    ``seat_base`` at ``base_pos`` in its frame); positions in the MuJoCo frame, m. The
    tendon is the top's z minus the base's (both site Jacobians at the design pose): on a
    ground body that is the base (the shaker) it is the slide itself, one branch, whose
    damping implicitfast integrates implicitly."""
    m_rigid, m_moving, k_o, c_o = analytic.occupant_elements(seat)
    base_body.add_site(name="seat_base", pos=_v6(base_pos))
    body = ground_body.add_body(name="seat_top", pos=_v6(top_pos))
    body.explicitinertial = True
    body.mass = _r6(seat.mass_kg + m_rigid)
    body.ipos = [0.0, 0.0, 0.0]
    body.iquat = [1.0, 0.0, 0.0, 0.0]
    body.inertia = [_INERTIA] * 3
    j = body.add_joint(name="seat_top_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, 1.0])
    j.stiffness = [0.0, 0.0, 0.0]
    j.damping = [0.0, 0.0, 0.0]
    body.add_site(name="seat_top", pos=[0.0, 0.0, 0.0])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.25, 0.25, 0.04], contype=0,
                  conaffinity=0, group=1, rgba=[0.2, 0.2, 0.2, 1.0])
    shapes.setdefault("seat_top", []).append(("box", (0.25, 0.25, 0.04), (0.0, 0.0, 0.0), "z"))
    if seat.occupant == "fairley-griffin":
        occ = body.add_body(name="occupant", pos=[0.0, 0.0, 0.0])
        occ.explicitinertial = True
        occ.mass = _r6(m_moving)
        occ.ipos = [0.0, 0.0, 0.0]
        occ.iquat = [1.0, 0.0, 0.0, 0.0]
        occ.inertia = [_INERTIA] * 3
        jo = occ.add_joint(name="occupant_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, 1.0])
        jo.stiffness = [_r6(k_o), 0.0, 0.0]
        jo.damping = [_r6(c_o), 0.0, 0.0]
        occ.add_site(name="occupant", pos=[0.0, 0.0, 0.0])
    # the suspension: seat top minus the seat base, the base's z from the engine's own
    # Jacobian of the floor point at the design pose (all vehicle joints at 0)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    jb, jt = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jb, None, m.site("seat_base").id)
    mujoco.mj_jacSite(m, d, jt, None, m.site("seat_top").id)
    coef = jt[2] - jb[2]          # z of the top minus z of the base, per dof
    t = spec.add_tendon(name="seat")
    t.stiffness = [_r6(seat.k_N_m), 0.0, 0.0]
    t.damping = [_r6(seat.c_Ns_m), 0.0, 0.0]
    t.springlength = [0.0, 0.0]                  # the preload: set by the equilibrium
    for dof in np.flatnonzero(np.abs(coef) > 1e-14):
        t.wrap_joint(m.joint(m.dof_jntid[dof]).name, _r6(coef[dof]))
    if seat.friction_N > 0:
        t.frictionloss = _r6(seat.friction_N)
        t.solref_friction = [_r6(SEAT_FRICTION_TIMECONST_STEPS * timestep_s), 1.0]
        dfr = SEAT_FRICTION_IMPEDANCE
        t.solimp_friction = [dfr, dfr, 0.001, 0.5, 2.0]
    if seat.stop_k_N_m > 0:
        t.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        t.range = [-_r6(seat.travel_down_m), _r6(seat.travel_up_m)]
    S, O = mujoco.mjtSensor, mujoco.mjtObj
    spec.add_sensor(name="seat_travel", type=S.mjSENS_TENDONPOS, objtype=O.mjOBJ_TENDON, objname="seat")
    spec.add_sensor(name="seat_travel_rate", type=S.mjSENS_TENDONVEL, objtype=O.mjOBJ_TENDON,
                    objname="seat")
    spec.add_sensor(name="seat_top_acc", type=S.mjSENS_ACCELEROMETER, objtype=O.mjOBJ_SITE,
                    objname="seat_top")


def seat_limits(spec, m: mujoco.MjModel, seat: analytic.Seat | None) -> None:
    """The end-stops' solref/solimp from the compiled model's effective mass
    (`seat_stop_mapping`); nothing without a seat or stops."""
    if seat is None or seat.stop_k_N_m <= 0:
        return
    m_eff = 1.0 / float(m.tendon_invweight0[m.tendon("seat").id])
    ref, imp = seat_stop_mapping(seat, m_eff)
    t = spec.tendon("seat")
    t.solref_limit = ref
    t.solimp_limit = imp


def seat_coords(p: analytic.Params) -> tuple[str, ...]:
    """The coordinates the seat appends to q (analytic.SEAT_COORDS' used part)."""
    if p.seat is None:
        return ()
    return analytic.SEAT_COORDS if p.seat.occupant == "fairley-griffin" else analytic.SEAT_COORDS[:1]
