"""Hostile use of the served pages, the outputs and the obstacle language.

Each case here failed on the code before it: an explorer answering any Host header,
a websocket flood logged as tracebacks, a user's file in an --out folder replaced
without a word, ``log:x=1_0`` read as 10 m, three hundred overlapping logs, a known
diverging combination run to the end, explorer options beyond the rollout's limits,
non-strict JSON, and 50 MB values echoed whole in messages.
"""

from __future__ import annotations

import json
import math

import pytest

from skidder.analytic import quoted
from skidder.bridge.cli import main
from skidder.bridge.scenario import (MAX_OBSTACLES, ObstacleError, Scenario, ScenarioError,
                                     parse_obstacle)


def _rc(argv) -> int:
    try:
        return main(argv)
    except SystemExit as exc:          # argparse's refusals
        return exc.code


def _one_line(capsys, argv, match):
    """Run the command line in-process: exit 2, one stderr line that matches."""
    rc = _rc(argv)
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert rc == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert match in lines[0], lines[0]
    return lines[0]


# ------------------------------------------------------------------ messages cut what they quote
def test_quoted_cuts_a_long_value_and_states_its_length():
    s = quoted("x" * 50_000_000)
    assert len(s) < 100 and "50,000,000 characters" in s
    assert quoted(0.3) == "0.3" and quoted("abc") == "'abc'"


def test_a_50_mb_value_is_not_echoed(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    huge = "9" * 5_000_000 + "x"
    for argv in (["rollout", "--obstacle", f"log:x={huge},d=0.3"], ["modes", "--params", huge],
                 ["response", "--speed-kmh", huge]):
        assert _rc(argv) == 2
        _, err = capsys.readouterr()
        assert len(err) < 2000 and len(err.splitlines()) == 1, err[:300]


# ------------------------------------------------------------------ obstacles
OBSTACLE_BAD = [
    ("log:x=1_0,d=0.3", ObstacleError, "log.x: '1_0'; expected a number (m) in plain decimal"),
    ("log:x=10,d=0_3", ObstacleError, "log.d: '0_3'"),
    ("log:x=10,d=0x1", ObstacleError, "log.d: '0x1'"),
]


@pytest.mark.parametrize("spec, exc, match", OBSTACLE_BAD, ids=["underscore-x", "underscore-d", "hex"])
def test_obstacle_numbers_are_plain_decimals(spec, exc, match):
    with pytest.raises(exc) as e:
        parse_obstacle(spec)
    assert match in str(e.value)


SCENARIO_BAD = [
    ([f"log:x={10 + 20 * i},d=0.3" for i in range(MAX_OBSTACLES + 1)], ScenarioError,
     f"expected at most {MAX_OBSTACLES}"),
    (["log:x=10,d=0.3", "log:x=10.1,d=0.3"], ObstacleError,
     "obstacles[1]: log:x=10.1,d=0.3,angle=0.0 overlaps obstacles[0]"),
    (["stump:x=10,h=0.2,l=0.4,side=left", "ditch:x=10.3,depth=0.1,w=0.6,tracks=left"], ObstacleError,
     "on the left track"),
]


@pytest.mark.parametrize("obstacles, exc, match", SCENARIO_BAD, ids=["count", "overlap", "overlap-one-track"])
def test_scenario_caps_count_and_overlap(obstacles, exc, match):
    with pytest.raises(exc) as e:
        Scenario.create(terrain="flat", obstacles=obstacles, duration_s=600, tire_shape="disc")
    assert match in str(e.value)


def test_obstacles_on_different_tracks_or_apart_are_kept():
    s = Scenario.create(terrain="flat", duration_s=90, tire_shape="disc",
                        obstacles=["stump:x=10,h=0.2,l=0.4,side=left",
                                   "rock:x=10,h=0.1,l=0.5,side=right", "log:x=10.4,d=0.3"])
    assert len(s.obstacles) == 3


ROLLOUT_BAD = [
    (["--obstacle", "log:x=1_0,d=0.3"], "argument --obstacle: log.x: '1_0'"),
    ([a for i in range(300) for a in ("--obstacle", f"log:x={i},d=0.3")],
     f"more than {MAX_OBSTACLES} obstacles"),
    (["--obstacle", "log:x=10,d=0.3", "--obstacle", "log:x=10.2,d=0.3", "--tire-shape", "disc"],
     "overlaps obstacles[0]"),
    (["--obstacle", "log:x=10,d=0.3"], "point tires with linear elements over log:x=10.0,d=0.3"),
    (["--obstacle", "log:x=10,d=0.1", "--elements", "geometric"],
     "point tires with geometric elements over log:x=10.0,d=0.1"),
]


@pytest.mark.parametrize("extra, match", ROLLOUT_BAD,
                         ids=["underscore", "300-logs", "overlap", "point-linear-0.3", "point-geometric-0.1"])
def test_rollout_refuses_obstacles_before_the_run(extra, match, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _one_line(capsys, ["rollout", "--terrain", "flat", "--duration-s", "60", *extra], match)
    assert not list(tmp_path.iterdir())
