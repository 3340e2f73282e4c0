"""The operator's seat in the linear models: closed forms, the coupled vehicle, bad input.

Expected values come from closed forms and second methods written here (a 1-DOF
transmissibility, a dense 2-DOF solve, the lever rule, the undamped eigenproblem of a
stiffened vehicle), never from skidder's seat module itself.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import linalg
from scipy.stats import norm

from skidder import analytic
from skidder.analytic import SeatError, load_params, load_seat, model3, model13
from skidder.bridge.cli import main

G = analytic.GRAVITY
F = np.linspace(0.0, 30.0, 601)          # Hz, 0 included: every form must hold there
W = 2 * np.pi * F


def _rigid(seat):
    return seat.replace(occupant="rigid")


# ------------------------------------------------------------------ the seat alone

@pytest.mark.parametrize("name", analytic.SEATS)
def test_rigid_occupant_transmissibility_is_the_1dof_closed_form(name):
    s = _rigid(load_seat(name))
    m, k, c = s.mass_kg + s.occupant_mass_kg, s.k_N_m, s.c_Ns_m
    T2 = (k**2 + (c * W) ** 2) / ((k - m * W**2) ** 2 + (c * W) ** 2)
    # the same rational function evaluated two ways: rounding only (~1e-15 relative)
    np.testing.assert_allclose(np.abs(analytic.seat_transmissibility(s, F)) ** 2, T2, rtol=1e-12)
    # travel per unit platform acceleration, -m / (k - m w^2 + j w c), from z_t - z_p
    X = analytic.seat_travel_response(s, F)
    np.testing.assert_allclose(X, -m / (k - m * W**2 + 1j * c * W), rtol=1e-12)
    assert X[0].real == pytest.approx(-m / k, rel=1e-12)        # static sag per m/s^2


def test_shipped_seats_have_their_stated_frequency_and_travel():
    s, c = load_seat("suspension"), load_seat("cushion")
    # the paper's 1.5 Hz and +/- 5 cm; the cushion near 4 Hz (k rounded to 1 N/m: 1e-4)
    assert analytic.seat_natural_frequency(s) == pytest.approx(1.5, rel=1e-4)
    assert (s.travel_up_m, s.travel_down_m) == (0.05, 0.05)
    assert analytic.seat_natural_frequency(c) == pytest.approx(4.0, rel=1e-4)
    for seat in (s, c):
        assert set(seat.notes) == set(analytic.SEAT_FIELDS)     # a provenance note per value
        assert all(isinstance(n, str) and len(n) > 10 for n in seat.notes.values())
    assert "Fairley and Griffin (1989)" in s.notes["occupant"]


def _fg_closed_form(M, f_hz):
    """Fairley and Griffin's normalised 1-DOF model, from the quoted w0 = 31.4 rad/s,
    zeta = 0.475 and the 6 : 45.6 rigid : moving split, scaled to the supported mass M."""
    w0, zeta = 31.4, 0.475
    m1, m2 = M * 6.0 / 51.6, M * 45.6 / 51.6
    k, c = m2 * w0**2, 2 * zeta * m2 * w0
    w = 2 * np.pi * np.asarray(f_hz)
    return m1 + m2 * (k + 1j * w * c) / (k - m2 * w**2 + 1j * w * c)


def test_fairley_griffin_apparent_mass_and_its_resonance():
    s = load_seat("suspension")
    M = s.occupant_mass_kg
    Ma = analytic.occupant_apparent_mass(s, F)
    np.testing.assert_allclose(Ma, _fg_closed_form(M, F), rtol=1e-12)
    assert Ma[0] == pytest.approx(M, rel=1e-15)                  # statically the whole mass
    # the occupant's own mode on a rigid seat: undamped 31.4 rad/s = 5.00 Hz
    m1, m2, k, c = analytic.occupant_elements(s)
    assert math.sqrt(k / m2) / (2 * math.pi) == pytest.approx(5.0, abs=0.005)
    assert c / (2 * math.sqrt(k * m2)) == pytest.approx(0.475, rel=1e-12)
    # |M| peaks below f0 for zeta = 0.475: the moving part's base-excitation peak is at
    # r = sqrt(sqrt(1 + 8 zeta^2) - 1) / (2 zeta) = 0.865 (4.32 Hz); the rigid 6/51.6
    # added moves it by under 0.2 Hz. Found on a 0.001 Hz grid: inside 4.2-5.0 Hz.
    f = np.arange(0.5, 10.0, 0.001)
    fpk = f[np.argmax(np.abs(analytic.occupant_apparent_mass(s, f)))]
    r = math.sqrt(math.sqrt(1 + 8 * 0.475**2) - 1) / (2 * 0.475)
    assert 4.2 < fpk < 5.0 and fpk == pytest.approx(5.0 * r, abs=0.2)


def test_fairley_griffin_seat_transmissibility_against_a_2dof_solve():
    """Seat top and occupant as two masses on the shaker, solved densely per frequency."""
    s = load_seat("suspension")
    m1, m2, ko, co = analytic.occupant_elements(s)
    mt = s.mass_kg + m1
    T = np.empty(F.size, complex)
    for i, w in enumerate(W):
        # unknowns z_t, z_o per unit platform displacement; forcing (k + jwc) z_p on z_t
        ks, kq = s.k_N_m + 1j * w * s.c_Ns_m, ko + 1j * w * co
        D = np.array([[ks + kq - mt * w**2, -kq], [-kq, kq - m2 * w**2]])
        T[i] = np.linalg.solve(D, [ks, 0.0])[0]
    np.testing.assert_allclose(analytic.seat_transmissibility(s, F), T, rtol=1e-10)
    # travel and transmissibility are one motion: z_t - z_p = (T - 1) z_p, z_p = -a_p / w^2
    X = analytic.seat_travel_response(s, F[1:])
    np.testing.assert_allclose(1 - W[1:] ** 2 * X, T[1:], rtol=1e-10)
    # the platform's force is (seat mass + occupant's apparent mass) times the top's acceleration
    np.testing.assert_allclose(analytic.seat_apparent_mass(s, F),
                               (s.mass_kg + _fg_closed_form(s.occupant_mass_kg, F)) * T, rtol=1e-10)


def test_with_inert_mass_is_a_rigid_75_kg_seat():
    s = load_seat("suspension").with_inert_mass(75.0)
    assert (s.occupant, s.occupant_mass_kg) == ("rigid", 75.0)
    assert "75" in s.notes["occupant_mass_kg"]
    np.testing.assert_array_equal(analytic.occupant_apparent_mass(s, F), np.full(F.size, 75.0))


# ------------------------------------------------------------------ files and Params

def test_vehicle_file_names_a_seat_or_holds_a_table(tmp_path):
    base = load_params("table3")
    assert base.seat is None
    (tmp_path / "named.toml").write_text('base = "table3"\nseat = "suspension"\n')
    (tmp_path / "table.toml").write_text(
        'base = "table3"\n[seat]\nbase = "suspension"\n[seat.values]\n'
        'k_N_m = { value = 5000.0, note = "softer, bench test" }\n')
    (tmp_path / "child.toml").write_text('base = "named.toml"\n')   # inherits the seat
    (tmp_path / "off.toml").write_text('base = "named.toml"\nseat = "none"\n')
    named = load_params(tmp_path / "named.toml")
    assert named.seat == load_seat("suspension") and named != base
    assert hash(named) != hash(base) and {named: 1}[load_params(tmp_path / "child.toml")] == 1
    t = load_params(tmp_path / "table.toml")
    assert t.seat.k_N_m == 5000.0 and t.seat.notes["k_N_m"] == "softer, bench test"
    assert t.seat.c_Ns_m == load_seat("suspension").c_Ns_m
    assert load_params(tmp_path / "off.toml").seat is None
    assert load_params(tmp_path / "off.toml") == base


def test_seat_none_leaves_every_model_bit_for_bit():
    """seat = none by every route builds the very matrices of the set without a seat;
    the seat appends rows and columns and leaves the vehicle's block as it was."""
    for name, build in (("table3", model13), ("table3-unsuspended", model3)):
        p = load_params(name)
        ref = build(p)
        for q in (p.replace(seat="none"), p.replace(seat="suspension").replace(seat=None)):
            m = build(q)
            for attr in ("M", "C", "K", "CF", "KF", "R", "a", "b", "k", "c"):
                assert np.array_equal(getattr(m, attr), getattr(ref, attr)), (name, attr)
            assert (m.coords, m.outputs, m.elements) == (ref.coords, ref.outputs, ref.elements)
        ms = build(p.replace(seat="suspension"))
        n, e = ref.n, len(ref.elements)
        assert ms.coords[:n] == ref.coords and ms.coords[n:] == ("z_seat", "z_occupant")
        assert np.array_equal(ms.M[:n, :n], ref.M)
        assert np.array_equal(ms.a[:e, :n], ref.a) and not ms.a[:e, n:].any()
        assert np.array_equal(ms.R[:len(ref.outputs), :n], ref.R)
        np.testing.assert_array_equal(analytic.static_tire_loads(build(p.replace(seat="none"))),
                                      analytic.static_tire_loads(ref))


