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
* ``block_step_us``: the same fused sample as the closed loop with several control
  periods per update runs it (``periods_per_update``: the stacks' compiled
  ``batch_samples`` called from a compiled loop, no Python call per sample).
* the largest deviation of the fused run's logged q from the modular one's.
* per run, the closed loop on the compiled plant under RK3 and semi-explicit
  Euler, at 1 and 10 control periods per update (``*_compiled_variant``), with
  each one's largest deviation from the RK3 one-period run.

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


def block_times(n: int = 4000, repeats: int = 5) -> np.ndarray:
    """Per-sample times (s) of the same fused sample run as the closed loop with
    several periods per update runs it: :func:`ej_drake.scenario.fused_kernels.batch_samples`
    for one copy called n times from a compiled loop (no Python call per sample),
    the noise row as drawn for the first; one figure per repeat (s per sample)."""
    from numba import njit

    from ej_drake.plant.compiled_parts import selection_index
    from ej_drake.plant.elastic_plant import measured_selection
    from ej_drake.scenario import fused_kernels as fk
    from ej_drake.scenario.fused_stack import BatchSampler

    built = build_scenario(with_changes("giusti_fast_fwd_idpb", plant="compiled"))
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    stack, lay = built.controller, built.plant.layout
    nz = 2 * lay.n + 2 * lay.n_elastic
    a = nz + lay.n_elastic
    b, c = a + stack.terms_size, a + stack.terms_size + stack.internal_size
    sel = selection_index(measured_selection(lay))
    sampler = BatchSampler.of([(stack, sel, a, b, c)])
    x = built.plant.output_port("closed_loop_state").Eval(
        built.plant.diagram.GetMyContextFromRoot(ctx)
    )
    out = np.array(x)
    sampler(1e-3, out)  # draws the noise row

    @njit
    def loop(n, out, args):
        for k in range(n):
            fk.batch_samples(1e-3 * (k + 1), out, *args)

    args = sampler.kernel_args
    loop(10, out.copy(), args)
    times = []
    for _ in range(repeats):
        work = out.copy()
        t0 = time.perf_counter()
        loop(n, work, args)
        times.append((time.perf_counter() - t0) / n)
    return np.array(times)


def variants(base, duration: float, repeats: int):
    """(label, wall rtf, CPU rtf, max |q - q of the first|) of the closed loop on the
    compiled plant: RK3 and semi-explicit Euler, 1 and 10 control periods per update,
    interleaved (medians of ``repeats``)."""
    settings = [
        ("rk3 M=1", {}),
        ("rk3 M=10", {"periods_per_update": 10}),
        ("seuler M=1", {"simulator__integration_scheme": "semi_explicit_euler"}),
        (
            "seuler M=10",
            {"simulator__integration_scheme": "semi_explicit_euler", "periods_per_update": 10},
        ),
    ]
    got = {label: [] for label, _ in settings}
    for _ in range(repeats):
        for label, changes in settings:
            got[label].append(realtime(with_changes(base, plant="compiled", **changes), duration))
    q0 = np.asarray(got["rk3 M=1"][-1][2].q)
    rows = []
    for label, runs in got.items():
        wall = float(np.median([r[0] for r in runs]))
        cpu = float(np.median([r[1] for r in runs]))
        rows.append((label, wall, cpu, float(np.abs(np.asarray(runs[-1][2].q) - q0).max())))
    return rows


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
    block = 1e6 * block_times()
    print(
        f"block_step_us={np.median(block):.1f}  (min {block.min():.1f} over {len(block)} "
        "repeats of 4000; the same fused sample inside the closed loop's compiled block, "
        "periods_per_update > 1: no Python call per sample)  ratio "
        f"kernel_step/block_step={np.median(kernel) / np.median(block):.2f}  (target <= 12 us)"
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
        print_variants(label, base, duration, args.repeats)


def print_variants(label, base, duration, repeats):
    for name, wall, cpu, dev in variants(base, duration, repeats):
        print(
            f"{label}_compiled_variant {name}: realtime_factor={wall:.2f} (CPU {cpu:.2f}); "
            f"max |q - q_rk3_M=1| = {dev:.1e} rad; closed loop, {duration:g} s, "
            f"median of {repeats}"
        )


if __name__ == "__main__":
    main()
