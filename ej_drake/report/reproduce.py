"""``ej-drake reproduce``: run the paper experiments and write the report.

Each paper is one entry of :data:`PAPERS`, its
:class:`~ej_drake.papers.paper.Paper` (``ej_drake.papers.<paper>.PAPER``): its
``run(out, progress=...)`` writes the figures into ``DIR/<paper>/`` and passes its
messages (the numbers of each step) to ``progress``; its ``replays()`` name the runs
recorded as Meshcat replays; its title, set-up (``model``) and summary head its
section of the report.

The console shows one progress bar weighted by the expected time of each stage
(:data:`EXPECTED_S`) and one line per finished paper. With ``jobs`` > 1 (``ej-drake
reproduce --jobs N``; the command's default is the machine's cores, up to one per
paper) the papers run in that many worker processes at once (each paper's results
are the same as in a run alone: the papers share nothing), their stages advancing
the one bar side by side. For every paper run,
``DIR/<paper>/`` receives its figures, ``claims.json``, ``report.md``,
``log.txt`` (the experiment's messages, warnings and Drake's log),
``replays/*.html``, ``wiring/*.png|svg|dot`` and ``artifacts.json``; then
``DIR/claims.json`` and ``DIR/report.md`` gather every paper found in DIR, and the
report section of every sweep found below DIR (``ej-drake sweep FILE --out
DIR/sweeps/NAME``, the sweep's default folder under ``results/``). ``--paper all``
also draws every shipped scenario's Diagram into ``DIR/wiring/``. ``--paper
scenarios`` simulates every shipped scenario (``DIR/scenarios/<name>/metrics.json``,
plots, ``DIR/scenarios/scenarios.json``).

Exit codes: 0 when everything ran (claims that do not hold are reported); 1 with
``--strict`` when a claim of this run does not hold; 3 when an experiment, a
replay or a diagram raised (the others still run; the report shows the error).
"""

from __future__ import annotations

import datetime
import json
import sys
import time
import traceback
from pathlib import Path
from typing import Dict

from ej_drake.papers import giusti, keppler, ott
from ej_drake.papers.paper import Paper

#: The papers, by name: one Paper each. Add a paper with one entry.
PAPERS: Dict[str, Paper] = {p.name: p for p in (ott.PAPER, keppler.PAPER, giusti.PAPER)}

EXIT_STRICT, EXIT_ERROR = 1, 3


def reproduce_scenarios(out: Path) -> dict:
    """Run every shipped scenario; return {name: metrics}."""
    from ej_drake.report.run_files import run_one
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


#: Typical wall times (s) of the stages of ``ej-drake reproduce --paper all``, measured
#: on a 2-core machine; they only weigh the overall progress bar. A paper's time from
#: an earlier run in the same output folder (its ``artifacts.json``) replaces them.
EXPECTED_S = {"ott": 26.0, "keppler": 43.0, "giusti": 48.0}
#: An unknown paper's experiment, one replay (simulation, HTML, diagram), the diagrams
#: of every shipped scenario (``--paper all``).
DEFAULT_EXPERIMENT_S, REPLAY_S, SCENARIO_DIAGRAMS_S = 30.0, 1.5, 10.0
LOG = "log.txt"


