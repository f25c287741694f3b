"""The controllers' storage functions, read from the controller registry.

Every controller's registry entry (:class:`ej_drake.controllers.registry.ControllerEntry`)
declares its storage function, a :class:`StorageFunction`; the shipped ones are
defined in :mod:`ej_drake.controllers.storage` (below this layer) and re-exported
here. ``storage(built, context)`` gets the BuiltScenario and the root Context of
its diagram and returns S (J). The energy audit
(:func:`ej_drake.analysis.energy.audit_energy`) checks
S(t) - S(0) <= integral of y^T tau_ext along a simulation.

:data:`STORAGE_FUNCTIONS` is a read-only view of the registry (config type ->
StorageFunction, the entries that have one), always current: importing this
module registers nothing. To give a controller a storage function: declare it in
its registry entry (``storage=`` of
:func:`ej_drake.controllers.registry.add_builder`), call :func:`register_storage`
for a registered controller, or give the controller system a
``storage_function`` attribute holding one (:func:`storage_for` falls back to it).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Optional

from ej_drake.analysis.loop import check_port
from ej_drake.controllers import registry
from ej_drake.controllers.baseline import motor_pd_storage  # noqa: F401  (re-exported)
from ej_drake.controllers.giusti import (  # noqa: F401  (re-exported for callers)
    giusti_r,
    giusti_storage,
    giusti_supply_rate,
    link_acceleration_and_jerk,
)
from ej_drake.controllers.keppler import keppler_storage  # noqa: F401  (re-exported)
from ej_drake.controllers.ott import (  # noqa: F401  (re-exported for callers)
    ott_base_estimate,
    ott_potential,
    ott_storage,
)
from ej_drake.controllers.storage import StorageFunction


class _RegistryStorage(Mapping):
    """controller config type -> StorageFunction, read from the controller registry
    (only the entries that declare one)."""

    def __getitem__(self, config_type) -> StorageFunction:
        entry = registry.controller_entry(config_type)
        if entry is None or entry.storage is None:
            raise KeyError(config_type)
        return entry.storage

    def __iter__(self):
        for t in registry.controller_types():
            if registry.controller_entry(t).storage is not None:
                yield t

    def __len__(self) -> int:
        return sum(1 for _ in self)

    def __repr__(self) -> str:
        return "STORAGE_FUNCTIONS(" + ", ".join(t.__name__ for t in self) + ")"


#: controller config type (the scenario's ``controller`` entry) -> StorageFunction,
#: a read-only view of the controller registry's entries.
STORAGE_FUNCTIONS: Mapping = _RegistryStorage()


def register_storage(config_type: type, storage: StorageFunction) -> None:
    """Set the storage function of a registered controller config type (its
    registry entry's ``storage``)."""
    check_port(storage.port, f"storage of {config_type.__name__}")
    registry.set_storage(config_type, storage)


def storage_for(built) -> Optional[StorageFunction]:
    """The storage function of a built scenario's controller, or None: its registry
    entry's, else the controller system's ``storage_function`` attribute."""
    spec = built.scenario.controller
    fn = STORAGE_FUNCTIONS.get(type(spec))
    if fn is None:
        fn = getattr(built.controller, "storage_function", None)
    return fn
