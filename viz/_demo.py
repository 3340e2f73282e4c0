"""A synthetic playback for examples and tests: a skidder-sized set of solids
driving at constant speed over a seeded random terrain. Kinematics only (wheels
follow the ground, the frame follows the wheels); not a dynamics result."""

from __future__ import annotations

import math

import numpy as np

from ._scene import BodyShape, Playback, _bilinear, transform
from ._util import VizError

__all__ = ["demo_playback"]

# Dimensions of a mid-size skidder, m.
_WB, _TRACK, _R_WHEEL, _W_WHEEL = 3.2, 2.2, 0.75, 0.6


def _rpy(roll, pitch, yaw=None):
    """R = Rz(yaw) Ry(pitch) Rx(roll), angles (n,) in rad."""
    yaw = np.zeros_like(roll) if yaw is None else yaw
    return transform.Rotation.from_euler("ZYX", np.column_stack([yaw, pitch, roll]))


def _wxyz(r) -> np.ndarray:
    return r.as_quat(scalar_first=True)


def demo_playback(duration_s: float = 20.0, *, speed_m_s: float = 1.4, rate_hz: float = 100.0,
                  vertical_exaggeration: float = 1.0, seed: int = 0) -> Playback:
    """A `Playback` of 10 bodies (frame, cab, seat, rear axle, two links, four wheels).

    Parameters
    ----------
    duration_s : float
        Record length, s.
    speed_m_s : float
        Forward speed along +x, m/s.
    rate_hz : float
        Sample rate of the poses, Hz.
    vertical_exaggeration : float
        Passed to `Playback`.
    seed : int
        Seed of the terrain's random phases; recorded in the title.

    Returns
    -------
    Playback
        Terrain on a 5 cm grid: a sum of 40 cosines, a few cm rms.
    """
    if not (duration_s > 0 and speed_m_s > 0 and rate_hz > 0):
        raise VizError(f"demo_playback: expected duration_s, speed_m_s, rate_hz > 0, got "
                       f"{duration_s!r}, {speed_m_s!r}, {rate_hz!r}")
    rng = np.random.default_rng(seed)
    length = speed_m_s * duration_s + _WB + 12.0
    x = np.arange(-6.0, length - 6.0, 0.05)
    y = np.arange(-4.0, 4.0 + 1e-9, 0.05)
    gx, gy = np.meshgrid(x, y)
    z = np.zeros_like(gx)
    for _ in range(40):
        wavelength = rng.uniform(1.0, 12.0)
        heading = rng.uniform(-0.6, 0.6)
        amp = 0.012 * (wavelength / 6.0) ** 0.8
        k = 2 * math.pi / wavelength
        z += amp * np.cos(k * (gx * math.cos(heading) + gy * math.sin(heading)) + rng.uniform(0, 2 * math.pi))

    t = np.arange(0.0, duration_s + 1e-9, 1.0 / rate_hz)
    xc = speed_m_s * t                      # frame centre, midway between the axles
    xf, xr = xc + 0.5 * _WB, xc - 0.5 * _WB
    half = 0.5 * _TRACK

    def ground(px, py):
        return _bilinear(x, y, z, px, np.full_like(px, py))

    g1, g2 = ground(xf, -half), ground(xf, half)     # front right, front left
    g3, g4 = ground(xr, -half), ground(xr, half)     # rear right, rear left
    z_front = 0.5 * (g1 + g2) + _R_WHEEL
    z_rear = 0.5 * (g3 + g4) + _R_WHEEL
    roll_front = np.arctan2(g2 - g1, _TRACK)
    roll_axle = np.arctan2(g4 - g3, _TRACK)
    # The rear suspension lets the frame roll less than the rear axle.
    roll_frame = 0.8 * roll_front + 0.2 * roll_axle
    pitch = np.arctan2(z_rear - z_front, _WB)        # +pitch about y: nose down
    z_frame = 0.5 * (z_front + z_rear) + 0.45
    r_frame = _rpy(roll_frame, pitch)
    q_frame = _wxyz(r_frame)
    p_frame = np.column_stack([xc, np.zeros_like(xc), z_frame])

    def on_frame(offset):
        return p_frame + r_frame.apply(np.asarray(offset, float))

    r_axle = _rpy(roll_axle, np.zeros_like(t))
    q_axle = _wxyz(r_axle)
    p_axle = np.column_stack([xr, np.zeros_like(xr), z_rear])
    poses = {
        "frame": np.column_stack([p_frame, q_frame]),
        "cab": np.column_stack([on_frame([0.5, 0.0, 1.25]), q_frame]),
        "rear_axle": np.column_stack([p_axle, q_axle]),
        "seat": np.column_stack([on_frame([0.4, 0.0, 0.95]), q_frame]),
    }
    for name, side in (("link_right", -1.0), ("link_left", 1.0)):
        top = on_frame([-0.5 * _WB, side * 0.75, -0.35])
        bottom = p_axle + r_axle.apply(np.array([0.0, side * 0.75, 0.0]))
        poses[name] = np.column_stack([0.5 * (top + bottom), _wxyz(_rpy(0.5 * (roll_frame + roll_axle), pitch))])
    spin = xc / _R_WHEEL                          # rolling without slip, rad about +y
    for name, px, gr, gl, roll in (("wheel_1", xf, g1, None, roll_front), ("wheel_2", xf, None, g2, roll_front),
                                   ("wheel_3", xr, g3, None, roll_axle), ("wheel_4", xr, None, g4, roll_axle)):
        side = -1.0 if gl is None else 1.0
        gz = gr if gl is None else gl
        p = np.column_stack([px, np.full_like(px, side * half), gz + _R_WHEEL])
        poses[name] = np.column_stack([p, _wxyz(_rpy(roll, np.zeros_like(t)) * _rpy(0 * t, spin))])

    shapes = [
        BodyShape("frame", "box", (5.8, 1.6, 0.6), 0xE0A020),
        BodyShape("cab", "box", (1.6, 1.5, 1.5), 0x3070C0, opacity=0.85),
        BodyShape("rear_axle", "box", (0.35, _TRACK + 0.1, 0.35), 0xC03030),
        BodyShape("seat", "box", (0.5, 0.5, 0.3), 0x202060),
        BodyShape("link_right", "box", (0.6, 0.16, 0.5), 0x30B0B0),
        BodyShape("link_left", "box", (0.6, 0.16, 0.5), 0x30B0B0),
    ] + [BodyShape(f"wheel_{i}", "cylinder", (_R_WHEEL, _W_WHEEL), 0x202020) for i in range(1, 5)]
    return Playback(times_s=t, poses=poses, shapes=shapes, terrain=(x, y, z),
                    vertical_exaggeration=vertical_exaggeration,
                    title=f"demo: synthetic terrain (seed {seed}), {speed_m_s:g} m/s")
