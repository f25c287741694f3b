"""The discrete elastic-joint plant (plant: discrete): the same port contract and
physics as the continuous plant, checked against it, against Drake's own
linearization and against its energy; the time-step limits refuse with numbers."""

import copy
import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from ej_drake.controllers.baseline import ZeroTorque
from ej_drake.plant import make_elastic_plant
from ej_drake.plant.discrete_plant import make_discrete_elastic_plant
from ej_drake.plant.transmission import PrimitiveTransmission
from ej_drake.robot import load_robot
from ej_drake.scenario import build_scenario, load_scenario, scenario_files, simulate
from ej_drake.scenario.schema import LoadedScenario

SCENARIOS = scenario_files(include_negative=True)
ROBOTS = [
    "single_joint",
    "single_joint_fsj",
    "hand_arm",
    "flexible_base_arm",
    "centauro_arm",
    "flexible_base_arm_3d",
]


def _variant(name, **changes):
    loaded = load_scenario(name)
    sc = copy.deepcopy(loaded.scenario)
    for k, v in changes.items():
        setattr(sc, k, v)
    return LoadedScenario(sc, loaded.path)


def _both(name, T, **changes):
    logs = {}
    for plant in ("continuous", "discrete"):
        loaded = _variant(name, plant=plant, duration=T, **changes)
        logs[plant] = simulate(build_scenario(loaded))
    return logs["continuous"], logs["discrete"]


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_scenario_runs_discrete(path):
    loaded = _variant(path, plant="discrete")
    built = build_scenario(loaded, duration=0.05)
    assert built.plant.discrete and built.zoh is None
    log = simulate(built, duration=0.05)
    assert log.t[-1] == pytest.approx(0.05, abs=loaded.scenario.log_period), log.t[-1]
    assert np.all(np.isfinite(log.q)) and np.all(np.isfinite(log.motor_torque)), path.name


def test_pd_hold_agrees_with_the_continuous_plant():
    """7-DoF arm (elastic 1-4, rigid 5-7), motor PD at 1 kHz, 0.02 rad off the hold:
    the discrete run stays within 3e-4 rad (links) and motors of the continuous one
    (measured 1.8e-4: SAP's first-order step)."""
    cont, disc = _both("centauro_arm_hold", 1.0, initial_offset=[0.02] * 7)
    assert cont.q.shape == disc.q.shape
    np.testing.assert_allclose(disc.q, cont.q, rtol=0, atol=3e-4, err_msg="link positions")
    np.testing.assert_allclose(disc.theta, cont.theta, rtol=0, atol=3e-4, err_msg="motors")
    np.testing.assert_allclose(
        disc.spring_torque,
        cont.spring_torque,
        rtol=0,
        atol=2.0,
        err_msg="spring torques (6000 Nm/rad x 3e-4 rad)",
    )
    assert np.abs(disc.q - cont.q).max() > 1e-7, "the two plants are not independent"


def test_keppler_nonlinear_springs_agree_and_converge_with_the_step():
    """Keppler's controller on the FSJ (nonlinear-spring) arm: the discrete plant's
    deviation from the continuous one is below 1.2e-3 rad at 1 ms and halves with
    the step (first order: 8.3e-4 at 1 ms, 4.2e-4 at 0.5 ms measured)."""
    dev = {}
    for h in (1e-3, 5e-4):
        cont, disc = _both("keppler_tracking", 1.0, control_period=h)
        dev[h] = np.abs(disc.q - cont.q).max()
    assert dev[1e-3] < 1.2e-3, dev
    assert 1.6 < dev[1e-3] / dev[5e-4] < 2.4, f"not first order in the step: {dev}"


