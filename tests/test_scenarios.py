"""Every shipped scenario builds and runs, and the statics are exact."""

import copy

import numpy as np
import pytest

from ej_drake.plant import make_elastic_plant
from ej_drake.scenario import build_scenario, load_scenario, scenario_files, simulate
from ej_drake.scenario.schema import LoadedScenario

SCENARIOS = scenario_files()


def test_scenarios_are_shipped():
    assert len(SCENARIOS) >= 4, SCENARIOS


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_scenario_runs_briefly(path):
    loaded = load_scenario(path)
    assert loaded.scenario.description, f"{path.name} has no description"
    log = simulate(build_scenario(loaded), duration=0.05)
    assert log.t[-1] == pytest.approx(0.05, abs=loaded.scenario.log_period), log.t[-1]
    assert np.all(np.isfinite(log.q)), f"{path.name}: non-finite link positions"
    assert np.all(np.isfinite(log.motor_torque)), f"{path.name}: non-finite torques"


@pytest.mark.parametrize("scenario", ["hand_arm_hold", "centauro_arm_hold"])
def test_baseline_pd_holds_static_spring_deflection(scenario):
    """At rest under the baseline PD the spring deflection is psi^-1(g(q))."""
    loaded = load_scenario(next(p for p in SCENARIOS if p.stem == scenario))
    sc = copy.deepcopy(loaded.scenario)
    sc.control_period = 0.0
    n_m = build_scenario(loaded).plant.layout.n_measured
    sc.initial_offset = [0.005] * n_m  # start off the set point: the PD must settle
    built = build_scenario(LoadedScenario(sc, loaded.path))
    log = simulate(built, duration=10.0)
    lay = built.plant.layout
    q = log.q[-1]
    ep = make_elastic_plant(built.plant.robot)  # a separate plant for g(q)
    ctx = ep.diagram.CreateDefaultContext()
    g = ep.gravity_torque(ctx, q)
    springs = ep.side_config.springs
    phi_expected = np.array([s.deflection(g[i]) for s, i in zip(springs, lay.elastic)])
    phi = log.theta[-1] - q[lay.elastic]
    np.testing.assert_allclose(
        phi, phi_expected, rtol=0, atol=1e-8, err_msg=f"{scenario}: spring deflection at rest"
    )
    # The elastic joints are back on q_d (rigid joints with Coulomb friction creep
    # in slowly: tanh(v / 0.01) acts like a 200 Nms/rad damper near rest).
    ie = lay.elastic_in_measured
    np.testing.assert_allclose(
        log.q[-1, lay.elastic],
        log.q_d[-1, ie],
        rtol=0,
        atol=1e-8,
        err_msg=f"{scenario}: rest position of the elastic joints",
    )
