"""Tests of the records room of skidder.analytic (reading, checks, Eqs. 6/7/16, Welch, exposure) and the
``skidder exposure`` command. Tolerances are derived where they are used;
docs/records.md has the derivations."""

import json
import math

import numpy as np
import pytest
from scipy import signal

from skidder import analytic
from skidder import analytic as R
from skidder.analytic import band_rms
from skidder.analytic import RecordError
from skidder.bridge.cli import main

SEED = 616  # all randomness in this file
V = 5 / 3.6
TERRAIN = analytic.TerrainPSD(1e-4, 1.7528)  # Eq. (17)
P3 = analytic.load_params("table3-unsuspended")
P13 = analytic.load_params("table3")
M3 = analytic.model3(P3)
M13 = analytic.model13(P13)
HEADER = "time_s,acc1_x,acc2_y,acc3_z,acc4_z,acc5_z,acc6_z"
# ISO 2631-1 Sec. 7.2 / Annex A: Wd fore-aft and lateral, Wk vertical (seat), We rotational;
# typed here, not read from the module's AXIS_WEIGHTING (that would check it against itself)
ISO_AXIS_WEIGHTING = {"x": "Wd", "y": "Wd", "z": "Wk", "pitch": "We", "roll": "We"}


@pytest.fixture(scope="module")
def gauss_record():
    """A Gaussian 300 s record of the 3-DOF vehicle, two-track paper-mean input."""
    return R.synthesize_record(M3, TERRAIN, V, duration_s=300, fs_hz=200, seed=SEED,
                               track_model="paper-mean")


# ---------------------------------------------------------------------------
# kinematics: Eqs. (6), (7), (16) against the models' own output rows
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("model", [M3, M13], ids=["3dof", "13dof"])
def test_motion_matrix_is_rigid_body_kinematics(model):
    g = R.geometry_from_params(model.params)
    acc_rows = np.array([model.output_row(c) for c in R.ACC_CHANNELS])
    got = R.motion_matrix(g) @ acc_rows            # motions per unit q
    want = {"x": model.output_row("seat_x"), "y": model.output_row("seat_y"),
            "z": model.output_row("seat_z"), "pitch": model.output_row("theta"),
            "roll": model.output_row("phi"), "z_cg": np.eye(model.n)[model.index("z_s")]}
    for i, name in enumerate(R.MOTIONS):
        # same few products and sums on both sides: round-off of order 1e-16 per term
        np.testing.assert_allclose(got[i], want[name], atol=1e-14, err_msg=name)


def test_roll_is_minus_printed_eq6_and_eq16_uses_printed_sign():
    g = R.Geometry(B=1.1, L=1.3, seat_height=0.4, lx=0.6, ly=0.2)
    acc = np.zeros((1, 6))
    acc[0, R.ACC_CHANNELS.index("acc5_z")] = 1.0        # front left up only
    m = (acc @ R.motion_matrix(g).T)[0]
    roll_eq6 = (1.0 - 0.0) / g.B                      # (z5 - z6) / B as printed
    assert m[R.MOTIONS.index("roll")] == pytest.approx(-roll_eq6, rel=1e-15)
    theta = -1.0 / g.L                                # (z3 - z5) / L
    # Eq. (16) with Eq. (6)'s roll: z4 + lx theta + ly phi_c, phi_c = +roll_eq6
    assert m[R.MOTIONS.index("z_cg")] == pytest.approx(g.lx * theta + g.ly * roll_eq6, rel=1e-15)


# ---------------------------------------------------------------------------
# Welch
# ---------------------------------------------------------------------------

def test_welch_parseval_sinusoid():
    # a sinusoid at a bin frequency with whole cycles per segment: sum(P) df equals
    # the windowed mean square A²/2 exactly (Parseval on each segment's DFT)
    fs, A, f0 = 256.0, 0.7, 3.0
    t = np.arange(int(60 * fs)) / fs
    w = R.welch_psd(A * np.cos(2 * np.pi * f0 * t + 0.3), fs)
    df = w.freq_hz[1]
    assert df == pytest.approx(0.125, rel=1e-12)
    assert w.nperseg == 2048 and w.noverlap == 1536
    assert np.sum(w.psd) * df == pytest.approx(A**2 / 2, rel=1e-10)


