"""Points of a sweep: changing scenario fields by dotted path, and expanding axes.

Two kinds of change reach a scenario:

* **Edits** (a sweep's or a case's ``set``, a partial scenario): the keys given in
  the file, flattened to ``("set", path, value)`` and ``("retype", path, class)``
  operations (:func:`edits_from_fragment`). A mapping changes only the keys it
  names; a tag (or a mapping on an empty optional field) first makes the field
  an instance of that class, keeping the fields the old and new class share.
* **Axis values**: one number per axis, written to the field at the axis's path
  (:func:`set_path`), converted to the field's type (float, integer, a list
  entry, or a one-entry list).

Edits and values are plain picklable data, so a point travels to a dask worker
as ``(case, {path: value})`` and the worker rebuilds its scenario from the base.
Point ids (:func:`point_id`) are a hash of the case and the values: the same
point has the same id in every run of the same sweep file.
"""

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import typing
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from ej_drake.typed_yaml import _field_types, _is_union, _Tagged

#: Path prefix of axes that set the sweep's pendulum instead of a scenario field.
PENDULUM = "pendulum"


@dataclasses.dataclass
class Point:
    """One simulation of the sweep: its place in the expansion and what it sets."""

    index: int  # position in the expansion (table order)
    id: str  # stable hash of case and values (point_id)
    case: str  # case label ("" without cases)
    values: Dict[str, float]  # axis path -> value (axes the case skips are absent)


def point_id(case: str, values: Dict[str, float], draw: Optional[int] = None) -> str:
    """12 hex digits identifying (case, values[, Monte Carlo draw index])."""
    key = json.dumps([case, sorted((k, repr(float(v))) for k, v in values.items()), draw])
    return hashlib.sha1(key.encode()).hexdigest()[:12]


# -- edits from a partial scenario ------------------------------------------------
def _is_struct(obj) -> bool:
    return dataclasses.is_dataclass(obj) or bool(getattr(type(obj), "__fields__", None))


def edits_from_fragment(loaded, raw, prefix: str = "") -> List[tuple]:
    """Operations that apply the keys of ``raw`` (the raw YAML mapping, tags kept)
    with the values of ``loaded`` (the same mapping loaded into its dataclass)."""
    ops: List[tuple] = []
    if isinstance(raw, _Tagged):
        raw = raw.value
    if not isinstance(raw, dict):
        return ops
    for key, sub in raw.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        value = getattr(loaded, key)
        inner = sub.value if isinstance(sub, _Tagged) else sub
        if _is_struct(value) and isinstance(inner, dict):
            ops.append(("retype", path, type(value)))
            ops.extend(edits_from_fragment(value, inner, path))
        else:
            ops.append(("set", path, value))
    return ops


def _retyped(current, cls):
    if type(current) is cls:
        return current
    new = cls()
    if current is not None and dataclasses.is_dataclass(current) and dataclasses.is_dataclass(new):
        shared = {f.name for f in dataclasses.fields(new)} & {
            f.name for f in dataclasses.fields(current)
        }
        for name in shared:
            setattr(new, name, copy.deepcopy(getattr(current, name)))
    return new


def apply_edits(root, ops) -> None:
    """Apply :func:`edits_from_fragment` operations to ``root`` in place."""
    for kind, path, value in ops:
        parent, key = _parent(root, path)
        if kind == "retype":
            setattr(parent, key, _retyped(getattr(parent, key), value))
        else:
            setattr(parent, key, copy.deepcopy(value))


def _parent(root, path: str):
    *head, last = path.split(".")
    obj = root
    for part in head:
        obj = getattr(obj, part)
    return obj, last


# -- axis values -------------------------------------------------------------------
def _hints(obj) -> dict:
    return _field_types(type(obj))


