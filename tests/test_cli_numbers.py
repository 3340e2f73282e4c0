"""The command line prints the numbers the API computes, and each option acts.

`skidder exposure` against the closed forms of tests/_sines.py and against
`analytic.exposure`; `skidder identify` against `analytic.identify_terrain`;
`skidder response` against `analytic.ride_rms` on an independent, finer grid.
Every option of these commands is exercised at least once.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from skidder import analytic
from skidder.bridge.cli import main

from _sines import DURATION, FS, GEOM, SINES, expected, make_record

G_STD = 9.80665   # m/s² per g (CGPM 1901), the conversion of --units g
# The CSV carries 12 significant figures: relative round-off 5e-13 per sample, far
# below RT_CSV; the JSON carries 17 (repr of a float): exact.
RT_CSV = 1e-9


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def d(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    rec = make_record()
    (d / "sines.csv").write_text(analytic.record_to_csv(rec))
    (d / "louder.csv").write_text(analytic.record_to_csv(make_record(1.5)))
    (d / "geom.toml").write_text("".join(f"{k} = {getattr(GEOM, k)!r}\n"
                                         for k in ("B", "L", "seat_height", "lx", "ly")))
    # the same record in g, renamed columns, no time column, a constant offset on
    # every channel: --map, --units, --fs-hz and --remove-mean must undo all of it
    names = ["ax", "ay", "z3", "seat", "fl", "fr"]
    offset = np.array([0.2, -0.1, 9.81, 9.81, 9.81, 9.81])
    rows = [",".join(f"{v:.12g}" for v in (r + offset) / G_STD) for r in rec.acc]
    (d / "g.csv").write_text(",".join(names) + "\n" + "\n".join(rows) + "\n")
    (d / "map.toml").write_text("[columns]\n" + "".join(
        f'{c} = "{n}"\n' for c, n in zip(analytic.ACC_CHANNELS, names)))
    return d


def exposure_json(capsys, *argv, whole=False):
    """The JSON of `skidder exposure`: the one record's dict (``whole``: everything)."""
    code, out, err = run(capsys, "exposure", *argv, "--json")
    assert code == 0, err
    out = json.loads(out)
    if whole:
        return out
    assert len(out["records"]) == 1 and out["change_percent"] is None
    return out["records"][0]


def assert_numbers(got, exp, rel):
    for ax, e in exp["axes"].items():
        for k in ("rms", "rms_weighted", "vdv", "mtvv"):
            assert got["axes"][ax][k] == pytest.approx(e[k], rel=rel), (ax, k)
        assert got["axes"][ax]["weighting"] == e["weighting"]
        # crest factor: the sampled peak, within cos(pi f/fs) of sqrt 2 (see test_exposure_values)
        assert got["axes"][ax]["crest_factor"] == pytest.approx(
            math.sqrt(2), rel=1 - math.cos(math.pi * SINES[ax][0] / FS))
    for k in ("a_v", "A8_eq19", "A8_eu", "vdv_day"):
        assert got[k] == pytest.approx(exp[k], rel=rel), k
    assert (got["eu_class"], got["eu_class_vdv"]) == (exp["eu_class"], exp["eu_class_vdv"])


# ---------------------------------------------------------------------------
# exposure
# ---------------------------------------------------------------------------

def test_exposure_cli_equals_closed_forms_and_the_api(d, capsys):
    got = exposure_json(capsys, d / "sines.csv", "--geometry", d / "geom.toml", "--exposure-h", 2.5)
    assert_numbers(got, expected(exposure_h=2.5), RT_CSV)
    api = analytic.exposure(analytic.read_record(d / "sines.csv"), GEOM, exposure_h=2.5).as_dict()
    api = json.loads(json.dumps(api, default=float))
    assert got["file"] == str(d / "sines.csv")
    for k in ("a_v", "A8_eq19", "A8_eu", "vdv_day", "eu_class", "eu_class_vdv", "exposure_h"):
        assert got[k] == api[k], k                    # same arithmetic on the same file: exact
    assert got["axes"] == api["axes"]
    assert got["welch"] == api["welch"] == {"resolution_hz": 0.125, "overlap": 0.75,
                                            "n_segments": 29, "dof": api["welch"]["dof"]}
    assert got["exposure_h"] == 2.5 and got["duration_s"] == DURATION and got["fs_hz"] == FS


