"""Your own controller in scenario YAML: :func:`register_controller`.

A controller is a config dataclass (its class name is the YAML tag: ``class MyPd``
is written ``controller: !MyPd {kp: [...]}``) and a builder
``builder(config, model) -> System`` that returns a Drake System on the port
contract (inputs ``desired`` and ``measured_state``, output ``motor_torque``; see
docs/port_contract.md); ``model`` is the :class:`ej_drake.controllers.ControllerModel`
of the scenario's robot (its dynamics core gives M, C, g and their derivatives)::

    import dataclasses
    import ej_drake

    @dataclasses.dataclass
    class MyPd:
        kp: list = dataclasses.field(default_factory=lambda: [100.0])

    def build_my_pd(config, model):
        return MyPdController(model, config.kp)   # a LeafSystem of yours

    ej_drake.register_controller(MyPd, build_my_pd)

After that, :func:`ej_drake.scenario.load_scenario` accepts ``!MyPd`` and
:func:`ej_drake.scenario.build_scenario` builds it; sampling, saturation, logging
and the divergence guard apply as for the shipped controllers.

For the command line (and the worker processes of a sweep, which import nothing of
yours), register from an installed package through the entry-point group
``ej_drake.controllers``: each entry point names a callable that calls
:func:`register_controller`; they are loaded before the first scenario is read::

    [project.entry-points."ej_drake.controllers"]
    my_pd = "my_package.controllers:register"
"""

from __future__ import annotations

import dataclasses
import typing
from typing import Callable, Union

from ej_drake.controllers import registry

#: Entry-point group whose callables register controllers (module docstring).
ENTRY_POINT_GROUP = "ej_drake.controllers"

_entry_points_loaded = False


def register_controller(config_type: type, builder: Callable, sampled: bool = False) -> None:
    """Make ``config_type`` a scenario ``controller`` entry (YAML tag ``!ClassName``)
    built by ``builder(config, model)``; with ``sampled``, ``builder(config, model,
    control_period, holds_torque=...)`` (a controller with internal state updated at
    the control period, like Giusti's). Registering the same type again replaces its
    builder; another type with a taken tag name is refused (ValueError)."""
    from ej_drake.scenario.schema import Scenario

    if not (isinstance(config_type, type) and dataclasses.is_dataclass(config_type)):
        raise TypeError(f"register_controller: {config_type!r} is not a dataclass type")
    if not callable(builder):
        raise TypeError(f"register_controller: builder {builder!r} is not callable")
    name = config_type.__name__
    taken = {t.__name__: t for t in registry.controller_types()}
    if name in taken and taken[name] is not config_type:
        raise ValueError(
            f"register_controller: the tag !{name} is taken by "
            f"{taken[name].__module__}.{name}; name the class differently"
        )
    registry.add_builder(config_type, builder, sampled=sampled)
    spec = Union[tuple(registry.controller_types())]
    # The scenario's field type is what both YAML loaders read (ours through the
    # annotations, Drake's through the dataclass field).
    Scenario.__annotations__["controller"] = spec
    Scenario.__dataclass_fields__["controller"].type = spec
    typing.get_type_hints(Scenario)  # fails here, not at the first load, if unusable


def load_entry_points() -> None:
    """Run every ``ej_drake.controllers`` entry point once (module docstring)."""
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        ep.load()()
