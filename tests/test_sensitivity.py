"""Batched evaluator and sensitivity studies (skidder.analytic, skidder.analytic)."""

import numpy as np
import pytest

from skidder import analytic
from skidder.analytic import (PAPER_BOUNDS, BatchError, RideBatch, design_grid,
                             design_inputs)
from skidder.analytic import ride_rms
from skidder.analytic import output_psd
from skidder.analytic import (PAPER_TABLE5, SensitivityError, compare_table5,
                                   one_at_a_time, sobol)

SPEED = 5 / 3.6
NAMES = ("ky", "kz", "kt", "cz")
LO, HI = np.array([PAPER_BOUNDS[n] for n in NAMES]).T


@pytest.fixture(scope="module")
def params():
    return analytic.load_params("table3")


@pytest.fixture(scope="module")
def inputs(params):
    return design_inputs(params, analytic.terrain("forestry"), SPEED)


@pytest.fixture(scope="module")
def batch(params, inputs):
    return RideBatch(params, NAMES, inputs)


def _designs(n, seed):
    return LO + (HI - LO) * np.random.default_rng(seed).random((n, len(NAMES)))


def _single(params, inputs, names, x):
    r = ride_rms(analytic.model13(params.replace(**dict(zip(names, x)))), inputs)
    return np.array([[r[k][c] for c in ("z", "theta", "phi")] for k in ("unweighted", "weighted")])


# ----------------------------------------------------------------------------- batch
def test_batch_equals_single_design_ride_rms(params, inputs, batch):
    X = np.vstack([batch.nominal(), LO, HI, _designs(6, seed=11)])
    got = batch.rms(X)
    want = np.stack([_single(params, inputs, NAMES, x) for x in X])
    # same formula; the batch sums the element rows, the modes and the wheel inputs in
    # another order, and the eigenvector basis amplifies those ~1e-16 differences by its
    # condition number (~1e2 here): measured <= 4e-14. 1e-11 leaves room for other BLAS.
    np.testing.assert_allclose(got, want, rtol=1e-11)


def test_batch_nonlinear_fields_fall_back_to_model13(params, inputs):
    names = ("L0", "h", "kz")              # geometry enters the deflection rows, not k
    b = RideBatch(params, names, inputs)
    X = np.array([[0.08, 0.4, 100e3], [0.24, 0.6, 250e3]])
    want = np.stack([_single(params, inputs, names, x) for x in X])
    np.testing.assert_allclose(b.rms(X), want, rtol=1e-11)      # as above


def test_batch_psd_equals_output_psd(params, inputs, batch):
    X = _designs(3, seed=5)
    got = batch.psd(X)
    for x, g in zip(X, got):
        m = analytic.model13(params.replace(**dict(zip(NAMES, x))))
        rows = np.array([m.output_row(r) for r in ("seat_z", "theta", "phi")])
        # reordered products of the same modal sum: rounding only (measured 1e-14)
        np.testing.assert_allclose(g, output_psd(m, inputs, rows), rtol=1e-10, atol=0)


def test_deflection_rms_is_the_rear_relative_displacement(params, inputs, batch):
    x = _designs(1, seed=2)[0]
    m = analytic.model13(params.replace(**dict(zip(NAMES, x))))
    row = np.zeros(13)
    row[[m.index("z_s"), m.index("theta_s"), m.index("z_ur")]] = (1.0, params.WB2, -1.0)
    psd = output_psd(m, inputs, row[None], derivative=0)[:, 0]
    want = analytic.band_rms(inputs.freq_hz, psd, band_hz=(0.5, 20.0))
    np.testing.assert_allclose(batch.deflection_rms(x[None])[0], want, rtol=1e-11)


def test_design_grid_against_the_0p01_hz_grid(params, batch):
    """The 222-point grid resolves the lightly damped peaks (docs/optimisation.md).

    Trapezoid error on a resonance of half-width zeta*f with step r*f falls like
    2 exp(-2 pi zeta/r): the box's lightest mode (zeta = 0.026, a corner) with
    r = 0.02 bounds it by ~6e-4 were that peak the whole variance; the band edges
    add O(h^2). Measured over 57 designs of the box: <= 5e-5 against a 0.001 Hz
    grid; the designs below include the corners with the lightest damping.
    """
    f = design_grid()
    assert f[0] == 0.5 and f[-1] == 20.0 and f.size == 222
    fine = np.round(np.arange(0.5, 20.0 + 1e-9, 0.01), 10)
    ref_in = design_inputs(params, analytic.terrain("forestry"), SPEED, freq_hz=fine)
    ref = RideBatch(params, NAMES, ref_in)
    X = np.vstack([batch.nominal(), LO, HI, [LO[0], LO[1], HI[2], LO[3]]])
    np.testing.assert_allclose(batch.rms(X), ref.rms(X), rtol=2e-4)
    np.testing.assert_allclose(batch.deflection_rms(X), ref.deflection_rms(X), rtol=2e-4)


