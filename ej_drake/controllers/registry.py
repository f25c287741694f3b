"""Which scenario entry builds which controller (the YAML tag picks the type).

Each controller module defines a config dataclass (the YAML entry, e.g.
``!MotorPd {...}``) and a build function ``(config, ControllerModel) -> System``.
``ControllerSpec`` is the union of the shipped ones; a user's controller is added
with :func:`ej_drake.register_controller` (``ej_drake.scenario.plugins``, which
calls :func:`add_builder` and widens the scenario's ``controller`` field).
"""

from __future__ import annotations

from typing import Union

from ej_drake.controllers.baseline import MotorPd, ZeroTorque, build_motor_pd, build_zero_torque
from ej_drake.controllers.giusti import ClassicalId, FwdIdPb, IdPb, Pdfc, build_giusti
from ej_drake.controllers.keppler import KepplerPb, build_keppler
from ej_drake.controllers.ott import OttCompliance, build_ott

ControllerSpec = Union[
    MotorPd, ZeroTorque, OttCompliance, KepplerPb, IdPb, FwdIdPb, ClassicalId, Pdfc
]

_BUILDERS = {
    MotorPd: build_motor_pd,
    ZeroTorque: build_zero_torque,
    OttCompliance: build_ott,
    KepplerPb: build_keppler,
    IdPb: build_giusti,
    FwdIdPb: build_giusti,
    ClassicalId: build_giusti,
    Pdfc: build_giusti,
}


def add_builder(config_type: type, builder, sampled: bool = False) -> None:
    """Register ``builder`` for ``config_type`` (see ej_drake.scenario.plugins)."""
    _BUILDERS[config_type] = builder
    if sampled:
        _SAMPLED.add(builder)
    else:
        _SAMPLED.discard(builder)


def controller_types() -> list:
    """Every registered controller config type, shipped ones first."""
    return list(_BUILDERS)


def default_controller():
    return MotorPd()


#: Builders of controllers with internal dynamics that follow the sampling period
#: (called as ``builder(spec, model, control_period)``).
_SAMPLED = {build_giusti}


def build_controller(spec, model, control_period: float = 0.0, holds_torque: bool = True):
    """Build the controller LeafSystem for a scenario's ``controller`` entry.

    ``control_period`` (s, 0 = continuous) reaches the controllers whose internal
    state is sampled with the control (Giusti's virtual motors); ``holds_torque``
    says whether such a controller holds its sampled torque itself (a continuous
    plant downstream) or outputs it directly (a discrete plant samples it)."""
    try:
        builder = _BUILDERS[type(spec)]
    except KeyError:
        raise ValueError(f"no controller builder for {type(spec).__name__}") from None
    if builder in _SAMPLED:
        return builder(spec, model, control_period, holds_torque=holds_torque)
    return builder(spec, model)
