"""The ``ej-drake`` command.

    ej-drake list                         scenarios with one-line descriptions
    ej-drake run FILE [--duration T] [--out DIR] [--replay] [--exaggerate F]
    ej-drake reproduce [--paper P] [--out DIR] [--strict] [--jobs N]
    ej-drake check FILE [--out DIR] [--no-audit] [--strict]   stability, passivity, energy
    ej-drake sweep FILE [--out DIR] [--scheduler ADDRESS | --workers N] [--full]

Bad input (a missing file, a bad key, a wrong gain length, an --out that cannot be
written) and a diverged run exit with code 2 and one line on stderr,
``ej-drake: error: FILE: KEY: what is wrong (what is allowed)``; an unexpected
internal error exits with code 3 and one line, its traceback in a log file (the
output folder's FAILED file). Results are written into a temporary folder and moved
into --out when the command has finished (ej_drake.outputs). Ctrl-C (exit 130) and
SIGTERM (exit 143) stop every command the same way and mark its unfinished output
with FAILED; a full disk is one line naming the path, exit 2 (docs/reliability.md).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


class UserError(Exception):
    """Bad input from the user: reported as one line, exit code 2."""


#: Exit codes: bad input or a diverged run (or a full disk); an unexpected internal
#: error; interrupted by SIGINT (Ctrl-C) or by SIGTERM (128 + the signal's number).
EXIT_BAD_INPUT, EXIT_INTERNAL = 2, 3
EXIT_SIGINT, EXIT_SIGTERM = 130, 143


def _load(file: str):
    from ej_drake.scenario import load_scenario

    return load_scenario(file)


def _keep_diverged_log(err):
    """Files to leave next to FAILED: a diverged run's log up to its last good sample."""
    from ej_drake.errors import SimulationDiverged

    if isinstance(err, SimulationDiverged) and err.log is not None and len(err.log.t):
        return {"diverged_log.npz": err.log.save_npz}
    return {}


def _positive_option(value, loaded, option, low=0.0, strict=True, allowed=None):
    """A numeric command-line option checked like a scenario number (NaN fails)."""
    import math

    from ej_drake.errors import ScenarioError

    ok = math.isfinite(value) and (value > low if strict else value >= low)
    if not ok:
        raise ScenarioError(
            f"got {value!r}",
            file=loaded.path or loaded.name,
            key=option,
            allowed=allowed or f"finite and {'>' if strict else '>='} {low:g}",
        )


def cmd_list(args) -> int:
    from ej_drake.scenario import load_scenario, scenario_files

    for path in scenario_files(include_negative=args.all):
        try:
            desc = load_scenario(path).scenario.description
        except Exception as err:  # a broken shipped file should still be listed
            desc = f"(cannot load: {err})"
        rel = path.parent.name + "/" + path.name if path.parent.name == "negative" else path.name
        print(f"{rel:40s} {desc}")
    return 0


def cmd_run(args) -> int:
    from ej_drake.outputs import staged_output
    from ej_drake.scenario.schema import check_duration

    loaded = _load(args.file)
    if args.duration is not None:
        check_duration(args.duration, loaded.scenario.log_period, loaded.path, key="--duration")
    out = Path(args.out) if args.out else Path("results") / loaded.name
    if args.exaggerate is not None:
        _positive_option(args.exaggerate, loaded, "--exaggerate", low=1.0, strict=False)
    live = None  # `meshcat: true`: a live Meshcat session (ej_drake.viz.live)
    if loaded.scenario.meshcat:
        if args.exaggerate is not None:
            from ej_drake.errors import ScenarioError

            raise ScenarioError(
                "is true, and --exaggerate draws an offline replay only",
                file=loaded.path or loaded.name,
                key="meshcat",
                allowed="meshcat: false with --exaggerate; the live "
                "session draws the simulated motion",
            )
        from ej_drake.outputs import check_output_dir
        from ej_drake.viz import live as live_viz

        check_output_dir(out)  # before the URL is printed
        live = live_viz.start_live_meshcat()
    from ej_drake.report.run_files import run_one

    with staged_output(out, keep=_keep_diverged_log) as tmp:
        if live is None:
            metrics = run_one(
                loaded,
                tmp,
                duration=args.duration,
                replay=args.replay or args.exaggerate is not None,
                exaggerate=1.0 if args.exaggerate is None else args.exaggerate,
            )
        else:
            metrics = live_viz.run_live_files(
                loaded, live, tmp, duration=args.duration, replay=args.replay
            )
    print(
        f"{loaded.name}: max error norm {metrics['max_error_norm']:.3e} rad, "
        f"wall {metrics['wall_time']:.1f} s -> {out}",
        flush=True,
    )
    if live is not None:
        live_viz.serve_until_interrupted(live)  # Ctrl-C after a finished run: exit 0
        live_viz.end_process_after_session(0)
    return 0


