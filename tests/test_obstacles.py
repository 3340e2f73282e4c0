"""Discrete obstacles, tires with a size, geometric elements and the passage measures.

docs/obstacles.md derives each tolerance used here.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from skidder import analytic
from skidder.bridge.scenario import Obstacle, ObstacleError, Scenario, ScenarioError, parse_obstacle
from skidder.bridge.terrain import lay_obstacles, obstacle_heights, rolling_disc, synthesize


# ------------------------------------------------------------------ SPEC language
@pytest.mark.parametrize("text, match", [
    ("log:x=5", r"log\.d: missing"),
    ("log:x=5,d=-0.3", r"log\.d: -0\.3; expected"),
    ("log:x=5,d=0.3,angle=75", r"log\.angle: 75; expected -60 <= angle <= 60 deg"),
    ("log:x=5,d=abc", r"log\.d: 'abc'; expected a number \(m\)"),
    ("log:x=5,d=0.3,diameter=2", r"log\.diameter: unknown field; expected one of x, d, angle"),
    ("log:x=5,d=0.3,d=0.2", r"log\.d: given twice"),
    ("stump:x=60,h=0.2,l=0.4,side=up", r"stump\.side: 'up'; expected one of left, right"),
    ("stump:x=60,h=0.2,l=0.4", r"stump\.side: missing"),
    ("ditch:x=80,depth=0.15,w=0.6,tracks=all", r"ditch\.tracks: 'all'; expected one of both"),
    ("tree:x=1,h=2", r"kind 'tree'; expected one of log, stump, rock, ditch"),
    ("x=40,d=0.3", r"expected KIND:FIELD=VALUE"),
    ("log:x=nan,d=0.3", r"log\.x: nan; expected"),
], ids=["missing", "negative", "angle", "not-a-number", "unknown", "twice", "side", "no-side",
        "tracks", "kind", "no-kind", "nan"])
def test_bad_spec_names_the_field(text, match):
    with pytest.raises(ObstacleError, match=match):
        parse_obstacle(text)


def test_spec_round_trips_and_scenario_carries_it():
    specs = ["log:x=40,d=0.3,angle=10", "stump:x=60,h=0.2,l=0.4,side=left",
             "rock:x=61,h=0.1,l=0.5,side=right", "ditch:x=80,depth=0.15,w=0.6"]
    for t in specs:
        o = parse_obstacle(t)
        assert isinstance(o, Obstacle) and parse_obstacle(o.spec) == o
    s = Scenario.create(terrain="flat", obstacles=specs, tire_shape="disc", duration_s=90)
    for back in (Scenario.from_toml(s.to_toml()), Scenario.from_json(s.to_json())):
        assert back.to_dict() == s.to_dict() and back.key == s.key
    assert s.obstacles[3] == "ditch:x=80.0,depth=0.15,w=0.6,tracks=both"
    # obstacles, tire shape and elements are part of the key; the defaults hash as before
    assert s.replace(obstacles=specs[:1]).key != s.key
    assert s.replace(tire_shape="point").key != s.key
    plain = Scenario.create()
    d = plain.to_dict()
    for k in ("obstacles", "tire_shape", "elements", "params_source", "record_s"):
        d.pop(k)            # fields that came later (record_s: to_dict had none then)
    import hashlib
    import json
    assert plain.key == hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]
    with pytest.raises(ScenarioError, match=r"obstacles\[0\]: log\.d"):
        Scenario.create(obstacles=["log:x=1,d=9"])
    with pytest.raises(ScenarioError, match=r"duration_s: 16.0; expected >= .* for the obstacles"):
        Scenario.create(terrain="flat", obstacles=["log:x=40,d=0.3"], duration_s=16)


def test_cli_refuses_a_bad_obstacle_in_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "skidder.bridge.cli", "rollout", "--terrain", "flat",
                        "--obstacle", "stump:x=3,h=0.2,l=0.4,side=middle", "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "stump.side: 'middle'" in lines[0], r.stderr


@pytest.mark.engine
def test_cli_rollout_over_a_log_says_what_it_wrote_and_what_is_no_check(tmp_path):
    # the table's terrain ratios are meaningless over an obstacle (docs/obstacles.md): the
    # command must say so, and its "wrote" line must name the passage files it did write
    out = tmp_path / "o"
    r = subprocess.run([sys.executable, "-m", "skidder.bridge.cli", "rollout", "--terrain", "flat",
                        "--duration-s", "16", "--obstacle", "log:x=5,d=0.1", "--tire-shape", "disc",
                        "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "no check of the twin" in r.stdout
    wrote = r.stdout.strip().splitlines()[-1].split("wrote ", 1)[1].split(": ", 1)[1]
    names = []
    for item in wrote.split(", "):
        stem, _, exts = item.rpartition(".")
        names += [f"{stem}.{e}" for e in exts.split("/")]
    assert {"passage1.png", "passage1.svg", "passage1.csv"} <= set(names)
    assert sorted(p.name for p in out.iterdir()) == sorted(names)


# ------------------------------------------------------------------ geometry
def _flat(params, dx=0.005, duration_s=16.0):
    return synthesize(Scenario.create(terrain="flat").terrain_psd, params, speed_mps=5 / 3.6,
                      duration_s=duration_s, dx_m=dx)


def test_obstacles_on_the_tracks():
    p = analytic.load_params("table3")
    hf = _flat(p)
    x0 = 30.0
    out = lay_obstacles(hf, ["log:x=1,d=0.3,angle=20", "stump:x=3,h=0.2,l=0.4,side=left",
                             "ditch:x=5,depth=0.1,w=0.6,tracks=right"], x_origin_m=x0)
    z = out.z_m
    xr = x0 + 1 - p.T * np.tan(np.radians(20))     # the angled log crosses the right track first
    xl = x0 + 1 + p.T * np.tan(np.radians(20))
    i_r, i_l = np.argmin(abs(hf.x_m - xr)), np.argmin(abs(hf.x_m - xl))
    # the flat ground is sub-micrometre (FLAT_TERRAIN): the top of a log is its diameter,
    # less the drop of the circle at the nearest vertex, <= dx/2 off the axis: (dx/2)²/(2a)
    top = 0.3 - (hf.dx_m / 2) ** 2 / (2 * 0.15) - 1e-6
    assert top <= z[0, i_r] <= 0.3 + 1e-6 and top <= z[3, i_l] <= 0.3 + 1e-6
    # its section along x is an ellipse: half-length a / cos(angle) at each track
    on = np.flatnonzero(z[0] > 0.01)
    on = on[hf.x_m[on] < x0 + 2]
    assert (on[-1] - on[0]) * hf.dx_m == pytest.approx(0.3 / np.cos(np.radians(20)), abs=2 * hf.dx_m)
    i = np.argmin(abs(hf.x_m - (x0 + 3)))
    assert z[2, i] == pytest.approx(0.2, abs=1e-5) and abs(z[0, i]) < 1e-5     # stump: left only
    i = np.argmin(abs(hf.x_m - (x0 + 5)))
    assert z[0, i] == pytest.approx(-0.1, abs=1e-5) and abs(z[3, i]) < 1e-5    # rut: right only
    assert z[0, i] == z[1, i] and z[2, i] == z[3, i]       # each ribbon flat across y
    assert out.obstacles[0].kind == "log" and out.obstacle_origin_m == x0
    assert out.meta["obstacles"][0]["kind"] == "log"       # the provenance record keeps them


def test_rolling_disc_over_a_log_is_the_circle_of_radius_R_plus_r():
    """The disc's centre over a cylinder of radius a follows the circle of radius R + a about
    the cylinder's axis wherever it rests on the log. Tolerance: the envelope is a maximum
    over the grid's vertices, so it misses the true contact point, <= dx/2 away, by
    f''(dx/2)²/2 with f = log profile + disc circle: |f''| = (1/a + 1/R) / cos³(slope), and
    the steepest contact, where the disc also touches the ground, has
    cos(slope) = (R - a)/(R + a)."""
    R, a, dx = 0.8, 0.15, 0.005
    x = np.arange(-2, 2, dx)
    prof = np.nan_to_num(obstacle_heights(parse_obstacle("log:x=0,d=0.3"), x, "right", 1.0, 0.0))
    centre = rolling_disc(prof, dx, R) + R
    reach = 2 * np.sqrt(R * a)                  # the disc touches ground and log at once here
    on = np.abs(x) < 0.98 * reach
    circle = a + np.sqrt((R + a) ** 2 - x[on] ** 2)
    tol = (dx / 2) ** 2 / 2 * (1 / a + 1 / R) / ((R - a) / (R + a)) ** 3
    assert np.max(np.abs(centre[on] - circle)) <= tol
    off = np.abs(x) > 1.02 * reach
    assert np.max(np.abs(centre[off] - R)) < 1e-12         # on the ground beyond it


def test_linear_peaks_scale_with_a_small_obstacle():
    """The linear model is linear: the same bump twice as high gives twice the response,
    to the FFT's round-off."""
    from skidder.bridge.compare import LinearFilter, channel_rows
    p = analytic.load_params("table3")
    model = analytic.model13(p)
    dt, V = 2e-3, 5 / 3.6
    t = np.arange(0, 20, dt)
    ob = [parse_obstacle(f"rock:x=0,h={h},l=0.5,side=left") for h in (0.01, 0.02)]
    lf = LinearFilter(model, t.size, dt, channel_rows(model))
    peaks = []
    for o in ob:
        # front wheels 3 m before the bump at t = 0, rear wheels WB behind them
        xw = V * t[:, None] - 3.0 - np.array([0.0, 0.0, p.WB, p.WB])[None]
        z0 = np.column_stack([np.nan_to_num(obstacle_heights(o, xw[:, i], "right" if i % 2 == 0 else "left",
                                                             p.T, 0.0)) for i in range(4)])
        peaks.append(np.max(np.abs(lf.outputs(z0)), axis=0))
    np.testing.assert_allclose(peaks[1], 2 * peaks[0], rtol=1e-9)
    assert np.all(peaks[0] > 0)          # a one-sided bump excites z, pitch and roll


