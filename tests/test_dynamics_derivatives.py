"""Dynamics core, time derivatives: skew symmetry, order 1 against
MultibodyPlant<AutoDiffXd>, order 2 against central differences of Drake's order-1
values (step-size study), NE* derivatives along polynomial trajectories, and the
forward-dynamics round trip (Giusti (15)-(16))."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_dynamics_util import drake_id_derivative, random_plant, random_state

import ej_drake.dynamics as dyn

CASES = [(1, 11), (2, 12), (4, 13), (7, 14), (12, 15)]


def close(actual, desired, what, rtol):
    scale = max(1.0, float(np.max(np.abs(desired))))
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=rtol * scale, err_msg=what)


def poly_state(derivs, t):
    """Value and derivatives at t of the polynomial with derivatives `derivs` at 0."""
    K = len(derivs)
    out = []
    for m in range(K):
        acc = np.zeros_like(derivs[0])
        for k in range(m, K):
            acc = acc + derivs[k] * t ** (k - m) / math.factorial(k - m)
        out.append(acc)
    return out


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"n{c[0]}")
def model(request):
    n_dof, seed = request.param
    plant = random_plant(n_dof, seed)
    return plant, plant.ToAutoDiffXd(), dyn.build_tree(plant), seed


def test_skew_symmetry(model):
    """x^T (Mdot - 2C) x = 0 (Giusti (3)), Mdot from the core's 1st derivative."""
    plant, _, tree, seed = model
    n = tree.n
    for s in range(3):
        q, qd, x, _, _ = random_state(n, seed + 7 * s, scale=2.0)
        Mdot = dyn.mass_matrix_dot(tree, q, qd)
        C = dyn.coriolis_matrix(tree, q, qd)
        N = Mdot - 2.0 * C
        scale = max(1.0, np.abs(Mdot).max())
        assert abs(x @ N @ x) <= 1e-10 * scale * (x @ x), f"x^T(Mdot-2C)x, n={n}"
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-10 * scale, err_msg=f"skew n={n}")
        # Mdot = C + C^T for the Christoffel C
        np.testing.assert_allclose(Mdot, C + C.T, atol=1e-10 * scale, err_msg="Mdot = C + C^T")


def test_order1_against_drake_autodiff(model):
    """tau_dot of ID and Mdot against MultibodyPlant<AutoDiffXd> directional derivatives."""
    plant, pad, tree, seed = model
    n = tree.n
    for s in range(2):
        q, qd, qdd, q3, q4 = random_state(n, seed + 3 * s)
        tau_ref, tau_dot_ref, Mdot_ref = drake_id_derivative(pad, q, qd, qdd, qd, qdd, q3)
        tau, tau_dot, _ = dyn.ejnea(tree, q, qd, qdd, q3, q4)
        close(tau, tau_ref, f"tau n={n}", 1e-10)
        close(tau_dot, tau_dot_ref, f"tau_dot n={n}", 1e-9)
        close(dyn.mass_matrix_dot(tree, q, qd), Mdot_ref, f"Mdot n={n}", 1e-9)
        S = dyn.inverse_dynamics_derivatives(tree, np.array([q, qd, qdd, q3]))
        close(S[1], tau_dot_ref, f"inverse_dynamics_derivatives n={n}", 1e-9)


