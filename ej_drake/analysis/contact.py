"""Contact as the simulator sees it, for checking external-torque estimates.

* :func:`robot_contact_torque` (at a context) and :func:`contact_joint_torques`
  (at every sample of a logged plant state): the generalized contact torque on the
  robot's joints from Drake's own contact model (MultibodyPlant's
  ``generalized_contact_forces`` output of the robot's model instance: J^T F
  summed over the contacts). This is tau_ext of the link dynamics M qdd + C qd + g
  + D qd = tau_J + tau_ext during an impact, computed independently of the
  dynamics core and of any observer.
* :func:`distance_to`: how far a body is from touching anything (SceneGraph's
  signed distances), to sample finely only around a contact.
* :func:`first_contact`: the first sample with a nonzero contact torque.
* :func:`first_order_filter` and :func:`sampled_filter`: the continuous
  first-order low-pass K/(s + K) of a sampled signal (what a continuous momentum
  observer's residual is), and its exact discretization at a sampling period with
  the signal held at its interval means (what the sampled observer computes).
* :func:`detection_time`: the first sample where any joint's residual exceeds
  its threshold.
* :func:`logged_contact`, :func:`contact_episodes`, :func:`impact_settling` and
  :func:`settling_time`: whether the robot touches anything at each logged
  sample, the contact episodes, and how an impact settles (a run of a scenario
  with an ``environment``, e.g. the rope pendulum of Keppler's Fig. 5).

Samples are rows (N, n); times in s, torques in Nm.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

__all__ = [
    "contact_episodes",
    "contact_joint_torques",
    "detection_time",
    "distance_to",
    "first_contact",
    "first_order_filter",
    "impact_settling",
    "logged_contact",
    "robot_contact_torque",
    "sampled_filter",
    "settling_time",
]


def robot_contact_torque(built, context) -> np.ndarray:
    """The generalized contact torque on the robot's joints (n,, robot-local order)
    at the root ``context`` of a built scenario (MultibodyPlant's
    generalized_contact_forces output of the robot's model instance)."""
    plant, lay = built.plant.plant, built.plant.layout
    pc = plant.GetMyContextFromRoot(context)
    full = np.zeros(plant.num_velocities())
    port = plant.get_generalized_contact_forces_output_port(built.plant.instance)
    plant.SetVelocitiesInArray(built.plant.instance, port.Eval(pc), full)
    return full[lay.v_start]


def distance_to(built, context, body, max_distance: float) -> float:
    """The smallest signed distance (m) between ``body``'s collision geometries and any
    other collision geometry at the root ``context``, or inf when none is closer
    than ``max_distance``."""
    plant = built.plant.plant
    pc = plant.GetMyContextFromRoot(context)
    mine = set(plant.GetCollisionGeometriesForBody(body))
    query = plant.get_geometry_query_input_port().Eval(pc)
    d = [
        p.distance
        for p in query.ComputeSignedDistancePairwiseClosestPoints(max_distance)
        if (p.id_A in mine) != (p.id_B in mine)
    ]
    return float(min(d)) if d else float("inf")


def contact_joint_torques(built, context, logger: str = "state"):
    """(t, tau_c): sample times (N,) of the plant-state logger ``logger`` of a
    simulated built scenario (root ``context``) and :func:`robot_contact_torque` at
    each sample (N, n)."""
    plant = built.plant.plant
    t, X = built.log_data(logger, context)
    # A diagram context: contact needs SceneGraph's query port.
    root = built.diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(root)
    out = np.empty((X.shape[0], built.plant.layout.n))
    for k in range(X.shape[0]):
        plant.SetPositionsAndVelocities(pc, built.plant.multibody_state(X[k]))
        out[k] = robot_contact_torque(built, root)
    return t, out


def first_contact(t, tau_c) -> Optional[float]:
    """The first sample time with a nonzero contact torque on any joint, or None."""
    hit = np.nonzero(np.any(np.asarray(tau_c) != 0.0, axis=1))[0]
    return float(t[hit[0]]) if hit.size else None


def first_order_filter(t, u, K):
    """y with y_dot = K (u - y), y(t_0) = 0, for u (N, n) sampled at t (N,), linear
    between samples (each step exact for the trapezoid mean of u); K (n,) or scalar."""
    t = np.asarray(t, float)
    u = np.asarray(u, float)
    K = np.broadcast_to(np.asarray(K, float), u.shape[1:])
    y = np.zeros_like(u)
    for k in range(1, len(t)):
        a = np.exp(-K * (t[k] - t[k - 1]))
        y[k] = a * y[k - 1] + (1.0 - a) * 0.5 * (u[k] + u[k - 1])
    return y


def sampled_filter(t, u, K, period):
    """The sampled first-order filter: (t_k, y_k) at the multiples of ``period`` in
    t, y_k+1 = e^(-K T) y_k + (1 - e^(-K T)) mean(u over [t_k, t_k+1]), y = 0 at the
    first sample; the means by the trapezoid rule over the samples of u between."""
    t = np.asarray(t, float)
    u = np.asarray(u, float)
    K = np.broadcast_to(np.asarray(K, float), u.shape[1:])
    ticks = np.nonzero(np.abs(t / period - np.round(t / period)) < 1e-6)[0]
    # Cumulative trapezoid integral of u, then interval means between ticks.
    steps = 0.5 * (u[1:] + u[:-1]) * np.diff(t)[:, None]
    integral = np.vstack([np.zeros((1, u.shape[1])), np.cumsum(steps, axis=0)])
    y = np.zeros((len(ticks), u.shape[1]))
    for j in range(1, len(ticks)):
        i0, i1 = ticks[j - 1], ticks[j]
        T = t[i1] - t[i0]
        mean = (integral[i1] - integral[i0]) / T
        a = np.exp(-K * T)
        y[j] = a * y[j - 1] + (1.0 - a) * mean
    return t[ticks], y


def detection_time(t, r, threshold) -> Optional[float]:
    """The first sample time where abs(r_j) > threshold_j for some joint j, or None."""
    over = np.any(np.abs(np.asarray(r)) > np.asarray(threshold, float), axis=1)
    hit = np.nonzero(over)[0]
    return float(t[hit[0]]) if hit.size else None


def logged_contact(built, context) -> np.ndarray:
    """(N,) bool: whether Drake's contact results of the run's plant have any point
    pair at each logged sample of the run ended at root ``context``."""
    mbp = built.plant.plant
    pc = mbp.GetMyMutableContextFromRoot(built.diagram.CreateDefaultContext())
    full = built.log_data("state", context)[1]
    contact = np.zeros(len(full), bool)
    port = mbp.get_contact_results_output_port()
    for k in range(len(full)):
        mbp.SetPositionsAndVelocities(pc, built.plant.multibody_state(full[k]))
        contact[k] = port.Eval(pc).num_point_pair_contacts() > 0
    return contact


def contact_episodes(t, contact) -> list:
    """[(t_start, t_end)] of the runs of logged samples with a contact."""
    eps, start = [], None
    for k, c in enumerate(contact):
        if c and start is None:
            start = t[k]
        if not c and start is not None:
            eps.append((float(start), float(t[k - 1])))
            start = None
    if start is not None:
        eps.append((float(start), float(t[-1])))
    return eps


def impact_settling(log, episodes, band_deg: float = 1.0):
    """(settling time s, impact time s, peak link error after the impact deg) of an
    impact run: the time from the first contact to the last sample with any link
    error outside +-band_deg before the next contact (or the end of the log); inf
    if still outside then. (nan, nan, nan) without contact."""
    if not episodes:
        return float("nan"), float("nan"), float("nan")
    t_imp = episodes[0][0]
    t_next = episodes[1][0] if len(episodes) > 1 else None
    win = log.t >= t_imp
    peak = float(np.degrees(np.abs(log.error[win])).max())
    return settling_time(log, t_imp, t_next, band_deg), float(t_imp), peak


def settling_time(log, t_imp, t_end=None, band_deg: float = 1.0) -> float:
    """Time after t_imp of the last sample outside the band before t_end (the next
    impact or the end of the log); inf if still outside at t_end."""
    t_end = log.t[-1] if t_end is None else t_end
    err = np.degrees(np.abs(log.error)).max(axis=1)
    window = (log.t >= t_imp) & (log.t <= t_end)
    outside = window & (err > band_deg)
    if not np.any(outside):
        return 0.0
    last = log.t[outside][-1]
    if last >= log.t[window][-1] - 1e-9:
        return float("inf")
    return float(last - t_imp)