def test_welch_dof_matches_design_values():
    # docs/engine.md, 'Measured facts': 75 % Hann, rho = 0.659, 0.167, 0.0075; 300 s of 8 s gives K = 147, nu ~ 153
    w = signal.get_window("hann", 1600)
    rho = [np.dot(w[:-j * 400], w[j * 400:]) / np.dot(w, w) for j in (1, 2, 3)]
    np.testing.assert_allclose(rho, [0.659, 0.167, 0.0075], atol=6e-4)  # printed to 3 digits
    K = 147
    nu = 2 * K / (1 + 2 * sum((1 - j / K) * r**2 for j, r in enumerate(rho, 1)))
    assert R.welch_dof(K, 1600, 1200) == pytest.approx(nu, rel=1e-12)
    lo, hi = R.welch_band(nu)
    assert (lo, hi) == pytest.approx((0.79, 1.24), abs=0.006)   # docs/engine.md, 'Measured facts', two digits


def test_welch_estimates_inside_chi2_band(gauss_record):
    """Welch PSDs of a Gaussian record against the model PSD as Welch sees it."""
    g = R.geometry_from_params(P3)
    w = R.welch_psd(R.motions(gauss_record, g), gauss_record.fs_hz)
    rows = np.array([M3.output_row(r) for r in ("seat_x", "seat_y", "seat_z", "theta", "phi")]
                    + [np.eye(3)[0]])

    def model_psd(f):
        inp = analytic.wheel_input(f, TERRAIN, V, wheelbase_m=P3.WB, half_track_m=P3.T,
                                   track_model="paper-mean")
        return analytic.output_psd(M3, inp, rows)

    sel = (w.freq_hz >= 0.5) & (w.freq_hz <= 20.0)
    E = R.welch_expectation(model_psd, w.freq_hz[sel], w.fs_hz, w.nperseg)
    ratio = w.psd[sel] / E
    lo, hi = R.welch_band(w.dof)
    inside = ((ratio >= lo) & (ratio <= hi)).mean(axis=0)
    # 157 bins; neighbouring Hann bins correlate (rho² 0.44 at one bin), so about 157/1.9
    # ~ 80 independent: binomial sd sqrt(0.05 * 0.95 / 80) = 0.024, 3 sd = 0.073. Near the
    # lightly damped peaks the local dof is below the smooth-spectrum nu (measured over 20
    # seeds: mean coverage 0.92-0.94): allow 0.95 - 0.073 - 0.03 = 0.85.
    assert np.all(inside >= 0.85), inside
    # unbiased: mean ratio 1 within 3 sd, sd = sqrt((2/nu) / 80)
    np.testing.assert_allclose(ratio.mean(axis=0), 1.0, atol=3 * math.sqrt(2 / w.dof / 80))
    # pointwise (not smeared) the same estimates mostly miss the band (docs/engine.md, 'Measured facts': 40-49 %)
    P = model_psd(w.freq_hz[sel])
    r2 = w.psd[sel] / P
    assert np.all(((r2 >= lo) & (r2 <= hi)).mean(axis=0) < 0.7)


def test_record_too_short_for_resolution():
    rec = R.record_from_array(np.random.default_rng(SEED).normal(size=(700, 6)), fs_hz=100.0,
                              source="short.csv")
    with pytest.raises(RecordError, match=r"short.csv: 7 s is too short for a 0.125 Hz "
                       r"resolution: one Welch segment needs 8 s"):
        R.exposure(rec, R.geometry_from_params(P3))


# ---------------------------------------------------------------------------
# exposure
# ---------------------------------------------------------------------------

