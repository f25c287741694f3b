"""Trajectories: septic via points, Ott's filter, sources, specs, Giusti tables."""

import dataclasses
import math
import os
from typing import Union

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from ej_drake.trajectories import (
    DESIRED_PORT,
    FilteredStep,
    FilteredStepSource,
    Hold,
    ReferenceFilter,
    ViaPoints,
    ViaPointsFile,
    evaluate_desired,
    filtered_step_desired,
    make_trajectory_source,
    second_order_step_response,
    septic_blend,
    septic_via_point_trajectory,
    set_reference_filter_state,
)

DATA = os.path.join(os.path.dirname(__file__), "..", "diagrams", "data")
TIMES = [0.0, 0.7, 1.5, 3.0]
POS = [[0.0, 1.0, -0.5], [0.4, 1.0, 0.2], [-0.3, 0.5, 0.2], [0.1, 0.0, 1.0]]


def analytic_septic(t, times, pos, order):
    """Analytic d^k q / dt^k of the septic via-point blend (right-hand at via points)."""
    times, pos = np.asarray(times), np.asarray(pos)
    if t >= times[-1]:
        return pos[-1] if order == 0 else np.zeros(pos.shape[1])
    k = int(np.searchsorted(times, t, side="right") - 1)
    T = times[k + 1] - times[k]
    s = (t - times[k]) / T
    dp = pos[k + 1] - pos[k]
    val = dp * septic_blend(s, order) / T**order
    return pos[k] + val if order == 0 else val


def output_at(system, t):
    ctx = system.CreateDefaultContext()
    ctx.SetTime(t)
    return system.GetOutputPort(DESIRED_PORT).Eval(ctx)


def test_septic_derivatives_match_analytic():
    system, info = make_trajectory_source(ViaPoints(times=TIMES, positions=POS), 3)
    n = 3
    for t in np.concatenate([np.linspace(0, 3.5, 71), TIMES]):
        y = output_at(system, t)
        for order in range(5):
            np.testing.assert_allclose(
                y[order * n : (order + 1) * n],
                analytic_septic(t, TIMES, POS, order),
                rtol=1e-9,
                atol=1e-9,
                err_msg=f"derivative {order} at t = {t}",
            )
        np.testing.assert_allclose(
            y, info.evaluate(t), rtol=1e-12, atol=1e-12, err_msg=f"info.evaluate vs port at t = {t}"
        )


def test_via_points_hit_with_zero_derivatives():
    pp = septic_via_point_trajectory(TIMES, POS)
    for i, t in enumerate(TIMES):
        d = evaluate_desired(pp, t)
        np.testing.assert_allclose(d[:3], POS[i], atol=1e-12, err_msg=f"position at via {i}")
        np.testing.assert_allclose(
            d[3:12], 0.0, atol=1e-9, err_msg=f"velocity/acceleration/jerk at via point {i}"
        )
        # left-hand limits are zero too (C^3 across the via point)
        if i > 0:
            dl = evaluate_desired(pp, t - 1e-9)
            np.testing.assert_allclose(
                dl[3:12], 0.0, atol=1e-5, err_msg=f"left limits at via point {i}"
            )
    # the 4th derivative jumps: +840 dp/T^4 on the right of the first via point
    T0 = TIMES[1] - TIMES[0]
    np.testing.assert_allclose(
        evaluate_desired(pp, 0.0)[12:],
        840 * (np.array(POS[1]) - POS[0]) / T0**4,
        rtol=1e-9,
        err_msg="right-hand 4th derivative at t_0",
    )


def test_holds_before_and_after():
    system, info = make_trajectory_source(
        ViaPoints(times=[1.0, 2.0], positions=[[10.0], [20.0]], in_degrees=True, hold_until=4.0), 1
    )
    np.testing.assert_allclose(
        info.via_positions, np.radians([[10.0], [20.0]]), rtol=1e-15, err_msg="degrees converted"
    )
    for t, q in [(0.0, 10.0), (0.5, 10.0), (3.0, 20.0), (4.0, 20.0), (100.0, 20.0)]:
        y = output_at(system, t)
        np.testing.assert_allclose(
            y, np.r_[math.radians(q), 0, 0, 0, 0], atol=1e-12, err_msg=f"hold at t = {t}"
        )
    assert info.t_end == 4.0 and info.trajectory.start_time() == 0.0
    # default hold after the last via point: all derivatives zero past the end
    system, info = make_trajectory_source(ViaPoints(times=TIMES, positions=POS), 3)
    np.testing.assert_allclose(
        output_at(system, 50.0), np.r_[POS[-1], np.zeros(12)], atol=1e-12, err_msg="after the end"
    )


