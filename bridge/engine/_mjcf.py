"""The skidder as a MuJoCo multibody, built with ``mujoco.MjSpec`` from `analytic.Params`.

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
  sprung-side bushing and closed by three fixed tendons whose coefficients are
  the engine's own site Jacobians at the design pose (``mj_jacSite``).
* Tires: a 20 kg body per wheel on a vertical slide of the carriage, carrying a
  1.5 cm sphere in frictionless (condim 1) contact with the ground; the tire
  spring-damper is a fixed tendon (vehicle contact point z from its site Jacobian
  minus the tire slide), the lateral tire spring a fixed tendon of the contact
  point's y Jacobian. ``elements="geometric"`` (contact only): the wheels ride the
  frame and axle with the tire spring in their slide, the contact sphere at the wheel
  centre, the closing bushing's z, y and the lateral tire springs as site springs on the
  true geometry (docs/obstacles.md). ``tires="bonded"``: no contact; each tire body is the
  ground end of its tire spring and follows the terrain under its wheel
  kinematically (an inertia the tire forces cannot move, driven along the
  path's own acceleration: `ground_schedule`), so the tire can never leave
  the ground (docs/engine.md, 'Tire modes').

The in-memory model keeps full precision. MuJoCo's XML writer stores 6
significant digits, so a model loaded from mjcf/*.xml differs from `build`'s by
at most 5e-6 relative in any number (tests/test_engine_structure.py bounds it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from skidder import analytic
from skidder.analytic import SkidderError
from skidder.analytic import GRAVITY as G, output_points

from skidder.bridge.terrain import Heightfield

__all__ = ["EngineModel", "EngineError", "build", "write_mjcf", "ELEMENTS",
           "TIRE_MASS_KG", "SPHERE_RADIUS_M", "SOLIMP_D", "CONTACT_TIMECONST_STEPS",
           "GROUND_ARMATURE", "GROUND_FOLLOW_HZ", "ground_schedule"]

TIRE_MASS_KG = 20.0          # docs/engine.md, 'Measured facts': 20 kg tire bodies were best (5 and 50 kg worse)
TIRE_INERTIA = 0.1           # kg·m², tire body (a slide only: it never rotates)
SPHERE_RADIUS_M = 0.03       # docs/engine.md, 'Measured facts': 1-2 cm fine on smooth ground, 0.5 cm bad; 1.5 cm fell
                             # through the 4 mm prisms of plowed ground at 2 km/h on a landing (docs/engine.md)
SOLIMP_D = 0.8               # constant over depth (docs/twin.md, 'Contact on the heightfield')
CONTACT_TIMECONST_STEPS = 4  # contact solref time constant in integrator steps (ibid.)
CARRIAGE_ARMATURE = 1e10     # docs/engine.md, 'Measured facts': 1e8 held speed to 1e-5 m/s; 1e10 with large tire forces
CARRIAGE_MASS_KG = 1.0
# bonded ground point: the tire forces (< 1e6 N) move an armature of 1e12 kg by
# F / (A w_f²) < 1e-7 m off its path, 1e-8 of the tire's own compliance 1/K_T
GROUND_ARMATURE = 1e12
GROUND_FOLLOW_HZ = 0.5       # drift correction; far below the vehicle modes (> 1 Hz)

VEHICLES = ("13dof", "3dof")
TIRE_MODES = ("bonded", "contact")
# "linear": fixed tendons at the design pose (exactly linear, level 1); "geometric": each
# wheel body rides its attachment body on a slide along that body's own z carrying the
# tire spring-damper, its contact sphere at the wheel centre (ground raised by R - r); the
# closing bushing's z, y and the lateral tire springs are site springs (`_add_site_spring`)
# on the true relative positions (docs/obstacles.md, 'Elements along the real geometry')
ELEMENTS = ("linear", "geometric")
TIRE_BODIES = ("tire1", "tire2", "tire3", "tire4")   # front right, front left, rear right, rear left


class EngineError(SkidderError):
    """An engine-model argument is invalid; the message names it."""


@dataclass(frozen=True)
class EngineModel:
    """A compiled engine model and what is needed to read it as the analytic model.

    Attributes
    ----------
    spec, model : the MjSpec and its compiled MjModel (``to_xml`` gives the MJCF)
    vehicle : "13dof" | "3dof";  tires : "bonded" | "contact"
    coords : analytic coordinate names (order of q)
    qmap : (n_q, nq) analytic q = qmap @ (qpos - qpos_design), m or rad; the
        engine's body Jacobians at the design pose (first order; docs/engine.md)
    vmap : (n_q, nv) analytic q_dot = vmap @ qvel (equal to qmap: all joints 1-dof)
    qpos_design, qvel_design : (nq,), (nv,) equilibrium pose (carriage x = 0) and
        the initial velocity (carriage at V); also keyframe "design"
    sensors : name -> (adr, dim) into ``data.sensordata``. Accelerometers are in the
        sprung-body frame and include gravity (read +g on z at rest; a tilt theta
        adds +g*theta to x, a roll phi adds +g*phi to y - subtract for the analytic
        outputs). ``cab_angacc`` is ``frameangacc`` (world frame, rad/s²): theta''
        = its y, phi'' = minus its x (MJCF's frameangacc takes no reference
        frame); ``theta_acc`` = its y, ``minus_phi_acc`` = its x. ``tire{i}_defl`` m / ``tire{i}_defl_rate`` m/s:
        the tire tendon (vehicle point z - tire z); dynamic tire force, tension
        positive as analytic.element_force_psd, = KT (defl - tire_defl_design) +
        CT defl_rate. ``tire{i}_touch`` N: contact normal force. ``path{i}_z`` m:
        world z of the sphere bottom (the traversed, sphere-dilated wheel path,
        less the contact penetration).
    kinematic_sensors : name -> (adr, dim) of the sensors the rollout reads the
        kinematics from (sensor names ``kin_`` + name): ``pos_{body}``, ``quat_{body}``
        (w, x, y, z) body frames; ``centre{i}`` tire sphere centres; ``worldz_site_{site}``
        the world's z axis in each accelerometer site's frame. Not part of ``sensors``.
    tire_bodies : body names of wheels 1..4 (front right, front left, rear right, rear left)
    body_shapes : body name -> list of (kind, size, pos, axis): "box" half sizes or
        "cylinder" (radius, half length) along axis "x"/"y"/"z", pos in the body frame, m
    ground_support_n : (4,) bonded: the static force the prescribed ground point
        bears (tire spring preload + tire weight), N; 0 in contact mode
    ground_mass_kg : bonded: the inertia of each ground point's slide (armature + tire
        body), kg, the A of `ground_schedule`; 0 in contact mode
    tire_static_n : (4,) static tire spring compression force at the design pose, N
    tire_defl_design : (4,) tire tendon lengths at the design pose, m
    speed_mps : carriage speed, m/s
    params : the Params the model was built from
    elements : "linear" | "geometric" (`build`)
    contact_centre_m : height of each contact sphere's centre above the ground point it
        traces, m: r (linear elements) or R (geometric: the wheel centre), so that the
        sphere bottom's elevation is the centre's minus r and the ground point's the
        centre's minus this
    """

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    vehicle: str
    tires: str
    coords: tuple[str, ...]
    qmap: np.ndarray
    vmap: np.ndarray
    qpos_design: np.ndarray
    qvel_design: np.ndarray
    sensors: dict
    tire_bodies: tuple[str, ...]
    body_shapes: dict
    ground_support_n: np.ndarray
    tire_static_n: np.ndarray
    tire_defl_design: np.ndarray
    ground_mass_kg: float
    speed_mps: float
    params: analytic.Params = field(repr=False)
    kinematic_sensors: dict = field(default_factory=dict)
    elements: str = "linear"
    contact_centre_m: float = SPHERE_RADIUS_M

    def sensor(self, data: mujoco.MjData | np.ndarray, name: str) -> np.ndarray:
        """The values of one named sensor from an MjData or a sensordata array (..., nsensordata)."""
        adr, dim = self.sensors[name]
        arr = data.sensordata if isinstance(data, mujoco.MjData) else np.asarray(data)
        return arr[..., adr:adr + dim]


def _r6(x: float) -> float:
    """A plain float for the spec (full precision in memory; see the module docstring)."""
    return float(x)


def _v6(xs) -> list[float]:
    return [_r6(x) for x in xs]


def _centre_height(p: analytic.Params, elements: str) -> float:
    """Height of the contact sphere's centre above the ground point it traces, m.

    Linear elements: r (the sphere rests on the ground). Geometric: R, the wheel centre
    (the ground geom is raised by R - r under it)."""
    return float(p.R) if elements == "geometric" else SPHERE_RADIUS_M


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
    # The solver scales its tolerance by the mean diagonal inertia, which the
    # carriage's 1e10 armature inflates ~1e9-fold: at 1e-10 it accepts the warm
    # start after 0 iterations and the contact ignores velocity changes of 1e-7
    # m/s (measured: the tire row's dv'/dv = -26.4 instead of 0.0199). 1e-14
    # restores one Newton iteration per step (exact for these linear constraints).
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


ACCELEROMETER_SITES = ("seat", "acc_rear_left", "acc_under_seat", "acc_front_left", "acc_front_right")
KIN_PREFIX = "kin_"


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
    for s in ACCELEROMETER_SITES:
        add(f"{KIN_PREFIX}worldz_site_{s}", S.mjSENS_FRAMEZAXIS, "world", objtype=O.mjOBJ_BODY,
            reftype=site, refname=s)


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


# --------------------------------------------------------------------------- tendons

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
    -k (L - L_rest) - c dL/dt with b0 = k L_rest (set by the preload). Its damping is
    integrated implicitly by implicitfast, as joint and tendon damping are."""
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