class Overall:
    """The overall progress bar of ``ej-drake reproduce``, weighted by the expected
    wall time of each stage (``stages``: name -> seconds, in running order). Inside a
    stage, :meth:`tick` advances with the time spent (up to 95 % of the stage's
    weight until it ends) and :meth:`within` with a known fraction (a replay).
    Several stages may run at once (papers in worker processes): each method takes
    the stage it is about (``stage``; by default the last one started)."""

    def __init__(self, stages: dict, stream=None):
        from ej_drake.progress import ProgressBar

        self.stages = dict(stages)
        self.total = float(sum(self.stages.values())) or 1.0
        self.done = 0.0
        self.current = None
        self._running = {}  # stage -> [started, fraction, what]
        self.bar = ProgressBar("reproduce", unit="expected s", lines=10, stream=stream)
        self.bar.update(0.0, self.total, "starting")

    def start(self, stage: str, what: str = "") -> None:
        self.current = stage
        self._running[stage] = [time.perf_counter(), 0.0, what or stage]
        self.within(0.0, stage=stage)

    def within(self, fraction: float, what: str = "", stage: str = None) -> None:
        stage = self.current if stage is None else stage
        if stage in self._running:
            run = self._running[stage]
            run[1] = min(max(fraction, 0.0), 1.0)
            if what:
                run[2] = what
        self._draw(what)

    def _draw(self, what: str = "") -> None:
        shown = self.done + sum(self.stages.get(k, 0.0) * r[1] for k, r in self._running.items())
        label = " | ".join(r[2] for r in self._running.values()) or (what or "")
        self.bar.update(shown, self.total, label)

    def tick(self, what: str = "", stage: str = None) -> None:
        stage = self.current if stage is None else stage
        w = self.stages.get(stage, 0.0)
        run = self._running.get(stage)
        if run is None:
            return
        self.within(
            min((time.perf_counter() - run[0]) / w, 0.95) if w > 0 else 0.0, what, stage=stage
        )

    def finish(self, stage: str = None) -> None:
        stage = self.current if stage is None else stage
        if stage in self._running:
            del self._running[stage]
            self.done += self.stages.get(stage, 0.0)
        if stage == self.current:
            self.current = next(reversed(self._running), None) if self._running else None
        self._draw()

    def message(self, line: str, stream=None) -> None:
        """One line above the bar (stdout unless ``stream``)."""
        self.bar.message(line, stream)

    def close(self) -> None:
        self.bar.update(self.total, self.total, "done")
        self.bar.close()


class _QueueOverall:
    """What a worker process's :func:`run_paper` sees as ``overall``: every call goes
    to the parent's :class:`Overall` through ``queue`` as (method, stage, args)."""

    def __init__(self, queue):
        self.queue, self.current = queue, None

    def start(self, stage: str, what: str = "") -> None:
        self.current = stage
        self.queue.put(("start", stage, (what,)))

    def within(self, fraction: float, what: str = "") -> None:
        self.queue.put(("within", self.current, (float(fraction), what)))

    def tick(self, what: str = "") -> None:
        self.queue.put(("tick", self.current, (what,)))

    def finish(self) -> None:
        self.queue.put(("finish", self.current, ()))

    def message(self, line: str, stream=None) -> None:
        self.queue.put(("message", None, (line, stream is sys.stderr)))


_WORKER_QUEUE = None


def _init_worker(queue) -> None:
    global _WORKER_QUEUE
    _WORKER_QUEUE = queue


def _paper_in_worker(name: str, out: str, entry) -> dict:
    """One paper in a worker process (:func:`run_papers_parallel`)."""
    return run_paper(name, Path(out), _QueueOverall(_WORKER_QUEUE), entry=entry)


def _apply(overall: Overall, item) -> None:
    method, stage, args = item
    if method == "message":
        line, to_stderr = args
        overall.message(line, sys.stderr if to_stderr else None)
    elif method == "start":
        overall.start(stage, *args)
    else:
        getattr(overall, method)(*args, stage=stage)


def run_papers_parallel(names, out: Path, overall: Overall, jobs: int) -> list:
    """Run the papers ``names`` in ``jobs`` worker processes (spawned: a fresh
    interpreter each, nothing shared) into ``out``; their progress reaches
    ``overall``. Returns their infos in the order of ``names``; a worker that dies
    is reported as that paper's error, the others still run."""
    import multiprocessing
    import queue as queue_module
    from concurrent.futures import ProcessPoolExecutor

    from ej_drake.outputs import children_ignore_sigint, disk_full

    ctx = multiprocessing.get_context("spawn")
    q = ctx.Queue()
    infos = {}
    # One process per paper (max_tasks_per_child=1): a worker that finished its
    # paper never takes another (under load one worker could otherwise run both).
    pool = ProcessPoolExecutor(
        max_workers=jobs,
        mp_context=ctx,
        initializer=_init_worker,
        initargs=(q,),
        max_tasks_per_child=1,
    )
    try:
        with children_ignore_sigint():  # the pool starts its processes on submit
            futures = {
                pool.submit(_paper_in_worker, name, str(out), PAPERS[name]): name for name in names
            }
        pending = set(futures)
        while pending:
            try:
                _apply(overall, q.get(timeout=0.25))
            except queue_module.Empty:
                for stage in list(overall._running):
                    overall.tick(stage=stage)
            for f in [f for f in pending if f.done()]:
                pending.discard(f)
                name = futures[f]
                try:
                    infos[name] = f.result()
                except Exception as err:  # the worker died (its own errors are in the info)
                    if disk_full(err) is not None:
                        raise  # the disk is full: the whole run stops, naming the path
                    infos[name] = {
                        "paper": name,
                        "claims": 0,
                        "held": 0,
                        "figures": [],
                        "replays": [],
                        "experiment_s": 0.0,
                        "wall_s": 0.0,
                        "warnings": 0,
                        "error": "worker process:\n" + traceback.format_exc(),
                    }
                    _error(overall, f"ej-drake: {name} failed:\n{traceback.format_exc()}")
        while True:  # what the workers sent last
            try:
                _apply(overall, q.get(timeout=0.1))
            except queue_module.Empty:
                break
    except BaseException:  # Ctrl-C, SIGTERM (or an error here): stop the workers
        _end_workers(pool)
        raise
    pool.shutdown(wait=True)
    return [infos[name] for name in names]