def test_single_via_point_is_constant():
    system, info = make_trajectory_source(ViaPoints(times=[0.0], positions=[[1.0, 2.0]]), 2)
    np.testing.assert_allclose(
        output_at(system, 0.3),
        [1, 2, 0, 0, 0, 0, 0, 0, 0, 0],
        atol=1e-15,
        err_msg="single via point",
    )


def test_bad_lengths_and_times_raise_named_errors():
    with pytest.raises(
        ValueError, match=r"positions\[2\]: ViaPoints: via point 2 .*has 2 entries \(3,"
    ):
        make_trajectory_source(
            ViaPoints(times=[0, 1, 2], positions=[[0, 0, 0], [1, 1, 1], [1, 1]]), 3
        )
    with pytest.raises(
        ValueError, match=r"times: ViaPoints: times\[2\] = 1 s .*strictly increasing"
    ):
        make_trajectory_source(ViaPoints(times=[0, 1, 1], positions=[[0], [1], [2]]), 1)
    with pytest.raises(ValueError, match=r"3 times but 2 positions rows"):
        make_trajectory_source(ViaPoints(times=[0, 1, 2], positions=[[0], [1]]), 1)
    with pytest.raises(ValueError, match=r"hold_until"):
        make_trajectory_source(ViaPoints(times=[0, 1], positions=[[0], [1]], hold_until=0.5), 1)
    with pytest.raises(ValueError, match=r"goal: FilteredStep.goal has 1 entries \(2,"):
        make_trajectory_source(FilteredStep(start=[0, 0], goal=[1], t0=0.0), 2)
    with pytest.raises(ValueError, match=r"positions: Hold.positions has 3 entries \(2,"):
        make_trajectory_source(Hold(positions=[0, 0, 0]), 2)
    with pytest.raises(ValueError, match=r"damping_ratio"):
        make_trajectory_source(FilteredStep(start=[0], goal=[1], t0=0.0, damping_ratio=0.0), 1)
    with pytest.raises(ValueError, match=r"giusti_table3_payload.yaml: positions\[0\]: .*\(4,"):
        make_trajectory_source(ViaPointsFile(file="data/giusti_table3_payload.yaml"), 4)
    with pytest.raises(FileNotFoundError, match=r"no_such.yaml"):
        make_trajectory_source(ViaPointsFile(file="data/no_such.yaml"), 7)


@pytest.mark.parametrize(
    "spec",
    [
        ViaPoints(times=TIMES, positions=POS),
        FilteredStep(start=[0.0, 0.1, 0.2], goal=[0.5, 0.1, -0.2], t0=0.3),
        Hold(positions=[0.1, 0.2, 0.3]),
    ],
    ids=lambda s: type(s).__name__,
)
def test_sources_port_and_autodiff(spec):
    system, info = make_trajectory_source(spec, 3)
    assert system.num_output_ports() == 1
    port = system.GetOutputPort(DESIRED_PORT)
    assert port.get_name() == "desired" and port.size() == 15
    ad = system.ToAutoDiffXd()
    ctx = ad.CreateDefaultContext()
    # Drake's TrajectorySource<AutoDiffXd> (from a double trajectory) refuses
    # gradients w.r.t. time; Linearize never asks for them.
    grad = np.zeros(0) if isinstance(spec, ViaPoints) else np.array([1.0])
    ctx.SetTime(AutoDiffXd(1.1, grad))
    y = ad.GetOutputPort(DESIRED_PORT).Eval(ctx)
    np.testing.assert_allclose(
        [v.value() for v in y],
        info.evaluate(1.1),
        rtol=1e-12,
        atol=1e-12,
        err_msg="AutoDiffXd output value",
    )