# ------------------------------------------------------------------ the coupled vehicle

@pytest.mark.parametrize("build,name", [(model13, "table3"), (model3, "table3-unsuspended")],
                         ids=["13dof", "3dof"])
def test_coupled_seat_moves_as_the_seat_alone_on_the_floor(build, name):
    """The seat top over the floor point under it is the platform transmissibility, and the
    seat's element force is its apparent mass times the floor's acceleration (a second
    method: the closed forms of the seat alone against the coupled model's solve)."""
    seat = load_seat("suspension")
    m = build(load_params(name).replace(seat=seat))
    f = np.linspace(0.2, 20.0, 100)
    w = 2 * np.pi * f
    H = analytic.frf_solve(m, f)                                # (f, q, 4): dense, per frequency
    floor = np.einsum("q,fqw->fw", m.output_row("acc4_z"), H)
    top = np.einsum("q,fqw->fw", m.output_row("seat_top_z"), H)
    T = analytic.seat_transmissibility(seat, f)[:, None]
    scale = np.abs(floor).max()
    # one linear solve per frequency, condition ~1e6: 1e-8 of the largest entry is rounding
    np.testing.assert_allclose(top, T * floor, rtol=0, atol=1e-8 * scale)
    force = analytic.element_transfer(m, f, ["seat"], H=H)[:, 0, :]
    app = analytic.seat_apparent_mass(seat, f)[:, None]
    # tension positive: the seat pulls the floor up when it is stretched; platform force = -F
    expect = -app * (-(w**2)[:, None] * floor)
    np.testing.assert_allclose(force, expect, rtol=0, atol=1e-8 * np.abs(expect).max())


