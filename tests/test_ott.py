"""Ott et al. (IROS 2006): the flexible-base Cartesian compliance controller (issue 6)."""

import copy
import textwrap

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.systems.framework import LeafSystem

from ej_drake.controllers.model import ControllerModel
from ej_drake.controllers.ott import OttCompliance, OttComplianceController, OttTask
from ej_drake.controllers.ott.assumptions import AssumptionError, hessians
from ej_drake.robot import models_dir
from ej_drake.scenario import build_scenario, load_scenario, scenarios_dir, simulate
from ej_drake.scenario.schema import LoadedScenario

Q0 = np.array([2.0943951023931953, -2.0943951023931953, -1.5707963267948966])
SET_POINT = np.array([0.2, 0.6464101615137755, -1.5707963267948966])
K_D = np.array([100.0, 100.0, 50.0])
D_D = np.array([20.0, 20.0, 10.0])


@pytest.fixture(scope="module")
def model():
    return ControllerModel.from_robot("flexible_base_arm")


@pytest.fixture(scope="module")
def controller(model):
    return OttComplianceController(model, OttCompliance(iterations=3))


def _flexible_base_robot(tmp_path, stiffness):
    src = (models_dir() / "flexible_base_arm" / "robot.yaml").read_text()
    text = src.replace("stiffness: 10000.0", f"stiffness: {stiffness}").replace(
        "model: flexible_base_arm.urdf",
        f"model: {models_dir() / 'flexible_base_arm' / 'flexible_base_arm.urdf'}",
    )
    assert text != src
    path = tmp_path / "soft_base.yaml"
    path.write_text(text)
    return path


def test_task_coordinates_are_x_z_angle(controller):
    task = controller.task
    assert task.mode == "planar" and task.n_task == 3
    np.testing.assert_allclose(task.default_set_point, SET_POINT, atol=1e-12)
    np.testing.assert_allclose(task.normal, [0, -1, 0], atol=1e-12)


def test_fixed_point_of_T_satisfies_7(controller):
    """x_b-bar from Ott (9) run to convergence satisfies Ott (7) to 1e-10 Nm."""
    task = controller.task
    rng = np.random.default_rng(1)
    for _ in range(10):
        theta = Q0 + rng.uniform(-0.5, 0.5, 3)
        f0 = SET_POINT + rng.uniform(-0.3, 0.3, 3)
        x = task.base_estimate(theta, f0, K_D, iterations=100, tolerance=1e-14)
        e, J, g = task.evaluate(task.assemble(x, theta), f0)
        ip = task.passive
        res = g[ip] + task.K_b @ x - J[:, ip].T @ (K_D * e)
        np.testing.assert_allclose(res, 0.0, atol=1e-10, err_msg=f"(7) at theta={theta}")
        # the tolerance mode stops at the fixed point too
        x_tol = task.base_estimate(theta, f0, K_D, iterations=50, tolerance=1e-9)
        assert task.k_norm(x_tol - x) < 1e-9 * 0.05, (x_tol, x)
        # k steps from x_0 = 0 approach it at the contraction rate (< 0.05 here).
        x3 = task.base_estimate(theta, f0, K_D, iterations=3)
        assert abs(x3[0] - x[0]) <= 0.05**3 * abs(x[0]) + 1e-15, (x3, x)