def test_filtered_step_against_formula_and_finite_differences():
    start, goal, t0 = np.array([0.2, -1.0]), np.array([0.7, -1.0]), 0.5
    src = FilteredStepSource(start, goal, t0)
    for t in [0.0, 0.4, 0.5, 0.6, 1.5, 3.0, 12.0]:
        tau = t - t0
        h = (1 - (1 + tau) * math.exp(-tau)) if tau >= 0 else 0.0
        y = output_at(src, t)
        np.testing.assert_allclose(
            y[:2],
            start + (goal - start) * h,
            rtol=1e-14,
            atol=1e-15,
            err_msg=f"Ott step y = A(1 - (1 + tau) e^-tau) at t = {t}",
        )
        np.testing.assert_allclose(
            y[1::2], [-1.0, 0, 0, 0, 0], atol=0, err_msg="the unstepped coordinate moves"
        )
    # analytic derivatives, and finite differences for several filters
    for w, z in [(1.0, 1.0), (2.0, 0.4), (3.0, 1.7), (1.0, 1.0 + 1e-12)]:
        for tau in [0.05, 0.5, 1.3, 4.0]:
            eps = 1e-5
            hp = second_order_step_response(tau + eps, w, z)
            hm = second_order_step_response(tau - eps, w, z)
            h = second_order_step_response(tau, w, z)
            for k in range(4):
                np.testing.assert_allclose(
                    h[k + 1],
                    (hp[k] - hm[k]) / (2 * eps),
                    rtol=1e-6,
                    atol=1e-8 * w ** (k + 1),
                    err_msg=f"d/dt of h^({k}) by finite differences, w={w}, zeta={z}, tau={tau}",
                )
            # the filter ODE h'' + 2 zeta w h' + w^2 h = w^2
            np.testing.assert_allclose(
                h[2] + 2 * z * w * h[1] + w * w * h[0], w * w, rtol=1e-12, err_msg="filter ODE"
            )
    y = filtered_step_desired(0.5, [0.0], [2.0], 0.5)
    np.testing.assert_allclose(
        y,
        [0, 0, 2.0, -4.0, 6.0],
        atol=1e-15,
        err_msg="right-hand values at t0 (acceleration jumps to w^2 A)",
    )
    y = filtered_step_desired(0.5, [0.0], [2.0], 0.5, natural_frequency=2.0, damping_ratio=0.5)
    np.testing.assert_allclose(y[2], 8.0, rtol=1e-14, err_msg="w^2 A at t0")


def test_filtered_step_autodiff_time_derivative():
    ad = FilteredStepSource(np.zeros(1), np.ones(1), 0.0).ToAutoDiffXd()
    ctx = ad.CreateDefaultContext()
    for t in [0.3, 1.0, 2.5]:
        ctx.SetTime(AutoDiffXd(t, np.array([1.0])))
        y = ad.get_output_port().Eval(ctx)
        for k in range(4):
            np.testing.assert_allclose(
                y[k].derivatives()[0],
                y[k + 1].value(),
                rtol=1e-12,
                atol=1e-15,
                err_msg=f"AD d/dt of entry {k} at t = {t}",
            )


