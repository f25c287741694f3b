"""The momentum observer (De Luca's residual) on the 4-DoF Hand-Arm-like arm:
p and beta against Drake, the residual's first-order response to known tau_ext
(constant and sinusoidal, continuous and sampled), zero residual in free motion,
the compiled path against the generic one, AutoDiffXd, the Keppler controller fed
by it, Drake's contact torque, and bad input."""

import dataclasses

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import ConstantVectorSource, Linearize, Sine, VectorLogSink

from ej_drake.analysis.contact import (
    first_contact,
    first_order_filter,
    robot_contact_torque,
    sampled_filter,
)
from ej_drake.controllers.keppler import KepplerController, KepplerPb, keppler_torque
from ej_drake.controllers.model import ControllerModel
from ej_drake.estimation.momentum_observer import (
    MomentumObserver,
    MomentumObserverSpec,
    momentum_and_beta,
    residual_step,
)
from ej_drake.robot import Elastic
from ej_drake.scenario.builder import build_scenario
from ej_drake.scenario.schema import LoadedScenario, Scenario
from ej_drake.trajectories import Hold

HOLD = [0.3, 0.2, 0.0, 1.3]
AMP = np.array([3.0, 2.0, 1.0, 2.0])
W = np.array([7.0, 11.0, 13.0, 17.0])
PHASE = np.array([0.3, 1.0, 2.0, 0.5])


def damped(robot):
    """The arm with link damping and spring damping (both enter the observer's model)."""
    return robot.with_joints(Elastic, link_damping=0.7, spring_damping=2.0)


@pytest.fixture(scope="module")
def model():
    from ej_drake.robot import load_robot

    return ControllerModel.from_robot(damped(load_robot("hand_arm")))


def _measured(seed):
    rng = np.random.default_rng(seed)
    q = np.array(HOLD) + 0.2 * rng.standard_normal(4)
    theta = q + 0.05 * rng.standard_normal(4)
    return np.concatenate([q, theta, rng.standard_normal(4), rng.standard_normal(4)])


def test_momentum_and_beta_match_drake(model):
    """p = M qd and beta = tau_J + C^T qd - g - D qd from Drake's mass matrix (its
    rate by central differences along qd), bias term C qd and gravity."""
    plant, ctx = model.plant, model.plant.CreateDefaultContext()

    def M(q):
        plant.SetPositions(ctx, q)
        return plant.CalcMassMatrix(ctx)

    d = np.asarray(model.tree.damping, float)
    assert np.all(d == 0.7), d
    for seed in range(3):
        rng = np.random.default_rng(seed)
        q, qd, tau = rng.standard_normal(4), rng.standard_normal(4), rng.standard_normal(4)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, qd)
        Cqd, g = plant.CalcBiasTerm(ctx), -plant.CalcGravityGeneralizedForces(ctx)
        h = 1e-6
        Mdot = (M(q + h * qd) - M(q - h * qd)) / (2 * h)
        p, beta = momentum_and_beta(model.tree, q, qd, tau)
        np.testing.assert_allclose(p, M(q) @ qd, atol=1e-12, err_msg="p = M qd")
        np.testing.assert_allclose(
            beta,
            tau + Mdot @ qd - Cqd - g - d * qd,
            atol=1e-8,
            err_msg="beta = tau_J + C^T qd - g - D qd",
        )
        pa, ba = momentum_and_beta(
            model.tree,
            np.array([AutoDiffXd(v) for v in q]),
            np.array([AutoDiffXd(v) for v in qd]),
            tau.astype(object),
        )
        np.testing.assert_allclose(
            [v.value() for v in ba], beta, atol=1e-12, err_msg="AutoDiffXd beta"
        )