# ------------------------------------------------------------------ engine
@pytest.fixture(scope="module")
def bump_run():
    from skidder.bridge.studies import run_twin
    s = Scenario.create(terrain="flat", obstacles=["rock:x=2,h=0.01,l=1.0,side=left"],
                        duration_s=16, tires=("bonded",))
    return run_twin(s, progress=False)


@pytest.mark.engine
def test_small_bump_linear_and_bonded_agree(bump_run):
    """A 1 cm, 1 m smooth bump under one track: bonded engine and linear model agree.

    Differences, each bounded: implicitfast shifts each mode by -zeta w dt / 2 and changes
    the response near a peak by ~ w dt / 2 (0.6 % at 2 Hz, 1 % at 3.1 Hz, the roll mode);
    the first-order qmap and K_geo move the low modes by <= 0.7 % (docs/engine.md, level 2),
    which shifts the phase of a decaying oscillation by ~ 0.7 % x cycles in the window
    (~ 10 at 2 Hz over 5 s: 0.07 rad); 4 % bounds their sum on peak and VDV."""
    ps = bump_run.passages[0]
    e = ps.linear_error("bonded")
    for ch in ("z", "theta", "phi"):
        assert abs(e[ch]["peak"]) < 0.04, (ch, e)
        assert abs(e[ch]["vdv"]) < 0.04, (ch, e)
    s = bump_run.summary()["passages"][0]
    assert s["metrics"]["bonded"]["z"]["vdv"] > 0 and s["excited_channels"] == ["z", "theta", "phi"]
    assert all(not iv for iv in s["airborne_intervals_s_per_wheel"])   # bonded: no contact run
    assert bump_run.summary()["units"]["passages"]["vdv"]["z"] == "m/s^1.75"


