"""The sweep file: what a robustness sweep varies, measures and draws.

A sweep file (``diagrams/sweeps/NAME.yaml``) is typed YAML in the style of the
scenario files and is loaded by :func:`ej_drake.sweep.load.load_sweep`::

    description: "Giusti: max tracking error over payload x controller mass error"
    base: giusti_payload_idpb           # a shipped scenario name, or a path
    set: {duration: 20.0, plant: discrete}   # changes for every point (partial scenario)
    cases:                              # alternatives, each run over the whole grid
      - {label: ID/PB}
      - {label: ID, set: {controller: !ClassicalId {extra_pole: [100.0]}}}
    axes:
      - {path: payload.mass, values: [0.0, 2.0, 4.0, 6.0], unit: kg}
      - {path: controller_mass_scale, low: 0.7, high: 1.3, num: 5, full_num: 13}
    metrics: [max_error_norm, diverged]
    batch: 8                            # points per batch task (plant: compiled or discrete)
    figures:
      - !HeatMap {metric: max_error_norm, x: payload.mass, y: controller_mass_scale}

Points are the product of the axes (a grid), or ``sample.count`` random draws
(Monte Carlo with ``sample.seed``), for every case. ``--full`` uses each axis's
``full_values`` / ``full_num`` and ``sample.full_count`` (cluster-sized runs).
"""

import dataclasses
from typing import Dict, List, Optional, Union

from ej_drake.scenario.schema import Scenario


@dataclasses.dataclass
class Axis:
    """One swept quantity."""

    # Dotted path of the field the axis sets: a scenario field ("payload.mass",
    # "controller_mass_scale", "sensor_noise.seed"), one entry of a list field by
    # index ("controller.lam.0"; a list field without an index gets the value as
    # its one entry, which controllers read as "the same for every joint"), or the
    # sweep's pendulum ("pendulum.mass").
    path: str = ""
    # Name in figures and the report ("" = the path); tables use the path.
    label: str = ""
    # Unit shown beside the label in figures ("" = none).
    unit: str = ""
    # Grid: the values, in order. Monte Carlo: the values a draw picks from (a
    # discrete axis, e.g. noise seeds). Numbers; integer fields need integers.
    values: List[float] = dataclasses.field(default_factory=list)
    # Instead of values: num values from low to high (both included), spaced
    # "linear" or "log" (low, high > 0). Monte Carlo: drawn uniformly in
    # [low, high] (log-uniformly with spacing log); num is then not used.
    low: Optional[float] = None
    high: Optional[float] = None
    num: int = 0
    spacing: str = "linear"
    # --full: the values (or their number with low/high); empty / 0 = the default's.
    full_values: List[float] = dataclasses.field(default_factory=list)
    full_num: int = 0


@dataclasses.dataclass
class Case:
    """A named alternative of the scenario; every case runs over the axes."""

    # Name in tables, figure panels and the report; unique within the sweep.
    label: str = ""
    # Scenario fields this case changes, written as in a scenario file. A mapping
    # changes only the keys it names; a type tag switches the type and keeps the
    # fields both types share (``controller: !ClassicalId {extra_pole: [100.0]}``
    # keeps an ID/PB base's gains); a field that can hold several types (controller,
    # trajectory) needs its tag even to change one key of the base's own type
    # (``controller: !OttCompliance {iterations: 5}``). Applied after the sweep's own
    # ``set``.
    set: Scenario = dataclasses.field(default_factory=Scenario)
    # Paths of axes that do not apply to this case: its points are not expanded
    # over them, and their table cells are empty (e.g. a gain the case's
    # controller does not have).
    skip_axes: List[str] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class Sample:
    """Monte Carlo instead of a grid: ``count`` independent draws of every axis."""

    # Number of draws per case (default size); >= 1.
    count: int = 0
    # Number of draws with --full (0 = count).
    full_count: int = 0
    # Seed of the draws (numpy's default_rng); the same seed gives the same points.
    seed: int = 0


@dataclasses.dataclass
class Pendulum:
    """Keppler's impact (Fig. 5 set-up, ej_drake.papers.keppler.experiment): a sphere on a
    0.6 m rigid rope released from 45 deg swings into the hand of the hand_arm
    robot holding [0.3, 0.2, 0, 1.3] rad (Drake point contact, continuous plant).
    The run lasts the scenario's duration."""

    # Mass of the sphere (kg); > 0. Keppler: 3 kg.
    mass: float = 3.0


