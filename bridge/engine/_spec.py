"""The skidder's MjSpec: bodies, joints, geoms, sites, sensors and the bonded ground actuators.

One parameter object feeds both this model and the analytic one; no number is
copied. The topology, the joint -> q map, the elements and every difference from
the analytic model (with its size) are in docs/engine.md. In short:

* world -> ``carriage`` (x slide, armature 1e10, speed V) carries the vehicle and
  the four tire bodies; the carriage is y- and z-fixed, so it anchors the lateral
  tire springs and bears the horizontal parts of the
  ground normals.
* 13-DOF: carriage -> ``sprung`` (slide z, slide y, hinge pitch, hinge roll at
  the cg) -> ``link_right`` (bushing joints z, y, roll at the sprung-side bushing)
  -> ``axle`` (bushing joints at the right axle-side bushing) -> ``link_left``
  (bushing joints at the left axle-side bushing). The loop is cut at the left
  sprung-side bushing and closed by three fixed tendons (`_tendons`).
* Tires: a 20 kg body per wheel on a vertical slide of the carriage, carrying a
  1.5 cm sphere in frictionless (condim 1) contact with the ground.
  ``elements="geometric"`` (contact only): the wheels ride the frame and axle with the
  tire spring in their slide, the contact sphere at the wheel centre (docs/obstacles.md).
  ``tires="bonded"``: no contact; each tire body is the ground end of its tire spring,
  driven by an actuator (`add_ground_actuators`; docs/engine.md, 'Tire modes').
"""

from __future__ import annotations

import mujoco
import numpy as np

from skidder import analytic
from skidder.analytic import GRAVITY as G, output_points

from skidder.bridge.terrain import Heightfield

from ._model import (ACCELEROMETER_SITES, CARRIAGE_ARMATURE, CARRIAGE_MASS_KG,
                     CONTACT_TIMECONST_STEPS, EngineError, GROUND_ARMATURE, GROUND_FOLLOW_HZ,
                     KIN_PREFIX, SOLIMP_D, SPHERE_RADIUS_M, TIRE_BODIES, TIRE_INERTIA,
                     TIRE_MASS_KG, _centre_height, _r6, _v6)

__all__: list[str] = []


def _geometry(p: analytic.Params, vehicle: str) -> dict:
    """Positions (MuJoCo frame: x forward, y left, z up) relative to the sprung cg."""
    H = p.R + p.h1 + p.h                 # sprung cg above the ground
    g = {"H": H}
    # wheel contact points; right wheels at y = -T (the Appendix's T as the arm)
    g["wheel_xy"] = [(p.WB1, -p.T), (p.WB1, p.T), (-p.WB2, -p.T), (-p.WB2, p.T)]
    if vehicle == "13dof":
        lo = p.L0 / 2
        g["link_right"] = (-p.WB2, -(p.L1 + lo), -p.h)
        g["link_left"] = (-p.WB2, (p.L1 + lo), -p.h)
        g["axle"] = (-p.WB2, 0.0, -(p.h + p.h1))
    return g


def _inertias(p: analytic.Params, vehicle: str) -> dict:
    """Body mass and principal inertias (roll, pitch, yaw), kg and kg·m².

    The axle and the links ride the sprung pitch hinge (they have no pitch joint,
    as the analytic model has no pitch of theirs), so their own pitch inertias and
    m·depth² (their fore-aft motion under pitch) are taken out of the sprung body's
    pitch inertia; the total pitch inertia seen by theta_s is then Iyy exactly.
    Their pitch and yaw inertias are the smallest the triangle inequality allows
    for the given roll inertia (I/2 each).
    """
    out = {}
    if vehicle == "13dof":
        parts = {"link_right": (p.m3, p.I3, p.h), "link_left": (p.m4, p.I4, p.h),
                 "axle": (p.mur, p.Ir, p.h + p.h1)}
        taken = 0.0
        for name, (m, Ixx, depth) in parts.items():
            Ip = _r6(Ixx / 2)
            out[name] = (m, (Ixx, Ip, Ip))
            taken += Ip + m * depth**2
        Iyy = _r6(p.Iyy - taken)
        if Iyy <= 0:
            raise EngineError(
                f"Iyy: {p.Iyy!r} kg·m² is smaller than the pitch inertia the axle and links "
                f"bring along ({taken:.6g} kg·m²); expected Iyy > {taken:.6g}")
    else:
        Iyy = p.Iyy
    Izz = max(p.Ixx, Iyy)    # yaw is not a degree of freedom; any value meeting the triangle inequality
    out["sprung"] = (p.ms, (p.Ixx, Iyy, Izz))
    return out