@pytest.mark.engine
def test_passage_figure_and_files(bump_run, tmp_path):
    from skidder.bridge.display import write_rollout_outputs
    files = write_rollout_outputs(bump_run, tmp_path / "out")
    names = {f.name for f in files}
    assert {"passage1.png", "passage1.svg", "passage1.csv"} <= names
    assert (tmp_path / "out" / "passage1.png").read_bytes()[:4] == b"\x89PNG"
    head = (tmp_path / "out" / "passage1.csv").read_text().splitlines()[1]
    assert head.startswith("time_s,z_bonded,theta_bonded,phi_bonded,z_linear")


@pytest.mark.engine
@pytest.mark.slow
def test_engine_wheel_centre_over_a_log_follows_the_circle():
    """Exact check: at crawling speed (1 km/h) the contact-mode disc wheel's centre over a
    log of radius a follows the circle of radius R + a about its axis.

    The engine's sphere (radius r) rides the grid's rolling-disc profile of radius R - r,
    so its centre traces the R-disc's centre minus (R - r). Measured from the engine,
    stepped as the twin steps it (the model `run_twin` builds, from its initial state):
    the sphere centre lifted out of its penetration, p / n_z with p and n the deepest
    of its contacts (MuJoCo's own depth and normal), + R - r. The penetration is read,
    not modelled: how many prisms share the load, and so how deep the sphere sinks
    under it, changed in MuJoCo 4.2 (flat ground: 3-6 contacts on 4.1, one on 4.2), and
    a compliance measured on the flat would miss by 1.2-1.6 mm on the log there
    (docs/engine.md, 'MuJoCo releases'). Tolerance: the grid's vertex term (as the numpy
    check, dx = 2 mm here), 1e-6 m for the tire body's inertia at 1 km/h, and 0.05 mm for
    the scatter of MuJoCo's per-prism contact depth (measured 0.04 mm; docs/twin.md,
    'Contact on the heightfield'): 1/40 of the grid step.
    """
    import mujoco
    from skidder.bridge.engine import build, initial_state
    from skidder.bridge.studies._twin import scenario_heightfield
    a = 0.1
    s = Scenario.create(terrain="flat", obstacles=[f"log:x=0.5,d={2 * a}"], speed_mps=1 / 3.6,
                        duration_s=24, tires=("contact",), tire_shape="disc")
    p = s.params
    hf = scenario_heightfield(s)
    em = build(p, vehicle=s.vehicle, tires="contact", hfield=hf, speed_mps=s.speed_mps,
               timestep_s=s.dt_s)
    m, d = em.model, mujoco.MjData(em.model)
    state, _ = initial_state(em, s.speed_mps)
    mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    g = m.geom("tire1_sphere").id
    r = float(m.geom_size[g, 0])
    xc = hf.obstacle_origin_m + 0.5
    reach = 2 * np.sqrt(p.R * a)
    # step past the log (the run's lead-in comes first, so not duration_s alone)
    mujoco.mj_forward(m, d)
    n_step = int(np.ceil((xc + reach - d.geom_xpos[g, 0] + 0.05) / s.speed_mps / s.dt_s))
    wx, lifted = np.full(n_step, np.nan), np.full(n_step, np.nan)
    for k in range(n_step):
        mujoco.mj_step(m, d)
        x, z = d.geom_xpos[g, 0], d.geom_xpos[g, 2]
        wx[k] = x
        if abs(x - xc) >= reach:
            continue
        mine = [c for c in range(d.ncon) if g in d.contact[c].geom]
        if mine:
            con = d.contact[min(mine, key=lambda c: d.contact[c].dist)]
            n_z = abs(con.frame[2])
            lifted[k] = z - con.dist / n_z
    u = wx - xc
    on = np.abs(u) < 0.95 * reach
    assert np.all(np.isfinite(lifted[on])), "the wheel left the log"
    centre = lifted[on] + p.R - r
    circle = a + np.sqrt((p.R + a) ** 2 - u[on] ** 2)
    dx = hf.dx_m
    tol = (dx / 2) ** 2 / 2 * (1 / a + 1 / p.R) / ((p.R - a) / (p.R + a)) ** 3 + 1e-6 + 5e-5
    err = centre - circle
    assert np.max(np.abs(err)) <= tol, (np.max(np.abs(err)), tol)
    # and the wheel really climbed it: the centre rose by the log's diameter
    assert np.max(centre) - p.R == pytest.approx(2 * a, abs=tol)
    assert on.sum() > 1000                         # the whole crossing, not a few steps


