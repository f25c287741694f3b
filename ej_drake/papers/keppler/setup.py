"""What the Keppler experiment (:mod:`ej_drake.papers.keppler.experiment`) and its
momentum-observer experiment (:mod:`ej_drake.papers.keppler.observer`) share:
the hold posture, the rope pendulum of the impact (Fig. 5) and its geometry, the
probed simulation, and the passivity run of (31). Both modules import this one; it
imports neither."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.geometry import ProximityProperties, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.tree import RevoluteJoint, SpatialInertia
from pydrake.systems.primitives import Sine

from ej_drake.analysis.keppler_audit import closed_loop_point, storage_along_plant
from ej_drake.controllers.keppler import keppler_torque
from ej_drake.scenario.builder import build_scenario
from ej_drake.scenario.changes import with_changes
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
PEND_MASS, PEND_RADIUS, ROPE, RELEASE = 3.0, 0.06, 0.6, np.radians(45.0)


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
    plant = model.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, HOLD)
    X = plant.GetBodyByName("forearm").EvalPoseInWorld(ctx)
    return X.multiply(np.array([0.0, 0.0, -0.30]))


HAND_RADIUS = 0.06  # the hand's collision sphere (hand_arm.urdf)
# Drake point contact (Hunt-Crossley): the pendulum's and the arm's geometries each
# 4e5 N/m, 0.2 s/m (hand_arm.urdf), i.e. 2e5 N/m and 0.2 s/m combined.
CONTACT_STIFFNESS, CONTACT_DISSIPATION = 4.0e5, 0.2
HIT_ANGLE = np.radians(-25.0)  # rope angle at first touch (released from +45 deg)


def rope_angle_position(pivot, a):
    """Sphere centre (world) at rope angle a (revolute about world x: [0, L sin a, -L cos a])."""
    return pivot + ROPE * np.array([0.0, np.sin(a), -np.cos(a)])


def impact_geometry(p_hand):
    """Pivot of the rope pendulum for the hand centre p_hand (world).

    The pendulum swings in the world y-z plane through the hand centre. Released at
    +45 deg (sphere on the +y side), it passes its lowest point and touches the
    hand on the way up at HIT_ANGLE = -25 deg, head on (the centre line along the
    sphere's velocity), then bounces back. Its rest position (rope vertical) is
    clear of the hand, so it does not keep pressing on it after the hit."""
    t_hit = -np.array([0.0, np.cos(HIT_ANGLE), np.sin(HIT_ANGLE)])  # velocity direction
    p_sphere = p_hand - (HAND_RADIUS + PEND_RADIUS) * t_hit
    return p_sphere - ROPE * np.array([0.0, np.sin(HIT_ANGLE), -np.cos(HIT_ANGLE)])


def impact_environment(pivot, mass: float = PEND_MASS):
    """add_environment callback: Drake point contact and the rope pendulum (a sphere
    of ``mass`` kg, 3 by default, on a rigid 0.6 m rope, revolute joint 'rope' about
    world x at pivot, default angle +45 deg)."""
    from pydrake.geometry import AddContactMaterial, Cylinder
    from pydrake.multibody.plant import ContactModel, CoulombFriction
    from pydrake.multibody.tree import FixedOffsetFrame

    def env(plant):
        plant.set_contact_model(ContactModel.kPoint)
        F = plant.AddFrame(
            FixedOffsetFrame("rope_pivot", plant.world_frame(), RigidTransform(pivot))
        )
        # Sphere centre at [0, 0, -ROPE] in the body frame (origin at the pivot).
        inst = plant.AddModelInstance("rope_pendulum")
        body = plant.AddRigidBody(
            "rope_pendulum",
            inst,
            SpatialInertia.SolidSphereWithMass(float(mass), PEND_RADIUS).Shift([0.0, 0.0, ROPE]),
        )  # about the pivot: CoM at -ROPE
        j = plant.AddJoint(RevoluteJoint("rope", F, body.body_frame(), [1.0, 0.0, 0.0]))
        j.set_default_angle(RELEASE)  # sphere on the +y side
        props = ProximityProperties()
        AddContactMaterial(
            dissipation=CONTACT_DISSIPATION,
            point_stiffness=CONTACT_STIFFNESS,
            friction=CoulombFriction(0.5, 0.5),
            properties=props,
        )
        plant.RegisterCollisionGeometry(
            body, RigidTransform([0.0, 0.0, -ROPE]), Sphere(PEND_RADIUS), "pendulum_sphere", props
        )
        plant.RegisterVisualGeometry(
            body,
            RigidTransform([0.0, 0.0, -ROPE]),
            Sphere(PEND_RADIUS),
            "pendulum_visual",
            np.array([0.8, 0.2, 0.2, 1.0]),
        )
        # The rope, pivot to sphere: drawn only (no mass, no collision geometry).
        rope = ROPE - PEND_RADIUS
        plant.RegisterVisualGeometry(
            body,
            RigidTransform([0.0, 0.0, -rope / 2]),
            Cylinder(0.006, rope),
            "rope_visual",
            np.array([0.95, 0.8, 0.15, 1.0]),
        )

    return env


def hold_traj():
    from ej_drake.trajectories import Hold

    return Hold(positions=list(HOLD))


def passivity_run(known: bool, observer_gain=None, dt=0.0005, duration: float = 2.5):
    """The passivity run: (margin, max S, max injected energy); known: the audit-only
    controller that is given tau_ext and its rate (Keppler (31)'s assumption);
    observer_gain K_O (1/s): the controller fed by a continuous momentum observer
    (``external_torque: observer``); dt: probe period (s); duration: simulated time (s;
    the claims' 2.5 s, the whole tracking run; tests/test_claims_short.py runs less)."""
    from ej_drake.controllers.keppler import KepplerController

    rng = np.random.default_rng(0)
    n = 4
    amp = np.full(n, 3.0)
    freq = 2 * np.pi * rng.uniform(1.0, 5.0, n)
    phase = rng.uniform(0, 2 * np.pi, n)

    def extra(builder, built):
        from pydrake.systems.primitives import Multiplexer

        s = builder.AddNamedSystem("tau_ext", Sine(amp, freq, phase))
        builder.Connect(s.get_output_port(0), built.plant.diagram.GetInputPort("external_torque"))
        if known:
            mux = builder.AddNamedSystem("tau_ext_known", Multiplexer([n, n]))
            builder.Connect(s.get_output_port(0), mux.get_input_port(0))
            builder.Connect(s.get_output_port(1), mux.get_input_port(1))
            builder.Connect(
                mux.get_output_port(0), built.controller.GetInputPort("external_torque_known")
            )

    loaded = with_changes("keppler_tracking_constant")
    own = None
    if known:
        spec = dataclasses.replace(loaded.scenario.controller, known_external_torque=True)
        own = lambda model: KepplerController(model, spec)  # noqa: E731
    elif observer_gain is not None:
        from ej_drake.estimation.momentum_observer import MomentumObserverSpec

        spec = dataclasses.replace(loaded.scenario.controller, external_torque="observer")
        loaded = with_changes(
            "keppler_tracking_constant",
            controller=spec,
            observer=MomentumObserverSpec(gain=[float(observer_gain)]),
        )
    b = build_scenario(loaded, extra=extra, controller=own)

    def probe(p, t):
        tau = amp * np.sin(freq * t + phase)
        if known:
            tau_dot = amp * freq * np.cos(freq * t + phase)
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
