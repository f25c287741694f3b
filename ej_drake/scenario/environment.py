"""Bodies around the robot that a scenario names (its ``environment:`` key).

:class:`Obstacle` (``environment: !Obstacle {...}``) is a sphere fixed in the
world. :class:`RopePendulum` (``environment: !RopePendulum {...}``) is Keppler's impact
test (Keppler et al., Fig. 5): a sphere on a rigid, massless rope (a revolute
joint about world x at a pivot) released at ``release_deg`` swings into a point of
the robot and bounces off it, with Drake's point contact (Hunt-Crossley) between
the sphere and the robot's collision geometry. The pivot is placed so that the
sphere touches the robot's collision sphere around ``target_point`` (on
``target_body``, radius ``target_radius``) head on, at rope angle
``hit_angle_deg``, with the robot at the scenario's q_d(0) (unless ``pivot`` is
given). Released at +45 deg and touching at -25 deg, the sphere passes its lowest
point before the hit and its rest position (rope vertical) is clear of the robot.

:func:`environment_hook` turns the entry into the plant's ``add_environment``
callback (bodies added before Finalize); the builder places the pivot with
:func:`target_position` and :func:`rope_pivot`. Angles in the YAML in degrees, lengths in
m, masses in kg.
"""

# No ``from __future__ import annotations``: pydrake's YAML loader reads the
# dataclass field types.

import dataclasses
import math
from typing import List, Optional, Union

import numpy as np

__all__ = [
    "EnvironmentSpec",
    "Obstacle",
    "RopePendulum",
    "check_environment",
    "environment_hook",
    "rope_pivot",
    "target_position",
]


@dataclasses.dataclass
class RopePendulum:
    """A rope pendulum that swings into the robot (module docstring)."""

    #: Mass of the sphere (kg).
    mass: float = 3.0
    #: Radius of the sphere (m).
    radius: float = 0.06
    #: Pivot to sphere centre (m).
    rope: float = 0.6
    #: Rope angle at release (deg, about world x; 0 = hanging).
    release_deg: float = 45.0
    #: Rope angle at the first touch (deg).
    hit_angle_deg: float = -25.0
    #: The robot body that is hit and the point on it (body frame, m): the centre
    #: of the robot's collision sphere there, of radius ``target_radius`` (m).
    target_body: str = "forearm"
    target_point: List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, -0.30])
    target_radius: float = 0.06
    #: The sphere's point-contact stiffness (N/m) and Hunt-Crossley dissipation
    #: (s/m); Drake combines them with the robot geometry's.
    contact_stiffness: float = 4.0e5
    contact_dissipation: float = 0.2
    #: The pivot (world, m); empty: placed from the target at q_d(0).
    pivot: List[float] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class Obstacle:
    """A sphere fixed in the world (welded, no joint) that the robot can hit:
    ``environment: !Obstacle {position: [...], radius: ...}``."""

    #: Centre (world, m) and radius (m) of the sphere.
    position: List[float] = dataclasses.field(default_factory=lambda: [0.5, 0.0, 0.5])
    radius: float = 0.05
    #: Point-contact stiffness (N/m) and Hunt-Crossley dissipation (s/m).
    contact_stiffness: float = 4.0e5
    contact_dissipation: float = 0.2


EnvironmentSpec = Union[RopePendulum, Obstacle]


def check_environment(env, where) -> None:
    """Check an ``environment`` entry of the scenario file ``where``: a
    ScenarioError names the dotted key and the value."""
    if env is None:
        return
    from ej_drake.errors import ScenarioError

    def fail(key, message):
        raise ScenarioError(message, file=where, key=key)

    if isinstance(env, Obstacle):
        for key in ("radius", "contact_stiffness", "contact_dissipation"):
            v = getattr(env, key)
            if not (math.isfinite(v) and v > 0):
                fail(f"environment.{key}", f"must be finite and > 0, got {v}")
        if len(env.position) != 3 or not all(math.isfinite(v) for v in env.position):
            fail("environment.position", f"must be 3 finite numbers, got {env.position}")
        return
    for key in (
        "mass",
        "radius",
        "rope",
        "target_radius",
        "contact_stiffness",
        "contact_dissipation",
    ):
        v = getattr(env, key)
        if not (math.isfinite(v) and v > 0):
            fail(f"environment.{key}", f"must be finite and > 0, got {v}")
    for key in ("release_deg", "hit_angle_deg"):
        v = getattr(env, key)
        if not (math.isfinite(v) and abs(v) < 90.0):
            fail(f"environment.{key}", f"must be finite and within (-90, 90) deg, got {v}")
    if env.rope <= env.radius:
        fail("environment.rope", f"must be longer than the sphere's radius {env.radius} m")
    if len(env.target_point) != 3 or not all(math.isfinite(v) for v in env.target_point):
        fail("environment.target_point", f"must be 3 finite numbers, got {env.target_point}")
    if env.pivot and (len(env.pivot) != 3 or not all(math.isfinite(v) for v in env.pivot)):
        fail("environment.pivot", f"must be empty or 3 finite numbers, got {env.pivot}")


