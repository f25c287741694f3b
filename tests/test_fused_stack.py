"""The fused control stack (ej_drake/scenario/fused_stack.py) gives the modular
diagram's run: every logged sample of q, v, theta, theta_dot, desired and the
applied torque within 1e-12 (real Drake simulations of the shipped scenarios), and
refuses with one line where it has no form."""

import numpy as np
import pytest

from ej_drake.errors import ScenarioError
from ej_drake.estimation.momentum_observer import MomentumObserverSpec
from ej_drake.papers.giusti.setup import variant
from ej_drake.scenario import build_scenario, load_scenario
from ej_drake.scenario.catalog import scenarios_dir
from ej_drake.scenario.changes import with_changes
from ej_drake.scenario.disturbance import SineTorque
from ej_drake.scenario.run import advance, collect_log
from ej_drake.trajectories import make_trajectory_source
from ej_drake.trajectories.compiled import EXPONENTS, desired_nb, desired_tables

#: Largest |fused - modular| over every logged sample (fixed before the runs).
TOL = 1e-12
SERIES = ("q", "v", "theta", "theta_dot", "desired", "motor_torque")
#: Shipped scenarios with sampled control: all have the fused stack.
FUSED = [
    "centauro_arm_fast_pd",
    "centauro_arm_hold",
    "flexible_base_arm_hold",
    "giusti_fast_fwd_idpb",
    "giusti_payload_idpb",
    "giusti_sawing_pdfc",
    "hand_arm_hold",
    "hand_arm_move",
    "keppler_hold",
    "keppler_hold_observer",
    "keppler_impact",
    "keppler_tracking",
    "single_joint_fsj_step",
    "single_joint_step",
]
MODULAR_SAMPLED = []
#: Fast-suite run lengths (s): 0.3, or into the motion where it starts later.
SHORT = {"keppler_tracking": 0.8, "keppler_impact": 0.8}  # the impact: at 0.556 s


def _sampled_shipped():
    names = []
    for path in sorted(scenarios_dir().glob("*.yaml")):
        if load_scenario(path).scenario.control_period > 0:
            names.append(path.stem)
    return names


def test_every_sampled_scenario_is_listed():
    assert sorted(FUSED + MODULAR_SAMPLED) == _sampled_shipped()


def _deviation(loaded, duration):
    """max |fused - modular| per logged series, and the two built scenarios."""
    logs, builts, contexts = {}, {}, {}
    for stack in ("modular", "fused"):
        built = build_scenario(with_changes(loaded, control_stack=stack), duration=duration)
        assert built.stack == stack
        builts[stack] = built
        _, contexts[stack], wall = advance(built, duration)
        logs[stack] = collect_log(built, contexts[stack], wall)
    m, f = logs["modular"], logs["fused"]
    assert np.array_equal(m.t, f.t) and len(m.t) > 10
    dev = {k: float(np.max(np.abs(getattr(m, k) - getattr(f, k)), initial=0.0)) for k in SERIES}
    if "external_torque_estimate" in builts["modular"].loggers:  # the observer's, logged
        est = [builts[k].log_data("external_torque_estimate", contexts[k])[1] for k in builts]
        assert est[0].shape == est[1].shape and len(est[0]) == len(m.t)
        dev["external_torque_estimate"] = float(np.max(np.abs(est[0] - est[1])))
    return dev, builts


@pytest.mark.parametrize("name", FUSED)
def test_fused_equals_modular(name):
    dev, builts = _deviation(load_scenario(name), SHORT.get(name, 0.3))
    assert max(dev.values()) <= TOL, dev
    fused = builts["fused"].diagram
    names = {fused.GetSystems()[k].get_name() for k in range(len(fused.GetSystems()))}
    assert "control_stack" in names
    assert not names & {"zero_order_hold", "saturation", "controller", "estimator"}


@pytest.mark.parametrize("law", ["id", "idpb", "fwd_idpb", "pdfc"])
def test_giusti_laws_with_filter_and_noise(law):
    """Every Giusti law on the sawing motion with the estimates of the Kalman
    filter (the benchmarks' run) and sensor noise."""
    derivs = {} if law == "pdfc" else {"derivatives": "estimate"}
    loaded = variant(load_scenario("giusti_sawing_pdfc"), law, controller=derivs)
    dev, _ = _deviation(loaded, 0.3)
    assert max(dev.values()) <= TOL, dev