def test_residual_step_closed_form():
    """residual_step: exact for a constant input (p_dot - beta = w held): from r = 0
    after dt, r = (1 - e^(-K dt)) w; dt = 0 returns r; AutoDiffXd dt agrees."""
    K = np.array([10.0, 100.0])
    w = np.array([2.0, -3.0])
    dt = 0.004
    p0 = np.array([0.1, 0.2])
    beta = np.array([0.5, -0.25])
    p1 = p0 + (w + beta) * dt
    r = residual_step(np.zeros(2), p0, p1, beta, beta, K, dt)
    np.testing.assert_allclose(r, (1 - np.exp(-K * dt)) * w, rtol=1e-12, err_msg="step")
    np.testing.assert_allclose(residual_step(r, p1, p1 + 1.0, beta, beta, K, 0.0), r)
    ra = residual_step(np.zeros(2), p0, p1, beta, beta, K, AutoDiffXd(dt))
    np.testing.assert_allclose([v.value() for v in ra], r, rtol=1e-12, err_msg="AutoDiffXd dt")


def _hold_scenario(period, gain, fed=False, torque="model", duration=1.0):
    sc = Scenario(
        robot="hand_arm",
        trajectory=Hold(positions=HOLD),
        controller=KepplerPb(damping="constant", external_torque="observer" if fed else "none"),
        control_period=period,
        saturate=False,
        duration=duration,
        observer=MomentumObserverSpec(gain=[gain], torque=torque),
    )
    sc.simulator.accuracy = 1e-8
    return LoadedScenario(sc)


def _run(loaded, source, T, robot_map=None, extra_observers=()):
    """Simulate with tau_ext from ``source`` (a System with output 0); returns
    (t, r, rate) of the scenario's observer and the same for each extra observer."""
    store = []

    def extra(builder, built):
        s = builder.AddNamedSystem("tau", source)
        builder.Connect(s.get_output_port(0), built.plant.diagram.GetInputPort("external_torque"))
        for obs in extra_observers:
            builder.AddSystem(obs)
            builder.ConnectToSame(
                built.observer.GetInputPort("measured_state"), obs.GetInputPort("measured_state")
            )
            sinks = []
            for name in ("external_torque_estimate", "external_torque_rate_estimate"):
                sink = builder.AddSystem(VectorLogSink(4, publish_period=0.001))
                builder.Connect(obs.GetOutputPort(name), sink.get_input_port())
                sinks.append(sink)
            store.append((obs, sinks))
        sink = builder.AddNamedSystem("log_rate", VectorLogSink(4, publish_period=0.001))
        builder.Connect(
            built.observer.GetOutputPort("external_torque_rate_estimate"), sink.get_input_port()
        )
        built.loggers["rate"] = sink

    built = build_scenario(loaded, extra=extra, robot_map=robot_map)
    sim = Simulator(built.diagram)
    ApplySimulatorConfig(loaded.scenario.simulator, sim)
    ctx = sim.get_mutable_context()
    built.set_initial_conditions(ctx)
    for obs, _ in store:
        obs.initialize_state(obs.GetMyMutableContextFromRoot(ctx))
    sim.Initialize()
    sim.AdvanceTo(T)
    lg = built.loggers["external_torque_estimate"].FindLog(ctx)
    out = [(lg.sample_times(), lg.data().T, built.loggers["rate"].FindLog(ctx).data().T)]
    for _, (s_r, s_rate) in store:
        out.append(
            (
                s_r.FindLog(ctx).sample_times(),
                s_r.FindLog(ctx).data().T,
                s_rate.FindLog(ctx).data().T,
            )
        )
    return out


