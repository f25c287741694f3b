"""Your own controller in scenario YAML: :func:`register_controller`.

A controller is a config dataclass (its class name is the YAML tag: ``class MyPd``
is written ``controller: !MyPd {kp: [...]}``) and a builder
``builder(config, model) -> System`` that returns a Drake System on the port
contract (inputs ``desired`` and ``measured_state``, output ``motor_torque``; see
docs/port_contract.md); ``model`` is the :class:`ej_drake.controllers.ControllerModel`
of the scenario's robot (its dynamics core gives M, C, g and their derivatives).
A complete one, a motor-side PD, as the module ``my_package/controllers.py`` of a
package of yours (tests/test_plugins.py installs and runs this text as it is)::

    import dataclasses
    from typing import List

    from pydrake.systems.framework import LeafSystem

    import ej_drake


    @dataclasses.dataclass
    class MyPd:
        # u = kp (q_d - x) - kd x_dot, x the motor angle of an elastic joint and the
        # link angle of a rigid one; one gain per measured joint, or one for all.
        kp: List[float] = dataclasses.field(default_factory=lambda: [100.0])
        kd: List[float] = dataclasses.field(default_factory=lambda: [10.0])


    class MyPdController(LeafSystem):
        def __init__(self, model, kp, kd):
            super().__init__()
            self._model = model
            self._kp = model.check_gain("kp", kp, low=0.0)  # one per joint, checked
            self._kd = model.check_gain("kd", kd, low=0.0)
            n = model.n_measured
            self._desired = self.DeclareVectorInputPort("desired", 5 * n)
            self._measured = self.DeclareVectorInputPort(
                "measured_state", model.measured_state_size
            )
            self.DeclareVectorOutputPort("motor_torque", n, self._calc)

        def _calc(self, context, output):
            q_d = self._model.split_desired(self._desired.Eval(context))[0]
            q, theta, v, theta_dot = self._model.split_measured(self._measured.Eval(context))
            x, x_dot = q.copy(), v.copy()
            elastic = self._model.layout.elastic_in_measured
            x[elastic], x_dot[elastic] = theta, theta_dot
            output.SetFromVector(self._kp * (q_d - x) - self._kd * x_dot)


    def build_my_pd(config, model):
        return MyPdController(model, config.kp, config.kd)


    def register():
        ej_drake.register_controller(MyPd, build_my_pd)

After ``register()``, :func:`ej_drake.scenario.load_scenario` accepts ``!MyPd`` and
:func:`ej_drake.scenario.build_scenario` builds it; sampling, saturation, logging
and the divergence guard apply as for the shipped controllers.

Every field needs a default and a type the scenario loader reads
(:data:`ej_drake.typed_yaml.READABLE_TYPES`): float, int, bool, str,
numpy.ndarray, ``List[T]`` / ``list[T]``, ``Dict[str, T]`` / ``dict[str, T]``,
``Optional[T]``, a dataclass of such fields, a Union of such dataclasses (picked by
tag) or a Drake config struct, where a list or dict inside a list, a dict or an
Optional is written ``list[...]`` / ``dict[...]``. Anything else (``kp: list``,
``Tuple[float, float]``, ``Any``, ``pathlib.Path``, ``Literal[...]``) is refused
by :func:`register_controller` with one line (:class:`ej_drake.errors.PluginError`):
``register_controller: MyPd.kp: type 'list' cannot be read from a scenario file
(use List[float])``.

For the command line (and the worker processes of a sweep, which import nothing of
yours), register from an installed package through the entry-point group
``ej_drake.controllers`` in its pyproject.toml: each entry point names a callable
that calls :func:`register_controller`; they are loaded before the first scenario
is read, and a refused one makes ``ej-drake`` exit with code 2 and that line::

    [project.entry-points."ej_drake.controllers"]
    my_pd = "my_package.controllers:register"
"""

from __future__ import annotations

import dataclasses
from typing import Callable

from ej_drake.controllers import registry
from ej_drake.scenario.entry_points import ENTRY_POINT_GROUP, load_entry_points

__all__ = ["ENTRY_POINT_GROUP", "load_entry_points", "register_controller"]


def register_controller(
    config_type: type, builder: Callable, sampled: bool = False, storage=None
) -> None:
    """Make ``config_type`` a scenario ``controller`` entry (YAML tag ``!ClassName``)
    built by ``builder(config, model)``; with ``sampled``, ``builder(config, model,
    control_period, holds_torque=...)`` (a controller with internal state updated at
    the control period, like Giusti's). Registering the same type again replaces its
    builder. ``storage``: the controller's storage function
    (:class:`ej_drake.controllers.storage.StorageFunction`), which ``ej-drake check``
    audits along a run; None: no energy audit for it.

    Refused, with :class:`ej_drake.errors.PluginError` and one line naming the class
    and the field (nothing is registered then): a ``config_type`` that is not a
    dataclass type; a field without a default (the loader creates
    ``config_type()``); a field type the scenario loader cannot read
    (:data:`ej_drake.typed_yaml.READABLE_TYPES`: ``kp: list`` is refused, use
    ``List[float]``); a ``config_type()`` that raises; a builder that is not
    callable; another class with the same name (the tag is taken:
    :class:`ej_drake.errors.TagTakenError`, also a ``ValueError``). PluginError is a
    ``TypeError``, not a :class:`ej_drake.errors.ScenarioError`: it is a programming
    error of the plugin, found here, before any scenario file (which a ScenarioError
    would name) is read; as an ej-drake error it makes ``ej-drake`` exit with code 2
    and that line. String annotations (``from __future__ import annotations``) are
    resolved and written into the dataclass fields, which Drake's loader reads."""
    from ej_drake.errors import PluginError, TagTakenError
    from ej_drake.scenario.schema import use_controller_types
    from ej_drake.typed_yaml import field_problem, resolved_fields

    if not (isinstance(config_type, type) and dataclasses.is_dataclass(config_type)):
        raise PluginError(
            f"register_controller: {config_type!r} is not a dataclass type "
            "(use a @dataclasses.dataclass class: its name is the YAML tag)"
        )
    name = config_type.__name__
    if not callable(builder):
        raise PluginError(
            f"register_controller: {name}: the builder {builder!r} is not callable "
            "(use a function builder(config, model) -> System)"
        )
    try:
        fields = resolved_fields(config_type)
    except Exception as err:
        raise PluginError(
            f"register_controller: {name}: its annotations cannot be resolved "
            f"({type(err).__name__}: {err})"
        ) from None
    for field in fields:
        found = field_problem(config_type, field)
        if found is not None:
            key, problem, use = found
            advice = "" if use is None else f" (use {use})"
            raise PluginError(f"register_controller: {name}.{field.name}{key}: {problem}{advice}")
    try:
        config_type()
    except Exception as err:
        raise PluginError(
            f"register_controller: {name}() raises {type(err).__name__}: {err} (the scenario "
            f"loader creates {name}() and sets the keys a file gives)"
        ) from None
    taken = {t.__name__: t for t in registry.controller_types()}
    if name in taken and taken[name] is not config_type:
        raise TagTakenError(
            f"register_controller: the tag !{name} is taken by "
            f"{taken[name].__module__}.{name}; name the class differently"
        )
    from ej_drake.controllers.storage import StorageFunction

    if storage is not None and not isinstance(storage, StorageFunction):
        raise PluginError(
            f"register_controller: {name}: storage {storage!r} is not a StorageFunction "
            "(use ej_drake.controllers.storage.StorageFunction(fn, port=...))"
        )
    registry.add_builder(config_type, builder, sampled=sampled, storage=storage)
    use_controller_types(registry.controller_types())
