"""Typed YAML loading with errors that name the file, the key path and the value.

pydrake's ``yaml_load_typed`` does the real loading (dataclasses, tagged unions
``!TypeName``, Drake config structs such as ``SimulatorConfig``), but its errors
name neither the file nor where in the nesting the problem is. :func:`load_typed`
first walks the raw YAML against the schema and raises :class:`ConfigError`
with ``file: path.to.key: what is wrong``; only then does it call Drake.
"""

from __future__ import annotations

import collections.abc
import dataclasses
import enum
import types
import typing
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed

from ej_drake.errors import ConfigError, MissingFileError  # ConfigError re-exported

#: Limits on what a configuration file may hold (refused beyond, with the limit named).
MAX_BYTES = 10_000_000
MAX_DEPTH = 64
MAX_VALUES = 1_000_000


class _Tagged:
    def __init__(self, tag: str, value: Any):
        self.tag = tag
        self.value = value


class _TagLoader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats (5e-2, 1e9 are numbers, as in Drake's own
    loader) and duplicate keys refused."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if key in seen:
                raise ConfigError(
                    f"key '{key}' is given twice in one mapping (lines {seen[key] + 1} and "
                    f"{key_node.start_mark.line + 1})",
                    key=str(key),
                )
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


# YAML 1.2's float syntax (PyYAML implements 1.1, where 5e-2 is a string).
_TagLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    __import__("re").compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)
        |[-+]?(?:[0-9][0-9_]*)\.[0-9_]*
        |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        __import__("re").X,
    ),
    list("-+0123456789."),
)


def _construct_tagged(loader, tag_suffix, node):
    if isinstance(node, yaml.MappingNode):
        value = loader.construct_mapping(node, deep=True)
    elif isinstance(node, yaml.SequenceNode):
        value = loader.construct_sequence(node, deep=True)
    else:
        value = loader.construct_scalar(node)
    return _Tagged(tag_suffix, value)


_TagLoader.add_multi_constructor("!", _construct_tagged)


def _is_union(tp) -> bool:
    origin = typing.get_origin(tp)
    return origin is Union or origin is types.UnionType


