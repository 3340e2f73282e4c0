"""Linear 3-DOF (unsuspended) and 13-DOF (suspended) ride models.

Every elastic element is a deflection ``delta = a·q - b·z0`` (Appendix I-1 ... I-8,
Eq. 2 with the Appendix's sign); with V = ½ Σ k delta² and the Rayleigh function
½ Σ c delta_dot², Lagrange gives ``K = Σ k aᵀa``, ``K_F = Σ k aᵀb`` and likewise
C, C_F, so the matrices are symmetric by construction. Derivation and the slips
of the printed Eq. (3): docs/model.md.

Sign conventions (the Appendix's): x forward, y to the left, z up; theta positive
nose down (a point a distance d ahead moves by -d·theta); phi positive lifts the
right side (a point a distance d to the right moves by +d·phi, a point a height H
above the cg moves laterally by +H·phi). Wheels: 1 front right, 2 front left,
3 rear right, 4 rear left.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._params import Params
from ._seat import occupant_elements

__all__ = ["LinearModel", "model13", "model3", "COORDS13", "COORDS3", "rigid_equivalent",
           "output_points", "WHEELS", "SEAT_COORDS", "SEAT_OUTPUTS"]

COORDS13 = ("z_s", "phi_s", "y_s", "theta_s", "z_ur", "phi_ur", "y_ur",
            "z3", "phi3", "y3", "z4", "phi4", "y4")
COORDS3 = ("z_s", "theta_s", "phi_s")
WHEELS = ("front_right", "front_left", "rear_right", "rear_left")
#: Coordinates a seat appends after the vehicle's: the seat top (the seat–occupant
#: interface), m up; the occupant's moving mass (fairley-griffin only), m up.
SEAT_COORDS = ("z_seat", "z_occupant")
#: Outputs a seat appends: the interface's vertical displacement (seat top), the seat's
#: travel (seat top minus seat base, m, positive up) and the occupant's moving mass.
SEAT_OUTPUTS = ("seat_top_z", "seat_travel", "occupant_z")


@dataclass(frozen=True)
class LinearModel:
    """``M q'' + C q' + K q = C_F z0' + K_F z0`` (Eq. 4).

    Attributes
    ----------
    M, C, K : (n_q, n_q) arrays, kg / kg·m², N·s/m ..., N/m ...
    CF, KF : (n_q, 4) arrays, forcing by the wheel-path elevations z0 (wheels 1-4).
    coords : names of q in the paper's order (Eq. 5).
    elements : names of the elastic elements.
    a, b : (n_el, n_q), (n_el, 4) deflection rows, delta = a q - b z0 (m or rad).
    k, c : (n_el,) stiffness and damping of each element.
    outputs : names of the output points (seat, cab accelerometers).
    R : (n_out, n_q) output map, y = R q (Eq. 11).
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    CF: np.ndarray
    KF: np.ndarray
    coords: tuple[str, ...]
    elements: tuple[str, ...]
    a: np.ndarray
    b: np.ndarray
    k: np.ndarray
    c: np.ndarray
    outputs: tuple[str, ...]
    R: np.ndarray
    params: Params = field(repr=False, compare=False)

    @property
    def n(self) -> int:
        """Number of degrees of freedom."""
        return len(self.coords)

    def index(self, name: str) -> int:
        """Position of a coordinate or output name."""
        return self.coords.index(name)

    def output_row(self, name: str) -> np.ndarray:
        """Row of R for an output name."""
        return self.R[self.outputs.index(name)]


def _with_seat(rows, masses, coords, p: Params, out_rows):
    """Append the seat's coordinates, elements, masses and outputs (docs/seat.md).

    The seat base is the point of the sprung body under the seat (the floor point of
    accelerometer 4, at lx ahead, ly right: z_s - lx theta_s + ly phi_s, whatever its
    height); the seat's spring and damper act between it and the seat top z_seat,
    and the occupant's (fairley-griffin) between z_seat and z_occupant. No seat:
    everything returned unchanged, the same objects.
    """
    seat = p.seat
    if seat is None:
        return rows, masses, coords, out_rows
    m_rigid, m_moving, k_o, c_o = occupant_elements(seat)
    fg = m_moving > 0
    q = coords + (SEAT_COORDS if fg else SEAT_COORDS[:1])
    widen = lambda r: list(r) + [0.0] * (len(q) - len(coords))  # noqa: E731
    rows = [(n, widen(a), b, k, c) for n, a, b, k, c in rows]
    base = dict(z_s=-1.0, theta_s=p.lx, phi_s=-p.ly)          # minus the base point's z
    rows.append(("seat", _row(q, z_seat=1.0, **base), [0.0] * 4, seat.k_N_m, seat.c_Ns_m))
    masses = list(masses) + [seat.mass_kg + m_rigid]
    if fg:
        rows.append(("occupant", _row(q, z_occupant=1.0, z_seat=-1.0), [0.0] * 4, k_o, c_o))
        masses.append(m_moving)
    out_rows = {name: widen(r) for name, r in out_rows.items()}
    out_rows["seat_top_z"] = _row(q, z_seat=1.0)
    out_rows["seat_travel"] = _row(q, z_seat=1.0, **base)
    if fg:
        out_rows["occupant_z"] = _row(q, z_occupant=1.0)
    return rows, masses, q, out_rows


