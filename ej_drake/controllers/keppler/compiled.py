"""Compiled (numba) float path of Keppler's control law (17)-(20), same maths as
:func:`ej_drake.controllers.keppler.eta.keppler_terms` and
:func:`ej_drake.controllers.keppler.law.keppler_torque` (tested against them).

Used by :class:`ej_drake.controllers.keppler.law.KepplerController` for float
scalars when every spring is a cubic polynomial (``cubic_coefficients()``: the
shipped Linear, Cubic, FSJ springs and their ``scaled`` copies); AutoDiffXd and
other springs take the generic path. One call does, in one compiled kernel:

* the model-based qdd, q3 (footnote 6) with the dynamics core's compiled
  forward-series kernel, which also leaves M(q) and its Cholesky factor L;
* g + n and two time derivatives with the compiled NE* series kernel;
* the eta fixed point (7) (footnote 5) with the modal D (39): the generalized
  eigenproblem kappa v = lambda M v is reduced once per step with the Cholesky
  factor (C = L^-1 kappa L^-T, D = L V diag(2 xi sqrt(lambda)) V^T L^T, which is
  Q^-T diag(.) Q^-1 with Q = L^-T V, Q^T M Q = I) and solved by cyclic Jacobi
  rotations, warm-started from the previous iterate's eigenvectors (C changes
  little between fixed-point iterations, so one or two sweeps suffice). The
  iteration, its start (D = 0), its tolerance and cap are those of the generic
  path, so both give the same eta to the tolerance;
* K_D (40) the same way (M_eta = A^T B A is diagonal) and the torque.

psi, kappa, dkappa/dphi, psi^-1 and the friction compensation are the compiled
twins of the springs' own functions (:mod:`ej_drake.springs.polynomial`,
:mod:`ej_drake.springs.motor_side`). The eigen-solver :func:`jacobi_eigh` is our own
because it runs inside this kernel (a warm-started Jacobi sweep per fixed-point
iteration, no call back to Python or LAPACK); the generic path uses SciPy's.

Not thread safe (the tree's scratch arrays; one controller per thread).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ej_drake.dynamics.forward_numba import forward_series
from ej_drake.dynamics.rnea_numba import nestar_series
from ej_drake.springs.motor_side import smoothed_friction_nb
from ej_drake.springs.polynomial import (
    cubic_deflection_nb,
    cubic_stiffness_derivative_nb,
    cubic_stiffness_nb,
    cubic_torque_nb,
)

__all__ = ["FastKeppler", "jacobi_eigh", "modal_damping_chol"]

_EPS = 2.220446049250313e-16


@njit(cache=True)
def jacobi_eigh(C, V, w, warm):
    """Eigen-decomposition C = V diag(w) V^T of symmetric C (n, n) by cyclic Jacobi.

    warm: start from the orthogonal V given (else the identity). C is not changed.
    Compiled and our own (not SciPy's ``eigh``) because it sits in the numba hot
    path of :func:`keppler_kernel` (modal damping (39)-(40), once per fixed-point
    iteration, warm-started from the previous iterate's eigenvectors).
    """
    n = C.shape[0]
    A = np.empty((n, n))
    if warm:
        T = np.empty((n, n))
        for i in range(n):
            for j in range(n):
                s = 0.0
                for k in range(n):
                    s += C[i, k] * V[k, j]
                T[i, j] = s
        for i in range(n):
            for j in range(n):
                s = 0.0
                for k in range(n):
                    s += V[k, i] * T[k, j]
                A[i, j] = s
    else:
        for i in range(n):
            for j in range(n):
                A[i, j] = C[i, j]
                V[i, j] = 1.0 if i == j else 0.0
    for _sweep in range(30):
        off = 0.0
        diag = 0.0
        for i in range(n):
            diag += A[i, i] * A[i, i]
            for j in range(i + 1, n):
                off += A[i, j] * A[i, j]
        if off <= (_EPS * _EPS) * 1e-2 * diag:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = A[p, q]
                if apq == 0.0:
                    continue
                theta = (A[q, q] - A[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):
                    akp = A[k, p]
                    akq = A[k, q]
                    A[k, p] = c * akp - s * akq
                    A[k, q] = s * akp + c * akq
                for k in range(n):
                    apk = A[p, k]
                    aqk = A[q, k]
                    A[p, k] = c * apk - s * aqk
                    A[q, k] = s * apk + c * aqk
                for k in range(n):
                    vkp = V[k, p]
                    vkq = V[k, q]
                    V[k, p] = c * vkp - s * vkq
                    V[k, q] = s * vkp + c * vkq
    for i in range(n):
        w[i] = A[i, i]


@njit(cache=True)
def modal_damping_chol(L, K, xi, V, warm, D):
    """D = L V diag(2 xi_i sqrt(lambda_i)) V^T L^T for K v = lambda M v, M = L L^T
    (Keppler (39)); xi per mode in ascending lambda. Returns min lambda (<= 0: K not
    positive definite, D not valid). V: eigenvector workspace (warm start)."""
    n = L.shape[0]
    # W = L^-1 K L^-T by two triangular solves.
    X = np.empty((n, n))
    for j in range(n):  # X = L^-1 K (column j)
        for i in range(n):
            s = K[i, j]
            for k in range(i):
                s -= L[i, k] * X[k, j]
            X[i, j] = s / L[i, i]
    C = np.empty((n, n))
    for j in range(n):  # C^T = L^-1 X^T, C symmetric
        for i in range(n):
            s = X[j, i]
            for k in range(i):
                s -= L[i, k] * C[k, j]
            C[i, j] = s / L[i, i]
    for i in range(n):
        for j in range(i + 1, n):
            m = 0.5 * (C[i, j] + C[j, i])
            C[i, j] = m
            C[j, i] = m
    w = np.empty(n)
    jacobi_eigh(C, V, w, warm)
    order = np.argsort(w)
    f = np.empty(n)
    lmin = w[order[0]]
    for r in range(n):
        i = order[r]
        lam = w[i] if w[i] > 0.0 else 0.0
        f[i] = 2.0 * xi[r] * np.sqrt(lam)
    LV = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(i + 1):
                s += L[i, k] * V[k, j]
            LV[i, j] = s
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += LV[i, k] * f[k] * LV[j, k]
            D[i, j] = s
    return lmin


@njit(cache=True)
def keppler_kernel(
    idata,
    fd,
    g,
    work,
    sw,
    Xm,
    Ic,
    Mm,
    Lm,
    tauc,
    k1,
    k3,
    d_l,
    B,
    fv,
    fc,
    wc,
    fric,
    KP,
    modal,
    Dc,
    KDc,
    xi_d,
    xi_kd,
    tol,
    max_iter,
    x,
    des,
    tau_ext,
    u,
    eta_out,
    etad_out,
):
    """Keppler (7)-(20), float. Returns (status, iterations): status 0 ok, 1 the eta
    fixed point did not converge, 2 a spring has no inverse, 3 D or K_D not PD."""
    n = k1.shape[0]
    q = x[0:n]
    theta = x[n : 2 * n]
    qd = x[2 * n : 3 * n]
    thd = x[3 * n : 4 * n]
    q_d = des[0:n]
    qd_d = des[n : 2 * n]
    qdd_d = des[2 * n : 3 * n]
    q3_d = des[3 * n : 4 * n]
    q4_d = des[4 * n : 5 * n]
    phi_old = theta - q
    psi_old = cubic_torque_nb(phi_old, k1, k3)
    chi = cubic_stiffness_nb(phi_old, k1, k3)
    dchi = cubic_stiffness_derivative_nb(phi_old, k1, k3)
    psi_old_dot = chi * (thd - qd)
    TAU = np.empty((2, n))
    for i in range(n):
        TAU[0, i] = psi_old[i] + tau_ext[i]
        TAU[1, i] = psi_old_dot[i] + tau_ext[n + i]
    FO = np.empty((2, n))
    forward_series(idata, fd, g, work, sw, Xm, Ic, Mm, Lm, tauc, q, qd, TAU, True, True, FO)
    qdd = FO[0].copy()
    q3 = FO[1].copy()
    QD = np.empty((3, n))
    X = np.empty((3, n))
    Y = np.empty((3, n))
    for i in range(n):
        QD[0, i] = qd[i]
        QD[1, i] = qdd[i]
        QD[2, i] = q3[i]
        X[0, i] = qd_d[i]
        X[1, i] = qdd_d[i]
        X[2, i] = q3_d[i]
        Y[0, i] = qdd_d[i]
        Y[1, i] = q3_d[i]
        Y[2, i] = q4_d[i]
    G = np.empty((3, n))
    nestar_series(idata, fd, g, work, sw, q, QD, X, Y, False, True, False, G)
    h0 = G[0] + d_l * qd
    h1 = G[1] + d_l * qdd
    h2 = G[2] + d_l * q3
    qt = q - q_d
    qt_dot = qd - qd_d
    qt_ddot = qdd - qdd_d
    qt3 = q3 - q3_d
    base = psi_old - h0
    L = Lm.copy()  # Cholesky factor of M(q) left by forward_series
    D = np.empty((n, n))
    V = np.empty((n, n))
    Kd = np.zeros((n, n))
    status = 0
    it = 0
    if modal:
        eta = np.empty(n)
        for i in range(n):
            eta[i] = qt[i] + cubic_deflection_nb(base[i], k1[i], k3[i])
        converged = False
        warm = False
        while it < max_iter:
            it += 1
            for i in range(n):
                p = eta[i] - qt[i]
                Kd[i, i] = cubic_stiffness_nb(p, k1[i], k3[i])
            if modal_damping_chol(L, Kd, xi_d, V, warm, D) <= 0.0:
                return 3, it
            warm = True
            step = 0.0
            for i in range(n):
                r = base[i]
                for j in range(n):
                    r += D[i, j] * qt_dot[j]
                e = qt[i] + cubic_deflection_nb(r, k1[i], k3[i])
                d = abs(e - eta[i])
                if d > step or d != d:
                    step = d
                eta[i] = e
            if step <= tol:
                converged = True
                break
        if not converged:
            status = 1
        for i in range(n):
            p = eta[i] - qt[i]
            Kd[i, i] = cubic_stiffness_nb(p, k1[i], k3[i])
        # bool(): a run-time flag, so that numba compiles one modal_damping_chol (and
        # jacobi_eigh) for the three calls, not one per literal (4.6 s of a cold start)
        if modal_damping_chol(L, Kd, xi_d, V, bool(True), D) <= 0.0:  # noqa: UP018
            return 3, it
    else:
        for i in range(n):
            for j in range(n):
                D[i, j] = Dc[i, j]
    psi_new = base + D @ qt_dot
    eta = np.empty(n)
    for i in range(n):
        eta[i] = qt[i] + cubic_deflection_nb(psi_new[i], k1[i], k3[i])
        if eta[i] != eta[i]:
            return 2, it
    phi_new = eta - qt
    kappa_new = cubic_stiffness_nb(phi_new, k1, k3)
    dkappa_new = cubic_stiffness_derivative_nb(phi_new, k1, k3)
    eta_dot = qt_dot + (psi_old_dot - h1 + D @ qt_ddot) / kappa_new
    A = kappa_new / chi
    gamma = h1 - kappa_new * qt_dot - D @ qt_ddot
    chi_dot = dchi * (thd - qd)
    kappa_new_dot = dkappa_new * (eta_dot - qt_dot)
    gamma_dot = h2 - kappa_new_dot * qt_dot - kappa_new * qt_ddot - D @ qt3
    a_dot = qdd + gamma_dot / chi - gamma * chi_dot / (chi * chi)
    KD = np.empty((n, n))
    if modal:
        Lm_eta = np.zeros((n, n))
        Ke = KP.copy()
        for i in range(n):
            Lm_eta[i, i] = np.sqrt(B[i]) * abs(A[i])
            Ke[i, i] += kappa_new[i]
        Ve = np.empty((n, n))
        # bool(): as above (noqa: the literal would compile a version of its own)
        if modal_damping_chol(Lm_eta, Ke, xi_kd, Ve, bool(False), KD) <= 0.0:  # noqa: UP018
            return 3, it
    else:
        for i in range(n):
            for j in range(n):
                KD[i, j] = KDc[i, j]
    pd = KD @ eta_dot + KP @ eta
    for i in range(n):
        u[i] = B[i] * a_dot[i] + psi_old[i] - psi_new[i] / A[i] - pd[i] / A[i]
        if fric:
            u[i] += smoothed_friction_nb(thd[i], fv[i], fc[i], wc)
        eta_out[i] = eta[i]
        etad_out[i] = eta_dot[i]
    return status, it


class FastKeppler:
    """The compiled float path for one controller (model, K_P, damping design)."""

    def __init__(self, model, KP, damping, friction_compensation, tol, max_iter):
        from ej_drake.controllers.keppler.damping import ModalDamping

        coeffs = [
            s.cubic_coefficients() if hasattr(s, "cubic_coefficients") else None
            for s in model.springs
        ]
        if any(c is None for c in coeffs):
            raise TypeError("FastKeppler needs cubic-polynomial springs")
        n = model.n_measured
        self.n = n
        self.tree = model.tree
        self.k1 = np.array([c[0] for c in coeffs], float)
        self.k3 = np.array([c[1] for c in coeffs], float)
        self.d_l = np.ascontiguousarray(model.tree.damping, dtype=float)
        self.B = np.ascontiguousarray(model.motor_inertia, dtype=float)
        self.fv = np.ascontiguousarray(model.motor_viscous, dtype=float)
        self.fc = np.ascontiguousarray(model.motor_coulomb, dtype=float)
        self.wc = float(model.coulomb_velocity_scale)
        self.fric = bool(friction_compensation)
        self.KP = np.ascontiguousarray(KP, dtype=float)
        self.modal = isinstance(damping, ModalDamping)
        if self.modal:
            self.xi_d = np.ascontiguousarray(np.broadcast_to(damping.xi_d, (n,)), dtype=float)
            self.xi_kd = np.ascontiguousarray(np.broadcast_to(damping.xi_kd, (n,)), dtype=float)
            self.Dc = np.zeros((n, n))
            self.KDc = np.zeros((n, n))
        else:
            self.xi_d = np.zeros(n)
            self.xi_kd = np.zeros(n)
            self.Dc = np.ascontiguousarray(damping.link_damping(None, None, None), dtype=float)
            self.KDc = np.ascontiguousarray(
                damping.motor_damping(None, None, None, KP), dtype=float
            )
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self._zero = np.zeros(2 * n)
        self.u = np.empty(n)
        self.eta = np.empty(n)
        self.eta_dot = np.empty(n)
        self.iterations = 0

    def kernel_args(self) -> tuple:
        """The arguments of :func:`keppler_kernel` before (x, des, tau_ext, u, eta_out,
        etad_out), for a caller that runs the kernel itself (the fused stack)."""
        t = self.tree
        tree = (t.idata, t.fdata, t.gravity_vector, t.work, t.sw, t.xm, t.ic, t.mm, t.lm, t.tauc)
        return (
            tree
            + (self.k1, self.k3, self.d_l, self.B, self.fv, self.fc, self.wc, self.fric)
            + (
                self.KP,
                self.modal,
                self.Dc,
                self.KDc,
                self.xi_d,
                self.xi_kd,
                self.tol,
                self.max_iter,
            )
        )

    def __call__(self, x, desired, tau_ext=None):
        """(status, u, eta, eta_dot); status != 0: use the generic path (it raises the
        descriptive error)."""
        te = self._zero if tau_ext is None else np.ascontiguousarray(tau_ext, dtype=float)
        status, it = keppler_kernel(
            *self.kernel_args(),
            np.ascontiguousarray(x, dtype=float),
            np.ascontiguousarray(desired, dtype=float),
            te,
            self.u,
            self.eta,
            self.eta_dot,
        )
        self.iterations = it
        return status, self.u, self.eta, self.eta_dot
