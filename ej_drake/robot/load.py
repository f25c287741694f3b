"""Loading robot descriptions and building their MultibodyPlant.

:func:`load_robot` finds ``models/<name>/robot.yaml`` inside the installed package
(``importlib.resources``), or takes a path to any robot YAML. :func:`add_robot`
parses the model into a MultibodyPlant and applies the elasticity spec before
Finalize (joint damping, reflected rotor inertia of rigid joints, gravity);
:func:`make_multibody_plant` does that for a stand-alone plant, which is what a
controller uses as its model. :class:`JointLayout` is the one place where the
ordering of measured, elastic, rigid and passive joints is decided.
"""

import dataclasses
import importlib.resources
from pathlib import Path
from typing import List, Optional, Union

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    PrismaticJoint,
    RevoluteJoint,
    SpatialInertia,
    UnitInertia,
)

from ej_drake.errors import MissingFileError, RobotError, ScenarioError
from ej_drake.robot.model_check import (
    check_inertials,
    check_mass_matrix,
    free_bodies,
    parse_error,
)
from ej_drake.robot.spec import (
    Cubic,
    Elastic,
    Fsj,
    Linear,
    PassiveElastic,
    Rigid,
    RobotSpec,
    Scaled,
)
from ej_drake.typed_yaml import load_typed

MODELS_PACKAGE = "ej_drake.models"
ROBOT_FILE = "robot.yaml"


def models_dir() -> Path:
    """The folder holding the shipped robot models (works for installed packages)."""
    return Path(str(importlib.resources.files(MODELS_PACKAGE)))


def robot_names() -> List[str]:
    """Names of the shipped robots (folders of ``models/`` with a robot.yaml)."""
    root = models_dir()
    return sorted(p.name for p in root.iterdir() if (p / ROBOT_FILE).is_file())


@dataclasses.dataclass
class Robot:
    """A loaded robot description: its spec and the folder it was found in."""

    name: str
    spec: RobotSpec
    directory: Path
    # The robot YAML it was loaded from (errors name it); None for a built one.
    file: Optional[Path] = None

    @property
    def model_path(self) -> Path:
        """Absolute path of the URDF/SDF file: the spec's ``model`` relative to the
        robot YAML, or a ``package://NAME/...`` URL resolved with
        :meth:`package_map`."""
        model = self.spec.model
        if model.startswith("package://"):
            name, _, rel = model[len("package://") :].partition("/")
            pm = self.package_map()
            if not pm.Contains(name):
                return Path(model)  # not a file; load_robot names the package
            return (Path(pm.GetPath(name)) / rel).resolve()
        return (self.directory / model).resolve()

    def package_map(self):
        """Drake's PackageMap for this robot's ``package://`` URLs (of ``model`` and of
        the meshes inside it): Drake's own packages, ``ej_drake_models`` (the shipped
        models), the spec's ``packages`` (name -> folder, relative to the robot YAML),
        and the packages on ROS_PACKAGE_PATH."""
        from pydrake.multibody.parsing import PackageMap

        pm = PackageMap()
        pm.Add("ej_drake_models", str(models_dir()))
        pm.PopulateFromRosPackagePath()
        for name, folder in self.spec.packages.items():
            path = (self.directory / folder).resolve()
            if pm.Contains(name):
                pm.Remove(name)
            pm.Add(name, str(path))
        return pm

    def with_joints(self, kind, **changes) -> "Robot":
        """A copy whose joint entries of type ``kind`` (a class or tuple of classes)
        have ``changes`` applied; a value that is callable gets the entry and
        returns the new field value."""
        joints = {
            name: dataclasses.replace(
                js, **{k: v(js) if callable(v) else v for k, v in changes.items()}
            )
            if isinstance(js, kind)
            else js
            for name, js in self.spec.joints.items()
        }
        return dataclasses.replace(self, spec=dataclasses.replace(self.spec, joints=joints))

    @property
    def has_coulomb(self) -> bool:
        """True if any actuated joint has motor Coulomb friction."""
        return any(getattr(js, "motor_coulomb", 0.0) != 0.0 for js in self.spec.joints.values())

    def with_mass_scale(self, factor: float) -> "Robot":
        """A copy whose link masses and rotational inertias are ``factor`` times this
        robot's (``RobotSpec.mass_scale`` multiplied); robot itself for factor 1."""
        if factor == 1.0:
            return self
        if not (factor > 0 and np.isfinite(factor)):
            raise RobotError(f"got {factor!r}", key="mass_scale", allowed="finite and > 0")
        return dataclasses.replace(
            self,
            spec=dataclasses.replace(self.spec, mass_scale=self.spec.mass_scale * float(factor)),
        )

    def without_coulomb(self) -> "Robot":
        """A copy with every motor Coulomb coefficient set to 0: the loop while the
        motors slide. The smoothed Coulomb term beta_c tanh(w / w_c) has the slope
        beta_c / w_c at w = 0, which locks the motors in a linearization at rest;
        away from w = 0 its slope is zero."""
        return self.with_joints((Elastic, Rigid), motor_coulomb=0.0)