def test_order2_against_central_differences_of_drake(model):
    """tau_ddot vs (tau_dot_drake(h) - tau_dot_drake(-h)) / 2h along the quartic
    trajectory q(t) with derivatives (q, qd, qdd, q3, q4) at t = 0.

    Method accuracy: truncation h^2 |tau^(4)| / 6, roundoff ~ eps |tau_dot| / h.
    Step study h = 1e-2, 1e-3, 1e-4: the error must fall ~100x per step (2nd
    order: ratio in [30, 300]) down to below 1e-7 relative at h = 1e-4 (truncation
    ~1e-8 |tau^(4)|/|tau_ddot|, roundoff ~1e-12).
    """
    plant, pad, tree, seed = model
    n = tree.n
    d = random_state(n, seed + 1)
    tau_ddot = dyn.ejnea(tree, *d)[2]
    scale = max(1.0, np.abs(tau_ddot).max())
    errs = []
    for h in (1e-2, 1e-3, 1e-4):
        vals = []
        for t in (h, -h):
            q, qd, qdd, q3, _ = poly_state(d, t)
            vals.append(drake_id_derivative(pad, q, qd, qdd, qd, qdd, q3)[1])
        fd = (vals[0] - vals[1]) / (2 * h)
        errs.append(np.abs(fd - tau_ddot).max() / scale)
    assert errs[2] < 1e-7, f"order 2 vs central differences, n={n}: errors {errs}"
    assert 30 < errs[0] / errs[1] < 300, f"not 2nd-order convergent: {errs}"


def test_ne_star_derivatives_along_trajectories(model):
    """d/dt and d2/dt2 of NE*(q, qd, x, y) vs central differences of order-0 NE*
    (itself checked against Drake and the Christoffel formula) along polynomial
    q(t), x(t), y(t). Order 1: h = 1e-4 (error ~1e-9); order 2 from the
    differences of the exact order-1 values, h = 1e-4."""
    _, _, tree, seed = model
    n = tree.n
    rng = np.random.default_rng(seed)
    dq = [rng.uniform(-1, 1, n) for _ in range(4)]
    dx = [rng.uniform(-1, 1, n) for _ in range(3)]
    dy = [rng.uniform(-1, 1, n) for _ in range(3)]
    S = dyn.ne_star_derivatives(tree, dq[0], np.array(dq[1:]), np.array(dx), np.array(dy))
    h = 1e-4

    def at(t, order):
        qs = poly_state(dq, t)
        return dyn.ne_star_derivatives(
            tree,
            qs[0],
            np.array(qs[1 : order + 2]),
            np.array(poly_state(dx, t)[: order + 1]),
            np.array(poly_state(dy, t)[: order + 1]),
        )

    fd1 = (at(h, 0)[0] - at(-h, 0)[0]) / (2 * h)
    close(S[1], fd1, f"NE* 1st derivative n={n}", 1e-7)
    fd2 = (at(h, 1)[1] - at(-h, 1)[1]) / (2 * h)
    close(S[2], fd2, f"NE* 2nd derivative n={n}", 1e-7)
    # reduces to EJNEA with x = qd, y = qdd
    d = random_state(n, seed + 2)
    S_id = dyn.ne_star_derivatives(tree, d[0], np.array(d[1:4]), np.array(d[1:4]), np.array(d[2:5]))
    close(S_id, np.array(dyn.ejnea(tree, *d)), f"NE*(x=qd, y=qdd) = EJNEA n={n}", 1e-12)
    # switches: no gravity/damping equals subtracting g and D x series
    S0 = dyn.ne_star_derivatives(
        tree, dq[0], np.array(dq[1:]), np.array(dx), np.array(dy), gravity=False, damping=False
    )
    Sg = dyn.ne_star_derivatives(
        tree, dq[0], np.array(dq[1:]), np.zeros((3, n)), np.zeros((3, n)), damping=False
    )
    close(S - S0, Sg + tree.damping * np.array(dx), f"gravity/damping switches n={n}", 1e-12)