def test_reference_filter_linear_system_matches_step_response():
    rf = ReferenceFilter(2)
    builder = DiagramBuilder()
    builder.AddSystem(rf)
    u = builder.AddSystem(ConstantVectorSource(np.array([1.0, -3.0])))
    log = builder.AddSystem(VectorLogSink(6))
    builder.Connect(u.get_output_port(), rf.get_input_port())
    builder.Connect(rf.get_output_port(), log.get_input_port())
    diagram = builder.Build()
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    set_reference_filter_state(rf, rf.GetMyMutableContextFromRoot(ctx), [0.0, 0.0])
    sim.get_mutable_integrator().set_target_accuracy(1e-10)
    sim.AdvanceTo(3.0)
    data = log.FindLog(ctx)
    t = data.sample_times()
    for i in range(0, t.size, max(1, t.size // 20)):
        h = second_order_step_response(t[i])
        expected = np.concatenate([np.array([1.0, -3.0]) * h[k] for k in range(3)])
        np.testing.assert_allclose(
            data.data()[:, i],
            expected,
            atol=1e-6,
            err_msg=f"ReferenceFilter vs analytic at t = {t[i]}",
        )
    # The AutoDiffXd filter: same output at a state, and d y / d x0 its C matrix.
    from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

    ad = rf.ToAutoDiffXd()
    c_f, c_ad = rf.CreateDefaultContext(), ad.CreateDefaultContext()
    x0 = np.random.default_rng(3).uniform(-1, 1, c_f.num_continuous_states())
    c_f.SetContinuousState(x0)
    c_ad.SetContinuousState(InitializeAutoDiff(x0).ravel())
    rf.get_input_port().FixValue(c_f, [0.3, -0.2])
    ad.get_input_port().FixValue(c_ad, [0.3, -0.2])
    y, y_ad = rf.get_output_port().Eval(c_f), ad.get_output_port().Eval(c_ad)
    np.testing.assert_allclose(ExtractValue(y_ad).ravel(), y, rtol=0, atol=1e-14)
    np.testing.assert_allclose(
        ExtractGradient(y_ad),
        rf.C(),
        rtol=0,
        atol=1e-14,
        err_msg="AutoDiffXd reference filter: d y / d x = C",
    )


def test_giusti_tables_load():
    expected = {
        "data/giusti_table2_sawing.yaml": (41, 0.0, 20.0),
        "data/giusti_table3_payload.yaml": (8, 0.0, 20.0),
        "data/giusti_table4_fast.yaml": (8, 0.0, 11.0),
    }
    pi = math.pi
    A = [-pi / 4, pi / 8, 0, pi / 2, pi / 6, pi / 4, -pi / 8]
    B = [pi / 12, pi / 8, 0, pi / 4, pi / 6, pi / 8, -pi / 8]
    for f, (m, t0, tm) in expected.items():
        system, info = make_trajectory_source(ViaPointsFile(file=f), 7)
        assert info.via_times.size == m and info.via_times[0] == t0 and info.via_times[-1] == tm
        assert system.GetOutputPort(DESIRED_PORT).size() == 35
        assert os.path.isfile(info.source_file)
    _, saw = make_trajectory_source(ViaPointsFile(file="data/giusti_table2_sawing.yaml"), 7)
    np.testing.assert_allclose(saw.via_positions[0], A, rtol=1e-15, err_msg="Table II t=0")
    np.testing.assert_allclose(saw.via_positions[1], B, rtol=1e-15, err_msg="Table II t=0.5")
    np.testing.assert_allclose(saw.via_positions[2], A, rtol=1e-15, err_msg="Table II t=1")
    np.testing.assert_allclose(saw.via_positions[-1], B, rtol=1e-15, err_msg="Table II t=20")
    np.testing.assert_allclose(np.diff(saw.via_times), 0.5, err_msg="Table II period")
    _, t3 = make_trajectory_source(ViaPointsFile(file="data/giusti_table3_payload.yaml"), 7)
    _, t4 = make_trajectory_source(ViaPointsFile(file="data/giusti_table4_fast.yaml"), 7)
    np.testing.assert_allclose(t3.via_times, [0, 2, 5, 8, 11, 14, 17, 20], err_msg="Tab III")
    np.testing.assert_allclose(t4.via_times, [0, 2, 4, 6, 8, 9, 10, 11], err_msg="Tab IV")
    np.testing.assert_allclose(t3.via_positions, t4.via_positions, err_msg="same poses")
    np.testing.assert_allclose(
        t3.via_positions[5],
        [pi / 2, pi / 4, 0, pi / 8, pi / 4, -pi / 4, -pi / 10],
        err_msg="Tab III t=14",
    )
    np.testing.assert_allclose(t3.via_positions[0, 1], 0.1, err_msg="q2 = 0.1 rad at t = 0")


def test_via_points_file_relative_to_scenario_dir(tmp_path):
    (tmp_path / "vp.yaml").write_text(
        "times: [0, 1]\npositions: [[0, 0], [10, 20]]\nin_degrees: true\n"
    )
    _, info = make_trajectory_source(ViaPointsFile(file="vp.yaml"), 2, base_dir=str(tmp_path))
    np.testing.assert_allclose(info.q_final, np.radians([10, 20]), err_msg="file in degrees")
    (tmp_path / "bad.yaml").write_text("times: [0, 1]\npositions: [[0], [1]]\nfoo: 1\n")
    with pytest.raises(ValueError, match=r"bad.yaml"):
        make_trajectory_source(ViaPointsFile(file="bad.yaml"), 1, base_dir=str(tmp_path))


def test_specs_load_as_tagged_union(tmp_path):
    @dataclasses.dataclass
    class Scenario:
        trajectory: Union[ViaPoints, ViaPointsFile, FilteredStep, Hold] = dataclasses.field(
            default_factory=Hold
        )

    f = tmp_path / "s.yaml"
    f.write_text("trajectory: !FilteredStep {start: [0, 0], goal: [0.5, 0], t0: 1.0}\n")
    s = yaml_load_typed(schema=Scenario, filename=str(f))
    assert isinstance(s.trajectory, FilteredStep) and s.trajectory.damping_ratio == 1.0
    f.write_text("trajectory: !ViaPoints {times: [0, 1], positions: [[0], [1]]}\n")
    s = yaml_load_typed(schema=Scenario, filename=str(f))
    assert s.trajectory.positions == [[0.0], [1.0]]
    f.write_text("trajectory: !ViaPointsFile {file: data/giusti_table4_fast.yaml}\n")
    s = yaml_load_typed(schema=Scenario, filename=str(f))
    system, info = make_trajectory_source(s.trajectory, 7, base_dir=str(tmp_path))
    assert info.t_end == 12.0