def load_robot(name_or_path: Union[str, Path]) -> Robot:
    """Load a robot by shipped name (``"centauro_arm"``) or by robot YAML path.

    Raises:
        MissingFileError (a FileNotFoundError): no such robot or robot file (no file
            named: the caller's entry is at fault), or the model file is missing (the
            robot file and its ``model`` key named).
        RobotError (a ValueError): the spec is invalid (names file, joint and field).
    """
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise MissingFileError(f"robot file '{path}' does not exist")
        name = path.parent.name if path.name == ROBOT_FILE else path.stem
    else:
        path = models_dir() / str(name_or_path) / ROBOT_FILE
        if not path.is_file():
            raise MissingFileError(
                f"unknown robot '{name_or_path}'",
                allowed="a robot YAML path, or shipped: " + ", ".join(robot_names()),
            )
        name = str(name_or_path)
    spec = load_typed(RobotSpec, path)
    robot = Robot(name=name, spec=spec, directory=path.parent.resolve(), file=path)
    if not robot.spec.model:
        raise RobotError("is empty", file=path, key="model", allowed="a URDF or SDF file")
    for name, folder in spec.packages.items():
        if not (robot.directory / folder).is_dir():
            raise MissingFileError(
                f"package folder '{folder}' does not exist", file=path, key=f"packages.{name}"
            )
    if robot.spec.model.startswith("package://"):
        package = robot.spec.model[len("package://") :].split("/", 1)[0]
        if not robot.package_map().Contains(package):
            raise MissingFileError(
                f"package '{package}' of '{robot.spec.model}' is unknown",
                file=path,
                key="model",
                allowed="ej_drake_models, a name under packages:, or one on ROS_PACKAGE_PATH",
            )
    if not robot.model_path.is_file():
        raise MissingFileError(
            f"model file '{robot.spec.model}' not found (looked at {robot.model_path})",
            file=path,
            key="model",
        )
    _check_spec_values(robot, path)
    return robot


def _check_spring(spring, path, key: str) -> None:
    if isinstance(spring, Linear) and not (np.isfinite(spring.stiffness) and spring.stiffness > 0):
        raise RobotError(
            f"spring stiffness is {spring.stiffness!r}",
            file=path,
            key=key,
            allowed="finite and > 0",
        )
    if isinstance(spring, Scaled):
        _check_spring(spring.base, path, f"{key}.base")
    if isinstance(spring, (Fsj, Cubic, Scaled)):
        from ej_drake.robot.spec import make_spring

        try:
            make_spring(spring)
        except ValueError as err:
            raise RobotError(str(err), file=path, key=key) from None


def _check_spec_values(robot: Robot, path: Path) -> None:
    """Physical sanity of every joint entry; messages name file, joint and field."""

    def need(ok, key, value, allowed):
        if not ok:
            raise RobotError(f"got {value!r}", file=path, key=key, allowed=allowed)

    for jname, js in robot.spec.joints.items():
        where = f"joints.{jname}"
        fields = dataclasses.asdict(js)
        for key in (
            "motor_inertia",
            "motor_viscous",
            "motor_coulomb",
            "link_damping",
            "spring_damping",
            "damping",
        ):
            if key in fields:  # NaN and inf fail too
                need(
                    np.isfinite(fields[key]) and fields[key] >= 0,
                    f"{where}.{key}",
                    fields[key],
                    "finite and >= 0",
                )
        for key in ("torque_limit", "velocity_limit"):
            if fields.get(key) is not None:
                need(fields[key] > 0, f"{where}.{key}", fields[key], "> 0, or leave it out")
        if isinstance(js, Elastic):
            need(
                js.motor_inertia > 0,
                f"{where}.motor_inertia",
                js.motor_inertia,
                "finite and > 0, in kg m^2",
            )
        if isinstance(js, (Elastic, PassiveElastic)):
            _check_spring(js.spring, path, f"{where}.spring")
    spec = robot.spec
    need(
        np.isfinite(spec.coulomb_velocity_scale) and spec.coulomb_velocity_scale > 0,
        "coulomb_velocity_scale",
        spec.coulomb_velocity_scale,
        "finite and > 0, in rad/s",
    )
    need(
        spec.mass_scale > 0 and np.isfinite(spec.mass_scale),
        "mass_scale",
        spec.mass_scale,
        "finite and > 0",
    )
    need(
        len(spec.gravity) == 3 and all(np.isfinite(g) for g in spec.gravity),
        "gravity",
        spec.gravity,
        "3 finite numbers, in m/s^2",
    )
    for jname, value in spec.default_positions.items():
        need(np.isfinite(value), f"default_positions.{jname}", value, "finite")


