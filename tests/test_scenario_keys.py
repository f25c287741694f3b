"""The scenario describes the whole experiment: the ``environment`` key (a rope
pendulum or an obstacle to hit) and the ``external_torque`` key (a filtered
end-effector torque, a seeded random smooth torque, steps), each equal to the
hand-wired construction the papers used before, and refused in one line when bad."""

import numpy as np
import pytest
from pydrake.systems.primitives import MatrixGain

from ej_drake.analysis.contact import contact_episodes, logged_contact
from ej_drake.errors import ScenarioError
from ej_drake.scenario import build_scenario, load_scenario, with_changes
from ej_drake.scenario.disturbance import (
    EndEffectorTorque,
    RandomSmoothTorque,
    SineTorque,
    TorqueStep,
    TorqueSteps,
    external_torque_function,
)
from ej_drake.scenario.environment import Obstacle, RopePendulum, environment_hook, rope_pivot
from ej_drake.scenario.run import advance, collect_log
from ej_drake.trajectories.filters import FilteredStepSource


def _shipped_with(tmp_path, name: str, keys: str):
    """The Scenario of a file: shipped scenario ``name``'s text plus the YAML ``keys``."""
    p = tmp_path / "s.yaml"
    p.write_text(load_scenario(name).path.read_text() + "\n" + keys)
    return load_scenario(p).scenario


def _run(built, T):
    _, ctx, wall = advance(built, T)
    return collect_log(built, ctx, wall), ctx


# -- environment -----------------------------------------------------------------------
def test_rope_pendulum_key_equals_the_hand_wired_pendulum():
    """keppler_impact.yaml (environment: !RopePendulum) against the same scenario
    with the pendulum added by an add_environment hook at the pivot computed by
    hand from the hand's position at the hold posture: the same run, exactly."""
    from ej_drake.controllers.model import ControllerModel

    loaded = with_changes("keppler_impact", duration=0.8)
    model = ControllerModel.from_robot("hand_arm")
    ctx = model.plant.CreateDefaultContext()
    model.plant.SetPositions(ctx, np.array([0.3, 0.2, 0.0, 1.3]))
    hand = model.plant.GetBodyByName("forearm").EvalPoseInWorld(ctx).multiply([0, 0, -0.30])
    env = RopePendulum()
    by_hand = build_scenario(
        with_changes(loaded, environment=None),
        add_environment=environment_hook(env, rope_pivot(env, hand)),
    )
    by_key = build_scenario(loaded)
    log_h, ctx_h = _run(by_hand, 0.8)
    log_k, ctx_k = _run(by_key, 0.8)
    assert np.array_equal(log_h.q, log_k.q) and np.array_equal(log_h.theta, log_k.theta)
    eps = contact_episodes(log_k.t, logged_contact(by_key, ctx_k))
    # Released at +45 deg on a 0.6 m rope, it reaches the hand after about half a
    # swing period (pi sqrt(L/g) = 0.78 s): first touch between 0.4 and 0.7 s.
    assert eps and 0.4 < eps[0][0] < 0.7, eps
    assert eps == contact_episodes(log_h.t, logged_contact(by_hand, ctx_h))


def test_an_exaggerated_replay_draws_the_environment_of_the_key(tmp_path):
    """A replay redrawn from logged positions (exaggerate > 1) of a scenario whose
    bodies come from its environment key: the drawing plant gets the pendulum too
    (it refused the run's positions, 5 per sample for 4 robot joints, before)."""
    from ej_drake.viz.replay import record_replay

    out = tmp_path / "impact.html"
    replay = record_replay(load_scenario("keppler_impact"), out, duration=0.05, exaggerate=2.0)
    assert out.stat().st_size > 10_000 and len(replay.log.t) == 51