@pytest.mark.engine
def test_geometric_elements_start_in_equilibrium():
    """Geometric elements: the wheels ride their frame and axle; at the design pose the
    tire slides carry the static loads, so the vehicle joints are in equilibrium to
    round-off and the tire bodies' residual is the contact impedance's change with the new
    tree's inverse weight (< 3 m/s² on a 20 kg body: < 0.03 mm of settling)."""
    import mujoco
    from skidder.bridge.engine import EngineError, build
    p = analytic.load_params("table3")
    em = build(p, tires="contact", elements="geometric")
    m, d = em.model, mujoco.MjData(em.model)
    d.qpos[:] = em.qpos_design
    mujoco.mj_forward(m, d)
    tire = [m.joint(f"tire{i}_z").dofadr[0] for i in range(1, 5)]
    veh = np.setdiff1d(np.arange(m.nv), tire + [m.joint("carriage_x").dofadr[0]])
    assert np.max(np.abs(d.qacc[veh])) < 1e-6
    assert np.max(np.abs(d.qacc[tire])) < 3.0
    assert m.body("tire3").parentid == m.body("axle").id         # the rear wheels ride the axle
    assert m.body("tire1").parentid == m.body("sprung").id       # the front wheels the frame
    with pytest.raises(EngineError, match="elements: 'geometric' needs tires='contact'"):
        build(p, tires="bonded", elements="geometric")


