"""Shared test helpers."""

import os
import shutil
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
#: longest, longest first (measured with ``--durations``; in seconds of one worker on
#: a quiet 2-core machine, roughly). xdist hands out groups in collection order, so
#: the long ones start first and the short files fill in behind them and the two
#: workers finish together. The order changes when a test runs, never what it checks.
LONGEST_FIRST = [
    "claims_ott",  # ~90 s: tests/test_claims.py, Ott's experiment
    "claims_keppler",  # ~80 s
    "test_bad_input.py",  # ~100 s of CLI subprocesses, two at a time
    "claims_giusti",  # ~45 s (plus the numba compile of Giusti's kernels)
    "test_giusti.py",
    "test_discrete_plant.py",
    "test_interrupts.py",
    "test_sweep.py",
    "test_replay_browser.py",
    "test_plant.py",
    "test_log_memory.py",
    "test_tutorials.py",
    "test_plugins.py",
    "test_meshcat_threads.py",
    "test_dynamics_derivatives.py",
    "test_docs.py",
    "test_ott.py",
    "test_reproduce.py",
]


def _group(item) -> str:
    mark = item.get_closest_marker("xdist_group")
    if mark is not None:
        return str(mark.args[0] if mark.args else mark.kwargs.get("name", "default"))
    return item.path.name


def pytest_collection_modifyitems(config, items):
    """Every test gets an xdist group: its file's name unless it names one (tests/
    test_claims.py puts each paper in its own), so ``--dist loadgroup`` keeps a file
    on one worker as ``--dist loadfile`` did (a module fixture is computed once) while
    the three papers' runs go to both workers. Then the longest groups go first."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.path.name))
    # A stable sort: within a group (a file) the tests keep their order.
    items.sort(key=lambda item: rank.get(_group(item), len(rank)))