@dataclasses.dataclass
class Payload:
    """A point mass rigidly attached to a body of the robot (unknown to controllers)."""

    # Mass (kg); >= 0.
    mass: float = 0.0
    # Body (link) name the payload is welded to.
    body: str = ""
    # Offset of the payload's centre of mass in the body frame (m).
    offset: List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])


def add_robot(plant: MultibodyPlant, robot: Robot, payload: Optional[Payload] = None):
    """Parse the robot into ``plant`` (not finalized) and apply its spec.

    Sets joint damping (link_damping, Giusti (2) D), adds a JointActuator with
    the reflected rotor inertia for every rigid joint, welds ``base_body`` and
    sets gravity. Returns the robot's ModelInstanceIndex.
    """
    spec = robot.spec
    where = robot.file or robot.directory  # the robot file, in errors
    check_inertials(robot.model_path)  # Drake only warns, then simulates another body
    parser = Parser(plant)
    parser.SetAutoRenaming(True)  # several copies of one model (batches) get own names
    parser.package_map().AddMap(robot.package_map())  # package:// in the model
    try:
        if spec.mass_scale != 1.0:  # link masses and inertias scaled in the model text
            from ej_drake.robot.mass_scale import scaled_model_text

            text, kind = scaled_model_text(robot.model_path, spec.mass_scale)
            instances = parser.AddModelsFromString(text, kind)
        else:
            instances = parser.AddModels(str(robot.model_path))
    except RuntimeError as err:  # Drake's parser: "FILE:LINE: error: ..."
        raise parse_error(err, robot.model_path) from None
    if len(instances) != 1:
        raise RobotError(
            f"expected one model, found {len(instances)}", file=robot.model_path, key="model"
        )
    instance = instances[0]
    if spec.base_body:
        try:
            body = plant.GetBodyByName(spec.base_body, instance)
        except RuntimeError:
            raise RobotError(
                f"'{spec.base_body}' is not a body of the model",
                file=where,
                key="base_body",
                allowed="a link of " + robot.model_path.name,
            ) from None
        plant.WeldFrames(plant.world_frame(), body.body_frame(), RigidTransform())
    free = free_bodies(plant, instance)
    if free:
        raise RobotError(
            f"body '{free[0]}' of {robot.model_path.name} is attached to nothing; Drake "
            "would give it a 6-DoF floating joint (a quaternion, nq != nv), and ej-drake "
            "supports fixed-base robots only",
            file=where,
            key="base_body",
            allowed="name the body to weld to the world, or weld it in the model",
        )
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(spec.gravity, float))

    model_joints = {
        plant.get_joint(j).name(): plant.get_joint(j)
        for j in plant.GetJointIndices(instance)
        if plant.get_joint(j).num_velocities() > 0
    }
    unknown = sorted(set(spec.joints) - set(model_joints))
    if unknown:
        raise RobotError(
            f"names joint(s) {unknown} that the model {robot.model_path.name} lacks",
            file=where,
            key=f"joints.{unknown[0]}",
            allowed=f"the model's joints: {', '.join(sorted(model_joints))}",
        )
    missing = sorted(set(model_joints) - set(spec.joints))
    if missing:
        raise RobotError(
            f"joint(s) {missing} of the model have no entry in the elasticity spec",
            file=where,
            key="joints",
            allowed="give each !Elastic, !Rigid or !PassiveElastic",
        )
    for jname, joint in model_joints.items():
        if not isinstance(joint, (RevoluteJoint, PrismaticJoint)):
            raise RobotError(
                f"joint '{jname}' is a {joint.type_name()} joint",
                file=robot.model_path,
                key=f"joints.{jname}",
                allowed="revolute or prismatic joints: only they can be elastic, rigid or passive",
            )
        js = spec.joints[jname]
        damping = js.link_damping if isinstance(js, (Elastic, Rigid)) else 0.0
        joint.set_default_damping(float(damping))
        if isinstance(js, Rigid) and js.motor_inertia > 0:
            act = plant.AddJointActuator(f"{jname}_motor", joint)
            act.set_default_rotor_inertia(float(js.motor_inertia))
            act.set_default_gear_ratio(1.0)
    for jname, value in spec.default_positions.items():
        if jname not in model_joints:
            raise RobotError(
                f"'{jname}' is not a joint of the model",
                file=where,
                key=f"default_positions.{jname}",
                allowed=", ".join(sorted(model_joints)),
            )
        model_joints[jname].set_default_positions([float(value)])
    if payload is not None and payload.mass > 0:
        try:
            body = plant.GetBodyByName(payload.body, instance)
        except RuntimeError:
            names = sorted(plant.get_body(b).name() for b in plant.GetBodyIndices(instance))
            raise ScenarioError(
                f"'{payload.body}' is not a body of '{robot.name}'",
                key="payload.body",
                allowed=", ".join(names),
            ) from None
        mass = plant.AddRigidBody(
            "payload",
            instance,
            SpatialInertia(payload.mass, np.zeros(3), UnitInertia(1e-6, 1e-6, 1e-6)),
        )
        plant.WeldFrames(
            body.body_frame(), mass.body_frame(), RigidTransform(np.asarray(payload.offset, float))
        )
    return instance


