"""Keppler et al. (CDC 2016) controller: eta (7), A and a (12), closed loop (21),
linearized stability, refusals. Fast; the full reproduction is marked slow."""

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import Linearize

from ej_drake.analysis.keppler_residuals import residual_link, residual_motor
from ej_drake.controllers.keppler import KepplerController, KepplerPb, keppler_torque
from ej_drake.controllers.keppler.closed_loop import closed_loop_point, desired_shift
from ej_drake.controllers.keppler.eta import keppler_terms
from ej_drake.controllers.model import ControllerModel
from ej_drake.dynamics import gravity, ne_star
from ej_drake.scenario.builder import build_scenario
from ej_drake.scenario.schema import LoadedScenario, Scenario
from ej_drake.springs import Spring
from ej_drake.trajectories import Hold

HOLD = np.array([0.3, 0.2, 0.0, 1.3])


@pytest.fixture(scope="module")
def model():
    return ControllerModel.from_robot("hand_arm")


def _random_state(seed):
    rng = np.random.default_rng(seed)
    q = HOLD + 0.05 * rng.standard_normal(4)
    theta = q + 0.05 * rng.standard_normal(4)
    qd, thd = 0.5 * rng.standard_normal(4), 0.5 * rng.standard_normal(4)
    des = [HOLD, 0.5 * rng.standard_normal(4)] + [rng.standard_normal(4) for _ in range(3)]
    return q, theta, qd, thd, des


def _controller(model, **kw):
    spec = KepplerPb(**kw)
    return KepplerController(model, spec), spec


@pytest.mark.parametrize("damping", ["constant", "modal"])
def test_eta_solves_7(model, damping):
    ctrl, _ = _controller(model, damping=damping)
    for seed in range(3):
        q, theta, qd, thd, des = _random_state(seed)
        T = keppler_terms(model, q, theta, qd, thd, des, ctrl._damping)
        psi = np.array([s.torque(p) for s, p in zip(model.springs, theta - q)])
        psi_new = np.array([s.torque(p) for s, p in zip(model.springs, T.eta - T.q_tilde)])
        g = gravity(model.tree, q)
        z = np.zeros(4)
        n = ne_star(model.tree, q, qd, des[1], des[2], gravity=False, damping=False)
        assert np.max(np.abs(n - ne_star(model.tree, q, qd, des[1], des[2]) + g)) < 1e-10
        res = psi - g - n + T.D @ T.q_tilde_dot - psi_new  # Keppler (7)
        np.testing.assert_allclose(res, z, atol=1e-10, err_msg=f"(7) residual, {damping}")


def test_A_and_a_match_finite_differences(model):
    """theta_dot = A eta_dot + a (12): A^-1 = d eta / d theta, a = -A (d eta along
    q, qd (model qdd) and t), finite differences of eta(theta, q, qd, t)."""
    ctrl, _ = _controller(model, damping="constant")
    q, theta, qd, thd, des = _random_state(7)
    T = keppler_terms(model, q, theta, qd, thd, des, ctrl._damping)

    def eta(th, qq, vv, h):
        return keppler_terms(model, qq, th, vv, thd, desired_shift(des, h), ctrl._damping).eta

    eps = 1e-6
    J = np.column_stack(
        [
            (eta(theta + eps * e, q, qd, 0) - eta(theta - eps * e, q, qd, 0)) / (2 * eps)
            for e in np.eye(4)
        ]
    )
    np.testing.assert_allclose(np.linalg.inv(J), np.diag(T.A), atol=1e-7, err_msg="A")
    drift = (
        eta(theta, q + eps * qd, qd + eps * T.qdd, eps)
        - eta(theta, q - eps * qd, qd - eps * T.qdd, -eps)
    ) / (2 * eps)
    np.testing.assert_allclose(-np.linalg.inv(J) @ drift, T.a, atol=1e-6, err_msg="a")
    np.testing.assert_allclose(T.A * T.eta_dot + T.a, thd, atol=1e-12, err_msg="(12)")


def _hold_scenario(damping="constant", offset=(0.03, -0.02, 0.03, -0.03)):
    sc = Scenario(
        description="test",
        robot="hand_arm",
        trajectory=Hold(positions=list(HOLD)),
        initial_offset=list(offset),
        controller=KepplerPb(damping=damping),
        control_period=0.0,
        saturate=False,
    )
    return LoadedScenario(scenario=sc, path=None)