@pytest.mark.parametrize("name", ["centauro_arm_hold", "hand_arm_hold", "flexible_base_arm_hold"])
def test_passive_discrete_plant_does_not_gain_energy(name):
    """u = 0, 0.05 rad off the hold, 2 s: the total energy (links, rotors, springs,
    gravity) never rises more than 0.5 % of |E(0)| above E(0) (explicit springs
    oscillate it by O(omega h); measured 0.43 % on the flexible base) and has dropped
    at the end (friction, damping)."""
    n = len(load_scenario(name).scenario.trajectory.positions)
    loaded = _variant(
        name, plant="discrete", controller=ZeroTorque(), saturate=False, initial_offset=[0.05] * n
    )
    built = build_scenario(loaded)
    sim = Simulator(built.diagram)
    ctx = sim.get_mutable_context()
    built.set_initial_conditions(ctx)
    sim.Initialize()
    e0 = built.plant.energy(ctx)
    energies = []
    for k in range(1, 201):
        sim.AdvanceTo(0.01 * k)
        energies.append(built.plant.energy(ctx))
    energies = np.array(energies)
    assert energies.max() - e0 <= 5e-3 * abs(e0), (energies.max() - e0, e0)
    assert energies[-1] < e0 - 1e-3 * abs(e0), (energies[-1], e0)


def test_discrete_run_with_payload_and_with_contact():
    """An unknown 4 kg payload on the 7-DoF arm, and Keppler's pendulum hitting the
    hand (SAP contact at the 1 ms step): both run, and the impact happens."""
    from ej_drake.papers.keppler import experiment as K

    paid = _variant("giusti_payload_idpb", plant="discrete", duration=0.3)
    log = simulate(build_scenario(paid))
    assert np.all(np.isfinite(log.q)) and np.abs(log.error).max() < 0.1
    log, episodes, built = K._impact_run("keppler_hold", T=1.0, plant="discrete")
    assert built.plant.discrete
    assert episodes and 0.3 < episodes[0][0] < 0.8, episodes


@pytest.mark.parametrize("robot", ROBOTS)
def test_port_contract_and_rotors(robot):
    """Same ports and sizes as the continuous plant; no feedthrough from the motor
    torque to the sensors (a controller reading spring_torque makes no algebraic
    loop); the rotors carry no geometry (replays do not draw them)."""
    cont, disc = make_elastic_plant(robot), make_discrete_elastic_plant(robot, 1e-3)
    for port in ("motor_torque", "external_torque"):
        assert cont.diagram.GetInputPort(port).size() == disc.diagram.GetInputPort(port).size()
    for port in ("link_state", "motor_state", "spring_torque", "measured_state", "state"):
        assert cont.diagram.GetOutputPort(port).size() == disc.diagram.GetOutputPort(port).size()
    for p in (cont, disc):
        d = p.diagram
        u = d.GetInputPort("motor_torque").get_index()
        for out in ("spring_torque", "measured_state", "link_state"):
            assert not d.HasDirectFeedthrough(u, d.GetOutputPort(out).get_index()), (p, out)
    assert disc.num_link_positions == cont.plant.num_positions()
    # With the C++ transmission the rotors are not plant bodies; with the Python
    # element they are, and carry no geometry.
    py = make_discrete_elastic_plant(robot, 1e-3, transmission="python")
    if isinstance(disc.motor_side, PrimitiveTransmission):
        assert disc.rotor_instance is None and not disc.rotor_bodies
        assert disc.plant.num_positions() == cont.plant.num_positions()
    assert py.rotor_bodies and py.num_link_positions == cont.plant.num_positions()
    mbp = py.plant
    for b in mbp.GetBodyIndices(py.rotor_instance):
        body = mbp.get_body(b)
        assert not mbp.GetVisualGeometriesForBody(body), body.name()
        assert not mbp.GetCollisionGeometriesForBody(body), body.name()
    for p in (disc, py):  # the motor state reads back what was set
        ctx = p.diagram.CreateDefaultContext()
        lay = p.layout
        th = np.linspace(0.1, 0.2, lay.n_elastic)
        p.set_state(ctx, np.zeros(lay.n), theta=th, theta_dot=-th)
        np.testing.assert_array_equal(
            p.diagram.GetOutputPort("motor_state").Eval(ctx), np.concatenate([th, -th])
        )


