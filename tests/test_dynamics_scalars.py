"""Dynamics core, scalar types: the compiled float path equals the generic
AutoDiffXd path's values to 1e-12, the AutoDiffXd gradients equal finite
differences of the float path, and dispatch rules. Also order 1 on the project
robots against MultibodyPlant<AutoDiffXd>."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from test_dynamics_util import drake_id_derivative, random_plant, random_state

import ej_drake.dynamics as dyn
from ej_drake.dynamics import rnea_generic

TOL = 1e-12


def close(actual, desired, what, rtol=TOL):
    scale = max(1.0, float(np.max(np.abs(desired))))
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=rtol * scale, err_msg=what)


def val(x):
    return ExtractValue(np.asarray(x)).reshape(np.shape(x))


def grad(x):
    return ExtractGradient(np.asarray(x).ravel())


@pytest.fixture(scope="module", params=[(3, 21), (8, 22)], ids=["n3", "n8"])
def model(request):
    n, seed = request.param
    return dyn.build_tree(random_plant(n, seed)), seed


def _all_outputs(tree, d, qd_override=None):
    """Every public function on the state d = (q, qd, qdd, q3, q4) (any scalar)."""
    q, qd, qdd, q3, q4 = d
    n = tree.n
    x = qdd * 0.5 + q3  # arbitrary second velocity set
    y = q4 - qd
    out = {
        "ne_star": dyn.ne_star(tree, q, qd, x, y),
        "inverse_dynamics": dyn.inverse_dynamics(tree, q, qd, qdd),
        "ejnea": np.array(list(dyn.ejnea(tree, q, qd, qdd, q3, q4))),
        "ne_star_derivatives": dyn.ne_star_derivatives(
            tree, q, np.array([qd, qdd, q3]), np.array([x, y, qd]), np.array([y, x, q3])
        ),
        "inverse_dynamics_derivatives": dyn.inverse_dynamics_derivatives(
            tree, np.array([q, qd, qdd, q3, q4, qd])
        ),
        "mass_matrix": dyn.mass_matrix(tree, q),
        "gravity": dyn.gravity(tree, q),
        "coriolis_times": dyn.coriolis_times(tree, q, qd, x),
        "forward_series": dyn.forward_series(tree, q, qd, np.array([x, y, qd])),
        "ne_star_nograv": dyn.ne_star(tree, q, qd, x, y, gravity=False, damping=False),
    }
    assert out["mass_matrix"].shape == (n, n)
    return out


def test_float_path_equals_autodiff_values(model):
    tree, seed = model
    d = random_state(tree.n, seed)
    f = _all_outputs(tree, d)
    d_ad = [InitializeAutoDiff(v).ravel() for v in d]
    g = _all_outputs(tree, d_ad)
    for k in f:
        assert f[k].dtype == np.float64, k
        assert np.asarray(g[k]).dtype == object, k
        close(val(g[k]), f[k], f"{k}: numba float path vs generic AutoDiffXd path")


def test_float_path_equals_generic_float_path(model):
    """The generic module also runs on float64 arrays (direct call)."""
    tree, seed = model
    q, qd, qdd, q3, q4 = random_state(tree.n, seed + 1)
    close(
        rnea_generic.id_series(tree, np.array([q, qd, qdd, q3, q4])),
        np.array(dyn.ejnea(tree, q, qd, qdd, q3, q4)),
        "generic float vs numba EJNEA",
    )
    close(rnea_generic.mass_matrix(tree, q), dyn.mass_matrix(tree, q), "NE* columns vs CRBA")
    # orders beyond the compiled workspace fall back to the generic path
    Q = np.array([q, qd, qdd, q3, q4, qd, qdd])  # order 4
    S = dyn.inverse_dynamics_derivatives(tree, Q)
    assert S.shape == (5, tree.n)
    close(S[:3], np.array(dyn.ejnea(tree, q, qd, qdd, q3, q4)), "high-order fallback")


def test_autodiff_gradients_equal_finite_differences(model):
    """d/dq and d/dqd of EJNEA (all three outputs), M and the forward series by
    AutoDiffXd through the generic path vs central differences of the float path
    (h = 1e-6, accuracy ~1e-8 relative)."""
    tree, seed = model
    n = tree.n
    d = random_state(n, seed + 2)
    z = [np.array([AutoDiffXd(float(a), np.zeros(2 * n)) for a in v]) for v in d]
    qa = InitializeAutoDiff(np.concatenate([d[0], d[1]])).ravel()
    z[0], z[1] = qa[:n], qa[n:]

    def fun(q, qd):
        tau = np.concatenate(dyn.ejnea(tree, q, qd, *d[2:]))
        M = dyn.mass_matrix(tree, q).ravel()
        fw = dyn.forward_series(tree, q, qd, np.array(d[2:5])).ravel()
        return np.concatenate([tau, M, fw])

    ad = fun(z[0], z[1])
    J = grad(ad)
    h = 1e-6
    Jfd = np.zeros_like(J)
    for k in range(2 * n):
        e = np.zeros(2 * n)
        e[k] = h
        fp = fun(d[0] + e[:n], d[1] + e[n:])
        fm = fun(d[0] - e[:n], d[1] - e[n:])
        Jfd[:, k] = (fp - fm) / (2 * h)
    close(J, Jfd, "AutoDiffXd gradient vs finite differences", rtol=1e-7)
    close(val(ad), fun(d[0], d[1]), "values", rtol=TOL)


def test_dispatch_converts_lists_and_ints():
    tree = dyn.build_tree(random_plant(3, 5))
    q = [0, 1, 2][: tree.n]
    ref = dyn.inverse_dynamics(tree, np.array(q, float), np.zeros(tree.n), np.ones(tree.n))
    out = dyn.inverse_dynamics(tree, q, [0] * tree.n, [1] * tree.n)
    assert out.dtype == np.float64
    close(out, ref, "lists of ints")


ROBOTS = ["single_joint", "single_joint_fsj", "hand_arm", "flexible_base_arm", "centauro_arm"]


@pytest.mark.parametrize("name", ROBOTS)
def test_order1_project_robots(name):
    import ej_drake.robot as robot_mod

    plant = robot_mod.make_multibody_plant(robot_mod.load_robot(name))
    tree = dyn.build_tree(plant)
    pad = plant.ToAutoDiffXd()
    d = random_state(tree.n, 31)
    tau_ref, tau_dot_ref, Mdot_ref = drake_id_derivative(pad, d[0], d[1], d[2], d[1], d[2], d[3])
    tau, tau_dot, _ = dyn.ejnea(tree, *d)
    close(tau, tau_ref, f"{name}: tau", 1e-10)
    close(tau_dot, tau_dot_ref, f"{name}: tau_dot vs Drake AutoDiffXd", 1e-9)
    close(dyn.mass_matrix_dot(tree, d[0], d[1]), Mdot_ref, f"{name}: Mdot", 1e-9)
    d_ad = [InitializeAutoDiff(v).ravel() for v in d]
    close(
        val(np.array(list(dyn.ejnea(tree, *d_ad)))),
        np.array(dyn.ejnea(tree, *d)),
        f"{name}: AutoDiffXd path vs float path",
    )
    qdd, q3 = dyn.forward_dynamics_derivatives(tree, d[0], d[1], tau, tau_dot)
    close(qdd, d[2], f"{name}: forward qdd", 1e-9)
    close(q3, d[3], f"{name}: forward q3", 1e-9)
