"""Loading and checking a sweep file; the plan its workers run.

:func:`load_sweep` reads a sweep file with the project's typed YAML loader
(unknown keys, wrong types and bad tags are :class:`~ej_drake.typed_yaml.ConfigError`
naming the file and the dotted key), then checks what types cannot: an axis
with no values, a path that is not a field, a metric or figure that does not
exist, and every point's scenario (each one is built from the base and checked
as the scenario loader checks a file), so a bad sweep fails before any worker
starts. Errors name the sweep file and the key (``axes[1].path``).

A :class:`Plan` is what workers need: the base scenario's reference (a shipped
name, which resolves on any worker with ej-drake installed, or an absolute path),
the edits, the metrics and settings; it is small and picklable.
"""

import dataclasses
import hashlib
import math
from pathlib import Path
from typing import Dict, List, Optional, Union

import yaml

import ej_drake
from ej_drake.sweep import points as pts
from ej_drake.sweep.spec import HeatMap, Lines, Pendulum, Strip, Sweep
from ej_drake.typed_yaml import ConfigError, _TagLoader, load_typed

REDUCERS = ("max", "min", "mean", "median")


@dataclasses.dataclass
class Plan:
    """What a worker needs to run any point of a sweep (picklable)."""

    key: str  # content hash of the sweep (LoadedSweep.hash)
    version: str  # ej-drake version of the client
    base_ref: str  # shipped scenario name (relative to diagrams/) or absolute path
    edits: list  # the sweep's set: as operations (points.edits_from_fragment)
    case_edits: Dict[str, list]  # case label -> its set: operations
    metrics: List[str]
    pendulum: Optional[Pendulum]
    diverged_error: float
    settling_band: float
    check_interval: float
    source: str  # the sweep file, for messages
    batch: int = 1  # points per batch task (Sweep.batch)


@dataclasses.dataclass
class LoadedSweep:
    """A checked sweep file."""

    spec: Sweep
    path: Path
    base_path: Path
    plan: Plan
    full: bool
    hash: str

    @property
    def name(self) -> str:
        return self.path.stem

    @property
    def title(self) -> str:
        return self.spec.title or self.name

    def points(self) -> List[pts.Point]:
        return pts.expand(self.spec, self.full)

    def axis(self, path: str):
        return next(a for a in self.spec.axes if a.path == path)


def _fail(path, key: str, what: str):
    raise ConfigError(f"{path}: {key}: {what}")


def _resolve_base(spec: Sweep, path: Path):
    from ej_drake.scenario.catalog import scenarios_dir
    from ej_drake.scenario.schema import resolve_scenario_path

    if not spec.base:
        _fail(path, "base", "is empty; name a scenario (a shipped name or a path)")
    local = path.parent / spec.base
    try:
        base_path = local if local.is_file() else resolve_scenario_path(spec.base)
    except FileNotFoundError:
        _fail(
            path,
            "base",
            f"scenario '{spec.base}' not found (a shipped name, see "
            "`ej-drake list`, or a path relative to the sweep file)",
        )
    base_path = base_path.resolve()
    shipped = scenarios_dir().resolve()
    ref = (
        str(base_path.relative_to(shipped)) if base_path.is_relative_to(shipped) else str(base_path)
    )
    return base_path, ref


def _check_axes(spec: Sweep, path: Path) -> None:
    seen = set()
    for i, a in enumerate(spec.axes):
        key = f"axes[{i}]"
        if not a.path:
            _fail(path, f"{key}.path", "is empty; name the field the axis sets")
        if a.path in seen:
            _fail(path, f"{key}.path", f"'{a.path}' is swept twice")
        seen.add(a.path)
        if a.spacing not in ("linear", "log"):
            _fail(path, f"{key}.spacing", f"must be linear or log, got '{a.spacing}'")
        for name in ("values", "full_values"):
            vals = getattr(a, name)
            if any(not math.isfinite(v) for v in vals):
                _fail(path, f"{key}.{name}", f"values must be finite, got {vals}")
            if len(set(vals)) != len(vals):
                _fail(path, f"{key}.{name}", f"has repeated values {vals}")
        ranged = a.low is not None or a.high is not None
        if a.values and ranged:
            _fail(path, key, "give values or low/high, not both")
        if not a.values and not ranged:
            _fail(
                path, f"{key}.values", f"axis '{a.path}' is empty: give values or low, high and num"
            )
        if ranged:
            if a.low is None or a.high is None:
                _fail(path, key, "give both low and high")
            if not (math.isfinite(a.low) and math.isfinite(a.high) and a.high > a.low):
                _fail(path, key, f"needs finite low < high, got {a.low}, {a.high}")
            if a.spacing == "log" and not a.low > 0:
                _fail(path, f"{key}.low", f"log spacing needs low > 0, got {a.low}")
            if spec.sample is None and not a.num >= 1:
                _fail(
                    path, f"{key}.num", f"axis '{a.path}' is empty: num must be >= 1, got {a.num}"
                )
        if a.full_num < 0:
            _fail(path, f"{key}.full_num", f"must be >= 0, got {a.full_num}")
        if a.full_num and not ranged:
            _fail(path, f"{key}.full_num", "needs low and high (with values use full_values)")
    if spec.sample is not None:
        s = spec.sample
        if not s.count >= 1:
            _fail(path, "sample.count", f"must be >= 1, got {s.count}")
        if s.full_count < 0:
            _fail(path, "sample.full_count", f"must be >= 0, got {s.full_count}")
        if not spec.axes:
            _fail(path, "axes", "a Monte Carlo sweep needs at least one axis")


