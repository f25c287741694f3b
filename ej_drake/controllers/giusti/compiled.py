"""Compiled (numba) float path of Giusti's control laws: one call per control step.

Same equations as the generic path of :mod:`ej_drake.controllers.giusti` (see its
docstring for Giusti (8), (12), (18), (19) and PDFC), fused into one kernel that
calls the dynamics core's compiled EJNEA and NE*_0 directly, so a control step
allocates nothing and crosses the Python/numba boundary once. The two paths are
tested against each other (tests/test_giusti.py). The friction compensation is the
compiled twin of :func:`ej_drake.springs.motor_side.smoothed_friction`.

Arguments (all float64 unless noted):

* ``law``: 0 classical ID, 1 ID/PB, 2 fwd-ID/PB, 3 PDFC; ``fric``: friction
  compensation at 0 measured velocity, 1 desired velocity, 2 none.
* ``x``: measured_state [q_m; theta; v_m; theta_dot]; ``v``: the velocity the law
  feeds back (n; :func:`fed_back_velocity`); ``d``: desired (5 n);
  ``est``: [qdd; q3] (2 n; unused by PDFC); ``xv``: virtual motor state
  [theta_v; theta_v_dot] (2 n_r; n_r = 0 for PDFC).
* ``P`` (10, n): rows K, J, J/K, K_CB1, K_CB2, K_CB3, Lambda, extra pole p,
  viscous, Coulomb friction; ``lam_scale``: the Lambda schedule's factor;
  ``wc``: Coulomb velocity scale; ``kv``: virtual stiffness.
* ``ie``, ``ir`` (int64): elastic and rigid joints among the measured ones.
* ``S`` (8, n), ``R`` (3, n): scratch; ``out`` (n + n_r): [u; u_v].
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ej_drake.dynamics import forward_numba as _fnb
from ej_drake.dynamics import rnea_numba as _nb
from ej_drake.dynamics.tree import tree_views
from ej_drake.springs.motor_side import smoothed_friction_nb


@njit(cache=True)
def giusti_law(
    law, fric, idata, fd, g, work, sw, x, v, d, est, xv, P, lam_scale, wc, kv, ie, ir, S, R, out
):
    n = d.shape[0] // 5
    ne = ie.shape[0]
    nr = xv.shape[0] // 2
    q = x[:n]
    v_link = x[n + ne : 2 * n + ne]
    q_d = d[:n]
    qd_d = d[n : 2 * n]
    qdd_d = d[2 * n : 3 * n]
    q3_d = d[3 * n : 4 * n]
    q4_d = d[4 * n : 5 * n]
    f = S[0]
    for j in range(n):
        w = v_link[j] if fric == 0 else qd_d[j]
        f[j] = w
    if fric == 0:
        for k in range(ne):
            f[ie[k]] = x[2 * n + ne + k]  # motor velocity on elastic joints
    for j in range(n):
        if fric == 2:
            f[j] = 0.0
        else:
            w = f[j]
            f[j] = smoothed_friction_nb(w, P[8, j], P[9, j], wc)
    if law == 3:
        for j in range(n):
            e = q[j] - q_d[j]
            e_d = v[j] - qd_d[j]
            out[j] = -P[2, j] * P[6, j] * lam_scale * (P[4, j] * e_d + P[3, j] * e) + f[j]
        return
    qdd = est[:n]
    q3 = est[n : 2 * n]
    a = S[1]  # y (ID) or q_a4
    r = S[2]
    zero = S[3]
    for j in range(n):
        zero[j] = 0.0
        e = q[j] - q_d[j]
        e_d = v[j] - qd_d[j]
        e_dd = qdd[j] - qdd_d[j]
        e3 = q3[j] - q3_d[j]
        k1, k2, k3 = P[3, j], P[4, j], P[5, j]
        if law == 0:
            p = P[7, j]
            a[j] = q4_d[j] - (k3 + p) * e3 - (k2 + p * k3) * e_dd - (k1 + p * k2) * e_d - p * k1 * e
        else:
            a[j] = -q4_d[j] + k3 * e3 + k2 * e_dd + k1 * e_d
            r[j] = q3[j] + (-q3_d[j] + k3 * e_dd + k2 * e_d + k1 * e)
    ul = S[4]
    if law == 0:
        _nb.ejnea(idata, fd, g, work, sw, q, v, qdd, q3, a, True, True, R)
        for j in range(n):
            ul[j] = P[2, j] * R[2, j] + P[1, j] * qdd[j] + R[0, j]
    else:
        if law == 1:
            _nb.ejnea(idata, fd, g, work, sw, q, v, qdd, q3, zero, True, True, R)
            for j in range(n):
                ul[j] = P[2, j] * R[2, j] + P[1, j] * qdd[j] + R[0, j]
        else:
            _nb.ejnea(idata, fd, g, work, sw, q_d, qd_d, qdd_d, q3_d, zero, True, True, R)
            for j in range(n):
                ul[j] = P[2, j] * R[2, j] + P[1, j] * qdd_d[j] + R[0, j]
        _nb.nestar0(idata, fd, g, work, sw, q, v, r, a, False, False, R)
        for j in range(n):
            ul[j] -= P[2, j] * (R[0, j] + P[6, j] * lam_scale * r[j])
    for j in range(n):
        out[j] = ul[j] + f[j]
    for k in range(nr):
        j = ir[k]
        # Rigid joints: the virtual spring torque (+ friction) is applied; the law
        # drives the virtual motor.
        out[j] = kv * (xv[k] - q[j]) + f[j]
        out[n + k] = ul[j]


@njit(cache=True)
def lambda_scale_nb(times, scales, t):
    """The factor of the Lambda schedule (Giusti Fig. 6) at time t (s): scales[k]
    for the k times <= t (right-continuous; ``scales`` = [1; lam_scales], one longer
    than the increasing ``times``)."""
    return scales[np.searchsorted(times, t, side="right")]


@njit(cache=True)
def virtual_motor_step(xv, u_v, q_r, c, s_over_w, w_s, kv, out):
    """Exact step of J_v th'' + K_v (th - q_r) = u_v over one period with u_v, q_r
    held: about th_eq = q_r + u_v / K_v the motor rotates in phase space by wT
    (c = cos wT, s_over_w = sin(wT) / w, w_s = w sin wT, w^2 = K_v / J_v)."""
    nr = xv.shape[0] // 2
    for k in range(nr):
        th_eq = q_r[k] + u_v[k] / kv
        dlt = xv[k] - th_eq
        dv = xv[nr + k]
        out[k] = th_eq + c * dlt + s_over_w * dv
        out[nr + k] = -w_s * dlt + c * dv


@njit(cache=True)
def model_derivatives(idata, fd, g, work, sw, xm, ic, mm, lm, tauc, x, xv, K, ie, ir, TAU, out):
    """Giusti (15)-(16) into ``out`` (2, n) = [qdd; q3], with tau = K (theta - q),
    tau_dot = K (theta_dot - qd): measured motors on the elastic joints, the
    virtual motors ``xv`` on the rigid ones (tau = 0 there when xv is empty).
    ``TAU`` (2, n) is scratch."""
    n = K.shape[0]
    ne = ie.shape[0]
    nr = xv.shape[0] // 2
    q = x[:n]
    v = x[n + ne : 2 * n + ne]
    for j in range(n):
        TAU[0, j] = 0.0
        TAU[1, j] = 0.0
    for k in range(ne):
        j = ie[k]
        TAU[0, j] = K[j] * (x[n + k] - q[j])
        TAU[1, j] = K[j] * (x[2 * n + ne + k] - v[j])
    for k in range(nr):
        j = ir[k]
        TAU[0, j] = K[j] * (xv[k] - q[j])
        TAU[1, j] = K[j] * (xv[nr + k] - v[j])
    _fnb.forward_series(idata, fd, g, work, sw, xm, ic, mm, lm, tauc, q, v, TAU, True, True, out)


@njit(cache=True)
def merge_virtual_rows(est, model, ir, out):
    """``out`` = the estimate [qdd; q3] (2 n) with the rigid joints' rows from
    ``model`` (2, n)."""
    n = model.shape[1]
    for j in range(2 * n):
        out[j] = est[j]
    for k in range(ir.shape[0]):
        j = ir[k]
        out[j] = model[0, j]
        out[n + j] = model[1, j]


@njit(cache=True)
def fed_back_velocity(x, ie, motor, out):
    """The velocity the law feeds back (n,): the link velocity v_m, with the motor
    velocity theta_dot on the elastic joints when ``motor`` (Giusti Sec. IV-C)."""
    n = out.shape[0]
    ne = ie.shape[0]
    for j in range(n):
        out[j] = x[n + ne + j]
    if motor:
        for k in range(ne):
            out[ie[k]] = x[2 * n + ne + k]


@njit(cache=True)
def block_derivatives(
    idata,
    fd,
    g,
    work,
    sw,
    xm,
    ic,
    mm,
    muu,
    luu,
    rhs,
    tauc,
    q,
    v,
    est,
    xv,
    kv,
    ie,
    ir,
    KN,
    TU,
    Q2,
    out,
):
    """[qdd; q3] (2 n) into ``out``: the elastic rows from the estimate ``est``, the
    rigid rows from their own rows of the model with the virtual spring torques
    tau_v = K_v (theta_v - q_r), tau_v_dot = K_v (theta_v_dot - qd_r) (De Luca's
    block partition; :func:`ej_drake.dynamics.forward_numba.forward_series_partitioned`).
    Scratch: KN (2, n_e), TU (2, n_r), Q2 (2, n), muu, luu (n_r, n_r), rhs (n_r,)."""
    n = q.shape[0]
    ne = ie.shape[0]
    nr = ir.shape[0]
    for k in range(ne):
        KN[0, k] = est[ie[k]]
        KN[1, k] = est[n + ie[k]]
    for k in range(nr):
        j = ir[k]
        TU[0, k] = kv * (xv[k] - q[j])
        TU[1, k] = kv * (xv[nr + k] - v[j])
    _fnb.forward_series_partitioned(
        idata,
        fd,
        g,
        work,
        sw,
        xm,
        ic,
        mm,
        muu,
        luu,
        rhs,
        tauc,
        q,
        v,
        ie,
        KN,
        ir,
        TU,
        True,
        True,
        Q2,
    )
    for j in range(n):
        out[j] = Q2[0, j]
        out[n + j] = Q2[1, j]


def scratch_size(n, ne, nr):
    """Length of the flat float scratch of :func:`giusti_step`."""
    return 18 * n + 2 * ne + 3 * nr + 2 * nr * nr


def pack(codes, ie, ir, P, step, wc, kv):
    """(C, F) for :func:`giusti_step`: C (int64) = [law, friction, derivative source,
    motor velocity fed back, sampled virtual motors, n_e, elastic..., rigid...], F =
    [P (10 n, row-major), step (3), w_c, K_v, scratch]. Two arguments instead of
    eight: numba's dispatch costs about 60 ns per argument, per control step."""
    n = P.shape[1]
    C = np.concatenate([np.asarray(codes, np.int64), [len(ie)], ie, ir]).astype(np.int64)
    F = np.concatenate(
        [
            np.ascontiguousarray(P).reshape(-1),
            np.asarray(step, float),
            [wc, kv],
            np.zeros(scratch_size(n, len(ie), len(ir))),
        ]
    )
    return C, F


