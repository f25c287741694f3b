"""Recorded runs: the LCM log of a control run and the files made from it.

Every ``ej-drake control`` run writes ``run.lcmlog`` (the ``lcm`` package's
EventLog format: what ``lcm-logger`` writes and ``lcm-logplayer`` plays) with the
run's header (PREFIX + RUN: the scenario), every status received (timestamp: its
arrival on the controller's wall clock, us) and every command published (timestamp:
its publication). :func:`runlog_from_lcm` turns any log in the contract's format into
a :class:`~ej_drake.scenario.run.RunLog`, its series streamed through a
:class:`~ej_drake.scenario.logstore.LogStore` (memory stays flat however long the
run); :func:`write_recorded_run` writes the same ``metrics.json``, ``run.npz``,
figures and Meshcat ``replay.html`` as ``ej-drake run`` (its own
:func:`~ej_drake.viz.plots.write_run_files` and
:func:`~ej_drake.viz.replay.replay_positions`) plus ``timing.json``.

RunLog rows are the statuses (duplicates dropped): t the robot time since the first
status plus the scenario's start time; q, v the measured joints (unmeasured passive
joints 0); theta, theta_dot; spring_torque the measured torque; motor_torque the
torque applied over the period that ended at t (the status's); desired the one the
command answering that status carried.
"""

from __future__ import annotations

from pathlib import Path

import lcm
import numpy as np

from ej_drake.hardware import contract
from ej_drake.hardware.timing import Timing
from ej_drake.scenario.logstore import LogStore
from ej_drake.scenario.run import SERIES, RunLog

#: Status rows per block written to the LogStore.
BLOCK = 4096


class Recorder:
    """Writes a control run's events into an LCM EventLog at ``path``."""

    def __init__(self, path: Path, chans: dict, scenario: str):
        self.log = lcm.EventLog(str(path), "w", overwrite=True)
        self.chans = chans
        self.write(chans[contract.RUN], contract.encode_run(scenario), contract.wall_utime())

    def write(self, channel: str, data: bytes, utime: int) -> None:
        self.log.write_event(int(utime), channel, data)

    def close(self) -> None:
        self.log.close()


def read_header(path: Path, prefix: str = "EJ_"):
    """The scenario a control log names (its RUN event), or None."""
    log = lcm.EventLog(str(path), "r")
    try:
        for ev in log:
            if ev.channel == prefix + contract.RUN:
                return contract.decode_run(ev.data)
    finally:
        log.close()
    return None


def runlog_from_lcm(path: Path, layout, period: float, start_time: float = 0.0, prefix="EJ_"):
    """(RunLog, Timing from the log's timestamps) of an LCM log in the contract's
    format, for a robot with JointLayout ``layout`` (module docstring)."""
    lay = layout
    n, n_m, n_e = lay.n, lay.n_measured, lay.n_elastic
    measured = np.asarray(lay.measured, int)
    widths = dict(
        t=None,
        q=n,
        v=n,
        theta=n_e,
        theta_dot=n_e,
        desired=5 * n_m,
        motor_torque=n_m,
        spring_torque=n_e,
    )
    store = LogStore(widths)
    timing = Timing(period, 1.0)
    chans = contract.channels(prefix)
    rows, seen, arrival, first = [], set(), {}, None
    desired = {}
    last = [np.full(5 * n_m, np.nan)]  # an unanswered status keeps the previous desired

    def flush(final=False):
        # A status's desired is in the command that answers it, which comes after it.
        keep = rows if final else rows[:-2]
        if not keep:
            return
        N = len(keep)
        q = np.zeros((N, n))
        v = np.zeros((N, n))
        x = np.array([r[1] for r in keep])
        q[:, measured] = x[:, :n_m]
        v[:, measured] = x[:, n_m + n_e : 2 * n_m + n_e]
        d = np.full((N, 5 * n_m), np.nan)
        for i, r in enumerate(keep):
            got = desired.pop(r[0], None)
            if got is not None and got.size == 5 * n_m:
                last[0] = got
            d[i] = last[0]
        store.append(
            dict(
                t=np.array([(r[0] - first) * 1e-6 + start_time for r in keep]),
                q=q,
                v=v,
                theta=x[:, n_m : n_m + n_e],
                theta_dot=x[:, 2 * n_m + n_e :],
                desired=d,
                motor_torque=np.array([r[3] for r in keep]),
                spring_torque=np.array([r[2][n_m:] for r in keep]).reshape(N, n_e),
            )
        )
        del rows[: len(keep)]

    log = lcm.EventLog(str(path), "r")
    try:
        for ev in log:
            if ev.channel == chans[contract.STATUS]:
                try:
                    st = contract.decode_status(ev.data, n_m, n_e)
                except contract.Rejected:
                    timing.count("rejected_messages")
                    continue
                if st.utime in seen:
                    timing.count("duplicate_status")
                    continue
                seen.add(st.utime)
                if first is None:
                    first = st.utime
                arrival[st.utime] = ev.timestamp
                rows.append((st.utime, st.x, st.tau, st.u))
                if len(rows) >= BLOCK + 2:
                    flush()
            elif ev.channel == chans[contract.COMMAND]:
                try:
                    cmd = contract.decode_command(ev.data, n_m)
                except contract.Rejected:
                    continue
                if cmd.status_utime in arrival and cmd.status_utime not in desired:
                    desired[cmd.status_utime] = cmd.desired
                    a = arrival.pop(cmd.status_utime)
                    timing.answered(
                        (cmd.status_utime - first) * 1e-6, a * 1e-6, ev.timestamp * 1e-6
                    )
        flush(final=True)
    finally:
        log.close()
    if first is None:
        raise ValueError(f"{path}: no status on channel {chans[contract.STATUS]}")
    runlog = RunLog(
        **{k: store.mapped(k) for k in SERIES},
        measured=measured,
        joint_names=list(lay.names),
        store=store,
    )
    return runlog, timing


def write_recorded_run(log: RunLog, loaded, robot, out: Path, replay: bool = True) -> dict:
    """metrics.json, run.npz, figures (and replay.html) of a recorded run in ``out``,
    as ``ej-drake run`` writes them; returns the metrics."""
    from ej_drake.viz.plots import write_run_files

    out = Path(out)
    metrics = write_run_files(log, loaded, out)
    if replay:
        from ej_drake.robot import make_multibody_plant
        from ej_drake.viz.replay import replay_positions

        mbp = make_multibody_plant(robot)
        from ej_drake.robot import JointLayout

        lay = JointLayout.from_plant(mbp, robot)
        t = np.asarray(log.t)
        step = max(1, int(len(t) // (64 * max(t[-1] - t[0], 1e-3)) or 1))  # ~64 frames/s
        idx = np.arange(0, len(t), step)
        positions = np.zeros((idx.size, mbp.num_positions()))
        positions[:, np.asarray(lay.q_start, int)] = np.asarray(log.q)[idx]
        replay_positions(robot, t[idx], positions, out / "replay.html")
    return metrics
