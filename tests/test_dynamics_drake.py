"""Dynamics core, order 0: M, C, g, ID and NE* against Drake's MultibodyPlant.

Random trees (1..12 joints; branching, welds, revolute + prismatic, random axes,
frame offsets, inertias, joint damping, reflected inertia) and the project's
robots (models/). Tolerance: 1e-10 relative to the size of Drake's value.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BallRpyJoint, RevoluteJoint, SpatialInertia, UniversalJoint
from test_dynamics_util import drake_terms, random_plant, random_state

import ej_drake.dynamics as dyn

RTOL = 1e-10

# (n_dof, seed, chain) - sizes 1..12, branching trees and chains
CASES = [(n, 100 + n, False) for n in range(1, 13)] + [(n, 200 + n, True) for n in (3, 7, 12)]


def close(actual, desired, what, rtol=RTOL):
    scale = max(1.0, float(np.max(np.abs(desired))))
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=rtol * scale, err_msg=what)


def _check_against_drake(plant, tree, seed, label):
    n = tree.n
    assert n == plant.num_velocities()
    for s in range(2):
        q, v, vd, _, _ = random_state(n, seed * 10 + s)
        M, Cv, tau_g, tau = drake_terms(plant, q, v, vd)
        close(dyn.mass_matrix(tree, q), M, f"{label}: CRBA mass matrix")
        eye = np.eye(n)
        z = np.zeros(n)
        M_ne = np.stack(
            [dyn.ne_star(tree, q, z, z, eye[j], gravity=False, damping=False) for j in range(n)],
            axis=1,
        )
        close(M_ne, M, f"{label}: M from NE* with unit vectors")
        close(dyn.coriolis_times(tree, q, v, v), Cv, f"{label}: C(q,qd) qd vs CalcBiasTerm")
        close(dyn.gravity(tree, q), -tau_g, f"{label}: g vs -CalcGravityGeneralizedForces")
        close(
            dyn.inverse_dynamics(tree, q, v, vd),
            tau,
            f"{label}: ID vs CalcInverseDynamics with force elements",
        )
        close(dyn.ne_star(tree, q, v, v, vd), tau, f"{label}: NE*(q,qd,qd,qdd) = ID")
        # switches: without damping, ID = M qdd + C qd + g
        close(
            dyn.inverse_dynamics(tree, q, v, vd, damping=False),
            M @ vd + Cv - tau_g,
            f"{label}: ID without damping",
        )
        close(
            dyn.inverse_dynamics(tree, q, v, vd, gravity=False, damping=False),
            M @ vd + Cv,
            f"{label}: ID without gravity and damping",
        )


@pytest.mark.parametrize("n_dof,seed,chain", CASES)
def test_order0_random_trees(n_dof, seed, chain):
    plant = random_plant(n_dof, seed, chain=chain)
    tree = dyn.build_tree(plant)
    _check_against_drake(plant, tree, seed, f"random tree n={n_dof} seed={seed} chain={chain}")


def test_tree_reads_damping_reflected_inertia_gravity():
    plant = random_plant(5, 7, gravity=[0.3, -2.0, -7.0])
    tree = dyn.build_tree(plant)
    np.testing.assert_allclose(tree.gravity_vector, [0.3, -2.0, -7.0], err_msg="gravity")
    for k, name in enumerate(tree.joint_names):
        j = plant.GetJointByName(name)
        assert j.velocity_start() == k
        np.testing.assert_allclose(tree.damping[k], j.default_damping(), err_msg=name)
    Ir = np.zeros(tree.n)
    for a in plant.GetJointActuatorIndices():
        act = plant.get_joint_actuator(a)
        Ir[act.joint().velocity_start()] += act.default_reflected_inertia()
    np.testing.assert_allclose(tree.reflected_inertia, Ir, err_msg="reflected inertia")
    assert np.any(Ir > 0) and np.any(tree.damping > 0)
    _check_against_drake(plant, tree, 7, "tilted gravity")


def test_christoffel_coriolis_matches_drake_mass_matrix_derivatives():
    """C(q,qd) x = 1/2 [Mdot[qd] x + Mdot[x] qd - d/dq (x^T M qd)] (Christoffel symbols
    of Drake's M, via MultibodyPlant<AutoDiffXd>), for x != qd."""
    for n_dof, seed in ((3, 1), (6, 2), (9, 3)):
        plant = random_plant(n_dof, seed)
        tree = dyn.build_tree(plant)
        n = tree.n
        q, v, x, _, _ = random_state(n, seed)
        pad = plant.ToAutoDiffXd()
        ctx = pad.CreateDefaultContext()
        pad.SetPositions(ctx, InitializeAutoDiff(q).ravel())
        Mad = pad.CalcMassMatrix(ctx)
        dM = ExtractGradient(Mad.reshape(-1)).reshape(n, n, n)  # dM[i, j, k] = dM_ij/dq_k
        Md_v = dM @ v
        Md_x = dM @ x
        grad = np.einsum("i,ijk,j->k", x, dM, v)
        Cx_ref = 0.5 * (Md_v @ x + Md_x @ v - grad)
        close(dyn.coriolis_times(tree, q, v, x), Cx_ref, f"Christoffel C x, n={n}")
        close(dyn.coriolis_times(tree, q, x, v), Cx_ref, f"C(q,x) qd = C(q,qd) x, n={n}")
        close(ExtractValue(Mad), dyn.mass_matrix(tree, q), "M value")
        # NE* = M y + C x + g + D x
        y = random_state(n, seed + 50)[2]
        close(
            dyn.ne_star(tree, q, v, x, y),
            dyn.mass_matrix(tree, q) @ y + Cx_ref + dyn.gravity(tree, q) + tree.damping * x,
            f"NE* decomposition, n={n}",
        )


ROBOTS = ["single_joint", "single_joint_fsj", "hand_arm", "flexible_base_arm", "centauro_arm"]


@pytest.mark.parametrize("name", ROBOTS)
def test_order0_project_robots(name):
    import ej_drake.robot as robot_mod

    spec = robot_mod.load_robot(name)
    plant = robot_mod.make_multibody_plant(spec)
    tree = dyn.build_tree(plant)
    _check_against_drake(plant, tree, 3, f"robot {name}")


def test_unsupported_joints_raise_clear_error():
    plant = MultibodyPlant(0.0)
    b = plant.AddRigidBody("ball_link", SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1))
    plant.AddJoint(BallRpyJoint("shoulder_ball", plant.world_frame(), b.body_frame()))
    plant.Finalize()
    with pytest.raises(ValueError, match=r"shoulder_ball.*ball_rpy"):
        dyn.build_tree(plant)

    plant = MultibodyPlant(0.0)
    b = plant.AddRigidBody("u_link", SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1))
    plant.AddJoint(UniversalJoint("wrist_u", plant.world_frame(), b.body_frame()))
    plant.Finalize()
    with pytest.raises(ValueError, match=r"wrist_u.*universal"):
        dyn.build_tree(plant)

    # a free body gets a quaternion floating joint at Finalize
    plant = MultibodyPlant(0.0)
    a = plant.AddRigidBody("arm", SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1))
    plant.AddJoint(RevoluteJoint("j0", plant.world_frame(), a.body_frame(), [0, 0, 1]))
    plant.AddRigidBody("loose_box", SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1))
    plant.Finalize()
    with pytest.raises(ValueError, match=r"loose_box.*quaternion_floating"):
        dyn.build_tree(plant)


