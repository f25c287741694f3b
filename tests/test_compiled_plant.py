"""The compiled plant (``plant: compiled``, issue 26 item 2) against the continuous
MultibodyPlant plant: time derivatives at random states (every shipped robot and
random trees), whole runs of the shipped scenarios at the same fixed RK3 step and
under Drake's semi-explicit Euler, energy without losses to each scheme's order,
the port contract, and the refusals.
Real Drake throughout; no wall-clock assertion."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, PortDataType
from pydrake.systems.primitives import ConstantVectorSource

from ej_drake.errors import ScenarioError
from ej_drake.plant import make_elastic_plant
from ej_drake.plant.compiled_plant import make_compiled_elastic_plant
from ej_drake.robot import Elastic, PassiveElastic, Rigid, load_robot, robot_names
from ej_drake.scenario import build_scenario, scenarios_dir, simulate
from ej_drake.scenario.changes import with_changes
from ej_drake.scenario.schema import load_scenario

#: Derivatives: max |f_compiled - f_continuous| <= DERIV_TOL (1 + max |f_continuous|).
DERIV_TOL = 1e-10
#: Runs: max link and motor position difference at every logged sample (rad).
RUN_TOL = 1e-8


def random_point(layout, rng, spread=1.0):
    """(q, v, theta, theta_dot, u, tau_ext) at random, theta near q."""
    n, n_e, n_m = layout.n, layout.n_elastic, layout.n_measured
    q = rng.uniform(-1.5, 1.5, n) * spread
    th = q[layout.elastic] + rng.uniform(-0.1, 0.1, n_e)
    return (
        q,
        rng.uniform(-2.0, 2.0, n),
        th,
        rng.uniform(-2.0, 2.0, n_e),
        rng.uniform(-20.0, 20.0, n_m),
        rng.uniform(-5.0, 5.0, n),
    )


def continuous_derivative(ep, ctx, q, v, th, thd, u, ext):
    """The continuous plant Diagram's time derivative [q; v; theta; theta_dot]' (its
    continuous state: the MultibodyPlant's [q; v], then the motor Integrator's)."""
    ep.set_state(ctx, q, v, th, thd)
    ep.diagram.GetInputPort("motor_torque").FixValue(ctx, u)
    ep.diagram.GetInputPort("external_torque").FixValue(ctx, ext)
    return ep.diagram.EvalTimeDerivatives(ctx).CopyToVector()


def derivative_error(robot, samples=8, seed=0):
    """max over random states of |f_compiled - f_continuous| / (1 + max |f|)."""
    ep = make_elastic_plant(robot)
    cp = make_compiled_elastic_plant(robot, 1e-3)
    ctx = ep.diagram.CreateDefaultContext()
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(samples):
        q, v, th, thd, u, ext = random_point(ep.layout, rng)
        ref = continuous_derivative(ep, ctx, q, v, th, thd, u, ext)
        got = cp.motor_side.time_derivative(np.concatenate([q, v, th, thd]), u, ext)
        assert got.shape == ref.shape
        worst = max(worst, float(np.abs(got - ref).max() / (1.0 + np.abs(ref).max())))
    return worst


@pytest.mark.parametrize("name", robot_names())
def test_derivatives_equal_the_continuous_plant_on_every_robot(name):
    err = derivative_error(name)
    assert err <= DERIV_TOL, f"{name}: relative derivative error {err:.2e}"


# -- random trees --------------------------------------------------------------------
def _rpy(rng):
    return " ".join(f"{x:.6f}" for x in rng.uniform(-np.pi, np.pi, 3))


def _xyz(rng, scale):
    return " ".join(f"{x:.6f}" for x in rng.uniform(-scale, scale, 3))


def _inertial(rng) -> str:
    m = rng.uniform(0.3, 3.0)
    a, b, c = rng.uniform(0.2, 1.0, 3)  # principal moments obey the triangle inequality
    ixx, iyy, izz = (m * 0.05 * x for x in (b * b + c * c, a * a + c * c, a * a + b * b))
    return (
        f'<inertial><origin xyz="{_xyz(rng, 0.2)}" rpy="{_rpy(rng)}"/><mass value="{m:.6f}"/>'
        f'<inertia ixx="{ixx:.6f}" iyy="{iyy:.6f}" izz="{izz:.6f}" ixy="0" ixz="0" iyz="0"/>'
        "</inertial>"
    )


def random_robot(folder, seed, n_dof=5, chain=False, collide=False):
    """A robot (URDF + robot.yaml in ``folder``) of n_dof random joints: a branching
    tree (or a chain), revolute and prismatic joints on random axes with random
    frame offsets, welded links (merged by the core), random inertias, and random
    kinds: !Elastic (linear, cubic or FSJ-like springs, spring damping, motor
    friction), !Rigid (rotor inertia, friction) and !PassiveElastic. ``collide``
    puts a sphere on every link (non-adjacent links can then touch)."""
    rng = np.random.default_rng(seed)
    sphere = '<collision><geometry><sphere radius="0.1"/></geometry></collision>'
    links = ["base"]
    body = [f'<link name="base">{_inertial(rng)}</link>']
    spec = []
    k = b = 0
    while k < n_dof:
        parent = links[-1] if chain else links[rng.integers(len(links))]
        child = f"l{b}"
        b += 1
        body.append(f'<link name="{child}">{_inertial(rng)}{sphere if collide else ""}</link>')
        r = rng.random()
        kind = (
            "fixed" if (r < 0.15 and len(links) > 1) else ("prismatic" if r < 0.4 else "continuous")
        )
        name = f"j{k}" if kind != "fixed" else f"w{b}"
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        limit = (
            '<limit lower="-1" upper="1" effort="100" velocity="10"/>'
            if kind == "prismatic"
            else ""
        )
        body.append(
            f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{_xyz(rng, 0.3)}" rpy="{_rpy(rng)}"/>'
            f'<axis xyz="{" ".join(f"{x:.6f}" for x in axis)}"/>{limit}</joint>'
        )
        links.append(child)
        if kind == "fixed":
            continue
        k += 1
        which = rng.random()
        if which < 0.5:
            spring = rng.choice(
                [
                    f"!Linear {{stiffness: {rng.uniform(100, 2000):.3f}}}",
                    f"!Cubic {{linear: {rng.uniform(100, 800):.3f}, cubic: "
                    f"{rng.uniform(0, 5000):.3f}, max_deflection: 0.3}}",
                    "!Fsj {sigma: 0.0872664626}",
                ]
            )
            spec.append(
                f"  {name}: !Elastic {{spring: {spring}, motor_inertia: "
                f"{rng.uniform(0.05, 0.5):.4f}, motor_viscous: {rng.uniform(0, 0.5):.4f}, "
                f"motor_coulomb: {rng.uniform(0, 0.5):.4f}, link_damping: "
                f"{rng.uniform(0, 0.3):.4f}, spring_damping: {rng.uniform(0, 0.1):.4f}}}"
            )
        elif which < 0.8:
            spec.append(
                f"  {name}: !Rigid {{motor_inertia: {rng.uniform(0, 0.05):.4f}, motor_viscous: "
                f"{rng.uniform(0, 0.5):.4f}, motor_coulomb: {rng.uniform(0, 0.5):.4f}, "
                f"link_damping: {rng.uniform(0, 0.3):.4f}}}"
            )
        else:
            spec.append(
                f"  {name}: !PassiveElastic {{spring: !Linear {{stiffness: "
                f"{rng.uniform(200, 2000):.3f}}}, damping: {rng.uniform(0, 1):.4f}}}"
            )
    (folder / "tree.urdf").write_text('<robot name="tree">' + "".join(body) + "</robot>")
    (folder / "robot.yaml").write_text(
        "model: tree.urdf\nbase_body: base\ncoulomb_velocity_scale: 0.05\njoints:\n"
        + "\n".join(spec)
        + "\n"
    )
    return load_robot(folder / "robot.yaml")


@pytest.mark.parametrize(
    "seed, n_dof, chain", [(0, 3, True), (1, 5, False), (2, 7, False), (3, 8, True), (4, 6, False)]
)
def test_derivatives_equal_the_continuous_plant_on_random_trees(tmp_path, seed, n_dof, chain):
    robot = random_robot(tmp_path, seed, n_dof, chain)
    kinds = {type(js) for js in robot.spec.joints.values()}
    assert Elastic in kinds or seed > 2, f"seed {seed}: no elastic joint ({kinds})"
    err = derivative_error(robot, samples=6, seed=seed)
    assert err <= DERIV_TOL, f"random tree {seed}: relative derivative error {err:.2e}"


def test_random_trees_cover_every_joint_kind(tmp_path):
    kinds = set()
    for seed in range(5):
        folder = tmp_path / str(seed)
        folder.mkdir()
        robot = random_robot(folder, seed, 8)
        kinds |= {type(js) for js in robot.spec.joints.values()}
    assert kinds == {Elastic, Rigid, PassiveElastic}


# -- runs ------------------------------------------------------------------------------
def sampled_scenarios():
    """Every shipped scenario with sampled control (control_period > 0) and without
    an environment (contact: refused, see the refusal tests)."""
    names = []
    for path in sorted(scenarios_dir().glob("*.yaml")) + sorted(
        (scenarios_dir() / "negative").glob("*.yaml")
    ):
        sc = load_scenario(path).scenario
        if sc.control_period > 0 and sc.environment is None:
            names.append(path)
    return names


def run_pair(path, duration, scheme="runge_kutta3"):
    """(continuous log, compiled log) of a scenario: the continuous plant under
    ``scheme`` at the fixed step = the control period, and plant: compiled with the
    same scheme."""
    base = with_changes(path, duration=duration, simulator__integration_scheme=scheme)
    h = base.scenario.control_period
    cont = with_changes(base, simulator__max_step_size=h, simulator__use_error_control=False)
    comp = with_changes(base, plant="compiled")
    return simulate(build_scenario(cont)), simulate(build_scenario(comp))


def run_deviation(path, duration, scheme="runge_kutta3"):
    lc, lk = run_pair(path, duration, scheme)
    assert len(lc.t) == len(lk.t) and np.array_equal(lc.t, lk.t)
    dq = float(np.abs(np.asarray(lc.q) - np.asarray(lk.q)).max())
    dth = float(np.abs(np.asarray(lc.theta) - np.asarray(lk.theta)).max()) if lc.theta.size else 0.0
    return max(dq, dth), len(lc.t)


def test_every_sampled_scenario_is_covered():
    names = {p.stem for p in sampled_scenarios()}
    assert {"centauro_arm_fast_pd", "giusti_sawing_pdfc", "keppler_hold_observer"} <= names
    assert len(names) >= 12


@pytest.mark.parametrize("path", sampled_scenarios(), ids=lambda p: p.stem)
def test_runs_equal_the_continuous_plant_short(path):
    """0.3 s of every sampled shipped scenario (the 2 s runs: the slow test below)."""
    dev, samples = run_deviation(path, 0.3)
    assert samples == 301
    assert dev <= RUN_TOL, f"{path.stem}: compiled vs continuous RK3 {dev:.2e} rad"


@pytest.mark.slow
@pytest.mark.parametrize("path", sampled_scenarios(), ids=lambda p: p.stem)
def test_runs_equal_the_continuous_plant_over_2s(path):
    dev, samples = run_deviation(path, 2.0)
    assert samples == 2001
    assert dev <= RUN_TOL, f"{path.stem}: compiled vs continuous RK3 {dev:.2e} rad"


@pytest.mark.parametrize("path", sampled_scenarios(), ids=lambda p: p.stem)
def test_semi_explicit_euler_runs_equal_the_continuous_plant_short(path):
    """simulator.integration_scheme: semi_explicit_euler: the compiled plant's one-stage
    scheme against Drake's SemiExplicitEulerIntegrator on the continuous plant (0.3 s;
    2 s: the slow test below). Measured over 2 s on every one: <= 2.5e-15 rad."""
    dev, samples = run_deviation(path, 0.3, "semi_explicit_euler")
    assert samples == 301
    assert dev <= RUN_TOL, f"{path.stem}: compiled vs continuous semi-explicit Euler {dev:.2e}"


@pytest.mark.slow
@pytest.mark.parametrize("path", sampled_scenarios(), ids=lambda p: p.stem)
def test_semi_explicit_euler_runs_equal_the_continuous_plant_over_2s(path):
    dev, samples = run_deviation(path, 2.0, "semi_explicit_euler")
    assert samples == 2001
    assert dev <= RUN_TOL, f"{path.stem}: compiled vs continuous semi-explicit Euler {dev:.2e}"


# -- energy --------------------------------------------------------------------------
def lossless(name):
    """The robot with every friction and damping term zero."""
    robot = load_robot(name)
    zero = dict(motor_viscous=0.0, motor_coulomb=0.0, link_damping=0.0)
    robot = robot.with_joints(Elastic, spring_damping=0.0, **zero)
    robot = robot.with_joints(Rigid, **zero)
    return robot.with_joints(PassiveElastic, damping=0.0)


def free_run(robot, substeps, scheme, seed, spread, v_scale=None):
    """(plant, simulator, context) of the compiled plant at step 1 ms / substeps with
    zero motor torque, initialized at a random state: q0 = 0.3 U, v0 = v_scale U (0
    if None), theta = q0 + spread U on the elastic joints (U uniform in [-1, 1])."""
    cp = make_compiled_elastic_plant(robot, 1e-3, substeps=substeps, scheme=scheme)
    b = DiagramBuilder()
    b.AddSystem(cp.diagram)
    zero = b.AddSystem(ConstantVectorSource(np.zeros(cp.layout.n_measured)))
    b.Connect(zero.get_output_port(), cp.diagram.GetInputPort("motor_torque"))
    sim = Simulator(b.Build())
    ctx = sim.get_mutable_context()
    lay = cp.layout
    rng = np.random.default_rng(seed)
    q0 = 0.3 * rng.uniform(-1, 1, lay.n)
    v0 = None if v_scale is None else v_scale * rng.uniform(-1, 1, lay.n)
    cp.set_state(ctx, q0, v0, theta=q0[lay.elastic] + spread * rng.uniform(-1, 1, lay.n_elastic))
    sim.Initialize()
    return cp, sim, ctx


def energy_error(robot, substeps, T=1.0, seed=0, scheme="runge_kutta3"):
    """max |E(t) - E(0)| over 100 samples in [0, T] of the compiled plant at step
    1 ms / substeps, zero motor torque, from a random state."""
    cp, sim, ctx = free_run(robot, substeps, scheme, seed, 0.05)
    e0, worst = cp.energy(ctx), 0.0
    for t in np.linspace(0.01, T, 100):
        sim.AdvanceTo(t)
        worst = max(worst, abs(cp.energy(ctx) - e0))
    return worst, e0


@pytest.mark.parametrize(
    "name, substeps",
    # The lossless centauro_arm at 1 ms is not in the asymptotic range (its stiffest
    # spring mode has omega h = 0.75 there, energy error about 7 J); from 0.25 ms on
    # it is: measured ratios 7.6 and 7.9. hand_arm from 1 ms: 7.9 and 8.0.
    [("hand_arm", (1, 2, 4)), ("centauro_arm", (4, 8, 16))],
)
def test_energy_is_conserved_to_third_order_without_losses(name, substeps):
    robot = lossless(name)
    errors = [energy_error(robot, m)[0] for m in substeps]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert errors[0] > 0
    # Halving h divides a third-order scheme's error by about 8.
    assert min(ratios) > 5.0, f"{name}: energy errors {errors} (ratios {ratios})"


@pytest.mark.parametrize("name, substeps", [("hand_arm", (1, 2, 4)), ("centauro_arm", (4, 8, 16))])
def test_semi_explicit_euler_conserves_energy_to_first_order(name, substeps):
    """The one-stage scheme: halving h halves the energy error (first order, ratio
    about 2; a second-order scheme would give about 4), and its error is larger than
    RK3's at the same step."""
    robot = lossless(name)
    errors = [energy_error(robot, m, scheme="semi_explicit_euler")[0] for m in substeps]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert min(ratios) > 1.6 and max(ratios) < 3.0, f"{name}: {errors} (ratios {ratios})"
    assert errors[-1] > energy_error(robot, substeps[-1])[0]


