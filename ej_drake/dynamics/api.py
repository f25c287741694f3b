"""Public rigid-body functions of the dynamics core, dispatching on scalar type.

float64 numpy arrays go to the compiled kernels (``rnea_numba``); anything
holding objects (e.g. pydrake ``AutoDiffXd``) goes to the generic path
(``rnea_generic``). Lists and integer arrays are converted to float64.

Model (Giusti et al. (1)-(3); Keppler et al. (1)), n joints, SI units
(rad, m, N m, N)::

    M(q) qdd + C(q, qd) qd + g(q) + D qd = tau

M includes the reflected rotor inertias diag(Ir) (as Drake's CalcMassMatrix),
D = diag(d) the joint damping (Drake: link-side force -d v), g = -Drake's
CalcGravityGeneralizedForces, C the Christoffel-consistent Coriolis matrix
(Mdot - 2C skew-symmetric).
"""

from __future__ import annotations

import numpy as np

from . import forward_numba as _fnb
from . import rnea_generic as _gen
from . import rnea_numba as _nb
from .tree import MAX_COMPILED_ORDER

_F64 = np.dtype(np.float64)


def _fast(*arrs):
    """True if every argument is a float64 ndarray (the compiled path)."""
    for a in arrs:
        if type(a) is not np.ndarray or a.dtype is not _F64:
            return False
    return True


def _prep(*arrs):
    """Convert arguments: (is_float, arrays) with float64 unless any is object."""
    arrs = [np.asarray(a) for a in arrs]
    if any(a.dtype == object for a in arrs):
        return False, arrs
    return True, [np.ascontiguousarray(a, dtype=np.float64) for a in arrs]


def ne_star(tree, q, qd, x, y, *, gravity=True, damping=True):
    """NE*(q, qd, x, y) = M(q) y + C(q, qd) x + g(q) + D x  (Giusti (18)-(19)).

    Args: q (n,) [rad|m]; qd, x (n,) [rad/s|m/s]; y (n,) [rad/s^2|m/s^2].
    gravity / damping switch g(q) and D x. Returns (n,) [N m|N].
    """
    if not _fast(q, qd, x, y):
        f, (q, qd, x, y) = _prep(q, qd, x, y)
        if not f:
            return _gen.ne_star(tree, q, qd, x, y, gravity=gravity, damping=damping)
    out = np.empty((1, tree.n))
    _nb.nestar0(
        tree.idata,
        tree.fdata,
        tree.gravity_vector,
        tree.work,
        tree.sw,
        q,
        qd,
        x,
        y,
        gravity,
        damping,
        out,
    )
    return out[0]


def inverse_dynamics(tree, q, qd, qdd, *, gravity=True, damping=True):
    """ID(q, qd, qdd) = NE*(q, qd, qd, qdd) = M qdd + C qd + g + D qd, shape (n,)."""
    if not _fast(q, qd, qdd):
        f, (q, qd, qdd) = _prep(q, qd, qdd)
        if not f:
            return _gen.ne_star(tree, q, qd, qd, qdd, gravity=gravity, damping=damping)
    out = np.empty((1, tree.n))
    _nb.id0(
        tree.idata,
        tree.fdata,
        tree.gravity_vector,
        tree.work,
        tree.sw,
        q,
        qd,
        qdd,
        gravity,
        damping,
        out,
    )
    return out[0]


def ne_star_derivatives(tree, q, QD, X, Y, *, gravity=True, damping=True):
    """Time derivatives of NE* along a trajectory (Taylor mode, O(n K^2)).

    Args:
      q: (n,) positions at t.
      QD: (K+1, n) rows qd, qdd, ..., qd^(K) (derivatives of qd at t).
      X, Y: (K+1, n) x, y and their first K time derivatives.
    Returns:
      (K+1, n): d^k/dt^k NE*(q(t), qd(t), x(t), y(t)), k = 0..K. Row 1 is
      Mdot y + M ydot + Cdot x + C xdot + gdot + D xdot (Keppler (9), (11)).
    """
    if not _fast(q, QD, X, Y):
        f, (q, QD, X, Y) = _prep(q, QD, X, Y)
        if not f:
            return _gen.ne_star_series(tree, q, QD, X, Y, gravity=gravity, damping=damping)
    P = QD.shape[0]
    if P > MAX_COMPILED_ORDER + 1:
        return _gen.ne_star_series(tree, q, QD, X, Y, gravity=gravity, damping=damping)
    out = np.empty((P, tree.n))
    _nb.nestar_series(
        tree.idata,
        tree.fdata,
        tree.gravity_vector,
        tree.work,
        tree.sw,
        q,
        QD,
        X,
        Y,
        False,
        gravity,
        damping,
        out,
    )
    return out