@dataclasses.dataclass
class HeatMap:
    """A metric over two axes, one panel per case (grid sweeps: cells; Monte
    Carlo: coloured dots)."""

    # Metric drawn in colour (one of the sweep's metrics).
    metric: str = ""
    # Axis paths on the horizontal and vertical axes.
    x: str = ""
    y: str = ""
    # How the rows of one cell are combined (the other axes, e.g. seeds):
    # "max", "min", "mean" or "median".
    reduce: str = "max"
    # Logarithmic colour scale (positive values).
    log: bool = False
    # Draw the boundary where the metric crosses this value (None: none). For
    # yes/no metrics (diverged) use 0.5.
    threshold: Optional[float] = None


@dataclasses.dataclass
class Lines:
    """A metric against one axis: a line per case (and per value of ``series``)."""

    metric: str = ""
    # Axis path on the horizontal axis.
    x: str = ""
    # Axis path whose values get a line each ("" = one line per case).
    series: str = ""
    # How rows sharing an x (and series) value are combined: max | min | mean | median.
    reduce: str = "max"
    # Logarithmic horizontal / vertical axis.
    log_x: bool = False
    log_y: bool = False
    # Draw this level and mark where each line crosses it (None: none).
    threshold: Optional[float] = None


@dataclasses.dataclass
class Strip:
    """Every point's metric as a dot (with a box per group): the spread over the
    replicates of ``over`` (noise seeds) and any axis not fixed by ``where``."""

    metric: str = ""
    # Axis path whose values are the groups along the horizontal axis ("" = cases only).
    x: str = ""
    # The replicate axis (e.g. sensor_noise.seed), named in the caption.
    over: str = ""
    # Only rows with these axis values (path -> value), e.g. {controller_mass_scale: 1.0}.
    where: Dict[str, float] = dataclasses.field(default_factory=dict)
    # Logarithmic vertical axis.
    log: bool = False


FigureSpec = Union[HeatMap, Lines, Strip]


@dataclasses.dataclass
class Sweep:
    """A robustness sweep over a base scenario (module docstring)."""

    # Title of the report section ("" = the file's name).
    title: str = ""
    # One paragraph for the report: what is varied and why (written before the
    # results are known).
    description: str = ""
    # Base scenario: a shipped scenario's name, or a path relative to this file.
    base: str = ""
    # Changes to the base for every point, written as in a scenario file (see Case.set).
    set: Scenario = dataclasses.field(default_factory=Scenario)
    # Alternatives run over the whole grid (empty: the base alone).
    cases: List[Case] = dataclasses.field(default_factory=list)
    # The swept quantities (a grid unless ``sample`` is given).
    axes: List[Axis] = dataclasses.field(default_factory=list)
    # Monte Carlo draws instead of a grid (None: grid).
    sample: Optional[Sample] = None
    # What each point measures (names from ej_drake.sweep.metrics; see `ej-drake
    # sweep --help`). "diverged" is always measured.
    metrics: List[str] = dataclasses.field(default_factory=list)
    # Keppler's pendulum impact on every point (None: no impact).
    pendulum: Optional[Pendulum] = None
    # A run whose link error |q - q_d| (any measured joint, rad) exceeds this, or
    # whose state is not finite, is stopped and reported as diverged; > 0.
    diverged_error: float = 1.0
    # Band of the settling_time metric (rad): the time after which every link
    # error stays within it; > 0. 1 deg by default.
    settling_band: float = 0.017453292519943295
    # Simulated time between divergence checks (s); > 0.
    check_interval: float = 0.1
    # Points per batch (ej_drake.scenario.batch): points whose scenarios share a shape
    # (plant: compiled or discrete, the same control and log periods and start time,
    # no environment or pendulum) run K at a time as one task stepping one plant
    # system, each row the same as the point run alone; 1 = every point its own task.
    batch: int = 1
    # Figures written beside the table and shown in the report section.
    figures: List[FigureSpec] = dataclasses.field(default_factory=list)
