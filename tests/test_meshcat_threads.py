"""Drake's Meshcat is never destroyed on a thread other than the one that made it.

Drake aborts the whole process (``terminate``, exit code 134) when a Meshcat is
destroyed on another thread, and Python's garbage collector frees reference cycles
on whichever thread triggers it. Each public way of making a replay or a live
session is run in a fresh interpreter (a real subprocess, real Drake): its objects
are put in a reference cycle, dropped, and collected by ``gc.collect()`` on another
thread; the process must print the line that follows the thread's join and exit 0
(at exit, the kept servers are destroyed on the main thread). The same in a real
notebook kernel (nbclient). Asking for a Meshcat on another thread is refused with
a Python exception, and the shared offline server is cleared between recordings.
"""

import base64
import json
import os
import re
import subprocess
import sys
import textwrap
import threading

import nbformat
import pytest
from nbclient import NotebookClient

from ej_drake.scenario import load_scenario, scenarios_dir

#: Subprocess and kernel timeouts (s): generous, for a loaded machine.
TIMEOUT = 600
MARKER = "survived gc.collect() on another thread"

PRELUDE = f"""
import gc, sys, threading
from pathlib import Path
from ej_drake.scenario import load_scenario, scenarios_dir

OUT = Path.cwd()
STEP = scenarios_dir() / "single_joint_step.yaml"


class Holder:
    pass


def cycle():
    h = Holder()
    h.self = h  # only the garbage collector can free h
    return h


def collect_on_another_thread():
    t = threading.Thread(target=gc.collect, name="collector")
    t.start()
    t.join()
    print({MARKER!r}, flush=True)
"""

#: What each public entry point leaves in a reference cycle before the collection.
CASES = {
    "make_meshcat": """
        from ej_drake.viz.replay import make_meshcat
        h = cycle(); h.meshcat = make_meshcat()
    """,
    "record_replay": """
        from ej_drake.viz.replay import record_replay
        h = cycle(); h.replay = record_replay(load_scenario(STEP), OUT / "r.html", duration=0.2)
    """,
    "record_replay_exaggerated": """
        from ej_drake.viz.replay import record_replay
        h = cycle()
        h.replay = record_replay(
            load_scenario(STEP), OUT / "r.html", duration=0.2, exaggerate=10.0
        )
    """,
    "run_live_into_StartMeshcat": """
        from pydrake.geometry import StartMeshcat
        from ej_drake.viz.live import run_live
        h = cycle(); h.meshcat = StartMeshcat()
        h.live = run_live(load_scenario(STEP), h.meshcat, duration=0.2, realtime_rate=0.0)
    """,
    "start_live_meshcat_and_run_live_files": """
        from ej_drake.viz.live import run_live_files, start_live_meshcat
        h = cycle(); h.meshcat = start_live_meshcat()
        h.metrics = run_live_files(
            load_scenario(STEP), h.meshcat, OUT / "live", duration=0.2, replay=True, quiet=True
        )
        assert (OUT / "live" / "replay.html").stat().st_size > 1e6
    """,
    "cli_run_replay": """
        from ej_drake.cli.main import main
        rc = main(["run", "single_joint_step", "--replay", "--duration", "0.2",
                   "--out", str(OUT / "cli")])
        assert rc == 0, rc
        assert (OUT / "cli" / "replay.html").stat().st_size > 1e6
        h = cycle()
    """,
    # As tutorials 01 (a plain replay) and 04 (drawn exaggerated) show theirs inline.
    "tutorial_inline_replay": """
        from ej_drake.viz.live import replay_iframe
        from ej_drake.viz.replay import record_replay
        h = cycle()
        h.replay = record_replay(load_scenario(STEP), OUT / "r.html", duration=0.2,
                                 camera=([0.3, -1.3, 0.0], [0.0, 0.0, -0.3]))
        h.frame = replay_iframe(h.replay)
        h.replay_x100 = record_replay(load_scenario(STEP), OUT / "x100.html", duration=0.2,
                                      exaggerate=100.0)
        h.frame_x100 = replay_iframe(h.replay_x100)
        assert len(h.frame.data) > 1e6 and len(h.frame_x100.data) > 1e6
    """,
}