def _type_name(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def _field_types(cls) -> dict:
    if dataclasses.is_dataclass(cls):
        hints = typing.get_type_hints(cls)
        return {f.name: hints[f.name] for f in dataclasses.fields(cls)}
    fields = getattr(cls, "__fields__", None)
    if fields is not None:  # Drake's pybind config structs
        return {f.name: f.type for f in fields}
    return {}


def _short(value, limit: int = 60) -> str:
    """repr(value), cut: error messages stay one short line (and an alias bomb is
    never expanded into text)."""
    if isinstance(value, (list, dict)):
        return f"a {'list' if isinstance(value, list) else 'mapping'} of {len(value)}"
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def _one_line_yaml(err) -> str:
    """A YAML error as one short line: the problem and where (line, column)."""
    problem = getattr(err, "problem", None) or str(err).splitlines()[0]
    mark = getattr(err, "problem_mark", None)
    return f"{problem} (line {mark.line + 1}, column {mark.column + 1})" if mark else problem


def _scan_depth(data: str) -> None:
    """Raise ConfigError (naming the top-level key and line) if the YAML text nests
    deeper than MAX_DEPTH. Runs on the token stream, which needs no recursion, so a
    5000-deep list is refused before PyYAML's recursive composer sees it."""
    depth, top_key, expect_key = 0, None, False
    opening = (
        yaml.FlowSequenceStartToken,
        yaml.FlowMappingStartToken,
        yaml.BlockSequenceStartToken,
        yaml.BlockMappingStartToken,
    )
    closing = (yaml.FlowSequenceEndToken, yaml.FlowMappingEndToken, yaml.BlockEndToken)
    for token in yaml.scan(data, Loader=_TagLoader):
        if isinstance(token, yaml.KeyToken):
            expect_key = depth == 1
        elif isinstance(token, yaml.ScalarToken) and expect_key:
            top_key, expect_key = token.value, False
        elif isinstance(token, opening):
            depth += 1
            if depth > MAX_DEPTH:
                raise ConfigError(
                    f"nested deeper than {MAX_DEPTH} levels (line {token.start_mark.line + 1})",
                    key=top_key,
                    allowed=f"at most {MAX_DEPTH}",
                )
        elif isinstance(token, closing):
            depth -= 1


def _depth_and_size(value, depth=0, counter=None):
    """Raise ConfigError if ``value`` nests deeper than MAX_DEPTH or holds more than
    MAX_VALUES values (aliases count every time they are used)."""
    counter = [0] if counter is None else counter
    counter[0] += 1
    if counter[0] > MAX_VALUES:
        raise ConfigError(
            f"more than {MAX_VALUES:,} values (aliases count each time they are used)",
            allowed=f"at most {MAX_VALUES:,}",
        )
    if depth > MAX_DEPTH:
        raise ConfigError(f"nested deeper than {MAX_DEPTH} levels", allowed=f"at most {MAX_DEPTH}")
    if isinstance(value, _Tagged):
        value = value.value
    if isinstance(value, dict):
        for v in value.values():
            _depth_and_size(v, depth + 1, counter)
    elif isinstance(value, list):
        for v in value:
            _depth_and_size(v, depth + 1, counter)


def _check(tp, value, path: str, errors: list) -> None:
    where = path or "(top level)"
    if tp is Any:
        return
    if _is_union(tp):
        members = typing.get_args(tp)
        if value is None and type(None) in members:
            return
        members = [m for m in members if m is not type(None)]
        if isinstance(value, _Tagged):
            by_name = {_type_name(m): m for m in members}
            if value.tag not in by_name:
                errors.append(
                    f"{where}: unknown type tag '!{value.tag}'; expected one of "
                    + ", ".join("!" + n for n in by_name)
                )
                return
            _check(by_name[value.tag], value.value, path, errors)
            return
        _check(members[0], value, path, errors)
        return
    if isinstance(value, _Tagged):
        if value.tag != _type_name(tp):
            errors.append(f"{where}: unknown type tag '!{value.tag}'; expected !{_type_name(tp)}")
            return
        value = value.value
    origin = typing.get_origin(tp)
    if origin in (list, typing.List):
        (item,) = typing.get_args(tp) or (Any,)
        if not isinstance(value, list):
            errors.append(f"{where}: expected a list, got {_short(value)}")
            return
        for i, v in enumerate(value):
            _check(item, v, f"{path}[{i}]", errors)
        return
    if origin in (dict, typing.Dict):
        _, item = typing.get_args(tp) or (str, Any)
        if not isinstance(value, dict):
            errors.append(f"{where}: expected a mapping, got {_short(value)}")
            return
        for k, v in value.items():
            _check(item, v, f"{path}.{k}" if path else str(k), errors)
        return
    if tp is np.ndarray:
        arr = value if isinstance(value, list) else [value]
        flat = np.asarray(arr, dtype=object).ravel()
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in flat):
            errors.append(f"{where}: expected numbers, got {_short(value)}")
        return
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            errors.append(f"{where}: expected a number, got {_short(value)}")
        return
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            errors.append(f"{where}: expected an integer, got {_short(value)}")
        return
    if tp is bool:
        if not isinstance(value, bool):
            errors.append(f"{where}: expected true or false, got {_short(value)}")
        return
    if tp is str:
        if not isinstance(value, str):
            errors.append(f"{where}: expected a string, got {_short(value)}")
        return
    fields = _field_types(tp)
    if fields:
        if value is None:
            return
        if not isinstance(value, dict):
            errors.append(f"{where}: expected a mapping for {_type_name(tp)}, got {_short(value)}")
            return
        for k, v in value.items():
            sub = f"{path}.{k}" if path else str(k)
            if k not in fields:
                errors.append(
                    f"{sub}: unknown key '{k}' for {_type_name(tp)}; known keys: "
                    + ", ".join(fields)
                )
                continue
            _check(fields[k], v, sub, errors)


def load_typed(schema, filename: Optional[Union[str, Path]] = None, data: Optional[str] = None):
    """Load YAML (a file, or a string ``data``) into ``schema`` with checked errors.

    Raises:
        FileNotFoundError: the file does not exist (named).
        ConfigError: a key is unknown, a value has the wrong type or a tag is
            unknown; the message is ``<file>: <key.path>: <problem>``.
    """
    if (filename is None) == (data is None):
        raise TypeError("give exactly one of filename or data")
    source = "<string>"
    if filename is not None:
        source = str(filename)
        path = Path(filename)
        if not path.is_file():
            raise MissingFileError(
                "no such file" if not path.exists() else "not a file", file=source
            )
        if path.stat().st_size > MAX_BYTES:
            raise ConfigError(
                f"the file has {path.stat().st_size:,} bytes",
                file=source,
                allowed=f"at most {MAX_BYTES:,}",
            )
        try:
            data = path.read_text()
        except UnicodeDecodeError:
            raise ConfigError("not a text file (YAML is text)", file=source) from None
    if "\0" in data:
        raise ConfigError("not a text file (YAML is text)", file=source)
    if not data.strip() or all(
        not ln.strip() or ln.lstrip().startswith("#") for ln in data.splitlines()
    ):
        raise ConfigError("the file is empty", file=source)
    try:
        _scan_depth(data)  # before composing: PyYAML's composer recurses
        raw = yaml.load(data, Loader=_TagLoader)
    except ConfigError as err:
        raise err.located(source) from None
    except RecursionError:
        raise ConfigError(
            f"nested deeper than {MAX_DEPTH} levels", file=source, allowed=f"at most {MAX_DEPTH}"
        ) from None
    except yaml.YAMLError as err:
        raise ConfigError(f"not valid YAML: {_one_line_yaml(err)}", file=source) from None
    try:
        _depth_and_size(raw)
    except ConfigError as err:
        raise err.located(source) from None
    errors: list = []
    _check(schema, raw if raw is not None else {}, "", errors)
    if errors:
        first = errors[0]
        key, _, msg = first.partition(": ")
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise ConfigError(msg + more, file=source, key=key)
    try:
        return yaml_load_typed(schema=schema, data=data)
    except (RuntimeError, ValueError, TypeError) as err:
        raise ConfigError(str(err), file=source) from None