@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(names=()), BatchError, "names: give at least one"),
    (dict(names=("kz", "nope")), BatchError, "'nope' is not a parameter"),
    (dict(names=("kz", "kz")), BatchError, "repeats"),
    (dict(band_hz=(0.1, 20.0)), BatchError, "band_hz"),
    (dict(chunk=0), BatchError, "chunk"),
], ids=["no-names", "unknown-name", "repeated", "band-outside-grid", "chunk"])
def test_batch_constructor_errors(params, inputs, kwargs, exc, match):
    kw = dict(names=NAMES) | kwargs
    with pytest.raises(exc, match=match):
        RideBatch(params, kw.pop("names"), inputs, **kw)


@pytest.mark.parametrize("X, match", [
    (np.ones((2, 3)), r"shape \(2, 3\) must be \(n_design, 4\)"),
    (np.array([[1e5, np.nan, 1e5, 1e3]]), "finite"),
    (np.array([[1e5, -1.0, 1e5, 1e3]]), "kz = -1.0 must be > 0"),
    (np.array([[1e5, 1e5, 1e5, -5.0]]), "cz = -5.0 must be >= 0"),
], ids=["shape", "nan", "negative-stiffness", "negative-damping"])
def test_batch_design_errors(batch, X, match):
    with pytest.raises(BatchError, match=match):
        batch.rms(X)


@pytest.mark.parametrize("kwargs, match", [
    (dict(band_hz=(2.0, 1.0)), "band_hz"),
    (dict(rel_step=0.0), "rel_step"),
    (dict(max_step_hz=-1.0), "max_step_hz"),
], ids=["band", "rel_step", "max_step"])
def test_design_grid_errors(kwargs, match):
    with pytest.raises(BatchError, match=match):
        design_grid(**kwargs)


# ----------------------------------------------------------------------------- one at a time
@pytest.fixture(scope="module")
def table(params, inputs):
    return one_at_a_time(params, inputs)


def test_oat_nominal_row_is_ride_rms(params, inputs, table):
    np.testing.assert_allclose(table.nominal, _single(params, inputs, ("kz",), [params.kz]),
                               rtol=1e-11)    # as test_batch_equals_single_design_ride_rms
    np.testing.assert_allclose(table.values[table.names.index("kz")], [92.5e3, 277.5e3])


def test_oat_trend_signs_of_the_printed_reading(table):
    """Trends robust in our model (each well above the 1 % resolution of Table 5)."""
    rel = {n: (table.plus[i] - table.minus[i]) / table.nominal for i, n in enumerate(table.names)}
    # k_z: stiffer suspension, higher pitch (as Table 5: +0.21 unweighted, +0.14 weighted)
    assert rel["kz"][0, 1] > 0.05 and rel["kz"][1, 1] > 0.05
    # c_z: more damping, lower z and theta (Table 5 signs)
    assert np.all(rel["cz"][:, :2] < -0.01)
    # c_t: more torsional damping, lower roll (Table 5 signs)
    assert np.all(rel["ct"][:, 2] < -0.05)
    # k_t: stiffer in torsion, lower unweighted roll (Table 5 sign)
    assert rel["kt"][0, 2] < -0.01
    # L0: nearly no effect (Sec. 6: "nearly negligible"); |change| < 1 %
    assert np.all(np.abs(rel["L0"]) < 0.01)
    # vertical stiffness and damping leave the roll nearly alone, roll parameters the
    # vertical and pitch: decoupling as the paper states
    for n in ("ky", "cy", "kt", "ct"):
        assert np.all(np.abs(rel[n][:, :2]) < 0.01), n


