"""Sweep scaling benchmark: points per second with 1 and 2 local dask workers.

The same sweep (``--points`` points of Giusti's Table III payload scenario, ID/PB
with Kalman estimates and sensor noise at 1 kHz, discrete plant, ``--duration`` s
simulated each, payload x controller mass error) runs on a fresh LocalCluster of
1 and then of 2 worker processes (``ej_drake.sweep.run_sweep``). Points per second
are counted from the first submitted point to the last result, after every worker
has warmed up (imports, compiled kernels, the base scenario: once per worker);
the cluster's start-up is printed beside it. Efficiency = (points/s with 2
workers) / (2 x points/s with 1 worker); target >= 0.85 on 2 idle cores. The
machine's load average is printed: other processes on the cores lower the figure.

Also printed: one point's build and simulation time in this process (warm), to
show what a point costs besides the simulation, and each run's mean wall time per
point on its worker (it grows when other processes share the cores).

Run: python benchmarks/bench_sweep.py [--points 24] [--duration 4]
"""

import argparse
import copy
import os
import tempfile
import time
from pathlib import Path

from ej_drake.scenario import build_scenario, load_scenario, simulate
from ej_drake.scenario.schema import LoadedScenario
from ej_drake.sweep import load_sweep, run_sweep
from ej_drake.sweep.store import read_table

SWEEP = """\
title: scaling benchmark
base: giusti_payload_idpb
set: {{plant: discrete, duration: {duration}}}
axes:
  - {{path: payload.mass, values: [{masses}]}}
  - {{path: controller_mass_scale, values: [0.8, 1.0, 1.2]}}
metrics: [max_error_norm, diverged]
"""


def point_cost(duration: float):
    """(build s, simulate s) of one point in this process, after a warm-up run."""
    base = load_scenario("giusti_payload_idpb")
    sc = copy.deepcopy(base.scenario)
    sc.plant, sc.duration = "discrete", duration
    loaded = LoadedScenario(sc, base.path)
    simulate(build_scenario(loaded))  # warm-up
    t0 = time.perf_counter()
    built = build_scenario(loaded)
    t1 = time.perf_counter()
    simulate(built)
    return t1 - t0, time.perf_counter() - t1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=24, help="points (a multiple of 3)")
    ap.add_argument("--duration", type=float, default=4.0, help="simulated s per point")
    args = ap.parse_args()
    n_mass = max(1, args.points // 3)
    masses = ", ".join(f"{6.0 * k / max(n_mass - 1, 1):.4f}" for k in range(n_mass))
    load = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.yaml"
        path.write_text(SWEEP.format(duration=args.duration, masses=masses))
        loaded = load_sweep(path)
        n = len(loaded.points())
        build_s, sim_s = point_cost(args.duration)
        print(
            f"sweep benchmark: {n} points of giusti_payload_idpb (ID/PB, {args.duration:g} s "
            f"simulated each, discrete plant); load average before "
            f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores"
        )
        print(f"one point in this process (warm): build {build_s:.3f} s, simulate {sim_s:.3f} s")
        rate = {}
        for workers in (1, 2):
            t0 = time.perf_counter()
            info = run_sweep(
                loaded, Path(tmp) / f"out{workers}", workers=workers, progress=False, report=False
            )
            total = time.perf_counter() - t0
            if info["computed"] != n or info["failed"]:
                raise SystemExit(f"benchmark sweep did not run cleanly: {info}")
            rate[workers] = n / info["compute_s"]
            per_point = read_table(Path(tmp) / f"out{workers}").column("wall_time").to_numpy()
            print(
                f"{workers} worker{'s' if workers > 1 else ' '}: {rate[workers]:.2f} points/s "
                f"({info['compute_s']:.1f} s for {n} points after warm-up; {total:.1f} s "
                f"with cluster start and warm-up); a point took {per_point.mean():.3f} s on "
                "its worker (mean; longer than in this process when the cores are shared)"
            )
    eff = rate[2] / (2 * rate[1])
    load = os.getloadavg()
    print(
        f"efficiency at 2 workers: {eff:.2f} (target >= 0.85); load average after "
        f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"
    )


if __name__ == "__main__":
    main()
