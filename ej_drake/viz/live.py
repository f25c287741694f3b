"""Live Meshcat sessions: a browser watches the simulation while it runs.

Two users:

* ``ej-drake run`` of a scenario with ``meshcat: true``: :func:`start_live_meshcat`
  prints the URL once, :func:`run_live_files` simulates with the visualizer
  attached (at real-time rate, recording as it goes) and writes the same files as a
  plain run, and :func:`serve_until_interrupted` keeps the server up (the recording
  replays from the browser's Animation controls) until Ctrl-C.
* The tutorials: :func:`run_live` into pydrake's ``StartMeshcat()`` (skipped, with
  :func:`live_unavailable`'s reason, where no browser can look), and
  :func:`replay_iframe` to show a written replay.html inline in the notebook.

An offline recording (``ej-drake run --replay``, ``ej-drake reproduce``) uses
:func:`ej_drake.viz.replay.make_meshcat` instead, whose server nobody connects to.
Every Meshcat here is made and used on the main thread and kept until the process
exits (:mod:`ej_drake.viz.meshcat_servers`).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path
from typing import Callable, Optional

#: Real-time rate of a live run (1 = simulated time keeps pace with the wall clock;
#: a scenario slower than real time simply runs as fast as it can).
REALTIME_RATE = 1.0


def start_live_meshcat(stream=None, host: str = "localhost"):
    """The Meshcat server for a browser, on Drake's default port (7000, or the next
    free one up to 7099). Prints ``Meshcat: URL ...`` on ``stream`` (stdout by
    default); Drake's own "listening" line for the same URL is not repeated.

    It is the process's one ``"live"`` server on ``host``
    (:func:`ej_drake.viz.meshcat_servers.shared_meshcat`): a second call returns the
    same server (same URL), cleared; it is kept until the process exits, so that it
    is never destroyed on another thread. Main thread only."""
    from ej_drake.viz.meshcat_servers import LIVE, shared_meshcat

    meshcat = shared_meshcat(LIVE, host=host, port=None, quiet=True)
    stream = sys.stdout if stream is None else stream
    print(f"Meshcat: {meshcat.web_url()} (live: open it in a browser)", file=stream, flush=True)
    return meshcat


def live_scenario(loaded, realtime_rate: float = REALTIME_RATE):
    """A copy of ``loaded`` whose simulator keeps pace with the wall clock
    (``target_realtime_rate``), unless the scenario file set a rate of its own."""
    from ej_drake.scenario.changes import with_changes

    if loaded.scenario.simulator.target_realtime_rate:
        return with_changes(loaded)
    return with_changes(loaded, simulator__target_realtime_rate=float(realtime_rate))


@dataclasses.dataclass
class LiveRun:
    """A finished live run: log (the RunLog), built (the BuiltScenario)."""

    log: object
    built: object


def run_live(
    loaded,
    meshcat,
    duration: Optional[float] = None,
    *,
    realtime_rate: float = REALTIME_RATE,
    progress: Optional[Callable[[float, float], None]] = None,
    **build_kwargs,
) -> LiveRun:
    """Simulate ``loaded`` with a MeshcatVisualizer on ``meshcat``: the browser shows
    the robot as it moves (at ``realtime_rate``; 0 = as fast as possible) and the run
    is recorded and published, so it can be replayed from the browser's Animation
    controls afterwards. ``build_kwargs`` go to ``build_scenario`` (add_environment,
    controller, ...). The physics is the scenario's: only the pacing differs.

    ``meshcat`` (e.g. pydrake's ``StartMeshcat()``) is kept until the process exits
    (:func:`ej_drake.viz.meshcat_servers.keep_until_exit`): the run's diagram holds
    it too, and must never be the last owner of a Meshcat that the garbage collector
    frees on another thread. Main thread only
    (:class:`~ej_drake.viz.meshcat_servers.MeshcatThreadError`)."""
    from ej_drake.scenario import build_scenario, simulate
    from ej_drake.viz.meshcat_servers import keep_until_exit

    keep_until_exit(meshcat)
    if realtime_rate:
        loaded = live_scenario(loaded, realtime_rate)
    built = build_scenario(loaded, meshcat=meshcat, duration=duration, **build_kwargs)
    built.visualizer.StartRecording(True)  # draw each frame now, and keep it
    try:
        log = simulate(built, duration=duration, progress=progress)
    finally:
        built.visualizer.StopRecording()
        built.visualizer.PublishRecording()
    return LiveRun(log, built)


def run_live_files(
    loaded,
    meshcat,
    out: Path,
    duration: Optional[float] = None,
    replay: bool = False,
    quiet: bool = False,
) -> dict:
    """:func:`run_live`, then the files of a plain ``ej-drake run`` (metrics.json,
    run.npz, tracking.png, torques.png; replay.html from the live recording with
    ``replay``) in ``out``. Returns the metrics."""
    from ej_drake.progress import ProgressBar
    from ej_drake.viz.plots import write_run_files
    from ej_drake.viz.replay import save_replay

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    bar = None if quiet else ProgressBar(loaded.name)
    try:
        log = run_live(loaded, meshcat, duration, progress=None if bar is None else bar.update).log
    finally:
        if bar is not None:
            bar.close()
    if replay:
        save_replay(meshcat, out / "replay.html")
    return write_run_files(log, loaded, out)


def serve_until_interrupted(meshcat, stream=None, poll: float = 0.2) -> None:
    """Keep ``meshcat`` serving until Ctrl-C (SIGINT); then return quietly."""
    stream = sys.stderr if stream is None else stream
    print(
        "Meshcat keeps serving (the run replays from the browser's Animation controls); "
        "Ctrl-C to stop",
        file=stream,
        flush=True,
    )
    try:
        while True:
            time.sleep(poll)
    except KeyboardInterrupt:
        print("", file=stream, flush=True)


def end_process_after_session(code: int = 0) -> None:
    """End the process at once with ``code`` after a live session was interrupted
    (stdout and stderr flushed first). Every file of the run is written and closed
    by then; what is skipped is the interpreter's teardown, where Drake's Meshcat
    stops and joins its server thread. (A process still running 30 s after Ctrl-C
    was seen once, in a full test run on a loaded machine, and not reproduced in
    15 repeats; with this exit there is nothing left to wait for.)"""
    import os

    for s in (sys.stdout, sys.stderr):
        try:
            s.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


#: Environment variable that overrides :func:`live_unavailable`: "1" (a browser can
#: reach this machine's Meshcat port, e.g. over an SSH tunnel), "0" (never go live).
LIVE_ENV = "EJ_DRAKE_LIVE"


def live_unavailable(environ=None, platform: Optional[str] = None) -> Optional[str]:
    """Why no browser can watch a live session here, or None if one can.

    A live run paces the simulation to the wall clock for a viewer; where nobody can
    look (continuous integration, a Linux machine without a display) it only costs
    time, so the tutorials skip it with this reason. ``EJ_DRAKE_LIVE=1`` forces a
    live session (a remote Jupyter whose Meshcat port the browser reaches through a
    tunnel), ``EJ_DRAKE_LIVE=0`` forbids one. ``environ`` and ``platform`` default
    to ``os.environ`` and ``sys.platform``."""
    import os

    env = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    force = env.get(LIVE_ENV, "").strip()
    if force == "1":
        return None
    if force == "0":
        return f"{LIVE_ENV}=0"
    if env.get("CI"):
        return "CI is set (no browser to attach)"
    if platform.startswith("linux") and not (env.get("DISPLAY") or env.get("WAYLAND_DISPLAY")):
        return "no display (neither DISPLAY nor WAYLAND_DISPLAY is set)"
    return None


def replay_iframe(replay, height: int = 420):
    """An IPython ``HTML`` object that shows a replay inline: ``replay`` is a
    replay.html path, a :class:`ej_drake.viz.replay.Replay`, or the HTML text
    (``meshcat.StaticHtml()``). The page goes into the iframe's ``srcdoc``, so the
    notebook needs no file server (and keeps working when the file is gone). The
    iframe is wrapped in a ``<div>``: IPython warns about a bare ``<iframe>`` in
    ``HTML`` and suggests ``IFrame``, which needs a URL instead of the page."""
    import html

    from IPython.display import HTML

    if hasattr(replay, "path"):
        replay = replay.path
    text = (
        Path(replay).read_text()
        if isinstance(replay, Path)
        or (isinstance(replay, str) and not replay.lstrip().startswith("<"))
        else str(replay)
    )
    return HTML(
        f'<div><iframe srcdoc="{html.escape(text, quote=True)}" width="100%" '
        f'height="{int(height)}" style="border: 1px solid #ccc"></iframe></div>'
    )