def _run(code: str, cwd):
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=TIMEOUT,
    )


def _explain(proc) -> str:
    return f"exit code {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr[-4000:]}"


@pytest.mark.parametrize("case", sorted(CASES))
def test_gc_on_another_thread_does_not_abort(case, tmp_path):
    code = PRELUDE + textwrap.dedent(CASES[case]) + "del h\ncollect_on_another_thread()\n"
    proc = _run(code, tmp_path)
    assert proc.returncode == 0, _explain(proc)
    assert MARKER in proc.stdout, _explain(proc)
    assert "IsThread" not in proc.stderr, _explain(proc)


def test_the_six_line_reproduction(tmp_path):
    """The issue's reproduction, verbatim but for the join and the marker line."""
    code = textwrap.dedent(f"""
        import gc, threading
        from ej_drake.viz.replay import make_meshcat
        class Holder: pass
        h = Holder(); h.self = h; h.meshcat = make_meshcat()
        del h
        t = threading.Thread(target=gc.collect); t.start(); t.join()
        print({MARKER!r}, flush=True)
    """)
    proc = _run(code, tmp_path)
    assert proc.returncode == 0, _explain(proc)
    assert MARKER in proc.stdout, _explain(proc)


def test_meshcat_on_another_thread_is_refused_and_exit_is_clean(tmp_path):
    """make_meshcat, start_live_meshcat, record_replay and run_live on a thread other
    than the main one raise MeshcatThreadError (no server is made there, so none is
    left to be destroyed at exit on the main thread); the process exits 0."""
    code = PRELUDE + textwrap.dedent("""
        from ej_drake.viz.live import run_live, start_live_meshcat
        from ej_drake.viz.meshcat_servers import MeshcatThreadError, kept_meshcats
        from ej_drake.viz.replay import make_meshcat, record_replay

        main_meshcat = make_meshcat()  # made on the main thread, used from another
        calls = {
            "make_meshcat": make_meshcat,
            "start_live_meshcat": start_live_meshcat,
            "record_replay": lambda: record_replay(load_scenario(STEP), OUT / "t.html", 0.2),
            "run_live": lambda: run_live(load_scenario(STEP), main_meshcat, 0.2,
                                         realtime_rate=0.0),
        }
        outcome = {}

        def worker():
            for name, call in calls.items():
                try:
                    call()
                    outcome[name] = "returned"
                except MeshcatThreadError as err:
                    outcome[name] = "refused: " + str(err)
                except BaseException as err:  # Drake's own check raises SystemExit
                    outcome[name] = f"{type(err).__name__}: {err}"

        t = threading.Thread(target=worker, name="worker")
        t.start()
        t.join()
        for name, what in outcome.items():
            print(name, "->", what, flush=True)
        assert set(outcome) == set(calls), outcome
        assert all(w.startswith("refused: ") and "main thread" in w for w in outcome.values())
        assert kept_meshcats() == (main_meshcat,), kept_meshcats()
        collect_on_another_thread()
    """)
    proc = _run(code, tmp_path)
    assert proc.returncode == 0, _explain(proc)
    assert MARKER in proc.stdout, _explain(proc)
    for name in ("make_meshcat", "start_live_meshcat", "record_replay", "run_live"):
        assert f"{name} -> refused: cannot " in proc.stdout, _explain(proc)


def _commands(html: str):
    """The Meshcat commands (msgpack bytes) inlined in a StaticHtml page."""
    return [
        base64.b64decode(m)
        for m in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    ]


