"""Giusti et al. (T-RO): classical ID, ID/PB, fwd-ID/PB and PDFC on the port contract.

Model (Giusti (1)): M qdd + n = tau_e = K (theta - q),  J theta_ddot + f(theta_dot)
+ tau_e = u, n = C qd + D qd + g. Every rigid-body term comes from the dynamics
core (EJNEA = :func:`ej_drake.dynamics.ejnea`, NE*_0 = :func:`~ej_drake.dynamics.ne_star`
without gravity and damping). Per joint, with e = q - q_d (measured order)::

    q_a3 = -q3_d + K_CB3 e_dd + K_CB2 e_d + K_CB1 e                       Giusti (12)
    q_a4 = -q4_d + K_CB3 e3   + K_CB2 e_dd + K_CB1 e_d
    r    = q3 + q_a3 = e3 + K_CB3 e_dd + K_CB2 e_d + K_CB1 e

    ID/PB:      u = EJNEA(q, qd, qdd, q3, 0) - J K^-1 (NE*_0(q, qd, r, q_a4) + Lambda r) + f   (18)
    fwd-ID/PB:  u = EJNEA(q_d, qd_d, qdd_d, q3_d, 0)
                    - J K^-1 (NE*_0(q, qd, r, q_a4) + Lambda r) + f                  (19)
    classical:  u = EJNEA(q, qd, qdd, q3, y) + f,  y = q4_d - a3 e3 - a2 e_dd - a1 e_d - a0 e  (8)
    PDFC:       u = -J K^-1 Lambda (K_CB2 e_d + K_CB1 e) + f  (Sec. IV-D)

with EJNEA(q, qd, qdd, q3, q4) = J K^-1 tau_ddot + J qdd + tau, (tau, tau_dot, tau_ddot)
= ID(q, qd, qdd) and its time derivatives. (19) is the paper's recursive form of
(17); it carries C(q, qd) r where (17) has C q_a3 plus C_d q3_d in u_d,ID; the two
differ by J K^-1 (C_d q3_d - C q3), which vanishes on the trajectory. The classical
ID's y uses the quartic (s^3 + K_CB3 s^2 + K_CB2 s + K_CB1)(s + p), p = ``extra_pole``.

Rigid joints get virtual elastic joints (Giusti Sec. IV-A, De Luca 1998): the
controller integrates a virtual motor J_v theta_v'' + K_v (theta_v - q) = u_v
(its state [theta_v; theta_v_dot]) driven by the elastic law and applies
u_r = K_v (theta_v - q_r) + f_r to the rigid joint. PDFC applies its PD directly.
With ``period = 0`` the virtual motors are continuous state (continuous control,
``Linearize``); with ``period > 0`` (sampled control, as on the paper's 1 kHz
robot PC) they are discrete state, advanced once per period by the exact solution
of the virtual motor with u_v and q_r held (:func:`giusti_numba.virtual_motor_step`),
so the law is evaluated once per sample instead of at every integrator stage.

On floats the whole law is one compiled call (:mod:`ej_drake.controllers.giusti_numba`);
AutoDiffXd takes the generic numpy path below. Both are tested against each other.

qdd, q3 come from the model (Giusti (15)-(16), ``derivatives: model``: tau = K (theta - q),
tau_dot = K (theta_dot - qd)) or from the ``derivative_estimate`` port
(``derivatives: estimate``, e.g. the kinematic Kalman filter). With estimates, the
rows of the rigid joints still come from (15)-(16) (``virtual_derivatives: model``,
the default), evaluated with the measured spring torques of the elastic joints and
the virtual spring torques K_v (theta_v - q_r). Why: the virtual joints are dynamic
feedback inside the controller (Giusti Sec. IV-A, following De Luca [35], whose
mixed rigid/elastic decoupling is model-based state feedback); the controller sets
their spring torques itself, so the paper's reason for not using (15)-(16), noisy or
biased torque readings and model error of the flexible structure (Sec. II-C, IV-C),
does not concern them. ``virtual_derivatives: estimate`` takes every row from the
port (to study the alternative). The controller's model has no spring damping
(Giusti (1)); a robot file's ``spring_damping`` acts in the plant only. The friction f is
beta_v w + beta_c tanh(w / w_c) at w = theta_dot (``friction: measured``), at the
desired velocity (``desired``, the paper's choice), or 0 (``none``); on rigid
joints w is the joint velocity qd_r (or its desired value).

.. pydrake_system::

    name: GiustiController
    input_ports:
    - measured_state
    - desired
    - derivative_estimate (only with derivatives: estimate)
    output_ports:
    - motor_torque
    - giusti_terms

Sizes: measured_state 2(n + n_e), desired 5n, derivative_estimate 2n [qdd; q3],
motor_torque n (Nm); giusti_terms n + n_r [u; u_v] (internal; cached once per step).
"""