@njit(cache=True)
def giusti_step(C, idata, fbuf, flayout, x, d, est, xv, lam_scale, F, out, u_out, xv_out):
    """One control step (floats), every part in one call: the fed-back velocity,
    [qdd; q3] from their source, the law (:func:`giusti_law`) and, for sampled
    virtual motors, their next state (:func:`virtual_motor_step`).

    ``C``, ``F`` from :func:`pack`; the tree as ``idata``, ``fbuf``, ``flayout``
    (:func:`ej_drake.dynamics.tree.tree_views`). Derivative sources: 0 model (15)-(16), 1 the
    port, 2 the port with the rigid rows from (15)-(16), 3 the port with the rigid
    rows from the block partition. ``step`` = (cos wT, sin(wT) / w, w sin wT) of the
    sampled virtual motors. ``out`` (n + n_r): [u; u_v]; ``u_out`` (n) gets u too and,
    for sampled virtual motors, ``xv_out`` (2 n_r) their next state (``xv_out`` may
    be ``xv`` itself: the step reads each motor's state before writing it), so that
    a sampled controller writes straight into its discrete state."""
    law, fric, deriv, motor, discrete, ne = C[0], C[1], C[2], C[3], C[4], C[5]
    fd, g, work, sw, xm, ic, mm, lm, tauc = tree_views(fbuf, flayout)
    n = d.shape[0] // 5
    nr_all = C.shape[0] - 6 - ne
    ie = C[6 : 6 + ne]
    ir = C[6 + ne :]
    P = F[: 10 * n].reshape(10, n)
    step = F[10 * n : 10 * n + 3]
    wc = F[10 * n + 3]
    kv = F[10 * n + 4]
    W = F[10 * n + 5 :]
    o = 0
    S = W[o : o + 8 * n].reshape(8, n)
    o += 8 * n
    R = W[o : o + 3 * n].reshape(3, n)
    o += 3 * n
    Q2 = W[o : o + 2 * n].reshape(2, n)
    o += 2 * n
    TAU = W[o : o + 2 * n].reshape(2, n)
    o += 2 * n
    KN = W[o : o + 2 * ne].reshape(2, ne)
    o += 2 * ne
    TU = W[o : o + 2 * nr_all].reshape(2, nr_all)
    o += 2 * nr_all
    muu = W[o : o + nr_all * nr_all].reshape(nr_all, nr_all)
    o += nr_all * nr_all
    luu = W[o : o + nr_all * nr_all].reshape(nr_all, nr_all)
    o += nr_all * nr_all
    rhs = W[o : o + nr_all]
    o += nr_all
    vel = W[o : o + n]
    o += n
    ebuf = W[o : o + 2 * n]
    fed_back_velocity(x, ie, motor == 1, vel)
    if law != 3:
        if deriv == 0:
            model_derivatives(
                idata, fd, g, work, sw, xm, ic, mm, lm, tauc, x, xv, P[0], ie, ir, TAU, Q2
            )
            for j in range(n):
                ebuf[j] = Q2[0, j]
                ebuf[n + j] = Q2[1, j]
            est = ebuf
        elif deriv == 2:
            model_derivatives(
                idata, fd, g, work, sw, xm, ic, mm, lm, tauc, x, xv, P[0], ie, ir, TAU, Q2
            )
            merge_virtual_rows(est, Q2, ir, ebuf)
            est = ebuf
        elif deriv == 3:
            block_derivatives(
                idata,
                fd,
                g,
                work,
                sw,
                xm,
                ic,
                mm,
                muu,
                luu,
                rhs,
                tauc,
                x[:n],
                vel,
                est,
                xv,
                kv,
                ie,
                ir,
                KN,
                TU,
                Q2,
                ebuf,
            )
            est = ebuf
    giusti_law(
        law,
        fric,
        idata,
        fd,
        g,
        work,
        sw,
        x,
        vel,
        d,
        est,
        xv,
        P,
        lam_scale,
        wc,
        kv,
        ie,
        ir,
        S,
        R,
        out,
    )
    for j in range(n):
        u_out[j] = out[j]
    nr = xv.shape[0] // 2
    if discrete == 1 and nr > 0:
        q_r = rhs  # scratch of length n_r (the block solve is done)
        for k in range(nr):
            q_r[k] = x[ir[k]]
        virtual_motor_step(xv, out[n : n + nr], q_r, step[0], step[1], step[2], kv, xv_out)