def test_task_jacobian_matches_finite_differences(controller, tmp_path):
    task = controller.task
    q = np.r_[0.003, Q0 + 0.1]
    e, J, _ = task.evaluate(q, SET_POINT)
    h = 1e-7
    J_fd = np.column_stack(
        [
            (task.evaluate(q + h * d, SET_POINT)[0] - task.evaluate(q - h * d, SET_POINT)[0])
            / (2 * h)
            for d in np.eye(4)
        ]
    )
    np.testing.assert_allclose(J, J_fd, atol=1e-7, err_msg="planar de/dq")
    # spatial (6-D, rotation-vector error) on a rigid version of the 3-D hand_arm
    arm = models_dir() / "hand_arm" / "hand_arm.urdf"
    joints = ["shoulder_flexion", "shoulder_abduction", "upper_arm_rotation", "elbow_flexion"]
    path = tmp_path / "rigid_arm.yaml"
    path.write_text(
        textwrap.dedent(f"""
        description: rigid 4-DoF arm
        model: {arm}
        base_body: stand
        joints:
        """)
        + "".join(f"  {j}: !Rigid {{}}\n" for j in joints)
    )
    task3 = OttTask(ControllerModel.from_robot(path), "hand", "spatial")
    assert task3.mode == "spatial" and task3.n_task == 6
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.uniform(-1, 1, 4)
        f0 = task3.pose(rng.uniform(-1, 1, 4))
        _, J, _ = task3.evaluate(q, f0)
        J_fd = np.column_stack(
            [
                (task3.evaluate(q + h * d, f0)[0] - task3.evaluate(q - h * d, f0)[0]) / (2 * h)
                for d in np.eye(4)
            ]
        )
        np.testing.assert_allclose(J, J_fd, atol=2e-6, err_msg="spatial de/dq")


def test_hessians_match_finite_differences(controller):
    model = controller.task.model
    task_ad = OttTask(model, "ee", "auto", model.plant.ToAutoDiffXd())
    task = controller.task
    q = np.r_[0.01, Q0 + 0.2]
    H_g, H_c = hessians(task_ad, q, SET_POINT, K_D)
    h = 1e-6

    def grads(x):
        qq = q.copy()
        qq[0] = x
        e, J, g = task.evaluate(qq, SET_POINT)
        return g[0], J[:, 0] @ (K_D * e)

    (gp, cp), (gm, cm) = grads(q[0] + h), grads(q[0] - h)
    np.testing.assert_allclose(H_g[0, 0], (gp - gm) / (2 * h), rtol=1e-6, err_msg="H_g")
    np.testing.assert_allclose(H_c[0, 0], (cp - cm) / (2 * h), rtol=1e-6, err_msg="H_c")


def test_assumptions_hold_for_the_paper_base(controller):
    rep = controller.assumptions
    assert rep.holds, rep
    assert 0 < rep.alpha_g < 0.05 and 0 < rep.alpha_c < 0.05, rep
    assert rep.contraction <= rep.alpha_g + rep.alpha_c + 1e-12, rep


def test_assumption_check_refuses_a_too_soft_base(tmp_path):
    soft = ControllerModel.from_robot(_flexible_base_robot(tmp_path, 50.0))
    with pytest.raises(AssumptionError) as err:
        OttComplianceController(soft, OttCompliance(assumption_samples=64))
    msg = str(err.value)
    for word in ("alpha_g", "alpha_c", "stiffer", "K_d softer", "override_assumptions"):
        assert word in msg, msg
    # an explicit override builds it, and the report is kept
    c = OttComplianceController(
        soft, OttCompliance(assumption_samples=64, override_assumptions=True)
    )
    assert not c.assumptions.holds and c.assumptions.alpha_g >= 1.0, c.assumptions
    # the reference controller needs no contraction
    OttComplianceController(soft, OttCompliance(reference=True))


def test_controller_reads_only_arm_joints(controller):
    """The controller's inputs are the contract's; changing the (unmeasured) base
    deflection with the arm joints fixed leaves the torque bitwise unchanged,
    although the base changes the true gravity and Jacobians."""
    loaded = load_scenario(scenarios_dir() / "ott_move_3iter.yaml")
    built = build_scenario(loaded)
    c = built.controller
    ports = {
        c.get_input_port(i).get_name(): c.get_input_port(i).size()
        for i in range(c.num_input_ports())
    }
    assert ports == {"measured_state": 6, "desired": 15}, ports
    ctx = built.diagram.CreateDefaultContext()
    torques, gravities = [], []
    for x_b in (0.0, 0.02):
        q = np.r_[x_b, Q0 + 0.05]
        built.plant.set_state(ctx, q, v=np.array([0.3, 0.1, -0.2, 0.05]))
        torques.append(c.GetOutputPort("motor_torque").Eval(c.GetMyContextFromRoot(ctx)).copy())
        gravities.append(built.plant.gravity_torque(ctx, q))
    assert np.max(np.abs(gravities[0][1:] - gravities[1][1:])) > 0.1, gravities
    np.testing.assert_array_equal(torques[0], torques[1], err_msg="torque depends on x_b")


