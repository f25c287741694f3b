"""K compiled elastic-joint plants advanced by ONE Python call per control period.

A batch of the compiled plant (:mod:`ej_drake.plant.compiled_plant`; docs/plant.md):
the K copies' discrete states [z_k; tau_e_k] are one state vector of one
LeafSystem, :class:`BatchedCompiledPlantSystem`, whose periodic update at every t_j
= j h reads every copy's motor torque (one C++ Multiplexer: one input evaluation)
and calls one numba kernel, :func:`ej_drake.plant.compiled_kernel.batch_steps`,
which advances copy after copy with the single plant's own step function of the
scheme (:func:`~ej_drake.plant.compiled_kernel.rk3_steps` by default) on that copy's
own tree, motor-side tables and scratch. So copy k computes bit for bit what it
computes alone (tests/test_compiled_batch.py), and a period costs one Python call
for all K plants instead of K.

The copies may differ in anything the kernel takes per copy: the robot (its
masses, spring and damping scales, a payload, even its joint count), the gains and
trajectory of its controller, its noise seed. They share the period and the
number of RK3 sub-steps.

Copy k's ports are the port contract's names prefixed with ``"k/"``
(``ElasticPlant.input_port`` / ``output_port`` with ``port_prefix``), each copy's
outputs C++ selections of its block of the one state vector (a Demultiplexer, then
the single plant's own output wiring, :func:`~ej_drake.plant.compiled_parts.wire_outputs`).

.. pydrake_system::

    name: CompiledElasticPlants
    input_ports:
    - 0/motor_torque
    - 0/external_torque
    - ...
    output_ports:
    - 0/link_state
    - 0/motor_state
    - 0/spring_torque
    - 0/measured_state
    - 0/state
    - 0/query_object
    - 0/contact_results
    - ...
"""

from __future__ import annotations

from typing import List, Optional, Sequence

import numpy as np
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer, Multiplexer

from ej_drake.dynamics.tree import build_tree
from ej_drake.plant.compiled_kernel import batch_steps, scheme_index, scratch_size, spring_torques
from ej_drake.plant.compiled_parts import (
    check_step,
    compiled_model,
    selection_index,
    start_controller,
    start_rows,
    typed_list,
    wire_outputs,
)
from ej_drake.plant.compiled_plant import CompiledElasticPlant
from ej_drake.plant.elastic_plant import measured_selection
from ej_drake.plant.motor_side import MotorSideConfig


