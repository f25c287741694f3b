"""Running a sweep on dask.distributed: every point an independent task.

:func:`run_sweep` expands the sweep, skips the points already in the output
folder (resume), and submits the others to a dask cluster: a ``LocalCluster`` of
single-threaded worker processes on 127.0.0.1 (one per core by default), or the
scheduler at ``scheduler`` (a cluster the user started with ``dask scheduler`` /
``dask worker``, or any deployment dask supports; its workers need ej-drake
installed and the sweep's scenario files at the same paths, shipped scenarios
always resolve; start them with ``--nthreads 1``: a point is CPU-bound Python that
holds the GIL, so threads of one process would only take turns). Rows are
recorded as they finish; at the end the tables, the figures and the report
section are written.

A cluster this module starts is closed when the sweep ends, fails or is
interrupted; a user's cluster is left running (its pending points are cancelled).
"""

import contextlib
import json
import logging
import os
import time
from pathlib import Path
from typing import Optional

from ej_drake.sweep.metrics import METRICS, columns
from ej_drake.sweep.run import run_point, warm_up
from ej_drake.sweep.store import ResultStore

#: Seconds to wait for the first worker of a user's scheduler.
WORKER_TIMEOUT = 60.0


def default_workers() -> int:
    """One worker per usable core."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def dask_client(scheduler: Optional[str] = None, workers: Optional[int] = None):
    """(Client, description) of a new LocalCluster (``workers`` processes, one
    thread each, on 127.0.0.1) or of the scheduler at ``scheduler``; the cluster
    it started is closed on exit."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout="30s")
        except OSError as err:
            raise ConnectionError(
                f"cannot reach the dask scheduler at {scheduler}: {err}"
            ) from None
        try:
            try:
                client.wait_for_workers(1, timeout=WORKER_TIMEOUT)
            except TimeoutError:
                raise ConnectionError(
                    f"no dask worker joined the scheduler at {scheduler} "
                    f"within {WORKER_TIMEOUT:g} s"
                ) from None
            n = len(client.scheduler_info(n_workers=-1)["workers"])
            yield client, f"the scheduler at {scheduler} ({n} worker(s) at the start)"
        finally:
            client.close()
        return
    n = workers or default_workers()
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    try:
        client = Client(cluster)
        try:
            yield client, f"a LocalCluster of {n} process(es) on 127.0.0.1"
        finally:
            client.close()
    finally:
        cluster.close()


def run_sweep(
    loaded,
    out: Path,
    scheduler: Optional[str] = None,
    workers: Optional[int] = None,
    progress: bool = True,
    report: bool = True,
) -> dict:
    """Run (or resume) a loaded sweep into ``out``; returns what ``runs.json``
    records of this run: points total / computed / reused, failed and diverged
    counts, the wall time (s) and the cluster.

    Raises SweepFolderError (a ValueError) if ``out`` holds a different sweep;
    ConnectionError if the scheduler cannot be reached.
    """
    from ej_drake.progress import ProgressBar

    t_start = time.perf_counter()
    out = Path(out)
    points = loaded.points()
    store = ResultStore(out, loaded)
    todo = [p for p in points if p.id not in store.rows]
    info = {
        "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "points": len(points),
        "computed": 0,
        "reused": len(points) - len(todo),
        "cluster": "none (resumed)",
    }
    if todo:
        with dask_client(scheduler, workers) as (client, what):
            info["cluster"] = what
            plan = loaded.plan
            client.run(warm_up, plan)  # imports and compiled kernels, once per worker
            plan_f = client.scatter(plan, broadcast=True, hash=False)
            bar = ProgressBar(loaded.name, unit="points", lines=10) if progress else None
            t_run = time.perf_counter()
            futures = {
                client.submit(
                    run_point, plan_f, p, pure=False, key=f"ej-drake-point-{loaded.hash[:8]}-{p.id}"
                ): p
                for p in todo
            }
            info.update(_collect(futures, client, store, bar, t_run))
            if bar is not None:
                bar.close()
    rows = [store.rows[p.id] for p in points if p.id in store.rows]
    info["failed"] = sum(r["status"] == "failed" for r in rows)
    info["diverged"] = sum(r["status"] == "diverged" for r in rows)
    kinds = {m: METRICS[m].kind for m in columns(loaded.plan)}
    table = store.write_tables(points, columns(loaded.plan), kinds)
    info["wall_s"] = time.perf_counter() - t_start
    runs_path = out / "runs.json"
    runs = json.loads(runs_path.read_text()) if runs_path.is_file() else []
    runs.append(info)
    runs_path.write_text(json.dumps(runs, indent=2))
    if report:
        from ej_drake.sweep.figures import write_figures
        from ej_drake.sweep.report import write_section

        figures = write_figures(loaded, table, out)
        write_section(loaded, table, out, figures, runs)
    return info


def _collect(futures: dict, client, store, bar, t_run: float) -> dict:
    """Record rows as their points ({future: point}) finish; cancel the rest on
    interruption."""
    from distributed import as_completed

    done = not_ok = 0
    total = len(futures)
    try:
        for fut in as_completed(list(futures)):
            try:
                row = fut.result()
            except Exception as err:  # the task itself died (its worker lost mid-point)
                p = futures[fut]
                row = {
                    "point_id": p.id,
                    "index": p.index,
                    "case": p.case,
                    **p.values,
                    "status": "failed",
                    "error": f"task lost: {type(err).__name__}: {err}",
                }
            store.append(row)
            done += 1
            not_ok += row.get("status") != "ok"
            if bar is not None:
                elapsed = time.perf_counter() - t_run
                eta = elapsed / done * (total - done)
                bar.update(
                    done, total, f"ETA {eta:.0f} s" + (f", {not_ok} not ok" if not_ok else "")
                )
    except BaseException:
        client.cancel(list(futures))
        raise
    return {"computed": done, "compute_s": time.perf_counter() - t_run}
