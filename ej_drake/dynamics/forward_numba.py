"""Compiled (numba) mass matrix (CRBA), Cholesky solve and forward-dynamics
derivatives (Giusti (15)-(16), continued to any order the workspace holds).

Order k of the forward problem: with q^(k+2) unknown, the k-th time derivative
of ID is M(q) q^(k+2) + r_k(q, ..., q^(k+1)); ``rnea_numba._pass`` computes
r_k (coefficient k with the unknown set to 0), one Cholesky solve gives
q^(k+2) = M^-1 (tau^(k) - r_k), and a second pass at coefficient k stores the
intermediates with the solved value for the next order.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .rnea_numba import _FACT, _INV_FACT, _QD, _XS, _YS, _pass


@njit(cache=True)
def _node_xform(fd, i, jt, qi, X):
    """6x6 Pluecker motion transform parent -> node i at position qi.

    X = X_J(qi) X_tree: E = E_J E_t, r = r_t + E_t^T r_J; X = [[E, 0], [-E [r]x, E]].
    """
    if jt == 0:
        c = np.cos(qi)
        s = np.sin(qi)
        rz = 0.0
    else:
        c = 1.0
        s = 0.0
        rz = qi
    r0 = fd[i, 9] + fd[i, 6] * rz
    r1 = fd[i, 10] + fd[i, 7] * rz
    r2 = fd[i, 11] + fd[i, 8] * rz
    for b in range(3):
        e0 = c * fd[i, b] + s * fd[i, 3 + b]  # (E_J E_t)[0, b]
        e1 = -s * fd[i, b] + c * fd[i, 3 + b]
        e2 = fd[i, 6 + b]
        X[0, b] = e0
        X[1, b] = e1
        X[2, b] = e2
        X[3 + 0, 3 + b] = e0
        X[3 + 1, 3 + b] = e1
        X[3 + 2, 3 + b] = e2
        X[b, 3] = 0.0
        X[b, 4] = 0.0
        X[b, 5] = 0.0
    # lower-left block: -E [r]x, row a: -(e_a x-product with r) = -(r x^T e_a)^T
    for a in range(3):
        e0, e1, e2 = X[a, 0], X[a, 1], X[a, 2]
        X[a + 3, 0] = -(e1 * r2 - e2 * r1)
        X[a + 3, 1] = -(e2 * r0 - e0 * r2)
        X[a + 3, 2] = -(e0 * r1 - e1 * r0)


@njit(cache=True)
def _spatial_inertia(fd, i, I6):
    """6x6 spatial inertia of node i about its origin ([w; v] ordering):
    [[Io, [h]x], [[h]x^T, m 1]]."""
    m = fd[i, 12]
    hx, hy, hz = fd[i, 13], fd[i, 14], fd[i, 15]
    I6[0, 0] = fd[i, 16]
    I6[1, 1] = fd[i, 17]
    I6[2, 2] = fd[i, 18]
    I6[0, 1] = I6[1, 0] = fd[i, 19]
    I6[0, 2] = I6[2, 0] = fd[i, 20]
    I6[1, 2] = I6[2, 1] = fd[i, 21]
    for a in range(3):
        for b in range(3):
            I6[a + 3, b + 3] = m if a == b else 0.0
    for a in range(3):
        I6[a, a + 3] = 0.0
        I6[a + 3, a] = 0.0
    I6[0, 4] = I6[4, 0] = -hz
    I6[0, 5] = I6[5, 0] = hy
    I6[1, 3] = I6[3, 1] = hz
    I6[1, 5] = I6[5, 1] = -hx
    I6[2, 3] = I6[3, 2] = -hy
    I6[2, 4] = I6[4, 2] = hx


@njit(cache=True)
def _add_congruence(X, I6, T, out):
    """out += X^T I6 X (6x6), T scratch. (A closed form, m' = m, h' = E^T h + m r,
    Ibar' = E^T Ibar E - [r]x[g]x - [g]x[r]x - m [r]x[r]x, takes about 80
    multiplications instead of 432 (forward dynamics of the 7-DoF arm 3.4 -> 2.5 us)
    but rounds differently, which moved the claim giusti.exact_convergence from
    4.798e-8 to 6.276e-8 rad (the error-controlled integrator's floor); the
    claims' values are kept, so the two 6x6 products stay.)"""
    for a in range(6):
        for b in range(6):
            acc = 0.0
            for c in range(6):
                acc += I6[a, c] * X[c, b]
            T[a, b] = acc
    for a in range(6):
        for b in range(6):
            acc = 0.0
            for c in range(6):
                acc += X[c, a] * T[c, b]
            out[a, b] += acc


@njit(cache=True)
def crba(idata, fd, q, Xm, Ic, M):
    """Mass matrix M(q) (n, n), reflected inertias on the diagonal (CRBA)."""
    n = idata.shape[0]
    T6 = np.empty((6, 6))
    for i in range(n):
        for j in range(n):
            M[i, j] = 0.0
    for i in range(n):
        _node_xform(fd, i, idata[i, 1], q[i], Xm[i])
        _spatial_inertia(fd, i, Ic[i])
    for i in range(n - 1, -1, -1):
        p = idata[i, 0]
        if p >= 0:
            _add_congruence(Xm[i], Ic[i], T6, Ic[p])
    F = np.empty(6)
    G = np.empty(6)
    for i in range(n):
        si = 2 if idata[i, 1] == 0 else 5
        for a in range(6):
            F[a] = Ic[i, a, si]
        M[i, i] = F[si] + fd[i, 23]
        j = i
        while idata[j, 0] >= 0:
            for a in range(6):
                acc = 0.0
                for b in range(6):
                    acc += Xm[j, b, a] * F[b]
                G[a] = acc
            for a in range(6):
                F[a] = G[a]
            j = idata[j, 0]
            sj = 2 if idata[j, 1] == 0 else 5
            M[i, j] = F[sj]
            M[j, i] = F[sj]


@njit(cache=True)
def crba_block(idata, fd, q, Xm, Ic, rows, Muu):
    """The block M[rows][:, rows] of the mass matrix (CRBA restricted to the subtrees
    of ``rows``): composite inertias only where a node or one of its ancestors is in
    ``rows``, forces propagated only within that set. For rigid joints near the
    leaves (a wrist) this is a fraction of :func:`crba`."""
    n = idata.shape[0]
    nu = rows.shape[0]
    for a in range(nu):
        for b in range(nu):
            Muu[a, b] = 0.0  # pairs on separate branches stay 0
    pos = np.full(n, -1, np.int64)
    for a in range(nu):
        pos[rows[a]] = a
    need = np.zeros(n, np.bool_)
    for i in range(n):  # parents come first (topological order)
        p = idata[i, 0]
        need[i] = pos[i] >= 0 or (p >= 0 and need[p])
    T6 = np.empty((6, 6))
    for i in range(n):
        if need[i]:
            _node_xform(fd, i, idata[i, 1], q[i], Xm[i])
            _spatial_inertia(fd, i, Ic[i])
    for i in range(n - 1, -1, -1):
        p = idata[i, 0]
        if need[i] and p >= 0 and need[p]:
            _add_congruence(Xm[i], Ic[i], T6, Ic[p])
    F = np.empty(6)
    G = np.empty(6)
    for a in range(nu):
        i = rows[a]
        si = 2 if idata[i, 1] == 0 else 5
        for b in range(6):
            F[b] = Ic[i, b, si]
        Muu[a, a] = F[si] + fd[i, 23]
        j = i
        while idata[j, 0] >= 0 and need[idata[j, 0]]:
            for c in range(6):
                acc = 0.0
                for b in range(6):
                    acc += Xm[j, b, c] * F[b]
                G[c] = acc
            for c in range(6):
                F[c] = G[c]
            j = idata[j, 0]
            if pos[j] >= 0:
                sj = 2 if idata[j, 1] == 0 else 5
                Muu[a, pos[j]] = F[sj]
                Muu[pos[j], a] = F[sj]


@njit(cache=True)
def cholesky(M, L):
    """Lower Cholesky factor L of SPD M (L L^T = M)."""
    n = M.shape[0]
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            t = M[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
        for i in range(j):
            L[i, j] = 0.0


@njit(cache=True)
def chol_solve(L, b, x):
    """x = (L L^T)^-1 b."""
    n = L.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@njit(cache=True)
def mass_matrix(idata, fd, q, Xm, Ic, M):
    """M(q) into M (n, n)."""
    crba(idata, fd, q, Xm, Ic, M)


@njit(cache=True)
def forward_series(idata, fd, g, work, sw, Xm, Ic, Mm, Lm, tauc, q, qd, TAU, grav, damp, out):
    """Forward-dynamics derivatives: out[k] = q^(k+2), k = 0..K.

    TAU (K+1, n): joint torque and its time derivatives tau^(k) (all
    generalized forces acting besides gravity/damping, which the flags add).
    """
    n = idata.shape[0]
    P = TAU.shape[0]
    crba(idata, fd, q, Xm, Ic, Mm)
    cholesky(Mm, Lm)
    rhs = np.empty(n)
    for i in range(n):
        sw[_QD, 0, i] = qd[i]
    for k in range(P):
        for i in range(n):
            sw[_XS, k, i] = sw[_QD, k, i]
            sw[_YS, k, i] = 0.0
        _pass(k, idata, fd, g, work, sw, q, True, grav, damp, tauc)
        for i in range(n):
            rhs[i] = TAU[k, i] - _FACT[k] * tauc[k, i]
        chol_solve(Lm, rhs, out[k])
        if k + 1 < P:
            for i in range(n):
                sw[_YS, k, i] = out[k, i] * _INV_FACT[k]
                sw[_QD, k + 1, i] = out[k, i] * _INV_FACT[k + 1]
            _pass(k, idata, fd, g, work, sw, q, True, grav, damp, tauc)


@njit(cache=True)
def forward_series_partitioned(
    idata,
    fd,
    g,
    work,
    sw,
    Xm,
    Ic,
    Mm,
    Muu,
    Luu,
    rhs,
    tauc,
    q,
    qd,
    known,
    KNOWN,
    unknown,
    TAU_U,
    grav,
    damp,
    out,
):
    """Block-partitioned forward-dynamics derivatives (De Luca's mixed chains):
    rows ``known`` of q^(k+2) are given (KNOWN (P, n_k)); rows ``unknown`` solve
    the same rows of M q^(k+2) + r_k = tau^(k) with tau^(k) = TAU_U (P, n_u):
    x_u = M_uu^-1 (tau_u^(k) - r_k,u) with r_k the k-th derivative of ID with
    the unknown rows of q^(k+2) at 0. ``out`` (P, n) gets every row.
    Scratch: Mm (n, n, unused), Muu and Luu (n_u, n_u), rhs (n_u,)."""
    n = idata.shape[0]
    P = TAU_U.shape[0]
    nk = known.shape[0]
    nu = unknown.shape[0]
    crba_block(idata, fd, q, Xm, Ic, unknown, Muu)
    cholesky(Muu, Luu)
    for i in range(n):
        sw[_QD, 0, i] = qd[i]
    for k in range(P):
        for i in range(n):
            sw[_XS, k, i] = sw[_QD, k, i]
            sw[_YS, k, i] = 0.0
        for a in range(nk):
            sw[_YS, k, known[a]] = KNOWN[k, a] * _INV_FACT[k]
        _pass(k, idata, fd, g, work, sw, q, True, grav, damp, tauc)
        for a in range(nu):
            rhs[a] = TAU_U[k, a] - _FACT[k] * tauc[k, unknown[a]]
        for a in range(nk):
            out[k, known[a]] = KNOWN[k, a]
        for a in range(nu):  # forward substitution, then back, into out's rows
            s = rhs[a]
            for b in range(a):
                s -= Luu[a, b] * rhs[b]
            rhs[a] = s / Luu[a, a]
        for a in range(nu - 1, -1, -1):
            s = rhs[a]
            for b in range(a + 1, nu):
                s -= Luu[b, a] * rhs[b]
            rhs[a] = s / Luu[a, a]
        for a in range(nu):
            out[k, unknown[a]] = rhs[a]
        if k + 1 < P:
            for i in range(n):
                sw[_YS, k, i] = out[k, i] * _INV_FACT[k]
                sw[_QD, k + 1, i] = out[k, i] * _INV_FACT[k + 1]
            _pass(k, idata, fd, g, work, sw, q, True, grav, damp, tauc)
