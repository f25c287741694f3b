"""The numpy-only linear-algebra helpers against closed forms."""

import numpy as np

from ej_drake.linalg import expm, generalized_eigh


def test_expm_rotation_and_nilpotent_chain():
    w, t = 7.0, 0.9
    R = expm(np.array([[0.0, w], [-w, 0.0]]) * t)
    expected = np.array([[np.cos(w * t), np.sin(w * t)], [-np.sin(w * t), np.cos(w * t)]])
    np.testing.assert_allclose(R, expected, rtol=0, atol=1e-13, err_msg="rotation")
    A = np.diag(np.ones(3), 1)  # 4-state chain of integrators
    T = 0.37
    E = expm(A * T)
    chain = np.array([[1, T, T**2 / 2, T**3 / 6], [0, 1, T, T**2 / 2], [0, 0, 1, T], [0, 0, 0, 1]])
    np.testing.assert_allclose(E, chain, rtol=0, atol=1e-14, err_msg="chain")
    big = np.array([[-300.0, 20.0], [5.0, -2.0]])
    lam, V = np.linalg.eig(big)
    ref = (V @ np.diag(np.exp(lam * 0.01)) @ np.linalg.inv(V)).real
    np.testing.assert_allclose(expm(big * 0.01), ref, rtol=1e-12, atol=1e-14, err_msg="scaled")


def test_generalized_eigh():
    rng = np.random.default_rng(0)
    R = rng.standard_normal((5, 5))
    M = R @ R.T + np.eye(5)
    K = np.diag(rng.uniform(1, 10, 5))
    lam, V = generalized_eigh(K, M)
    np.testing.assert_allclose(K @ V, M @ V @ np.diag(lam), atol=1e-10, err_msg="K V = M V L")
    np.testing.assert_allclose(V.T @ M @ V, np.eye(5), atol=1e-12, err_msg="V^T M V = I")
    assert np.all(np.diff(lam) >= 0), lam
