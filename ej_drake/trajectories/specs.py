"""Scenario dataclasses for the desired trajectory, and the one source builder.

The dataclasses load with pydrake's typed YAML loader (tagged union, e.g.
``trajectory: !ViaPointsFile {file: data/giusti_table3_payload.yaml}``).
:func:`make_trajectory_source` builds the Drake system with output port
``desired`` = [q_d; qd_d; qdd_d; q3_d; q4_d] (5n) for any of them.
"""

# No "from __future__ import annotations": pydrake's typed YAML loader reads the
# dataclass field types at run time.

import dataclasses
import importlib.resources
import math
import os
from typing import List, Optional, Union

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from ej_drake.errors import MissingFileError, ScenarioError

from .filters import FilteredStepSource_, filtered_step_desired
from .septic import _check_via_points, evaluate_desired, septic_via_point_trajectory
from .sources import desired_source_from_trajectory, hold_source

__all__ = [
    "ViaPoints",
    "ViaPointsFile",
    "FilteredStep",
    "Hold",
    "TrajectorySpec",
    "default_trajectory",
    "TrajectoryInfo",
    "make_trajectory_source",
    "load_via_points_file",
    "resolve_data_file",
    "DEFAULT_HOLD_AFTER",
]

#: Length (s) of the hold segment appended after the last via point when
#: ``hold_until`` is not given; it makes every derivative zero after the motion.
DEFAULT_HOLD_AFTER = 1.0


@dataclasses.dataclass
class ViaPoints:
    """Septic point-to-point motion through via points (Giusti App. A)."""

    # Via-point times t_0 < t_1 < ... < t_m (s). If t_0 > 0 the trajectory holds
    # the first via point on [0, t_0].
    times: List[float] = dataclasses.field(default_factory=list)
    # Via-point joint positions, one row per via point, n entries per row
    # (rad, or deg if in_degrees). Typed list[list[float]]: pydrake's YAML loader
    # cannot instantiate a nested typing.List[List[float]].
    positions: list[list[float]] = dataclasses.field(default_factory=list)
    # True: positions are in degrees (converted to rad); times stay in s.
    in_degrees: bool = False
    # Hold the last via point until this time (s, >= t_m); None: a hold of
    # DEFAULT_HOLD_AFTER = 1 s. After the end every derivative of q_d is zero.
    hold_until: Optional[float] = None


@dataclasses.dataclass
class ViaPointsFile:
    """Via points read from a YAML file with keys times, positions (and
    optionally in_degrees, hold_until), as in diagrams/data/giusti_*.yaml."""

    # Path of the via-point YAML file: absolute, or relative to the scenario
    # file's folder, or relative to the packaged diagrams folder
    # (ej_drake.diagrams, e.g. "data/giusti_table2_sawing.yaml").
    file: str = ""
    # Overrides the file's hold_until (s); None: use the file's value.
    hold_until: Optional[float] = None


@dataclasses.dataclass
class FilteredStep:
    """Step start -> goal at t0 through w^2/(s^2 + 2 zeta w s + w^2) (Ott Sec. V)."""

    # Positions before the step (rad), n entries.
    start: List[float] = dataclasses.field(default_factory=list)
    # Final positions (rad), n entries; coordinates with goal == start do not move.
    goal: List[float] = dataclasses.field(default_factory=list)
    # Step time (s).
    t0: float = 0.0
    # Filter natural frequency w (rad/s); Ott: 1.
    natural_frequency: float = 1.0
    # Filter damping ratio zeta (-); Ott: 1 (critically damped).
    damping_ratio: float = 1.0


@dataclasses.dataclass
class Hold:
    """Constant desired positions (regulation)."""

    # Desired joint positions (rad), n entries; empty = all zeros.
    positions: List[float] = dataclasses.field(default_factory=list)


TrajectorySpec = Union[ViaPoints, ViaPointsFile, FilteredStep, Hold]


