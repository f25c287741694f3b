"""Giusti's storage V = 1/2 r^T M r and its supply rate for the energy audit (see
:mod:`ej_drake.controllers.storage`)."""

from __future__ import annotations

import numpy as np

from ej_drake.controllers.storage import StorageFunction, desired_signal, measured_split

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
    q, _, qd, _ = measured_split(built, context)
    des = desired_signal(built, context)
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


#: ID/PB and fwd-ID/PB (Giusti (17), (19)); ClassicalId and Pdfc have none.
GIUSTI_STORAGE = StorageFunction(
    giusti_storage,
    port="link_velocity",
    along_trajectory=True,
    reference="Giusti V = 1/2 r^T M r (30), r from the true qdd, q3",
    supply_rate=giusti_supply_rate,
    supply="r^T (K J^-1 tau_ext + tau_ext_ddot) (Giusti (21), (24) with psi = d)",
)
