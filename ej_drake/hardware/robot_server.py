"""``ej-drake robot SCENARIO``: the simulated robot server, the drop-in for a real
robot's driver (docs/hardware.md).

The scenario's plant (:class:`~ej_drake.hardware.robot_sim.RobotSim`, either plant
mode) publishes a status every control period and applies the latest command:

* real time: status k is published at wall time w_0 + k h (or as soon as it can
  be, behind schedule); the command answering it is applied over [t_k, t_k + h]
  if it arrives within ``deadline`` x h of that publication, else the
  latest command is held (a missed command, counted); ``watchdog_periods`` missed
  in a row (libfranka: 20) and the robot switches to its safe law (gravity
  compensation + motor damping, :class:`~ej_drake.hardware.safety.SafeLaw`) and
  latches it. Before the first command it idles in the safe law.
* ``lockstep``: status k is answered before the plant moves: exactly one control
  period per command (deterministic). Status k is published again every 0.25 s
  until its command comes.

Faults (:class:`Faults`, each a command-line flag): dropped or delayed status,
dropped commands, every command lost after the first N (a link broken one way: the
robot's watchdog trips), extra sensor noise, a torque-sensor offset, a payload. A command
that does not decode or has the wrong size is rejected and counted, never fatal;
a position or velocity limit puts the robot into its safe law.
"""

from __future__ import annotations

import collections
import dataclasses
import json
import math
import time
from pathlib import Path
from typing import Optional

import numpy as np

from ej_drake.hardware import contract
from ej_drake.hardware.bus import connect, receive_threads, spin_window, wait
from ej_drake.hardware.realtime import PRIORITY, QuietCollector, Scheduling
from ej_drake.hardware.robot_sim import RobotSim
from ej_drake.hardware.safety import Limits, SafeLaw, Watchdog

#: Lockstep: seconds between re-publications of an unanswered status.
RESEND = 0.25


@dataclasses.dataclass
class Faults:
    """Faults the robot server injects (probabilities per period; seconds; Nm)."""

    drop_status: float = 0.0
    delay_status: float = 0.0  # probability a status is published late ...
    delay_s: float = 0.005  # ... by this long
    drop_commands: float = 0.0
    cut_commands: Optional[int] = None  # after this many commands applied, lose all
    noise_position: float = 0.0  # extra sensor noise std (rad, rad/s), on top of
    noise_velocity: float = 0.0  # the scenario's sensor_noise
    torque_offset: float = 0.0  # added to every measured joint torque (Nm)
    payload_mass: float = 0.0  # kg, on the last link (unknown to the controller)
    seed: int = 1