def test_closed_loop_motor_dynamics_21_in_simulation():
    built = build_scenario(_hold_scenario("constant"))
    sim = Simulator(built.diagram)
    ctx = sim.get_mutable_context()
    built.set_initial_conditions(ctx)
    sim.get_mutable_integrator().set_target_accuracy(1e-8)
    for t in (0.02, 0.08):
        sim.AdvanceTo(t)
        pt = closed_loop_point(built, ctx)
        r, scale = residual_motor(pt)
        assert r <= 1e-5 * scale, f"(21) residual {r:.3e} vs largest term {scale:.3e} at t={t}"
        r6, s6 = residual_link(pt)
        assert r6 <= 1e-8 * s6, f"(6) residual {r6:.3e} vs {s6:.3e} at t={t}"
        # eta_dot is the time derivative of eta along the plant
        ed = pt.rate(lambda u, T, k: T.eta)
        np.testing.assert_allclose(ed, pt.terms()[1].eta_dot, atol=1e-6)


def test_linearized_hold_is_stable():
    built = build_scenario(_hold_scenario("constant", offset=(0, 0, 0, 0)))
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    lin = Linearize(built.diagram, ctx, InputPortSelection.kNoInput, OutputPortSelection.kNoOutput)
    eig = np.linalg.eigvals(lin.A())
    assert eig.size == 16
    assert np.max(eig.real) < 0, f"eigenvalues {np.sort_complex(eig)}"


def test_autodiff_matches_float(model):
    ctrl, _ = _controller(model, damping="constant")
    ad = ctrl.ToAutoDiffXd()
    q, theta, qd, thd, des = _random_state(3)
    for sys in (ctrl, ad):
        c = sys.CreateDefaultContext()
        sys.GetInputPort("measured_state").FixValue(c, np.concatenate([q, theta, qd, thd]))
        sys.GetInputPort("desired").FixValue(c, np.concatenate(des))
        u = sys.GetOutputPort("motor_torque").Eval(c)
        u = np.array([v.value() if hasattr(v, "value") else float(v) for v in u])
        if sys is ctrl:
            u_f = u
    np.testing.assert_allclose(u, u_f, rtol=1e-12, err_msg="AutoDiffXd vs float torque")


class _SofteningSpring(Spring):
    """psi = k phi - c phi^3 on |phi| <= 0.5: kappa < 0 beyond 0.41 rad (non-convex U)."""

    def __init__(self):
        self.k, self.c = 100.0, 200.0
        self.max_deflection = 0.5

    def torque(self, phi):
        return self.k * phi - self.c * phi**3

    def stiffness(self, phi):
        return self.k - 3 * self.c * phi**2

    def stiffness_derivative(self, phi):
        return -6 * self.c * phi

    def stiffness_second_derivative(self, phi):
        return -6 * self.c + 0 * phi

    def potential(self, phi):
        return 0.5 * self.k * phi**2 - 0.25 * self.c * phi**4


def test_refuses_non_convex_spring_and_bad_kp(model):
    bad = dataclasses.replace(model, springs=[_SofteningSpring()] + model.springs[1:])
    with pytest.raises(ValueError, match="Assumption 1"):
        KepplerController(bad, KepplerPb())
    with pytest.raises(ValueError, match="positive definite"):
        KepplerController(model, KepplerPb(kp=[1000.0, -1.0, 750.0, 750.0]))
    full = np.array([[100.0, 200.0], [200.0, 100.0]])
    kp = np.eye(4) * 100.0
    kp[:2, :2] = full
    with pytest.raises(ValueError, match="positive definite"):
        KepplerController(model, KepplerPb(kp=list(kp.ravel())))
    with pytest.raises(ValueError, match="symmetric"):
        KepplerController(
            model, KepplerPb(kp=list((np.eye(4) + np.triu(np.ones((4, 4)), 1)).ravel()))
        )


def test_torque_uses_friction_compensation(model):
    ctrl, spec = _controller(model, damping="constant")
    q, theta, qd, thd, des = _random_state(5)
    x, d = np.concatenate([q, theta, qd, thd]), np.concatenate(des)
    u1 = keppler_torque(model, ctrl._KP, ctrl._damping, x, d, True)[0]
    u0 = keppler_torque(model, ctrl._KP, ctrl._damping, x, d, False)[0]
    f = model.motor_viscous * thd + model.motor_coulomb * np.tanh(
        thd / model.coulomb_velocity_scale
    )
    np.testing.assert_allclose(u1 - u0, f, atol=1e-12)


# --- compiled path, spring scaling, impact geometry, audit-only port ----------------


