"""The motor side of an elastic-joint robot: rotors, friction, springs, passive joints.

:class:`MotorSide` is the part of the elastic-joint plant that MultibodyPlant does
not model. It holds the motor states of the elastic joints and turns motor
torques, spring deflections and passive springs into the generalized force that
drives the links (Giusti (1), Keppler (1), Ott (1)):

    tau_e = psi(theta - q) + d_s (theta_dot - q_dot)           (transmitted torque)
    B theta_ddot + tau_e + f(theta_dot) = u_e                   (motor, elastic joints)
    tau_link[elastic] = tau_e
    tau_link[rigid]   = u_r - f(q_dot)                          (friction on the joint)
    tau_link[passive] = -psi_p(q) - d q_dot                     (flexible base)
    tau_link += tau_ext

with f(w) = beta_v w + beta_c tanh(w / w_c) (smooth sign, scale w_c from the
robot spec) and d_s the spring damping (``Elastic.spring_damping``, a damper in
parallel with the spring; 0 gives the papers' model). tau_e and f are
:func:`ej_drake.springs.motor_side.transmitted_torque` and
:func:`~ej_drake.springs.motor_side.smoothed_friction`, called here and (their
compiled twins) by the kernel :mod:`ej_drake.plant.motor_side_compiled`. Link-side viscous damping
is MultibodyPlant's joint damping and the link dynamics are MultibodyPlant's
own; nothing rigid-body is written here.

.. pydrake_system::

    name: MotorSide
    input_ports:
    - state_and_torque
    - link_and_motor_state
    - external_torque (optional; zero when unconnected)
    output_ports:
    - spring_torque
    - rates_and_force

Sizes (n robot joints, n_m measured = elastic + rigid, n_e elastic, nv the whole
plant's velocities): state_and_torque 2n + 2n_e + n_m = [q; v; theta; theta_dot;
u]: the robot's link state (robot-local), the motor state (from the Integrator
that holds it) and the motor torque, gathered by one C++ Multiplexer so that a
derivative evaluation reads one port (each Python-side port read costs about a
microsecond); link_and_motor_state [q; v; theta; theta_dot] (the same without u,
read by spring_torque only, so that the sensor output depends on no input torque);
external_torque n (robot-local generalized forces, Nm or N); spring_torque n_e
(tau_e, what a joint torque sensor reads); rates_and_force 2n_e + nv = [theta_dot;
theta_ddot; generalized force to MultibodyPlant's applied_generalized_force input].
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_

from ej_drake.plant.motor_side_compiled import rates_and_force
from ej_drake.robot.spec import make_spring
from ej_drake.scalars import float_classes, template_system
from ej_drake.springs.motor_side import smoothed_friction, transmitted_torque

#: Friction torque beta_v w + beta_c tanh(w / w_c) (the one formula, re-exported).
smooth_friction = smoothed_friction


class MotorSideConfig:
    """Everything MotorSide needs, derived once from a JointLayout (shared by copies)."""

    def __init__(self, layout, coulomb_velocity_scale: float, nv_full: int):
        self.layout = layout
        self.n = layout.n
        self.nv_full = nv_full
        self.v_index = np.asarray(layout.v_start, int)
        el, rg, ps = layout.elastic, layout.rigid, layout.passive
        self.elastic, self.rigid, self.passive, self.measured = el, rg, ps, layout.measured
        self.n_e, self.n_m = len(el), len(layout.measured)
        self.elastic_in_measured = layout.elastic_in_measured
        self.rigid_in_measured = layout.rigid_in_measured
        sp = layout.specs
        self.springs = [make_spring(sp[i].spring) for i in el]
        self.passive_springs = [make_spring(sp[i].spring) for i in ps]
        self.B = np.array([sp[i].motor_inertia for i in el], float)
        self.fv_e = np.array([sp[i].motor_viscous for i in el], float)
        self.fc_e = np.array([sp[i].motor_coulomb for i in el], float)
        self.d_s = np.array([sp[i].spring_damping for i in el], float)
        self.fv_r = np.array([sp[i].motor_viscous for i in rg], float)
        self.fc_r = np.array([sp[i].motor_coulomb for i in rg], float)
        self.d_p = np.array([sp[i].damping for i in ps], float)
        self.w_c = float(coulomb_velocity_scale)
        self.identity_embed = nv_full == self.n and np.array_equal(self.v_index, np.arange(self.n))
        self.has_rigid, self.has_passive = len(rg) > 0, len(ps) > 0
        # Linear springs give a vectorized fast path.
        self.linear_K = None
        if all(hasattr(s, "stiffness_constant") for s in self.springs):
            self.linear_K = np.array([s.stiffness_constant for s in self.springs], float)
        # Cubic-polynomial springs (all shipped ones) give a compiled float path.
        self.fast = None
        coeffs = [s.cubic_coefficients() for s in self.springs]
        pcoeffs = [s.cubic_coefficients() for s in self.passive_springs]
        if all(c is not None for c in coeffs + pcoeffs):
            from ej_drake.plant.motor_side_compiled import pack

            self.fast = pack(self, coeffs, pcoeffs)
        self.zero_ext = np.zeros(self.n)

    def spring_torques(self, phi):
        if self.linear_K is not None and phi.dtype == float:
            return self.linear_K * phi
        return np.array([s.torque(p) for s, p in zip(self.springs, phi)], dtype=phi.dtype)

    def transmitted_torques(self, phi, phi_dot):
        """tau_e = psi(phi) + d_s phi_dot (n_e,), any scalar type."""
        return transmitted_torque(self.spring_torques(phi), phi_dot, self.d_s)

    def passive_torques(self, q_p):
        return np.array([s.torque(p) for s, p in zip(self.passive_springs, q_p)], dtype=q_p.dtype)


@template_system("MotorSide_", __name__)
def MotorSide_(T):
    class Impl(LeafSystem_[T]):
        """Motor side + passive joints of an elastic-joint plant (see module docstring).

        Stateless: the motor state [theta; theta_dot] is integrated by a Drake
        ``Integrator`` fed from ``rates_and_force``, so one Python evaluation per
        derivative evaluation serves both the motor rates and the link torques
        (the float path writes them straight into the output, no copy).
        """

        def _construct(self, config: MotorSideConfig, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._cfg = c = config
            n, n_e, n_m = c.n, c.n_e, c.n_m
            self._in_port = self.DeclareVectorInputPort(
                "state_and_torque", BasicVector_[T](2 * n + 2 * n_e + n_m)
            )
            self._sensed_port = self.DeclareVectorInputPort(
                "link_and_motor_state", BasicVector_[T](2 * n + 2 * n_e)
            )
            self._ext_port = self.DeclareVectorInputPort("external_torque", BasicVector_[T](n))
            self.DeclareVectorOutputPort(
                "spring_torque",
                n_e,
                self.CalcSpringTorque,
                prerequisites_of_calc={self._sensed_port.ticket()},
            )
            self.DeclareVectorOutputPort(
                "rates_and_force", 2 * n_e + c.nv_full, self.CalcRatesAndForce
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._cfg, converter=converter)

        @property
        def config(self) -> MotorSideConfig:
            """The motor-side configuration (springs, motor inertias, friction) it computes with."""
            return self._cfg

        def _split(self, x):
            """(q, v, theta, theta_dot, u) from state_and_torque."""
            c = self._cfg
            n, n_e = c.n, c.n_e
            return (
                x[:n],
                x[n : 2 * n],
                x[2 * n : 2 * n + n_e],
                x[2 * n + n_e : 2 * n + 2 * n_e],
                x[2 * n + 2 * n_e :],
            )

        def CalcSpringTorque(self, context, output):
            c = self._cfg
            if c.n_e:
                q, v, theta, theta_dot, _ = self._split(self._sensed_port.Eval(context))
                el = c.elastic
                output.SetFromVector(c.transmitted_torques(theta - q[el], theta_dot - v[el]))

        def CalcRatesAndForce(self, context, output):
            """[theta_dot; theta_ddot; generalized force on the plant (nv)]."""
            c = self._cfg
            x = self._in_port.Eval(context)
            if c.fast is not None and x.dtype == float:
                ext = (
                    self._ext_port.Eval(context) if self._ext_port.HasValue(context) else c.zero_ext
                )
                rates_and_force(x, ext, output.get_mutable_value(), *c.fast)
                return
            q, v, theta, theta_dot, u = self._split(x)
            if x.dtype == float:
                tau = np.zeros(c.n)
            else:  # AutoDiffXd: every entry must be an AutoDiffXd
                tau = np.zeros(c.n, dtype=x.dtype) * x[0] if c.n else np.zeros(0)
            if c.n_e:
                tau_e = c.transmitted_torques(theta - q[c.elastic], theta_dot - v[c.elastic])
                tau[c.elastic] = tau_e
                f = smooth_friction(theta_dot, c.fv_e, c.fc_e, c.w_c)
                theta_ddot = (u[c.elastic_in_measured] - tau_e - f) / c.B
            if c.has_rigid:
                w = v[c.rigid]
                tau[c.rigid] = u[c.rigid_in_measured] - smooth_friction(w, c.fv_r, c.fc_r, c.w_c)
            if c.has_passive:
                tau[c.passive] = -c.passive_torques(q[c.passive]) - c.d_p * v[c.passive]
            if self._ext_port.HasValue(context):  # unconnected: tau_ext = 0
                tau = tau + self._ext_port.Eval(context)
            if not c.identity_embed:
                full = np.zeros(c.nv_full, dtype=tau.dtype) * (tau[0] if c.n else 0.0)
                full[c.v_index] = tau
                tau = full
            if c.n_e:
                output.SetFromVector(np.concatenate([theta_dot, theta_ddot, tau]))
            else:
                output.SetFromVector(tau)

    return Impl


# The float class, made on first use (ej_drake.scalars).
__getattr__, __dir__ = float_classes(globals(), MotorSide=MotorSide_)
