"""A scenario over a measured terrain file: its tracks, its ground, its four-wheel input.

The engine drives the file's surface (`terrain.file_heightfield`); the linear model takes
the file's measured auto- and cross-spectra (`analytic.measured_wheel_input`), for
`skidder response` as for the reference a rollout is compared with (the Welch
expectation of the output spectra over the measured 4 x 4 input). Level 3 needs nothing
more: it drives the linear model with the wheel paths the engine traversed, which are
now the file's own tracks (enveloped by the contact sphere). docs/terrain-files.md,
'Both models over the file'.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from skidder import analytic
from skidder.bridge.compare import BAND_HZ
from skidder.bridge.scenario import Scenario, ScenarioError, file_sha256
from skidder.bridge.terrain import (TerrainFileError, check_file_length, detrended_tracks,
                                    read_profile)

__all__ = ["scenario_terrain_profile", "file_track_spectra", "file_wheel_input", "file_passages",
           "file_fit_psd", "read_terrain_file",
           "FILE_BAND_LO_HZ", "FILE_INPUT_TOP_HZ", "FILE_INPUT_STEP_HZ", "check_terrain_file"]

FILE_BAND_LO_HZ = BAND_HZ[0]  # the comparison band's low end
FILE_INPUT_TOP_HZ = 30.0    # the input grid's top: past the band (20 Hz) by Hann's reach
# the reference's input grid: 1/16 of the 8 s Welch bin, so that the cosines that stand
# for the measured continuous spectrum sum to its Welch expectation (the Hann kernel's
# main lobe spans 4 bins, 64 grid steps)
FILE_INPUT_STEP_HZ = 0.125 / 16
SEGMENT_MAX_M = 364.0       # as the file analysis: 4/0.011 m (ISO 8608's band from bin 4)
MIN_SEGMENTS = 4            # Welch segments the file holds at least (75 % overlap)
FIRST_BIN = 4               # the band's low end lies at or above this Welch bin


def scenario_terrain_profile(s: Scenario):
    """The scenario's terrain file read at the vehicle's half-track, checked against the
    hash the scenario recorded (`TerrainProfile`)."""
    if not s.terrain_file:
        raise ScenarioError("terrain_file: this scenario has no terrain file")
    p = Path(s.terrain_file)
    try:
        digest = file_sha256(p)
    except OSError as exc:
        raise TerrainFileError(f"{p}: cannot be read ({exc.strerror}); the scenario drives it")
    if digest != s.terrain_sha256:
        raise TerrainFileError(f"{p}: its content changed since the scenario was made (sha256 "
                               f"{digest[:12]}..., recorded {s.terrain_sha256[:12]}...); "
                               "expected the same file")
    return read_profile(p, half_track_m=s.params.T)


def read_terrain_file(path, half_track_m: float):
    """A terrain file's tracks at the half-track (`terrain.read_profile`), for the rooms
    that reach the terrain through the studies (a campaign spec)."""
    return read_profile(path, half_track_m=half_track_m)


def file_fit_psd(profile, *, name: str = "file") -> analytic.TerrainPSD:
    """The file's own power-law fit as a `TerrainPSD` (geometric mean of the tracks'
    alpha, mean beta; `analytic.analyse_profile` over its default band): what a scenario
    records as its alpha and beta. ProfileError (too short, too coarse) names the file."""
    fit = analytic.analyse_profile(profile.z_m, profile.dx_m, tracks=profile.tracks,
                                   half_track_m=None, where=profile.path)
    alpha = float(np.exp(np.mean([np.log(f.alpha) for f in fit.fits])))
    beta = float(np.mean([f.beta for f in fit.fits]))
    return analytic.TerrainPSD(alpha, beta, name)


def check_terrain_file(profile, params, *, speed_mps: float, duration_s: float) -> None:
    """Refuse a file too short for the run (one line naming it, its length and the length
    needed), before any work."""
    check_file_length(profile, params, speed_mps=speed_mps, duration_s=duration_s)
    detrended_tracks(profile)       # both tracks


def file_track_spectra(profile, speed_mps: float) -> analytic.TrackSpectra:
    """The file's track cross-spectra for a run at speed_mps: Welch segments as long as
    the file holds MIN_SEGMENTS times, at most SEGMENT_MAX_M, and long enough that the
    band's low end (FILE_BAND_LO_HZ at this speed) is at least bin FIRST_BIN."""
    z = detrended_tracks(profile)
    seg = min(profile.length_m / (1 + (MIN_SEGMENTS - 1) * 0.25), SEGMENT_MAX_M)
    need = FIRST_BIN * speed_mps / FILE_BAND_LO_HZ
    if seg < need:
        raise TerrainFileError(
            f"{profile.path}: {profile.length_m:.2f} m long holds {MIN_SEGMENTS} Welch segments "
            f"of only {seg:.2f} m; the spectra at {speed_mps * 3.6:g} km/h need segments of "
            f">= {need:.2f} m (a file >= {need * 1.75:.2f} m)")
    return analytic.track_spectra(z, profile.dx_m, segment_m=seg, where=profile.path)


def file_wheel_input(profile, params, speed_mps: float, *, spectra=None,
                     freq_hz=None) -> analytic.WheelInput:
    """The measured four-wheel input of the file's surface at speed_mps (the linear
    interpolant of its samples, `analytic.measured_wheel_input`), on an even grid
    FILE_INPUT_STEP_HZ .. FILE_INPUT_TOP_HZ unless given freq_hz."""
    sp = file_track_spectra(profile, speed_mps) if spectra is None else spectra
    f = (FILE_INPUT_STEP_HZ * np.arange(1, int(round(FILE_INPUT_TOP_HZ / FILE_INPUT_STEP_HZ)) + 1)
         if freq_hz is None else freq_hz)
    return analytic.measured_wheel_input(f, sp, speed_mps, wheelbase_m=params.WB,
                                         sample_dx_m=profile.dx_m)


def file_passages(run, features) -> list:
    """The passage measures (`passage_analysis`) of discrete features a terrain file
    carries in its own surface, declared as obstacle SPECs (``log:x=3,d=0.2``: where and
    how large; x from the front axle at the analysis start, as for ``--obstacle``).
    Nothing is laid: the declaration only places the passage windows, so that a feature
    written into a file and the ``--obstacle`` of that shape are measured alike.

    run : a `TwinRun` over a terrain file with its whole record kept
        (``record_s >= duration_s``)
    features : obstacle SPEC texts or `Obstacle` objects
    """
    import dataclasses

    from skidder.bridge.scenario import parse_obstacle

    from ._passage import passage_analysis
    from ._twin import obstacle_origin_m
    s = run.scenario
    if not s.terrain_file:
        raise ScenarioError("terrain_file: file_passages measures a run over a terrain file")
    if not all(r.recorded_all for r in run.results.values()):
        raise ScenarioError(f"record_s: {s.record_s:g} s keeps part of the run; the passages "
                            f"need all of it (record_s >= duration_s = {s.duration_s:g} s)")
    obs = tuple(parse_obstacle(f) for f in features)
    hf = run.hfield
    origin = obstacle_origin_m(s.params, s.speed_mps, hf)
    ref = dataclasses.replace(run.reference, hfield=dataclasses.replace(
        hf, obstacles=obs, obstacle_origin_m=origin))
    return passage_analysis(run.results, ref)
