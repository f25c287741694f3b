"""Momentum observer: the external joint torque tau_ext from the generalized momentum.

De Luca's residual (De Luca and Mattone, ICRA 2005; De Luca, Albu-Schaeffer,
Haddadin, Hirzinger, IROS 2006) for the link side of an elastic-joint robot,
M(q) qdd + C(q, qd) qd + g(q) + D qd = tau_J + tau_ext (Keppler (1) with the
link damping D of our model; the sign conventions of :mod:`ej_drake.dynamics.api`).
With the generalized momentum p = M(q) qd and Mdot = C + C^T (Mdot - 2C skew
symmetric, Giusti (3)), p_dot = tau_J + tau_ext + C^T qd - g - D qd, so with

    beta(q, qd, tau_J) = tau_J + C^T(q, qd) qd - g(q) - D qd
    r(t) = K_O (p(t) - p(0) - int_0^t (beta + r) ds)                     (residual)

the residual obeys r_dot = K_O (tau_ext - r): r is tau_ext through a first-order
low-pass with bandwidth K_O (diagonal, 1/s) per joint, and needs no
acceleration. C^T qd is computed in O(n) without forming C: from Mdot = C + C^T,
C^T qd = Mdot qd - C qd, and the dynamics core's Taylor-mode NE* gives both at
once: with x(t) = [0, -qd] and y(t) = [qd, 0] (value and first derivative), row 0
of ``ne_star_derivatives`` is M qd = p and row 1 is Mdot qd - C qd - D qd (no
gravity), so one call gives p and beta - tau_J + g (:func:`momentum_and_beta`).

The rate (output ``external_torque_rate_estimate``) is the residual's own rate
r_dot = K_O (tau_ext - r) with tau_ext replaced by a second, faster residual r_f
of the same momentum at gain K_f > K_O (``rate_gain``), rescaled so that it is
exactly r_dot through a first-order filter of bandwidth K_f:

    rate = K_O K_f / (K_f - K_O) (r_f - r) = K_f / (s + K_f) [r_dot]

(from r = K_O / (s + K_O) tau_ext and r_f = K_f / (s + K_f) tau_ext); it tends
to r_dot as K_f grows, and it is the rate of the estimate r itself, so a
controller that uses (r, rate) in place of (tau_ext, tau_ext_dot) sees one
consistent signal.

The joint torque tau_J (``torque``):

* ``"model"`` (the default): the transmitted torque computed from the measured
  deflection with the observer's model, psi(theta - q) + d_s (theta_dot - qd)
  (springs and spring damping of the controller robot's file): what a robot
  without joint torque sensors does, Keppler's Hand-Arm System among them
  (deflection sensors, no torque sensors). Sensor noise on q and theta enters
  through the spring stiffness.
* ``"sensor"``: a joint torque sensor, the plant's ``spring_torque`` output
  (exact in our simulation: ``sensor_noise`` acts on measured_state only).

Continuous (``period = 0``): the states are the integrals z = p(0) + int (beta +
r) and z_f (the same with r_f), z_dot = beta + r, and r = K_O (p - z) is a
direct-feedthrough output (the textbook implementation; the loop linearizes).

Sampled (``period = T > 0``): a discrete update at every t_k = k T stores
(r_k, r_f,k, p_k, beta_k, t_k). Over [t_k, t_k+1] the residual's input, held at
its mean w_k = (1/T) int (p_dot - beta) dt = (p_k+1 - p_k) / T - mean(beta),
gives the exact step of r_dot = K_O (w_k - r):

    r_k+1 = e^(-K_O T) r_k + (1 - e^(-K_O T)) ((p_k+1 - p_k) / T - (beta_k + beta_k+1) / 2)

(the momentum difference is exact; the mean of beta is the trapezoid rule, whose
error is O(T^2) as beta is smooth; the contact torque itself enters only through
p), and the same for r_f with K_f. The output at time t is this step over the
elapsed time dt = t - t_k from the stored sample ((1 - e^(-K_O dt)) / dt by
expm1): at every sample it is the residual of that sample whichever of the update
and a reader runs first, so a controller sampled at t_k uses r_k with no extra
period of delay.

Refused (ValueError): robots with rigid or passive joints (tau_J on a rigid joint
would be the motor torque, not modelled here), gains that are not finite and
> 0, rate gains not above the gains, an unknown ``torque``.

.. pydrake_system::

    name: MomentumObserver
    input_ports:
    - measured_state
    - spring_torque (only with torque "sensor")
    output_ports:
    - external_torque_estimate
    - external_torque_rate_estimate

Sizes (n joints, all elastic): measured_state [q; theta; qd; theta_dot] 4n (rad,
rad/s); spring_torque n (Nm); external_torque_estimate r n (Nm);
external_torque_rate_estimate n (Nm/s). State: [z; z_f] (2n, continuous) or [r;
r_f; p; beta; t_k] (4n + 1, discrete). Scalars: float and AutoDiffXd; the float
path is one compiled kernel call per evaluation
(:mod:`ej_drake.estimation.momentum_observer_numba`) when every spring is a cubic
polynomial (all shipped ones) or tau_J comes from the sensor.
"""

