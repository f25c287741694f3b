"""The compiled control periods of the fused stack (numba): one call per sample.

Each kernel is what the modular diagram does at a sample t_k, in its order, made
of the compiled pieces that the modular systems run themselves (no formula is
written here):

1. the measurement y = measured_state + diag(stds) w_k (the noise's MatrixGain and
   Adder; w_k the unit sample held at t_k, :class:`ej_drake.estimation.noise.NoiseSamples`);
2. desired(t_k) (:func:`ej_drake.trajectories.compiled.desired_nb`, bit for bit the
   TrajectorySource's);
3. the kinematic Kalman filter's estimate C z_k and its update z_{k+1} = A z_k + B y
   (:func:`ej_drake.estimation.kalman_numba.linear_step_nb`);
4. the law on (y, desired, estimate): the motor PD's
   :func:`~ej_drake.controllers.baseline.compiled.motor_pd_step`, Giusti's
   :func:`~ej_drake.controllers.giusti.compiled.giusti_step` (with the Lambda
   schedule's :func:`~ej_drake.controllers.giusti.compiled.lambda_scale_nb` and the
   virtual motors' step), Keppler's :func:`~ej_drake.controllers.keppler.compiled.keppler_kernel`
   (tau_ext = 0: no observer);
5. the Saturation at the torque limits, u = min(max(u, -limit), limit);
6. the desired signal the run logger records next (desired at ``t_out``).

Arguments of every kernel: ``t``, ``t_out`` (s); ``x`` the plant's
measured_state; ``noise`` the unit sample (empty: no noise); ``u_out`` (n_m, Nm),
``d_out`` (5 n_m) outputs; ``s_in`` / ``s_out`` the stack's internal state [z (the
filter's, nz); the law's own (Giusti's virtual motors)] now and after the sample
(``s_out`` may be ``s_in``); ``FB``, ``IB``: every constant and scratch array in
two buffers (:func:`pack`: numba's dispatch costs about 0.1 us per array argument
per call). Their items, by slot: the stds of the noise, the torque limits
``lim`` (n_m; inf: none), the scratch W (:func:`scratch_size`), the desired
signal's breaks, coefficients and exponents, the filter's six tables, the sizes
``[S, n, D, nz]`` (:data:`COMMON` slots), then the law's own (the kernels'
docstrings).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ej_drake.controllers.baseline.compiled import motor_pd_step
from ej_drake.controllers.giusti.compiled import giusti_step, lambda_scale_nb
from ej_drake.controllers.keppler.compiled import keppler_kernel
from ej_drake.estimation.kalman_numba import linear_step_nb
from ej_drake.estimation.momentum_observer_numba import observer_terms, sampled_residual
from ej_drake.plant.compiled_kernel import batch_steps
from ej_drake.trajectories.compiled import desired_nb

#: Slots of the items every kernel shares (module docstring); the law's start here.
COMMON = 13


def scratch_size(n_x: int, n_m: int, nz: int) -> int:
    """Length of the kernels' scratch W: y (n_x), desired now (5 n_m), estimate
    (2 n_m), the filter's next state (nz)."""
    return n_x + 7 * n_m + nz


def pack(items):
    """(FB, IB) of a list of arrays: float arrays flattened into FB, integer and
    boolean ones into IB after a header of (offset, length) per item, in order
    (read back by :func:`fp` and :func:`ip`)."""
    arrays = [np.ascontiguousarray(a).reshape(-1) for a in items]
    is_float = [a.dtype.kind == "f" for a in arrays]
    head = np.zeros(2 * len(arrays), np.int64)
    fo, io = 0, head.size
    for k, (a, f) in enumerate(zip(arrays, is_float)):
        head[2 * k], head[2 * k + 1] = (fo if f else io), a.size
        fo, io = (fo + a.size, io) if f else (fo, io + a.size)
    FB = np.concatenate([np.zeros(0)] + [a.astype(float) for a, f in zip(arrays, is_float) if f])
    ints = [a.astype(np.int64) for a, f in zip(arrays, is_float) if not f]
    return FB, np.concatenate([head] + ints)


def common_items(stds, lim, W, traj, kal, nz):
    """The shared items in slot order (module docstring)."""
    breaks, coeffs, E = traj
    ab_ptr, ab_col, ab_val, c_ptr, c_col, c_val = kal
    dims = np.array([*coeffs.shape, nz], np.int64)
    return [stds, lim, W, breaks, coeffs, E, ab_val, c_val, dims, ab_ptr, ab_col, c_ptr, c_col]


