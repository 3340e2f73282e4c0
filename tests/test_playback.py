"""Engine rollout -> viewer: solids in real dimensions, playback.html, scene.npz,
the PSD figure, and ``skidder view`` (port taken, missing scene, clean Ctrl-C)."""

from __future__ import annotations

import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import mujoco
import numpy as np
import pytest

from skidder import analytic
from skidder import viz
from skidder.bridge import display as pbm
from skidder.bridge.compare import analytic_reference, compare
from skidder.bridge.terrain import synthesize
from skidder.bridge.engine import build
from skidder.bridge.engine import RunSpec, simulate
from _proc import children, served_address

pytestmark = pytest.mark.engine

REPO = Path(__file__).resolve().parents[1]
V = 5 / 3.6
# One 8 s Welch segment after the lead-in (~24 s at 5 km/h): ~32 s simulated per
# tire mode, about 3 s of wall time for both.
DURATION_S = 8.0
MODES = ("bonded", "contact")


@pytest.fixture(scope="module")
def run():
    params = analytic.load_params("table3")
    hf = synthesize(analytic.terrain("forestry"), params, speed_mps=V, duration_s=DURATION_S, seed=3)
    engines = {t: build(params, vehicle="13dof", tires=t, hfield=hf, speed_mps=V) for t in MODES}
    results = dict(zip(MODES, simulate([RunSpec(engines[t], hf, V, label=t) for t in MODES],
                                       duration_s=DURATION_S, progress=False)))
    ref = analytic_reference(analytic.model13(params), hf, V, results["bonded"].dt_s)
    comps = {t: compare(results[t], ref, budget=False) for t in MODES}
    return params, hf, engines, results, comps


@pytest.fixture(scope="module")
def out_dir(run, tmp_path_factory):
    _, hf, engines, results, _ = run
    d = tmp_path_factory.mktemp("rollout")
    pbm.save_rollout_scene(results["contact"], engines["contact"], hf, d)
    return d


# --- solids ---------------------------------------------------------------------

def _by_name(parts):
    return {p.name: p for p in parts}


def test_parts_have_the_models_dimensions(run):
    p, _, engines, _, _ = run
    parts = _by_name(pbm.body_parts(engines["contact"]))
    for w in ("tire1", "tire2", "tire3", "tire4"):
        assert parts[w].kind == "cylinder" and parts[w].size[0] == p.R      # wheel radius R
    assert parts["axle"].kind == "cylinder" and parts["axle"].size == (0.1, 2 * p.T)
    for link in ("link_right", "link_left"):
        assert parts[link].size[1] == pytest.approx(p.L0)                   # 160 mm links
    assert parts["cab"].opacity < 1
    # the suspension's parts are told apart by colour: sprung, unsprung, links, wheels
    colours = {parts[n].color for n in ("sprung_box0", "axle", "link_right", "tire1")}
    assert len(colours) == 4
    assert parts["hanger_right"].color == parts["sprung_box0"].color
    assert parts["bracket_right"].color == parts["axle"].color


def test_3dof_model_has_no_links():
    em = build(analytic.load_params("table3-unsuspended"), vehicle="3dof", tires="bonded")
    names = {p.name for p in pbm.body_parts(em)}
    assert not any(n.startswith(("link", "hanger", "bracket")) for n in names)
    assert {"tire1", "tire4", "cab", "seat"} <= names


def test_part_poses_match_mujocos_geom_frames(run):
    """Composed part poses against MuJoCo's own visual-geom frames at a tilted pose."""
    _, _, engines, _, _ = run
    em = engines["contact"]
    m = em.model
    d = mujoco.MjData(m)
    d.qpos[:] = em.qpos_design
    for j, val in (("sprung_pitch", 0.05), ("sprung_roll", -0.04), ("bush3s_t", 0.03)):
        d.qpos[m.joint(j).qposadr[0]] += val
    mujoco.mj_kinematics(m, d)
    names = tuple(m.body(i).name for i in range(1, m.nbody))
    pos = np.repeat(d.xpos[None, 1:], 2, axis=0)
    quat = np.repeat(d.xquat[None, 1:], 2, axis=0)
    parts = pbm.body_parts(em)
    scene = pbm.RolloutScene(np.array([0.0, 0.01]), names, pos, quat, parts, terrain=None)
    _, poses = scene.part_poses()
    checked = 0
    for g in range(m.ngeom):
        if m.geom_group[g] != 1:
            continue
        body = m.body(m.geom_bodyid[g]).name
        k = [i for i in range(m.ngeom) if m.geom_group[i] == 1 and m.geom_bodyid[i] == m.geom_bodyid[g]].index(g)
        items = em.body_shapes[body]
        name = body if len(items) == 1 else f"{body}_{items[k][0]}{k}"
        pose = poses[name]
        # same arithmetic up to rounding: 1e-12 m
        np.testing.assert_allclose(pose[0, :3], d.geom_xpos[g], atol=1e-12)
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, pose[0, 3:])
        R = R.reshape(3, 3)
        G = d.geom_xmat[g].reshape(3, 3)
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER:
            # viz draws a cylinder along its local y; MuJoCo along the geom's z
            assert abs(R[:, 1] @ G[:, 2]) == pytest.approx(1.0, abs=1e-12)
        else:
            np.testing.assert_allclose(np.abs(R.T @ G), np.eye(3), atol=1e-12)
        checked += 1
    assert checked == sum(len(v) for v in em.body_shapes.values())


