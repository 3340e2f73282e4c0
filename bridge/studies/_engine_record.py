"""Accelerometer records made by the engine twin (``skidder record``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from skidder import analytic
from skidder.bridge.engine import RunSpec, build, simulate
from skidder.bridge.terrain import file_heightfield, synthesize

__all__ = ["engine_record", "RECORD_TERRAIN_BAND_HZ"]

# terrain components of an engine record up to 27 Hz at the design speed: the
# identification band ends at 25 Hz and the Welch kernel reaches 1 Hz beyond a bin
RECORD_TERRAIN_BAND_HZ = (0.1, 27.0)


def engine_record(params, *, vehicle: str, tires: str, psd, speed_mps: float, seed: int,
                  track_model: str, duration_s: float, progress: bool = False,
                  profile=None) -> analytic.Record:
    """Roll the engine twin out and return the analysed window as a `Record` (m/s²).

    profile : a terrain file's tracks (`terrain.read_profile`) to drive instead of the
        synthesised terrain (`terrain.file_heightfield`); the record's meta then names the
        file and its sha256, and psd is the file's own fit (for the record)."""
    if profile is not None:
        hf = file_heightfield(profile, params, speed_mps=speed_mps, duration_s=duration_s)
    else:
        hf = synthesize(psd, params, speed_mps=speed_mps, duration_s=duration_s,
                        seed=seed, track_model=track_model,
                        band_hz=RECORD_TERRAIN_BAND_HZ)
    em = build(params, vehicle=vehicle, tires=tires, hfield=hf, speed_mps=speed_mps)
    res = simulate(RunSpec(em, hf, speed_mps, label=f"record {tires}"),
                            duration_s=duration_s, progress=progress)
    w = res.window
    acc = np.column_stack([np.asarray(res.sensors[c]).reshape(res.time_s.size, -1)[w, 0]
                           for c in analytic.ACC_CHANNELS])
    lost = res.window_stats.contact_loss_fraction
    meta = {"kind": "engine rollout", "vehicle": vehicle, "tires": tires,
            "params": params.name, "alpha": psd.alpha, "beta": psd.beta,
            "terrain": psd.name, "speed_mps": speed_mps, "seed": seed,
            "track_model": track_model, "duration_s": duration_s, "dt_s": res.dt_s,
            "terrain_band_hz": list(RECORD_TERRAIN_BAND_HZ),
            "contact_loss_fraction": [float(x) for x in lost]}
    if profile is not None:
        for k in ("seed", "terrain_band_hz"):     # a synthesis' settings: not this terrain's
            meta.pop(k)
        meta.update(terrain_file=str(Path(profile.path).resolve()), terrain_sha256=hf.meta["sha256"],
                    track_model="measured", resampling=hf.meta["resampling"])
    return analytic.record_from_array(acc, fs_hz=1.0 / res.dt_s, source="engine", meta=meta)
