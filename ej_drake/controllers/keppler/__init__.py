"""Keppler, Lakatos, Ott, Albu-Schaeffer (CDC 2016): passivity-based link-side
tracking and damping assignment for nonlinear elastic joints (``!KepplerPb``).

Modules: ``law`` (the scenario entry and the controller system, Keppler (17)-(20)),
``eta`` (the motor coordinates eta (7) and the terms of the law), ``damping``
(constant and modal damping assignment, Sec. IV), ``compiled`` (the numba twin of
the law for float simulation), ``closed_loop`` (the closed loop at a simulated
state and the storage S = (27) + (28), for audits), ``storage`` (the registry's
storage function).
"""

from ej_drake.controllers.keppler.law import (
    KepplerController_,
    KepplerPb,
    build_keppler,
    check_kp,
    keppler_torque,
)
from ej_drake.controllers.keppler.storage import (
    KEPPLER_STORAGE,
    keppler_storage,
)
from ej_drake.scalars import float_classes

__all__ = [
    "KEPPLER_STORAGE",
    "KepplerController",
    "KepplerController_",
    "KepplerPb",
    "build_keppler",
    "check_kp",
    "keppler_storage",
    "keppler_torque",
]


# The float class, made on first use (ej_drake.scalars).
__getattr__, __dir__ = float_classes(globals(), KepplerController=KepplerController_)
