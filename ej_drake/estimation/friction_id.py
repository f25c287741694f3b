"""Motor friction identification by least squares (Giusti Sec. IV-B).

For elastic joint i, over k samples of a closed-loop run::

    [beta_v, beta_c]^T = (Phi^T Phi)^-1 Phi^T b,   Phi = [theta_dot, sign(theta_dot)],
    b = u - tau_e - J theta_ddot

theta_ddot by central differences of the logged theta_dot (the plant state, so no
zero-phase filter is needed here). Samples with abs(theta_dot) < ``min_speed`` are
left out: the plant's Coulomb term is beta_c tanh(w / w_c), which equals
beta_c sign(w) only away from w = 0.
"""

import numpy as np


def identify_friction(t, theta_dot, u, tau_e, J, min_speed: float = 0.05):
    """(beta_v, beta_c) per joint from time series.

    Args: t (N,) s; theta_dot, u, tau_e (N, n_e) rad/s, Nm, Nm; J (n_e,) kg m^2.
    Returns: (beta_v (n_e,) Nms/rad, beta_c (n_e,) Nm).
    """
    t = np.asarray(t, float)
    w = np.asarray(theta_dot, float)
    acc = np.gradient(w, t, axis=0)
    bv, bc = [], []
    for i in range(w.shape[1]):
        keep = np.abs(w[:, i]) > min_speed
        keep[[0, -1]] = False
        if keep.sum() < 10:
            raise ValueError(f"joint {i}: only {keep.sum()} samples with |theta_dot| > {min_speed}")
        Phi = np.column_stack([w[keep, i], np.sign(w[keep, i])])
        b = u[keep, i] - tau_e[keep, i] - J[i] * acc[keep, i]
        sol, *_ = np.linalg.lstsq(Phi, b, rcond=None)
        bv.append(sol[0])
        bc.append(sol[1])
    return np.array(bv), np.array(bc)


def identify_from_log(log, model, min_speed: float = 0.05):
    """Friction of the elastic joints from a RunLog (``motor_torque`` as applied)."""
    ie = model.layout.elastic_in_measured
    return identify_friction(
        log.t,
        log.theta_dot,
        log.motor_torque[:, ie],
        log.spring_torque,
        model.motor_inertia,
        min_speed,
    )
