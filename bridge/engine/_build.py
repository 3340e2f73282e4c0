"""`build`: the engine model of a parameter set, from spec to equilibrium to tables; `write_mjcf`.

The steps, each in its own module: the spec (`_spec`: bodies, joints, geoms, sensors;
`_tendons`: the elastic elements that are not joints), the design pose as the
equilibrium (`_equilibrium`) and the tables that read it as the analytic model
(`_coords`). docs/engine.md.

The in-memory model keeps full precision. MuJoCo's XML writer stores 6
significant digits, so a model loaded from mjcf/*.xml differs from `build`'s by
at most 5e-6 relative in any number (tests/test_engine_structure.py bounds it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from skidder import analytic

from skidder.bridge.terrain import Heightfield

from ._coords import _kinematic_table, _qmap, _sensor_table
from ._equilibrium import _preload, _preload_from_flat, _preload_geometric, ground_support
from ._model import (ELEMENTS, GROUND_ARMATURE, TIRE_BODIES, TIRE_MASS_KG, TIRE_MODES, VEHICLES,
                     EngineError, EngineModel, _centre_height, _r6)
from ._seat import add_seat, seat_coords, seat_limits
from ._spec import _add_sensors, _skeleton, add_ground_actuators
from ._tendons import _add_tendons

__all__ = ["build", "write_mjcf"]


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
    add_seat(spec, p, timestep_s, shapes)          # params.seat None: nothing added
    acts = add_ground_actuators(spec) if tires == "bonded" else []
    _add_sensors(spec)
    m = spec.compile()
    if hfield is None and elements == "geometric":
        ref = build(p, tires="contact", elements="linear", hfield=None, vehicle=vehicle,
                    speed_mps=speed_mps, timestep_s=timestep_s)
        qpos_design, tire_static, defl = _preload_geometric(spec, m, ref, p)
    elif hfield is None:
        qpos_design, tire_static, defl = _preload(spec, m, tires)
    else:
        flat = build(p, hfield=None, vehicle=vehicle, tires=tires, speed_mps=speed_mps,
                     timestep_s=timestep_s, elements=elements)
        qpos_design, tire_static, defl = _preload_from_flat(spec, m, flat, hfield)
    seat_limits(spec, m, p.seat)
    support = ground_support(spec, acts, qpos_design) if acts else np.zeros(4)
    qvel_design = np.zeros(m.nv)
    qvel_design[m.joint("carriage_x").dofadr[0]] = _r6(speed_mps)
    spec.add_key(name="design", qpos=qpos_design.tolist(), qvel=qvel_design.tolist())
    m = spec.compile()
    coords = (analytic.COORDS13 if vehicle == "13dof" else analytic.COORDS3) + seat_coords(p)
    qmap = _qmap(m, vehicle, qpos_design, coords)
    return EngineModel(
        spec=spec, model=m, vehicle=vehicle, tires=tires,
        coords=coords,
        qmap=qmap, vmap=qmap.copy(), qpos_design=qpos_design, qvel_design=qvel_design,
        sensors=_sensor_table(m), kinematic_sensors=_kinematic_table(m),
        tire_bodies=TIRE_BODIES, body_shapes=shapes,
        ground_support_n=support, tire_static_n=tire_static, tire_defl_design=defl,
        ground_mass_kg=(GROUND_ARMATURE + TIRE_MASS_KG) if acts else 0.0,
        speed_mps=float(speed_mps), params=p,
        elements=elements, contact_centre_m=_centre_height(p, elements))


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