def test_exposure_rms_matches_linear_model(gauss_record):
    """Band rms from the record against the analytic band rms of the same model."""
    e = R.exposure(gauss_record, R.geometry_from_params(P3))
    # the synthetic record's harmonics: f_j = j / 300 s
    f = np.arange(1, int(60 * 300) + 1) / 300.0
    inp = analytic.wheel_input(f, TERRAIN, V, wheelbase_m=P3.WB, half_track_m=P3.T,
                               track_model="paper-mean")
    rows = np.array([M3.output_row(r) for r in ("seat_x", "seat_y", "seat_z", "theta", "phi")])
    S = analytic.output_psd(M3, inp, rows)
    band = (f >= 0.5) & (f <= 20)
    for j, ax in enumerate(R.AXES):
        for wname, key in ((None, "rms"), (ISO_AXIS_WEIGHTING[ax], "rms_weighted")):
            want = float(band_rms(f, S[:, j], weighting=wname))
            wj = S[band, j] * (1.0 if wname is None else
                               np.abs(analytic.weighting(wname, f[band])) ** 2)
            # each harmonic carries |c|² with c complex Gaussian (var |c|² = 1): the
            # realised ms has relative sd sqrt(sum w²)/sum w; rms half that; 3 sd plus 2 %
            # for Welch's segment average versus the whole record (end segments weigh less)
            tol = 1.5 * math.sqrt(np.sum(wj**2)) / np.sum(wj) + 0.02
            got = getattr(e.axes[ax], key)
            assert got == pytest.approx(want, rel=tol), (ax, key, got, want, tol)


def test_exposure_summary_consistency(gauss_record):
    e = R.exposure(gauss_record, R.geometry_from_params(P3), exposure_h=4.0)
    ax = {k: e.axes[k] for k in R.AXES}
    awx, awy, awz = ax["x"].rms_weighted, ax["y"].rms_weighted, ax["z"].rms_weighted
    # same formulas as skidder.analytic, written out: exact up to round-off
    assert e.a_v == pytest.approx(math.sqrt((1.4 * awx) ** 2 + (1.4 * awy) ** 2 + awz**2), rel=1e-12)
    assert e.A8_eq19 == pytest.approx(e.a_v * math.sqrt(0.5), rel=1e-12)
    assert e.A8_eu == pytest.approx(max(1.4 * awx, 1.4 * awy, awz) * math.sqrt(0.5), rel=1e-12)
    for k in R.AXES:
        yw = R.weighted_band_signal(R.motions(gauss_record, e.geometry)[:, R.MOTIONS.index(k)],
                                    200.0, ISO_AXIS_WEIGHTING[k])
        # the time signal's ms is the whole record's periodogram over the band, the Welch
        # value a segment average of the same: agree within the 2 % of the test above
        assert np.sqrt(np.mean(yw**2)) == pytest.approx(ax[k].rms_weighted, rel=0.02)
        # Gaussian: integral a^4 = 3 sigma^4 T; a^4 has relative variance 96/9 per
        # independent sample, ~2 B T ~ 3000 of them (B ~ 5 Hz of weighted bandwidth):
        # relative sd of VDV^4 ~ 0.06, of VDV ~ 0.015; 4 sd = 6 %
        vdv_gauss = (3 * np.mean(yw**2) ** 2 * gauss_record.duration_s) ** 0.25
        assert ax[k].vdv == pytest.approx(vdv_gauss, rel=0.06)
        # peak of ~3000 independent Gaussian samples: sqrt(2 ln 3000) = 4.0, spread ~0.3
        assert 3.0 < ax[k].crest_factor < 5.5
        assert ax[k].mtvv > ax[k].rms_weighted


def test_exposure_json_keys(gauss_record):
    d = R.exposure(gauss_record, R.geometry_from_params(P3)).as_dict()
    assert set(d["axes"]) == {"x", "y", "z", "pitch", "roll"}
    for a in d["axes"].values():
        assert {"rms", "rms_weighted", "vdv", "crest_factor"} <= set(a)
    assert {"a_v", "A8_eq19", "A8_eu", "eu_class"} <= set(d)
    assert d["eu_class"] in analytic.EU_CLASSES
    json.dumps(d)


def test_compare_exposures_percent(gauss_record):
    g = R.geometry_from_params(P3)
    a = R.exposure(gauss_record, g)
    half = R.record_from_array(gauss_record.acc * 0.5, fs_hz=200.0, source="half")
    b = R.exposure(half, g)
    c = R.compare_exposures(a, b)
    # everything linear in the amplitude halves: -50 % (crest factor unchanged)
    for ax in R.AXES:
        for k in ("rms", "rms_weighted", "vdv"):
            assert c["axes"][ax][k] == pytest.approx(-50.0, abs=1e-9)
        assert c["axes"][ax]["crest_factor"] == pytest.approx(0.0, abs=1e-9)
    assert c["a_v"] == pytest.approx(-50.0, abs=1e-9)