def test_obstacle_is_hit_and_bad_entries_are_refused_in_one_line():
    """A sphere welded just touching the hand (0.5 mm overlap) under the motor PD:
    the robot is in contact; a missing body, a non-positive mass and a 2-vector
    position are refused naming the key."""
    from ej_drake.controllers.model import ControllerModel

    model = ControllerModel.from_robot("hand_arm")
    ctx = model.plant.CreateDefaultContext()
    model.plant.SetPositions(ctx, np.array([0.3, 0.2, 0.0, 1.3]))
    hand = model.plant.GetBodyByName("forearm").EvalPoseInWorld(ctx).multiply([0, 0, -0.30])
    above = hand + [0.0, 0.0, 0.06 + 0.05 - 0.0005]
    loaded = with_changes(
        "hand_arm_hold",
        environment=Obstacle(position=list(map(float, above)), radius=0.05),
        duration=0.05,
    )
    built = build_scenario(loaded)
    log, c = _run(built, 0.05)
    assert logged_contact(built, c).any()

    with pytest.raises(ScenarioError) as e:
        build_scenario(with_changes("keppler_impact", environment__target_body="no_such_body"))
    assert "environment.target_body" in str(e.value) and "forearm" in str(e.value)
    assert "\n" not in str(e.value).strip()
    with pytest.raises(ScenarioError, match="environment.mass"):
        with_changes("keppler_impact", environment__mass=0.0)
    with pytest.raises(ScenarioError, match="environment.position"):
        with_changes("keppler_hold", environment=Obstacle(position=[0.0, 1.0]))


# -- external torque -------------------------------------------------------------------
def _ott_torque_scenario(duration=1.0):
    return with_changes("ott_torque_5iter", duration=duration)


def test_end_effector_torque_key_equals_the_hand_wired_step():
    """Ott's 5 Nm end-effector torque as a key against the hook that wired a
    FilteredStepSource through J_angle^T by hand (the task's angle row at the
    default configuration): the same run, exactly."""
    loaded = _ott_torque_scenario(1.0)

    def hook(builder, built):
        task = built.controller.task
        q = task.model.plant.GetPositions(task.model.plant.CreateDefaultContext())
        _, J, _ = task.evaluate(q, task.default_set_point)
        src = builder.AddSystem(FilteredStepSource([0.0], [5.0], 0.0))
        D = np.zeros((built.plant.layout.n, 5))
        D[:, 0] = np.array(J[2], float)
        gain = builder.AddSystem(MatrixGain(D))
        builder.Connect(src.get_output_port(), gain.get_input_port())
        builder.Connect(gain.get_output_port(), built.plant.diagram.GetInputPort("external_torque"))

    by_hand = build_scenario(loaded, extra=hook)
    spec = EndEffectorTorque(magnitude=5.0, frame="ee", axis=[0.0, -1.0, 0.0])
    by_key = build_scenario(with_changes(loaded, external_torque=spec))
    log_h, _ = _run(by_hand, 1.0)
    log_k, _ = _run(by_key, 1.0)
    assert np.array_equal(log_h.q, log_k.q)
    # The torque moved the arm (not a silent no-op): the base deflects.
    assert np.abs(log_k.q[-1] - log_k.q[0]).max() > 1e-4


def test_random_and_step_torques_reach_the_plant_as_their_function_says():
    """The plant's external_torque input equals external_torque_function at sample
    times, for a seeded random smooth torque (zero at both ends) and for steps."""
    from ej_drake.controllers.model import ControllerModel

    for spec in (
        RandomSmoothTorque(seed=7, knot_spacing=0.1, amplitude=[2.0, 1.0, 1.0, 0.5]),
        TorqueSteps(
            steps=[TorqueStep(0.1, [1.0, 0.0, 0.0, 0.0]), TorqueStep(0.3, [0.0, -2.0, 0.5, 0.0])]
        ),
    ):
        loaded = with_changes("hand_arm_hold", external_torque=spec, duration=0.5)
        built = build_scenario(loaded)
        f = external_torque_function(spec, ControllerModel.from_robot("hand_arm"), 0.5)
        ctx = built.diagram.CreateDefaultContext()
        port = built.plant.diagram.GetInputPort("external_torque")
        pctx = built.plant.diagram.GetMyContextFromRoot(ctx)
        for t in (0.0, 0.05, 0.1, 0.2, 0.3, 0.45, 0.5, 0.7):
            ctx.SetTime(t)
            assert np.allclose(port.Eval(pctx), f(t), atol=1e-12, rtol=0), (spec, t)
        if isinstance(spec, RandomSmoothTorque):
            assert np.abs(f(0.0)).max() == 0.0 and np.abs(f(0.5)).max() < 1e-12
            assert np.abs(f(0.25)).max() > 0.01
        else:
            assert np.array_equal(f(0.05), np.zeros(4)) and f(0.2)[0] == 1.0 and f(0.4)[1] == -2.0