def default_jobs() -> int:
    """``ej-drake reproduce``'s default --jobs: the cores this process may use, at
    most one per paper."""
    import os

    from ej_drake.papers import NAMES

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(cores or 1, len(NAMES)))


def cmd_reproduce(args) -> int:
    from ej_drake.report.reproduce import reproduce

    return reproduce(paper=args.paper, out=Path(args.out), strict=args.strict, jobs=args.jobs)


def cmd_check(args) -> int:
    from ej_drake.analysis.check import TABLE_HEADER, check_scenario, table_row, write_check
    from ej_drake.outputs import staged_output

    loaded = _load(args.file)
    _positive_option(args.tolerance, loaded, "--tolerance")
    out = Path(args.out) if args.out else Path("results") / "check" / loaded.name
    with staged_output(out, keep=_keep_diverged_log) as tmp:
        result = check_scenario(loaded, tol=args.tolerance, audit=not args.no_audit)
        write_check(result, tmp)
    print(TABLE_HEADER)
    print(table_row(result))
    for note in result["notes"]:
        print(f"note: {note}")
    print(f"-> {out / 'check.json'}, {out / 'check.md'}")
    return 1 if (args.strict and not result["passed"]) else 0


def _metrics_help() -> str:
    from ej_drake.sweep.metrics import METRICS

    return "metrics a sweep file can name:\n" + "\n".join(
        f"  {name:22s} {m.description}" + (f" ({m.unit})" if m.unit else "")
        for name, m in METRICS.items()
    )


def cmd_sweep(args) -> int:
    from ej_drake.sweep.driver import run_sweep
    from ej_drake.sweep.load import load_sweep

    if args.workers is not None and args.scheduler:
        raise UserError("give --workers (a local cluster) or --scheduler (yours), not both")
    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers must be >= 1, got {args.workers}")
    from ej_drake.errors import located
    from ej_drake.outputs import check_output_dir

    try:
        loaded = load_sweep(args.file, full=args.full)
    except (ValueError, FileNotFoundError) as err:
        raise located(err, args.file) from err
    out = (
        Path(args.out)
        if args.out
        else (Path("results") / "sweeps" / (loaded.name + ("_full" if args.full else "")))
    )
    # A sweep writes its table as it goes (an interrupted sweep resumes from it), so
    # it is not staged; its folder is checked before any point runs. SIGTERM, like
    # Ctrl-C, raises in here (main), so the cluster is closed.
    check_output_dir(out)
    try:
        info = run_sweep(
            loaded, out, scheduler=args.scheduler, workers=args.workers, progress=not args.quiet
        )
    except ConnectionError as err:
        raise UserError(str(err)) from None
    print(
        f"{loaded.name}: {info['points']} points ({info['computed']} computed, "
        f"{info['reused']} reused; {info['failed']} failed, {info['diverged']} diverged) "
        f"in {info['wall_s']:.0f} s -> {out / 'table.parquet'}, {out / 'section.md'}"
    )
    return 0


def _drake_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("drake")
    except PackageNotFoundError:
        return "unknown"


class _Parser(argparse.ArgumentParser):
    """argparse with errors on one line (``ej-drake: error: ...``, exit code 2)."""

    def error(self, message):
        msg = " ".join(str(message).split())
        self.exit(EXIT_BAD_INPUT, f"ej-drake: error: {self.prog}: {msg} (see {self.prog} --help)\n")


