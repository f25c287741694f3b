"""``ej-drake reproduce``: run the paper experiments and write the report.

Each paper is one entry of :data:`PAPERS` (``name -> (module, function)``); the
function ``run(out: Path, progress=True) -> List[Claim]`` writes its figures into
``DIR/<paper>/``. The module may also define ``replay_specs() -> List[ReplaySpec]``
naming the runs to record as Meshcat replays (``ej_drake.experiments.artifacts``;
without it, :data:`~ej_drake.experiments.artifacts.DEFAULT_REPLAYS`).

For every paper run, ``DIR/<paper>/`` receives its figures, ``claims.json``,
``report.md``, ``replays/*.html``, ``diagrams/*.png|svg|dot`` and
``artifacts.json``; then ``DIR/claims.json`` and ``DIR/report.md`` gather every
paper found in DIR, and the report section of every sweep found below DIR
(``ej-drake sweep FILE --out DIR/sweeps/NAME``, the sweep's default folder under
``results/``). ``--paper all`` also draws every shipped scenario's Diagram
into ``DIR/diagrams/``. ``--paper scenarios`` simulates every shipped scenario
(``DIR/scenarios/<name>/metrics.json``, plots, ``DIR/scenarios/scenarios.json``).

Exit codes: 0 when everything ran (claims that do not hold are reported); 1 with
``--strict`` when a claim of this run does not hold; 3 when an experiment, a
replay or a diagram raised (the others still run; the report shows the error).
"""

from __future__ import annotations

import datetime
import importlib
import json
import sys
import time
import traceback
from pathlib import Path

#: Paper experiments: name -> (module, function). Add a paper with one entry.
PAPERS = {
    "ott": ("ej_drake.experiments.ott", "run_ott"),
    "keppler": ("ej_drake.experiments.keppler", "run_keppler"),
    "giusti": ("ej_drake.experiments.giusti", "run_giusti"),
}

EXIT_STRICT, EXIT_ERROR = 1, 3


def reproduce_scenarios(out: Path) -> dict:
    """Run every shipped scenario; return {name: metrics}."""
    from ej_drake.experiments.run_files import run_one
    from ej_drake.scenario import load_scenario, scenario_files

    out.mkdir(parents=True, exist_ok=True)
    summary = {}
    for path in scenario_files():
        loaded = load_scenario(path)
        summary[loaded.name] = run_one(loaded, out / loaded.name)
    (out / "scenarios.json").write_text(json.dumps(summary, indent=2))
    return summary


def _figures(folder: Path) -> list:
    return sorted(p.name for p in folder.glob("*.png"))


def run_paper(name: str, out: Path, stage=None) -> dict:
    """Run one paper's experiment, its replays and diagram pictures into
    ``out/<name>/``; return what ``artifacts.json`` records. ``stage(what)`` is
    called after each step (the overall progress bar)."""
    from ej_drake.experiments.artifacts import replay_specs_for, write_replay
    from ej_drake.experiments.claims import write_claims
    from ej_drake.progress import ProgressBar

    folder = out / name
    folder.mkdir(parents=True, exist_ok=True)
    info = {"paper": name, "started": datetime.datetime.now().isoformat(timespec="seconds"),
            "claims": 0, "held": 0, "figures": [], "replays": [], "error": "",
            "experiment_s": 0.0, "wall_s": 0.0}
    t0 = time.perf_counter()
    module_name, function = PAPERS[name]
    specs = []
    try:
        module = importlib.import_module(module_name)
        claims = getattr(module, function)(folder, progress=True)
        write_claims(claims, folder)
        info["claims"], info["held"] = len(claims), int(sum(c.holds for c in claims))
        specs = replay_specs_for(name, module)
    except Exception:  # reported, and the other papers still run
        info["error"] += f"experiment {module_name}.{function}:\n{traceback.format_exc()}"
        print(f"ej-drake: {name} experiment failed:\n{traceback.format_exc()}", file=sys.stderr)
    info["experiment_s"] = time.perf_counter() - t0
    info["figures"] = _figures(folder)
    if stage is not None:
        stage(f"{name}: experiment done ({info['experiment_s']:.0f} s)")
    for spec in specs:
        bar = ProgressBar(f"  replay {spec.name}")
        try:
            info["replays"].append(write_replay(spec, folder, progress=bar.update))
        except Exception:
            info["error"] += f"replay {spec.name}:\n{traceback.format_exc()}"
            print(f"ej-drake: replay {spec.name} failed:\n{traceback.format_exc()}",
                  file=sys.stderr)
        bar.close()
        if stage is not None:
            stage(f"{name}: replay {spec.name}")
    info["wall_s"] = time.perf_counter() - t0
    (folder / "artifacts.json").write_text(json.dumps(info, indent=2))
    return info