# ------------------------------------------------------------------ geometric elements
def _wheel_centre_offsets(em):
    """(4,) height of each wheel centre above its attachment body's cg at the design pose:
    front (and 3-DOF rear) on the frame, -(h + h1) + s0; 13-DOF rear on the axle, s0
    (the axle cg is at the wheel-centre height R), s0 the tire slide's design value."""
    p = em.params
    s0 = np.array([em.qpos_design[em.model.joint(f"tire{i}_z").qposadr[0]] for i in range(1, 5)])
    on_axle = np.array([False, False, True, True]) if em.vehicle == "13dof" else np.zeros(4, bool)
    return np.where(on_axle, 0.0, -(p.h + p.h1)) + s0, on_axle


@pytest.mark.engine
@pytest.mark.parametrize("name", ["table3", "table3-unsuspended"], ids=["13dof", "3dof"])
def test_geometric_level1_reduces_to_the_analytic_matrices(name):
    """Geometric elements linearised at the design pose are the analytic K and C, to the
    linear-elements level-1 tolerance, and the analytic M plus the wheels' own mass.

    K, C: the site springs are linear along their transmission, so central differences
    of their elastic part are exact to rounding, as for joints and fixed tendons:
    1e-9 (tests/test_engine_structure.py). M: the wheels (m_t, I_t) now ride the frame
    and axle; held in the world in z (T), they still move fore-aft and sideways with
    their body. Closed form per wheel, centre at depth z_c below its body's cg
    (v = v_cg + w x r, w = (-phi', theta', 0)): v_x = theta' (z_c + z_body),
    v_y = y' + phi' z_c; Delta T = m_t (v_x² + v_y²)/2 + I_t (phi'² + theta'²)/2.
    Only mj_fullM's arithmetic and the map remain: 1e-12, as for the linear M."""
    import mujoco  # noqa: F401
    from skidder.bridge.engine import TIRE_MASS_KG, build, linearise
    p = analytic.load_params(name)
    lin = analytic.model13(p) if name == "table3" else analytic.model3(p)
    em = build(p, tires="contact", elements="geometric")
    li = linearise(em)
    fro = lambda a, b: np.linalg.norm(a - b) / np.linalg.norm(b)
    assert fro(li.K, lin.K) <= 1e-9
    assert fro(li.C, lin.C) <= 1e-9
    zc, on_axle = _wheel_centre_offsets(em)
    I_t = float(em.model.body("tire1").inertia[0])
    n = lin.n
    ix = {c: i for i, c in enumerate(lin.coords)}
    dM = np.zeros((n, n))
    for i in range(4):
        vx, vy = np.zeros(n), np.zeros(n)
        if on_axle[i]:
            vx[ix["theta_s"]] = zc[i] - (p.h + p.h1)     # the axle swings with the pitch hinge
            vy[ix["y_ur"]], vy[ix["phi_ur"]] = 1.0, zc[i]
            roll = ix["phi_ur"]
        else:
            vx[ix["theta_s"]] = zc[i]
            if "y_s" in ix:
                vy[ix["y_s"]] = 1.0
            vy[ix["phi_s"]] = zc[i]
            roll = ix["phi_s"]
        dM += TIRE_MASS_KG * (np.outer(vx, vx) + np.outer(vy, vy))
        dM[roll, roll] += I_t
        dM[ix["theta_s"], ix["theta_s"]] += I_t
    assert fro(li.M, lin.M + dM) <= 1e-12
    assert np.linalg.norm(dM) > 1e-4 * np.linalg.norm(lin.M)      # the test sees the wheels