class BatchedCompiledPlantSystem(LeafSystem):
    """K compiled plants as one discrete system (module docstring).

    Ports: input ``motor_torque`` (sum of the copies' n_m: [u_0; u_1; ...], Nm),
    inputs ``k/external_torque`` (n_k, Nm; optional: zero when unconnected; read only
    for the copies listed in ``external``, default all, the others' tau_ext 0); output
    ``state_and_spring_torque``, the one discrete state vector [z_0; tau_e_0; z_1;
    tau_e_1; ...] with z_k = [q; v; theta; theta_dot] of copy k (2 n_k + 2 n_e,k:
    rad, m, rad/s, m/s) and tau_e_k its spring torques (n_e,k, Nm). One periodic
    update every ``time_step`` s advances every copy by ``substeps`` steps of
    ``time_step / substeps`` of ``scheme`` (a
    :data:`~ej_drake.plant.compiled_kernel.SCHEMES` name, as the single plant)."""

    def __init__(
        self,
        trees: Sequence,
        configs: Sequence[MotorSideConfig],
        time_step: float,
        substeps=1,
        external: Optional[Sequence[int]] = None,
        controllers: Optional[Sequence] = None,
        selections: Optional[Sequence] = None,
        scheme: str = "runge_kutta3",
        sampler=None,
        periods: int = 1,
    ):
        super().__init__()
        self._scheme = scheme
        self._scheme_index = scheme_index(scheme)
        self._cfgs = list(configs)
        K = len(self._cfgs)
        self._h = float(time_step) / int(substeps)
        self._substeps = int(substeps)
        self._time_step = float(time_step)
        self._ctrls = list(controllers) if controllers is not None else None
        # copy k's block: [z_k; tau_e_k] (nx_k), then with a controller [y_k; s_k]
        self._nx = [2 * c.n + 3 * c.n_e for c in self._cfgs]
        extra = [0] * K
        if self._ctrls is not None:
            extra = [c.terms_size + c.internal_size for c in self._ctrls]
        self._nz = [2 * c.n + 2 * c.n_e for c in self._cfgs]
        sizes = [a + b for a, b in zip(self._nx, extra)]
        self._xo = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self._uo = np.concatenate([[0], np.cumsum([c.n_m for c in self._cfgs])]).astype(np.int64)
        self._eo = np.concatenate([[0], np.cumsum([c.n for c in self._cfgs])]).astype(np.int64)
        if self._ctrls is None:
            self._u_port = self.DeclareVectorInputPort("motor_torque", int(self._uo[-1]))
        else:  # the closed loop: every copy's controller inside the update
            self._loops = []
            for k, (ctrl, S) in enumerate(zip(self._ctrls, selections)):
                sel = selection_index(S)
                a = int(self._xo[k]) + self._nx[k]
                b = a + ctrl.terms_size
                self._loops.append((ctrl, sel + int(self._xo[k]), a, b, b + ctrl.internal_size))
            self._u_index = np.concatenate(
                [np.arange(a, a + c.n_m) for c, (_, _, a, _, _) in zip(self._cfgs, self._loops)]
            ).astype(np.int64)
        # ``sampler(loops)``: one callable that samples every copy's controller at once
        # (the scenario layer's BatchSampler.of), or None: one Python call per copy
        self._sampler = sampler(self._loops) if sampler and self._ctrls is not None else None
        self._ext_ports = [
            self.DeclareVectorInputPort(f"{k}/external_torque", c.n)
            for k, c in enumerate(self._cfgs)
        ]
        # M control periods per update (one compiled call; each copy's M rows
        # [z_k; tau_e_k; y_k] after the copies' blocks): with the sampler only
        self._periods = int(periods) if self._sampler is not None else 1
        head, m = int(self._xo[-1]), self._periods
        self._row_size = np.zeros(K, np.int64)
        if m > 1:
            self._row_size[:] = [nx + c.terms_size for nx, c in zip(self._nx, self._ctrls)]
        self._rows_o = head + np.concatenate([[0], np.cumsum(m * self._row_size)[:-1]])
        self._rows_o = self._rows_o.astype(np.int64)
        total = head + (int(m * self._row_size.sum()) if m > 1 else 0)
        index = self.DeclareDiscreteState(total)
        self.DeclareStateOutputPort("state_and_spring_torque", index)
        self._ext = np.zeros(int(self._eo[-1]))
        self._u_buf = np.zeros(int(self._uo[-1]))
        # The copies whose external_torque the update reads (each read costs a Python
        # call per period; the others' tau_ext is 0).
        ext = range(K) if external is None else sorted(set(int(k) for k in external))
        self._read = [(self._ext_ports[k], int(self._eo[k]), int(self._eo[k + 1])) for k in ext]
        self._ips = typed_list([c.fast[0] for c in self._cfgs])
        self._fps = typed_list([c.fast[1] for c in self._cfgs])
        self._args = (
            self._xo,
            self._uo,
            self._eo,
            typed_list([t.idata for t in trees]),
            typed_list([t.fbuf for t in trees]),
            typed_list([t.flayout for t in trees]),
            self._ips,
            self._fps,
            typed_list([np.zeros(scratch_size(c.n, c.n_e, c.n_m)) for c in self._cfgs]),
        )
        self._size = K
        update = self._update if self._ctrls is None else self._update_closed
        if m > 1:
            update = self._update_block
            self._block_args = (
                self._u_index,
                np.zeros(self._u_index.size),
                self._ext,
                self._h,
                self._substeps,
                self._scheme_index,
                *self._args,
            )
        self.DeclarePeriodicDiscreteUpdateEvent(m * self._time_step, 0.0, update)

    @property
    def size(self) -> int:
        """K, the number of copies."""
        return self._size

    @property
    def configs(self) -> List[MotorSideConfig]:
        """Each copy's motor-side configuration."""
        return list(self._cfgs)

    @property
    def time_step(self) -> float:
        """The update period (s)."""
        return self._time_step

    @property
    def substeps(self) -> int:
        """Steps of the scheme per update."""
        return self._substeps

    @property
    def scheme(self) -> str:
        """The fixed-step scheme (a :data:`~ej_drake.plant.compiled_kernel.SCHEMES` name)."""
        return self._scheme

    @property
    def samples_at_once(self) -> bool:
        """True if one call samples every copy's controller (the ``sampler``), False
        if each copy's ``closed_loop_step`` is called in turn (or no controllers)."""
        return self._sampler is not None

    def block(self, k: int) -> slice:
        """Copy k's block of the state vector: [z_k; tau_e_k] (and, with controllers,
        its controller's [y_k; s_k] after it)."""
        return slice(int(self._xo[k]), int(self._xo[k + 1]))

    def plant_size(self, k: int) -> int:
        """Length of copy k's [z_k; tau_e_k]."""
        return self._nx[k]

    @property
    def controllers(self):
        """The copies' controllers run inside the update (the closed loop), or None."""
        return None if self._ctrls is None else list(self._ctrls)

    def _update_closed(self, context, discrete_state):
        """The closed loop of every copy (CompiledPlantSystem's, K at a time): all
        plants advanced by one kernel call with their held torques, then each copy's
        controller sampled at t_{k+1} on its new state."""
        ext = self._ext
        for port, a, b in self._read:
            ext[a:b] = port.Eval(context) if port.HasValue(context) else 0.0
        # writable arrays only (CompiledPlantSystem._update): out holds the current
        # state on entry and is the steps' input and output; u is gathered (a copy)
        out = discrete_state.get_mutable_value()
        h, m, i = self._h, self._substeps, self._scheme_index
        batch_steps(out, out[self._u_index], ext, h, m, i, *self._args, out)
        t = (round(context.get_time() / self._time_step) + 1) * self._time_step
        if self._sampler is not None:  # every copy's stack in one compiled call
            self._sampler(t, out)
            return
        for ctrl, sel, a, b, c in self._loops:
            # s in place: out holds the current state on entry (Drake preloads it), and
            # a writable s keeps the stack kernel at one numba signature without a copy
            ctrl.closed_loop_step(t, out[sel], out[a:b], out[b:c], out[b:c])

    def _update_block(self, context, discrete_state):
        """M closed-loop periods of every copy in one compiled call (the sampler's
        block); external torques read once per update."""
        ext = self._ext
        for port, a, b in self._read:
            ext[a:b] = port.Eval(context) if port.HasValue(context) else 0.0
        out = discrete_state.get_mutable_value()
        k0 = round(context.get_time() / self._time_step)
        rows = (self._rows_o, self._row_size)
        self._sampler.block(k0, self._time_step, self._periods, out, self._block_args, *rows)

    @property
    def periods(self) -> int:
        """Control periods per update (M; 1 but for closed loops built with more)."""
        return self._periods

    def rows_size(self, k: int) -> int:
        """Length of copy k's block of M rows (0 for M = 1)."""
        return int(self._periods * self._row_size[k]) if self._periods > 1 else 0

    def initialize_copy_controller(self, k: int, context, q0) -> None:
        """Copy k's controller sample at the context's time from its state z_k already
        set (CompiledPlantSystem.initialize_controller)."""
        ctrl, sel, a, b, c = self._loops[k]
        start_controller(ctrl, context, sel, a, b, c, q0)
        if self._periods > 1:
            rows = ([self._rows_o[k]], [self._row_size[k]])
            start_rows(context, rows, [int(self._xo[k])], self._periods)

    def _update(self, context, discrete_state):
        u = self._u_buf  # writable arrays only (_update_closed)
        u[:] = self._u_port.Eval(context)
        ext = self._ext
        for port, a, b in self._read:
            ext[a:b] = port.Eval(context) if port.HasValue(context) else 0.0
        out = discrete_state.get_mutable_value()
        batch_steps(out, u, ext, self._h, self._substeps, self._scheme_index, *self._args, out)

    def spring_torque_of(self, k: int, z) -> np.ndarray:
        """tau_e (n_e) of copy k at its state z."""
        c = self._cfgs[k]
        out = np.zeros(c.n_e)
        W = np.zeros(scratch_size(c.n, c.n_e, c.n_m))
        spring_torques(np.array(z, float), self._ips[k], self._fps[k], W, out)
        return out

    def state_of_copy(self, k: int, context) -> np.ndarray:
        """z_k (a read-only view) in this system's own context."""
        a = int(self._xo[k])
        return context.get_discrete_state_vector().get_value()[a : a + self._nz[k]]

    def set_copy_state(self, k: int, context, z) -> None:
        """Set z_k (and the spring torques it gives) in this system's own context."""
        z = np.asarray(z, float)
        x = context.get_mutable_discrete_state_vector().get_mutable_value()
        a = int(self._xo[k])
        x[a : a + self._nx[k]] = np.concatenate([z, self.spring_torque_of(k, z)])


