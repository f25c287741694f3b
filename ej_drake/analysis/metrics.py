"""Tracking metrics of a run (per joint, SI units)."""

from __future__ import annotations

import numpy as np


def tracking_metrics(log) -> dict:
    """Per measured joint: final and maximum abs(q - q_d) (rad), maximum abs(u) (Nm).

    ``log`` is a :class:`ej_drake.scenario.RunLog`.
    """
    names = [log.joint_names[i] for i in log.measured]
    e = np.abs(log.error)
    u = np.abs(log.motor_torque)
    return {
        "joints": names,
        "final_error": e[-1].tolist(),
        "max_error": e.max(axis=0).tolist(),
        "max_motor_torque": u.max(axis=0).tolist(),
        "max_error_norm": float(np.linalg.norm(log.error, axis=1).max()),
        "duration": float(log.t[-1] - log.t[0]),
        "wall_time": float(log.wall_time),
    }