def test_compare_table5_counts(table):
    c = compare_table5(table)
    assert set(c["parameters"]) == set(PAPER_TABLE5) - {"nominal"}
    # the paper's own trend signs (two decimals): k_z raises z and theta, lowers phi
    assert c["parameters"]["kz"]["paper"] == [1, 1, -1, 1, 1, 0]
    assert c["parameters"]["ct"]["paper"] == [0, 0, -1, 0, 0, -1]
    assert c["total"] == 36 and c["total_nonzero"] == 17
    # recorded in docs/optimisation.md for table3 (printed reading, paper-mean input)
    assert (c["agree"], c["agree_nonzero"]) == (27, 9)


@pytest.mark.parametrize("kwargs, match", [
    (dict(step=0.0), "step"),
    (dict(step=1.0), "step"),
    (dict(names=("kz", "bogus")), "'bogus' is not a parameter"),
    (dict(names=()), "at least one"),
], ids=["step-0", "step-1", "unknown", "empty"])
def test_oat_errors(params, inputs, kwargs, match):
    with pytest.raises(SensitivityError, match=match):
        one_at_a_time(params, inputs, **kwargs)


# ----------------------------------------------------------------------------- Sobol
@pytest.fixture(scope="module")
def sob(params, inputs):
    return sobol(params, inputs, n=256, seed=4)


def test_sobol_reproducible_with_seed(params, inputs, sob):
    a, b = (sobol(params, inputs, n=32, seed=4, bootstrap=20) for _ in range(2))
    np.testing.assert_array_equal(a.first, b.first)         # same draws, same arithmetic
    np.testing.assert_array_equal(a.total, b.total)
    np.testing.assert_array_equal(a.first_ci, b.first_ci)   # the bootstrap is seeded too
    np.testing.assert_array_equal(a.total_ci, b.total_ci)
    assert not np.array_equal(a.first, sobol(params, inputs, n=32, seed=5).first)
    assert sob.n_evaluations == 256 * (4 + 2)


def test_sobol_indices_structure(sob):
    i = {n: k for k, n in enumerate(sob.names)}
    # pitch is k_z's (S1 ~ 0.9 weighted and unweighted, docs/optimisation.md)
    assert sob.first[i["kz"], :, 1].min() > 0.7
    # k_y only acts on roll: its indices on z and theta vanish
    assert np.all(np.abs(sob.total[i["ky"], :, :2]) < 0.02)
    # roll is shared by k_t and k_y (and c_z): no single variable explains it
    assert sob.first[:, :, 2].max() < 0.7
    # Jansen's total-order estimator is >= first-order up to sampling error
    # (a few 0.01 at n = 256, cf. the bootstrap intervals)
    assert np.all(sob.total >= sob.first - 0.05)


def test_sobol_agrees_with_salib(params, inputs, sob):
    """Cross-check against SALib's own sampler and estimator on the same model.

    At n = 256 both estimators have a standard error of about 0.02-0.04 for indices
    near 0.9 (bootstrap); the difference of two independent estimates then has a
    standard error of at most sqrt(2) 0.04 = 0.057, and 3 of those is 0.17.
    """
    import SALib.sample.sobol as salib_sample
    import SALib.analyze.sobol as salib_analyze
    problem = {"num_vars": 4, "names": list(NAMES), "bounds": [PAPER_BOUNDS[n] for n in NAMES]}
    X = salib_sample.sample(problem, 256, calc_second_order=False, seed=4)
    b = RideBatch(params, NAMES, inputs)
    Y = b.rms(X).reshape(len(X), 6)
    for j in range(6):
        s = salib_analyze.analyze(problem, Y[:, j], calc_second_order=False, seed=4)
        np.testing.assert_allclose(s["S1"], sob.first.reshape(4, 6)[:, j], atol=0.17)
        np.testing.assert_allclose(s["ST"], sob.total.reshape(4, 6)[:, j], atol=0.17)


@pytest.mark.parametrize("kwargs, match", [
    (dict(n=100), "power of 2"),
    (dict(seed=-1), "seed"),
    (dict(bounds={"kz": (2.0, 1.0)}), "low < high"),
    (dict(bounds={"nope": (1.0, 2.0)}), "'nope' is not a parameter"),
    (dict(bootstrap=-3), "bootstrap"),
], ids=["n", "seed", "bounds-order", "bounds-name", "bootstrap"])
def test_sobol_errors(params, inputs, kwargs, match):
    with pytest.raises(SensitivityError, match=match):
        sobol(params, inputs, **kwargs)