class RobotServer:
    """The server loop (module docstring); :meth:`run` returns the exit code."""

    def __init__(
        self,
        loaded,
        url: str = "",
        lockstep: bool = False,
        duration: float = math.inf,
        faults: Optional[Faults] = None,
        out: Optional[Path] = None,
        idle_timeout: float = 300.0,
        quiet: bool = False,
        priority: int = PRIORITY,
    ):
        from ej_drake.controllers.model import ControllerModel
        from ej_drake.scenario.driver import Lcm
        from ej_drake.scenario.robots import scenario_robots

        self.faults = faults or Faults()
        f = self.faults
        noise = None
        if f.noise_position > 0 or f.noise_velocity > 0:
            from ej_drake.estimation.noise import SensorNoise

            noise = SensorNoise(
                position_std=f.noise_position,
                velocity_std=f.noise_velocity,
                period=loaded.scenario.control_period,
                seed=f.seed + 1000,
            )
        payload = None
        robot, _ = scenario_robots(loaded)
        if f.payload_mass > 0:
            payload = _last_link_payload(robot, f.payload_mass)
        self.sim = RobotSim(loaded, duration, noise=noise, payload=payload)
        self.loaded = loaded
        self.driver = loaded.scenario.driver or Lcm()
        from ej_drake.hardware.contract import default_url

        self.bus_url = url or self.driver.url or default_url()
        self.bus = connect(self.bus_url)
        self.ch = contract.channels(self.driver.channel_prefix)
        self.lockstep = lockstep
        self.duration = duration
        self.out = out
        self.idle_timeout = idle_timeout
        self.quiet = quiet
        lay = self.sim.layout
        self.n_m, self.n_e = lay.n_measured, lay.n_elastic
        self._e_in_m = np.asarray(lay.elastic_in_measured, int)
        self.safe = SafeLaw(ControllerModel.from_robot(robot))  # the nominal robot
        self.limits = Limits(self.sim.plant.plant, lay)
        self.names = contract.joint_names(lay)
        self.rng = np.random.default_rng(f.seed)
        self.watchdog = Watchdog(self.driver.watchdog_periods)
        self.counts = dict(
            periods=0,
            commands_applied=0,
            commands_missed=0,
            commands_late=0,
            commands_rejected=0,
            commands_dropped=0,
            status_dropped=0,
            status_delayed=0,
            status_resent=0,
            torque_clamped=0,
            watchdog_trips=0,
        )
        self.mode = contract.IDLE
        self.reason = ""
        self.pending = []
        self.bus.subscribe(self.ch[contract.COMMAND], lambda c, d: self.pending.append(d))
        self.rows = [] if out is not None else None
        self.scheduling = Scheduling(0 if lockstep else priority)
        self.success = collections.deque(maxlen=contract.SUCCESS_WINDOW)
        self._answered = 0  # periods answered in time among those in self.success

    # --- messages ---
    def _take_command(self, k_utime: int):
        """The command answering status ``k_utime`` among the pending ones, or None."""
        fresh = None
        for data in self.pending:
            try:
                cmd = contract.decode_command(data, self.n_m)
            except contract.Rejected:
                self.counts["commands_rejected"] += 1
                continue
            cut = self.faults.cut_commands
            if cut is not None and self.counts["commands_applied"] >= cut:
                self.counts["commands_dropped"] += 1
                continue
            if self.faults.drop_commands > 0 and self.rng.random() < self.faults.drop_commands:
                self.counts["commands_dropped"] += 1
                continue
            if cmd.status_utime == k_utime:
                fresh = cmd
            elif cmd.status_utime < k_utime:
                self.counts["commands_late"] += 1
                if cmd.mode != contract.MODE_CONTROL and fresh is None:
                    fresh = cmd  # a late safe law or finish is still obeyed
        self.pending.clear()
        return fresh

    def _publish(self, x, tau_e, u, q_d, k: int) -> None:
        t_us = contract.utime(self.sim.time)
        # Measured joint torque: the spring torque (link and motor entries) of an
        # elastic joint; a rigid joint reports its applied torque.
        tau = np.empty(self.n_m + self.n_e)
        tau[: self.n_m] = u
        tau[self._e_in_m] = tau_e
        tau[self.n_m :] = tau_e
        if self.faults.torque_offset:
            tau += self.faults.torque_offset
        rate = self._answered / len(self.success) if self.success else 0.0
        data = contract.encode_status(t_us, x, tau, u, q_d, self.mode, rate, self.n_m)
        f = self.faults
        self._sent = time.perf_counter()  # a delayed status is late in transit
        if f.drop_status > 0 and self.rng.random() < f.drop_status:
            self.counts["status_dropped"] += 1
            return
        if f.delay_status > 0 and self.rng.random() < f.delay_status:
            self.counts["status_delayed"] += 1
            time.sleep(f.delay_s)
        self.bus.publish(self.ch[contract.STATUS], data)
        if k % 100 == 0 or self.mode == contract.IDLE and k % 10 == 0:
            self.bus.publish(self.ch[contract.JOINTS], contract.encode_joints(t_us, self.names, x))
        self._last = data

    def _trip(self, reason: str) -> None:
        if self.mode not in (contract.REFLEX, contract.STOPPED):
            self.mode = contract.REFLEX
            self.reason = reason
            if not self.quiet:
                print(
                    f"ej-drake robot: safe law at t = {self.sim.time:.3f} s: {reason}", flush=True
                )

    # --- the loop ---
    def run(self) -> int:
        sim, h = self.sim, self.sim.period
        x = sim.measured()
        u = self.safe(x)
        q_d = np.array(sim.q0)
        sim.initialize(u)
        collector = QuietCollector()  # the collector out of the loop, run in its slack
        collector.start()
        self.scheduling.enter(receive_threads(self.bus))
        self._publish(x, sim.spring_torque(), u, q_d, 0)
        self._row(u, np.full(5 * self.n_m, np.nan))
        wall0 = time.perf_counter()
        k = 0
        stop_at = None
        code = 0
        last_cmd = None
        try:
            while True:
                t_us = contract.utime(sim.time)
                fresh = None
                if self.lockstep and self.mode not in (contract.REFLEX, contract.STOPPED):
                    idle = time.perf_counter()
                    while fresh is None:
                        wait(self.bus, time.perf_counter() + RESEND)
                        fresh = self._take_command(t_us)
                        if fresh is None and not self.pending:
                            if time.perf_counter() - idle > self.idle_timeout:
                                print(
                                    f"ej-drake robot: error: no command for {self.idle_timeout:g} "
                                    "s in lockstep; stopping",
                                    flush=True,
                                )
                                return 1
                            if time.perf_counter() - idle > RESEND * 0.99:
                                self.bus.publish(self.ch[contract.STATUS], self._last)
                                self.bus.publish(
                                    self.ch[contract.JOINTS],
                                    contract.encode_joints(t_us, self.names, x),
                                )
                                self.counts["status_resent"] += 1
                else:
                    # The deadline runs from the status's publication: a robot server
                    # that fell behind its own schedule (a loaded machine) still gives
                    # the controller its deadline x h to answer.
                    until = self._sent + self.driver.deadline * h
                    # under SCHED_FIFO: poll from the status's publication on
                    spin = (self._sent, until) if self.scheduling.active else None
                    while time.perf_counter() < until:
                        wait(self.bus, until, spin)
                        if self.pending:
                            fresh = self._take_command(t_us) or fresh
                            if fresh is not None:
                                break
                # --- the torque for [t_k, t_k + h] ---
                ok = False
                if fresh is not None and fresh.mode == contract.MODE_FINISHED and stop_at is None:
                    stop_at = sim.time + (0.0 if self.lockstep else 1.0)  # one run served
                if self.mode in (contract.REFLEX, contract.STOPPED):
                    u = self.safe(x)
                elif fresh is not None:
                    self.watchdog.fed()
                    if fresh.mode == contract.MODE_SAFE:
                        self._trip("the controller sent its safe law")
                        u = self.safe(x)
                    elif fresh.mode == contract.MODE_FINISHED:
                        self.mode = contract.STOPPED
                        self.reason = "the controller finished"
                        u = self.safe(x)
                        stop_at = sim.time + (0.0 if self.lockstep else 1.0)
                    else:
                        self.mode = contract.MOVE
                        u = fresh.u
                        q_d = fresh.desired[: self.n_m] if fresh.desired.size else q_d
                        last_cmd = fresh
                        ok = True
                        self.counts["commands_applied"] += 1
                elif self.mode == contract.IDLE:
                    u = self.safe(x)
                else:  # MOVE, no fresh command: hold the latest one
                    self.counts["commands_missed"] += 1
                    if self.watchdog.starve():
                        self.counts["watchdog_trips"] += 1
                        self._trip(f"no command for {self.watchdog.periods} periods (watchdog)")
                        u = self.safe(x)
                    else:
                        u = last_cmd.u
                if self.mode != contract.IDLE:
                    if len(self.success) == self.success.maxlen:
                        self._answered -= self.success[0]
                    self.success.append(ok)
                    self._answered += ok
                u, clamped = self.limits.clamp(u, None, h)
                self.counts["torque_clamped"] += int(clamped)
                sim.step(u)
                k += 1
                self.counts["periods"] = k
                x = sim.measured()
                bad = self.limits.violation(x)
                if bad is not None and self.mode == contract.MOVE:
                    self._trip(bad)
                self._row(u, last_cmd.desired if last_cmd is not None else None)
                collector.slack()
                self.scheduling.check()
                if not self.lockstep or self.mode in (contract.REFLEX, contract.STOPPED):
                    target = wall0 + k * h
                    now = time.perf_counter()
                    if now - target > 5 * h:  # far behind (a loaded machine): re-anchor
                        wall0 += now - target
                    # under SCHED_FIFO: the last part of the wait polls, so the status
                    # goes out on time (a sleeping thread wakes late)
                    spin = spin_window(target, h) if self.scheduling.active else None
                    while time.perf_counter() < target:
                        wait(self.bus, target, spin)
                self._publish(x, sim.spring_torque(), u, q_d, k)
                if stop_at is not None and sim.time >= stop_at - 1e-12:
                    break
                if sim.time >= sim.start + self.duration - 1e-12:
                    break
        except KeyboardInterrupt:
            code = 0
        finally:
            self.scheduling.leave()
            collector.stop()
        self.finish()
        return code

    def _row(self, u, desired) -> None:
        if self.rows is None:
            return
        d = np.full(5 * self.n_m, np.nan) if desired is None else np.asarray(desired)
        if d.size != 5 * self.n_m:
            d = np.full(5 * self.n_m, np.nan)
        self.rows.append((self.sim.time, self.sim.state(), d, np.asarray(u, float)))

    def summary(self) -> dict:
        return dict(
            self.counts,
            mode=int(self.mode),
            reason=self.reason,
            lockstep=self.lockstep,
            scheduling="lockstep" if self.lockstep else self.scheduling.policy,
        )

    def finish(self) -> None:
        s = self.summary()
        if not self.quiet:
            print(
                "ej-drake robot: "
                + ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in s.items() if k != "reason")
                + (f"; {self.reason}" if self.reason else ""),
                flush=True,
            )
        if self.out is not None:
            self._write(s)

    def _write(self, summary: dict) -> None:
        from ej_drake.scenario.run import RunLog, log_rows

        out = Path(self.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "robot.json").write_text(json.dumps(summary, indent=2))
        if not self.rows:
            return
        t = np.array([r[0] for r in self.rows])
        x = np.array([r[1] for r in self.rows])
        d = np.array([r[2] for r in self.rows])
        u = np.array([r[3] for r in self.rows])
        lay = self.sim.layout
        series = log_rows(self.sim.plant, t, x, d, u)
        log = RunLog(**series, measured=np.asarray(lay.measured), joint_names=list(lay.names))
        log.save_npz(out / "run.npz")


def _last_link_payload(robot, mass: float):
    """A Payload of ``mass`` kg at the child body of the robot's last joint."""
    from ej_drake.robot import JointLayout, Payload, make_multibody_plant

    mbp = make_multibody_plant(robot)
    lay = JointLayout.from_plant(mbp, robot)
    body = mbp.GetJointByName(lay.names[-1]).child_body().name()
    return Payload(mass=float(mass), body=body)
