"""The motor PD's storage function for the energy audit (see
:mod:`ej_drake.controllers.storage`)."""

from __future__ import annotations

import numpy as np

from ej_drake.controllers.storage import StorageFunction, desired_signal, measured_split


# -- baseline motor PD -------------------------------------------------------------------
def motor_pd_storage(built, context) -> float:
    """Storage of the motor PD at a hold (controllers/baseline/), exact for the
    nonlinear loop:

        S = E_plant + sum_elastic [1/2 K_p (theta_d - theta)^2 - g_i(q_d) theta]
                    + sum_rigid   [1/2 K_p (q_d - q)^2 - g_i(q_d) q]

    E_plant = link kinetic (incl. reflected rotor inertia) + gravity potential +
    motor kinetic + spring potentials (ElasticPlant.energy); the K_p terms are
    the PD's virtual springs; -g(q_d)^T theta is the potential of the constant
    gravity feed forward (g from the controller's model, as the controller
    computes it). With q_d constant, dS/dt = tau_ext^T v - K_d theta_dot^2 -
    friction and damping power <= tau_ext^T v. Not a storage along a moving q_d.
    """
    from ej_drake.dynamics import gravity

    spec = built.scenario.controller
    model = built.controller_model
    lay = model.layout
    kp = model.check_gain("kp", spec.kp)
    q_d = desired_signal(built, context)[: lay.n_measured]
    if spec.gravity_compensation:
        g = np.asarray(gravity(model.tree, model.full_q(q_d)), float)[lay.measured]
    else:
        g = np.zeros_like(q_d)
    q, theta, _, _ = measured_split(built, context)
    S = built.plant.energy(context)
    ie, ir = lay.elastic_in_measured, lay.rigid_in_measured
    if len(ie):
        phi_d = np.array([s.deflection(tau) for s, tau in zip(model.springs, g[ie])], float)
        theta_d = q_d[ie] + phi_d
        S += float(np.sum(0.5 * kp[ie] * (theta_d - theta) ** 2 - g[ie] * theta))
    if len(ir):
        S += float(np.sum(0.5 * kp[ir] * (q_d[ir] - q[ir]) ** 2 - g[ir] * q[ir]))
    return S


MOTOR_PD_STORAGE = StorageFunction(
    motor_pd_storage,
    port="link_velocity",
    along_trajectory=False,
    reference="plant energy + PD virtual springs + gravity feed-forward potential",
)