def test_weld_only_and_world_welds():
    """Bodies welded to the world carry no dynamics; welded chains merge."""
    plant = MultibodyPlant(0.0)
    base = plant.AddRigidBody("base", SpatialInertia.SolidBoxWithMass(5.0, 0.3, 0.3, 0.3))
    plant.WeldFrames(plant.world_frame(), base.body_frame(), RigidTransform([0.1, 0.2, 0.3]))
    link = plant.AddRigidBody("link", SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.2, 0.5))
    plant.AddJoint(RevoluteJoint("j0", base.body_frame(), link.body_frame(), [1, 1, 0]))
    tool = plant.AddRigidBody("tool", SpatialInertia.SolidBoxWithMass(0.4, 0.1, 0.1, 0.2))
    plant.WeldFrames(link.body_frame(), tool.body_frame(), RigidTransform([0.0, 0.3, 0.1]))
    plant.Finalize()
    tree = dyn.build_tree(plant)
    assert tree.n == 1
    np.testing.assert_allclose(tree.mass, [1.4], err_msg="merged mass")
    _check_against_drake(plant, tree, 5, "welds")


def test_random_cases_cover_every_feature():
    """The random trees above really contain welds, prismatic joints, branching,
    damping, reflected inertia and joint frames off the body frames."""
    seen = dict(weld=0, prismatic=0, revolute=0, branching=0, damping=0, reflected=0)
    for n_dof, seed, chain in CASES:
        plant = random_plant(n_dof, seed, chain=chain)
        tree = dyn.build_tree(plant)
        types = [plant.get_joint(j).type_name() for j in plant.GetJointIndices()]
        seen["weld"] += types.count("weld")
        seen["prismatic"] += types.count("prismatic")
        seen["revolute"] += types.count("revolute")
        parents = list(tree.parent)
        seen["branching"] += any(parents.count(p) > 1 for p in set(parents))
        seen["damping"] += int(np.any(tree.damping > 0))
        seen["reflected"] += int(np.any(tree.reflected_inertia > 0))
    assert all(v >= 2 for v in seen.values()), seen
