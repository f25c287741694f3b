"""What a sweep point measures: named metrics computed from its run.

Each :class:`Metric` maps a :class:`~ej_drake.sweep.run.PointRun` (or, for a
point that did not build, the exception) to one number or yes/no. Values are
NaN where a metric cannot be measured (a failed point, no contact). Names are
what sweep files list under ``metrics:``.
"""

import dataclasses
import math
from typing import Callable, Dict, Optional

import numpy as np

NAN = float("nan")


@dataclasses.dataclass
class Metric:
    """A named measurement of one point."""

    unit: str
    description: str
    fn: Callable  # (PointRun, plan) -> value, called only for a point that ran
    kind: str = "float"  # "float" | "bool"
    # What it needs: "" (any run), "pendulum" (the sweep's pendulum impact) or
    # "ott" (an OttCompliance controller; NaN otherwise).
    needs: str = ""
    # For points that did not build: (exception) -> value (default NaN).
    on_error: Optional[Callable] = None


def _error_norm(run):
    return np.linalg.norm(run.log.error, axis=1)


def _settling_time(run, plan) -> float:
    log = run.log
    outside = np.abs(log.error).max(axis=1) > plan.settling_band
    if not outside.any():
        return 0.0
    k = int(np.flatnonzero(outside)[-1])
    if k == len(log.t) - 1 or run.diverged:
        return math.inf
    return float(log.t[k] - log.t[0])


def _impact_metric(index):
    """(settling time, impact time, peak error) entry ``index`` of the impact run."""

    def fn(run, plan):
        from ej_drake.analysis.contact import impact_settling

        return impact_settling(
            run.log, run.episodes or [], band_deg=math.degrees(plan.settling_band)
        )[index]

    return fn


# -- Ott (flexible base) ----------------------------------------------------------
def _ott_controller(run):
    c = run.built.controller
    return c if hasattr(c, "task") and hasattr(c, "assumptions") else None


def _ott_task_errors(run):
    c = _ott_controller(run)
    if c is None:
        return NAN, NAN
    n_task = c.task.n_task
    f0 = c.set_point + run.log.desired[-1, :n_task]
    e = c.task.evaluate(run.log.q[-1], f0)[0]
    return float(np.hypot(e[0], e[1])) if n_task == 3 else float(np.linalg.norm(e[:3])), float(
        abs(e[2])
    ) if n_task == 3 else float(np.linalg.norm(e[3:]))


def _report_of(run=None, error=None):
    if run is not None:
        c = _ott_controller(run)
        return None if c is None else c.assumptions
    err = error
    while err is not None:  # the builder re-raises with the file named; look inside
        report = getattr(err, "report", None)
        if report is not None:
            return report
        err = err.__cause__ or err.__context__
    return None


def _report_value(field):
    def fn(run, plan):
        r = _report_of(run=run)
        return NAN if r is None else float(getattr(r, field))

    def on_error(error):
        r = _report_of(error=error)
        return NAN if r is None else float(getattr(r, field))

    return fn, on_error


def _alpha(run, plan):
    r = _report_of(run=run)
    return NAN if r is None else float(r.alpha_g + r.alpha_c)


def _alpha_on_error(error):
    r = _report_of(error=error)
    return NAN if r is None else float(r.alpha_g + r.alpha_c)


def _local_contraction(run, plan):
    from ej_drake.controllers.ott import OttTask
    from ej_drake.controllers.ott.assumptions import contraction_at

    c = _ott_controller(run)
    if c is None or not len(c.task.passive):
        return NAN
    cfg, model = c.config, c.task.model
    task = OttTask(model, cfg.frame, cfg.task, model.plant.ToAutoDiffXd())
    f0 = c.set_point + run.log.desired[-1, : c.task.n_task]
    return float(contraction_at(task, run.log.q[-1], f0, c.K_d))


_contraction, _contraction_err = _report_value("contraction")


def _energy_margin(run, plan):
    """The energy audit of ``ej-drake check`` on the point's scenario
    (ej_drake.analysis.check): the closed loop without sampling or noise, excited by
    tau_ext at its hold (or along its trajectory), the storage function's balance
    S(t) - S(0) - supply(t) checked; the margin is minus the largest relative
    violation (>= -1e-3: passive within the integration tolerance). NaN without a
    registered storage function for the controller or when the check refuses."""
    from ej_drake.analysis.check import check_scenario

    result = check_scenario(run.built.loaded, audit=True)
    margin = result.get("energy_margin")
    return NAN if margin is None else float(margin)


