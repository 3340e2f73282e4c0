"""The Scenario carries the operator's seat: values, round trips, and a key that sees it
only when there is one (docs/seat.md, 'In the engine')."""

from __future__ import annotations

import pytest

from skidder import analytic
from skidder.bridge.scenario import Scenario, ScenarioError

from _keys import key_of_before


@pytest.fixture(scope="module")
def seated():
    p = analytic.load_params("table3").replace(seat="suspension")
    return Scenario.create(p, terrain="pasture", speed_mps=10 / 3.6, duration_s=60.0, seed=2)


def test_params_carry_the_seat_it_was_made_from(seated):
    seat = analytic.load_seat("suspension")
    assert seated.params.seat == seat == seated.seat   # equality: every value, not the name
    assert seated.seat_name == "suspension"
    assert seated.linear_model().coords[-2:] == ("z_seat", "z_occupant")
    assert Scenario.create("table3").params.seat is None


def test_round_trips_with_the_seat(seated):
    for back in (Scenario.from_json(seated.to_json()), Scenario.from_toml(seated.to_toml())):
        assert back == seated and back.params.seat == seated.params.seat
        assert back.seat_name == "suspension"
    assert "[seat]" in seated.to_toml()
    assert "seat" not in Scenario.create("table3").to_dict()


def test_keys_without_a_seat_are_those_of_before(seated):
    for s in (Scenario.create("table3"), Scenario.create("table3-unsuspended", vehicle="3dof"),
              seated.replace(seat_values=(), seat_name="")):
        assert s.key == key_of_before(s)
    assert Scenario.create().key == "de83ba322691ea2e"   # the value tests/test_scenario.py pins
    # with a seat: a new key, seen by each value, blind to the name
    assert seated.key != key_of_before(seated)
    softer = dict(seated.seat_values, k_N_m=5000.0)
    assert seated.replace(seat_values=tuple(softer.items())).key != seated.key
    assert seated.replace(seat_name="renamed").key == seated.key


@pytest.mark.parametrize("seat, match", [
    ({"k_N_m": -1.0}, r"seat: .*k_N_m = -1.0"),
    ({"kind": "hammock"}, r"seat: .*kind"),
    ({"stiffness": 1.0}, r"seat: 'stiffness'; expected every field"),
], ids=["negative-k", "kind", "unknown"])
def test_bad_seat_values_are_one_line_errors(seated, seat, match):
    d = seated.to_dict()
    d["seat"] = dict(d["seat"], **seat)
    with pytest.raises(ScenarioError, match=match) as exc:
        Scenario.from_dict(d)
    assert "\n" not in str(exc.value)
