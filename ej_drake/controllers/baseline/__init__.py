"""The baseline controllers: the motor PD with static gravity compensation
(``!MotorPd``) and zero torque (``!ZeroTorque``), for every robot.

Modules: ``law`` (the scenario entries and the controller systems), ``compiled``
(the motor PD's numba step), ``storage`` (the motor PD's storage function for the
energy audit).
"""

from ej_drake.controllers.baseline.law import (
    MotorPd,
    MotorPdController_,
    ZeroTorque,
    ZeroTorqueController_,
    build_motor_pd,
    build_zero_torque,
)
from ej_drake.controllers.baseline.storage import (
    MOTOR_PD_STORAGE,
    motor_pd_storage,
)
from ej_drake.scalars import float_classes

__all__ = [
    "MOTOR_PD_STORAGE",
    "MotorPd",
    "MotorPdController",
    "MotorPdController_",
    "ZeroTorque",
    "ZeroTorqueController",
    "ZeroTorqueController_",
    "build_motor_pd",
    "build_zero_torque",
    "motor_pd_storage",
]


# The float classes, made on first use (ej_drake.scalars).
__getattr__, __dir__ = float_classes(
    globals(), MotorPdController=MotorPdController_, ZeroTorqueController=ZeroTorqueController_
)