def count_replays(names) -> int:
    """Number of replays the papers will record (for the progress bar)."""
    from ej_drake.experiments.artifacts import replay_specs_for

    n = 0
    for name in names:
        try:
            n += len(replay_specs_for(name, importlib.import_module(PAPERS[name][0])))
        except Exception:  # the run itself reports the error
            continue
    return n


def reproduce(paper: str = "all", out: Path = Path("results"), strict: bool = False) -> int:
    """Entry point of ``ej-drake reproduce``; returns the exit code. Everything is
    written into a temporary folder and moved into ``out`` at the end
    (:func:`ej_drake.outputs.staged_output`, scope "entries": another paper's folder
    from an earlier run stays, and the report gathers it)."""
    from ej_drake.errors import ScenarioError
    from ej_drake.outputs import staged_output

    if paper != "all" and paper != "scenarios" and paper not in PAPERS:
        raise ScenarioError(f"unknown paper '{paper}'", key="--paper",
                            allowed="all, scenarios, " + ", ".join(PAPERS))
    names = list(PAPERS) if paper == "all" else [paper]
    entries = ["scenarios"] if paper == "scenarios" else [*names, "claims.json", "report.md"]
    with staged_output(out, scope="entries", entries=entries) as tmp:
        code, message = _reproduce_into(tmp, Path(out), paper, names, strict)
    for line in message:
        print(line)
    return code


def _reproduce_into(tmp: Path, out: Path, paper: str, names, strict: bool):
    """Run ``paper`` into ``tmp`` (the report also reads ``out``'s earlier results);
    returns (exit code, lines to print once the results are in ``out``)."""
    from ej_drake.experiments.report import write_report
    from ej_drake.progress import ProgressBar

    t_start = time.perf_counter()
    if paper == "scenarios":
        summary = reproduce_scenarios(tmp / "scenarios")
        lines = [f"{name:32s} max error norm {m['max_error_norm']:.3e} rad"
                 for name, m in summary.items()]
        return 0, lines + [f"results written to {out / 'scenarios'}"]
    total = len(names) + count_replays(names) + (1 if paper == "all" else 0)
    overall = ProgressBar("reproduce", unit="steps", lines=total)
    done = [0]

    def stage(what):
        done[0] += 1
        overall.update(done[0], total, what)

    overall.update(0, total, "starting")
    infos = [run_paper(name, tmp, stage) for name in names]
    errors = [i["paper"] for i in infos if i["error"]]
    extra = []
    if paper == "all":
        from ej_drake.experiments.artifacts import write_scenario_pictures

        try:
            rows = write_scenario_pictures(tmp)
            extra.append("## Scenario diagrams\n\nEvery shipped scenario's Diagram "
                         "(`diagrams/*.yaml`, built by the one builder):\n\n"
                         + "\n".join(f"- [`{r['scenario']}`]({r['png'] or r['dot']}) {r['note']}"
                                     for r in rows))
        except Exception:
            errors.append("scenario diagrams")
            print(f"ej-drake: scenario diagrams failed:\n{traceback.format_exc()}",
                  file=sys.stderr)
        stage("scenario diagrams")
    overall.close()
    wall = time.perf_counter() - t_start
    extra.append(f"## Run time\n\n`ej-drake reproduce --paper {paper}` took {wall:.0f} s "
                 "(wall time, this run).")
    from ej_drake.sweep.report import sweep_sections

    extra += sweep_sections(out)  # the sections of sweeps run into DIR (ej-drake sweep)
    write_report(tmp, list(PAPERS), extra_sections=extra, earlier=out)
    run_claims = sum(i["claims"] for i in infos)
    run_held = sum(i["held"] for i in infos)
    lines = [f"{run_held} of {run_claims} claims of this run hold ({', '.join(names)}); "
             f"{wall:.0f} s; report: {out / 'report.md'}"]
    if errors:
        print(f"ej-drake: errors in {', '.join(errors)} (see {out / 'report.md'})",
              file=sys.stderr)
        return EXIT_ERROR, lines
    if strict and run_held < run_claims:
        return EXIT_STRICT, lines
    return 0, lines