EXAMPLES = """\
examples:
  ej-drake list                                  the shipped scenarios
  ej-drake run hand_arm_move                     simulate one (a shipped name or a path)
  ej-drake run my_scenario.yaml --replay --out results/mine
                                                 ... with a Meshcat replay.html
  ej-drake check keppler_hold                    stability, passivity, energy audit
  ej-drake reproduce --paper giusti              one paper's experiments and report
  ej-drake reproduce                             every paper: results/report.md
  ej-drake sweep ott_base_stiffness --workers 2  a robustness sweep on dask

exit codes: 0 done; 1 --strict and a check or claim failed; 2 bad input or a
diverged run (one line: FILE: KEY: what is wrong); 3 an internal error (traceback
in OUT/FAILED; reproduce: an experiment failed, see the report); 130 interrupted
(Ctrl-C), 143 terminated (SIGTERM): the unfinished output is marked by OUT/FAILED.
Documentation: docs/index.md in the repository.
"""


def make_parser() -> argparse.ArgumentParser:
    from ej_drake import __version__

    p = _Parser(
        prog="ej-drake",
        description="Simulate, check and reproduce the control of elastic-joint "
        "robots (Keppler, Ott, Giusti) on Drake.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--version",
        action="version",
        version=f"ej-drake {__version__} (pydrake {_drake_version()})",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    pl = sub.add_parser("list", help="list the shipped scenarios")
    pl.add_argument("--all", action="store_true", help="include diagrams/negative/")
    pl.set_defaults(func=cmd_list)
    pr = sub.add_parser("run", help="simulate one scenario file")
    pr.add_argument("file", help="scenario YAML (a path, or a shipped scenario's name)")
    pr.add_argument("--duration", type=float, default=None, help="simulated time (s)")
    pr.add_argument("--out", default=None, help="output folder (default results/NAME)")
    pr.add_argument("--replay", action="store_true", help="write a Meshcat replay.html")
    pr.add_argument(
        "--exaggerate",
        type=float,
        default=None,
        metavar="F",
        help="in the replay, draw passive joints (a flexible base) F times "
        "farther from rest; the simulation is unchanged (implies --replay)",
    )
    pr.set_defaults(func=cmd_run)
    pp = sub.add_parser("reproduce", help="run the paper experiments and write the report")
    from ej_drake.papers import NAMES

    pp.add_argument(
        "--paper",
        default="all",
        choices=["all", *NAMES, "scenarios"],
        help="one paper, all of them (default), or every shipped scenario",
    )
    pp.add_argument("--out", default="results", help="output folder (default results/)")
    pp.add_argument("--strict", action="store_true", help="exit 1 if a claim does not hold")
    pp.add_argument(
        "--jobs",
        type=int,
        default=default_jobs(),
        help="papers run at once, each in its own process (default: the "
        f"machine's cores, at most one per paper: {default_jobs()} here)",
    )
    pp.set_defaults(func=cmd_reproduce)
    pc = sub.add_parser("check", help="stability, passivity and energy checks of a scenario")
    pc.add_argument("file", help="scenario YAML (a path, or a shipped scenario's name)")
    pc.add_argument("--out", default=None, help="output folder (default results/check/NAME)")
    pc.add_argument(
        "--tolerance",
        type=float,
        default=1e-3,
        help="passivity tolerance, relative to the peak gain (default 1e-3)",
    )
    pc.add_argument("--no-audit", action="store_true", help="skip the energy audit")
    pc.add_argument("--strict", action="store_true", help="exit 1 if a check fails")
    pc.set_defaults(func=cmd_check)
    ps = sub.add_parser(
        "sweep",
        help="a robustness sweep on dask (local or a cluster)",
        description="Run every point of a sweep file as a dask task and "
        "write DIR/table.parquet, table.csv, figures and section.md. An "
        "interrupted sweep resumes: points already in DIR are kept.",
        epilog=_metrics_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ps.add_argument("file", help="sweep YAML (a path, or a shipped sweep's name)")
    ps.add_argument(
        "--out",
        default=None,
        help="output folder (default results/sweeps/NAME, NAME_full with --full)",
    )
    ps.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="a running dask scheduler (tcp://host:8786); default: start a LocalCluster",
    )
    ps.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="worker processes of the LocalCluster (default: one per core)",
    )
    ps.add_argument(
        "--full", action="store_true", help="the sweep file's full size (for a cluster)"
    )
    ps.add_argument("--quiet", action="store_true", help="no progress bar")
    ps.set_defaults(func=cmd_sweep)
    # --- issue 25: robot, control, replay (ej_drake/hardware/cli.py) ---
    from ej_drake.hardware.cli import add_commands

    add_commands(sub)
    # --- end issue 25 ---
    return p


