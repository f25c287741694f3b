"""The fused control stack: a scenario's sampled control as ONE LeafSystem.

For sampled control (control_period h > 0) the modular diagram
(:mod:`ej_drake.scenario.builder`) is

    trajectory source -> [sensor noise] -> [Kalman filter] -> law -> ZeroOrderHold
        -> Saturation -> plant,   plant.measured_state -> noise -> filter, law

and every piece crosses from C++ into Python at least once per period. The fused
stack does the same in one periodic discrete update whose work is one call of a
compiled kernel (:mod:`ej_drake.scenario.fused_kernels`): measurement noise,
desired(t_k), the filter's estimate and update, the law, the saturation and the
desired signal the run logger records. Scenario key ``control_stack``
(docs/scenarios.md): ``auto`` (the default) takes the fused stack where
:func:`fused_unavailable` finds no reason against it, ``fused`` insists (a
ScenarioError with the reason otherwise), ``modular`` keeps the modular diagram
(teaching, AutoDiffXd, ``ej-drake check``). Both give the same run (to rounding;
tests/test_fused_stack.py).

Timing, as the modular diagram's (hardware/control_step.py):

* continuous plant ("held"): at t_k the update reads the plant's state at t_k,
  writes the saturated torque u_k (discrete state, output ``motor_torque`` through
  a C++ state output port, held on [t_k, t_{k+1}] as the ZeroOrderHold's), the
  filter's and the law's next state, and desired(t_{k+1}) (output ``desired``), the
  value the run logger's publish at t_{k+1} reads (a publish at t_{k+1} comes
  before the updates there, so it sees u_k, as the modular log does). So the
  run logger's period must be a multiple of h.
* discrete plant ("direct"): the plant samples its input at t_k itself, so the
  torque is a function of the state at t_k: output ``fused_terms`` = [u_k;
  desired(t_k); next internal state] is computed by the kernel (a Python output,
  cached), a C++ Demultiplexer gives ``motor_torque`` and ``desired``, and the
  update at t_k copies the next internal state from the cached output.

Float scalars only: a Diagram with the fused stack does not convert to AutoDiffXd
(use ``control_stack: modular``).

.. pydrake_system::

    name: FusedControlStack
    input_ports:
    - measured_state
    output_ports:
    - motor_torque (held; n_m, Nm)
    - desired (held; 5 n_m)
    - fused_terms (direct; [u; desired; next state])
"""

from __future__ import annotations

import math

import numpy as np
from numba.typed import List
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.primitives import Demultiplexer

from ej_drake.controllers.baseline.law import MotorPdController_
from ej_drake.controllers.giusti.law import GiustiController_
from ej_drake.controllers.keppler.law import KepplerController_
from ej_drake.errors import ScenarioError
from ej_drake.estimation.kalman import initial_state as kalman_initial_state
from ej_drake.estimation.kalman_numba import empty_tables, linear_tables
from ej_drake.estimation.noise import NoiseSamples, noise_stds, sample_index
from ej_drake.plant.compiled_plant import CompiledElasticPlant
from ej_drake.scenario import fused_kernels as _fk
from ej_drake.trajectories.compiled import EXPONENTS, desired_nb, desired_tables

#: Values of the scenario key ``control_stack``.
STACKS = ("auto", "fused", "modular")


