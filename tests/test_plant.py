"""The elastic-joint plant against independent computations (issue 2 tests)."""

import copy

import numpy as np
import pytest
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import ConstantVectorSource, Linearize

from ej_drake.plant import make_elastic_plant
from ej_drake.robot import PassiveElastic, Rigid, load_robot, make_multibody_plant, robot_names
from ej_drake.robot.spec import make_spring

ALL_ROBOTS = ["single_joint", "single_joint_fsj", "hand_arm", "flexible_base_arm", "centauro_arm"]


def test_all_robots_shipped():
    assert set(ALL_ROBOTS) <= set(robot_names()), robot_names()


def lossless(name):
    """The robot with every friction and damping term set to zero."""
    robot = copy.deepcopy(load_robot(name))
    for js in robot.spec.joints.values():
        for field in (
            "motor_viscous",
            "motor_coulomb",
            "link_damping",
            "spring_damping",
            "damping",
        ):
            if hasattr(js, field):
                setattr(js, field, 0.0)
    return robot


def no_self_contact(ep):
    """Exclude all collisions (an energy test must not lose energy to contact)."""
    inspector = ep.scene_graph.model_inspector()
    ids = inspector.GetAllGeometryIds()
    ep.scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(GeometrySet(ids))
    )


def _energy_drift(name, horizon):
    """(largest |E(t) - E(0)|, E(0), largest kinetic energy) of the lossless robot
    with zero motor torque from a seeded random state, RK5 at 1e-11, E sampled
    every 0.1 s for ``horizon`` seconds."""
    ep = make_elastic_plant(lossless(name))
    no_self_contact(ep)
    b = DiagramBuilder()
    b.AddSystem(ep.diagram)
    zero = b.AddSystem(ConstantVectorSource(np.zeros(ep.layout.n_measured)))
    b.Connect(zero.get_output_port(), ep.diagram.GetInputPort("motor_torque"))
    d = b.Build()
    sim = Simulator(d)
    ctx = sim.get_mutable_context()
    rng = np.random.default_rng(0)
    lay = ep.layout
    q0 = ep.plant.GetPositions(ep.plant.GetMyContextFromRoot(ctx)) + 0.3 * rng.uniform(-1, 1, lay.n)
    theta0 = q0[lay.elastic] + 0.05 * rng.uniform(-1, 1, lay.n_elastic)
    ep.set_state(ctx, q0, theta=theta0)
    ApplySimulatorConfig(
        SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-11, max_step_size=1e-3),
        sim,
    )
    sim.Initialize()
    e0 = ep.energy(ctx)
    drift, moving = 0.0, 0.0
    for t in np.linspace(0.1, horizon, round(horizon / 0.1)):
        sim.AdvanceTo(t)
        drift = max(drift, abs(ep.energy(ctx) - e0))
        pc = ep.plant.GetMyContextFromRoot(ctx)
        v = ep.plant.GetVelocities(pc)
        moving = max(moving, 0.5 * v @ ep.plant.CalcMassMatrix(pc) @ v)
    return drift, e0, moving


@pytest.mark.parametrize(
    "name, horizon",
    [
        pytest.param("hand_arm", 5.0, marks=pytest.mark.slow),
        pytest.param("centauro_arm", 5.0, marks=pytest.mark.slow),
        ("hand_arm", 1.0),
        ("centauro_arm", 1.0),
    ],
)
def test_energy_conserved_without_input_or_losses(name, horizon):
    """The 5 s runs are the slow suite's (centauro_arm's takes ~40 s); the fast
    suite runs the first second with the same thresholds."""
    drift, e0, moving = _energy_drift(name, horizon)
    assert moving > 1e-2, f"{name}: the test motion is too small to test anything ({moving} J)"
    rel = drift / max(abs(e0), moving)
    assert rel <= 1e-6, f"{name}: energy drift {drift:.3e} J, relative {rel:.3e} > 1e-6"


