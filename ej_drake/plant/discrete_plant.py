"""The discrete elastic-joint plant: MultibodyPlant stepping at the control period.

For fast runs (``plant: discrete`` in a scenario). Same port contract as the
continuous plant (:mod:`ej_drake.plant.elastic_plant`), different insides:

* MultibodyPlant with ``time_step`` = h (the control period), Drake's SAP solver,
  ``use_sampled_output_ports=False`` (outputs show the current state);
* the rotors (inertia B each, no kinetic coupling to the links: the reduced model
  of the papers, Spong), stepped with the links, in one of two ways:

  - with linear springs (and Coulomb friction on rigid joints only where they are
    revolute), Drake C++ systems (:class:`ej_drake.plant.transmission.PrimitiveTransmission`):
    per robot a discrete ``LinearSystem`` holding [theta; theta_dot], which takes
    the step SAP would take for a decoupled rotor body (viscous friction implicit),
    a ``SymbolicVectorSystem`` for the rotors' tanh friction, ``MatrixGain`` s for
    the links' generalized force and spring_torque, ``DoorHinge`` elements for the
    rigid joints' Coulomb friction. The rotors are no plant bodies: each body costs
    SAP about 1 us per step (the 7-DoF arm's plant alone: about 29 against 34 us
    per step, best of several runs);
  - otherwise (nonlinear springs, ``transmission="python"``) one rotor body per
    elastic joint on its own revolute (or prismatic) joint to the world, in the
    model instance "rotors" added after everything else (so its coordinates come
    last), without geometry (replays do not draw them), the motor viscous friction
    as joint damping, and the springs, spring damping and smoothed Coulomb friction
    in one compiled force element (:mod:`ej_drake.plant.transmission`);
* the passive joints' and rigid joints' damping as joint damping (implicit in SAP).

The motor torque enters through the transmission, which the discrete updates
evaluate at t_k: a controller feeding it is sampled at t_k and held for
the step, the timing of a ZeroOrderHold at the same period (so the scenario builder
adds none). The springs and the Coulomb friction are explicit:
:func:`check_time_step` refuses a step h with the fastest spring mode's omega h
beyond :data:`SPRING_STEP_LIMIT` (symplectic Euler is stable for omega h < 2;
accuracy wants less) or the Coulomb slope's lambda h = (beta_c / w_c) h / I beyond
:data:`COULOMB_STEP_LIMIT` (explicit Euler on that slope is stable for lambda h <
2). On the 7-DoF arm at 1 ms: omega h = 0.75 (joint 3) and lambda h = 1.58 (the
wrist's joint 7).

.. pydrake_system::

    name: DiscreteElasticPlant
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
"""

from __future__ import annotations

import math
from typing import Callable, Optional, Union

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import PrismaticJoint, RevoluteJoint, SpatialInertia, UnitInertia
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    MatrixGain,
    Multiplexer,
    PassThrough,
)

from ej_drake.plant.elastic_plant import ElasticPlant, measured_selection
from ej_drake.plant.motor_side import MotorSideConfig
from ej_drake.plant.transmission import (
    PrimitiveTransmission,
    TransmissionConfig,
    TransmissionForces_,
    add_coulomb_hinge,
    primitives_apply,
    rotor_step_matrices,
)
from ej_drake.robot import JointLayout, Payload, Robot, add_robot, load_robot
from ej_drake.robot.model_check import check_mass_matrix
from ej_drake.robot.spec import Elastic, PassiveElastic, Rigid, make_spring
from ej_drake.springs.motor_side import smoothed_friction

#: Largest omega_max h accepted for the explicit springs (stability needs < 2).
SPRING_STEP_LIMIT = 1.0
#: Largest lambda h accepted for the explicit Coulomb slope (stability needs < 2).
COULOMB_STEP_LIMIT = 1.8


def _min_link_inertia(plant: MultibodyPlant, samples: int = 64) -> np.ndarray:
    """Each joint's smallest diagonal mass-matrix entry (every other joint locked)
    over the default posture, the zero posture and random postures in the limits."""
    ctx = plant.CreateDefaultContext()
    lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    rng = np.random.default_rng(0)
    postures = [plant.GetPositions(ctx), np.zeros(plant.num_positions())] + [
        rng.uniform(lo, hi) for _ in range(samples)
    ]
    m_min = np.full(plant.num_velocities(), np.inf)
    for q in postures:
        plant.SetPositions(ctx, q)
        m_min = np.minimum(m_min, np.diag(plant.CalcMassMatrix(ctx)))
    return m_min