def fused_unavailable(
    loaded, law, info, period: float, hook=None, prefix="", plant=None
) -> str | None:
    """Why the scenario's stack has no fused form (one line), or None if it has
    (``plant``: the plant it would drive; a batch copy has a fused form on the
    compiled plant only, where the batch runs it inside its update)."""
    sc = loaded.scenario
    if period <= 0:
        return "control_period is 0 (continuous control); the fused stack samples"
    if sc.observer_monitors:
        return "the observer monitors (observer_monitors) are wired modular"
    if sc.log_commanded_torque:
        return "the commanded torque before saturation (log_commanded_torque) is logged modular"
    if any(p.quantity == "storage" for p in sc.probes):
        return "a storage probe reads the modular controller's ports (probes: storage)"
    if hook == "controller":
        return f"build_scenario was given its {hook} hook"
    if prefix and not isinstance(plant, CompiledElasticPlant):
        return "batch copies on the discrete MultibodyPlant (scenario.batch) are wired modular"
    if law.HasInputPort("external_torque_estimate") and sc.observer is None:
        return "the controller reads external_torque_estimate and there is no observer"
    if sc.observer is not None and sc.observer.torque != "model":
        return "the momentum observer with torque: sensor has no fused kernel"
    if law.HasInputPort("external_torque_known"):
        return "known_external_torque (an audit input) has no fused kernel"
    if _kind(law) is None:
        return f"the controller !{type(sc.controller).__name__} has no fused kernel"
    if sc.observer is not None and _kind(law) != "keppler":
        return "the momentum observer is fused with Keppler's law only"
    if desired_tables(info) is None:
        return f"the trajectory {type(sc.trajectory).__name__} has no compiled evaluation"
    if law.HasInputPort("derivative_estimate") and sc.estimator is not None:
        if not math.isclose(sc.estimator.period, period, rel_tol=1e-12):
            return f"estimator.period {sc.estimator.period:g} s differs from control_period"
    steps = sc.log_period / period
    if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
        return f"log_period {sc.log_period:g} s is not a multiple of control_period"
    return None


def use_fused(loaded, law, info, period: float, hook=None, prefix="", plant=None) -> bool:
    """Whether the scenario's ``control_stack`` takes the fused stack; a ScenarioError
    naming the reason for ``fused`` where there is none (:func:`fused_unavailable`).
    ``hook`` names a hook given to build_scenario: with ``extra``, ``auto`` stays
    modular (the hook may wire to the modular systems) and ``fused`` is taken (the
    hook sees the stack as ``built.controller``)."""
    choice = loaded.scenario.control_stack
    if choice == "modular" or (choice == "auto" and hook == "extra"):
        return False  # an extra hook may wire to the modular systems: fused on request only
    reason = fused_unavailable(loaded, law, info, period, hook, prefix, plant)
    if choice == "fused" and reason is not None:
        raise ScenarioError(
            f"fused, but {reason}",
            file=loaded.path or loaded.name,
            key="control_stack",
            allowed="auto or modular",
        )
    return reason is None


def _kind(law):
    if isinstance(law, MotorPdController_[None]) and law.compiled_args is not None:
        return "motor_pd"
    if isinstance(law, GiustiController_[None]):
        return "giusti"
    if isinstance(law, KepplerController_[None]) and law.compiled is not None:
        return "keppler"
    return None


