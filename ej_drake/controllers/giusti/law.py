"""The Giusti controller system (the law of the package docstring) and its builder."""

import numpy as np
from pydrake.systems.framework import LeafSystem_

from ej_drake.controllers.base import declare_contract_ports, read_only
from ej_drake.controllers.giusti import compiled as _gnb
from ej_drake.controllers.giusti.config import (
    LAWS,
    MEASUREMENTS,
    VIRTUAL_DERIVATIVES,
    check_hurwitz,
)
from ej_drake.dynamics import ejnea, forward_dynamics_derivatives, gravity, ne_star
from ej_drake.errors import ScenarioError
from ej_drake.scalars import template_system
from ej_drake.springs.motor_side import smoothed_friction

_LAW_CODE = {"id": 0, "idpb": 1, "fwd_idpb": 2, "pdfc": 3}
_FRICTION_CODE = {"measured": 0, "desired": 1, "none": 2}
# Derivative sources of the compiled step: (15)-(16), the port, the port with the
# rigid rows from (15)-(16), the port with the rigid rows from the block partition.
_DERIV_CODE = {"model": 0, "estimate": 1, "estimate+model": 2, "estimate+block": 3}


@template_system("GiustiController_", __name__)
def GiustiController_(T):
    class Impl(LeafSystem_[T]):
        """Giusti's controllers (module docstring); ``law`` in LAWS."""

        _continuous_virtual = False  # GiustiControllerContinuous_ integrates them

        def _construct(
            self,
            model,
            law,
            kcb1,
            kcb2,
            kcb3,
            lam,
            extra_pole=0.0,
            virtual_stiffness=100.0,
            virtual_inertia=1e-3,
            derivatives="model",
            friction="desired",
            lam_times=(),
            lam_scales=(),
            period=0.0,
            virtual_derivatives="block",
            measurement="motor",
            hold_torque=True,
            converter=None,
        ):
            LeafSystem_[T].__init__(self, converter)
            if law not in LAWS:
                raise ScenarioError(f"unknown Giusti law '{law}'", allowed=f"one of {LAWS}")
            if derivatives not in ("model", "estimate"):
                raise ScenarioError(
                    f"got '{derivatives}'", key="derivatives", allowed="model or estimate"
                )
            if virtual_derivatives not in VIRTUAL_DERIVATIVES:
                raise ScenarioError(
                    f"got '{virtual_derivatives}'",
                    key="virtual_derivatives",
                    allowed="one of " + "|".join(VIRTUAL_DERIVATIVES),
                )
            if measurement not in MEASUREMENTS:
                raise ScenarioError(
                    f"got '{measurement}'",
                    key="measurement",
                    allowed="one of " + "|".join(MEASUREMENTS),
                )
            self._virtual_derivatives = virtual_derivatives
            self._measurement = measurement
            self._hold_torque = bool(hold_torque)
            if friction not in ("measured", "desired", "none"):
                raise ScenarioError(
                    f"got '{friction}'", key="friction", allowed="measured|desired|none"
                )
            lay = model.layout
            if lay.n != lay.n_measured:
                raise ValueError(
                    f"robot '{model.robot.name}': Giusti's controllers need every "
                    "joint measured (no passive joints)"
                )
            self._model, self._law = model, law
            self._derivatives, self._friction = derivatives, friction
            names = lay.measured_names()
            self._k1 = model.check_gain("kcb1", kcb1)
            self._k2 = model.check_gain("kcb2", kcb2)
            self._k3 = model.check_gain("kcb3", kcb3)
            check_hurwitz(self._k1, self._k2, self._k3, names)
            # Lambda positive definite (diagonal: every entry > 0), Giusti (16).
            self._lam = model.check_gain("lam", lam, low=0.0, strict=True, unit="1/s")
            self._lam_times = np.asarray(lam_times, float)
            self._lam_scales = np.asarray(lam_scales, float)
            if self._lam_times.shape != self._lam_scales.shape or not np.all(self._lam_scales > 0):
                raise ScenarioError(
                    f"lam_times {self._lam_times.tolist()}, lam_scales {self._lam_scales.tolist()}",
                    key="lam_scales",
                    allowed="as many as lam_times, each > 0",
                )
            if np.any(np.diff(self._lam_times) <= 0) or not np.all(np.isfinite(self._lam_times)):
                raise ScenarioError(
                    f"got {self._lam_times.tolist()}",
                    key="lam_times",
                    allowed="finite and increasing, in s",
                )
            self._lam_schedule = (
                np.ascontiguousarray(self._lam_times),
                np.concatenate([[1.0], self._lam_scales]),
            )
            self._p = model.check_gain(
                "extra_pole", extra_pole, **({"low": 0.0, "strict": True} if law == "id" else {})
            )
            for key, x in (
                ("virtual_stiffness", virtual_stiffness),
                ("virtual_inertia", virtual_inertia),
            ):
                if not (np.isfinite(x) and x > 0):
                    raise ScenarioError(f"got {x!r}", key=key, allowed="finite and > 0")
            self._kv, self._jv = float(virtual_stiffness), float(virtual_inertia)
            if not period >= 0:
                raise ValueError(f"period must be >= 0 (0 = continuous), got {period}")
            self._period = float(period)
            ie, ir = lay.elastic_in_measured, lay.rigid_in_measured
            n = self._n = lay.n_measured
            K, J = np.empty(n), np.empty(n)
            for s in model.springs:
                if not hasattr(s, "stiffness_constant"):
                    raise ValueError("Giusti's controllers assume linear springs (Giusti (1))")
            K[ie] = [s.stiffness_constant for s in model.springs]
            J[ie] = model.motor_inertia
            K[ir], J[ir] = self._kv, self._jv
            self._K, self._J, self._JK = K, J, J / K
            self._ie, self._ir = ie, ir
            self._nr = len(ir) if law != "pdfc" else 0
            # Sampled control (period > 0) holding its own torque: at every t_k one
            # update computes the law and holds u (discrete state 0, output as the C++
            # state output port motor_torque) and steps the virtual motors (state 1);
            # the builder then adds no ZeroOrderHold (samples_itself()). With
            # hold_torque False (a discrete plant samples motor_torque at t_k itself)
            # the torque is a direct output and only the virtual motors are discrete
            # state (0), stepped with the same evaluation of the law.
            self._sampled = self._period > 0 and self._hold_torque
            self._discrete = bool(self._nr) and self._period > 0  # sampled virtual motors
            self._xv_group = 1 if self._sampled else 0
            declare_contract_ports(
                self,
                T,
                model,
                None if self._sampled else self.CalcMotorTorque,
                derivative_estimate=(derivatives == "estimate"),
            )
            # [u; u_v; next virtual state when sampled] (a diagnostic port when holding).
            self._terms = self.DeclareVectorOutputPort(
                "giusti_terms",
                n + self._nr + (2 * self._nr if self._discrete else 0),
                self.CalcTerms,
            )
            if self._sampled:
                u_state = self.DeclareDiscreteState(n)
                if self._nr:
                    self.DeclareDiscreteState(2 * self._nr)
                self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._Sample)
                self.DeclareStateOutputPort("motor_torque", u_state)
            elif self._discrete:
                self.DeclareDiscreteState(2 * self._nr)
                self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._UpdateVirtual)
            if self._discrete:
                w = np.sqrt(self._kv / self._jv)
                wT = w * self._period
                self._step = (np.cos(wT), np.sin(wT) / w, w * np.sin(wT))
            elif self._nr:
                if not self._continuous_virtual:
                    raise TypeError(
                        "continuous virtual motors need GiustiControllerContinuous_ "
                        "(construct through GiustiController(...))"
                    )
                self.DeclareContinuousState(2 * self._nr)
            if law == "pdfc":
                self._deriv = "model"  # reads none
            elif derivatives == "estimate" and self._nr and virtual_derivatives != "estimate":
                self._deriv = "estimate+" + virtual_derivatives
            else:
                self._deriv = derivatives
            self._float = T is float
            if self._float:  # the compiled path's constants and scratch
                fv, fc = model.motor_viscous, model.motor_coulomb
                self._P = np.ascontiguousarray(
                    np.vstack(
                        [K, J, self._JK, self._k1, self._k2, self._k3, self._lam, self._p, fv, fc]
                    )
                )
                self._out = np.zeros(self._terms.size())
                self._xv0 = np.zeros(0)
                self._est0 = np.zeros(2 * n)
                self._C, self._F = _gnb.pack(
                    [
                        _LAW_CODE[law],
                        _FRICTION_CODE[friction],
                        _DERIV_CODE[self._deriv],
                        int(measurement == "motor"),
                        int(self._discrete),
                    ],
                    ie,
                    ir,
                    self._P,
                    self._step if self._discrete else (1.0, 0.0, 0.0),
                    model.coulomb_velocity_scale,
                    self._kv,
                )
                nr = self._nr
                self._u_scratch = np.zeros(n)
                t = model.tree
                self._tree_args = (t.idata, t.fbuf, t.flayout)
                self._out_xv = self._out[n + nr :]  # giusti_terms' next virtual state

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self,
                other._model,
                other._law,
                other._k1,
                other._k2,
                other._k3,
                other._lam,
                other._p,
                other._kv,
                other._jv,
                other._derivatives,
                other._friction,
                other._lam_times,
                other._lam_scales,
                other._period,
                other._virtual_derivatives,
                other._measurement,
                other._hold_torque,
                converter=converter,
            )

        # -- read-only views for audits and experiments ------------------------------
        @property
        def kcb1(self) -> np.ndarray:
            """K_CB1 of Giusti (12), (n,), 1/s^3 (a read-only view)."""
            return read_only(self._k1)

        @property
        def kcb2(self) -> np.ndarray:
            """K_CB2 of Giusti (12), (n,), 1/s^2 (a read-only view)."""
            return read_only(self._k2)

        @property
        def kcb3(self) -> np.ndarray:
            """K_CB3 of Giusti (12), (n,), 1/s (a read-only view)."""
            return read_only(self._k3)

        @property
        def K(self) -> np.ndarray:
            """Joint stiffness K of Giusti (1), (n,), Nm/rad: the spring on elastic
            joints, the virtual K_v on rigid ones (a read-only view)."""
            return read_only(self._K)

        @property
        def J(self) -> np.ndarray:
            """Motor inertia J of Giusti (1), (n,), kg m^2: the rotor on elastic joints,
            the virtual J_v on rigid ones (a read-only view)."""
            return read_only(self._J)

        def measurement(self) -> str:
            """The side fed back on the elastic joints, "motor" or "link"; the scenario
            builder feeds the kinematic Kalman filter the same readings."""
            return self._measurement

        def _lam_scale(self, context):
            """The Lambda schedule's factor at the context's time (piecewise constant,
            right-continuous: from lam_times[k] on, lam_scales[k])."""
            times, scales = self._lam_schedule
            if not len(times):
                return 1.0
            t = context.get_time()
            t = t if isinstance(t, float) else t.value()
            return _gnb.lambda_scale_nb(times, scales, t)

        def _lambda(self, context):
            return self._lam * self._lam_scale(context)

        def compiled_step(self) -> dict:
            """Arguments of :func:`~ej_drake.controllers.giusti.compiled.giusti_step`
            for a caller that runs it (the fused stack; floats): C, F, tree, out (the
            giusti_terms buffer), lam_times, lam_scales ([1; lam_scales]), n_virtual
            (n_r), sampled_virtual (the kernel steps the virtual motors)."""
            if not self._float:
                raise TypeError("compiled_step: a float controller only")
            times, scales = self._lam_schedule
            return dict(C=self._C, F=self._F, tree=self._tree_args, out=self._out) | dict(
                lam_times=times,
                lam_scales=scales,
                n_virtual=self._nr,
                sampled_virtual=self._discrete,
            )

        def virtual_state(self, context) -> np.ndarray:
            """[theta_v; theta_v_dot] (2 n_r; rad, rad/s) of the virtual motors of the
            rigid joints in ``context`` (a copy; empty without them)."""
            if not self._nr:
                return np.zeros(0)
            return np.array(self._virtual_state(context), float)

        def samples_itself(self) -> bool:
            """True when the controller holds its torque between samples itself
            (period > 0): the scenario builder then adds no ZeroOrderHold."""
            return self._sampled

        def _virtual_state(self, context):
            if self._discrete:
                # a copy (writable), as _Sample's mutable state is: a read-only view
                # would make numba compile giusti_step a second time (~10 s cold)
                return context.get_discrete_state(self._xv_group).CopyToVector()
            return context.get_continuous_state_vector().CopyToVector()

        def initialize_state(self, context):
            """Virtual motors at static equilibrium: theta_v = q_r + g_r(q) / K_v,
            theta_v_dot = qd_r; a sampled controller then holds the law's torque at
            this state (as a ZeroOrderHold initialized from its input would). Call it
            after every system the controller reads is initialized."""
            m = self._model
            if self._nr:
                q, _, v, _ = m.split_measured(self._measured_port.Eval(context))
                g = gravity(m.tree, np.asarray(q, float))
                ir = self._ir
                x = np.concatenate([q[ir] + g[ir] / self._kv, v[ir]])
                if self._discrete:
                    context.SetDiscreteState(self._xv_group, x)
                else:
                    context.SetContinuousState(x)
            if self._sampled:
                context.SetDiscreteState(0, np.array(self._terms.Eval(context)[: self._n]))

        def CalcMotorTorque(self, context, output):
            output.SetFromVector(self._terms.Eval(context)[: self._n])

        def _Sample(self, context, discrete_state):
            """The sampled control step at t_k: the law at the inputs of t_k, held as u
            until t_{k+1}, and the virtual motors' exact step over the period with u_v
            and q_r held (computed with the law)."""
            if self._float:
                # discrete_state starts as a copy of the current state: the kernel reads
                # the virtual motors from it and writes u and their next state into it.
                u = discrete_state.get_mutable_vector(0).get_mutable_value()
                if self._discrete:
                    xv = discrete_state.get_mutable_vector(1).get_mutable_value()
                    self._law_terms_float(context, xv, u, xv)
                else:
                    self._law_terms_float(context, self._xv0, u, self._xv0)
                return
            terms = self._law_terms(context)
            discrete_state.get_mutable_vector(0).SetFromVector(terms[: self._n])
            if self._discrete:
                discrete_state.get_mutable_vector(1).SetFromVector(terms[self._n + self._nr :])

        def _UpdateVirtual(self, context, discrete_state):
            """Sampled virtual motors under a discrete plant (no held torque): their
            exact step, computed with the law (the last 2 n_r entries of
            giusti_terms, the evaluation that also gave the plant its torque)."""
            discrete_state.get_mutable_vector(0).SetFromVector(
                self._terms.Eval(context)[self._n + self._nr :]
            )

        def _next_virtual_state(self, xv, u_v, q_r):
            """The exact step of the virtual motors over one period (generic scalars)."""
            c, s_w, w_s = self._step
            nr = self._nr
            th_eq = q_r + u_v / self._kv
            dlt, dv = xv[:nr] - th_eq, xv[nr:]
            return np.concatenate([th_eq + c * dlt + s_w * dv, -w_s * dlt + c * dv])

        def CalcTerms(self, context, output):
            if self._float:
                output.SetFromVector(self._law_terms_float(context))
            else:
                output.SetFromVector(self._law_terms(context))

        def _law_terms_float(self, context, xv=None, u_out=None, xv_out=None):
            """The compiled path (floats): one kernel call, no allocation. Returns
            giusti_terms' value; with ``u_out`` / ``xv_out`` (views of a sampled
            controller's discrete state, ``xv`` the current virtual state) the kernel
            writes the held torque and the virtual motors' next state there."""
            x = self._measured_port.Eval(context)
            est = self._estimate_port.Eval(context) if self._deriv != "model" else self._est0
            if xv is None:
                xv = self._virtual_state(context) if self._nr else self._xv0
            _gnb.giusti_step(
                self._C,
                *self._tree_args,
                x,
                self._desired_port.Eval(context),
                est,
                xv,
                self._lam_scale(context),
                self._F,
                self._out,
                self._u_scratch if u_out is None else u_out,
                self._out_xv if xv_out is None else xv_out,
            )
            return self._out

        def _fed_back_velocity(self, x):
            """The velocity the law feeds back (module docstring), any scalar type."""
            _, _, v, thd_e = self._model.split_measured(x)
            v = 0.0 * v + v  # a copy, any scalar type
            if self._measurement == "motor":
                v[self._ie] = thd_e
            return v

        def _block_derivatives(self, x, xv, est):
            """[qdd; q3] with the elastic rows from ``est`` and the rigid rows from the
            block partition (module docstring), any scalar type."""
            from ej_drake.dynamics import forward_series_partitioned

            n, nr, ie, ir = self._n, self._nr, self._ie, self._ir
            q = self._model.split_measured(x)[0]
            v = self._fed_back_velocity(x)
            known = np.array([est[ie], est[n + ie]])
            tau_v = np.array([self._kv * (xv[:nr] - q[ir]), self._kv * (xv[nr:] - v[ir])])
            out = forward_series_partitioned(self._model.tree, q, v, ie, known, ir, tau_v)
            return np.concatenate([out[0], out[1]])

        def _model_derivatives(self, x, xv):
            """Giusti (15)-(16): (qdd, q3) from measured_state x and the virtual
            motors xv, tau = K (theta - q), tau_dot = K (theta_dot - qd)."""
            q, th_e, v, thd_e = self._model.split_measured(x)
            ie, ir = self._ie, self._ir
            theta, theta_dot = 0.0 * q + q, 0.0 * v + v
            theta[ie], theta_dot[ie] = th_e, thd_e
            if self._nr:
                theta[ir], theta_dot[ir] = xv[: self._nr], xv[self._nr :]
            K = self._K
            return forward_dynamics_derivatives(
                self._model.tree, q, v, K * (theta - q), K * (theta_dot - v)
            )

        def _virtual_rows_from_model(self, est, qdd_m, q3_m):
            """The estimate [qdd; q3] with the rigid joints' rows from the model."""
            n, ir = self._n, self._ir
            est = 0.0 * est + est  # a copy, any scalar type
            est[ir], est[n + ir] = qdd_m[ir], q3_m[ir]
            return est

        def _law_terms(self, context):
            m, tree = self._model, self._model.tree
            x_m = self._measured_port.Eval(context)
            q, th_e, v_link, thd_e = m.split_measured(x_m)
            v = self._fed_back_velocity(x_m)
            q_d, qd_d, qdd_d, q3_d, q4_d = m.split_desired(self._desired_port.Eval(context))
            ie, ir, nr = self._ie, self._ir, self._nr
            JK = self._JK
            k1, k2, k3 = self._k1, self._k2, self._k3
            zero = 0.0 * q
            theta, theta_dot = zero.copy(), zero.copy()
            theta[ie], theta_dot[ie] = th_e, thd_e
            if nr:
                x = self._virtual_state(context)
                theta[ir], theta_dot[ir] = x[:nr], x[nr:]
            else:
                theta[ir], theta_dot[ir] = q[ir], v_link[ir]
            # Friction acts on the motors (elastic) and on the joints (rigid: v, not theta_v_dot).
            w_meas = 0.0 * q + v_link
            w_meas[ie] = thd_e
            w = {"measured": w_meas, "desired": qd_d, "none": None}[self._friction]
            f = (
                zero
                if w is None
                else smoothed_friction(
                    w, m.motor_viscous, m.motor_coulomb, m.coulomb_velocity_scale
                )
            )
            e, e_d = q - q_d, v - qd_d
            if self._law == "pdfc":
                u = -JK * self._lambda(context) * (k2 * e_d + k1 * e) + f
                return u
            xv = self._virtual_state(context) if nr else None
            if self._deriv == "model":
                qdd, q3 = self._model_derivatives(x_m, xv)
            else:
                est = self._estimate_port.Eval(context)
                if self._deriv == "estimate+model":
                    est = self._virtual_rows_from_model(est, *self._model_derivatives(x_m, xv))
                elif self._deriv == "estimate+block":
                    est = self._block_derivatives(x_m, xv, est)
                n = len(q)
                qdd, q3 = est[:n], est[n:]
            e_dd, e3 = qdd - qdd_d, q3 - q3_d
            if self._law == "id":
                p = self._p
                a3, a2, a1, a0 = k3 + p, k2 + p * k3, k1 + p * k2, p * k1
                y = q4_d - a3 * e3 - a2 * e_dd - a1 * e_d - a0 * e
                tau, _, tau_dd = ejnea(tree, q, v, qdd, q3, y)
                u_law = JK * tau_dd + self._J * qdd + tau
            else:
                qa3 = -q3_d + k3 * e_dd + k2 * e_d + k1 * e
                qa4 = -q4_d + k3 * e3 + k2 * e_dd + k1 * e_d
                r = q3 + qa3
                if self._law == "idpb":
                    tau, _, tau_dd = ejnea(tree, q, v, qdd, q3, zero)
                    ej = JK * tau_dd + self._J * qdd + tau
                else:
                    tau, _, tau_dd = ejnea(tree, q_d, qd_d, qdd_d, q3_d, 0.0 * q_d)
                    ej = JK * tau_dd + self._J * qdd_d + tau
                ne0 = ne_star(tree, q, v, r, qa4, gravity=False, damping=False)
                u_law = ej - JK * (ne0 + self._lambda(context) * r)
            u = u_law + f
            if len(ir):
                # Rigid joints: the virtual spring torque (+ friction) is applied;
                # the law drives the virtual motor (no friction there).
                u[ir] = self._kv * (theta[ir] - q[ir]) + f[ir]
                if self._discrete:
                    return np.concatenate(
                        [u, u_law[ir], self._next_virtual_state(xv, u_law[ir], q[ir])]
                    )
                return np.concatenate([u, u_law[ir]])
            return u

    return Impl