class BatchCopy:
    """Copy k of a :class:`BatchedCompiledPlantSystem` as the ``motor_side`` of its
    :class:`~ej_drake.plant.compiled_plant.CompiledElasticPlant`: what that reads of
    a CompiledPlantSystem (its configuration, its state in the system's context)."""

    def __init__(self, system: BatchedCompiledPlantSystem, k: int):
        self._system, self._k = system, int(k)

    @property
    def system(self) -> BatchedCompiledPlantSystem:
        """The batch's one system."""
        return self._system

    @property
    def config(self) -> MotorSideConfig:
        return self._system.configs[self._k]

    @property
    def time_step(self) -> float:
        return self._system.time_step

    @property
    def substeps(self) -> int:
        return self._system.substeps

    @property
    def scheme(self) -> str:
        return self._system.scheme

    @property
    def periods(self) -> int:
        return self._system.periods

    def GetMyContextFromRoot(self, root):
        return self._system.GetMyContextFromRoot(root)

    def GetMyMutableContextFromRoot(self, root):
        return self._system.GetMyMutableContextFromRoot(root)

    def state_of(self, context) -> np.ndarray:
        return self._system.state_of_copy(self._k, context)

    def set_state(self, context, z) -> None:
        self._system.set_copy_state(self._k, context, z)

    def spring_torque_of(self, z) -> np.ndarray:
        return self._system.spring_torque_of(self._k, z)

    @property
    def controller(self):
        """Copy k's controller run inside the batch's update, or None."""
        ctrls = self._system.controllers
        return None if ctrls is None else ctrls[self._k]

    def initialize_controller(self, context, q0) -> None:
        self._system.initialize_copy_controller(self._k, context, q0)


