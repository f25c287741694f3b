"""Keppler, Lakatos, Ott, Albu-Schaeffer (CDC 2016): passivity-based link-side
tracking and damping assignment for robots with nonlinear elastic joints.

The control law, Keppler (17)-(20), on the new motor coordinates eta of (7)
(:mod:`ej_drake.controllers.keppler.eta`):

    u     = u-ddot + u-dot + u-bar (+ motor friction compensation)       Keppler (17)
    u-ddot = B a_dot                                                     Keppler (18)
    u-dot  = psi(theta - q) - A^-T psi(eta - q~)                          Keppler (19)
    u-bar  = -A^-T (K_D eta_dot + K_P eta)                                Keppler (20)

which gives the closed loop (6) on the link side and, on the motor side,

    M_eta eta_dd + C_eta eta_d + psi(eta - q~) = -K_D eta_d - K_P eta      Keppler (21)

with M_eta = A^T B A (15), C_eta = A^T B A_dot (16). a_dot contains the link
acceleration and jerk computed from the model (Keppler footnote 6, tau_ext = 0)
through the dynamics core. The plant's motor friction (known to the controller
model) is compensated when ``friction_compensation`` is true, so that the motor
dynamics are Keppler (2) (the paper uses no friction compensation and names
unmodelled friction as its main tracking error source).

Damping (``damping``): ``"modal"`` (Keppler (38)-(40), xi_d, xi_kd; D is
state dependent, Keppler Remark 1: its stability is shown only experimentally)
or ``"constant"`` (D = diag(d), K_D = diag(kd), the case of Keppler Prop. 1-2).
See :mod:`ej_drake.controllers.keppler.damping`.

Refused with ValueError: robots that are not all elastic (every measured joint
!Elastic), springs violating Keppler Ass. 1 (kappa <= 0 on the working range,
i.e. a non-convex potential), K_P not symmetric positive definite (Ass. 5).

.. pydrake_system::

    name: KepplerController
    input_ports:
    - measured_state
    - desired
    - external_torque_estimate (only with external_torque: observer)
    - external_torque_rate_estimate (only with external_torque: observer)
    output_ports:
    - motor_torque
    - eta_state

Sizes (n joints): measured_state [q; theta; qd; theta_dot] 4n (rad, rad/s);
desired [q_d; qd_d; qdd_d; q3_d; q4_d] 5n; motor_torque n (Nm); eta_state
[eta; eta_dot] 2n (rad, rad/s), for analysis. Both outputs are direct
feedthrough of both inputs. Scalars: float and AutoDiffXd. With
``known_external_torque`` (audits only) a third input ``external_torque_known``
[tau_ext; tau_ext_dot] (2n) enters the model-based qdd, q3. With
``external_torque: observer`` the inputs ``external_torque_estimate`` (n, Nm), the
residual r of a momentum observer (:mod:`ej_drake.estimation.momentum_observer`),
and ``external_torque_rate_estimate`` (n, Nm/s), its filtered rate, enter them as
tau_ext and tau_ext_dot: qdd, q3 = forward_dynamics_derivatives(q, qd, psi + r,
kappa (theta_dot - qd) + r_rate).

Float scalars with cubic-polynomial springs (all shipped ones) run the
compiled kernel of :mod:`ej_drake.controllers.keppler.compiled` (same maths, tested
against :func:`keppler_torque`; about 20 us per step on the 4-DoF arm,
``benchmarks/bench_keppler.py``); AutoDiffXd and the audits use the generic
path below.
"""

# No "from __future__ import annotations": pydrake's typed YAML loader reads the
# dataclass field types at run time.

import dataclasses
from typing import List

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_

from ej_drake.controllers.base import declare_contract_ports, read_only
from ej_drake.controllers.keppler.damping import ConstantDamping, ModalDamping
from ej_drake.controllers.keppler.eta import keppler_terms
from ej_drake.errors import ScenarioError
from ej_drake.scalars import float_classes, template_system
from ej_drake.springs.motor_side import smoothed_friction

__all__ = [
    "KepplerPb",
    "KepplerController",  # noqa: F822 (made on first use: __getattr__)
    "KepplerController_",
    "build_keppler",
    "check_kp",
    "keppler_torque",
]


