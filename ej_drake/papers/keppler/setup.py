"""What the Keppler experiment (:mod:`ej_drake.papers.keppler.experiment`) and its
momentum-observer experiment (:mod:`ej_drake.papers.keppler.observer`) share:
the hold posture, the rope pendulum of the impact (Fig. 5) and its geometry, the
probed simulation, and the passivity run of (31). Both modules import this one; it
imports neither."""

from __future__ import annotations

import dataclasses

import numpy as np

from ej_drake.controllers.keppler import keppler_torque
from ej_drake.controllers.keppler.closed_loop import closed_loop_point, storage_along_plant
from ej_drake.scenario.builder import build_scenario
from ej_drake.scenario.changes import with_changes
from ej_drake.scenario.disturbance import SineTorque
from ej_drake.scenario.environment import (
    RopePendulum,
    environment_hook,
    rope_pivot,
    target_position,
)
from ej_drake.scenario.run import advance, collect_log

__all__ = [
    "CONTACT_DISSIPATION",
    "CONTACT_STIFFNESS",
    "HAND_RADIUS",
    "HIT_ANGLE",
    "HOLD",
    "PEND_MASS",
    "PEND_RADIUS",
    "RELEASE",
    "ROPE",
    "hand_position",
    "hold_traj",
    "impact_environment",
    "impact_geometry",
    "passivity_run",
    "rope_angle_position",
    "run_with_probe",
]

HOLD = np.array([0.3, 0.2, 0.0, 1.3])
PEND_MASS, PEND_RADIUS, ROPE = RopePendulum().mass, RopePendulum().radius, RopePendulum().rope
RELEASE = np.radians(RopePendulum().release_deg)


def run_with_probe(built, T, probe_dt, probe, controller_log=False):
    """Simulate to T (the one run loop, :func:`ej_drake.scenario.run.advance`),
    calling probe(point, t) every probe_dt; return (log, probes, context)."""
    out = []
    if probe is None:
        _, ctx, wall = advance(built, T)
    else:
        ts = iter(np.arange(0.0, T + 1e-12, probe_dt))
        _, ctx, wall = advance(
            built,
            T,
            stops=ts,
            at_stop=lambda c: out.append(probe(closed_loop_point(built, c), c.get_time())),
        )
    return collect_log(built, ctx, wall), out, ctx


def hand_position(model):
    """The hand's centre (world, m) at the hold posture: the rope pendulum's target
    (:class:`~ej_drake.scenario.environment.RopePendulum`'s default)."""
    return target_position(RopePendulum(), model.plant, HOLD)


_PENDULUM = RopePendulum()
HAND_RADIUS = _PENDULUM.target_radius  # the hand's collision sphere (hand_arm.urdf)
# Drake point contact (Hunt-Crossley): the pendulum's and the arm's geometries each
# 4e5 N/m, 0.2 s/m (hand_arm.urdf), i.e. 2e5 N/m and 0.2 s/m combined.
CONTACT_STIFFNESS, CONTACT_DISSIPATION = _PENDULUM.contact_stiffness, _PENDULUM.contact_dissipation
HIT_ANGLE = np.radians(_PENDULUM.hit_angle_deg)  # rope angle at first touch


def rope_angle_position(pivot, a):
    """Sphere centre (world) at rope angle a (revolute about world x: [0, L sin a, -L cos a])."""
    return pivot + ROPE * np.array([0.0, np.sin(a), -np.cos(a)])


def impact_geometry(p_hand):
    """Pivot of the rope pendulum for the hand centre p_hand (world):
    :func:`ej_drake.scenario.environment.rope_pivot` of the default pendulum
    (released at +45 deg, touching head on at -25 deg)."""
    return rope_pivot(_PENDULUM, p_hand)


def impact_environment(pivot, mass: float = PEND_MASS):
    """add_environment callback of the rope pendulum (``mass`` kg) at ``pivot``:
    :func:`ej_drake.scenario.environment.environment_hook`."""
    return environment_hook(dataclasses.replace(_PENDULUM, mass=float(mass)), pivot)


def hold_traj():
    from ej_drake.trajectories import Hold

    return Hold(positions=list(HOLD))


def passivity_run(known: bool, observer_gain=None, dt=0.0005, duration: float = 2.5):
    """The passivity run: (margin, max S, max injected energy); known: the audit-only
    controller that is given tau_ext and its rate (Keppler (31)'s assumption);
    observer_gain K_O (1/s): the controller fed by a continuous momentum observer
    (``external_torque: observer``); dt: probe period (s); duration: simulated time (s;
    the claims' 2.5 s, the whole tracking run; tests/test_claims_short.py runs less)."""
    rng = np.random.default_rng(0)
    n = 4
    freq = 2 * np.pi * rng.uniform(1.0, 5.0, n)
    sines = SineTorque(
        amplitude=[3.0] * n, frequency=freq.tolist(), phase=rng.uniform(0, 2 * np.pi, n).tolist()
    )
    spec = with_changes("keppler_tracking_constant").scenario.controller
    changes = {}
    if known:
        changes["controller"] = dataclasses.replace(spec, known_external_torque=True)
    elif observer_gain is not None:
        from ej_drake.estimation.momentum_observer import MomentumObserverSpec

        changes["controller"] = dataclasses.replace(spec, external_torque="observer")
        changes["observer"] = MomentumObserverSpec(gain=[float(observer_gain)])
    b = build_scenario(with_changes("keppler_tracking_constant", external_torque=sines, **changes))

    tau_of = sines.evaluator(n)  # the plant's tau_ext (t) and its rate, as the builder's

    def probe(p, t):
        tau = tau_of(t)
        if known:
            tau_dot = tau_of(t, 1)
            s_ = p.ctrl.spec
            _, terms, KD = keppler_torque(
                p.model,
                p.ctrl.KP,
                p.ctrl.damping,
                p.x,
                np.concatenate(p.desired),
                s_.friction_compensation,
                tau_ext=(tau, tau_dot),
            )
            # eta does not depend on qdd; its plant rate is the same either way.
        else:
            _, terms, KD = p.terms()
        S, diss = storage_along_plant(p, terms, KD)
        return S, float(terms.q_tilde_dot @ tau), diss

    _, P, _ = run_with_probe(b, duration, dt, probe)
    P = np.array(P)

    def cum(w):
        return np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * dt)])

    S, supply, diss = P[:, 0], cum(P[:, 1]), cum(P[:, 2])
    margin = float(np.max((S - S[0]) - supply) / S.max())
    injected = float(np.max(S - S[0] - supply + diss))
    return margin, float(S.max()), injected
