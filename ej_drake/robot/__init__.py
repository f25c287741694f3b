"""Robot descriptions: a URDF/SDF model plus an elasticity spec (see spec.py)."""

from ej_drake.robot.load import (
    JointLayout,
    Payload,
    Robot,
    add_robot,
    load_robot,
    make_multibody_plant,
    models_dir,
    robot_names,
)
from ej_drake.robot.spec import (
    Cubic,
    Elastic,
    Fsj,
    JointSpec,
    Linear,
    PassiveElastic,
    Rigid,
    RobotSpec,
    Scaled,
    SpringSpec,
    make_spring,
)

__all__ = [
    "Cubic",
    "Elastic",
    "Fsj",
    "JointLayout",
    "JointSpec",
    "Linear",
    "PassiveElastic",
    "Payload",
    "Rigid",
    "Robot",
    "RobotSpec",
    "Scaled",
    "SpringSpec",
    "add_robot",
    "load_robot",
    "make_multibody_plant",
    "make_spring",
    "models_dir",
    "robot_names",
]