def target_position(env: RopePendulum, plant, q) -> np.ndarray:
    """World position (m) of the target point with a finalized MultibodyPlant of the
    robot at (plant-ordered) positions q; ValueError if it has no ``target_body``."""
    from pydrake.multibody.tree import BodyIndex

    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, np.asarray(q, float))
    if not plant.HasBodyNamed(env.target_body):
        names = [plant.get_body(BodyIndex(i)).name() for i in range(1, plant.num_bodies())]
        raise ValueError(
            f"the robot has no body '{env.target_body}' (its bodies: {', '.join(names)})"
        )
    body = plant.GetBodyByName(env.target_body)
    X = body.EvalPoseInWorld(ctx)
    return X.multiply(np.asarray(env.target_point, float))


def rope_pivot(env: RopePendulum, p_target) -> np.ndarray:
    """Pivot (world, m) for the target point ``p_target``: the pendulum swings in the
    world y-z plane through it and touches it head on (the centre line along the
    sphere's velocity) at rope angle ``hit_angle_deg``."""
    a = np.radians(env.hit_angle_deg)
    t_hit = -np.array([0.0, np.cos(a), np.sin(a)])  # the sphere's velocity direction
    p_sphere = np.asarray(p_target, float) - (env.target_radius + env.radius) * t_hit
    return p_sphere - env.rope * np.array([0.0, np.sin(a), -np.cos(a)])


def environment_hook(env: Optional[RopePendulum], pivot):
    """The ``add_environment(plant)`` callback of an entry (None without one): Drake
    point contact and the rope pendulum at ``pivot`` (world, m), its joint 'rope'
    at ``release_deg``, body 'rope_pendulum' in model instance 'rope_pendulum'; or
    an :class:`Obstacle`'s sphere welded to the world (``pivot`` unused)."""
    if env is None:
        return None
    from pydrake.geometry import AddContactMaterial, Cylinder, ProximityProperties, Sphere
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import ContactModel, CoulombFriction
    from pydrake.multibody.tree import FixedOffsetFrame, RevoluteJoint, SpatialInertia

    def material():
        props = ProximityProperties()
        AddContactMaterial(
            dissipation=float(env.contact_dissipation),
            point_stiffness=float(env.contact_stiffness),
            friction=CoulombFriction(0.5, 0.5),
            properties=props,
        )
        return props

    if isinstance(env, Obstacle):

        def add_obstacle(plant):
            plant.set_contact_model(ContactModel.kPoint)
            X = RigidTransform(np.asarray(env.position, float))
            ball = Sphere(float(env.radius))
            world = plant.world_body()
            plant.RegisterCollisionGeometry(world, X, ball, "obstacle", material())
            plant.RegisterVisualGeometry(
                world, X, ball, "obstacle_visual", np.array([0.3, 0.3, 0.8, 1.0])
            )

        return add_obstacle

    pivot = np.asarray(pivot, float)
    R, L = float(env.radius), float(env.rope)

    def add(plant):
        plant.set_contact_model(ContactModel.kPoint)
        F = plant.AddFrame(
            FixedOffsetFrame("rope_pivot", plant.world_frame(), RigidTransform(pivot))
        )
        # Sphere centre at [0, 0, -rope] in the body frame (origin at the pivot).
        inst = plant.AddModelInstance("rope_pendulum")
        body = plant.AddRigidBody(
            "rope_pendulum",
            inst,
            SpatialInertia.SolidSphereWithMass(float(env.mass), R).Shift([0.0, 0.0, L]),
        )  # about the pivot: CoM at -rope
        j = plant.AddJoint(RevoluteJoint("rope", F, body.body_frame(), [1.0, 0.0, 0.0]))
        j.set_default_angle(np.radians(env.release_deg))
        props = material()
        at_sphere = RigidTransform([0.0, 0.0, -L])
        plant.RegisterCollisionGeometry(body, at_sphere, Sphere(R), "pendulum_sphere", props)
        plant.RegisterVisualGeometry(
            body, at_sphere, Sphere(R), "pendulum_visual", np.array([0.8, 0.2, 0.2, 1.0])
        )
        # The rope, pivot to sphere: drawn only (no mass, no collision geometry).
        plant.RegisterVisualGeometry(
            body,
            RigidTransform([0.0, 0.0, -(L - R) / 2]),
            Cylinder(0.006, L - R),
            "rope_visual",
            np.array([0.95, 0.8, 0.15, 1.0]),
        )

    return add
