"""Giusti's controllers: gain checks, closed-form laws against Drake, closed loops.

The closed-form references use only MultibodyPlant (M, C qd, g) and finite
differences in time for the derivatives (Mdot, Mddot, nddot), never the dynamics
core, on a 2-DoF elastic test arm (tests/data/two_link).
"""

from pathlib import Path

import numpy as np
import pytest

from ej_drake.controllers.giusti import (
    GiustiController,
    check_hurwitz,
    kg_gains,
)
from ej_drake.controllers.model import ControllerModel
from ej_drake.robot import load_robot, make_multibody_plant

DATA = Path(__file__).parent / "data" / "two_link"
KCB1, KCB2, KCB3 = kg_gains(15.0)
LAM = [30.0, 20.0]
# Closed loops: a stiffer Lambda, so that fwd-ID/PB (whose feedforward leaves the
# gravity change off the trajectory to feedback) also converges within 2 s.
LAM_LOOP = [300.0, 200.0]


@pytest.fixture(scope="module")
def model():
    return ControllerModel.from_robot(load_robot(DATA / "robot.yaml"))


@pytest.fixture(scope="module")
def mixed_model():
    return ControllerModel.from_robot(load_robot(DATA / "mixed.yaml"))


# ---------------------------------------------------------------- gain checks
def test_kg_rule_is_triple_pole():
    k1, k2, k3 = kg_gains(7.0)
    np.testing.assert_allclose(np.roots([1, k3, k2, k1]), [-7, -7, -7], atol=1e-3)


def test_hurwitz_check_names_joint_and_roots():
    check_hurwitz([1.0, 8.0], [3.0, 12.0], [3.0, 6.0], ["a", "b"])  # (s+1)^3, (s+2)^3
    with pytest.raises(ValueError, match=r"joint 'b'.*not Hurwitz; roots"):
        check_hurwitz([1.0, 100.0], [3.0, 1.0], [3.0, 1.0], ["a", "b"])  # K3 K2 < K1


@pytest.mark.parametrize("law", ["idpb", "fwd_idpb", "id", "pdfc"])
def test_bad_gains_are_rejected(model, law):
    with pytest.raises(ValueError, match="joint 'j2'"):
        GiustiController(model, law, [1.0, 100.0], [3.0, 1.0], [3.0, 1.0], LAM)
    with pytest.raises(ValueError, match=r"lam: gain 'lam' is \[30.0, -1.0\] \(finite and > 0"):
        GiustiController(model, law, KCB1, KCB2, KCB3, [30.0, -1.0])
    with pytest.raises(ValueError, match="'kcb2' has 3 entries"):
        GiustiController(model, law, KCB1, [1.0, 2.0, 3.0], KCB3, LAM)


# ------------------------------------------------- independent closed forms
class DrakeRef:
    """M, C(q, qd) x, g, ID and their time derivatives from MultibodyPlant only."""

    def __init__(self, robot):
        self.plant = make_multibody_plant(robot)
        self.ctx = self.plant.CreateDefaultContext()

    def _set(self, q, v):
        self.plant.SetPositions(self.ctx, q)
        self.plant.SetVelocities(self.ctx, v)

    def M(self, q):
        self._set(q, 0 * q)
        return self.plant.CalcMassMatrix(self.ctx)

    def c(self, q, v):  # C(q, v) v
        self._set(q, v)
        return self.plant.CalcBiasTerm(self.ctx)

    def C_times(self, q, v, x):  # Christoffel C(q, v) x by polarization
        return 0.25 * (self.c(q, v + x) - self.c(q, v - x))

    def g(self, q):
        self._set(q, 0 * q)
        return -self.plant.CalcGravityGeneralizedForces(self.ctx)

    def ID(self, q, v, a):
        return self.M(q) @ a + self.c(q, v) + self.g(q)

    def id_along(self, Q, h=5e-4):
        """(tau, tau_dot, tau_ddot) of ID along q(t) = sum Q[k] t^k / k! by 5-point
        central differences (error O(h^4))."""

        def at(t):
            fac = [1, 1, 2, 6, 24, 120]
            qs = [sum(Q[k + i] * t**k / fac[k] for k in range(len(Q) - i)) for i in range(3)]
            return self.ID(*qs)

        m2, m1, t0, p1, p2 = (at(k * h) for k in (-2, -1, 0, 1, 2))
        d1 = (m2 - 8 * m1 + 8 * p1 - p2) / (12 * h)
        d2 = (-m2 + 16 * m1 - 30 * t0 + 16 * p1 - p2) / (12 * h**2)
        return t0, d1, d2


def _random_inputs(model, rng):
    n = 2
    q = rng.uniform(-1, 1, n)
    v = rng.uniform(-1, 1, n)
    K = np.array([s.stiffness_constant for s in model.springs])
    phi = rng.uniform(-0.01, 0.01, n)
    theta = q + phi
    theta_dot = v + rng.uniform(-0.5, 0.5, n)
    desired = rng.uniform(-1, 1, 5 * n)
    return q, v, theta, theta_dot, desired, K


def _evaluate(system, measured, desired, estimate=None):
    ctx = system.CreateDefaultContext()
    system.get_input_port(0).FixValue(ctx, measured)
    system.get_input_port(1).FixValue(ctx, desired)
    if estimate is not None:
        system.GetInputPort("derivative_estimate").FixValue(ctx, estimate)
    return system.GetOutputPort("motor_torque").Eval(ctx)