def test_the_offline_server_is_shared_and_cleared_between_recordings(tmp_path):
    """One process-wide offline server, kept until exit; a recording made after
    another holds none of its objects, animation tracks or camera."""
    from ej_drake.viz.meshcat_servers import kept_meshcats
    from ej_drake.viz.replay import make_meshcat, record_replay, save_replay

    assert threading.current_thread() is threading.main_thread()
    first = record_replay(
        load_scenario(scenarios_dir() / "single_joint_step.yaml"),
        tmp_path / "first.html",
        duration=0.2,
        camera=([0.3, -1.3, 0.0], [0.0, 0.0, -0.3]),
    )
    before = _commands(first.path.read_text())
    assert sum(b"/drake/visualizer/single_joint" in c for c in before) > 3
    assert any(b"set_animation" in c and b"single_joint" in c for c in before)
    meshcat = make_meshcat()
    assert meshcat is make_meshcat(), "make_meshcat() made a second server"
    assert any(m is meshcat for m in kept_meshcats())
    after = _commands(save_replay(meshcat, tmp_path / "blank.html").read_text())
    leftovers = [c[:120] for c in after if b"single_joint" in c or b"/drake/" in c]
    assert not leftovers, f"the cleared server still holds the previous recording: {leftovers}"
    camera = [c for c in before if b"set_property" in c and b"Cameras" in c]
    assert camera and not [c for c in after if c in camera], "the previous camera is kept"
    # Further recordings start no server (a Meshcat server is a thread of this process).
    threads = len(os.listdir("/proc/self/task"))
    for name in ("again", "x10"):
        record_replay(
            load_scenario(scenarios_dir() / "single_joint_step.yaml"),
            tmp_path / f"{name}.html",
            duration=0.2,
            exaggerate=10.0 if name == "x10" else 1.0,
        )
    assert len(os.listdir("/proc/self/task")) <= threads, "a recording started a new server"
    assert make_meshcat() is meshcat


def test_notebook_kernel_survives_gc_on_another_thread(tmp_path, monkeypatch):
    """A real kernel (this interpreter): cells make an inline replay and a live run
    through ej-drake's helpers, leave them in reference cycles, collect on another
    thread; the kernel must be alive for the next cell."""
    root = tmp_path / "jupyter"
    spec = root / "kernels" / "ej_drake_meshcat_threads"
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(
        json.dumps(
            {
                "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                "display_name": "ej-drake meshcat threads test",
                "language": "python",
            }
        )
    )
    monkeypatch.setenv("JUPYTER_PATH", str(root))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    cells = [
        """
        import gc, threading
        from IPython.display import display
        from pydrake.geometry import StartMeshcat
        from ej_drake.scenario import load_scenario, scenarios_dir
        from ej_drake.viz.live import replay_iframe, run_live
        from ej_drake.viz.replay import record_replay

        loaded = load_scenario(scenarios_dir() / "single_joint_step.yaml")
        class Holder: pass
        """,
        """
        h = Holder(); h.self = h
        h.replay = record_replay(loaded, "replay.html", duration=0.2)
        display(replay_iframe(h.replay))
        h.replay_x100 = record_replay(loaded, "x100.html", duration=0.2, exaggerate=100.0)
        display(replay_iframe(h.replay_x100))
        del h
        """,
        """
        h = Holder(); h.self = h
        h.meshcat = StartMeshcat()
        h.live = run_live(loaded, h.meshcat, duration=0.2, realtime_rate=0.0)
        del h
        """,
        """
        t = threading.Thread(target=gc.collect); t.start(); t.join()
        print("collected on", t.name)
        """,
        'print("kernel still alive")',
    ]
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(textwrap.dedent(c)) for c in cells]
    client = NotebookClient(
        nb,
        kernel_name="ej_drake_meshcat_threads",
        timeout=TIMEOUT,
        startup_timeout=TIMEOUT,
        resources={"metadata": {"path": str(tmp_path)}},
    )
    client.execute()  # DeadKernelError if the kernel aborted
    text = "\n".join(
        o.get("text", "")
        for c in nb.cells
        for o in c.get("outputs", [])
        if o.get("output_type") == "stream"
    )
    assert "collected on" in text and "kernel still alive" in text, text
    frames = [
        o
        for o in nb.cells[1].get("outputs", [])
        if o.get("output_type") == "display_data"
        and o["data"].get("text/html", "").startswith("<div><iframe srcdoc=")
    ]
    assert frames, "the replay was not displayed inline"