# -- the compiled plant's own schemes ---------------------------------------------------
def link_positions(robot, substeps, scheme, T=0.3, seed=1):
    """q at 100 samples in (0, T] of the compiled plant (step 1 ms / substeps, zero
    motor torque) from a random state."""
    cp, sim, ctx = free_run(robot, substeps, scheme, seed, 0.02, v_scale=0.5)
    n = cp.layout.n
    out = []
    for t in np.linspace(T / 100, T, 100):
        sim.AdvanceTo(t)
        out.append(cp.motor_side.state_of(cp.motor_side.GetMyContextFromRoot(ctx))[:n])
    return np.array(out)


def scheme_errors(robot, scheme, substeps):
    """max |q - q_ref| for each sub-step count, q_ref: RK3 at 1 ms / 64."""
    ref = link_positions(robot, 64, "runge_kutta3")
    return [float(np.abs(link_positions(robot, m, scheme) - ref).max()) for m in substeps]


@pytest.mark.parametrize("name, substeps", [("hand_arm", (2, 4, 8)), ("centauro_arm", (4, 8, 16))])
def test_velocity_verlet_is_second_order(name, substeps):
    """simulator.integration_scheme: velocity_verlet (kick-drift-kick, the velocity
    terms at the Euler-predicted velocity): halving h divides the error by about 4."""
    robot = load_robot(name)
    errors = scheme_errors(robot, "velocity_verlet", substeps)
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert min(ratios) > 3.0, f"{name}: errors {errors} (ratios {ratios})"