def test_coupled_matrices_symmetric_and_static_equilibrium():
    p = load_params("table3").replace(seat="suspension")
    m = model13(p)
    for X in (m.M, m.C, m.K):
        # K = sum k a^T a is symmetric in exact arithmetic; BLAS rounds the two triangles'
        # sums in different orders: differences of a few ulp of the largest entry
        np.testing.assert_allclose(X, X.T, rtol=0, atol=1e-14 * np.abs(X).max())
    # gravity on every vertical translation; K q = f_g, then each element's force
    masses = np.diag(m.M).copy()
    vertical = [m.index(c) for c in ("z_s", "z_ur", "z3", "z4", "z_seat", "z_occupant")]
    fg = np.zeros(m.n)
    fg[vertical] = -masses[vertical] * G
    q = np.linalg.solve(m.K, fg)
    force = m.k * (m.a @ q)                                     # tension positive
    tires = -force[[m.elements.index(f"tire{i}") for i in range(1, 5)]]
    total = (p.ms + p.mur + p.m3 + p.m4 + p.seat.supported_mass_kg) * G
    assert tires.sum() == pytest.approx(total, rel=1e-12)       # the ground carries it all
    # the seat spring carries seat and occupant, the occupant's spring its moving mass
    m1, m2, _, _ = analytic.occupant_elements(p.seat)
    assert -force[m.elements.index("seat")] == pytest.approx(p.seat.supported_mass_kg * G, rel=1e-10)
    assert -force[m.elements.index("occupant")] == pytest.approx(m2 * G, rel=1e-10)
    # the lever rule (static_tire_loads) agrees with the matrix solve: the vehicle is
    # symmetric (ly = 0), so the roll-indeterminate split is even; rounding only
    np.testing.assert_allclose(tires, analytic.static_tire_loads(m), rtol=1e-9)