@pytest.mark.parametrize(
    "spec, key",
    [
        (EndEffectorTorque(frame=""), "external_torque.frame"),
        (EndEffectorTorque(frame="ee", axis=[0.0, 0.0, 0.0]), "external_torque.axis"),
        (RandomSmoothTorque(knot_spacing=0.0), "external_torque.knot_spacing"),
        (
            TorqueSteps(steps=[TorqueStep(0.2, [0.0] * 4), TorqueStep(0.1, [0.0] * 4)]),
            "external_torque.steps",
        ),
        (TorqueSteps(steps=[]), "external_torque.steps"),
        (SineTorque(), "external_torque.amplitude"),
        (SineTorque(amplitude=[1.0, 1.0], frequency=[2.0]), "external_torque.frequency"),
        (SineTorque(amplitude=[1.0], frequency=[2.0], phase=[0.0, 1.0]), "external_torque.phase"),
        (SineTorque(amplitude=[float("nan")], frequency=[2.0]), "external_torque.amplitude"),
        (
            TorqueSteps(steps=[TorqueStep(0.1, [0.0] * 4), TorqueStep(0.2, [0.0] * 3)]),
            "external_torque.steps",
        ),
    ],
)
def test_bad_external_torque_is_refused_naming_the_key(spec, key):
    with pytest.raises(ScenarioError) as e:
        with_changes("hand_arm_hold", external_torque=spec)
    assert key in str(e.value) and "\n" not in str(e.value).strip()


def test_wrong_joint_count_and_unknown_frame_are_refused_at_build():
    with pytest.raises(ScenarioError) as e:
        build_scenario(
            with_changes(
                "hand_arm_hold", external_torque=TorqueSteps(steps=[TorqueStep(0.1, [1.0, 2.0])])
            )
        )
    assert "external_torque" in str(e.value) and "4 joints" in str(e.value)
    with pytest.raises(ScenarioError) as e:
        build_scenario(
            with_changes("hand_arm_hold", external_torque=EndEffectorTorque(frame="nope"))
        )
    assert "nope" in str(e.value)