class FusedControlStack(LeafSystem):
    """The sampled control stack in one update (module docstring). Built by
    :mod:`ej_drake.scenario.fused_wiring`; ``law`` is the modular controller and ``observer`` the
    modular momentum observer or None (neither in the Diagram), whose compiled
    steps and public gains it uses."""

    def __init__(self, law, info, kalman, noise_spec, layout, limits, period, held, observer):
        LeafSystem.__init__(self)
        self._law, self._period, self._held = law, float(period), bool(held)
        self._observer = observer
        n_m, n_e = layout.n_measured, layout.n_elastic
        n_x = 2 * (n_m + n_e)
        self._n = n_m
        self._traj = (*desired_tables(info), EXPONENTS)
        self._kalman = kalman
        self._kal = linear_tables(kalman) if kalman is not None else empty_tables(2 * n_m)
        nz = kalman.A().shape[0] if kalman is not None else 0
        kind = _kind(law)
        nv, extra, self._te = 0, (), None
        if kind == "giusti":
            c = law.compiled_step()
            nv = 2 * c["n_virtual"] if c["sampled_virtual"] else 0
            self._kernel, items = _fk.giusti_fused, _fk.giusti_items(c)
        elif kind == "keppler":
            self._kernel, items = _fk.keppler_fused, []
            self._te, eta, etad = np.zeros(2 * n_m), np.zeros(n_m), np.zeros(n_m)
            extra = (law.compiled.kernel_args(), self._te, eta, etad)
            if observer is not None:  # its sample [r; r_f; p; beta; t] follows z
                o = observer.compiled()
                nv = 4 * n_m + 1
                scratch = (np.zeros((2, n_m)), np.zeros(n_m), np.zeros(n_m))
                obs = (*o["tree"], o["k1"], o["k3"], o["d_s"], o["K"], o["Kf"], o["rate_scale"])
                self._kernel, extra = _fk.keppler_observer_fused, extra + (obs + scratch,)
        else:
            self._kernel, items = _fk.motor_pd_fused, _fk.motor_pd_items(law.compiled_args)
        self._checked = kind == "keppler"  # the kernel returns a status
        # batch_samples' kernel index (motor PD, Giusti), or None (Keppler, an observer)
        batchable = kind in _fk.BATCH_KERNELS and observer is None
        self._batch_kind = _fk.BATCH_KERNELS.index(kind) if batchable else None
        self._nz, self._ns = nz, nz + nv
        self._nr = n_m if observer is not None else 0  # the logged estimate r
        self._stds = noise_stds(n_m, n_e, noise_spec) if noise_spec else np.zeros(0)
        self._noise = NoiseSamples(n_x, noise_spec.seed) if noise_spec else None
        self._noise_period = noise_spec.period if noise_spec else 1.0
        self._none = np.zeros(0)
        self._s_copy = np.zeros(nz + nv)
        lim = self._lim = np.full(n_m, np.inf) if limits is None else np.asarray(limits, float)
        W = np.zeros(_fk.scratch_size(n_x, n_m, nz))
        common = _fk.common_items(self._stds, lim, W, self._traj, self._kal, nz)
        self._args = (*_fk.pack(common + items), *extra)
        self._x_port = self.DeclareVectorInputPort("measured_state", BasicVector(n_x))
        # Held without an observer: the kernel runs in the update, in place. Otherwise
        # (a discrete plant reads the torque at t_k, the logger the estimate at t_k)
        # in the output fused_terms [u; desired; next state; r], and the update
        # copies the next state from that output's cache.
        self._cached = not self._held or observer is not None
        if self._held:
            u = self.DeclareDiscreteState(n_m)
            d = self.DeclareDiscreteState(5 * n_m)
            self.DeclareStateOutputPort("motor_torque", u)
            self.DeclareStateOutputPort("desired", d)
        self._s_group = self.DeclareDiscreteState(self._ns) if self._ns else None
        if self._cached:
            size = 6 * n_m + self._ns + self._nr
            self._terms = self.DeclareVectorOutputPort("fused_terms", size, self._CalcTerms)
            if self._ns or self._held:
                self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._UpdateCopy)
        else:
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._Update)
        self._scratch = (np.zeros(n_m), np.zeros(5 * n_m), np.zeros(self._ns), np.zeros(n_m))

    @property
    def internal_size(self) -> int:
        """Size of the stack's internal state [filter; the law's own; observer]."""
        return self._ns

    @property
    def observer(self):
        """The modular momentum observer whose steps this stack runs, or None."""
        return self._observer

    # -- what readers of a built scenario's controller ask ----------------------------
    @property
    def law(self):
        """The modular controller whose law this stack runs (not in the Diagram)."""
        return self._law

    def __getattr__(self, name):  # the law's public gains and properties (kcb1, K, ...)
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self._law, name)

    def samples_itself(self) -> bool:
        """True on a continuous plant: the stack holds its torque (no ZeroOrderHold)."""
        return self._held

    def measurement(self):
        return self._law.measurement() if hasattr(self._law, "measurement") else "link"

    # -- the step ---------------------------------------------------------------------
    def _sample(self, t):
        if self._noise is None:
            return self._none
        return self._noise(sample_index(t, self._noise_period))

    def _next_time(self, t):
        """The next sample time as Drake's periodic events compute it (k h)."""
        return (round(t / self._period) + 1) * self._period

    def _call(self, context, t, t_out, u, d, s_in, s_out, r):
        self.kernel_step(t, t_out, self._x_port.Eval(context), u, d, s_in, s_out, r)

    def kernel_step(self, t, t_out, x, u, d, s_in, s_out, r) -> None:
        """One sample of the stack, without a Drake context: at time ``t`` (s) with
        the plant's measured_state ``x``, write the saturated torque ``u`` (n_m, Nm),
        the desired signal at ``t_out`` into ``d`` (5 n_m), the internal state after
        the sample into ``s_out`` (:attr:`internal_size`; may be ``s_in``) and the
        observer's estimate into ``r`` (n_m, or unused without an observer). The
        periodic update runs it, and so does a compiled plant that runs the stack
        inside its own update (:mod:`ej_drake.plant.compiled_plant`)."""
        noise = self._none if self._noise is None else self._sample(t)
        if not s_in.flags.writeable:
            # a context's read-only view: copied, since numba types a read-only array
            # apart and would compile the whole stack kernel twice (10-20 s cold)
            np.copyto(self._s_copy, s_in)
            s_in = self._s_copy
        if self._nr:  # the observer's estimate r: the kernel's last argument
            status = self._kernel(t, t_out, x, noise, u, d, s_in, s_out, *self._args, r)
        else:
            status = self._kernel(t, t_out, x, noise, u, d, s_in, s_out, *self._args)
        if self._checked and status:
            self._generic(x, t, u)

    @property
    def terms_size(self) -> int:
        """Length of [u; desired; r]: what a plant running the stack keeps of each
        sample besides the internal state (6 n_m, plus n_m with an observer)."""
        return 6 * self._n + self._nr

    def closed_loop_step(self, t, x, terms, s_in, s_out) -> None:
        """:meth:`kernel_step` at ``t`` with the desired signal at ``t`` too, into
        ``terms`` = [u; desired; r] (:attr:`terms_size`): the sample a compiled plant
        takes at t_k from its own state (the "direct" timing of the module
        docstring)."""
        n = self._n
        self.kernel_step(t, t, x, terms[:n], terms[n : 6 * n], s_in, s_out, terms[6 * n :])

    def _Update(self, context, ds):
        t = context.get_time()
        s = ds.get_mutable_vector(2).get_mutable_value() if self._ns else self._none
        u = ds.get_mutable_vector(0).get_mutable_value()
        d = ds.get_mutable_vector(1).get_mutable_value()
        self._call(context, t, self._next_time(t), u, d, s, s, None)

    def _CalcTerms(self, context, output):
        t = context.get_time()
        y = output.get_mutable_value()
        n, ns = self._n, self._ns
        s = context.get_discrete_state(self._s_group).get_value() if ns else self._none
        t_out = self._next_time(t) if self._held else t
        u, d, s_out, r = y[:n], y[n : 6 * n], y[6 * n : 6 * n + ns], y[6 * n + ns :]
        self._call(context, t, t_out, u, d, s, s_out, r)

    def _UpdateCopy(self, context, ds):
        y = self._terms.Eval(context)
        n, ns = self._n, self._ns
        if self._held:
            ds.get_mutable_vector(0).SetFromVector(y[:n])
            ds.get_mutable_vector(1).SetFromVector(y[n : 6 * n])
        if ns:
            ds.get_mutable_vector(self._s_group).SetFromVector(y[6 * n : 6 * n + ns])

    def _generic(self, x, t, u):
        """Where the compiled law returns a failure status (Keppler's eta iteration),
        the law's own torque on the same inputs, as the modular law computes it then
        (its generic path, which raises its descriptive error if it fails too)."""
        lctx = self._law_context(x, t, self._none)
        u[:] = np.minimum(
            np.maximum(self._law.GetOutputPort("motor_torque").Eval(lctx), -self._lim), self._lim
        )

    # -- initial conditions -----------------------------------------------------------
    def initialize_state(self, context, q0) -> None:
        """At the context's time t0, with the plant already at rest on q0 (n_m, rad):
        the filter at rest on q0, the law's own state as the law initializes it
        (Giusti's virtual motors at static equilibrium), the held torque the step's
        at that state and desired(t0)."""
        t = context.get_time()
        n = self._n
        s0 = self.initial_internal_state(t, self._x_port.Eval(context), q0)
        u, d, s_next, r = self._scratch
        self._call(context, t, t, u, d, s0, s_next, r)
        if self._ns:
            context.SetDiscreteState(self._s_group, s0)
        if self._held:
            context.SetDiscreteState(0, u[:n])
            context.SetDiscreteState(1, d)

    def initial_internal_state(self, t, x, q0) -> np.ndarray:
        """The internal state s0 at time ``t`` (s) with the plant at rest on ``q0``
        (n_m, rad) measuring ``x``: the filter at rest on q0, then the law's own state
        as the law initializes it (:meth:`initialize_state`)."""
        z0 = kalman_initial_state(self._kalman, q0) if self._kalman is not None else self._none
        return np.concatenate([z0, self._law_state(x, t, z0)])

    def _law_state(self, x, t, z0):
        """The law's own initial state, from its initialize_state on a context of its
        own with the stack's inputs at t fixed (``x`` the plant's measured_state)."""
        if self._ns == self._nz:
            return self._none
        if self._observer is not None:  # its sample at rest: (0, 0, p, beta, t0)
            octx = self._observer.CreateDefaultContext()
            octx.SetTime(t)
            self._observer.GetInputPort("measured_state").FixValue(octx, self._noisy(x, t))
            self._observer.initialize_state(octx)
            return octx.get_discrete_state_vector().CopyToVector()
        lctx = self._law_context(x, t, z0)
        self._law.initialize_state(lctx)
        return self._law.virtual_state(lctx)

    def _noisy(self, x, t):
        """measured_state ``x`` with the noise of time t (the modular noise adder's)."""
        x = np.array(x, float)
        return self._stds * self._sample(t) + x if self._noise is not None else x

    def _law_context(self, x, t, z0):
        """A context of the law with the stack's inputs at t fixed (``x`` the plant's
        measured_state; the filter's estimate from its state ``z0``)."""
        law = self._law
        lctx = law.CreateDefaultContext()
        lctx.SetTime(t)
        x = self._noisy(x, t)
        d = np.zeros(5 * self._n)
        desired_nb(*self._traj[:2], self._traj[2], t, d)
        law.GetInputPort("measured_state").FixValue(lctx, x)
        law.GetInputPort("desired").FixValue(lctx, d)
        if law.HasInputPort("derivative_estimate"):
            est = np.zeros(2 * self._n)
            if self._kalman is not None:
                est = np.asarray(self._kalman.C()) @ z0
            law.GetInputPort("derivative_estimate").FixValue(lctx, est)
        if law.HasInputPort("external_torque_estimate"):  # the observer's, as the kernel's
            n = self._n
            law.GetInputPort("external_torque_estimate").FixValue(lctx, self._te[:n])
            law.GetInputPort("external_torque_rate_estimate").FixValue(lctx, self._te[n:])
        return lctx


