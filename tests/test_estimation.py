"""Kinematic Kalman filter, sensor noise and friction identification."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, Multiplexer, Sine

from ej_drake.estimation.friction_id import identify_friction
from ej_drake.estimation.kalman import KinematicKalman, make_kinematic_kalman, set_initial_state
from ej_drake.estimation.noise import SensorNoise, add_sensor_noise

W = 2 * np.pi * 2.0  # 2 Hz test sinusoid


def _run_filter(spec, noise=None, T=3.0):
    """q = sin(W t) through a 1-joint rigid 'measured_state' [q; v]."""
    b = DiagramBuilder()
    pos = b.AddSystem(Sine(1.0, W, 0.0, 1))  # outputs sin, cos*W, -sin*W^2
    mux = b.AddSystem(Multiplexer([1, 1]))
    b.Connect(pos.get_output_port(0), mux.get_input_port(0))
    b.Connect(pos.get_output_port(1), mux.get_input_port(1))
    port = mux.get_output_port(0)
    if noise is not None:
        port, _, _ = add_sensor_noise(b, port, 1, 0, noise, horizon=math.inf)
    kf = b.AddSystem(make_kinematic_kalman(spec, 1, 0))
    b.Connect(port, kf.get_input_port())
    log = LogVectorOutput(kf.get_output_port(), b, 1e-3)
    d = b.Build()
    sim = Simulator(d)
    ctx = sim.get_mutable_context()
    sim.AdvanceTo(T)
    L = log.FindLog(ctx)
    return L.sample_times(), L.data()


@pytest.mark.parametrize("period", [0.0, 1e-3])
def test_kalman_tracks_sinusoid_derivatives(period):
    spec = KinematicKalman(lowpass_cutoff=0.0, period=period)
    t, x = _run_filter(spec, SensorNoise(position_std=1e-4, velocity_std=2e-3))
    late = t > 1.0
    acc = -(W**2) * np.sin(W * t)
    jerk = -(W**3) * np.cos(W * t)
    ea = np.sqrt(np.mean((x[0, late] - acc[late]) ** 2)) / np.sqrt(np.mean(acc[late] ** 2))
    ej = np.sqrt(np.mean((x[1, late] - jerk[late]) ** 2)) / np.sqrt(np.mean(jerk[late] ** 2))
    assert ea < 0.05, f"acceleration RMS error {ea:.3f} (period {period})"
    assert ej < 0.25, f"jerk RMS error {ej:.3f} (period {period})"


def test_lowpass_attenuates_at_cutoff():
    """Above the 5 rad/s cutoff the first-order low-pass divides by ~ W / 5."""
    t, x = _run_filter(KinematicKalman(lowpass_cutoff=5.0), T=3.0)
    late = t > 2.0
    amp = np.abs(x[0, late]).max()
    expected = W**2 / np.sqrt(1 + (W / 5.0) ** 2)
    assert amp == pytest.approx(expected, rel=0.05), (amp, expected)


def test_kalman_initial_state_and_sizes():
    kf = make_kinematic_kalman(KinematicKalman(), 7, 4)
    assert kf.get_input_port().size() == 22 and kf.get_output_port().size() == 14
    ctx = kf.CreateDefaultContext()
    set_initial_state(kf, ctx, np.arange(7.0))
    x = ctx.get_continuous_state_vector().CopyToVector()
    np.testing.assert_array_equal(x[0:28:4], np.arange(7.0), err_msg="q part of the state")
    with pytest.raises(ValueError, match=r"position_std: got 0.0 \(finite and > 0\)"):
        make_kinematic_kalman(KinematicKalman(position_std=0.0), 1, 0)


def test_sensor_noise_has_the_set_std():
    b = DiagramBuilder()
    zero = b.AddSystem(ConstantVectorSource(np.zeros(4)))
    port, _, _ = add_sensor_noise(
        b, zero.get_output_port(), 1, 1, SensorNoise(1e-3, 2e-2, 1e-3), horizon=4.0
    )
    log = LogVectorOutput(port, b, 1e-3)
    d = b.Build()
    sim = Simulator(d)
    sim.AdvanceTo(4.0)
    data = log.FindLog(sim.get_context()).data()
    np.testing.assert_allclose(
        data.std(axis=1), [1e-3, 1e-3, 2e-2, 2e-2], rtol=0.1, err_msg="noise std per entry"
    )


def test_friction_least_squares_recovers_coefficients():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 4, 4001)
    w = np.column_stack([np.sin(2 * t), 0.5 * np.cos(3 * t)])
    J = np.array([1.2, 0.8])
    bv, bc = np.array([10.0, 2.0]), np.array([6.4, 1.5])
    tau_e = rng.normal(size=w.shape)
    u = tau_e + J * np.gradient(w, t, axis=0) + bv * w + bc * np.tanh(w / 0.01)
    ev, ec = identify_friction(t, w, u, tau_e, J)
    np.testing.assert_allclose(ev, bv, rtol=0.02, err_msg="viscous")
    np.testing.assert_allclose(ec, bc, rtol=0.02, err_msg="Coulomb")


def test_noise_table_equals_the_on_demand_source():
    """The pre-drawn C++ table and the Python NoiseSource give the same sample at
    every time (inside a period and at the sample instants), different seeds give
    different samples, and a sample does not repeat across blocks."""
    from ej_drake.estimation.noise import BLOCK, NoiseSource, noise_table_source

    T, horizon = 1e-3, 2.5
    table, py = noise_table_source(3, T, 7, horizon), NoiseSource(3, T, 7)
    other = NoiseSource(3, T, 8)
    ct, cp, co = (s.CreateDefaultContext() for s in (table, py, other))
    times = [0.0, 0.4e-3, 1e-3, 3 * 0.001, 0.0015, 1.0241, BLOCK * T, horizon]
    for t in times + list(np.random.default_rng(0).uniform(0, horizon, 50)):
        for c in (ct, cp, co):
            c.SetTime(t)
        a, b = table.get_output_port().Eval(ct), py.get_output_port(0).Eval(cp)
        np.testing.assert_array_equal(a, b, err_msg=f"table vs on demand at t = {t}")
        assert np.all(a != other.get_output_port(0).Eval(co)), f"seeds 7 and 8 agree at {t}"
    cp.SetTime(0.0)
    first = py.get_output_port(0).Eval(cp).copy()
    cp.SetTime(BLOCK * T)
    assert np.all(first != py.get_output_port(0).Eval(cp)), "block 1 repeats block 0"


def test_noise_source_converts_to_autodiff():
    from ej_drake.estimation.noise import NoiseSource

    ad = NoiseSource(2, 1e-3, 0).ToAutoDiffXd()
    ctx = ad.CreateDefaultContext()
    assert ad.get_output_port(0).Eval(ctx)[0].value() != 0.0


@pytest.mark.parametrize("measurement", ["motor", "link"])
def test_kalman_measurement_selection(measurement):
    """The filter's input matrix reads, per measured joint, the motor position and
    velocity (theta_k, theta_dot_k) on the elastic joints with measurement 'motor',
    the link q_j, v_j otherwise; rigid joints always their joint readings. Checked on
    measured_state [q_m (3); theta (2); v_m (3); theta_dot (2)] of a 3-joint arm whose
    joints 0 and 2 are elastic."""
    kf = make_kinematic_kalman(KinematicKalman(period=1e-3), 3, 2, [0, 2], measurement)
    B = kf.B()
    n, ne = 3, 2
    for j, k in ((0, 0), (1, None), (2, 1)):
        cols = set(np.flatnonzero(np.any(B[4 * j : 4 * j + 4] != 0, axis=0)))
        if k is not None and measurement == "motor":
            expected = {n + k, 2 * n + ne + k}  # theta_k, theta_dot_k
        else:
            expected = {j, n + ne + j}  # q_j, v_j
        assert cols == expected, (j, cols, expected)
    with pytest.raises(ValueError, match="measurement must be one of motor|link"):
        make_kinematic_kalman(KinematicKalman(), 3, 2, [0, 2], "both")
    with pytest.raises(ValueError, match="elastic joints' indices"):
        make_kinematic_kalman(KinematicKalman(), 3, 2, None, "motor")


@pytest.mark.parametrize("period", [0.0, 1e-3])
def test_kalman_gain_matches_scipy_riccati(period):
    """The filter's gain against scipy's Riccati solutions, independent of Drake:
    continuous L = P C^T V^-1 with P from solve_continuous_are; discrete (predictor
    form x+ = Ad x + L (y - C x)) L = Ad P C^T (C P C^T + V)^-1 with P from
    solve_discrete_are on the Van Loan discretization of the process noise. The two
    measurement stds differ, so swapping them in the code changes the gain."""
    from scipy.linalg import expm, solve_continuous_are, solve_discrete_are

    from ej_drake.estimation.kalman import chain_model

    spec = KinematicKalman(
        snap_intensity=3e6, position_std=2e-4, velocity_std=5e-3, lowpass_cutoff=0.0, period=period
    )
    A, G, C = chain_model()
    V = np.diag([spec.position_std**2, spec.velocity_std**2])
    W = spec.snap_intensity * (G @ G.T)
    if period == 0:
        P = solve_continuous_are(A.T, C.T, W, V)
        L, Af = P @ C.T @ np.linalg.inv(V), A
    else:
        n = 4
        F = np.block([[-A, W], [np.zeros((n, n)), A.T]])
        E = expm(F * period)
        Ad = E[n:, n:].T
        Wd = Ad @ E[:n, n:]
        P = solve_discrete_are(Ad.T, C.T, 0.5 * (Wd + Wd.T), V)
        L, Af = Ad @ P @ C.T @ np.linalg.inv(C @ P @ C.T + V), Ad
    kf = make_kinematic_kalman(spec, 1, 0)
    np.testing.assert_allclose(kf.B()[:4], L, rtol=1e-6, err_msg="Kalman gain L")
    np.testing.assert_allclose(
        kf.A()[:4, :4], Af - L @ C, rtol=1e-6, atol=1e-9, err_msg="filter dynamics A - L C"
    )
    swapped = make_kinematic_kalman(
        dataclasses.replace(spec, position_std=spec.velocity_std, velocity_std=spec.position_std),
        1,
        0,
    )
    assert np.abs(swapped.B()[:4] - L).max() > 1e-2 * np.abs(L).max()
