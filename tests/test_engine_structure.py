"""Levels 1 and 2 of the cross-check: the engine twin's structure and modes (docs/engine.md)."""

from __future__ import annotations

import numpy as np
import pytest

import mujoco

from skidder import analytic  # noqa: E402
from skidder.analytic import GRAVITY as G, static_tire_loads  # noqa: E402
from skidder.bridge import engine as lz  # noqa: E402
from skidder.bridge import engine as _mjcf  # noqa: E402
from skidder.mjcf import MJCF_DIR  # noqa: E402

pytestmark = pytest.mark.engine

CASES = [("table3", "13dof", "bonded"), ("table3", "13dof", "contact"),
         ("table3-unsuspended", "3dof", "bonded"), ("table3-unsuspended", "3dof", "contact")]
IDS = [f"{v}-{t}" for _, v, t in CASES]


def fro(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


@pytest.fixture(scope="module")
def built():
    out = {}
    for name, veh, tires in CASES:
        p = analytic.load_params(name)
        em = _mjcf.build(p, vehicle=veh, tires=tires)
        lin = analytic.model13(p) if veh == "13dof" else analytic.model3(p)
        out[(veh, tires)] = (em, lin, lz.linearise(em))
    return out


# ----------------------------------------------------------------- level 1: structure

@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_level1_matrices_equal_analytic(built, case):
    em, lin, li = built[case[1:]]
    # M: mj_fullM at the pose, no differencing; the only arithmetic is the map T
    # and the pitch-inertia compensation: rounding, 1e-12.
    assert fro(li.M, lin.M) <= 1e-12
    # K, C: central differences of exactly linear joint and fixed-tendon forces;
    # step 1e-6 on forces up to ~1e5 N gives 1e-16 * 1e5 / 1e-6 / |K| ~ 1e-10.
    assert fro(li.K, lin.K) <= 1e-9
    assert fro(li.C, lin.C) <= 1e-9


def test_level1_gravity_geometric_stiffness(built):
    """Gravity's geometric stiffness: zero for the 3-DOF, the hung chain's for the 13-DOF."""
    em, lin, li = built[("3dof", "bonded")]
    # hinges at the cg and tire bodies on the carriage: no weight changes height
    # to second order; what remains is differencing noise (see K above).
    assert np.linalg.norm(li.K_geo) <= 1e-9 * np.linalg.norm(lin.K)
    em, lin, li = built[("13dof", "bonded")]
    p = em.params
    # axle and links ride the pitch hinge below the cg: a pendulum, +g Σ m depth
    pend = G * (p.mur * (p.h + p.h1) + (p.m3 + p.m4) * p.h)
    i = lin.index("theta_s")
    assert li.K_geo[i, i] == pytest.approx(pend, rel=1e-6)
    # documented size: 0.74 % of |K| (docs/engine.md); bound it at 1 %
    assert np.linalg.norm(li.K_geo) / np.linalg.norm(lin.K) < 0.01


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_design_pose_is_equilibrium(built, case):
    em, lin, _ = built[case[1:]]
    m = em.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("design").id)
    mujoco.mj_forward(m, d)
    # rest values are solved exactly; residual from the tire sinkage secant
    assert np.max(np.abs(d.qacc)) < 1e-6
    np.testing.assert_allclose(em.tire_static_n, static_tire_loads(lin), rtol=1e-9)
    # the ground bears tire spring + tire weight: through the contact, or (bonded)
    # through the prescribed ground points, which have no contact at all
    touch = np.concatenate([em.sensor(d, f"tire{i}_touch") for i in range(1, 5)])
    support = touch if em.tires == "contact" else d.actuator_force
    np.testing.assert_allclose(support, em.tire_static_n + _mjcf.TIRE_MASS_KG * G, rtol=1e-6)
    if em.tires == "bonded":
        assert d.ncon == 0 and np.all(touch == 0.0)
    # accelerometers include gravity: +g on z at rest
    assert em.sensor(d, "seat_z")[0] == pytest.approx(G, rel=1e-9)
    assert d.qvel[m.joint("carriage_x").dofadr[0]] == pytest.approx(5 / 3.6)