def check_time_step(
    plant: MultibodyPlant, layout: JointLayout, side, h: float, m_min: Optional[np.ndarray] = None
):
    """(omega_max h, lambda_max h) of the explicit terms at step h: the fastest spring
    mode (per elastic joint omega^2 = kappa_max (1/M_jj + 1/B), per passive joint
    kappa_max / M_jj; kappa_max the spring's largest stiffness over its working
    range, M_jj the smallest link inertia, :func:`_min_link_inertia`) and the
    Coulomb slope at rest (beta_c / w_c over B for a rotor, over M_jj for a rigid
    joint). Raises ValueError naming the joint and both numbers when either exceeds
    its limit."""
    if m_min is None:
        m_min = _min_link_inertia(plant)

    def kappa_max(s):
        return float(s.max_stiffness) if math.isfinite(s.max_stiffness) else float(s.stiffness(0.0))

    springs = [
        (
            math.sqrt(kappa_max(s) * (1.0 / m_min[layout.v_start[i]] + 1.0 / side.B[k])),
            layout.names[i],
        )
        for k, (s, i) in enumerate(zip(side.springs, layout.elastic))
    ]
    springs += [
        (math.sqrt(kappa_max(s) / m_min[layout.v_start[i]]), layout.names[i])
        for s, i in zip(side.passive_springs, layout.passive)
    ]
    slopes = [
        (side.fc_e[k] / side.w_c / side.B[k], layout.names[i] + " (rotor)")
        for k, i in enumerate(layout.elastic)
    ]
    slopes += [
        (side.fc_r[k] / side.w_c / m_min[layout.v_start[i]], layout.names[i])
        for k, i in enumerate(layout.rigid)
    ]
    omega, s_name = max(springs, default=(0.0, ""))
    lam, c_name = max(slopes, default=(0.0, ""))
    if omega * h > SPRING_STEP_LIMIT:
        raise ValueError(
            f"plant: discrete: time step {h:g} s is too long for joint '{s_name}': its spring "
            f"mode has omega h = {omega * h:.3g} > {SPRING_STEP_LIMIT:g} (omega = {omega:.4g} "
            f"rad/s; the explicit springs need a step <= {SPRING_STEP_LIMIT / omega:.3g} s); "
            "use a shorter control period or plant: continuous"
        )
    if lam * h > COULOMB_STEP_LIMIT:
        raise ValueError(
            f"plant: discrete: time step {h:g} s is too long for joint '{c_name}': its "
            f"Coulomb friction's slope at rest gives lambda h = {lam * h:.3g} > "
            f"{COULOMB_STEP_LIMIT:g} (beta_c / w_c / inertia = {lam:.4g} 1/s; the explicit "
            f"friction needs a step <= {COULOMB_STEP_LIMIT / lam:.3g} s); use a shorter "
            "control period, a larger coulomb_velocity_scale, or plant: continuous"
        )
    return omega * h, lam * h


def _add_rotors(plant: MultibodyPlant, layout_joints, inertias, instance_name="rotors"):
    """One rotor body per elastic joint, on a joint of the same type to the world."""
    inst = plant.AddModelInstance(instance_name)
    joints = []
    for (name, joint), B in zip(layout_joints, inertias):
        # Rotational inertia B about the axis (a thin disc: B/2, B/2, B); 1 kg on
        # the axis (it does not move, so the mass only sets the rotor's weight,
        # which the world joint carries).
        body = plant.AddRigidBody(
            f"{name}_rotor", inst, SpatialInertia(1.0, np.zeros(3), UnitInertia(B / 2, B / 2, B))
        )
        if isinstance(joint, PrismaticJoint):
            j = plant.AddJoint(
                PrismaticJoint(
                    f"{name}_rotor", plant.world_frame(), body.body_frame(), [0.0, 0.0, 1.0]
                )
            )
        else:
            j = plant.AddJoint(
                RevoluteJoint(
                    f"{name}_rotor", plant.world_frame(), body.body_frame(), [0.0, 0.0, 1.0]
                )
            )
        joints.append(j)
    return inst, joints


def _instance_indices(plant, instance):
    """Plant position and velocity indices of a model instance's coordinates."""
    q = plant.GetPositionsFromArray(instance, np.arange(plant.num_positions(), dtype=float))
    v = plant.GetVelocitiesFromArray(instance, np.arange(plant.num_velocities(), dtype=float))
    return q.astype(int), v.astype(int)