def test_sine_torque_key_equals_the_hand_wired_sines_and_feeds_a_known_torque_law():
    """Keppler's passivity run (random sines on the tracking run) as a key against
    the hook that wired Drake's Sine to the plant and, for the audit-only law
    (known_external_torque), [tau_ext; tau_ext_dot] to the law by hand: the same
    runs, exactly; the key's function and rate are the Sine's outputs."""
    import dataclasses

    from pydrake.systems.primitives import Multiplexer, Sine

    from ej_drake.controllers.keppler import KepplerController
    from ej_drake.controllers.model import ControllerModel

    a, w, p = np.full(4, 3.0), 2 * np.pi * np.array([1.3, 2.1, 3.7, 4.4]), np.arange(4.0)
    sines = SineTorque(amplitude=a.tolist(), frequency=w.tolist(), phase=p.tolist())
    base = with_changes("keppler_tracking_constant", duration=0.3)
    known = dataclasses.replace(base.scenario.controller, known_external_torque=True)
    for spec in (base.scenario.controller, known):
        handles = {}

        def hook(builder, built, spec=spec, handles=handles):
            s = handles["sine"] = builder.AddSystem(Sine(a, w, p))
            builder.Connect(s.get_output_port(0), built.plant.input_port("external_torque"))
            if spec.known_external_torque:
                mux = builder.AddSystem(Multiplexer([4, 4]))
                builder.Connect(s.get_output_port(0), mux.get_input_port(0))
                builder.Connect(s.get_output_port(1), mux.get_input_port(1))
                port = built.controller.GetInputPort("external_torque_known")
                builder.Connect(mux.get_output_port(0), port)

        own = lambda model, spec=spec: KepplerController(model, spec)  # noqa: E731
        by_hand = build_scenario(with_changes(base, controller=spec), extra=hook, controller=own)
        by_key = build_scenario(with_changes(base, controller=spec, external_torque=sines))
        log_h, ctx = _run(by_hand, 0.3)
        log_k, _ = _run(by_key, 0.3)
        assert np.array_equal(log_h.q, log_k.q) and np.array_equal(log_h.theta, log_k.theta)
    plain, _ = _run(build_scenario(base), 0.3)  # no torque: the sines moved the arm
    assert np.abs(log_k.q - plain.q).max() > 1e-4, np.abs(log_k.q - plain.q).max()
    sine = handles["sine"]
    sctx = sine.GetMyContextFromRoot(ctx)
    f = external_torque_function(sines, ControllerModel.from_robot("hand_arm"), 0.3)
    for order in range(3):
        drake = np.asarray(sine.get_output_port(order).Eval(sctx))
        assert np.allclose(sines.torque(ctx.get_time(), 4, order), drake, rtol=1e-14, atol=1e-12)
    assert np.allclose(f(ctx.get_time()), sine.get_output_port(0).Eval(sctx), rtol=1e-14)


def test_sines_not_a_multiple_of_the_joint_count_are_refused_at_build():
    sines = SineTorque(amplitude=[1.0] * 3, frequency=[2.0] * 3)
    with pytest.raises(ScenarioError) as e:
        build_scenario(with_changes("hand_arm_hold", external_torque=sines))
    assert "external_torque" in str(e.value) and "3 components for a robot with 4" in str(e.value)


def test_the_new_keys_load_from_a_scenario_file(tmp_path):
    """log_commanded_torque, observer_monitors and !SineTorque written in YAML."""
    sc = _shipped_with(
        tmp_path,
        "keppler_hold",
        "log_commanded_torque: true\n"
        "observer_monitors: [{gain: [30.0]}, {gain: [300.0]}]\n"
        "external_torque: !SineTorque {amplitude: [1, 1, 1, 1], frequency: [3, 4, 5, 6]}\n",
    )
    assert sc.log_commanded_torque is True
    assert [m.gain for m in sc.observer_monitors] == [[30.0], [300.0]]
    assert isinstance(sc.external_torque, SineTorque) and sc.external_torque.frequency[3] == 6


def test_a_batch_copy_refuses_a_known_torque_law_without_a_known_rate():
    import dataclasses

    from ej_drake.scenario.batch import build_batch

    base = with_changes("keppler_tracking_constant", duration=0.1, plant="discrete")
    known = dataclasses.replace(base.scenario.controller, known_external_torque=True)
    with pytest.raises(ScenarioError) as e:
        build_batch([base, with_changes(base, controller=known)])
    assert "external_torque" in str(e.value) and "!SineTorque" in str(e.value)


def test_a_known_torque_law_without_a_known_rate_is_refused_in_one_line():
    import dataclasses

    base = with_changes("keppler_tracking_constant", duration=0.1)
    known = dataclasses.replace(base.scenario.controller, known_external_torque=True)
    with pytest.raises(ScenarioError) as e:
        build_scenario(with_changes(base, controller=known))
    assert "external_torque" in str(e.value) and "!SineTorque" in str(e.value)
    steps = TorqueSteps(steps=[TorqueStep(0.05, [1.0, 0.0, 0.0, 0.0])])
    with pytest.raises(ScenarioError) as e:
        build_scenario(with_changes(base, controller=known, external_torque=steps))
    assert "external_torque" in str(e.value) and "!TorqueSteps" in str(e.value)
    assert "\n" not in str(e.value).strip()