@pytest.mark.parametrize("hours", [1.0, 8.0, 10.0])
def test_exposure_h_changes_a8_by_exactly_sqrt_t_over_8(d, capsys, hours):
    base = exposure_json(capsys, d / "sines.csv", "--geometry", d / "geom.toml", "--exposure-h", 8)
    got = exposure_json(capsys, d / "sines.csv", "--geometry", d / "geom.toml",
                        "--exposure-h", hours)
    # sqrt(T/8 h) and (T/T_m)^(1/4) are applied to unchanged rms and VDV: round-off only
    assert got["A8_eq19"] == pytest.approx(base["A8_eq19"] * math.sqrt(hours / 8), rel=1e-13)
    assert got["A8_eu"] == pytest.approx(base["A8_eu"] * math.sqrt(hours / 8), rel=1e-13)
    assert got["vdv_day"] == pytest.approx(base["vdv_day"] * (hours / 8) ** 0.25, rel=1e-13)
    assert got["a_v"] == base["a_v"] and got["axes"] == base["axes"]
    assert got["exposure_h"] == hours


def test_exposure_params_geometry_is_the_sets_geometry(d, capsys):
    got = exposure_json(capsys, d / "sines.csv", "--params", "table3")
    api = analytic.exposure(analytic.read_record(d / "sines.csv"),
                            analytic.geometry_from_params(analytic.load_params("table3")))
    assert got["a_v"] == api.a_v and got["geometry"]["B"] == api.geometry.B
    assert got["axes"]["pitch"]["rms"] == api.axes["pitch"].rms


def test_exposure_map_units_fs_and_remove_mean_undo_the_file(d, capsys):
    got = exposure_json(capsys, d / "g.csv", "--geometry", d / "geom.toml", "--map", d / "map.toml",
                        "--units", "g", "--fs-hz", FS, "--remove-mean")
    # the file holds (acc + offset)/g at 12 figures: after * g and the mean removed, the
    # numbers are the clean record's to the CSV's round-off
    assert_numbers(got, expected(), RT_CSV)
    assert got["mean_removed"]["acc3_z"] == pytest.approx(9.81, rel=1e-9)
    assert got["mean_removed"]["acc1_x"] == pytest.approx(0.2, rel=1e-9)


@pytest.mark.parametrize("res, overlap, K", [(0.25, 0.75, 61), (0.125, 0.5, 15)],
                         ids=["res-0.25", "overlap-0.5"])
def test_exposure_resolution_and_overlap_set_the_segments(d, capsys, res, overlap, K):
    got = exposure_json(capsys, d / "sines.csv", "--geometry", d / "geom.toml",
                        "--resolution-hz", res, "--overlap", overlap)
    # K = 1 + (n - nperseg) // (nperseg - noverlap), n = 12800: (12800-800)/200 + 1 = 61,
    # (12800-1600)/800 + 1 = 15
    assert got["welch"]["n_segments"] == K
    assert got["welch"]["resolution_hz"] == res and got["welch"]["overlap"] == overlap
    # unweighted rms is Parseval's A/sqrt 2 at any resolution (sines on every grid's bins)
    assert got["axes"]["z"]["rms"] == pytest.approx(SINES["z"][1] / math.sqrt(2), rel=RT_CSV)


def test_exposure_band_hz_selects_the_sines(d, capsys):
    got = exposure_json(capsys, d / "sines.csv", "--geometry", d / "geom.toml",
                        "--band-hz", 2.5, 20)
    assert got["band_hz"] == [2.5, 20.0]
    assert got["axes"]["x"]["rms"] < 1e-9                   # the 2 Hz sine is outside
    assert got["axes"]["y"]["rms"] == pytest.approx(SINES["y"][1] / math.sqrt(2), rel=RT_CSV)


