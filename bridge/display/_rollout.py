"""The files of a rollout (``skidder rollout --out DIR``), written as one set."""

from __future__ import annotations

from pathlib import Path

from skidder.bridge.io import staged_folder, to_json, write_atomic

from ._playback import figures, save_rollout_scene, write_playback

__all__ = ["write_rollout_outputs", "ROLLOUT_FILES"]

ROLLOUT_FILES = ("spectra.csv", "summary.json", "terrain.npz", "psd_comparison.png",
                 "psd_comparison.svg", "playback.html", "scene.npz")


def write_rollout_outputs(run, out_dir) -> list[Path]:
    """Write `ROLLOUT_FILES` of a `studies.TwinRun` into ``out_dir``.

    Everything goes into a staging folder first and is moved in at the end: a
    failure part-way leaves the previous contents of ``out_dir``, never a
    half-written set. The playback and scene show the one-sided-contact run when
    there is one, otherwise the bonded run (`skidder view DIR` replays scene.npz).
    """
    with staged_folder(out_dir) as stage:
        write_atomic(stage / "spectra.csv", run.spectra_csv())
        write_atomic(stage / "summary.json", to_json(run.summary()) + "\n")
        run.hfield.save(stage / "terrain.npz")
        mode = "contact" if "contact" in run.results else "bonded"
        write_playback(run.results[mode], run.engines[mode], run.hfield, stage)
        save_rollout_scene(run.results[mode], run.engines[mode], run.hfield, stage)
        figures(run.results, run.comparisons, stage)
    return [Path(out_dir) / f for f in ROLLOUT_FILES]
