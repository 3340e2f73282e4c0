"""The files of a rollout (``skidder rollout --out DIR``), written as one set."""

from __future__ import annotations

from pathlib import Path

from skidder import viz
from skidder.bridge.io import staged_folder, to_json, write_atomic

from ._figures import save_figures

from ._playback import figures, rollout_scene, save_rollout_scene, write_playback

__all__ = ["write_rollout_outputs", "write_record_outputs", "write_run_outputs",
           "playback_mode", "ROLLOUT_FILES", "RECORD_FILES", "passage_figure"]

ROLLOUT_FILES = ("spectra.csv", "summary.json", "terrain.npz", "psd_comparison.png",
                 "psd_comparison.svg", "playback.html", "scene.npz")
RECORD_FILES = ("terrain.npz", "playback.html", "scene.npz")    # the record's alone


def playback_mode(tires) -> str:
    """The tire mode the playback and scene show: the one-sided-contact run when there
    is one, otherwise the bonded run."""
    return "contact" if "contact" in tires else "bonded"


def write_rollout_outputs(run, out_dir, *, summary: dict | None = None) -> list[Path]:
    """Write `ROLLOUT_FILES` of a `studies.TwinRun` into ``out_dir``.

    Everything goes into a staging folder first and is moved in at the end: a
    failure part-way leaves the previous contents of ``out_dir``, never a
    half-written set. The playback and scene show `playback_mode`'s run
    (`skidder view DIR` replays scene.npz). With obstacles, also passage{i}.png/.svg
    (the three sources side by side) and passage{i}.csv (their time histories) per
    obstacle. ``summary``: the run's `summary()` when the caller has it already (it is
    not cheap: findings, tensile).
    """
    with staged_folder(out_dir) as stage:
        mode = playback_mode(run.results)
        write_record_outputs(run.results[mode], run.engines[mode], run.hfield, stage)
        names = write_run_outputs(run, stage, summary=summary)
    return [Path(out_dir) / f for f in names]


def write_record_outputs(record, engine_model, heightfield, stage) -> None:
    """`RECORD_FILES` into the folder ``stage``: what depends on one run's record alone
    (an `engine.RunRecord` or the `RolloutResult`, the same arrays), so that `skidder
    rollout` writes them on `studies.run_twin`'s side thread (``on_record``) while the
    last tire mode still steps."""
    stage = Path(stage)
    heightfield.save(stage / "terrain.npz", blocks=True)    # a long file's: block by block
    scene = rollout_scene(record, engine_model, heightfield)
    write_playback(scene, None, None, stage)
    save_rollout_scene(scene, None, None, stage)


def write_run_outputs(run, stage, *, summary: dict | None = None) -> list[str]:
    """The rest of `ROLLOUT_FILES` (and the passages' files) of a `studies.TwinRun` into
    the folder ``stage``, beside `write_record_outputs`'; returns every file name of the
    set."""
    stage = Path(stage)
    summary = run.summary() if summary is None else summary
    write_atomic(stage / "spectra.csv", run.spectra_csv())
    write_atomic(stage / "summary.json", to_json(summary) + "\n")
    figures(run.comparisons, stage)
    names = list(ROLLOUT_FILES)
    for i, ps in enumerate(getattr(run, "passages", ()), start=1):
        fig = passage_figure(ps, title=f"passage {i}: {ps.obstacle.spec} "
                             f"({run.scenario.vehicle}, {run.scenario.speed_kmh:.3g} km/h, "
                             f"tires {run.scenario.tire_shape})")
        save_figures(fig, [stage / f"passage{i}.png", stage / f"passage{i}.svg"])
        write_atomic(stage / f"passage{i}.csv", ps.csv())
        names += [f"passage{i}.png", f"passage{i}.svg", f"passage{i}.csv"]
    return names


def passage_figure(passage, *, title=None):
    """The three sources of one obstacle passage side by side (viz.plot_passage), with the
    contact run's airborne intervals."""
    return viz.plot_passage(passage.time_s, passage.series, metrics=passage.metrics,
                            airborne=passage.airborne, title=title)
