"""Scenario.key as the code of before wrote it (commit 7f0ae97: before record_s, the seat
and terrain files were fields), typed out: the keys campaign tables already hold, which
every later field must leave alone where its default applies (docs/campaigns.md)."""

import hashlib
import json


def key_of_before(s, *, repeating: bool = True) -> str:
    """The key the code of before gives the Scenario ``s`` (default record_s, no seat, no
    terrain file: their fields are then absent from ``to_dict``); repeating False: the
    code from before terrains repeated past 600 s (no ``terrain_period_max_s``)."""
    d = s.to_dict()
    d.pop("params_source")
    d.pop("record_s")                          # to_dict had no record_s then
    for k, default in (("obstacles", []), ("tire_shape", "point"), ("elements", "linear")):
        if d[k] == default:
            d.pop(k)
    if repeating and s.duration_s > 600.0 and not s.obstacles:
        d["terrain_period_max_s"] = 600.0
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]