# --------------------------------------------------------------------------- spec

def _add_body(parent, name, pos, mass, inertia):
    b = parent.add_body(name=name, pos=_v6(pos))
    b.explicitinertial = True
    b.mass = _r6(mass)
    b.ipos = [0.0, 0.0, 0.0]
    b.iquat = [1.0, 0.0, 0.0, 0.0]
    b.inertia = _v6(inertia)
    return b


_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def _add_joint(body, name, kind, axis, *, pos=(0.0, 0.0, 0.0), k=0.0, c=0.0):
    t = mujoco.mjtJoint.mjJNT_SLIDE if kind == "slide" else mujoco.mjtJoint.mjJNT_HINGE
    j = body.add_joint(name=name, type=t, axis=list(_AXES[axis]), pos=_v6(pos))
    j.stiffness = [_r6(k), 0.0, 0.0]    # MuJoCo 4: polynomial coefficients, [k, 0, 0] is linear
    j.damping = [_r6(c), 0.0, 0.0]
    return j


_QUAT_Y = [0.7071067811865476, 0.7071067811865476, 0.0, 0.0]   # cylinder axis z -> y
_QUAT_X = [0.7071067811865476, 0.0, 0.7071067811865476, 0.0]   # cylinder axis z -> x


def _visual(body, shapes, kind, size, pos, axis="z", rgba=(0.6, 0.6, 0.6, 1.0)):
    """A visual-only geom (no contact, no mass) and its entry in body_shapes."""
    t = mujoco.mjtGeom.mjGEOM_BOX if kind == "box" else mujoco.mjtGeom.mjGEOM_CYLINDER
    quat = {"z": [1.0, 0.0, 0.0, 0.0], "y": _QUAT_Y, "x": _QUAT_X}[axis]
    sz = _v6(size) + ([0.0] if kind == "cylinder" else [])
    body.add_geom(type=t, size=sz, pos=_v6(pos), quat=quat, contype=0, conaffinity=0,
                  group=1, rgba=list(rgba))
    shapes.setdefault(body.name, []).append((kind, tuple(_v6(size)), tuple(_v6(pos)), axis))


def _contact_params(geom, timestep_s):
    geom.condim = 1
    # time constant CONTACT_TIMECONST_STEPS dt, critically damped; constant impedance d
    # (2 dt, MuJoCo's minimum, and d = 0.9 chatter on the hfield's prisms: docs/twin.md)
    geom.solref = [_r6(CONTACT_TIMECONST_STEPS * timestep_s), 1.0]
    geom.solimp = [SOLIMP_D, SOLIMP_D, 0.001, 0.5, 2.0]


