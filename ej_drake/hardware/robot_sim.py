"""The simulated robot behind ``ej-drake robot``: the scenario's plant, stepped one
control period at a time with a held motor torque.

:class:`RobotSim` builds the scenario's plant exactly as the one builder does
(:func:`ej_drake.scenario.robots.make_scenario_plant`, either mode), the
scenario's ``sensor_noise`` (the simulated robot's sensors) and the faults' extra
noise, and exports

* input ``motor_torque`` (n_m, Nm), fixed for a period by :meth:`RobotSim.step`;
* outputs ``measured_state`` (2 (n_m + n_e), as the sensors read it),
  ``spring_torque`` (n_e, Nm) and ``state`` (the plant's full state, for the log).

It starts at rest in static equilibrium at q_d(0) + initial_offset, as
``ej-drake run`` does; :meth:`step` applies u for [t, t + h] (a Simulator's
AdvanceTo: the same integrator, the same event times as the in-process run, where
the ZeroOrderHold changes the torque at the same instants).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from ej_drake.errors import ScenarioError
from ej_drake.estimation.noise import add_sensor_noise
from ej_drake.scenario.robots import make_scenario_plant, scenario_robots
from ej_drake.scenario.schema import apply_simulator_config
from ej_drake.trajectories import make_trajectory_source


class RobotSim:
    """The scenario's plant as a robot (module docstring). ``noise``: an extra
    SensorNoise (a fault), or None; ``payload``: a Payload replacing the scenario's
    (a fault: unknown to the controller), or None."""

    def __init__(self, loaded, duration: float, noise=None, payload=None):
        import dataclasses

        sc = loaded.scenario
        if not sc.control_period > 0:
            raise ScenarioError(
                "is 0 (continuous control); a robot is driven at a control rate",
                file=loaded.path or loaded.name,
                key="control_period",
                allowed="> 0 s",
            )
        if payload is not None:
            loaded = dataclasses.replace(loaded, scenario=dataclasses.replace(sc, payload=payload))
            sc = loaded.scenario
        self.loaded = loaded
        self.period = float(sc.control_period)
        robot, _ = scenario_robots(loaded)
        self.plant = plant = make_scenario_plant(loaded, robot, self.period)
        lay = plant.layout
        self.layout = lay
        self.n_m, self.n_e = lay.n_measured, lay.n_elastic
        builder = DiagramBuilder()
        builder.AddSystem(plant.diagram)
        start = float(sc.simulator.start_time)
        measured = plant.output_port("measured_state")
        for k, spec in enumerate(s for s in (sc.sensor_noise, noise) if s is not None):
            measured, _, _ = add_sensor_noise(
                builder,
                measured,
                self.n_m,
                self.n_e,
                spec,
                horizon=start + duration + 2 * self.period if math.isfinite(duration) else math.inf,
                name=f"sensor_noise_{k}",
            )
        builder.ExportInput(plant.input_port("motor_torque"), "motor_torque")
        builder.ExportOutput(measured, "measured_state")
        builder.ExportOutput(plant.output_port("spring_torque"), "spring_torque")
        builder.ExportOutput(plant.output_port("state"), "state")
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        apply_simulator_config(sc.simulator, self.simulator)
        integrator = self.simulator.get_mutable_integrator()
        if not integrator.get_fixed_step_mode():  # the divergence guard's minimum step
            integrator.set_requested_minimum_step_size(float(sc.divergence.min_step))
            integrator.set_throw_on_minimum_step_size_violation(True)
        self.context = self.simulator.get_mutable_context()
        self.context.SetTime(start)
        source, _ = make_trajectory_source(sc.trajectory, self.n_m, base_dir=loaded.base_dir)
        desired = source.GetOutputPort("desired").Eval(source.CreateDefaultContext())
        q0 = np.array(desired[: self.n_m], float)
        if sc.initial_offset:
            q0 = q0 + np.asarray(sc.initial_offset, float)
        self.q0 = q0
        plant.set_static_equilibrium(self.context, q0)
        self._u = self.diagram.get_input_port(0)
        self._measured = self.diagram.GetOutputPort("measured_state")
        self._spring = self.diagram.GetOutputPort("spring_torque")
        self._state = self.diagram.GetOutputPort("state")
        self._u.FixValue(self.context, np.zeros(self.n_m))
        self.k = 0  # periods stepped
        self.start = start

    def initialize(self, u0) -> None:
        self._u.FixValue(self.context, np.asarray(u0, float))
        self.simulator.Initialize()

    @property
    def time(self) -> float:
        return self.context.get_time()

    def measured(self) -> np.ndarray:
        return np.array(self._measured.Eval(self.context))

    def spring_torque(self) -> np.ndarray:
        return np.array(self._spring.Eval(self.context))

    def state(self) -> np.ndarray:
        return np.array(self._state.Eval(self.context))

    def step(self, u) -> None:
        """Hold u (n_m, Nm) for one control period."""
        self._u.FixValue(self.context, np.asarray(u, float))
        self.k += 1
        self.simulator.AdvanceTo(self.start + self.k * self.period)
