"""What every engine module shares: the model's constants, its error and `EngineModel`.

The numbers here are the measured choices of docs/engine.md ('Measured facts', 'Tire
modes'); the topology they build is in `_spec` and docs/engine.md, 'Topology'.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from skidder import analytic
from skidder.analytic import SkidderError

__all__ = ["EngineModel", "EngineError", "ELEMENTS",
           "TIRE_MASS_KG", "SPHERE_RADIUS_M", "SOLIMP_D", "CONTACT_TIMECONST_STEPS",
           "GROUND_ARMATURE", "GROUND_FOLLOW_HZ"]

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

ACCELEROMETER_SITES = ("seat", "acc_rear_left", "acc_under_seat", "acc_front_left", "acc_front_right")
KIN_PREFIX = "kin_"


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