def _skeleton(p, vehicle, tires, hfield, timestep_s, shapes, elements="linear"):
    spec = mujoco.MjSpec()
    spec.modelname = f"skidder_{p.name or 'custom'}_{vehicle}_{tires}"
    spec.compiler.degree = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = _r6(timestep_s)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, -G]
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    # the solver's tolerance is scaled by the mean inertia, which the carriage's armature
    # inflates ~1e9-fold; 1e-14 restores one Newton iteration a step (docs/engine.md,
    # 'Level 2: modes')
    spec.option.tolerance = 1e-14
    spec.option.iterations = 50
    geo = _geometry(p, vehicle)
    H = geo["H"]
    inert = _inertias(p, vehicle)

    world = spec.worldbody
    # geometric elements: the contact sphere sits at the wheel centre, R - r above where
    # the linear model's sits, and the ground geom is raised by the same R - r, so the
    # sphere traces the same profile and the frictionless normal acts through the wheel
    # centre (docs/obstacles.md, 'Elements along the real geometry')
    lift = _centre_height(p, elements) - SPHERE_RADIUS_M
    if hfield is None:
        ground = world.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE,
                                size=[0.0, 0.0, 1.0], pos=[0.0, 0.0, _r6(lift)], contype=0,
                                conaffinity=1, rgba=[0.45, 0.4, 0.3, 1.0])
    else:
        ground = _add_hfield(spec, hfield, lift)
    _contact_params(ground, timestep_s)

    carriage = _add_body(world, "carriage", (0.0, 0.0, H), CARRIAGE_MASS_KG, (1.0, 1.0, 1.0))
    cx = _add_joint(carriage, "carriage_x", "slide", "x")
    cx.armature = CARRIAGE_ARMATURE

    m, I = inert["sprung"]
    sprung = _add_body(carriage, "sprung", (0.0, 0.0, 0.0), m, I)
    _add_joint(sprung, "sprung_z", "slide", "z")
    if vehicle == "13dof":
        _add_joint(sprung, "sprung_y", "slide", "y")
    _add_joint(sprung, "sprung_pitch", "hinge", "y")
    _add_joint(sprung, "sprung_roll", "hinge", "x")
    _visual(sprung, shapes, "box", (p.WB / 2 + 0.3, p.L1 + p.L0, p.h / 2),
            ((p.WB1 - p.WB2) / 2, 0.0, 0.0), rgba=(0.85, 0.65, 0.1, 1.0))
    _visual(sprung, shapes, "box", (p.L / 2 + 0.2, p.B / 2 + 0.1, 0.05),
            (p.acc_front_x - p.L / 2, 0.0, p.cab_floor_z), rgba=(0.3, 0.3, 0.35, 1.0))
    _visual(sprung, shapes, "cylinder", (0.1, p.T), (p.WB1, 0.0, -(H - p.R)), axis="y")
    _add_sensor_sites(sprung, p)

    attach = {}   # wheel -> (body, pos in that body)
    if vehicle == "13dof":
        lo = p.L0 / 2
        L = p.L1 + p.L0
        m, I = inert["link_right"]
        link3 = _add_body(sprung, "link_right", geo["link_right"], m, I)
        _add_joint(link3, "bush3s_z", "slide", "z", pos=(0, lo, 0), k=p.kz, c=p.cz)
        _add_joint(link3, "bush3s_y", "slide", "y", pos=(0, lo, 0), k=p.ky, c=p.cy)
        _add_joint(link3, "bush3s_t", "hinge", "x", pos=(0, lo, 0), k=p.kt, c=p.ct)
        _visual(link3, shapes, "box", (0.05, lo, 0.05), (0, 0, 0), rgba=(0.2, 0.4, 0.8, 1.0))
        m, I = inert["axle"]
        rel = np.subtract(geo["axle"], geo["link_right"])
        axle = _add_body(link3, "axle", rel, m, I)
        anchor = (0.0, -L, p.h1)       # right axle-side bushing, axle frame
        _add_joint(axle, "bush3u_z", "slide", "z", pos=anchor, k=p.kz, c=p.cz)
        _add_joint(axle, "bush3u_y", "slide", "y", pos=anchor, k=p.ky, c=p.cy)
        _add_joint(axle, "bush3u_t", "hinge", "x", pos=anchor, k=p.kt, c=p.ct)
        _visual(axle, shapes, "cylinder", (0.1, p.T), (0, 0, 0), axis="y")
        m, I = inert["link_left"]
        rel = np.subtract(geo["link_left"], geo["axle"])
        link4 = _add_body(axle, "link_left", rel, m, I)
        _add_joint(link4, "bush4u_z", "slide", "z", pos=(0, lo, 0), k=p.kz, c=p.cz)
        _add_joint(link4, "bush4u_y", "slide", "y", pos=(0, lo, 0), k=p.ky, c=p.cy)
        _add_joint(link4, "bush4u_t", "hinge", "x", pos=(0, lo, 0), k=p.kt, c=p.ct)
        _visual(link4, shapes, "box", (0.05, lo, 0.05), (0, 0, 0), rgba=(0.2, 0.4, 0.8, 1.0))
        # the cut: left sprung-side bushing, one site on each side
        sprung.add_site(name="bush4s_sprung", pos=_v6((-p.WB2, p.L1, -p.h)))
        link4.add_site(name="bush4s_link", pos=_v6((0.0, -lo, 0.0)))
        for i, (x, y) in enumerate(geo["wheel_xy"]):
            attach[i] = (sprung, (x, y, -H)) if i < 2 else (axle, (0.0, y, -p.R))
    else:
        _visual(sprung, shapes, "cylinder", (0.1, p.T), (-p.WB2, 0.0, -(H - p.R)), axis="y")
        for i, (x, y) in enumerate(geo["wheel_xy"]):
            attach[i] = (sprung, (x, y, -H))
    for i, (body, pos) in attach.items():
        body.add_site(name=f"tire{i + 1}_attach", pos=_v6(pos))

    for i, (x, y) in enumerate(geo["wheel_xy"]):
        name = TIRE_BODIES[i]
        if elements == "geometric":
            # the wheel rides its attachment body (front: frame, rear: axle) on a slide
            # along that body's z; the tire spring-damper lives in the slide joint. The
            # body (and its contact sphere) is the wheel centre, R above the attach point
            body, pos = attach[i]
            tb = _add_body(body, name, np.add(pos, (0.0, 0.0, _centre_height(p, elements))),
                           TIRE_MASS_KG, (TIRE_INERTIA,) * 3)
            tz = _add_joint(tb, f"{name}_z", "slide", "z", k=p.KT, c=p.CT)
            # y-fixed end of the lateral tire spring: on the carriage at the design contact point
            carriage.add_site(name=f"{name}_yref", pos=_v6((x, y, -H)))
        else:
            tb = _add_body(carriage, name, (x, y, -H + SPHERE_RADIUS_M), TIRE_MASS_KG,
                           (TIRE_INERTIA,) * 3)
            tz = _add_joint(tb, f"{name}_z", "slide", "z")
        bonded = tires == "bonded"
        if bonded:
            tz.armature = GROUND_ARMATURE
        # bonded: the sphere only marks the prescribed ground point (no collision)
        sph = tb.add_geom(name=f"{name}_sphere", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                          size=[SPHERE_RADIUS_M, 0.0, 0.0], contype=0 if bonded else 1,
                          conaffinity=0, rgba=[0.1, 0.1, 0.1, 1.0])
        _contact_params(sph, timestep_s)
        above = _centre_height(p, elements)          # sphere centre above its ground point
        _visual(tb, shapes, "cylinder", (p.R, 0.25), (0.0, 0.0, p.R - above),
                axis="y", rgba=(0.15, 0.15, 0.15, 0.6))
        tb.add_site(name=f"{name}_touch", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                    size=[2 * SPHERE_RADIUS_M, 0.0, 0.0])
        tb.add_site(name=f"{name}_ground", pos=[0.0, 0.0, _r6(-above)])
    return spec