def resolve(root, path: str) -> Tuple[Any, Any, Any]:
    """(container, key, declared type) of the field at a dotted path of ``root``;
    a numeric part indexes a list. Raises ValueError saying which part is wrong."""
    parts = path.split(".")
    if not path or any(not p for p in parts):
        raise ValueError(f"'{path}' is not a dotted path (e.g. payload.mass)")
    obj, hint = root, type(root)
    for k, part in enumerate(parts):
        where = ".".join(parts[:k]) or "(top level)"
        last = k == len(parts) - 1
        if isinstance(obj, list):
            if not part.isdigit():
                raise ValueError(f"{where} is a list; '{part}' is not an index")
            i = int(part)
            if i >= len(obj):
                raise ValueError(f"{where} has {len(obj)} entries; index {i} is out of range")
            (item_hint,) = typing.get_args(hint) or (Any,)
            if last:
                return obj, i, item_hint
            obj, hint = obj[i], item_hint
            continue
        fields = _hints(obj)
        if part not in fields:
            kind = type(obj).__name__
            known = ", ".join(fields) if fields else "none"
            raise ValueError(f"'{part}' is not a field of {where} ({kind}; fields: {known})")
        if last:
            return obj, part, fields[part]
        hint, obj = fields[part], getattr(obj, part)
        if obj is None:
            raise ValueError(
                f"{'.'.join(parts[: k + 1])} is not set in the scenario "
                "(None); give it in the sweep's set: first"
            )
    raise AssertionError("unreachable")


def _strip_optional(hint):
    if _is_union(hint):
        members = [m for m in typing.get_args(hint) if m is not type(None)]
        if len(members) == 1:
            return members[0]
    return hint


def convert(value: float, hint, current) -> Any:
    """An axis value as the field's type (float, int, or a one-entry list)."""
    hint = _strip_optional(hint)
    origin = typing.get_origin(hint)
    if hint is bool or isinstance(current, bool):
        raise ValueError("is a yes/no field; axes set numbers (use cases to switch it)")
    if hint is int or (hint is Any and isinstance(current, int)):
        if not float(value).is_integer():
            raise ValueError(f"needs an integer, got {value!r}")
        return int(value)
    if hint is float or (hint is Any and isinstance(current, float)):
        return float(value)
    if origin in (list, typing.List):
        (item,) = typing.get_args(hint) or (float,)
        return [convert(value, item, None)]
    raise ValueError(
        f"is a {getattr(hint, '__name__', hint)} field; axes set numbers "
        "(use a case's set: to change it)"
    )


def set_path(root, path: str, value: float) -> None:
    """Write an axis value to the field at ``path`` of ``root`` (in place)."""
    container, key, hint = resolve(root, path)
    current = container[key] if isinstance(container, list) else getattr(container, key)
    converted = convert(value, hint, current)
    if isinstance(container, list):
        container[key] = converted
    else:
        setattr(container, key, converted)


# -- expansion ---------------------------------------------------------------------
def axis_values(axis, full: bool) -> List[float]:
    """The grid values of an axis (default or --full size)."""
    values = list(axis.full_values) if (full and axis.full_values) else list(axis.values)
    if values:
        return [float(v) for v in values]
    num = axis.full_num if (full and axis.full_num) else axis.num
    if axis.spacing == "log":
        return [float(v) for v in np.geomspace(axis.low, axis.high, num)]
    return [float(v) for v in np.linspace(axis.low, axis.high, num)]


def expand(sweep, full: bool = False) -> List[Point]:
    """Every point of the sweep (grid, or Monte Carlo draws), case by case."""
    cases = sweep.cases or [None]
    points: List[Point] = []
    mc = sweep.sample
    if mc is not None:
        rng = np.random.default_rng(mc.seed)
        count = mc.full_count if (full and mc.full_count) else mc.count
        draws = [{a.path: _draw(a, rng, full) for a in sweep.axes} for _ in range(count)]
    for case in cases:
        label = case.label if case is not None else ""
        skip = set(case.skip_axes) if case is not None else set()
        axes = [a for a in sweep.axes if a.path not in skip]
        if mc is not None:
            for k, draw in enumerate(draws):
                values = {a.path: draw[a.path] for a in axes}
                points.append(Point(len(points), point_id(label, values, k), label, values))
            continue
        grids = [axis_values(a, full) for a in axes]
        for combo in itertools.product(*grids):
            values = {a.path: v for a, v in zip(axes, combo)}
            points.append(Point(len(points), point_id(label, values), label, values))
    return points


def _draw(axis, rng, full: bool) -> float:
    values = list(axis.full_values) if (full and axis.full_values) else list(axis.values)
    if values:
        return float(values[int(rng.integers(len(values)))])
    if axis.spacing == "log":
        return float(math.exp(rng.uniform(math.log(axis.low), math.log(axis.high))))
    return float(rng.uniform(axis.low, axis.high))