def test_exposure_out_dir_holds_what_json_prints(d, capsys, tmp_path):
    out = tmp_path / "e"
    code, text, _ = run(capsys, "exposure", d / "sines.csv", "--geometry", d / "geom.toml",
                        "--out", out)
    assert code == 0
    saved = json.loads((out / "exposure.json").read_text())
    assert_numbers(saved["records"][0], expected(), RT_CSV)
    # the table prints the same numbers, rounded as its format says
    e = expected()
    assert f"a_v {e['a_v']:.3f} m/s2" in text
    assert f"EU {e['A8_eu']:.3f} m/s2 (T_e 4 h): {e['eu_class']}" in text
    assert f"daily VDV {e['vdv_day']:.2f} m/s1.75: {e['eu_class_vdv']}" in text
    z = e["axes"]["z"]
    assert f"z     {z['rms']:9.3f}{z['rms_weighted']:9.3f}{z['vdv']:9.3f}{z['mtvv']:9.3f}" in text


def test_exposure_two_files_change_percent(d, capsys):
    got = exposure_json(capsys, d / "sines.csv", d / "louder.csv", "--geometry", d / "geom.toml",
                        whole=True)
    ch = got["change_percent"]
    # the second record is the first x 1.5: +50 % on every amplitude-linear number
    for ax in SINES:
        assert ch["axes"][ax]["rms_weighted"] == pytest.approx(50.0, abs=1e-6)
        assert ch["axes"][ax]["vdv"] == pytest.approx(50.0, abs=1e-6)
    for k in ("a_v", "A8_eq19", "A8_eu"):
        assert ch[k] == pytest.approx(50.0, abs=1e-6)
    assert_numbers(got["records"][1], expected(1.5), RT_CSV)


# ---------------------------------------------------------------------------
# identify
# ---------------------------------------------------------------------------

TRUE = analytic.TerrainPSD(1e-4, 1.7528)   # Eq. (17)


@pytest.fixture(scope="module")
def id_file(tmp_path_factory):
    m3 = analytic.model3(analytic.load_params("table3-unsuspended"))
    rec = analytic.synthesize_record(m3, TRUE, 5 / 3.6, duration_s=120, fs_hz=100, seed=21,
                                     track_model="paper-mean")
    p = tmp_path_factory.mktemp("id") / "unsusp.npz"
    p.write_bytes(analytic.record_to_npz(rec))
    return p


@pytest.mark.parametrize("argv, kwargs", [
    ([], {}),
    (["--pointwise", "--track-model", "isotropic", "--n-freq", "60", "--band-hz", "0.5", "20",
      "--speed-kmh", "5", "--params", "table3-unsuspended", "--resolution-hz", "0.25",
      "--overlap", "0.5"],
     dict(smear=False, track_model="isotropic", n_freq=60, band_hz=(0.5, 20.0),
          speed_mps=5 / 3.6, resolution_hz=0.25, overlap=0.5)),
], ids=["defaults", "every-option"])
def test_identify_cli_equals_the_api(id_file, capsys, argv, kwargs):
    code, out, err = run(capsys, "identify", id_file, "--json", *argv)
    assert code == 0, err
    got = json.loads(out)
    api = analytic.identify_terrain(analytic.read_record(id_file), **kwargs)
    # same record, same arithmetic: exact
    for k in ("alpha", "beta", "r2", "beta_se", "log10_alpha_se"):
        assert got[k] == getattr(api, k), k
    assert got["welch_dof"] == api.dof and got["n_freq"] == api.freq_hz.size
    assert got["track_model"] == api.track_model
    assert got["model_as_welch_sees_it"] == api.smeared
    np.testing.assert_array_equal([p["G"] for p in got["per_frequency"]], api.G)
    np.testing.assert_array_equal([p["freq_hz"] for p in got["per_frequency"]], api.freq_hz)
    # and it is the terrain the record was made from: test_identify's 3-sigma bound on
    # beta, 0.04 for 300 s, scales as 1/sqrt(duration) to 0.063 for 120 s; 0.15 only
    # checks the right terrain came out (the exact comparison above is the test)
    assert got["beta"] == pytest.approx(TRUE.beta, abs=0.15)