def test_seat_mode_on_a_stiff_vehicle_is_the_seat_alone():
    """With the vehicle 1000x stiffer the seat mode tends to sqrt(k/m)/2pi.

    Tolerance: the seat's base is a spring of the vehicle's point stiffness K_pt at the seat
    (inverse of the static compliance r K^-1 r^T), in series with the seat spring; the
    mode then satisfies w^2 = (k/m)(1 - k/(K_pt + k - M_pt w^2)) to first order, so the
    frequency is low by about k / (2 (K_pt - M_pt w^2)). Bounded by k/K_pt / (1 - (f_s/f_v)^2)
    with f_v the stiff vehicle's lowest mode; the undamped eigenproblem, rigid occupant."""
    p = load_params("table3")
    stiff = {k: getattr(p, k) * 1e3 for k in ("KT", "KTY_front", "KTY_rear", "kz", "ky", "kt")}
    seat = _rigid(load_seat("suspension"))
    veh = model13(p.replace(**stiff))
    m = model13(p.replace(**stiff, seat=seat))
    lam, vec = linalg.eigh(m.K, m.M)
    f = np.sqrt(lam) / (2 * np.pi)
    j = int(np.argmax(np.abs(vec[m.index("z_seat")]) ** 2 * np.diag(m.M)[m.index("z_seat")]
                      / np.einsum("ij,i,ij->j", vec, np.diag(m.M), vec)))
    fs = analytic.seat_natural_frequency(seat)
    r = veh.output_row("acc4_z")
    K_pt = 1.0 / (r @ np.linalg.solve(veh.K, r))
    fv = math.sqrt(linalg.eigh(veh.K, veh.M, eigvals_only=True)[0]) / (2 * np.pi)
    bound = seat.k_N_m / K_pt / (1 - (fs / fv) ** 2)
    assert fv > 10 * fs                                         # the premise
    assert abs(f[j] / fs - 1) <= bound and f[j] < fs            # softened, never stiffened
    # and by the first-order amount: the neglected terms are O(k/K_pt) = 1e-5 and
    # O((f_s/f_v)^2) = 2e-3 of it, so 5 % is generous and still fails a wrong K_pt
    assert f[j] / fs - 1 == pytest.approx(-seat.k_N_m / (2 * K_pt), rel=0.05)


def test_seat_exposure_is_the_transmissibility_of_the_floor_spectrum():
    p = load_params("table3").replace(seat="suspension")
    m = model13(p)
    f = 0.1 + 0.01 * np.arange(2991)
    inp = analytic.wheel_input(f, analytic.terrain("forestry"), 5 / 3.6, wheelbase_m=p.WB,
                               half_track_m=p.T, seed=7)
    psd = analytic.seat_psd(m, inp)
    T2 = np.abs(analytic.seat_transmissibility(p.seat, f)) ** 2
    X2 = np.abs(analytic.seat_travel_response(p.seat, f)) ** 2
    # the modal-form PSD of two outputs of one solve: rounding of the eigenbasis, 1e-9
    np.testing.assert_allclose(psd[:, 1], T2 * psd[:, 0], rtol=1e-9, atol=1e-12 * psd[:, 0].max())
    np.testing.assert_allclose(psd[:, 2], X2 * psd[:, 0], rtol=1e-9, atol=1e-12 * psd[:, 2].max())
    e = analytic.seat_exposure(m, inp, exposure_h=8.0)
    # Table 4's z (seat_z, the cab point at the seat) is the floor's vertical there
    assert e["floor"]["z_weighted"] == pytest.approx(analytic.ride_rms(m, inp)["weighted"]["z"],
                                                     rel=1e-12)
    sigma = math.sqrt(np.trapezoid(X2 * psd[:, 0], f))
    assert e["travel_rms_m"] == pytest.approx(sigma, rel=1e-8)
    assert e["stop_fraction"] == pytest.approx(2 * norm.cdf(-0.05 / sigma), rel=1e-8)
    # A(8) over 8 h is the largest of 1.4 awx, 1.4 awy, awz
    aw = e["interface"]["z_weighted"]
    assert e["interface"]["a8_eu"] == pytest.approx(
        max(1.4 * e["x_weighted"], 1.4 * e["y_weighted"], aw), rel=1e-12)
    with pytest.raises(SeatError, match="has no seat"):
        analytic.seat_exposure(model13(load_params("table3")), inp)


# ------------------------------------------------------------------ bad input

SUSP = load_seat("suspension")
CUSH = load_seat("cushion")

