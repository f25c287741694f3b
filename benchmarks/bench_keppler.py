"""Benchmark of Keppler's controller (ej_drake.controllers.keppler) on the 4-DoF
Hand-Arm-like robot.

Prints
    control_step_us=X           median time of one controller step: the
                                KepplerController's motor_torque output port
                                Eval through Drake after its inputs changed
                                (FixValue invalidates the cache), modal damping
                                (Keppler (38)-(40)), over the measured states and
                                desired values logged every 1 ms along the
                                tracking run (diagrams/keppler_tracking.yaml)
    drake_inverse_dynamics_us=Z median MultibodyPlant.CalcInverseDynamics (float)
                                at the same states, after SetPositionsAndVelocities
                                (reference: one rigid-body inverse dynamics)
    eta_iterations_median=K     fixed-point iterations of (7) per step
    impact_realtime_factor=Y    simulated / wall time of the Keppler impact run
                                (ej_drake.papers.keppler.experiment, 2 s, Drake point
                                contact, 1 ms sampled control), median of 3
                                runs; wall time of AdvanceTo only (the CPU is
                                shared: the load average is printed beside it)
    impact_discrete_realtime_factor=W  the same run with plant: discrete
                                (SAP contact at the 1 ms step); target W >= 10

Run: /opt/ejvenv/bin/python benchmarks/bench_keppler.py
"""

from __future__ import annotations

import time

import numpy as np


def main():
    from pydrake.multibody.tree import MultibodyForces
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.primitives import VectorLogSink

    from ej_drake.controllers.keppler import KepplerController
    from ej_drake.papers.keppler import experiment as K
    from ej_drake.scenario import load_scenario
    from ej_drake.scenario.builder import build_scenario
    from ej_drake.scenario.schema import apply_simulator_config

    loaded = load_scenario("keppler_tracking")
    logs = {}

    def extra(builder, built):
        m = builder.AddNamedSystem(
            "log_measured",
            VectorLogSink(
                built.plant.diagram.GetOutputPort("measured_state").size(), publish_period=0.001
            ),
        )
        builder.Connect(built.plant.diagram.GetOutputPort("measured_state"), m.get_input_port())
        d = builder.AddNamedSystem(
            "log_des",
            VectorLogSink(built.source.GetOutputPort("desired").size(), publish_period=0.001),
        )
        builder.Connect(built.source.GetOutputPort("desired"), d.get_input_port())
        logs["m"], logs["d"] = m, d

    built = build_scenario(loaded, extra=extra)
    sim = Simulator(built.diagram)
    apply_simulator_config(built.scenario.simulator, sim)
    ctx = sim.get_mutable_context()
    built.set_initial_conditions(ctx)
    sim.Initialize()
    sim.AdvanceTo(built.scenario.duration)
    X = logs["m"].FindLog(ctx).data().T
    Dd = logs["d"].FindLog(ctx).data().T

    model = built.controller_model
    ctrl = KepplerController(model, built.scenario.controller)
    cc = ctrl.CreateDefaultContext()
    port = ctrl.GetOutputPort("motor_torque")
    mp, dp = ctrl.GetInputPort("measured_state"), ctrl.GetInputPort("desired")
    times, iters = [], []
    for k in range(len(X)):
        mp.FixValue(cc, X[k])
        dp.FixValue(cc, Dd[k])
        t0 = time.perf_counter()
        port.Eval(cc)
        times.append(time.perf_counter() - t0)
        iters.append(ctrl._fast.iterations if ctrl._fast is not None else -1)
    assert ctrl._fast is not None, "the compiled path was not used"

    plant = model.plant
    pc = plant.CreateDefaultContext()
    forces = MultibodyForces(plant)
    n = model.n_measured
    tid = []
    qdd = np.zeros(plant.num_velocities())
    for k in range(len(X)):
        q, qd = X[k, :n], X[k, 2 * n : 3 * n]
        plant.SetPositionsAndVelocities(pc, np.concatenate([q, qd]))
        t0 = time.perf_counter()
        plant.CalcInverseDynamics(pc, qdd, forces)
        tid.append(time.perf_counter() - t0)

    # Impact run three times (the CPU is shared): median realtime factor.
    import os

    rtfs, drtfs = [], []
    for _ in range(3):
        log, eps, _ = K._impact_run("keppler_hold")
        rtfs.append(log.t[-1] / log.wall_time)
        dlog, deps, _ = K._impact_run("keppler_hold", plant="discrete")
        drtfs.append(dlog.t[-1] / dlog.wall_time)
    rtf, drtf = float(np.median(rtfs)), float(np.median(drtfs))

    print(f"control_step_us={np.median(times) * 1e6:.1f}")
    print(f"drake_inverse_dynamics_us={np.median(tid) * 1e6:.1f}")
    print(
        f"eta_iterations_median={int(np.median(iters))} (max {max(iters)}, "
        f"{len(times)} states of the tracking run)"
    )
    print(
        f"impact_realtime_factor={rtf:.2f} (median of {', '.join(f'{r:.2f}' for r in rtfs)};"
        f" 2 s simulated; impact at {eps[0][0] if eps else float('nan'):.3f} s; load average "
        f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)"
    )
    print(
        f"impact_discrete_realtime_factor={drtf:.2f} (median of "
        f"{', '.join(f'{r:.2f}' for r in drtfs)}; plant: discrete, SAP contact at 1 ms; "
        f"impact at {deps[0][0] if deps else float('nan'):.3f} s; deviation of the hand's "
        f"link positions from the continuous run: max "
        f"{np.abs(dlog.q - log.q[: len(dlog.q)]).max():.2e} rad)"
    )


if __name__ == "__main__":
    main()