@pytest.mark.parametrize("robot", ["hand_arm", "flexible_base_arm"])
def test_discrete_linearization_matches_one_step(robot):
    """Drake's Linearize of the discrete plant (AutoDiffXd through SAP) is a discrete
    system at the plant's period whose A matches central differences of one step
    of the float plant."""
    from pydrake.systems.primitives import Linearize

    h = 1e-3
    ep = make_discrete_elastic_plant(robot, h)
    d = ep.diagram
    ctx = d.CreateDefaultContext()
    ep.set_static_equilibrium(ctx, np.full(ep.layout.n_measured, 0.1))
    pc = ep.plant.GetMyContextFromRoot(ctx)
    q = ep.plant.GetPositions(pc, ep.instance)
    u0 = ep.gravity_torque(ctx, q)[ep.layout.measured]
    d.GetInputPort("motor_torque").FixValue(ctx, u0)
    d.GetInputPort("external_torque").FixValue(ctx, np.zeros(ep.layout.n))
    lin = Linearize(d, ctx, equilibrium_check_tolerance=1e9)
    assert lin.time_period() == h
    x0 = ctx.get_discrete_state_vector().CopyToVector()

    def step(x):
        c = d.CreateDefaultContext()
        c.SetDiscreteState(x)
        d.GetInputPort("motor_torque").FixValue(c, u0)
        d.GetInputPort("external_torque").FixValue(c, np.zeros(ep.layout.n))
        return d.EvalUniquePeriodicDiscreteUpdate(c).get_vector().CopyToVector()

    eps = 1e-6
    A_fd = np.column_stack(
        [(step(x0 + eps * e) - step(x0 - eps * e)) / (2 * eps) for e in np.eye(len(x0))]
    )
    np.testing.assert_allclose(
        lin.A(),
        A_fd,
        rtol=1e-5,
        atol=1e-6 * np.abs(A_fd).max(),
        err_msg="Linearize vs finite differences of one step",
    )


def test_too_long_step_is_refused_with_both_numbers():
    """The explicit springs and Coulomb friction bound the step: a step beyond either
    limit is refused with the joint, omega h or lambda h, and the limit."""
    with pytest.raises(ValueError, match=r"j_arm1_3.*omega h = 1\.1\d* > 1"):
        make_discrete_elastic_plant("centauro_arm", 1.5e-3)
    robot = load_robot("hand_arm")
    sticky = dataclasses.replace(
        robot, spec=dataclasses.replace(robot.spec, coulomb_velocity_scale=1e-5)
    )
    with pytest.raises(ValueError, match=r"Coulomb.*lambda h = [\d.]+ > 1\.8"):
        make_discrete_elastic_plant(sticky, 1e-3)
    # Through a scenario: one line naming the file.
    loaded = _variant("centauro_arm_hold", plant="discrete", control_period=2e-3)
    with pytest.raises(
        ValueError,
        match=r"centauro_arm_hold\.yaml: control_period: plant: "
        r"discrete: time step",
    ):
        build_scenario(loaded)


def test_bad_plant_keys(tmp_path):
    from ej_drake.scenario import load_scenario as load

    path = tmp_path / "s.yaml"
    path.write_text("robot: single_joint\nplant: quantum\n")
    with pytest.raises(
        ValueError,
        match=r"s.yaml: plant: got 'quantum' \(continuous, discrete or compiled\)",
    ):
        load(path)
    path.write_text("robot: single_joint\nplant: discrete\nplant_time_step: -1\n")
    with pytest.raises(ValueError, match=r"plant_time_step: got -1.0 \(finite and >= 0"):
        load(path)


def test_sampled_giusti_under_a_discrete_plant_does_not_hold_its_torque():
    """Under a discrete plant (which samples the controller itself) Giusti's sampled
    controller outputs the law directly (no second hold, no extra period of delay)
    and steps its virtual motors with the same evaluation."""
    modular = dict(plant="discrete", control_stack="modular")  # the controller system itself
    built = build_scenario(_variant("giusti_fast_fwd_idpb", **modular))
    c = built.controller
    assert not c.samples_itself()
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    cc = c.GetMyContextFromRoot(ctx)
    terms = c.GetOutputPort("giusti_terms").Eval(cc)
    np.testing.assert_array_equal(c.GetOutputPort("motor_torque").Eval(cc), terms[:7])
    xv = c.EvalUniquePeriodicDiscreteUpdate(cc).get_vector(0).CopyToVector()
    np.testing.assert_array_equal(xv, terms[7 + 3 :])