# ---------------------------------------------------------------------------
# reading and writing
# ---------------------------------------------------------------------------

def _small(n=1200, fs=100.0, seed=SEED):
    """A valid small record: 12 s of band-limited noise, ~1 m/s²."""
    rng = np.random.default_rng(seed)
    return R.record_from_array(rng.normal(scale=1.0, size=(n, 6)), fs_hz=fs, source="small")


def test_csv_and_npz_round_trip(tmp_path):
    rec = _small()
    p = tmp_path / "r.csv"
    p.write_text(R.record_to_csv(rec, comments={"seed": 3}))
    back = R.read_record(p)
    # %.9g keeps 9 significant digits: relative error <= 5e-9 of each value
    np.testing.assert_allclose(back.acc, rec.acc, rtol=5e-9, atol=0)
    assert back.fs_hz == pytest.approx(100.0, rel=1e-9) and back.meta == {"seed": 3}
    q = tmp_path / "r.npz"
    q.write_bytes(R.record_to_npz(rec))
    back = R.read_record(q)
    np.testing.assert_array_equal(back.acc, rec.acc)     # binary: exact
    assert back.fs_hz == pytest.approx(100.0, rel=1e-12)


def test_column_map_names_units_and_rate(tmp_path):
    rec = _small()
    names = ["ax", "ay", "z3", "seat", "fl", "fr"]
    lines = ["temp," + ",".join(names)]
    g_std = 9.80665   # m/s² per g: standard gravity (CGPM 1901), independent of the reader
    lines += [",".join(["20.0"] + [f"{v / g_std:.12g}" for v in row]) for row in rec.acc]
    (tmp_path / "g.csv").write_text("\n".join(lines) + "\n")
    (tmp_path / "map.toml").write_text(
        'time_column = ""\nfs_hz = 100.0\nunit = "g"\nignore = ["temp"]\n[columns]\n'
        + "\n".join(f'{c} = "{n}"' for c, n in zip(R.ACC_CHANNELS, names)) + "\n")
    back = R.read_record(tmp_path / "g.csv", column_map=R.load_column_map(tmp_path / "map.toml"))
    np.testing.assert_allclose(back.acc, rec.acc, rtol=1e-11)
    assert back.fs_hz == 100.0


def test_fs_option_without_time_column(tmp_path):
    rec = _small()
    text = ",".join(R.ACC_CHANNELS) + "\n" + "\n".join(",".join(f"{v:.12g}" for v in r) for r in rec.acc)
    (tmp_path / "nt.csv").write_text(text)
    back = R.read_record(tmp_path / "nt.csv", fs_hz=100.0)
    assert back.fs_hz == 100.0 and back.n_time == rec.n_time


def test_remove_mean_records_the_means(tmp_path):
    rec = _small()
    acc = rec.acc.copy()
    acc[:, 2:] += 9.81
    r = R.record_from_array(acc, fs_hz=100.0, remove_mean=True)
    assert r.mean_removed["acc4_z"] == pytest.approx(9.81 + rec.acc[:, 3].mean(), rel=1e-12)
    np.testing.assert_allclose(r.acc.mean(axis=0), 0, atol=1e-12)


# ---------------------------------------------------------------------------
# bad input: (args, exception, match)
# ---------------------------------------------------------------------------

def _rows(rec):
    t = np.arange(rec.n_time) / rec.fs_hz
    return [[f"{t[i]:.6f}"] + [f"{v:.6f}" for v in rec.acc[i]] for i in range(rec.n_time)]


def _write(tmp_path, name, header, rows, pre=""):
    p = tmp_path / name
    p.write_text(pre + header + "\n" + "\n".join(",".join(r) for r in rows) + "\n")
    return p


def _mutate(col, row, value):
    def f(header, rows):
        rows[row][header.split(",").index(col)] = value
        return header, rows
    return f


def _add_mean(col, m):
    def f(header, rows):
        j = header.split(",").index(col)
        for r in rows:
            r[j] = f"{float(r[j]) + m:.6f}"
        return header, rows
    return f


def _time_edit(fn):
    def f(header, rows):
        t = np.array([float(r[0]) for r in rows])
        t = fn(t)
        for r, v in zip(rows, t):
            r[0] = f"{v:.6f}"
        return header, rows
    return f


