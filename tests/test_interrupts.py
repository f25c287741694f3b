"""Interrupted runs lose nothing (issue 27): SIGINT and SIGTERM at seeded random
moments of ``ej-drake run``, ``reproduce`` and a tiny ``sweep``, in real
subprocesses. After each signal every file in --out is valid (json, jsonl, npz,
parquet, csv, png parse) or the folder is marked by ``FAILED``, no temporary file or
folder is left, no process of the command outlives it, and running the command
again gives a clean result (the sweep resumes to the table of an uninterrupted
run). A full disk (a real 2 MB tmpfs) stops a run with one line naming the path.

The signals are timed by what the command has done (a progress line, a file in
the staged folder), plus a seeded random delay; every wait has a generous timeout,
so a loaded machine only makes the tests slower.
"""

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ej_drake.outputs import FAILED, MANIFEST

CLI = Path(sys.executable).parent / "ej-drake"
TIMEOUT = 300.0  # s, any one subprocess or wait (a loaded 2-core machine)
EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143}

TINY = """\
title: tiny
description: "four short runs of the single joint"
base: single_joint_step
set: {duration: 0.2, plant: discrete}
axes:
  - {path: controller.kp.0, values: [10.0, 30.0]}
  - {path: controller.kd.0, values: [0.5, 2.0]}
metrics: [max_error_norm, peak_torque, settling_time]
figures:
  - !HeatMap {metric: max_error_norm, x: controller.kp.0, y: controller.kd.0, threshold: 0.03}
  - !Lines {metric: peak_torque, x: controller.kp.0, series: controller.kd.0}
"""