@njit(cache=True)
def fp(FB, IB, k):
    """Float item k (a view of FB)."""
    o = IB[2 * k]
    return FB[o : o + IB[2 * k + 1]]


@njit(cache=True)
def ip(IB, k):
    """Integer item k (a view of IB)."""
    o = IB[2 * k]
    return IB[o : o + IB[2 * k + 1]]


@njit(cache=True)
def sense_nb(t, x, noise, FB, IB, s_in):
    """Steps 1-3 of the module docstring: (y, desired(t), estimate, z_next) as views
    of the scratch W."""
    dims = ip(IB, 8)
    nz = dims[3]
    stds = fp(FB, IB, 0)
    W = fp(FB, IB, 2)
    n_x = x.shape[0]
    n5 = (W.shape[0] - n_x - nz) * 5 // 7
    y = W[:n_x]
    d = W[n_x : n_x + n5]
    est = W[n_x + n5 : n_x + n5 + 2 * n5 // 5]
    z_next = W[n_x + n5 + 2 * n5 // 5 :]
    if noise.shape[0]:
        for i in range(n_x):
            y[i] = stds[i] * noise[i] + x[i]
    else:
        for i in range(n_x):
            y[i] = x[i]
    coeffs = fp(FB, IB, 4).reshape(dims[0], dims[1], dims[2])
    desired_nb(fp(FB, IB, 3), coeffs, fp(FB, IB, 5), t, d)
    if nz:
        ab_val, c_val = fp(FB, IB, 6), fp(FB, IB, 7)
        ab_ptr, ab_col, c_ptr, c_col = ip(IB, 9), ip(IB, 10), ip(IB, 11), ip(IB, 12)
        linear_step_nb(ab_ptr, ab_col, ab_val, c_ptr, c_col, c_val, s_in[:nz], y, est, z_next)
    else:
        est[:] = 0.0
    return y, d, est, z_next


@njit(cache=True)
def finish_nb(t, t_out, d, z_next, FB, IB, u_out, d_out, s_out):
    """Steps 5-6: saturate ``u_out`` in place, desired at ``t_out`` (``d`` when it is
    t) into ``d_out``, the filter's next state into ``s_out``."""
    lim = fp(FB, IB, 1)
    for j in range(u_out.shape[0]):
        u_out[j] = min(max(u_out[j], -lim[j]), lim[j])
    if t_out == t:
        d_out[:] = d
    else:
        dims = ip(IB, 8)
        coeffs = fp(FB, IB, 4).reshape(dims[0], dims[1], dims[2])
        desired_nb(fp(FB, IB, 3), coeffs, fp(FB, IB, 5), t_out, d_out)
    for i in range(z_next.shape[0]):
        s_out[i] = z_next[i]


def motor_pd_items(args):
    """The motor PD's items (after :data:`COMMON`) from MotorPdController.compiled_args
    (idata, fbuf, flayout, measured, kp, kd, ie, k1, k3, gravity, W)."""
    idata, fbuf, flayout, measured, kp, kd, ie, k1, k3, gravity, W = args
    return [fbuf, kp, kd, k1, k3, W, idata, flayout, measured, ie, np.array([int(gravity)])]


@njit(cache=True)
def motor_pd_fused(t, t_out, x, noise, u_out, d_out, s_in, s_out, FB, IB):
    """One sample of the motor PD's stack (items: :func:`motor_pd_items`)."""
    y, d, est, z_next = sense_nb(t, x, noise, FB, IB, s_in)
    c = COMMON
    fbuf, kp, kd = fp(FB, IB, c), fp(FB, IB, c + 1), fp(FB, IB, c + 2)
    k1, k3, W = fp(FB, IB, c + 3), fp(FB, IB, c + 4), fp(FB, IB, c + 5)
    idata = ip(IB, c + 6)
    idata = idata.reshape(idata.shape[0] // 2, 2)
    flayout, measured, ie, flags = ip(IB, c + 7), ip(IB, c + 8), ip(IB, c + 9), ip(IB, c + 10)
    motor_pd_step(y, d, idata, fbuf, flayout, measured, kp, kd, ie, k1, k3, flags[0] == 1, W, u_out)
    finish_nb(t, t_out, d, z_next, FB, IB, u_out, d_out, s_out)


def giusti_items(c):
    """Giusti's items (after :data:`COMMON`) from GiustiController.compiled_step()."""
    idata, fbuf, flayout = c["tree"]
    return [c["lam_times"], c["lam_scales"], c["F"], c["out"], fbuf, c["C"], idata, flayout]


@njit(cache=True)
def giusti_fused(t, t_out, x, noise, u_out, d_out, s_in, s_out, FB, IB):
    """One sample of a Giusti law's stack (items: :func:`giusti_items`); the virtual
    motors are s[nz:]."""
    y, d, est, z_next = sense_nb(t, x, noise, FB, IB, s_in)
    c = COMMON
    lam_t, lam_s, F = fp(FB, IB, c), fp(FB, IB, c + 1), fp(FB, IB, c + 2)
    out, fbuf = fp(FB, IB, c + 3), fp(FB, IB, c + 4)
    C = ip(IB, c + 5)
    idata = ip(IB, c + 6)
    idata = idata.reshape(idata.shape[0] // 2, 2)
    flayout = ip(IB, c + 7)
    nz = ip(IB, 8)[3]
    scale = lambda_scale_nb(lam_t, lam_s, t)
    giusti_step(C, idata, fbuf, flayout, y, d, est, s_in[nz:], scale, F, out, u_out, s_out[nz:])
    finish_nb(t, t_out, d, z_next, FB, IB, u_out, d_out, s_out)


@njit(cache=True)
def keppler_law(k, y, d, te, u_out, eta, etad):
    """keppler_kernel's status on measurement y, desired d and tau_ext te (2 n), with
    ``k`` = FastKeppler.kernel_args()."""
    status, _ = keppler_kernel(
        k[0],
        k[1],
        k[2],
        k[3],
        k[4],
        k[5],
        k[6],
        k[7],
        k[8],
        k[9],
        k[10],
        k[11],
        k[12],
        k[13],
        k[14],
        k[15],
        k[16],
        k[17],
        k[18],
        k[19],
        k[20],
        k[21],
        k[22],
        k[23],
        k[24],
        k[25],
        y,
        d,
        te,
        u_out,
        eta,
        etad,
    )
    return status


@njit(cache=True)
def keppler_fused(t, t_out, x, noise, u_out, d_out, s_in, s_out, FB, IB, k, te, eta, etad):
    """One sample of Keppler's stack; ``k`` = FastKeppler.kernel_args(), ``te`` the
    zero tau_ext and its rate (2 n), ``eta``, ``etad`` scratch (n). Returns the
    kernel's status (0 ok; else the caller runs the law's generic path)."""
    y, d, est, z_next = sense_nb(t, x, noise, FB, IB, s_in)
    status = keppler_law(k, y, d, te, u_out, eta, etad)
    finish_nb(t, t_out, d, z_next, FB, IB, u_out, d_out, s_out)
    return status


@njit(cache=True)
def keppler_observer_fused(
    t, t_out, x, noise, u_out, d_out, s_in, s_out, FB, IB, k, te, eta, etad, o, r_out
):
    """One sample of Keppler's stack with the sampled momentum observer feeding
    tau_ext (footnote 6): at t_k the observer's residual r_k and its rate from the
    stored sample s[nz:] = [r; r_f; p; beta; t] (momentum_observer_numba's
    ``observer_terms`` and ``sampled_residual``, as MomentumObserver's update), the
    law with (r_k, rate_k), then the new sample. ``o`` = (idata, fdata, g, work, sw,
    k1, k3, d_s, K, Kf, rate_scale, P (2, n), zero (n), r_f (n)) scratch included;
    ``r_out`` (n) gets r_k (the logged estimate). ``s_out`` must not be ``s_in``."""
    y, d, est, z_next = sense_nb(t, x, noise, FB, IB, s_in)
    nz = ip(IB, 8)[3]
    n = eta.shape[0]
    S = s_in[nz:]
    P, zero, rf = o[11], o[12], o[13]
    # bool(): the run-time flag of the generic path's call, so that both share one
    # compiled observer_terms (a literal False compiled a second one, 1.3 s)
    flag = bool(False)  # noqa: UP018
    observer_terms(o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[7], y, zero, flag, P)
    dt = t - S[4 * n]
    p0, b0 = S[2 * n : 3 * n], S[3 * n : 4 * n]
    sampled_residual(S[:n], p0, b0, P, o[8], dt, r_out)
    sampled_residual(S[n : 2 * n], p0, b0, P, o[9], dt, rf)
    for i in range(n):
        te[i] = r_out[i]
        te[n + i] = o[10][i] * (rf[i] - r_out[i])
    status = keppler_law(k, y, d, te, u_out, eta, etad)
    finish_nb(t, t_out, d, z_next, FB, IB, u_out, d_out, s_out)
    N = s_out[nz:]
    for i in range(n):
        N[i] = r_out[i]
        N[n + i] = rf[i]
        N[2 * n + i] = P[0, i]
        N[3 * n + i] = P[1, i]
    N[4 * n] = t
    return status


# -- the stacks of a compiled batch in one call ---------------------------------------
#: The kernels :func:`batch_samples` calls, by the index it takes per copy.
BATCH_KERNELS = ("motor_pd", "giusti")


@njit(cache=True)
def batch_samples(t, out, kinds, parts, sel, so, meas, noise, no, FBs, IBs):
    """The closed-loop sample at ``t`` of K copies' stacks in one call: copy k's
    kernel (``kinds[k]``: 0 :func:`motor_pd_fused`, 1 :func:`giusti_fused`, the
    :data:`BATCH_KERNELS`) on its measured state ``meas[so[k]:so[k+1]]`` = ``out`` at
    the indices ``sel[so[k]:so[k+1]]``, with its unit noise sample
    ``noise[no[k]:no[k+1]]`` (empty: none) and its buffers ``FBs[k]``, ``IBs[k]``
    (typed lists), writing u and desired at t into ``out[a:a+n]``, ``out[a+n:b]`` and
    its internal state in place in ``out[b:c]`` ((a, b, c) = ``parts[k]``, n = (b -
    a) / 6): what each copy's ``FusedControlStack.closed_loop_step`` does alone, in
    the same order."""
    for k in range(kinds.shape[0]):
        a, b, c = parts[k, 0], parts[k, 1], parts[k, 2]
        n = (b - a) // 6
        x = meas[so[k] : so[k + 1]]
        for i in range(x.shape[0]):
            x[i] = out[sel[so[k] + i]]
        w = noise[no[k] : no[k + 1]]
        u, d, s = out[a : a + n], out[a + n : b], out[b:c]
        if kinds[k] == 0:
            motor_pd_fused(t, t, x, w, u, d, s, s, FBs[k], IBs[k])
        else:
            giusti_fused(t, t, x, w, u, d, s, s, FBs[k], IBs[k])


@njit(cache=True)
def closed_loop_block(
    k0, period, out, u_index, u, ext, h, substeps, scheme, xo, uo, eo,
    idatas, fbufs, flayouts, ips, fps, Ws,
    kinds, parts, sel, so, meas, noise, no, FBs, IBs, rows_o, row_size,
):  # fmt: skip
    """M = ``noise.shape[0]`` control periods of K closed loops in one call, from the
    state in ``out`` (the update's output, which holds the current state on entry):
    for each period j, every copy's plant advanced one control period with its held
    torque (:func:`ej_drake.plant.compiled_kernel.batch_steps`, the torques gathered
    from ``out[u_index]`` into ``u``), then every copy's stack sampled at t_j =
    (k0 + j + 1) ``period`` on its new state (:func:`batch_samples`, with the noise
    row ``noise[j]``), then copy k's row [z_k; tau_e_k; y_k] (``row_size[k]``
    entries from ``out[xo[k]]``) copied into its block of rows at ``out[rows_o[k] +
    j row_size[k]]``: the M updates of one period each, in their order."""
    m = noise.shape[0]
    for j in range(m):
        for i in range(u_index.shape[0]):
            u[i] = out[u_index[i]]
        batch_steps(
            out, u, ext, h, substeps, scheme, xo, uo, eo, idatas, fbufs, flayouts, ips, fps,
            Ws, out,
        )  # fmt: skip
        t = (k0 + j + 1) * period
        batch_samples(t, out, kinds, parts, sel, so, meas, noise[j], no, FBs, IBs)
        for k in range(kinds.shape[0]):
            r = row_size[k]
            dst = rows_o[k] + j * r
            for i in range(r):
                out[dst + i] = out[xo[k] + i]
