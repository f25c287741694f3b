"""Tracking metrics of a run (per joint, SI units)."""

from __future__ import annotations

import numpy as np


def tracking_metrics(log) -> dict:
    """Per measured joint: final and maximum abs(q - q_d) (rad), maximum abs(u) (Nm).

    ``log`` is a :class:`ej_drake.scenario.RunLog`; a long log is read block by
    block (:meth:`~ej_drake.scenario.RunLog.blocks`), never whole.
    """
    names = [log.joint_names[i] for i in log.measured]
    m = len(log.measured)
    e_max = u_max = final = None
    norm_max = -np.inf
    for _, b in log.blocks(("q", "desired", "motor_torque")):
        if not len(b["q"]):
            continue
        e = b["q"][:, log.measured] - b["desired"][:, :m]
        a = np.abs(e)
        u = np.abs(b["motor_torque"]).max(axis=0)
        e_max = a.max(axis=0) if e_max is None else np.maximum(e_max, a.max(axis=0))
        u_max = u if u_max is None else np.maximum(u_max, u)
        norm_max = float(np.max([norm_max, np.linalg.norm(e, axis=1).max()]))  # NaN stays
        final = a[-1]
    if final is None:
        raise ValueError("tracking_metrics: the log has no samples")
    return {
        "joints": names,
        "final_error": final.tolist(),
        "max_error": e_max.tolist(),
        "max_motor_torque": u_max.tolist(),
        "max_error_norm": norm_max,
        "duration": float(log.t[-1] - log.t[0]),
        "wall_time": float(log.wall_time),
    }
