"""Shared helpers for the dynamics-core tests (random plants, Drake references).

No tests here; imported by tests/test_dynamics_*.py.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    MultibodyForces,
    MultibodyForces_,
    PrismaticJoint,
    RevoluteJoint,
    RotationalInertia,
    SpatialInertia,
    WeldJoint,
)


def random_pose(rng, scale=0.3):
    rpy = RollPitchYaw(rng.uniform(-np.pi, np.pi, 3))
    return RigidTransform(RotationMatrix(rpy), rng.uniform(-scale, scale, 3))


def random_inertia(rng):
    """A physically valid spatial inertia about Bo (random com, principal axes)."""
    m = rng.uniform(0.3, 3.0)
    # principal moments satisfying the triangle inequality
    a, b, c = rng.uniform(0.2, 1.0, 3)
    Ixx, Iyy, Izz = (b * b + c * c), (a * a + c * c), (a * a + b * b)
    I = RotationalInertia(Ixx, Iyy, Izz) * (m * 0.05)
    R = RotationMatrix(RollPitchYaw(rng.uniform(-np.pi, np.pi, 3)))
    I = I.ReExpress(R)
    com = rng.uniform(-0.2, 0.2, 3)
    return SpatialInertia.MakeFromCentralInertia(m, com, I)


def random_plant(n_dof, seed, *, chain=False, welds=True, gravity=None):
    """Random finalized MultibodyPlant with n_dof revolute/prismatic joints.

    Branching (unless chain), random axes, random joint-frame offsets on both
    sides, random inertias, welded bodies (merged by the core), joint damping,
    actuators with rotor inertia and gear ratio on a subset of joints.
    """
    rng = np.random.default_rng(seed)
    plant = MultibodyPlant(0.0)
    if gravity is not None:
        plant.mutable_gravity_field().set_gravity_vector(gravity)
    bodies = [plant.world_body()]
    k_dof = 0
    k_body = 0
    while k_dof < n_dof:
        body = plant.AddRigidBody(f"b{k_body}", random_inertia(rng))
        if chain:
            parent = bodies[-1]
        else:
            parent = bodies[rng.integers(len(bodies))]
        F = plant.AddFrame(_offset_frame(f"F{k_body}", parent.body_frame(), random_pose(rng)))
        M = plant.AddFrame(_offset_frame(f"M{k_body}", body.body_frame(), random_pose(rng, 0.1)))
        kind = rng.random()
        is_weld = welds and kind < 0.2 and len(bodies) > 1
        if is_weld:
            plant.AddJoint(WeldJoint(f"w{k_body}", F, M, random_pose(rng)))
        else:
            axis = rng.normal(size=3)
            damping = rng.uniform(0.0, 0.5)
            if kind < 0.7:
                j = plant.AddJoint(RevoluteJoint(f"j{k_dof}", F, M, axis, damping))
            else:
                j = plant.AddJoint(
                    PrismaticJoint(f"j{k_dof}", F, M, axis, -np.inf, np.inf, damping)
                )
            if rng.random() < 0.6:
                a = plant.AddJointActuator(f"a{k_dof}", j)
                a.set_default_rotor_inertia(rng.uniform(0.001, 0.05))
                a.set_default_gear_ratio(rng.uniform(1.0, 10.0))
            k_dof += 1
        bodies.append(body)
        k_body += 1
    plant.Finalize()
    return plant


def _offset_frame(name, frame, X):
    from pydrake.multibody.tree import FixedOffsetFrame

    return FixedOffsetFrame(name, frame, X)


def random_state(n, seed, scale=1.0):
    rng = np.random.default_rng(seed)
    return [rng.uniform(-scale, scale, n) * (1.0 if k == 0 else 1.5) for k in range(5)]


def drake_terms(plant, q, v, vdot):
    """Drake's M, C v, tau_g, and ID with force elements (gravity, damping)."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    plant.SetVelocities(ctx, v)
    M = plant.CalcMassMatrix(ctx)
    Cv = plant.CalcBiasTerm(ctx)
    tau_g = plant.CalcGravityGeneralizedForces(ctx)
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(ctx, forces)
    tau = plant.CalcInverseDynamics(ctx, vdot, forces)
    return M, Cv, tau_g, tau


def drake_id_derivative(plant_ad, q, v, vdot, qd_dir, v_dir, vdot_dir):
    """Directional derivative of Drake's ID (with force elements) along a direction.

    Uses MultibodyPlant<AutoDiffXd> with one derivative: dq = qd_dir, dv = v_dir,
    dvdot = vdot_dir. Returns (tau value, tau derivative, M derivative).
    """
    from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue

    def ad(x, d):
        return np.array([AutoDiffXd(float(a), np.array([float(b)])) for a, b in zip(x, d)])

    ctx = plant_ad.CreateDefaultContext()
    plant_ad.SetPositions(ctx, ad(q, qd_dir))
    plant_ad.SetVelocities(ctx, ad(v, v_dir))
    forces = MultibodyForces_[AutoDiffXd](plant_ad)
    plant_ad.CalcForceElementsContribution(ctx, forces)
    tau = plant_ad.CalcInverseDynamics(ctx, ad(vdot, vdot_dir), forces)
    M = plant_ad.CalcMassMatrix(ctx)
    Mdot = ExtractGradient(M.reshape(-1)).reshape(M.shape)
    return ExtractValue(tau).ravel(), ExtractGradient(tau).ravel(), Mdot
