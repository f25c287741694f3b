"""The elastic-joint plant: a Diagram of MultibodyPlant, SceneGraph and MotorSide.

Inside: MultibodyPlant (links, contact) <- generalized force <- MotorSide (motor
rates, springs, friction; Python, float/AutoDiffXd) <-> Integrator (C++, the
motor state [theta; theta_dot]); measured_state is a C++ MatrixGain selection
of [link_state; motor_state].

:func:`make_elastic_plant` builds, from a robot (model file + elasticity spec),
a Diagram with the port contract of docs/port_contract.md:

.. pydrake_system::

    name: ElasticPlant
    input_ports:
    - motor_torque
    - external_torque
    output_ports:
    - link_state
    - motor_state
    - spring_torque
    - measured_state
    - state
    - query_object
    - contact_results

``link_state`` is the robot's [q; v] (2n); ``state`` is [the whole
MultibodyPlant state (incl. any environment bodies); theta; theta_dot];
``query_object`` feeds MeshcatVisualizer. The MultibodyPlant is continuous
(time_step = 0); contact between geometries uses Drake's point contact.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Optional, Union

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    Integrator,
    MatrixGain,
    Multiplexer,
)

from ej_drake.plant.motor_side import MotorSide_, MotorSideConfig
from ej_drake.robot import JointLayout, Payload, Robot, add_robot, load_robot
from ej_drake.robot.model_check import check_mass_matrix


@dataclasses.dataclass
class ElasticPlant:
    """Handles to a built elastic-joint plant Diagram and its parts.

    Continuous plant: ``motor_side`` is the MotorSide and ``motor_integrator`` the
    Integrator holding [theta; theta_dot]. Discrete plant
    (:func:`ej_drake.plant.discrete_plant.make_discrete_elastic_plant`), ``time_step``
    the plant's period: with the C++ transmission (PrimitiveTransmission)
    ``motor_integrator`` is the discrete LinearSystem holding [theta; theta_dot]
    (None without elastic joints) and ``rotor_instance`` None; with the Python
    element (TransmissionForces) the rotors are bodies of ``plant`` in
    ``rotor_instance`` and ``motor_integrator`` is None."""

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: object
    motor_side: object
    motor_integrator: object
    robot: Robot
    layout: JointLayout
    instance: object
    rotor_instance: object = None
    time_step: float = 0.0
    # A copy of a batch (make_discrete_elastic_plants): its index, and the prefix of
    # its ports in the shared Diagram; -1 and "" for a plant of its own.
    batch_index: int = -1
    port_prefix: str = ""

    @property
    def discrete(self) -> bool:
        return self.time_step > 0

    @property
    def batch(self) -> bool:
        return self.batch_index >= 0

    def input_port(self, name: str):
        """The Diagram's input port of the port contract (prefixed in a batch)."""
        return self.diagram.GetInputPort(self.port_prefix + name)

    def output_port(self, name: str):
        """The Diagram's output port of the port contract (prefixed in a batch)."""
        return self.diagram.GetOutputPort(self.port_prefix + name)

    @property
    def side_config(self):
        """The motor-side configuration (springs, motor inertias and friction) of
        either plant: a ``MotorSideConfig``."""
        if not self.discrete:
            return self.motor_side.config
        return self.motor_side.configs[max(self.batch_index, 0)].side

    def state_layout(self):
        """(q index, v index, first motor index) of this robot's link positions and
        velocities and of [theta; theta_dot] in its ``state`` output."""
        lay = self.layout
        if self.batch:  # [q_k; v_k; theta_k; theta_dot_k]
            n = lay.n
            return np.arange(n), n + np.arange(n), 2 * n
        nq, nv = self.num_link_positions, self.num_link_velocities
        return np.asarray(lay.q_start), nq + np.asarray(lay.v_start), nq + nv

    def state_names(self) -> list:
        """A name for every entry of the ``state`` output: q[joint], v[joint],
        theta[joint], theta_dot[joint]; other entries (environment bodies, other
        copies of a batch) state[i]."""
        lay = self.layout
        size = self.output_port("state").size()
        names = [f"state[{i}]" for i in range(size)]
        qi, vi, mi = self.state_layout()
        for k, name in enumerate(lay.names):
            names[int(qi[k])], names[int(vi[k])] = f"q[{name}]", f"v[{name}]"
        for k, i in enumerate(lay.elastic):
            names[mi + k] = f"theta[{lay.names[i]}]"
            names[mi + lay.n_elastic + k] = f"theta_dot[{lay.names[i]}]"
        return names

    @property
    def rotor_bodies(self) -> bool:
        """True if the rotors are MultibodyPlant bodies (discrete plant, Python element)."""
        return self.discrete and self.rotor_instance is not None

    def _num_rotors(self) -> int:
        if not self.rotor_bodies:
            return 0
        return sum(c.side.n_e for c in self.motor_side.configs)

    @property
    def num_link_positions(self) -> int:
        """Positions of the MultibodyPlant without the rotors (links and environment
        bodies; every copy's in a batch); a single plant's ``state`` starts with them
        in the plant's order."""
        return self.plant.num_positions() - self._num_rotors()

    @property
    def num_link_velocities(self) -> int:
        return self.plant.num_velocities() - self._num_rotors()

    def multibody_state(self, state) -> np.ndarray:
        """The MultibodyPlant's own state vector from a row of the ``state`` output
        [links' and environment's q; their v; theta; theta_dot]: that row's first
        part (continuous plant; discrete plant with the rotor LinearSystem), or with
        the rotors put in their place (discrete plant whose rotors are bodies)."""
        if self.batch:
            raise NotImplementedError("multibody_state of one copy of a batch")
        nq, nv = self.num_link_positions, self.num_link_velocities
        state = np.asarray(state)
        if not self.rotor_bodies:
            return state[: nq + nv]
        n_e = self.layout.n_elastic
        th, thd = state[nq + nv : nq + nv + n_e], state[nq + nv + n_e : nq + nv + 2 * n_e]
        return np.concatenate([state[:nq], th, state[nq : nq + nv], thd])

    # -- contexts -------------------------------------------------------------
    def _motor(self, context):
        """[theta; theta_dot] from a root context."""
        n_e = self.layout.n_elastic
        if self.rotor_bodies:
            pc = self.plant.GetMyContextFromRoot(context)
            return np.concatenate(
                [
                    self.plant.GetPositions(pc, self.rotor_instance),
                    self.plant.GetVelocities(pc, self.rotor_instance),
                ]
            )
        if not n_e:
            return np.zeros(0)
        jc = self.motor_integrator.GetMyContextFromRoot(context)
        if self.discrete:
            return jc.get_discrete_state_vector().CopyToVector()
        return jc.get_continuous_state_vector().CopyToVector()

    def set_state(self, context, q, v=None, theta=None, theta_dot=None) -> None:
        """Set robot link positions q (n, robot-local), velocities and motor states."""
        pc = self.plant.GetMyMutableContextFromRoot(context)
        lay = self.layout
        q = np.asarray(q, float)
        self.plant.SetPositions(pc, self.instance, q)
        self.plant.SetVelocities(pc, self.instance, np.zeros(lay.n) if v is None else v)
        if lay.n_elastic:
            th = q[lay.elastic] if theta is None else np.asarray(theta, float)
            thd = np.zeros(lay.n_elastic) if theta_dot is None else np.asarray(theta_dot, float)
            if self.rotor_bodies:
                self.plant.SetPositions(pc, self.rotor_instance, th)
                self.plant.SetVelocities(pc, self.rotor_instance, thd)
            elif self.discrete:
                jc = self.motor_integrator.GetMyMutableContextFromRoot(context)
                jc.SetDiscreteState(np.concatenate([th, thd]))
            else:
                jc = self.motor_integrator.GetMyMutableContextFromRoot(context)
                jc.SetContinuousState(np.concatenate([th, thd]))

    def _links_context(self, context, mutable: bool = False):
        """The MultibodyPlant context that holds the links' state of root ``context``
        (the compiled plant, whose MultibodyPlant is not simulated, overrides it)."""
        if mutable:
            return self.plant.GetMyMutableContextFromRoot(context)
        return self.plant.GetMyContextFromRoot(context)

    def gravity_torque(self, context, q) -> np.ndarray:
        """g(q) (n, robot-local): the joint torque that holds the robot at rest."""
        pc = self._links_context(context, mutable=True)
        self.plant.SetPositions(pc, self.instance, np.asarray(q, float))
        tau_g = self.plant.CalcGravityGeneralizedForces(pc)
        return -self.plant.GetVelocitiesFromArray(self.instance, tau_g)

    def set_static_equilibrium(self, context, q_measured, iterations: int = 100) -> np.ndarray:
        """Put the robot at rest at measured positions q_measured (n_m).

        Passive joints settle where their springs balance gravity (fixed-point
        iteration psi_p(q_p) = -g_p(q)); motors sit at theta = q + psi^-1(g(q)),
        so nothing moves when the simulation starts with u = g(q) applied.
        Returns the full robot q (n).
        """
        lay, cfg = self.layout, self.side_config
        q = np.zeros(lay.n)
        q[lay.measured] = np.asarray(q_measured, float)
        for _ in range(iterations if len(lay.passive) else 1):
            g = self.gravity_torque(context, q)
            q_new = q.copy()
            for k, i in enumerate(lay.passive):
                q_new[i] = cfg.passive_springs[k].deflection(-g[i])
            if np.allclose(q_new, q, rtol=0, atol=1e-15):
                break
            q = q_new
        g = self.gravity_torque(context, q)
        theta = np.array(
            [s.deflection(g[i]) + q[i] for s, i in zip(cfg.springs, lay.elastic)], float
        )
        self.set_state(context, q, theta=theta)
        return q

    # -- energy ---------------------------------------------------------------
    def energy(self, context) -> float:
        """Total energy: link kinetic (incl. reflected inertia) + gravity potential +
        motor kinetic + spring potentials (elastic and passive). Where the rotors
        are plant bodies (discrete plant, Python element) the plant's kinetic energy
        holds theirs."""
        if self.batch:
            raise NotImplementedError("energy of one copy of a batch (the plant holds all)")
        pc = self._links_context(context)
        v = self.plant.GetVelocities(pc)
        M = self.plant.CalcMassMatrix(pc)
        e = 0.5 * v @ M @ v + self.plant.CalcPotentialEnergy(pc)
        lay, cfg = self.layout, self.side_config
        q = self.plant.GetPositions(pc, self.instance)
        if lay.n_elastic:
            x = self._motor(context)
            theta, theta_dot = x[: lay.n_elastic], x[lay.n_elastic :]
            if not self.rotor_bodies:
                e += 0.5 * np.sum(cfg.B * theta_dot**2)
            e += sum(s.potential(p) for s, p in zip(cfg.springs, theta - q[lay.elastic]))
        e += sum(s.potential(q[i]) for s, i in zip(cfg.passive_springs, lay.passive))
        return float(e)