def _scale(k):
    def f(header, rows):
        return header, [[r[0]] + [f"{float(v) * k:.6f}" for v in r[1:]] for r in rows]
    return f


CSV_ERRORS = [
    # (id, mutation of (header, rows), exception, match)
    ("missing-channel", lambda h, r: (h.replace(",acc6_z", ""), [x[:-1] for x in r]),
     RecordError, r"bad.csv: missing column 'acc6_z'"),
    ("extra-channel", lambda h, r: (h + ",acc7_z", [x + ["0"] for x in r]),
     RecordError, r"bad.csv: extra column 'acc7_z' is not a channel.*ignore"),
    ("duplicate-column", lambda h, r: (h.replace("acc2_y", "acc1_x"), r),
     RecordError, r"bad.csv: column 'acc1_x' appears twice"),
    ("nan", _mutate("acc3_z", 4, "nan"),
     RecordError, r"bad.csv: column acc3_z, row 5 \(line 6\): nan is not a finite number"),
    ("inf", _mutate("acc2_y", 10, "-inf"),
     RecordError, r"bad.csv: column acc2_y, row 11 \(line 12\): -inf is not a finite"),
    ("not-a-number", _mutate("acc4_z", 7, "1.2.3"),
     RecordError, r"bad.csv: column 'acc4_z', row 8 \(line 9\): '1.2.3' is not a number"),
    ("empty-cell", _mutate("acc5_z", 2, ""),
     RecordError, r"bad.csv: column 'acc5_z', row 3 \(line 4\): '' is not a number"),
    ("field-count", lambda h, r: (h, r[:3] + [r[3][:-1]] + r[4:]),
     RecordError, r"bad.csv: row 4 \(line 5\): 6 fields; the header has 7"),
    ("time-backwards", _time_edit(lambda t: np.where(np.arange(t.size) == 20, t[19], t)),
     RecordError, r"bad.csv: column time_s: row 21 \(line 22\): time 0.19 s is not after"),
    ("time-gap", _time_edit(lambda t: np.where(np.arange(t.size) >= 50, t + 0.01, t)),
     RecordError, r"bad.csv: column time_s: row 51 \(line 52\): irregular time step 0.02 s"),
    ("gravity-left-in", _add_mean("acc4_z", 9.81),
     RecordError, r"bad.csv: column acc4_z: mean \d+\.\d+ m/s\^2 is near g: gravity left in"),
    ("gravity-in-g", lambda h, r: _add_mean("acc3_z", 1.0)(*_scale(0.05)(h, r)),
     RecordError, r"bad.csv: column acc3_z: mean \d+\.\d+ near 1 .*record in g with gravity"),
    ("mm-per-s2", _scale(1000.0),
     RecordError, r"bad.csv: column acc1_x, row \d+ \(line \d+\): .* implausible .*wrong units"),
    ("z-offset", _add_mean("acc5_z", 2.0),
     RecordError, r"bad.csv: column acc5_z: mean \d+\.\d+ m/s\^2 is implausible for a vertical"),
    ("xy-mean", _add_mean("acc2_y", 6.0),
     RecordError, r"bad.csv: column acc2_y: mean \d+\.\d+ m/s\^2 is implausible \(more than 0.5 g"),
    ("no-header", lambda h, r: (",".join(r[0]), r[1:]),
     RecordError, r"bad.csv: line 1 is data, not a header"),
]


@pytest.mark.parametrize("mutate, exc, match", [c[1:] for c in CSV_ERRORS],
                         ids=[c[0] for c in CSV_ERRORS])
def test_csv_errors(tmp_path, mutate, exc, match):
    header, rows = mutate(HEADER, _rows(_small(n=200)))
    path = _write(tmp_path, "bad.csv", header, rows)
    with pytest.raises(exc, match=match):
        R.read_record(path)


def _npz(tmp_path, **arrays):
    p = tmp_path / "bad.npz"
    np.savez(p, **arrays)
    return p


def _good_arrays():
    rec = _small(n=200)
    return {c: rec.acc[:, j] for j, c in enumerate(R.ACC_CHANNELS)}


