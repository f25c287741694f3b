"""Wiring of the fused control stack (:mod:`ej_drake.scenario.fused_stack`) around a
plant: the stack as its own system, or, on the compiled plant, run inside the
plant's update (the closed loop: one Python call per control period;
docs/plant.md).

Stack and plant as two systems (continuous, discrete, or a compiled plant in a batch):

    plant.measured_state -> control_stack -> motor_torque -> plant;   logger

The closed loop (``plant: compiled``, the stack fused, one scenario): the compiled
plant is built again with the stack inside
(:meth:`~ej_drake.plant.compiled_plant.CompiledElasticPlant.with_controller`), and
the run logger records its whole state vector (which holds z, u and desired), so
nothing else in the Diagram runs Python, and no system sits between the plant and
the logger. Its run is the
two-system run on the compiled plant to rounding (tests/test_closed_loop.py).
"""

from __future__ import annotations

import math

from pydrake.systems.primitives import Demultiplexer, VectorLogSink

from ej_drake.estimation.momentum_observer import make_momentum_observer
from ej_drake.plant.compiled_plant import CompiledElasticPlant
from ej_drake.scenario.fused_stack import BatchSampler, FusedControlStack, connect_fused_stack
from ej_drake.scenario.wiring import (
    RUN_LOG,
    add_plant_diagram,
    estimate_logger,
    run_logger,
    scenario_estimator,
    section,
)

#: BuiltScenario.stack of the closed loop.
CLOSED_LOOP = "closed_loop"


#: Most control periods per update the closed loop takes (``periods_per_update``).
MAX_PERIODS = 100


