"""Ott's storage V and the controller's potential Q for the energy audit (see
:mod:`ej_drake.controllers.storage`)."""

from __future__ import annotations

import numpy as np

from ej_drake.controllers.storage import StorageFunction, desired_signal, measured_split


# -- Ott, Albu-Schaeffer, Hirzinger (IROS 2006) ---------------------------------------------
def ott_base_estimate(controller, theta, f0) -> np.ndarray:
    """x_b-bar(theta) (m,) as the OttComplianceController ``controller`` computes it:
    its k steps of Ott (9) to its tolerance; 0 for the reference controller (and
    without a base)."""
    cfg, task = controller.config, controller.task
    if cfg.reference or not len(task.passive):
        return np.zeros(len(task.passive))
    return task.base_estimate(theta, f0, controller.K_d, cfg.iterations, cfg.tolerance)


def ott_potential(controller, theta, f0, x_b, plant_context=None) -> float:
    """The controller's potential Q(x_b, theta) (J) of the OttComplianceController
    ``controller`` at task set point ``f0``:

        Q(x_b, theta) = 1/2 x_b^T K_b x_b + V_g(x_b, theta) - 1/2 e^T K_d e

    (V_g the gravity potential of the controller's model, e = e(x_b, theta) the
    task error, K_d the controller's stiffness). Ott's storage is V = E - Q at
    x_b = x_b-bar(theta) (Sec. III-B, V_0 there): :func:`ott_storage` and
    :func:`ej_drake.papers.ott.experiment.storage_function` both take it from here.
    ``plant_context``: a Context of the model's MultibodyPlant to reuse (its
    positions are overwritten), else a new one."""
    task = controller.task
    x_b = np.asarray(x_b, float)
    q = task.assemble(x_b, theta)
    e, _, _ = task.evaluate(q, f0)
    mp = task.model.plant
    mctx = mp.CreateDefaultContext() if plant_context is None else plant_context
    mp.SetPositions(mctx, q)
    V_g = float(mp.CalcPotentialEnergy(mctx))
    return 0.5 * float(x_b @ task.K_b @ x_b) + V_g - 0.5 * float(e @ (controller.K_d * e))


def ott_storage(built, context) -> float:
    """Ott's storage V for the flexible-base compliance controller (controllers/ott/):

        V = E_plant - Q(x_b-bar(theta), theta)        (:func:`ott_potential`)

    dQ/dx_b = 0 is exactly the fixed point of Ott (8)-(9), and
    dQ/dtheta = g_m - J_m^T K_d e is the static part of Ott (10)-(12), so with
    the exact x_b-bar, dV/dt = tau_ext^T v - theta_dot^T D theta_dot - base
    damping <= tau_ext^T v. With k iteration steps x_b-bar is the controller's own
    (:func:`ott_base_estimate`), approximate, and the audit measures what that
    costs; the reference controller (x_b-bar = 0) has dQ/dtheta = tau_static exactly.
    """
    ctrl = built.controller
    theta, _, _, _ = measured_split(built, context)
    f0 = ctrl.set_point + desired_signal(built, context)[: ctrl.task.n_task]
    x_b = ott_base_estimate(ctrl, theta, f0)
    return built.plant.energy(context) - ott_potential(ctrl, theta, f0, x_b)


OTT_STORAGE = StorageFunction(
    ott_storage,
    port="link_velocity",
    along_trajectory=False,
    reference="Ott V = E_plant - Q(x_b-bar, theta), the controller's potential",
)