def test_batch_copies_equal_their_runs_alone():
    """K copies of a scenario in one Diagram and one MultibodyPlant (different
    payloads, gains and trajectories): each copy's log is its run alone on the
    discrete plant, to the last bit; copies with one trajectory entry share its
    source; settings a batch must share are checked."""
    from ej_drake.controllers.baseline import MotorPd
    from ej_drake.robot import Payload
    from ej_drake.scenario.batch import build_batch, simulate_batch
    from ej_drake.trajectories.specs import Hold

    def copy_of(mass, kp):
        loaded = _variant("centauro_arm_fast_pd", plant="discrete", duration=0.5)
        sc = loaded.scenario
        sc.payload = Payload(mass=mass, body="arm_ee") if mass else None
        sc.controller = MotorPd(kp=[kp] * 4 + [300.0, 300.0, 100.0], kd=sc.controller.kd)
        return loaded

    held = copy_of(0.0, 1500.0)
    held.scenario.trajectory = Hold()
    loadeds = [copy_of(0.0, 1500.0), copy_of(2.0, 1500.0), copy_of(1.0, 800.0), held]
    batch = build_batch(loadeds)
    assert batch.size == 4
    # Copies 0-2 have one trajectory entry: one source; the held copy has its own.
    sources = [s for s in batch.diagram.GetSystems() if s.get_name().endswith("trajectory")]
    assert [s.get_name() for s in sources] == ["0/trajectory", "3/trajectory"]
    assert batch.copies[2].source is batch.copies[0].source is not batch.copies[3].source
    logs = simulate_batch(batch)
    for k, (loaded, log) in enumerate(zip(loadeds, logs)):
        alone = simulate(build_scenario(loaded))
        np.testing.assert_array_equal(log.t, alone.t)
        np.testing.assert_array_equal(log.q, alone.q, err_msg=f"copy {k}: link positions")
        np.testing.assert_array_equal(
            log.motor_torque, alone.motor_torque, err_msg=f"copy {k}: torques"
        )
    assert np.abs(logs[0].q - logs[1].q).max() > 1e-4, "the payload changed nothing"
    cont = _variant("centauro_arm_fast_pd")
    with pytest.raises(ValueError, match="a batch needs plant: discrete"):
        build_batch([loadeds[0], cont])
    other = _variant("centauro_arm_fast_pd", plant="discrete", log_period=0.002)
    with pytest.raises(ValueError, match="log_period: 0.002 differs"):
        build_batch([loadeds[0], other])


def _expected_forces(ep, q, v, th, thd, u, ext, n_link_v):
    """The closed form written from the robot spec: tau_e = psi(theta - q) + d_s
    (theta_dot - q_dot) on the elastic links, u - tau_e - beta_c tanh(theta_dot /
    w_c) on the rotors (their viscous friction is damping, implicit in the step),
    u - beta_c tanh(q_dot / w_c) on rigid joints, -psi_p(q) on passive ones, plus
    tau_ext. Returns (link generalized force (n_link_v, plant order), rotor torques,
    tau_e)."""
    from ej_drake.robot.spec import make_spring

    lay, spec = ep.layout, ep.robot.spec
    links = np.zeros(n_link_v)
    rotor, tau_e = np.zeros(lay.n_elastic), []
    w_c = spec.coulomb_velocity_scale
    for k, i in enumerate(lay.elastic):
        js = spec.joints[lay.names[i]]
        qi, vi = q[lay.q_start[i]], v[lay.v_start[i]]
        t = float(make_spring(js.spring).torque(th[k] - qi)) + js.spring_damping * (thd[k] - vi)
        tau_e.append(t)
        links[lay.v_start[i]] = t
        rotor[k] = u[lay.elastic_in_measured[k]] - t - js.motor_coulomb * np.tanh(thd[k] / w_c)
    for k, i in enumerate(lay.rigid):
        js = spec.joints[lay.names[i]]
        links[lay.v_start[i]] = u[lay.rigid_in_measured[k]] - js.motor_coulomb * np.tanh(
            v[lay.v_start[i]] / w_c
        )
    for i in lay.passive:
        js = spec.joints[lay.names[i]]
        links[lay.v_start[i]] = -float(make_spring(js.spring).torque(q[lay.q_start[i]]))
    links[lay.v_start] += ext
    return links, rotor, tau_e


