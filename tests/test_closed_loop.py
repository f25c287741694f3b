"""The closed loop (ej_drake/scenario/fused_wiring.py): on ``plant: compiled`` the
fused stack runs inside the compiled plant's update, one Python call per control
period, and gives the run of the modular diagram on the same compiled plant: every
logged sample of q, v, theta, theta_dot, desired, the applied torque (and the
observer's estimate) within 1e-12 on every shipped scenario the compiled plant
takes (real Drake simulations)."""

import numpy as np
import pytest
from pydrake.systems.framework import Diagram

from ej_drake.scenario import build_scenario, load_scenario
from ej_drake.scenario.catalog import scenarios_dir
from ej_drake.scenario.changes import with_changes
from ej_drake.scenario.run import advance, collect_log

#: Largest |closed loop - modular| over every logged sample (fixed before the runs).
TOL = 1e-12
SERIES = ("q", "v", "theta", "theta_dot", "desired", "motor_torque")
SHORT = {"keppler_tracking": 0.8}


def compiled_scenarios():
    """Every shipped scenario with sampled control and no environment."""
    names = []
    for path in sorted(scenarios_dir().glob("*.yaml")):
        sc = load_scenario(path).scenario
        if sc.control_period > 0 and sc.environment is None:
            names.append(path.stem)
    return names


def leaves(diagram):
    for s in diagram.GetSystems():
        if isinstance(s, Diagram):
            yield from leaves(s)
        else:
            yield s


def python_periodic(diagram):
    """Names of the ej_drake systems of ``diagram`` with a periodic discrete update."""
    return sorted(
        s.get_name()
        for s in leaves(diagram)
        if type(s).__module__.startswith("ej_drake")
        and s.GetUniquePeriodicDiscreteUpdateAttribute() is not None
    )


def test_the_scenarios_are_many():
    assert len(compiled_scenarios()) >= 12


@pytest.mark.parametrize("name", compiled_scenarios())
def test_closed_loop_equals_modular_on_the_compiled_plant(name):
    duration = SHORT.get(name, 0.3)
    logs, builts, contexts = {}, {}, {}
    for stack in ("modular", "auto"):
        loaded = with_changes(name, plant="compiled", control_stack=stack)
        built = builts[stack] = build_scenario(loaded, duration=duration)
        _, contexts[stack], wall = advance(built, duration)
        logs[stack] = collect_log(built, contexts[stack], wall)
    assert builts["auto"].stack == "closed_loop" and builts["modular"].stack == "modular"
    # one Python call per period: the compiled plant is the only Python system with events
    assert python_periodic(builts["auto"].diagram) == ["compiled_plant"]
    m, c = logs["modular"], logs["auto"]
    assert np.array_equal(m.t, c.t) and len(m.t) == round(duration * 1000) + 1
    dev = {k: float(np.max(np.abs(getattr(m, k) - getattr(c, k)), initial=0.0)) for k in SERIES}
    if "external_torque_estimate" in builts["modular"].loggers:
        est = [builts[k].log_data("external_torque_estimate", contexts[k])[1] for k in builts]
        assert est[0].shape == est[1].shape and len(est[0]) == len(m.t)
        dev["external_torque_estimate"] = float(np.max(np.abs(est[0] - est[1])))
    assert max(dev.values()) <= TOL, dev
    assert float(np.abs(np.diff(np.asarray(c.q), axis=0)).max()) > 0  # it moved


def test_a_stand_alone_stack_is_not_closed_in():
    """A batch copy keeps the plant and its stack apart (batches are wired modular),
    and control_stack: modular on the compiled plant has no stack inside it."""
    built = build_scenario(with_changes("hand_arm_move", plant="compiled", control_stack="modular"))
    assert built.plant.motor_side.controller is None
    assert built.plant.diagram.HasInputPort("motor_torque")
    closed = build_scenario(with_changes("hand_arm_move", plant="compiled"))
    assert closed.plant.motor_side.controller is closed.controller
    assert not closed.plant.diagram.HasInputPort("motor_torque")
