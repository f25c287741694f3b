"""Points of a sweep run K at a time as one batch (the sweep file's ``batch: K``).

:func:`group_points` splits the points to run into tasks: points whose scenarios
share a shape (the same plant kind, ``compiled`` or ``discrete``, control period,
log period, start time and, compiled, integration scheme; no environment and no pendulum: what
:func:`ej_drake.scenario.batch.build_batch` needs) go together, K at most per
task; every other point is a task of its own. :func:`run_batch` is the task a
dask worker executes for a group: one :func:`~ej_drake.scenario.batch.build_batch`
and one :func:`~ej_drake.scenario.batch.simulate_batch` (with ``plant: compiled``
one Python call per control period steps every copy's plant), then every copy's
row from its own log, as :func:`ej_drake.sweep.run.run_point` makes it. A copy
equals its run alone (tests/test_compiled_batch.py), so a row is the point's row
alone, with two exceptions handled by running the point alone
(:func:`~ej_drake.sweep.run.run_point`): a copy whose log diverges (alone, the run
stops at the check that sees it, and its metrics are those of the shorter run), and
a batch that does not build or raises (every point of it then runs alone and
reports its own reason). Each row's ``wall_time`` is its share of the batch's.
"""

from __future__ import annotations

import time
from typing import List

import ej_drake
from ej_drake.sweep import points as pts
from ej_drake.sweep.run import PointRun, diverged_log, point_row, point_scenario, run_point


def batch_shape(plan, point):
    """What a point's scenario must share with the others of its batch (a hashable
    key), or None if the point runs alone (no batch, a pendulum, a plant that does not
    batch, an environment, a scenario that does not load)."""
    from ej_drake.scenario.batch import BATCH_PLANTS

    if plan.batch <= 1 or plan.pendulum is not None:
        return None
    try:
        loaded, _ = point_scenario(plan, point)
    except Exception:  # its own task reports why
        return None
    sc = loaded.scenario
    if sc.plant not in BATCH_PLANTS or sc.environment is not None or sc.control_period <= 0:
        return None
    scheme = sc.simulator.integration_scheme if sc.plant == "compiled" else ""
    return (sc.plant, sc.control_period, sc.log_period, sc.simulator.start_time, scheme)


def group_points(plan, points: List[pts.Point]) -> List[List[pts.Point]]:
    """The tasks of ``points``, in order of their first point (module docstring)."""
    groups, open_groups = [], {}
    for p in points:
        key = batch_shape(plan, p)
        if key is None:
            groups.append([p])
            continue
        g = open_groups.get(key)
        if g is None or len(g) >= plan.batch:
            g = open_groups[key] = []
            groups.append(g)
        g.append(p)
    return groups


def run_batch(plan, points: List[pts.Point]) -> List[dict]:
    """The table rows of a group of points (module docstring), in order."""
    if len(points) == 1 or plan.version != ej_drake.__version__:
        return [run_point(plan, p) for p in points]
    from ej_drake.scenario.batch import build_batch, simulate_batch

    t0 = time.perf_counter()
    try:
        loadeds = [point_scenario(plan, p)[0] for p in points]
        batch = build_batch(loadeds)
        logs = simulate_batch(batch)
    except Exception:  # the guard's SimulationDiverged too: every point alone, with its own reason
        return [run_point(plan, p) for p in points]
    share = (time.perf_counter() - t0) / len(points)
    rows = []
    for p, built, log in zip(points, batch.copies, logs):
        diverged, _ = diverged_log(log, plan.diverged_error)
        if diverged:  # alone it stops at the check that sees it: run it alone
            rows.append(run_point(plan, p))
            continue
        t1 = time.perf_counter()
        row = point_row(plan, p, PointRun(built, log, False, "", False), None, t1)
        row["wall_time"] += share
        rows.append(row)
    return rows
