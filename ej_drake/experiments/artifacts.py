"""What ``ej-drake reproduce`` writes besides claims: replays and diagram pictures.

A paper's experiment module names the runs worth watching by defining

    def replay_specs() -> List[ReplaySpec]: ...

(see ``ej_drake.experiments.ott``). A module without that hook gets
:data:`DEFAULT_REPLAYS` ``[paper]``. Each spec is simulated once more (short
horizons; the claims never depend on it) into ``DIR/<paper>/replays/<name>.html``,
and the Diagram it built is drawn into ``DIR/<paper>/diagrams/<name>.png`` (plus
``_full.svg`` and ``.dot``). :func:`write_scenario_pictures` draws every shipped
scenario's Diagram into ``DIR/diagrams/``.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Callable, Dict, List, Optional


@dataclasses.dataclass
class ReplaySpec:
    """One replay of a paper experiment.

    name: file stem of the replay and diagram picture; scenario: a shipped
    scenario's name (``diagrams/<scenario>.yaml``); duration: simulated time (s,
    None = the scenario's); exaggerate: factor on passive-joint positions in the
    drawing only (Ott's 5 mrad base deflection); overrides: Scenario fields
    changed before building, as keywords of
    :func:`ej_drake.scenario.changes.with_changes` (e.g. ``{"initial_offset": [...]}``,
    ``{"simulator__accuracy": 1e-6}``);
    add_environment / extra: as for ``build_scenario`` (an impacting body, a
    disturbance); camera: ``(position, target)`` in world coordinates (m);
    caption: one line for the report.
    """

    name: str
    scenario: str
    duration: Optional[float] = None
    exaggerate: float = 1.0
    overrides: Dict[str, object] = dataclasses.field(default_factory=dict)
    add_environment: Optional[Callable] = None
    extra: Optional[Callable] = None
    camera: Optional[tuple] = None
    caption: str = ""


def _keppler_defaults() -> List[ReplaySpec]:
    """Keppler's Fig. 4 tracking run and the Fig. 5 impact (the 3 kg rope pendulum
    swinging into the hand), from the Keppler experiment's own impact set-up
    (:mod:`ej_drake.experiments.keppler_setup`).
    Stand-in until keppler.py defines ``replay_specs()``; if its impact helpers
    change, only the tracking replay is made (and the report says so)."""
    from ej_drake.experiments import keppler_setup as keppler

    specs = [
        ReplaySpec(
            "keppler_tracking",
            "keppler_tracking",
            caption="Keppler Fig. 4 run: septic tracking, modal damping",
        )
    ]
    try:
        from ej_drake.controllers.model import ControllerModel

        hand = keppler.hand_position(ControllerModel.from_robot("hand_arm"))
        env = keppler.impact_environment(keppler.impact_geometry(hand))
        hold = keppler.hold_traj()
    except (AttributeError, TypeError) as err:
        specs[0].caption += f" (no impact replay: {err})"
        return specs
    specs.append(
        ReplaySpec(
            "keppler_impact",
            "keppler_hold",
            duration=2.0,
            overrides={"trajectory": hold, "initial_offset": []},
            add_environment=env,
            camera=([hand[0] + 0.9, hand[1] - 0.9, hand[2] + 0.3], list(hand)),
            caption="Keppler Fig. 5: 3 kg rope pendulum hits the hand while the arm holds",
        )
    )
    return specs


#: Camera (position, target; world, m) of Giusti's replays: 1 m from the middle of
#: the left arm's workspace, in front of and left of the torso, so the arm (on the
#: torso's +y side) is never behind it and its whole motion fills the frame.
GIUSTI_CAMERA = ([0.48, 0.88, 0.17], [-0.12, 0.12, -0.08])


def _giusti_defaults() -> List[ReplaySpec]:
    return [
        ReplaySpec(
            "giusti_fast_fwd_idpb",
            "giusti_fast_fwd_idpb",
            duration=4.0,
            camera=GIUSTI_CAMERA,
            caption="Giusti Table IV fast trajectory, fwd-ID/PB (first 4 s)",
        )
    ]


#: Replays of papers whose experiment module has no ``replay_specs`` hook (yet).
DEFAULT_REPLAYS: Dict[str, Callable[[], List[ReplaySpec]]] = {
    "keppler": _keppler_defaults,
    "giusti": _giusti_defaults,
}


def replay_specs_for(paper: str, module) -> List[ReplaySpec]:
    """The module's ``replay_specs()``, else :data:`DEFAULT_REPLAYS` (may be empty)."""
    hook = getattr(module, "replay_specs", None)
    if hook is not None:
        return list(hook())
    default = DEFAULT_REPLAYS.get(paper)
    return list(default()) if default is not None else []


def _loaded(spec: ReplaySpec):
    """The spec's shipped scenario with its ``overrides`` (``with_changes`` keywords)."""
    from ej_drake.scenario.changes import with_changes

    return with_changes(spec.scenario, **spec.overrides)


def write_replay(
    spec: ReplaySpec, out: Path, progress: Optional[Callable[[float, float], None]] = None
) -> dict:
    """Record one replay into ``out/replays/`` and draw its diagram into
    ``out/diagrams/``; return a summary (paths relative to ``out``, size, times).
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
        add_environment=spec.add_environment,
        extra=spec.extra,
        progress=progress,
        camera=spec.camera,
    )
    wall = time.perf_counter() - t0
    pic = save_diagram_picture(replay.built.diagram, out / "diagrams" / spec.name)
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
    ``out/diagrams/<scenario>.png`` (and ``.dot``); return one entry per file."""
    from ej_drake.scenario import build_scenario, load_scenario, scenario_files
    from ej_drake.viz.diagram_graph import save_diagram_picture

    out = Path(out)
    rows = []
    for path in scenario_files():
        loaded = load_scenario(path)
        pic = save_diagram_picture(
            build_scenario(loaded).diagram, out / "diagrams" / loaded.name, full_svg=False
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
