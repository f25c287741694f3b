"""LCM benchmark: ej-drake robot and ej-drake control in two processes, real time.

1. The 7-DoF CENTAURO-like arm under Giusti's fwd-ID/PB with its kinematic Kalman
   filter at 1 kHz (diagrams/giusti_fast_fwd_idpb.yaml with ``plant: discrete``: the
   shipped continuous plant needs about 12 s of wall time per simulated second, a
   real robot cannot wait for it) for 60 s: the control latency (status received ->
   command published) median, p99 and max, the command success rate per 100 ms
   window (libfranka's figure), missed deadlines and watchdog trips, from the
   controller's timing.json. Targets on a 2-core machine: p99 <= 250 us, success
   >= 99.9 %, no watchdog trip.
2. The single elastic joint (diagrams/single_joint_step.yaml) at rising control
   rates, 5 s each: the largest rate at which the mean success rate stays >= 99.9 %.

Every run has its own LCM bus (udpm on a port of its own, ttl=0). Run:
python benchmarks/bench_lcm.py [--duration 60] [--rates 1000 2000 4000 8000]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
EJ = [sys.executable, "-m", "ej_drake.cli.main"]


def pair(scenario: Path, duration: float, tmp: Path, port: int) -> dict:
    url = f"udpm://239.255.76.67:{port}?ttl=0"
    with open(tmp / f"robot_{port}.txt", "w") as log:
        robot = subprocess.Popen(
            EJ + ["robot", str(scenario), "--lcm", url],
            stdout=log,
            stderr=log,
            cwd=tempfile.gettempdir(),
        )
    try:
        out = tmp / f"control_{port}"
        r = subprocess.run(
            EJ
            + ["control", str(scenario), "--lcm", url, "--duration", str(duration)]
            + ["--no-replay", "--out", str(out)],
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
    args = p.parse_args()
    print(f"cores: {os.cpu_count()}; load average: {os.getloadavg()}")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        arm = variant("giusti_fast_fwd_idpb", "plant: discrete", tmp)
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
            f"  targets: p99 <= 250 us {'ok' if lat['p99'] <= 250 else 'MISSED'}; success >= "
            f"99.9 % {'ok' if sr['mean'] >= 0.999 else 'MISSED'}; no watchdog trip "
            f"{'ok' if s['watchdog_trips'] == 0 else 'MISSED'}"
        )
        best = None
        for k, rate in enumerate(args.rates):
            h = 1.0 / rate
            one = variant("single_joint_step", f"control_period: {h!r}\nlog_period: {h!r}", tmp)
            s = pair(one, 5.0, tmp, 24000 + os.getpid() % 1000 + k)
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