def _wire_primitives(inner, plant, configs, layouts, instances, time_step, batch):
    """The transmission and the rotors of Drake C++ systems (PrimitiveTransmission),
    per robot: a discrete LinearSystem for its rotors, a SymbolicVectorSystem for
    their Coulomb friction, a MatrixGain for its links' generalized force and one
    for spring_torque (a dense gain over a batch's copies would cost O(K^2) per
    step). Returns (the handle, motor torque inputs, external torque inputs, each
    copy's sensed [link state; rotor state] port, rotor state ports, spring_torque
    ports)."""
    from pydrake.symbolic import MakeVectorVariable
    from pydrake.systems.primitives import LinearSystem, SymbolicVectorSystem

    nv = plant.num_velocities()
    h = float(time_step)
    gains, spring_ports, rotor_systems, torque_inputs, ext_inputs = [], [], [], [], []
    sensed_ports, motor_ports, force_ports, scatter = [], [], [], []
    for k, (cfg, lay, instance) in enumerate(zip(configs, layouts, instances)):
        pre = f"{k}/" if batch else ""
        side = cfg.side
        n_e, n_m = side.n_e, side.n_m
        (ql, vl) = _instance_indices(plant, instance)
        lq = {int(g): j for j, g in enumerate(ql)}
        lv = {int(g): j for j, g in enumerate(vl)}
        F, S, A, B = rotor_step_matrices(
            side, [lq[int(i)] for i in lay.q_start], [lv[int(i)] for i in lay.v_start], h
        )
        link_state = plant.get_state_output_port(instance)
        ext = inner.AddNamedSystem(f"{pre}external_torque_in", PassThrough(np.zeros(lay.n)))
        ext_inputs.append(ext.get_input_port())
        friction = n_e > 0 and bool(np.any(side.fc_e != 0.0))
        if not friction:  # no g columns
            F, B = F[:, : F.shape[1] - n_e], B[:, : B.shape[1] - n_e]
        # One Multiplexer w = [q; v; theta; theta_dot; u; tau_ext; g] read by the links'
        # gain and by the rotors' step (g: the rotors' Coulomb torques, if any).
        sensed = link_state
        if n_e:
            mux = inner.AddNamedSystem(
                f"{pre}sensed_mux", Multiplexer([link_state.size(), 2 * n_e])
            )
            inner.Connect(link_state, mux.get_input_port(0))
            sensed = mux.get_output_port()
        fin = inner.AddNamedSystem(
            f"{pre}transmission_inputs",
            Multiplexer([sensed.size(), n_m, lay.n] + ([n_e] if friction else [])),
        )
        inner.Connect(sensed, fin.get_input_port(0))
        inner.Connect(ext.get_output_port(), fin.get_input_port(2))
        torque_inputs.append(fin.get_input_port(1))
        gain = inner.AddNamedSystem(f"{pre}transmission", MatrixGain(F))
        inner.Connect(fin.get_output_port(), gain.get_input_port())
        if n_e:
            rotors = inner.AddNamedSystem(
                f"{pre}rotors",
                LinearSystem(A, B, np.eye(2 * n_e), np.zeros((2 * n_e, B.shape[1])), h),
            )
            inner.Connect(fin.get_output_port(), rotors.get_input_port())
            motor = rotors.get_output_port()
            inner.Connect(motor, mux.get_input_port(1))
            if friction:  # g = beta_c tanh(theta_dot / w_c), from the rotor state
                x = MakeVectorVariable(2 * n_e, "x")
                coul = inner.AddNamedSystem(
                    f"{pre}rotor_coulomb",
                    SymbolicVectorSystem(
                        input=x,
                        output=[
                            smoothed_friction(x[n_e + j], 0.0, float(side.fc_e[j]), side.w_c)
                            for j in range(n_e)
                        ],
                    ),
                )
                inner.Connect(motor, coul.get_input_port())
                inner.Connect(coul.get_output_port(), fin.get_input_port(3))
            spring = inner.AddNamedSystem(f"spring_torque_{k}", MatrixGain(S))
            inner.Connect(sensed, spring.get_input_port())
            rotor_systems.append(rotors)
        else:  # no elastic joint: empty motor state and spring_torque
            motor = inner.AddNamedSystem(
                f"{pre}motor_state_source", ConstantVectorSource(np.zeros(0))
            ).get_output_port()
            spring = inner.AddNamedSystem(f"spring_torque_{k}", ConstantVectorSource(np.zeros(0)))
            rotor_systems.append(None)
        gains.append(gain)
        force_ports.append(gain.get_output_port())
        scatter.append(vl)
        spring_ports.append(spring.get_output_port())
        sensed_ports.append(sensed)
        motor_ports.append(motor)
    # Every copy's link forces in the plant's velocity order (a scatter gain where
    # environment bodies or the instances' order make it other than their sequence).
    if len(force_ports) == 1:
        forces = force_ports[0]
    else:
        gather = inner.AddNamedSystem("transmission_forces", Multiplexer([len(v) for v in scatter]))
        for k, port in enumerate(force_ports):
            inner.Connect(port, gather.get_input_port(k))
        forces = gather.get_output_port()
    order = np.concatenate(scatter)
    if np.array_equal(order, np.arange(nv)):
        inner.Connect(forces, plant.get_applied_generalized_force_input_port())
    else:
        P = np.zeros((nv, len(order)))
        P[order, np.arange(len(order))] = 1.0
        put = inner.AddNamedSystem("transmission_scatter", MatrixGain(P))
        inner.Connect(forces, put.get_input_port())
        inner.Connect(put.get_output_port(), plant.get_applied_generalized_force_input_port())
    handle = PrimitiveTransmission(configs, gains, spring_ports, rotor_systems)
    return handle, torque_inputs, ext_inputs, sensed_ports, motor_ports, spring_ports


