"""LCM benchmark: ej-drake robot and ej-drake control in two processes, real time.

1. The 7-DoF CENTAURO-like arm under Giusti's fwd-ID/PB with its kinematic Kalman
   filter at 1 kHz (diagrams/giusti_fast_fwd_idpb.yaml with ``plant: compiled``, or
   ``--robot-plant discrete``: the shipped continuous plant needs about 12 s of
   wall time per simulated second, a real robot cannot wait for it) for 60 s: the
   control latency (status received -> command published) median, p99 and max,
   the command success rate per 100 ms window (libfranka's figure), missed
   deadlines and watchdog trips, from the controller's timing.json. Targets on a
   2-core machine: p99 <= 250 us, success >= 99.9 %, no watchdog trip.
2. The single elastic joint (diagrams/single_joint_step.yaml, the same plant mode)
   at rising control rates, 5 s each: the largest rate at which the mean success
   rate stays >= 99.9 %.

Every run has its own LCM bus (udpm on a port of its own, ttl=0). Before each
figure the benchmark measures a reference in the same conditions: a trivial echo
pair in two Python processes (a 1 kHz publisher of the 7-DoF status and an echo
that decodes it and publishes a command, no plant, no controller: the contract's
Python floor on this machine). On a machine other work loads, quote the ratios.
Run: python benchmarks/bench_lcm.py [--duration 60] [--rates 1000 2000 4000 8000]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
EJ = [sys.executable, "-m", "ej_drake.cli.main"]


#: Extra arguments of both commands (--rt-priority P when given).
EXTRA: list = []


def pair(scenario: Path, duration: float, tmp: Path, port: int) -> dict:
    url = f"udpm://239.255.76.67:{port}?ttl=0"
    with open(tmp / f"robot_{port}.txt", "w") as log:
        robot = subprocess.Popen(
            EJ + ["robot", str(scenario), "--lcm", url] + EXTRA,
            stdout=log,
            stderr=log,
            cwd=tempfile.gettempdir(),
        )
    try:
        out = tmp / f"control_{port}"
        r = subprocess.run(
            EJ
            + ["control", str(scenario), "--lcm", url, "--duration", str(duration)]
            + ["--no-replay", "--out", str(out)]
            + EXTRA,
            capture_output=True,
            text=True,
            timeout=max(600, 20 * duration),
            cwd=tempfile.gettempdir(),
        )
    finally:
        robot.send_signal(signal.SIGTERM)
        robot.wait(timeout=120)
    if r.returncode not in (0, 1) or not (out / "timing.json").is_file():
        raise SystemExit(f"control failed: {r.stdout}{r.stderr}")
    if r.returncode == 1:  # stopped for safety (a watchdog): its figures still count
        print(f"  (stopped: {r.stdout.strip().splitlines()[-1]})")
    return json.loads((out / "timing.json").read_text())


def _echo_bus(url: str, priority: int):
    """The echo's bus; under SCHED_FIFO with its receive thread if priority > 0."""
    import lcm

    if priority <= 0:
        return lcm.LCM(url)
    from ej_drake.hardware.bus import connect, receive_threads
    from ej_drake.hardware.realtime import Scheduling

    bus = connect(url)
    Scheduling(priority).enter(receive_threads(bus))
    return bus


def echo_robot(url: str, duration: float, h: float, out: Path, priority: int = 0) -> None:
    """The reference's robot: a 7-DoF status every h s (paced like ej-drake robot);
    per period whether the command answering it came within 0.5 h of publication."""

    from ej_drake.hardware import contract
    from ej_drake.hardware.bus import wait

    bus = _echo_bus(url, priority)
    got = []
    bus.subscribe("EJ_COMMAND", lambda c, d: got.append(d))
    n_m = n_e = 7
    x, tau, u = np.zeros(2 * (n_m + n_e)), np.zeros(n_m + n_e), np.zeros(n_m)
    ok = []
    wall0 = time.perf_counter() + 2.0  # the echo subscribes meanwhile
    for k in range(int(round(duration / h))):
        target = wall0 + k * h
        while time.perf_counter() < target:
            wait(bus, target)
        got.clear()
        data = contract.encode_status(k * 1000, x, tau, u, u, contract.MOVE, 1.0, n_m)
        bus.publish("EJ_STATUS", data)
        until = time.perf_counter() + 0.5 * h
        fresh = False
        while not fresh and time.perf_counter() < until:
            wait(bus, until)
            fresh = any(contract.decode_command(d, n_m).status_utime == k * 1000 for d in got)
        ok.append(fresh)
    bus.publish("EJ_STATUS", b"stop")
    per = int(round(0.1 / h))
    windows = [float(np.mean(ok[i : i + per])) for i in range(0, len(ok), per)]
    out.write_text(json.dumps(dict(success_mean=float(np.mean(windows)), min=min(windows))))


def echo_control(url: str, out: Path, priority: int = 0) -> None:
    """The reference's controller: decode each status, publish a command answering
    it; the latency (received -> published) as ej-drake control measures it."""

    from ej_drake.hardware import contract
    from ej_drake.hardware.bus import wait

    bus = _echo_bus(url, priority)
    inbox = []
    bus.subscribe("EJ_STATUS", lambda c, d: inbox.append((d, time.perf_counter())))
    lat, desired, stop = [], np.zeros(35), False
    while not stop:
        wait(bus, time.perf_counter() + 30.0)
        while inbox:
            data, arrival = inbox.pop(0)
            if data == b"stop":
                stop = True
                break
            st = contract.decode_status(data, 7, 7)
            cmd = contract.encode_command(st.utime, st.u, desired)
            bus.publish("EJ_COMMAND", cmd)
            lat.append(time.perf_counter() - arrival)
    lat = np.asarray(lat) * 1e6
    out.write_text(
        json.dumps(
            dict(
                median=float(np.median(lat)),
                p99=float(np.percentile(lat, 99)),
                max=float(lat.max()),
            )
        )
    )


