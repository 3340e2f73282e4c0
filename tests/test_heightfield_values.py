"""Heightfield synthesis against expectations written here, not read back from it.

tests/test_heightfield.py compares the surface with `track_components`, which shares
the synthesis's own amplitude and phase code; here the expected cosines come from
the formulas of docs/twin.md ('Terrain') typed out: period P = V D, components
k = ceil(f_lo P / V) .. floor(f_hi P / V), amplitude sqrt(2 alpha (k/P)^-beta / P),
phases uniform from numpy's default_rng([seed, 1]), cross-slope draws
chi = 2T (0.5 - u) from default_rng(seed), grid values divided by the linear
interpolation's sinc²(n dx).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from skidder import analytic
from skidder.bridge.terrain import HeightfieldError, synthesize

V = 5 / 3.6
ALPHA, BETA = 1e-4, 1.7528            # Eq. (17)'s forestry terrain
DURATION = 60.0
SEED = 11
BAND = (0.1, 25.0)                    # Hz, the synthesis's default component band


@pytest.fixture(scope="module")
def params():
    return analytic.load_params("table3")


@pytest.fixture(scope="module")
def bare(params):
    return synthesize(analytic.TerrainPSD(ALPHA, BETA), params, speed_mps=V, duration_s=DURATION,
                      seed=SEED, lead_in=False)


def grid_coefficients(hf, row):
    """Complex amplitudes c_k of the grid row over its one period (z = Re sum c_k e^{..})."""
    z = hf.z_m[row, :-1]                      # one period; the last vertex closes it
    return 2 * np.fft.fft(z) / z.size


def expected_components(T):
    P = V * DURATION
    k = np.arange(math.ceil(BAND[0] / V * P), math.floor(BAND[1] / V * P) + 1)
    n = k / P
    amp = np.sqrt(2 * ALPHA * n ** (-BETA) / P)
    rng = np.random.default_rng([SEED, 1])
    psi = rng.uniform(0, 2 * np.pi, k.size)
    chi = 2 * T * (0.5 - np.random.default_rng(SEED).random(k.size))
    return P, k, n, amp, psi, chi


def test_period_band_and_grid_step(bare, params):
    P, k, *_ = expected_components(params.T)
    assert bare.meta["period_m"] == pytest.approx(P, rel=1e-15)
    assert (bare.meta["k_lo"], bare.meta["k_hi"]) == (k[0], k[-1])
    assert bare.meta["n_components"] == k.size
    assert bare.meta["rows_y_m"] == [-1.5 * params.T, -0.5 * params.T, 0.5 * params.T,
                                     1.5 * params.T]
    assert bare.meta["seed"] == SEED and bare.meta["alpha"] == ALPHA and bare.meta["beta"] == BETA
    # the step is the default 10 mm or finer, fitting the period a whole number of times
    N = bare.z_m.shape[1] - 1
    assert bare.dx_m == pytest.approx(P / N, rel=1e-15) and bare.dx_m <= 0.01
    assert bare.z_m.shape[0] == 4
    np.testing.assert_allclose(bare.y_m, [-1.5 * params.T, -0.5 * params.T, 0.5 * params.T,
                                          1.5 * params.T], rtol=1e-15)


def test_grid_cosines_are_the_formulas(bare, params):
    P, k, n, amp, psi, chi = expected_components(params.T)
    gain = np.sinc(n * bare.dx_m) ** 2               # numpy's sinc is sin(pi x)/(pi x)
    phase_x0 = np.exp(2j * np.pi * n * bare.x0_m)    # the grid starts at x0, not 0
    c_right = grid_coefficients(bare, 0)
    c_left = grid_coefficients(bare, 3)
    # an exact period sampled by an FFT: the coefficients are the synthesised ones to
    # round-off of the ifft of ~10⁴ terms (1e-12 relative to the largest)
    scale = amp.max()
    np.testing.assert_allclose(c_right[k], amp / gain * np.exp(1j * psi) * phase_x0,
                               atol=1e-10 * scale)
    np.testing.assert_allclose(c_left[k],
                               amp / gain * np.exp(1j * (psi - 2 * np.pi * n * chi)) * phase_x0,
                               atol=1e-10 * scale)
    # rows 0-1 (right) and 2-3 (left) are flat across y
    np.testing.assert_array_equal(bare.z_m[0], bare.z_m[1])
    np.testing.assert_array_equal(bare.z_m[2], bare.z_m[3])
    # nothing outside the band
    outside = np.ones(c_right.size // 2, bool)
    outside[k] = False
    assert np.abs(c_right[: c_right.size // 2][outside]).max() < 1e-10 * scale


def test_uncompensated_grid_carries_the_bare_amplitudes(params):
    hf = synthesize(analytic.TerrainPSD(ALPHA, BETA), params, speed_mps=V, duration_s=DURATION,
                    seed=SEED, lead_in=False, compensate=False)
    _, k, _, amp, _, _ = expected_components(params.T)
    np.testing.assert_allclose(np.abs(grid_coefficients(hf, 0)[k]), amp, rtol=1e-9)


def test_lead_in_flat_ramp_and_length(params):
    hf = synthesize(analytic.TerrainPSD(ALPHA, BETA), params, speed_mps=V, duration_s=DURATION,
                    seed=SEED)
    m = hf.meta
    x_front0, x_rear0 = params.WB1, -params.WB2
    # docs/twin.md 'Lead-in': flat to 2 m ahead of the front wheels, a 10 s ramp, then
    # the rear wheels need 10 s more before the analysis, and 2 m of grid left at the end
    assert hf.x0_m == pytest.approx(x_rear0 - 2.0, abs=1e-12)
    assert m["flat_end_m"] == pytest.approx(x_front0 + 2.0, abs=1e-12)
    assert m["ramp_end_m"] == pytest.approx(x_front0 + 2.0 + 10.0 * V, abs=1e-12)
    x = hf.x_m
    assert np.all(hf.z_m[:, x <= m["flat_end_m"]] == 0.0)
    total_s = (m["ramp_end_m"] - x_rear0) / V + 10.0 + DURATION
    assert hf.x_end_m >= x_front0 + V * total_s + 2.0 - 1e-9
    assert hf.x_end_m < x_front0 + V * total_s + 2.0 + hf.dx_m + 1e-9
    # half-way up the raised-cosine ramp the profile is half the bare one
    bare = synthesize(analytic.TerrainPSD(ALPHA, BETA), params, speed_mps=V, duration_s=DURATION,
                      seed=SEED, lead_in=False)
    i = int(np.argmin(np.abs(x - 0.5 * (m["flat_end_m"] + m["ramp_end_m"]))))
    w = 0.5 - 0.5 * np.cos(np.pi * (x[i] - m["flat_end_m"]) / (m["ramp_end_m"] - m["flat_end_m"]))
    N = bare.z_m.shape[1] - 1
    assert hf.z_m[0, i] == pytest.approx(w * bare.z_m[0, i % N], rel=1e-9, abs=1e-15)
    assert analytic.TerrainPSD(ALPHA, BETA).spatial(1.0) == ALPHA


def test_wheel_phasors_at_a_start_position(bare, params):
    # a wheel at x_f + V t sees Re[A e^{j(2 pi n (x_f + V t) + psi)}]: the phasor is
    # A e^{j(psi + 2 pi n x_f)}; the rear wheels, WB behind, e^{-j 2 pi n WB} later
    from skidder.bridge.terrain import wheel_phasors
    _, k, n, amp, psi, chi = expected_components(params.T)
    xf = 3.7
    f, U = wheel_phasors(bare, V, wheelbase_m=params.WB, front_x_m=xf)
    np.testing.assert_allclose(f, n * V, rtol=1e-15)
    right = amp * np.exp(1j * (psi + 2 * np.pi * n * xf))
    left = amp * np.exp(1j * (psi + 2 * np.pi * n * (xf - chi)))
    rear = np.exp(-2j * np.pi * n * params.WB)
    # exact expressions evaluated in another order: round-off of phases ~1e3 rad, 1e-12
    for j, want in enumerate((right, left, right * rear, left * rear)):
        np.testing.assert_allclose(U[:, j], want, rtol=0, atol=1e-11 * amp.max())


def test_analysis_starts_when_the_rear_wheels_have_settled(params):
    from skidder.bridge.terrain import analysis_start_s
    hf = synthesize(analytic.TerrainPSD(ALPHA, BETA), params, speed_mps=V, duration_s=DURATION,
                    seed=SEED)
    x_rear0 = -params.WB2
    # the rear wheels reach the ramp's end after (ramp_end - x_rear0)/V, then 10 s settle
    assert analysis_start_s(hf, x_rear0, V) == pytest.approx(
        (hf.meta["ramp_end_m"] - x_rear0) / V + 10.0, rel=1e-14)


def test_wheel_path_on_a_slope_between_grid_points():
    # on a uniform slope s the sphere centre sits r sqrt(1 + s²) above the line, at any
    # x, not only at vertices: path = s x + r (sqrt(1 + s²) - 1); the polyline is the
    # line exactly, so only round-off remains (1e-12)
    from skidder.bridge.terrain import Heightfield
    r, dx, s = 0.02, 0.01, 0.3
    x = np.arange(400) * dx
    hf = Heightfield(0.0, dx, -1.5, 1.0, np.vstack([s * x] * 4), track_rows=(0, 3))
    xc = np.linspace(1.0, 3.0, 101) + 0.0037          # off the grid
    # elevations are stored as MuJoCo's float32-normalised data: the quantised line
    # differs from s x by up to span 2^-24 = 7e-8 m
    np.testing.assert_allclose(hf.wheel_path(xc, "right", r),
                               s * xc + r * (np.sqrt(1 + s * s) - 1), atol=2e-7)


def test_wheel_path_on_rough_ground_is_the_highest_touch_of_the_polyline():
    # a second method: sample the polyline densely (vertices included) and take the highest
    # point a sphere centre at x can sit at, max z_p + sqrt(r² - (x - x_p)²); rough ground
    # (slopes up to ~2) makes vertices, segments and valleys all win somewhere. Sampling
    # misses a tangent touch by at most (_densely_sampled_wheel_path) 7e-11 m here
    from skidder.bridge.terrain import Heightfield
    rng = np.random.default_rng(8)
    r, dx = 0.03, 0.01
    z = np.cumsum(rng.normal(0, 0.006, 600))
    hf = Heightfield(0.0, dx, -1.5, 1.0, np.vstack([z] * 4), track_rows=(0, 3))
    xc = np.sort(rng.uniform(0.5, 5.5, 300))
    want = _densely_sampled_wheel_path(hf.quantised()[0], dx, r, xc)
    np.testing.assert_allclose(hf.wheel_path(xc, "right", r), want, rtol=0, atol=1e-9)


def _densely_sampled_wheel_path(prof, dx, r, xc):
    """max z_p + sqrt(r² - (x - x_p)²) - r over 8000 samples per grid segment within r.

    Along a segment of slope k the height a point lets the centre sit at is z0 + k d +
    sqrt(r² - d²), whose curvature at the tangent point is (1 + k²)^(3/2) / r: samples
    D = dx / 8000 apart miss it by at most (1 + k²)^(3/2) D² / (8 r), from below."""
    fine = np.linspace(0.0, 1.0, 8001)
    k = int(np.ceil(r / dx)) + 1
    want = []
    for x in xc:
        i = int(x / dx)
        a, b = max(i - k, 0), min(i + k + 1, prof.size)
        zv, xv = prof[a:b], np.arange(a, b) * dx
        px = (xv[:-1, None] + fine * dx).ravel()
        pz = (zv[:-1, None] + fine * np.diff(zv)[:, None]).ravel()
        reach = r * r - (px - x) ** 2
        want.append(np.max(pz[reach >= 0] + np.sqrt(reach[reach >= 0])) - r)
    return np.array(want)


def test_wheel_path_at_the_ends_of_a_coarse_grid():
    # cells wider than the sphere (dx > r, a fast run's grid), centres up to the last x
    # the bounds admit at either end: every candidate there is still a grid segment or
    # vertex (a window running past the grid, or an index past it, would show here).
    # Slopes up to 0.35: the sampling bound is 3e-10 m
    from skidder.bridge.terrain import Heightfield
    rng = np.random.default_rng(10)
    r, dx, n = 0.03, 0.0625, 120              # dx exact in binary: the ends are exact too
    z = np.cumsum(rng.normal(0, 0.01, n))
    hf = Heightfield(0.0, dx, -1.5, 1.0, np.vstack([z] * 4), track_rows=(0, 3))
    m = int(np.ceil(r / dx)) + 1
    lo, hi = m * dx, (n - 1 - m) * dx
    xc = np.concatenate([np.linspace(lo, lo + 2 * dx, 40), np.linspace(hi - 2 * dx, hi, 40)])
    want = _densely_sampled_wheel_path(hf.quantised()[0], dx, r, xc)
    np.testing.assert_allclose(hf.wheel_path(xc, "right", r), want, rtol=0, atol=1e-9)
    two = np.column_stack([xc, xc[::-1]])
    np.testing.assert_allclose(hf.wheel_path(two, ("right", "left"), r),
                               np.column_stack([want, want[::-1]]), rtol=0, atol=1e-9)
    with pytest.raises(HeightfieldError, match="outside the grid"):
        hf.wheel_path(np.array([hi + dx]), "right", r)


def test_wheel_path_of_several_wheels_in_one_call_is_each_wheel_alone():
    # the rollout asks for all four wheels at once: each track's window laid end to end.
    # Different profiles on the two tracks and wheels far apart (a window offset or a
    # track swapped would mix them up); the same arithmetic per point, so exactly equal
    from skidder.bridge.terrain import Heightfield
    rng = np.random.default_rng(9)
    r, dx = 0.03, 0.0093
    right, left = (np.cumsum(rng.normal(0, 0.006, 900)) for _ in range(2))
    hf = Heightfield(0.0, dx, -1.5, 1.0, np.vstack([right, right, left, left]),
                     track_rows=(0, 3))
    x = np.sort(rng.uniform(3.0, 4.5, 400))[:, None] + np.array([0.0, 0.0, -2.5, -2.5])
    tracks = ("right", "left", "right", "left")
    want = np.column_stack([hf.wheel_path(x[:, i], t, r) for i, t in enumerate(tracks)])
    np.testing.assert_array_equal(hf.wheel_path(x, tracks, r), want)
    assert not np.allclose(want[:, 0], hf.wheel_path(x[:, 0], "left", r))   # tracks differ
    with pytest.raises(HeightfieldError, match="track: 2 tracks for x_m of shape"):
        hf.wheel_path(x, ("right", "left"), r)


def test_elevation_reaches_the_last_grid_point():
    from skidder.bridge.terrain import Heightfield
    z = np.tile(np.arange(5.0) * 0.1, (4, 1))
    hf = Heightfield(0.0, 0.5, -1.5, 1.0, z)
    # the grid's corner is inside it: elevation there is the vertex (float32 data: 1e-7)
    assert hf.elevation(hf.x_end_m, hf.y_m[-1]) == pytest.approx(0.4, abs=1e-7)


def test_wheel_phasors_of_a_coherence_model(params):
    # "paper-mean": left = gamma x right + sqrt(1 - gamma²) x an independent cosine with
    # the second phases psi2 (the next draws of default_rng([seed, 1])), gamma = sinc(2 n T)
    from skidder.bridge.terrain import wheel_phasors
    hf = synthesize(analytic.TerrainPSD(ALPHA, BETA), params, speed_mps=V, duration_s=DURATION,
                    seed=SEED, lead_in=False, track_model="paper-mean")
    _, k, n, amp, _, _ = expected_components(params.T)
    rng = np.random.default_rng([SEED, 1])
    psi, psi2 = rng.uniform(0, 2 * np.pi, k.size), rng.uniform(0, 2 * np.pi, k.size)
    gamma = np.sinc(2 * n * params.T)
    xf = 2.3
    _, U = wheel_phasors(hf, V, wheelbase_m=params.WB, front_x_m=xf)
    shift = np.exp(2j * np.pi * n * xf)
    left = amp * shift * (gamma * np.exp(1j * psi) + np.sqrt(1 - gamma**2) * np.exp(1j * psi2))
    np.testing.assert_allclose(U[:, 0], amp * shift * np.exp(1j * psi), rtol=0, atol=1e-11 * amp.max())
    np.testing.assert_allclose(U[:, 1], left, rtol=0, atol=1e-11 * amp.max())


def test_grid_step_and_band_limits(params):
    psd = analytic.TerrainPSD(ALPHA, BETA)
    # dx may be coarse up to n_top dx < 0.5: 2 cm at 5 km/h and 25 Hz is n dx = 0.36
    hf = synthesize(psd, params, speed_mps=V, duration_s=DURATION, seed=SEED, lead_in=False,
                    dx_m=0.02)
    assert hf.dx_m <= 0.02
    # a band reaching below the first component starts at k = 1 (no constant term)
    hf = synthesize(psd, params, speed_mps=V, duration_s=DURATION, seed=SEED, lead_in=False,
                    band_hz=(0.001, 25.0))
    assert hf.meta["k_lo"] == 1


# ------------------------------------------------------------------ long runs: one period repeated
def _cosines(x, P, T, compensate_dx):
    """z_R(x) typed out from docs/twin.md ('Terrain') for a period P: sum_k A_k / sinc²(n_k dx)
    cos(2 pi n_k x + psi_k) over the band's components k = ceil(f_lo P / V) .. floor(f_hi P / V)."""
    k = np.arange(math.ceil(BAND[0] / V * P), math.floor(BAND[1] / V * P) + 1)
    n = k / P
    amp = np.sqrt(2 * ALPHA * n ** (-BETA) / P) / np.sinc(n * compensate_dx) ** 2
    psi = np.random.default_rng([SEED, 1]).uniform(0, 2 * np.pi, k.size)
    return np.cos(2 * np.pi * np.outer(x, n) + psi) @ amp


