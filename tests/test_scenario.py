"""The Scenario: one typed, frozen, serialisable unit of engine work."""

from __future__ import annotations

import dataclasses
import json
import pickle

import pytest

from skidder import analytic
from skidder.bridge.scenario import Scenario, ScenarioError

from _keys import key_of_before


@pytest.fixture(scope="module")
def scenario():
    return Scenario.create("table3", vehicle="13dof", terrain="pasture", speed_mps=10 / 3.6,
                           duration_s=120.0, dt_s=5e-4, seed=7, track_model="isotropic",
                           tires="contact")


def test_round_trips_exactly_through_json_and_toml(scenario):
    assert Scenario.from_json(scenario.to_json()) == scenario
    assert Scenario.from_toml(scenario.to_toml()) == scenario
    # float repr round-trips bit for bit: the parameters too
    back = Scenario.from_toml(scenario.to_toml())
    assert back.param_values == scenario.param_values
    assert back.params == scenario.params


def test_pickles_cheaply_and_carries_no_engine_object(scenario):
    blob = pickle.dumps(scenario)
    # ~55 floats and a dozen short strings: a few kB, nothing of MuJoCo's
    assert len(blob) < 4096
    assert b"mujoco" not in blob
    assert pickle.loads(blob) == scenario


def test_carries_every_parameter_value(scenario):
    p = analytic.load_params("table3")
    assert dict(scenario.param_values) == p.as_dict()
    assert scenario.params.vehicle == "13dof"
    assert scenario.terrain_psd.alpha == analytic.terrain("pasture").alpha


def test_key_is_stable_and_sees_every_field(scenario):
    assert scenario.key == Scenario.from_json(scenario.to_json()).key
    # provenance text does not change the result, so not the key
    assert dataclasses.replace(scenario, params_source="elsewhere").key == scenario.key
    changed = {"seed": 8, "speed_mps": 3.0, "duration_s": 60.0, "dt_s": 1e-3,
               "track_model": "paper", "tires": ("bonded",), "beta": 2.0, "alpha": 2e-4,
               "terrain": "custom"}
    keys = {scenario.replace(**{k: v}).key for k, v in changed.items()}
    assert len(keys) == len(changed) and scenario.key not in keys
    stiffer = dict(scenario.param_values, kz=2e5)
    assert scenario.replace(param_values=tuple(stiffer.items())).key != scenario.key


@pytest.mark.parametrize("change, match", [
    ({"vehicle": "6dof"}, "vehicle: '6dof'"),
    ({"speed_mps": 0.0}, "speed_mps: 0.0"),
    ({"speed_mps": float("nan")}, "speed_mps: nan"),
    ({"duration_s": 10.0}, r"duration_s: 10.0; expected 16 \.\. 28800 s"),
    ({"duration_s": 28_801.0}, r"duration_s: 28801.0; expected 16 \.\. 28800 s"),
    ({"speed_mps": 201 / 3.6}, r"speed_mps: 55\.83.*; expected finite, in \(0, 55\.56\] m/s \(0 \.\. 200 km/h\)"),
    ({"dt_s": 0.01}, r"dt_s: 0.01; expected in \(0, 0.005\] s"),
    ({"seed": -1}, "seed: -1; expected an integer >= 0"),
    ({"seed": 1.5}, "seed: 1.5"),
    ({"track_model": "wavy"}, "track_model: 'wavy'"),
    ({"tires": ("bonded", "bonded")}, "tires"),
    ({"tires": ("glued",)}, "tires"),
    ({"alpha": -1.0}, "alpha: -1.0"),
    ({"param_values": (("kz", 1.0),)}, "param_values"),
], ids=["vehicle", "speed-0", "speed-nan", "duration", "duration-long", "speed-fast", "dt", "seed-neg", "seed-float", "track",
        "tires-twice", "tires-unknown", "alpha", "params-missing"])
def test_bad_fields_name_themselves(scenario, change, match):
    with pytest.raises(ScenarioError, match=match):
        scenario.replace(**change)