def test_wheels_sit_on_the_contact_spheres(run):
    """Wheel bottoms are the engine's sphere bottoms (tire_z_m) at every pose sample."""
    p, hf, engines, results, _ = run
    r = results["contact"]
    scene = pbm.rollout_scene(r, engines["contact"], hf)
    t, poses = scene.part_poses(max_duration_s=None)
    idx = np.round(t / r.dt_s).astype(int)
    inside = idx < r.time_s.size
    for i, w in enumerate(("tire1", "tire2", "tire3", "tire4")):
        bottom = poses[w][inside, 2] - p.R
        # float32 storage of z ~ 1 m: 1e-7 m; the rest is identical arithmetic
        np.testing.assert_allclose(bottom, r.tire_z_m[idx[inside], i], atol=1e-6)
    # At t = 0 on the flat lead-in the wheels touch the ground at z = 0 (less the
    # contact penetration under the static load: 1.3 mm measured with the contact time
    # constant 4 dt, d = 0.8, i.e. ~24 kN over the contact stiffness ~1.9e7 N/m).
    assert max(abs(poses[w][0, 2] - p.R) for w in ("tire1", "tire4")) < 2e-3


# --- playback.html --------------------------------------------------------------

def test_playback_html_is_self_contained(run, tmp_path):
    _, hf, engines, results, _ = run
    path = pbm.write_playback(results["contact"], engines["contact"], hf, tmp_path, exaggeration=3.0)
    assert path == tmp_path / "playback.html"
    assert sorted(q.name for q in tmp_path.iterdir()) == ["playback.html"]    # no temp file left
    text = path.read_text(encoding="utf-8")
    assert not re.search(r"""<(script|link|img)[^>]+(src|href)\s*=""", text)   # nothing loaded
    assert "exaggerated \u00d73" in text
    assert "13dof table3, contact tires" in text