def test_autodiff_controller_matches_float(controller):
    ad = controller.ToAutoDiffXd()
    x = np.r_[Q0 + 0.1, 0.2, -0.1, 0.3]
    d = np.zeros(15)
    d[0] = 0.1
    ctx, ctx_ad = controller.CreateDefaultContext(), ad.CreateDefaultContext()
    controller.GetInputPort("desired").FixValue(ctx, d)
    ad.GetInputPort("desired").FixValue(ctx_ad, d)
    controller.GetInputPort("measured_state").FixValue(ctx, x)
    ad.GetInputPort("measured_state").FixValue(ctx_ad, InitializeAutoDiff(x).ravel())
    u = controller.GetOutputPort("motor_torque").Eval(ctx)
    u_ad = ad.GetOutputPort("motor_torque").Eval(ctx_ad)
    np.testing.assert_allclose(ExtractValue(u_ad).ravel(), u, rtol=0, atol=1e-12)
    h = 1e-6
    J_fd = []
    for k in range(6):
        dx = np.zeros(6)
        dx[k] = h
        vals = []
        for s in (1, -1):
            controller.GetInputPort("measured_state").FixValue(ctx, x + s * dx)
            vals.append(controller.GetOutputPort("motor_torque").Eval(ctx).copy())
        J_fd.append((vals[0] - vals[1]) / (2 * h))
    np.testing.assert_allclose(
        ExtractGradient(u_ad), np.array(J_fd).T, rtol=1e-5, atol=1e-4, err_msg="d tau / dx"
    )


def test_sampled_control_runs():
    """With a control period the builder puts a ZeroOrderHold after the controller."""
    loaded = load_scenario(scenarios_dir() / "ott_torque_3iter.yaml")
    built = build_scenario(loaded, control_period=0.001)
    assert built.zoh is not None
    log = simulate(built, duration=0.05)
    assert np.all(np.isfinite(log.motor_torque)) and np.max(np.abs(log.v)) < 1e-3, log.v[-1]


def test_reference_controller_has_zero_estimate(model):
    c = OttComplianceController(model, OttCompliance(reference=True))
    ctx = c.CreateDefaultContext()
    c.GetInputPort("measured_state").FixValue(ctx, np.r_[Q0, 0, 0, 0])
    c.GetInputPort("desired").FixValue(ctx, np.zeros(15))
    np.testing.assert_array_equal(c.GetOutputPort("base_estimate").Eval(ctx), [0.0])


def test_bad_config_is_refused(model):
    with pytest.raises(ValueError, match="frame"):
        OttComplianceController(model, OttCompliance(frame="nope", reference=True))
    with pytest.raises(ValueError, match="set_point"):
        OttComplianceController(model, OttCompliance(set_point=[0.1, 0.2], reference=True))
    with pytest.raises(ValueError, match="stiffness"):
        OttComplianceController(model, OttCompliance(stiffness=[1.0, 2.0], reference=True))
    with pytest.raises(ValueError, match="elastic"):
        OttComplianceController(ControllerModel.from_robot("single_joint"), OttCompliance())


def test_equilibrium_conditions_19_to_22_at_simulated_steady_state():
    """A 2 cm set point step under a constant end-effector wrench F_ext (Ott (2)):
    at the simulated steady state (19)-(22) hold."""
    loaded = load_scenario(scenarios_dir() / "ott_move_5iter.yaml")
    sc = copy.deepcopy(loaded.scenario)
    sc.duration = 20.0
    sc.log_period = 0.05
    from ej_drake.trajectories import Hold

    sc.trajectory = Hold(positions=[0.02, -0.01, 0.0])
    F_ext = np.array([2.0, -3.0, 1.5])  # N, N, Nm in (x, z, angle)
    _check_equilibrium_19_to_22(
        LoadedScenario(sc, loaded.path),
        F_ext,
        K_D,
        5,
        tol=(1e-7, 1e-6, 1e-8, 1e-7),
        set_point=SET_POINT,
    )