@dataclasses.dataclass
class KepplerPb:
    """Scenario entry of Keppler's passivity-based tracking controller."""

    # K_P (Nm/rad): n entries (diagonal) or n*n entries (a full symmetric matrix,
    # row-major); symmetric positive definite (Keppler Ass. 5).
    kp: List[float] = dataclasses.field(default_factory=lambda: [1000.0, 900.0, 750.0, 750.0])
    # "modal" (Keppler (38)-(40)) or "constant" (D = diag(d), K_D = diag(kd)).
    damping: str = "modal"
    # Modal link-side damping factor xi_D (one, or one per mode).
    xi_d: List[float] = dataclasses.field(default_factory=lambda: [0.5])
    # Modal motor-side damping factor xi_KD (one, or one per mode).
    xi_kd: List[float] = dataclasses.field(default_factory=lambda: [0.7])
    # Constant link-side damping D = diag(d) (Nms/rad), damping: constant only.
    d: List[float] = dataclasses.field(default_factory=lambda: [10.0])
    # Constant motor-side damping K_D = diag(kd) (Nms/rad), damping: constant only.
    kd: List[float] = dataclasses.field(default_factory=lambda: [20.0])
    # Cancel the model's motor friction (viscous + smooth Coulomb) so the motor
    # dynamics are Keppler (2).
    friction_compensation: bool = True
    # eta fixed-point iteration (Keppler footnote 5): tolerance (rad, max norm)
    # and iteration cap (only iterated for a state-dependent D).
    eta_tolerance: float = 1e-12
    eta_max_iterations: int = 50
    # AUDIT ONLY (breaks the port contract's "never read an unmeasured quantity"):
    # read a known [tau_ext; tau_ext_dot] (2n) on the extra input port
    # "external_torque_known" and include it in the model-based qdd, q3
    # (footnote 6). Keppler's passivity statement (31) assumes exactly this; the
    # keppler.passivity claim uses it only to separate the paper's statement from
    # the effect of the unmeasured tau_ext. No shipped scenario sets it.
    known_external_torque: bool = False
    # The external torque in the model-based qdd, q3 (footnote 6): "none" (tau_ext =
    # 0, the paper) or "observer": the estimate r of a momentum observer (the
    # scenario's `observer` entry) and its filtered rate, on the input ports
    # "external_torque_estimate" and "external_torque_rate_estimate" (n each).
    external_torque: str = "none"


EXTERNAL_TORQUE = ("none", "observer")


def check_kp(kp, n: int) -> np.ndarray:
    """K_P (n, n) from n (diagonal) or n*n entries; symmetric positive definite
    (Keppler Ass. 5) or ValueError."""
    arr = np.asarray(kp, float).ravel()
    if arr.size == 1:
        arr = np.full(n, arr[0])
    if arr.size == n:
        K = np.diag(arr)
    elif arr.size == n * n:
        K = arr.reshape(n, n)
    else:
        raise ScenarioError(
            f"Keppler K_P has {arr.size} entries", key="kp", allowed=f"{n} (diagonal) or {n * n}"
        )
    if not np.all(np.isfinite(K)):
        raise ScenarioError(
            f"Keppler K_P has non-finite entries: {K.tolist()}", key="kp", allowed="finite"
        )
    if not np.allclose(K, K.T, rtol=0, atol=1e-12 * max(1.0, np.max(np.abs(K)))):
        raise ScenarioError(
            f"Keppler K_P is not symmetric: {K.tolist()}",
            key="kp",
            allowed="symmetric positive definite, Keppler Ass. 5",
        )
    lam = np.linalg.eigvalsh(K)
    if np.min(lam) <= 0:
        raise ScenarioError(
            f"Keppler K_P has eigenvalues {lam.tolist()}",
            key="kp",
            allowed="positive definite, Keppler Ass. 5",
        )
    return K


def _check_model(model):
    lay = model.layout
    if not (lay.n_elastic == lay.n_measured == lay.n):
        raise ValueError(
            f"Keppler controller needs an all-elastic robot (every joint !Elastic); robot "
            f"'{model.robot.name}' has {lay.n} joints, {lay.n_elastic} elastic, "
            f"{lay.n_measured} measured"
        )
    for name, s in zip(lay.measured_names(), model.springs):
        try:
            s.check_assumption_1()
        except ValueError as e:
            raise ValueError(
                f"Keppler controller: the spring of joint '{name}' violates Keppler "
                f"Assumption 1 (strongly convex potential, kappa > 0): {e}"
            ) from None