@pytest.mark.parametrize("damping", ["constant", "modal"])
def test_fast_path_matches_generic(model, damping):
    from ej_drake.controllers.keppler.compiled import FastKeppler

    ctrl, spec = _controller(model, damping=damping)
    assert ctrl._fast is not None
    fast = FastKeppler(model, ctrl._KP, ctrl._damping, True, 1e-12, 50)
    for seed in range(6):
        q, theta, qd, thd, des = _random_state(seed)
        x, d = np.concatenate([q, theta, qd, thd]), np.concatenate(des)
        te = np.random.default_rng(seed).standard_normal(8) if seed % 2 else None
        u, T, _ = keppler_torque(
            model,
            ctrl._KP,
            ctrl._damping,
            x,
            d,
            True,
            tau_ext=None if te is None else (te[:4], te[4:]),
        )
        status, uf, eta, eta_dot = fast(x, d, te)
        assert status == 0
        np.testing.assert_allclose(uf, u, rtol=0, atol=1e-11 * np.max(np.abs(u)))
        np.testing.assert_allclose(eta, T.eta, atol=1e-11)
        np.testing.assert_allclose(eta_dot, T.eta_dot, atol=1e-9)
    # Through the System (float uses the compiled path) = generic torque.
    c = ctrl.CreateDefaultContext()
    ctrl.GetInputPort("measured_state").FixValue(c, x)
    ctrl.GetInputPort("desired").FixValue(c, d)
    u0 = keppler_torque(model, ctrl._KP, ctrl._damping, x, d, True)[0]
    np.testing.assert_allclose(
        ctrl.GetOutputPort("motor_torque").Eval(c), u0, atol=1e-11 * np.max(np.abs(u0))
    )


def test_modal_damping_cholesky_jacobi_matches_numpy_path():
    from ej_drake.controllers.keppler.compiled import modal_damping_chol
    from ej_drake.controllers.keppler.damping import modal_damping_matrix

    rng = np.random.default_rng(1)
    R = rng.standard_normal((4, 4))
    M = R @ R.T + 0.5 * np.eye(4)
    K = np.diag(rng.uniform(100, 400, 4))
    xi = np.array([0.3, 0.5, 0.7, 0.9])
    D, V = np.empty((4, 4)), np.empty((4, 4))
    assert modal_damping_chol(np.linalg.cholesky(M), K, xi, V, False, D) > 0
    np.testing.assert_allclose(D, modal_damping_matrix(M, K, xi), rtol=1e-12, atol=1e-12)


def test_known_external_torque_port_only_on_request(model):
    ctrl, _ = _controller(model)
    assert not ctrl.HasInputPort("external_torque_known")
    audit, _ = _controller(model, known_external_torque=True)
    assert audit.GetInputPort("external_torque_known").size() == 8


def test_spring_scale_scales_plant_and_controller():
    from ej_drake.robot import Fsj, Scaled
    from ej_drake.robot.spec import make_spring

    base = make_spring(Fsj())
    s10 = make_spring(Scaled(base=Fsj(), factor=10.0))
    for phi in (0.01, -0.05, 0.1):
        assert s10.torque(phi) == pytest.approx(10 * base.torque(phi), rel=1e-14)
        assert s10.stiffness(phi) == pytest.approx(10 * base.stiffness(phi), rel=1e-14)
    ld = _hold_scenario("constant")
    ld10 = LoadedScenario(scenario=dataclasses.replace(ld.scenario, spring_scale=10.0), path=None)
    b1, b10 = build_scenario(ld), build_scenario(ld10)
    for b, f in ((b1, 1.0), (b10, 10.0)):
        for s in list(b.plant.side_config.springs) + list(b.controller_model.springs):
            assert s.stiffness(0.02) == pytest.approx(f * base.stiffness(0.02), rel=1e-9)
    with pytest.raises(ValueError, match="spring_scale"):
        from ej_drake.robot import load_robot
        from ej_drake.scenario.robots import scale_springs

        scale_springs(load_robot("hand_arm"), 0.0)