@pytest.mark.parametrize("period", [0.0, 0.001], ids=["continuous", "sampled"])
def test_constant_tau_ext_first_order_response(period):
    """A constant tau_ext from t = 0 on the holding arm: r = (1 - e^(-K_O t)) tau_ext,
    so r(1/K_O) = (1 - 1/e) tau_ext, and the rate is K_f/(s + K_f) of r_dot =
    K_O tau e^(-K_O t): K_O K_f tau (e^(-K_O t) - e^(-K_f t)) / (K_f - K_O)."""
    K, Kf = 100.0, 1000.0
    tau = np.array([2.0, -3.0, 1.5, 1.0])
    ((t, r, rate),) = _run(_hold_scenario(period, K), ConstantVectorSource(tau), 0.05)
    k = int(np.argmin(np.abs(t - 1.0 / K)))
    assert abs(t[k] - 1.0 / K) < 1e-9, t[k]
    # Sampled: the trapezoid mean of beta is O(T^2) (the arm starts moving under the
    # step; about 3e-4 relative at 1 ms, a quarter of it at 0.5 ms).
    rtol = 1e-4 if period == 0 else 1e-3
    np.testing.assert_allclose(
        r[k], (1 - np.exp(-1.0)) * tau, rtol=rtol, err_msg=f"r(1/K_O), period {period}"
    )
    np.testing.assert_allclose(
        r,
        (1 - np.exp(-K * t))[:, None] * tau,
        atol=rtol * np.abs(tau).max(),
        err_msg="r(t) = (1 - e^(-K_O t)) tau_ext",
    )
    # (sampled: both residuals are exact steps for a constant input, the same values)
    expected = K * Kf / (Kf - K) * (np.exp(-K * t) - np.exp(-Kf * t))[:, None] * tau
    np.testing.assert_allclose(
        rate, expected, atol=1e-3 * np.max(np.abs(expected)), err_msg="filtered rate"
    )


def _sine_interval_means(t0, t1):
    """Means of AMP sin(W t + PHASE) over [t0, t1] (closed form)."""
    return AMP * (np.cos(W * t0 + PHASE) - np.cos(W * t1 + PHASE)) / (W * (t1 - t0))


def test_sinusoidal_tau_ext_continuous_and_sampled():
    """Sinusoidal tau_ext: the continuous residual is the closed-form first-order
    filter; the sampled one is the exact step of the same filter with tau_ext held
    at its interval means (closed form); and the two versions agree."""
    K = 50.0
    sampled = MomentumObserver(ControllerModel.from_robot("hand_arm"), [K], period=0.001)
    (t, r, _), (ts, rs, _) = _run(
        _hold_scenario(0.0, K), Sine(AMP, W, PHASE), 0.6, extra_observers=[sampled]
    )

    def part(tt):
        return AMP * K / (K**2 + W**2) * (K * np.sin(W * tt + PHASE) - W * np.cos(W * tt + PHASE))

    closed = part(t[:, None]) - part(0.0) * np.exp(-K * t)[:, None]
    np.testing.assert_allclose(r, closed, atol=1e-6, err_msg="continuous residual")
    ref = np.zeros_like(rs)
    a = np.exp(-K * 0.001)
    for k in range(1, len(ts)):
        ref[k] = a * ref[k - 1] + (1 - a) * _sine_interval_means(ts[k - 1], ts[k])
    np.testing.assert_allclose(rs, ref, atol=1e-4, err_msg="sampled residual vs exact step")
    assert np.allclose(ts, t), "both logged every 1 ms"
    np.testing.assert_allclose(
        rs, r, atol=1e-3 * np.max(AMP), err_msg="sampled and continuous residuals"
    )


def test_zero_residual_in_free_motion():
    """No tau_ext along the fast tracking run (about 190 deg/s): |r| stays at the
    integration and sampling error, and the rate too."""
    from ej_drake.scenario import load_scenario

    base = load_scenario("keppler_tracking_constant")
    loaded = dataclasses.replace(
        base,
        scenario=dataclasses.replace(
            base.scenario, observer=MomentumObserverSpec(gain=[100.0]), duration=1.2
        ),
    )
    sampled = MomentumObserver(ControllerModel.from_robot("hand_arm"), [100.0], period=0.001)
    (t, r, rate), (_, rs, rates) = _run(
        loaded, ConstantVectorSource(np.zeros(4)), 1.2, extra_observers=[sampled]
    )
    assert np.max(np.abs(r)) < 1e-4, f"continuous residual in free motion {np.abs(r).max():.3e}"
    assert np.max(np.abs(rs)) < 1e-3, f"sampled residual in free motion {np.abs(rs).max():.3e}"
    assert np.max(np.abs(rate)) < 1e-1 and np.max(np.abs(rates)) < 1.0, (
        np.abs(rate).max(),
        np.abs(rates).max(),
    )


