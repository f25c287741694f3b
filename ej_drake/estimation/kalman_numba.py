"""Compiled step of the discrete kinematic Kalman filter + low-pass (numba).

The filter of :mod:`ej_drake.estimation.kalman` is one discrete Drake
``LinearSystem`` z' = A z + B y, estimate = C z (+ D y, D = 0). For a compiled
control step (the fused stack, :mod:`ej_drake.scenario.fused_stack`)
:func:`linear_tables` takes the nonzero entries of *that system's* matrices
(compressed rows of [A | B] and of C; nothing is recomputed), and
:func:`linear_step_nb` does, at a sample t_k, what the LinearSystem does there:
the estimate from the state z_k before the update, then z_{k+1}, with Eigen's
order of the additions for these sizes (each product's row summed column after
column from 0, the zero entries adding nothing; then (A z) + (B y)), so that the
two agree to the last bits (tests/test_fused_stack.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["linear_tables", "linear_step_nb", "empty_tables"]


def _csr(M):
    rows, cols = np.nonzero(M)
    ptr = np.zeros(M.shape[0] + 1, np.int64)
    np.add.at(ptr, rows + 1, 1)
    return np.cumsum(ptr).astype(np.int64), cols.astype(np.int64), M[rows, cols].astype(float)


def linear_tables(system):
    """(ptr, col, val) of [A | B] and of C of a discrete LinearSystem with D = 0:
    (AB_ptr, AB_col, AB_val, C_ptr, C_col, C_val), int64 / float64 arrays."""
    D = np.asarray(system.D())
    if np.any(D != 0):
        raise ValueError("linear_tables: the system has a feedthrough D != 0")
    AB = np.hstack([np.asarray(system.A()), np.asarray(system.B())])
    return (*_csr(AB), *_csr(np.asarray(system.C())))


def empty_tables(n_out: int):
    """Tables of a system without state whose output (``n_out``) is zero."""
    ptr = np.zeros(1, np.int64)
    return (
        ptr,
        np.zeros(0, np.int64),
        np.zeros(0),
        np.zeros(n_out + 1, np.int64),
        ptr[:0],
        np.zeros(0),
    )


@njit(cache=True)
def linear_step_nb(ab_ptr, ab_col, ab_val, c_ptr, c_col, c_val, z, y, est, z_next):
    """est = C z and z_next = A z + B y (``z_next`` must not be ``z``); the columns of
    [A | B] past z's size index y."""
    nz = z.shape[0]
    for i in range(est.shape[0]):
        s = 0.0
        for k in range(c_ptr[i], c_ptr[i + 1]):
            s += c_val[k] * z[c_col[k]]
        est[i] = s
    for i in range(nz):
        a = 0.0  # (A z)_i and (B y)_i apart, then added: Eigen's A * x + B * u
        b = 0.0
        for k in range(ab_ptr[i], ab_ptr[i + 1]):
            j = ab_col[k]
            if j < nz:
                a += ab_val[k] * z[j]
            else:
                b += ab_val[k] * y[j - nz]
        z_next[i] = a + b
