"""Plant benchmark: simulated seconds per wall second, continuous and discrete.

10 s of the 7-DoF CENTAURO-like arm on Giusti's Table IV trajectory with the
baseline motor PD sampled at 1 kHz (diagrams/centauro_arm_fast_pd.yaml), in one
process:

* ``realtime_factor``: the continuous plant (the scenario as shipped), and Drake's
  reference ``drake_reference_factor``: the same plant with a controller made of
  Drake C++ primitives (a MatrixGain PD on [desired; measured_state], no gravity
  compensation) and the same sampling, saturation, logging and integrator;
* ``discrete_realtime_factor``: the same scenario with ``plant: discrete``
  (MultibodyPlant stepping at 1 ms with SAP, ej_drake/plant/discrete_plant.py),
  its ratio to ``realtime_factor``, wall and CPU time;
* ``compiled_realtime_factor``: the same scenario with ``plant: compiled`` (one
  discrete LeafSystem, Drake's RK3 stages at 1 ms in one numba kernel per period,
  ej_drake/plant/compiled_plant.py) with the scenario's control stack (on the
  compiled plant the fused stack runs inside the plant's update), its ratio
  to ``realtime_factor``, its deviation from the continuous run (which it equals to
  rounding: the shipped scenario is RK3 at a fixed 1 ms step), and the compiled
  plant's own cost: per simulated ms alone in a Simulator, and its kernel step
  called directly from Python (no Drake);
* the largest link-position deviation of each run from a tight continuous
  reference (error-controlled RK3, accuracy 1e-7, steps <= 1 ms) over the first
  ``--reference`` seconds;
* ``fixed_cost_us``: the wall time of one simulated millisecond of a diagram whose
  plant and controller do nothing (the continuous scenario's diagram with the
  controller replaced by a C++ zero source and ZeroTorque motors... see
  fixed_cost_us()).

Each plant runs ``--repeats`` times back to back (the machine's speed drifts); the
figures are medians, the best run beside them.

Targets: realtime_factor >= 10; discrete_realtime_factor >= 20, ratio >= 2,
discrete deviation <= 1e-4 rad. Run: python benchmarks/bench_plant.py [--duration 10]
"""

import argparse
import copy
import time

import numpy as np
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.primitives import MatrixGain

from ej_drake.controllers import registry
from ej_drake.scenario import build_scenario, load_scenario, scenarios_dir, simulate
from ej_drake.scenario.schema import LoadedScenario


def primitive_pd(spec, model):
    """u = Kp (q_d - theta_or_q) + Kd (qd_d - theta_dot_or_qd) as one MatrixGain."""
    n_m, n_e = model.n_measured, model.n_elastic
    lay = model.layout
    n_x = model.measured_state_size
    K = np.zeros((n_m, 5 * n_m + n_x))
    kp, kd = model.check_gain("kp", spec.kp), model.check_gain("kd", spec.kd)
    for k in range(n_m):
        K[k, k] = kp[k]
        K[k, n_m + k] = kd[k]
    for j, k in enumerate(lay.elastic_in_measured):
        K[k, 5 * n_m + n_m + j] = -kp[k]
        K[k, 5 * n_m + 2 * n_m + n_e + j] = -kd[k]
    for k in lay.rigid_in_measured:
        K[k, 5 * n_m + k] = -kp[k]
        K[k, 5 * n_m + n_m + n_e + k] = -kd[k]
    return _PrimitivePd(K, n_m, n_x)


def _PrimitivePd(K, n_m, n_x):
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import Multiplexer

    b = DiagramBuilder()
    mux = b.AddSystem(Multiplexer([5 * n_m, n_x]))
    gain = b.AddSystem(MatrixGain(K))
    b.Connect(mux.get_output_port(), gain.get_input_port())
    b.ExportInput(mux.get_input_port(0), "desired")
    b.ExportInput(mux.get_input_port(1), "measured_state")
    b.ExportOutput(gain.get_output_port(), "motor_torque")
    return b.Build()


def run(loaded, duration):
    """(simulated / wall, simulated / CPU, log) of one run of ``loaded``."""
    built = build_scenario(loaded, duration=duration)
    t0, c0 = time.perf_counter(), time.process_time()
    log = simulate(built, duration=duration)
    return duration / (time.perf_counter() - t0), duration / (time.process_time() - c0), log