def test_sensor_torque_equals_model_torque():
    """With spring and link damping in the robot file, the observer fed by the plant's
    spring_torque (a torque sensor) and the one computing psi(phi) + d_s phi_dot from
    the measured deflection give the same residual."""
    outs = {}
    for torque in ("model", "sensor"):
        outs[torque] = _run(
            _hold_scenario(0.001, 100.0, torque=torque), Sine(AMP, W, PHASE), 0.2, robot_map=damped
        )[0][1]
    np.testing.assert_allclose(
        outs["sensor"], outs["model"], atol=1e-10, err_msg="sensor vs model tau_J"
    )
    assert np.max(np.abs(outs["model"])) > 0.5


def _eval(system, inputs, state=None, time=0.0):
    ctx = system.CreateDefaultContext()
    ctx.SetTime(time)
    for name, value in inputs.items():
        system.GetInputPort(name).FixValue(ctx, value)
    if state is not None:
        if system.num_continuous_states():
            ctx.SetContinuousState(state)
        else:
            ctx.SetDiscreteState(state)
    out = {
        name: system.GetOutputPort(name).Eval(ctx)
        for name in ("external_torque_estimate", "external_torque_rate_estimate")
    }
    if system.num_continuous_states():
        out["next"] = system.EvalTimeDerivatives(ctx).CopyToVector()
    else:
        out["next"] = system.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector().CopyToVector()
    return {
        k: np.array([v.value() if hasattr(v, "value") else v for v in np.ravel(x)])
        for k, x in out.items()
    }


@pytest.mark.parametrize("period", [0.0, 0.001], ids=["continuous", "sampled"])
@pytest.mark.parametrize("torque", ["model", "sensor"])
def test_compiled_path_matches_generic_autodiff(model, period, torque):
    """The float system (compiled kernel) against its AutoDiffXd conversion (generic
    numpy path): outputs and the state update, at random inputs and states."""
    obs = MomentumObserver(model, [30.0, 100.0, 100.0, 300.0], [900.0], torque, period)
    assert obs._fast is not None
    ad = obs.ToAutoDiffXd()
    rng = np.random.default_rng(1)
    for seed in range(3):
        inputs = {"measured_state": _measured(seed)}
        if torque == "sensor":
            inputs["spring_torque"] = rng.standard_normal(4)
        size = 8 if period == 0 else 17
        state = rng.standard_normal(size)
        time = 0.0
        if period:
            state[-1] = 0.0123  # the stored sample's time
            time = 0.0123 + 0.0007
        f = _eval(obs, inputs, state, time)
        g = _eval(ad, inputs, state, time)
        for key in f:
            np.testing.assert_allclose(
                f[key],
                g[key],
                rtol=1e-11,
                atol=1e-10,
                err_msg=f"{key}, period {period}, torque {torque}",
            )


def test_observer_fed_keppler_torque_and_linearization():
    """KepplerController with external_torque: observer uses (r, rate) as (tau_ext,
    tau_ext_dot) in footnote 6 (compiled path = generic keppler_torque); the whole
    continuous loop with the observer converts to AutoDiffXd and linearizes to a
    stable 24-state system."""
    m = ControllerModel.from_robot("hand_arm")
    spec = KepplerPb(damping="constant", external_torque="observer")
    ctrl = KepplerController(m, spec)
    x, d = _measured(4), np.concatenate([HOLD, np.zeros(16)])
    r, rate = np.array([1.0, -2.0, 0.5, 0.3]), np.array([30.0, 10.0, -20.0, 5.0])
    ctx = ctrl.CreateDefaultContext()
    for name, v in (
        ("measured_state", x),
        ("desired", d),
        ("external_torque_estimate", r),
        ("external_torque_rate_estimate", rate),
    ):
        ctrl.GetInputPort(name).FixValue(ctx, v)
    u = ctrl.GetOutputPort("motor_torque").Eval(ctx)
    u_ref, _, _ = keppler_torque(m, ctrl._KP, ctrl._damping, x, d, True, tau_ext=(r, rate))
    u_zero, _, _ = keppler_torque(m, ctrl._KP, ctrl._damping, x, d, True)
    np.testing.assert_allclose(u, u_ref, rtol=1e-9, err_msg="fed torque")
    assert np.max(np.abs(u_ref - u_zero)) > 1e-3, "the estimate must change the torque"

    built = build_scenario(_hold_scenario(0.0, 100.0, fed=True))
    cx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(cx)
    built.diagram.ToAutoDiffXd()
    lin = Linearize(built.diagram, cx, InputPortSelection.kNoInput, OutputPortSelection.kNoOutput)
    eig = np.linalg.eigvals(lin.A())
    assert eig.size == 24 and np.max(eig.real) < 0, np.sort_complex(eig)


