"""Keppler's closed loop at a simulated state, and the storage S = (27) + (28) of
the passivity statement (31): the one copy, used by the energy-audit registry
(:mod:`ej_drake.controllers.storage`), the audits of
:mod:`ej_drake.analysis.keppler_residuals` (the residuals of (6), (21)) and the
Keppler experiments.

Audit code, not part of the controller system: it reads a built scenario (duck
typed, ``built.controller``, ``built.plant``) at a root Context, where the
controller itself only ever sees its ports. Time derivatives along the closed
loop are directional central differences of the controller's own maps along the
*plant's* state derivative (Drake's MultibodyPlant for the links, the plant's
motor Integrator for the motors), so they test the controller's model-based
terms against the simulator.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ej_drake.controllers.keppler.law import keppler_torque
from ej_drake.dynamics import mass_matrix

__all__ = [
    "ClosedLoopPoint",
    "closed_loop_point",
    "desired_shift",
    "keppler_storage",
    "lyapunov",
    "lyapunov_rate",
    "storage_along_plant",
]


def desired_shift(desired5, h):
    """[q_d, ..., q4_d] at t + h from their values at t (Taylor, q4_d held)."""
    c = desired5
    return [
        c[0] + c[1] * h + c[2] * h**2 / 2 + c[3] * h**3 / 6 + c[4] * h**4 / 24,
        c[1] + c[2] * h + c[3] * h**2 / 2 + c[4] * h**3 / 6,
        c[2] + c[3] * h + c[4] * h**2 / 2,
        c[3] + c[4] * h,
        c[4],
    ]


class ClosedLoopPoint:
    """The closed loop at one root context: measured x, desired, plant derivatives.

    ``xdot`` is d/dt of measured_state [q; theta; qd; theta_dot] as the continuous
    plant computes it: qdot and qdd from the MultibodyPlant's time derivatives,
    theta_ddot from the derivative of the plant's motor Integrator (the MotorSide's
    B theta_ddot = u - tau_e - f(theta_dot), with the torque the plant receives)."""

    def __init__(self, built, context):
        self.built = built
        ctrl = built.controller
        self.ctrl = ctrl
        self.model = ctrl.model
        cc = ctrl.GetMyContextFromRoot(context)
        self.x = np.array(ctrl.GetInputPort("measured_state").Eval(cc), float)
        d = np.array(ctrl.GetInputPort("desired").Eval(cc), float)
        self.desired = self.model.split_desired(d)
        p = built.plant
        pc = p.plant.GetMyContextFromRoot(context)
        xd_plant = p.plant.EvalTimeDerivatives(pc).CopyToVector()
        nq, lay = p.plant.num_positions(), p.layout
        qdot = xd_plant[:nq][lay.q_start]
        vdot = xd_plant[nq:][lay.v_start]
        self.qdd_plant = vdot
        dc = p.diagram.GetMyContextFromRoot(context)
        self.motor_torque = np.array(p.diagram.GetInputPort("motor_torque").Eval(dc), float)
        _, _, _, theta_dot = self.model.split_measured(self.x)
        n_e = lay.n_elastic
        if n_e:  # [theta_dot; theta_ddot], the plant's own motor derivative
            mi = p.motor_integrator
            thdd = mi.EvalTimeDerivatives(mi.GetMyContextFromRoot(context)).CopyToVector()[n_e:]
        else:
            thdd = np.zeros(0)
        # d/dt of measured_state [q; theta; qd; theta_dot]
        self.xdot = np.concatenate([qdot, theta_dot, vdot, thdd])

    def terms(self, h=0.0):
        s = self.ctrl.spec
        x = self.x + h * self.xdot
        d = np.concatenate(desired_shift(self.desired, h))
        return keppler_torque(
            self.model,
            self.ctrl.KP,
            self.ctrl.damping,
            x,
            d,
            s.friction_compensation,
            s.eta_tolerance,
            s.eta_max_iterations,
        )

    def rate(self, f, h=1e-6):
        """d/dt f(terms) along the closed loop (central difference)."""
        return (f(*self.terms(h)) - f(*self.terms(-h))) / (2 * h)


def closed_loop_point(built, context) -> ClosedLoopPoint:
    return ClosedLoopPoint(built, context)


def lyapunov(model, KP, x, terms) -> float:
    """V = S_q~ + S_eta, Keppler (27), (28), (32)."""
    q = model.split_measured(x)[0]
    M = mass_matrix(model.tree, q)
    qt_d, eta, eta_d = terms.q_tilde_dot, terms.eta, terms.eta_dot
    M_eta = model.motor_inertia * terms.A**2  # (15), diagonal
    U = sum(s.potential(p) for s, p in zip(model.springs, eta - terms.q_tilde))
    return float(0.5 * qt_d @ M @ qt_d + 0.5 * eta_d @ (M_eta * eta_d) + U + 0.5 * eta @ KP @ eta)


def lyapunov_rate(terms, KD) -> float:
    """Keppler (33): V-dot = -q~dot^T D q~dot - eta_dot^T K_D eta_dot."""
    return float(
        -terms.q_tilde_dot @ terms.D @ terms.q_tilde_dot - terms.eta_dot @ KD @ terms.eta_dot
    )


def storage_along_plant(p, terms, KD):
    """(S, dissipation rate) of Keppler (27)-(28), (31) at a closed-loop point, with
    eta_dot the time derivative of eta (7) along the *plant* (central difference,
    Drake's derivatives), not the controller's model-based eta_dot: with an
    unmeasured tau_ext the two differ (the controller's qdd omits tau_ext)."""
    eta_dot = p.rate(lambda u, T, k: T.eta)
    audit = dataclasses.replace(terms, eta_dot=eta_dot)
    S = lyapunov(p.model, p.ctrl.KP, p.x, audit)
    diss = -lyapunov_rate(audit, KD)
    return S, diss


def keppler_storage(built, context) -> float:
    """Keppler's storage S = (27) + (28) at the root ``context`` of a built scenario
    whose controller is a KepplerController (the energy-audit registry's entry):

        S = 1/2 q~dot^T M q~dot + 1/2 eta_dot^T M_eta eta_dot + U(eta - q~) + 1/2 eta^T K_P eta

    with eta_dot along the plant (:func:`storage_along_plant`). eta (7) does not
    depend on the link acceleration, so S is the same for the implemented
    controller and for its audit-only ``known_external_torque`` variant."""
    p = closed_loop_point(built, context)
    _, terms, KD = p.terms()
    return storage_along_plant(p, terms, KD)[0]