@pytest.mark.parametrize(
    "name, law",
    [("giusti_fast_fwd_idpb", None), ("hand_arm_move", None), ("giusti_sawing_pdfc", "fwd_idpb")],
)
def test_discrete_plant(name, law):
    """With plant: discrete the plant samples the stack's torque at t_k itself."""
    loaded = with_changes(name, plant="discrete")
    if law is not None:
        loaded = variant(loaded, law, controller={"derivatives": "estimate"})
    dev, builts = _deviation(loaded, 0.3)
    assert max(dev.values()) <= TOL, dev
    assert not builts["fused"].controller.samples_itself()


@pytest.mark.slow
@pytest.mark.parametrize("name", FUSED)
def test_fused_equals_modular_full_length(name):
    loaded = load_scenario(name)
    dev, _ = _deviation(loaded, loaded.scenario.duration)
    assert max(dev.values()) <= TOL, dev


def test_compiled_desired_is_drakes_bit_for_bit():
    for name in ("giusti_sawing_pdfc", "hand_arm_move", "centauro_arm_hold"):
        loaded = load_scenario(name)
        n = build_scenario(loaded).plant.layout.n_measured
        _, info = make_trajectory_source(loaded.scenario.trajectory, n, base_dir=loaded.base_dir)
        breaks, coeffs = desired_tables(info)
        times = np.concatenate([np.arange(-0.01, info.t_end + 0.2, 0.00137), breaks])
        out = np.zeros(5 * n)
        for t in times:
            desired_nb(breaks, coeffs, EXPONENTS, t, out)
            assert np.array_equal(out, info.evaluate(t)), (name, t)


#: A torque whose rate is known, for the audit-only known_external_torque law.
_SINES = SineTorque(amplitude=[1.0] * 4, frequency=[3.0] * 4)


@pytest.mark.parametrize(
    "name, changes, reason",
    [
        ("keppler_hold_observer", {"observer__torque": "sensor"}, "torque: sensor"),
        ("hand_arm_hold", {"observer": MomentumObserverSpec()}, "with Keppler's law only"),
        (
            "keppler_hold",
            {"controller__known_external_torque": True, "external_torque": _SINES},
            "known_external_torque",
        ),
        ("hand_arm_move", {"log_commanded_torque": True}, "log_commanded_torque"),
        ("keppler_tracking_constant", {}, "control_period is 0 (continuous control)"),
        ("ott_move_3iter", {}, "control_period is 0 (continuous control)"),
        ("hand_arm_move", {"log_period": 0.0015}, "is not a multiple of control_period"),
    ],
)
def test_fused_refused_with_one_line(name, changes, reason):
    with pytest.raises(ScenarioError) as err:
        build_scenario(with_changes(name, control_stack="fused", **changes))
    message = str(err.value)
    assert "control_stack" in message and reason in message and "\n" not in message
    # auto falls back to the modular stack
    assert build_scenario(with_changes(name, **changes)).stack == "modular"


def test_own_controller_refused_and_auto_modular():
    from ej_drake.controllers.baseline import ZeroTorqueController

    loaded = with_changes("hand_arm_hold", control_stack="fused")
    with pytest.raises(ScenarioError, match="its controller hook"):
        build_scenario(loaded, controller=ZeroTorqueController)
    auto = load_scenario("hand_arm_hold")
    assert build_scenario(auto, controller=ZeroTorqueController).stack == "modular"
    assert build_scenario(auto, extra=lambda builder, built: None).stack == "modular"


def test_bad_value_and_modular_request():
    with pytest.raises(ScenarioError, match="control_stack: got 'bogus'"):
        with_changes("hand_arm_move", control_stack="bogus")
    built = build_scenario(with_changes("giusti_fast_fwd_idpb", control_stack="modular"))
    assert built.stack == "modular" and built.estimator is not None
    assert built.controller.samples_itself() and built.saturation is not None
    assert build_scenario(load_scenario("giusti_fast_fwd_idpb")).stack == "fused"
