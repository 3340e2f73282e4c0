"""Where a run's numbers sit in MuJoCo's arrays: state offsets and sensordata columns.

Found once a run from the model as `build` lays it out (`_spec._add_sensors`); the
chunks then read views (slices), not gathers. Also the gravity removal of the
accelerometers, which is one scaled subtraction over two such blocks.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ._model import EngineError

__all__: list[str] = []


def _sphere_geoms(model: mujoco.MjModel, tire_bodies) -> tuple[list[int], float]:
    ids, radii = [], []
    for name in tire_bodies:
        b = model.body(name).id
        # contact mode: the colliding sphere; bonded: the sphere marks the ground point
        gs = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b
              and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
              and model.geom_group[g] == 0]
        if not gs:
            raise EngineError(f"engine: tire body {name!r} carries no sphere geom")
        ids.append(gs[0])
        radii.append(float(model.geom_size[gs[0], 0]))
    if max(radii) - min(radii) > 1e-12:
        raise EngineError(f"engine: tire spheres differ in radius {radii}")
    return ids, radii[0]


def _tire_force_sensors(em) -> list[str]:
    """The contact normal force sensors of wheels 1-4 (skidder.bridge.engine: ``tire{i}_touch``)."""
    names = [f"tire{i}_touch" for i in range(1, 5)]
    missing = [n for n in names if n not in em.sensors]
    if missing:
        raise EngineError(f"engine: no tire contact force sensor {missing[0]!r}")
    return names


def _carriage_dof(model: mujoco.MjModel) -> int:
    for j in range(model.njnt):
        if (model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE and model.jnt_bodyid[j] != 0
                and "carriage" in (model.joint(j).name + model.body(model.jnt_bodyid[j]).name)):
            return int(model.jnt_dofadr[j])
    raise EngineError("engine: no carriage slide joint (a slide joint named '*carriage*')")


def _layout(m: mujoco.MjModel) -> tuple[int, int, int]:
    """Offsets of qpos and qvel inside a FULLPHYSICS state row."""
    # FULLPHYSICS = time, qpos, qvel, act, history, plugin, plastic (in that order)
    return 1, 1 + m.nq, 1 + m.nq + m.nv


def _as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """An arithmetic progression of column indices as a slice (a strided view, no gather;
    3x faster on a chunk's accelerometer columns), else the index array itself."""
    idx = np.asarray(idx, dtype=np.intp)
    if idx.size == 0:
        return idx
    step = int(idx[1] - idx[0]) if idx.size > 1 else 1
    if step > 0 and np.array_equal(idx, idx[0] + step * np.arange(idx.size)):
        return slice(int(idx[0]), int(idx[-1]) + 1, step)
    return idx


def _block(items, width: int) -> slice:
    """The sensordata columns of sensors (adr, dim) of one width, laid one after another
    (as `_add_sensors` adds them): one slice, so that a chunk's values are a view."""
    adr = [a for a, _ in items]
    if not adr or any(d != width for _, d in items) or adr != list(range(adr[0], adr[0] + width * len(adr), width)):
        raise EngineError("engine: kinematic sensors not laid out as built (skidder.bridge.engine.build)")
    return slice(adr[0], adr[0] + width * len(adr))


class _Columns:
    """The sensordata columns a run reads, checked against the layout `build` makes.

    centre_cols: the four sphere centres (a (4, 3) block); nphys: the model's own sensors
    (the kinematic ones follow them); g_cols: the accelerometers' columns; stream: the
    seat's columns of STREAM_CHANNELS (None without a seat accelerometer); names,
    pose_cols: the bodies and their (nb, 7) pos + quat block; defl, rate (bonded) or
    touch (contact): the tire force sensors; iq, iv: qpos, qvel in a FULLPHYSICS row.
    """

    def __init__(self, m: mujoco.MjModel, em, kin: dict, force_names: list[str]):
        self.centre_cols = _block([kin[f"centre{i}"] for i in range(1, 5)], 3)    # (4, 3)
        # the sensors proper come first in sensordata, the kinematic ones after them
        self.nphys = min(adr for adr, _ in kin.values())
        if max(adr + dim for adr, dim in em.sensors.values()) > self.nphys:
            raise EngineError("engine: kinematic sensors must follow the model's own sensors")
        # accelerometers read gravity at rest, R^T up (up = -g = G e_z as built): G times
        # the world's z axis in the site's frame, the site's kin_worldz sensor
        up = -np.asarray(m.opt.gravity, float)
        if up[0] != 0.0 or up[1] != 0.0:
            raise EngineError(f"engine: gravity must point along -z as built; got "
                              f"{m.opt.gravity.tolist()} m/s^2")
        self.g_up = float(up[2])
        acc_cols, z_cols = [], []
        for i in range(m.nsensor):
            if m.sensor_type[i] == mujoco.mjtSensor.mjSENS_ACCELEROMETER:
                adr, _ = kin[f"worldz_site_{m.site(int(m.sensor_objid[i])).name}"]
                acc_cols += [int(m.sensor_adr[i]) + k for k in range(3)]
                z_cols += [adr + k for k in range(3)]
        self.g_cols = np.array(acc_cols, dtype=np.intp)
        # as built both are adjacent blocks: views, no gather (3x cheaper a chunk)
        self._g_at, self._g_from = _as_slice(self.g_cols), _as_slice(z_cols)
        # the streamed channels (STREAM_CHANNELS): seat z, theta_s'', phi_s'', seat x, y;
        # past the record only the seat's columns get gravity removed
        self.stream = None
        if all(n in em.sensors for n in ("seat_z", "seat_x", "seat_y")):
            cols = [em.sensors[n][0] for n in ("seat_z", "seat_x", "seat_y")]
            rows = [r for r, c in zip((0, 3, 4), cols) if c in acc_cols]
            src = [z_cols[acc_cols.index(c)] for c in cols if c in acc_cols]
            self.stream = {"cols": cols, "g_rows": rows, "g_src": src}
        self.names = tuple(m.body(i).name for i in range(1, m.nbody))
        # pos (3) then quat (4) of each body, body after body: one (nb, 7) block
        if any(kin[f"quat_{b}"][0] != kin[f"pos_{b}"][0] + 3 for b in self.names):
            raise EngineError("engine: kinematic sensors not laid out as built "
                              "(skidder.bridge.engine.build)")
        self.pose_cols = _block([(kin[f"pos_{b}"][0], 7) for b in self.names], 7)
        if em.tires == "bonded":
            self.defl = np.array([em.sensors[f"tire{i}_defl"][0] for i in range(1, 5)])
            self.rate = np.array([em.sensors[f"tire{i}_defl_rate"][0] for i in range(1, 5)])
        else:
            self.touch = np.array([em.sensors[nm][0] for nm in force_names])
        _, self.iq, self.iv = _layout(m)

    def remove_gravity(self, phys: np.ndarray, sens: np.ndarray) -> None:
        """The accelerometers' columns of phys less what each reads at rest, in place."""
        if self.g_cols.size:
            phys[:, self._g_at] -= self.g_up * sens[:, self._g_from]