def keppler_torque(
    model,
    KP,
    damping,
    x,
    desired,
    friction_compensation=True,
    tol=1e-12,
    max_iter=50,
    t=None,
    tau_ext=None,
):
    """(u, terms, K_D): Keppler (17)-(20) at measured state x and desired (any scalar).
    tau_ext: see :func:`ej_drake.controllers.keppler.eta.keppler_terms` (audits)."""
    q, theta, qd, theta_dot = model.split_measured(x)
    des = model.split_desired(desired)
    terms = keppler_terms(
        model,
        q,
        theta,
        qd,
        theta_dot,
        des,
        damping,
        tol=tol,
        max_iter=max_iter,
        t=t,
        tau_ext=tau_ext,
    )
    from ej_drake.controllers.keppler.eta import values

    if damping.state_dependent:
        KD = damping.motor_damping(
            model.motor_inertia, values(terms.A), values(terms.kappa_new), KP
        )
    else:
        KD = damping.motor_damping(None, None, None, KP)
    B = model.motor_inertia
    inv_At = 1.0 / terms.A  # A diagonal, A^-T = A^-1
    u = (
        B * terms.a_dot  # (18)
        + terms.psi_old
        - inv_At * terms.psi_new  # (19)
        - inv_At * (KD @ terms.eta_dot + KP @ terms.eta)
    )  # (20)
    if friction_compensation:
        u = u + smoothed_friction(
            theta_dot, model.motor_viscous, model.motor_coulomb, model.coulomb_velocity_scale
        )
    return u, terms, KD


def _make_damping(spec: KepplerPb, model):
    n = model.n_measured
    if spec.damping == "modal":
        xi_d = np.asarray(spec.xi_d, float)
        xi_kd = np.asarray(spec.xi_kd, float)
        for name, v in (("xi_d", xi_d), ("xi_kd", xi_kd)):
            if v.size not in (1, n):
                raise ScenarioError(f"{v.size} entries", key=name, allowed=f"1 or {n}")
        return ModalDamping(
            xi_d if xi_d.size > 1 else xi_d[0], xi_kd if xi_kd.size > 1 else xi_kd[0]
        )
    if spec.damping == "constant":
        return ConstantDamping(
            model.check_gain("d", spec.d, low=0.0, strict=True),
            model.check_gain("kd", spec.kd, low=0.0, strict=True),
        )
    raise ScenarioError(f"got '{spec.damping}'", key="damping", allowed="modal or constant")