def make_discrete_elastic_plant(
    robot: Union[Robot, str],
    time_step: float,
    payload: Optional[Payload] = None,
    add_environment: Optional[Callable[[MultibodyPlant], None]] = None,
    builder: Optional[DiagramBuilder] = None,
    name: str = "elastic_plant",
    transmission: str = "auto",
) -> ElasticPlant:
    """Build the discrete elastic-joint plant Diagram of ``robot`` stepping every
    ``time_step`` s (module docstring); arguments as
    :func:`ej_drake.plant.make_elastic_plant`. ``transmission``: ``"auto"`` builds the
    rotors and transmission from Drake C++ systems where it can (linear springs,
    Coulomb friction on rigid joints only where they are revolute:
    :class:`ej_drake.plant.transmission.PrimitiveTransmission`),
    else the compiled Python element; ``"python"`` always the latter (the same
    numbers; for comparison)."""
    diagram, (handle,) = _build([robot], time_step, [payload], add_environment, name, transmission)
    if builder is not None:
        builder.AddSystem(diagram)
    return handle


def make_discrete_elastic_plants(
    robots,
    time_step: float,
    payloads=None,
    name: str = "elastic_plants",
    transmission: str = "auto",
):
    """K robots (a batch: independent copies, e.g. the points of a sweep) in one
    discrete MultibodyPlant, each with its own transmission: (Diagram, [ElasticPlant]).
    Copy k's ports are the port contract's names prefixed with ``"k/"``
    (``ElasticPlant.port(name)``); its ``state`` output is [q_k; v_k; theta_k;
    theta_dot_k]. The copies do not touch: collisions between them are filtered
    out. No environment bodies."""
    payloads = list(payloads) if payloads is not None else [None] * len(robots)
    if len(payloads) != len(robots) or not robots:
        raise ValueError("make_discrete_elastic_plants needs one payload (or None) per robot")
    return _build(list(robots), time_step, payloads, None, name, transmission)


