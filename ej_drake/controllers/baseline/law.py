"""Baseline: motor-side PD with static gravity compensation, for every robot.

On elastic joints the motor is driven to the position that holds the link at
q_d at rest, theta_d = q_d + psi^-1(g(q_d)), and the gravity torque is fed
forward:  u = g(q_d) + K_p (theta_d - theta) + K_d (qd_d - theta_dot).
On rigid joints it is PD + gravity:  u = g(q_d) + K_p (q_d - q) + K_d (qd_d - qd).
At rest on q_d both give the exact static equilibrium (spring deflection
psi^-1(g(q_d))). Unmeasured passive joints are taken at 0 in g.

.. pydrake_system::

    name: MotorPdController
    input_ports:
    - measured_state
    - desired
    output_ports:
    - motor_torque
"""

import dataclasses
from typing import List

import numpy as np
from pydrake.systems.framework import LeafSystem_

from ej_drake.controllers.base import declare_contract_ports
from ej_drake.controllers.baseline.compiled import motor_pd_step
from ej_drake.dynamics import gravity
from ej_drake.scalars import float_classes, template_system


@dataclasses.dataclass
class MotorPd:
    """Scenario entry of the baseline motor PD (one gain per measured joint)."""

    # Proportional gains K_p (Nm/rad), one per measured joint (or one for all).
    kp: List[float] = dataclasses.field(default_factory=lambda: [100.0])
    # Derivative gains K_d (Nms/rad), one per measured joint (or one for all).
    kd: List[float] = dataclasses.field(default_factory=lambda: [10.0])
    # Feed forward g(q_d) and shift the motor set point by psi^-1(g(q_d)).
    gravity_compensation: bool = True


@template_system("MotorPdController_", __name__)
def MotorPdController_(T):
    class Impl(LeafSystem_[T]):
        """Motor-side PD with static gravity compensation (module docstring)."""

        def _construct(self, model, kp, kd, gravity_compensation=True, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._model = model
            self._kp = model.check_gain("kp", kp, low=0.0, unit="Nm/rad")
            self._kd = model.check_gain("kd", kd, low=0.0, unit="Nms/rad")
            self._gravity = bool(gravity_compensation)
            self._fast = _fast_spring_data(model)
            if self._fast is not None and T is float:  # the compiled step's arguments
                t = model.tree
                lay = model.layout
                self._step_args = (
                    t.idata,
                    t.fbuf,
                    t.flayout,
                    np.asarray(lay.measured, np.int64),
                    self._kp,
                    self._kd,
                    np.asarray(lay.elastic_in_measured, np.int64),
                    *self._fast,
                    self._gravity,
                    np.zeros(4 * max(t.n, 1)),
                )
            declare_contract_ports(self, T, model, self.CalcMotorTorque)

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self, other._model, other._kp, other._kd, other._gravity, converter=converter
            )

        @property
        def compiled_args(self):
            """The arguments of :func:`~ej_drake.controllers.baseline.compiled.motor_pd_step`
            after (x, d) and before ``out`` (floats, compiled path), or None when a
            spring has no compiled psi^-1 (a caller that runs the step itself: the
            fused stack)."""
            return getattr(self, "_step_args", None) if self._fast is not None else None

        def CalcMotorTorque(self, context, output):
            m = self._model
            lay = m.layout
            n_m, n_e = lay.n_measured, lay.n_elastic
            x = self._measured_port.Eval(context)
            d = self._desired_port.Eval(context)
            q_d, qd_d = d[:n_m], d[n_m : 2 * n_m]
            ie = lay.elastic_in_measured
            if self._fast is not None and x.dtype == float:
                motor_pd_step(x, d, *self._step_args, output.get_mutable_value())
                return
            # Controlled coordinate per joint: the motor on elastic joints, the
            # link on rigid ones.
            pos = x[:n_m].copy()
            vel = x[n_m + n_e : 2 * n_m + n_e].copy()
            pos[ie] = x[n_m : n_m + n_e]
            vel[ie] = x[2 * n_m + n_e :]
            if self._gravity:
                g = gravity(m.tree, m.full_q(q_d))
                if lay.n != n_m:
                    g = g[lay.measured]
            else:
                g = 0.0 * q_d
            target = q_d.copy()
            if n_e:
                target[ie] = q_d[ie] + m.deflections(g[ie])
            output.SetFromVector(g + self._kp * (target - pos) + self._kd * (qd_d - vel))

    return Impl


def _fast_spring_data(model):
    """(k1, k3) arrays for the compiled path, or None if a spring is not
    k1 phi + k3 phi^3 with k1 > 0, k3 >= 0."""
    coeffs = [s.cubic_coefficients() for s in model.springs]
    if any(c is None or not (c[0] > 0 and c[1] >= 0) for c in coeffs):
        return None
    k = np.array(coeffs, float).reshape(-1, 2)
    return np.ascontiguousarray(k[:, 0]), np.ascontiguousarray(k[:, 1])


def build_motor_pd(spec: MotorPd, model):
    """The baseline controller system from its scenario entry."""
    return MotorPdController_[None](model, spec.kp, spec.kd, spec.gravity_compensation)


@dataclasses.dataclass
class ZeroTorque:
    """Scenario entry of the open loop u = 0 (free motion, energy checks)."""


@template_system("ZeroTorqueController_", __name__)
def ZeroTorqueController_(T):
    class Impl(LeafSystem_[T]):
        """u = 0 on the port contract (reads nothing)."""

        def _construct(self, model, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._model = model
            declare_contract_ports(self, T, model, self.CalcMotorTorque)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._model, converter=converter)

        def CalcMotorTorque(self, context, output):
            output.SetFromVector(np.zeros(self._model.n_measured))

    return Impl


def build_zero_torque(spec: ZeroTorque, model):
    """The u = 0 controller from its scenario entry."""
    return ZeroTorqueController_[None](model)


# The float classes, made on first use (ej_drake.scalars).
__getattr__, __dir__ = float_classes(
    globals(), MotorPdController=MotorPdController_, ZeroTorqueController=ZeroTorqueController_
)
