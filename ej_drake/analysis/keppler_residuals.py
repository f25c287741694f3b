"""Residuals of Keppler's closed loop at simulated states: the desired link dynamics
(6) and the motor dynamics in eta (21), and the known-torque frequency test of
``ej-drake check``.

The closed-loop point, V (32), V-dot (33) and the storage S = (27) + (28)
(:class:`~ej_drake.controllers.keppler.closed_loop.ClosedLoopPoint`,
:func:`~ej_drake.controllers.keppler.closed_loop.lyapunov`, ...) live in
:mod:`ej_drake.controllers.keppler.closed_loop`, beside the controller whose
registry entry declares S; this module builds on them.

Time derivatives along the closed loop are directional central differences of
the controller's own maps along the *plant's* state derivative (Drake's
MultibodyPlant and the plant's motor Integrator ``EvalTimeDerivatives``,
independent of the dynamics core), so they test the controller's model-based
terms against the simulator.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ej_drake.controllers.keppler.closed_loop import (
    ClosedLoopPoint,
)
from ej_drake.dynamics import mass_matrix

__all__ = ["known_torque_frequency_test", "residual_link", "residual_motor"]


def residual_link(point: ClosedLoopPoint):
    """Keppler (6) with the plant's qdd, tau_ext = 0: (max abs(residual), max abs(term))."""
    from ej_drake.dynamics import coriolis_times

    _, terms, _ = point.terms()
    model = point.model
    q, _, qd, _ = model.split_measured(point.x)
    M = mass_matrix(model.tree, q)
    qt_dd = point.qdd_plant - point.desired[2]
    parts = [
        M @ qt_dd,
        coriolis_times(model.tree, q, qd, terms.q_tilde_dot),
        terms.D @ terms.q_tilde_dot,
        -terms.psi_new,
    ]
    r = sum(parts)
    return float(np.max(np.abs(r))), float(max(np.max(np.abs(p)) for p in parts))


def residual_motor(point: ClosedLoopPoint, h=1e-6):
    """Keppler (21): M_eta eta_dd + C_eta eta_d + psi(eta - q~) + K_D eta_d + K_P eta;
    eta_dd and A_dot along the plant. Returns (max abs(residual), max abs(term))."""
    _, terms, KD = point.terms()
    eta_dd = point.rate(lambda u, t, k: t.eta_dot, h)
    B = point.model.motor_inertia
    parts = [
        B * terms.A**2 * eta_dd,
        B * terms.A * terms.A_dot * terms.eta_dot,
        terms.psi_new,
        KD @ terms.eta_dot,
        point.ctrl.KP @ terms.eta,
    ]
    r = sum(parts)
    return float(np.max(np.abs(r))), float(max(np.max(np.abs(p)) for p in parts))


def known_torque_frequency_test(loaded, normalized, grid=None) -> dict:
    """The frequency passivity test of the audit-only Keppler loop that is given
    tau_ext and its rate (``KepplerPb.known_external_torque``, Keppler (31)'s
    assumption of exact link acceleration and jerk), for comparison with the
    implemented controller's loop (tau_ext unmeasured, footnote 6).

    Both are linearized at the same equilibrium; the known-torque loop has the
    inputs tau_ext and [tau_ext; tau_ext_dot] (controller), so its response is
    G(jw) = G_plant(jw) + G_known,0(jw) + jw G_known,1(jw). It is scaled with the
    implemented loop's ``normalized`` (S, gamma) so the two minimum Hermitian
    eigenvalues compare directly. Returns {min_hermitian_eig, worst_frequency}.
    """
    from ej_drake.analysis.linearize import linearize_continuous
    from ej_drake.analysis.loop import (
        INPUT_PORT,
        OUTPUT_PORT,
        equilibrium_of,
        export_passivity_ports,
        set_equilibrium,
    )
    from ej_drake.analysis.passivity import DEFAULT_GRID, frequency_grid, frequency_response
    from ej_drake.controllers.keppler import KepplerController

    # The audit loop is given tau_ext itself (not an observer's estimate of it).
    spec = dataclasses.replace(
        loaded.scenario.controller, known_external_torque=True, external_torque="none"
    )
    base = export_passivity_ports(loaded.scenario.check.port)

    def extra(builder, built):
        base(builder, built)
        builder.ExportInput(built.controller.GetInputPort("external_torque_known"), "known")

    from ej_drake.analysis.loop import analysis_scenario
    from ej_drake.scenario import build_scenario

    built = build_scenario(
        analysis_scenario(loaded),
        control_period=0.0,
        extra=extra,
        controller=lambda model: KepplerController(model, spec),
    )
    diagram = built.diagram
    ctx = diagram.CreateDefaultContext()
    n = built.plant.layout.n
    diagram.GetInputPort("known").FixValue(ctx, np.zeros(2 * n))
    set_equilibrium(built, ctx, equilibrium_of(loaded, built.plant.layout.n_measured))
    lin = linearize_continuous(diagram, ctx, INPUT_PORT, OUTPUT_PORT)
    lk = linearize_continuous(diagram, ctx, "known", OUTPUT_PORT)
    w = frequency_grid(lin.A, *(grid or DEFAULT_GRID))
    G = frequency_response(lin.A, lin.B, lin.C, lin.D, w)
    Gk = frequency_response(lk.A, lk.B, lk.C, lk.D, w)
    G = G + Gk[:, :, :n] + 1j * w[:, None, None] * Gk[:, :, n:]
    S, g = normalized.S, normalized.gamma
    Gs = S[None, :, None] * G * S[None, None, :] / g
    H = 0.5 * (Gs + np.conj(np.transpose(Gs, (0, 2, 1))))
    lam = np.linalg.eigvalsh(H)[:, 0]
    k = int(np.argmin(lam))
    return {"min_hermitian_eig": float(lam[k]), "worst_frequency": float(w[k])}
