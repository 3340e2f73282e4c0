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
    # soft contact + K_geo, integrated as implicitfast integrates them on the installed
    # release, reproduce the engine. MuJoCo >= 4.2 integrates the cross-branch (tire)
    # tendons' damping explicitly and the prediction does the same: measured 5.6e-9
    # (centred differences of mj_step with eps 1e-7), bound 1e-6. Before 4.2 that damping
    # was integrated partly implicitly (4.2's changelog calls it a bug), which the
    # all-implicit prediction does not model: measured 1.3e-3 on 13-DOF contact,
    # 2.0e-4 on 3-DOF contact, 5.6e-9 bonded (docs/engine.md, 'MuJoCo releases'); 3e-3.
    bound = 1e-6 if lz.CROSS_BRANCH_DAMPING_EXPLICIT else 3e-3
    own = np.max(np.abs(le - lp) / np.abs(lp))
    assert own < bound
    # and the release's rule is what makes it hold: the other rule misses by >= 5e-3
    # wherever a tire tendon's damping acts on a body the engine moves (not 3-DOF bonded,
    # whose tire rows are the 1e12 ground points and whose vehicle has no cross-branch
    # tendon of its own)
    if case != ("table3-unsuspended", "3dof", "bonded"):
        zo = np.linalg.eigvals(lz.predicted_transition(
            em, K_geo=li.K_geo, explicit_cross_branch=not lz.CROSS_BRANCH_DAMPING_EXPLICIT)[0])
        ze2, zo = _matched(np.linalg.eigvals(lz.engine_transition(em)), zo)
        lo, le2 = np.log(zo.astype(complex)) / h, np.log(ze2.astype(complex)) / h
        assert np.max(np.abs(le2 - lo) / np.abs(lo)) > max(1e-3, 10 * own)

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


def test_cross_branch_tendons(built):
    """The tire tendons join the carriage's tire body to the vehicle: two branches. The
    loop-closing bushing tendons join link_left to the sprung mass, its ancestor, and the
    lateral tire tendons act on the vehicle's joints alone (their ground end is the
    y-fixed carriage): one branch each."""
    for veh in ("13dof", "3dof"):
        m = built[(veh, "contact")][0].model
        xb = lz.cross_branch_tendons(m)
        names = [m.tendon(t).name for t in range(m.ntendon)]
        assert {n for n, x in zip(names, xb) if x} == {f"tire{i}" for i in range(1, 5)}, names
        C = lz.implicit_damping(m, explicit_cross_branch=True)
        C_all = lz.implicit_damping(m, explicit_cross_branch=False)
        assert np.linalg.norm(C_all - C) > 0


def test_integrator_error_matches_prediction(built):
    """implicitfast's frequency error on the augmented model is about -(zeta_i - zeta_e) w h/2.

    zeta_i is the part of a mode's damping integrated implicitly, zeta_e the explicit
    part: none before MuJoCo 4.2, the cross-branch tire tendons' from 4.2 on
    (docs/engine.md, 'MuJoCo releases'). A scalar oscillator shows both signs: implicit
    damping -zeta w h/2, explicit +zeta w h/2."""
    em, lin, li = built[("13dof", "bonded")]
    h = em.model.opt.timestep
    Phi, M, K, C = lz.predicted_transition(em, K_geo=li.K_geo)
    Ce = lz.explicit_damping_x(em)
    from scipy.linalg import eig
    A_aug = np.block([[np.zeros_like(M), np.eye(len(M))],
                      [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lc, vc = eig(A_aug)
    ld = np.log(np.linalg.eigvals(Phi).astype(complex)) / h
    from scipy.optimize import linear_sum_assignment
    r, c = linear_sum_assignment(np.abs(ld[:, None] - lc[None, :]))
    ld, lc, vc = ld[r], lc[c], vc[:, c]
    osc = (lc.imag > 1.0) & (np.abs(lc) < 2 * np.pi * 30)     # vehicle modes, oscillatory
    w = np.abs(lc[osc])
    zeta = -lc[osc].real / w
    phi = vc[:len(M), osc]
    # each mode's explicit share of 2 zeta w: the Rayleigh quotient phi^H Ce phi / phi^H M phi
    zeta_e = np.real(np.einsum("im,ij,jm->m", phi.conj(), Ce, phi)
                     / np.einsum("im,ij,jm->m", phi.conj(), M, phi)) / (2 * w)
    rel_w = (np.abs(ld[osc]) - w) / w
    # first-order estimate; the exact error differs by O((w h)^2) and by the
    # implicit damping's O(zeta^2 w h): within half of zeta w h/2 + 1e-4
    assert np.all(np.abs(rel_w + (zeta - 2 * zeta_e) * w * h / 2) <= 0.5 * zeta * w * h / 2 + 1e-4)
    if lz.CROSS_BRANCH_DAMPING_EXPLICIT:
        # the tire tendons carry a real share (C_T on the unsprung rows): the split matters
        assert np.max(zeta_e / zeta) > 0.1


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


@pytest.mark.engine
def test_the_tires_start_on_scipys_bilinear_height_of_the_grid():
    """The tire bodies' start heights (`_equilibrium._bilinear`, written out to keep scipy's
    interpolate off a rollout's start) are what scipy's RegularGridInterpolator gives, linear
    with extrapolation, inside and around an uneven grid (rounding only)."""
    from scipy.interpolate import RegularGridInterpolator

    from skidder.bridge.engine._equilibrium import _bilinear

    rng = np.random.default_rng(3)
    xg, yg = np.cumsum(rng.uniform(0.01, 0.1, 40)), np.cumsum(rng.uniform(0.1, 0.5, 5))
    z = rng.standard_normal((5, 40))
    ref = RegularGridInterpolator((yg, xg), z, bounds_error=False, fill_value=None)
    pts = np.column_stack([rng.uniform(xg[0] - 0.2, xg[-1] + 0.2, 500),
                           rng.uniform(yg[0] - 0.3, yg[-1] + 0.3, 500)])
    pts[:5] = np.column_stack([xg[[0, 7, 11, -1, 20]], yg[[0, 2, 4, 1, -1]]])     # nodes
    got = [_bilinear(xg, yg, z, x, y) for x, y in pts]
    np.testing.assert_allclose(got, ref(pts[:, ::-1]), rtol=0, atol=1e-13)   # |z| ~ 3
