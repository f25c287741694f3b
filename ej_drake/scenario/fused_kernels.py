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

Arguments shared by the kernels: ``t``, ``t_out`` (s); ``x`` the plant's
measured_state; ``noise`` the unit sample (empty: no noise) and ``stds``;
``u_out`` (n_m, Nm), ``d_out`` (5 n_m) outputs; ``s_in`` / ``s_out`` the stack's
internal state [z (the filter's, nz); the law's own (Giusti's virtual motors)] now
and after the sample (``s_out`` may be ``s_in``); ``traj`` = (breaks, coefficients,
exponents); ``kal`` the filter's six tables; ``lim`` (n_m) the limits (inf: none);
``W`` float scratch of :func:`scratch_size`.
"""

from __future__ import annotations

from numba import njit

from ej_drake.controllers.baseline.compiled import motor_pd_step
from ej_drake.controllers.giusti.compiled import giusti_step, lambda_scale_nb
from ej_drake.controllers.keppler.compiled import keppler_kernel
from ej_drake.estimation.kalman_numba import linear_step_nb
from ej_drake.trajectories.compiled import desired_nb


def scratch_size(n_x: int, n_m: int, nz: int) -> int:
    """Length of the kernels' scratch W: y (n_x), desired now (5 n_m), estimate
    (2 n_m), the filter's next state (nz)."""
    return n_x + 7 * n_m + nz


@njit(cache=True)
def sense_nb(t, x, noise, stds, traj, kal, s_in, nz, W):
    """Steps 1-3 of the module docstring into views of W: (y, desired(t), estimate,
    z_next)."""
    n_x = x.shape[0]
    y = W[:n_x]
    n5 = (W.shape[0] - n_x - nz) * 5 // 7
    d = W[n_x : n_x + n5]
    est = W[n_x + n5 : n_x + n5 + 2 * n5 // 5]
    z_next = W[n_x + n5 + 2 * n5 // 5 :]
    if noise.shape[0]:
        for i in range(n_x):
            y[i] = stds[i] * noise[i] + x[i]
    else:
        for i in range(n_x):
            y[i] = x[i]
    desired_nb(traj[0], traj[1], traj[2], t, d)
    if nz:
        linear_step_nb(kal[0], kal[1], kal[2], kal[3], kal[4], kal[5], s_in[:nz], y, est, z_next)
    else:
        est[:] = 0.0
    return y, d, est, z_next


@njit(cache=True)
def finish_nb(t, t_out, d, z_next, traj, lim, u_out, d_out, s_out):
    """Steps 5-6: saturate ``u_out`` in place, desired at ``t_out`` (``d`` when it is
    t) into ``d_out``, the filter's next state into ``s_out``."""
    for j in range(u_out.shape[0]):
        u_out[j] = min(max(u_out[j], -lim[j]), lim[j])
    if t_out == t:
        d_out[:] = d
    else:
        desired_nb(traj[0], traj[1], traj[2], t_out, d_out)
    for i in range(z_next.shape[0]):
        s_out[i] = z_next[i]


@njit(cache=True)
def motor_pd_fused(t, t_out, x, noise, u_out, d_out, s_in, s_out, stds, traj, kal, lim, W, nz, pd):
    """One sample of the motor PD's stack; ``pd`` the arguments of ``motor_pd_step``
    between (x, d) and out (MotorPdController.compiled_args)."""
    y, d, est, z_next = sense_nb(t, x, noise, stds, traj, kal, s_in, nz, W)
    motor_pd_step(
        y, d, pd[0], pd[1], pd[2], pd[3], pd[4], pd[5], pd[6], pd[7], pd[8], pd[9], pd[10], u_out
    )
    finish_nb(t, t_out, d, z_next, traj, lim, u_out, d_out, s_out)


@njit(cache=True)
def giusti_fused(
    t, t_out, x, noise, u_out, d_out, s_in, s_out, stds, traj, kal, lim, W, nz, C, tree, lam, F, out
):
    """One sample of a Giusti law's stack (GiustiController.compiled_step: ``C``,
    ``F``, ``tree``, ``out``; ``lam`` = (lam_times, lam_scales)); the virtual motors
    are s[nz:]."""
    y, d, est, z_next = sense_nb(t, x, noise, stds, traj, kal, s_in, nz, W)
    scale = lambda_scale_nb(lam[0], lam[1], t)
    giusti_step(
        C, tree[0], tree[1], tree[2], y, d, est, s_in[nz:], scale, F, out, u_out, s_out[nz:]
    )
    finish_nb(t, t_out, d, z_next, traj, lim, u_out, d_out, s_out)


@njit(cache=True)
def keppler_fused(
    t, t_out, x, noise, u_out, d_out, s_in, s_out, stds, traj, kal, lim, W, nz, k, te, eta, etad
):
    """One sample of Keppler's stack; ``k`` = FastKeppler.kernel_args(), ``te`` the
    zero tau_ext and its rate (2 n), ``eta``, ``etad`` scratch (n). Returns the
    kernel's status (0 ok; else the caller runs the law's generic path)."""
    y, d, est, z_next = sense_nb(t, x, noise, stds, traj, kal, s_in, nz, W)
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
    finish_nb(t, t_out, d, z_next, traj, lim, u_out, d_out, s_out)
    return status
