"""The obstacle SPEC language of a Scenario: `Obstacle`, `parse_obstacle` (no geometry here).

SPEC syntax, lengths in m, angles in degrees (docs/obstacles.md)::

    log:x=40,d=0.3[,angle=10]              cylinder of diameter d lying on the ground;
                                           angle between its axis and the lateral (y) axis
    stump:x=60,h=0.2,l=0.4,side=left       flat-topped block, vertical faces, under one track
    rock:x=60,h=0.1,l=0.5,side=right       smooth bump h (1 + cos)/2 of length l, one track
    ditch:x=80,depth=0.15,w=0.6[,tracks=both|left|right]   rectangular trench (a rut: one track)

``x`` is the distance along the path from where the front axle is at the start of
the analysed window. Every value is checked; a bad one raises `ObstacleError`
naming the field. The geometry is skidder.bridge.terrain's (`lay_obstacles`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from skidder.analytic import quoted

from ._errors import ScenarioError

__all__ = ["Obstacle", "ObstacleError", "OBSTACLE_KINDS", "MAX_OBSTACLES", "parse_obstacle",
           "check_obstacles", "diverging_combination"]

#: At most this many obstacles a scenario: each adds a passage analysis and three files,
#: and the record is kept whole (docs/obstacles.md); 30 overlapping logs took 19 s to lay.
MAX_OBSTACLES = 20
# a plain decimal number: Python's float() also takes "1_0" (10), which no SPEC means
_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?")
# Combinations docs/obstacles.md measured to diverge (energy check): the 3 cm point
# sphere struck by a log's near-vertical face. With geometric elements from 0.1 m,
# with linear elements from 0.2 m.
POINT_LOG_DIVERGES_M = {"geometric": 0.1, "linear": 0.2}


class ObstacleError(ScenarioError):
    """A bad obstacle SPEC or value; the message names the field, the value and what is expected."""


# kind -> (required fields, optional fields with defaults); numbers in m or degrees
_FIELDS = {
    "log": (("x", "d"), {"angle": 0.0}),
    "stump": (("x", "h", "l", "side"), {}),
    "rock": (("x", "h", "l", "side"), {}),
    "ditch": (("x", "depth", "w"), {"tracks": "both"}),
}
OBSTACLE_KINDS = tuple(_FIELDS)
_UNITS = {"x": "m", "d": "m", "h": "m", "l": "m", "depth": "m", "w": "m", "angle": "deg"}
# physical ranges: an obstacle a skidder can meet and the model can carry
_RANGES = {"x": (0.0, 1e5), "d": (0.005, 1.5), "h": (0.001, 1.0), "l": (0.02, 10.0),
           "depth": (0.001, 1.0), "w": (0.02, 10.0), "angle": (-60.0, 60.0)}
_CHOICES = {"side": ("left", "right"), "tracks": ("both", "left", "right")}


@dataclass(frozen=True)
class Obstacle:
    """One obstacle: ``kind`` in OBSTACLE_KINDS and its fields (m, degrees, names).

    ``spec`` gives the canonical SPEC text (what a Scenario stores and `parse_obstacle`
    reads back)."""

    kind: str
    x: float
    values: tuple   # ((name, value), ...) in the kind's field order, x excluded

    def get(self, name):
        return dict(self.values)[name]

    @property
    def spec(self) -> str:
        parts = [f"x={self.x!r}"] + [f"{k}={v!r}" if isinstance(v, float) else f"{k}={v}"
                                     for k, v in self.values]
        return f"{self.kind}:" + ",".join(parts)

    def tracks(self) -> tuple[str, ...]:
        """The tracks it lies under: ("right", "left"), ("right",) or ("left",)."""
        if self.kind == "log":
            return ("right", "left")
        if self.kind == "ditch":
            t = self.get("tracks")
            return ("right", "left") if t == "both" else (t,)
        return (self.get("side"),)

    def length_m(self) -> float:
        """Extent along the path at a track, m (a log's elliptic section at its angle)."""
        if self.kind == "log":
            return self.get("d") / math.cos(math.radians(self.get("angle")))
        return self.get("l") if self.kind in ("stump", "rock") else self.get("w")

    def height_m(self) -> float:
        """Height above (negative: depth below) the ground, m."""
        if self.kind == "log":
            return self.get("d")
        return -self.get("depth") if self.kind == "ditch" else self.get("h")

    def as_dict(self) -> dict:
        return {"kind": self.kind, "x_m": self.x, **dict(self.values), "spec": self.spec}


def parse_obstacle(text) -> Obstacle:
    """An `Obstacle` from its SPEC text (module docstring), every value checked.

    Raises
    ------
    ObstacleError
        naming the field (``log.d``, ``stump.side`` ...), the value and what is expected.
    """
    if isinstance(text, Obstacle):
        return text
    if not isinstance(text, str) or ":" not in text:
        raise ObstacleError(f"obstacle: {quoted(text)}; expected KIND:FIELD=VALUE,... with KIND one of "
                            f"{', '.join(OBSTACLE_KINDS)} (e.g. log:x=40,d=0.3,angle=10)")
    kind, _, rest = text.strip().partition(":")
    kind = kind.strip().lower()
    if kind not in _FIELDS:
        raise ObstacleError(f"obstacle: kind {quoted(kind)}; expected one of {', '.join(OBSTACLE_KINDS)}")
    required, optional = _FIELDS[kind]
    allowed = list(required) + list(optional)
    got: dict = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        name, eq, value = item.partition("=")
        name = name.strip().lower()
        shown = quoted(name, 24)[1:-1] if len(name) > 24 else name
        if not eq:
            raise ObstacleError(f"{kind}.{shown}: no value; expected {shown}=VALUE")
        if name not in allowed:
            raise ObstacleError(f"{kind}.{shown}: unknown field; expected one of {', '.join(allowed)}")
        if name in got:
            raise ObstacleError(f"{kind}.{name}: given twice")
        value = value.strip()
        if name in _CHOICES:
            if value.lower() not in _CHOICES[name]:
                raise ObstacleError(f"{kind}.{name}: {quoted(value)}; expected one of "
                                    f"{', '.join(_CHOICES[name])}")
            got[name] = value.lower()
            continue
        # nan and inf pass on to the range check, which names them as numbers
        if not (_NUMBER.fullmatch(value) or value.lower().lstrip("+-") in ("nan", "inf", "infinity")):
            raise ObstacleError(f"{kind}.{name}: {quoted(value)}; expected a number "
                                f"({_UNITS[name]}) in plain decimal, e.g. 40, 0.3 or 1e-2")
        v = float(value)
        lo, hi = _RANGES[name]
        if not (math.isfinite(v) and lo <= v <= hi) or (name != "angle" and name != "x" and v <= 0):
            raise ObstacleError(f"{kind}.{name}: {quoted(value)[1:-1]}; expected {lo:g} <= {name} <= {hi:g} "
                                f"{_UNITS[name]}")
        got[name] = v
    missing = [n for n in required if n not in got]
    if missing:
        raise ObstacleError(f"{kind}.{missing[0]}: missing; {kind} needs "
                            + ", ".join(required))
    vals = tuple((n, got.get(n, optional.get(n))) for n in allowed if n != "x")
    return Obstacle(kind, float(got["x"]), vals)




def _footprint(ob: Obstacle, track: str, half_track_m: float) -> tuple[float, float]:
    """(start, end) along the path of ``ob`` at one track line, m."""
    centre = ob.x
    if ob.kind == "log":
        y = -half_track_m if track == "right" else half_track_m
        centre += y * math.tan(math.radians(ob.get("angle")))
    half = 0.5 * ob.length_m()
    return centre - half, centre + half


def check_obstacles(obstacles, half_track_m: float) -> tuple[Obstacle, ...]:
    """Parse and check a scenario's obstacles together: at most MAX_OBSTACLES, and no two
    overlapping along the path on a track they share (touching is allowed).

    Raises
    ------
    ObstacleError
        naming the obstacles (by index, from 0) and what is expected.
    """
    obstacles = list(obstacles)
    if len(obstacles) > MAX_OBSTACLES:
        raise ObstacleError(f"obstacles: {len(obstacles)} given; expected at most {MAX_OBSTACLES} "
                            "(each adds a passage analysis and three files)")
    obs = [parse_obstacle(o) for o in obstacles]
    for track in ("right", "left"):
        on = sorted((_footprint(o, track, half_track_m), i) for i, o in enumerate(obs)
                    if track in o.tracks())
        for ((a0, a1), i), ((b0, b1), j) in zip(on, on[1:]):
            if b0 < a1:
                raise ObstacleError(
                    f"obstacles[{j}]: {obs[j].spec} overlaps obstacles[{i}] {obs[i].spec} on the "
                    f"{track} track ({b0:.4g} .. {b1:.4g} m against {a0:.4g} .. {a1:.4g} m); "
                    "expected obstacles apart along the path (a stacked obstacle is not modelled)")
    return tuple(obs)


def diverging_combination(obstacles, tire_shape: str, elements: str) -> str | None:
    """Why this combination is known to diverge (docs/obstacles.md), or None."""
    if tire_shape != "point":
        return None
    limit = POINT_LOG_DIVERGES_M.get(elements)
    for o in obstacles:
        o = parse_obstacle(o)
        if o.kind == "log" and limit is not None and o.get("d") >= limit:
            return (f"point tires with {elements} elements over {o.spec} diverge (docs/obstacles.md: "
                    f"the 3 cm contact sphere meets the log's near-vertical face; measured from "
                    f"d = {limit:g} m)")
    return None
