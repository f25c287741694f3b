"""The plant's stand-in on the controller's side: a robot's status, held.

:class:`StatusHold` is a LeafSystem with the plant's port contract
(docs/port_contract.md) whose outputs come from the last status the robot sent:

* input ``motor_torque`` (n_m, Nm): what the controller commands;
* output ``measured_state`` (2 (n_m + n_e)): [q_m; theta; v_m; theta_dot];
* output ``spring_torque`` (n_e, Nm): the measured joint torque tau_e;
* output ``state`` (nq + nv + 2 n_e): the plant's ``state`` layout (the unmeasured
  passive joints are 0).

The status lives in the system's discrete state (set with :meth:`StatusHold.hold`
between steps, so Drake's caches see the change); the system declares no events of
its own. :func:`make_stand_in` is the ``plant_stand_in`` hook of
:func:`ej_drake.scenario.builder.build_scenario`: the one builder then wires the
scenario's trajectory, controller, estimator, observer, sampling and saturation
around it, exactly as around the simulated plant.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ej_drake.robot import JointLayout, make_multibody_plant


class StatusHold(LeafSystem):
    """The last status as the plant's outputs (module docstring)."""

    def __init__(self, layout: JointLayout, nq: int, nv: int):
        super().__init__()
        self.layout = layout
        n_m, n_e = layout.n_measured, layout.n_elastic
        self.n_m, self.n_e = n_m, n_e
        self._nx = 2 * (n_m + n_e)
        self._group = self.DeclareDiscreteState(self._nx + n_e)
        self.DeclareVectorInputPort("motor_torque", n_m)
        ticket = {self.xd_ticket()}
        self.DeclareVectorOutputPort(
            "measured_state", self._nx, self._measured, prerequisites_of_calc=ticket
        )
        self.DeclareVectorOutputPort(
            "spring_torque", n_e, self._spring, prerequisites_of_calc=ticket
        )
        q_cols = np.asarray(layout.q_start, int)[np.asarray(layout.measured, int)]
        v_cols = nq + np.asarray(layout.v_start, int)[np.asarray(layout.measured, int)]
        m0 = nq + nv
        # state[cols] = measured_state entries: q_m, theta, v_m, theta_dot.
        self._cols = np.concatenate(
            [q_cols, m0 + np.arange(n_e), v_cols, m0 + n_e + np.arange(n_e)]
        ).astype(int)
        self._state_size = nq + nv + 2 * n_e
        self.DeclareVectorOutputPort(
            "state", self._state_size, self._state, prerequisites_of_calc=ticket
        )

    def hold(self, context, x, tau_e) -> None:
        """Put a status into the system's (sub)context: measured_state x, spring
        torque tau_e (n_e)."""
        context.SetDiscreteState(self._group, np.concatenate([x, tau_e]))

    def _measured(self, context, out: BasicVector):
        out.SetFromVector(context.get_discrete_state(self._group).value()[: self._nx])

    def _spring(self, context, out: BasicVector):
        out.SetFromVector(context.get_discrete_state(self._group).value()[self._nx :])

    def _state(self, context, out: BasicVector):
        s = np.zeros(self._state_size)
        s[self._cols] = context.get_discrete_state(self._group).value()[: self._nx]
        out.SetFromVector(s)


class LcmStandIn:
    """The ElasticPlant handles the builder reads, for a :class:`StatusHold`
    (``diagram`` is the StatusHold itself). ``discrete`` is the scenario's plant
    mode, so the controller is sampled as it is in simulation; ``real_sensors``:
    the builder adds no simulated sensor noise."""

    real_sensors = True
    port_prefix = ""
    batch = False

    def __init__(self, robot, discrete: bool):
        self.robot = robot
        self.plant = make_multibody_plant(robot)
        self.layout = JointLayout.from_plant(self.plant, robot)
        self.diagram = StatusHold(
            self.layout, self.plant.num_positions(), self.plant.num_velocities()
        )
        self.diagram.set_name("robot_status")
        self.discrete = discrete

    def input_port(self, name: str):
        return self.diagram.GetInputPort(name)

    def output_port(self, name: str):
        return self.diagram.GetOutputPort(name)

    def set_static_equilibrium(self, context, q_measured, iterations: int = 100):
        """Nothing to set: the state is the robot's (from its status)."""
        return None

    def state_layout(self):
        nq, nv = self.plant.num_positions(), self.plant.num_velocities()
        return np.asarray(self.layout.q_start), nq + np.asarray(self.layout.v_start), nq + nv


def make_stand_in(robot, loaded, period: float) -> LcmStandIn:
    """The ``plant_stand_in`` hook: a StatusHold for the scenario's robot, sampled
    like the scenario's plant (discrete if ``plant: discrete``)."""
    from ej_drake.scenario.robots import plant_step

    return LcmStandIn(robot, discrete=plant_step(loaded, period) > 0)