@template_system("GiustiControllerContinuous_", __name__)
def GiustiControllerContinuous_(T):
    class Impl(GiustiController_[T]):
        """Giusti's controller with continuous virtual motors (rigid joints, period 0).

        A separate class so that only this one overrides DoCalcTimeDerivatives: a
        Python override is called on every derivative evaluation of the whole
        diagram, even by a system without continuous state (about 8 % of a sampled
        run's wall time)."""

        _continuous_virtual = True

        def _construct(self, *args, converter=None, **kwargs):
            GiustiController_[T]._construct(self, *args, converter=converter, **kwargs)

        def _construct_copy(self, other, converter=None):
            GiustiController_[T]._construct_copy(self, other, converter=converter)

        def DoCalcTimeDerivatives(self, context, derivatives):
            nr = self._nr
            x = context.get_continuous_state_vector().CopyToVector()
            q = self._model.split_measured(self._measured_port.Eval(context))[0]
            u_v = self._terms.Eval(context)[self._model.n_measured :]
            th, thd = x[:nr], x[nr:]
            thdd = (u_v - self._kv * (th - q[self._ir])) / self._jv
            derivatives.get_mutable_vector().SetFromVector(np.concatenate([thd, thdd]))

    return Impl


def GiustiController(model, law, *args, period=0.0, **kwargs):
    """A float Giusti controller (arguments: :func:`GiustiController_`'s ``_construct``);
    the class with continuous virtual motors when the law has them and period is 0."""
    continuous = law != "pdfc" and len(model.layout.rigid_in_measured) > 0 and float(period) == 0.0
    cls = GiustiControllerContinuous_[None] if continuous else GiustiController_[None]
    return cls(model, law, *args, period=period, **kwargs)


_LAW_OF = {"IdPb": "idpb", "FwdIdPb": "fwd_idpb", "ClassicalId": "id", "Pdfc": "pdfc"}


def build_giusti(spec, model, control_period: float = 0.0, holds_torque: bool = True):
    """A GiustiController from an IdPb / FwdIdPb / ClassicalId / Pdfc scenario entry;
    ``control_period`` > 0 samples the virtual motors at that period (see module),
    ``holds_torque`` (sampled only) holds the torque in the controller's state."""
    law = _LAW_OF[type(spec).__name__]
    return GiustiController(
        model,
        law,
        spec.kcb1,
        spec.kcb2,
        spec.kcb3,
        spec.lam,
        getattr(spec, "extra_pole", [1.0]),
        spec.virtual_stiffness,
        spec.virtual_inertia,
        spec.derivatives,
        spec.friction,
        spec.lam_times,
        spec.lam_scales,
        period=control_period,
        virtual_derivatives=spec.virtual_derivatives,
        measurement=spec.measurement,
        hold_torque=holds_torque,
    )
