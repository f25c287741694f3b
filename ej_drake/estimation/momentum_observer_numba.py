"""Compiled (numba) float path of the momentum observer: the same maths as
:func:`ej_drake.estimation.momentum_observer.momentum_and_beta`,
:func:`~ej_drake.estimation.momentum_observer.transmitted_torque` and
:func:`~ej_drake.estimation.momentum_observer.residual_step` (tested against
them), one kernel call per evaluation instead of several numpy and dynamics-core
calls. Used for float scalars when every spring is a cubic polynomial (all
shipped ones) or tau_J comes from a torque sensor. tau_J from the model is the
compiled twins of :func:`ej_drake.springs.polynomial.cubic_torque` and
:func:`ej_drake.springs.motor_side.transmitted_torque`.

Not thread safe (the tree's scratch arrays; one observer per thread).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ej_drake.dynamics.rnea_numba import nestar0, nestar_series
from ej_drake.springs.motor_side import transmitted_torque_nb
from ej_drake.springs.polynomial import cubic_torque_nb

__all__ = ["observer_terms", "momentum", "sampled_residual"]


@njit(cache=True)
def momentum(idata, fd, g, work, sw, x, out):
    """p = M(q) qd (n,) into out from measured_state x [q; theta; qd; theta_dot]."""
    n = out.shape[0]
    q = x[0:n].copy()
    qd = x[2 * n : 3 * n].copy()
    z = np.zeros(n)
    P = np.empty((1, n))
    nestar0(idata, fd, g, work, sw, q, z, z, qd, False, False, P)
    for i in range(n):
        out[i] = P[0, i]


@njit(cache=True)
def observer_terms(idata, fd, g, work, sw, k1, k3, d_s, x, tau_sensor, use_sensor, out):
    """out (2, n) = [p; beta] at measured_state x: p = M qd, beta = tau_J + C^T qd - g
    - D qd; tau_J = tau_sensor if use_sensor else k1 phi + k3 phi^3 + d_s phi_dot."""
    n = out.shape[1]
    q = x[0:n].copy()
    qd = x[2 * n : 3 * n].copy()
    QD = np.zeros((2, n))
    X = np.zeros((2, n))
    Y = np.zeros((2, n))
    for i in range(n):
        QD[0, i] = qd[i]
        X[1, i] = -qd[i]
        Y[0, i] = qd[i]
    S = np.empty((2, n))
    nestar_series(idata, fd, g, work, sw, q, QD, X, Y, False, False, True, S)
    z = np.zeros(n)
    G = np.empty((1, n))
    nestar0(idata, fd, g, work, sw, q, z, z, z, True, False, G)
    for i in range(n):
        if use_sensor:
            tau = tau_sensor[i]
        else:
            phi = x[n + i] - x[i]
            psi = cubic_torque_nb(phi, k1[i], k3[i])
            tau = transmitted_torque_nb(psi, x[3 * n + i] - x[2 * n + i], d_s[i])
        out[0, i] = S[0, i]
        out[1, i] = tau + S[1, i] - G[0, i]


@njit(cache=True)
def sampled_residual(r, p0, beta0, terms, K, dt, out):
    """The sampled residual after dt (>= 0) from the stored sample (r, p0, beta0) with
    terms = [p; beta] now (``residual_step``), into out (n,)."""
    n = out.shape[0]
    for i in range(n):
        if dt <= 0.0:
            out[i] = r[i]
            continue
        a = np.exp(-K[i] * dt)
        gain = -np.expm1(-K[i] * dt) / dt
        out[i] = (
            a * r[i] + gain * (terms[0, i] - p0[i]) - (1.0 - a) * 0.5 * (beta0[i] + terms[1, i])
        )
