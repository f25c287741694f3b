"""A shipped or user scenario with some fields changed: :func:`with_changes`.

The one way the experiments, the analyses and the live viewer vary a scenario
(a controller law's gains, the duration, the simulator's accuracy...)::

    with_changes("hand_arm_move", duration=2.0, controller__kp=[300.0] * 4,
                 simulator__accuracy=1e-6)

A keyword is a field path with ``__`` between the levels (``controller__kp`` is
``controller.kp``); its value replaces that field. The changes are applied in
the order given, so ``controller=spec, controller__kp=[...]`` first replaces the
controller, then changes the new one's ``kp``. The input is never mutated: the
result is a new :class:`~ej_drake.scenario.schema.LoadedScenario` (the same file,
so relative paths resolve as before) whose scenario shares no mutable part with
the input or the keyword values (both are copied, then every dataclass on a
changed path is rebuilt by ``dataclasses.replace``). An unknown field raises a
:class:`~ej_drake.errors.ScenarioError` naming the dotted key, and the changed
scenario is checked like a loaded file
(:func:`~ej_drake.scenario.schema.check_scenario`).
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import List, Optional, Union

from ej_drake.errors import ScenarioError
from ej_drake.scenario.schema import LoadedScenario, check_scenario, load_scenario

__all__ = ["with_changes"]


def with_changes(loaded_or_name: Union[LoadedScenario, str, Path], **changes) -> LoadedScenario:
    """``loaded_or_name`` (a LoadedScenario, a shipped scenario's name such as
    ``"hand_arm_move"``, or a path; names and paths go through
    :func:`~ej_drake.scenario.schema.load_scenario`) with the fields ``changes``
    changed (module docstring). Raises a ScenarioError naming the file and the
    dotted key for an unknown field or a value the scenario checks refuse."""
    if isinstance(loaded_or_name, LoadedScenario):
        loaded = loaded_or_name
    else:
        loaded = load_scenario(loaded_or_name)
    where = loaded.path if loaded.path is not None else "scenario"
    scenario = copy.deepcopy(loaded.scenario)
    for key, value in changes.items():
        parts = key.split("__")
        if not all(parts):
            raise ScenarioError(
                f"'{key}' is not a field path", file=where, key=key, allowed="e.g. controller__kp"
            )
        scenario = _replaced(scenario, parts, copy.deepcopy(value), [], where)
    check_scenario(scenario, where)
    return LoadedScenario(scenario=scenario, path=loaded.path)


def _field_names(obj) -> Optional[List[str]]:
    """The field names of a dataclass or of a pydrake struct (``SimulatorConfig``:
    its ``__fields__``); None for anything else (a number, a list, None)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return [f.name for f in dataclasses.fields(obj)]
    fields = getattr(type(obj), "__fields__", None)
    if fields is not None and not isinstance(obj, type):
        return [f.name for f in fields]
    return None


def _replaced(obj, parts: List[str], value, done: List[str], where):
    """A copy of ``obj`` with the field path ``parts`` set to ``value``; ``done`` is
    the path down to ``obj`` (for the error's key)."""
    name, rest = parts[0], parts[1:]
    here = ".".join(done + [name])
    names = _field_names(obj)
    if names is None:
        section = ".".join(done)
        raise ScenarioError(
            f"{section} is {_kind(obj)}, it has no field '{name}'",
            file=where,
            key=here,
            allowed=f"set {'__'.join(done)}= as a whole",
        )
    if name not in names:
        raise ScenarioError(
            f"no such field of {type(obj).__name__}",
            file=where,
            key=here,
            allowed="one of " + ", ".join(names),
        )
    new = value if not rest else _replaced(getattr(obj, name), rest, value, done + [name], where)
    if dataclasses.is_dataclass(obj):
        return dataclasses.replace(obj, **{name: new})
    out = copy.copy(obj)  # a pydrake struct: a copy with the one attribute set
    setattr(out, name, new)
    return out


def _kind(obj) -> str:
    return "None" if obj is None else f"a {type(obj).__name__}"