def _closed_form(ep, seed=12):
    """(x, u, ext, generalized force, tau_e) at a random state of a plant whose rotors
    are bodies (the Python element): :func:`_expected_forces` in the plant's order."""
    cfg = ep.motor_side._cfgs[0]
    lay = ep.layout
    rng = np.random.default_rng(seed)
    x = rng.uniform(-0.3, 0.3, cfg.nq + cfg.nv)
    u = rng.uniform(-5, 5, lay.n_measured)
    ext = rng.uniform(-2, 2, lay.n)
    q, v = x[: cfg.nq], x[cfg.nq :]
    links, rotor, tau_e = _expected_forces(ep, q, v, q[cfg.rotor_q], v[cfg.rotor_v], u, ext, cfg.nv)
    links[cfg.rotor_v] = rotor
    return x, u, ext, links, tau_e


@pytest.mark.parametrize("robot", ROBOTS)
def test_transmission_forces_closed_form(robot):
    """The discrete plant's compiled Python force element at a random state against
    the closed form (_closed_form); spring_torque = tau_e; the AutoDiffXd element
    computes the same."""
    from pydrake.autodiffutils import ExtractValue, InitializeAutoDiff

    ep = make_discrete_elastic_plant(robot, 1e-3, transmission="python")
    forces = ep.motor_side
    x, u, ext, expected, tau_e = _closed_form(ep)
    ctx = forces.CreateDefaultContext()
    forces.GetInputPort("state_and_torque").FixValue(ctx, np.concatenate([x, u]))
    forces.GetInputPort("plant_state").FixValue(ctx, x)
    forces.GetInputPort("external_torque").FixValue(ctx, ext)
    got = forces.GetOutputPort("generalized_force").Eval(ctx)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-9, err_msg=f"{robot}: force")
    np.testing.assert_allclose(
        forces.GetOutputPort("spring_torque").Eval(ctx),
        tau_e,
        rtol=1e-12,
        atol=1e-9,
        err_msg=f"{robot}: spring torque",
    )
    ad = forces.ToAutoDiffXd()
    c_ad = ad.CreateDefaultContext()
    xu = InitializeAutoDiff(np.concatenate([x, u])).ravel()
    ad.GetInputPort("state_and_torque").FixValue(c_ad, xu)
    ad.GetInputPort("plant_state").FixValue(c_ad, xu[: len(x)])
    ad.GetInputPort("external_torque").FixValue(c_ad, ext)
    np.testing.assert_allclose(
        ExtractValue(ad.GetOutputPort("generalized_force").Eval(c_ad)).ravel(),
        expected,
        rtol=1e-12,
        atol=1e-9,
        err_msg=f"{robot}: AutoDiffXd force",
    )


# Robots whose springs are all linear: the transmission is made of Drake C++ parts.
LINEAR_ROBOTS = ["single_joint", "flexible_base_arm", "centauro_arm", "flexible_base_arm_3d"]