@pytest.mark.parametrize("name, substeps", [("hand_arm", (2, 4, 8)), ("centauro_arm", (4, 8, 16))])
def test_leapfrog_is_first_order_and_closer_than_semi_explicit_euler(name, substeps):
    """simulator.integration_scheme: leapfrog (drift-kick-drift, one evaluation, the
    velocity terms at the step's start): at least first order (ratio above 1.6 when h
    halves; measured 2.9 to 3.4 here, where the velocity terms are small, against
    Euler's 2.1 to 2.8), and closer to the reference than semi-explicit Euler at
    every step."""
    robot = load_robot(name)
    errors = scheme_errors(robot, "leapfrog", substeps)
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert min(ratios) > 1.6, f"{name}: errors {errors} (ratios {ratios})"
    euler = scheme_errors(robot, "semi_explicit_euler", substeps)
    assert all(a < b for a, b in zip(errors, euler)), f"{name}: {errors} vs Euler {euler}"


def test_own_schemes_reach_every_simulator_of_a_compiled_scenario():
    """A compiled scenario under leapfrog through every place that configures a Drake
    Simulator from a scenario: simulate, ``ej-drake control``'s ControlStepper,
    ``ej-drake robot``'s RobotSim, and the analyses' continuous copy (under Drake's
    runge_kutta3 there, since the continuous plant refuses the compiled plant's own
    schemes)."""
    from ej_drake.analysis.loop import analysis_scenario
    from ej_drake.hardware.control_step import ControlStepper
    from ej_drake.hardware.robot_sim import RobotSim

    ld = with_changes(
        "hand_arm_move", plant="compiled", duration=0.02, simulator__integration_scheme="leapfrog"
    )
    log = simulate(build_scenario(ld))
    assert len(log.t) == 21
    ControlStepper(ld)
    RobotSim(ld, 0.02)
    a = analysis_scenario(ld)
    assert (a.scenario.plant, a.scenario.simulator.integration_scheme) == (
        "continuous",
        "runge_kutta3",
    )
    build_scenario(a, control_period=0.0)