def _add_hfield(spec, hf: Heightfield, lift_m: float = 0.0):
    z = np.asarray(hf.z_m, dtype=float)
    if z.ndim != 2 or min(z.shape) < 2 or not np.all(np.isfinite(z)):
        raise EngineError(f"hfield: z_m must be a finite (ny >= 2, nx >= 2) grid, got shape {z.shape}")
    a = hf.mujoco_hfield()          # the grid's own placement (row 0 = -y, column 0 = -x)
    h = spec.add_hfield(name="terrain", nrow=a.nrow, ncol=a.ncol, size=list(a.size))
    h.userdata = a.data.ravel()      # numpy float32 straight in: a list would be 8x its size
    return spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_HFIELD,
                                   hfieldname="terrain", pos=list(np.add(a.pos, (0.0, 0.0, lift_m))),
                                   contype=0, conaffinity=1, rgba=[0.45, 0.4, 0.3, 1.0])


def _add_sensor_sites(sprung, p):
    pts = output_points(p)
    def at(name):
        x, y_right, Hh, _ = pts[name]
        return _v6((x, -y_right, Hh))
    sprung.add_site(name="seat", pos=at("seat_z"))
    sprung.add_site(name="acc_rear_left", pos=at("acc1_x"))      # accelerometers 1, 2, 3
    sprung.add_site(name="acc_under_seat", pos=at("acc4_z"))
    sprung.add_site(name="acc_front_left", pos=at("acc5_z"))
    sprung.add_site(name="acc_front_right", pos=at("acc6_z"))
    sprung.add_site(name="cab", pos=_v6((p.lx, 0.0, p.cab_floor_z)))