def plant_alone_us(loaded, duration):
    """Wall time (us) per simulated millisecond of the scenario's plant alone: its
    motor torque fixed at the scenario's initial torque, the same integrator."""
    from pydrake.systems.analysis import Simulator

    from ej_drake.scenario.schema import apply_simulator_config

    built = build_scenario(loaded, duration=duration)
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    plant = built.plant
    pctx = plant.diagram.GetMyContextFromRoot(ctx)
    u0 = np.array(plant.diagram.GetInputPort("motor_torque").Eval(pctx))
    alone = plant.diagram.CreateDefaultContext()
    alone.SetTimeStateAndParametersFrom(pctx)
    plant.diagram.GetInputPort("motor_torque").FixValue(alone, u0)
    sim = Simulator(plant.diagram, alone)
    apply_simulator_config(loaded.scenario.simulator, sim)
    sim.Initialize()
    t0 = time.perf_counter()
    sim.AdvanceTo(duration)
    return 1e3 * (time.perf_counter() - t0) / duration


def compiled_kernel_us(loaded, steps=20000):
    """Wall time (us) of one call of the compiled plant's step (one 1 ms period: three
    derivative evaluations), from Python with no Drake in between; best of 3."""
    built = build_scenario(loaded, duration=1.0)
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    system = built.plant.motor_side
    z = np.array(system.state_of(system.GetMyContextFromRoot(ctx)))
    u = np.array(
        built.plant.input_port("motor_torque").Eval(built.plant.diagram.GetMyContextFromRoot(ctx))
    )
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(steps):
            system.step(z, u)
        best = min(best, (time.perf_counter() - t0) / steps * 1e6)
    return best


def batch_gain(loaded, K, duration=2.0, repeats=3):
    """Aggregate throughput of K copies in one batch (ej_drake.scenario.batch) over the
    same K runs one after another, all on the discrete plant (ratio of wall times,
    builds included; the median over ``repeats`` back-to-back pairs)."""
    from ej_drake.scenario.batch import build_batch, simulate_batch

    copies = []
    for k in range(K):
        sc = copy.deepcopy(loaded.scenario)
        sc.duration = duration
        sc.controller.kp = [kp * (1.0 + 0.05 * k) for kp in sc.controller.kp]  # distinct
        copies.append(LoadedScenario(sc, loaded.path))
    ratios = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for c in copies:
            simulate(build_scenario(c))
        alone = time.perf_counter() - t0
        t0 = time.perf_counter()
        simulate_batch(build_batch(copies))
        ratios.append(alone / (time.perf_counter() - t0))
    return float(np.median(ratios))


