"""Compiled float path of MotorSide.CalcRatesAndForce (numba).

Used when every spring is a cubic polynomial psi = k1 phi + k3 phi^3 (linear,
cubic and FSJ-like springs, and scaled copies). It computes exactly what the
generic path in :mod:`ej_drake.plant.motor_side` computes; the tests compare
the two. The terms psi, tau_e = psi + d_s phi_dot and the friction are the
compiled twins of the functions the generic path calls
(:mod:`ej_drake.springs.polynomial`, :mod:`ej_drake.springs.motor_side`).
Parameters are packed into one int and one float array so that the
call from Python costs little.
"""

import numpy as np
from numba import njit

from ej_drake.springs.motor_side import smoothed_friction_nb, transmitted_torque_nb
from ej_drake.springs.polynomial import cubic_torque_nb


def pack(cfg, coefficients, passive_coefficients):
    """(iparams, fparams) for :func:`rates_and_force` from a MotorSideConfig."""
    el, rg, ps = cfg.elastic, cfg.rigid, cfg.passive
    ip = np.concatenate(
        [
            [cfg.n, len(el), len(rg), len(ps), cfg.nv_full, int(cfg.identity_embed)],
            el,
            cfg.elastic_in_measured,
            rg,
            cfg.rigid_in_measured,
            ps,
            cfg.v_index,
        ]
    ).astype(np.int64)
    k = np.array(coefficients, float).reshape(-1, 2)
    pk = np.array(passive_coefficients, float).reshape(-1, 2)
    fp = np.concatenate(
        [
            [cfg.w_c],
            k[:, 0],
            k[:, 1],
            cfg.B,
            cfg.fv_e,
            cfg.fc_e,
            cfg.fv_r,
            cfg.fc_r,
            pk[:, 0],
            pk[:, 1],
            cfg.d_p,
            cfg.d_s,
        ]
    ).astype(np.float64)
    return ip, fp


@njit(cache=True)
def rates_and_force(x, ext, out, ip, fp):
    """[theta_dot; theta_ddot; generalized force (nv)] into ``out`` (2 n_e + nv) from
    x = [q; v; theta; theta_dot; u] (MotorSide's state_and_torque) and ext (n)."""
    n, n_e, n_r, n_p, nv_full, identity = ip[0], ip[1], ip[2], ip[3], ip[4], ip[5]
    link = x[: 2 * n]
    motor = x[2 * n : 2 * n + 2 * n_e]
    u = x[2 * n + 2 * n_e :]
    o = 6
    el = ip[o : o + n_e]
    o += n_e
    el_m = ip[o : o + n_e]
    o += n_e
    rg = ip[o : o + n_r]
    o += n_r
    rg_m = ip[o : o + n_r]
    o += n_r
    ps = ip[o : o + n_p]
    o += n_p
    v_index = ip[o : o + n]
    w_c = fp[0]
    f = 1
    k1 = fp[f : f + n_e]
    f += n_e
    k3 = fp[f : f + n_e]
    f += n_e
    B = fp[f : f + n_e]
    f += n_e
    fv_e = fp[f : f + n_e]
    f += n_e
    fc_e = fp[f : f + n_e]
    f += n_e
    fv_r = fp[f : f + n_r]
    f += n_r
    fc_r = fp[f : f + n_r]
    f += n_r
    pk1 = fp[f : f + n_p]
    f += n_p
    pk3 = fp[f : f + n_p]
    f += n_p
    d_p = fp[f : f + n_p]
    f += n_p
    d_s = fp[f : f + n_e]

    tau = np.empty(n)
    for i in range(n):
        tau[i] = ext[i]
    for k in range(n_e):
        i = el[k]
        phi = motor[k] - link[i]
        w = motor[n_e + k]
        tau_e = transmitted_torque_nb(cubic_torque_nb(phi, k1[k], k3[k]), w - link[n + i], d_s[k])
        fr = smoothed_friction_nb(w, fv_e[k], fc_e[k], w_c)
        out[k] = w
        out[n_e + k] = (u[el_m[k]] - tau_e - fr) / B[k]
        tau[i] += tau_e
    for k in range(n_r):
        i = rg[k]
        w = link[n + i]
        tau[i] += u[rg_m[k]] - smoothed_friction_nb(w, fv_r[k], fc_r[k], w_c)
    for k in range(n_p):
        i = ps[k]
        x = link[i]
        tau[i] += -cubic_torque_nb(x, pk1[k], pk3[k]) - d_p[k] * link[n + i]
    base = 2 * n_e
    if identity == 1:
        for i in range(n):
            out[base + i] = tau[i]
    else:
        for j in range(nv_full):
            out[base + j] = 0.0
        for i in range(n):
            out[base + v_index[i]] = tau[i]
