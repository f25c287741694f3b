"""Compiled float path of the baseline motor PD (numba); see baseline.py.

Used when every elastic joint's spring is psi = k1 phi + k3 phi^3 with
k1 > 0, k3 >= 0 (linear and FSJ-like springs): psi^-1 is the springs' own
:func:`ej_drake.springs.polynomial.cubic_deflection` (its compiled twin).
Tested against the generic path (tests/test_baseline.py).
"""

from numba import njit

from ej_drake.dynamics import rnea_numba as _nb
from ej_drake.dynamics.tree import tree_views
from ej_drake.springs.polynomial import cubic_deflection_nb


@njit(cache=True)
def motor_pd_step(x, d, idata, fbuf, flayout, measured, kp, kd, ie, k1, k3, gravity, W, out):
    """One control step into ``out`` (n_m): g(q_d) from the dynamics core's NE*
    (passive joints at 0), then :func:`motor_pd`'s law; no allocation. ``W`` is
    float scratch of length 4 n (n = the tree's joints); ``measured`` (int64) are the
    measured joints among the tree's."""
    fd, g, work, sw, xm, ic, mm, lm, tauc = tree_views(fbuf, flayout)
    n = idata.shape[0]
    n_m = kp.shape[0]
    n_e = ie.shape[0]
    q = W[:n]
    z = W[n : 2 * n]
    gv = W[2 * n : 3 * n]
    for i in range(n):
        q[i] = 0.0
        z[i] = 0.0
        gv[i] = 0.0
    if gravity:
        for k in range(n_m):
            q[measured[k]] = d[k]
        out1 = W[3 * n : 4 * n].reshape(1, n)
        _nb.nestar0(idata, fd, g, work, sw, q, z, z, z, True, False, out1)
        for i in range(n):
            gv[i] = out1[0, i]
    for k in range(n_m):
        gk = gv[measured[k]]
        out[k] = gk + kp[k] * (d[k] - x[k]) + kd[k] * (d[n_m + k] - x[n_m + n_e + k])
    for j in range(n_e):
        k = ie[j]
        gk = gv[measured[k]]
        target = d[k] + cubic_deflection_nb(gk, k1[j], k3[j])
        out[k] = gk + kp[k] * (target - x[n_m + j]) + kd[k] * (d[n_m + k] - x[2 * n_m + n_e + j])