def test_spring_damping_dissipates_its_power():
    """With spring damping as the only loss (centauro_arm, 0.05 Nms/rad on joints
    1-4), E(0) - E(T) = integral of d_s phi_dot^2 (trapezoid on a 0.1 ms grid), and
    the spring_torque output is psi(phi) + d_s phi_dot."""
    robot = lossless("centauro_arm")
    for js in robot.spec.joints.values():
        if hasattr(js, "spring_damping"):
            js.spring_damping = 0.05
    ep = make_elastic_plant(robot)
    no_self_contact(ep)
    b = DiagramBuilder()
    b.AddSystem(ep.diagram)
    zero = b.AddSystem(ConstantVectorSource(np.zeros(ep.layout.n_measured)))
    b.Connect(zero.get_output_port(), ep.diagram.GetInputPort("motor_torque"))
    sim = Simulator(b.Build())
    ctx = sim.get_mutable_context()
    lay = ep.layout
    rng = np.random.default_rng(4)
    q0 = 0.3 * rng.uniform(-1, 1, lay.n)
    ep.set_state(ctx, q0, theta=q0[lay.elastic] + 0.01 * rng.uniform(-1, 1, lay.n_elastic))
    ApplySimulatorConfig(
        SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-11, max_step_size=1e-4),
        sim,
    )
    sim.Initialize()
    cfg = ep.motor_side._cfg
    sensor = ep.diagram.GetOutputPort("spring_torque")
    dctx = ep.diagram.GetMyContextFromRoot(ctx)

    def power_and_check():
        pc = ep.plant.GetMyContextFromRoot(ctx)
        q, v = ep.plant.GetPositions(pc), ep.plant.GetVelocities(pc)
        x = ep.diagram.GetOutputPort("motor_state").Eval(dctx)
        th, thd = x[: lay.n_elastic], x[lay.n_elastic :]
        phid = thd - v[lay.elastic]
        expect = cfg.spring_torques(th - q[lay.elastic]) + cfg.d_s * phid
        np.testing.assert_allclose(sensor.Eval(dctx), expect, rtol=1e-12, atol=1e-12)
        return float(cfg.d_s @ phid**2)

    e0, p_prev, dissipated = ep.energy(ctx), power_and_check(), 0.0
    h = 1e-4
    for k in range(1, 3001):
        sim.AdvanceTo(k * h)
        p = power_and_check()
        dissipated += 0.5 * h * (p + p_prev)
        p_prev = p
    drop = e0 - ep.energy(ctx)
    assert dissipated > 1e-4, f"the test motion dissipates too little ({dissipated:.2e} J)"
    assert abs(drop - dissipated) <= 1e-2 * dissipated, (drop, dissipated)


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_link_accelerations_match_separate_multibody_plant(name):
    """qdd of the plant = M^-1 (tau_joint + tau_ext - C v - g - D v), computed
    from a separate MultibodyPlant context and the spec."""
    robot = load_robot(name)
    ep = make_elastic_plant(robot)
    ref = make_multibody_plant(robot)
    rc = ref.CreateDefaultContext()
    ctx = ep.diagram.CreateDefaultContext()
    lay = ep.layout
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(-1, 1, lay.n) * 0.8
        v = rng.uniform(-1, 1, lay.n)
        theta = q[lay.elastic] + 0.02 * rng.uniform(-1, 1, lay.n_elastic)
        thd = rng.uniform(-1, 1, lay.n_elastic)
        u = rng.uniform(-5, 5, lay.n_measured)
        ext = rng.uniform(-2, 2, lay.n)
        ep.set_state(ctx, q, v, theta, thd)
        ep.diagram.GetInputPort("motor_torque").FixValue(ctx, u)
        ep.diagram.GetInputPort("external_torque").FixValue(ctx, ext)
        xdot = ep.diagram.EvalTimeDerivatives(ctx).CopyToVector()
        # Drake's diagram state order: plant [q; v], then motor_side [theta; theta_dot].
        qdd = xdot[lay.n : 2 * lay.n]

        ref.SetPositionsAndVelocities(rc, np.concatenate([q, v]))
        M = ref.CalcMassMatrix(rc)
        c = ref.CalcBiasTerm(rc)
        g = -ref.CalcGravityGeneralizedForces(rc)
        tau = ext.copy()
        for k, i in enumerate(lay.elastic):
            tau[i] += make_spring(lay.specs[i].spring).torque(theta[k] - q[i])
            tau[i] += lay.specs[i].spring_damping * (thd[k] - v[i])
        for k, i in enumerate(lay.rigid):
            s = lay.specs[i]
            scale = robot.spec.coulomb_velocity_scale
            f = s.motor_viscous * v[i] + s.motor_coulomb * np.tanh(v[i] / scale)
            tau[i] += u[lay.rigid_in_measured[k]] - f
        for i in lay.passive:
            s = lay.specs[i]
            tau[i] -= make_spring(s.spring).torque(q[i]) + s.damping * v[i]
        damping = np.array([ref.GetJointByName(n).default_damping() for n in lay.names])
        expected = np.linalg.solve(M, tau - c - g - damping * v)
        np.testing.assert_allclose(
            qdd,
            expected,
            rtol=1e-9,
            atol=1e-9 * (1 + np.abs(expected).max()),
            err_msg=f"{name}: link accelerations differ",
        )