# --------------------------------------------------------------------------- build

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


def _vehicle_dofs(m) -> np.ndarray:
    names = [m.joint(m.dof_jntid[j]).name for j in range(m.nv)]
    return np.array([j for j, n in enumerate(names)
                     if n != "carriage_x" and not n.startswith("tire")], dtype=int)


def _tire_dofs(m) -> np.ndarray:
    return np.array([m.joint(f"{t}_z").dofadr[0] for t in TIRE_BODIES], dtype=int)


def build(params: analytic.Params, *, vehicle: str | None = None, tires: str = "bonded",
          hfield: Heightfield | None = None, speed_mps: float = 5 / 3.6,
          timestep_s: float = 1e-3, elements: str = "linear") -> EngineModel:
    """Build the engine model of a parameter set.

    Parameters
    ----------
    params : analytic.Params (the 3-DOF vehicle reads ms, Ixx, Iyy as the whole vehicle's)
    vehicle : "13dof" (suspended) or "3dof" (unsuspended); default (and it must be)
        the one the parameter set describes, ``params.vehicle``
    tires : "bonded" (no contact: the ground end of each tire spring follows the
        terrain under its wheel kinematically, driven by `ground_schedule`, so the
        tire cannot leave the ground: the linear model's assumption) or "contact"
        (honest one-sided contact of a small sphere with the heightfield)
    hfield : terrain grid, or None for a flat plane at z = 0
    speed_mps : carriage speed V, m/s (initial velocity of keyframe "design")
    timestep_s : integrator step, s (implicitfast); the contact time constant is
        CONTACT_TIMECONST_STEPS dt
    elements : "linear" (fixed tendons at the design pose: exactly the analytic
        structure) or "geometric" (contact only, large-motion geometry: each wheel
        rides its frame or axle on a slide along that body's z carrying the tire
        spring-damper, its contact sphere at the wheel centre so the ground normal
        acts through it; the closing bushing's z and y and the lateral tire springs are
        site springs on the true relative positions; equal to the linear elements at
        the design pose; docs/obstacles.md, 'Elements along the real geometry')

    Returns
    -------
    EngineModel
    """
    if not isinstance(params, analytic.Params):
        raise EngineError(f"params: expected analytic.Params, got {type(params).__name__}")
    vehicle = params.vehicle if vehicle is None else vehicle
    if vehicle not in VEHICLES:
        raise EngineError(f"vehicle: {vehicle!r}; expected one of {', '.join(VEHICLES)}")
    params.require(vehicle, f"the {vehicle} engine model")
    if tires not in TIRE_MODES:
        raise EngineError(f"tires: {tires!r}; expected one of {', '.join(TIRE_MODES)}")
    if elements not in ELEMENTS:
        raise EngineError(f"elements: {elements!r}; expected one of {', '.join(ELEMENTS)}")
    if elements == "geometric" and tires != "contact":
        raise EngineError("elements: 'geometric' needs tires='contact' (a bonded ground point "
                          "is prescribed in world z; its tire spring stays the linear tendon)")
    if not (np.isfinite(speed_mps) and speed_mps >= 0):
        raise EngineError(f"speed_mps: {speed_mps!r} must be finite and >= 0 m/s")
    if not (np.isfinite(timestep_s) and 0 < timestep_s <= 0.01):
        raise EngineError(f"timestep_s: {timestep_s!r} must be in (0, 0.01] s")
    p = params
    shapes: dict = {}
    spec = _skeleton(p, vehicle, tires, hfield, timestep_s, shapes, elements)
    _add_tendons(spec, p, vehicle, elements)
    A = GROUND_ARMATURE + TIRE_MASS_KG
    acts = []
    if tires == "bonded":
        w = 2 * np.pi * GROUND_FOLLOW_HZ
        for i, name in enumerate(TIRE_BODIES):
            # force = A ctrl + support - A w² z: the schedule's ctrl (m/s²) moves the
            # point along its path; the bias holds the static load and corrects drift
            a = spec.add_actuator(name=f"ground{i + 1}", target=f"{name}_z",
                                  trntype=mujoco.mjtTrn.mjTRN_JOINT)
            a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            a.gainprm[0] = A
            a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            a.biasprm[1] = -A * w * w
            acts.append(a)
    _add_sensors(spec)
    m = spec.compile()
    if hfield is None and elements == "geometric":
        qpos_design, tire_static, defl = _preload_geometric(
            spec, m, p, vehicle=vehicle, speed_mps=speed_mps, timestep_s=timestep_s)
    elif hfield is None:
        qpos_design, tire_static, defl = _preload(spec, m, tires)
    else:
        qpos_design, tire_static, defl = _preload_from_flat(
            spec, m, hfield, p, vehicle=vehicle, tires=tires, speed_mps=speed_mps,
            timestep_s=timestep_s, elements=elements)
    support = np.zeros(4)
    if acts:
        # the static load on each ground point at the design pose: tire spring preload
        # plus tire weight (qfrc_passive - qfrc_bias on the tire slides, actuators off)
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
    qvel_design = np.zeros(m.nv)
    qvel_design[m.joint("carriage_x").dofadr[0]] = _r6(speed_mps)
    spec.add_key(name="design", qpos=qpos_design.tolist(), qvel=qvel_design.tolist())
    m = spec.compile()
    qmap = _qmap(m, vehicle, qpos_design)
    return EngineModel(
        spec=spec, model=m, vehicle=vehicle, tires=tires,
        coords=analytic.COORDS13 if vehicle == "13dof" else analytic.COORDS3,
        qmap=qmap, vmap=qmap.copy(), qpos_design=qpos_design, qvel_design=qvel_design,
        sensors=_sensor_table(m), kinematic_sensors=_kinematic_table(m),
        tire_bodies=TIRE_BODIES, body_shapes=shapes,
        ground_support_n=support, tire_static_n=tire_static, tire_defl_design=defl,
        ground_mass_kg=A if acts else 0.0, speed_mps=float(speed_mps), params=p,
        elements=elements, contact_centre_m=_centre_height(p, elements))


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


