"""Where the ground normal acts on a log face: its tilt and its pitch moment about the cg.

    python benchmarks/contact_moment.py [--d 0.2] [--vehicle 13dof] [--elements geometric]

Steps a contact run (disc tires, 5 km/h, log at x = 3 m) and, for each wheel at its
largest horizontal contact force, prints F_x, F_z, the normal's tilt and the pitch moment
of that force about the sprung cg: the vertical part -r_x F_z, the horizontal part r_z F_x
as it acts (through the sphere centre), and as it would act at ground level, R below the
wheel centre (docs/obstacles.md, 'Elements along the real geometry'). With linear
elements the horizontal part goes into the carriage; the moments printed are what it
would make on the frame.
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

from skidder.bridge.engine import build
from skidder.bridge.scenario import Scenario
from skidder.bridge.studies._twin import scenario_heightfield


def measure(d_m=0.2, vehicle="13dof", elements="geometric", *, t_end_s=34.0, every=5):
    s = Scenario.create(vehicle=vehicle, terrain="flat", speed_mps=5 / 3.6, duration_s=16.0,
                        obstacles=[f"log:x=3.0,d={d_m}"], tire_shape="disc", elements=elements)
    p = s.params
    em = build(p, vehicle=vehicle, tires="contact", hfield=scenario_heightfield(s),
               speed_mps=s.speed_mps, elements=elements)
    m, d = em.model, mujoco.MjData(em.model)
    mujoco.mj_resetDataKeyframe(m, d, m.key("design").id)
    sp = m.body("sprung").id
    tb = [m.body(f"tire{i}").id for i in range(1, 5)]
    f6 = np.zeros(6)
    rows = []       # per sample and wheel: F_x, F_z, r_x, r_z (sphere centre rel. cg)
    pitch = 0.0
    for k in range(int(t_end_s / m.opt.timestep)):
        mujoco.mj_step(m, d)
        if k % every:
            continue
        out = np.zeros((4, 4))
        for c in range(d.ncon):
            con = d.contact[c]
            b0, b1 = (m.geom_bodyid[g] for g in con.geom)
            i = tb.index(b1 if b1 in tb else b0)
            mujoco.mj_contactForce(m, d, c, f6)
            F = con.frame.reshape(3, 3).T @ f6[:3]      # on geom 1 (the sphere: geom 0 is the ground)
            if b0 in tb:
                F = -F
            out[i, :2] += F[[0, 2]]
            out[i, 2:] = (d.xpos[tb[i]] - d.xipos[sp])[[0, 2]]
        rows.append(out)
        pitch = max(pitch, abs(d.qpos[m.joint("sprung_pitch").qposadr[0]]))
    A = np.array(rows)
    res = []
    for i in range(4):
        j = int(np.argmax(np.abs(A[:, i, 0])))
        Fx, Fz, rx, rz = A[j, i]
        res.append({"wheel": i + 1, "Fx_n": Fx, "Fz_n": Fz, "tilt_deg": np.degrees(np.arctan2(-Fx, Fz)),
                    "M_vertical_nm": -rx * Fz, "M_horizontal_nm": rz * Fx,
                    # the ground point lies contact_centre_m below the sphere centre
                    "M_horizontal_at_ground_nm": (rz - em.contact_centre_m) * Fx})
    return res, pitch


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--d", type=float, default=0.2)
    ap.add_argument("--vehicle", default="13dof")
    ap.add_argument("--elements", default="geometric")
    a = ap.parse_args()
    res, pitch = measure(a.d, a.vehicle, a.elements)
    print("| wheel | F_x kN | F_z kN | tilt deg | pitch moment kN·m: vertical | horizontal as acting | horizontal at ground |")
    print("|---|---|---|---|---|---|---|")
    for r in res:
        print(f"| {r['wheel']} | {r['Fx_n'] / 1e3:.1f} | {r['Fz_n'] / 1e3:.1f} | {r['tilt_deg']:.1f} | "
              f"{r['M_vertical_nm'] / 1e3:.1f} | {r['M_horizontal_nm'] / 1e3:.1f} | "
              f"{r['M_horizontal_at_ground_nm'] / 1e3:.1f} |")
    print(f"peak |pitch| {pitch:.3f} rad")


if __name__ == "__main__":
    main()