def test_single_joint_linearization_frequency():
    robot = copy.deepcopy(load_robot("single_joint"))
    robot.spec.gravity = [0.0, 0.0, 0.0]
    ep = make_elastic_plant(robot)
    ctx = ep.diagram.CreateDefaultContext()
    ep.set_state(ctx, [0.0])
    ep.diagram.GetInputPort("motor_torque").FixValue(ctx, [0.0])
    ep.diagram.GetInputPort("external_torque").FixValue(ctx, [0.0])
    lin = Linearize(ep.diagram, ctx, InputPortSelection.kNoInput, OutputPortSelection.kNoOutput)
    eig = np.linalg.eigvals(lin.A())
    K = robot.spec.joints["joint"].spring.stiffness
    B = robot.spec.joints["joint"].motor_inertia
    mbp = make_multibody_plant(robot)
    M = mbp.CalcMassMatrix(mbp.CreateDefaultContext())[0, 0]
    omega = np.sqrt(K * (1 / M + 1 / B))
    np.testing.assert_allclose(
        np.abs(eig.imag).max(), omega, rtol=1e-6, err_msg=f"eigenvalues {eig}"
    )
    np.testing.assert_allclose(np.abs(eig.real).max(), 0.0, atol=1e-9, err_msg=f"{eig}")


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_autodiff_plant_matches_float_plant_and_finite_differences(name):
    """The AutoDiffXd plant (the one Linearize uses): its time derivatives equal the
    float plant's at a random state, and their gradients with respect to the state
    and the motor torque equal central differences of the float plant."""
    from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

    ep = make_elastic_plant(name)
    d = ep.diagram
    ad = d.ToAutoDiffXd()
    lay = ep.layout
    ctx = d.CreateDefaultContext()
    rng = np.random.default_rng(8)
    q = 0.3 * rng.uniform(-1, 1, lay.n)
    ep.set_state(
        ctx,
        q,
        rng.uniform(-1, 1, lay.n),
        q[lay.elastic] + 0.02 * rng.uniform(-1, 1, lay.n_elastic),
        rng.uniform(-1, 1, lay.n_elastic),
    )
    x0 = ctx.get_continuous_state_vector().CopyToVector()
    u0 = rng.uniform(-5, 5, lay.n_measured)
    nx, nu = len(x0), len(u0)

    def f(x, u):
        ctx.SetContinuousState(x)
        d.GetInputPort("motor_torque").FixValue(ctx, u)
        return d.EvalTimeDerivatives(ctx).CopyToVector()

    xu = InitializeAutoDiff(np.concatenate([x0, u0])).ravel()
    ctx_ad = ad.CreateDefaultContext()
    ctx_ad.SetContinuousState(xu[:nx])
    ad.GetInputPort("motor_torque").FixValue(ctx_ad, xu[nx:])
    xdot_ad = ad.EvalTimeDerivatives(ctx_ad).CopyToVector()
    xdot = f(x0, u0)
    np.testing.assert_allclose(
        ExtractValue(xdot_ad).ravel(),
        xdot,
        rtol=1e-10,
        atol=1e-10,
        err_msg=f"{name}: AutoDiffXd vs float derivatives",
    )
    h = 1e-6
    fd = np.column_stack(
        [
            (f(x0 + h * e[:nx], u0 + h * e[nx:]) - f(x0 - h * e[:nx], u0 - h * e[nx:])) / (2 * h)
            for e in np.eye(nx + nu)
        ]
    )
    grad = ExtractGradient(xdot_ad)
    np.testing.assert_allclose(
        grad,
        fd,
        rtol=1e-5,
        atol=1e-5 * max(1.0, np.abs(fd).max()),
        err_msg=f"{name}: d xdot / d(x, u) vs central differences",
    )
    assert np.abs(grad).max() > 1.0, "no derivative information"