def default_trajectory() -> Hold:
    """The scenario default: hold every joint at 0 rad (``Hold`` with empty positions)."""
    return Hold()


@dataclasses.dataclass
class TrajectoryInfo:
    """What :func:`make_trajectory_source` built (for initial conditions, run length)."""

    # "via_points", "filtered_step" or "hold".
    kind: str
    # Number of joints n.
    num_joints: int
    # q_d at the start of the motion (rad), n.
    q_initial: np.ndarray
    # q_d at the end of the motion (rad), n.
    q_final: np.ndarray
    # Time the motion starts (s): t_0, or the step time t0 (0 for a hold).
    t_start: float
    # Time by which the motion is over (s): the end of the final hold for via
    # points; t0 + 10 / (zeta w) for a filtered step (error < 5e-4 of the step
    # for zeta = 1); 0 for a hold.
    t_end: float
    # The septic trajectory (via points only), n x 1 PiecewisePolynomial.
    trajectory: Optional[PiecewisePolynomial] = None
    # Via-point times (s) and positions ((m+1) x n, rad), via points only.
    via_times: Optional[np.ndarray] = None
    via_positions: Optional[np.ndarray] = None
    # Resolved data file (ViaPointsFile only).
    source_file: Optional[str] = None
    # The spec it was built from.
    spec: object = None

    def evaluate(self, t: float) -> np.ndarray:
        """The ``desired`` vector (5n) at time t, without building a Context."""
        n = self.num_joints
        if self.kind == "via_points":
            return evaluate_desired(self.trajectory, t)
        if self.kind == "filtered_step":
            s = self.spec
            return filtered_step_desired(
                t, s.start, s.goal, s.t0, s.natural_frequency, s.damping_ratio
            )
        return np.concatenate([self.q_initial, np.zeros(4 * n)])


def resolve_data_file(file: str, base_dir: Optional[str] = None) -> str:
    """Resolve a data-file path: absolute as is; else ``base_dir/file`` (the
    scenario file's folder) if it exists; else the packaged diagrams folder
    (importlib.resources.files("ej_drake.diagrams") / file). Raises
    FileNotFoundError listing the places tried."""
    if not file:
        raise ScenarioError("is empty", key="file", allowed="a via-point YAML file")
    if os.path.isabs(file):
        if os.path.isfile(file):
            return file
        raise MissingFileError(f"ViaPointsFile.file: {file} does not exist", key="file")
    tried = []
    if base_dir is not None:
        p = os.path.join(os.fspath(base_dir), file)
        tried.append(p)
        if os.path.isfile(p):
            return os.path.abspath(p)
    pkg = importlib.resources.files("ej_drake.diagrams").joinpath(file)
    tried.append(str(pkg))
    if pkg.is_file():
        return str(pkg)
    raise MissingFileError(f"ViaPointsFile.file: {file!r} not found; tried {tried}", key="file")


def load_via_points_file(file: str, base_dir: Optional[str] = None) -> ViaPoints:
    """Load a via-point YAML file (keys times, positions, in_degrees, hold_until)
    into :class:`ViaPoints`; errors name the file."""

    from ej_drake.typed_yaml import load_typed

    path = resolve_data_file(file, base_dir)
    return load_typed(ViaPoints, path)


def _check_len(values, n, what):
    """``values`` as an array of n finite numbers; else a ScenarioError keyed by the
    field (``what`` is "Spec.field")."""
    key = what.rsplit(".", 1)[-1]
    if len(values) != n:
        raise ScenarioError(
            f"{what} has {len(values)} entries", key=key, allowed=f"{n}, one per measured joint"
        )
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ScenarioError(f"{what} has a non-finite entry", key=key, allowed="finite")
    return arr


