"""Two-track heightfield synthesis: spectrum, left/right relation, interpolation, I/O."""


import mujoco
import numpy as np
import pytest

from skidder import analytic
from skidder.bridge.terrain import (Heightfield, HeightfieldError, default_dx, interpolation_gain,
                                 synthesize, track_components, wheel_phasors)

V = 5 / 3.6
PSD = analytic.terrain("forestry")


@pytest.fixture(scope="module")
def params():
    return analytic.load_params("table3")


@pytest.fixture(scope="module")
def bare(params):
    """One exact period, no lead-in: the synthesis's own periodic profile."""
    return synthesize(PSD, params, speed_mps=V, duration_s=100.0, seed=7, lead_in=False)


def _coefficients(hf, row):
    """Complex cosine amplitudes c_k (z = Re sum c_k e^{j 2 pi k (x - x0) / P}) of the
    piecewise-linear track, from a DFT of the interpolated surface sampled at dx/16."""
    P = hf.meta["period_m"]
    N = hf.z_m.shape[1] - 1
    sub = 16
    x = hf.x0_m + np.arange(N * sub) * (P / (N * sub))
    y = hf.y_m[row] + 0.5 * hf.dy_m * (1 if row == 0 else -1)   # mid-cell: the track line
    z = hf.elevation(x, y)
    return 2 * np.fft.fft(z)[: N // 2] / z.size


def test_amplitudes_after_interpolation_are_the_analytic_ones(bare):
    # The grid carries A_k / sinc²(n dx); MuJoCo's linear interpolation multiplies the
    # cosine at n_k by sinc²(n dx) exactly, plus images at m/dx +- n_k, which a dx/16
    # resampling folds back onto n_k with weight sinc²(16 -+ n dx) ~ sin²(pi n dx) /
    # (16 pi)² <= 1.2e-4 each (n dx <= 0.18): rtol 1e-3.
    c = track_components(bare)
    k = np.arange(bare.meta["k_lo"], bare.meta["k_hi"] + 1)
    coef = _coefficients(bare, 0)
    phase_ref = np.exp(2j * np.pi * c.n_cpm * bare.x0_m)
    np.testing.assert_allclose(np.abs(coef[k]), c.amp_m, rtol=1e-3)
    np.testing.assert_allclose(coef[k] / (c.amp_m * np.exp(1j * c.phase_rad) * phase_ref), 1.0,
                               atol=2e-3)
    # nothing outside the component band but the (tiny) folded images
    outside = np.ones(coef.size, bool)
    outside[k] = False
    outside[0] = False
    assert np.sqrt(np.sum(np.abs(coef[outside]) ** 2) / np.sum(c.amp_m**2)) < 1e-3


def test_parseval_rms_matches_the_terrain_psd(bare):
    # rms² of the interpolated track over one period = sum A_k²/2 (Parseval, images
    # < 1e-4), = ∫ G dn over the component band to the midpoint rule's accuracy:
    # relative error ~ (dn / n_lo)² beta (beta + 1) / 24 = 1.3e-3 at the first cosine
    # (dn = 1/P = 0.0072, n_lo = 0.072 cycles/m), less on the sum: rtol 2e-3.
    c = track_components(bare)
    x = np.linspace(bare.x0_m, bare.x0_m + bare.meta["period_m"], 8 * c.n_cpm.size * 4,
                    endpoint=False)
    z = bare.elevation(x, -bare.meta["half_track_m"])
    np.testing.assert_allclose(np.mean(z**2), np.sum(c.amp_m**2) / 2, rtol=2e-3)
    lo, hi = c.n_cpm[0] - c.dn_cpm / 2, c.n_cpm[-1] + c.dn_cpm / 2
    b = PSD.beta
    integral = PSD.alpha * (hi ** (1 - b) - lo ** (1 - b)) / (1 - b)
    np.testing.assert_allclose(np.sum(c.amp_m**2) / 2, integral, rtol=2e-3)


def test_left_track_is_the_right_one_delayed_by_the_same_draws(bare, params):
    # Eq. (10): the left wheel sees component k later by chi_k / V, chi_k from
    # analytic.cross_slope with the recorded seed; the ratio of the left and right
    # coefficients is exp(-j 2 pi n_k chi_k) (interpolation gains cancel: same n).
    c = track_components(bare)
    k = np.arange(bare.meta["k_lo"], bare.meta["k_hi"] + 1)
    chi = analytic.cross_slope(k.size, params.T, 7)
    np.testing.assert_array_equal(c.chi_m, chi)
    ratio = _coefficients(bare, 3)[k] / _coefficients(bare, 0)[k]
    np.testing.assert_allclose(ratio, np.exp(-2j * np.pi * c.n_cpm * chi), atol=3e-3)


def test_wheel_phasors_are_the_analytic_factored_spectrum(bare, params):
    # Each cosine's wheel phasors are sqrt(2 df) L_k e^{j psi}: the same spectrum, the
    # same draws, with one common random phase per frequency (exact arithmetic).
    f, U = wheel_phasors(bare, V, wheelbase_m=params.WB)
    inp = analytic.wheel_input(f, PSD, V, wheelbase_m=params.WB, half_track_m=params.T,
                               seed=bare.meta["seed"])
    df = f[1] - f[0]
    ratio = U / (np.sqrt(2 * df) * inp.L[:, :, 0])
    np.testing.assert_allclose(np.abs(ratio), 1.0, rtol=1e-9)
    np.testing.assert_allclose(ratio / ratio[:, :1], 1.0, atol=1e-9)
    # mean squares: |U|²/2 = PSD df per wheel
    np.testing.assert_allclose(np.abs(U[:, 0]) ** 2 / 2, PSD.temporal(f, V) * df, rtol=1e-9)


def test_lead_in_is_flat_then_ramps(params):
    hf = synthesize(PSD, params, speed_mps=V, duration_s=20.0, seed=1)
    x = hf.x_m
    flat = x <= hf.meta["flat_end_m"]
    assert np.all(hf.z_m[:, flat] == 0)
    full = np.flatnonzero(x >= hf.meta["ramp_end_m"])
    # past the ramp: the bare periodic profile (period V x duration), repeated
    bare = synthesize(PSD, params, speed_mps=V, duration_s=20.0, seed=1, lead_in=False)
    N = bare.z_m.shape[1] - 1
    assert bare.dx_m == hf.dx_m and bare.x0_m == hf.x0_m
    np.testing.assert_allclose(hf.z_m[:, full], bare.z_m[:, full % N], atol=1e-12)
    # the rows: right track flat across rows 0-1, left across rows 2-3
    np.testing.assert_array_equal(hf.z_m[0], hf.z_m[1])
    np.testing.assert_array_equal(hf.z_m[2], hf.z_m[3])


@pytest.mark.parametrize("track_model", ["paper-mean", "isotropic"])
def test_coherence_models_have_the_terrain_psd_on_both_tracks(params, track_model):
    hf = synthesize(PSD, params, speed_mps=V, duration_s=20.0, seed=2, track_model=track_model,
                    lead_in=False)
    f, U = wheel_phasors(hf, V, wheelbase_m=params.WB)
    c = track_components(hf)
    # left coefficients are gamma, sqrt(1 - gamma²): unit power split over two phases
    np.testing.assert_allclose(np.sum(np.abs(c.left) ** 2, axis=1), 1.0, rtol=1e-12)
    assert np.isclose(np.sum(np.abs(U[:, 0]) ** 2), np.sum(c.amp_m**2))


@pytest.mark.parametrize("track_model", ["paper", "paper-mean", "isotropic"])
def test_wheel_phasors_in_blocks_are_the_whole_ones(params, track_model):
    # A long terrain's reference takes the cosines in blocks, their left-track factor
    # made for the block (TrackComponents.left_factor): element by element, so the
    # blocks' phasors are the whole call's bit for bit; a block given the whole
    # array's draws (chi not sliced) or another's would differ at once.
    hf = synthesize(PSD, params, speed_mps=V, duration_s=20.0, seed=3, track_model=track_model,
                    lead_in=False)
    f, U = wheel_phasors(hf, V, wheelbase_m=params.WB)
    n = f.size
    edges = [0, 7, n // 3, n // 3 + 1, n]
    parts = [wheel_phasors(hf, V, wheelbase_m=params.WB, components=slice(a, b))
             for a, b in zip(edges[:-1], edges[1:])]
    np.testing.assert_array_equal(np.concatenate([p[0] for p in parts]), f)
    np.testing.assert_array_equal(np.concatenate([p[1] for p in parts]), U)
    # the whole factor is analytic.left_track_factor's of the whole grid, same draws
    c = track_components(hf)
    whole, _ = analytic.left_track_factor(c.n_cpm, track_model, half_track_m=params.T,
                                          beta=PSD.beta, seed=3)
    np.testing.assert_array_equal(c.left, whole)


def test_interpolation_gain_and_default_step():
    assert interpolation_gain([0.0], 0.01)[0] == 1.0
    np.testing.assert_allclose(interpolation_gain([25.0], 0.01), np.sinc(0.25) ** 2)
    assert default_dx(V) == 0.01
    assert default_dx(0.5) == pytest.approx(0.15 * 0.5 / 20)


def test_wheel_path_on_flat_and_on_a_slope():
    # flat: the sphere bottom follows the ground; uniform slope s: the sphere centre
    # sits r sqrt(1 + s²) above the line, so the path is z + r (sqrt(1 + s²) - 1)
    r, dx, s = 0.02, 0.01, 0.3
    x = np.arange(400) * dx
    z = np.vstack([s * x] * 2 + [np.zeros_like(x)] * 2)
    hf = Heightfield(0.0, dx, -1.5, 1.0, z, track_rows=(0, 3))
    xc = np.linspace(1.0, 3.0, 101)
    np.testing.assert_allclose(hf.wheel_path(xc, "left", r), 0.0, atol=1e-12)
    np.testing.assert_allclose(hf.wheel_path(xc, "right", r),
                               s * xc + r * (np.sqrt(1 + s * s) - 1), atol=1e-7)


def test_wheel_path_bridges_a_narrow_valley():
    r, dx = 0.02, 0.005
    x = np.arange(200) * dx
    z = np.zeros_like(x)
    z[100] = -0.05                                   # a 1 cm wide, 5 cm deep notch
    hf = Heightfield(0.0, dx, -1.5, 1.0, np.vstack([z] * 4), track_rows=(0, 3))
    path = hf.wheel_path(np.array([100 * dx]), "right", r)[0]
    # the sphere rests on the two vertices beside the notch, dx either side of it:
    # it sinks r - sqrt(r² - dx²) = 0.64 mm, not 50 mm
    assert path == pytest.approx(-(r - np.sqrt(r * r - dx * dx)), abs=1e-12)


@pytest.mark.engine
def test_elevation_is_mujocos_triangle_interpolation():
    # cast rays down onto a random hfield: MuJoCo's surface equals elevation()
    rng = np.random.default_rng(0)
    z = rng.uniform(0.0, 0.2, (5, 7))
    hf = Heightfield(-1.0, 0.3, -0.5, 0.25, z)
    a = hf.mujoco_hfield()
    spec = mujoco.MjSpec()
    spec.add_hfield(name="h", nrow=a.nrow, ncol=a.ncol, size=list(a.size),
                    userdata=a.data.ravel().tolist())
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="h", pos=list(a.pos))
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    pts = np.column_stack([rng.uniform(hf.x0_m + 0.01, hf.x_end_m - 0.01, 200),
                           rng.uniform(hf.y0_m + 0.01, hf.y_m[-1] - 0.01, 200)])
    gid = np.zeros(1, np.int32)
    hit = []
    for x, y in pts:
        dist = mujoco.mj_ray(m, d, np.array([x, y, 5.0]), np.array([0, 0, -1.0]), None, 1, -1, gid)
        hit.append(5.0 - dist)
    # float32 data and the ray solver: agreement to 1e-6 m
    np.testing.assert_allclose(hit, hf.elevation(pts[:, 0], pts[:, 1]), atol=1e-6)


@pytest.mark.parametrize("y", [-0.5 + 0.25 * 0.37, -0.5 + 0.25 * 2, 0.5, -0.5 + 0.25 * 3.999])
def test_elevation_line_is_the_triangle_interpolation_along_y(y):
    """np.interp over elevation_line(y) against elevation() at the same points: on a random
    grid the triangle split puts a kink inside every cell, which a line through the columns
    alone misses by up to the cell's curvature (mm here); a row's own y (2, the last) has none.
    Rounding: a few ulps of the elevations (0.2 m) and of x / dx."""
    rng = np.random.default_rng(3)
    hf = Heightfield(-1.0, 0.3, -0.5, 0.25, rng.uniform(0.0, 0.2, (5, 40)))
    x = np.sort(rng.uniform(hf.x0_m, hf.x_end_m, 5000))
    x[:2] = hf.x0_m, hf.x_end_m
    xl, zl = hf.elevation_line(y)
    assert np.all(np.diff(xl) > 0)
    np.testing.assert_allclose(np.interp(x, xl, zl), hf.elevation(x, np.full_like(x, y)),
                               rtol=0, atol=1e-14)
    with pytest.raises(HeightfieldError, match="outside the grid"):
        hf.elevation_line(0.6)


def test_save_load_round_trip(tmp_path, params):
    hf = synthesize(PSD, params, speed_mps=V, duration_s=5.0, seed=11)
    path = hf.save(tmp_path / "terrain")
    assert path.suffix == ".npz" and path.is_file()
    assert not list(tmp_path.glob(".*.tmp"))         # atomic: no temporary left behind
    back = Heightfield.load(path)
    np.testing.assert_array_equal(back.z_m, hf.z_m)
    assert (back.x0_m, back.dx_m, back.y0_m, back.dy_m) == (hf.x0_m, hf.dx_m, hf.y0_m, hf.dy_m)
    assert back.meta == hf.meta
    assert back.meta["seed"] == 11
    c1, c2 = track_components(hf), track_components(back)
    np.testing.assert_array_equal(c1.phase_rad, c2.phase_rad)


TYPED = ("half_track_m", "track_rows", "wrap", "speed_mps", "duration_s", "flat_end_m",
         "ramp_end_m", "lead_settle_s", "disc_radius_m", "wheel_radius_m", "obstacles",
         "obstacle_origin_m")


@pytest.mark.parametrize("period_max_s", [None, 10.0], ids=["whole", "wrapped"])
def test_typed_fields_round_trip_and_come_from_one_synthesis(tmp_path, params, period_max_s):
    # the rooms read typed fields; a saved terrain.npz holds the grid and the provenance
    # meta only, from which `load` rebuilds every one of them exactly
    from skidder.bridge.terrain import disc_profile_heightfield, lay_obstacles
    hf = synthesize(PSD, params, speed_mps=V, duration_s=20.0, seed=11, period_max_s=period_max_s)
    assert hf.half_track_m == params.T and hf.track_rows == (0, 3)
    assert (hf.wrap is None) == (period_max_s is None)
    if period_max_s is None:
        hf = lay_obstacles(hf, ["log:x=1,d=0.2"], x_origin_m=hf.flat_end_m + 20.0)
        hf = disc_profile_heightfield(hf, 0.5, wheel_radius_m=0.53)
        assert hf.obstacles[0].spec == "log:x=1.0,d=0.2,angle=0.0"
        assert (hf.disc_radius_m, hf.wheel_radius_m) == (0.5, 0.53)
        assert hf.meta["tire_shape"] == "disc"          # recorded, not written into a copy
    back = Heightfield.load(hf.save(tmp_path / "terrain"))
    for name in TYPED:
        assert getattr(back, name) == getattr(hf, name), name
    np.testing.assert_array_equal(back.components.amp_m, hf.components.amp_m)


@pytest.mark.parametrize("kwargs, match", [
    (dict(speed_mps=0.0, duration_s=10.0), "speed_mps"),
    (dict(speed_mps=V, duration_s=-1.0), "duration_s"),
    (dict(speed_mps=V, duration_s=10.0, track_model="flat"), "track_model"),
    (dict(speed_mps=V, duration_s=10.0, dx_m=0.05), "dx_m"),
    (dict(speed_mps=V, duration_s=10.0, band_hz=(5.0, 1.0)), "band_hz"),
], ids=["speed", "duration", "track-model", "coarse-dx", "band"])
def test_bad_synthesis_input(params, kwargs, match):
    with pytest.raises(HeightfieldError, match=match):
        synthesize(PSD, params, **kwargs)


def test_load_rejects_other_files(tmp_path):
    with pytest.raises(HeightfieldError, match="does not exist"):
        Heightfield.load(tmp_path / "none.npz")
    p = tmp_path / "other.npz"
    np.savez(p, a=np.zeros(3))
    with pytest.raises(HeightfieldError, match="not a skidder heightfield"):
        Heightfield.load(p)


def test_a_replaced_copy_saves_as_it_is(tmp_path):
    """The file keeps the typed fields, not the provenance record alone: a copy whose wrap
    or obstacles were replaced loads back with its own (with the record only, the wrap came
    back and the obstacles were the record's)."""
    import dataclasses

    from skidder.bridge.scenario import Scenario, parse_obstacle
    from skidder.bridge.studies._twin import scenario_heightfield
    from skidder.bridge.terrain import Heightfield

    hf = scenario_heightfield(Scenario.create(duration_s=700.0))     # a repeating terrain
    assert hf.wrap is not None
    dataclasses.replace(hf, wrap=None).save(tmp_path / "a.npz")
    assert Heightfield.load(tmp_path / "a.npz").wrap is None
    logged = scenario_heightfield(Scenario.create(terrain="flat", obstacles=["log:x=3,d=0.2"],
                                                  duration_s=16))
    other = (parse_obstacle("log:x=40,d=0.3"),)
    dataclasses.replace(logged, obstacles=other).save(tmp_path / "b.npz")
    assert Heightfield.load(tmp_path / "b.npz").obstacles == other


def test_the_period_is_scipys_next_fast_length_and_numpys_fft_is_scipys():
    """synthesize sizes a period by `next_fast_len` (written out to keep scipy.fft off a
    rollout's start) and sums it by numpy's inverse FFT: the first must be scipy.fft's
    answer for a complex transform at every size (all 1..20,000 and random ones to 1e8),
    the second scipy.fft's own transform to the bit at sizes synthesize makes (smooth
    and not), or a terrain would change with the library that makes it."""
    import scipy.fft as sfft

    from skidder.bridge.terrain._heightfield import next_fast_len

    rng = np.random.default_rng(4)
    sizes = list(range(1, 20_001)) + [int(n) for n in rng.integers(20_001, 10**8, 2_000)]
    assert [next_fast_len(n) for n in sizes] == [sfft.next_fast_len(n) for n in sizes]
    for n in (next_fast_len(100_238), 2**17, 196_611, 30_011):
        spec = rng.standard_normal(n) + 1j * rng.standard_normal(n)
        np.testing.assert_array_equal(np.fft.ifft(spec), sfft.ifft(spec))
