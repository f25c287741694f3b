"""What the compiled plants share: one arm's (:mod:`ej_drake.plant.compiled_plant`)
and a batch's (:mod:`ej_drake.plant.compiled_batch`).

The model of one robot (:func:`compiled_model`: its MultibodyPlant, never
simulated, for geometry, limits, g(q) and energy) with the one-line refusals of
what the compiled kernels do not model (contact, springs that are not cubic
polynomials, joints out of order, a bad step or scheme), the port contract's
outputs of one robot wired from its [z; tau_e] in C++ systems
(:func:`wire_outputs`), and the closed loop's start (the first controller sample,
the M rows the run logger records at t0).
"""

from __future__ import annotations

from typing import Union

import numpy as np
from numba.typed import List as TypedList
from pydrake.common.value import AbstractValue
from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantValueSource,
    ConstantVectorSource,
    Demultiplexer,
    MatrixGain,
    PassThrough,
)
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from ej_drake.plant.compiled_kernel import scheme_index
from ej_drake.plant.elastic_plant import finalize_robot, measured_selection
from ej_drake.robot import JointLayout, Robot, add_robot, load_robot

__all__ = [
    "REFUSAL",
    "check_step",
    "refuse",
    "compiled_model",
    "selection_index",
    "start_controller",
    "start_rows",
    "typed_list",
    "wire_outputs",
]

#: What the compiled plant refuses starts with this (the scenario key's value).
REFUSAL = "plant: compiled"


def typed_list(arrays) -> TypedList:
    """A numba typed List of ``arrays`` (one type), as the batch kernels take."""
    out = TypedList()
    for a in arrays:
        out.append(a)
    return out


def start_rows(context, rows, starts, m: int) -> None:
    """After the first controller samples: the last of each copy's M rows (``rows``
    = (row offsets, row sizes)) = its [z; tau_e; y] at ``starts[k]`` of the state
    vector: what the run logger records at t0 (a closed loop with M > 1)."""
    x = context.get_mutable_discrete_state_vector().get_mutable_value()
    for k, (o, r) in enumerate(zip(*rows)):
        x[o + (m - 1) * r : o + m * r] = x[starts[k] : starts[k] + r]


def selection_index(selection) -> np.ndarray:
    """The column of each row of a 0/1 selection matrix with one 1 per row (the
    measured_state selection): measured_state = z[index]."""
    S = np.asarray(selection, float)
    index = np.argmax(S, axis=1)
    if not np.array_equal(S, np.eye(S.shape[1])[index]):
        raise ValueError("selection: not one 1 per row")
    return index


def start_controller(ctrl, context, sel, a: int, b: int, c: int, q0) -> None:
    """A closed loop's first controller sample at the context's time t0, from the
    plant state already set in ``context`` (the system's own, its state vector
    holding y at [a, b) and s at [b, c); ``sel`` the measured_state index):
    s0 = ``ctrl.initial_internal_state(t0, measured_state, q0)``, then y and s after
    the sample at t0."""
    t = context.get_time()
    x = context.get_mutable_discrete_state_vector().get_mutable_value()
    meas = np.array(x[sel])
    s0 = ctrl.initial_internal_state(t, meas, q0)
    terms, s1 = np.zeros(b - a), np.zeros(c - b)
    ctrl.closed_loop_step(t, meas, terms, s0, s1)
    x[a:b], x[b:c] = terms, s1


def refuse(reason: str):
    """Raise the compiled plant's one-line refusal (ValueError) of ``reason``."""
    raise ValueError(f"{REFUSAL}: {reason}; use plant: continuous (or discrete)")


def _check_supported(plant: MultibodyPlant, scene_graph, layout: JointLayout, cfg) -> None:
    """Refuse (one line, ValueError) what the compiled plant does not model."""
    pairs = scene_graph.model_inspector().GetCollisionCandidates()
    if pairs:
        a, b = next(iter(pairs))
        insp = scene_graph.model_inspector()
        refuse(
            f"{len(pairs)} pair(s) of geometries can collide (e.g. '{insp.GetName(a)}' and "
            f"'{insp.GetName(b)}') and it has no contact"
        )
    n = layout.n
    in_order = (
        plant.num_positions() == n
        and plant.num_velocities() == n
        and np.array_equal(layout.q_start, np.arange(n))
        and np.array_equal(layout.v_start, np.arange(n))
    )
    if not in_order:
        refuse("the robot's joints are not its plant's coordinates in order")
    if cfg.fast is None:
        refuse("a spring is not a cubic polynomial k1 phi + k3 phi^3 (the compiled motor side's)")


