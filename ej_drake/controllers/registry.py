"""Which scenario entry builds which controller (the YAML tag picks the type).

Each controller package (``ej_drake/controllers/<name>/``) defines a config
dataclass (the YAML entry, e.g. ``!MotorPd {...}``), a build function
``(config, ControllerModel) -> System`` and its storage function.
``ControllerSpec`` is the union of the shipped ones. The registry holds one
:class:`ControllerEntry` per config type: its builder, whether the builder takes
the sampling period, and its storage function (a
:class:`~ej_drake.controllers.storage.StorageFunction` for the energy audit, or
None). The shipped entries are declared below, in this module; nothing is
registered by importing another module. A user's controller is added with
:func:`ej_drake.register_controller` (``ej_drake.scenario.plugins``, which calls
:func:`add_builder` and widens the scenario's ``controller`` field).
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Dict, Optional, Union

from ej_drake.controllers.baseline import (
    MOTOR_PD_STORAGE,
    MotorPd,
    ZeroTorque,
    build_motor_pd,
    build_zero_torque,
)
from ej_drake.controllers.giusti import (
    GIUSTI_STORAGE,
    ClassicalId,
    FwdIdPb,
    IdPb,
    Pdfc,
    build_giusti,
)
from ej_drake.controllers.keppler import KEPPLER_STORAGE, KepplerPb, build_keppler
from ej_drake.controllers.ott import OTT_STORAGE, OttCompliance, build_ott
from ej_drake.controllers.storage import StorageFunction

ControllerSpec = Union[
    MotorPd, ZeroTorque, OttCompliance, KepplerPb, IdPb, FwdIdPb, ClassicalId, Pdfc
]


@dataclasses.dataclass(frozen=True)
class ControllerEntry:
    """One registered controller.

    ``builder(config, model)`` builds its System; with ``sampled`` True it is
    called as ``builder(config, model, control_period, holds_torque=...)`` (a
    controller whose internal dynamics follow the sampling period). ``storage``:
    its storage function for the energy audit of ``ej-drake check``, or None."""

    builder: Callable
    sampled: bool = False
    storage: Optional[StorageFunction] = None


_ENTRIES: Dict[type, ControllerEntry] = {
    MotorPd: ControllerEntry(build_motor_pd, storage=MOTOR_PD_STORAGE),
    ZeroTorque: ControllerEntry(build_zero_torque),
    OttCompliance: ControllerEntry(build_ott, storage=OTT_STORAGE),
    KepplerPb: ControllerEntry(build_keppler, storage=KEPPLER_STORAGE),
    IdPb: ControllerEntry(build_giusti, sampled=True, storage=GIUSTI_STORAGE),
    FwdIdPb: ControllerEntry(build_giusti, sampled=True, storage=GIUSTI_STORAGE),
    ClassicalId: ControllerEntry(build_giusti, sampled=True),
    Pdfc: ControllerEntry(build_giusti, sampled=True),
}


def add_builder(
    config_type: type,
    builder,
    sampled: bool = False,
    storage: Optional[StorageFunction] = None,
) -> None:
    """Register ``builder`` (and its storage function) for ``config_type``,
    replacing any entry it had (see ej_drake.scenario.plugins)."""
    _ENTRIES[config_type] = ControllerEntry(builder, bool(sampled), storage)


def set_storage(config_type: type, storage: Optional[StorageFunction]) -> None:
    """Give the registered controller ``config_type`` the storage function
    ``storage`` (None removes it); ValueError if it is not registered."""
    try:
        entry = _ENTRIES[config_type]
    except KeyError:
        raise ValueError(
            f"no registered controller {config_type.__name__} (register it first: "
            "ej_drake.register_controller)"
        ) from None
    _ENTRIES[config_type] = dataclasses.replace(entry, storage=storage)


def controller_entry(config_type: type) -> Optional[ControllerEntry]:
    """The registry entry of a controller config type, or None."""
    return _ENTRIES.get(config_type)


def controller_types() -> list:
    """Every registered controller config type, shipped ones first."""
    return list(_ENTRIES)


def default_controller():
    return MotorPd()


def build_controller(spec, model, control_period: float = 0.0, holds_torque: bool = True):
    """Build the controller LeafSystem for a scenario's ``controller`` entry.

    ``control_period`` (s, 0 = continuous) reaches the controllers whose internal
    state is sampled with the control (Giusti's virtual motors); ``holds_torque``
    says whether such a controller holds its sampled torque itself (a continuous
    plant downstream) or outputs it directly (a discrete plant samples it)."""
    try:
        entry = _ENTRIES[type(spec)]
    except KeyError:
        raise ValueError(f"no controller builder for {type(spec).__name__}") from None
    if entry.sampled:
        return entry.builder(spec, model, control_period, holds_torque=holds_torque)
    return entry.builder(spec, model)
