"""Batches: K independent copies of a scenario in one Diagram, one plant system.

Sweeps run many short simulations of one scenario with a few fields changed
(payload, gains, model error, noise seed). Each run pays fixed costs per simulated
step (the Simulator's event handling, the plant's step and its Python call); in a
batch, the K robots share one plant: with ``plant: discrete`` one discrete
MultibodyPlant (one SAP solve for all, collisions between the copies filtered out;
each copy keeps its own rotors and transmission gains, so that it computes bit for
bit what it computes alone), with ``plant: compiled`` one
:class:`~ej_drake.plant.compiled_batch.BatchedCompiledPlantSystem` (one Python call
and one numba kernel per control period for all K, each copy stepped by the single
compiled plant's own kernel on its own model; docs/plant.md). Copies with the same
trajectory entry share one trajectory source, and every copy
keeps its own controller, estimator, noise, external torque, saturation and
logger (:func:`wire_scenario`), so copy k's log is the same run as the scenario
simulated alone on its plant (tests/test_discrete_plant.py,
tests/test_compiled_batch.py).

The copies must agree on what is shared: one plant kind, ``plant: discrete`` or
``plant: compiled`` (a batch steps one plant; no mixtures), the same time step (the
control period), the same Simulator settings and start time, and no environment
bodies; what the compiled plant refuses alone it refuses in a batch (one line).
Durations may differ: the batch runs to the longest and each log is cut at its own
duration. A copy that diverges does not stop the others (its states stay
independent); the run stops only if Drake raises.

    batch = build_batch([loaded_a, loaded_b, ...])
    logs = simulate_batch(batch)           # one RunLog per copy
"""

from __future__ import annotations

import dataclasses
from typing import List, Optional, Sequence

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder

from ej_drake.plant.compiled_batch import make_compiled_elastic_plants
from ej_drake.plant.discrete_plant import make_discrete_elastic_plants
from ej_drake.scenario.builder import BuiltScenario, section, wire_scenario
from ej_drake.scenario.disturbance import add_external_torque, check_known_torque
from ej_drake.scenario.fused_stack import BatchSampler
from ej_drake.scenario.fused_wiring import (
    CLOSED_LOOP,
    closed_loop_loggers,
    closed_loop_periods,
    wire_stack_apart,
)
from ej_drake.scenario.robots import plant_step, scenario_robots
from ej_drake.scenario.run import RunLog, collect_log
from ej_drake.scenario.schema import LoadedScenario


@dataclasses.dataclass
class Batch:
    """A built batch: the shared Diagram and one BuiltScenario per copy."""

    diagram: Diagram
    copies: List[BuiltScenario]

    @property
    def size(self) -> int:
        return len(self.copies)


#: The plant kinds a batch can share.
BATCH_PLANTS = ("discrete", "compiled")


def _check_shared(loadeds: Sequence[LoadedScenario]):
    first = loadeds[0].scenario
    for k, ld in enumerate(loadeds):
        sc = ld.scenario
        where = f"batch copy {k} ({ld.path or ld.name})"
        if sc.plant not in BATCH_PLANTS:
            raise ValueError(
                f"{where}: plant: a batch needs plant: discrete or compiled, got '{sc.plant}'"
            )
        if sc.plant != first.plant:
            raise ValueError(
                f"{where}: plant: '{sc.plant}' differs from copy 0's '{first.plant}' "
                "(a batch steps one plant)"
            )
        if sc.environment is not None:
            raise ValueError(f"{where}: environment: a batch has no environment bodies")
        for key in ("control_period", "plant_time_step", "log_period"):
            if getattr(sc, key) != getattr(first, key):
                raise ValueError(
                    f"{where}: {key}: {getattr(sc, key)} differs from copy 0's "
                    f"{getattr(first, key)} (a batch shares one plant and clock)"
                )
        if sc.simulator.start_time != first.simulator.start_time:
            raise ValueError(f"{where}: simulator.start_time differs from copy 0's")
        scheme = sc.simulator.integration_scheme
        if sc.plant == "compiled" and scheme != first.simulator.integration_scheme:
            raise ValueError(
                f"{where}: simulator.integration_scheme: '{scheme}' differs from copy 0's "
                f"'{first.simulator.integration_scheme}' (a compiled batch steps one scheme)"
            )


