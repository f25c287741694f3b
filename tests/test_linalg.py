"""The one eigen-solver of our own: the compiled cyclic Jacobi of Keppler's kernel.

SciPy serves expm and the generalized eigh everywhere else; ``jacobi_eigh`` stays
because it runs inside the numba hot path (modal damping, Keppler (39)-(40)). These
are property tests, independent of any other solver: the decomposition reconstructs
the matrix, the eigenvectors are orthonormal (M-orthonormal after the Cholesky
reduction), and a warm start from a near basis gives the same decomposition.
"""

import numpy as np

from ej_drake.controllers.keppler.compiled import jacobi_eigh, modal_damping_chol


def _sym(rng, n, shift=0.0):
    R = rng.standard_normal((n, n))
    return R @ R.T + shift * np.eye(n)


def test_jacobi_eigh_reconstructs_and_is_orthonormal():
    rng = np.random.default_rng(0)
    for n in (1, 2, 4, 7):
        C = _sym(rng, n) - 0.5 * n * np.eye(n)  # indefinite too
        C0 = C.copy()
        V, w = np.empty((n, n)), np.empty(n)
        jacobi_eigh(C, V, w, False)
        scale = np.max(np.abs(C))
        np.testing.assert_array_equal(C, C0, err_msg="C must not change")
        np.testing.assert_allclose(
            V @ np.diag(w) @ V.T, C, rtol=0, atol=1e-13 * scale, err_msg=f"n={n}: V W V^T"
        )
        np.testing.assert_allclose(V.T @ V, np.eye(n), rtol=0, atol=1e-14, err_msg="V^T V")
        np.testing.assert_allclose(C @ V, V * w, rtol=0, atol=1e-13 * scale, err_msg="C V = V W")


def test_jacobi_eigh_warm_start_and_repeated_eigenvalues():
    rng = np.random.default_rng(1)
    n = 5
    C = _sym(rng, n, 1.0)
    V, w = np.empty((n, n)), np.empty(n)
    jacobi_eigh(C, V, w, False)
    # a small change, warm-started from the previous eigenvectors
    C2 = C + 1e-3 * _sym(rng, n)
    V2, w2 = V.copy(), np.empty(n)
    jacobi_eigh(C2, V2, w2, True)
    np.testing.assert_allclose(V2 @ np.diag(w2) @ V2.T, C2, rtol=0, atol=1e-13 * np.max(C2))
    np.testing.assert_allclose(V2.T @ V2, np.eye(n), rtol=0, atol=1e-14)
    # repeated eigenvalues (a multiple of the identity in a rotated basis)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    C3 = Q @ np.diag([2.0, 2.0, 2.0, 5.0, 5.0]) @ Q.T
    V3, w3 = np.empty((n, n)), np.empty(n)
    jacobi_eigh(C3, V3, w3, False)
    np.testing.assert_allclose(np.sort(w3), [2, 2, 2, 5, 5], rtol=0, atol=1e-13)
    np.testing.assert_allclose(V3 @ np.diag(w3) @ V3.T, C3, rtol=0, atol=1e-13)


def test_modal_damping_chol_generalized_problem():
    """K Q = M Q diag(lam) with Q = L^-T V, Q^T M Q = I, and D = M Q diag(2 xi
    sqrt(lam)) Q^T M (Keppler (39)) from the returned V; min lambda returned."""
    rng = np.random.default_rng(2)
    n = 4
    M = _sym(rng, n, 0.5)
    K = _sym(rng, n, 50.0)
    L = np.linalg.cholesky(M)
    xi = np.array([0.3, 0.5, 0.7, 0.9])
    V, D = np.empty((n, n)), np.empty((n, n))
    lmin = modal_damping_chol(L, K, xi, V, False, D)
    Q = np.linalg.solve(L.T, V)
    lam = np.diag(Q.T @ K @ Q)
    np.testing.assert_allclose(Q.T @ M @ Q, np.eye(n), rtol=0, atol=1e-12, err_msg="Q^T M Q")
    np.testing.assert_allclose(Q.T @ K @ Q, np.diag(lam), rtol=0, atol=1e-10, err_msg="Q^T K Q")
    np.testing.assert_allclose(K @ Q, M @ Q * lam, rtol=0, atol=1e-10, err_msg="K Q = M Q L")
    assert lmin == np.min(lam) or abs(lmin - np.min(lam)) <= 1e-12 * np.max(lam)
    order = np.argsort(lam)  # xi is per mode in ascending lambda
    f = np.empty(n)
    f[order] = 2.0 * xi * np.sqrt(lam[order])
    MQ = M @ Q
    np.testing.assert_allclose(D, MQ @ np.diag(f) @ MQ.T, rtol=1e-12, atol=1e-12, err_msg="D")
