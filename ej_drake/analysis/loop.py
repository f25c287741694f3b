"""The continuous analysis loop of a scenario: ports, equilibrium, build.

Every analysis (linearization, passivity, energy audit) works on the
continuous-time version of a scenario's closed loop: the scenario built by the
one builder with ``control_period=0`` (no ZeroOrderHold) and no initial offset.
The passivity input u is the plant's ``external_torque`` (tau_ext, all robot
joints, robot-local generalized forces), exported through the builder's
``extra`` hook as ``passivity_input``; the output y is selected from the plant's
``link_state`` [q; v] by a MatrixGain and exported as ``passivity_output``:

============================  ===========================  ============================
port                          y                            use
============================  ===========================  ============================
``link_velocity``             v                            default: tau_ext -> v
``tracking_error_velocity``   v - qd_d                     Keppler's port for tracking
``link_position``             q - q*                       never passive (negative control)
============================  ===========================  ============================

At the equilibrium (a hold, qd_d = 0) the tracking-error port linearizes to
the same (A, B, C, D) as ``link_velocity``; the difference matters along
trajectories (energy audits).

The equilibrium: a ``Hold`` trajectory's posture, else the trajectory's final
hold (via points: q_d at the end of the final hold; a filtered step: its goal,
taken at t0 + 60 / (zeta w) where the filter's transient is below 1e-20).
The analysis copy (:func:`analysis_scenario`) drops sensor noise and makes a
sampled estimator continuous (its continuous-time equivalent).

The state there is the one :meth:`BuiltScenario.set_initial_conditions` gives
(static equilibrium at q_d, no initial offset) when that is an equilibrium of
the loop (a motor PD); otherwise (Ott, whose ``desired`` is a task-space offset)
the loop's final equilibrium: the scenario's own motion simulated on the
continuous loop, then refined by Newton steps (:func:`set_equilibrium`).
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Optional

import numpy as np
from pydrake.systems.primitives import MatrixGain

from ej_drake.plant.compiled_kernel import OWN_SCHEMES

PORTS = ("link_velocity", "tracking_error_velocity", "link_position")
INPUT_PORT = "passivity_input"
OUTPUT_PORT = "passivity_output"
POSITION_PORT = "link_position_output"


def check_port(port: str, where=None) -> str:
    """``port`` if it is a passivity port (PORTS), else a ScenarioError keyed
    check.port (``where``: the file, if known)."""
    if port not in PORTS:
        from ej_drake.errors import ScenarioError

        raise ScenarioError(
            f"unknown passivity port '{port}'",
            file=where,
            key="check.port",
            allowed="one of " + ", ".join(PORTS),
        )
    return port


def output_selector(port: str, n: int) -> np.ndarray:
    """Rows of y = Sel [q; v] (n x 2n) for a port (the linearization's C)."""
    check_port(port)
    if port == "link_position":
        return np.hstack([np.eye(n), np.zeros((n, n))])
    return np.hstack([np.zeros((n, n)), np.eye(n)])


@dataclasses.dataclass
class Equilibrium:
    """Where the loop is analysed."""

    time: float  # context time (s) at which desired is evaluated
    q_d: np.ndarray  # the first n_m entries of desired there (rad; a task offset for Ott)
    kind: str  # "hold" or "final hold"
    description: str
    motion_end: float = 0.0  # time (s) by which the scenario's motion is over


def continuous_estimator(spec):
    """The continuous-time version (``period`` 0) of a sampled KinematicKalman entry.

    A discrete filter's measurement covariance R per sample of period T is the
    sampled version of a continuous measurement-noise spectral density R T (and
    its process noise is already the Van Loan discretization of the continuous
    intensity), so the continuous equivalent keeps ``snap_intensity`` and scales
    the measurement std by sqrt(T): the steady-state gains and the filter poles
    then agree with the discrete filter's (log z) / T up to O(T). Keeping the
    std unchanged instead would give a continuous filter about sqrt(sqrt(1/T))
    times slower (a different estimator). The low-pass cutoff is unchanged.
    """
    if spec is None or not spec.period > 0:
        return spec
    root = float(np.sqrt(spec.period))
    return dataclasses.replace(
        spec,
        period=0.0,
        position_std=spec.position_std * root,
        velocity_std=spec.velocity_std * root,
    )


def analysis_scenario(loaded):
    """A copy of ``loaded`` for analysis: with the continuous plant (under Drake's
    runge_kutta3 where the scenario names one of the compiled plant's own schemes),
    without sensor noise and without the scenario's external torque (exogenous
    disturbances, not part of the loop's dynamics: the loop's input tau_ext is the
    analysis's own, exported or driven by an audit) and with a sampled estimator
    replaced by its continuous-time equivalent (:func:`continuous_estimator`). The
    control period is overridden to 0 at build time."""
    from ej_drake.scenario.changes import with_changes

    sc = loaded.scenario
    own = sc.simulator.integration_scheme in OWN_SCHEMES  # the compiled plant's only
    return with_changes(
        loaded,
        plant="continuous",  # the analyses linearize the continuous loop
        sensor_noise=None,
        external_torque=None,
        estimator=continuous_estimator(sc.estimator),
        **({"simulator__integration_scheme": "runge_kutta3"} if own else {}),
    )


def equilibrium_of(loaded, n_measured: int) -> Equilibrium:
    """The hold posture, or the trajectory's final hold (module docstring)."""
    from ej_drake.trajectories import make_trajectory_source

    sc = loaded.scenario
    _, info = make_trajectory_source(sc.trajectory, n_measured, base_dir=loaded.base_dir)
    t0 = float(sc.simulator.start_time)
    if info.kind == "hold":
        return Equilibrium(t0, info.q_final.copy(), "hold", "hold posture q_d")
    if info.kind == "filtered_step":
        s = info.spec
        t = float(s.t0 + 60.0 / (s.damping_ratio * s.natural_frequency))
        return Equilibrium(
            t,
            info.q_final.copy(),
            "final hold",
            f"filtered step goal (t = {t:.4g} s)",
            float(info.t_end),
        )
    t = max(float(info.t_end), t0)
    q = np.asarray(info.evaluate(t)[:n_measured], float)
    return Equilibrium(t, q, "final hold", f"final hold q_d(T), T = {t:.4g} s", t)


def export_passivity_ports(port: str, then: Optional[Callable] = None) -> Callable:
    """A builder ``extra`` hook exporting tau_ext and the port's output (and the
    link positions, for static compliances). ``then(builder, built)`` adds more."""
    check_port(port)

    def extra(builder, built):
        plant = built.plant
        n = plant.layout.n
        builder.ExportInput(plant.diagram.GetInputPort("external_torque"), INPUT_PORT)
        link = plant.diagram.GetOutputPort("link_state")
        for name, sel in (
            (OUTPUT_PORT, output_selector(port, n)),
            (POSITION_PORT, output_selector("link_position", n)),
        ):
            gain = builder.AddNamedSystem(f"{name}_selector", MatrixGain(sel))
            builder.Connect(link, gain.get_input_port())
            builder.ExportOutput(gain.get_output_port(), name)
        if then is not None:
            then(builder, built)

    return extra


def build_analysis_loop(
    loaded,
    port: str,
    extra: Optional[Callable] = None,
    robot_map: Optional[Callable] = None,
    external_torque=None,
):
    """The continuous loop (control period 0) with the passivity ports exported,
    through the one builder. ``extra`` replaces the export (then no
    ``passivity_input`` is exported); ``robot_map`` changes the plant's and the
    controller's robot (build_scenario); ``external_torque`` (an entry of the
    scenario key, e.g. the energy audit's !SineTorque) drives the plant's
    external_torque input instead of the scenario's own, which the analysis copy
    drops (:func:`analysis_scenario`)."""
    from ej_drake.scenario import build_scenario
    from ej_drake.scenario.changes import with_changes

    a = analysis_scenario(loaded)
    if external_torque is not None:
        a = with_changes(a, external_torque=external_torque)
    if extra is None:
        hook = export_passivity_ports(port)
    else:
        hook = extra
    return build_scenario(a, control_period=0.0, extra=hook, robot_map=robot_map)


def _fix_inputs(diagram, context) -> None:
    for i in range(diagram.num_input_ports()):
        p = diagram.get_input_port(i)
        if not p.HasValue(context):
            p.FixValue(context, np.zeros(p.size()))


def _initial_conditions(built, context, with_offset: bool) -> None:
    """The builder's initial conditions at the context's time, with or without the
    scenario's initial_offset (``built`` holds the analysis copy of the scenario)."""
    sc = built.scenario
    saved = sc.initial_offset
    if not with_offset:
        sc.initial_offset = []
    try:
        built.set_initial_conditions(context)
    finally:
        sc.initial_offset = saved


def set_equilibrium(
    built,
    context,
    eq: Equilibrium,
    refine: bool = True,
    settle_time: float = 5.0,
    tol: float = 1e-8,
) -> dict:
    """Put ``context`` at the loop's equilibrium at time ``eq.time``.

    First the builder's static equilibrium at q_d (no initial offset): exact for
    a motor PD. If max abs(x_dot) there exceeds ``tol`` (1 + max abs(x)), e.g. Ott's
    controller, whose ``desired`` is a task-space offset, the scenario's own
    motion is simulated on the continuous loop from its initial conditions until
    ``eq.motion_end + settle_time`` and Newton steps at ``eq.time`` refine the
    final state ("the final equilibrium"). Returns {"method", "residual_initial",
    "residual", "converged"}.
    """
    from ej_drake.analysis.linearize import check_continuous, refine_equilibrium
    from ej_drake.scenario.run import advance

    diagram = built.diagram
    context.SetTime(eq.time)
    _initial_conditions(built, context, with_offset=False)
    _fix_inputs(diagram, context)

    def residual(ctx):
        xdot = diagram.EvalTimeDerivatives(ctx).CopyToVector()
        x = ctx.get_continuous_state_vector().CopyToVector()
        r = float(np.max(np.abs(xdot))) if xdot.size else 0.0
        return r, r <= tol * (1.0 + (float(np.max(np.abs(x))) if x.size else 0.0))

    r0, ok = residual(context)
    out = {
        "method": "static equilibrium at q_d (builder's initial conditions)",
        "residual_initial": r0,
        "residual": r0,
        "converged": ok,
    }
    if ok or not refine:
        return out
    check_continuous(diagram, context)
    # Near an equilibrium (a small residual, e.g. a controller's model mismatch):
    # Newton steps from the static guess, accepted if they stay close to it.
    x_guess = context.get_continuous_state_vector().CopyToVector()
    refine_equilibrium(diagram, context, tol=tol)
    r, ok = residual(context)
    x_new = context.get_continuous_state_vector().CopyToVector()
    if ok and np.max(np.abs(x_new - x_guess)) < 0.05:
        out.update(
            method="static equilibrium at q_d, then Newton steps", residual=r, converged=True
        )
        return out
    context.SetContinuousState(x_guess)
    sc = built.scenario

    def start(ctx):
        _initial_conditions(built, ctx, with_offset=True)
        _fix_inputs(diagram, ctx)

    t_end = max(eq.motion_end, sc.simulator.start_time) + settle_time
    _, sim_ctx, _ = advance(built, until=t_end, diagram=diagram, initial_conditions=start)
    context.SetContinuousState(sim_ctx.get_continuous_state_vector().CopyToVector())
    refine_equilibrium(diagram, context, tol=tol)
    r, ok = residual(context)
    out.update(
        method=(
            f"final equilibrium of the scenario's motion (continuous loop simulated "
            f"to t = {t_end:.4g} s, then Newton steps)"
        ),
        residual=r,
        converged=ok,
    )
    return out