def test_a_scenario_file_takes_the_keys(tmp_path):
    """Both keys written in YAML, with their tags."""
    sc = _shipped_with(
        tmp_path,
        "hand_arm_hold",
        "environment: !Obstacle {position: [0.0, 0.5, 0.0], radius: 0.05}\n"
        "external_torque: !TorqueSteps {steps: [{time: 0.1, torque: [0.0, 1.0, 0.0, 0.0]}]}\n",
    )
    assert isinstance(sc.environment, Obstacle) and isinstance(sc.external_torque, TorqueSteps)


# -- probes ----------------------------------------------------------------------------
def test_probes_sample_without_changing_the_run(tmp_path):
    """probes: the controller's storage every 10 control periods and the plant
    energy every period, on Keppler's hold from its initial offset: the run is the
    unprobed run exactly, the samples land on the grid, S decreases (the loop
    settles; no external torque), and run.npz carries them."""
    from ej_drake.scenario import simulate
    from ej_drake.scenario.probes import Probe

    base = with_changes("keppler_hold", duration=0.5)
    probed = with_changes(base, probes=[Probe("storage", 10), Probe("plant_energy", 1)])
    plain = simulate(build_scenario(base))
    log = simulate(build_scenario(probed))
    assert np.array_equal(plain.q, log.q) and np.array_equal(plain.theta, log.theta)
    t_s, S = log.probes["storage"]
    t_e, E = log.probes["plant_energy"]
    assert len(t_s) == 51 and len(t_e) == 501
    assert np.allclose(t_s, np.arange(51) * 0.01, atol=1e-12, rtol=0)
    assert np.all(np.isfinite(S)) and S[-1] < 0.5 * S[0], S
    log.save_npz(tmp_path / "run.npz")
    with np.load(tmp_path / "run.npz") as z:
        assert np.array_equal(z["probe_storage"], S) and np.array_equal(z["probe_storage_t"], t_s)


def test_bad_probes_are_refused_in_one_line():
    from ej_drake.scenario.probes import Probe

    with pytest.raises(ScenarioError, match=r"probes\[0\].quantity"):
        with_changes("keppler_hold", probes=[Probe("torque", 1)])
    with pytest.raises(ScenarioError, match=r"probes\[1\].every"):
        with_changes("keppler_hold", probes=[Probe("storage", 1), Probe("storage", 0)])
    from ej_drake.controllers.baseline import ZeroTorque
    from ej_drake.scenario import simulate

    loaded = with_changes(
        "hand_arm_hold", controller=ZeroTorque(), probes=[Probe("storage", 1)], duration=0.1
    )
    with pytest.raises(ScenarioError) as e:
        simulate(build_scenario(loaded))
    assert "ZeroTorque declares no storage function" in str(e.value)


