"""The controller's period of ``ej-drake control`` (ej_drake/hardware/control_step.py)
on the fused stack (the compiled sample called on the status, no Drake step)
answers every status as the modular Diagram does (advance to t_k, hold the status,
run the pending updates), to 1e-12, including after missed periods (the fused
path runs the missed samples on the held status, as AdvanceTo runs the updates in
between). In process, no LCM: the statuses are a simulated run's own states."""

import numpy as np
import pytest

from ej_drake.hardware.control_step import ControlStepper
from ej_drake.scenario import build_scenario
from ej_drake.scenario.changes import with_changes
from ej_drake.scenario.run import advance, collect_log

#: |fused - modular| of every answered torque and desired signal (fixed before the runs).
TOL = 1e-12


def statuses(name, duration):
    """(t, measured_state, spring torque) at every control instant of an in-process
    run of the scenario (the statuses a robot would send)."""
    built = build_scenario(with_changes(name, duration=duration))
    _, ctx, wall = advance(built, duration)
    log = collect_log(built, ctx, wall)
    lay = built.plant.layout
    m, e = np.asarray(lay.measured), np.asarray(lay.elastic_in_measured, int)
    x = np.hstack([log.q[:, m], log.theta, log.v[:, m], log.theta_dot])
    tau_e = np.asarray(log.spring_torque) if lay.n_elastic else np.zeros((len(log.t), 0))
    assert len(e) == lay.n_elastic
    return log.t, x, tau_e


@pytest.mark.parametrize(
    "name, skip",
    [
        ("giusti_fast_fwd_idpb", ()),  # fwd-ID/PB with its Kalman filter
        ("giusti_fast_fwd_idpb", (40, 41, 42, 97)),  # statuses that never came
        ("keppler_hold_observer", (25, 26)),  # Keppler's law fed by the momentum observer
        ("hand_arm_move", (10,)),
    ],
)
def test_fused_period_answers_as_the_modular_diagram(name, skip):
    t, x, tau_e = statuses(name, 0.15)
    answers = {}
    for stack in ("auto", "modular"):
        cs = ControlStepper(with_changes(name, control_stack=stack))
        assert cs.fused == (stack == "auto")
        cs.start(t[0], x[0], tau_e[0])
        cs.rehearse(x[0], tau_e[0], 5, float(t[1] - t[0]))
        answers[stack] = [
            cs.step(t[k], x[k], tau_e[k]) for k in range(len(t)) if k not in set(skip)
        ]
    assert len(answers["auto"]) == len(t) - len(skip) > 100
    du = max(float(np.abs(a[0] - b[0]).max()) for a, b in zip(answers["auto"], answers["modular"]))
    dd = max(float(np.abs(a[1] - b[1]).max()) for a, b in zip(answers["auto"], answers["modular"]))
    assert max(du, dd) <= TOL, (du, dd)
    moved = max(float(np.abs(a[0] - answers["auto"][0][0]).max()) for a in answers["auto"])
    assert moved > 1e-3  # the torque changed along the run