def make_multibody_plant(
    robot: Union[Robot, str], payload: Optional[Payload] = None
) -> MultibodyPlant:
    """A finalized continuous float MultibodyPlant of the robot alone (a model)."""
    if not isinstance(robot, Robot):
        robot = load_robot(robot)
    plant = MultibodyPlant(0.0)
    instance = add_robot(plant, robot, payload)
    plant.Finalize()
    check_mass_matrix(plant, JointLayout.from_plant(plant, robot, instance), robot.model_path)
    return plant


def find_robot_instance(plant: MultibodyPlant, robot: Robot):
    """The model instance of ``plant`` whose joints are the robot spec's joints."""
    from pydrake.multibody.tree import ModelInstanceIndex

    wanted = set(robot.spec.joints)
    for k in range(plant.num_model_instances()):
        inst = ModelInstanceIndex(k)
        names = {
            plant.get_joint(j).name()
            for j in plant.GetJointIndices(inst)
            if plant.get_joint(j).num_velocities() > 0
        }
        if names and names == wanted:
            return inst
    raise ValueError(f"no model instance of the plant has the joints of robot '{robot.name}'")


@dataclasses.dataclass
class JointLayout:
    """Joint ordering of a robot, by Drake's generalized-velocity order.

    ``names`` lists every non-welded joint of the robot instance; index arrays
    are positions in that list (robot-local generalized coordinates).
    ``measured`` = elastic and rigid joints (what sensors see; passive joints
    are not measured), in the same order; the port contract's ``motor_torque``
    and ``desired`` vectors use the measured order.
    """

    names: List[str]
    kinds: List[str]  # "elastic" | "rigid" | "passive"
    v_start: np.ndarray  # index of each joint in the full plant's v (and q)
    q_start: np.ndarray
    measured: np.ndarray
    elastic: np.ndarray
    rigid: np.ndarray
    passive: np.ndarray
    elastic_in_measured: np.ndarray
    rigid_in_measured: np.ndarray
    specs: list

    @property
    def n(self) -> int:
        return len(self.names)

    @property
    def n_measured(self) -> int:
        return len(self.measured)

    @property
    def n_elastic(self) -> int:
        return len(self.elastic)

    def torque_limits(self) -> np.ndarray:
        """Motor torque limits in measured order (inf where unlimited)."""
        return np.array(
            [
                np.inf if self.specs[i].torque_limit is None else self.specs[i].torque_limit
                for i in self.measured
            ]
        )

    def measured_names(self) -> List[str]:
        return [self.names[i] for i in self.measured]

    @staticmethod
    def from_plant(plant: MultibodyPlant, robot: Robot, instance=None) -> "JointLayout":
        if instance is None:
            instance = find_robot_instance(plant, robot)
        joints = [
            plant.get_joint(j)
            for j in plant.GetJointIndices(instance)
            if plant.get_joint(j).num_velocities() > 0
        ]
        joints.sort(key=lambda j: j.velocity_start())
        names = [j.name() for j in joints]
        specs = [robot.spec.joints[n] for n in names]
        kinds = [
            "elastic" if isinstance(s, Elastic) else "rigid" if isinstance(s, Rigid) else "passive"
            for s in specs
        ]
        idx = np.arange(len(names))
        kinds_a = np.array(kinds)
        measured = idx[kinds_a != "passive"]
        return JointLayout(
            names=names,
            kinds=kinds,
            v_start=np.array([j.velocity_start() for j in joints], int),
            q_start=np.array([j.position_start() for j in joints], int),
            measured=measured,
            elastic=idx[kinds_a == "elastic"],
            rigid=idx[kinds_a == "rigid"],
            passive=idx[kinds_a == "passive"],
            elastic_in_measured=np.flatnonzero(kinds_a[measured] == "elastic"),
            rigid_in_measured=np.flatnonzero(kinds_a[measured] == "rigid"),
            specs=specs,
        )
