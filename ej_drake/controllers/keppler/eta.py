"""Keppler et al. (CDC 2016): the new motor coordinates eta and the terms A, a, chi, gamma.

For an all-elastic robot with one spring per joint (psi, kappa diagonal) and
the plant Keppler (1)-(2) (plus link damping D_l qd, which is moved into the
"gravity" side, h = g + D_l qd), with q~ = q - q_d(t):

    psi(eta - q~) = psi(theta - q) - g(q) - D_l qd - n(q, qd, t) + D q~dot    Keppler (7)
    n = M(q) qdd_d + C(q, qd) qd_d                                           Keppler (8)

(Keppler's printed (7) has "- n" on the right; equating (1) and (6) gives "+ n"
on the left, i.e. "- n" on the right-hand side of psi(eta - q~) as written here,
which is also the sign of the Appendix (41).) Time derivative, Keppler (9)-(12)::

    theta_dot = A eta_dot + a,  A = kappa(theta - q)^-1 kappa(eta - q~)      (12), App.
    a = qd + kappa(theta - q)^-1 gamma                                       App. (41)
    gamma = h_dot + n_dot - kappa(eta - q~) q~dot - D q~ddot                 (11)
    chi = kappa(theta - q)  (Appendix (41): kappa of the old deflection written in
          the new coordinates, psi^-1(psi(eta - q~) + g - D q~dot + n))

and a_dot, A_dot, their total time derivatives along the plant. The higher link
derivatives qdd, q3 are "calculated based on the model of the plant" (Keppler
footnote 6) with tau_ext = 0: qdd, q3 = forward_dynamics_derivatives(q, qd,
psi(theta - q), kappa (theta_dot - qd)); g + n and their first two time
derivatives are one Taylor-mode NE* call (``ne_star_derivatives`` with x = qd_d,
y = qdd_d). Every model term comes from :mod:`ej_drake.dynamics`.

eta solve: with a constant D, (7) is explicit per joint, eta = q~ + psi^-1(rhs)
(the springs' inverse). With a state-dependent D(eta, q~) (modal design,
Keppler (39)), (7) is solved by the fixed-point iteration of Keppler footnote 5,
eta_{k+1} = q~ + psi^-1(rhs(D(eta_k))), until max abs(eta_{k+1} - eta_k) <= tol
(default 1e-12 rad) within max_iter (default 50) iterations; otherwise
:class:`EtaSolveError` reports the state. The time derivatives of a
state-dependent D are not included in gamma, a_dot (a documented approximation;
Keppler Remark 1: stability for state-dependent D is only shown experimentally).

Scalars: float arrays, or object arrays of AutoDiffXd (the fixed point is
iterated on values; the returned eta is the last step evaluated in the input's
scalar type, which for a constant D is the exact AutoDiff of the explicit solve).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ej_drake.dynamics import (
    forward_dynamics_derivatives,
    ne_star_derivatives,
)

__all__ = ["EtaSolveError", "KepplerTerms", "keppler_terms", "spring_map", "values"]


class EtaSolveError(RuntimeError):
    """The fixed-point iteration for eta (Keppler (7), footnote 5) did not converge."""


def spring_map(springs, method: str, phi):
    """Apply ``Spring.<method>`` joint by joint to phi (n,), keeping the scalar type."""
    out = [getattr(s, method)(p) for s, p in zip(springs, phi)]
    return np.array(out, dtype=phi.dtype)


def values(x) -> np.ndarray:
    """Float values of a float or AutoDiffXd array."""
    x = np.asarray(x)
    if x.dtype == object:
        return np.array([float(v.value()) for v in x.ravel()]).reshape(x.shape)
    return x.astype(float)


@dataclasses.dataclass
class KepplerTerms:
    """Everything the Keppler control law (17)-(20) needs at one state (n-vectors,
    diagonal matrices as vectors; SI units)."""

    q_tilde: np.ndarray  # q - q_d (rad)
    q_tilde_dot: np.ndarray  # (rad/s)
    q_tilde_ddot: np.ndarray  # model-based (rad/s^2)
    eta: np.ndarray  # Keppler (7) (rad)
    eta_dot: np.ndarray  # Keppler (12) solved for eta_dot (rad/s)
    psi_old: np.ndarray  # psi(theta - q) (Nm)
    psi_new: np.ndarray  # psi(eta - q~) (Nm)
    chi: np.ndarray  # kappa(theta - q), Keppler (41) (Nm/rad, diagonal)
    kappa_new: np.ndarray  # kappa(eta - q~) (Nm/rad, diagonal)
    A: np.ndarray  # chi^-1 kappa(eta - q~), Keppler (12)/App. (diagonal)
    a: np.ndarray  # Keppler App. (rad/s)
    gamma: np.ndarray  # Keppler (11) (Nm/s)
    A_dot: np.ndarray  # d/dt A (1/s, diagonal)
    a_dot: np.ndarray  # d/dt a (rad/s^2), u-ddot = B a_dot, Keppler (18)
    D: np.ndarray  # link-side damping used (n, n) (Nms/rad)
    M: np.ndarray  # M(q) when computed (modal design), else None
    qdd: np.ndarray  # model-based link acceleration
    q3: np.ndarray  # model-based link jerk
    iterations: int = 0  # fixed-point iterations used


def keppler_terms(
    model,
    q,
    theta,
    qd,
    theta_dot,
    desired,
    damping,
    *,
    tol=1e-12,
    max_iter=50,
    t=None,
    tau_ext=None,
) -> KepplerTerms:
    """Keppler (7)-(13) and App. (41) at one state (see module docstring).

    Args:
        model: a :class:`ej_drake.controllers.model.ControllerModel` of an
            all-elastic robot (``tree``, ``springs``).
        q, theta, qd, theta_dot: measured link/motor positions and velocities (n,).
        desired: [q_d, qd_d, qdd_d, q3_d, q4_d], each (n,).
        damping: a link-damping design with ``link_damping(tree, q, kappa_new)``
            returning D (n, n) and ``state_dependent`` (bool); see
            :mod:`ej_drake.controllers.keppler.damping`.
        tol, max_iter: fixed-point tolerance (rad, max-norm) and iteration cap.
        t: time, only for the error message.
        tau_ext: None (footnote 6 with tau_ext = 0: the controller does not measure
            it), or (tau_ext, tau_ext_dot), each (n,), a *known* external torque
            and its rate included in the model-based qdd, q3. Audits only: the
            passivity statement Keppler (31) assumes the exact link acceleration
            and jerk (see ``KepplerPb.known_external_torque``).
    """
    obj = any(np.asarray(x).dtype == object for x in (q, theta, qd, theta_dot, *desired))
    dt = object if obj else float
    q, theta, qd, theta_dot = (np.asarray(x, dtype=dt) for x in (q, theta, qd, theta_dot))
    q_d, qd_d, qdd_d, q3_d, q4_d = (np.asarray(x, dtype=dt) for x in desired)
    tree, springs = model.tree, model.springs
    d_l = np.asarray(tree.damping, float)

    phi_old = theta - q
    psi_old = spring_map(springs, "torque", phi_old)
    chi = spring_map(springs, "stiffness", phi_old)
    dchi = spring_map(springs, "stiffness_derivative", phi_old)
    psi_old_dot = chi * (theta_dot - qd)
    # Footnote 6: qdd, q3 from the model (tau = spring torque, tau_ext = 0).
    if tau_ext is None:
        qdd, q3 = forward_dynamics_derivatives(tree, q, qd, psi_old, psi_old_dot)
    else:
        qdd, q3 = forward_dynamics_derivatives(
            tree, q, qd, psi_old + tau_ext[0], psi_old_dot + tau_ext[1]
        )
    # g + n and two time derivatives: NE*(q, qd, x = qd_d, y = qdd_d) with gravity.
    QD = np.array([qd, qdd, q3], dtype=dt)
    X = np.array([qd_d, qdd_d, q3_d], dtype=dt)
    Y = np.array([qdd_d, q3_d, q4_d], dtype=dt)
    G = ne_star_derivatives(tree, q, QD, X, Y, gravity=True, damping=False)
    h0, h1, h2 = G[0] + d_l * qd, G[1] + d_l * qdd, G[2] + d_l * q3

    qt, qt_dot = q - q_d, qd - qd_d
    qt_ddot, qt3 = qdd - qdd_d, q3 - q3_d
    base = psi_old - h0  # (7) without the damping term

    # --- eta: Keppler (7) -----------------------------------------------------
    if damping.state_dependent:
        qt_v, qtd_v, base_v = values(qt), values(qt_dot), values(base)
        q_v = values(q)
        eta_v = qt_v + np.array([s.deflection(b) for s, b in zip(springs, base_v)])
        it = 0
        converged = False
        while it < max_iter:
            it += 1
            k_new = np.array([s.stiffness(p) for s, p in zip(springs, eta_v - qt_v)])
            D_v = damping.link_damping(tree, q_v, k_new)
            rhs = base_v + D_v @ qtd_v
            eta_next = qt_v + np.array([s.deflection(r) for s, r in zip(springs, rhs)])
            step = float(np.max(np.abs(eta_next - eta_v)))
            eta_v = eta_next
            if step <= tol:
                converged = True
                break
        if not converged:
            raise EtaSolveError(
                f"Keppler eta fixed-point iteration (7) did not converge: last step {step:.3e}"
                f" rad > tol {tol:.1e} after {max_iter} iterations at t={t}, q={values(q)},"
                f" theta={values(theta)}, qd={values(qd)}, theta_dot={values(theta_dot)},"
                f" q_d={values(q_d)}"
            )
        k_new = np.array([s.stiffness(p) for s, p in zip(springs, eta_v - qt_v)])
        D = damping.link_damping(tree, q_v, k_new)
        M = getattr(damping, "last_mass_matrix", None)
    else:
        it = 0
        D = damping.link_damping(tree, None, None)
        M = None
    psi_new = base + D @ qt_dot
    eta = qt + spring_map(springs, "deflection", psi_new)
    phi_new = eta - qt
    kappa_new = spring_map(springs, "stiffness", phi_new)
    dkappa_new = spring_map(springs, "stiffness_derivative", phi_new)

    # --- Keppler (9)-(12) ------------------------------------------------------
    eta_dot = qt_dot + (psi_old_dot - h1 + D @ qt_ddot) / kappa_new
    A = kappa_new / chi
    gamma = h1 - kappa_new * qt_dot - D @ qt_ddot  # (11) (D frozen)
    a = qd + gamma / chi
    chi_dot = dchi * (theta_dot - qd)
    kappa_new_dot = dkappa_new * (eta_dot - qt_dot)
    gamma_dot = h2 - kappa_new_dot * qt_dot - kappa_new * qt_ddot - D @ qt3
    a_dot = qdd + gamma_dot / chi - gamma * chi_dot / chi**2
    A_dot = kappa_new_dot / chi - kappa_new * chi_dot / chi**2
    return KepplerTerms(
        q_tilde=qt,
        q_tilde_dot=qt_dot,
        q_tilde_ddot=qt_ddot,
        eta=eta,
        eta_dot=eta_dot,
        psi_old=psi_old,
        psi_new=psi_new,
        chi=chi,
        kappa_new=kappa_new,
        A=A,
        a=a,
        gamma=gamma,
        A_dot=A_dot,
        a_dot=a_dot,
        D=D,
        M=M,
        qdd=qdd,
        q3=q3,
        iterations=it,
    )
