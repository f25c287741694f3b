"""Scalar-generic Taylor-mode NE* (float64 or object arrays, e.g. AutoDiffXd).

The recursion (all quantities in node frames, Featherstone notation)::

    v_i = X_i v_p + S_i qd_i                    velocity set 1 (from qd)
    w_i = X_i w_p + S_i x_i                     velocity set 2 (from x)
    a_i = X_i a_p + S_i y_i + 1/2 (w_i x S_i qd_i + v_i x S_i x_i),  a_0 = -g
    f_i = I_i a_i + 1/2 (v_i x* I_i w_i + w_i x* I_i v_i)
    f_p += X_i^T f_i,     tau_i = S_i^T f_i + d_i x_i + Ir_i y_i

gives NE*(q, qd, x, y) = M(q) y + C(q, qd) x + g(q) + D x with C the
Christoffel-consistent Coriolis matrix (C_ij = sum_k Gamma_ijk qd_k), hence
Mdot - 2C skew-symmetric (Giusti (3)) and C(q, qd) x = C(q, x) qd. With
x = qd, y = qdd it is the standard RNEA, ID = NE*(q, qd, qd, qdd).

Time derivatives: every quantity is a truncated Taylor series in t
(``spatial`` module); the joint transform X_i(q_i(t)) is a series through the
sin/cos recurrences, products are Cauchy products. Cost O(n K^2) for order K.
"""

from __future__ import annotations

import numpy as np

from .spatial import (
    cauchy,
    crf,
    crm,
    inertia_times,
    joint_series,
    series_xform_force_T,
    series_xform_motion,
    to_coefficients,
    to_derivatives,
    xform_force_T,
    xform_motion,
)


def _dtype(*arrays):
    return object if any(np.asarray(a).dtype == object for a in arrays) else float


def ne_star_series(tree, q, QD, X, Y, *, gravity=True, damping=True):
    """Time derivatives of NE* along a trajectory (generic scalars).

    Args:
      tree: KinematicTree.
      q: (n,) joint positions [rad | m].
      QD: (K+1, n) qd and its time derivatives qd^(0..K).
      X: (K+1, n) x and its time derivatives (same units as qd).
      Y: (K+1, n) y and its time derivatives (same units as qdd).
      gravity, damping: include g(q) and D x.

    Returns:
      (K+1, n) array: d^k/dt^k NE*(q, qd, x, y), k = 0..K [N m | N].
    """
    dt = _dtype(q, QD, X, Y)
    q = np.asarray(q, dtype=dt)
    qd = to_coefficients(np.asarray(QD, dtype=dt))
    xs = to_coefficients(np.asarray(X, dtype=dt))
    ys = to_coefficients(np.asarray(Y, dtype=dt))
    P = qd.shape[0]
    n = tree.n
    S = tree.S
    V = [None] * n
    W = [None] * n
    A = [None] * n
    F = [None] * n
    J = [None] * n
    for i in range(n):
        p = tree.parent[i]
        E, r = tree.E[i], tree.r[i]
        if p < 0:
            Vp = np.zeros((P, 6), dtype=dt)
            Wp = np.zeros((P, 6), dtype=dt)
            Ap = np.zeros((P, 6), dtype=dt)
            if gravity:
                Ap[0, 3:] = -tree.gravity_vector
        else:
            Vp, Wp, Ap = V[p], W[p], A[p]
        Ej, rj = joint_series(tree.jtype[i], q[i], qd[:, i], dt)
        J[i] = (Ej, rj)
        Si = S[i]
        sqd = qd[:, i, None] * Si  # (P, 6) series of S qd
        sx = xs[:, i, None] * Si
        V[i] = series_xform_motion(Ej, rj, xform_motion(E, r, Vp)) + sqd
        W[i] = series_xform_motion(Ej, rj, xform_motion(E, r, Wp)) + sx
        A[i] = (
            series_xform_motion(Ej, rj, xform_motion(E, r, Ap))
            + ys[:, i, None] * Si
            + 0.5 * (cauchy(crm, W[i], sqd) + cauchy(crm, V[i], sx))
        )
        m, h, Io = tree.mass[i], tree.h[i], tree.Io[i]
        IV = inertia_times(m, h, Io, V[i])
        IW = inertia_times(m, h, Io, W[i])
        F[i] = inertia_times(m, h, Io, A[i]) + 0.5 * (cauchy(crf, V[i], IW) + cauchy(crf, W[i], IV))
    tau = np.empty((P, n), dtype=dt)
    for i in reversed(range(n)):
        tau[:, i] = F[i] @ S[i] + tree.reflected_inertia[i] * ys[:, i]
        if damping:
            tau[:, i] = tau[:, i] + tree.damping[i] * xs[:, i]
        p = tree.parent[i]
        if p >= 0:
            Ej, rj = J[i]
            F[p] = F[p] + xform_force_T(tree.E[i], tree.r[i], series_xform_force_T(Ej, rj, F[i]))
    return to_derivatives(tau)


def id_series(tree, Q, *, gravity=True, damping=True):
    """Time derivatives of ID along a trajectory (generic scalars).

    Args:
      Q: (K+3, n) rows q, qd, qdd, ..., q^(K+2).

    Returns:
      (K+1, n): d^k/dt^k [M qdd + C qd + g + D qd], k = 0..K.
    """
    Q = np.asarray(Q)
    K = Q.shape[0] - 3
    return ne_star_series(
        tree, Q[0], Q[1 : K + 2], Q[1 : K + 2], Q[2 : K + 3], gravity=gravity, damping=damping
    )


def ne_star(tree, q, qd, x, y, *, gravity=True, damping=True):
    """NE*(q, qd, x, y) = M(q) y + C(q, qd) x + g(q) + D x, shape (n,)."""
    return ne_star_series(
        tree,
        q,
        np.asarray(qd)[None],
        np.asarray(x)[None],
        np.asarray(y)[None],
        gravity=gravity,
        damping=damping,
    )[0]


def mass_matrix(tree, q):
    """M(q) (n, n) from n NE* calls with unit vectors y = e_j (generic)."""
    n = tree.n
    dt = _dtype(q)
    z = np.zeros(n, dtype=dt)
    Y = np.eye(n)
    cols = [ne_star(tree, q, z, z, Y[j].astype(dt), gravity=False, damping=False) for j in range(n)]
    return np.stack(cols, axis=1)


def ldl_solve(M, b):
    """Solve M x = b for symmetric positive definite M (no pivoting, LDL^T).

    Works on float and object arrays (np.linalg does not accept AutoDiffXd).
    b may be (n,) or (n, k).
    """
    M = np.array(M)
    n = M.shape[0]
    L = np.zeros_like(M)
    d = [None] * n
    for j in range(n):
        dj = M[j, j]
        for k in range(j):
            dj = dj - L[j, k] * L[j, k] * d[k]
        d[j] = dj
        L[j, j] = 1.0
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s = s - L[i, k] * L[j, k] * d[k]
            L[i, j] = s / dj
    x = np.array(b, dtype=np.result_type(M, np.asarray(b))).copy()
    for i in range(n):
        for k in range(i):
            x[i] = x[i] - L[i, k] * x[k]
    for i in range(n):
        x[i] = x[i] / d[i]
    for i in reversed(range(n)):
        for k in range(i + 1, n):
            x[i] = x[i] - L[k, i] * x[k]
    return x