def _internal_log(err: BaseException) -> str:
    """Where the traceback of an unexpected error went: the output folder's FAILED
    file, or a log file in the system's temporary folder."""
    import tempfile
    import traceback

    marker = getattr(err, "failed_marker", None)
    if marker is not None:
        return str(marker)
    fd, path = tempfile.mkstemp(prefix="ej-drake-error-", suffix=".log")
    with os.fdopen(fd, "w") as f:
        f.write("".join(traceback.format_exception(type(err), err, err.__traceback__)))
    return path


def main(argv=None) -> int:
    """The command; returns its exit code. SIGINT and SIGTERM raise
    :class:`ej_drake.outputs.Interrupted` while it runs (the handlers are restored
    on return): the output folder is marked, a cluster closed, workers ended."""
    from ej_drake.outputs import interrupt_on_signals

    if argv is None:  # exit functions run last-registered first: this one runs last
        import atexit

        atexit.register(_ignore_late_signals)
    try:
        previous = interrupt_on_signals()
    except ValueError:  # not the main thread: signals are not ours to handle
        previous = {}
    try:
        code = _main(argv)
    except KeyboardInterrupt as err:  # while the arguments were read
        code = _interrupted(err)
    except ImportError as err:
        # A signal while a compiled module initializes (pydrake's, imported on first
        # use): pybind11 turns the Interrupted into "ImportError: initialization
        # failed" raised from it. That is the interruption, not an error.
        cause = _interrupt_behind(err)
        if cause is None:
            raise
        code = _interrupted(cause)
    finally:
        import signal

        for signum, handler in previous.items():
            signal.signal(signum, handler)
    if code in (EXIT_SIGINT, EXIT_SIGTERM):
        import gc

        gc.collect()  # a staged folder left by the signal (outputs.staged_output) marks itself
        if argv is None:
            _exit_if_threads_hang(code)
            _end_interrupted(code)
    if argv is None and previous:  # the process's own command: its work is done
        _exit_on_late_signals(code, previous)
    return code


#: Seconds an interrupted command's other threads get to end before it exits without
#: the interpreter's teardown (:func:`_exit_if_threads_hang`).
THREAD_GRACE_S = 5.0


def _exit_if_threads_hang(code: int, grace: float = THREAD_GRACE_S) -> None:
    """After an interrupted command (its output already marked, its workers ended):
    if a non-daemon thread is still alive after ``grace`` s, flush and end the
    process with ``code`` at once. The interpreter's exit joins every such thread, and
    a signal can leave one blocked for good: in CI a SIGINT during ``reproduce
    --jobs 2``'s start left concurrent.futures' executor manager thread waiting on a
    future's lock that the interrupted main thread held, and the command never
    exited (the test timed out after 300 s)."""
    import threading
    import time

    deadline = time.monotonic() + grace

    def others():
        me = threading.main_thread()
        return [t for t in threading.enumerate() if t is not me and not t.daemon]

    for thread in others():
        thread.join(max(0.0, deadline - time.monotonic()))
    if any(t.is_alive() for t in others()):
        _flush_and_exit(code)


