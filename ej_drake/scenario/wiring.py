"""Small pieces every way of wiring a scenario shares (:mod:`ej_drake.scenario.builder`,
:mod:`ej_drake.scenario.fused_wiring`): error sections naming the scenario file, the
run logger, the observer's logger and the scenario's Kalman filter."""

from __future__ import annotations

import contextlib
from typing import Optional

import numpy as np
from pydrake.systems.primitives import Multiplexer, VectorLogSink

from ej_drake.errors import ScenarioError, located
from ej_drake.estimation.kalman import make_kinematic_kalman
from ej_drake.scenario.schema import LoadedScenario

#: Name of the run logger in BuiltScenario.loggers.
RUN_LOG = "run"


@contextlib.contextmanager
def section(loaded: LoadedScenario, key: Optional[str] = None):
    """Errors raised inside come out as ScenarioErrors naming the scenario file and
    ``key`` (a prefix to the key the error names); an error that names its own file
    (a robot or model file, a data file) is kept as it is."""
    try:
        yield
    except (ValueError, FileNotFoundError) as err:
        raise located(err, loaded.path or loaded.name, key) from err


def add_plant_diagram(builder, plant, add_plant) -> None:
    """Add ``plant``'s Diagram to ``builder`` if ``add_plant`` is true, or call it if
    it is a callable (a batch's, which adds the shared plant once)."""
    if callable(add_plant):
        add_plant()
    elif add_plant:
        builder.AddSystem(plant.diagram)


def scenario_estimator(loaded, controller, plant):
    """The scenario's kinematic Kalman filter for a controller that reads
    derivative_estimate (not yet in a builder)."""
    sc = loaded.scenario
    if sc.estimator is None:
        raise ScenarioError(
            "is missing; the controller reads derivative_estimate",
            file=loaded.path or loaded.name,
            key="estimator",
            allowed="a KinematicKalman entry, or derivatives: model",
        )
    # The filter reads the side the controller feeds back: a controller says which
    # with a measurement() method ("motor" | "link"; Giusti's), else the link.
    side = controller.measurement() if hasattr(controller, "measurement") else "link"
    lay = plant.layout
    with section(loaded, "estimator"):
        return make_kinematic_kalman(
            sc.estimator, lay.n_measured, lay.n_elastic, lay.elastic_in_measured, side
        )


def run_logger(builder, prefix, log_period, ports):
    """One logger for the run: [state; desired; applied motor torque] through a C++
    Multiplexer (one publish event per log period instead of three); returns (sink,
    {name: its columns}) (BuiltScenario.log_data splits it)."""
    sizes = [p.size() for _, p in ports]
    mux = builder.AddNamedSystem(f"{prefix}log_mux", Multiplexer(sizes))
    for k, (_, port) in enumerate(ports):
        builder.Connect(port, mux.get_input_port(k))
    sink = builder.AddNamedSystem(
        f"{prefix}log_run", VectorLogSink(sum(sizes), publish_period=log_period)
    )
    builder.Connect(mux.get_output_port(), sink.get_input_port())
    offsets = np.cumsum([0] + sizes)
    blocks = {
        name: slice(int(a), int(b)) for (name, _), a, b in zip(ports, offsets[:-1], offsets[1:])
    }
    return sink, blocks


def estimate_logger(builder, prefix, sc, port):
    """The logger of the observer's external_torque_estimate ``port``."""
    sink = builder.AddNamedSystem(
        f"{prefix}log_external_torque_estimate",
        VectorLogSink(port.size(), publish_period=sc.log_period),
    )
    builder.Connect(port, sink.get_input_port())
    return sink