BAD = [
    (SUSP.replace, dict(travel_up_m=0.0), r"travel_up_m = 0.0 must be > 0 \(m"),
    (SUSP.replace, dict(travel_down_m=-0.01), r"travel_down_m = -0.01 must be > 0"),
    (CUSH.replace, dict(k_N_m=5000.0),
     r"k_N_m = 5000 N/m sags 0.1118 m .* beyond the stroke .* = 0.0455 m: .*bottom stop; "
     r"expected k_N_m >= 1.229e\+04 N/m"),
    (SUSP.replace, dict(kind="air"), r"kind = 'air'; expected one of 'suspension', 'cushion'"),
    (SUSP.replace, dict(occupant="human"), r"occupant = 'human'; expected one of 'rigid'"),
    (SUSP.replace, dict(friction_N=-1.0), r"friction_N = -1.0 must be >= 0 \(N"),
    (SUSP.replace, dict(mass_kg=float("nan")), r"mass_kg = nan must be finite"),
    (SUSP.replace, dict(c_Ns_m="400"), r"c_Ns_m = '400' must be a number \(N\*s/m\)"),
    (SUSP.replace, dict(occupant_mass_kg=0.0), r"occupant_mass_kg = 0.0 must be > 0 for occupant"),
    (SUSP.replace, dict(k_Nm=1.0), r"unknown seat field 'k_Nm'; did you mean 'k_N_m'"),
    (load_seat, ("suspensoin",), r"'suspensoin' is neither a file nor a shipped seat .*did you "
                                 r"mean 'suspension'"),
    (load_params("table3").replace, dict(seat="cusion"), r"did you mean 'cushion'"),
]


@pytest.mark.parametrize("func,args,match", BAD, ids=[
    "travel-up-0", "travel-down-neg", "cushion-bottoms", "kind", "occupant", "friction",
    "nan", "string", "fg-no-mass", "unknown-field", "unknown-seat", "params-seat"])
def test_bad_seat_input_names_field_value_expectation(func, args, match):
    with pytest.raises(SeatError, match=match) as info:
        func(*args) if isinstance(args, tuple) else func(**args)
    assert "\n" not in str(info.value)


def test_bad_seat_file(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('base = "suspension"\n[values]\nk_n_m = 1.0\n')
    with pytest.raises(SeatError, match=r"s.toml: unknown seat field 'k_n_m'; did you mean 'k_N_m'"):
        load_seat(f)
    f.write_text('[values]\nkind = "cushion"\n')
    with pytest.raises(SeatError, match=r"missing seat field 'mass_kg' .* and 9 more"):
        load_seat(f)
    v = tmp_path / "v.toml"
    v.write_text('base = "table3"\n[seat]\nbase = "suspension"\n[seat.values]\ntravel_up_m = 0\n')
    with pytest.raises(SeatError, match=r"v.toml: seat: travel_up_m = 0 must be > 0"):
        load_params(v)


def test_cli_response_seat(capsys, tmp_path):
    out = tmp_path / "out"
    assert main(["response", "--seat", "suspensoin", "--out", str(out)]) == 2
    _, err = capsys.readouterr()
    assert err.count("\n") == 1 and "--seat: 'suspensoin'" in err and "did you mean" in err
    assert not out.exists()                                     # nothing written
    assert main(["response", "--json"]) == 0
    plain = json.loads(capsys.readouterr()[0])
    assert "seat" not in plain
    assert main(["response", "--json", "--seat", "none"]) == 0
    assert json.loads(capsys.readouterr()[0]) == plain           # none: output unchanged
    assert main(["response", "--seat", "suspension", "--exposure-h", "4"]) == 0
    text = capsys.readouterr()[0]
    assert "interface" in text and "A(8) EU" in text and "travel rms" in text


def test_a_refusal_offers_only_what_its_caller_takes():
    # load_seat takes no 'none' (there is no seat to load), a vehicle file's seat does:
    # each message lists the choices of its own caller
    with pytest.raises(analytic.SeatError) as e:
        analytic.load_seat("none")
    assert "'none'" not in str(e.value).split("shipped seat", 1)[1]
    with pytest.raises(analytic.SeatError, match=r"\(cushion, suspension, or 'none'\)"):
        analytic.seat_from_table("nne")
    assert analytic.seat_from_table("none") is None
