"""Memory benchmark: peak resident memory of ``ej-drake run`` against simulated time.

The 7-DoF CENTAURO-like arm holding its posture under the motor PD at 1 kHz
(diagrams/centauro_arm_hold.yaml), on the continuous plant (as shipped) and with
``plant: discrete``, each run in its own subprocess (``ej-drake run FILE
--duration T``: simulation, metrics.json, run.npz and the figures), for T = 60,
300 and 1200 s. Printed per plant: the peak resident set size (the child's
``ru_maxrss``) at each T and the slope of a least-squares line through them, MB per
simulated second, beside the wall time of each run.

A run's log moves to disk every 4 MB (ej_drake/scenario/logstore.py), so the peak
should not grow with T. Target: slope < 0.05 MB per simulated second for both
plants. Run: python benchmarks/bench_memory.py [--durations 60 300 1200]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: The scenario: the shipped 7-DoF hold, on either plant.
SCENARIO = """\
description: "7-DoF arm holds its posture, motor PD + gravity at 1 kHz (memory benchmark)"
robot: centauro_arm
trajectory: !Hold {{positions: [0.2, -0.2, 0.3, -1.4, 0.3, -0.6, 0.0]}}
controller: !MotorPd
  kp: [1500.0, 1500.0, 1500.0, 1500.0, 300.0, 300.0, 100.0]
  kd: [100.0, 100.0, 100.0, 100.0, 20.0, 20.0, 5.0]
control_period: 0.001
duration: 2.0
plant: {plant}
"""


def write_scenario(folder: Path, plant: str) -> Path:
    path = Path(folder) / f"arm_hold_{plant}.yaml"
    path.write_text(SCENARIO.format(plant=plant))
    return path


def ej_drake_command() -> list:
    """``ej-drake`` of this interpreter's environment."""
    exe = Path(sys.executable).with_name("ej-drake")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "ej_drake.cli.main"]


def peak_rss_mb(argv: list, timeout: float = 3600.0, cwd=None) -> tuple:
    """Run ``argv`` in a subprocess; (its peak resident memory in MB from
    ``ru_maxrss``, its exit code, its stderr, wall time in s)."""
    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as err:
        p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=err, cwd=cwd)
        deadline = time.monotonic() + timeout
        while True:
            pid, status, usage = os.wait4(p.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() > deadline:
                p.kill()
                pid, status, usage = os.wait4(p.pid, 0)
                break
            time.sleep(0.05)
        p.returncode = os.waitstatus_to_exitcode(status)
        err.seek(0)
        stderr = err.read().decode(errors="replace")
    return usage.ru_maxrss / 1024.0, p.returncode, stderr, time.perf_counter() - t0


def run_peak(scenario: Path, duration: float, out: Path) -> tuple:
    argv = ej_drake_command() + [
        "run",
        str(scenario),
        "--duration",
        f"{duration:g}",
        "--out",
        str(out),
    ]
    rss, code, stderr, wall = peak_rss_mb(argv)
    if code != 0:
        raise RuntimeError(f"{' '.join(argv)} exited {code}: {stderr.strip()[-400:]}")
    return rss, wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--durations", type=float, nargs="+", default=[60.0, 300.0, 1200.0])
    ap.add_argument("--plants", nargs="+", default=["continuous", "discrete"])
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-memory-") as tmp:
        tmp = Path(tmp)
        for plant in args.plants:
            scenario = write_scenario(tmp, plant)
            peaks = []
            for T in args.durations:
                rss, wall = run_peak(scenario, T, tmp / f"{plant}_{T:g}")
                peaks.append(rss)
                print(
                    f"{plant}: T = {T:g} s  peak_rss_mb={rss:.1f}  wall={wall:.1f} s "
                    f"(realtime factor {T / wall:.1f})",
                    flush=True,
                )
            slope = float(np.polyfit(args.durations, peaks, 1)[0])
            verdict = "met" if slope < 0.05 else "NOT met"
            print(
                f"{plant}: slope_mb_per_simulated_s={slope:.4f} (target < 0.05: {verdict}); "
                f"peak {min(peaks):.1f} .. {max(peaks):.1f} MB",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
