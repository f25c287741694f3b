"""One scenario run written to a folder: metrics.json, run.npz and plots (and a
Meshcat replay.html). ``ej-drake run`` and ``ej-drake reproduce --paper scenarios``
call it (the CLI wraps it in a staged output folder, :mod:`ej_drake.outputs`)."""

from __future__ import annotations

from pathlib import Path

from ej_drake.progress import ProgressBar


def run_one(
    loaded,
    out: Path,
    duration=None,
    replay: bool = False,
    quiet: bool = False,
    exaggerate: float = 1.0,
):
    """Simulate one loaded scenario and write metrics.json, run.npz and plots (and
    replay.html with ``replay``; passive joints drawn ``exaggerate`` times farther
    from rest, a drawing option only)."""
    from ej_drake.viz.plots import write_run_files

    out.mkdir(parents=True, exist_ok=True)
    bar = None if quiet else ProgressBar(loaded.name)
    try:
        log = _simulate_one(loaded, out, duration, replay, exaggerate, bar)
    finally:
        if bar is not None:
            bar.close()
    return write_run_files(log, loaded, out)


def _simulate_one(loaded, out, duration, replay, exaggerate, bar):
    from ej_drake.scenario import build_scenario, simulate

    progress = None if bar is None else bar.update
    if replay:
        from ej_drake.viz.replay import record_replay

        log = record_replay(
            loaded, out / "replay.html", duration=duration, exaggerate=exaggerate, progress=progress
        ).log
    else:
        log = simulate(
            build_scenario(loaded, duration=duration), duration=duration, progress=progress
        )
    return log
