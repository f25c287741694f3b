"""Benchmark of the dynamics core's float (numba) path against Drake.

Median time per call, measured in this process:
  * on the 7-DoF robot (models/centauro_arm; a random 7-joint chain if the
    model cannot be loaded): ID, NE*, EJNEA (2nd order), forward-dynamics
    derivatives (qdd, q3), and Drake's SetPositionsAndVelocities +
    CalcInverseDynamics (MultibodyForces filled once, outside the loop);
  * EJNEA on random chains of 7, 14, 28 and 56 joints.

Prints ``ejnea_over_drake_id=R`` and ``scaling_56_over_7=S``
(targets R <= 3, S <= 10). Run: python benchmarks/bench_dynamics.py
"""

from __future__ import annotations

import sys
import time

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    MultibodyForces,
    RevoluteJoint,
    SpatialInertia,
)

import ej_drake.dynamics as dyn


def median_us(fn, n_inner=200, n_outer=25):
    """Median over n_outer batches of the per-call time of fn() in microseconds."""
    fn()  # warm up (compilation, caches)
    times = []
    for _ in range(n_outer):
        t0 = time.perf_counter()
        for _ in range(n_inner):
            fn()
        times.append((time.perf_counter() - t0) / n_inner)
    return float(np.median(times)) * 1e6


def random_chain(n, seed=0):
    rng = np.random.default_rng(seed)
    plant = MultibodyPlant(0.0)
    parent = plant.world_body()
    for i in range(n):
        body = plant.AddRigidBody(
            f"b{i}", SpatialInertia.SolidBoxWithMass(rng.uniform(0.5, 2), 0.1, 0.1, 0.3)
        )
        X = RigidTransform(RotationMatrix(RollPitchYaw(rng.uniform(-1, 1, 3))), [0, 0, 0.3])
        F = plant.AddFrame(FixedOffsetFrame(f"F{i}", parent.body_frame(), X))
        j = plant.AddJoint(RevoluteJoint(f"j{i}", F, body.body_frame(), rng.normal(size=3), 0.1))
        a = plant.AddJointActuator(f"a{i}", j)
        a.set_default_rotor_inertia(0.01)
        a.set_default_gear_ratio(5.0)
        parent = body
    plant.Finalize()
    return plant


def seven_dof_plant():
    try:
        from ej_drake.robot import load_robot, make_multibody_plant

        return make_multibody_plant(load_robot("centauro_arm")), "centauro_arm"
    except Exception as e:  # noqa: BLE001  (report and fall back)
        print(f"# centauro_arm not loadable ({e!r}); using a random 7-joint chain")
        return random_chain(7), "random_chain_7"


def main():
    plant, name = seven_dof_plant()
    tree = dyn.build_tree(plant)
    n = tree.n
    rng = np.random.default_rng(1)
    q, qd, qdd, q3, q4 = (rng.uniform(-1, 1, n) for _ in range(5))
    x, y = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    tau = dyn.inverse_dynamics(tree, q, qd, qdd)
    tau_dot = dyn.ejnea(tree, q, qd, qdd, q3, q4)[1]

    ctx = plant.CreateDefaultContext()
    forces = MultibodyForces(plant)
    plant.SetPositionsAndVelocities(ctx, np.concatenate([q, qd]))
    plant.CalcForceElementsContribution(ctx, forces)
    qv = np.concatenate([q, qd])

    def drake_id():
        plant.SetPositionsAndVelocities(ctx, qv)
        return plant.CalcInverseDynamics(ctx, qdd, forces)

    t_drake = median_us(drake_id)
    t_id = median_us(lambda: dyn.inverse_dynamics(tree, q, qd, qdd))
    t_ne = median_us(lambda: dyn.ne_star(tree, q, qd, x, y))
    t_ej = median_us(lambda: dyn.ejnea(tree, q, qd, qdd, q3, q4))
    t_fw = median_us(lambda: dyn.forward_dynamics_derivatives(tree, q, qd, tau, tau_dot))
    t_mm = median_us(lambda: dyn.mass_matrix(tree, q))
    print(f"# robot: {name} (n={n}), python {sys.version.split()[0]}")
    print(f"drake_set_state_plus_inverse_dynamics_us={t_drake:.2f}")
    print(f"id_us={t_id:.2f}")
    print(f"ne_star_us={t_ne:.2f}")
    print(f"ejnea_us={t_ej:.2f}")
    print(f"forward_qdd_q3_us={t_fw:.2f}")
    print(f"mass_matrix_us={t_mm:.2f}")

    t_chain = {}
    for nc in (7, 14, 28, 56):
        tr = dyn.build_tree(random_chain(nc, seed=nc))
        a = [rng.uniform(-1, 1, nc) for _ in range(5)]
        t_chain[nc] = median_us(lambda tr=tr, a=a: dyn.ejnea(tr, *a))
        print(f"ejnea_chain_{nc}_us={t_chain[nc]:.2f}")
    print(f"ejnea_over_drake_id={t_ej / t_drake:.2f}")
    print(f"scaling_56_over_7={t_chain[56] / t_chain[7]:.2f}")


if __name__ == "__main__":
    main()