#: Seconds a terminated worker process gets to exit before it is killed.
END_WORKER_S = 5.0


def _end_workers(pool) -> None:
    """Terminate the pool's worker processes and wait until they are gone (killed
    after :data:`END_WORKER_S`), so none writes into the output after we return and
    none outlives the command; signals wait meanwhile."""
    from ej_drake.outputs import signals_deferred

    with signals_deferred():
        processes = list((getattr(pool, "_processes", None) or {}).values())
        for process in processes:
            process.terminate()
        deadline = time.monotonic() + END_WORKER_S
        for process in processes:
            process.join(max(0.0, deadline - time.monotonic()))
            if process.is_alive():
                process.kill()
                process.join(1.0)
        pool.shutdown(wait=False, cancel_futures=True)


class _PaperLog:
    """``<paper>/log.txt``: the experiment's messages, Python warnings and Drake's log
    records, each with the seconds since the paper started (kept off the console)."""

    def __init__(self, path: Path):
        import logging

        self.file = open(path, "w", encoding="utf-8")
        self.t0 = time.perf_counter()
        self.warnings = 0
        log = self

        class Handler(logging.Handler):
            def emit(self, record):
                if record.levelno >= logging.WARNING:
                    log.warnings += 1
                log.write(f"drake {record.levelname.lower()}: {record.getMessage()}")

        self._drake = logging.getLogger("drake")
        self._handler = Handler()
        self._propagate = self._drake.propagate

    def write(self, message: str) -> None:
        self.file.write(f"[{time.perf_counter() - self.t0:7.1f} s] {message}\n")
        self.file.flush()

    def showwarning(self, message, category, filename, lineno, file=None, line=None):
        self.warnings += 1
        self.write(f"{category.__name__}: {message} ({filename}:{lineno})")

    def __enter__(self):
        import warnings

        self._catch = warnings.catch_warnings()
        self._catch.__enter__()
        warnings.showwarning = self.showwarning
        self._drake.addHandler(self._handler)
        self._drake.propagate = False
        return self

    def __exit__(self, *exc):
        self._drake.removeHandler(self._handler)
        self._drake.propagate = self._propagate
        self._catch.__exit__(*exc)
        self.file.close()
        return False