def test_own_scheme_with_continuous_state_in_the_diagram_is_refused():
    """make_simulator refuses a diagram with continuous states under the compiled
    plant's own schemes (Drake's integrator would step them with another scheme)."""
    from pydrake.systems.primitives import Integrator

    from ej_drake.scenario.run import make_simulator

    ld = with_changes("hand_arm_move", plant="compiled", simulator__integration_scheme="leapfrog")
    built = build_scenario(ld, duration=0.02)
    b = DiagramBuilder()
    b.AddSystem(built.diagram)
    integrator, one = b.AddSystem(Integrator(1)), b.AddSystem(ConstantVectorSource([1.0]))
    b.Connect(one.get_output_port(), integrator.get_input_port())
    with pytest.raises(ValueError, match="'leapfrog' steps the compiled plant only"):
        make_simulator(built, diagram=b.Build())


def test_own_schemes_on_another_plant_are_refused_in_one_line():
    """The compiled plant's own schemes on the continuous or discrete plant: one line
    naming the key."""
    for plant in ("continuous", "discrete"):
        with pytest.raises(ScenarioError) as err:
            build_scenario(
                with_changes(
                    "centauro_arm_hold", plant=plant, simulator__integration_scheme="leapfrog"
                )
            )
        text = _one_line(err)
        assert "simulator.integration_scheme" in text
        assert f"'leapfrog' is a scheme of the compiled plant only (plant: {plant}" in text