def _jacobian_contact_torque(built, ctx):
    """sum over Drake's point contacts of J_v(p)^T f on the robot's joints (the
    force f on body B at the contact point p, -f on body A), or None without contact."""
    plant = built.plant.plant
    pc = plant.GetMyContextFromRoot(ctx)
    results = plant.get_contact_results_output_port().Eval(pc)
    if results.num_point_pair_contacts() == 0:
        return None
    tau = np.zeros(plant.num_velocities())
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        f_B = info.contact_force()  # on body B, at the contact point, world frame
        for body, sign in (
            (plant.get_body(info.bodyB_index()), 1.0),
            (plant.get_body(info.bodyA_index()), -1.0),
        ):
            p_BoC_B = body.EvalPoseInWorld(pc).inverse().multiply(info.contact_point())
            J = plant.CalcJacobianTranslationalVelocity(
                pc,
                JacobianWrtVariable.kV,
                body.body_frame(),
                p_BoC_B,
                plant.world_frame(),
                plant.world_frame(),
            )
            tau += sign * J.T @ f_B
    return tau[built.plant.layout.v_start]


@pytest.fixture(scope="module")
def impact():
    """The Keppler impact set-up (no noise) run to after the contact, with its
    observer sampled at 1 ms and Drake's contact torque read every 0.1 ms from
    0.54 s (and, in contact, the same by Jacobians)."""
    from ej_drake.papers.keppler import setup as keppler
    from ej_drake.scenario import with_changes

    pivot = keppler.impact_geometry(keppler.hand_position(ControllerModel.from_robot("hand_arm")))
    loaded = with_changes(
        "keppler_hold",
        trajectory=keppler.hold_traj(),
        initial_offset=[],
        observer=MomentumObserverSpec(gain=[100.0]),
    )
    built = build_scenario(loaded, add_environment=keppler.impact_environment(pivot))
    sim = Simulator(built.diagram)
    ApplySimulatorConfig(loaded.scenario.simulator, sim)
    ctx = sim.get_mutable_context()
    built.set_initial_conditions(ctx)
    sim.Initialize()
    sim.AdvanceTo(0.54)
    times, taus, pairs = [], [], []
    for k in range(5400, 6001):
        sim.AdvanceTo(k * 1e-4)
        times.append(k * 1e-4)
        taus.append(robot_contact_torque(built, ctx))
        jac = _jacobian_contact_torque(built, ctx)
        if jac is not None:
            pairs.append((taus[-1], jac))
    return built, ctx, np.array(times), np.array(taus), pairs


def test_contact_torque_is_jacobian_transpose_of_contact_forces(impact):
    """robot_contact_torque (MultibodyPlant's generalized contact forces of the arm)
    equals sum J_v(p)^T f over Drake's point contacts at every sample in contact."""
    *_, pairs = impact
    assert len(pairs) > 20, f"only {len(pairs)} samples in contact"
    peak = max(np.abs(j).max() for _, j in pairs)
    assert peak > 10.0, peak
    for ours, expected in pairs:
        np.testing.assert_allclose(
            ours, expected, rtol=0, atol=1e-9 * peak, err_msg="generalized contact torque"
        )


