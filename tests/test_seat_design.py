"""The design question (issue 28, item 5): seat with axle, the four-way table, the engine hook.

Expected values come from second routes: `seat_exposure` of the chosen design's own
model, the dominance relation checked pair by pair, a Student-t interval written out
from its formula, the coverage of that interval over seeded fake draws (binomial
tolerance), and the physics of a 1-DOF isolator (a 1.5 Hz seat isolates the Wk band
that a 4 Hz cushion amplifies, at the price of travel).
"""

from __future__ import annotations

import json
import math
import zlib

import numpy as np
import pytest
from scipy import stats

from skidder import analytic
from skidder.analytic import design_inputs, load_params, model13, seat_exposure
from skidder.bridge.cli import main
from skidder.bridge.studies import (FOUR_WAY_CELLS, SeatCase, engine_confirmation, four_way,
                                    four_way_cases, optimize_seat)


@pytest.fixture(scope="module")
def result():
    p = load_params("table3").replace(seat="suspension")
    inputs = design_inputs(p, analytic.terrain("forestry"), 5 / 3.6)
    return p, inputs, optimize_seat(p, inputs, pop=24, gen=12, seed=3, stop_cap=0.05)


def test_front_is_non_dominated_and_the_rule_holds(result):
    _, _, r = result
    F = r.front_F
    for i in range(len(F)):
        dominated = np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1)
        assert not dominated.any(), i
    # the rule: no front member within the cap has a lower interface rms
    assert r.cap_met and r.chosen["stop_fraction"] <= 0.05
    ok = F[:, 1] <= 0.05
    assert r.chosen["interface_z_weighted"] == pytest.approx(F[ok, 0].min(), rel=1e-12)
    # bounds respected
    assert np.all(r.chosen_X >= r.bounds[:, 0]) and np.all(r.chosen_X <= r.bounds[:, 1])


def test_chosen_values_are_its_own_models(result):
    p, inputs, r = result
    x = dict(zip(r.names, r.chosen_X))
    seat = p.seat.replace(k_N_m=x.pop("seat_k"), c_Ns_m=x.pop("seat_c"))
    e = seat_exposure(model13(p.replace(seat=seat, **x)), inputs)
    assert r.chosen["interface_z_weighted"] == pytest.approx(e["interface"]["z_weighted"], rel=1e-10)
    assert r.chosen["stop_fraction"] == pytest.approx(e["stop_fraction"], rel=1e-10)


def test_chosen_design_isolates_better_than_the_nominal_within_the_cap(result):
    # the nominal seat is beyond its stops 9.3 % of the time on forestry at 5 km/h
    # (docs/seat.md): a design inside a 5 % cap with a lower interface rms exists
    # (a softer, better-damped seat), so NSGA-II must find one
    _, _, r = result
    assert r.nominal["stop_fraction"] > 0.05
    assert r.chosen["interface_z_weighted"] < r.nominal["interface_z_weighted"]


def test_unreachable_cap_takes_the_lowest_stop_probability(result):
    p, inputs, _ = result
    r = optimize_seat(p, inputs, pop=8, gen=2, seed=0, stop_cap=1e-12)
    assert not r.cap_met and "no front member" in r.rule
    assert r.chosen["stop_fraction"] == pytest.approx(r.front_F[:, 1].min(), rel=1e-12)


def test_four_way_physics():
    rows = four_way(cases=four_way_cases(cells=FOUR_WAY_CELLS[:1] + FOUR_WAY_CELLS[3:]))
    by = {(r["label"], r["terrain"], r["speed_kmh"]): r for r in rows}
    for t, v in (FOUR_WAY_CELLS[0], FOUR_WAY_CELLS[3]):
        for axle in ("neither", "axle suspension alone"):
            seat_case = "seat alone" if axle == "neither" else "both"
            cush, susp = by[(axle, t, v)], by[(seat_case, t, v)]
            # a 4 Hz cushion amplifies the Wk band (1.29x the floor, docs/seat.md); a 1.5 Hz
            # seat sits below the floor's 2-3 Hz energy: at most slight amplification (1.08 on
            # the unsuspended vehicle, whose bounce is nearer 1.5 Hz), far below the cushion's,
            # and it travels 4-5x more
            ratio = lambda r: r["interface_z_weighted"] / r["floor_z_weighted"]   # noqa: E731
            assert ratio(cush) > 1.2
            assert ratio(susp) < 1.1 and ratio(susp) < ratio(cush) - 0.15
            assert susp["travel_rms_m"] > 3 * cush["travel_rms_m"]
            # A(8) EU is the largest axis: never below the floor's horizontal axes
            assert susp["a8_operator"] >= 1.4 * max(susp["x_weighted"], susp["y_weighted"]) - 1e-12
    # rougher and faster means more stop crossings
    for lab in ("neither", "both"):
        assert by[(lab, "pasture", 10.0)]["impacts_per_h"] > by[(lab, "forestry", 5.0)]["impacts_per_h"]


