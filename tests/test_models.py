"""Structure of the linear models: symmetry, definiteness, static gain, rigid limit."""

import numpy as np
import pytest

from skidder import analytic
from skidder.analytic import load_params, model3, model13

P13 = load_params("table3")
P3 = load_params("table3-unsuspended")


@pytest.mark.parametrize("model", [model13(P13), model3(P3)], ids=["13dof", "3dof"])
def test_matrices_symmetric_and_definite(model):
    for name in ("M", "C", "K"):
        X = getattr(model, name)
        # K = sum k a^T a is symmetric up to BLAS summation order (~1e-16 relative)
        np.testing.assert_allclose(X, X.T, rtol=0, atol=1e-13 * np.abs(X).max(), err_msg=name)
    assert np.all(np.linalg.eigvalsh(model.M) > 0)
    assert np.all(np.linalg.eigvalsh(model.K) > 0)
    assert np.all(np.linalg.eigvalsh(model.C) >= -1e-9 * np.abs(model.C).max())


@pytest.mark.parametrize("model", [model13(P13), model3(P3)], ids=["13dof", "3dof"])
def test_uniform_rise_lifts_every_vertical_coordinate_equally(model):
    q = np.linalg.solve(model.K, model.KF @ np.ones(4))
    for name, value in zip(model.coords, q):
        expect = 1.0 if name.startswith("z") else 0.0
        # a rigid translation: cond(K) ~ 1e6 leaves ~1e-10 of round-off
        assert value == pytest.approx(expect, abs=1e-9), name


def test_appendix_rows_reproduce_hand_entries():
    """Spot entries of K derived by hand from the Appendix (docs/model.md)."""
    p, m = P13, model13(P13)
    i = m.index
    H = p.h + p.h1 + p.R
    # sprung roll: front tires T², rear bushings L1², lateral tires and bushings, torsion
    kphi = 2 * p.KT * p.T**2 + 2 * p.kz * p.L1**2 + 2 * p.KTY_front * H**2 + 2 * p.ky * p.h**2 + 2 * p.kt
    assert m.K[i("phi_s"), i("phi_s")] == pytest.approx(kphi, rel=1e-14)
    # pitch: front tires WB1², rear bushings WB2²
    assert m.K[i("theta_s"), i("theta_s")] == pytest.approx(2 * p.KT * p.WB1**2 + 2 * p.kz * p.WB2**2, rel=1e-14)
    # link 3 roll couples to the sprung roll by torsion only, and to z3... by L0/2
    assert m.K[i("phi_s"), i("phi3")] == pytest.approx(-p.kt + p.kz * p.L1 * p.L0 / 2, rel=1e-14)
    # axle roll: tires T², bushings (L1+L0)², lateral R² and h1², torsion
    kur = 2 * p.KT * p.T**2 + 2 * p.kz * (p.L1 + p.L0)**2 + 2 * p.KTY_rear * p.R**2 + 2 * p.ky * p.h1**2 + 2 * p.kt
    assert m.K[i("phi_ur"), i("phi_ur")] == pytest.approx(kur, rel=1e-14)


def test_stiff_suspension_approaches_the_welded_vehicle():
    """13-DOF with a 1e6-times stiffer suspension behaves as the 3-DOF composite.

    Two known modelling differences are removed first: the 3-DOF model has no
    lateral tire springs (set near zero so roll is about the composite cg), and
    the 13-DOF axle does not move fore-aft when the body pitches, so its pitch
    inertia lacks the sum m_i (z_i - z_cg)² of the composite (docs/model.md).
    """
    p = P13.replace(kz=P13.kz * 1e6, ky=P13.ky * 1e6, kt=P13.kt * 1e6,
                    KTY_front=1e-3, KTY_rear=1e-3, CTY=0.0)
    comp = analytic.rigid_equivalent(P13)
    zc = -(P13.mur * (P13.h + P13.h1) + (P13.m3 + P13.m4) * P13.h) / comp["ms"]
    z_terms = (P13.ms * zc**2 + P13.mur * (P13.h + P13.h1 + zc) ** 2
               + (P13.m3 + P13.m4) * (P13.h + zc) ** 2)
    p3 = P13.replace(vehicle="3dof", **{**comp, "Iyy": comp["Iyy"] - z_terms})
    f13 = sorted(m.freq_hz for m in analytic.modes(model13(p)))[1:4]   # [0]: y_s, free
    f3 = sorted(m.freq_hz for m in analytic.modes(model3(p3)))
    # residual compliance of the stiffened suspension ~ K_tire / (1e6 k_susp) ~ 1e-6
    np.testing.assert_allclose(f13, f3, rtol=1e-4)


def test_sprung_mode_frequencies_near_the_paper():
    """Bounce ~2 Hz and pitch ~1.1 Hz (Sec. 5.1) with Table 3 read literally."""
    ms = {m.dominant: m.freq_hz for m in analytic.modes(model13(P13))}
    assert ms["z_s"] == pytest.approx(1.94, abs=0.01)
    assert ms["theta_s"] == pytest.approx(1.10, abs=0.01)


def test_output_rows_geometry():
    m = model13(P13)
    p = P13
    z = m.output_row("seat_z")
    assert z[m.index("z_s")] == 1 and z[m.index("theta_s")] == -p.lx
    # Eq. 6 kinematics: (z5 - z6)/B is minus the roll (phi lifts the right side)
    r = (m.output_row("acc5_z") - m.output_row("acc6_z")) / p.B
    np.testing.assert_allclose(r, -m.output_row("phi"), atol=1e-15)
    t = (m.output_row("acc3_z") - m.output_row("acc5_z")) / p.L
    np.testing.assert_allclose(t, m.output_row("theta"), atol=1e-15)