def make_trajectory_source(spec, num_joints: int, base_dir: Optional[str] = None):
    """Build the trajectory source for a spec; returns (system, TrajectoryInfo).

    The system has one output port, ``desired`` (5n): a Diagram around Drake's
    TrajectorySource (ViaPoints, ViaPointsFile), a FilteredStepSource leaf
    system (FilteredStep) or a Diagram around a ConstantVectorSource (Hold). All
    convert with ToAutoDiffXd(). ``base_dir`` is the scenario file's folder (for
    ViaPointsFile). Raises ValueError naming the offending field: a positions row
    of the wrong length (via point index and expected length), non-increasing
    times (the index), hold_until before the last via point.
    """
    n = int(num_joints)
    if n < 1:
        raise ValueError(f"make_trajectory_source: num_joints = {num_joints} must be >= 1")
    source_file = None
    if isinstance(spec, ViaPointsFile):
        source_file = resolve_data_file(spec.file, base_dir)
        vp = load_via_points_file(source_file)
        if spec.hold_until is not None:
            vp.hold_until = spec.hold_until
        where = "ViaPointsFile"
        spec_vp = vp
    elif isinstance(spec, ViaPoints):
        where = "ViaPoints"
        spec_vp = spec
    else:
        spec_vp = None

    if spec_vp is not None:
        try:
            times, P = _check_via_points(spec_vp.times, spec_vp.positions, n, where)
        except ScenarioError as err:  # a data file's own entries: that file, its key
            raise (err.located(source_file) if source_file else err) from None
        if spec_vp.in_degrees:
            P = np.radians(P)
        hu = spec_vp.hold_until
        if hu is not None and not (math.isfinite(hu) and hu >= times[-1]):
            raise ScenarioError(
                f"{where}: hold_until = {hu:g} s is before the last via point "
                f"times[{len(times) - 1}] = {times[-1]:g} s",
                key="hold_until",
                allowed="finite and >= the last via point's time",
            )
        t_end = hu if (hu is not None and hu > times[-1]) else times[-1] + DEFAULT_HOLD_AFTER
        t_start = 0.0 if times[0] > 0 else None
        pp = septic_via_point_trajectory(times, P, t_start=t_start, t_end=t_end, num_joints=n)
        system = desired_source_from_trajectory(pp, name="via_point_trajectory")
        info = TrajectoryInfo(
            kind="via_points",
            num_joints=n,
            q_initial=P[0].copy(),
            q_final=P[-1].copy(),
            t_start=float(times[0]),
            t_end=float(pp.end_time()),
            trajectory=pp,
            via_times=times,
            via_positions=P,
            source_file=source_file,
            spec=spec,
        )
        return system, info

    if isinstance(spec, FilteredStep):
        start = _check_len(spec.start, n, "FilteredStep.start")
        goal = _check_len(spec.goal, n, "FilteredStep.goal")
        if not math.isfinite(spec.t0):
            raise ScenarioError(f"got {spec.t0}", key="t0", allowed="finite, in s")
        system = FilteredStepSource_[None](
            start, goal, spec.t0, spec.natural_frequency, spec.damping_ratio
        )
        system.set_name("filtered_step")
        info = TrajectoryInfo(
            kind="filtered_step",
            num_joints=n,
            q_initial=start,
            q_final=goal,
            t_start=float(spec.t0),
            t_end=float(spec.t0 + 10.0 / (spec.damping_ratio * spec.natural_frequency)),
            spec=spec,
        )
        return system, info

    if isinstance(spec, Hold):
        q = (
            np.zeros(n)
            if len(spec.positions) == 0
            else _check_len(spec.positions, n, "Hold.positions")
        )
        system = hold_source(q)
        info = TrajectoryInfo(
            kind="hold",
            num_joints=n,
            q_initial=q,
            q_final=q.copy(),
            t_start=0.0,
            t_end=0.0,
            spec=spec,
        )
        return system, info

    raise TypeError(
        "make_trajectory_source: expected ViaPoints, ViaPointsFile, FilteredStep or Hold, "
        f"got {type(spec).__name__}"
    )