# -- the port contract ------------------------------------------------------------------
def port_table(diagram):
    """{(input|output, name): size, None for abstract ports}."""
    ports = [("input", diagram.get_input_port(i)) for i in range(diagram.num_input_ports())]
    ports += [("output", diagram.get_output_port(i)) for i in range(diagram.num_output_ports())]
    return {
        (kind, p.get_name()): p.size() if p.get_data_type() == PortDataType.kVectorValued else None
        for kind, p in ports
    }


@pytest.mark.parametrize("name", ["centauro_arm", "flexible_base_arm", "hand_arm"])
def test_ports_outputs_and_energy_equal_the_continuous_plant(name):
    ep = make_elastic_plant(name)
    cp = make_compiled_elastic_plant(name, 1e-3)
    assert port_table(cp.diagram) == port_table(ep.diagram)
    ec, kc = ep.diagram.CreateDefaultContext(), cp.diagram.CreateDefaultContext()
    rng = np.random.default_rng(5)
    q, v, th, thd, _, _ = random_point(ep.layout, rng, 0.5)
    ep.set_state(ec, q, v, th, thd)
    cp.set_state(kc, q, v, th, thd)
    for port in ("link_state", "motor_state", "spring_torque", "measured_state", "state"):
        np.testing.assert_allclose(
            cp.output_port(port).Eval(kc), ep.output_port(port).Eval(ec), rtol=0, atol=1e-12
        )
    assert cp.state_names() == ep.state_names()
    assert abs(cp.energy(kc) - ep.energy(ec)) <= 1e-9 * (1 + abs(ep.energy(ec)))
    np.testing.assert_allclose(cp.gravity_torque(kc, q), ep.gravity_torque(ec, q), atol=1e-12)
    # The geometry: every frame SceneGraph poses, where the continuous plant's puts it.
    qc = ep.output_port("query_object").Eval(ec)
    qk = cp.output_port("query_object").Eval(kc)
    ic, ik = ep.scene_graph.model_inspector(), cp.scene_graph.model_inspector()
    ids_c, ids_k = ic.GetAllGeometryIds(), ik.GetAllGeometryIds()  # in registration order
    assert ids_c and [ic.GetName(g) for g in ids_c] == [ik.GetName(g) for g in ids_k]
    for gc, gk in zip(ids_c, ids_k):
        Xc, Xk = qc.GetPoseInWorld(gc).GetAsMatrix4(), qk.GetPoseInWorld(gk).GetAsMatrix4()
        np.testing.assert_allclose(Xk, Xc, atol=1e-12, err_msg=ic.GetName(gc))
    assert cp.output_port("contact_results").Eval(kc).num_point_pair_contacts() == 0