def _drifting_clock(d):
    # steps ramp from -0.9 % to +0.9 % of the nominal (each within the 1 % step check),
    # so the clock falls 0.009 n / 4 = 4.5 steps behind a uniform grid mid-record
    header, rows = _time_edit(lambda t: np.cumsum(np.r_[0.0, np.full(t.size - 1, 0.01) * (
        1 + 0.009 * np.linspace(-1, 1, t.size - 1))]))(HEADER, _rows(_small(n=2000)))
    return R.read_record(_write(d, "bad.csv", header, rows))


OTHER_ERRORS = [
    # (id, call(tmp_path), exception, match)
    ("time-drift", _drifting_clock,
     RecordError, r"bad.csv: column time_s: row \d+ \(line \d+\): time .* s is \d\.\d\d steps "
     r"off a uniform grid"),
    ("unknown-suffix", lambda d: R.read_record(d / "x.txt"),
     RecordError, r"x.txt: unknown record format '.txt'; expected .csv or .npz"),
    ("missing-file", lambda d: R.read_record(d / "none.csv"),
     RecordError, r"none.csv: file does not exist"),
    ("fs-disagrees", lambda d: R.read_record(
        _write(d, "bad.csv", HEADER, _rows(_small(n=200))), fs_hz=50.0),
     RecordError, r"bad.csv: the time column gives 100 Hz but the stated sample rate is 50 Hz"),
    ("no-time-no-fs", lambda d: R.read_record(
        _write(d, "bad.csv", ",".join(R.ACC_CHANNELS), [x[1:] for x in _rows(_small(n=200))])),
     RecordError, r"bad.csv: missing time column 'time_s'.*--fs-hz"),
    ("npz-2d", lambda d: R.read_record(_npz(d, fs_hz=100.0, **(_good_arrays() | {
        "acc3_z": np.zeros((200, 2))}))),
     RecordError, r"bad.npz: array 'acc3_z' has shape \(200, 2\)"),
    ("npz-lengths", lambda d: R.read_record(_npz(d, fs_hz=100.0, **(_good_arrays() | {
        "acc6_z": np.zeros(150)}))),
     RecordError, r"bad.npz: array 'acc6_z' has 150 samples; the others have 200"),
    ("npz-nan", lambda d: R.read_record(_npz(d, fs_hz=100.0, **(_good_arrays() | {
        "acc1_x": np.where(np.arange(200) == 9, np.nan, 0.1)}))),
     RecordError, r"bad.npz: column acc1_x, row 10: nan is not a finite number"),
    ("npz-missing", lambda d: R.read_record(_npz(d, fs_hz=100.0, **{
        k: v for k, v in _good_arrays().items() if k != "acc2_y"})),
     RecordError, r"bad.npz: missing column 'acc2_y'"),
    ("map-unknown-key", lambda d: R.load_column_map(_text(d, "m.toml", 'colums = {}\n')),
     RecordError, r"m.toml: unknown key 'colums'"),
    ("map-bad-unit", lambda d: R.load_column_map(_text(d, "m.toml", 'unit = "ft/s^2"\n')),
     RecordError, r"m.toml: unit = 'ft/s\^2': not a known unit"),
    ("map-bad-channel", lambda d: R.load_column_map(_text(d, "m.toml", '[columns]\nacc9_z = "a"\n')),
     RecordError, r"m.toml: \[columns\] key 'acc9_z' is not a channel"),
    ("geometry-missing", lambda d: R.load_geometry(_text(d, "g.toml", "B = 1.0\nL = 1.2\n")),
     RecordError, r"g.toml: missing 'seat_height'"),
    ("geometry-negative", lambda d: R.load_geometry(_text(
        d, "g.toml", "B = -1.0\nL = 1.2\nseat_height = 0.4\nlx = 0\nly = 0\n")),
     RecordError, r"g.toml: B = -1.0 must be > 0 m"),
    ("band-above-nyquist", lambda d: R.exposure(_small(n=4000, fs=30.0),
                                                R.geometry_from_params(P3)),
     RecordError, r"small: band up to 20 Hz exceeds the Nyquist frequency 15 Hz"),
    ("bad-shape", lambda d: R.record_from_array(np.zeros((10, 5)), fs_hz=100.0),
     RecordError, r"array: acc has shape \(10, 5\); expected \(n_time, 6\)"),
]


def _text(d, name, text):
    p = d / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("call, exc, match", [c[1:] for c in OTHER_ERRORS],
                         ids=[c[0] for c in OTHER_ERRORS])
