"""Benchmark of Giusti's controllers and of a sampled Giusti experiment run.

Prints, measured in this process on the 7-DoF CENTAURO-like arm:

* ``control_step_us=X``: median time of one sampled fwd-ID/PB control step
  through Drake (the controller's periodic update, which computes the law and holds
  the torque, in the Table IV diagram, the cache invalidated by changing the root
  context time, so measured state, desired trajectory and Kalman estimate are
  re-evaluated too); beside it the
  paper's 0.14 ms (maximum, 1.8 GHz i5 robot PC) and Drake's
  SetPositionsAndVelocities + CalcInverseDynamics on the same arm.
* ``sawing_discrete_realtime_factor``: the same run with ``plant: discrete``
  (target >= 20).
* ``sawing_realtime_factor=Y``: simulated / wall time of the 20 s sawing run
  (Table II, Lambda 100/50/25 %) under fwd-ID/PB at 1 kHz with the discrete
  kinematic Kalman filter and sensor noise, with the integrator's statistics;
  beside it the same run with model-based derivatives
  (``sawing_model_derivatives_realtime_factor``, informative), and Drake's
  reference (``sawing_drake_reference_factor``): the same diagram, trajectory,
  sampling, saturation, noise, logging and integrator settings with a controller
  made of Drake C++ primitives (a MatrixGain motor PD with the gains of
  diagrams/centauro_arm_fast_pd.yaml, benchmarks/bench_plant.py), i.e. what this
  plant and integrator cost with a controller that costs nothing.

Targets: X <= 20, Y >= 10. Run: python benchmarks/bench_giusti.py [--no-sawing]
"""

from __future__ import annotations

import sys
import time

import numpy as np
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.analysis import Simulator

from ej_drake.scenario.schema import apply_simulator_config


def drake_inverse_dynamics_us(n_calls: int = 2000) -> float:
    from ej_drake.robot import load_robot, make_multibody_plant

    plant = make_multibody_plant(load_robot("centauro_arm"))
    ctx = plant.CreateDefaultContext()
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(ctx, forces)
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (n_calls, 2 * plant.num_positions()))
    a = rng.uniform(-1, 1, plant.num_velocities())
    times = np.empty(n_calls)
    for k in range(n_calls):
        t0 = time.perf_counter()
        plant.SetPositionsAndVelocities(ctx, x[k])
        plant.CalcInverseDynamics(ctx, a, forces)
        times[k] = time.perf_counter() - t0
    return 1e6 * float(np.median(times[n_calls // 10 :]))


def sawing_run(derivatives="estimate", reference=False, plant="continuous"):
    from ej_drake.papers.giusti.setup import variant
    from ej_drake.scenario import build_scenario, load_scenario

    v = variant(
        load_scenario("giusti_sawing_pdfc"),
        "fwd_idpb",
        controller={"derivatives": derivatives},
        plant=plant,
    )
    if reference:
        from bench_plant import primitive_pd

        pd = load_scenario("centauro_arm_fast_pd").scenario.controller
        built = build_scenario(v, controller=lambda model: primitive_pd(pd, model))
    else:
        built = build_scenario(v)
    sim = Simulator(built.diagram)
    apply_simulator_config(v.scenario.simulator, sim)
    ctx = sim.get_mutable_context()
    built.set_initial_conditions(ctx)
    sim.Initialize()
    T = v.scenario.duration
    t0, c0 = time.perf_counter(), time.process_time()
    sim.AdvanceTo(T)
    wall = time.perf_counter() - t0
    sawing_run.cpu = time.process_time() - c0
    return T, wall, sim.get_integrator()


def main():
    from ej_drake.papers.giusti.experiment import control_step_times

    step = 1e6 * control_step_times(5000)
    print(
        f"control_step_us={np.median(step):.1f}  (p90 {np.percentile(step, 90):.1f}, "
        f"max {step.max():.0f}; paper 140 us max on a 1.8 GHz i5; "
        f"Drake CalcInverseDynamics {drake_inverse_dynamics_us():.1f} us)"
    )
    if "--no-sawing" in sys.argv:
        return
    sawing_run(plant="discrete")  # warm-up (the discrete plant's compiled element)
    T, wall, it = sawing_run()
    print(
        f"sawing_realtime_factor={T / wall:.2f}  ({T:g} s simulated in {wall:.1f} s; "
        f"{it.get_num_steps_taken()} steps, {it.get_num_derivative_evaluations()} "
        f"derivative evaluations, {it.get_num_step_shrinkages_from_error_control()} "
        "error-control shrinkages)"
    )
    T, wall, _ = sawing_run(plant="discrete")
    print(
        f"sawing_discrete_realtime_factor={T / wall:.2f}  (CPU time {T / sawing_run.cpu:.2f}; "
        "plant: discrete, MultibodyPlant stepping at the 1 ms control period)"
    )
    # Beside it, the same run with model-based (15)-(16) derivatives instead of the
    # Kalman estimates (informative).
    T, wall, it = sawing_run("model")
    print(
        f"sawing_model_derivatives_realtime_factor={T / wall:.2f}  ({wall:.1f} s; "
        f"{it.get_num_steps_taken()} steps, {it.get_num_derivative_evaluations()} "
        "derivative evaluations)"
    )
    # Drake's reference: the plant, sampling and integrator with a C++ controller.
    T, wall, it = sawing_run(reference=True)
    print(
        f"sawing_drake_reference_factor={T / wall:.2f}  ({wall:.1f} s; "
        f"{it.get_num_steps_taken()} steps, {it.get_num_derivative_evaluations()} "
        "derivative evaluations; motor PD of Drake primitives, no Kalman filter)"
    )


if __name__ == "__main__":
    main()