def check_step(time_step: float, substeps: int, scheme: str = "runge_kutta3") -> None:
    """Refuse (one line, ValueError) a time step that is not finite and > 0, fewer
    than one sub-step, or a scheme that is not one of
    :data:`~ej_drake.plant.compiled_kernel.SCHEMES`."""
    scheme_index(scheme)
    if not (np.isfinite(time_step) and time_step > 0):
        raise ValueError(f"{REFUSAL}: the time step must be finite and > 0, got {time_step}")
    if int(substeps) < 1:
        raise ValueError(f"{REFUSAL}: substeps must be >= 1, got {substeps}")


def compiled_model(inner: DiagramBuilder, robot: Union[Robot, str], payload=None, prefix=""):
    """(robot, MultibodyPlant, SceneGraph, JointLayout, MotorSideConfig, model instance)
    of one robot
    for a compiled plant: the SceneGraph added to ``inner`` (named ``prefix +
    "scene_graph"``), the MultibodyPlant (geometry, limits, g(q), energy; never
    simulated, not a system of the Diagram) finalized and checked
    (:func:`_check_supported`: a one-line ValueError for what it cannot model)."""
    if not isinstance(robot, Robot):
        robot = load_robot(robot)
    scene_graph = inner.AddNamedSystem(f"{prefix}scene_graph", SceneGraph())
    plant = MultibodyPlant(0.0)  # geometry, limits, g(q), energy: never simulated
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    instance = add_robot(plant, robot, payload)
    layout, cfg = finalize_robot(plant, robot, instance)
    _check_supported(plant, scene_graph, layout, cfg)
    return robot, plant, scene_graph, layout, cfg, instance


def wire_outputs(inner: DiagramBuilder, state_and_spring, plant, scene_graph, layout, prefix=""):
    """Export the port contract's outputs (named ``prefix + name``) of one robot from
    ``state_and_spring``, an output port carrying its [z; tau_e] (2n + 3 n_e): C++
    Demultiplexers and a MatrixGain, the geometry poses from z's link part."""
    n, n_e = layout.n, layout.n_elastic
    if n_e:  # [z; tau_e] -> state z, spring_torque; z -> link_state, motor_state
        out = inner.AddNamedSystem(f"{prefix}spring_split", Demultiplexer([2 * n + 2 * n_e, n_e]))
        inner.Connect(state_and_spring, out.get_input_port())
        state, spring = out.get_output_port(0), out.get_output_port(1)
        split = inner.AddNamedSystem(f"{prefix}state_split", Demultiplexer([2 * n, 2 * n_e]))
        inner.Connect(state, split.get_input_port())
        link, motor = split.get_output_port(0), split.get_output_port(1)
    else:  # the state is z alone
        state = state_and_spring
        through = inner.AddNamedSystem(f"{prefix}link_state", PassThrough(2 * n))
        inner.Connect(state, through.get_input_port())
        link = through.get_output_port()
        motor = inner.AddNamedSystem(f"{prefix}motor_state", ConstantVectorSource(np.zeros(0)))
        motor = motor.get_output_port()
        spring = inner.AddNamedSystem(f"{prefix}spring_torque", ConstantVectorSource(np.zeros(0)))
        spring = spring.get_output_port()
    select = inner.AddNamedSystem(
        f"{prefix}measured_selector", MatrixGain(measured_selection(layout))
    )
    inner.Connect(state, select.get_input_port())
    poses = inner.AddNamedSystem(
        f"{prefix}geometry_poses",
        MultibodyPositionToGeometryPose(plant, input_multibody_state=True),
    )
    inner.Connect(link, poses.get_input_port())
    inner.Connect(poses.get_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
    contact = inner.AddNamedSystem(
        f"{prefix}contact_results", ConstantValueSource(AbstractValue.Make(ContactResults()))
    )
    inner.ExportOutput(link, f"{prefix}link_state")
    inner.ExportOutput(motor, f"{prefix}motor_state")
    inner.ExportOutput(spring, f"{prefix}spring_torque")
    inner.ExportOutput(select.get_output_port(), f"{prefix}measured_state")
    inner.ExportOutput(state, f"{prefix}state")
    inner.ExportOutput(scene_graph.get_query_output_port(), f"{prefix}query_object")
    inner.ExportOutput(contact.get_output_port(), f"{prefix}contact_results")
