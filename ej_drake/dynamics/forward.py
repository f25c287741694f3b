"""Forward-dynamics time derivatives from the joint torque and its derivatives.

Giusti et al. (15)-(16) (and Keppler et al. footnote 6, "higher derivatives of
q are calculated based on the model of the plant")::

    qdd = M^-1 (tau - n(q, qd))                                   (15)
    q3  = M^-1 (tau_dot - (Mdot qdd + ndot))                       (16)
    q4  = M^-1 (tau_ddot - (2 Mdot q3 + Mddot qdd + nddot))

with n = C qd + g + D qd. Each order is one solve with the same M(q); the
bracket is the k-th time derivative of ID(q, qd, qdd) evaluated with the
unknown q^(k+2) set to zero, computed by the Taylor-mode NE* (no matrices
other than M). tau collects every generalized force on the links besides
gravity and joint damping (e.g. the spring torque tau_e; add tau_ext if it
is measured, Giusti footnote 2).

:func:`forward_series_partitioned` is the block form of the same recursion
for a mixed chain (De Luca's partition of rigid and elastic joints, Giusti's
[35]): some rows of q^(k+2) are known (estimated), the others solve their own
rows of the model, x_u = M_uu^-1 (tau_u^(k) - r_k,u), with r_k evaluated with
the known rows in place. With the known rows exact it equals
:func:`forward_series`.
"""

from __future__ import annotations

import numpy as np

from . import forward_numba as _fnb
from . import rnea_generic as _gen
from .api import _fast, _prep
from .tree import MAX_COMPILED_ORDER


def _forward_series_generic(tree, q, qd, TAU, gravity, damping):
    M = _gen.mass_matrix(tree, q)
    dt = (
        object
        if (
            np.asarray(TAU).dtype == object
            or np.asarray(q).dtype == object
            or np.asarray(qd).dtype == object
        )
        else float
    )
    Q = [np.asarray(q, dtype=dt), np.asarray(qd, dtype=dt)]
    out = []
    for k in range(TAU.shape[0]):
        Qk = np.array(Q + [np.zeros(tree.n, dtype=dt)], dtype=dt)
        r = _gen.id_series(tree, Qk, gravity=gravity, damping=damping)[k]
        sol = _gen.ldl_solve(M, TAU[k] - r)
        Q.append(sol)
        out.append(sol)
    return np.array(out, dtype=dt)


def forward_series(tree, q, qd, TAU, *, gravity=True, damping=True):
    """Forward-dynamics derivatives q^(2..K+2) from tau^(0..K).

    Args:
      q, qd: (n,) link positions and velocities.
      TAU: (K+1, n) rows tau, tau_dot, ..., tau^(K) [N m|N, per s^k].
    Returns:
      (K+1, n) rows qdd, q3, ..., q^(K+2).
    """
    if not _fast(q, qd, TAU):
        f, (q, qd, TAU) = _prep(q, qd, TAU)
        if not f:
            return _forward_series_generic(tree, q, qd, TAU, gravity, damping)
    if TAU.shape[0] > MAX_COMPILED_ORDER + 1:
        return _forward_series_generic(tree, q, qd, TAU, gravity, damping)
    out = np.empty(TAU.shape)
    _fnb.forward_series(
        tree.idata,
        tree.fdata,
        tree.gravity_vector,
        tree.work,
        tree.sw,
        tree.xm,
        tree.ic,
        tree.mm,
        tree.lm,
        tree.tauc,
        q,
        qd,
        TAU,
        gravity,
        damping,
        out,
    )
    return out


def forward_dynamics(tree, q, qd, tau, *, gravity=True, damping=True):
    """qdd = M^-1 (tau - C qd - g - D qd)  (Giusti (15)); shape (n,)."""
    return forward_series(tree, q, qd, np.asarray(tau)[None], gravity=gravity, damping=damping)[0]


def forward_dynamics_derivatives(
    tree, q, qd, tau, tau_dot, tau_ddot=None, *, gravity=True, damping=True
):
    """(qdd, q3) from (tau, tau_dot) (Giusti (15)-(16)); with tau_ddot also q4.

    Args: q, qd, tau, tau_dot[, tau_ddot]: (n,) each.
    Returns: tuple of (n,) arrays (qdd, q3) or (qdd, q3, q4).
    """
    rows = [tau, tau_dot] if tau_ddot is None else [tau, tau_dot, tau_ddot]
    TAU = np.array(
        rows, dtype=object if any(np.asarray(r).dtype == object for r in rows) else float
    )
    out = forward_series(tree, q, qd, TAU, gravity=gravity, damping=damping)
    return tuple(out[k] for k in range(out.shape[0]))


def _partitioned_generic(tree, q, qd, known, KNOWN, unknown, TAU_U, gravity, damping):
    n = tree.n
    dt = object if any(np.asarray(a).dtype == object for a in (q, qd, KNOWN, TAU_U)) else float
    M = _gen.mass_matrix(tree, q)
    Muu = M[np.ix_(unknown, unknown)]
    Q = [np.asarray(q, dtype=dt), np.asarray(qd, dtype=dt)]
    out = []
    for k in range(TAU_U.shape[0]):
        y = np.zeros(n, dtype=dt)
        y[known] = KNOWN[k]
        r = _gen.id_series(tree, np.array(Q + [y], dtype=dt), gravity=gravity, damping=damping)[k]
        y = y.copy()
        y[unknown] = _gen.ldl_solve(Muu, TAU_U[k] - r[unknown])
        Q.append(y)
        out.append(y)
    return np.array(out, dtype=dt)


def forward_series_partitioned(
    tree, q, qd, known, KNOWN, unknown, TAU_U, *, gravity=True, damping=True
):
    """Block-partitioned forward-dynamics derivatives (module docstring).

    Args:
      q, qd: (n,) link positions and velocities.
      known, unknown: int index arrays partitioning range(n) (either may be empty).
      KNOWN: (K+1, n_known) the known rows of qdd, q3, ..., q^(K+2).
      TAU_U: (K+1, n_unknown) the generalized forces on the unknown rows
        (besides gravity and damping) and their time derivatives.
    Returns:
      (K+1, n) rows qdd, q3, ..., q^(K+2), known rows copied, unknown rows solved.
    """
    known = np.asarray(known, np.int64)
    unknown = np.asarray(unknown, np.int64)
    KNOWN = np.asarray(KNOWN).reshape(np.shape(TAU_U)[0], len(known))
    if not _fast(q, qd, KNOWN, TAU_U) or TAU_U.shape[0] > MAX_COMPILED_ORDER + 1:
        f, (q, qd, KNOWN, TAU_U) = _prep(q, qd, KNOWN, TAU_U)
        if not f or TAU_U.shape[0] > MAX_COMPILED_ORDER + 1:
            return _partitioned_generic(tree, q, qd, known, KNOWN, unknown, TAU_U, gravity, damping)
    nu = len(unknown)
    out = np.empty((TAU_U.shape[0], tree.n))
    _fnb.forward_series_partitioned(
        tree.idata,
        tree.fdata,
        tree.gravity_vector,
        tree.work,
        tree.sw,
        tree.xm,
        tree.ic,
        tree.mm,
        np.empty((nu, nu)),
        np.empty((nu, nu)),
        np.empty(nu),
        tree.tauc,
        q,
        qd,
        known,
        np.ascontiguousarray(KNOWN),
        unknown,
        np.ascontiguousarray(TAU_U),
        gravity,
        damping,
        out,
    )
    return out