def _assemble(rows, masses, coords, params, out_rows) -> LinearModel:
    rows, masses, coords, out_rows = _with_seat(rows, masses, coords, params, out_rows)
    names = tuple(r[0] for r in rows)
    a = np.array([r[1] for r in rows], dtype=float)
    b = np.array([r[2] for r in rows], dtype=float)
    k = np.array([r[3] for r in rows], dtype=float)
    c = np.array([r[4] for r in rows], dtype=float)
    K = a.T @ (k[:, None] * a)
    C = a.T @ (c[:, None] * a)
    KF = a.T @ (k[:, None] * b)
    CF = a.T @ (c[:, None] * b)
    return LinearModel(
        M=np.diag(np.asarray(masses, dtype=float)), C=C, K=K, CF=CF, KF=KF,
        coords=coords, elements=names, a=a, b=b, k=k, c=c,
        outputs=tuple(out_rows), R=np.array(list(out_rows.values()), dtype=float),
        params=params)


def _row(coords, **coef) -> list[float]:
    r = [0.0] * len(coords)
    for name, v in coef.items():
        r[coords.index(name)] = v
    return r


def _wheel(i: int) -> list[float]:
    e = [0.0] * 4
    e[i] = 1.0
    return e


def output_points(p: Params) -> dict[str, tuple[float, float, float, str]]:
    """Output points on the sprung body: (x ahead, y_right, H above cg, axis)."""
    Hs = p.cab_floor_z + p.seat_height
    Hf = p.cab_floor_z
    xr = p.acc_front_x - p.L
    return {
        "seat_x": (p.lx, p.ly, Hs, "x"),
        "seat_y": (p.lx, p.ly, Hs, "y"),
        "seat_z": (p.lx, p.ly, Hs, "z"),
        "acc1_x": (xr, -p.B / 2, Hf, "x"),   # cab floor rear left
        "acc2_y": (xr, -p.B / 2, Hf, "y"),
        "acc3_z": (xr, -p.B / 2, Hf, "z"),
        "acc4_z": (p.lx, p.ly, Hf, "z"),     # under the seat
        "acc5_z": (p.acc_front_x, -p.B / 2, Hf, "z"),  # front left
        "acc6_z": (p.acc_front_x, p.B / 2, Hf, "z"),   # front right
    }


def _output_rows(p: Params, coords) -> dict[str, list[float]]:
    has_y = "y_s" in coords
    rows = {}
    for name, (x, yr, H, axis) in output_points(p).items():
        if axis == "z":
            rows[name] = _row(coords, z_s=1.0, theta_s=-x, phi_s=yr)
        elif axis == "x":
            rows[name] = _row(coords, theta_s=H)
        else:
            rows[name] = _row(coords, phi_s=H, **({"y_s": 1.0} if has_y else {}))
    rows["theta"] = _row(coords, theta_s=1.0)
    rows["phi"] = _row(coords, phi_s=1.0)
    return rows