def _add_sensors(spec):
    S = mujoco.mjtSensor
    site = mujoco.mjtObj.mjOBJ_SITE
    def add(name, kind, obj, objtype=site, **kw):
        spec.add_sensor(name=name, type=kind, objtype=objtype, objname=obj, **kw)
    for name, s in zip(("seat_acc", "acc_rear_left", "acc_under_seat", "acc_front_left",
                        "acc_front_right"), ACCELEROMETER_SITES):
        add(name, S.mjSENS_ACCELEROMETER, s)
    add("cab_angacc", S.mjSENS_FRAMEANGACC, "cab")
    add("cab_gyro", S.mjSENS_GYRO, "cab")
    for i, name in enumerate(TIRE_BODIES, start=1):
        add(f"tire{i}_touch", S.mjSENS_TOUCH, f"{name}_touch")
        add(f"tire{i}_defl", S.mjSENS_TENDONPOS, f"tire{i}", objtype=mujoco.mjtObj.mjOBJ_TENDON)
        add(f"tire{i}_defl_rate", S.mjSENS_TENDONVEL, f"tire{i}", objtype=mujoco.mjtObj.mjOBJ_TENDON)
        add(f"path{i}", S.mjSENS_FRAMEPOS, f"{name}_ground")
    add("carriage_v", S.mjSENS_JOINTVEL, "carriage_x", objtype=mujoco.mjtObj.mjOBJ_JOINT)
    # kinematics inside the native rollout (KIN_PREFIX; EngineModel.kinematic_sensors):
    # body poses for playback, the sphere centres (wheel x, y, bottom z) and the
    # accelerometer sites' orientations (gravity removal), every step, exact
    O = mujoco.mjtObj
    for b in spec.bodies[1:]:
        add(f"{KIN_PREFIX}pos_{b.name}", S.mjSENS_FRAMEPOS, b.name, objtype=O.mjOBJ_XBODY)
        add(f"{KIN_PREFIX}quat_{b.name}", S.mjSENS_FRAMEQUAT, b.name, objtype=O.mjOBJ_XBODY)
    for i, name in enumerate(TIRE_BODIES, start=1):
        add(f"{KIN_PREFIX}centre{i}", S.mjSENS_FRAMEPOS, f"{name}_sphere", objtype=O.mjOBJ_GEOM)
    # the world's z axis in each accelerometer site's frame, R^T e_z: at rest the
    # accelerometer reads G R^T e_z (gravity along -z), so removing gravity is one
    # product per step, not a rotation; adjacent, they are one block of columns
    # (the seat's own accelerometer, when the model has a seat: docs/seat.md 'In the engine')
    seat_top = ("seat_top",) if spec.site("seat_top") is not None else ()
    for s in ACCELEROMETER_SITES + seat_top:
        add(f"{KIN_PREFIX}worldz_site_{s}", S.mjSENS_FRAMEZAXIS, "world", objtype=O.mjOBJ_BODY,
            reftype=site, refname=s)


def add_ground_actuators(spec) -> list:
    """Bonded mode: one actuator a tire slide, the drive of its prescribed ground point.

    Force A ctrl + support - A w_f² z (A = GROUND_ARMATURE + TIRE_MASS_KG): the schedule's
    ctrl (m/s², `ground_schedule`) moves the point along its path; the bias holds the
    static load (``biasprm[0]``, set by `_equilibrium.ground_support`) and corrects drift.
    """
    A = GROUND_ARMATURE + TIRE_MASS_KG
    w = 2 * np.pi * GROUND_FOLLOW_HZ
    acts = []
    for i, name in enumerate(TIRE_BODIES):
        a = spec.add_actuator(name=f"ground{i + 1}", target=f"{name}_z",
                              trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.gainprm[0] = A
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        a.biasprm[1] = -A * w * w
        acts.append(a)
    return acts
