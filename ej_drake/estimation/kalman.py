"""Kinematic Kalman filter + first-order low-pass: acceleration and jerk estimates.

Giusti Sec. IV-C (after Belanger et al.): per measured joint the chain of
integrators x = [q, qd, qdd, q3], x' = A x + [0 0 0 1]^T w (w a surrogate of q4
with intensity ``snap_intensity``, a tuning parameter), y = [q; qd] + xi, with
Drake's steady-state Kalman gain. The estimated [qdd; q3] then pass a first-order
low-pass with cutoff ``lowpass_cutoff`` (Giusti: 5 rad/s).

The whole estimator is ONE Drake ``LinearSystem`` (block-diagonal over joints; C++,
so it converts to AutoDiffXd): continuous (``period = 0``, SteadyStateKalmanFilter)
or discrete (``period > 0``, DiscreteTimeSteadyStateKalmanFilter on the exact
discretization; built as a LinearSystem with ``time_period`` since a discrete
LuenbergerObserver crashes in a mixed diagram, DRAKE_NOTES).

.. pydrake_system::

    name: KinematicKalmanFilter (LinearSystem)
    input_ports:
    - u0 (measured_state [q_m; theta; v_m; theta_dot], 2(n_m + n_e))
    output_ports:
    - y0 (derivative_estimate [qdd; q3], 2 n_m, rad/s^2 and rad/s^3)
"""

import dataclasses

import numpy as np
from pydrake.systems.estimators import (
    DiscreteTimeSteadyStateKalmanFilter,
    SteadyStateKalmanFilter,
)
from pydrake.systems.primitives import LinearSystem

from ej_drake.linalg import expm


@dataclasses.dataclass
class KinematicKalman:
    """Scenario entry of the kinematic Kalman filter + low-pass (Giusti Sec. IV-C)."""

    # Process-noise intensity of w ~ q4 ((rad/s^4)^2 s); the tuning parameter.
    snap_intensity: float = 1e7
    # Measurement-noise covariance of position (rad) and velocity (rad/s) as std.
    position_std: float = 1e-4
    velocity_std: float = 2e-3
    # Cutoff of the first-order low-pass on [qdd; q3] (rad/s); <= 0: no low-pass.
    lowpass_cutoff: float = 5.0
    # 0: continuous filter; > 0: discrete filter with this period (s).
    period: float = 0.0


def chain_model():
    """(A, G, C) of the 4-state chain of integrators per joint."""
    A = np.diag(np.ones(3), 1)
    G = np.array([[0.0], [0.0], [0.0], [1.0]])
    C = np.eye(2, 4)
    return A, G, C


def kalman_gain(spec: KinematicKalman):
    """Per-joint gain L (4x2) and the (possibly discretized) A of the chain."""
    A, G, C = chain_model()
    V = np.diag([spec.position_std**2, spec.velocity_std**2])
    W = spec.snap_intensity * (G @ G.T)
    if spec.period <= 0:
        return SteadyStateKalmanFilter(A, C, W, V), A
    T = spec.period
    # Exact discretization of A and of the process-noise covariance (Van Loan).
    n = 4
    F = np.zeros((2 * n, 2 * n))
    F[:n, :n], F[:n, n:], F[n:, n:] = -A, W, A.T
    E = expm(F * T)
    Ad = E[n:, n:].T
    Wd = Ad @ E[:n, n:]
    Wd = 0.5 * (Wd + Wd.T) + 1e-18 * np.eye(n)
    return DiscreteTimeSteadyStateKalmanFilter(Ad, C, Wd, V), Ad


def make_kinematic_kalman(spec: KinematicKalman, n_measured: int, n_elastic: int) -> LinearSystem:
    """The estimator as one LinearSystem from measured_state to [qdd; q3] (see module)."""
    if spec.snap_intensity <= 0 or spec.position_std <= 0 or spec.velocity_std <= 0:
        raise ValueError("KinematicKalman: snap_intensity, position_std, velocity_std must be > 0")
    n = n_measured
    L, Aj = kalman_gain(spec)
    _, _, Cj = chain_model()
    nx = 4 * n
    lp = spec.lowpass_cutoff > 0
    nz = 2 * n if lp else 0
    size_in = 2 * (n_measured + n_elastic)
    A = np.zeros((nx + nz, nx + nz))
    B = np.zeros((nx + nz, size_in))
    C = np.zeros((2 * n, nx + nz))
    D = np.zeros((2 * n, size_in))
    discrete = spec.period > 0
    a_lp = np.exp(-spec.lowpass_cutoff * spec.period) if discrete else None
    for j in range(n):
        s = slice(4 * j, 4 * j + 4)
        A[s, s] = Aj - L @ Cj
        cols = [j, n_measured + n_elastic + j]  # q_j and v_j in measured_state
        B[s, cols] = L
        sel = [4 * j + 2, 4 * j + 3]  # qdd, q3 of joint j
        for k, row in enumerate((j, n + j)):
            if lp:
                z = nx + row
                if discrete:
                    A[z, z] = a_lp
                    A[z, sel[k]] = 1.0 - a_lp
                else:
                    A[z, z] = -spec.lowpass_cutoff
                    A[z, sel[k]] = spec.lowpass_cutoff
                C[row, z] = 1.0
            else:
                C[row, sel[k]] = 1.0
    if discrete:
        return LinearSystem(A, B, C, D, time_period=spec.period)
    return LinearSystem(A, B, C, D)


def initial_state(estimator: LinearSystem, q0) -> np.ndarray:
    """Estimator state at rest on q0 (n_m,): x_j = [q0_j, 0, 0, 0], low-pass at 0."""
    q0 = np.asarray(q0, float)
    size = estimator.A().shape[0]
    x = np.zeros(size)
    x[0 : 4 * len(q0) : 4] = q0
    return x


def set_initial_state(estimator: LinearSystem, estimator_context, q0) -> None:
    """Put the estimator (continuous or discrete) at rest on q0."""
    x = initial_state(estimator, q0)
    if estimator.time_period() > 0:
        estimator_context.SetDiscreteState(x)
    else:
        estimator_context.SetContinuousState(x)