def whole_blocks(T: float, h: float, m: int) -> bool:
    """True if a run of T s from t = 0 is a whole number of blocks of m periods of h
    s *as Drake times them*: its periodic events at j (m h) (m h rounded first) land
    exactly where the periods' own events k h land at the end, count h, and count h
    is T's grid point (else the last block's publish would fall an ulp past T and
    its rows would be missing from the log)."""
    count = round(T / h)
    if count < 1 or abs(T / h - count) > 1e-9 or count % m:
        return False
    return (count // m) * (m * h) == count * h


def closed_loop_periods(loaded, duration=None, hook=None, meshcat=None, period=None) -> int:
    """Control periods per update M of a closed loop (scenario key
    ``periods_per_update``, P): 1 where M > 1 could not give the M = 1 run (an
    ``external_torque``, which the plant reads once per update; an ``extra`` hook
    of build_scenario, which may connect one (a ``plant_stand_in`` is allowed: the
    closed loop exists only if it is a compiled plant); ``probes``, which stop the run between
    updates; a ``log_period`` other than the control period; a start time other
    than 0; a ``meshcat`` drawing between updates; a run length, ``duration`` s or
    the scenario's, that is not a whole number of periods), else the largest
    divisor of the run's period count not above P whose blocks Drake times exactly
    (:func:`whole_blocks`). ``period``: the control period the diagram is built with
    (build_scenario's override), 1 if it is not the scenario's. (The stack must also
    be one the batch sampler runs: :meth:`~ej_drake.scenario.fused_stack.BatchSampler.of`.)"""
    sc = loaded.scenario
    want = min(int(sc.periods_per_update), MAX_PERIODS)
    h = sc.control_period
    T = sc.duration if duration is None else duration
    if want <= 1 or sc.plant != "compiled" or h <= 0 or meshcat is not None:
        return 1
    if period is not None and period != h:
        return 1
    if sc.external_torque is not None or hook not in (None, "plant_stand_in") or sc.probes:
        return 1
    if sc.log_period != h or float(sc.simulator.start_time) != 0.0 or not math.isfinite(T):
        return 1
    count = round(T / h)
    if count < 1 or abs(T / h - count) > 1e-9:
        return 1
    return max(m for m in range(1, min(want, count) + 1) if whole_blocks(T, h, m))


def closed_loop_loggers(builder, loaded, plant, observer: bool, prefix=""):
    """The run logger of a closed loop (and the observer's, with an ``observer``):
    (loggers {name: sink}, log blocks). The run logger records the plant's whole
    state vector [z; tau_e; u; d; r; s] (no Multiplexer evaluated at each sample);
    its blocks say where the state, the torque and the desired signal are. With M =
    ``plant.periods`` > 1 it records the plant's M rows [z; tau_e; u; d] every M
    periods (``closed_loop_block``; the blocks are columns of one row, and
    BuiltScenario.run_log_rows unfolds the samples)."""
    sc = loaded.scenario
    n = plant.layout.n_measured
    m = plant.periods
    whole = plant.output_port("closed_loop_state" if m == 1 else "closed_loop_block")
    sink = builder.AddNamedSystem(
        f"{prefix}log_run", VectorLogSink(whole.size(), publish_period=m * sc.log_period)
    )
    builder.Connect(whole, sink.get_input_port())
    nz = plant.output_port("state").size()
    a = nz + plant.layout.n_elastic
    blocks = {
        "state": slice(0, nz),
        "motor_torque": slice(a, a + n),
        "desired": slice(a + n, a + 6 * n),
    }
    loggers = {RUN_LOG: sink}
    if observer:  # the observer's estimate r: a logger of its own
        split = builder.AddNamedSystem(f"{prefix}controller_terms_split", Demultiplexer([6 * n, n]))
        builder.Connect(plant.output_port("controller_terms"), split.get_input_port())
        est = split.get_output_port(1)
        loggers["external_torque_estimate"] = estimate_logger(builder, prefix, sc, est)
    return loggers, blocks


def wire_fused(
    builder, loaded, plant, controller, model, info, period, limits, prefix, add_plant, periods=1
):
    """Add the scenario's fused stack around ``plant`` (into the plant on a compiled
    plant of its own, built again with the stack inside; the plant's Diagram is
    added to ``builder`` here when ``add_plant``), its run logger and the
    observer's logger. For a copy of a compiled batch only the stack is made (no
    loggers: :func:`ej_drake.scenario.batch.build_batch` builds the batch's plant
    with every copy's stack inside and adds them, :func:`closed_loop_loggers`).
    Returns (plant, stack, loggers {name: sink}, log blocks, stack kind):
    ``plant`` the one in the Diagram (on the closed loop: the plant built again);
    ``model`` the controller's ControllerModel (the observer's); ``periods`` the
    closed loop's control periods per update (:func:`closed_loop_periods`; 1 where
    the stack is not one the batch sampler runs)."""
    sc = loaded.scenario
    estimates = controller.HasInputPort("derivative_estimate")
    kalman = scenario_estimator(loaded, controller, plant) if estimates else None
    with section(loaded, "observer"):
        obs = make_momentum_observer(sc.observer, model, period) if sc.observer else None
    if isinstance(plant, CompiledElasticPlant) and (plant.batch or add_plant):
        stack = FusedControlStack(
            controller, info, kalman, sc.sensor_noise, plant.layout, limits, period, False, obs
        )
        if plant.batch:  # build_batch puts every copy's stack into the batch's plant
            return plant, stack, {}, {}, CLOSED_LOOP
        plant = plant.with_controller(
            stack, name=plant.diagram.get_name(), periods=periods, sampler=BatchSampler.of
        )
        builder.AddSystem(plant.diagram)
        loggers, blocks = closed_loop_loggers(builder, loaded, plant, obs is not None, prefix)
        return plant, stack, loggers, blocks, CLOSED_LOOP
    add_plant_diagram(builder, plant, add_plant)
    held = not plant.discrete
    # A stand-in for a real robot (real_sensors) measures with its own noise.
    noise = None if getattr(plant, "real_sensors", False) else sc.sensor_noise
    stack = FusedControlStack(
        controller, info, kalman, noise, plant.layout, limits, period, held, obs
    )
    loggers, blocks = wire_stack_apart(builder, loaded, plant, stack, prefix)
    return plant, stack, loggers, blocks, "fused"


def wire_stack_apart(builder, loaded, plant, stack, prefix=""):
    """Add a built fused ``stack`` as a system of its own (``prefix +
    "control_stack"``) between ``plant``'s measured_state and motor_torque, with
    the run logger (and the observer's): (loggers {name: sink}, log blocks)."""
    sc = loaded.scenario
    torque, desired, estimate = connect_fused_stack(builder, plant, stack, f"{prefix}control_stack")
    builder.Connect(torque, plant.input_port("motor_torque"))
    ports = [("state", plant.output_port("state")), ("desired", desired)]
    sink, blocks = run_logger(builder, prefix, sc.log_period, ports + [("motor_torque", torque)])
    loggers = {RUN_LOG: sink}
    if estimate is not None:
        loggers["external_torque_estimate"] = estimate_logger(builder, prefix, sc, estimate)
    return loggers, blocks