def test_a_long_run_holds_one_period_whatever_its_duration(params):
    psd = analytic.TerrainPSD(ALPHA, BETA)
    short, long_ = (synthesize(psd, params, speed_mps=V, duration_s=d, seed=SEED, period_max_s=20.0)
                    for d in (40.0, 200.0))
    # 2 and 10 periods of 20 s: the same grid, bit for bit (its memory does not grow)
    assert (short.meta["periods"], long_.meta["periods"]) == (2, 10)
    assert short.meta["period_m"] == long_.meta["period_m"] == pytest.approx(20.0 * V, rel=1e-15)
    np.testing.assert_array_equal(short.z_m, long_.z_m)
    assert short.wrap == long_.wrap
    from_m, n_cells = long_.wrap
    assert n_cells * long_.dx_m == pytest.approx(20.0 * V, rel=1e-14)
    # periodic from the wrap point on, exactly
    i = int(np.ceil((from_m - long_.x0_m) / long_.dx_m))
    np.testing.assert_array_equal(long_.z_m[:, i + n_cells:], long_.z_m[:, i:long_.z_m.shape[1] - n_cells])
    # runs up to one period keep the grid they always had: the whole run, one period
    one = synthesize(psd, params, speed_mps=V, duration_s=20.0, seed=SEED, period_max_s=20.0)
    whole = synthesize(psd, params, speed_mps=V, duration_s=20.0, seed=SEED, period_max_s=None)
    assert one.wrap is None and one.meta["periods"] == 1
    np.testing.assert_array_equal(one.z_m, whole.z_m)