def run_paper(name: str, out: Path, overall: "Overall" = None, entry=None) -> dict:
    """Run one paper's experiment, its replays and diagram pictures into
    ``out/<name>/``; return what ``artifacts.json`` records. The experiment's
    messages, warnings and Drake's log go to ``out/<name>/log.txt``; ``overall``
    (the progress bar) advances through the stages ``name`` and ``name: replay
    <spec>`` and gets one line when the paper is done. ``entry``: its Paper, by
    default ``PAPERS[name]``."""
    from ej_drake.outputs import disk_full
    from ej_drake.papers.claims import write_claims
    from ej_drake.report.artifacts import write_replay

    folder = out / name
    folder.mkdir(parents=True, exist_ok=True)
    info = {
        "paper": name,
        "started": datetime.datetime.now().isoformat(timespec="seconds"),
        "claims": 0,
        "held": 0,
        "figures": [],
        "replays": [],
        "error": "",
        "experiment_s": 0.0,
        "wall_s": 0.0,
        "title": name,
        "model": "",
        "summary": "",
        "log": LOG,
        "warnings": 0,
    }
    t0 = time.perf_counter()
    paper = entry if entry is not None else PAPERS[name]
    specs = []
    with _PaperLog(folder / LOG) as log:

        def progress(message: str) -> None:
            log.write(message)
            if overall is not None:
                overall.tick()

        if overall is not None:
            overall.start(name, f"{name}: experiment")
        try:
            claims = paper.run(folder, progress=progress)
            info.update(title=paper.title, model=paper.model, summary=paper.summary_of(claims))
            write_claims(claims, folder, summary=info["summary"], model=info["model"])
            info["claims"], info["held"] = len(claims), int(sum(c.holds for c in claims))
            specs = list(paper.replays())
        except Exception as err:  # reported, and the other papers still run
            if disk_full(err) is not None:
                raise  # the disk is full: the whole run stops, naming the path
            where = f"{paper.run.__module__}.{paper.run.__qualname__}"
            info["error"] += f"experiment {where}:\n{traceback.format_exc()}"
            log.write(info["error"])
            _error(overall, f"ej-drake: {name} experiment failed:\n{traceback.format_exc()}")
        info["experiment_s"] = time.perf_counter() - t0
        info["figures"] = _figures(folder)
        log.write(f"{name}: experiment done in {info['experiment_s']:.1f} s")
        if overall is not None:
            overall.finish()
        for spec in specs:
            stage = f"{name}: replay {spec.name}"
            if overall is not None:
                overall.start(stage)
            try:
                info["replays"].append(
                    write_replay(
                        spec,
                        folder,
                        progress=None
                        if overall is None
                        else (lambda t, T: overall.within(t / T if T > 0 else 1.0)),
                    )
                )
                log.write(f"{stage}: {info['replays'][-1]['wall_s']:.1f} s")
            except Exception as err:
                if disk_full(err) is not None:
                    raise
                info["error"] += f"replay {spec.name}:\n{traceback.format_exc()}"
                log.write(f"{stage} failed:\n{traceback.format_exc()}")
                _error(overall, f"ej-drake: replay {spec.name} failed:\n{traceback.format_exc()}")
            if overall is not None:
                overall.finish()
        info["warnings"] = log.warnings
    info["wall_s"] = time.perf_counter() - t0
    (folder / "artifacts.json").write_text(json.dumps(info, indent=2))
    if overall is not None:
        overall.message(_done_line(info))
    return info


def _error(overall, text: str) -> None:
    """An error on stderr (above the progress bar, if there is one)."""
    if overall is None:
        print(text.rstrip(), file=sys.stderr)
    else:
        overall.message(text.rstrip(), stream=sys.stderr)


def _done_line(info: dict) -> str:
    """The console line of a finished paper."""
    name = info["paper"]
    n = len(info["replays"])
    times = (
        f"experiment {info['experiment_s']:.0f} s, {n} replay{'s' if n != 1 else ''} "
        f"{info['wall_s'] - info['experiment_s']:.0f} s"
    )
    extra = f"; {info['warnings']} warning(s) in {name}/{LOG}" if info["warnings"] else ""
    if info["error"] and not info["claims"]:
        return f"{name}: experiment failed ({times}; see report.md){extra}"
    error = "; errors, see report.md" if info["error"] else ""
    return f"{name}: {info['held']} of {info['claims']} claims hold ({times}{error}{extra})"


def _replay_names(names) -> dict:
    """paper -> the names of the replays it will record."""
    out = {}
    for name in names:
        try:
            specs = list(PAPERS[name].replays())
        except Exception:  # the run itself reports the error
            specs = []
        out[name] = [s.name for s in specs]
    return out


def expected_stages(names, out: Path, diagrams: bool) -> dict:
    """Stage name -> expected wall time (s), in running order: each paper's
    experiment and replays (:data:`EXPECTED_S`, or the earlier run's times in
    ``out/<paper>/artifacts.json``), then the scenario diagrams."""
    stages = {}
    for name, replays in _replay_names(names).items():
        earlier = {}
        try:
            earlier = json.loads((Path(out) / name / "artifacts.json").read_text())
        except (OSError, ValueError):
            pass
        ran = earlier.get("experiment_s") if not earlier.get("error") else None
        stages[name] = float(ran) if ran else EXPECTED_S.get(name, DEFAULT_EXPERIMENT_S)
        walls = {r.get("name"): r.get("wall_s") for r in earlier.get("replays", [])}
        for r in replays:
            stages[f"{name}: replay {r}"] = float(walls.get(r) or REPLAY_S)
    if diagrams:
        stages["scenario diagrams"] = SCENARIO_DIAGRAMS_S
    return stages