def test_spec_kinds_are_what_the_models_say():
    lay = make_elastic_plant("centauro_arm").layout
    assert lay.kinds == ["elastic"] * 4 + ["rigid"] * 3, lay.kinds
    lay = make_elastic_plant("flexible_base_arm").layout
    assert lay.kinds.count("passive") == 1 and lay.n_measured == 3, lay.kinds
    spec = load_robot("flexible_base_arm").spec
    passive = [n for n in lay.names if isinstance(spec.joints[n], PassiveElastic)]
    assert passive == [lay.names[lay.passive[0]]], passive
    assert all(isinstance(spec.joints[n], Rigid) for n in lay.measured_names())
    hand = make_elastic_plant("hand_arm").layout
    assert hand.kinds == ["elastic"] * 4, hand.kinds


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_compiled_motor_side_equals_generic_path(name):
    """The numba float path of MotorSide and the generic (AutoDiffXd-capable)
    numpy path give the same motor rates and link torques."""
    ep = make_elastic_plant(name)
    cfg = ep.motor_side._cfg
    assert cfg.fast is not None, f"{name}: shipped springs should take the compiled path"
    ctx = ep.diagram.CreateDefaultContext()
    lay = ep.layout
    rng = np.random.default_rng(3)
    sc = ep.motor_side.GetMyContextFromRoot(ctx)
    port = ep.motor_side.GetOutputPort("rates_and_force")
    for with_ext in (False, True):
        q = rng.uniform(-1, 1, lay.n)
        ep.set_state(
            ctx,
            q,
            rng.uniform(-2, 2, lay.n),
            q[lay.elastic] + 0.05 * rng.uniform(-1, 1, lay.n_elastic),
            rng.uniform(-0.05, 0.05, lay.n_elastic),
        )
        ep.diagram.GetInputPort("motor_torque").FixValue(ctx, rng.uniform(-9, 9, lay.n_measured))
        if with_ext:
            ep.diagram.GetInputPort("external_torque").FixValue(ctx, rng.uniform(-3, 3, lay.n))
        fast = port.Eval(sc).copy()
        saved, cfg.fast = cfg.fast, None
        try:
            ctx.SetTime(ctx.get_time() + 1.0)  # invalidate the cached output
            generic = port.Eval(sc).copy()
        finally:
            cfg.fast = saved
        np.testing.assert_allclose(
            fast, generic, rtol=1e-13, atol=1e-12, err_msg=f"{name}: compiled vs generic"
        )