def build_batch(
    loadeds: Sequence[LoadedScenario], duration: Optional[float] = None, robot_map=None
) -> Batch:
    """Build K scenarios as one Diagram (module docstring). ``duration`` (s) overrides
    every copy's run length (the horizon its sensor noise is drawn for); ``robot_map``
    maps every copy's simulated and controller robot, as build_scenario's does."""
    loadeds = list(loadeds)
    if not loadeds:
        raise ValueError("build_batch needs at least one scenario")
    _check_shared(loadeds)
    first = loadeds[0]
    period = first.scenario.control_period
    step = plant_step(first, period)
    robots = [scenario_robots(ld, robot_map=robot_map) for ld in loadeds]
    builder = DiagramBuilder()
    args = ([r for r, _ in robots], step, [ld.scenario.payload for ld in loadeds])
    pushed = [k for k, ld in enumerate(loadeds) if ld.scenario.external_torque is not None]
    scheme = first.scenario.simulator.integration_scheme  # the compiled plant's
    try:
        if first.scenario.plant == "compiled":  # reads the inputs of the copies pushed only
            plant_diagram, plants = make_compiled_elastic_plants(
                *args, external=pushed, scheme=scheme
            )
        else:
            plant_diagram, plants = make_discrete_elastic_plants(*args)
    except ValueError as err:
        raise ValueError(f"{first.path or first.name}: {err}") from err
    copies, sources = [], []
    compiled = first.scenario.plant == "compiled"
    # A compiled batch's copies whose stack is fused run inside the batch's one plant
    # system (the closed loop): that plant is built once every copy is wired. A copy
    # wired modular needs the plant now: it is added then, and every fused stack
    # becomes a system of its own.
    shared = _AddOnce(builder, plant_diagram)
    if not compiled:
        shared()
    for k, (ld, plant, (_, ctrl_robot)) in enumerate(zip(loadeds, plants, robots)):
        run = ld.scenario.duration if duration is None else duration
        built = wire_scenario(
            builder,
            ld,
            plant,
            ctrl_robot,
            period,
            duration=run,
            prefix=f"{k}/",
            shared_sources=sources,
            add_plant=shared,
        )
        copies.append(built)
    # the run simulate_batch makes: to the longest copy's end (a closed loop with M
    # periods per update must end on a whole number of them)
    longest = max(ld.scenario.duration for ld in loadeds) if duration is None else duration
    if compiled and not shared.added:  # every stack inside the one plant system
        plant_diagram, plants = make_compiled_elastic_plants(
            *args,
            external=pushed,
            controllers=[c.controller for c in copies],
            scheme=scheme,
            sampler=BatchSampler.of,
            periods=min(closed_loop_periods(ld, longest) for ld in loadeds),
        )
        builder.AddSystem(plant_diagram)
    else:
        shared()
    for k, (c, plant) in enumerate(zip(copies, plants)):
        prefix = f"{k}/"
        if c.stack == CLOSED_LOOP and plant.motor_side.controller is not None:
            c.plant = plant
            c.log_rows = plant.periods
            observed = c.controller.observer is not None
            c.loggers, c.log_blocks = closed_loop_loggers(
                builder, c.loaded, plant, observed, prefix
            )
        elif c.stack == CLOSED_LOOP:  # a copy is modular: each stack a system of its own
            c.loggers, c.log_blocks = wire_stack_apart(
                builder, c.loaded, plant, c.controller, prefix
            )
            c.stack = "fused"
        if c.scenario.external_torque is not None:
            run = c.scenario.duration if duration is None else duration
            with section(c.loaded, "external_torque"):
                c.external_torque = add_external_torque(
                    builder,
                    c,
                    c.scenario.external_torque,
                    c.controller_model,
                    run,
                    prefix=prefix,
                )
        else:
            check_known_torque(c.loaded, c.controller)
    diagram = builder.Build()
    diagram.set_name(f"batch_of_{len(copies)}")
    for c in copies:
        c.diagram = diagram
    return Batch(diagram=diagram, copies=copies)


class _AddOnce:
    """Adds the batch's plant Diagram to the builder on the first call."""

    def __init__(self, builder, diagram):
        self.builder, self.diagram, self.added = builder, diagram, False

    def __call__(self):
        if not self.added:
            self.builder.AddSystem(self.diagram)
            self.added = True


def simulate_batch(batch: Batch, duration: Optional[float] = None) -> List[RunLog]:
    """Run every copy from its initial conditions (one Simulator, the copies' shared
    settings) to its duration (or ``duration``); one RunLog per copy."""
    sc0 = batch.copies[0].scenario
    ends = [c.scenario.duration if duration is None else float(duration) for c in batch.copies]
    T = max(ends)
    horizon = min(c.horizon for c in batch.copies)
    if sc0.simulator.start_time + T > horizon * (1 + 1e-12):
        raise ValueError(
            f"batch: simulating to {sc0.simulator.start_time + T:g} s but a copy "
            f"was built for runs up to {horizon:g} s; build_batch(..., "
            f"duration={T:g})"
        )
    from ej_drake.scenario.run import Guard, advance

    def start(context):
        for c in batch.copies:
            c.set_initial_conditions(context)

    _, context, wall = advance(
        batch.copies[0],
        T,
        guard=Guard(batch.copies[0], builts=batch.copies, diagram=batch.diagram),
        diagram=batch.diagram,
        initial_conditions=start,
    )
    logs = []
    for c, end in zip(batch.copies, ends):
        log = collect_log(c, context, wall / len(batch.copies))
        keep = log.t <= sc0.simulator.start_time + end + 1e-12
        logs.append(
            dataclasses.replace(
                log,
                **{
                    f.name: getattr(log, f.name)[keep]
                    for f in dataclasses.fields(log)
                    if isinstance(getattr(log, f.name), np.ndarray) and f.name != "measured"
                },
            )
        )
    return logs