def test_impact_pendulum_clear_at_rest_and_hits_on_swing(model):
    """The pendulum of the impact experiment is clear of the arm at rest and at
    release, and first touches the hand at the designed rope angle (Drake contact)."""
    from ej_drake.papers.keppler import setup as K

    pivot = K.impact_geometry(K.hand_position(model))
    sc = dataclasses.replace(_hold_scenario("constant").scenario, initial_offset=[])
    built = build_scenario(
        LoadedScenario(scenario=sc, path=None), add_environment=K.impact_environment(pivot)
    )
    plant = built.plant.plant
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    pc = plant.GetMyMutableContextFromRoot(ctx)
    rope = plant.GetJointByName("rope")
    port = plant.get_contact_results_output_port()

    def contacts(angle):
        rope.set_angle(pc, angle)
        return port.Eval(pc).num_point_pair_contacts()

    assert rope.get_angle(pc) == pytest.approx(K.RELEASE)
    assert contacts(K.RELEASE) == 0
    assert contacts(0.0) == 0, "pendulum at rest touches the arm"
    hand = K.hand_position(model)
    gap = np.linalg.norm(K.rope_angle_position(pivot, 0.0) - hand) - 2 * K.PEND_RADIUS
    assert gap > 0.2
    assert contacts(K.HIT_ANGLE + np.radians(0.5)) == 0
    assert contacts(K.HIT_ANGLE - np.radians(0.5)) == 1


def test_modal_damping_gives_each_mode_its_damping_ratio():
    """Keppler (38)-(40) against its definition, independent of both code paths: in
    the modal coordinates of K v = lambda M v (scipy's generalized eigh, Q^T M Q = I)
    the damping is diag(2 xi_i sqrt(lambda_i)), so mode i of M x'' + D x' + K x = 0
    has damping ratio xi_i; for one joint D = 2 xi sqrt(K M)."""
    from scipy.linalg import eigh

    from ej_drake.controllers.keppler.compiled import modal_damping_chol
    from ej_drake.controllers.keppler.damping import modal_damping_matrix

    rng = np.random.default_rng(11)
    R = rng.standard_normal((4, 4))
    M = R @ R.T + 0.5 * np.eye(4)
    S = rng.standard_normal((4, 4))
    K = S @ S.T + 50.0 * np.eye(4)
    xi = np.array([0.3, 0.5, 0.7, 0.9])
    lam, Q = eigh(K, M)  # ascending lambda, Q^T M Q = I
    D_fast, V = np.empty((4, 4)), np.empty((4, 4))
    assert modal_damping_chol(np.linalg.cholesky(M), K, xi, V, False, D_fast) > 0
    for D in (modal_damping_matrix(M, K, xi), D_fast):
        np.testing.assert_allclose(
            Q.T @ D @ Q, np.diag(2.0 * xi * np.sqrt(lam)), atol=1e-9 * np.sqrt(lam.max())
        )
        # The damping ratio of each mode of the damped system, from its eigenvalues.
        A = np.block(
            [[np.zeros((4, 4)), np.eye(4)], [-np.linalg.solve(M, K), -np.linalg.solve(M, D)]]
        )
        s = np.linalg.eigvals(A)
        s = s[np.argsort(np.abs(s))][::2]  # one of each conjugate pair, by |s| = sqrt(lambda)
        np.testing.assert_allclose(np.sort(-s.real / np.abs(s)), np.sort(xi), rtol=1e-8)
    np.testing.assert_allclose(
        modal_damping_matrix([[2.0]], [[800.0]], 0.7),
        [[2.0 * 0.7 * np.sqrt(800.0 * 2.0)]],
        rtol=1e-12,
    )


def test_impact_settling_time_of_a_known_decay():
    """keppler.impact_settling's measure on a log written here: link error 0 before
    the contact at 0.5 s, then 5 deg e^(-(t - 0.5)/0.1) on one joint, so it enters
    the +-1 deg band (Keppler Sec. VI-C) 0.1 ln 5 = 0.161 s after the contact; the
    peak is 5 deg; a second contact at 0.6 s ends the window before the error is in
    the band (inf)."""
    from types import SimpleNamespace

    from ej_drake.analysis.contact import impact_settling

    dt = 1e-4
    t = np.arange(0.0, 2.0 + dt / 2, dt)
    error = np.zeros((t.size, 4))
    after = t >= 0.5
    error[after, 2] = np.radians(5.0) * np.exp(-(t[after] - 0.5) / 0.1)
    log = SimpleNamespace(t=t, error=error)
    settle, t_imp, peak = impact_settling(log, [(0.5, 0.52)])
    assert t_imp == 0.5
    np.testing.assert_allclose(settle, 0.1 * np.log(5.0), atol=dt)
    np.testing.assert_allclose(peak, 5.0, rtol=1e-9)
    assert impact_settling(log, [(0.5, 0.52), (0.6, 0.62)])[0] == float("inf")
    assert np.isnan(impact_settling(log, [])[0])
