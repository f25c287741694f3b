"""Running one point of a sweep: scenario, simulation, metrics -> one table row.

:func:`run_point` is the task every dask worker executes. It never raises: a
point whose scenario does not build (a controller that refuses its gains or its
assumptions), whose simulation fails, or whose run diverges is a row with its
``status`` ("ok", "diverged" or "failed") and the reason in ``error``.

Each worker process keeps the base scenario of a sweep (loaded, with the sweep's
and the case's edits applied) in :data:`_BASES`, so a point costs one deep copy,
its axis values, one build and one simulation; the robot models themselves take
a few tens of milliseconds to build (measured: 0.03-0.06 s of a 1.7 s Giusti point),
and the imports and compiled (numba) kernels load once per process
(:func:`warm_up`).
"""

import copy
import dataclasses
import math
import os
import socket
import time
import traceback
from typing import Optional

import numpy as np

import ej_drake
from ej_drake.errors import SimulationDiverged
from ej_drake.sweep import points as pts

#: Per worker process: (plan key, case) -> base LoadedScenario with the edits applied.
_BASES: dict = {}


def _load_base(plan, case: str, cache: bool):
    from ej_drake.scenario.catalog import scenarios_dir
    from ej_drake.scenario.schema import LoadedScenario, load_scenario

    key = (plan.key, case)
    if cache and key in _BASES:
        return _BASES[key]
    ref = plan.base_ref
    loaded = load_scenario(ref if os.path.isabs(ref) else scenarios_dir() / ref)
    sc = copy.deepcopy(loaded.scenario)
    pts.apply_edits(sc, plan.edits)
    pts.apply_edits(sc, plan.case_edits.get(case, []))
    base = LoadedScenario(sc, loaded.path)
    if cache:
        _BASES[key] = base
    return base


def _target(path: str, scenario, pendulum):
    head, _, rest = path.partition(".")
    if head == pts.PENDULUM:
        if pendulum is None:
            raise ValueError(f"'{path}' needs the sweep's pendulum: section")
        return pendulum, rest
    return scenario, path


def point_scenario(
    plan, point, cache: bool = True, check: bool = True, probe: Optional[str] = None
):
    """(LoadedScenario, Pendulum or None) of a point: the base with the sweep's and
    the case's edits and the point's axis values, checked like a scenario file.
    ``probe``: only check that this axis path names a numeric field (ValueError
    says what is wrong)."""
    from ej_drake.scenario.schema import LoadedScenario, check_scenario

    base = _load_base(plan, point.case, cache)
    sc = copy.deepcopy(base.scenario)
    pendulum = copy.deepcopy(plan.pendulum)
    if probe is not None:
        target, sub = _target(probe, sc, pendulum)
        container, key, hint = pts.resolve(target, sub)
        current = container[key] if isinstance(container, list) else getattr(container, key)
        pts.convert(0.0, hint, current)
        return None, None
    for path, value in point.values.items():
        target, sub = _target(path, sc, pendulum)
        try:
            pts.set_path(target, sub, value)
        except ValueError as err:
            raise ValueError(f"{path}: {err}") from None
    if sc.payload is not None and sc.payload.mass == 0:  # an axis value 0 kg: no payload
        sc.payload = None
    if check:
        check_scenario(sc, "scenario")
        if pendulum is not None and not (pendulum.mass > 0 and math.isfinite(pendulum.mass)):
            raise ValueError(f"pendulum.mass must be finite and > 0 (kg), got {pendulum.mass}")
    return LoadedScenario(sc, base.path), pendulum


@dataclasses.dataclass
class PointRun:
    """A simulated point, what the metrics read."""

    built: object  # BuiltScenario
    log: object  # RunLog (cut where the run stopped)
    diverged: bool
    reason: str  # why it diverged or failed ("" if it ran to the end)
    failed: bool  # the simulator raised
    episodes: Optional[list] = None  # pendulum contact episodes [(t0, t1)] (s)


def _error_now(built, context):
    """(link error q_m - q_d (n_m,), plant state) at the context's time."""
    plant = built.plant
    x = plant.output_port("state").Eval(plant.diagram.GetMyContextFromRoot(context))
    d = built.source.GetOutputPort("desired").Eval(built.source.GetMyContextFromRoot(context))
    qi, _, _ = plant.state_layout()
    lay = plant.layout
    return np.asarray(x)[qi][lay.measured] - np.asarray(d)[: lay.n_measured], np.asarray(x)


def diverged_log(log, limit: float):
    """(diverged, reason) of a run's log: a state entry not finite, or a link error
    above ``limit`` (rad) at any sample."""
    finite = np.all(np.isfinite(log.q)) and np.all(np.isfinite(log.theta))
    if not finite:
        return True, "state not finite"
    if log.error.size and np.abs(log.error).max() > limit:
        k = int(np.argmax(np.abs(log.error).max(axis=1) > limit))
        return True, f"link error above {limit:g} rad at t = {log.t[k]:.3f} s"
    return False, ""