# No "from __future__ import annotations": pydrake's typed YAML loader reads the
# dataclass field types at run time.

import dataclasses
import math
from typing import List

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_

from ej_drake.dynamics import gravity, ne_star_derivatives
from ej_drake.errors import ScenarioError
from ej_drake.estimation import momentum_observer_numba as _onb
from ej_drake.scalars import template_system
from ej_drake.springs.motor_side import transmitted_torque as _tau_e

__all__ = [
    "MomentumObserver",
    "MomentumObserverContinuous_",
    "MomentumObserverSpec",
    "MomentumObserver_",
    "TORQUES",
    "make_momentum_observer",
    "momentum_and_beta",
    "residual_step",
    "transmitted_torque",
]

TORQUES = ("model", "sensor")


@dataclasses.dataclass
class MomentumObserverSpec:
    """Scenario entry ``observer`` of the momentum observer (module docstring)."""

    # Observer gain K_O (1/s), one per joint (or one for all), finite and > 0: the
    # bandwidth of the first-order filter r_dot = K_O (tau_ext - r).
    gain: List[float] = dataclasses.field(default_factory=lambda: [100.0])
    # Bandwidth K_f (1/s) of the estimate's rate (one per joint or one for all),
    # above the gain: rate = K_f / (s + K_f) r_dot.
    rate_gain: List[float] = dataclasses.field(default_factory=lambda: [1000.0])
    # Joint torque tau_J: "model" (psi(theta - q) + d_s (theta_dot - qd) from the
    # measured deflection, no torque sensor) or "sensor" (the plant's spring_torque).
    torque: str = "model"


def _check_model(model):
    lay = model.layout
    if not (lay.n_elastic == lay.n_measured == lay.n):
        raise ValueError(
            f"the momentum observer needs every joint elastic and measured; robot "
            f"'{model.robot.name}' has {lay.n} joints, {lay.n_elastic} elastic, "
            f"{lay.n_measured} measured"
        )


def _check_gain(model, name, value):
    return model.check_gain(name, value, low=0.0, strict=True, unit="1/s")


def transmitted_torque(model, q, theta, qd, theta_dot):
    """tau_J = psi(theta - q) + d_s (theta_dot - qd) with the model's springs and
    spring damping (n,), any scalar type."""
    phi = theta - q
    tau = np.array([s.torque(p) for s, p in zip(model.springs, phi)], dtype=phi.dtype)
    d_s = model.spring_damping
    if d_s is None:  # a model without spring damping
        return tau
    return _tau_e(tau, theta_dot - qd, d_s)