def _build(robots, time_step, payloads, add_environment, name, transmission="auto"):
    if transmission not in ("auto", "python"):
        raise ValueError(f"transmission must be 'auto' or 'python', got {transmission!r}")
    if not (isinstance(time_step, (int, float)) and math.isfinite(time_step) and time_step > 0):
        raise ValueError(
            f"plant: discrete needs a time step > 0 (the control period), got {time_step}"
        )
    robots = [r if isinstance(r, Robot) else load_robot(r) for r in robots]
    K = len(robots)
    batch = K > 1
    inner = DiagramBuilder()
    config = MultibodyPlantConfig(
        time_step=float(time_step),
        discrete_contact_approximation="sap",
        use_sampled_output_ports=False,
    )
    plant, scene_graph = AddMultibodyPlant(config, inner)
    instances = [add_robot(plant, r, p) for r, p in zip(robots, payloads)]
    if add_environment is not None:
        add_environment(plant)
    # Rotors after every robot and the environment, so that their coordinates come last.
    per_copy = []
    for robot, instance in zip(robots, instances):
        robot_joints = {
            plant.get_joint(j).name(): plant.get_joint(j)
            for j in plant.GetJointIndices(instance)
            if plant.get_joint(j).num_velocities() > 0
        }
        elastic = [n for n, js in robot.spec.joints.items() if isinstance(js, Elastic)]
        elastic.sort(key=lambda n: int(robot_joints[n].index()))  # the layout's order
        per_copy.append((robot_joints, elastic))
    primitives = transmission == "auto" and primitives_apply(
        [rj for rj, _ in per_copy],
        [r.spec.joints for r in robots],
        lambda js: make_spring(js.spring),
    )
    rotors = []
    for k, (robot, (robot_joints, elastic)) in enumerate(zip(robots, per_copy)):
        specs = robot.spec.joints
        if primitives:  # the rotors are a LinearSystem (_wire_primitives)
            rotors.append((None, []))
        else:
            rotors.append(
                _add_rotors(
                    plant,
                    [(n, robot_joints[n]) for n in elastic],
                    [float(specs[n].motor_inertia) for n in elastic],
                    f"rotors_{k}" if batch else "rotors",
                )
            )
            for n, j in zip(elastic, rotors[-1][1]):
                j.set_default_damping(float(specs[n].motor_viscous))
        for n, joint in robot_joints.items():
            js = specs[n]
            # The continuous plant does not enforce joint limits (MultibodyPlant's
            # continuous mode has none); SAP would make them constraints. Same
            # physics, and no constraint for the solver: drop them.
            joint.set_position_limits(
                [-np.inf] * joint.num_positions(), [np.inf] * joint.num_positions()
            )
            joint.set_velocity_limits(
                [-np.inf] * joint.num_velocities(), [np.inf] * joint.num_velocities()
            )
            if isinstance(js, Rigid):  # link damping + the motor's viscous friction
                joint.set_default_damping(float(js.link_damping) + float(js.motor_viscous))
            elif isinstance(js, PassiveElastic):
                joint.set_default_damping(float(js.damping))
        if primitives:  # the rigid joints' smoothed Coulomb friction as DoorHinges
            w_c = float(robot.spec.coulomb_velocity_scale)
            for n, joint in robot_joints.items():
                if isinstance(specs[n], Rigid):
                    add_coulomb_hinge(plant, joint, float(specs[n].motor_coulomb), w_c)
    if batch:  # independent copies: no contact between them
        from pydrake.geometry import CollisionFilterDeclaration

        sets = [
            plant.CollectRegisteredGeometries([plant.get_body(b) for b in plant.GetBodyIndices(i)])
            for i in instances
        ]
        manager = scene_graph.collision_filter_manager()
        for a in range(K):
            for b in range(a + 1, K):
                manager.Apply(CollisionFilterDeclaration().ExcludeBetween(sets[a], sets[b]))
    plant.Finalize()
    nq, nv = plant.num_positions(), plant.num_velocities()
    n_rot = sum(len(e) for _, e in per_copy)
    configs, layouts = [], []
    m_min = _min_link_inertia(plant)  # once for every copy
    for robot, instance, (_, elastic), (_, rotor_joints) in zip(
        robots, instances, per_copy, rotors
    ):
        layout = JointLayout.from_plant(plant, robot, instance)
        check_mass_matrix(plant, layout, robot.model_path)
        if [layout.names[i] for i in layout.elastic] != elastic:
            raise RuntimeError(
                f"rotor order {elastic} differs from the layout's elastic "
                f"joints {[layout.names[i] for i in layout.elastic]}"
            )
        rotor_q = [j.position_start() for j in rotor_joints]
        rotor_v = [j.velocity_start() for j in rotor_joints]
        if rotor_q and (min(rotor_q) < nq - n_rot or min(rotor_v) < nv - n_rot):
            raise RuntimeError("the rotors' coordinates are not the plant's last ones")
        side = MotorSideConfig(layout, float(robot.spec.coulomb_velocity_scale), nv)
        check_time_step(plant, layout, side, float(time_step), m_min)
        configs.append(TransmissionConfig(side, nq, nv, rotor_q, rotor_v))
        layouts.append(layout)
    nx = nq + nv
    rotor_insts = [inst for inst, _ in rotors]
    if primitives:
        forces, torque_inputs, ext_inputs, sensed, motor_ports, spring_ports = _wire_primitives(
            inner, plant, configs, layouts, instances, time_step, batch
        )
    else:
        # Each copy's [link state; rotor state] (its sensed readings), one Multiplexer
        # read by the measured_state selection (and the batch's state output).
        sensed, motor_ports = [], []
        for k, (instance, rotor_inst) in enumerate(zip(instances, rotor_insts)):
            link_state = plant.get_state_output_port(instance)
            motor_state = plant.get_state_output_port(rotor_inst)
            mux = inner.AddNamedSystem(
                f"{k}/sensed_mux" if batch else "sensed_mux",
                Multiplexer([link_state.size(), motor_state.size()]),
            )
            inner.Connect(link_state, mux.get_input_port(0))
            inner.Connect(motor_state, mux.get_input_port(1))
            sensed.append(mux.get_output_port())
            motor_ports.append(motor_state)
        forces = inner.AddNamedSystem("transmission", TransmissionForces_[None](configs))
        inner.Connect(plant.get_state_output_port(), forces.GetInputPort("plant_state"))
        inputs = inner.AddNamedSystem(
            "transmission_inputs", Multiplexer([nx] + [lay.n_measured for lay in layouts])
        )
        inner.Connect(plant.get_state_output_port(), inputs.get_input_port(0))
        inner.Connect(inputs.get_output_port(), forces.GetInputPort("state_and_torque"))
        inner.Connect(
            forces.GetOutputPort("generalized_force"),
            plant.get_applied_generalized_force_input_port(),
        )
        sfx = [f"_{k}" if batch else "" for k in range(K)]
        torque_inputs = [inputs.get_input_port(k + 1) for k in range(K)]
        ext_inputs = [forces.GetInputPort(f"external_torque{x}") for x in sfx]
        spring_ports = [forces.GetOutputPort(f"spring_torque{x}") for x in sfx]
    handles = []
    for k, (robot, instance, layout, (rotor_inst, _)) in enumerate(
        zip(robots, instances, layouts, rotors)
    ):
        pre = f"{k}/" if batch else ""
        n_e = layout.n_elastic
        link_state = plant.get_state_output_port(instance)
        motor_state = motor_ports[k]
        select = inner.AddNamedSystem(
            f"{pre}measured_selector", MatrixGain(measured_selection(layout))
        )
        inner.Connect(sensed[k], select.get_input_port())
        if batch:  # state_k = [q_k; v_k; theta_k; theta_dot_k]
            state_port = sensed[k]
        elif primitives and link_state.size() == nx:  # the robot is the whole plant
            state_port = sensed[k]
        elif primitives:  # [links' and environment's q; their v; theta; theta_dot]
            mux = inner.AddNamedSystem("state_mux", Multiplexer([nx, 2 * n_e]))
            inner.Connect(plant.get_state_output_port(), mux.get_input_port(0))
            inner.Connect(motor_state, mux.get_input_port(1))
            state_port = mux.get_output_port()
        else:
            # state = [links' and environment's q; their v; theta; theta_dot] (the
            # continuous plant's layout): the plant state with the rotors moved last.
            nql, nvl = nq - n_e, nv - n_e
            S = np.zeros((nq + nv, nq + nv))
            rows = (
                list(range(nql))
                + list(range(nq, nq + nvl))
                + list(range(nql, nq))
                + list(range(nq + nvl, nq + nv))
            )
            S[np.arange(nq + nv), rows] = 1.0
            state = inner.AddNamedSystem("state_selector", MatrixGain(S))
            inner.Connect(plant.get_state_output_port(), state.get_input_port())
            state_port = state.get_output_port()
        inner.ExportInput(torque_inputs[k], f"{pre}motor_torque")
        inner.ExportInput(ext_inputs[k], f"{pre}external_torque")
        inner.ExportOutput(link_state, f"{pre}link_state")
        inner.ExportOutput(motor_state, f"{pre}motor_state")
        inner.ExportOutput(spring_ports[k], f"{pre}spring_torque")
        inner.ExportOutput(select.get_output_port(), f"{pre}measured_state")
        inner.ExportOutput(state_port, f"{pre}state")
        handles.append(
            dict(
                robot=robot,
                layout=layout,
                instance=instance,
                rotor_instance=rotor_inst,
                port_prefix=pre,
                motor_integrator=forces.rotor_systems[k] if primitives else None,
            )
        )
    inner.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    inner.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
    diagram = inner.Build()
    diagram.set_name(name)
    return diagram, [
        ElasticPlant(
            diagram=diagram,
            plant=plant,
            scene_graph=scene_graph,
            motor_side=forces,
            time_step=float(time_step),
            batch_index=k if batch else -1,
            **h,
        )
        for k, h in enumerate(handles)
    ]