def echo(duration: float, tmp: Path, port: int) -> dict:
    """The reference pair (module docstring) for ``duration`` s at 1 kHz."""
    url = f"udpm://239.255.76.67:{port}?ttl=0"
    me = [sys.executable, str(Path(__file__).resolve())]
    ctl = subprocess.Popen(me + ["--echo-control", url, str(tmp / "echo_c.json")] + EXTRA)
    robot = subprocess.run(
        me + ["--echo-robot", url, str(duration), str(tmp / "echo_r.json")] + EXTRA, timeout=600
    )
    ctl.wait(timeout=60)
    if robot.returncode or ctl.returncode:
        raise SystemExit("the echo reference failed")
    r = json.loads((tmp / "echo_r.json").read_text())
    r.update(json.loads((tmp / "echo_c.json").read_text()))
    print(
        f"  reference echo, {duration:g} s: latency median {r['median']:.0f} us, p99 "
        f"{r['p99']:.0f} us, max {r['max']:.0f} us; success/100 ms min {100 * r['min']:.2f} %, "
        f"mean {100 * r['success_mean']:.3f} %"
    )
    return r


def variant(name: str, extra: str, tmp: Path) -> Path:
    """The shipped scenario ``name`` with the top-level keys of ``extra`` (one
    ``key: value`` per line) replacing its own."""
    text = (REPO / "diagrams" / f"{name}.yaml").read_text()
    text = text.replace("file: data/", f"file: {REPO / 'diagrams' / 'data'}/")
    keys = {line.split(":", 1)[0] for line in extra.splitlines() if ":" in line}
    text = "\n".join(line for line in text.splitlines() if line.split(":", 1)[0] not in keys)
    path = tmp / f"{name}_{abs(hash(extra)) % 10**6}.yaml"
    path.write_text(text + "\n" + extra + "\n")
    return path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--rates", type=float, nargs="+", default=[1000, 2000, 4000, 8000])
    p.add_argument("--echo-robot", nargs=3, metavar=("URL", "S", "OUT"), help=argparse.SUPPRESS)
    p.add_argument("--echo-control", nargs=2, metavar=("URL", "OUT"), help=argparse.SUPPRESS)
    p.add_argument("--reference", type=float, default=10.0, help="echo reference length (s)")
    p.add_argument(
        "--robot-plant",
        choices=("compiled", "discrete"),
        default="compiled",
        help="the simulated robot's plant mode (the scenario's plant key, both commands)",
    )
    p.add_argument(
        "--rt-priority",
        type=int,
        default=None,
        help="passed to both commands (and the echo runs under it); default: theirs",
    )
    args = p.parse_args()
    priority = args.rt_priority or 0
    if args.echo_robot:
        url, duration, out = args.echo_robot
        return echo_robot(url, float(duration), 1e-3, Path(out), priority)
    if args.echo_control:
        return echo_control(args.echo_control[0], Path(args.echo_control[1]), priority)
    if args.rt_priority is not None:
        EXTRA.extend(["--rt-priority", str(args.rt_priority)])
    print(f"cores: {os.cpu_count()}; load average: {os.getloadavg()}")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        arm = variant("giusti_fast_fwd_idpb", f"plant: {args.robot_plant}", tmp)
        print(f"robot plant: {args.robot_plant}")
        ref = echo(args.reference, tmp, 25000 + os.getpid() % 1000)
        s = pair(arm, args.duration, tmp, 23000 + os.getpid() % 1000)
        lat, sr = s["latency_us"], s["success_rate"]
        print(
            f"7-DoF fwd-ID/PB + Kalman, 1 kHz, {args.duration:g} s: latency median "
            f"{lat['median']:.0f} us, p99 {lat['p99']:.0f} us, max {lat['max']:.0f} us; "
            f"success/100 ms min {100 * sr['min']:.2f} %, mean {100 * sr['mean']:.3f} %; "
            f"missed deadlines {s['missed_deadlines']}; watchdog trips {s['watchdog_trips']}; "
            f"longest gap {s['longest_gap_ms']:.2f} ms"
        )
        print(
            f"  ratio to the reference echo: latency median x{lat['median'] / ref['median']:.1f}, "
            f"p99 x{lat['p99'] / ref['p99']:.1f}; load average after: {os.getloadavg()}"
        )
        print(
            f"  targets: p99 <= 250 us {'ok' if lat['p99'] <= 250 else 'MISSED'}; success >= "
            f"99.9 % {'ok' if sr['mean'] >= 0.999 else 'MISSED'}; no watchdog trip "
            f"{'ok' if s['watchdog_trips'] == 0 else 'MISSED'}"
        )
        best = None
        for k, rate in enumerate(args.rates):
            h = 1.0 / rate
            keys = f"control_period: {h!r}\nlog_period: {h!r}\nplant: {args.robot_plant}"
            one = variant("single_joint_step", keys, tmp)
            s = pair(one, 5.0, tmp, 24000 + os.getpid() % 1000 + k)
            if not s["periods"]:
                print(f"single joint at {rate:.0f} Hz: no status answered")
                continue
            mean = s["success_rate"]["mean"]
            print(
                f"single joint at {rate:.0f} Hz: success mean {100 * mean:.3f} %, min "
                f"{100 * s['success_rate']['min']:.1f} %; latency p99 "
                f"{s['latency_us']['p99']:.0f} us"
            )
            if mean >= 0.999:
                best = rate
        print(f"largest rate with success >= 99.9 %: {best:.0f} Hz" if best else "none")


if __name__ == "__main__":
    main()