def momentum_and_beta(tree, q, qd, tau_J):
    """(p, beta): p = M(q) qd and beta = tau_J + C^T(q, qd) qd - g(q) - D qd (n,)
    each, any scalar type; C^T qd = Mdot qd - C qd (Mdot - 2C skew), both from one
    Taylor-mode NE* call (module docstring)."""
    obj = np.asarray(q).dtype == object or np.asarray(qd).dtype == object
    dt = object if obj else float
    q = np.asarray(q, dtype=dt)
    qd = np.asarray(qd, dtype=dt)
    z = 0.0 * qd
    S = ne_star_derivatives(
        tree,
        q,
        np.array([qd, z]),
        np.array([z, -qd]),
        np.array([qd, z]),
        gravity=False,
        damping=True,
    )
    return S[0], tau_J + S[1] - gravity(tree, q)


def residual_step(r, p0, p1, beta0, beta1, K, dt):
    """The sampled residual after dt >= 0 from the sample (r, p0, beta0) with the
    momentum p1 and beta1 at its end (module docstring); dt = 0 returns r. Any
    scalar type (dt an AutoDiffXd time too)."""
    if float(_value(dt)) <= 0.0:
        return 0.0 * p1 + r
    if isinstance(dt, float):
        a = np.exp(-K * dt)
        gain = -np.expm1(-K * dt) / dt  # (1 - e^(-K dt)) / dt, accurate for small dt
    else:
        from pydrake.math import exp

        a = np.array([exp(-k * dt) for k in K], dtype=object)
        gain = (1.0 - a) / dt
    return a * r + gain * (p1 - p0) - (1.0 - a) * 0.5 * (beta0 + beta1)


def _value(x):
    return x.value() if hasattr(x, "value") else x


def _fast_args(model, torque):
    """Arguments of the compiled float path, or None (springs that are not cubic
    polynomials with tau_J from the model: the generic path)."""
    n = model.n_measured
    coeffs = [s.cubic_coefficients() for s in model.springs]
    if torque == "model" and any(c is None for c in coeffs):
        return None
    t = model.tree
    d_s = model.spring_damping
    return {
        "tree": (t.idata, t.fdata, t.gravity_vector, t.work, t.sw),
        "k1": np.array([c[0] if c else 0.0 for c in coeffs], float),
        "k3": np.array([c[1] if c else 0.0 for c in coeffs], float),
        "d_s": np.zeros(n) if d_s is None else np.ascontiguousarray(d_s, dtype=float),
        "zero": np.zeros(n),
        "terms": np.empty((2, n)),
        "p": np.empty(n),
    }


