"""Shared test helpers."""

import os
import shutil
import subprocess
import sys
import time
import warnings

import pytest


def require_tool(name: str, install: str) -> str:
    """Path of an external program the test needs. Missing: the test FAILS where CI
    is set (.ci/run installs it) and is skipped, loudly, elsewhere."""
    path = shutil.which(name)
    if path:
        return path
    if os.environ.get("CI"):
        pytest.fail(f"`{name}` is needed (CI is set); install it: {install}")
    message = f"SKIPPED: `{name}` not found; install it to run this test ({install})"
    warnings.warn(message, stacklevel=2)
    pytest.skip(message)


#: Scheduling hint for pytest-xdist (``--dist loadgroup``): the groups that take
#: longest, longest first (measured with ``--durations``, summed per group; the
#: seconds are of a loaded shared 2-core machine, about 5x a quiet one's, and only
#: their order matters). xdist hands out groups in collection order, so the long
#: ones start first and the short files fill in behind them and the two workers
#: finish together. The order changes when a test runs, never what it checks. The
#: papers' full-length claims (tests/test_claims.py, groups ``claims_<paper>``) are
#: ``-m slow``; the fast suite runs tests/test_claims_short.py.
LONGEST_FIRST = [
    "claims_short_ott",  # ~190 s: tests/test_claims_short.py, Ott's shortened runs
    "test_hardware_lcm.py",  # ~250 s: two-process LCM runs (the hand_arm fixture's)
    "test_hardware_lcm.py:rest",  # ~130 s: the other two-process runs (SPLIT below)
    "test_interrupts.py",  # ~160 s
    "test_tutorials.py",  # ~155 s
    "test_live_meshcat.py",  # ~145 s
    "test_log_memory.py",  # ~135 s
    "claims_short_giusti",  # ~130 s
    "test_cli.py",  # ~115 s
    "claims_short_keppler",  # ~100 s
    "test_bad_input.py",  # ~100 s of CLI subprocesses, two at a time
    "test_reproduce.py",
    "test_replay_browser.py",
    "test_plant.py",
    "test_sweep.py",
    "claims_short_keppler_b",  # ~85 s
    "test_plugins.py",
    "claims_short_giusti_b",  # ~70 s
    "test_meshcat_threads.py",
    "test_analysis.py",
    "test_matplotlib_backend.py",
    "test_docs.py",
    "test_giusti.py",
    "test_discrete_plant.py",
    "test_dynamics_derivatives.py",
    "test_ott.py",
]

#: Files split into two groups (file -> a module fixture): the tests that use the
#: fixture stay in the file's group (it is computed once), the others form the
#: group ``<file>:rest``, which the other worker can run at the same time.
SPLIT = {"test_hardware_lcm.py": "hand_arm"}


def pytest_configure(config):
    """Before the xdist workers start (in the controlling process only): fill
    numba's cache in two processes side by side (tests/numba_warmup.py), so that no
    test process compiles a kernel another one is compiling too. Only when the
    whole suite runs (no paths given); EJ_DRAKE_WARMUP=0 turns it off, =1 forces it."""
    forced = os.environ.get("EJ_DRAKE_WARMUP")
    if hasattr(config, "workerinput") or forced == "0" or config.option.collectonly:
        return
    whole = [os.path.abspath(a) for a in config.args] == [str(config.rootpath / "tests")]
    if forced != "1" and not whole:
        return
    script = os.path.join(os.path.dirname(__file__), "numba_warmup.py")
    t0 = time.perf_counter()
    procs = [
        subprocess.Popen([sys.executable, script, family], stdout=subprocess.PIPE, text=True)
        for family in ("keppler", "rest")
    ]
    lines = [p.communicate()[0].strip() for p in procs]
    print(f"{'; '.join(lines)} (wall {time.perf_counter() - t0:.1f} s)", flush=True)


def _group(item) -> str:
    mark = item.get_closest_marker("xdist_group")
    if mark is not None:
        return str(mark.args[0] if mark.args else mark.kwargs.get("name", "default"))
    return item.path.name


def pytest_collection_modifyitems(config, items):
    """Every test gets an xdist group: its file's name unless it names one (tests/
    test_claims.py and test_claims_short.py put each paper in its own) or SPLIT
    splits the file, so ``--dist loadgroup`` keeps a file on one worker as ``--dist
    loadfile`` did (a module fixture is computed once) while the papers' runs go to
    both workers. Then the longest groups go first."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            name = item.path.name
            fixture = SPLIT.get(name)
            if fixture is not None and fixture not in getattr(item, "fixturenames", ()):
                name += ":rest"
            item.add_marker(pytest.mark.xdist_group(name))
    # A stable sort: within a group (a file) the tests keep their order.
    items.sort(key=lambda item: rank.get(_group(item), len(rank)))