def _check_cases(spec: Sweep, path: Path) -> None:
    labels = set()
    axis_paths = {a.path for a in spec.axes}
    for i, c in enumerate(spec.cases):
        if not c.label:
            _fail(path, f"cases[{i}].label", "is empty; name the case")
        if c.label in labels:
            _fail(path, f"cases[{i}].label", f"'{c.label}' is used twice")
        labels.add(c.label)
        for j, s in enumerate(c.skip_axes):
            if s not in axis_paths:
                _fail(
                    path,
                    f"cases[{i}].skip_axes[{j}]",
                    f"'{s}' is not an axis path ({', '.join(sorted(axis_paths)) or 'no axes'})",
                )


def _check_settings(spec: Sweep, path: Path) -> None:
    from ej_drake.sweep.metrics import METRICS

    for key in ("diverged_error", "settling_band", "check_interval"):
        v = getattr(spec, key)
        if not (v > 0 and math.isfinite(v)):
            _fail(path, key, f"must be finite and > 0, got {v}")
    if not (isinstance(spec.batch, int) and spec.batch >= 1):
        _fail(path, "batch", f"must be an integer >= 1 (points per batch), got {spec.batch}")
    if spec.pendulum is not None and not (
        spec.pendulum.mass > 0 and math.isfinite(spec.pendulum.mass)
    ):
        _fail(path, "pendulum.mass", f"must be finite and > 0 (kg), got {spec.pendulum.mass}")
    if not spec.metrics:
        _fail(path, "metrics", f"is empty; name what to measure ({', '.join(METRICS)})")
    for i, m in enumerate(spec.metrics):
        if m not in METRICS:
            _fail(path, f"metrics[{i}]", f"unknown metric '{m}'; known: {', '.join(METRICS)}")
        need = METRICS[m].needs
        if need == "pendulum" and spec.pendulum is None:
            _fail(path, f"metrics[{i}]", f"'{m}' needs a pendulum: section")
    axis_paths = {a.path for a in spec.axes}
    metrics = set(spec.metrics) | {"diverged"}
    for i, f in enumerate(spec.figures):
        key = f"figures[{i}]"
        if f.metric not in metrics:
            _fail(
                path,
                f"{key}.metric",
                f"'{f.metric}' is not one of the sweep's metrics ({', '.join(sorted(metrics))})",
            )
        names = {"x": f.x}
        if isinstance(f, HeatMap):
            names["y"] = f.y
        if isinstance(f, Lines) and f.series:
            names["series"] = f.series
        if isinstance(f, Strip):
            names.update({"over": f.over} if f.over else {})
            for k in f.where:
                if k not in axis_paths:
                    _fail(path, f"{key}.where.{k}", "is not an axis path")
        for k, v in names.items():
            if isinstance(f, Strip) and k == "x" and not v:
                continue
            if v not in axis_paths:
                _fail(
                    path,
                    f"{key}.{k}",
                    f"'{v}' is not an axis path ({', '.join(sorted(axis_paths)) or 'no axes'})",
                )
        if isinstance(f, HeatMap) and f.x == f.y:
            _fail(path, f"{key}.y", "must differ from x")
        if isinstance(f, (HeatMap, Lines)) and f.reduce not in REDUCERS:
            _fail(path, f"{key}.reduce", f"must be one of {', '.join(REDUCERS)}")


def sweep_hash(path: Path, base_path: Path, full: bool) -> str:
    """sha256 of the sweep file, its base scenario file, the ej-drake version and
    the size (default / --full): results of different sweeps are never mixed."""
    h = hashlib.sha256()
    for part in (
        path.read_bytes(),
        base_path.read_bytes(),
        ej_drake.__version__.encode(),
        b"full" if full else b"default",
    ):
        h.update(len(part).to_bytes(8, "little"))
        h.update(part)
    return h.hexdigest()


