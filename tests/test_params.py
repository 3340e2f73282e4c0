"""Parameter sets: shipped values, provenance, inheritance and every validation path."""

import dataclasses
import math

import pytest

from skidder import analytic
from skidder.analytic import ParameterError, load_params
from skidder.analytic import FIELDS


def test_table3_literal_values_and_notes():
    p = load_params("table3")
    # Table 3 as printed, with c_z / c_t read in swapped units (docs/model.md)
    assert (p.ms, p.kz, p.ky, p.kt, p.cz, p.ct) == (8016.0, 185e3, 185e3, 125e3, 4000.0, 3500.0)
    assert p.h + p.h1 == pytest.approx(0.8, abs=1e-12)   # only the sum is given
    assert p.WB == pytest.approx(3.13, abs=1e-12)
    assert set(p.notes) == set(FIELDS)                   # one provenance note per value
    assert all(isinstance(n, str) and n for n in p.notes.values())


def test_every_shipped_set_loads():
    for name in analytic.shipped_sets():
        p = load_params(name)
        assert all(math.isfinite(v) for v in p.as_dict().values())


def test_unsuspended_set_is_the_welded_table3():
    """table3-unsuspended records the composite of table3 to the printed 4-6 digits."""
    p3 = load_params("table3-unsuspended")
    comp = analytic.rigid_equivalent(load_params("table3"))
    for k, v in comp.items():
        assert getattr(p3, k) == pytest.approx(v, rel=1e-5, abs=1e-4), k


def test_user_file_with_base_overrides(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('base = "table3"\n[values]\nkz = 150000.0\nkt = { value = 2e5, note = "bench test" }\n')
    p = load_params(f)
    assert p.kz == 150000.0 and p.kt == 2e5 and p.ky == 185e3
    assert p.notes["kt"] == "bench test"
    assert "table3.toml" in p.source and "mine.toml" in p.source


def test_params_frozen_and_replace_validates():
    p = load_params("table3")
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.kz = 1.0
    assert p.replace(kz=1e5).kz == 1e5
    with pytest.raises(ParameterError, match="kz = -1"):
        p.replace(kz=-1.0)
    with pytest.raises(ParameterError, match="did you mean 'kz'"):
        p.replace(kzz=1.0)


BAD = [
    ('base = "table3"\n[values]\nkzz = 1.0\n', "unknown parameter 'kzz'; did you mean 'kz'"),
    ('base = "table3"\n[values]\nkz = -5.0\n', r"kz = -5.0 must be > 0 \(N/m\)"),
    ('base = "table3"\n[values]\ncz = -1.0\n', r"cz = -1.0 must be >= 0"),
    ('base = "table3"\n[values]\nkz = nan\n', "kz = nan must be finite"),
    ('base = "table3"\n[values]\nkz = inf\n', "kz = inf must be finite"),
    ('base = "table3"\n[values]\nkz = "stiff"\n', "kz = 'stiff' must be a number"),
    ('base = "table3"\n[values]\nkz = true\n', "kz = True must be a number"),
    ('base = "table3"\n[values]\nkz = { note = "x" }\n', "kz must be a number or"),
    ('base = "table3"\n[values]\nkz = { value = 1.0, unit = "kN/m" }\n', "kz unit 'kN/m' differs"),
    ('base = "nope"\n', "'nope' is neither a file nor a shipped set"),
    ('base = "tabel3"\n', "did you mean 'table3'"),
    ('base = 3\n', "base = 3 must be a set name or a path"),
    ('vehicle = "13dof"\n[values]\nkz = 1.0\n', "missing parameter 'ms'"),
    ('[values]\nkz = 1.0\n', "vehicle: missing"),
    ('base = "table3"\nvehicle = "4dof"\n', "vehicle = '4dof'; expected one of '13dof', '3dof'"),
    ('base = "table3"\n[values]\nkz = 1e300\n', r"kz = 1e\+300 N/m is outside the physical range"),
    ('base = "table3"\n[values]\nms = 1e-300\n', r"ms = 1e-300 kg is outside the physical range"),
    ('vaules = 1\n', "unknown top-level key 'vaules'"),
    ('values = 1\n', r"\[values\] must be a table"),
    ('base = "table3"\n[values\n', "not valid TOML"),
]


@pytest.mark.parametrize("text, match", BAD, ids=[m[:30] for _, m in BAD])
def test_validation_errors_name_the_field(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ParameterError, match=match):
        load_params(f)


def test_a_set_knows_its_vehicle(tmp_path):
    assert load_params("table3").vehicle == "13dof"
    assert load_params("table3-unsuspended").vehicle == "3dof"
    mine = tmp_path / "my-unsuspended.toml"       # the name decides nothing
    mine.write_text('base = "table3"\n')
    assert load_params(mine).vehicle == "13dof"
    with pytest.raises(ParameterError, match="describes the 13dof vehicle"):
        analytic.model3(load_params(mine))
    with pytest.raises(ParameterError, match="describes the 3dof vehicle"):
        analytic.model13(load_params("table3-unsuspended"))


def test_utf8_bom_and_unreadable_files(tmp_path):
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbfbase = 'table3'\r\n")
    assert load_params(f).kz == load_params("table3").kz
    f.write_bytes(bytes(range(256)))
    with pytest.raises(ParameterError, match="not a UTF-8 text file"):
        load_params(f)


def test_missing_file_and_loop(tmp_path):
    with pytest.raises(ParameterError, match="does not exist"):
        load_params(tmp_path / "absent.toml")
    a = tmp_path / "a.toml"
    b = tmp_path / "b.toml"
    a.write_text('base = "b.toml"\n')
    b.write_text('base = "a.toml"\n')
    with pytest.raises(ParameterError, match="loops back"):
        load_params(a)