# --- What a schema may declare (ej_drake.register_controller checks a plugin's) ---
#
# Determined by reading pydrake/common/yaml.py (Drake 1.51, _merge_yaml_dict_item_into_target
# and _create_from_schema) and by loading every case through load_typed (the tests in
# tests/test_plugins.py): Drake reads a field through dataclasses.Field.type, and
# :func:`_check` above walks the same types through their annotations.

#: The field types both loaders read, as documented (docs/scenarios.md, "Your own
#: controller"): each entry is what :func:`type_problem` accepts.
READABLE_TYPES = (
    "float, int, bool, str; numpy.ndarray (numbers, any shape); List[T] or list[T]; "
    "Dict[str, T] or dict[str, T]; Optional[T] (T | None); a dataclass whose fields "
    "all have defaults and readable types; a Union of such dataclasses (picked by "
    "tag); a Drake config struct (e.g. SimulatorConfig); T is any of these, and a "
    "list or dict inside a list, a dict or an Optional is spelled list[...] or "
    "dict[...] (Drake cannot create typing.List or typing.Dict)"
)

_ANY_READABLE = "float, int, bool, str, List[...], Dict[str, ...], Optional[...], a dataclass"


def _spell(tp) -> str:
    """A type as it is written in Python (``List[float]``, ``list``, ``numpy.ndarray``)."""
    if isinstance(tp, str):
        return tp
    if tp is Any:  # a class since Python 3.11
        return "Any"
    if isinstance(tp, type) and typing.get_origin(tp) is None:
        module = getattr(tp, "__module__", "builtins")
        return tp.__qualname__ if module == "builtins" else f"{module}.{tp.__qualname__}"
    return repr(tp).replace("typing.", "")


def _guess_item(values) -> str:
    """The scalar type a default's entries suggest (float if they say nothing)."""
    values = list(values)
    for tp in (bool, int, str):
        if values and all(type(v) is tp for v in values):
            return tp.__name__
    return "float"


def _is_drake_struct(tp) -> bool:
    return (
        isinstance(tp, type)
        and getattr(tp, "__module__", "").startswith("pydrake")
        and isinstance(getattr(tp, "__fields__", None), (list, tuple))
    )


def _suggest(tp, default) -> str:
    """A type that works in place of the unreadable ``tp``."""
    origin = typing.get_origin(tp)
    if tp in (list, tuple, set, frozenset) or origin in (tuple, set, frozenset):
        return f"List[{_guess_item(default if isinstance(default, (list, tuple)) else [])}]"
    if origin is list:  # bare typing.List
        return f"List[{_guess_item(default if isinstance(default, list) else [])}]"
    if tp is dict or origin in (dict, collections.abc.Mapping, collections.abc.MutableMapping):
        args = typing.get_args(tp)
        if len(args) == 2:
            return f"Dict[str, {_spell(args[1])}]"
        return f"Dict[str, {_guess_item(default.values() if isinstance(default, dict) else [])}]"
    if isinstance(tp, type):
        if issubclass(tp, np.bool_):
            return "bool"
        if issubclass(tp, np.integer):
            return "int"
        if issubclass(tp, np.number):
            return "float"
        if issubclass(tp, (Path, bytes, enum.Enum)):
            return "str"
        if issubclass(tp, np.ndarray) or origin is np.ndarray:
            return "numpy.ndarray"
    if origin is np.ndarray:
        return "numpy.ndarray"
    if origin is typing.Literal:
        return "str"
    return _ANY_READABLE


