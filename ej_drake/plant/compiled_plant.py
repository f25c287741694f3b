"""The compiled elastic-joint plant: one discrete LeafSystem, one kernel call per period.

For fast float runs (``plant: compiled`` in a scenario; docs/plant.md). The same
model and port contract as the continuous plant (:mod:`ej_drake.plant.elastic_plant`),
a different integrator owner: the whole state z = [q; v; theta; theta_dot] is the
discrete state of :class:`CompiledPlantSystem`, whose periodic update at every
t_k = k h reads the motor torque (and tau_ext) once and advances z by one period
with :func:`ej_drake.plant.compiled_kernel.rk3_steps`: Drake's ``runge_kutta3``
stages at the fixed step h (or ``substeps`` steps of h / substeps; or, with
``scheme="semi_explicit_euler"``, Drake's semi-explicit Euler, one evaluation per
step: :func:`~ej_drake.plant.compiled_kernel.semi_explicit_euler_steps`; or one of
the two schemes of its own, ``velocity_verlet`` and ``leapfrog``, which Drake does
not have: :data:`~ej_drake.plant.compiled_kernel.OWN_SCHEMES`), the right-hand
side being the continuous plant's own motor-side kernel plus the dynamics core's
forward dynamics. So a scenario with sampled control (a torque held over
[t_k, t_{k+1})) runs as the continuous plant under ``runge_kutta3`` at the fixed
step h = the control period, to rounding (tests/test_compiled_plant.py), with one
Python call per period instead of three derivative evaluations per step (and under
``semi_explicit_euler`` as the continuous plant under that scheme, to rounding).

What it cannot do is refused with one line (:func:`make_compiled_elastic_plant`):
environment bodies (``add_environment``), any pair of geometries that can collide
(it has no contact), springs that are not cubic polynomials (the motor-side
kernel's), and a robot whose joints are not its plant's coordinates in order.
Joint limits are not enforced, as in the continuous MultibodyPlant.

A MultibodyPlant of the same robot is built but never simulated: it holds the
geometry (registered with the Diagram's SceneGraph; ``query_object`` poses the
bodies from the compiled state through Drake's ``MultibodyPositionToGeometryPose``
when a visualizer asks), the joint limits and names, and gives g(q) for the static
equilibrium and M, U for the energy (:meth:`ElasticPlant.energy
<ej_drake.plant.elastic_plant.ElasticPlant.energy>`).

.. pydrake_system::

    name: CompiledElasticPlant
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

``state``, ``spring_torque``, ``link_state``, ``motor_state`` and ``measured_state``
are C++ selections (Demultiplexers, a MatrixGain) of the system's one discrete
state vector [z; tau_e] (no Python); ``contact_results`` is always empty.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Optional, Union

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import (
    Demultiplexer,
)

from ej_drake.dynamics.tree import build_tree
from ej_drake.plant.compiled_kernel import (
    derivatives,
    scheme_index,
    scheme_steps,
    scratch_size,
    spring_torques,
)
from ej_drake.plant.compiled_parts import (
    check_step,
    compiled_model,
    refuse,
    selection_index,
    start_controller,
    start_rows,
    typed_list,
    wire_outputs,
)
from ej_drake.plant.elastic_plant import ElasticPlant, measured_selection
from ej_drake.plant.motor_side import MotorSideConfig
from ej_drake.robot import Payload, Robot


class CompiledPlantSystem(LeafSystem):
    """The elastic-joint plant as one discrete system (module docstring).

    Ports: inputs ``motor_torque`` (n_m), ``external_torque`` (n, optional: zero
    when unconnected); output ``state_and_spring_torque``, the one discrete state
    vector [z; tau_e(z)] with z = [q; v; theta; theta_dot] (2n + 2n_e) and the
    spring torques tau_e (n_e) at z (one group: each group costs the update a
    Python accessor call). One periodic update every ``time_step`` s advances z by
    ``substeps`` steps of ``time_step / substeps`` of ``scheme`` (a
    :data:`~ej_drake.plant.compiled_kernel.SCHEMES` name: Drake's ``runge_kutta3``,
    the default, or ``semi_explicit_euler``, or our ``velocity_verlet`` or
    ``leapfrog``).

    With a ``controller`` (the closed loop, :func:`make_compiled_elastic_plant`) the
    sampled controller runs inside the same update, so a control period is ONE
    Python call: the state vector is [z; tau_e; y; s], y = [u; desired; r] the
    controller's sample at the current t_k (u the torque held over [t_k, t_{k+1}),
    n_m first) and s its internal state for the next sample; the update advances z
    with u, then samples the controller at t_{k+1} from the new z (its
    ``closed_loop_step(t, measured_state, y_out, s_in, s_out)``, sizes
    ``terms_size`` and ``internal_size``;
    :class:`~ej_drake.scenario.fused_stack.FusedControlStack` is one). There is
    no ``motor_torque`` input then. This is the run of the same controller in the
    "direct" timing of a discrete plant (the plant reads u_k = the controller's
    output at z_k), to rounding."""

    def __init__(
        self,
        tree,
        config: MotorSideConfig,
        time_step: float,
        substeps: int = 1,
        controller=None,
        selection=None,
        scheme: str = "runge_kutta3",
        periods: int = 1,
        sampler=None,
    ):
        super().__init__()
        self._step = scheme_steps(scheme)
        self._scheme = scheme
        self._cfg = c = config
        self._tree = tree
        n, n_e, n_m = c.n, c.n_e, c.n_m
        self._h = float(time_step) / int(substeps)
        self._substeps = int(substeps)
        self._time_step = float(time_step)
        self._ctrl = controller
        if controller is None:
            self._u_port = self.DeclareVectorInputPort("motor_torque", n_m)
        self._ext_port = self.DeclareVectorInputPort("external_torque", n)
        self._nz = nz = 2 * n + 2 * n_e
        self._ny = controller.terms_size if controller is not None else 0
        self._ns = controller.internal_size if controller is not None else 0
        head = nz + n_e + self._ny + self._ns
        self._sel = selection_index(selection) if controller is not None else None
        loops = [(controller, self._sel, nz + n_e, nz + n_e + self._ny, head)]
        block = sampler(loops) if controller is not None and sampler and periods > 1 else None
        # M control periods per update (the closed loop's block of M rows; docs/plant.md)
        self._periods = int(periods) if block is not None else 1
        self._block = block
        row = nz + n_e + self._ny  # [z; tau_e; y]
        index = self.DeclareDiscreteState(head + (self._periods * row if block else 0))
        self.DeclareStateOutputPort("state_and_spring_torque", index)
        self._zero_ext = np.zeros(n)
        self._u_buf, self._ext_buf = np.zeros(n_m), np.zeros(n)
        ip, fp = c.fast
        self._args = (
            tree.idata,
            tree.fbuf,
            tree.flayout,
            ip,
            fp,
            np.zeros(scratch_size(n, n_e, n_m)),
        )
        if controller is None:
            self.DeclarePeriodicDiscreteUpdateEvent(self._time_step, 0.0, self._update)
        elif block is not None:  # one update per M periods, in one compiled call
            self._parts = loops[0][2:]
            self._rows = (np.array([head], np.int64), np.array([row], np.int64))
            self._block_ext = np.zeros(n)
            one = np.array([0, head], np.int64)
            self._block_args = (
                np.arange(nz + n_e, nz + n_e + n_m, dtype=np.int64),
                np.zeros(n_m),
                self._block_ext,
                self._h,
                self._substeps,
                scheme_index(scheme),
                one,
                np.array([0, n_m], np.int64),
                np.array([0, n], np.int64),
                *(typed_list([a]) for a in self._args),
            )
            period = self._periods * self._time_step
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update_block)
        else:  # measured_state = z[sel]: the selection matrix's one 1 per row
            a = nz + n_e
            self._parts = (a, a + self._ny, a + self._ny + self._ns)
            self.DeclarePeriodicDiscreteUpdateEvent(self._time_step, 0.0, self._update_closed)

    @property
    def config(self) -> MotorSideConfig:
        """The motor-side configuration (springs, motor inertias, friction)."""
        return self._cfg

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

    def _update(self, context, discrete_state):
        # The kernels get writable arrays only, so that each compiles once (numba
        # compiles a function again, with everything it calls, for a read-only
        # argument): out holds the current state on entry (Drake preloads it) and is
        # both the step's input and its output; u and tau_ext are copied.
        out = discrete_state.get_mutable_value()
        u = self._u_buf
        u[:] = self._u_port.Eval(context)
        ext = self._ext(context)
        idata, fbuf, flayout, ip, fp, W = self._args
        self._step(out, u, ext, self._h, self._substeps, idata, fbuf, flayout, ip, fp, W, out)

    def _ext(self, context):
        """tau_ext, writable (_update): a copy of the input when it is connected, else
        zeros (a buffer never written)."""
        if not self._ext_port.HasValue(context):
            return self._zero_ext
        self._ext_buf[:] = self._ext_port.Eval(context)
        return self._ext_buf

    def _update_closed(self, context, discrete_state):
        out = discrete_state.get_mutable_value()  # the current state on entry (_update)
        ext = self._ext(context)
        a, b, c = self._parts
        idata, fbuf, flayout, ip, fp, W = self._args
        u = out[a : a + self._cfg.n_m]  # y = [u; ...], after [z; tau_e]: not overwritten
        self._step(out, u, ext, self._h, self._substeps, idata, fbuf, flayout, ip, fp, W, out)
        t = (round(context.get_time() / self._time_step) + 1) * self._time_step  # t_{k+1}
        # s in place: out holds the current state on entry (Drake preloads it), and
        # a writable s keeps the stack kernel at one numba signature without a copy
        self._ctrl.closed_loop_step(t, out[self._sel], out[a:b], out[b:c], out[b:c])

    def _update_block(self, context, discrete_state):
        """M closed-loop periods in one call (the ``sampler``'s block), their M rows
        [z; tau_e; y] after the state; external torque read once per update."""
        out = discrete_state.get_mutable_value()
        has = self._ext_port.HasValue(context)
        self._block_ext[:] = self._ext_port.Eval(context) if has else 0.0
        k0 = round(context.get_time() / self._time_step)
        self._block.block(k0, self._time_step, self._periods, out, self._block_args, *self._rows)

    @property
    def periods(self) -> int:
        """Control periods per update (M; 1 but for a closed loop built with more)."""
        return self._periods

    @property
    def controller(self):
        """The sampled controller run inside the update, or None."""
        return self._ctrl

    def initialize_controller(self, context, q0) -> None:
        """With a controller: its sample at the context's time t0 from the state z
        already set (at rest on ``q0``, n_m rad), its internal state started as its
        ``initial_internal_state(t0, measured_state, q0)``; with M > 1 periods per
        update, the last of the M rows is that state (what the run logger records at
        t0)."""
        start_controller(self._ctrl, context, self._sel, *self._parts, q0)
        if self._periods > 1:
            start_rows(context, self._rows, [0], self._periods)

    def time_derivative(self, z, u, ext=None) -> np.ndarray:
        """f(z, u, tau_ext): the continuous plant's time derivative at state z (the
        kernel's right-hand side; tests and benchmarks)."""
        idata, fbuf, flayout, ip, fp, W = self._args
        zdot = np.empty(len(z))
        ext = self._zero_ext if ext is None else np.asarray(ext, float)
        z, u, ext = (np.array(a, float) for a in (z, u, ext))  # writable (_update)
        derivatives(z, u, ext, idata, fbuf, flayout, ip, fp, W, zdot)
        return zdot

    def step(self, z, u, ext=None) -> np.ndarray:
        """z one update period later with u (and tau_ext) held: what the periodic
        update computes, without a Drake context (benchmarks)."""
        idata, fbuf, flayout, ip, fp, W = self._args
        out = np.empty(self._nz + self._cfg.n_e)
        ext = self._zero_ext if ext is None else ext
        z, u, ext = (np.array(a, float) for a in (z, u, ext))  # writable (_update)
        h, m = self._h, self._substeps
        self._step(z, u, ext, h, m, idata, fbuf, flayout, ip, fp, W, out)
        return out[: self._nz]

    def spring_torque_of(self, z) -> np.ndarray:
        """tau_e (n_e) at state z."""
        _, _, _, ip, fp, W = self._args
        out = np.zeros(self._cfg.n_e)
        spring_torques(np.array(z, float), ip, fp, W, out)
        return out

    def state_of(self, context) -> np.ndarray:
        """z (a read-only view) in this system's own context."""
        return context.get_discrete_state_vector().get_value()[: self._nz]

    def set_state(self, context, z) -> None:
        """Set z (and the spring torques it gives) in this system's own context."""
        z = np.asarray(z, float)
        x = context.get_mutable_discrete_state_vector().get_mutable_value()
        x[: self._nz + self._cfg.n_e] = np.concatenate([z, self.spring_torque_of(z)])


@dataclasses.dataclass
class CompiledElasticPlant(ElasticPlant):
    """Handles to a compiled plant (:func:`make_compiled_elastic_plant`): ``motor_side``
    is the :class:`CompiledPlantSystem`, ``plant`` the MultibodyPlant that gives the
    geometry (not a system of the Diagram: its context is ``drawing_context``),
    ``motor_integrator`` None, ``time_step`` the update period."""

    drawing_context: object = None
    payload: Optional[Payload] = None
    substeps: int = 1
    scheme: str = "runge_kutta3"

    def with_controller(
        self, controller, name: str = "elastic_plant", periods: int = 1, sampler=None
    ) -> "CompiledElasticPlant":
        """The same plant (robot, payload, step) built again with ``controller`` run
        inside its update (:func:`make_compiled_elastic_plant`; ``periods``,
        ``sampler``: its M periods per update)."""
        return make_compiled_elastic_plant(
            self.robot,
            self.time_step,
            payload=self.payload,
            name=name,
            substeps=self.substeps,
            controller=controller,
            scheme=self.scheme,
            periods=periods,
            sampler=sampler,
        )

    @property
    def periods(self) -> int:
        """Control periods per update of the closed loop (M; 1 without one)."""
        return self.motor_side.periods

    @property
    def side_config(self):
        return self.motor_side.config

    def _z(self, context) -> np.ndarray:
        return self.motor_side.state_of(self.motor_side.GetMyContextFromRoot(context))

    def _motor(self, context):
        return np.array(self._z(context)[2 * self.layout.n :])

    def _links_context(self, context, mutable: bool = False):
        """The drawing MultibodyPlant's own context, with the link state of root
        ``context`` (energy, g(q))."""
        n = self.layout.n
        self.plant.SetPositionsAndVelocities(self.drawing_context, self._z(context)[: 2 * n])
        return self.drawing_context

    def set_state(self, context, q, v=None, theta=None, theta_dot=None) -> None:
        lay = self.layout
        q = np.asarray(q, float)
        v = np.zeros(lay.n) if v is None else np.asarray(v, float)
        th = q[lay.elastic] if theta is None else np.asarray(theta, float)
        thd = np.zeros(lay.n_elastic) if theta_dot is None else np.asarray(theta_dot, float)
        sc = self.motor_side.GetMyMutableContextFromRoot(context)
        self.motor_side.set_state(sc, np.concatenate([q, v, th, thd]))


def make_compiled_elastic_plant(
    robot: Union[Robot, str],
    time_step: float,
    payload: Optional[Payload] = None,
    add_environment: Optional[Callable[[MultibodyPlant], None]] = None,
    builder: Optional[DiagramBuilder] = None,
    name: str = "elastic_plant",
    substeps: int = 1,
    controller=None,
    scheme: str = "runge_kutta3",
    periods: int = 1,
    sampler=None,
) -> CompiledElasticPlant:
    """Build the compiled plant Diagram of ``robot`` (module docstring) advancing every
    ``time_step`` s (> 0) by ``substeps`` steps of ``scheme`` (a
    :data:`~ej_drake.plant.compiled_kernel.SCHEMES` name: Drake's ``runge_kutta3`` or
    ``semi_explicit_euler``, or our ``velocity_verlet`` or ``leapfrog``).

    ``controller``: a sampled controller run inside the plant's update (the closed
    loop of :class:`CompiledPlantSystem`; the scenario's fused stack,
    :func:`ej_drake.scenario.closed_loop.add_closed_loop`). The Diagram then has no
    ``motor_torque`` input and two more outputs: ``controller_terms`` (the
    controller's [u; desired; r] at the current sample) and ``closed_loop_state``
    (the whole state vector [z; tau_e; u; desired; r; s], for a logger that
    records it without any system in between). ``periods`` M > 1 with a
    ``sampler`` (a factory of the closed loops' one-call sampler,
    :meth:`ej_drake.scenario.fused_stack.BatchSampler.of`; M = 1 where it returns
    None): one update every M periods advances the loop M periods in one compiled
    call and keeps their M rows [z; tau_e; u; desired] (output
    ``closed_loop_block``, M rows one after the other, the last the current
    state).

    Raises:
        ValueError: one line starting "plant: compiled: " naming what it cannot
            model (environment bodies, possible contact, non-cubic springs), or a
            bad time step or scheme.
    """
    check_step(time_step, substeps, scheme)
    if add_environment is not None:
        refuse("environment bodies (add_environment) are not modelled: it has no contact")
    inner = DiagramBuilder()
    robot, plant, scene_graph, layout, cfg, instance = compiled_model(inner, robot, payload)
    core = inner.AddNamedSystem(
        "compiled_plant",
        CompiledPlantSystem(
            build_tree(plant),
            cfg,
            time_step,
            substeps,
            controller,
            measured_selection(layout),
            scheme,
            periods,
            sampler,
        ),
    )
    state = core.GetOutputPort("state_and_spring_torque")
    if controller is not None:  # [z; tau_e; y; s (; M rows)] -> [z; tau_e], y
        nz = 2 * layout.n + 3 * layout.n_elastic
        sizes = [nz, controller.terms_size] + (
            [controller.internal_size] if controller.internal_size else []
        )
        m = core.periods
        if m > 1:
            sizes.append(m * (nz + controller.terms_size))
        parts = inner.AddNamedSystem("closed_loop_split", Demultiplexer(sizes))
        inner.Connect(state, parts.get_input_port())
        state = parts.get_output_port(0)
        inner.ExportOutput(parts.get_output_port(1), "controller_terms")
        inner.ExportOutput(core.GetOutputPort("state_and_spring_torque"), "closed_loop_state")
        if m > 1:
            inner.ExportOutput(parts.get_output_port(len(sizes) - 1), "closed_loop_block")
    else:
        inner.ExportInput(core.GetInputPort("motor_torque"), "motor_torque")
    wire_outputs(inner, state, plant, scene_graph, layout)
    inner.ExportInput(core.GetInputPort("external_torque"), "external_torque")
    diagram = inner.Build()
    diagram.set_name(name)
    if builder is not None:
        builder.AddSystem(diagram)
    return CompiledElasticPlant(
        diagram=diagram,
        plant=plant,
        scene_graph=scene_graph,
        motor_side=core,
        motor_integrator=None,
        robot=robot,
        layout=layout,
        instance=instance,
        time_step=float(time_step),
        drawing_context=plant.CreateDefaultContext(),
        payload=payload,
        substeps=int(substeps),
        scheme=scheme,
    )