def test_identify_table_prints_the_fit(id_file, capsys):
    code, out, _ = run(capsys, "identify", id_file)
    api = analytic.identify_terrain(analytic.read_record(id_file))
    assert code == 0
    assert f"G(n) = {api.alpha:.4g} n^-{api.beta:.4f}  (r2 {api.r2:.4f}" in out


# ---------------------------------------------------------------------------
# response
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("argv, params, psd, kmh, band", [
    ([], "table3", analytic.terrain("forestry"), 5.0, (0.5, 20.0)),
    (["--params", "table3", "--alpha", "2e-4", "--beta", "2", "--speed-kmh", "8",
      "--band-hz", "1", "15"], "table3", analytic.TerrainPSD(2e-4, 2.0), 8.0, (1.0, 15.0)),
], ids=["defaults", "options"])
def test_response_cli_equals_ride_rms_on_a_finer_grid(capsys, argv, params, psd, kmh, band):
    code, out, err = run(capsys, "response", "--json", "--track-model", "paper-mean", *argv)
    assert code == 0, err
    got = json.loads(out)["rms"]
    p = analytic.load_params(params)
    f = np.arange(0.1, 30.0 + 1e-9, 0.002)
    inputs = analytic.wheel_input(f, psd, kmh / 3.6, wheelbase_m=p.WB, half_track_m=p.T,
                                  track_model="paper-mean")
    api = analytic.ride_rms(analytic.model13(p), inputs, band_hz=band)
    # the CLI's 0.01 Hz grid against 0.002 Hz: the trapezoid rule's error, which falls as
    # the step squared; measured here at most 2.0e-5 (weighted theta, the "options" case),
    # below 8e-7 at the defaults (docs/optimisation.md, 'Frequency grid'); 5e-5 is 2.5x
    # the worst measured.
    for kind in ("unweighted", "weighted"):
        for ch in ("z", "theta", "phi"):
            assert got[kind][ch] == pytest.approx(api[kind][ch], rel=5e-5), (kind, ch)


# ---------------------------------------------------------------------------
# optimize
# ---------------------------------------------------------------------------

def test_optimize_cli_equals_the_api_and_its_numbers_are_the_models(capsys):
    from skidder.bridge.studies import optimize
    code, out, err = run(capsys, "optimize", "--pop", 12, "--gen", 3, "--seed", 7, "--weights",
                         0.5, 0.3, 0.2, "--objective", "weighted", "--json")
    assert code == 0, err
    got = json.loads(out)
    p = analytic.load_params("table3")
    inputs = analytic.design_inputs(p, analytic.terrain("forestry"), 5 / 3.6)
    api = optimize(p, inputs, pop=12, gen=3, seed=7, weights=(0.5, 0.3, 0.2)).as_dict()
    api = json.loads(json.dumps(api, default=float))
    for k in ("optimum", "nominal", "refined", "scalarised", "front", "deflection_rms_m"):
        assert got[k] == api[k], k                    # same seed, same arithmetic: exact
    # second method: each reported objective is ride_rms of model13 rebuilt with the
    # design (assembly by model13 instead of the batch's einsum; same grid): round-off
    for which in ("optimum", "nominal"):
        design = got[which]["design"]
        r = analytic.ride_rms(analytic.model13(p.replace(**design)), inputs)["weighted"]
        for ch in ("z", "theta", "phi"):
            assert got[which]["objectives"][ch] == pytest.approx(r[ch], rel=1e-9), (which, ch)
    # Eq. (20) on the nominal-normalised objectives, by hand
    w, o, n = (0.5, 0.3, 0.2), got["optimum"]["objectives"], got["nominal"]["objectives"]
    J = sum(wi * o[c] / n[c] for wi, c in zip(w, ("z", "theta", "phi")))
    assert got["scalarised"]["optimum"] == pytest.approx(J, rel=1e-12)
    assert got["scalarised"]["refined"] <= got["scalarised"]["optimum"]
    assert got["n_evaluated"] == 36 and got["weights"] == [0.5, 0.3, 0.2]
    # the optimum is a member of the front and inside the paper's bounds
    assert got["optimum"] in got["front"]
    for name, (lo, hi) in analytic.PAPER_BOUNDS.items():
        assert lo <= got["optimum"]["design"][name] <= hi