def test_sampled_residual_is_filtered_contact_torque(impact):
    """During the impact (no sensor noise) the sampled residual is Drake's contact
    torque through the exact sampled filter, and the first contact is seen."""
    built, ctx, t, tau, _ = impact
    lg = built.loggers["external_torque_estimate"].FindLog(ctx)
    tr, r = lg.sample_times(), lg.data().T
    tk, ref = sampled_filter(t, tau, 100.0, 0.001)
    sel = np.isin(np.round(tr, 9), np.round(tk, 9))
    r = r[sel]
    assert first_contact(t, tau) is not None and len(r) == len(tk)
    assert np.abs(r[0]).max() < 1e-6, "no residual before the contact (no noise)"
    peak = np.abs(ref).max()
    np.testing.assert_allclose(r, ref, atol=2e-3 * peak, err_msg="residual vs filtered contact")


def test_filters_closed_form():
    """first_order_filter and sampled_filter for a unit step from t = 0."""
    t = np.arange(0, 0.05 + 1e-12, 1e-4)
    u = np.ones((len(t), 1))
    u[0] = 0.0
    y = first_order_filter(t, u, 100.0)
    np.testing.assert_allclose(y[-1], 1 - np.exp(-100 * (0.05 - 0.5e-4)), rtol=1e-6)
    tk, yk = sampled_filter(t, np.ones((len(t), 1)), 100.0, 0.001)
    assert len(tk) == 51
    np.testing.assert_allclose(yk[:, 0], 1 - np.exp(-100 * tk), rtol=1e-12)


def test_controller_without_observer_is_refused(tmp_path):
    path = tmp_path / "scenario.yaml"
    path.write_text(
        "robot: hand_arm\ntrajectory: !Hold {positions: [0.3, 0.2, 0.0, 1.3]}\n"
        "controller: !KepplerPb {external_torque: observer}\n"
    )
    from ej_drake.scenario import load_scenario

    with pytest.raises(
        ValueError,
        match=r"scenario.yaml: observer: is missing; the controller "
        r"reads external_torque_estimate",
    ):
        build_scenario(load_scenario(path))


@pytest.mark.parametrize(
    "entry,expected",
    [
        ("{gain: [0.0]}", "observer.gain: gain 'gain' is [0.0, 0.0, 0.0, 0.0] (finite and > 0"),
        (
            "{gain: [-5.0]}",
            "observer.gain: gain 'gain' is [-5.0, -5.0, -5.0, -5.0] (finite and > 0",
        ),
        ("{gain: [.nan]}", "observer.gain: gain 'gain' has non-finite entries"),
        (
            "{gain: [100.0, 100.0]}",
            "observer.gain: gain 'gain' has 2 entries; robot 'hand_arm' needs 4",
        ),
        (
            "{gain: [100.0], rate_gain: [50.0]}",
            "observer.rate_gain: rate_gain [50.0, 50.0, 50.0, "
            "50.0] with gain [100.0, 100.0, 100.0, 100.0] (above gain on every joint)",
        ),
        ("{torque: strain_gauge}", "observer.torque: got 'strain_gauge' (one of model|sensor)"),
    ],
)
def test_bad_observer_entry_exits_2_naming_file_and_key(tmp_path, capsys, entry, expected):
    from ej_drake.cli.main import main

    path = tmp_path / "scenario.yaml"
    path.write_text(
        "robot: hand_arm\ntrajectory: !Hold {positions: [0.3, 0.2, 0.0, 1.3]}\n"
        f"controller: !KepplerPb {{external_torque: observer}}\nobserver: {entry}\n"
    )
    assert main(["run", str(path), "--duration", "0.01", "--out", str(tmp_path / "o")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "scenario.yaml" in lines[0] and expected in lines[0], lines


def test_observer_needs_an_all_elastic_robot():
    with pytest.raises(ValueError, match=r"needs every joint elastic"):
        MomentumObserver(ControllerModel.from_robot("centauro_arm"), [100.0])