def _preload_geometric(spec, m, p, **kw):
    """Geometric elements: the linear model's equilibrium, the tire springs moved into slides.

    The vehicle joints' rest values and the bushing / lateral tendons are the linear
    contact model's; each tire slide starts at that model's sinkage s0 (the design pose
    has zero vehicle angles, so the body's z is the world's) and its spring rest value is
    s0 - F_static / K_T, so the slide pushes the wheel down with the static tire load and
    the frame or axle up with it, at the same point as the linear tendon did.
    """
    ref = build(p, tires="contact", elements="linear", hfield=None, **kw)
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


def _preload_from_flat(spec, m, hf, p, **kw):
    """Rest values from the flat-ground model; tire bodies at the terrain under them.

    The design pose (vehicle joints) is the flat-ground equilibrium; each tire
    body starts at its flat sinkage plus the grid's bilinear height at its (x, y).
    The vehicle is exactly at equilibrium where the terrain under the wheels at
    x = 0 is level at z = 0 (a lead-in); otherwise it starts with that offset.
    """
    flat = build(p, hfield=None, **kw)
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
    from scipy.interpolate import RegularGridInterpolator
    interp = RegularGridInterpolator((hf.y_m, hf.x_m), z, bounds_error=False, fill_value=None)
    d = mujoco.MjData(flat.model)
    d.qpos[:] = flat.qpos_design
    mujoco.mj_kinematics(flat.model, d)
    for i, name in enumerate(TIRE_BODIES):
        x, y = d.xpos[flat.model.body(name).id][:2]
        qpos[m.joint(f"{name}_z").qposadr[0]] += float(interp([[y, x]])[0])
    return qpos, flat.tire_static_n, flat.tire_defl_design