def _closure_point(p, q):
    """link_left's cut point relative to the sprung-side bushing, in the sprung frame
    (y, z), m: the planar chain sprung -> link_right -> axle -> link_left written out
    from the Params geometry (docs/engine.md, 'Topology'). q: the nine bushing joints
    (z, y slide, x hinge) x (3s, 3u, 4u). Each body: X = pos + t + A + Rot(a)(x - A)."""
    lo, L = p.L0 / 2, p.L1 + p.L0
    def rot(a, v):
        c, s = np.cos(a), np.sin(a)
        return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])
    chain = [((-(p.L1 + lo), -p.h), (lo, 0.0)),          # link_right in sprung, its anchor
             ((p.L1 + lo, -p.h1), (-L, p.h1)),           # axle in link_right
             ((p.L1 + lo, p.h1), (lo, 0.0))]             # link_left in axle
    x = np.array([-lo, 0.0])                              # the cut site on link_left
    for k in (2, 1, 0):
        pos, A = map(np.array, chain[k])
        z, y, a = q[3 * k: 3 * k + 3]
        x = pos + np.array([y, z]) + A + rot(a, x - A)
    return x - np.array([p.L1, -p.h])


@pytest.mark.engine
def test_geometric_closing_bushing_follows_the_true_chain():
    """The closing bushing's z and y springs read the cut point's displacement in the
    sprung frame at any pose, and its preload's geometric stiffness is -F0 times the
    curvature of that displacement.

    Second method: the planar chain's kinematics in numpy (_closure_point). Large pose:
    slides 3 cm, angles 0.15 rad; both sides do trigonometry on the same numbers: 1e-12 m.
    Curvature: central second differences of _closure_point with step 1e-4 (error
    ~ h² f''''/12 ~ 1e-9 of f'' here); linearise's K_pre, differences of forces of
    ~1e4 N at 1e-6: ~1e-6 N/m; 1e-6 relative bounds both."""
    import mujoco
    from skidder.bridge.engine import build, linearise
    p = analytic.load_params("table3")
    em = build(p, tires="contact", elements="geometric")
    m, d = em.model, mujoco.MjData(em.model)
    names = [f"bush{s}_{c}" for s in ("3s", "3u", "4u") for c in ("z", "y", "t")]
    dof = np.array([m.joint(n).dofadr[0] for n in names])
    rng = np.random.default_rng(11)
    d.qpos[:] = em.qpos_design
    q = rng.uniform(-1, 1, 9) * np.tile([0.03, 0.03, 0.15], 3)
    d.qpos[dof] = q
    for j in ("sprung_z", "sprung_y", "sprung_pitch", "sprung_roll"):
        d.qpos[m.joint(j).qposadr[0]] = rng.uniform(-0.1, 0.1)   # the frame's own motion must not count
    mujoco.mj_forward(m, d)
    y, z = _closure_point(p, q)
    az, ay = m.actuator("bush4s_z").id, m.actuator("bush4s_y").id
    assert abs(d.actuator_length[az] - z) < 1e-12 and abs(d.actuator_length[ay] - y) < 1e-12
    assert abs(z) > 0.01 and abs(y) > 0.01       # the pose is large enough to see a slip
    # preload geometric stiffness
    d.qpos[:] = em.qpos_design
    mujoco.mj_forward(m, d)
    F0 = d.actuator_force[[az, ay]]
    assert abs(F0[0]) > 1e3                       # the bushing carries the axle load
    h = 1e-4
    H = np.zeros((2, 9, 9))
    for i in range(9):
        for j in range(9):
            def f(si, sj):
                e = np.zeros(9)
                e[i] += si * h
                e[j] += sj * h
                return _closure_point(p, e)[::-1]          # (z, y)
            H[:, i, j] = (f(1, 1) - f(1, -1) - f(-1, 1) + f(-1, -1)) / (4 * h * h)
    Kj = np.zeros((m.nv, m.nv))
    Kj[np.ix_(dof, dof)] = -(F0[0] * H[0] + F0[1] * H[1])
    li = linearise(em)
    expect = li.T.T @ Kj @ li.T
    assert np.linalg.norm(li.K_pre - expect) <= 1e-6 * np.linalg.norm(expect)


