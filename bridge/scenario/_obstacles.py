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
from dataclasses import dataclass

from ._scenario import ScenarioError

__all__ = ["Obstacle", "ObstacleError", "OBSTACLE_KINDS", "parse_obstacle"]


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
        raise ObstacleError(f"obstacle: {text!r}; expected KIND:FIELD=VALUE,... with KIND one of "
                            f"{', '.join(OBSTACLE_KINDS)} (e.g. log:x=40,d=0.3,angle=10)")
    kind, _, rest = text.strip().partition(":")
    kind = kind.strip().lower()
    if kind not in _FIELDS:
        raise ObstacleError(f"obstacle: kind {kind!r}; expected one of {', '.join(OBSTACLE_KINDS)}")
    required, optional = _FIELDS[kind]
    allowed = list(required) + list(optional)
    got: dict = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        name, eq, value = item.partition("=")
        name = name.strip().lower()
        if not eq:
            raise ObstacleError(f"{kind}.{name}: no value; expected {name}=VALUE")
        if name not in allowed:
            raise ObstacleError(f"{kind}.{name}: unknown field; expected one of {', '.join(allowed)}")
        if name in got:
            raise ObstacleError(f"{kind}.{name}: given twice")
        value = value.strip()
        if name in _CHOICES:
            if value.lower() not in _CHOICES[name]:
                raise ObstacleError(f"{kind}.{name}: {value!r}; expected one of "
                                    f"{', '.join(_CHOICES[name])}")
            got[name] = value.lower()
            continue
        try:
            v = float(value)
        except ValueError:
            raise ObstacleError(f"{kind}.{name}: {value!r}; expected a number "
                                f"({_UNITS[name]})") from None
        lo, hi = _RANGES[name]
        if not (math.isfinite(v) and lo <= v <= hi) or (name != "angle" and name != "x" and v <= 0):
            raise ObstacleError(f"{kind}.{name}: {value}; expected {lo:g} <= {name} <= {hi:g} "
                                f"{_UNITS[name]}")
        got[name] = v
    missing = [n for n in required if n not in got]
    if missing:
        raise ObstacleError(f"{kind}.{missing[0]}: missing; {kind} needs "
                            + ", ".join(required))
    vals = tuple((n, got.get(n, optional.get(n))) for n in allowed if n != "x")
    return Obstacle(kind, float(got["x"]), vals)