def test_a_wrapped_terrain_reads_the_formulas_far_past_its_grid(params):
    hf = synthesize(analytic.TerrainPSD(ALPHA, BETA), params, speed_mps=V, duration_s=200.0,
                    seed=SEED, period_max_s=20.0)
    P = hf.meta["period_m"]
    # grid vertices 3 to 9 periods past the grid's end, on the right track (y = -T):
    # the surface there is the cosine sum itself, up to MuJoCo's float32 storage of the
    # normalised grid (half an ulp of 2^-24 times the span)
    j = hf.z_m.shape[1] + np.arange(0, 6 * int(P / hf.dx_m), 997) + 3 * int(P / hf.dx_m)
    x = hf.x0_m + j * hf.dx_m
    got = hf.elevation(x, np.full(x.shape, -params.T))
    span = float(np.ptp(hf.z_m))
    np.testing.assert_allclose(got, _cosines(x, P, params.T, hf.dx_m), rtol=0, atol=span * 2.0 ** -23)
    # the sphere's path there is the one whole periods back, where the grid holds it
    k = np.floor((x - hf.wrap[0]) / P)
    np.testing.assert_allclose(hf.wheel_path(x, "right", 0.03), hf.wheel_path(x - k * P, "right", 0.03),
                               rtol=0, atol=1e-12)


def test_obstacles_are_not_laid_on_a_repeating_terrain(params):
    from skidder.bridge.terrain import lay_obstacles
    hf = synthesize(analytic.TerrainPSD(ALPHA, BETA), params, speed_mps=V, duration_s=40.0,
                    seed=SEED, period_max_s=20.0)
    with pytest.raises(HeightfieldError, match="period_max_s=None"):
        lay_obstacles(hf, ["log:x=5,d=0.3"], x_origin_m=0.0)
    with pytest.raises(HeightfieldError, match="period_max_s"):
        synthesize(analytic.TerrainPSD(ALPHA, BETA), params, speed_mps=V, duration_s=40.0,
                   period_max_s=0.0)
    # a repeated period under 1 / 0.1 Hz would drop the band's low end: refused, not dropped
    with pytest.raises(HeightfieldError, match=r"period of 8 s, shorter than 1 / the band's 0\.1 Hz"):
        synthesize(analytic.TerrainPSD(ALPHA, BETA), params, speed_mps=V, duration_s=40.0,
                   period_max_s=8.0)