def test_forward_dynamics_round_trip(model):
    """qdd, q3, q4 from (tau, tau_dot, tau_ddot) = EJNEA(q, ..., q4) reproduce q^(2..4)."""
    _, _, tree, seed = model
    n = tree.n
    for s in range(2):
        d = random_state(n, seed + 11 * s)
        tau, tau_dot, tau_ddot = dyn.ejnea(tree, *d)
        qdd, q3 = dyn.forward_dynamics_derivatives(tree, d[0], d[1], tau, tau_dot)
        close(qdd, d[2], f"qdd (15) n={n}", 1e-9)
        close(q3, d[3], f"q3 (16) n={n}", 1e-9)
        out = dyn.forward_dynamics_derivatives(tree, d[0], d[1], tau, tau_dot, tau_ddot)
        close(out[2], d[4], f"q4 n={n}", 1e-9)
        close(dyn.forward_dynamics(tree, d[0], d[1], tau), d[2], "forward_dynamics", 1e-9)
        # without gravity / damping: consistent with the switched ID
        tau0 = dyn.inverse_dynamics(tree, d[0], d[1], d[2], gravity=False, damping=False)
        close(
            dyn.forward_dynamics(tree, d[0], d[1], tau0, gravity=False, damping=False),
            d[2],
            "forward_dynamics without gravity/damping",
            1e-9,
        )
        # (15) literally: qdd = M^-1 (tau - n)
        M = dyn.mass_matrix(tree, d[0])
        nq = dyn.inverse_dynamics(tree, d[0], d[1], np.zeros(n))
        close(qdd, np.linalg.solve(M, tau - nq), f"(15) with M and n, n={n}", 1e-9)


def test_partitioned_forward_series_against_drake(model):
    """Block-partitioned forward dynamics (De Luca's mixed chains): with the known
    rows of qdd, q3, q4 taken from Drake (MultibodyPlant's forward dynamics (15) and
    its time derivatives by the AutoDiff round trip below), the unknown rows solve
    their own rows of the model exactly; float (compiled) and AutoDiffXd (generic)
    agree; the mass-matrix block equals Drake's."""
    from pydrake.autodiffutils import AutoDiffXd

    from ej_drake.dynamics import forward_numba

    plant, _, tree, seed = model
    n = tree.n

    def obj(a):
        return np.array([AutoDiffXd(float(x), [1.0]) for x in np.ravel(a)], dtype=object).reshape(
            np.shape(a)
        )

    q, qd = random_state(n, seed + 100)[:2]
    TAU = np.random.default_rng(seed).uniform(-5, 5, (3, n))
    full = dyn.forward_series(tree, q, qd, TAU)  # checked against Drake above
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    M = plant.CalcMassMatrix(ctx)
    for unknown in ([n - 1], list(range(n // 2, n)), list(range(0, n, 2)), list(range(n))):
        unknown = np.array(unknown)
        known = np.setdiff1d(np.arange(n), unknown)
        rows = dyn.forward_series_partitioned(
            tree, q, qd, known, full[:, known], unknown, TAU[:, unknown]
        )
        close(rows, full, f"partition {unknown.tolist()} vs full forward series", 1e-9)
        block = np.full((len(unknown), len(unknown)), np.nan)  # every entry is written
        forward_numba.crba_block(tree.idata, tree.fdata, q, tree.xm, tree.ic, unknown, block)
        close(block, M[np.ix_(unknown, unknown)], "M_uu vs Drake's CalcMassMatrix", 1e-10)
        rows_ad = dyn.forward_series_partitioned(
            tree, obj(q), obj(qd), known, obj(full[:, known]), unknown, obj(TAU[:, unknown])
        )
        close(
            np.vectorize(lambda a: a.value())(rows_ad).astype(float),
            rows,
            "AutoDiffXd (generic) vs float (compiled)",
            1e-9,
        )
    # Wrong known rows move the solved rows (the partition reads them): the deepest
    # node is coupled to its ancestors.
    depth = [0] * n
    for i in range(n):
        depth[i] = 0 if tree.parent[i] < 0 else depth[tree.parent[i]] + 1
    unknown = np.array([int(np.argmax(depth))])
    known = np.setdiff1d(np.arange(n), unknown)
    if max(depth) > 0:
        off = full[:, known] + 1.0
        rows = dyn.forward_series_partitioned(tree, q, qd, known, off, unknown, TAU[:, unknown])
        assert np.abs(rows[:, unknown] - full[:, unknown]).max() > 1e-6