def load_sweep(path: Union[str, Path], full: bool = False) -> LoadedSweep:
    """Load and check a sweep file (a path, or a shipped sweep's name in
    ``diagrams/sweeps/``); ``full`` selects the --full sizes.

    Raises:
        FileNotFoundError: no such file.
        ConfigError: the file does not match the schema, or a value, path, metric,
            figure or point is invalid (the message names the file and key).
    """
    path = resolve_sweep_path(path)
    spec = load_typed(Sweep, path)
    raw = yaml.load(path.read_text(), Loader=_TagLoader) or {}
    base_path, base_ref = _resolve_base(spec, path)
    from ej_drake.scenario.schema import load_scenario

    load_scenario(base_path)  # its own errors name the scenario file and key
    _check_axes(spec, path)
    _check_cases(spec, path)
    _check_settings(spec, path)
    edits = pts.edits_from_fragment(spec.set, raw.get("set") or {})
    case_edits = {
        c.label: pts.edits_from_fragment(c.set, (raw["cases"][i] or {}).get("set") or {})
        for i, c in enumerate(spec.cases)
    }
    digest = sweep_hash(path, base_path, full)
    plan = Plan(
        key=digest,
        version=ej_drake.__version__,
        base_ref=base_ref,
        edits=edits,
        case_edits=case_edits,
        metrics=list(spec.metrics),
        pendulum=spec.pendulum,
        diverged_error=spec.diverged_error,
        settling_band=spec.settling_band,
        check_interval=spec.check_interval,
        source=str(path),
        batch=spec.batch,
    )
    loaded = LoadedSweep(
        spec=spec, path=path.resolve(), base_path=base_path, plan=plan, full=full, hash=digest
    )
    _check_points(loaded)
    return loaded


def resolve_sweep_path(name: Union[str, Path]) -> Path:
    """A sweep file: an existing path, or a shipped sweep's name (diagrams/sweeps/)."""
    from ej_drake.scenario.catalog import scenarios_dir

    p = Path(name)
    if p.is_file():
        return p
    for candidate in (
        scenarios_dir() / "sweeps" / str(name),
        scenarios_dir() / "sweeps" / f"{name}.yaml",
    ):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(
        f"sweep file '{name}' not found (shipped sweeps: "
        f"{', '.join(p.stem for p in sweep_files()) or 'none'})"
    )


def sweep_files() -> List[Path]:
    """The shipped sweep files (``diagrams/sweeps/*.yaml``), sorted."""
    from ej_drake.scenario.catalog import scenarios_dir

    return sorted((scenarios_dir() / "sweeps").glob("*.yaml"))


def _check_points(loaded: LoadedSweep) -> None:
    """Build every point's scenario (and pendulum) as a worker will and check it."""
    from ej_drake.sweep.run import _load_base, point_scenario

    spec, path = loaded.spec, loaded.path
    from ej_drake.sweep.metrics import METRICS

    for i, label in enumerate([c.label for c in spec.cases] or [""]):
        try:
            base = _load_base(loaded.plan, label, cache=False)
        except (ValueError, FileNotFoundError, AttributeError) as err:
            key = f"cases[{i}].set" if label else "set"
            _fail(path, key, f"cannot be applied to base '{spec.base}': {err}")
        kind = type(base.scenario.controller).__name__
        for j, m in enumerate(spec.metrics):
            if METRICS[m].needs == "ott" and kind != "OttCompliance":
                _fail(
                    path,
                    f"metrics[{j}]",
                    f"'{m}' needs an OttCompliance controller; "
                    + (f"case '{label}' has {kind}" if label else f"the base has {kind}"),
                )
    for i, a in enumerate(spec.axes):  # paths first, on the base with the edits
        if a.path.split(".")[0] == pts.PENDULUM:
            if spec.pendulum is None:
                _fail(path, f"axes[{i}].path", f"'{a.path}' needs a pendulum: section")
        label = next((c.label for c in spec.cases if a.path not in c.skip_axes), "")
        try:
            point_scenario(
                loaded.plan, pts.Point(0, "", label, {}), cache=False, check=False, probe=a.path
            )
        except ValueError as err:
            _fail(path, f"axes[{i}].path", str(err))
    for p in loaded.points():
        try:
            point_scenario(loaded.plan, p, cache=True)
        except ValueError as err:
            where = ", ".join(f"{k} = {v:g}" for k, v in p.values.items())
            case = f"case '{p.case}', " if p.case else ""
            raise ConfigError(f"{path}: point {p.index} ({case}{where}): {err}") from None