def reproduce(
    paper: str = "all", out: Path = Path("results"), strict: bool = False, jobs: int = 1
) -> int:
    """Entry point of ``ej-drake reproduce``; returns the exit code. Everything is
    written into a temporary folder and moved into ``out`` at the end
    (:func:`ej_drake.outputs.staged_output`, scope "entries": another paper's folder
    from an earlier run stays, and the report gathers it)."""
    from ej_drake.errors import ScenarioError
    from ej_drake.outputs import staged_output

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ScenarioError(
            f"got {jobs!r}", key="--jobs", allowed="a whole number >= 1 (worker processes)"
        )
    if paper != "all" and paper != "scenarios" and paper not in PAPERS:
        raise ScenarioError(
            f"unknown paper '{paper}'",
            key="--paper",
            allowed="all, scenarios, " + ", ".join(PAPERS),
        )
    names = list(PAPERS) if paper == "all" else [paper]
    entries = ["scenarios"] if paper == "scenarios" else [*names, "claims.json", "report.md"]
    with staged_output(out, scope="entries", entries=entries) as tmp:
        code, message = _reproduce_into(tmp, Path(out), paper, names, strict, jobs)
    for line in message:
        print(line)
    return code


def _reproduce_into(tmp: Path, out: Path, paper: str, names, strict: bool, jobs: int = 1):
    """Run ``paper`` into ``tmp`` (the report also reads ``out``'s earlier results);
    returns (exit code, lines to print once the results are in ``out``)."""
    from ej_drake.report.assemble import write_report

    t_start = time.perf_counter()
    if paper == "scenarios":
        summary = reproduce_scenarios(tmp / "scenarios")
        lines = [
            f"{name:32s} max error norm {m['max_error_norm']:.3e} rad"
            for name, m in summary.items()
        ]
        return 0, lines + [f"results written to {out / 'scenarios'}"]
    overall = Overall(expected_stages(names, out, paper == "all"))
    if jobs > 1 and len(names) > 1:
        infos = run_papers_parallel(names, tmp, overall, min(jobs, len(names)))
    else:
        infos = [run_paper(name, tmp, overall) for name in names]
    errors = [i["paper"] for i in infos if i["error"]]
    extra = []
    if paper == "all":
        from ej_drake.report.artifacts import write_scenario_pictures

        overall.start("scenario diagrams")
        try:
            rows = write_scenario_pictures(tmp)
            notes = sorted({r["note"] for r in rows if r["note"]})
            extra.append(
                "## Scenario diagrams\n\nEvery shipped scenario's Diagram "
                "(`diagrams/*.yaml`, built by the one builder): "
                + ", ".join(f"[{r['scenario']}]({r['png'] or r['dot']})" for r in rows)
                + "."
                + "".join(f" {n}" for n in notes)
            )
        except Exception as err:
            from ej_drake.outputs import disk_full

            if disk_full(err) is not None:
                raise
            errors.append("scenario diagrams")
            _error(overall, f"ej-drake: scenario diagrams failed:\n{traceback.format_exc()}")
        overall.finish()
    overall.close()
    wall = time.perf_counter() - t_start
    extra.append(
        f"## Run time\n\n`ej-drake reproduce --paper {paper}` took {wall:.0f} s "
        f"(wall time, this run; {min(jobs, len(names))} worker process"
        f"{'es' if min(jobs, len(names)) > 1 else ''})."
    )
    from ej_drake.sweep.report import sweep_sections

    extra += sweep_sections(out)  # the sections of sweeps run into DIR (ej-drake sweep)
    write_report(tmp, list(PAPERS), extra_sections=extra, earlier=out)
    run_claims = sum(i["claims"] for i in infos)
    run_held = sum(i["held"] for i in infos)
    lines = [
        f"{run_held} of {run_claims} claims of this run hold ({', '.join(names)}); "
        f"{wall:.0f} s; report: {out / 'report.md'}"
    ]
    if errors:
        print(f"ej-drake: errors in {', '.join(errors)} (see {out / 'report.md'})", file=sys.stderr)
        return EXIT_ERROR, lines
    if strict and run_held < run_claims:
        return EXIT_STRICT, lines
    return 0, lines