def simulate_point(loaded, pendulum, plan) -> PointRun:
    """Build and simulate a point's scenario (checking for divergence every
    ``plan.check_interval`` s of simulated time; a diverging run stops there)."""
    from ej_drake.errors import SimulationDiverged
    from ej_drake.scenario import build_scenario
    from ej_drake.scenario.run import advance, collect_log

    sc = loaded.scenario
    if pendulum is not None:
        # The impact test of Keppler's Fig. 5: the scenario's environment key.
        from ej_drake.analysis.contact import contact_episodes, logged_contact
        from ej_drake.scenario.changes import with_changes
        from ej_drake.scenario.environment import RopePendulum

        if sc.environment is None:
            loaded = with_changes(loaded, environment=RopePendulum(mass=float(pendulum.mass)))
        built = build_scenario(loaded)
        _, ctx, wall = advance(built, sc.duration)
        log = collect_log(built, ctx, wall)
        episodes = contact_episodes(log.t, logged_contact(built, ctx))
        div, why = diverged_log(log, plan.diverged_error)
        return PointRun(built, log, div, why, False, episodes)
    # The point stops every check_interval to read its error: one control period per
    # update (several would show the stop a state ahead of its time).
    from ej_drake.scenario.changes import with_changes

    built = build_scenario(with_changes(loaded, periods_per_update=1))
    start = float(sc.simulator.start_time)
    steps = max(1, int(math.ceil(sc.duration / plan.check_interval - 1e-9)))
    state = {"diverged": False, "reason": "", "ctx": None}

    def check(ctx):
        """At every check_interval: stop a point whose state is not finite or whose
        link error left the sweep's bound (True ends the run)."""
        state["ctx"] = ctx
        e, x = _error_now(built, ctx)
        if not np.all(np.isfinite(x)):
            state["diverged"], state["reason"] = (
                True,
                f"state not finite at t = {ctx.get_time():.3f} s",
            )
        elif e.size and np.abs(e).max() > plan.diverged_error:
            state["diverged"] = True
            state["reason"] = (
                f"link error {np.abs(e).max():.3g} rad > {plan.diverged_error:g} rad "
                f"at t = {ctx.get_time():.3f} s; stopped"
            )
        return state["diverged"]

    def initial_conditions(ctx):
        state["ctx"] = ctx  # the simulator's context: read after a failure too
        built.set_initial_conditions(ctx)

    t0 = time.perf_counter()
    failed = False
    stops = [start + min(sc.duration, k * plan.check_interval) for k in range(1, steps + 1)]
    try:  # the one run loop (its guard: minimum step, state bound, logs to disk)
        advance(
            built, sc.duration, initial_conditions=initial_conditions, stops=stops, at_stop=check
        )
    except (RuntimeError, SimulationDiverged) as err:
        # Drake's integrators give up on a blown-up state, or the guard stops it.
        failed = True
        t_fail = state["ctx"].get_time()
        state["reason"] = f"simulation failed at t = {t_fail:.4g} s: {_one_line(err)}"
    ctx = state["ctx"]
    diverged, reason = state["diverged"], state["reason"]
    log = collect_log(built, ctx, time.perf_counter() - t0)
    if failed:
        diverged = diverged_log(log, plan.diverged_error)[0]
    return PointRun(built, log, diverged, reason, failed)


def _one_line(err) -> str:
    text = " ".join(str(err).split())
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def run_point(plan, point) -> dict:
    """One table row of a point (module docstring): ``point_id``, ``index``,
    ``case``, the axis values, every metric, ``status``, ``error``, ``sim_time``
    (simulated s), ``wall_time`` (s, this point on its worker) and ``worker``."""
    t0 = time.perf_counter()
    run, error = None, None
    try:
        if plan.version != ej_drake.__version__:
            raise RuntimeError(
                f"this worker runs ej-drake {ej_drake.__version__}, the "
                f"sweep was started with {plan.version}"
            )
        loaded, pendulum = point_scenario(plan, point)
        run = simulate_point(loaded, pendulum, plan)
    except Exception as err:  # a row with its reason, never the end of the sweep
        error = err
    return point_row(plan, point, run, error, t0)


def point_row(plan, point, run: Optional[PointRun], error, t0: float) -> dict:
    """The table row of a point (:func:`run_point`) from its run (None if it raised
    ``error``); ``t0``: the perf_counter at which the point's work started (a batch
    of points, :mod:`ej_drake.sweep.batches`, sets each row's wall time to its share
    of the batch's)."""
    from ej_drake.sweep.metrics import evaluate

    row = {"point_id": point.id, "index": point.index, "case": point.case, **point.values}
    values, problems = evaluate(plan, run, error)
    row.update(values)
    if isinstance(error, SimulationDiverged):  # the guard stopped it (ej_drake.scenario.run)
        row["status"], row["error"] = "diverged", _one_line(error)
    elif error is None and problems:
        row["status"], row["error"] = "failed", "; ".join(problems)
    elif error is not None:
        row["status"], row["error"] = "failed", _one_line(error)
    elif run.failed:
        row["status"], row["error"] = "failed", run.reason
    elif run.diverged:
        row["status"], row["error"] = "diverged", run.reason or "diverged"
    else:
        row["status"], row["error"] = "ok", ""
    row["sim_time"] = (
        float(run.log.t[-1] - run.log.t[0])
        if (run is not None and len(run.log.t))
        else float("nan")
    )
    row["wall_time"] = time.perf_counter() - t0
    row["worker"] = _worker_name()
    return row


def warm_up(plan) -> str:
    """Load a sweep's base scenario and run it for a few steps in this process
    (imports, compiled kernels, model files), so the points that follow run warm.
    Returns "ok" or the reason it could not (the points then report theirs)."""
    try:
        case = next(iter(plan.case_edits), "")
        loaded, _ = point_scenario(plan, pts.Point(0, "", case, {}), check=False)
        from ej_drake.scenario import build_scenario
        from ej_drake.scenario.run import simulate

        sc = loaded.scenario
        short = max(2 * sc.control_period, 0.002)
        sc.duration = short
        simulate(build_scenario(loaded, duration=short), duration=short)
        return "ok"
    except Exception:  # warm-up is an optimisation only
        return traceback.format_exc(limit=1)