def test_the_limits_themselves_are_accepted(scenario):
    # the CLI's --speed-kmh 200 arrives as 200 / 3.6 m/s, which times 3.6 may round up an ulp
    assert scenario.replace(speed_mps=200 / 3.6).speed_kmh == pytest.approx(200.0, rel=1e-15)
    assert scenario.replace(duration_s=28_800.0).duration_s == 28_800.0


def test_a_set_for_the_other_vehicle_is_refused():
    with pytest.raises(analytic.ParameterError, match="3dof"):
        Scenario.create("table3", vehicle="3dof")


def test_from_dict_refuses_unknown_fields_and_formats(scenario):
    d = scenario.to_dict()
    with pytest.raises(ScenarioError, match="speed_kmh: unknown scenario field"):
        Scenario.from_dict(dict(d, speed_kmh=5.0))
    with pytest.raises(ScenarioError, match="format"):
        Scenario.from_dict(dict(d, format="skidder-scenario/0"))
    with pytest.raises(ScenarioError, match="params.kz"):
        Scenario.from_dict(dict(d, params=dict(d["params"], kz="stiff")))
    with pytest.raises(ScenarioError, match="scenario JSON"):
        Scenario.from_json("{")


@pytest.mark.engine
def test_every_rollout_output_records_its_scenario(tmp_path):
    from skidder.bridge.display import write_rollout_outputs
    from skidder.bridge.studies import run_twin

    s = Scenario.create(vehicle="3dof", duration_s=16.0, tires="bonded", seed=3)
    run = run_twin(s, progress=False)
    write_rollout_outputs(run, tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert Scenario.from_dict(summary["scenario"]) == s
    assert summary["terrain_seed"] == 3 and summary["model"] == "3dof"


def test_a_scenario_whose_terrain_repeats_hashes_its_period(scenario):
    """Past TERRAIN_PERIOD_MAX_S the terrain repeats one period (docs/twin.md 'Long runs'):
    such a scenario's key is not the formula of before (a campaign resumed across that
    change must not take its old rows), and any other keeps its key of before."""
    def old_key(s):      # Scenario.key before terrains repeated
        return key_of_before(s, repeating=False)

    from skidder.bridge.scenario import TERRAIN_PERIOD_MAX_S
    from skidder.bridge.terrain import PERIOD_MAX_S
    assert PERIOD_MAX_S == TERRAIN_PERIOD_MAX_S == 600.0
    for d in (300.0, 600.0):
        s = scenario.replace(duration_s=d)
        assert s.key == old_key(s)
    long_ = scenario.replace(duration_s=3600.0)
    assert long_.key != old_key(long_)
    logs = scenario.replace(duration_s=600.0, obstacles=("log:x=40,d=0.3",))    # held whole
    assert logs.key == old_key(logs)
    # past OBSTACLE_WHOLE_RECORD_MAX_S an obstacle run keeps windows, not its whole record
    # (tests/test_obstacle_window.py): not the rows of before either
    logs = scenario.replace(duration_s=3600.0, obstacles=("log:x=40,d=0.3",))
    assert logs.key != old_key(logs)


def test_the_obstacle_parser_does_not_import_the_scenario():
    """The room has one arrow between its two modules: `Scenario` stores the parser's
    SPECs, the parser raises the room's error from its own module (no import circle)."""
    import ast
    from pathlib import Path

    import skidder.bridge.scenario as room

    def imported(name):
        tree = ast.parse((Path(room.__file__).parent / f"{name}.py").read_text(encoding="utf-8"))
        return {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level}

    assert "_scenario" not in imported("_obstacles")
    assert "_obstacles" in imported("_scenario")
    assert imported("_errors") == set()
    assert room.ObstacleError.__mro__[1] is room.ScenarioError


# ------------------------------------------------------------------ the record
def test_record_s_keeps_the_keys_of_before_where_the_default_applies(scenario):
    from skidder.bridge.scenario import RECORD_S
    # computed by the code of before (commit 7f0ae97) for Scenario.create()
    assert Scenario.create().key == "de83ba322691ea2e"
    for s in (Scenario.create(), scenario, scenario.replace(duration_s=3600.0),
              Scenario.create(vehicle="3dof", duration_s=16.0, tires="contact")):
        assert s.record_s == RECORD_S and s.key == key_of_before(s)
    # what a record keeps decides the key, not the number asked: a run shorter than the
    # default record keeps all of itself either way, and obstacles keep the whole run
    short = Scenario.create(duration_s=20.0)
    assert short.record_kept_s is None and short.replace(record_s=25.0).key == short.key
    logs = scenario.replace(obstacles=("log:x=40,d=0.3",))
    assert logs.record_kept_s is None and logs.replace(record_s=5.0).key == logs.key


def test_a_record_that_keeps_other_seconds_changes_the_key(scenario):
    keys = {scenario.key}
    for r in (60.0, 10.0, scenario.duration_s):      # the last keeps the whole run
        s = scenario.replace(record_s=r)
        assert s.key != key_of_before(s)
        keys.add(s.key)
    assert len(keys) == 4
    assert scenario.replace(record_s=60.0).record_kept_s == 60.0
    assert scenario.replace(record_s=1e4).record_kept_s is None
    assert scenario.replace(record_s=1e4).key == scenario.replace(record_s=120.0).key


def test_record_s_round_trips_and_old_files_read_as_the_default(scenario):
    from skidder.bridge.scenario import RECORD_S
    s = scenario.replace(record_s=12.5)
    assert Scenario.from_json(s.to_json()) == s and Scenario.from_toml(s.to_toml()) == s
    assert Scenario.from_toml(s.to_toml()).record_s == 12.5
    d = scenario.to_dict()
    del d["record_s"]                        # a summary.json written before the field
    assert Scenario.from_dict(d).record_s == RECORD_S
    assert Scenario.from_dict(dict(d, record_s=45)).record_s == 45.0   # TOML/JSON integer


@pytest.mark.parametrize("value, match", [
    (0.5, r"record_s: 0\.5; expected a number 1 \.\. 28800 s"),
    (28_801.0, r"record_s: 28801\.0; expected a number 1 \.\. 28800 s"),
    (float("nan"), r"record_s: nan"),
    ("30", r"record_s: '30'"),
    (True, r"record_s: True"),
], ids=["short", "long", "nan", "text", "bool"])
def test_bad_record_s_names_itself(scenario, value, match):
    with pytest.raises(ScenarioError, match=match):
        scenario.replace(record_s=value)


def test_a_campaign_table_with_keys_of_before_resumes_without_running(tmp_path):
    """A table whose rows carry the keys of before record_s: every run is found finished,
    no cluster starts, and the rows come back as they were written."""
    pytest.importorskip("distributed")
    from skidder.bridge.campaign import load_spec, read_table, run_campaign
    from skidder.bridge.campaign._runner import result_columns
    from skidder.bridge.campaign._table import write_batch

    spec_path = tmp_path / "c.toml"
    spec_path.write_text('terrains = ["forestry", "pasture"]\n[campaign]\nname = "old"\nseed = 3\n'
                         'duration_s = 120.0\nvehicles = ["3dof"]\ntires = ["contact"]\n'
                         'speeds_kmh = [5.0]\nseeds = 2\n')
    spec = load_spec(spec_path)
    runs = spec.runs()
    rows = []
    for i, r in enumerate(runs):
        row = dict.fromkeys(result_columns())
        row.update(key=key_of_before(r.scenario), scenario=r.scenario.to_json(),
                   seed=r.scenario.seed, rms_analytic_z=0.1 + i, error=None)
        rows.append(row)
    write_batch(tmp_path / "out", rows)
    res = run_campaign(spec, tmp_path / "out", n_workers=1, progress=False)
    assert (res.ran, res.skipped, res.complete) == (0, len(runs), True)
    assert [r["rms_analytic_z"] for r in read_table(tmp_path / "out")] == [0.1 + i for i in range(len(runs))]