def _friction(model, w):
    return model.motor_viscous * w + model.motor_coulomb * np.tanh(w / model.coulomb_velocity_scale)


@pytest.mark.parametrize("measurement", ["motor", "link"])
@pytest.mark.parametrize("law", ["idpb", "fwd_idpb", "id", "pdfc"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_law_matches_closed_form(model, law, seed, measurement):
    """The law at random inputs against Drake: (15)-(16) from the measured link q, qd
    and spring torques; the fed-back velocity w (e_dot and the velocity arguments of
    EJNEA and NE*) is theta_dot with measurement 'motor' (every joint of this arm is
    elastic), qd with 'link'."""
    rng = np.random.default_rng(seed)
    ref = DrakeRef(model.robot)
    q, v, theta, theta_dot, desired, K = _random_inputs(model, rng)
    q_d, qd_d, qdd_d, q3_d, q4_d = desired.reshape(5, 2)
    J = model.motor_inertia
    JK = J / K
    k1, k2, k3, lam, p = KCB1, KCB2, KCB3, np.array(LAM), np.array([40.0, 60.0])
    # Model-based derivatives, Giusti (15)-(16), from Drake with FD in time.
    M = ref.M(q)
    tau_e, tau_e_dot = K * (theta - q), K * (theta_dot - v)
    qdd = np.linalg.solve(M, tau_e - ref.c(q, v) - ref.g(q))
    _, bracket, _ = ref.id_along([q, v, qdd, 0 * q])  # Mdot qdd + ndot (q3 = 0)
    q3 = np.linalg.solve(M, tau_e_dot - bracket)
    f = _friction(model, theta_dot)
    v_link = v
    v = theta_dot if measurement == "motor" else v_link  # the fed-back velocity
    e, e_d, e_dd, e3 = q - q_d, v - qd_d, qdd - qdd_d, q3 - q3_d
    if law == "pdfc":
        expected = -JK * lam * (k2 * e_d + k1 * e) + f
    elif law == "id":
        a3, a2, a1, a0 = k3 + p, k2 + p * k3, k1 + p * k2, p * k1
        y = q4_d - a3 * e3 - a2 * e_dd - a1 * e_d - a0 * e
        tau, _, tdd = ref.id_along([q, v, qdd, q3, y])
        expected = JK * tdd + J * qdd + tau + f  # Giusti (8)
    else:
        qa3 = -q3_d + k3 * e_dd + k2 * e_d + k1 * e
        qa4 = -q4_d + k3 * e3 + k2 * e_dd + k1 * e_d
        r = q3 + qa3
        if law == "idpb":
            tau, _, tdd = ref.id_along([q, v, qdd, q3, 0 * q])
            ej = JK * tdd + J * qdd + tau
        else:
            tau, _, tdd = ref.id_along([q_d, qd_d, qdd_d, q3_d, 0 * q])
            ej = JK * tdd + J * qdd_d + tau
        expected = ej - JK * (M @ qa4 + ref.C_times(q, v, r) + lam * r) + f
    system = GiustiController(
        model, law, k1, k2, k3, lam, p, friction="measured", measurement=measurement
    )
    measured = np.concatenate([q, theta, v_link, theta_dot])
    u = _evaluate(system, measured, desired)
    np.testing.assert_allclose(
        u,
        expected,
        rtol=1e-5,
        atol=1e-5 * np.abs(expected).max(),
        err_msg=f"{law}: controller vs closed form (seed {seed})",
    )
    # The AutoDiffXd system computes the same torque.
    u_ad = _evaluate(system.ToAutoDiffXd(), measured, desired)
    np.testing.assert_allclose(
        [x.value() for x in u_ad], u, rtol=1e-10, atol=1e-9, err_msg=f"{law}: AutoDiffXd vs float"
    )
    if law in ("idpb", "id"):
        # With derivatives from the estimate port the same law results.
        est = GiustiController(
            model,
            law,
            k1,
            k2,
            k3,
            lam,
            p,
            friction="measured",
            derivatives="estimate",
            measurement=measurement,
        )
        u_est = _evaluate(est, measured, desired, np.concatenate([qdd, q3]))
        np.testing.assert_allclose(
            u_est, u, rtol=1e-6, atol=1e-6, err_msg=f"{law}: estimate port vs model-based"
        )


def test_friction_feedforward_uses_desired_velocity(model):
    rng = np.random.default_rng(5)
    q, v, theta, theta_dot, desired, K = _random_inputs(model, rng)
    measured = np.concatenate([q, theta, v, theta_dot])
    a = _evaluate(
        GiustiController(model, "pdfc", KCB1, KCB2, KCB3, LAM, friction="desired"),
        measured,
        desired,
    )
    b = _evaluate(
        GiustiController(model, "pdfc", KCB1, KCB2, KCB3, LAM, friction="none"), measured, desired
    )
    np.testing.assert_allclose(
        a - b,
        _friction(model, desired[2:4]),
        rtol=1e-12,
        atol=1e-12,
        err_msg="PDFC friction feedforward f(qd_d)",
    )


# ------------------------------------------------------------- closed loops
def _closed_loop(robot_path, law, offset, q_hold, control_period=0.0):
    from ej_drake.controllers import giusti as gm
    from ej_drake.scenario import build_scenario
    from ej_drake.scenario.schema import LoadedScenario, Scenario

    spec_cls = {"idpb": gm.IdPb, "fwd_idpb": gm.FwdIdPb, "id": gm.ClassicalId, "pdfc": gm.Pdfc}[law]
    spec = spec_cls(
        kcb1=[float(KCB1)],
        kcb2=[float(KCB2)],
        kcb3=[float(KCB3)],
        lam=LAM_LOOP,
        friction="measured",
    )
    sc = Scenario(
        description="test",
        robot=str(robot_path),
        controller=spec,
        control_period=control_period,
        initial_offset=list(offset),
        duration=1.0,
    )
    sc.trajectory = _hold(q_hold)
    return build_scenario(LoadedScenario(sc, None))


def _hold(q):
    from ej_drake.trajectories.specs import ViaPoints

    return ViaPoints(times=[0.0, 1.0], positions=[list(q), list(q)])


@pytest.mark.parametrize("law", ["idpb", "fwd_idpb", "id"])
@pytest.mark.parametrize("robot", ["robot.yaml", "mixed.yaml"])
def test_short_closed_loop_converges(law, robot):
    from ej_drake.scenario import simulate

    built = _closed_loop(DATA / robot, law, [0.05, -0.05], [0.3, -0.4])
    log = simulate(built, duration=2.0)
    err = np.linalg.norm(log.error, axis=1)
    assert err[0] > 0.05
    # ID/PB and ID cancel the model exactly off the trajectory: the error dies out.
    # fwd-ID/PB feeds forward along q_d only; the gravity change is left to the
    # (weak, J K^-1 Lambda K_CB1) feedback: it converges, more slowly.
    bound = 1e-5 if law != "fwd_idpb" else 1e-2 * err[0]
    assert err[-1] < bound, f"{law} on {robot}: final error {err[-1]:.3e} (start {err[0]:.3e})"


@pytest.mark.parametrize("law", ["idpb", "fwd_idpb", "id"])  # PDFC: no g, q_d is no equilibrium
@pytest.mark.parametrize("robot", ["robot.yaml", "mixed.yaml"])
def test_linearized_hold_is_stable(law, robot):
    from pydrake.systems.framework import InputPortSelection, OutputPortSelection
    from pydrake.systems.primitives import Linearize

    built = _closed_loop(DATA / robot, law, [0.0, 0.0], [0.3, -0.4])
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    assert ctx.num_discrete_state_groups() == 0, "Linearize needs a continuous loop"
    lin = Linearize(built.diagram, ctx, InputPortSelection.kNoInput, OutputPortSelection.kNoOutput)
    eig = np.linalg.eigvals(lin.A())
    assert np.all(eig.real < 0), f"{law} on {robot}: eigenvalues {np.sort_complex(eig)}"


def test_virtual_joint_state_rests_at_equilibrium(mixed_model):
    """At rest on q_d the virtual motor holds g_r: u_r = K_v (theta_v - q_r) = g_r."""
    built = _closed_loop(DATA / "mixed.yaml", "idpb", [0.0, 0.0], [0.3, -0.4])
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    u = built.controller.GetOutputPort("motor_torque").Eval(
        built.controller.GetMyContextFromRoot(ctx)
    )
    g = built.plant.gravity_torque(ctx, np.array([0.3, -0.4]))
    np.testing.assert_allclose(u, g, atol=1e-6, err_msg="hold torque at rest")


# ------------------------------------------- compiled path vs generic path
def _random_context(system, model, rng, nr):
    ctx = system.CreateDefaultContext()
    q, v, theta, theta_dot, desired, _ = _random_inputs(model, rng)
    ie = model.layout.elastic_in_measured
    measured = np.concatenate([q, theta[ie], v, theta_dot[ie]])
    system.get_input_port(0).FixValue(ctx, measured)
    system.get_input_port(1).FixValue(ctx, desired)
    if system.HasInputPort("derivative_estimate"):
        system.GetInputPort("derivative_estimate").FixValue(ctx, rng.uniform(-3, 3, 4))
    xv = np.concatenate(
        [q[model.layout.rigid_in_measured] + rng.uniform(-0.01, 0.01, nr), rng.uniform(-1, 1, nr)]
    )
    if ctx.num_discrete_state_groups() == 2:  # sampled: [held u], [virtual motors]
        ctx.SetDiscreteState(1, xv)
    elif nr and not ctx.num_discrete_state_groups():
        ctx.SetContinuousState(xv)
    return ctx, measured, desired, xv


@pytest.mark.parametrize("robot", ["robot.yaml", "mixed.yaml"])
@pytest.mark.parametrize(
    "law,friction,derivatives,virtual,measurement",
    [
        ("idpb", "measured", "estimate", "block", "motor"),
        ("idpb", "measured", "estimate", "model", "link"),
        ("fwd_idpb", "desired", "estimate", "block", "link"),
        ("fwd_idpb", "desired", "estimate", "estimate", "motor"),
        ("id", "none", "estimate", "block", "motor"),
        ("pdfc", "measured", "model", "block", "motor"),
        ("pdfc", "desired", "model", "block", "link"),
        ("idpb", "desired", "model", "block", "motor"),
        ("fwd_idpb", "measured", "model", "block", "link"),
    ],
)
@pytest.mark.parametrize("period", [0.0, 1e-3])
def test_compiled_law_matches_generic_path(
    robot, law, friction, derivatives, virtual, measurement, period
):
    """The float system (one numba kernel) and the AutoDiffXd system (numpy) give the
    same [u; u_v] (and the sampled virtual motors' next state), including a Lambda
    schedule, every derivative source and both readings."""
    model = ControllerModel.from_robot(load_robot(DATA / robot))
    system = GiustiController(
        model,
        law,
        KCB1,
        KCB2,
        KCB3,
        LAM,
        [40.0, 60.0],
        derivatives=derivatives,
        friction=friction,
        lam_times=[0.5],
        lam_scales=[0.25],
        period=period,
        virtual_derivatives=virtual,
        measurement=measurement,
    )
    nr = 0 if law == "pdfc" else len(model.layout.rigid_in_measured)
    rng = np.random.default_rng(11)
    ctx, measured, desired, xv = _random_context(system, model, rng, nr)
    ad = system.ToAutoDiffXd()
    ctx_ad = ad.CreateDefaultContext()
    ctx_ad.SetTimeStateAndParametersFrom(ctx)
    for i in range(system.num_input_ports()):
        ad.get_input_port(i).FixValue(ctx_ad, system.get_input_port(i).Eval(ctx))
    for t in (0.0, 0.7):  # before and after the Lambda switch
        ctx.SetTime(t)
        ctx_ad.SetTime(t)
        u = system.GetOutputPort("giusti_terms").Eval(ctx)
        u_ad = [x.value() for x in ad.GetOutputPort("giusti_terms").Eval(ctx_ad)]
        np.testing.assert_allclose(
            u,
            u_ad,
            rtol=1e-10,
            atol=1e-9,
            err_msg=f"{law}/{friction}/{derivatives} on {robot}, t={t}",
        )
    if period > 0:
        # The sampled step: held torque (group 0) = the law's u, and the virtual
        # motors' next state (group 1), float and AutoDiffXd alike.
        upd, upd_ad = (
            s.EvalUniquePeriodicDiscreteUpdate(c) for s, c in ((system, ctx), (ad, ctx_ad))
        )
        np.testing.assert_allclose(
            upd.get_vector(0).CopyToVector(),
            system.GetOutputPort("giusti_terms").Eval(ctx)[:2],
            rtol=1e-12,
            atol=1e-12,
            err_msg="held torque = u",
        )
        for g in range(upd.num_groups()):
            np.testing.assert_allclose(
                upd.get_vector(g).CopyToVector(),
                [x.value() for x in upd_ad.get_vector(g).CopyToVector()],
                rtol=1e-12,
                atol=1e-12,
                err_msg=f"sampled update group {g}: float vs AutoDiffXd",
            )


def test_sampled_virtual_motor_step_is_exact(mixed_model):
    """period > 0: one update = the exact solution of J_v th'' + K_v (th - q_r) = u_v
    over the period with u_v and q_r held (matrix exponential, independent)."""
    from scipy.linalg import expm

    T, kv, jv = 1e-3, 100.0, 1e-3
    system = GiustiController(
        mixed_model,
        "idpb",
        KCB1,
        KCB2,
        KCB3,
        LAM,
        period=T,
        friction="measured",
        virtual_stiffness=kv,
        virtual_inertia=jv,
    )
    ctx, measured, _, xv = _random_context(system, mixed_model, np.random.default_rng(3), 1)
    u_v = system.GetOutputPort("giusti_terms").Eval(ctx)[2]
    q_r = measured[1]
    A = np.array([[0.0, 1.0, 0.0], [-kv / jv, 0.0, (u_v + kv * q_r) / jv], [0.0, 0.0, 0.0]])
    expected = (expm(A * T) @ np.array([xv[0], xv[1], 1.0]))[:2]
    new = system.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(1).CopyToVector()
    np.testing.assert_allclose(
        new, expected, rtol=1e-9, atol=1e-12, err_msg="sampled virtual motor vs expm"
    )
    # Sampled systems have discrete state (held torque, virtual motors), continuous
    # ones continuous virtual state.
    assert ctx.num_discrete_state_groups() == 2 and ctx.num_continuous_states() == 0
    cont = GiustiController(mixed_model, "idpb", KCB1, KCB2, KCB3, LAM).CreateDefaultContext()
    assert cont.num_discrete_state_groups() == 0 and cont.num_continuous_states() == 2


@pytest.mark.parametrize("law", ["idpb", "fwd_idpb"])
def test_sampled_closed_loop_converges(law):
    """1 kHz sampling (the controller's own held torque + sampled virtual motor) on
    the mixed arm."""
    from ej_drake.scenario import simulate

    built = _closed_loop(DATA / "mixed.yaml", law, [0.05, -0.05], [0.3, -0.4], control_period=1e-3)
    assert built.diagram.CreateDefaultContext().num_discrete_state_groups() >= 2
    log = simulate(built, duration=2.0)
    err = np.linalg.norm(log.error, axis=1)
    bound = 1e-4 if law == "idpb" else 1e-2 * err[0]
    assert err[-1] < bound, f"{law} sampled: final error {err[-1]:.3e} (start {err[0]:.3e})"


# ----------------------------------------------------- virtual-joint rows


@pytest.mark.parametrize("period", [0.0, 1e-3])
def test_virtual_joint_rows_of_the_estimate(mixed_model, period):
    """derivatives: estimate. virtual_derivatives 'block' (default) and 'model': the
    rigid joint's rows of [qdd; q3] do not come from the port. With exact elastic
    rows both give the law of model-based (15)-(16) (link readings, so that the
    fed-back velocity is the one (15)-(16) use); 'block' follows the port's elastic
    rows, 'model' does not. 'estimate' takes every row from the port."""
    lay = mixed_model.layout
    ie, ir = lay.elastic_in_measured, lay.rigid_in_measured
    assert len(ie) and len(ir)
    kw = dict(period=period, friction="measured", measurement="link")

    def make(**more):
        return GiustiController(mixed_model, "idpb", KCB1, KCB2, KCB3, LAM, **kw, **more)

    block_sys = make(derivatives="estimate")
    model_rows_sys = make(derivatives="estimate", virtual_derivatives="model")
    port_sys = make(derivatives="estimate", virtual_derivatives="estimate")
    mod_sys = make(derivatives="model")
    rng = np.random.default_rng(5)
    ctx_m, measured, desired, xv = _random_context(mod_sys, mixed_model, rng, len(ir))
    terms_model = mod_sys.GetOutputPort("giusti_terms").Eval(ctx_m).copy()
    qdd, q3 = block_sys._model_derivatives(measured, xv)
    exact = np.concatenate([qdd, q3])
    wrong = exact.copy()
    wrong[ir] += 3.0
    wrong[2 + ir] -= 50.0

    def terms(system, estimate):
        ctx = system.CreateDefaultContext()
        system.get_input_port(0).FixValue(ctx, measured)
        system.get_input_port(1).FixValue(ctx, desired)
        system.GetInputPort("derivative_estimate").FixValue(ctx, estimate)
        if ctx.num_discrete_state_groups():
            ctx.SetDiscreteState(1, xv)
        else:
            ctx.SetContinuousState(xv)
        t = system.GetOutputPort("giusti_terms").Eval(ctx).copy()
        return np.array([x.value() for x in t]) if t.dtype == object else t

    for system in (
        block_sys,
        block_sys.ToAutoDiffXd(),
        model_rows_sys,
        model_rows_sys.ToAutoDiffXd(),
    ):
        np.testing.assert_allclose(
            terms(system, wrong),
            terms_model,
            rtol=1e-9,
            atol=1e-9,
            err_msg="exact elastic rows, wrong rigid rows",
        )
    # Every row from the port: exact estimates give the model's law, wrong ones do not.
    np.testing.assert_allclose(terms(port_sys, exact), terms_model, rtol=1e-9, atol=1e-9)
    assert np.abs(terms(port_sys, wrong)[2:] - terms_model[2:]).max() > 1e-3
    # Wrong elastic rows: the port's in every mode; 'block' also derives the rigid rows
    # from them (u_v changes through qdd_r, q3_r), 'model' does not.
    off = exact.copy()
    off[ie] += 3.0
    off[2 + ie] += 40.0
    assert np.abs(terms(block_sys, off)[2:] - terms_model[2:]).max() > 1e-3
    assert np.abs(terms(model_rows_sys, off)[2:] - terms_model[2:]).max() > 1e-3
    rows_block = block_sys._block_derivatives(measured, xv, off)
    rows_model = model_rows_sys._virtual_rows_from_model(off, qdd, q3)
    assert np.abs(rows_block[ir] - rows_model[ir]).max() > 1e-3
    np.testing.assert_allclose(rows_block[ie], off[ie], rtol=0, atol=0)
    for bad in ("x", "Block"):
        with pytest.raises(ValueError, match=r"virtual_derivatives: got .* \(one of block"):
            make(virtual_derivatives=bad)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_block_rows_equal_forward_dynamics_with_exact_estimates(seed):
    """Giusti [35]'s block partition on the 7-DoF mixed arm (elastic 1-4, rigid 5-7)
    against Drake: with the elastic rows of qdd, q3 exact (MultibodyPlant's forward
    dynamics (15) and a finite difference in time of it for (16)), the rigid rows
    the controller derives from the virtual spring torques are the full forward
    dynamics' rows; float and AutoDiffXd; compiled and generic."""
    from pydrake.autodiffutils import AutoDiffXd

    robot = load_robot("centauro_arm")
    model = ControllerModel.from_robot(robot)
    lay = model.layout
    ie, ir = lay.elastic_in_measured, lay.rigid_in_measured
    n = lay.n_measured
    system = GiustiController(
        model,
        "idpb",
        [8000.0],
        [1200.0],
        [60.0],
        [40.0],
        derivatives="estimate",
        measurement="link",
    )
    rng = np.random.default_rng(seed)
    q, v = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    K = np.array([s.stiffness_constant for s in model.springs])
    theta, theta_dot = q[ie] + rng.uniform(-0.01, 0.01, 4), v[ie] + rng.uniform(-0.3, 0.3, 4)
    xv = np.concatenate([q[ir] + rng.uniform(-0.05, 0.05, 3), v[ir] + rng.uniform(-1, 1, 3)])
    tau = np.zeros(n)
    tau[ie], tau[ir] = K * (theta - q[ie]), 100.0 * (xv[:3] - q[ir])
    tau_dot = np.zeros(n)
    tau_dot[ie], tau_dot[ir] = K * (theta_dot - v[ie]), 100.0 * (xv[3:] - v[ir])
    ref = DrakeRef(robot)

    def qdd_at(h):  # forward dynamics along q + h v, v + h qdd, tau + h tau_dot
        qdd0 = np.linalg.solve(ref.M(q), tau - ref.c(q, v) - ref.g(q))
        qh, vh = q + h * v + 0.5 * h * h * qdd0, v + h * qdd0
        return np.linalg.solve(ref.M(qh), tau + h * tau_dot - ref.c(qh, vh) - ref.g(qh))

    h = 1e-5
    qdd = qdd_at(0.0)
    q3 = (qdd_at(h) - qdd_at(-h)) / (2 * h)
    measured = np.concatenate([q, theta, v, theta_dot])
    est = np.concatenate([qdd, q3])
    est[ir] = 1e3  # the rigid rows of the port are ignored
    est[n + ir] = -1e3
    rows = system._block_derivatives(measured, xv, est)
    np.testing.assert_allclose(rows[ir], qdd[ir], rtol=1e-8, atol=1e-8, err_msg="qdd_r")
    np.testing.assert_allclose(
        rows[n + ir],
        q3[ir],
        rtol=1e-4,
        atol=1e-4 * np.abs(q3).max(),
        err_msg="q3_r (finite difference in time)",
    )
    ad = np.array([AutoDiffXd(x, [1.0]) for x in measured])
    rows_ad = system._block_derivatives(ad, xv.astype(object), est.astype(object))
    values = [r.value() if hasattr(r, "value") else float(r) for r in rows_ad]
    np.testing.assert_allclose(values, rows, rtol=1e-10, atol=1e-9, err_msg="AutoDiffXd vs float")
    # The compiled controller step uses the same rows (its u_v equals the generic one).
    ctx = system.CreateDefaultContext()
    system.get_input_port(0).FixValue(ctx, measured)
    system.get_input_port(1).FixValue(ctx, rng.uniform(-1, 1, 5 * n))
    system.GetInputPort("derivative_estimate").FixValue(ctx, est)
    ctx.SetContinuousState(xv)
    ad_sys = system.ToAutoDiffXd()
    ctx_ad = ad_sys.CreateDefaultContext()
    ctx_ad.SetTimeStateAndParametersFrom(ctx)
    for i in range(system.num_input_ports()):
        ad_sys.get_input_port(i).FixValue(ctx_ad, system.get_input_port(i).Eval(ctx))
    np.testing.assert_allclose(
        system.GetOutputPort("giusti_terms").Eval(ctx),
        [x.value() for x in ad_sys.GetOutputPort("giusti_terms").Eval(ctx_ad)],
        rtol=1e-10,
        atol=1e-8,
        err_msg="compiled vs generic step, block rows",
    )


def test_readings_diagnostic(tmp_path):
    """The readings diagnostic (not a claim) covers the five sampled loops; its shipped
    column (motor reading, block rows) is the claims' sliding linearization of the
    shipped scenarios and is stable; the link reading is unstable on every loop (the
    non-collocated finding); link damping stabilizes the link-reading PDFC."""
    from ej_drake.papers.giusti import readings as gr

    assert gr.readings(tmp_path) == []  # a diagnostic: no claims
    md = (tmp_path / "giusti_readings.md").read_text()
    rows = [r for r in md.splitlines() if r.startswith("| ") and not r.startswith("| loop")]
    names = [r.split("|")[1].strip() for r in rows]
    loops = list(gr.loops())
    assert names == loops + loops, names
    assert gr.READINGS[0] == ("motor", "block")
    # The first cell against Drake's Linearize of the shipped sawing PDFC's continuous
    # counterpart, sliding, done here without the experiment's helpers.
    from pydrake.systems.framework import InputPortSelection, OutputPortSelection
    from pydrake.systems.primitives import Linearize

    from ej_drake.analysis.loop import analysis_scenario
    from ej_drake.scenario import build_scenario, load_scenario

    built = build_scenario(
        analysis_scenario(load_scenario("giusti_sawing_pdfc")),
        control_period=0.0,
        plant_robot=lambda r: r.without_coulomb(),
    )
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    eig = np.linalg.eigvals(
        Linearize(
            built.diagram,
            ctx,
            InputPortSelection.kNoInput,
            OutputPortSelection.kNoOutput,
            equilibrium_check_tolerance=1e12,
        ).A()
    )
    k = int(np.argmax(eig.real))
    cell = rows[0].split("|")[2].strip()
    assert cell == f"{eig[k].real:+.2f} ± {abs(eig[k].imag):.0f}j", (cell, eig[k])
    for r in rows[:5]:
        cells = [float(c.split("±")[0]) for c in r.split("|")[2:6]]
        assert cells[0] < 0, f"shipped reading unstable: {r}"
        assert cells[2] > 0 and cells[3] > 0, f"link reading stable: {r}"
    pdfc_damped = [float(c.split("±")[0]) for c in rows[5].split("|")[2:7]]
    assert pdfc_damped[0] > 0 > pdfc_damped[-1], rows[5]
    assert (tmp_path / "giusti_readings.png").stat().st_size > 10_000


def test_shipped_fast_fwd_idpb_loop_is_hurwitz_sliding():
    """The continuous counterpart of the shipped 1 kHz fwd-ID/PB loop (motor readings,
    block rows, Kalman filter's continuous equivalent) linearized at its start with
    the motors sliding (no Coulomb slope) is Hurwitz; with the link reading it is
    not (the non-collocated feedback)."""
    from pydrake.systems.framework import InputPortSelection, OutputPortSelection
    from pydrake.systems.primitives import Linearize

    from ej_drake.analysis.loop import analysis_scenario
    from ej_drake.papers.giusti.setup import variant
    from ej_drake.scenario import build_scenario, load_scenario

    shipped = load_scenario("giusti_fast_fwd_idpb")
    for side, stable in (("motor", True), ("link", False)):
        v = variant(shipped, "fwd_idpb", controller={"measurement": side})
        built = build_scenario(
            analysis_scenario(v), control_period=0.0, robot_map=lambda r: r.without_coulomb()
        )
        ctx = built.diagram.CreateDefaultContext()
        built.set_initial_conditions(ctx)
        assert ctx.num_discrete_state_groups() == 0
        A = Linearize(
            built.diagram,
            ctx,
            InputPortSelection.kNoInput,
            OutputPortSelection.kNoOutput,
            equilibrium_check_tolerance=1e12,
        ).A()
        re = np.linalg.eigvals(A).real.max()
        assert (re < 0) == stable, f"{side} reading: rightmost Re {re:+.3f}"


# -------------------------------------------- independent references (issue 19)
def test_sawing_lambda_schedule_reaches_the_torque():
    """The shipped sawing scenario through the experiment's variant (fwd-ID/PB, as
    the claim runs it): Lambda 100 % before 7 s, 50 % on [7, 14), 25 % after. With
    the same inputs at every time, u = u_0 - J K^-1 Lambda(t) r, so u(3) = u(6.999),
    u(7) = u(13.999), and (u(3) - u(10)) / (u(10) - u(17)) = (1 - 0.5) / (0.5 - 0.25)
    = 2 on every joint whose Lambda r term is not negligible."""
    from ej_drake.papers.giusti.setup import variant
    from ej_drake.scenario import load_scenario

    v = variant(
        load_scenario("giusti_sawing_pdfc"),
        "fwd_idpb",
        controller={"derivatives": "estimate"},
        control_period=0.0,
    )
    c = v.scenario.controller
    assert list(c.lam_times) == [7.0, 14.0] and list(c.lam_scales) == [0.5, 0.25], c
    from ej_drake.controllers.model import ControllerModel
    from ej_drake.controllers.registry import build_controller

    model = ControllerModel.from_robot("centauro_arm")
    system = build_controller(c, model, 0.0)
    rng = np.random.default_rng(2)
    q = rng.uniform(-0.5, 0.5, 7)
    measured = np.concatenate([q, q[:4] + 1e-3, rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 4)])
    ctx = system.CreateDefaultContext()
    system.GetInputPort("measured_state").FixValue(ctx, measured)
    system.GetInputPort("desired").FixValue(ctx, rng.uniform(-1, 1, 35))
    system.GetInputPort("derivative_estimate").FixValue(ctx, rng.uniform(-3, 3, 14))
    ctx.SetContinuousState(np.concatenate([q[4:] + 0.01, np.zeros(3)]))

    def u(t):
        ctx.SetTime(t)
        return system.GetOutputPort("giusti_terms").Eval(ctx).copy()

    u3, u10, u17 = u(3.0), u(10.0), u(17.0)
    np.testing.assert_array_equal(u(6.999), u3)
    np.testing.assert_array_equal(u(7.0), u10)
    np.testing.assert_array_equal(u(13.999), u10)
    np.testing.assert_array_equal(u(14.0), u17)
    big = np.abs(u3 - u10) > 1e-6 * np.abs(u3).max()
    assert big.sum() >= 4, (u3, u10)
    np.testing.assert_allclose(
        (u3 - u10)[big] / (u10 - u17)[big],
        2.0,
        rtol=1e-9,
        err_msg="Lambda(t) = 1, 0.5, 0.25 times the same r",
    )


@pytest.mark.parametrize("law", ["idpb", "fwd_idpb"])
@pytest.mark.parametrize("measurement", ["motor", "link"])
def test_mixed_arm_virtual_joint_law_matches_closed_form(mixed_model, law, measurement):
    """The two-link arm with an elastic joint 1 and a rigid joint 2 (a virtual elastic
    joint of stiffness K_v and inertia J_v in the controller, Giusti Sec. IV-A): the
    closed form written here from Drake's M, C, g (finite differences in time), with
    the virtual motor's theta_v, theta_v_dot in place of the rigid joint's motor, and
    (15)-(16) from the spring torques K (theta - q); then u_r = K_v (theta_v - q_r)
    + f_r is applied and the law's rigid row drives the virtual motor."""
    lay = mixed_model.layout
    assert list(lay.elastic_in_measured) == [0] and list(lay.rigid_in_measured) == [1]
    kv, jv = 100.0, 1e-3
    ref = DrakeRef(mixed_model.robot)
    rng = np.random.default_rng(4)
    q, v = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
    th1, thd1 = q[0] + 0.01, v[0] + 0.3
    xv = np.array([q[1] + 0.02, v[1] - 0.4])  # theta_v, theta_v_dot
    desired = rng.uniform(-1, 1, 10)
    q_d, qd_d, qdd_d, q3_d, q4_d = desired.reshape(5, 2)
    K = np.array([mixed_model.springs[0].stiffness_constant, kv])
    J = np.array([mixed_model.motor_inertia[0], jv])
    JK = J / K
    theta, theta_dot = np.array([th1, xv[0]]), np.array([thd1, xv[1]])
    M = ref.M(q)
    qdd = np.linalg.solve(M, K * (theta - q) - ref.c(q, v) - ref.g(q))
    _, bracket, _ = ref.id_along([q, v, qdd, 0 * q])
    q3 = np.linalg.solve(M, K * (theta_dot - v) - bracket)
    w = np.array([thd1, v[1]]) if measurement == "motor" else v  # fed-back velocity
    e, e_d, e_dd, e3 = q - q_d, w - qd_d, qdd - qdd_d, q3 - q3_d
    k1, k2, k3, lam = KCB1, KCB2, KCB3, np.array(LAM)
    qa3 = -q3_d + k3 * e_dd + k2 * e_d + k1 * e
    qa4 = -q4_d + k3 * e3 + k2 * e_dd + k1 * e_d
    r = q3 + qa3
    if law == "idpb":
        tau, _, tdd = ref.id_along([q, w, qdd, q3, 0 * q])
        ej = JK * tdd + J * qdd + tau
    else:
        tau, _, tdd = ref.id_along([q_d, qd_d, qdd_d, q3_d, 0 * q])
        ej = JK * tdd + J * qdd_d + tau
    u_law = ej - JK * (M @ qa4 + ref.C_times(q, w, r) + lam * r)
    f = mixed_model.motor_viscous * np.array([thd1, v[1]]) + mixed_model.motor_coulomb * np.tanh(
        np.array([thd1, v[1]]) / mixed_model.coulomb_velocity_scale
    )
    expected_u = np.array([u_law[0] + f[0], kv * (xv[0] - q[1]) + f[1]])
    system = GiustiController(
        mixed_model,
        law,
        KCB1,
        KCB2,
        KCB3,
        LAM,
        friction="measured",
        measurement=measurement,
        virtual_stiffness=kv,
        virtual_inertia=jv,
    )
    ctx = system.CreateDefaultContext()
    system.get_input_port(0).FixValue(ctx, np.array([q[0], q[1], th1, v[0], v[1], thd1]))
    system.get_input_port(1).FixValue(ctx, desired)
    ctx.SetContinuousState(xv)
    terms = system.GetOutputPort("giusti_terms").Eval(ctx)
    np.testing.assert_allclose(
        terms[:2],
        expected_u,
        rtol=1e-5,
        atol=1e-5 * np.abs(expected_u).max(),
        err_msg="applied torques",
    )
    np.testing.assert_allclose(
        terms[2], u_law[1], rtol=1e-5, atol=1e-5 * abs(u_law[1]), err_msg="virtual motor input u_v"
    )
    # The virtual motor obeys J_v theta_v'' + K_v (theta_v - q_r) = u_v.
    xdot = system.EvalTimeDerivatives(ctx).CopyToVector()
    np.testing.assert_allclose(
        xdot,
        [xv[1], (u_law[1] - kv * (xv[0] - q[1])) / jv],
        rtol=1e-5,
        atol=1e-3,
        err_msg="virtual motor dynamics",
    )


def test_scenario_default_virtual_joint_is_the_papers(mixed_model):
    """A scenario that names no virtual joint gets Giusti Sec. IV-A's: K_v = 100 Nm/rad,
    J_v = 1e-3 kg m^2 (written here, not read from the code). Checked on the virtual
    motor's dynamics J_v theta_v'' + K_v (theta_v - q_r) = u_v of the controller that
    the scenario entry builds."""
    from ej_drake.controllers.giusti import IdPb, build_giusti

    kv, jv = 100.0, 1e-3
    system = build_giusti(IdPb(kcb1=KCB1, kcb2=KCB2, kcb3=KCB3, lam=LAM), mixed_model)
    ctx = system.CreateDefaultContext()
    rng = np.random.default_rng(7)
    q, v = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
    system.get_input_port(0).FixValue(
        ctx, np.array([q[0], q[1], q[0] + 0.01, v[0], v[1], v[0] + 0.2])
    )
    system.get_input_port(1).FixValue(ctx, rng.uniform(-1, 1, 10))
    xv = np.array([q[1] + 0.03, v[1] - 0.2])
    ctx.SetContinuousState(xv)
    u_v = system.GetOutputPort("giusti_terms").Eval(ctx)[2]
    xdot = system.EvalTimeDerivatives(ctx).CopyToVector()
    np.testing.assert_allclose(
        xdot,
        [xv[1], (u_v - kv * (xv[0] - q[1])) / jv],
        rtol=1e-9,
        atol=1e-9,
        err_msg="virtual joint of a default scenario entry",
    )