@template_system("MomentumObserver_", __name__)
def MomentumObserver_(T):
    class Impl(LeafSystem_[T]):
        """De Luca's momentum observer (module docstring); sampled when period > 0.
        Construct through :func:`MomentumObserver` (period 0 needs the continuous
        subclass)."""

        _continuous = False  # MomentumObserverContinuous_ integrates z, z_f

        def _construct(
            self, model, gain, rate_gain=(1000.0,), torque="model", period=0.0, converter=None
        ):
            LeafSystem_[T].__init__(self, converter)
            _check_model(model)
            if torque not in TORQUES:
                raise ScenarioError(
                    f"got '{torque}'", key="torque", allowed="one of " + "|".join(TORQUES)
                )
            K = _check_gain(model, "gain", gain)
            Kf = _check_gain(model, "rate_gain", rate_gain)
            if np.any(Kf <= K):
                raise ScenarioError(
                    f"rate_gain {Kf.tolist()} with gain {K.tolist()}",
                    key="rate_gain",
                    allowed="above gain on every joint",
                )
            if not (period >= 0 and math.isfinite(period)):
                raise ScenarioError(
                    f"got {period!r}", key="period", allowed="finite and >= 0, 0 = continuous"
                )
            self._model, self._K, self._Kf = model, K, Kf
            self._rate_scale = K * Kf / (Kf - K)
            self._torque, self._period = torque, float(period)
            n = self._n = model.n_measured
            self._measured_port = self.DeclareVectorInputPort(
                "measured_state", BasicVector_[T](model.measured_state_size)
            )
            self._tau_port = None
            if torque == "sensor":
                self._tau_port = self.DeclareVectorInputPort("spring_torque", BasicVector_[T](n))
            if self._period > 0:
                self.DeclareDiscreteState(4 * n + 1)
                self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._Update)
                calc_r, calc_rate = self.CalcResidualSampled, self.CalcRateSampled
            else:
                if not self._continuous:
                    raise TypeError(
                        "a continuous momentum observer needs "
                        "MomentumObserverContinuous_ (use MomentumObserver(...))"
                    )
                self.DeclareContinuousState(2 * n)
                calc_r, calc_rate = self.CalcResidual, self.CalcRate
            self.DeclareVectorOutputPort("external_torque_estimate", BasicVector_[T](n), calc_r)
            self.DeclareVectorOutputPort(
                "external_torque_rate_estimate", BasicVector_[T](n), calc_rate
            )
            self._fast = _fast_args(model, torque) if T is float else None

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self,
                other._model,
                other._K,
                other._Kf,
                other._torque,
                other._period,
                converter=converter,
            )

        def gain(self) -> np.ndarray:
            """K_O (n,), 1/s."""
            return self._K.copy()

        def rate_gain(self) -> np.ndarray:
            """K_f (n,), 1/s."""
            return self._Kf.copy()

        def period(self) -> float:
            """The sampling period (s); 0 = continuous."""
            return self._period

        def compiled(self):
            """The compiled path's arrays for a caller that runs its kernels itself
            (the fused stack; momentum_observer_numba): tree (idata, fdata, g, work,
            sw), k1, k3, d_s, K, Kf (1/s), rate_scale (K Kf / (Kf - K)); None without
            a compiled path or with tau_J from a sensor."""
            if self._fast is None or self._tau_port is not None:
                return None
            f = self._fast
            keys = ("tree", "k1", "k3", "d_s")
            return {k: f[k] for k in keys} | dict(
                K=self._K, Kf=self._Kf, rate_scale=self._rate_scale
            )

        def torque_source(self) -> str:
            """Where tau_J comes from: "model" or "sensor"."""
            return self._torque

        # -- p and beta at the inputs ----------------------------------------------
        def _p_beta(self, context):
            """[p; beta] (2, n) at the context's inputs."""
            f = self._fast
            if f is not None:
                tau = self._tau_port.Eval(context) if self._tau_port is not None else f["zero"]
                _onb.observer_terms(
                    *f["tree"],
                    f["k1"],
                    f["k3"],
                    f["d_s"],
                    self._measured_port.Eval(context),
                    tau,
                    self._tau_port is not None,
                    f["terms"],
                )
                return f["terms"]
            m = self._model
            q, theta, qd, theta_dot = m.split_measured(self._measured_port.Eval(context))
            if self._tau_port is not None:
                tau_J = self._tau_port.Eval(context)
            else:
                tau_J = transmitted_torque(m, q, theta, qd, theta_dot)
            return np.array(momentum_and_beta(m.tree, q, qd, tau_J))

        def _momentum(self, context):
            f = self._fast
            if f is not None:
                _onb.momentum(*f["tree"], self._measured_port.Eval(context), f["p"])
                return f["p"]
            m = self._model
            q, _, qd, _ = m.split_measured(self._measured_port.Eval(context))
            return momentum_and_beta(m.tree, q, qd, 0.0 * qd)[0]

        # -- continuous: r = K_O (p - z), r_f = K_f (p - z_f) ------------------------
        def _residuals(self, context, p):
            n = self._n
            z = context.get_continuous_state_vector().CopyToVector()
            return self._K * (p - z[:n]), self._Kf * (p - z[n:])

        def CalcResidual(self, context, output):
            output.SetFromVector(self._residuals(context, self._momentum(context))[0])

        def CalcRate(self, context, output):
            r, r_f = self._residuals(context, self._momentum(context))
            output.SetFromVector(self._rate_scale * (r_f - r))

        # -- sampled: the exact step from the stored sample ----------------------------
        def _sampled(self, context):
            """(r, r_f) at the context's time from the stored sample, and [p; beta]."""
            n = self._n
            s = context.get_discrete_state_vector().CopyToVector()
            P = self._p_beta(context)
            dt = context.get_time() - s[4 * n]
            r0, rf0, p0, b0 = s[:n], s[n : 2 * n], s[2 * n : 3 * n], s[3 * n : 4 * n]
            if self._fast is not None:
                r, r_f = np.empty(n), np.empty(n)
                _onb.sampled_residual(r0, p0, b0, P, self._K, float(dt), r)
                _onb.sampled_residual(rf0, p0, b0, P, self._Kf, float(dt), r_f)
            else:
                r = residual_step(r0, p0, P[0], b0, P[1], self._K, dt)
                r_f = residual_step(rf0, p0, P[0], b0, P[1], self._Kf, dt)
            return r, r_f, P

        def CalcResidualSampled(self, context, output):
            output.SetFromVector(self._sampled(context)[0])

        def CalcRateSampled(self, context, output):
            r, r_f, _ = self._sampled(context)
            output.SetFromVector(self._rate_scale * (r_f - r))

        def _Update(self, context, discrete_state):
            r, r_f, P = self._sampled(context)
            t = 0.0 * r[0] + context.get_time()
            discrete_state.get_mutable_vector().SetFromVector(
                np.concatenate([r, r_f, P[0], P[1], [t]])
            )

        def initialize_state(self, context):
            """r = r_f = 0 at the context's state (the robot at rest with tau_ext = 0):
            z = z_f = p (continuous), or the sample (0, 0, p, beta, t). Call it after
            the plant's state is set."""
            P = np.array(self._p_beta(context))
            if self._period > 0:
                t = 0.0 * P[0, 0] + context.get_time()
                z = 0.0 * P[0]
                context.SetDiscreteState(np.concatenate([z, z, P[0], P[1], [t]]))
            else:
                context.SetContinuousState(np.concatenate([P[0], P[0]]))

    return Impl


