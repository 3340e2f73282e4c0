"""The command line: outputs, JSON shapes and one-line errors with exit code 2."""

import json
import subprocess
import sys

import pytest

from skidder.bridge.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_modes_json_shape(capsys):
    code, out, _ = run(capsys, "modes", "--json")
    assert code == 0
    modes = json.loads(out)["modes"]
    assert len(modes) >= 13 and {"freq_hz", "damping_ratio", "dominant"} <= set(modes[0])
    bounce = max((m for m in modes if m["dominant"] == "z_s"), key=lambda m: m["energy"][0])
    assert bounce["freq_hz"] == pytest.approx(1.94, abs=0.01)


def test_modes_3dof_table(capsys):
    code, out, _ = run(capsys, "modes", "--model", "3dof")
    assert code == 0 and "theta_s" in out and "phi_s" in out


def test_response_json_has_the_six_rms_values(capsys):
    code, out, _ = run(capsys, "response", "--json", "--track-model", "paper-mean")
    assert code == 0
    d = json.loads(out)
    for kind in ("unweighted", "weighted"):
        assert set(d["rms"][kind]) == {"z", "theta", "phi"}
        assert all(v > 0 for v in d["rms"][kind].values())
    # a weighting can add at most its peak gain: max |Wk| = 1.0545 (at 6.17 Hz), max |We|
    # = 0.9494 (at 0.72 Hz) over 0.5-20 Hz (ISO 2631-1 Annex A, evaluated in
    # tests/_sines.iso_w); the values themselves: tests/test_cli_numbers.py
    for ch, peak in (("z", 1.0545), ("theta", 0.9495), ("phi", 0.9495)):
        assert d["rms"]["weighted"][ch] <= peak * d["rms"]["unweighted"][ch]
    assert d["terrain_seed"] == 0 and d["terrain"]["name"] == "forestry"


def test_response_alpha_beta_and_seed_recorded(capsys):
    code, out, _ = run(capsys, "response", "--json", "--alpha", "2e-4", "--beta", "2",
                       "--terrain-seed", "5", "--speed-kmh", "8")
    d = json.loads(out)
    assert code == 0 and d["terrain_seed"] == 5 and d["terrain"]["alpha"] == 2e-4
    assert d["speed_kmh"] == pytest.approx(8.0)


def test_response_rms_scales_with_sqrt_alpha(capsys):
    """Linear model: rms ∝ sqrt(alpha) exactly."""
    _, a, _ = run(capsys, "response", "--json", "--alpha", "1e-4", "--beta", "1.7528")
    _, b, _ = run(capsys, "response", "--json", "--alpha", "4e-4", "--beta", "1.7528")
    za, zb = json.loads(a)["rms"]["unweighted"]["z"], json.loads(b)["rms"]["unweighted"]["z"]
    assert zb / za == pytest.approx(2.0, rel=1e-12)


