"""Storage functions of the shipped controllers, declared by their registry entries.

Each shipped controller's entry in :mod:`ej_drake.controllers.registry` names its
:class:`StorageFunction` (defined here, below the analysis layer that audits it):
``storage(built, context)`` gets the BuiltScenario and the root Context of its
diagram and returns S (J). The energy audit
(:func:`ej_drake.analysis.energy.audit_energy`) checks
S(t) - S(0) <= integral of y^T tau_ext along a simulation;
:mod:`ej_drake.analysis.storage` reads the storage functions from the registry.

Audit code, not part of the controller systems: a storage function reads the
built scenario (duck typed: ``built.controller``, ``built.controller_model``,
``built.plant``, ``built.source``, ``built.diagram``) at a root Context, including
the simulated plant's energy, where a controller itself only ever sees its
ports. Gains and model quantities come from the controller's public properties
(e.g. ``KepplerController.KP``, ``OttComplianceController.K_d``,
``GiustiController.kcb1``).

To give a controller a storage function: write ``def my_storage(built, context)
-> float`` and pass ``StorageFunction(my_storage, port=..., along_trajectory=...,
reference="Paper (eq)")`` as the ``storage`` of its registry entry
(:func:`ej_drake.controllers.registry.add_builder`), or call
:func:`ej_drake.analysis.storage.register_storage` for a registered controller, or
give the controller system a ``storage_function`` attribute holding one.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Optional

import numpy as np

from ej_drake.controllers.keppler_closed_loop import keppler_storage as _keppler_storage

__all__ = [
    "GIUSTI_STORAGE",
    "KEPPLER_STORAGE",
    "MOTOR_PD_STORAGE",
    "OTT_STORAGE",
    "StorageFunction",
    "giusti_r",
    "giusti_storage",
    "giusti_supply_rate",
    "keppler_storage",
    "link_acceleration_and_jerk",
    "motor_pd_storage",
    "ott_base_estimate",
    "ott_potential",
    "ott_storage",
]


@dataclasses.dataclass
class StorageFunction:
    """A controller's storage function and the supply it is passive for.

    ``storage(built, context) -> float`` evaluates S at the root ``context`` of
    the scenario diagram ``built`` (a BuiltScenario). ``port`` names the output
    of the supply rate y^T tau_ext (see :mod:`ej_drake.analysis.loop`).
    ``along_trajectory``: False audits at the final hold (a time-invariant
    storage); True audits along the scenario's own trajectory from its initial
    conditions (a tracking storage such as Keppler's S).
    """

    storage: Callable
    port: str = "link_velocity"
    along_trajectory: bool = False
    reference: str = ""
    #: None: the supply rate is y^T tau_ext for ``port``. Else
    #: ``supply_rate(built, context, tau, tau_dot, tau_ddot) -> float`` (W), with
    #: tau_ext and its first two time derivatives at ``context`` (e.g. Giusti's
    #: r^T (K J^-1 tau_ext + tau_ext_ddot)); integrated by the trapezoid rule.
    supply_rate: Optional[Callable] = None
    #: What the supply is, for the report.
    supply: str = ""


def _desired(built, context) -> np.ndarray:
    src_ctx = built.source.GetMyContextFromRoot(context)
    return np.asarray(built.source.GetOutputPort("desired").Eval(src_ctx), float)


def _measured(built, context):
    plant_ctx = built.plant.diagram.GetMyContextFromRoot(context)
    x = built.plant.diagram.GetOutputPort("measured_state").Eval(plant_ctx)
    return built.controller_model.split_measured(np.asarray(x, float))


# -- baseline motor PD -------------------------------------------------------------------
def motor_pd_storage(built, context) -> float:
    """Storage of the motor PD at a hold (controllers/baseline.py), exact for the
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
    q_d = _desired(built, context)[: lay.n_measured]
    if spec.gravity_compensation:
        g = np.asarray(gravity(model.tree, model.full_q(q_d)), float)[lay.measured]
    else:
        g = np.zeros_like(q_d)
    q, theta, _, _ = _measured(built, context)
    S = built.plant.energy(context)
    ie, ir = lay.elastic_in_measured, lay.rigid_in_measured
    if len(ie):
        phi_d = np.array([s.deflection(tau) for s, tau in zip(model.springs, g[ie])], float)
        theta_d = q_d[ie] + phi_d
        S += float(np.sum(0.5 * kp[ie] * (theta_d - theta) ** 2 - g[ie] * theta))
    if len(ir):
        S += float(np.sum(0.5 * kp[ir] * (q_d[ir] - q[ir]) ** 2 - g[ir] * q[ir]))
    return S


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
    """Ott's storage V for the flexible-base compliance controller (controllers/ott.py):

        V = E_plant - Q(x_b-bar(theta), theta)        (:func:`ott_potential`)

    dQ/dx_b = 0 is exactly the fixed point of Ott (8)-(9), and
    dQ/dtheta = g_m - J_m^T K_d e is the static part of Ott (10)-(12), so with
    the exact x_b-bar, dV/dt = tau_ext^T v - theta_dot^T D theta_dot - base
    damping <= tau_ext^T v. With k iteration steps x_b-bar is the controller's own
    (:func:`ott_base_estimate`), approximate, and the audit measures what that
    costs; the reference controller (x_b-bar = 0) has dQ/dtheta = tau_static exactly.
    """
    ctrl = built.controller
    theta, _, _, _ = _measured(built, context)
    f0 = ctrl.set_point + _desired(built, context)[: ctrl.task.n_task]
    x_b = ott_base_estimate(ctrl, theta, f0)
    return built.plant.energy(context) - ott_potential(ctrl, theta, f0, x_b)


# -- Keppler, Lakatos, Ott, Albu-Schaeffer (CDC 2016) ---------------------------------------
def keppler_storage(built, context) -> float:
    """Keppler's S = (27) + (28) (controllers/keppler.py), supply q~dot^T tau_ext (31):
    the one implementation in
    :func:`ej_drake.controllers.keppler_closed_loop.keppler_storage` (also used by
    the keppler.passivity claim), eta_dot along the plant.

    Keppler's Proposition 1 assumes the exact link acceleration and jerk in a_dot
    (18). The implemented controller computes them from the model with tau_ext = 0
    (footnote 6; tau_ext is not measured), so under an external torque the loop is
    (26) plus A^T B (a_dot_model - a_dot_true) and the audit measures how much
    energy that term injects; the audit-only ``known_external_torque`` variant
    (given tau_ext and its rate) satisfies (31) up to integration error."""
    return _keppler_storage(built, context)


# -- Giusti, Malzahn, Tsagarakis, Althoff (T-RO) -------------------------------------------
_GIUSTI_CACHE: dict = {}


def _scratch_context(built):
    entry = _GIUSTI_CACHE.get("scratch")
    if entry is None or entry[0] is not built.diagram:
        entry = (built.diagram, built.diagram.CreateDefaultContext())
        _GIUSTI_CACHE["scratch"] = entry
    return entry[1]


def _plant_qdd(built, context) -> np.ndarray:
    plant = built.plant.plant
    pc = plant.GetMyContextFromRoot(context)
    xd = plant.EvalTimeDerivatives(pc).CopyToVector()
    lay = built.plant.layout
    return xd[plant.num_positions() :][lay.v_start]


def link_acceleration_and_jerk(built, context, h: float = 1e-6):
    """(qdd, q3) of the simulated robot at the root ``context`` (continuous loop):
    qdd from Drake's MultibodyPlant (with tau_ext and everything the simulator
    applies), q3 its central difference along the whole loop's state derivative
    (x +- h x_dot at t +- h, on a scratch context). Robot joint order."""
    diagram = built.diagram
    x = context.get_continuous_state_vector().CopyToVector()
    xdot = diagram.EvalTimeDerivatives(context).CopyToVector()
    qdd = _plant_qdd(built, context)
    ctx = _scratch_context(built)
    t = context.get_time()
    out = []
    for sgn in (1.0, -1.0):
        ctx.SetTime(t + sgn * h)
        ctx.SetContinuousState(x + sgn * h * xdot)
        out.append(_plant_qdd(built, ctx))
    return qdd, (out[0] - out[1]) / (2.0 * h)


def giusti_r(built, context):
    """(r, M): Giusti's r (12) from the *true* link derivatives,
    r = e3 + K_CB3 e_dd + K_CB2 e_d + K_CB1 e (e = q - q_d, qdd and q3 of the
    simulated robot, :func:`link_acceleration_and_jerk`), and the simulated
    robot's link inertia matrix M(q) (incl. payload and reflected rigid-joint
    rotor inertia). Cached per (t, x)."""
    x = context.get_continuous_state_vector().CopyToVector()
    key = (id(built.diagram), context.get_time(), x.tobytes())
    hit = _GIUSTI_CACHE.get("r")
    if hit is not None and hit[0] == key:
        return hit[1]
    ctrl = built.controller
    lay = built.plant.layout
    q, _, qd, _ = _measured(built, context)
    des = _desired(built, context)
    n = lay.n_measured
    q_d, qd_d, qdd_d, q3_d = (des[k * n : (k + 1) * n] for k in range(4))
    qdd, q3 = link_acceleration_and_jerk(built, context)
    qdd, q3 = qdd[lay.measured], q3[lay.measured]
    e, e_d, e_dd, e3 = q - q_d, qd - qd_d, qdd - qdd_d, q3 - q3_d
    r = e3 + ctrl.kcb3 * e_dd + ctrl.kcb2 * e_d + ctrl.kcb1 * e
    plant = built.plant.plant
    M = plant.CalcMassMatrix(plant.GetMyContextFromRoot(context))
    M = M[np.ix_(lay.v_start, lay.v_start)][np.ix_(lay.measured, lay.measured)]
    _GIUSTI_CACHE["r"] = (key, (r, M))
    return r, M


def giusti_storage(built, context) -> float:
    """Giusti's storage V = 1/2 r^T M r (Sec. III-E, after (29)) with r from the
    true link derivatives (:func:`giusti_r`). Along the closed loop (23),
    M r_dot + C r + Lambda r = psi, V_dot = -r^T Lambda r + r^T psi (30); with
    an exact model and exact qdd, q3 (24) reduces to psi = d = K J^-1 tau_ext +
    tau_ext_ddot, the supply :func:`giusti_supply_rate`. On rigid joints K, J are
    the virtual joint's K_v, J_v (Giusti Sec. IV-A): the virtual motor is exact
    (no friction), the rigid joint sees the virtual spring torque. The paper
    proves (30) only as ultimate boundedness when psi != d (model error,
    estimated derivatives, friction feed-forward at the desired velocity, the
    model-based qdd, q3 that omit tau_ext, and for fwd-ID/PB (19) the feed-forward
    at the desired state); the audit measures what those terms inject."""
    r, M = giusti_r(built, context)
    return float(0.5 * r @ M @ r)


def giusti_supply_rate(built, context, tau, tau_dot, tau_ddot) -> float:
    """r^T d, d = K J^-1 tau_ext + tau_ext_ddot (Giusti (21)), K, J per joint
    (elastic: spring and rotor inertia; rigid: the virtual K_v, J_v)."""
    r, _ = giusti_r(built, context)
    ctrl = built.controller
    meas = built.plant.layout.measured
    d = ctrl.K / ctrl.J * np.asarray(tau)[meas] + np.asarray(tau_ddot)[meas]
    return float(r @ d)


# -- the registry entries' storage functions ---------------------------------------------
MOTOR_PD_STORAGE = StorageFunction(
    motor_pd_storage,
    port="link_velocity",
    along_trajectory=False,
    reference="plant energy + PD virtual springs + gravity feed-forward potential",
)
KEPPLER_STORAGE = StorageFunction(
    keppler_storage,
    port="tracking_error_velocity",
    along_trajectory=True,
    reference="Keppler S = (27) + (28), eta_dot along the plant",
    supply="q~dot^T tau_ext (Keppler (31))",
)
#: ID/PB and fwd-ID/PB (Giusti (17), (19)); ClassicalId and Pdfc have none.
GIUSTI_STORAGE = StorageFunction(
    giusti_storage,
    port="link_velocity",
    along_trajectory=True,
    reference="Giusti V = 1/2 r^T M r (30), r from the true qdd, q3",
    supply_rate=giusti_supply_rate,
    supply="r^T (K J^-1 tau_ext + tau_ext_ddot) (Giusti (21), (24) with psi = d)",
)
OTT_STORAGE = StorageFunction(
    ott_storage,
    port="link_velocity",
    along_trajectory=False,
    reference="Ott V = E_plant - Q(x_b-bar, theta), the controller's potential",
)
