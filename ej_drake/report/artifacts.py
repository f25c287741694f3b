"""What ``ej-drake reproduce`` writes besides claims: replays and diagram pictures.

A paper names the runs worth watching in its description
(:attr:`ej_drake.papers.paper.Paper.replays`, a list of
:class:`~ej_drake.papers.paper.ReplaySpec`). Each spec is simulated once more (short
horizons; the claims never depend on it) into ``DIR/<paper>/replays/<name>.html``,
and the Diagram it built is drawn into ``DIR/<paper>/wiring/<name>.png`` (plus
``_full.svg`` and ``.dot``). :func:`write_scenario_pictures` draws every shipped
scenario's Diagram into ``DIR/wiring/``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, List, Optional

from ej_drake.papers.paper import ReplaySpec


def _loaded(spec: ReplaySpec):
    """The spec's shipped scenario with its ``overrides`` (``with_changes`` keywords)."""
    from ej_drake.scenario.changes import with_changes

    return with_changes(spec.scenario, **spec.overrides)


def write_replay(
    spec: ReplaySpec, out: Path, progress: Optional[Callable[[float, float], None]] = None
) -> dict:
    """Record one replay into ``out/replays/`` and draw its diagram into
    ``out/wiring/``; return a summary (paths relative to ``out``, size, times).
    ``progress(t, T)`` is called during the simulation."""
    from ej_drake.viz.diagram_graph import save_diagram_picture
    from ej_drake.viz.replay import record_replay

    out = Path(out)
    t0 = time.perf_counter()
    suffix = "" if spec.exaggerate == 1.0 else f"_x{spec.exaggerate:g}"
    replay = record_replay(
        _loaded(spec),
        out / "replays" / f"{spec.name}{suffix}.html",
        duration=spec.duration,
        exaggerate=spec.exaggerate,
        progress=progress,
        camera=spec.camera,
    )
    wall = time.perf_counter() - t0
    pic = save_diagram_picture(replay.built.diagram, out / "wiring" / spec.name)
    return {
        "name": spec.name,
        "scenario": spec.scenario,
        "caption": spec.caption,
        "replay": str(replay.path.relative_to(out)),
        "replay_bytes": replay.size_bytes,
        "simulated_s": float(replay.log.t[-1] - replay.log.t[0]),
        "exaggerate": spec.exaggerate,
        "exaggerated_joints": list(replay.passive_joints),
        "wall_s": wall,
        "diagram_png": None if pic.png is None else str(pic.png.relative_to(out)),
        "diagram_svg": None if pic.svg is None else str(pic.svg.relative_to(out)),
        "diagram_dot": str(pic.dot.relative_to(out)),
        "diagram_note": pic.note,
    }


def write_scenario_pictures(out: Path) -> List[dict]:
    """Draw the Diagram of every shipped scenario (built, not simulated) into
    ``out/wiring/<scenario>.png`` (and ``.dot``); return one entry per file. The
    modular diagram (one box per part; ``control_stack: modular``), which is what a
    picture is for: the fused stack is one box."""
    from ej_drake.scenario import build_scenario, load_scenario, scenario_files
    from ej_drake.scenario.changes import with_changes
    from ej_drake.viz.diagram_graph import save_diagram_picture

    out = Path(out)
    rows = []
    for path in scenario_files():
        loaded = with_changes(load_scenario(path), control_stack="modular")
        pic = save_diagram_picture(
            build_scenario(loaded).diagram, out / "wiring" / loaded.name, full_svg=False
        )
        rows.append(
            {
                "scenario": loaded.name,
                "png": None if pic.png is None else str(pic.png.relative_to(out)),
                "dot": str(pic.dot.relative_to(out)),
                "note": pic.note,
            }
        )
    return rows