@template_system("MomentumObserverContinuous_", __name__)
def MomentumObserverContinuous_(T):
    class Impl(MomentumObserver_[T]):
        """The continuous observer, z_dot = beta + r, z_f_dot = beta + r_f. A separate
        class so that only it overrides DoCalcTimeDerivatives (a Python override is
        called on every derivative evaluation of the diagram, even without
        continuous state)."""

        _continuous = True

        def _construct(self, *args, converter=None, **kwargs):
            MomentumObserver_[T]._construct(self, *args, converter=converter, **kwargs)

        def _construct_copy(self, other, converter=None):
            MomentumObserver_[T]._construct_copy(self, other, converter=converter)

        def DoCalcTimeDerivatives(self, context, derivatives):
            P = self._p_beta(context)
            r, r_f = self._residuals(context, P[0])
            derivatives.get_mutable_vector().SetFromVector(np.concatenate([P[1] + r, P[1] + r_f]))

    return Impl


def MomentumObserver(model, gain, rate_gain=(1000.0,), torque: str = "model", period: float = 0.0):
    """A float momentum observer for ``model`` (a ControllerModel): sampled at
    ``period`` (s) > 0, continuous at 0 (the class with continuous state)."""
    cls = MomentumObserverContinuous_[None] if float(period) == 0.0 else MomentumObserver_[None]
    return cls(model, gain, rate_gain, torque, period)


def make_momentum_observer(spec: MomentumObserverSpec, model, period: float = 0.0):
    """The observer system of a scenario entry; ``period`` (s) is the control period
    (0 = continuous)."""
    return MomentumObserver(model, spec.gain, spec.rate_gain, spec.torque, period)