def test_scenario_builds_a_compiled_plant_that_samples_the_controller():
    built = build_scenario(with_changes("hand_arm_move", plant="compiled"))
    assert type(built.plant).__name__ == "CompiledElasticPlant"
    assert built.plant.discrete and built.zoh is None
    assert built.plant.time_step == built.scenario.control_period
    names = [s.get_name() for s in built.plant.diagram.GetSystems()]
    assert "compiled_plant" in names and not any("multibody" in n.lower() for n in names)


# -- refusals --------------------------------------------------------------------------
def _one_line(err) -> str:
    text = str(err.value)
    assert "\n" not in text, text
    return text


def test_a_scheme_it_does_not_have_is_refused_in_one_line():
    with pytest.raises(ScenarioError) as err:
        build_scenario(
            with_changes(
                "centauro_arm_hold", plant="compiled", simulator__integration_scheme="radau3"
            )
        )
    text = _one_line(err)
    assert "centauro_arm_hold.yaml: plant: compiled: simulator.integration_scheme 'radau3'" in text
    assert "(runge_kutta3, semi_explicit_euler, velocity_verlet, leapfrog)" in text


def test_continuous_control_is_refused_in_one_line():
    with pytest.raises(ScenarioError) as err:
        build_scenario(with_changes("keppler_tracking_constant", plant="compiled"))
    text = _one_line(err)
    assert "keppler_tracking_constant.yaml: plant: compiled steps at the control period" in text
    assert "control_period 0 (continuous control)" in text