def resolved_fields(cls) -> list:
    """The dataclass ``cls``'s fields with their types as objects: a string
    annotation (``from __future__ import annotations``) is resolved and written
    back into ``Field.type``, which is what Drake's loader reads. Raises NameError
    (or whatever resolving raises) if an annotation names nothing."""
    fields = dataclasses.fields(cls)
    if any(isinstance(f.type, str) for f in fields):
        hints = typing.get_type_hints(cls)
        for f in fields:
            if isinstance(f.type, str):
                f.type = hints[f.name]
    return list(fields)


def type_problem(tp, default=dataclasses.MISSING, inner=False, _seen=()) -> Optional[tuple]:
    """None if both loaders (Drake's ``yaml_load_typed`` and :func:`_check`) read a
    field of type ``tp`` (:data:`READABLE_TYPES`), else ``(key, problem, use)``:
    ``key`` the dotted key below the field where the problem is ("" = the field
    itself), ``problem`` what is wrong and ``use`` a type that works (None: the
    problem says what to do). ``default`` is
    the field's default (it suggests the element type of a bare ``list``);
    ``inner``: ``tp`` sits inside a list, a dict or an Optional, where Drake creates
    a fresh value of it."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)

    def cannot(use=None):
        use = use or _suggest(tp, default)
        if inner:  # Drake creates the value: builtin spellings only
            use = use.replace("List[", "list[").replace("Dict[", "dict[")
        return "", f"type '{_spell(tp)}' cannot be read from a scenario file", use

    def wrap(found, template):
        # An unreadable element: name the field's whole type, and mend the element.
        if found is None or found[0] or found[2] in (None, _ANY_READABLE):
            return found
        why = "; " + found[1].split("(", 1)[1].rstrip(")") if "Drake cannot" in found[1] else ""
        problem = f"type '{_spell(tp)}' cannot be read from a scenario file{why}"
        return "", problem, template % found[2]

    if isinstance(tp, str):
        return "", f"annotation '{tp}' is not resolved", "a type, not a string"
    if tp in (float, int, bool, str) or tp is np.ndarray:
        return None
    if _is_union(tp):
        members = [m for m in args if m is not type(None)]
        if len(members) == 1:
            if args[-1] is not type(None):  # Drake's Optional is Union[T, None] only
                inside = _spell(members[0])
                return (
                    "",
                    f"type 'Union[None, {inside}]' (None first) cannot be read from a "
                    "scenario file",
                    f"Optional[{inside}]",
                )
            return wrap(type_problem(members[0], inner=True, _seen=_seen), "Optional[%s]")
        if not all(dataclasses.is_dataclass(m) or _is_drake_struct(m) for m in members):
            return cannot("one type, Optional[T], or a Union of dataclasses picked by tag")
        names = [m.__name__ for m in members]
        if len(set(names)) != len(names):
            return cannot("a Union of dataclasses with different class names (the tags)")
        for m in members:
            found = type_problem(m, inner=True, _seen=_seen)
            if found is not None:
                return found
        return None
    if origin in (list, dict):
        if len(args) != (1 if origin is list else 2):
            return cannot()
        if origin is dict and args[0] is not str:
            return cannot(f"Dict[str, {_spell(args[1])}]")
        written = _spell(tp)
        head = written.split("[", 1)[0]
        if inner and not isinstance(tp, types.GenericAlias):  # typing.List[...], Dict[...]
            return (
                "",
                f"type '{written}' cannot be read inside a list, a dict or an Optional "
                "(Drake cannot create typing.List or typing.Dict there)",
                head.lower() + written[len(head) :],
            )
        template = f"{head}[%s]" if origin is list else f"{head}[str, %s]"
        return wrap(type_problem(args[-1], inner=True, _seen=_seen), template)
    if _is_drake_struct(tp):
        return None
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if tp in _seen:
            return "", f"dataclass {tp.__name__} contains itself", "a dataclass that does not"
        try:
            fields = resolved_fields(tp)
        except Exception as err:
            return "", f"annotations of {tp.__name__} cannot be resolved ({err})", "real types"
        for f in fields:
            found = field_problem(tp, f, _seen + (tp,))
            if found is not None:
                key, problem, use = found
                return f".{f.name}{key}", problem, use
        return None
    return cannot()


def field_problem(cls, field: dataclasses.Field, _seen=()) -> Optional[tuple]:
    """:func:`type_problem` of one field of the dataclass ``cls`` (its type already
    resolved, :func:`resolved_fields`), plus the default every field needs: Drake
    creates ``cls()`` and fills in the keys a file gives."""
    if field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
        return (
            "",
            f"has no default (give every field of {cls.__name__} a default: the scenario "
            f"loader creates {cls.__name__}() and sets the keys a file gives)",
            None,
        )
    default = field.default
    if default is dataclasses.MISSING:
        try:
            default = field.default_factory()
        except Exception:
            default = dataclasses.MISSING
    return type_problem(field.type, default, _seen=_seen)