def make_compiled_elastic_plants(
    robots: Sequence,
    time_step: float,
    payloads: Optional[Sequence] = None,
    substeps: int = 1,
    name: str = "compiled_plants",
    external: Optional[Sequence[int]] = None,
    controllers: Optional[Sequence] = None,
    scheme: str = "runge_kutta3",
    sampler=None,
    periods: int = 1,
):
    """K robots (Robot or shipped names; each with its payload or None) as one batch of
    the compiled plant (module docstring) advancing every ``time_step`` s (> 0) by
    ``substeps`` steps of ``scheme`` (a :data:`~ej_drake.plant.compiled_kernel.SCHEMES`
    name): (Diagram, [CompiledElasticPlant]), copy k's handles with
    ``batch_index`` k and ``port_prefix`` ``"k/"``. ``external``: the copies whose
    ``k/external_torque`` input is read (None: all; a copy not listed gets tau_ext = 0
    whatever is connected, and costs the update no Python call). ``controllers``:
    one sampled controller per copy run inside the update (the closed loop of
    :class:`~ej_drake.plant.compiled_plant.CompiledPlantSystem`, K at a time): no
    ``k/motor_torque`` inputs then, and outputs ``k/controller_terms`` and
    ``k/closed_loop_state`` per copy, as the single plant's. ``sampler``: with
    ``controllers``, a factory that takes the copies' closed loops [(controller,
    measured_state index into the batch state, a, b, c)] and returns one callable
    ``sample(t, out)`` that samples every copy's controller in one call (or None:
    one ``closed_loop_step`` call per copy), e.g.
    :meth:`ej_drake.scenario.fused_stack.BatchSampler.of`. ``periods`` M > 1 with
    a sampler: one update every M periods advances every copy M periods in one
    compiled call, each copy's M rows in its output ``k/closed_loop_block`` (as the
    single plant's).

    Raises:
        ValueError: one line starting "plant: compiled: " (what the compiled plant
            refuses, for any copy), or no robots.
    """
    robots = list(robots)
    payloads = list(payloads) if payloads is not None else [None] * len(robots)
    if len(payloads) != len(robots) or not robots:
        raise ValueError("make_compiled_elastic_plants needs one payload (or None) per robot")
    check_step(time_step, substeps, scheme)
    inner = DiagramBuilder()
    models = [
        compiled_model(inner, r, p, prefix=f"{k}/")
        for k, (r, p) in enumerate(zip(robots, payloads))
    ]
    core = inner.AddNamedSystem(
        "compiled_plants",
        BatchedCompiledPlantSystem(
            [build_tree(m[1]) for m in models],
            [m[4] for m in models],
            time_step,
            substeps,
            external,
            controllers,
            [measured_selection(m[3]) for m in models],
            scheme,
            sampler,
            periods,
        ),
    )
    demux = inner.AddNamedSystem(
        "copy_split",
        Demultiplexer(
            [core.block(k).stop - core.block(k).start for k in range(len(models))]
            + [core.rows_size(k) for k in range(len(models)) if core.periods > 1]
        ),
    )
    inner.Connect(core.GetOutputPort("state_and_spring_torque"), demux.get_input_port())
    if controllers is None:
        torques = inner.AddNamedSystem(
            "motor_torque_mux", Multiplexer([m[3].n_measured for m in models])
        )
        inner.Connect(torques.get_output_port(), core.GetInputPort("motor_torque"))
    for k, (_, plant, scene_graph, layout, _, _) in enumerate(models):
        block = demux.get_output_port(k)
        if controllers is not None:  # [z; tau_e; y; s] -> [z; tau_e], y
            ctrl = controllers[k]
            sizes = [core.plant_size(k), ctrl.terms_size]
            sizes += [ctrl.internal_size] if ctrl.internal_size else []
            parts = inner.AddNamedSystem(f"{k}/closed_loop_split", Demultiplexer(sizes))
            inner.Connect(block, parts.get_input_port())
            inner.ExportOutput(parts.get_output_port(1), f"{k}/controller_terms")
            inner.ExportOutput(block, f"{k}/closed_loop_state")
            if core.periods > 1:
                rows = demux.get_output_port(len(models) + k)
                inner.ExportOutput(rows, f"{k}/closed_loop_block")
            block = parts.get_output_port(0)
        else:
            inner.ExportInput(torques.get_input_port(k), f"{k}/motor_torque")
        wire_outputs(inner, block, plant, scene_graph, layout, prefix=f"{k}/")
        inner.ExportInput(core.GetInputPort(f"{k}/external_torque"), f"{k}/external_torque")
    diagram = inner.Build()
    diagram.set_name(name)
    plants = [
        CompiledElasticPlant(
            diagram=diagram,
            plant=plant,
            scene_graph=scene_graph,
            motor_side=BatchCopy(core, k),
            motor_integrator=None,
            robot=robot,
            layout=layout,
            instance=instance,
            time_step=float(time_step),
            batch_index=k,
            port_prefix=f"{k}/",
            drawing_context=plant.CreateDefaultContext(),
            scheme=scheme,
        )
        for k, (robot, plant, scene_graph, layout, _, instance) in enumerate(models)
    ]
    return diagram, plants