@pytest.mark.engine
def test_geometric_contact_normal_acts_through_the_wheel_centre():
    """On a log's face the frictionless normal is steep, and with geometric elements its
    line of action passes through the wheel centre (a rigid wheel's normal does), not
    through a point at ground level R - r below it.

    The wheel centre from the frame's pose and the Params geometry, independently of
    where the model put its sphere; set on the log's R + a circle (docs/obstacles.md,
    exact check) 1 mm low so that it touches. The sphere meets several prisms. Its
    deepest contact is the sphere against the surface, whose normal passes through the
    sphere's centre exactly: 1e-9 m (rounding). From MuJoCo 4.2 on, the other prisms'
    contacts carry the deepest face's normal at their own points (its changelog: hits
    projected onto exterior faces), so they pass the centre at up to the contact cap's
    half-width sqrt(2 r p) (p the deepest penetration); the solved forces' resultant
    then passes within that width times sum |F_i| / |sum F_i| (measured 0.02-0.5 mm on
    4.2, 0 on 4.1; docs/engine.md, 'MuJoCo releases'). The bug it catches, a contact
    point at ground level, misses by (R - r) sin(tilt): 4.4 cm measured on the
    shallowest contact, and every contact misses by it."""
    import mujoco
    from skidder.bridge.engine import build
    from skidder.bridge.studies._twin import scenario_heightfield
    a = 0.1
    s = Scenario.create(terrain="flat", obstacles=[f"log:x=3,d={2 * a}"], duration_s=16,
                        tire_shape="disc", elements="geometric")
    p = s.params
    hf = scenario_heightfield(s)
    em = build(p, tires="contact", hfield=hf, elements="geometric", speed_mps=s.speed_mps)
    m, d = em.model, mujoco.MjData(em.model)
    d.qpos[:] = em.qpos_design
    x_log = hf.obstacle_origin_m + 3.0
    u = -0.35                                     # wheel centre 0.35 m before the log axis
    d.qpos[m.joint("carriage_x").qposadr[0]] = x_log + u - p.WB1
    lift = a + np.sqrt((p.R + a) ** 2 - u ** 2) - p.R - 1e-3
    for i in (1, 2):
        d.qpos[m.joint(f"tire{i}_z").qposadr[0]] += lift
    mujoco.mj_forward(m, d)
    sp = m.body("sprung").id
    H = p.R + p.h1 + p.h
    r_sphere = float(m.geom_size[m.geom("tire1_sphere").id, 0])
    tilt = {}
    f6 = np.zeros(6)
    for i, y in ((1, -p.T), (2, p.T)):
        body = m.body(f"tire{i}").id
        slide = d.qpos[m.joint(f"tire{i}_z").qposadr[0]]
        centre = d.xpos[sp] + d.xmat[sp].reshape(3, 3) @ np.array([p.WB1, y, -H + p.R + slide])
        mine = [c for c in range(d.ncon) if body in [m.geom_bodyid[g] for g in d.contact[c].geom]]
        assert mine, i
        deepest = min(mine, key=lambda c: d.contact[c].dist)
        con = d.contact[deepest]
        n = con.frame[:3]
        off = centre - con.pos
        miss = np.linalg.norm(off - (off @ n) * n)      # distance of the centre from the normal line
        assert miss < 1e-9, (i, miss)
        tilt[i] = abs(n[0])
        # the resultant of the solved contact forces about the centre
        F, Mc, F_abs = np.zeros(3), np.zeros(3), 0.0
        for c in mine:
            mujoco.mj_contactForce(m, d, c, f6)
            f = d.contact[c].frame.reshape(3, 3).T @ f6[:3]
            F += f
            Mc += np.cross(d.contact[c].pos - centre, f)
            F_abs += np.linalg.norm(f)
        arm = np.linalg.norm(Mc) / np.linalg.norm(F)
        assert arm <= np.sqrt(2 * r_sphere * -con.dist) * F_abs / np.linalg.norm(F), (i, arm)
    # the steepest must be steep, or the test could not tell the centre from the ground point
    assert sorted(tilt) == [1, 2] and min(tilt.values()) > np.sin(np.radians(15)), tilt


@pytest.mark.engine
@pytest.mark.parametrize("vehicle", ["13dof", "3dof"])
def test_geometric_elements_cross_a_large_log(vehicle):
    """A 0.4 m log at 5 km/h, disc tires, geometric elements: the run completes (the energy
    check raises on a blow-up) and stays an honest motion: the vehicle's energy below
    2 E_ref, the bound the roughest honest runs of the envelope keep (docs/engine.md,
    'Envelope'), and the front wheels really fly (the log is no small perturbation).
    With the ground normal at ground level instead of through the wheel centre both
    vehicles diverged here."""
    from skidder.bridge.studies import run_twin
    s = Scenario.create(vehicle=vehicle, terrain="flat", obstacles=["log:x=3,d=0.4"],
                        duration_s=16, tires=("contact",), tire_shape="disc", elements="geometric")
    run = run_twin(s, progress=False)
    f = run.results["contact"].findings
    assert f.peak_energy_ratio < 2.0, f
    assert min(f.airborne_s[:2]) > 0.1, f
