"""Kinematic Kalman filter + first-order low-pass: acceleration and jerk estimates.

Giusti Sec. IV-C (after Belanger et al.): per measured joint the chain of
integrators x = [q, qd, qdd, q3], x' = A x + [0 0 0 1]^T w (w a surrogate of q4
with intensity ``snap_intensity``, a tuning parameter), y = [q; qd] + xi, with
Drake's steady-state Kalman gain. Which readings y are (``measurement``): on an
elastic joint the motor position and velocity theta, theta_dot ("motor", the
paper's "joint position and velocity readings from the motor") or the link's q, qd
("link"); a rigid joint has only its joint readings. The filter then estimates
the motor's (or the link's) acceleration and jerk; at the paper's 6000 Nm/rad the
two differ by tau_e''/K. The estimated [qdd; q3] then pass a first-order
low-pass with cutoff ``lowpass_cutoff`` (Giusti: 5 rad/s).

The whole estimator is ONE Drake ``LinearSystem`` (block-diagonal over joints; C++,
so it converts to AutoDiffXd): continuous (``period = 0``, SteadyStateKalmanFilter)
or discrete (``period > 0``, DiscreteTimeSteadyStateKalmanFilter on the exact
discretization; built as a LinearSystem with ``time_period`` since a discrete
LuenbergerObserver crashes in a mixed diagram, docs/pydrake_pitfalls.md).

.. pydrake_system::

    name: KinematicKalmanFilter (LinearSystem)
    input_ports:
    - u0 (measured_state [q_m; theta; v_m; theta_dot], 2(n_m + n_e), rad and rad/s)
    output_ports:
    - y0 (derivative_estimate [qdd; q3], 2 n_m, rad/s^2 and rad/s^3)
"""

import dataclasses
import math

import numpy as np
from pydrake.systems.estimators import (
    DiscreteTimeSteadyStateKalmanFilter,
    SteadyStateKalmanFilter,
)
from pydrake.systems.primitives import LinearSystem
from scipy.linalg import expm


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


def check_kalman(spec: KinematicKalman) -> None:
    """Raise a ScenarioError keyed by the field unless the filter's entries are valid
    (finite; the three noise parameters > 0, period >= 0)."""
    from ej_drake.errors import ScenarioError

    for name in ("snap_intensity", "position_std", "velocity_std"):
        x = getattr(spec, name)
        if not (math.isfinite(x) and x > 0):
            raise ScenarioError(f"got {x!r}", key=name, allowed="finite and > 0")
    if not math.isfinite(spec.lowpass_cutoff):
        raise ScenarioError(
            f"got {spec.lowpass_cutoff!r}",
            key="lowpass_cutoff",
            allowed="finite, in rad/s; <= 0 for no low-pass",
        )
    if not (math.isfinite(spec.period) and spec.period >= 0):
        raise ScenarioError(
            f"got {spec.period!r}", key="period", allowed="finite and >= 0, in s; 0 = continuous"
        )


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


MEASUREMENTS = ("motor", "link")


def measurement_columns(n_measured: int, elastic_in_measured, measurement: str):
    """Per measured joint j, the columns (position, velocity) of measured_state
    [q_m; theta; v_m; theta_dot] the filter reads: theta_k, theta_dot_k on the k-th
    elastic joint with ``measurement`` "motor", else q_j, v_j. (n_m, 2) int array."""
    if measurement not in MEASUREMENTS:
        raise ValueError(
            f"measurement must be one of {'|'.join(MEASUREMENTS)}, got '{measurement}'"
        )
    ie = [int(j) for j in elastic_in_measured]
    n, ne = n_measured, len(ie)
    cols = np.array([[j, n + ne + j] for j in range(n)], dtype=np.int64)
    if measurement == "motor":
        for k, j in enumerate(ie):
            cols[j] = (n + k, 2 * n + ne + k)
    return cols


def make_kinematic_kalman(
    spec: KinematicKalman,
    n_measured: int,
    n_elastic: int,
    elastic_in_measured=None,
    measurement: str = "link",
) -> LinearSystem:
    """The estimator as one LinearSystem from measured_state to [qdd; q3] (see module).

    ``elastic_in_measured`` (n_e indices among the measured joints) and
    ``measurement`` ("motor" | "link") choose the readings (module docstring); with
    "motor" the indices are required."""
    check_kalman(spec)
    if elastic_in_measured is None:
        if measurement == "motor" and n_elastic:
            raise ValueError("measurement 'motor' needs the elastic joints' indices")
        elastic_in_measured = []
    elif len(elastic_in_measured) != n_elastic:
        raise ValueError(
            f"{len(elastic_in_measured)} elastic indices for {n_elastic} elastic joints"
        )
    cols_of = measurement_columns(n_measured, elastic_in_measured, measurement)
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
        B[s, list(cols_of[j])] = L  # position and velocity reading of joint j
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