def with_plant(loaded, plant):
    sc = copy.deepcopy(loaded.scenario)
    sc.plant = plant
    return LoadedScenario(sc, loaded.path)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="back-to-back runs of each plant (medians are printed)",
    )
    ap.add_argument(
        "--reference", type=float, default=2.0, help="length (s) of the tight reference run"
    )
    args = ap.parse_args()
    T = args.duration
    loaded = load_scenario(scenarios_dir() / "centauro_arm_fast_pd.yaml")
    discrete = with_plant(loaded, "discrete")
    compiled = with_plant(loaded, "compiled")
    # The compiled plant alone (its motor_torque input fixed) and its kernel step: the
    # plant without the controller inside it (control_stack: modular); the compiled
    # run itself is the scenario's default, the closed loop.
    compiled_alone = with_plant(loaded, "compiled")
    compiled_alone.scenario.control_stack = "modular"
    for warm in (loaded, discrete, compiled):  # warm-up (numba caches)
        run(warm, 0.05)
    spec_type = type(loaded.scenario.controller)
    original = registry.controller_entry(spec_type)

    def reference_run():
        registry.add_builder(spec_type, primitive_pd)
        try:
            return run(loaded, T)
        finally:
            registry.add_builder(spec_type, original.builder, original.sampled, original.storage)

    # This VM's speed drifts by tens of percent over seconds: the continuous plant,
    # the discrete plant and Drake's reference run back to back, --repeats times;
    # each figure below is the median over the repeats (the best run beside it), a
    # ratio the median of the same repeat's ratios.
    runs, alone, cruns = [], [], []
    for _ in range(args.repeats):
        runs.append((run(loaded, T), run(discrete, T), reference_run()))
        cruns.append(run(compiled, T))
        alone.append(
            (
                plant_alone_us(loaded, 2.0),
                plant_alone_us(discrete, 2.0),
                plant_alone_us(compiled_alone, 2.0),
            )
        )
    log, dlog, ref_log = runs[0][0][2], runs[0][1][2], runs[0][2][2]
    med = lambda xs: float(np.median(xs))  # noqa: E731
    ours, ours_cpu = med([c[0] for c, _, _ in runs]), med([c[1] for c, _, _ in runs])
    disc, disc_cpu = med([d[0] for _, d, _ in runs]), med([d[1] for _, d, _ in runs])
    ref = med([r[0] for _, _, r in runs])
    ratio = med([d[0] / c[0] for c, d, _ in runs])
    ratio_ref = med([c[0] / r[0] for c, _, r in runs])
    best = (max(c[0] for c, _, _ in runs), max(d[0] for _, d, _ in runs))
    samples = "; ".join(f"{c[0]:.2f}/{d[0]:.2f}/{r[0]:.2f}" for c, d, r in runs)
    # Accuracy against a tight error-controlled continuous run.
    tight = copy.deepcopy(loaded.scenario)
    tight.simulator = SimulatorConfig(
        integration_scheme="runge_kutta3", accuracy=1e-7, max_step_size=1e-3
    )
    R = min(args.reference, T)
    tight_log = simulate(build_scenario(LoadedScenario(tight, loaded.path), duration=R), duration=R)
    k = len(tight_log.t)
    dev = np.abs(log.q[:k] - tight_log.q).max()
    ddev = np.abs(dlog.q[:k] - tight_log.q).max()
    # Per simulated ms: everything but the plant = the run minus the plant alone (the
    # plant alone measured in the same repeat; medians over the repeats).
    fixed = med([1e3 / c[0] - a[0] for (c, _, _), a in zip(runs, alone)])
    fixed_d = med([1e3 / d[0] - a[1] for (_, d, _), a in zip(runs, alone)])
    alone_us = (med([a[0] for a in alone]), med([a[1] for a in alone]))
    err = np.linalg.norm(log.error, axis=1).max()
    err_ref = np.linalg.norm(ref_log.error, axis=1).max()
    print(f"scenario=centauro_arm_fast_pd duration={T}s control=1kHz")
    err_d = np.linalg.norm(dlog.error, axis=1).max()
    print(
        f"max_error_norm ours={err:.4f} rad, discrete={err_d:.4f} rad, reference (no gravity "
        f"comp.)={err_ref:.4f} rad"
    )
    print(
        f"integrator={loaded.scenario.simulator.integration_scheme} "
        f"error_control={loaded.scenario.simulator.use_error_control}; "
        f"max_deviation_from_tight_reference_rad: continuous={dev:.2e}, discrete={ddev:.2e} "
        f"(first {R:g} s)"
    )
    print(f"realtime_factor={ours:.2f}  (CPU time {ours_cpu:.2f}; best {best[0]:.2f})")
    print(f"discrete_realtime_factor={disc:.2f}  (CPU time {disc_cpu:.2f}; best {best[1]:.2f})")
    print(f"discrete_over_continuous={ratio:.2f}  (runs continuous/discrete/reference: {samples})")
    print(f"drake_reference_factor={ref:.2f}")
    print(f"ratio_ours_over_reference={ratio_ref:.2f}")
    comp = med([c[0] for c in cruns])
    comp_cpu = med([c[1] for c in cruns])
    comp_ratio = med([k[0] / c[0] for (c, _, _), k in zip(runs, cruns)])
    clog = cruns[0][2]
    cdev = np.abs(clog.q[:k] - tight_log.q).max()
    c_vs_cont = np.abs(np.asarray(clog.q) - np.asarray(log.q)).max()
    print(
        f"compiled_realtime_factor={comp:.2f}  (CPU time {comp_cpu:.2f}; best "
        f"{max(c[0] for c in cruns):.2f}); compiled_over_continuous={comp_ratio:.2f}; "
        f"deviation from the continuous run {c_vs_cont:.1e} rad, from the tight "
        f"reference {cdev:.2e} rad"
    )
    fixed_c = med([1e3 / c[0] - a[2] for c, a in zip(cruns, alone)])
    print(
        f"compiled_plant_alone_us={med([a[2] for a in alone]):.1f} per simulated ms (one "
        f"update; MultibodyPlant discrete {alone_us[1]:.1f}, continuous {alone_us[0]:.1f}); "
        f"its kernel step from Python {compiled_kernel_us(compiled_alone):.1f} us; everything "
        f"but the plant {fixed_c:.1f} us"
    )
    print(
        f"fixed_cost_us={fixed:.1f} (continuous), {fixed_d:.1f} (discrete): wall time per "
        "simulated ms of everything but the plant (run minus plant alone; the plant alone "
        f"{alone_us[0]:.1f} and {alone_us[1]:.1f} us)"
    )
    gains = {K: batch_gain(discrete, K, repeats=args.repeats) for K in (4, 8)}
    print(
        "batch_throughput_gain="
        + ", ".join(f"{g:.2f} (K={K})" for K, g in gains.items())
        + ": K copies in one Diagram and MultibodyPlant against K runs alone (build "
        "included)"
    )
    print(
        f"targets: realtime_factor>=10 {'met' if ours >= 10 else 'NOT met'}; "
        f"discrete>=20 {'met' if disc >= 20 else 'NOT met'}; ratio>=2 "
        f"{'met' if ratio >= 2 else 'NOT met'}; deviation<=1e-4 "
        f"{'met' if ddev <= 1e-4 else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