METRICS: Dict[str, Metric] = {
    "max_error_norm": Metric(
        "rad",
        "max over time of ||q - q_d|| (measured joints)",
        lambda r, p: float(_error_norm(r).max()),
    ),
    "max_error": Metric(
        "rad",
        "max over time and joints of |q - q_d|",
        lambda r, p: float(np.abs(r.log.error).max()),
    ),
    "final_error_norm": Metric(
        "rad", "||q - q_d|| at the end of the run", lambda r, p: float(_error_norm(r)[-1])
    ),
    "rms_error_norm": Metric(
        "rad",
        "root mean square over time of ||q - q_d||",
        lambda r, p: float(np.sqrt(np.mean(_error_norm(r) ** 2))),
    ),
    "settling_time": Metric(
        "s",
        "time after which every |q - q_d| stays within settling_band (inf: not by the end)",
        _settling_time,
    ),
    "peak_torque": Metric(
        "Nm",
        "max over time and joints of the applied |motor torque|",
        lambda r, p: float(np.abs(r.log.motor_torque).max()),
    ),
    "energy_margin": Metric(
        "",
        "ej-drake check's energy audit of the point's loop (continuous, noise-free): "
        "minus the largest relative violation of S(t) - S(0) <= supply (>= -0.001 holds; "
        "NaN without a storage function); a few seconds per point",
        _energy_margin,
    ),
    "diverged": Metric(
        "",
        "the run diverged (state not finite or |q - q_d| > diverged_error)",
        lambda r, p: bool(r.diverged),
        kind="bool",
    ),
    "impact_settling_time": Metric(
        "s",
        "after the pendulum's first contact, the time until every link error stays "
        "within settling_band, up to the next contact (inf: not by then)",
        _impact_metric(0),
        needs="pendulum",
    ),
    "impact_time": Metric(
        "s", "time of the pendulum's first contact", _impact_metric(1), needs="pendulum"
    ),
    "impact_contacts": Metric(
        "",
        "number of contact episodes of the pendulum with the arm",
        lambda r, p: float(len(r.episodes or [])),
        needs="pendulum",
    ),
    "impact_peak_error": Metric(
        "deg", "largest link error after the first contact", _impact_metric(2), needs="pendulum"
    ),
    "ott_task_error": Metric(
        "m",
        "Ott: translational task error |f(q) - f_0| at the end (steady state)",
        lambda r, p: _ott_task_errors(r)[0],
        needs="ott",
    ),
    "ott_orientation_error": Metric(
        "rad",
        "Ott: orientation task error at the end",
        lambda r, p: _ott_task_errors(r)[1],
        needs="ott",
    ),
    "ott_contraction": Metric(
        "",
        "Ott: sampled sup of the K_b-norm of dT/dx_b, the contraction factor of the "
        "base estimate T (8) (< 1: a contraction); also for a refused controller",
        _contraction,
        needs="ott",
        on_error=_contraction_err,
    ),
    "ott_alpha": Metric(
        "",
        "Ott: alpha_g + alpha_c, the sampled Assumption 1-2 bound (< 1: the controller "
        "builds); also for a refused controller",
        _alpha,
        needs="ott",
        on_error=_alpha_on_error,
    ),
    "ott_local_contraction": Metric(
        "", "Ott: K_b-norm of dT/dx_b at the final state", _local_contraction, needs="ott"
    ),
}


def columns(plan) -> list:
    """Metric column names of a plan's table, "diverged" always included."""
    names = list(plan.metrics)
    return names if "diverged" in names else names + ["diverged"]


def evaluate(plan, run, error):
    """({metric: value}, [problems]) of one point (``run`` None when it did not
    build); a metric that raises is NaN and its exception is a problem (the row
    then says so)."""
    out, problems = {}, []
    for name in columns(plan):
        m = METRICS[name]
        if run is None:
            value = m.on_error(error) if m.on_error is not None else None
        else:
            try:
                value = m.fn(run, plan)
            except Exception as err:
                value = None
                problems.append(f"metric {name}: {type(err).__name__}: {err}")
        if m.kind == "bool":
            out[name] = None if value is None else bool(value)
        else:
            out[name] = NAN if value is None else float(value)
    return out, problems
