"""The motor side's transmission terms, each written once (generic + numba twin).

The elastic-joint model of the three papers (Keppler (1), Ott (1), Giusti (1)-(3)),
with the smoothed friction of the simulated plant:

    tau_e = psi(phi) + d_s phi_dot,   phi = theta - q        (transmitted torque)
    f(w)  = beta_v w + beta_c tanh(w / w_c)                 (motor/joint friction)

psi is the spring's torque (:class:`ej_drake.springs.Spring`; for cubic springs
:func:`ej_drake.springs.polynomial.cubic_torque`), d_s the damper in parallel with
the spring (``Elastic.spring_damping``; 0 is the papers' model), f Giusti's
friction beta_v theta_dot + beta_c sign(theta_dot) (Giusti (1)-(3), Sec. IV-B) with
the sign smoothed over the velocity scale w_c (the robot spec's
``coulomb_velocity_scale``).

Every caller uses these: the continuous plant's motor side (generic path and
numba kernel), the discrete plant's transmission forces (generic path, numba
kernel and the symbolic Coulomb system of its C++ form), the friction
compensation of the Keppler and Giusti controllers (generic and compiled) and
the momentum observer's model torque (generic and compiled). The ``_nb`` names
are the numba twins of the same source (:mod:`ej_drake.springs.twins`). Where
only the Coulomb part applies (the discrete plant, whose viscous friction is
MultibodyPlant's implicit joint damping) callers pass beta_v = 0.
"""

from __future__ import annotations

from .twins import compiled, tanh

__all__ = [
    "transmitted_torque",
    "transmitted_torque_nb",
    "smoothed_friction",
    "smoothed_friction_nb",
]


def transmitted_torque(psi, phi_dot, d_s):
    """tau_e = psi + d_s phi_dot (Nm): the spring torque psi = psi(theta - q) plus
    the parallel damper on the deflection rate phi_dot = theta_dot - q_dot
    (Keppler (1), Giusti (1) with d_s = 0). Any scalar type, elementwise."""
    return psi + d_s * phi_dot


def smoothed_friction(w, fv, fc, wc):
    """f(w) = fv w + fc tanh(w / wc) (Nm): viscous fv (Nms/rad) plus Coulomb fc (Nm)
    with the sign smoothed over wc (rad/s); Giusti's f, Sec. IV-B, with sign
    -> tanh. Any scalar type (float, AutoDiffXd, Expression, arrays), elementwise."""
    return fv * w + fc * tanh(w / wc)


transmitted_torque_nb = compiled(transmitted_torque)
smoothed_friction_nb = compiled(smoothed_friction)