def inverse_dynamics_derivatives(tree, Q, *, gravity=True, damping=True):
    """Time derivatives of ID along a trajectory.

    Args: Q (K+3, n) rows q, qd, qdd, ..., q^(K+2).
    Returns: (K+1, n) rows tau, tau_dot, ..., tau^(K) with tau = ID(q, qd, qdd).
    """
    if not _fast(Q):
        f, (Q,) = _prep(Q)
        if not f:
            return _gen.id_series(tree, Q, gravity=gravity, damping=damping)
    P = Q.shape[0] - 2
    if P > MAX_COMPILED_ORDER + 1:
        return _gen.id_series(tree, Q, gravity=gravity, damping=damping)
    out = np.empty((P, tree.n))
    _nb.id_series(
        tree.idata, tree.fdata, tree.gravity_vector, tree.work, tree.sw, Q, gravity, damping, out
    )
    return out


def ejnea(tree, q, qd, qdd, q3, q4, *, gravity=True, damping=True):
    """EJNEA rigid-body part (Giusti Sec. III-C): ID and its 1st/2nd time derivatives.

    With tau(t) = M(q) qdd + C(q, qd) qd + g(q) + D qd along the trajectory:
    tau_dot = M q3 + Mdot qdd + ndot, tau_ddot = M q4 + 2 Mdot q3 + Mddot qdd
    + nddot, the bracket of Giusti's EJNEA equation (and of (9)).

    Args: q, qd, qdd, q3, q4 (n,) each.
    Returns: (tau, tau_dot, tau_ddot), each (n,) [N m|N, /s, /s^2].
    """
    if not _fast(q, qd, qdd, q3, q4):
        f, (q, qd, qdd, q3, q4) = _prep(q, qd, qdd, q3, q4)
        if not f:
            S = _gen.id_series(
                tree, np.array([q, qd, qdd, q3, q4]), gravity=gravity, damping=damping
            )
            return S[0], S[1], S[2]
    out = np.empty((3, tree.n))
    _nb.ejnea(
        tree.idata,
        tree.fdata,
        tree.gravity_vector,
        tree.work,
        tree.sw,
        q,
        qd,
        qdd,
        q3,
        q4,
        gravity,
        damping,
        out,
    )
    return out[0], out[1], out[2]


def mass_matrix(tree, q):
    """M(q) (n, n) incl. reflected inertias. float: CRBA; generic: n NE* calls."""
    if not _fast(q):
        f, (q,) = _prep(q)
        if not f:
            return _gen.mass_matrix(tree, q)
    M = np.empty((tree.n, tree.n))
    _fnb.mass_matrix(tree.idata, tree.fdata, q, tree.xm, tree.ic, M)
    return M


def mass_matrix_dot(tree, q, qd):
    """Mdot(q, qd) = d/dt M(q(t)) (n, n), from the first Taylor coefficient of
    NE*(q, qd, 0, e_j) (columns j)."""
    f, (q, qd) = _prep(q, qd)
    n = tree.n
    dt = float if f else object
    cols = []
    for j in range(n):
        Y = np.zeros((2, n), dtype=dt)
        Y[0, j] = 1.0
        QD = np.zeros((2, n), dtype=dt)
        QD[0] = qd
        cols.append(
            ne_star_derivatives(
                tree, q, QD, np.zeros((2, n), dtype=dt), Y, gravity=False, damping=False
            )[1]
        )
    return np.stack(cols, axis=1)


def gravity(tree, q):
    """g(q) = dV/dq (n,), the gravity term of M qdd + C qd + g = tau (= -Drake's
    CalcGravityGeneralizedForces)."""
    f = True
    if not _fast(q):
        f, (q,) = _prep(q)
    z = np.zeros(tree.n, dtype=float if f else object)
    return ne_star(tree, q, z, z, z, gravity=True, damping=False)


def coriolis_times(tree, q, qd, x):
    """C(q, qd) x (n,), Christoffel-consistent C (Mdot - 2C skew, C(q,qd)x = C(q,x)qd)."""
    z = np.zeros(tree.n, dtype=float if _prep(q, qd, x)[0] else object)
    return ne_star(tree, q, qd, x, z, gravity=False, damping=False)


def coriolis_matrix(tree, q, qd):
    """C(q, qd) (n, n) from n calls of C(q, qd) e_j."""
    n = tree.n
    eye = np.eye(n)
    return np.stack([coriolis_times(tree, q, qd, eye[j]) for j in range(n)], axis=1)
