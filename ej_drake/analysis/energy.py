"""Energy audits: the dissipation inequality along nonlinear simulations.

A loop is passive from u = tau_ext to y with storage S >= S(x*) if, along every
motion,

    S(x(t)) - S(x(0)) <= W(t) = integral_0^t y^T u dt'.

:func:`audit_energy` simulates the continuous loop (control period 0), excited
by a smooth tau_ext (two sines per joint, amplitude set from the static
compliance so each joint moves about ``check.excitation_deflection``), integrates
the supply W with Drake's integrator (a state of :class:`SupplyIntegrator`) and
evaluates S after every integrator step (a Simulator monitor). It reports

* ``max_violation`` = max over 0 < t <= T of [S(t) - S(0) - W(t)] (<= 0
  holds); the margin is its negative;
* ``storage_drop`` = max_t [S(0) - S(t)] for audits that start at the
  equilibrium x*: a storage must be bounded below by S(x*) there, so this must be
  <= 0 too (an inverted pendulum held too softly satisfies the inequality with
  its physical energy, but that energy falls below S(x*): not a storage);

both relative to ``scale`` = max abs(W) + max abs(S - S(0)); the audit holds if both
are <= ``tol`` (integration error; default 1e-3).

A storage whose supply is not y^T tau_ext (Giusti's V = 1/2 r^T M r with the
supply r^T d, d = K J^-1 tau_ext + tau_ext_ddot) gives ``supply_rate``; the
audit then integrates that rate by the trapezoid rule over the integrator's
steps (a Simulator monitor; the step is capped at ``SUPPLY_MAX_STEP``) instead
of with the :class:`SupplyIntegrator` state.

A controller with the audit-only input ``external_torque_known`` (Keppler's
``known_external_torque``) gets [tau_ext; tau_ext_dot] of the excitation on it.

Storage functions come from the controller registry, keyed by the controller's
scenario config type: each controller's entry
(:class:`~ej_drake.controllers.registry.ControllerEntry`) declares its
:class:`~ej_drake.analysis.storage.StorageFunction` (the shipped ones are in
:mod:`ej_drake.controllers.storage`), read through
:data:`~ej_drake.analysis.storage.STORAGE_FUNCTIONS` and
:func:`~ej_drake.analysis.storage.storage_for`. A controller system may instead
carry a ``storage_function`` attribute holding one.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from typing import Optional

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from ej_drake.analysis.loop import check_port
from ej_drake.analysis.storage import (  # noqa: F401  (re-exported for callers)
    STORAGE_FUNCTIONS,
    StorageFunction,
    register_storage,
    storage_for,
)


# -- the supply integral ---------------------------------------------------------------
class SupplyIntegrator(LeafSystem):
    """W_dot = u^T y with y = Cx [q; v] + Cd desired (one continuous state W).

    Inputs ``u`` (n), ``link_state`` (2n), ``desired`` (5 n_m); output ``supply``
    W (J), which depends on the state only.
    """

    def __init__(self, Cx: np.ndarray, Cd: np.ndarray):
        super().__init__()
        self._Cx, self._Cd = np.asarray(Cx, float), np.asarray(Cd, float)
        n = self._Cx.shape[0]
        self._u = self.DeclareVectorInputPort("u", n)
        self._x = self.DeclareVectorInputPort("link_state", self._Cx.shape[1])
        self._d = self.DeclareVectorInputPort("desired", self._Cd.shape[1])
        self.DeclareContinuousState(1)
        self.DeclareVectorOutputPort(
            "supply", 1, self.CalcSupply, prerequisites_of_calc={self.xc_ticket()}
        )

    def CalcSupply(self, context, output: BasicVector):
        output.SetFromVector(context.get_continuous_state_vector().CopyToVector())

    def DoCalcTimeDerivatives(self, context, derivatives):
        y = self._Cx @ self._x.Eval(context) + self._Cd @ self._d.Eval(context)
        derivatives.get_mutable_vector().SetFromVector([float(self._u.Eval(context) @ y)])


def supply_selectors(port: str, n: int, measured, n_measured: int):
    """(Cx, Cd) of y = Cx [q; v] + Cd desired for the supply rate of a port."""
    check_port(port)
    Cx = np.zeros((n, 2 * n))
    Cd = np.zeros((n, 5 * n_measured))
    if port == "link_position":
        raise ValueError(
            "no energy audit for the link_position port (force to position is "
            "not passive, so there is no storage to audit)"
        )
    Cx[:, n:] = np.eye(n)
    if port == "tracking_error_velocity":
        for k, i in enumerate(measured):
            Cd[i, n_measured + k] = -1.0
    return Cx, Cd


#: max integrator step (s) of audits that integrate a ``supply_rate`` by the trapezoid rule
SUPPLY_MAX_STEP = 5e-4


def excitation_amplitudes(compliance: np.ndarray, deflection: float) -> np.ndarray:
    """tau_ext amplitude per joint moving it about ``deflection`` rad statically."""
    c = np.abs(np.diag(np.atleast_2d(compliance)))
    with np.errstate(divide="ignore"):
        a = np.where(c > 0, deflection / np.where(c > 0, c, 1.0), 1.0)
    return np.minimum(a, 1e4)


@dataclasses.dataclass
class EnergyAudit:
    """Result of :func:`audit_energy` (see the module docstring)."""

    holds: bool
    port: str
    max_violation: float  # J
    storage_drop: float  # J (hold audits; 0 along trajectories)
    scale: float  # J
    relative_violation: float
    relative_storage_drop: float
    tolerance: float
    duration: float
    steps: int
    along_trajectory: bool
    saturated: bool
    amplitudes: list
    reference: str
    note: str = ""
    supply: str = ""

    @property
    def margin(self) -> float:
        """-(largest relative violation of either condition); >= -tol holds."""
        return -max(self.relative_violation, self.relative_storage_drop)

    def to_json(self) -> dict:
        out = dataclasses.asdict(self)
        out["margin"] = self.margin
        return out


# Wall-clock limit of one audit (s): an unstable, diverging loop takes ever
# smaller steps; the audit then reports what it covered.
AUDIT_WALL_BUDGET = 60.0


def audit_energy(
    loaded,
    storage: StorageFunction,
    amplitudes: np.ndarray,
    duration: Optional[float] = None,
    tol: float = 1e-3,
    accuracy: float = 1e-6,
    x_equilibrium: Optional[np.ndarray] = None,
) -> EnergyAudit:
    """Simulate the continuous loop under a tau_ext excitation and audit S.

    Args:
        loaded: the scenario (LoadedScenario).
        storage: the controller's StorageFunction.
        amplitudes: tau_ext amplitude per robot joint (Nm or N).
        duration: simulated time (s); default ``check.audit_duration`` (along
            trajectories at most the scenario's duration).
        tol: allowed relative violation (integration error).
        accuracy: the integrator's accuracy for the audit (the scenario's
            integrator scheme, tightened to at most this).
        x_equilibrium: the continuous state of the analysis loop at its
            equilibrium (from the check, after Newton refinement); None: the
            builder's static equilibrium at q_d. Hold audits only.
    """
    from ej_drake.analysis.loop import build_analysis_loop, equilibrium_of, set_equilibrium
    from ej_drake.controllers.model import ControllerModel
    from ej_drake.errors import SimulationDiverged
    from ej_drake.scenario.disturbance import SineTorque
    from ej_drake.scenario.robots import scenario_robots
    from ej_drake.scenario.run import advance

    sc = loaded.scenario
    port = storage.port
    amplitudes = np.asarray(amplitudes, float)
    lay = ControllerModel.from_robot(scenario_robots(loaded)[0]).layout
    n = lay.n
    eq = equilibrium_of(loaded, lay.n_measured)
    # Two sines per joint; the excitation starts at 0 at the audit's start time
    # (phase -w t_begin). A controller with external_torque_known (Keppler's
    # audit-only variant) is given it and its rate (the builder wires it).
    t_begin = float(sc.simulator.start_time) if storage.along_trajectory else eq.time
    k = np.arange(n)
    freqs = np.concatenate([2 * np.pi * (0.7 + 0.31 * k), 2 * np.pi * (3.1 + 1.3 * k)])
    excitation = SineTorque(
        amplitude=(np.concatenate([amplitudes, amplitudes]) / 2).tolist(),
        frequency=freqs.tolist(),
        phase=(-freqs * t_begin).tolist(),
    )
    handles = {}

    def extra(builder, built):
        Cx, Cd = supply_selectors(port, n, lay.measured, lay.n_measured)
        sup = builder.AddNamedSystem("supply_integrator", SupplyIntegrator(Cx, Cd))
        builder.Connect(built.external_torque, sup.GetInputPort("u"))
        plant = built.plant
        builder.Connect(plant.diagram.GetOutputPort("link_state"), sup.GetInputPort("link_state"))
        builder.Connect(built.source.GetOutputPort("desired"), sup.GetInputPort("desired"))
        handles["supply"] = sup

    built = build_analysis_loop(loaded, port, extra=extra, external_torque=excitation)
    sup = handles["supply"]
    cfg = copy.copy(sc.simulator)
    cfg.accuracy = min(cfg.accuracy, accuracy)
    if storage.supply_rate is not None:
        cfg.max_step_size = min(cfg.max_step_size, SUPPLY_MAX_STEP)
    sat = built.saturation

    tau_of = excitation.evaluator(n)

    def custom_rate(ctx):
        t = ctx.get_time()
        tau, tau_d, tau_dd = (tau_of(t, order) for order in range(3))
        return float(storage.supply_rate(built, ctx, tau, tau_d, tau_dd))

    rec = {}

    def initial_conditions(context):
        # At the start time (advance set it): the trajectory's initial conditions,
        # or the hold's equilibrium; the supply integral starts at 0.
        if storage.along_trajectory:
            built.set_initial_conditions(context)
        else:
            set_equilibrium(built, context, eq, refine=False)
            if x_equilibrium is not None:
                x = context.get_continuous_state_vector().CopyToVector()
                x[: len(x_equilibrium)] = x_equilibrium
                context.SetContinuousState(x)
        sup.GetMyMutableContextFromRoot(context).SetContinuousState([0.0])
        t = context.get_time()
        rec.update(
            S0=storage.storage(built, context),
            viol=-np.inf,
            drop=-np.inf,
            W=0.0,
            dS=0.0,
            steps=0,
            sat=False,
            t0=t,
            t_prev=t,
            t_last=t,
            rate_prev=None if storage.supply_rate is None else custom_rate(context),
            W_custom=0.0,
        )

    if storage.along_trajectory:
        T = min(sc.duration, sc.check.audit_duration) if duration is None else float(duration)
    else:
        T = sc.check.audit_duration if duration is None else float(duration)
    wall_start = time.perf_counter()

    def monitor(ctx):
        rec["t_last"] = ctx.get_time()
        if ctx.get_time() <= rec["t0"]:
            return EventStatus.Succeeded()  # the start itself: S - S(0) - W = 0
        if time.perf_counter() - wall_start > AUDIT_WALL_BUDGET:
            rec["budget"] = True
            return EventStatus.ReachedTermination(built.diagram, "audit wall-time budget")
        S = storage.storage(built, ctx)
        if storage.supply_rate is None:
            W = float(sup.GetMyContextFromRoot(ctx).get_continuous_state_vector()[0])
        else:  # trapezoid over the integrator step
            t, rate = ctx.get_time(), custom_rate(ctx)
            rec["W_custom"] += 0.5 * (rate + rec["rate_prev"]) * (t - rec["t_prev"])
            rec["t_prev"], rec["rate_prev"] = t, rate
            W = rec["W_custom"]
        dS = S - rec["S0"]
        rec["viol"] = max(rec["viol"], dS - W)
        rec["drop"] = max(rec["drop"], -dS)
        rec["W"] = max(rec["W"], abs(W))
        rec["dS"] = max(rec["dS"], abs(dS))
        rec["steps"] += 1
        if sat is not None and not rec["sat"]:
            u_in = sat.get_input_port().Eval(sat.GetMyContextFromRoot(ctx))
            u_out = sat.get_output_port().Eval(sat.GetMyContextFromRoot(ctx))
            rec["sat"] = bool(np.any(np.abs(np.asarray(u_in) - np.asarray(u_out)) > 0))
        return EventStatus.Succeeded()

    note = ""
    try:  # the one run loop, with the minimum-step and state guard
        # Along the trajectory from the start time; a hold from its equilibrium's
        # time (set_equilibrium sets it).
        t_begin = float(sc.simulator.start_time) if storage.along_trajectory else eq.time
        _, context, _ = advance(
            built,
            until=t_begin + T,
            config=cfg,
            initial_conditions=initial_conditions,
            monitor=monitor,
        )
        rec["t_last"] = context.get_time()
    except (RuntimeError, SimulationDiverged) as err:
        # An unstable loop may blow up: audit what was simulated.
        msg = err.reason if isinstance(err, SimulationDiverged) else err
        note = f"simulation stopped at t = {rec['t_last'] - rec['t0']:.3g} s: {msg}"
    if rec.get("budget"):
        note = (note + "; " if note else "") + (
            f"stopped by the {AUDIT_WALL_BUDGET:g} s wall-time budget at "
            f"t = {rec['t_last'] - rec['t0']:.3g} s of {T:g} s (audited up to there)"
        )
    scale = rec["W"] + rec["dS"]
    scale = scale if scale > 0 else 1.0
    drop = 0.0 if storage.along_trajectory else rec["drop"]
    rel_v, rel_d = rec["viol"] / scale, drop / scale
    if rec["sat"]:
        note = (
            note + "; " if note else ""
        ) + "actuator saturation was active (the PD storage assumes unsaturated torques)"
    return EnergyAudit(
        holds=bool(rel_v <= tol and rel_d <= tol),
        port=port,
        max_violation=float(rec["viol"]),
        storage_drop=float(drop),
        scale=float(scale),
        relative_violation=float(rel_v),
        relative_storage_drop=float(rel_d),
        tolerance=tol,
        duration=float(rec["t_last"] - rec["t0"]),
        steps=int(rec["steps"]),
        along_trajectory=storage.along_trajectory,
        saturated=bool(rec["sat"]),
        amplitudes=[float(a) for a in amplitudes],
        reference=storage.reference,
        note=note,
        supply=storage.supply
        or ("y^T tau_ext, y = " + port + " (integrated by Drake's integrator)"),
    )
