"""Benchmark of the fused control stack (ej_drake/scenario/fused_stack.py) against
the modular diagram, measured in one process, ratios printed beside the figures.

* ``control_step_us``: median wall time of one control period's work through Drake
  on the 7-DoF arm under Giusti's fwd-ID/PB with the Kalman filter and sensor noise
  (diagrams/giusti_fast_fwd_idpb.yaml): the fused stack's periodic update, against
  the modular stack's updates of the same period (the controller's and the
  filter's; the measured state, desired signal and estimate re-evaluated, the
  cache invalidated by a new context time each call, as in
  ej_drake.papers.giusti.experiment.control_step_times). Target: <= 12 us.
* ``realtime_factor``: simulated / wall time of the 7-DoF arm under the motor PD +
  gravity at 1 kHz on Giusti's Table IV trajectory (diagrams/centauro_arm_fast_pd.yaml,
  ``--duration`` s, default 10) and of Giusti's sawing run (fwd-ID/PB, Kalman
  filter, noise, 20 s; bench_giusti.py's), each on the continuous plant and the
  discrete plant (and ``plant: compiled`` where this checkout has it), with the
  fused and the modular stack, and the fused / modular ratio. Issue 26's targets
  (with the compiled plant): >= 30x for the arm, >= 20x for sawing.
* ``kernel_step_us``: the same fused sample called without Drake
  (``FusedControlStack.kernel_step``), as the closed loop on the compiled plant and
  ``ej-drake control`` run it.
* the largest deviation of the fused run's logged q from the modular one's.

Each setting runs ``--repeats`` times (default 3), fused and modular interleaved
(the machine's speed drifts); the medians of wall and CPU time are printed.
Run: python benchmarks/bench_fused.py [--duration 10] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ej_drake.errors import ScenarioError
from ej_drake.papers.giusti.setup import variant
from ej_drake.scenario import build_scenario, load_scenario, simulate
from ej_drake.scenario.changes import with_changes


def step_times(stack: str, n: int = 4000) -> np.ndarray:
    """Per-period times (s) of the control stack's updates (module docstring)."""
    built = build_scenario(with_changes("giusti_fast_fwd_idpb", control_stack=stack))
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    systems = [built.controller] + ([built.estimator] if built.estimator is not None else [])
    pairs = [(s, s.GetMyContextFromRoot(ctx)) for s in systems]
    times, cpu = np.empty(n), np.empty(n)
    for k in range(n):
        ctx.SetTime(1e-6 * (k + 1))  # invalidates every time-dependent cache entry
        t0, c0 = time.perf_counter(), time.process_time()
        for system, sctx in pairs:
            system.EvalUniquePeriodicDiscreteUpdate(sctx)
        times[k], cpu[k] = time.perf_counter() - t0, time.process_time() - c0
    step_times.cpu = cpu[n // 10 :]  # CPU time of the same steps (s)
    return times[n // 10 :]


def kernel_times(n: int = 4000) -> np.ndarray:
    """Per-period times (s) of the fused stack's compiled sample called without Drake
    (FusedControlStack.kernel_step): what the closed loop on the compiled plant and
    the controller process of ``ej-drake control`` run each period."""
    built = build_scenario(with_changes("giusti_fast_fwd_idpb", control_stack="fused"))
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    stack = built.controller
    pctx = built.plant.diagram.GetMyContextFromRoot(ctx)
    x = np.array(built.plant.output_port("measured_state").Eval(pctx))
    m = built.plant.layout.n_measured
    u, d, r = np.zeros(m), np.zeros(5 * m), np.zeros(0)
    q0 = np.array(
        built.source.GetOutputPort("desired").Eval(built.source.GetMyContextFromRoot(ctx))
    )
    s = stack.initial_internal_state(0.0, x, q0[:m])
    s_next = np.zeros_like(s)
    times = np.empty(n)
    for k in range(n):
        t = 1e-3 * (k + 1)
        t0 = time.perf_counter()
        stack.kernel_step(t, t, x, u, d, s, s_next, r)
        times[k] = time.perf_counter() - t0
        s, s_next = s_next, s
    return times[n // 10 :]


def realtime(loaded, duration: float):
    """(simulated / wall time, simulated / CPU time, log) of one run."""
    built = build_scenario(loaded, duration=duration)
    t0, c0 = time.perf_counter(), time.process_time()
    log = simulate(built, duration=duration)
    return duration / (time.perf_counter() - t0), duration / (time.process_time() - c0), log


def sawing():
    return variant(
        load_scenario("giusti_sawing_pdfc"), "fwd_idpb", controller={"derivatives": "estimate"}
    )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0, help="arm run length (s)")
    ap.add_argument("--sawing-duration", type=float, default=20.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps-only", action="store_true", help="only control_step_us")
    args = ap.parse_args()

    for stack in ("fused", "modular"):  # warm-up: numba caches, Drake's first build
        simulate(
            build_scenario(
                with_changes("giusti_fast_fwd_idpb", control_stack=stack), duration=0.05
            ),
            duration=0.05,
        )
    fused = 1e6 * step_times("fused")
    fused_cpu = 1e6 * step_times.cpu
    modular = 1e6 * step_times("modular")
    modular_cpu = 1e6 * step_times.cpu
    print(
        f"control_step_us={np.median(fused):.1f}  (p90 {np.percentile(fused, 90):.1f}; "
        "fused stack, Giusti fwd-ID/PB + Kalman + noise, 7-DoF)  "
        f"modular_step_us={np.median(modular):.1f}  "
        f"(p90 {np.percentile(modular, 90):.1f}; controller + filter updates)  "
        f"ratio modular/fused={np.median(modular) / np.median(fused):.2f}  (target <= 12 us; "
        f"CPU time: fused {np.median(fused_cpu):.1f} us, modular {np.median(modular_cpu):.1f} us)"
    )
    kernel = 1e6 * kernel_times()
    print(
        f"kernel_step_us={np.median(kernel):.1f}  (p90 {np.percentile(kernel, 90):.1f}; the "
        "same fused sample called without Drake, as the closed loop on the compiled plant "
        f"and ej-drake control run it)  ratio control_step/kernel_step="
        f"{np.median(fused) / np.median(kernel):.2f}  (target <= 12 us)"
    )
    if args.steps_only:
        return
    runs = [
        ("arm", load_scenario("centauro_arm_fast_pd"), args.duration),
        ("sawing", sawing(), args.sawing_duration),
    ]
    for label, base, duration in runs:
        for plant in ("continuous", "discrete", "compiled"):
            runs = {"fused": [], "modular": []}
            try:
                for _ in range(args.repeats):  # interleaved: the machine's speed drifts
                    for stack in runs:
                        loaded = with_changes(base, plant=plant, control_stack=stack)
                        runs[stack].append(realtime(loaded, duration))
            except ScenarioError as err:
                print(f"{label} plant={plant}: not available here ({str(err).splitlines()[0]})")
                continue
            wall = {k: float(np.median([r[0] for r in v])) for k, v in runs.items()}
            cpu = {k: float(np.median([r[1] for r in v])) for k, v in runs.items()}
            dev = float(np.max(np.abs(runs["fused"][-1][2].q - runs["modular"][-1][2].q)))
            kind = "closed loop" if plant == "compiled" else "fused"  # the stack in the plant
            print(
                f"{label}_{plant}_realtime_factor {kind}={wall['fused']:.2f} "
                f"modular={wall['modular']:.2f}  ratio fused/modular="
                f"{wall['fused'] / wall['modular']:.2f}  (CPU time: fused {cpu['fused']:.2f}, "
                f"modular {cpu['modular']:.2f}, ratio {cpu['fused'] / cpu['modular']:.2f}; "
                f"max |q_fused - q_modular| = {dev:.1e} rad; {duration:g} s simulated, "
                f"median of {args.repeats})"
            )


if __name__ == "__main__":
    main()