@pytest.mark.parametrize("robot", LINEAR_ROBOTS)
def test_primitive_transmission_closed_form(robot):
    """With linear springs the discrete plant's transmission is Drake C++ systems
    (rotors in a LinearSystem, their Coulomb friction a SymbolicVectorSystem, a
    MatrixGain for the links, DoorHinges on rigid joints) at a random state: the
    links' force read inside the plant (applied generalized force plus the
    DoorHinges' generalized forces, less the joint damping) and one rotor step
    (implicit viscous friction) equal the closed form; spring_torque = tau_e; an
    unconnected external_torque is zero."""
    from pydrake.multibody.tree import MultibodyForces

    ep = make_discrete_elastic_plant(robot, 1e-3)
    assert isinstance(ep.motor_side, PrimitiveTransmission), robot
    lay, spec, h = ep.layout, ep.robot.spec, ep.time_step
    rng = np.random.default_rng(12)
    nq, nv = ep.plant.num_positions(), ep.plant.num_velocities()
    x = rng.uniform(-0.3, 0.3, nq + nv)
    th, thd = rng.uniform(-0.3, 0.3, (2, lay.n_elastic))
    u = rng.uniform(-5, 5, lay.n_measured)
    ext = rng.uniform(-2, 2, lay.n)
    q, v = x[:nq], x[nq:]
    links, rotor, tau_e = _expected_forces(ep, q, v, th, thd, u, ext, nv)
    B = np.array([spec.joints[lay.names[i]].motor_inertia for i in lay.elastic])
    fv = np.array([spec.joints[lay.names[i]].motor_viscous for i in lay.elastic])
    thd_next = (thd + h / B * rotor) / (1.0 + h * fv / B)
    for connected in (True, False):
        ctx = ep.diagram.CreateDefaultContext()
        pc = ep.plant.GetMyContextFromRoot(ctx)
        ep.plant.SetPositionsAndVelocities(pc, x)
        ep.set_state(ctx, q[lay.q_start], v[lay.v_start], theta=th, theta_dot=thd)
        ep.input_port("motor_torque").FixValue(ctx, u)
        if connected:
            ep.input_port("external_torque").FixValue(ctx, ext)
        applied = ep.plant.get_applied_generalized_force_input_port().Eval(pc)
        forces = MultibodyForces(ep.plant)
        ep.plant.CalcForceElementsContribution(pc, forces)  # gravity: body forces only
        want = links.copy()
        for j in ep.plant.GetJointIndices():  # joint damping (implicit in the step) is
            joint = ep.plant.get_joint(j)  # among the force elements' contributions
            for a, d in enumerate(joint.GetDampingVector(pc)):
                want[joint.velocity_start() + a] -= d * v[joint.velocity_start() + a]
        if not connected:
            want[lay.v_start] -= ext
        np.testing.assert_allclose(
            applied + forces.generalized_forces(),
            want,
            rtol=1e-12,
            atol=1e-9,
            err_msg=f"{robot}: force (ext {connected})",
        )
        np.testing.assert_allclose(
            ep.output_port("spring_torque").Eval(ctx),
            tau_e,
            rtol=1e-12,
            atol=1e-9,
            err_msg=f"{robot}: spring torque",
        )
        if lay.n_elastic:
            rotors = ep.motor_integrator
            step = (
                rotors.EvalUniquePeriodicDiscreteUpdate(rotors.GetMyContextFromRoot(ctx))
                .get_vector()
                .CopyToVector()
            )
            np.testing.assert_allclose(
                step,
                np.concatenate([th + h * thd_next, thd_next]),
                rtol=1e-12,
                atol=1e-12,
                err_msg=f"{robot}: rotor step",
            )


def test_primitive_and_python_transmissions_simulate_alike():
    """The same discrete run (7-DoF arm, constant random torques, a random start)
    with either transmission: the states after 0.3 s agree to round-off."""
    runs = []
    for transmission in ("auto", "python"):
        ep = make_discrete_elastic_plant("centauro_arm", 1e-3, transmission=transmission)
        ctx = ep.diagram.CreateDefaultContext()
        rng = np.random.default_rng(0)
        ep.input_port("motor_torque").FixValue(ctx, rng.uniform(-5, 5, ep.layout.n_measured))
        lay = ep.layout
        q, v, th, thd = (
            rng.uniform(-0.1, 0.1, m) for m in (lay.n, lay.n, lay.n_elastic, lay.n_elastic)
        )
        ep.set_state(ctx, q, v, theta=th + q[lay.elastic], theta_dot=thd)
        Simulator(ep.diagram, ctx).AdvanceTo(0.3)
        runs.append(np.array(ep.output_port("state").Eval(ctx)))
    assert np.abs(runs[0]).max() > 0.05  # it moved
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=1e-9)


def test_nonlinear_springs_keep_the_python_element_and_bad_transmission_is_refused():
    from ej_drake.plant.transmission import TransmissionForces

    for robot in ("single_joint_fsj", "hand_arm"):  # FSJ-like springs
        assert isinstance(
            make_discrete_elastic_plant(robot, 1e-3).motor_side, TransmissionForces
        ), robot
    with pytest.raises(ValueError, match="'auto' or 'python'"):
        make_discrete_elastic_plant("single_joint", 1e-3, transmission="c++")