@template_system("KepplerController_", __name__)
def KepplerController_(T):
    class Impl(LeafSystem_[T]):
        """Keppler (17)-(20) on the port contract (module docstring)."""

        def _construct(self, model, spec: KepplerPb, converter=None):
            LeafSystem_[T].__init__(self, converter)
            _check_model(model)
            self._model = model
            self._spec = spec
            self._KP = check_kp(spec.kp, model.n_measured)
            self._damping = _make_damping(spec, model)
            if spec.external_torque not in EXTERNAL_TORQUE:
                raise ScenarioError(
                    f"got '{spec.external_torque}'",
                    key="external_torque",
                    allowed="one of " + "|".join(EXTERNAL_TORQUE),
                )
            if spec.external_torque != "none" and spec.known_external_torque:
                raise ScenarioError(
                    "give external_torque: observer or known_external_torque (audits), not both",
                    key="external_torque",
                )
            if not (spec.eta_tolerance > 0 and spec.eta_max_iterations >= 1):
                raise ScenarioError(
                    f"eta_tolerance {spec.eta_tolerance!r}, eta_max_iterations "
                    f"{spec.eta_max_iterations!r}",
                    key="eta_tolerance",
                    allowed="eta_tolerance > 0, eta_max_iterations >= 1",
                )
            declare_contract_ports(self, T, model, self.CalcMotorTorque)
            self.DeclareVectorOutputPort(
                "eta_state", BasicVector_[T](2 * model.n_measured), self.CalcEtaState
            )
            self._fast = None
            if T is float:  # compiled path (keppler.compiled), tested against the generic one
                from ej_drake.controllers.keppler.compiled import FastKeppler

                try:
                    self._fast = FastKeppler(
                        model,
                        self._KP,
                        self._damping,
                        spec.friction_compensation,
                        spec.eta_tolerance,
                        spec.eta_max_iterations,
                    )
                except TypeError:  # springs that are not cubic polynomials
                    self._fast = None
            self._tau_ext_port = None
            if spec.known_external_torque:
                self._tau_ext_port = self.DeclareVectorInputPort(
                    "external_torque_known", BasicVector_[T](2 * model.n_measured)
                )
            self._estimate_port = self._rate_port = None
            if spec.external_torque == "observer":
                self._estimate_port = self.DeclareVectorInputPort(
                    "external_torque_estimate", BasicVector_[T](model.n_measured)
                )
                self._rate_port = self.DeclareVectorInputPort(
                    "external_torque_rate_estimate", BasicVector_[T](model.n_measured)
                )
            self._cache = None

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._model, other._spec, converter=converter)

        # -- read-only views for audits and experiments ------------------------------
        @property
        def model(self):
            """The ControllerModel the law is computed with (not the simulated plant)."""
            return self._model

        @property
        def spec(self) -> KepplerPb:
            """The KepplerPb scenario entry the controller was built from."""
            return self._spec

        @property
        def KP(self) -> np.ndarray:
            """K_P of Keppler (20), (n_m, n_m), Nm/rad, symmetric positive definite
            (a read-only view)."""
            return read_only(self._KP)

        @property
        def damping(self):
            """The damping design of Keppler (19)-(20), (38)-(40): a
            :class:`~ej_drake.controllers.keppler.damping.ModalDamping` or
            :class:`~ej_drake.controllers.keppler.damping.ConstantDamping` (D and K_D in
            Nms/rad), the object :func:`keppler_torque` takes."""
            return self._damping

        @property
        def compiled(self):
            """The compiled float path (a
            :class:`~ej_drake.controllers.keppler.compiled.FastKeppler`), or None (other
            springs, other scalars)."""
            return self._fast

        def _inputs(self, context):
            x = self._measured_port.Eval(context)
            d = self._desired_port.Eval(context)
            tau_ext = None
            if self._tau_ext_port is not None:
                te = self._tau_ext_port.Eval(context)
                n = self._model.n_measured
                tau_ext = (te[:n], te[n:])
            elif self._estimate_port is not None:
                tau_ext = (self._estimate_port.Eval(context), self._rate_port.Eval(context))
            return x, d, tau_ext

        def _compute(self, context):
            x, d, tau_ext = self._inputs(context)
            s = self._spec
            return keppler_torque(
                self._model,
                self._KP,
                self._damping,
                x,
                d,
                s.friction_compensation,
                s.eta_tolerance,
                s.eta_max_iterations,
                t=context.get_time(),
                tau_ext=tau_ext,
            )

        def _compute_fast(self, context):
            """(u, eta, eta_dot) from the compiled path, or None (then the generic
            path runs and raises its descriptive error if there is one)."""
            if self._fast is None:
                return None
            x, d, tau_ext = self._inputs(context)
            te = None if tau_ext is None else np.concatenate(tau_ext)
            status, u, eta, eta_dot = self._fast(x, d, te)
            return (u, eta, eta_dot) if status == 0 else None

        def CalcMotorTorque(self, context, output):
            fast = self._compute_fast(context)
            if fast is not None:
                output.SetFromVector(fast[0])
                return
            u, _, _ = self._compute(context)
            output.SetFromVector(u)

        def CalcEtaState(self, context, output):
            fast = self._compute_fast(context)
            if fast is not None:
                output.SetFromVector(np.concatenate([fast[1], fast[2]]))
                return
            _, terms, _ = self._compute(context)
            output.SetFromVector(np.concatenate([terms.eta, terms.eta_dot]))

    return Impl


# The float class, made on first use (ej_drake.scalars).
__getattr__, __dir__ = float_classes(globals(), KepplerController=KepplerController_)


def build_keppler(spec: KepplerPb, model):
    """The Keppler controller system from its scenario entry."""
    return KepplerController_[None](model, spec)