def test_spatial_task_equilibrium_on_a_3d_flexible_base():
    """The 6-D task (position + rotation vector) on a spatial 6-DoF arm on a 2-DoF
    flexible base (diagrams/ott_spatial_move.yaml held at its goal) with an
    end-effector wrench: at the simulated steady state (19)-(22) hold, so
    e(x_b-bar, theta) = K_d^-1 F_ext on all six task coordinates."""
    from ej_drake.trajectories import Hold

    loaded = load_scenario(scenarios_dir() / "ott_spatial_move.yaml")
    sc = copy.deepcopy(loaded.scenario)
    goal = np.asarray(sc.trajectory.goal, float)
    sc.trajectory = Hold(positions=goal.tolist())
    sc.initial_offset = (np.asarray(sc.initial_offset) - goal).tolist()  # start at the default
    sc.duration, sc.log_period = 8.0, 0.05
    # The checks are to 1e-6: at the scenario's accuracy 1e-4 the error-controlled
    # RK3 leaves the light flange joint j6 jittering at ~1e-5 rad/s about its rest.
    sc.simulator.accuracy = 1e-6
    K_d = np.asarray(sc.controller.stiffness, float)
    F_ext = np.array([4.0, -3.0, 6.0, 0.4, -0.3, 0.2])  # N and Nm on the task coordinates
    built = _check_equilibrium_19_to_22(
        LoadedScenario(sc, loaded.path), F_ext, K_D=K_d, iterations=5, tol=(1e-6, 1e-6, 1e-8, 1e-6)
    )
    task = built.controller.task
    assert task.mode == "spatial" and task.n_task == 6 and len(task.passive) == 2


def _check_equilibrium_19_to_22(loaded, F_ext, K_D, iterations, tol, set_point=None):
    """Simulate ``loaded`` (a Hold trajectory) with tau_ext = J(q)^T F_ext (a wrench
    on the task coordinates) and check Ott (19)-(22) at the final state; returns
    the build.
    tol: (joint velocities, (19)/(20), (22), (21))."""
    v_tol, eq_tol, xb_tol, e_tol = tol

    def extra(builder, built):
        # tau_ext = J(q)^T F_ext at the current configuration (Ott (2)), J = de/dq
        task = built.controller.task
        # the held set point (J of the rotation-vector error depends on it)
        f0 = (
            built.controller.set_point
            + np.asarray(loaded.scenario.trajectory.positions, float)[: task.n_task]
        )
        n = built.plant.layout.n

        class Wrench(LeafSystem):
            def __init__(self):
                super().__init__()
                self._x = self.DeclareVectorInputPort("link_state", 2 * n)
                self.DeclareVectorOutputPort("tau", n, self.Calc)

            def Calc(self, context, output):
                q = self._x.Eval(context)[:n]
                output.SetFromVector(task.evaluate(q, f0)[1].T @ F_ext)

        w = builder.AddSystem(Wrench())
        builder.Connect(built.plant.diagram.GetOutputPort("link_state"), w.get_input_port())
        builder.Connect(w.get_output_port(), built.plant.diagram.GetInputPort("external_torque"))

    built = build_scenario(loaded, extra=extra)
    log = simulate(built)
    c = built.controller
    task = c.task
    q, tau = log.q[-1], log.motor_torque[-1]
    n_task = task.n_task
    f0 = c.set_point + log.desired[-1, :n_task]
    if set_point is not None:  # the scenario's set point is the one the test assumes
        np.testing.assert_allclose(c.set_point, set_point, atol=1e-12)
    ip, im = task.passive, task.measured
    theta = q[im]
    e, J, g = task.evaluate(q, f0)
    tau_ext = J.T @ F_ext
    assert np.max(np.abs(log.v[-1])) < v_tol, log.v[-1]
    # (19): the base balances gravity, its spring and the external torque
    np.testing.assert_allclose(g[ip], -task.K_b @ q[ip] + tau_ext[ip], atol=eq_tol, err_msg="(19)")
    # (20): the arm joints balance gravity with the applied torque and tau_ext
    np.testing.assert_allclose(g[im], tau + tau_ext[im], atol=eq_tol, err_msg="(20)")
    # (22): x_b = x_b-bar(theta) (the controller's iterations)
    x_bar = task.base_estimate(theta, f0, K_D, iterations)
    np.testing.assert_allclose(q[ip], x_bar, atol=xb_tol, err_msg="(22)")
    # (21): e(x_b-bar, theta) = K_d^-1 F_ext
    e_bar = task.evaluate(task.assemble(x_bar, theta), f0)[0]
    np.testing.assert_allclose(e_bar, F_ext / K_D, atol=e_tol, err_msg="(21)")
    return built