import dataclasses
from typing import List

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ej_drake.controllers import giusti_numba as _gnb
from ej_drake.controllers.base import declare_contract_ports
from ej_drake.dynamics import ejnea, forward_dynamics_derivatives, gravity, ne_star
from ej_drake.scalars import SCALARS

LAWS = ("id", "idpb", "fwd_idpb", "pdfc")
_LAW_CODE = {"id": 0, "idpb": 1, "fwd_idpb": 2, "pdfc": 3}
_FRICTION_CODE = {"measured": 0, "desired": 1, "none": 2}


def kg_gains(k_g):
    """The K_G triple-pole rule (Giusti Sec. III-D): (s + K_G)^3 gives
    (K_CB1, K_CB2, K_CB3) = (K_G^3, 3 K_G^2, 3 K_G) (elementwise, rad/s)."""
    k = np.asarray(k_g, float)
    return k**3, 3.0 * k**2, 3.0 * k


def check_hurwitz(kcb1, kcb2, kcb3, names):
    """Raise ValueError unless every cb_j(x) = x^3 + K_CB3 x^2 + K_CB2 x + K_CB1 is
    Hurwitz (Giusti (14)); the message names the joint and the roots."""
    for j, name in enumerate(names):
        roots = np.roots([1.0, kcb3[j], kcb2[j], kcb1[j]])
        if not np.all(roots.real < 0):
            raise ValueError(
                f"joint '{name}': x^3 + {kcb3[j]:g} x^2 + {kcb2[j]:g} x + {kcb1[j]:g} is not "
                f"Hurwitz; roots {np.array2string(roots, precision=4)} (need Re < 0)"
            )


@dataclasses.dataclass
class IdPb:
    """Scenario entry of Giusti's combined ID/PB controller (Giusti (18))."""

    # K_CB1 (1/s^3), one per measured joint (or one for all): x^0 coefficient of cb_j.
    kcb1: List[float] = dataclasses.field(default_factory=lambda: [8000.0])
    # K_CB2 (1/s^2): x^1 coefficient.
    kcb2: List[float] = dataclasses.field(default_factory=lambda: [1200.0])
    # K_CB3 (1/s): x^2 coefficient. Default: the K_G rule with K_G = 20 rad/s.
    kcb3: List[float] = dataclasses.field(default_factory=lambda: [60.0])
    # Lambda (diagonal, Nms/rad on r), > 0.
    lam: List[float] = dataclasses.field(default_factory=lambda: [40.0])
    # Virtual elastic joints of the rigid joints: stiffness K_v (Nm/rad), inertia J_v (kg m^2).
    virtual_stiffness: float = 100.0
    virtual_inertia: float = 1e-3
    # Online Lambda reduction (Giusti Fig. 6): from time lam_times[k] (s) on, Lambda is
    # scaled by lam_scales[k] (piecewise constant; empty = no schedule).
    lam_times: List[float] = dataclasses.field(default_factory=list)
    lam_scales: List[float] = dataclasses.field(default_factory=list)
    # "model": qdd, q3 from Giusti (15)-(16); "estimate": the derivative_estimate port.
    derivatives: str = "model"
    # Friction compensation f at "measured" theta_dot, "desired" velocity, or "none".
    friction: str = "desired"
    # With derivatives "estimate": where the rigid (virtual elastic) joints' rows of
    # qdd, q3 come from. "model": Giusti (15)-(16), with the virtual spring torques
    # the controller itself sets (see module docstring); "estimate": the port's.
    virtual_derivatives: str = "model"


@dataclasses.dataclass
class FwdIdPb(IdPb):
    """Scenario entry of the fwd-ID/PB controller (Giusti (17), computed as (19))."""


@dataclasses.dataclass
class ClassicalId(IdPb):
    """Scenario entry of classical inverse dynamics / feedback linearization (Giusti (8))."""

    # Fourth pole p (rad/s) of the error dynamics (s^3 + K_CB3 s^2 + K_CB2 s + K_CB1)(s + p).
    extra_pole: List[float] = dataclasses.field(default_factory=lambda: [100.0])