def test_other_errors(tmp_path, call, exc, match):
    with pytest.raises(exc, match=match):
        call(tmp_path)


# ---------------------------------------------------------------------------
# the command line
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def files(tmp_path_factory, gauss_record):
    d = tmp_path_factory.mktemp("rec")
    a = d / "unsusp.csv"
    a.write_text(R.record_to_csv(gauss_record))
    b = d / "susp.npz"
    b.write_bytes(R.record_to_npz(R.synthesize_record(M13, TERRAIN, V, duration_s=60,
                                                      fs_hz=200, seed=SEED)))
    return d, a, b


def test_cli_exposure_json(files, capsys):
    d, a, _ = files
    assert main(["exposure", str(a), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["records"]) == 1 and out["change_percent"] is None   # one shape, 1 or 2
    assert set(out["records"][0]["axes"]) == set(R.AXES)
    assert {"a_v", "A8_eq19", "A8_eu", "eu_class"} <= set(out["records"][0])


def test_cli_exposure_two_files_table_and_plot(files, capsys):
    d, a, b = files
    assert main(["exposure", str(a), str(b), "--plot", str(d / "fig"),
                 "--out", str(d / "two.json")]) == 0
    text = capsys.readouterr().out
    assert "rms A" in text and "change" in text and "A(8) EU" in text
    assert (d / "fig" / "exposure_psd.png").stat().st_size > 10_000
    two = json.loads((d / "two.json").read_text())
    assert len(two["records"]) == 2 and set(two["change_percent"]["axes"]) == set(R.AXES)


def test_cli_exposure_geometry_file(files, capsys):
    d, a, _ = files
    g = _text(d, "geo.toml", "B = 1.0\nL = 1.2\nseat_height = 0.45\nlx = 0.6047\nly = 0.0\n")
    assert main(["exposure", str(a), "--json", "--geometry", str(g)]) == 0
    with_file = json.loads(capsys.readouterr().out)
    assert main(["exposure", str(a), "--json", "--params", "table3-unsuspended"]) == 0
    with_params = json.loads(capsys.readouterr().out)
    # same geometry, same arithmetic
    assert with_file["records"][0]["axes"] == with_params["records"][0]["axes"]


def test_cli_error_is_one_line_and_writes_nothing(files, tmp_path, capsys):
    d, a, _ = files
    bad = _write(tmp_path, "bad.csv", HEADER, _mutate("acc3_z", 4, "nan")(HEADER, _rows(_small(200)))[1])
    out = tmp_path / "res.json"
    rc = main(["exposure", str(a), str(bad), "--out", str(out), "--plot", str(tmp_path / "fig")])
    cap = capsys.readouterr()
    assert rc == 2 and cap.out == ""
    assert cap.err.count("\n") == 1 and "column acc3_z, row 5 (line 6)" in cap.err
    assert not out.exists() and not (tmp_path / "fig").exists()


def test_mapped_column_named_in_errors(tmp_path):
    names = ["ax", "ay", "z3", "seat", "fl", "fr"]
    header = "time_s," + ",".join(names)
    rows = _mutate("z3", 4, "nan")(header, _rows(_small(n=200)))[1]
    path = _write(tmp_path, "m.csv", header, rows)
    (tmp_path / "map.toml").write_text(
        "[columns]\n" + "\n".join(f'{c} = "{n}"' for c, n in zip(R.ACC_CHANNELS, names)) + "\n")
    with pytest.raises(RecordError, match=r"m.csv: column 'z3' \(acc3_z\), row 5 \(line 6\)"):
        R.read_record(path, column_map=R.load_column_map(tmp_path / "map.toml"))


@pytest.mark.parametrize("meta, match", [
    ('{"seed": 3', r"line 1: the '# meta:' comment is not valid JSON"),
    ("[1, 2]", r"line 1: the '# meta:' comment must be a JSON object"),
], ids=["bad-json", "not-an-object"])
def test_csv_meta_line_is_not_dropped_silently(tmp_path, meta, match):
    path = _write(tmp_path, "bad.csv", HEADER, _rows(_small(n=200)), pre=f"# meta: {meta}\n")
    with pytest.raises(RecordError, match=match):
        R.read_record(path)
