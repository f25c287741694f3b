"""The controller's side of one control period: the scenario's Diagram around a
:class:`~ej_drake.hardware.stand_in.StatusHold` (built by the one builder), asked
for the torque that answers one status.

The timing is the in-process run's: there the plant's state at t_k is what every
discrete update at t_k (the ZeroOrderHold, a sampled controller, the Kalman filter,
the observer) reads, and the torque applied on [t_k, t_k + h] is the ZeroOrderHold's
(or a self-sampling controller's) value after those updates. So :meth:`step`
advances the Diagram to t_k (its updates at t_k still pending), puts the status
into the StatusHold, runs the pending updates (``Simulator.AdvancePendingEvents``)
and reads the torque the plant would get. With ``plant: discrete`` the plant itself
samples the controller's output at t_k, before the updates: then the torque is
read first.

With the fused stack (the builder's choice for sampled control unless the scenario
says ``control_stack: modular``) the period does not go through Drake at all: the
stack's compiled sample (:meth:`~ej_drake.scenario.fused_stack.FusedControlStack.kernel_step`)
is called on the status, which is what the stack's update at t_k computes in the
in-process run (its internal state carried here). A status that arrives after
missed periods first runs the missed samples on the last status held, as Drake's
``AdvanceTo`` runs the periodic updates in between.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.analysis import Simulator

from ej_drake.hardware.stand_in import make_stand_in
from ej_drake.scenario.builder import build_scenario
from ej_drake.scenario.schema import apply_simulator_config


class ControlStepper:
    """The scenario's trajectory, controller, estimator and observer on a status
    stream (module docstring). ``step(t, x, tau_e) -> (u, desired)``."""

    def __init__(self, loaded):
        self.loaded = loaded
        self.built = built = build_scenario(loaded, plant_stand_in=make_stand_in, duration=math.inf)
        self.hold = built.plant.diagram
        self.layout = built.plant.layout
        self.simulator = Simulator(built.diagram)
        apply_simulator_config(loaded.scenario.simulator, self.simulator)
        self.context = self.simulator.get_mutable_context()
        self._hold_ctx = self.hold.GetMyMutableContextFromRoot(self.context)
        # The torque the plant would get: the stand-in's motor_torque input.
        self._torque = self.hold.get_input_port(0)
        self._desired = built.source.GetOutputPort("desired")
        self._log = built.loggers
        self.steps = 0
        self.fused = built.stack == "fused"
        if self.fused:
            st = built.controller
            n = self.layout.n_measured
            self._period = loaded.scenario.control_period
            self._u, self._d = np.zeros(n), np.zeros(5 * n)
            self._r = np.zeros(n if st.observer is not None else 0)
            self._s, self._s_next = np.zeros(st.internal_size), np.zeros(st.internal_size)
            self._last = None  # (sample index, status) of the last sample

    def desired_at_start(self) -> np.ndarray:
        ctx = self.built.source.GetMyContextFromRoot(self.context)
        return np.array(self._desired.Eval(ctx))

    def start(self, t0: float, x0, tau_e0) -> None:
        """Initial conditions from the first status (time t0, s)."""
        self.context.SetTime(float(t0))
        self.hold.hold(self._hold_ctx, np.asarray(x0, float), np.asarray(tau_e0, float))
        self.built.set_initial_conditions(self.context)
        self.simulator.Initialize()
        if self.fused:  # the internal state the stack's initialize_state starts on
            sc = self.loaded.scenario
            q0 = self.desired_at_start()[: self.layout.n_measured]
            if sc.initial_offset:
                q0 = q0 + np.asarray(sc.initial_offset, float)
            x0 = np.asarray(x0, float)
            self._s = self.built.controller.initial_internal_state(float(t0), x0, q0)
            self._last = None

    def rehearse(self, x, tau_e, periods: int, period: float) -> None:
        """Step a copy of the started Diagram ``periods`` control periods on a status
        held fixed, so the first period answered runs compiled, cached code (a first
        step takes up to ten times a later one); the Diagram itself does not move."""
        if self.fused:  # the compiled sample on copies of the state
            saved = (self._s.copy(), self._last)
            t0 = self.context.get_time()
            for k in range(int(periods)):
                self._sample(t0 + k * period, np.asarray(x, float))
            self._s, self._last = saved
            return
        ctx = self.context.Clone()
        sim = Simulator(self.built.diagram, ctx)
        apply_simulator_config(self.loaded.scenario.simulator, sim)
        sim.Initialize()
        t0 = ctx.get_time()
        for k in range(int(periods)):
            self._advance(
                sim, ctx, self.hold.GetMyMutableContextFromRoot(ctx), t0 + k * period, x, tau_e
            )

    def step(self, t: float, x, tau_e):
        """The torque (n_m, Nm; saturated as in simulation) and the desired signal
        (5 n_m) answering the status at time t (s)."""
        if self.fused:
            self.steps += 1
            return self._sample(float(t), np.asarray(x, float))
        u, desired = self._advance(self.simulator, self.context, self._hold_ctx, t, x, tau_e)
        self.steps += 1
        if self.steps % 4096 == 0:  # the builder's run logger: not our record, keep it small
            for sink in self._log.values():
                sink.FindMutableLog(self.context).Clear()
        return u, desired

    def _advance(self, simulator, context, hold_ctx, t: float, x, tau_e):
        if t > context.get_time():
            simulator.AdvanceTo(float(t))
        self.hold.hold(hold_ctx, np.asarray(x, float), np.asarray(tau_e, float))
        if self.built.plant.discrete:
            u = np.array(self._torque.Eval(hold_ctx))
            simulator.AdvancePendingEvents()
        else:
            simulator.AdvancePendingEvents()
            u = np.array(self._torque.Eval(hold_ctx))
        desired = np.array(self._desired.Eval(self.built.source.GetMyContextFromRoot(context)))
        return u, desired

    def _sample(self, t: float, x):
        """The fused stack's sample at t on status x (after the missed samples since the
        last one, on the status held then): (u, desired) copies."""
        k = round(t / self._period)
        st = self.built.controller
        if self._last is not None:
            j, held = self._last
            for m in range(j + 1, k):  # missed periods: Drake's updates in between
                self._step_at(st, m * self._period, held)
        self._step_at(st, t, x)
        self._last = (k, np.array(x))
        return self._u.copy(), self._d.copy()

    def _step_at(self, st, t, x):
        st.kernel_step(t, t, x, self._u, self._d, self._s, self._s_next, self._r)
        self._s, self._s_next = self._s_next, self._s