def test_full_torque_matches_the_papers_formula(controller, model):
    """Ott (8)-(14) written out here with Drake only: task coordinates (x, z, angle of
    the frame's in-plane axis about -y) from Drake's frame pose, their Jacobian by
    central differences (not the controller's Jacobians), gravity from Drake's
    CalcGravityGeneralizedForces, x_b-bar by three steps of (9) from 0, then tau =
    g_m - J_m^T K_d e - J_m^T D_d J_m theta_dot (gravity, stiffness and damping terms
    each checked at a state where all three are large)."""
    from ej_drake.robot import make_multibody_plant

    plant = make_multibody_plant(model.robot)
    ctx = plant.CreateDefaultContext()
    frame = plant.GetFrameByName(controller.task.frame_name)
    axis = controller.task.axis
    lay = model.layout
    ip, im = lay.passive, lay.measured
    K_b = np.diag([model.robot.spec.joints[lay.names[i]].spring.stiffness for i in ip])

    def f(q):
        plant.SetPositions(ctx, q)
        X = plant.CalcRelativeTransform(ctx, plant.world_frame(), frame)
        p, a = X.translation(), X.rotation().matrix() @ axis
        return np.array([p[0], p[2], np.arctan2(a[2], a[0])])  # u1 = x, u2 = z, n = -y

    def jac(q, h=1e-7):
        return np.column_stack([(f(q + h * d) - f(q - h * d)) / (2 * h) for d in np.eye(len(q))])

    def g(q):
        plant.SetPositions(ctx, q)
        return -plant.CalcGravityGeneralizedForces(ctx)

    rng = np.random.default_rng(7)
    theta = Q0 + rng.uniform(-0.2, 0.2, 3)
    theta_dot = rng.uniform(-1.0, 1.0, 3)
    offset = np.array([0.05, -0.03, 0.1])
    f0 = SET_POINT + offset

    def q_of(x_b):
        q = np.zeros(lay.n)
        q[ip], q[im] = x_b, theta
        return q

    x_b = np.zeros(len(ip))
    for _ in range(3):  # Ott (9) with T of (8)
        q = q_of(x_b)
        e = f(q) - f0
        x_b = np.linalg.solve(K_b, -g(q)[ip] + jac(q)[:, ip].T @ (K_D * e))
    q = q_of(x_b)
    e, Jm = f(q) - f0, jac(q)[:, im]
    tau_g = g(q)[im]
    tau_c = -Jm.T @ (K_D * e)
    tau_d = -Jm.T @ (D_D * (Jm @ theta_dot))
    for name, term in (("gravity", tau_g), ("stiffness", tau_c), ("damping", tau_d)):
        assert np.abs(term).max() > 0.5, f"{name} term too small to be checked: {term}"
    c = controller.CreateDefaultContext()
    controller.GetInputPort("measured_state").FixValue(c, np.concatenate([theta, theta_dot]))
    d = np.zeros(15)
    d[:3] = offset
    controller.GetInputPort("desired").FixValue(c, d)
    np.testing.assert_allclose(
        controller.GetOutputPort("base_estimate").Eval(c),
        x_b,
        rtol=1e-6,
        atol=1e-9,
        err_msg="x_b-bar, Ott (9)",
    )
    np.testing.assert_allclose(
        controller.GetOutputPort("motor_torque").Eval(c),
        tau_g + tau_c + tau_d,
        rtol=1e-6,
        atol=1e-6,
        err_msg="tau = g_m - J_m^T K_d e - J_m^T D_d J_m theta_dot",
    )