# -- the commanded torque ----------------------------------------------------------------
def test_log_commanded_torque_logs_the_law_before_saturation(tmp_path, monkeypatch):
    """log_commanded_torque: the controller's own torque, logged with the run, equals
    a VectorLogSink wired by hand to the controller's output (the experiments' former
    hook); the run is the same run; where the law asks for more than the 65 Nm limit
    the applied torque is the limit; run.npz and a log streamed to disk carry it; the
    fused stack refuses it in one line."""
    from pydrake.systems.primitives import VectorLogSink

    from ej_drake.scenario import run as run_module
    from ej_drake.scenario import simulate

    base = with_changes("hand_arm_move", duration=0.2, initial_offset=[0.3] * 4)
    hooked = {}

    def hook(builder, built):
        port = built.controller.GetOutputPort("motor_torque")
        sink = builder.AddSystem(VectorLogSink(port.size(), publish_period=0.001))
        builder.Connect(port, sink.get_input_port())
        hooked["sink"] = sink

    b = build_scenario(base, extra=hook)
    plain, ctx = _run(b, 0.2)
    by_hand = hooked["sink"].FindLog(ctx).data().T
    log = simulate(build_scenario(with_changes(base, log_commanded_torque=True)))
    assert plain.commanded_torque is None
    assert np.array_equal(log.commanded_torque, by_hand)
    assert np.array_equal(log.q, plain.q) and np.array_equal(log.motor_torque, plain.motor_torque)
    over = np.abs(log.commanded_torque) > 65.0
    assert over.any(), np.abs(log.commanded_torque).max()
    assert np.allclose(np.abs(log.motor_torque[over]), 65.0, rtol=0, atol=1e-9)
    assert log.head(10).commanded_torque.shape == (10, 4)
    log.save_npz(tmp_path / "run.npz")
    with np.load(tmp_path / "run.npz") as z:
        assert np.array_equal(z["commanded_torque"], log.commanded_torque)
    monkeypatch.setattr(run_module, "LOG_CHUNK_BYTES", 4096)  # stream every few samples
    streamed = simulate(build_scenario(with_changes(base, log_commanded_torque=True)))
    assert streamed.store is not None
    assert np.array_equal(np.asarray(streamed.commanded_torque), log.commanded_torque)
    with pytest.raises(ScenarioError, match="control_stack.*log_commanded_torque"):
        build_scenario(with_changes(base, log_commanded_torque=True, control_stack="fused"))


# -- observer monitors --------------------------------------------------------------------
def test_observer_monitors_log_like_hand_wired_observers_and_leave_the_run():
    """observer_monitors: one logged observer per gain on the noisy hold, equal to
    observers wired by hand to the controller's measured_state (Keppler's study
    before the key), the run itself unchanged; a bad gain is refused naming the
    entry; the fused stack refuses the key in one line."""
    from pydrake.systems.primitives import VectorLogSink

    from ej_drake.estimation.momentum_observer import MomentumObserver, MomentumObserverSpec
    from ej_drake.estimation.noise import SensorNoise

    gains = (30.0, 300.0)
    base = with_changes("keppler_hold", duration=0.3, sensor_noise=SensorNoise(seed=3))
    hooked = []

    def hook(builder, built):
        for K in gains:
            obs = builder.AddSystem(MomentumObserver(built.controller_model, [K], period=0.001))
            builder.ConnectToSame(
                built.controller.GetInputPort("measured_state"), obs.GetInputPort("measured_state")
            )
            sink = builder.AddSystem(VectorLogSink(4, publish_period=0.001))
            builder.Connect(obs.GetOutputPort("external_torque_estimate"), sink.get_input_port())
            hooked.append((obs, sink))

    by_hand = build_scenario(base, extra=hook)

    def initial(ctx):
        by_hand.set_initial_conditions(ctx)
        for obs, _ in hooked:
            obs.initialize_state(obs.GetMyMutableContextFromRoot(ctx))

    _, ctx_h, _ = advance(by_hand, 0.3, initial_conditions=initial)
    specs = [MomentumObserverSpec(gain=[K]) for K in gains]
    by_key = build_scenario(with_changes(base, observer_monitors=specs))
    log_k, ctx_k = _run(by_key, 0.3)
    assert np.array_equal(collect_log(by_hand, ctx_h).q, log_k.q)
    assert len(by_key.monitors) == 2
    for i, (_, sink) in enumerate(hooked):
        want = sink.FindLog(ctx_h).data()
        got = by_key.loggers[f"observer_monitor_{i}"].FindLog(ctx_k).data()
        assert np.array_equal(want, got) and np.abs(got).max() > 0
    with pytest.raises(ScenarioError) as e:
        build_scenario(with_changes(base, observer_monitors=[MomentumObserverSpec(gain=[-1.0])]))
    assert "observer_monitors[0]" in str(e.value), str(e.value)
    with pytest.raises(ScenarioError, match="control_stack.*observer_monitors"):
        build_scenario(with_changes(base, observer_monitors=specs, control_stack="fused"))