@dataclasses.dataclass
class Pdfc(IdPb):
    """Scenario entry of the PD with friction feedforward (Giusti Sec. IV-D)."""


def _friction(w, fv, fc, wc):
    return fv * w + fc * np.tanh(w / wc)


@TemplateSystem.define("GiustiController_", T_list=SCALARS)
def GiustiController_(T):
    class Impl(LeafSystem_[T]):
        """Giusti's controllers (module docstring); ``law`` in LAWS."""

        _continuous_virtual = False  # GiustiControllerContinuous_ integrates them

        def _construct(self, model, law, kcb1, kcb2, kcb3, lam, extra_pole=0.0,
                       virtual_stiffness=100.0, virtual_inertia=1e-3, derivatives="model",
                       friction="desired", lam_times=(), lam_scales=(), period=0.0,
                       virtual_derivatives="model", converter=None):
            LeafSystem_[T].__init__(self, converter)
            if law not in LAWS:
                raise ValueError(f"unknown Giusti law '{law}'; choose one of {LAWS}")
            if derivatives not in ("model", "estimate"):
                raise ValueError(f"derivatives must be 'model' or 'estimate', got '{derivatives}'")
            if virtual_derivatives not in ("model", "estimate"):
                raise ValueError("virtual_derivatives must be 'model' or 'estimate', got "
                                 f"'{virtual_derivatives}'")
            self._virtual_derivatives = virtual_derivatives
            if friction not in ("measured", "desired", "none"):
                raise ValueError(f"friction must be measured|desired|none, got '{friction}'")
            lay = model.layout
            if lay.n != lay.n_measured:
                raise ValueError(f"robot '{model.robot.name}': Giusti's controllers need every "
                                 "joint measured (no passive joints)")
            self._model, self._law = model, law
            self._derivatives, self._friction = derivatives, friction
            names = lay.measured_names()
            self._k1 = model.check_gain("kcb1", kcb1)
            self._k2 = model.check_gain("kcb2", kcb2)
            self._k3 = model.check_gain("kcb3", kcb3)
            check_hurwitz(self._k1, self._k2, self._k3, names)
            self._lam = model.check_gain("lam", lam)
            if np.any(self._lam <= 0):
                raise ValueError(f"Lambda must be positive definite (all entries > 0): {self._lam}")
            self._lam_times = np.asarray(lam_times, float)
            self._lam_scales = np.asarray(lam_scales, float)
            if self._lam_times.shape != self._lam_scales.shape or np.any(self._lam_scales <= 0):
                raise ValueError("lam_times and lam_scales need equal lengths and scales > 0")
            self._p = model.check_gain("extra_pole", extra_pole)
            if law == "id" and np.any(self._p <= 0):
                raise ValueError(f"extra_pole must be > 0 (Hurwitz quartic): {self._p}")
            if not (virtual_stiffness > 0 and virtual_inertia > 0):
                raise ValueError("virtual_stiffness and virtual_inertia must be > 0")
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
            declare_contract_ports(self, T, model, self.CalcMotorTorque,
                                   derivative_estimate=(derivatives == "estimate"))
            self._terms = self.DeclareVectorOutputPort(
                "giusti_terms", n + self._nr, self.CalcTerms)
            self._discrete = bool(self._nr) and self._period > 0
            if self._discrete:
                self.DeclareDiscreteState(2 * self._nr)
                self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._UpdateVirtual)
                w = np.sqrt(self._kv / self._jv)
                wT = w * self._period
                self._step = (np.cos(wT), np.sin(wT) / w, w * np.sin(wT))
            elif self._nr:
                if not self._continuous_virtual:
                    raise TypeError("continuous virtual motors need GiustiControllerContinuous_ "
                                    "(construct through GiustiController(...))")
                self.DeclareContinuousState(2 * self._nr)
            self._float = T is float
            if self._float:  # the compiled path's constants and scratch
                fv, fc = model.motor_viscous, model.motor_coulomb
                self._P = np.ascontiguousarray(np.vstack(
                    [K, J, self._JK, self._k1, self._k2, self._k3, self._lam, self._p, fv, fc]))
                self._ie64 = np.asarray(ie, np.int64)
                self._ir64 = np.asarray(ir, np.int64)
                self._S = np.zeros((8, n))
                self._R = np.zeros((3, n))
                self._out = np.zeros(n + self._nr)
                self._xv0 = np.zeros(0)
                self._est0 = np.zeros(2 * n)
                self._TAU = np.zeros((2, n))
                self._Q2 = np.zeros((2, n))
                self._est_buf = np.zeros(2 * n)
                self._codes = (_LAW_CODE[law], _FRICTION_CODE[friction])

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._model, other._law, other._k1, other._k2, other._k3,
                            other._lam, other._p, other._kv, other._jv, other._derivatives,
                            other._friction, other._lam_times, other._lam_scales,
                            other._period, other._virtual_derivatives, converter=converter)

        def _lam_scale(self, context):
            if not len(self._lam_times):
                return 1.0
            t = context.get_time()
            t = t if isinstance(t, float) else t.value()
            k = np.searchsorted(self._lam_times, t, side="right")
            return 1.0 if k == 0 else float(self._lam_scales[k - 1])

        def _lambda(self, context):
            return self._lam * self._lam_scale(context)

        def _virtual_state(self, context):
            if self._discrete:
                xd = context.get_discrete_state(0)
                return xd.get_value() if self._float else xd.CopyToVector()
            return context.get_continuous_state_vector().CopyToVector()

        def initialize_state(self, context):
            """Virtual motors at static equilibrium: theta_v = q_r + g_r(q) / K_v,
            theta_v_dot = qd_r."""
            if not self._nr:
                return
            m = self._model
            q, _, v, _ = m.split_measured(self._measured_port.Eval(context))
            g = gravity(m.tree, np.asarray(q, float))
            ir = self._ir
            x = np.concatenate([q[ir] + g[ir] / self._kv, v[ir]])
            if self._discrete:
                context.SetDiscreteState(x)
            else:
                context.SetContinuousState(x)

        def CalcMotorTorque(self, context, output):
            output.SetFromVector(self._terms.Eval(context)[: self._n])

        def _UpdateVirtual(self, context, discrete_state):
            """Sampled virtual motors: one exact step with u_v and q_r held."""
            n = self._model.n_measured
            u_v = self._terms.Eval(context)[n:]
            q_r = self._measured_port.Eval(context)[:n][self._ir]
            xv = self._virtual_state(context)
            c, s_w, w_s = self._step
            if self._float:
                new = np.empty(2 * self._nr)
                _gnb.virtual_motor_step(xv, u_v, q_r, c, s_w, w_s, self._kv, new)
            else:
                nr = self._nr
                th_eq = q_r + u_v / self._kv
                dlt, dv = xv[:nr] - th_eq, xv[nr:]
                new = np.concatenate([th_eq + c * dlt + s_w * dv, -w_s * dlt + c * dv])
            discrete_state.get_mutable_vector(0).SetFromVector(new)
            return EventStatus.Succeeded()

        def CalcTerms(self, context, output):
            if self._float:
                output.SetFromVector(self._law_terms_float(context))
            else:
                output.SetFromVector(self._law_terms(context))

        def _law_terms_float(self, context):
            """The compiled path (floats): one kernel call, no allocation."""
            m, tree = self._model, self._model.tree
            x = self._measured_port.Eval(context)
            d = self._desired_port.Eval(context)
            xv = self._virtual_state(context) if self._nr else self._xv0
            if self._law == "pdfc":
                est = self._est0
            elif self._derivatives == "estimate":
                est = self._estimate_port.Eval(context)
                if self._nr and self._virtual_derivatives == "model":
                    self._model_derivatives_float(x, xv)
                    _gnb.merge_virtual_rows(est, self._Q2, self._ir64, self._est_buf)
                    est = self._est_buf
            else:
                est = self._model_derivatives_float(x, xv).reshape(-1)
            law, fric = self._codes
            out = self._out
            _gnb.giusti_law(law, fric, tree.idata, tree.fdata, tree.gravity_vector, tree.work,
                            tree.sw, x, d, est, xv, self._P, self._lam_scale(context),
                            m.coulomb_velocity_scale, self._kv, self._ie64, self._ir64,
                            self._S, self._R, out)
            return out

        def _model_derivatives(self, x, xv):
            """Giusti (15)-(16): (qdd, q3) from measured_state x and the virtual
            motors xv, tau = K (theta - q), tau_dot = K (theta_dot - qd)."""
            q, th_e, v, thd_e = self._model.split_measured(x)
            ie, ir = self._ie, self._ir
            theta, theta_dot = 0.0 * q + q, 0.0 * v + v
            theta[ie], theta_dot[ie] = th_e, thd_e
            if self._nr:
                theta[ir], theta_dot[ir] = xv[: self._nr], xv[self._nr:]
            K = self._K
            return forward_dynamics_derivatives(self._model.tree, q, v, K * (theta - q),
                                                K * (theta_dot - v))

        def _model_derivatives_float(self, x, xv):
            """:meth:`_model_derivatives` compiled, into self._Q2 (2, n) (floats)."""
            t = self._model.tree
            _gnb.model_derivatives(t.idata, t.fdata, t.gravity_vector, t.work, t.sw, t.xm,
                                   t.ic, t.mm, t.lm, t.tauc, x, xv, self._K, self._ie64,
                                   self._ir64, self._TAU, self._Q2)
            return self._Q2

        def _virtual_rows_from_model(self, est, qdd_m, q3_m):
            """The estimate [qdd; q3] with the rigid joints' rows from the model."""
            n, ir = self._n, self._ir
            est = 0.0 * est + est  # a copy, any scalar type
            est[ir], est[n + ir] = qdd_m[ir], q3_m[ir]
            return est

        def _law_terms(self, context):
            m, tree = self._model, self._model.tree
            q, th_e, v, thd_e = m.split_measured(self._measured_port.Eval(context))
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
                theta[ir], theta_dot[ir] = q[ir], v[ir]
            # Friction acts on the motors (elastic) and on the joints (rigid: v, not theta_v_dot).
            w_meas = 0.0 * q + v
            w_meas[ie] = thd_e
            w = {"measured": w_meas, "desired": qd_d, "none": None}[self._friction]
            f = zero if w is None else _friction(w, m.motor_viscous, m.motor_coulomb,
                                                  m.coulomb_velocity_scale)
            e, e_d = q - q_d, v - qd_d
            if self._law == "pdfc":
                u = -JK * self._lambda(context) * (k2 * e_d + k1 * e) + f
                return u
            x_m = self._measured_port.Eval(context)
            xv = self._virtual_state(context) if nr else None
            if self._derivatives == "estimate":
                est = self._estimate_port.Eval(context)
                if nr and self._virtual_derivatives == "model":
                    est = self._virtual_rows_from_model(est, *self._model_derivatives(x_m, xv))
                n = len(q)
                qdd, q3 = est[:n], est[n:]
            else:
                qdd, q3 = self._model_derivatives(x_m, xv)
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
                return np.concatenate([u, u_law[ir]])
            return u

    return Impl


