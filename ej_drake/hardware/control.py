"""``ej-drake control SCENARIO``: the scenario's controller driving a robot over LCM
(docs/hardware.md).

The scenario's trajectory, controller, estimator and observer come from the one
builder around a :class:`~ej_drake.hardware.stand_in.StatusHold`
(:class:`~ej_drake.hardware.control_step.ControlStepper`); the loop is paced by the
status the robot sends: each status is answered by one command. Safety:

* the first status must match the scenario (entry count and names, each link
  within ``start_tolerance`` of q_d(0)), else the run is refused with one line;
* torque limits (the scenario's saturation) and the driver's torque-rate limit;
* a joint outside its position or velocity limit stops the run (the safe law is
  sent, exit 1);
* the watchdog: no status for ``watchdog_periods`` control periods and the
  controller sends its safe law (gravity compensation + motor damping at the last
  status) and stops (exit 1; the robot's own watchdog holds it);
* the robot leaves normal operation (its status reports a ``robot_mode`` other
  than ``kIdle`` or ``kMove``: ``kReflex``, its own safe law after its watchdog or
  a limit; ``kUserStopped``; ...): the controller stops commanding at once (no
  command answers that status), names the mode in one line and exits 1, as
  libfranka raises a ControlException on a reflex;
* Ctrl-C sends the safe law, writes the files and exits 0.

The run's end (``duration``) answers the last status with ``finished``: the robot
takes over with its safe law. Every run writes ``run.lcmlog``, ``timing.json``,
``latency.png`` and the files of ``ej-drake run`` made from the log
(:mod:`ej_drake.hardware.recording`).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ej_drake.errors import ScenarioError
from ej_drake.hardware import contract
from ej_drake.hardware.bus import connect, drain, receive_threads, spin_window, wait
from ej_drake.hardware.realtime import PRIORITY, QuietCollector, Scheduling
from ej_drake.hardware.timing import Timing

#: Lockstep: seconds the controller waits for a status before its watchdog trips.
LOCKSTEP_TIMEOUT = 300.0
#: Control periods the warm-up steps a copy of the controller's Diagram.
REHEARSAL = 50
#: What a robot_mode outside normal operation means (docs/hardware.md).
LEFT_NORMAL = {
    contract.REFLEX: "its safe law: its watchdog, a limit, or the controller's safe law",
    contract.STOPPED: "stopped",
}


class RunStopped(Exception):
    """The run stopped for safety (watchdog, a limit): one line, exit code 1."""


class ControlRun:
    """One control run (module docstring); :meth:`run` returns (exit code, message)."""

    def __init__(
        self, loaded, out: Path, url: str = "", duration=None, lockstep=False, priority=PRIORITY
    ):
        from ej_drake.hardware.control_step import ControlStepper
        from ej_drake.hardware.recording import Recorder
        from ej_drake.hardware.safety import Limits, SafeLaw
        from ej_drake.scenario.driver import Lcm

        sc = loaded.scenario
        where = loaded.path or loaded.name
        if not sc.control_period > 0:
            raise ScenarioError(
                "is 0 (continuous control); a robot is driven at a control rate",
                file=where,
                key="control_period",
                allowed="> 0 s",
            )
        self.loaded = loaded
        self.driver = sc.driver or Lcm()
        self.period = h = float(sc.control_period)
        self.duration = float(sc.duration if duration is None else duration)
        self.lockstep = lockstep
        self.stepper = ControlStepper(loaded)
        lay = self.stepper.layout
        self.layout = lay
        self.n_m, self.n_e = lay.n_measured, lay.n_elastic
        self.e_in_m = np.asarray(lay.elastic_in_measured, int)
        self.safe = SafeLaw(self.stepper.built.controller_model)
        self.limits = Limits(self.stepper.built.plant.plant, lay, self.driver.torque_rate_limit)
        self.names = contract.joint_names(lay)
        self.timing = Timing(h, self.driver.deadline)
        self.bus = connect(url or self.driver.url)
        self.ch = contract.channels(self.driver.channel_prefix)
        self.inbox = []
        self.joints = None
        self.bus.subscribe(self.ch[contract.STATUS], self._on_status)
        self.bus.subscribe(self.ch[contract.JOINTS], self._on_joints)
        self.out = Path(out)
        self.recorder = Recorder(self.out / "run.lcmlog", self.ch, str(where))
        self._pending = None  # a status to log once its command is out
        self.collector = QuietCollector()
        self.scheduling = Scheduling(priority if not lockstep else 0)

    def _on_status(self, channel, data) -> None:
        self.inbox.append((data, time.perf_counter(), contract.wall_utime()))

    def _on_joints(self, channel, data) -> None:
        try:
            self.joints = contract.decode_joints(data)
        except contract.Rejected:
            self.timing.count("rejected_messages")

    def _status(self, data):
        try:
            return contract.decode_status(data, self.n_m, self.n_e)
        except contract.Rejected:
            self.timing.count("rejected_messages")
            return None

    # --- start ---
    def _first_status(self):
        """The first status (and its arrival), checked against the scenario."""
        give_up = time.perf_counter() + self.driver.start_timeout
        while True:
            wait(self.bus, min(give_up, time.perf_counter() + 0.05))
            for data, _arrival, _wall in self.inbox:
                try:
                    contract.decode_status(data, self.n_m, self.n_e)
                except contract.WrongSize as err:  # another robot: refuse
                    self._refuse(str(err))
                except contract.Rejected:  # garbage: counted, not fatal
                    self.timing.count("rejected_messages")
            if self.joints is not None and self.inbox:
                break
            if time.perf_counter() > give_up:
                raise RunStopped(
                    f"no status on {self.ch[contract.STATUS]} (and joints on "
                    f"{self.ch[contract.JOINTS]}) within {self.driver.start_timeout:g} s"
                )
        if self.joints != self.names:
            self._refuse(f"the robot's joints are {self.joints}, the scenario's {self.names}")
        st = None
        while st is None and self.inbox:  # the latest status that decodes
            data, arrival, wall = self.inbox.pop()
            try:
                st = contract.decode_status(data, self.n_m, self.n_e)
            except contract.Rejected:
                st = None
        self.inbox.clear()
        if st is None:
            return self._first_status()
        q_d0 = self.stepper.desired_at_start()[: self.n_m]
        far = np.abs(st.x[: self.n_m] - q_d0)
        j = int(np.argmax(far))
        if far[j] > self.driver.start_tolerance:
            self._refuse(
                f"joint '{self.names[j]}' is at {st.x[j]:.4g} rad, {far[j]:.3g} rad from "
                f"q_d(0) = {q_d0[j]:.4g} (driver.start_tolerance {self.driver.start_tolerance:g})"
            )
        bad = self.limits.violation(st.x)
        if bad is not None:
            self._refuse(bad)
        return st, arrival, data, wall

    def _fresh_status(self):
        """The first status that arrives after the warm-up, and its arrival; the ones
        that queued up meanwhile are stale (neither answered nor logged)."""
        drain(self.bus)
        self.inbox.clear()
        patience = self.driver.watchdog_periods * self.period
        give_up = time.perf_counter() + patience
        while True:
            while not self.inbox:
                if not wait(self.bus, give_up) and time.perf_counter() >= give_up:
                    self.timing.count("watchdog_trips")
                    raise RunStopped(
                        f"no status for {patience / self.period:.0f} control periods after "
                        "the warm-up (watchdog): stopping before the first command"
                    )
            data, arrival, wall = self.inbox.pop(0)
            st = self._status(data)
            if st is not None:
                self.recorder.write(self.ch[contract.STATUS], data, wall)
                return st, arrival

    def _refuse(self, what: str):
        raise ScenarioError(
            f"the robot does not match the scenario: {what}; refusing to start",
            file=self.loaded.path or self.loaded.name,
            key="driver",
        )

    # --- the loop ---
    def _send(self, st, u, desired, mode) -> float:
        data = contract.encode_command(st.utime, u, desired, mode)
        self.bus.publish(self.ch[contract.COMMAND], data)
        published = time.perf_counter()
        self._flush_status()  # the status it answers, then the command (log order)
        self.recorder.write(self.ch[contract.COMMAND], data, contract.wall_utime())
        return published

    def _defer_status(self, data, wall) -> None:
        """Log a status (with its arrival's wall time) after the command that answers
        it is published: writing the log is off the latency path."""
        self._flush_status()
        self._pending = (data, wall)

    def _flush_status(self) -> None:
        if self._pending is not None:
            data, wall = self._pending
            self._pending = None
            self.recorder.write(self.ch[contract.STATUS], data, wall)

    def _tau_e(self, st):
        return st.tau[self.n_m :]

    def _start(self, start: float):
        """The status the run starts from, and its arrival: the first one checked,
        the Diagram started and warmed up (:meth:`ControlStepper.rehearse`, then the
        collector out of the loop: :class:`QuietCollector`). In real time the robot
        went on meanwhile, so the run starts from the next status that arrives."""
        st, arrival, data, wall = self._first_status()
        self.stepper.start(start, st.x, self._tau_e(st))
        self.stepper.rehearse(st.x, self._tau_e(st), REHEARSAL, self.period)
        self.collector.start()
        if self.lockstep:  # the robot waits for this status's answer
            self.recorder.write(self.ch[contract.STATUS], data, wall)
            return st, arrival
        self.timing.scheduling = self.scheduling.enter(receive_threads(self.bus))
        st, arrival = self._fresh_status()
        self.stepper.start(start, st.x, self._tau_e(st))
        return st, arrival

    def run(self):
        """(exit code, one line): 0 done or interrupted; 1 stopped for safety."""
        h = self.period
        start = float(self.loaded.scenario.simulator.start_time)
        last_utime = None
        previous = None
        cached = None
        steps = int(round(self.duration / h))
        done = False
        message = "done"
        code = 0
        try:
            st, arrival = self._start(start)
            t_first = st.utime
            while True:
                k = int(round((st.utime - t_first) * 1e-6 / h))
                t = start + k * h
                self.timing.robot_success_min = min(self.timing.robot_success_min, st.success_rate)
                if st.mode not in contract.NORMAL_MODES:  # no command answers this status
                    self.timing.count("robot_stops")
                    why = LEFT_NORMAL.get(st.mode)
                    raise RunStopped(
                        f"the robot left normal operation at t = {t:.3f} s: its status "
                        f"reports robot_mode {contract.robot_mode_name(st.mode)}"
                        + (f" ({why})" if why else "")
                        + "; stopped commanding"
                    )
                bad = self.limits.violation(st.x)
                if bad is not None:
                    self._send(
                        st, self.safe(st.x), self.stepper.desired_at_start(), contract.MODE_SAFE
                    )
                    raise RunStopped(f"stopped at t = {t:.3f} s: {bad}; safe law sent")
                if k >= steps:
                    u, desired = self.stepper.step(t, st.x, self._tau_e(st))
                    published = self._send(st, self.safe(st.x), desired, contract.MODE_FINISHED)
                    self.timing.answered(t, arrival, published)
                    done = True
                    break
                u, desired = self.stepper.step(t, st.x, self._tau_e(st))
                u, bound = self.limits.clamp(u, previous, h)
                self.timing.counters["torque_limited"] += int(bound)
                previous = u
                published = self._send(st, u, desired, contract.MODE_CONTROL)
                self.timing.answered(t, arrival, published)
                cached = (st, u, desired)
                last_utime = st.utime
                self.collector.slack()  # the command is out: collect while we wait
                self.scheduling.check()
                # --- the next status ---
                patience = LOCKSTEP_TIMEOUT if self.lockstep else self.driver.watchdog_periods * h
                give_up = time.perf_counter() + patience
                # real time under SCHED_FIFO: poll around the next status's arrival
                spin = spin_window(arrival + h, h) if self.scheduling.active else None
                nxt = None
                while nxt is None:
                    while not self.inbox:
                        if not wait(self.bus, give_up, spin) and time.perf_counter() >= give_up:
                            self.timing.count("watchdog_trips")
                            self._send(
                                cached[0], self.safe(cached[0].x), cached[2], contract.MODE_SAFE
                            )
                            raise RunStopped(
                                f"no status for {patience / h:.0f} control periods after t = "
                                f"{t:.3f} s (watchdog): safe law sent, stopping"
                            )
                    if len(self.inbox) > 1 and not self.lockstep:
                        # Behind (a slow start, a loaded machine): answer the newest.
                        self.timing.count("stale_status", len(self.inbox) - 1)
                        self._flush_status()
                        for old in self.inbox[:-1]:
                            self.recorder.write(self.ch[contract.STATUS], old[0], old[2])
                        del self.inbox[:-1]
                    data, arr, wall = self.inbox.pop(0)
                    s = self._status(data)
                    if s is None:
                        continue
                    self._defer_status(data, wall)  # written once the command is out
                    if s.utime == last_utime:  # lockstep re-sent it: our command was lost
                        self.timing.count("duplicate_status")
                        self._send(cached[0], cached[1], cached[2], contract.MODE_CONTROL)
                        continue
                    if s.utime < last_utime:
                        self.timing.count("stale_status")
                        continue
                    gap = int(round((s.utime - last_utime) * 1e-6 / h))
                    if gap > 1:
                        self.timing.count("dropped_status", gap - 1)
                    if (wall - s.robot_utime) * 1e-6 > self.driver.deadline * h:
                        self.timing.count("delayed_status")
                    nxt, arrival = s, arr
                st = nxt
        except KeyboardInterrupt:
            if cached is not None:
                self._send(cached[0], self.safe(cached[0].x), cached[2], contract.MODE_SAFE)
            message = "interrupted: safe law sent"
        except RunStopped as err:
            code, message = 1, str(err)
        finally:
            self.scheduling.leave()
            self.timing.scheduling = self.scheduling.policy if not self.lockstep else "lockstep"
            self.collector.stop()
            self._flush_status()
            self.recorder.close()
        if done:
            message = f"done: {steps} control periods"
        return code, message


def control(
    loaded, out: Path, url="", duration=None, lockstep=False, replay=True, priority=PRIORITY
):
    """Run ``ej-drake control`` into folder ``out`` (already made); returns (exit code,
    message, timing summary, metrics)."""
    from ej_drake.hardware.recording import runlog_from_lcm, write_recorded_run
    from ej_drake.hardware.timing import write_timing

    runner = ControlRun(
        loaded, out, url=url, duration=duration, lockstep=lockstep, priority=priority
    )
    code, message = runner.run()
    summary = write_timing(runner.timing, out, title=loaded.name)
    metrics = None
    if not runner.timing.t:  # stopped before its first answer: only the log and timing
        return code, message, summary, metrics, runner.timing
    log, _ = runlog_from_lcm(
        out / "run.lcmlog",
        runner.layout,
        runner.period,
        float(loaded.scenario.simulator.start_time),
        runner.driver.channel_prefix,
    )
    if len(log.t) > 1:
        metrics = write_recorded_run(log, loaded, runner.stepper.built.plant.robot, out, replay)
    return code, message, summary, metrics, runner.timing