# ----------------------------------------------------------------- level 2: modes

def _matched(z_engine, z_pred):
    from scipy.optimize import linear_sum_assignment
    D = np.abs(z_engine[:, None] - z_pred[None, :])
    r, c = linear_sum_assignment(D)
    return z_engine[r], z_pred[c]


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_level2_modes(built, case):
    em, lin, li = built[case[1:]]
    h = em.model.opt.timestep
    ze = np.linalg.eigvals(lz.engine_transition(em))
    Phi, M, K, C = lz.predicted_transition(em, K_geo=li.K_geo)
    zp = np.linalg.eigvals(Phi)
    ze, zp = _matched(ze, zp)
    le, lp = np.log(ze.astype(complex)) / h, np.log(zp.astype(complex)) / h
    # (a) like for like (discrete maps): the analytic rows + tire bodies on MuJoCo's
    # soft contact + K_geo, integrated as implicitfast, reproduce the engine.
    # Measured residual with the contact time constant 4 dt, d = 0.8: <= 1.3e-3 on
    # vehicle modes, <= 1.7e-3 on the contact modes (13-DOF; 3-DOF <= 1.9e-4); with
    # 2 dt, d = 0.9 it was 3.3e-4 / 7.4e-4, so it grows with the contact compliance
    # (not identified; independent of FD step and solver tolerance); 3e-3.
    assert np.max(np.abs(le - lp) / np.abs(lp)) < 3e-3

    # (b) against analytic.modes: each analytic mode has an engine mode whose
    # offset is the integrator's plus the documented model differences.
    from scipy.linalg import eig
    A_aug = np.block([[np.zeros_like(M), np.eye(len(M))],
                      [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lc = eig(A_aug, right=False)                      # augmented model, continuous
    modes = analytic.modes(lin)
    for mode in [md for md in modes if md.damping_ratio < 0.9]:
        w = 2 * np.pi * mode.freq_hz
        zeta = mode.damping_ratio
        la = -zeta * w + 1j * w * np.sqrt(1 - zeta**2)
        j = np.argmin(np.abs(le - la))
        k = np.argmin(np.abs(lc - la))
        err_engine = abs(le[j] - la) / w
        physical = abs(lc[k] - la) / w               # contact, tire mass, gravity
        integrator = zeta * w * h / 2                # docs/engine.md, 'Measured facts': -zeta w h/2
        # the engine sits within the documented differences + 2x the integrator's
        # predicted error + the residual of (a)
        assert err_engine <= physical + 2 * integrator + 1.5e-3, (mode.freq_hz, zeta)
    # The overdamped link modes (analytic: real pairs near 12-18 Hz) become complex
    # pairs in the discrete map (implicit damping splits a near-critical pair), so
    # compare the cluster's invariants: geometric-mean |lam| and sum of lam.
    over = [md for md in modes if md.damping_ratio >= 0.9]
    if over:
        w_a = np.array([2 * np.pi * md.freq_hz for md in over])
        band = (np.abs(le) > 0.8 * w_a.min()) & (np.abs(le) < 1.25 * w_a.max()) & (np.abs(le) < 500)
        cl = le[band]
        assert len(cl) == len(over)
        gm_e, gm_a = np.exp(np.mean(np.log(np.abs(cl)))), np.exp(np.mean(np.log(w_a)))
        # implicitfast with zeta ~ 1: |lam| off by up to w h / 2 (4.7 % at 15 Hz);
        # the decay rate zeta w by up to w h (both factors move: measured -8.5 %);
        # physical differences < 1 % (test (a) pins the exact discrete values)
        assert abs(gm_e / gm_a - 1) <= gm_a * h / 2 + 0.01
        assert abs(np.sum(cl.real) / -np.sum(w_a) - 1) <= gm_a * h + 0.01


def test_integrator_error_matches_prediction(built):
    """implicitfast's frequency error on the augmented model is about -zeta w h/2."""
    em, lin, li = built[("13dof", "bonded")]
    h = em.model.opt.timestep
    Phi, M, K, C = lz.predicted_transition(em, K_geo=li.K_geo)
    from scipy.linalg import eig
    A_aug = np.block([[np.zeros_like(M), np.eye(len(M))],
                      [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lc = eig(A_aug, right=False)
    ld = np.log(np.linalg.eigvals(Phi).astype(complex)) / h
    ld, lc = _matched(ld, lc)
    osc = (lc.imag > 1.0) & (np.abs(lc) < 2 * np.pi * 30)     # vehicle modes, oscillatory
    w = np.abs(lc[osc])
    zeta = -lc[osc].real / w
    rel_w = (np.abs(ld[osc]) - w) / w
    # first-order estimate; the exact error differs by O((w h)^2) and by the
    # implicit damping's O(zeta^2 w h): within half the estimate + 1e-4
    assert np.all(np.abs(rel_w + zeta * w * h / 2) <= 0.5 * zeta * w * h / 2 + 1e-4)


# ----------------------------------------------------------------- files

def _assert_same_xml(a: str, b: str, name: str) -> None:
    import xml.etree.ElementTree as ET

    def numbers(s):
        try:
            return [float(x) for x in s.split()]
        except ValueError:
            return None

    ea, eb = list(ET.fromstring(a).iter()), list(ET.fromstring(b).iter())
    assert [e.tag for e in ea] == [e.tag for e in eb], f"{name} out of date: run `skidder mjcf --out mjcf`"
    for x, y in zip(ea, eb):
        assert x.attrib.keys() == y.attrib.keys(), f"{name}: <{x.tag}> attributes differ"
        for k, v in x.attrib.items():
            na, nb = numbers(v), numbers(y.attrib[k])
            if na is None or nb is None or len(na) != len(nb):
                assert v == y.attrib[k], f"{name}: <{x.tag} {k}> {v!r} != {y.attrib[k]!r}"
            else:
                np.testing.assert_allclose(na, nb, rtol=1e-9, atol=1e-12, err_msg=f"{name}: <{x.tag} {k}>")


@pytest.mark.parametrize("name", ["table3", "table3-unsuspended"])
def test_mjcf_files_in_sync_and_load(tmp_path, name):
    written = _mjcf.write_mjcf(name, tmp_path)
    assert written
    for path in written:
        shipped = MJCF_DIR / path.name
        assert shipped.is_file(), f"{shipped} missing: run `skidder mjcf`"
        # same elements and attributes; numbers equal to 1e-9 relative, 1e-12 absolute:
        # MuJoCo writes values computed at compile time (e.g. a tendon's rest length of
        # ~1e-18, zero up to round-off), whose last bits differ between builds
        _assert_same_xml(path.read_text(), shipped.read_text(), shipped.name)
        m = mujoco.MjModel.from_xml_path(str(shipped))
        tires = "contact" if path.stem.endswith("-contact") else "bonded"
        em = _mjcf.build(analytic.load_params(name),
                         vehicle="3dof" if "unsuspended" in name else "13dof", tires=tires)
        # MJCF keeps 6 significant digits: every number within 5e-6 relative
        for field in ("body_mass", "body_inertia", "jnt_stiffness", "dof_damping",
                      "tendon_stiffness", "tendon_lengthspring", "qpos_spring", "wrap_prm"):
            a, b = getattr(m, field), getattr(em.model, field)
            np.testing.assert_allclose(a, b, rtol=5e-6, atol=1e-9, err_msg=field)


@pytest.mark.parametrize("kwargs, match", [
    ({"vehicle": "7dof"}, "vehicle: '7dof'"),
    ({"tires": "glued"}, "tires: 'glued'"),
    ({"speed_mps": -1.0}, "speed_mps"),
    ({"timestep_s": 0.0}, "timestep_s"),
], ids=["vehicle", "tires", "speed", "timestep"])
def test_build_errors(kwargs, match):
    p = analytic.load_params("table3")
    with pytest.raises(_mjcf.EngineError, match=match):
        _mjcf.build(p, **kwargs)