class BatchSampler:
    """The closed-loop samples of a compiled batch's fused stacks in one numba call
    (:func:`ej_drake.scenario.fused_kernels.batch_samples`) instead of one
    ``closed_loop_step`` Python call per copy: the ``sampler`` of
    :class:`~ej_drake.plant.compiled_batch.BatchedCompiledPlantSystem`. Built by
    :meth:`of`, which returns None unless every copy's stack is a motor PD or Giusti
    stack without an observer (the kernels that return no status); each copy computes
    what its ``closed_loop_step`` computes, bit for bit
    (tests/test_compiled_batch.py)."""

    def __init__(self, loops):
        stacks = [loop[0] for loop in loops]
        self._kinds = np.array([st._batch_kind for st in stacks], np.int64)
        self._parts = np.array([loop[2:5] for loop in loops], np.int64).reshape(-1, 3)
        self._sel = np.concatenate([np.asarray(loop[1], np.int64) for loop in loops])
        self._so = np.concatenate([[0], np.cumsum([len(loop[1]) for loop in loops])])
        self._meas = np.zeros(self._sel.size)
        sizes = [st._noise.size if st._noise is not None else 0 for st in stacks]
        self._no = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self._noise = np.zeros(int(self._no[-1]))
        self._noisy = [(st, int(self._no[k])) for k, st in enumerate(stacks) if sizes[k]]
        self._block_noise = {}
        self._FBs, self._IBs = (
            List([st._args[0] for st in stacks]),
            List([st._args[1] for st in stacks]),
        )
        # batch_samples' arguments after (t, out), built once (the noise buffer is
        # refilled in place each period)
        self._kargs = (
            self._kinds, self._parts, self._sel, self._so, self._meas,
            self._noise, self._no, self._FBs, self._IBs,
        )  # fmt: skip

    @classmethod
    def of(cls, loops):
        """The sampler of a batch's closed loops [(stack, measured index into the batch
        state, a, b, c)], or None if a copy's stack is not one it runs."""
        ok = all(isinstance(loop[0], FusedControlStack) for loop in loops) and all(
            loop[0]._batch_kind is not None for loop in loops
        )
        return cls(loops) if ok and loops else None

    def __call__(self, t: float, out) -> None:
        """Every copy's sample at ``t`` (s) from its state in ``out`` (the batch's new
        state vector), into its [u; desired] and internal state there."""
        for st, o in self._noisy:
            w = st._sample(t)
            self._noise[o : o + w.size] = w
        _fk.batch_samples(t, out, *self._kargs)

    @property
    def kernel_args(self) -> tuple:
        """The arguments of :func:`~ej_drake.scenario.fused_kernels.batch_samples` after
        ``(t, out)``, as :meth:`__call__` passes them (its noise buffer as last filled):
        for a caller that runs the samples in its own compiled loop (a benchmark)."""
        return self._kargs

    def block(self, k0: int, period: float, m: int, out, step, rows_o, row_size) -> None:
        """``m`` control periods of every copy's closed loop in one compiled call
        (:func:`ej_drake.scenario.fused_kernels.closed_loop_block`) from the state in
        ``out`` (the update's output) at t = k0 ``period`` s: ``step`` the plants'
        kernel arguments (torque index and buffer, tau_ext, h, sub-steps, scheme,
        offsets, typed lists), each copy's M rows at ``rows_o`` of ``row_size``
        entries. The noise samples of the m periods are drawn here, as
        ``closed_loop_step`` draws them one period at a time."""
        noise = self._block_noise.get(m)
        if noise is None:
            noise = self._block_noise[m] = np.zeros((m, self._noise.size))
        for j in range(m if self._noisy else 0):
            t = (k0 + j + 1) * period
            for st, o in self._noisy:
                w = st._sample(t)
                noise[j, o : o + w.size] = w
        _fk.closed_loop_block(
            k0, period, out, *step, self._kinds, self._parts, self._sel, self._so,
            self._meas, noise, self._no, self._FBs, self._IBs, rows_o, row_size,
        )  # fmt: skip


def connect_fused_stack(builder, plant, stack, name):
    """Add a built ``stack`` to ``builder`` as ``name``, its input connected to the
    plant's measured_state; returns (motor_torque port, desired port,
    external_torque_estimate port or None)."""
    n = plant.layout.n_measured
    builder.AddNamedSystem(name, stack)
    builder.Connect(plant.output_port("measured_state"), stack.get_input_port(0))
    if not stack.HasOutputPort("fused_terms"):
        return stack.GetOutputPort("motor_torque"), stack.GetOutputPort("desired"), None
    ns, nr = stack.internal_size, n if stack.observer is not None else 0
    sizes = [n, 5 * n] + ([ns] if ns else []) + ([nr] if nr else [])
    demux = builder.AddNamedSystem(f"{name}_split", Demultiplexer(sizes))
    builder.Connect(stack.GetOutputPort("fused_terms"), demux.get_input_port())
    estimate = demux.get_output_port(len(sizes) - 1) if nr else None
    if stack.samples_itself():
        torque, desired = stack.GetOutputPort("motor_torque"), stack.GetOutputPort("desired")
    else:
        torque, desired = demux.get_output_port(0), demux.get_output_port(1)
    return torque, desired, estimate