def _fake_run(sigma, truth):
    def run(case, seed):
        # seeded by the seed and the label's CRC (str hash() is salted per process)
        rng = np.random.default_rng([seed, zlib.crc32(case.label.encode())])
        return {"a8": truth + sigma * rng.standard_normal(),
                "impacts_per_h": 100.0 + 10 * rng.standard_normal()}
    return run


def test_engine_confirmation_interval_is_the_student_t_formula():
    case = SeatCase("both", load_params("table3").replace(seat="suspension"), "forestry", 5.0)
    seeds = list(range(5))
    run = _fake_run(0.1, 2.0)
    row = engine_confirmation([case], run, seeds=seeds)[0]
    x = np.array([run(case, s)["a8"] for s in seeds])
    h = stats.t.ppf(0.975, 4) * x.std(ddof=1) / math.sqrt(5)
    assert row["a8"]["mean"] == pytest.approx(x.mean(), rel=1e-14)
    assert row["a8"]["lo"] == pytest.approx(x.mean() - h, rel=1e-12)
    assert row["a8"]["hi"] == pytest.approx(x.mean() + h, rel=1e-12)
    one = engine_confirmation([case], run, seeds=[7])[0]
    assert one["a8"]["lo"] is None and one["n"] == 1


def test_engine_confirmation_covers_the_true_mean_95_percent_of_the_time():
    # 400 independent experiments of 4 seeds each: coverage ~ Binomial(400, 0.95)/400,
    # sd 0.011; +-3.5 sd gives [0.911, 0.989]
    case = SeatCase("x", load_params("table3").replace(seat="suspension"), "forestry", 5.0)
    hits = 0
    for rep in range(400):
        row = engine_confirmation([case], _fake_run(0.3, 2.0),
                                  seeds=range(4 * rep, 4 * rep + 4))[0]
        hits += row["a8"]["lo"] <= 2.0 <= row["a8"]["hi"]
    assert 0.911 <= hits / 400 <= 0.989


def test_cli_optimize_seat_writes_and_refuses(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["optimize", "--seat", "suspension", "--pop", "8", "--gen", "2", "--out",
                 str(out), "--plot", "--json"]) == 0
    doc = json.loads((out / "optimize.json").read_text())
    assert doc["chosen"]["design"].keys() == {"ky", "kz", "kt", "cz", "seat_k", "seat_c"}
    assert (out / "pareto_front.png").stat().st_size > 1000
    capsys.readouterr()
    for argv, word in ((["--seat", "nosuch"], "--seat"), (["--stop-cap", "0.1"], "--stop-cap"),
                       (["--seat", "suspension", "--confirm-engine"], "--confirm-engine"),
                       (["--seat", "none"], "--seat"),
                       (["--seat", "suspension", "--stop-cap", "1"], "--stop-cap"),
                       (["--seat", "suspension", "--objective", "unweighted"], "--objective")):
        bad = tmp_path / "bad"
        assert main(["optimize", "--pop", "8", "--gen", "2", "--out", str(bad), *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and word in err, err
        assert not bad.exists()


def test_grouped_bars_figure_checks_shapes():
    from skidder import viz
    fig = viz.plot_grouped_bars(["a", "b"], ["x", "y", "z"], {"q (1)": np.ones((2, 3))},
                                errors={"q (1)": np.stack([np.zeros((2, 3)), 2 * np.ones((2, 3))])})
    assert len(fig.axes) == 1 and len(fig.axes[0].patches) == 6
    with pytest.raises(viz.VizError, match="panels"):
        viz.plot_grouped_bars(["a", "b"], ["x"], {"q (1)": np.ones((3, 1))})