def _end_interrupted(code: int) -> None:
    """End the process of an interrupted command (its output marked, its workers
    ended) with ``code``: the exit functions run (logging, temporary folders, child
    processes), then the process ends without the interpreter's teardown of modules
    and objects, which frees memory and nothing else here. After a signal that
    teardown once aborted the process: CI saw rc -6 instead of 143 after a SIGTERM
    early in ``ej-drake run``, with "Fatal Python error: ... the GIL is released (the
    current Python thread state is NULL)", "Python runtime state: finalizing", i.e.
    after the exit functions. A further SIGINT or SIGTERM (an exit function that
    blocks) ends the process at once with ``code``."""
    import atexit
    import signal

    try:
        _signals_exit_with(code, (signal.SIGINT, signal.SIGTERM))
    except ValueError:  # not the main thread: the signals are not ours
        pass
    atexit._run_exitfuncs()
    _flush_and_exit(code)


def _signals_exit_with(code: int, signums) -> None:
    """From now on each of ``signums`` ends the process at once with ``code``."""
    import signal

    for signum in signums:
        signal.signal(signum, lambda signum, frame: _flush_and_exit(code))


def _flush_and_exit(code: int) -> None:
    """End the process with ``code`` now (os._exit: no exit functions, no teardown),
    its standard streams flushed first."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:
            pass
    os._exit(code)


def _exit_on_late_signals(code: int, signums) -> None:
    """After the command returned, while the interpreter tears down (pydrake, numba,
    threads: up to a second), a SIGINT or SIGTERM must not turn a finished command
    into a killed one (Python's default: exit -15), since every output is complete.
    Until the last exit functions, the signal ends the process at once with the
    command's own exit code; from them on (modules and objects freed, when Python
    has dropped its own handlers and would die by the signal) it is ignored."""
    import signal

    def ignore_from_now():
        for signum in signums:
            signal.signal(signum, signal.SIG_IGN)  # Python keeps SIG_IGN at finalization

    _signals_exit_with(code, signums)
    _LATE_EXIT.append(ignore_from_now)


def _ignore_late_signals() -> None:
    """The last exit function (registered first): :func:`_exit_on_late_signals`'s
    switch to ignoring, if the command installed it."""
    for fn in _LATE_EXIT:
        fn()


#: Set by _exit_on_late_signals; run by _ignore_late_signals, the last exit function.
_LATE_EXIT: list = []


def _interrupt_behind(err):
    """The KeyboardInterrupt (an Interrupted) an exception was raised from, or None."""
    seen = set()
    while err is not None and id(err) not in seen:
        if isinstance(err, KeyboardInterrupt):
            return err
        seen.add(id(err))
        err = err.__cause__ or err.__context__
    return None


def _interrupted(err) -> int:
    import signal

    signum = getattr(err, "signum", signal.SIGINT)
    marker = getattr(err, "failed_marker", None)
    where = f"; {marker} marks the unfinished output" if marker else ""
    print(f"ej-drake: interrupted ({signal.Signals(signum).name}){where}", file=sys.stderr)
    return EXIT_SIGTERM if signum == signal.SIGTERM else EXIT_SIGINT


def _main(argv=None) -> int:
    args = make_parser().parse_args(argv)
    from ej_drake.errors import EjDrakeError
    from ej_drake.outputs import disk_full, disk_full_message, interruption

    try:
        return args.func(args)
    except (EjDrakeError, UserError) as err:  # bad input, a diverged run
        print(f"ej-drake: error: {' '.join(str(err).split())}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as err:
        return _interrupted(err)
    except BrokenPipeError:  # `ej-drake list | head`: the reader left; say nothing
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    except Exception as err:  # a bug of ours or Drake's: one line, traceback in a file
        if interruption(err) is not None:  # a library turned the signal into its error
            return _interrupted(interruption(err))
        full = disk_full(err)
        if full is not None:  # a full disk: one line naming the path, as bad input
            fallback = getattr(full, "output_dir", None) or getattr(args, "out", None)
            print(f"ej-drake: error: {disk_full_message(full, fallback)}", file=sys.stderr)
            return EXIT_BAD_INPUT
        msg = " ".join(str(err).split())
        if len(msg) > 300:
            msg = msg[:300] + "..."
        print(
            f"ej-drake: internal error: {type(err).__name__}: {msg} (traceback: "
            f"{_internal_log(err)}; please report it)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