def test_environment_bodies_are_refused_in_one_line():
    def env(plant):
        raise AssertionError("the compiled plant must refuse before adding bodies")

    with pytest.raises(ScenarioError) as err:
        build_scenario(with_changes("hand_arm_hold", plant="compiled"), add_environment=env)
    text = _one_line(err)
    assert "hand_arm_hold.yaml: plant: compiled: environment bodies" in text


def test_a_scenario_environment_is_refused_in_one_line():
    """keppler_impact.yaml's rope pendulum (environment: !RopePendulum) needs contact."""
    with pytest.raises(ScenarioError) as err:
        build_scenario(with_changes("keppler_impact", plant="compiled"))
    text = _one_line(err)
    assert "keppler_impact.yaml: plant: compiled: environment bodies" in text
    assert "no contact" in text


def test_possible_contact_is_refused_in_one_line(tmp_path):
    robot = random_robot(tmp_path, 7, 4, chain=True, collide=True)
    with pytest.raises(ValueError) as err:
        make_compiled_elastic_plant(robot, 1e-3)
    text = _one_line(err)
    assert text.startswith("plant: compiled: ") and "can collide" in text and "no contact" in text
    make_elastic_plant(robot)  # the continuous plant takes it (it has contact)


@pytest.mark.parametrize("exaggerate", [1.0, 5.0])
def test_replays_draw_the_compiled_run(tmp_path, exaggerate):
    """A replay of a compiled run: Meshcat drawn from the compiled plant's
    query_object (exaggerate 1), or the logged positions redrawn (exaggerate > 1,
    the position names checked against the plant's MultibodyPlant)."""
    from ej_drake.viz.replay import record_replay

    loaded = with_changes("flexible_base_arm_hold", plant="compiled", duration=0.1)
    replay = record_replay(loaded, tmp_path / "replay.html", exaggerate=exaggerate)
    assert replay.path.stat().st_size > 10_000
    assert len(replay.log.t) == 101


def test_external_torque_enters_as_in_the_continuous_plant():
    """A constant tau_ext on every joint (an ``extra`` hook wires it): 0.3 s of
    hand_arm_hold on both plants, equal to RUN_TOL."""

    def push(builder, built):
        src = builder.AddSystem(ConstantVectorSource(np.array([3.0, -2.0, 1.0, 0.5])))
        builder.Connect(src.get_output_port(), built.plant.input_port("external_torque"))

    base = with_changes("hand_arm_hold", duration=0.3)
    cont = with_changes(
        base,
        simulator__integration_scheme="runge_kutta3",
        simulator__max_step_size=base.scenario.control_period,
        simulator__use_error_control=False,
    )
    lc = simulate(build_scenario(cont, extra=push))
    lk = simulate(build_scenario(with_changes(base, plant="compiled"), extra=push))
    moved = float(np.abs(np.asarray(lc.q) - np.asarray(lc.q)[0]).max())
    assert moved > 1e-3, f"the push moves the arm too little ({moved:.1e} rad)"
    dev = float(np.abs(np.asarray(lc.q) - np.asarray(lk.q)).max())
    assert dev <= RUN_TOL, f"with tau_ext: compiled vs continuous RK3 {dev:.2e} rad"
