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
of the virtual motor with u_v and q_r held
(:func:`~ej_drake.controllers.giusti.compiled.virtual_motor_step`), so the law is
evaluated once per sample instead of at every integrator stage.

On floats the whole law is one compiled call (:mod:`ej_drake.controllers.giusti.compiled`);
AutoDiffXd takes the generic numpy path (``law``). Both are tested against each other.

Which signals the law reads (``measurement``, Giusti Sec. IV-C): the position error
is always the link's, e = q - q_d (the error the paper plots). On the elastic joints
the fed-back velocity (e_dot and the velocity arguments of EJNEA and NE*) is the
motor velocity theta_dot with ``measurement: motor`` (the default), the link
velocity qd with ``measurement: link``. The paper prints that its Kalman filter
reads "joint position and velocity readings from the motor"; that the controller's
velocity is the motor's too is our reading: the paper does not print it, but its
PDFC ran stably on the real arm, and a derivative gain on the link velocity acts
through an almost undamped 6000 Nm/rad spring (non-collocated feedback), which for
one joint is stable only if beta M > J K_d (motor friction beta, link inertia M,
derivative gain K_d); with theta_dot in its place K_d adds damping at the joint
mode. The rigid joints have no motor side and read their joint velocity. The
scenario builder feeds the controller's kinematic Kalman filter the same side.

qdd, q3 come from the model (Giusti (15)-(16), ``derivatives: model``: tau = K (theta
- q), tau_dot = K (theta_dot - qd), measured link q, qd) or from the
``derivative_estimate`` port (``derivatives: estimate``, e.g. the kinematic Kalman
filter). With estimates, the rows of the rigid (virtual elastic) joints come from
``virtual_derivatives``:

* ``block`` (the default): De Luca's block partition for mixed chains (Giusti's
  [35]). The rigid rows of the model, M_rr qdd_r + M_re qdd_e + n_r = tau_v, with
  the controller's own virtual spring torques tau_v = K_v (theta_v - q_r) and the
  filter's elastic rows qdd_e: qdd_r = M_rr^-1 (tau_v - n_r - M_re qdd_e), and q3_r
  from the time derivative of the same rows (tau_v_dot = K_v (theta_v_dot - qd_r),
  the filter's q3_e). Computed in O(n) by the partitioned forward series of the
  dynamics core; with exact elastic rows it equals (15)-(16).
* ``model``: every rigid row from the full (15)-(16) fed with the measured elastic
  spring torques (an instantaneous path from the spring torque into the law's
  inertia term while the elastic rows lag behind the filter; kept for study).
* ``estimate``: every row from the port.

The virtual joints are dynamic feedback inside the controller (Giusti Sec. IV-A,
following [35]); the controller sets their spring torques itself, so the paper's
reason for not using (15)-(16), noisy or biased torque readings (Sec. II-C,
IV-C), does not concern them. The controller's model has no spring damping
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
motor_torque n (Nm); giusti_terms [u; u_v] (n + n_r), with sampled virtual motors
also their next state (+ 2 n_r) (internal; cached, computed once per step).
"""

from ej_drake.controllers.giusti.config import (
    LAWS,
    MEASUREMENTS,
    VIRTUAL_DERIVATIVES,
    ClassicalId,
    FwdIdPb,
    IdPb,
    Pdfc,
    check_hurwitz,
    kg_gains,
)
from ej_drake.controllers.giusti.law import (
    GiustiController,
    GiustiController_,
    GiustiControllerContinuous_,
    build_giusti,
)
from ej_drake.controllers.giusti.storage import (
    GIUSTI_STORAGE,
    giusti_r,
    giusti_storage,
    giusti_supply_rate,
    link_acceleration_and_jerk,
)

__all__ = [
    "ClassicalId",
    "FwdIdPb",
    "GIUSTI_STORAGE",
    "GiustiController",
    "GiustiControllerContinuous_",
    "GiustiController_",
    "IdPb",
    "LAWS",
    "MEASUREMENTS",
    "Pdfc",
    "VIRTUAL_DERIVATIVES",
    "build_giusti",
    "check_hurwitz",
    "giusti_r",
    "giusti_storage",
    "giusti_supply_rate",
    "kg_gains",
    "link_acceleration_and_jerk",
]