@TemplateSystem.define("GiustiControllerContinuous_", T_list=SCALARS)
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
            u_v = self._terms.Eval(context)[self._model.n_measured:]
            th, thd = x[:nr], x[nr:]
            thdd = (u_v - self._kv * (th - q[self._ir])) / self._jv
            derivatives.get_mutable_vector().SetFromVector(np.concatenate([thd, thdd]))

    return Impl


def GiustiController(model, law, *args, period=0.0, **kwargs):
    """A float Giusti controller (arguments: :func:`GiustiController_`'s ``_construct``);
    the class with continuous virtual motors when the law has them and period is 0."""
    continuous = (law != "pdfc" and len(model.layout.rigid_in_measured) > 0
                  and float(period) == 0.0)
    cls = GiustiControllerContinuous_[None] if continuous else GiustiController_[None]
    return cls(model, law, *args, period=period, **kwargs)

_LAW_OF = {"IdPb": "idpb", "FwdIdPb": "fwd_idpb", "ClassicalId": "id", "Pdfc": "pdfc"}


def build_giusti(spec, model, control_period: float = 0.0):
    """A GiustiController from an IdPb / FwdIdPb / ClassicalId / Pdfc scenario entry;
    ``control_period`` > 0 samples the virtual motors at that period (see module)."""
    law = _LAW_OF[type(spec).__name__]
    return GiustiController(
        model, law, spec.kcb1, spec.kcb2, spec.kcb3, spec.lam,
        getattr(spec, "extra_pole", [1.0]), spec.virtual_stiffness, spec.virtual_inertia,
        spec.derivatives, spec.friction, spec.lam_times, spec.lam_scales,
        period=control_period, virtual_derivatives=spec.virtual_derivatives,
    )
