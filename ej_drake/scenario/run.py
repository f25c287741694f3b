"""Simulating a built scenario with Drake's Simulator and collecting its log."""

from __future__ import annotations

import dataclasses
from typing import Callable, Optional

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from ej_drake.scenario.builder import BuiltScenario


@dataclasses.dataclass
class RunLog:
    """Time series of one run (rows = samples; robot-local joint order).

    Attributes: t (N,), q and v (N, n) robot links, theta and theta_dot (N, n_e),
    q_d (N, n_m) and the full desired (N, 5 n_m), motor_torque (N, n_m) as
    applied (after sampling and saturation), spring_torque (N, n_e) the transmitted
    torque psi(phi) + d_s phi_dot (Nm), and
    ``measured`` (indices of the measured joints in q).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    desired: np.ndarray
    motor_torque: np.ndarray
    spring_torque: np.ndarray
    measured: np.ndarray
    joint_names: list
    wall_time: float = 0.0

    @property
    def q_d(self) -> np.ndarray:
        return self.desired[:, : len(self.measured)]

    @property
    def error(self) -> np.ndarray:
        """Link tracking error q_m - q_d (N, n_m)."""
        return self.q[:, self.measured] - self.q_d

    def save_npz(self, path) -> None:
        np.savez_compressed(
            path,
            **{k: v for k, v in dataclasses.asdict(self).items() if isinstance(v, np.ndarray)},
            joint_names=np.array(self.joint_names),
        )


def advance(
    built: BuiltScenario,
    duration: Optional[float] = None,
    progress: Optional[Callable[[float, float], None]] = None,
    chunks: int = 50,
):
    """Run the scenario's diagram from its initial conditions for ``duration`` s
    (default: the scenario's) with the scenario's SimulatorConfig; returns
    (simulator, context, wall time in s). ``progress(t, T)`` is called after
    each of ``chunks`` equal pieces."""
    import time

    sc = built.scenario
    T = sc.duration if duration is None else float(duration)
    if sc.simulator.start_time + T > built.horizon * (1 + 1e-12):
        raise ValueError(
            f"{built.loaded.path or built.loaded.name}: simulating to t = "
            f"{sc.simulator.start_time + T:g} s, but the diagram was built for runs up to "
            f"t = {built.horizon:g} s (sensor noise is drawn in advance); build it with "
            f"build_scenario(..., duration={T:g})")
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(sc.simulator, simulator)
    context = simulator.get_mutable_context()
    context.SetTime(sc.simulator.start_time)
    built.set_initial_conditions(context)
    simulator.Initialize()
    t0 = time.perf_counter()
    start = context.get_time()
    for k in range(1, chunks + 1):
        simulator.AdvanceTo(start + T * k / chunks)
        if progress is not None:
            progress(T * k / chunks, T)
    return simulator, context, time.perf_counter() - t0


def simulate(
    built: BuiltScenario,
    duration: Optional[float] = None,
    progress: Optional[Callable[[float, float], None]] = None,
    chunks: int = 50,
) -> RunLog:
    """:func:`advance`, then the log of the run (a :class:`RunLog`)."""
    _, context, wall = advance(built, duration, progress, chunks)
    return collect_log(built, context, wall)


def spring_torques(built: BuiltScenario, q, theta, v, theta_dot) -> np.ndarray:
    """Transmitted torque tau_e = psi(theta - q) + d_s (theta_dot - v) per elastic
    joint along a log (N, n_e) (what a joint torque sensor reads), from the plant's
    own springs and spring damping (computed after the run: no logger in the hot
    loop)."""
    lay = built.plant.layout
    cfg = built.plant.side_config
    cols = []
    for k, (s, i) in enumerate(zip(cfg.springs, lay.elastic)):
        col = s.torque(theta[:, k] - q[:, i])
        if cfg.d_s[k] != 0:
            col = col + cfg.d_s[k] * (theta_dot[:, k] - v[:, i])
        cols.append(col)
    return np.column_stack(cols) if cols else np.zeros((len(q), 0))


def collect_log(built: BuiltScenario, context, wall_time: float = 0.0) -> RunLog:
    """Read the VectorLogSinks of a simulated diagram into a RunLog."""
    t, x = built.log_data("state", context)
    lay = built.plant.layout
    qi, vi, mi = built.plant.state_layout()
    q = x[:, qi]
    v = x[:, vi]
    n_e = lay.n_elastic
    motor = x[:, mi: mi + 2 * n_e]

    def aligned(name):
        times, d = built.log_data(name, context)
        if len(times) == len(t):
            return d
        if d.shape[0] == 0:
            return np.zeros((len(t), d.shape[1] if d.ndim == 2 else 0))
        return np.array([np.interp(t, times, col) for col in d.T]).T

    return RunLog(
        t=t,
        q=q,
        v=v,
        theta=motor[:, :n_e],
        theta_dot=motor[:, n_e:],
        desired=aligned("desired"),
        motor_torque=aligned("motor_torque"),
        spring_torque=spring_torques(built, q, motor[:, :n_e], v, motor[:, n_e:]),
        measured=np.asarray(lay.measured),
        joint_names=list(lay.names),
        wall_time=wall_time,
    )
