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

A sweep that does not finish (interrupted by Ctrl-C or SIGTERM, a full disk, an
error) leaves ``DIR/FAILED`` saying why and how many points ``rows.jsonl`` keeps;
running the same command again resumes and removes it when the sweep is done. The
tables, figures and section are drawn into a temporary folder inside ``DIR`` and
moved in together at the end, so each is whole, and an interrupted sweep leaves
the ones of its last finished run (or none).
"""

import contextlib
import json
import logging
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Optional

from ej_drake.outputs import (
    FAILED,
    atomic_write_text,
    children_ignore_sigint,
    disk_full,
    failure_text,
    signals_deferred,
)
from ej_drake.sweep.batches import group_points, run_batch
from ej_drake.sweep.metrics import METRICS, columns
from ej_drake.sweep.run import warm_up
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
    with children_ignore_sigint():  # Ctrl-C while it starts: lost (docs/reliability.md)
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            # dask's own log lines, errors included (a point's error is its row's, and
            # an interrupted sweep's workers log a traceback for each heartbeat to the
            # scheduler that closed: CI's interrupt test saw one): critical ones only
            silence_logs=logging.CRITICAL,
        )
    try:
        client = Client(cluster)
        try:
            yield client, f"a LocalCluster of {n} process(es) on 127.0.0.1"
        finally:
            with signals_deferred():  # a second Ctrl-C must not orphan the workers
                client.close()
    finally:
        with signals_deferred():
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
    out = Path(out)
    store = ResultStore(out, loaded)
    try:
        return _run_sweep(loaded, out, store, scheduler, workers, progress, report)
    except BaseException as err:
        marker = _mark_unfinished(out, store, loaded, err)
        with contextlib.suppress(AttributeError):
            err.failed_marker = marker
        raise


def _mark_unfinished(out: Path, store, loaded, err) -> Optional[Path]:
    """Write ``out/FAILED`` for a sweep that did not finish; its path (None if it
    cannot be written)."""
    full = disk_full(err)
    if full is not None and not getattr(full, "output_dir", None):
        with contextlib.suppress(AttributeError):
            full.output_dir = str(out)
    done = sum(p.id in store.rows for p in loaded.points())
    text = failure_text(err).rstrip("\n")
    text += (
        f"\n{store.out / 'rows.jsonl'} keeps the {done} of {len(loaded.points())} points "
        "that finished; the tables, figures and section here (if any) are of the last "
        "finished run. Run the same command again to resume.\n"
    )
    with signals_deferred():
        try:
            atomic_write_text(out / FAILED, text)
            return out / FAILED
        except OSError:
            return None


def _run_sweep(loaded, out, store, scheduler, workers, progress, report) -> dict:
    from ej_drake.progress import ProgressBar

    t_start = time.perf_counter()
    points = loaded.points()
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
            futures = {  # one task per point, or per batch of points (sweep.batches)
                client.submit(
                    run_batch,
                    plan_f,
                    group,
                    pure=False,
                    key=f"ej-drake-point-{loaded.hash[:8]}-{group[0].id}",
                ): group
                for group in group_points(plan, todo)
            }
            info.update(_collect(futures, client, store, bar, t_run))
            if bar is not None:
                bar.close()
    rows = [store.rows[p.id] for p in points if p.id in store.rows]
    info["failed"] = sum(r["status"] == "failed" for r in rows)
    info["diverged"] = sum(r["status"] == "diverged" for r in rows)
    kinds = {m: METRICS[m].kind for m in columns(loaded.plan)}
    stage = Path(tempfile.mkdtemp(prefix=".ej-drake-partial-", dir=out))
    try:
        table = store.write_tables(points, columns(loaded.plan), kinds, folder=stage)
        info["wall_s"] = time.perf_counter() - t_start
        runs_path = out / "runs.json"
        runs = json.loads(runs_path.read_text()) if runs_path.is_file() else []
        runs.append(info)
        (stage / "runs.json").write_text(json.dumps(runs, indent=2))
        if report:
            from ej_drake.sweep.figures import write_figures
            from ej_drake.sweep.report import write_section

            figures = write_figures(loaded, table, stage)
            write_section(loaded, table, stage, figures, runs)
        with signals_deferred():  # all of them move in, then FAILED goes
            for path in sorted(stage.iterdir()):
                os.replace(path, out / path.name)
            with contextlib.suppress(FileNotFoundError):
                (out / FAILED).unlink()
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return info


def _collect(futures: dict, client, store, bar, t_run: float) -> dict:
    """Record rows as their points ({future: [point, ...]}) finish; cancel the rest on
    interruption."""
    from distributed import as_completed

    done = not_ok = 0
    total = sum(len(group) for group in futures.values())
    try:
        for fut in as_completed(list(futures)):
            try:
                rows = fut.result()
            except Exception as err:  # the task itself died (its worker lost mid-point)
                rows = [
                    {
                        "point_id": p.id,
                        "index": p.index,
                        "case": p.case,
                        **p.values,
                        "status": "failed",
                        "error": f"task lost: {type(err).__name__}: {err}",
                    }
                    for p in futures[fut]
                ]
            for row in rows:
                store.append(row)
            done += len(rows)
            not_ok += sum(row.get("status") != "ok" for row in rows)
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