ERRORS = [
    (["response", "--params", "nope"], "'nope' is neither a file nor a shipped set"),
    (["response", "--speed-kmh", "-3"], "--speed-kmh: -3 must be in (0, 200] km/h"),
    (["response", "--speed-kmh", "nan"], "--speed-kmh: nan must be in (0, 200]"),
    (["response", "--band-hz", "5", "1"], "--band-hz: 5.0 1.0 must satisfy 0 < LO < HI"),
    (["response", "--alpha", "1e-4"], "--beta: missing"),
    (["response", "--terrain", "mud"], "unknown name 'mud'"),
    # rollout's list adds "flat"; the suggestion stays at the end
    (["rollout", "--terrain", "forrestry"], "iso-H, or flat; did you mean 'forestry'?"),
    (["response", "--terrain", "pasture", "--alpha", "1e-4", "--beta", "2"], "one or the other"),
    (["response", "--alpha=-1e-4", "--beta", "2"], "--alpha: -1e-4 must be in (0, 1] m^3"),
    (["response", "--speed-kmh", "fast"], "argument --speed-kmh: 'fast' is not a number"),
    (["modes", "--model", "5dof"], "argument --model: invalid choice: '5dof'"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
]


@pytest.mark.parametrize("argv, match", ERRORS, ids=[" ".join(a) for a, _ in ERRORS])
def test_errors_are_one_line_exit_2(capsys, argv, match):
    try:
        code = main(argv)
    except SystemExit as exc:          # argparse's own errors
        code = exc.code
    out, err = capsys.readouterr()
    assert code == 2
    assert match in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert out == ""


def test_params_file_error_from_a_subprocess(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('base = "table3"\n[values]\nkz = -1\n')
    r = subprocess.run([sys.executable, "-m", "skidder.bridge.cli", "modes", "--params", str(bad)],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip() == "skidder modes: error: bad.toml: kz = -1 must be > 0 (N/m)"
    assert r.stdout == ""


def test_reproduce_writes_the_report(tmp_path, capsys):
    out = tmp_path / "repro.md"
    code, _, _ = run(capsys, "reproduce", "--out", str(out))
    text = out.read_text()
    assert code == 0 and "Table 4" in text and "| printed |" in text


@pytest.mark.slow
def test_plots_are_written(tmp_path, capsys):
    code, _, _ = run(capsys, "response", "--plot", str(tmp_path))
    assert code == 0
    for name in ("spectra.png", "terrain_psd.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, _, _ = run(capsys, "modes", "--plot", str(tmp_path / "modes.svg"))
    assert code == 0 and b"<svg" in (tmp_path / "modes.svg").read_bytes()[:400]


def test_docs_reproduction_is_in_sync(tmp_path, capsys):
    """docs/reproduction.md is what `skidder reproduce` writes (regenerate it when this fails)."""
    from pathlib import Path
    out = tmp_path / "r.md"
    run(capsys, "reproduce", "--out", str(out))
    doc = Path(__file__).resolve().parents[1] / "docs" / "reproduction.md"
    assert out.read_text() == doc.read_text()


def test_response_band_up_to_the_grid_end(capsys):
    """--band-hz 0.5 30 lies on the grid's last point (no float shortfall of arange)."""
    code, out, err = run(capsys, "response", "--json", "--band-hz", "0.5", "30")
    assert code == 0, err
    assert json.loads(out)["band_hz"] == [0.5, 30.0]


def test_modes_marks_overdamped_motions(capsys):
    code, out, _ = run(capsys, "modes", "--json")
    modes = json.loads(out)["modes"]
    over = [m for m in modes if m["overdamped"]]
    # Table 3's 42.6 kg links on c_z = 4000 N s/m: zeta ~ 1, real eigenvalues
    assert over and all(m["damping_ratio"] == pytest.approx(1.0) for m in over)
    assert not any(m["overdamped"] for m in modes if m["dominant"] in ("z_s", "theta_s"))


def test_identify_warns_about_what_the_record_says():
    import numpy as np
    from skidder import analytic as rec
    from skidder.bridge.cli._records import _record_warnings
    acc = np.zeros((100, 6))
    r = rec.record_from_array(acc, fs_hz=100.0, source="test", meta={
        "vehicle": "13dof", "speed_mps": 10 / 3.6, "contact_loss_fraction": [0.1, 0, 0, 0]})
    w = " | ".join(_record_warnings(r, 5 / 3.6))
    assert "13dof vehicle" in w and "off the ground up to 10%" in w and "states 10 km/h" in w
    assert _record_warnings(rec.record_from_array(acc, fs_hz=100.0, source="t"), 5 / 3.6) == []


def test_view_help_constants_match_the_display_room():
    from skidder.bridge import display
    from skidder.bridge.cli import _view
    assert (_view.SCENE_FILE, _view.MAX_PLAYBACK_S) == (display.SCENE_FILE, display.MAX_PLAYBACK_S)


def test_start_up_loads_neither_the_engine_nor_matplotlib():
    code = ("import sys\nfrom skidder.bridge.cli import build_parser\nbuild_parser()\n"
            "print(sorted(m for m in ('mujoco', 'matplotlib', 'meshcat') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.stdout.strip() == "[]", r.stderr[-2000:]