# -- helpers -----------------------------------------------------------------------------
class Command:
    """``ej-drake ARGS`` (or ``python SCRIPT ARGS``) in its own session, output in files."""

    def __init__(self, argv, cwd: Path, env=None, script=None):
        self.log = cwd / f"cmd-{time.monotonic_ns()}.log"
        self._f = open(self.log, "wb")
        cmd = [sys.executable, str(script), *argv] if script else [str(CLI), *argv]
        self.proc = subprocess.Popen(
            cmd,
            stdout=self._f,
            stderr=subprocess.STDOUT,
            cwd=cwd,
            env=env,
            start_new_session=True,
        )

    def text(self) -> str:
        return self.log.read_text(errors="replace")

    def wait_for(self, condition, what: str) -> bool:
        """Wait until ``condition()`` (True) or the command ended (False)."""
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline:
            if condition():
                return True
            if self.proc.poll() is not None:
                return False
            time.sleep(0.02)
        self.kill()
        pytest.fail(f"timed out waiting for {what}: {self.text()[-2000:]}")

    def signal(self, signum, group: bool = False) -> None:
        if self.proc.poll() is None:
            (os.killpg if group else os.kill)(self.proc.pid, signum)

    def finish(self) -> int:
        try:
            rc = self.proc.wait(timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            self.kill()
            pytest.fail(f"the command did not end: {self.text()[-2000:]}")
        self._f.close()
        return rc

    def kill(self) -> None:
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass

    def assert_no_process_left(self) -> None:
        """No process of the command's session (workers, a cluster) outlives it."""
        deadline = time.monotonic() + 60
        while True:
            left = _session(self.proc.pid)
            if not left:
                return
            if time.monotonic() > deadline:
                self.kill()
                pytest.fail(f"processes of the command outlived it: {left}")
            time.sleep(0.2)


def _session(sid: int) -> list:
    """[(pid, command)] of the live processes of session ``sid`` (from /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            if int(fields[3]) == sid and fields[0] not in ("Z", "X"):
                cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ")
                found.append((int(entry.name), cmd.decode(errors="replace")[:120]))
        except (OSError, IndexError, ValueError):
            pass
    return found


def _invalid(out: Path) -> list:
    """Files in ``out`` that do not parse, and temporary leftovers."""
    import numpy as np
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq
    from PIL import Image

    bad = []
    for path in sorted(out.rglob("*")):
        rel = path.relative_to(out).as_posix()
        if path.name.startswith(".ej-drake-partial-") or path.name.endswith(
            (".part", ".part.npz", ".part.png", ".part.parquet", ".part.csv", ".part.json")
        ):
            bad.append(f"{rel}: a temporary leftover")
            continue
        if not path.is_file():
            continue
        try:
            if path.suffix == ".json":
                json.loads(path.read_text())
            elif path.suffix == ".jsonl":
                for line in path.read_text().splitlines():
                    json.loads(line)
            elif path.suffix == ".npz":
                with np.load(path) as data:
                    [data[k] for k in data.files]
            elif path.suffix == ".parquet":
                pq.read_table(path)
            elif path.suffix == ".csv":
                pacsv.read_csv(path)
            elif path.suffix == ".png":
                with Image.open(path) as im:
                    im.load()
            elif path.suffix in (".md", ".txt", ".html", ".dot", ".svg"):
                path.read_text(encoding="utf-8")
        except Exception as err:
            bad.append(f"{rel}: {type(err).__name__}: {err}")
    return bad


def _ours(out: Path) -> list:
    return json.loads((out / MANIFEST).read_text())["files"]


def _files(out: Path) -> list:
    return sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())


def _check_after_signal(cmd: Command, signum, out: Path, startup: bool = False) -> bool:
    """The common checks after a signal; True if the command was interrupted (it may
    have finished just before the signal came: then it must have finished cleanly).
    ``startup``: the signal may come while Python itself starts, before ej-drake
    handles signals; Python then ends the default way (exit -signum) and the folder
    must be as it was."""
    rc = cmd.finish()
    text = cmd.text()
    cmd.assert_no_process_left()
    bad = _invalid(out) if out.exists() else []
    assert not bad, (bad, text[-2000:])
    if rc == 0:
        assert not (out / FAILED).exists(), text[-2000:]
        return False
    if startup and rc == -signum:
        assert "ej-drake" not in text.replace("/bin/ej-drake", ""), text[-2000:]
        return True
    assert rc == EXIT[signum], (rc, signum, text[-3000:])
    assert f"ej-drake: interrupted ({signal.Signals(signum).name})" in text, text[-2000:]
    assert "Traceback" not in text, text[-3000:]
    return True


def _delay(rng, high: float) -> None:
    time.sleep(rng.uniform(0.0, high))


def _partial(out: Path, pattern: str):
    return lambda *_: any(out.glob(f".ej-drake-partial-*/{pattern}"))


# -- ej-drake run ------------------------------------------------------------------------
RUN_FILES = ["metrics.json", "run.npz", "torques.png", "tracking.png"]


def _assert_run_marked_or_done(out: Path, interrupted: bool) -> None:
    """Marked, or (not interrupted, or the signal came as the results were moved
    in: they stay, complete) this run's results."""
    if interrupted and (out / FAILED).exists():
        assert _files(out) == sorted([FAILED, MANIFEST]), _files(out)
        assert _ours(out) == [FAILED]
        assert "ej-drake interrupted" in (out / FAILED).read_text()
    else:
        assert _files(out) == sorted(RUN_FILES + [MANIFEST]), _files(out)
        assert _ours(out) == RUN_FILES


HANG = """
import sys, threading
from ej_drake.cli.main import _exit_if_threads_hang
lock = threading.Lock()
lock.acquire()
if sys.argv[1] == "hang":  # a non-daemon thread blocked for good, as the executor's was
    threading.Thread(target=lock.acquire).start()
else:  # a thread that ends within the grace
    threading.Thread(target=lambda: lock.acquire(timeout=0.2)).start()
print("interrupted", flush=True)
_exit_if_threads_hang(130, grace=1.0)
print("teardown")
lock.release()
"""


@pytest.mark.parametrize("case, code, out", [("hang", 130, "interrupted\n"), ("ends", 0, None)])
def test_an_interrupted_command_with_a_blocked_thread_still_exits(case, code, out):
    """After an interruption, a thread the signal left blocked (CI: concurrent.futures'
    manager thread of reproduce --jobs 2, waiting on a lock the interrupted main thread
    held; the command never exited) does not keep the command alive: after the grace
    it exits with the interruption's code, without the interpreter's teardown. A
    thread that ends in time leaves the normal teardown."""
    proc = subprocess.run(
        [sys.executable, "-c", HANG, case], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == code, proc.stderr[-2000:]
    assert proc.stdout == (out or "interrupted\nteardown\n")


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_after_the_command_finished_does_not_turn_it_into_a_killed_run(tmp_path, signum):
    """A signal while the interpreter tears down, after the command printed its result
    (pydrake's and numba's teardown takes a fraction of a second): the command's own
    exit code (0) and complete outputs, not Python's death by the signal (-15, which
    CI caught once in the random-moments test below; before the fix 5 of 5 such
    signals gave -15)."""
    out = tmp_path / "out"
    cmd = Command(["run", "single_joint_step", "--out", str(out)], tmp_path)
    assert cmd.wait_for(lambda: "-> " in cmd.text(), "the result line")
    cmd.signal(signum)
    rc = cmd.finish()
    cmd.assert_no_process_left()
    assert rc == 0, (rc, cmd.text()[-2000:])
    assert not (out / FAILED).exists() and not _invalid(out)


@pytest.mark.slow  # six commands; the fast suite interrupts one (the test below)
def test_run_interrupted_at_random_moments_is_marked_and_a_rerun_is_clean(tmp_path):
    _run_interrupted(tmp_path, None)


def test_run_interrupted_while_run_npz_is_written_is_marked_and_a_rerun_is_clean(tmp_path):
    """One SIGINT to the command once run.npz appears in the staged folder: it exits
    130 and the folder is marked (or, had the signal come as the results were moved
    in, complete: docs/reliability.md); the random moments of every phase (startup,
    simulation, writing, plots) are ``-m slow``."""
    _run_interrupted(tmp_path, ("writing", signal.SIGINT))


def _run_interrupted(tmp_path, fixed) -> None:
    """Earlier results; then one command per phase, each signalled at a random
    moment of it (``fixed`` = (phase, signal): that phase only); then the command
    again gives a clean result."""
    rng = random.Random(2701)
    out = tmp_path / "out"
    argv = ["run", "single_joint_step", "--out", str(out)]
    assert Command(argv, tmp_path).finish() == 0  # earlier results, to be replaced
    interrupted = 0
    phases = [
        ("startup", None),
        ("simulation", lambda cmd: "t=" in cmd.text()),
        ("writing", _partial(out, "run.npz")),
        ("plots", _partial(out, "torques.png")),
    ]
    if fixed is not None:
        phases = [item for item in phases if item[0] == fixed[0]]
    for phase, ready in phases:
        signum = rng.choice([signal.SIGINT, signal.SIGTERM]) if fixed is None else fixed[1]
        cmd = Command(argv, tmp_path)
        if ready is None:
            _delay(rng, 1.0)
        else:
            cmd.wait_for(lambda ready=ready, cmd=cmd: ready(cmd), phase)
            _delay(rng, 0.05)
        cmd.signal(signum)
        was = _check_after_signal(cmd, signum, out, startup=phase == "startup")
        if phase == "startup" and was and not (out / FAILED).exists():
            # before the folder was touched: the earlier results stand, whole
            assert _ours(out) == RUN_FILES and not _invalid(out)
            continue
        _assert_run_marked_or_done(out, was)
        interrupted += was
    assert interrupted >= min(2, len(phases)), "the signals came too late to test anything"
    assert Command(argv, tmp_path).finish() == 0
    _assert_run_marked_or_done(out, False)
    assert not _invalid(out)


# -- ej-drake sweep ----------------------------------------------------------------------
IGNORED = {"wall_time", "worker"}  # differ between runs by nature


def _comparable(out: Path) -> list:
    import pyarrow.parquet as pq

    rows = sorted(pq.read_table(out / "table.parquet").to_pylist(), key=lambda r: r["index"])
    return [{k: v for k, v in r.items() if k not in IGNORED} for r in rows]


def _rows(out: Path) -> list:
    path = out / "rows.jsonl"
    return [json.loads(x) for x in path.read_text().splitlines()] if path.is_file() else []


@pytest.mark.slow  # five sweeps; the fast suite interrupts one (the test below)
def test_sweep_interrupted_at_random_moments_resumes_to_the_uninterrupted_table(tmp_path):
    _sweep_interrupted_resumes(tmp_path, None)


def test_sweep_interrupted_by_ctrl_c_while_its_points_run_resumes_to_the_table(tmp_path):
    """One Ctrl-C (SIGINT to the process group: the cluster's processes too) while
    the points run: exit 130, the marker names the points kept, and the command again
    resumes to the uninterrupted table; the random moments of every phase are ``-m
    slow``."""
    _sweep_interrupted_resumes(tmp_path, ("points", signal.SIGINT, True))


def _sweep_interrupted_resumes(tmp_path, fixed) -> None:
    """A reference sweep; then one command per phase, each signalled at a random
    moment of it (``fixed`` = (phase, signal, to the group?): that phase only); then
    the command again resumes to the reference's table."""
    rng = random.Random(2702)
    sweep = tmp_path / "tiny.yaml"
    sweep.write_text(TINY)
    reference, out = tmp_path / "reference", tmp_path / "out"

    def argv(folder):
        return ["sweep", str(sweep), "--out", str(folder), "--workers", "2"]

    assert Command(argv(reference), tmp_path).finish() == 0
    phases = [  # each condition says this command got there (not an earlier one)
        ("cluster start", lambda n0: (out / "manifest.json").is_file(), 1.5),
        ("points", lambda n0: len(_rows(out)) > n0, 0.1),
        ("writing", lambda n0: any(out.glob(".ej-drake-partial-*/*")), 0.05),
    ]
    if fixed is not None:
        phases = [item for item in phases if item[0] == fixed[0]]
    interrupted = 0
    for phase, ready, delay in phases:
        # SIGINT is ignored while the cluster starts (docs/reliability.md)
        signum = (
            signal.SIGTERM
            if phase == "cluster start"
            else rng.choice([signal.SIGINT, signal.SIGTERM])
        )
        # Ctrl-C reaches the whole process group (the cluster's processes too)
        group = signum == signal.SIGINT and rng.random() < 0.5
        if fixed is not None:
            signum, group = fixed[1], fixed[2]
        n0 = len(_rows(out))
        cmd = Command(argv(out), tmp_path)
        cmd.wait_for(lambda ready=ready, n0=n0: ready(n0), phase)
        _delay(rng, delay)
        cmd.signal(signum, group=group)
        was = _check_after_signal(cmd, signum, out)
        interrupted += was
        ids = [r["point_id"] for r in _rows(out)]
        assert len(ids) == len(set(ids)), "a point recorded twice"
        if was:
            marker = (out / FAILED).read_text()
            assert "interrupted (SIG" in marker and "Run the same command again" in marker
            assert f"keeps the {len(ids)} of 4 points" in marker, marker
    assert interrupted >= min(2, len(phases)), "the signals came too late to test anything"
    before = {r["point_id"]: r for r in _rows(out)}
    cmd = Command(argv(out), tmp_path)
    assert cmd.finish() == 0, cmd.text()[-2000:]
    assert f"{len(before)} reused" in cmd.text(), cmd.text()[-1000:]
    assert not (out / FAILED).exists() and not _invalid(out)
    after = _rows(out)
    assert sorted(r["point_id"] for r in after) == sorted(r["point_id"] for r in _rows(reference))
    for r in after:
        if r["point_id"] in before:
            assert r == before[r["point_id"]], "a finished point was recomputed"
    assert _comparable(out) == _comparable(reference)
    figures = sorted(p.name for p in out.glob("fig*.png"))
    assert figures == sorted(p.name for p in reference.glob("fig*.png")) and len(figures) == 2
    assert (out / "section.md").read_text().startswith("## Sweep: tiny")


def test_a_cut_last_row_is_dropped_and_a_broken_row_is_refused(tmp_path):
    from ej_drake.sweep.load import load_sweep
    from ej_drake.sweep.store import ResultStore, SweepFolderError

    sweep = tmp_path / "tiny.yaml"
    sweep.write_text(TINY)
    loaded = load_sweep(sweep)
    out = tmp_path / "out"
    store = ResultStore(out, loaded)
    store.append({"point_id": "a", "status": "ok"})
    with open(out / "rows.jsonl", "a") as f:
        f.write('{"point_id": "b", "sta')  # a kill in the middle of a line
    assert list(ResultStore(out, loaded).rows) == ["a"]
    assert (out / "rows.jsonl").read_text() == '{"point_id": "a", "status": "ok"}\n'
    with open(out / "rows.jsonl", "a") as f:
        f.write("not json\n")
    with pytest.raises(SweepFolderError, match=r"rows.jsonl: line 2 is not a row"):
        ResultStore(out, loaded)


# -- ej-drake reproduce ------------------------------------------------------------------
SLOW_PAPER = """\
import time

from ej_drake.papers.claims import Claim


def run_slow(out, progress=True):
    for k in range(30):
        if callable(progress):
            progress(f"step {k}")
        (out / "steps.txt").write_text(str(k))
        time.sleep(0.03)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    fig.savefig(out / "fig1_line.png")
    plt.close(fig)
    return [Claim(f"{out.name}.ok", out.name, "a claim", "1", 1.0, "-", "<= 1", True)]


def replay_specs():  # a module-level function: the Paper is pickled for the workers
    return []
"""

RUNNER = '''\
"""ej-drake with two stand-in papers (a, b) and no scenario diagrams."""
import sys

from ej_drake.report import artifacts
from ej_drake.report import reproduce as rp

import slowpaper
from ej_drake.papers.paper import Paper

rp.PAPERS = {k: Paper(k, k, slowpaper.run_slow, replays=slowpaper.replay_specs) for k in "ab"}
rp.EXPECTED_S = {}
artifacts.write_scenario_pictures = lambda out: []

if __name__ == "__main__":
    from ej_drake.cli.main import main

    sys.exit(main(sys.argv[1:]))
'''


def _claims(out: Path) -> list:
    return [
        (c["id"], c["measured"], c["holds"]) for c in json.loads((out / "claims.json").read_text())
    ]


@pytest.mark.slow  # five commands; the fast suite interrupts one (the test below)
def test_reproduce_with_worker_processes_interrupted_is_marked_and_reruns(tmp_path):
    """--jobs 2: the papers run in spawned worker processes; a signal at a random
    moment of each phase ends them all."""
    _reproduce_jobs_interrupted(tmp_path, None)


def test_reproduce_with_worker_processes_ctrl_c_during_experiments_is_marked(tmp_path):
    """--jobs 2, one Ctrl-C (SIGINT to the process group: the workers too) while the
    papers run: exit 130, no process left, the folder marked (or, had the signal come
    as the results were moved in, complete), and the rerun gives the earlier claims;
    the random moments of every phase are ``-m slow``."""
    _reproduce_jobs_interrupted(tmp_path, ("experiments", signal.SIGINT))


def _reproduce_jobs_interrupted(tmp_path, fixed) -> None:
    """Earlier results; then one command per phase, each signalled at a random
    moment of it (``fixed`` = (phase, signal): that phase only); then the command
    again gives the earlier claims."""
    rng = random.Random(2703)
    (tmp_path / "slowpaper.py").write_text(SLOW_PAPER)
    runner = tmp_path / "runner.py"
    runner.write_text(RUNNER)
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    out = tmp_path / "out"
    argv = ["reproduce", "--paper", "all", "--jobs", "2", "--out", str(out)]
    assert Command(argv, tmp_path, env, runner).finish() == 0  # earlier results
    earlier = _claims(out)
    assert [c[0] for c in earlier] == ["a.ok", "b.ok"], earlier
    phases = [
        ("startup", None),
        ("experiments", _partial(out, "b/steps.txt")),
        ("report", _partial(out, "b/artifacts.json")),
    ]
    if fixed is not None:
        phases = [item for item in phases if item[0] == fixed[0]]
    interrupted = 0
    for phase, ready in phases:
        signum = rng.choice([signal.SIGINT, signal.SIGTERM]) if fixed is None else fixed[1]
        cmd = Command(argv, tmp_path, env, runner)
        if ready is None:
            _delay(rng, 1.0)
        else:
            cmd.wait_for(ready, phase)
            _delay(rng, 0.3 if phase == "experiments" else 0.02)
        # Ctrl-C reaches the whole process group (the workers too)
        cmd.signal(signum, group=phase != "startup" and signum == signal.SIGINT)
        # the workers are gone too
        was = _check_after_signal(cmd, signum, out, startup=phase == "startup")
        interrupted += was
        if was and (out / FAILED).exists():
            assert "ej-drake interrupted" in (out / FAILED).read_text()
            assert not {"a", "b", "claims.json", "report.md"} & {p.name for p in out.iterdir()}
            assert FAILED in _ours(out)
        else:
            assert _claims(out) == earlier
    assert interrupted >= min(2, len(phases)), "the signals came too late to test anything"
    assert Command(argv, tmp_path, env, runner).finish() == 0
    assert _claims(out) == earlier and not (out / FAILED).exists() and not _invalid(out)
    assert "a.ok" in (out / "report.md").read_text()
    assert set(_ours(out)) == set(_files(out)) - {MANIFEST}


def test_reproduce_ott_terminated_during_its_experiment_is_marked(tmp_path):
    """The real paper, one SIGTERM while its experiment runs (the short variant)."""
    out = tmp_path / "out"
    cmd = Command(["reproduce", "--paper", "ott", "--out", str(out)], tmp_path)
    cmd.wait_for(_partial(out, "ott/log.txt"), "the ott experiment")
    _delay(random.Random(2704), 1.0)
    cmd.signal(signal.SIGTERM)
    assert _check_after_signal(cmd, signal.SIGTERM, out), "ott finished before the signal"
    assert _files(out) == sorted([FAILED, MANIFEST])
    assert (out / FAILED).read_text().startswith("ej-drake interrupted (SIGTERM)")


@pytest.mark.slow
def test_reproduce_ott_interrupted_at_random_moments_then_rerun_gives_its_claims(tmp_path):
    rng = random.Random(2705)
    out = tmp_path / "out"
    argv = ["reproduce", "--paper", "ott", "--out", str(out)]
    for signum in (signal.SIGINT, signal.SIGTERM):
        cmd = Command(argv, tmp_path)
        cmd.wait_for(_partial(out, "ott/log.txt"), "the ott experiment")
        _delay(rng, 20.0)  # somewhere in the experiment or its replays
        cmd.signal(signum)
        if _check_after_signal(cmd, signum, out):
            assert _files(out) == sorted([FAILED, MANIFEST])
    cmd = Command(argv, tmp_path)
    assert cmd.finish() == 0, cmd.text()[-2000:]
    claims = json.loads((out / "claims.json").read_text())
    assert claims and all(c["id"].startswith("ott.") for c in claims), claims
    assert "ott." in (out / "report.md").read_text() and not (out / FAILED).exists()
    assert not _invalid(out) and set(_ours(out)) == set(_files(out)) - {MANIFEST}


# -- a full disk ---------------------------------------------------------------------------
@pytest.fixture
def small_disk(tmp_path):
    """A real 2 MB file system (tmpfs; needs root and a kernel that lets us mount)."""
    mount = shutil.which("mount")
    point = tmp_path / "small"
    point.mkdir()
    if mount is None or os.geteuid() != 0:
        pytest.skip("mounting a 2 MB tmpfs needs root and mount(8)")
    proc = subprocess.run(
        [mount, "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(point)],
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
    try:
        yield point
    finally:
        subprocess.run(["umount", "-l", str(point)], capture_output=True)


def test_a_run_that_fills_the_disk_stops_with_one_line_naming_the_path(small_disk, tmp_path):
    out = small_disk / "out"
    ok = Command(["run", "single_joint_step", "--out", str(out)], tmp_path)
    assert ok.finish() == 0  # ~0.2 MB: fits; the replay (~2.5 MB) does not
    cmd = Command(["run", "single_joint_step", "--replay", "--out", str(out)], tmp_path)
    rc = cmd.finish()
    lines = [x for x in cmd.text().splitlines() if x.startswith("ej-drake")]
    assert rc == 2, cmd.text()[-2000:]
    assert len(lines) == 1 and lines[0].startswith(f"ej-drake: error: {out}"), lines
    assert "no space left on device" in lines[0], lines
    assert "Traceback" not in cmd.text()
    assert _files(out) == sorted([FAILED, MANIFEST]) and _ours(out) == [FAILED]
    assert "no space left on device" in (out / FAILED).read_text()
    assert not _invalid(out)


@pytest.mark.slow  # two sweeps (~30 s on a loaded 2-core machine); the run's is fast
def test_a_sweep_that_fills_the_disk_keeps_its_rows_and_resumes(tmp_path):
    """The disk fills while the tables and figures are written (they are dropped,
    the rows stay); with room again, the same command finishes from the rows."""
    mount = shutil.which("mount")
    if mount is None or os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root and mount(8)")
    point = tmp_path / "tiny_disk"
    point.mkdir()
    proc = subprocess.run(
        [mount, "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(point)],
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
    sweep = tmp_path / "tiny.yaml"
    sweep.write_text(TINY)
    out = point / "out"
    argv = ["sweep", str(sweep), "--out", str(out), "--workers", "2", "--quiet"]
    try:
        cmd = Command(argv, tmp_path)
        rc = cmd.finish()
        lines = [x for x in cmd.text().splitlines() if x.startswith("ej-drake")]
        assert rc == 2 and len(lines) == 1, cmd.text()[-2000:]
        assert lines[0].startswith(f"ej-drake: error: {out}") and "no space left" in lines[0]
        assert "no space left on device" in (out / FAILED).read_text()
        assert len(_rows(out)) == 4 and not _invalid(out)
        subprocess.run([mount, "-o", "remount,size=4m", str(point)], check=True)
        again = Command(argv, tmp_path)
        assert again.finish() == 0, again.text()[-2000:]
        assert "4 reused" in again.text() and not (out / FAILED).exists()
        assert not _invalid(out) and len(_comparable(out)) == 4
    finally:
        subprocess.run(["umount", "-l", str(point)], capture_output=True)


def test_the_exit_codes_and_the_marker_are_documented():
    doc = (Path(__file__).parents[1] / "docs" / "reliability.md").read_text()
    for text in ("| 130 |", "| 143 |", "SIGTERM", "no space left on device", FAILED):
        assert text in doc, text


def test_a_signal_while_pydrake_initializes_is_an_interruption(monkeypatch, capsys):
    """pybind11 turns an exception raised in a module's initialization (our
    Interrupted, when SIGTERM comes while pydrake is first imported) into
    "ImportError: initialization failed" raised from it; the command must exit as
    interrupted (143), not with a traceback and 1. Other ImportErrors stay errors."""
    from ej_drake.cli import main as cli
    from ej_drake.outputs import Interrupted

    def importing(argv=None):
        try:
            raise Interrupted(signal.SIGTERM)
        except Interrupted as err:
            raise ImportError("initialization failed") from err

    monkeypatch.setattr(cli, "_main", importing)
    assert cli.main([]) == cli.EXIT_SIGTERM
    assert "interrupted (SIGTERM)" in capsys.readouterr().err

    def missing(argv=None):
        raise ImportError("No module named 'nothing'")

    monkeypatch.setattr(cli, "_main", missing)
    with pytest.raises(ImportError, match="nothing"):
        cli.main([])


IN_CALLBACK = """
import ctypes, ctypes.util, signal, sys
from numba import njit
from numba.core.compiler_lock import global_compiler_lock
from ej_drake.outputs import Interrupted, interrupt_on_signals

interrupt_on_signals()
libc = ctypes.CDLL(ctypes.util.find_library("c"))
CMP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)

def compare(a, b):  # a ctypes callback, as llvmlite's object cache calls Python
    signal.raise_signal(signal.SIGTERM)
    return 0

cmp = CMP(compare)
values = (ctypes.c_int * 2)(2, 1)
done = []
try:
    with global_compiler_lock:  # numba compiles or loads a kernel
        libc.qsort(values, 2, ctypes.sizeof(ctypes.c_int), cmp)
        done.append("callback returned")
        done.append(njit(lambda x: x + 1)(1))  # a nested compile: still held back
    print("not interrupted", done)
except Interrupted as err:
    print("interrupted", err.signum, done)
"""


def test_a_signal_while_numba_compiles_is_held_back_not_lost():
    """A signal while numba holds its compiler lock (a kernel compiled or loaded
    from its cache) lands in Python code that LLVM calls through ctypes, where an
    exception is printed as "Exception ignored" and dropped: ``ej-drake run`` once
    went on to rc 0 after a SIGTERM there (1 of 120 random signals), and CI once
    saw the interpreter abort (rc -6). The interruption waits until the lock is
    released (nested compiles included), then is raised."""
    proc = subprocess.run(
        [sys.executable, "-c", IN_CALLBACK], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Exception ignored" not in proc.stderr, proc.stderr[-2000:]
    assert proc.stdout.strip() == "interrupted 15 ['callback returned', 2]", proc.stdout


ENDS = """
import atexit, sys
from ej_drake.cli import main as cli
from ej_drake.outputs import Interrupted

class Teardown:  # freed by the interpreter's teardown, after the exit functions
    def __del__(self):
        print("teardown", flush=True)

def interrupted(argv=None):
    atexit.register(print, "exit function", flush=True)
    raise Interrupted(int(sys.argv[1]))

kept = Teardown()
cli._main = interrupted
sys.exit(cli.main())
"""


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_command_runs_its_exit_functions_and_skips_the_teardown(signum, code):
    """An interrupted command ends with its exit code after Python's exit functions
    (they remove temporary folders, flush logs) but without the interpreter's
    teardown of objects, where CI once saw the process abort (rc -6) after a SIGTERM
    (docs/reliability.md)."""
    proc = subprocess.run(
        [sys.executable, "-c", ENDS, str(int(signum))],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == code, proc.stderr[-2000:]
    assert proc.stdout == "exit function\n", proc.stdout
    assert f"interrupted ({signal.Signals(signum).name})" in proc.stderr


def test_a_signal_while_another_thread_compiles_is_raised_at_once():
    """Only the main thread's own hold of numba's compiler lock holds a signal back:
    a compile in another thread (a dask worker's) does not delay Ctrl-C."""
    import threading

    from numba.core.compiler_lock import global_compiler_lock

    from ej_drake.outputs import Interrupted, interrupt_on_signals

    held, release = threading.Event(), threading.Event()

    def compiling():
        with global_compiler_lock:
            held.set()
            release.wait(30)

    worker = threading.Thread(target=compiling)
    worker.start()
    previous = interrupt_on_signals()
    try:
        assert held.wait(30)
        with pytest.raises(Interrupted):
            signal.raise_signal(signal.SIGINT)
    finally:
        release.set()
        worker.join(30)
        for s, h in previous.items():
            signal.signal(s, h)