def test_one_scene_writes_both_files(run, tmp_path):
    # write_rollout_outputs builds the scene once for playback.html and scene.npz: the
    # files are those of the result's own calls, byte for byte
    _, hf, engines, results, _ = run
    args = (results["contact"], engines["contact"], hf)
    scene = pbm.rollout_scene(*args)
    a, b = tmp_path / "a", tmp_path / "b"
    for d, src in ((a, args), (b, (scene, None, None))):
        pbm.write_playback(*src, d)
        pbm.save_rollout_scene(*src, d)
        pbm.write_playback(*src, d / "titled", title="t <1>")
    for name in ("playback.html", "scene.npz", "titled/playback.html"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert "t &lt;1&gt;" in (b / "titled/playback.html").read_text(encoding="utf-8")


def test_playback_size_for_60_s_under_10_mb(run):
    """Size grows linearly with the shown time (the terrain mesh is capped): measure the
    cost per second on two windows of this run and extrapolate to a 60 s rollout,
    which shows lead-in + 60 s."""
    _, hf, engines, results, _ = run
    r = results["contact"]
    scene = pbm.rollout_scene(r, engines["contact"], hf)
    windows = (10.0, 20.0)
    sizes = [len(viz.playback_html(scene.playback(max_duration_s=w)).encode()) for w in windows]
    per_s = (sizes[1] - sizes[0]) / (windows[1] - windows[0])
    shown_60 = min(r.analysis_start_s + 60.0, pbm.MAX_PLAYBACK_S)
    est = sizes[1] + per_s * (shown_60 - windows[1])
    print(f"playback.html: {per_s / 1e3:.1f} kB/s of record, {est / 1e6:.2f} MB for a 60 s rollout "
          f"({shown_60:.1f} s shown, {len(scene.parts)} solids at 30 fps)")
    assert per_s > 0
    assert est < 10e6
    # the default window bounds any run: the default 300 s rollout shows 120 s
    assert sizes[1] + per_s * (pbm.MAX_PLAYBACK_S - windows[1]) < 10e6


def test_playback_window_and_checks(run):
    _, hf, engines, results, _ = run
    scene = pbm.rollout_scene(results["bonded"], engines["bonded"], hf)
    pb = scene.playback(max_duration_s=5.0)
    assert pb.duration_s == pytest.approx(5.0, abs=0.011)                  # 10 ms pose stride
    assert "first 5 s of" in pb.title
    assert scene.playback(max_duration_s=None).duration_s == pytest.approx(scene.duration_s)
    with pytest.raises(pbm.SceneError, match="exaggeration"):
        scene.playback(exaggeration=0.0)
    with pytest.raises(pbm.SceneError, match="max_duration_s"):
        scene.playback(max_duration_s=-1.0)
    with pytest.raises(pbm.SceneError, match="engine_model"):
        pbm.rollout_scene(results["bonded"], object(), hf)


# --- scene.npz ------------------------------------------------------------------

def test_scene_round_trip(run, out_dir):
    _, hf, engines, results, _ = run
    fresh = pbm.rollout_scene(results["contact"], engines["contact"], hf)
    back = pbm.load_rollout_scene(out_dir)
    assert back.parts == fresh.parts
    assert back.body_names == fresh.body_names
    assert back.title == fresh.title
    assert back.meta["tires"] == "contact" and back.meta["hfield"]["seed"] == 3
    np.testing.assert_array_equal(back.times_s, fresh.times_s)
    np.testing.assert_array_equal(back.body_pos, fresh.body_pos)         # float32 both sides
    np.testing.assert_array_equal(back.body_quat, fresh.body_quat)
    for a, b in zip(back.terrain, fresh.terrain):
        np.testing.assert_array_equal(a, b)
    # the same viewer input, hence the same page
    assert viz.playback_html(back.playback()) == viz.playback_html(fresh.playback())
    assert not [q for q in out_dir.iterdir() if q.name.startswith(".")]   # atomic: no temp left


@pytest.mark.parametrize("make, match", [
    (lambda d: d / "missing", "is not a directory"),
    (lambda d: d, r"holds no rollout scene \(scene.npz\)"),
    (lambda d: (d / "scene.npz").write_bytes(b"not a zip") and d, "not a skidder rollout scene"),
    (lambda d: np.savez(d / "scene.npz", format=np.array("other/9")) or d, "format 'other/9'"),
], ids=["no-dir", "no-scene", "garbage", "other-format"])
def test_load_scene_errors(tmp_path, make, match):
    with pytest.raises(pbm.SceneError, match=match):
        pbm.load_rollout_scene(make(tmp_path))


# --- figures --------------------------------------------------------------------

@pytest.mark.slow
def test_psd_figure_png_and_svg(run, tmp_path):
    params, _, _, _, comps = run
    paths = pbm.figures(comps, tmp_path)
    assert [p.name for p in paths] == ["psd_comparison.png", "psd_comparison.svg"]
    assert paths[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = paths[1].read_text(encoding="utf-8")
    for text in ("seat z", "pitch", "roll", "95 % confidence band", "one-sided contact", "(m/s²)²/Hz"):
        assert text in svg, text
    # a single comparison draws one engine curve
    pbm.figures(comps["bonded"], tmp_path / "one")
    assert "one-sided contact" not in (tmp_path / "one" / "psd_comparison.svg").read_text(encoding="utf-8")
    # the title names the analysed duration the spectra cover, not the shorter record's
    # (a 300 s run recorded for 30 s was titled "30 s analysed")
    hf3 = synthesize(analytic.terrain("forestry"), params, speed_mps=V, duration_s=3 * DURATION_S, seed=3)
    em3 = build(params, vehicle="13dof", tires="bonded", hfield=hf3, speed_mps=V)
    part = simulate(RunSpec(em3, hf3, V), duration_s=3 * DURATION_S, record_s=DURATION_S / 2,
                    progress=False)
    assert not part.recorded_all
    ref3 = analytic_reference(analytic.model13(params), hf3, V, part.dt_s)
    pbm.figures(compare(part, ref3, budget=False), tmp_path / "part")
    svg = (tmp_path / "part" / "psd_comparison.svg").read_text(encoding="utf-8")
    assert f"{3 * DURATION_S:.0f} s analysed" in svg


# --- skidder view ---------------------------------------------------------------

def _skidder(*args):
    return [sys.executable, "-m", "skidder.bridge.cli", *map(str, args)]


def _listening(port):
    for fam in ("tcp", "tcp6"):
        for line in Path(f"/proc/net/{fam}").read_text().splitlines()[1:]:
            f = line.split()
            if int(f[1].split(":")[1], 16) == port and f[3] == "0A":
                return True
    return False


def test_view_port_taken_is_one_line_exit_2(out_dir):
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        r = subprocess.run(_skidder("view", out_dir, "--port", port), cwd=REPO, capture_output=True,
                           text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1
    assert f"--port: {port} on 127.0.0.1 is already in use" in r.stderr
    assert "Traceback" not in r.stderr


def test_view_without_scene_is_one_line_exit_2(tmp_path):
    r = subprocess.run(_skidder("view", tmp_path), cwd=REPO, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "holds no rollout scene" in r.stderr


@pytest.mark.slow
def test_view_serves_and_stops_cleanly_on_ctrl_c(out_dir):
    proc = subprocess.Popen(_skidder("view", out_dir, "--port", 0, "--exaggeration", 4), cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url, port = served_address(proc, 60)
        page = urllib.request.urlopen(url, timeout=10).read().decode()
        assert "exaggerated \u00d74" in page
        assert children(proc.pid) == []               # the viewer is a thread, not a process
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=10)
        stop_s = time.monotonic() - t0
        out, err = proc.stdout.read(), proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert rc == 0, err
    assert stop_s < 5
    assert "Traceback" not in err
    assert "stopped" in out
    assert not _listening(port)


@pytest.mark.parametrize("args, match", [
    (["--port", "70000"], "--port: 70000"),
    (["--exaggeration", "nan"], "--exaggeration"),
    (["--max-duration-s", "0"], "--max-duration-s"),
], ids=["port", "exaggeration", "duration"])
def test_view_option_errors(out_dir, capsys, args, match):
    from skidder.bridge.cli import main

    # bounded options are refused while parsing (argparse exits 2), before any work
    with pytest.raises(SystemExit) as exc:
        main(["view", str(out_dir), *args])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1 and err.startswith("skidder view: error:")


def test_view_of_a_corrupt_scene_is_one_line_exit_2(tmp_path, capsys):
    # a truncated zip: numpy raises zipfile.BadZipFile, which is not an OSError
    from skidder.bridge.cli import main

    (tmp_path / "scene.npz").write_bytes(b"PK\x03\x04" + b"truncated" * 4)
    assert main(["view", str(tmp_path), "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert "not a skidder rollout scene (BadZipFile" in err and err.count("\n") == 1


def test_a_repeating_terrain_is_shown_as_far_as_the_record_goes():
    """A record that outruns a repeating grid (Heightfield.wrap) drives over terrain laid
    out that far: each shown column is the surface `elevation` gives at its x."""
    from skidder.bridge.display._playback import TERRAIN_PAD_CELLS, _display_terrain
    p = analytic.load_params("table3")
    hf = synthesize(analytic.terrain("forestry"), p, speed_mps=5 / 3.6, duration_s=40.0, seed=1,
                    period_max_s=15.0)
    reach = hf.x_end_m + 2.5 * hf.meta["period_m"]
    x, y, z = _display_terrain(hf, reach)
    assert x[0] == hf.x0_m and x[-1] >= reach and z.shape == (y.size, x.size)
    for row, yr in enumerate(hf.y_m):
        # at the grid's vertices: the stored surface, to the rounding of x / dx
        np.testing.assert_allclose(z[TERRAIN_PAD_CELLS + row], hf.elevation(x, np.full(x.shape, yr)),
                                   rtol=0, atol=1e-12)
    # a grid that is not repeated is shown as it is, whatever the reach
    plain = synthesize(analytic.terrain("forestry"), p, speed_mps=5 / 3.6, duration_s=10.0, seed=1)
    np.testing.assert_array_equal(_display_terrain(plain, plain.x_end_m + 50)[0], plain.x_m)