def measured_selection(layout: JointLayout) -> np.ndarray:
    """S with measured_state = S [q; v; theta; theta_dot] (robot-local q, v):
    [q_m; theta; v_m; theta_dot], passive joints left out (they are not sensed)."""
    n, n_m, n_e = layout.n, layout.n_measured, layout.n_elastic
    S = np.zeros((2 * (n_m + n_e), 2 * (n + n_e)))
    for k, i in enumerate(layout.measured):
        S[k, i] = 1.0
        S[n_m + n_e + k, n + i] = 1.0
    for j in range(n_e):
        S[n_m + j, 2 * n + j] = 1.0
        S[2 * n_m + n_e + j, 2 * n + n_e + j] = 1.0
    return S


def finalize_robot(plant: MultibodyPlant, robot: Robot, instance):
    """Finalize a plant holding ``robot`` (and any environment bodies), check its mass
    matrix, and return (the JointLayout, the motor-side configuration)."""
    plant.Finalize()
    layout = JointLayout.from_plant(plant, robot, instance)
    check_mass_matrix(plant, layout, robot.model_path)
    cfg = MotorSideConfig(layout, robot.spec.coulomb_velocity_scale, plant.num_velocities())
    return layout, cfg


def make_elastic_plant(
    robot: Union[Robot, str],
    payload: Optional[Payload] = None,
    add_environment: Optional[Callable[[MultibodyPlant], None]] = None,
    builder: Optional[DiagramBuilder] = None,
    name: str = "elastic_plant",
) -> ElasticPlant:
    """Build the elastic-joint plant Diagram of ``robot``.

    Args:
        robot: a :class:`Robot` or a shipped robot name.
        payload: optional point mass welded to a link (the controller's model
            does not know it).
        add_environment: called with the (not yet finalized) MultibodyPlant to add
            further bodies (e.g. a swinging mass for an impact). Their joints are
            neither actuated nor measured.
        builder: if given, the plant Diagram is added to it.
        name: the Diagram's name.
    """
    if not isinstance(robot, Robot):
        robot = load_robot(robot)
    inner = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(inner, 0.0)
    instance = add_robot(plant, robot, payload)
    if add_environment is not None:
        add_environment(plant)
    layout, cfg = finalize_robot(plant, robot, instance)
    n_e, nv = layout.n_elastic, plant.num_velocities()
    side = inner.AddNamedSystem("motor_side", MotorSide_[None](cfg))
    # The motor state [theta; theta_dot] lives in a C++ Integrator fed by the
    # MotorSide's rates, so each derivative evaluation calls Python once.
    if n_e:
        motors = inner.AddNamedSystem("motor_integrator", Integrator(2 * n_e))
        split = inner.AddNamedSystem("rates_force_split", Demultiplexer([2 * n_e, nv]))
        inner.Connect(side.GetOutputPort("rates_and_force"), split.get_input_port())
        inner.Connect(split.get_output_port(0), motors.get_input_port())
        force_port = split.get_output_port(1)
    else:  # no motors (Drake's Integrator needs a positive size)
        motors = inner.AddNamedSystem("motor_integrator", ConstantVectorSource(np.zeros(0)))
        force_port = side.GetOutputPort("rates_and_force")
    inner.Connect(force_port, plant.get_applied_generalized_force_input_port())
    # [q; v; theta; theta_dot] (sensors and MotorSide) and [...; u] (MotorSide): C++ muxes.
    sensed = inner.AddNamedSystem("sensed_mux", Multiplexer([2 * layout.n, 2 * n_e]))
    inner.Connect(plant.get_state_output_port(instance), sensed.get_input_port(0))
    inner.Connect(motors.get_output_port(), sensed.get_input_port(1))
    side_in = inner.AddNamedSystem(
        "motor_side_inputs", Multiplexer([2 * layout.n + 2 * n_e, layout.n_measured])
    )
    inner.Connect(sensed.get_output_port(), side_in.get_input_port(0))
    inner.Connect(side_in.get_output_port(), side.GetInputPort("state_and_torque"))
    inner.Connect(sensed.get_output_port(), side.GetInputPort("link_and_motor_state"))
    mux = inner.AddNamedSystem("state_mux", Multiplexer([plant.num_multibody_states(), 2 * n_e]))
    inner.Connect(plant.get_state_output_port(), mux.get_input_port(0))
    inner.Connect(motors.get_output_port(), mux.get_input_port(1))
    inner.ExportInput(side_in.get_input_port(1), "motor_torque")
    inner.ExportInput(side.GetInputPort("external_torque"), "external_torque")
    inner.ExportOutput(plant.get_state_output_port(instance), "link_state")
    # measured_state [q_m; theta; v_m; theta_dot] is a selection: a C++ MatrixGain.
    select = inner.AddNamedSystem("measured_selector", MatrixGain(measured_selection(layout)))
    inner.Connect(sensed.get_output_port(), select.get_input_port())
    inner.ExportOutput(motors.get_output_port(), "motor_state")
    inner.ExportOutput(side.GetOutputPort("spring_torque"), "spring_torque")
    inner.ExportOutput(select.get_output_port(), "measured_state")
    inner.ExportOutput(mux.get_output_port(0), "state")
    inner.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    inner.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
    diagram = inner.Build()
    diagram.set_name(name)
    if builder is not None:
        builder.AddSystem(diagram)
    return ElasticPlant(
        diagram=diagram,
        plant=plant,
        scene_graph=scene_graph,
        motor_side=side,
        motor_integrator=motors,
        robot=robot,
        layout=layout,
        instance=instance,
    )