def model13(p: Params) -> LinearModel:
    """The 13-DOF suspended vehicle (Sec. 2.2, Appendix), q as Eq. (5).

    Parameters
    ----------
    p : Params

    Returns
    -------
    LinearModel
        M, C, K (13, 13); CF, KF (13, 4); outputs seat_x/y/z, acc1_x ... acc6_z,
        theta, phi (displacements in m or rad per unit q). With ``p.seat``, the
        coordinates z_seat (and z_occupant) follow the 13 and the outputs seat_top_z,
        seat_travel (and occupant_z) follow theta, phi (`SEAT_COORDS`, `SEAT_OUTPUTS`).
    """
    p.require("13dof", "model13 (the suspended 13-DOF model)")
    q = COORDS13
    H = p.h + p.h1 + p.R
    lo = p.L0 / 2
    L = p.L1 + p.L0
    rows = [
        # name, a, b, k, c  (Appendix I-1 ... I-8)
        ("tire1", _row(q, z_s=1, phi_s=p.T, theta_s=-p.WB1), _wheel(0), p.KT, p.CT),
        ("tire2", _row(q, z_s=1, phi_s=-p.T, theta_s=-p.WB1), _wheel(1), p.KT, p.CT),
        ("tire3", _row(q, z_ur=1, phi_ur=p.T), _wheel(2), p.KT, p.CT),
        ("tire4", _row(q, z_ur=1, phi_ur=-p.T), _wheel(3), p.KT, p.CT),
        ("tire1_y", _row(q, y_s=1, phi_s=-H), [0] * 4, p.KTY_front, p.CTY),
        ("tire2_y", _row(q, y_s=1, phi_s=-H), [0] * 4, p.KTY_front, p.CTY),
        ("tire3_y", _row(q, y_ur=1, phi_ur=-p.R), [0] * 4, p.KTY_rear, p.CTY),
        ("tire4_y", _row(q, y_ur=1, phi_ur=-p.R), [0] * 4, p.KTY_rear, p.CTY),
        ("susp3_z_s", _row(q, z_s=1, phi_s=p.L1, theta_s=p.WB2, z3=-1, phi3=lo), [0] * 4, p.kz, p.cz),
        ("susp4_z_s", _row(q, z_s=1, phi_s=-p.L1, theta_s=p.WB2, z4=-1, phi4=-lo), [0] * 4, p.kz, p.cz),
        ("susp3_z_u", _row(q, z3=1, phi3=lo, z_ur=-1, phi_ur=-L), [0] * 4, p.kz, p.cz),
        ("susp4_z_u", _row(q, z4=1, phi4=-lo, z_ur=-1, phi_ur=L), [0] * 4, p.kz, p.cz),
        ("susp3_y_s", _row(q, y_s=1, phi_s=-p.h, y3=-1), [0] * 4, p.ky, p.cy),
        ("susp4_y_s", _row(q, y_s=1, phi_s=-p.h, y4=-1), [0] * 4, p.ky, p.cy),
        ("susp3_y_u", _row(q, y3=1, phi_ur=-p.h1, y_ur=-1), [0] * 4, p.ky, p.cy),
        ("susp4_y_u", _row(q, y4=1, phi_ur=-p.h1, y_ur=-1), [0] * 4, p.ky, p.cy),
        ("susp3_t_s", _row(q, phi_s=1, phi3=-1), [0] * 4, p.kt, p.ct),
        ("susp4_t_s", _row(q, phi_s=1, phi4=-1), [0] * 4, p.kt, p.ct),
        ("susp3_t_u", _row(q, phi3=1, phi_ur=-1), [0] * 4, p.kt, p.ct),
        ("susp4_t_u", _row(q, phi4=1, phi_ur=-1), [0] * 4, p.kt, p.ct),
    ]
    masses = [p.ms, p.Ixx, p.ms, p.Iyy, p.mur, p.Ir, p.mur,
              p.m3, p.I3, p.m3, p.m4, p.I4, p.m4]
    return _assemble(rows, masses, q, p, _output_rows(p, q))


def model3(p: Params) -> LinearModel:
    """The 3-DOF unsuspended vehicle (Eqs. 1-2), q = [z_s, theta_s, phi_s].

    Eq. (2) prints (-1)^i for the roll arm, which with Eq. (1) gives a negative
    roll stiffness; the Appendix's (-1)^(i+1) is used (docs/model.md).
    Uses ms, Ixx, Iyy as the whole vehicle's (see `rigid_equivalent`). A seat
    (``p.seat``) appends its coordinates and outputs as in `model13`.
    """
    p.require("3dof", "model3 (the unsuspended 3-DOF model)")
    q = COORDS3
    rows = [
        (f"tire{i + 1}",
         _row(q, z_s=1, theta_s=(-p.WB1 if i < 2 else p.WB2), phi_s=(p.T if i % 2 == 0 else -p.T)),
         _wheel(i), p.KT, p.CT)
        for i in range(4)
    ]
    return _assemble(rows, [p.ms, p.Iyy, p.Ixx], q, p, _output_rows(p, q))


def rigid_equivalent(p: Params) -> dict[str, float]:
    """The 3-DOF vehicle's values when axle and links are welded to the sprung mass.

    The composite mass, cg and inertias (parallel-axis theorem; axle and links as
    point masses in pitch, with their own roll inertias), with every longitudinal
    and vertical position re-referred to the composite cg. Returned as the
    overrides that ``table3-unsuspended.toml`` records.
    """
    p.require("13dof", "rigid_equivalent (welding a suspended vehicle's axle)")
    parts = [  # mass, x ahead, y right, z up (relative to the sprung cg), Ixx own
        (p.ms, 0.0, 0.0, 0.0, p.Ixx),
        (p.mur, -p.WB2, 0.0, -(p.h + p.h1), p.Ir),
        (p.m3, -p.WB2, p.L1 + p.L0 / 2, -p.h, p.I3),
        (p.m4, -p.WB2, -(p.L1 + p.L0 / 2), -p.h, p.I4),
    ]
    m = sum(x[0] for x in parts)
    cx = sum(x[0] * x[1] for x in parts) / m
    cy = sum(x[0] * x[2] for x in parts) / m
    cz = sum(x[0] * x[3] for x in parts) / m
    Ixx = sum(mi * ((yi - cy) ** 2 + (zi - cz) ** 2) + Ii for mi, _, yi, zi, Ii in parts)
    Iyy = p.Iyy + sum(mi * ((xi - cx) ** 2 + (zi - cz) ** 2) for mi, xi, _, zi, _ in parts)
    return {
        "ms": m, "Ixx": Ixx, "Iyy": Iyy,
        "WB1": p.WB1 - cx, "WB2": p.WB2 + cx,
        "lx": p.lx - cx, "ly": p.ly - cy, "acc_front_x": p.acc_front_x - cx,
        "cab_floor_z": p.cab_floor_z - cz,
    }