def _set_tires(m, d, tir, tire_t, tendon_rest, s):
    d.qpos[:] = 0.0
    d.qvel[:] = 0.0
    for k, j in enumerate(tir):
        d.qpos[m.jnt_qposadr[m.dof_jntid[j]]] = s[k]
        m.tendon_lengthspring[tire_t[k]] = tendon_rest[tire_t[k]] - s[k]


def _qmap(m, vehicle, qpos_design) -> np.ndarray:
    """analytic q from engine joint displacements: the body-cg Jacobians at the design pose.

    z, y: world z, y of the body's cg; theta: rotation about +y (nose down, as the
    Appendix); phi: rotation about -x (the Appendix's phi lifts the right side).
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
    coords = analytic.COORDS13 if vehicle == "13dof" else analytic.COORDS3
    Q = np.array([rows[c] for c in coords])
    keep = np.zeros(m.nv, dtype=bool)
    keep[_vehicle_dofs(m)] = True
    Q[:, ~keep] = 0.0      # carriage and tire slides are not part of q
    Q[np.abs(Q) < 1e-14] = 0.0
    return Q


# --------------------------------------------------------------------------- files

def write_mjcf(params_name: str, out_dir: str | Path) -> list[Path]:
    """Write the MJCF of a shipped parameter set, both tire modes, flat ground.

    The vehicle is the one the set describes (its ``vehicle``). Files: ``<name>.xml`` (bonded, the cross-check
    model) and ``<name>-contact.xml`` (one-sided contact).

    Returns
    -------
    list of Path, the files written.
    """
    from skidder.bridge.io import write_atomic
    p = analytic.load_params(params_name)
    out_dir = Path(out_dir)
    written = []
    for tires, suffix in (("bonded", ""), ("contact", "-contact")):
        em = build(p, tires=tires)
        path = out_dir / f"{Path(params_name).stem}{suffix}.xml"
        write_atomic(path, em.spec.to_xml())
        path.chmod(0o644)
        written.append(path)
    return written
