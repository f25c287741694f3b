"""Simulating a built scenario with Drake's Simulator and collecting its log."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Callable, Optional

import numpy as np
from pydrake.systems.analysis import Simulator

from ej_drake.errors import ScenarioError, SimulationDiverged
from ej_drake.plant.compiled_kernel import OWN_SCHEMES
from ej_drake.scenario.builder import RUN_LOG, BuiltScenario
from ej_drake.scenario.logstore import LogStore, write_error
from ej_drake.scenario.schema import apply_simulator_config
from ej_drake.springs.motor_side import transmitted_torque

#: Fields of a RunLog that are time series (rows = samples), in file order.
SERIES = ("t", "q", "v", "theta", "theta_dot", "desired", "motor_torque", "spring_torque")

#: Bytes the run logger may hold in memory before its samples move to disk (a
#: :class:`~ej_drake.scenario.logstore.LogStore`); runs that log less stay in memory.
LOG_CHUNK_BYTES = 4 * 2**20

#: Rows per block when the package itself passes over a log (metrics, plots, npz).
BLOCK_ROWS = 16384


@dataclasses.dataclass
class RunLog:
    """Time series of one run (rows = samples; robot-local joint order).

    Attributes: t (N,), q and v (N, n) robot links, theta and theta_dot (N, n_e),
    q_d (N, n_m) and the full desired (N, 5 n_m), motor_torque (N, n_m) as
    applied (after sampling and saturation), spring_torque (N, n_e) the transmitted
    torque psi(phi) + d_s phi_dot (Nm), and
    ``measured`` (indices of the measured joints in q).

    A long run's series live on disk (``store``, a
    :class:`~ej_drake.scenario.logstore.LogStore`; the run logger moved its samples
    there every :data:`LOG_CHUNK_BYTES`): the attributes are then read-only memory
    maps, ndarrays that read lazily. :meth:`blocks` passes over a log in row blocks
    without holding it in memory; :meth:`save_npz` writes it the same way.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    desired: np.ndarray
    motor_torque: np.ndarray
    spring_torque: np.ndarray
    measured: np.ndarray
    joint_names: list
    wall_time: float = 0.0
    # The files behind a long run's series (None: every series is in memory).
    store: Optional[LogStore] = dataclasses.field(default=None, repr=False, compare=False)
    # The scenario's probes: quantity -> (t (K,), values (K,)) (ej_drake.scenario.probes).
    probes: dict = dataclasses.field(default_factory=dict, repr=False, compare=False)
    # The controller's own torque (N, n_m) before the hold and the saturation, when the
    # scenario sets log_commanded_torque; else None.
    commanded_torque: Optional[np.ndarray] = None

    def series(self) -> tuple:
        """The names of the log's series: :data:`SERIES`, and ``commanded_torque``
        when it was logged."""
        return SERIES + (("commanded_torque",) if self.commanded_torque is not None else ())

    @property
    def q_d(self) -> np.ndarray:
        return self.desired[:, : len(self.measured)]

    @property
    def error(self) -> np.ndarray:
        """Link tracking error q_m - q_d (N, n_m)."""
        return self.q[:, self.measured] - self.q_d

    def __len__(self) -> int:
        return len(self.t)

    def _stored(self, name: str) -> bool:
        """True if series ``name`` is (a prefix of) the store's file, unchanged."""
        if self.store is None or self.store.rows == 0:
            return False
        a = getattr(self, name)
        return isinstance(a, np.memmap) and np.shares_memory(a, self.store.mapped(name))

    def blocks(self, names=SERIES, rows: int = BLOCK_ROWS):
        """Yield (start, {name: rows [start, start + rows) of that series}) over the
        whole log; series on disk are read from their files, block by block."""
        n = len(self.t)
        stored = {name: self._stored(name) for name in names}
        for start in range(0, max(n, 1), rows):
            stop = min(n, start + rows)
            yield (
                start,
                {
                    name: self.store.read(name, start, stop)
                    if stored[name]
                    else getattr(self, name)[start:stop]
                    for name in names
                },
            )

    def head(self, n: int) -> "RunLog":
        """The first ``n`` samples (views, no copy)."""
        return dataclasses.replace(self, **{k: getattr(self, k)[:n] for k in self.series()})

    def save_npz(self, path) -> None:
        """Write the log as a compressed ``.npz`` (``np.load`` reads it: one array per
        series plus ``measured`` and ``joint_names``), block by block."""
        import zipfile

        path = Path(path)
        try:
            with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
                for name in self.series():
                    a = getattr(self, name)
                    with zf.open(f"{name}.npy", "w", force_zip64=True) as f:
                        header = np.lib.format.header_data_from_array_1_0(
                            np.empty((0,) + a.shape[1:], dtype=a.dtype)
                        )
                        header["shape"] = a.shape
                        np.lib.format.write_array_header_1_0(f, header)
                        for _, block in self.blocks((name,)):
                            f.write(np.ascontiguousarray(block[name], dtype=a.dtype).tobytes())
                extra = [
                    ("measured", np.asarray(self.measured)),
                    ("joint_names", np.array(self.joint_names)),
                ]
                for q, (t, v) in self.probes.items():
                    extra += [(f"probe_{q}_t", np.asarray(t)), (f"probe_{q}", np.asarray(v))]
                for name, value in extra:
                    with zf.open(f"{name}.npy", "w") as f:
                        np.lib.format.write_array(f, value, allow_pickle=False)
        except OSError as err:
            raise write_error(Path(err.filename or path), err, "run.npz") from None


class Guard:
    """The divergence guard of one simulation (scenario key ``divergence``, see
    :class:`ej_drake.scenario.schema.Divergence`).

    :meth:`install` sets the error-controlled integrator's minimum step (a step below
    it throws inside Drake, without a Python call per step); :meth:`advance_to`
    advances in pieces that end on the log grid (the integrator stops there for the
    logger anyway, so the results do not depend on the pieces) and last about
    ``REFRESH`` s of wall time each (on blocks of M periods when the closed loop takes
    M per update); after each piece it checks every state entry of the diagram
    against ``max_state`` (NaN and inf fail) and refreshes the progress.
    A run that leaves the bounds raises :class:`ej_drake.errors.SimulationDiverged`
    with the simulated time, the largest state entries by name and the log up to the
    last sample inside the bounds."""

    #: Wall time (s) between checks and progress refreshes.
    REFRESH = 0.25

    def __init__(
        self,
        built: BuiltScenario,
        spec=None,
        grid: Optional[float] = None,
        builts=None,
        diagram=None,
    ):
        self.built = built
        self.diagram = built.diagram if diagram is None else diagram
        self.builts = [built] if builts is None else list(builts)
        self.spec = built.scenario.divergence if spec is None else spec
        # With M control periods per update the pieces end on the blocks (inside one,
        # the plant's state would already be the block's end).
        self.grid = float(built.scenario.log_period * built.log_rows if grid is None else grid)
        self.file = built.loaded.path or built.loaded.name

    def install(self, simulator) -> None:
        integrator = simulator.get_mutable_integrator()
        # Error-controlled stepping only (a fixed step has no minimum to fall below).
        if not integrator.get_fixed_step_mode():
            integrator.set_requested_minimum_step_size(float(self.spec.min_step))
            integrator.set_throw_on_minimum_step_size_violation(True)

    def check(self, context) -> None:
        x = _state_vector(context)
        if x.size and not np.all(np.abs(x) <= self.spec.max_state):  # NaN fails too
            worst = float(np.nanmax(np.abs(x))) if np.any(np.isfinite(x)) else float("nan")
            what = (
                "a state entry is not finite"
                if not np.all(np.isfinite(x))
                else f"a state entry reached {worst:.3g} > max_state {self.spec.max_state:g}"
            )
            raise self.diverged(context, what, "divergence.max_state")

    def diverged(self, context, reason: str, key: str = "divergence") -> SimulationDiverged:
        entries = []
        try:
            entries = _named_state(self.diagram, context, self.builts)
        except Exception:  # names are a courtesy; the error must still come out
            pass
        log = None
        if len(self.builts) == 1:
            try:
                log = _inside(collect_log(self.built, context), self.spec.max_state)
            except Exception:
                log = None
        return SimulationDiverged(context.get_time(), reason, entries, log, self.file, key)

    def advance_to(self, simulator, end: float, progress=None, start=None, total=None) -> bool:
        """AdvanceTo(end) in checked pieces; ``progress(t - start, total)`` after each.
        False if a monitor of the simulator ended the run early (its termination
        condition), else True."""
        import time

        context = simulator.get_context()
        start = context.get_time() if start is None else start
        total = end - start if total is None else total
        grid = self.grid if self.grid > 0 else max(end - context.get_time(), 1e-3) / 100
        piece = grid
        while context.get_time() < end:
            now = context.get_time()
            k = math.floor(now / grid + 1e-9) + max(1, int(round(piece / grid)))
            target = min(end, k * grid)
            if target <= now:
                target = end
            t0 = time.perf_counter()
            try:
                status = simulator.AdvanceTo(target)
            except RuntimeError as err:
                reason = _blowup(err, self.spec)
                if reason is None:
                    raise
                key = "divergence.min_step" if "min_step" in reason else "divergence"
                raise self.diverged(simulator.get_context(), reason, key) from None
            wall = time.perf_counter() - t0
            self.check(context)
            for b in self.builts:
                drain_log(b, context)
            if progress is not None:
                progress(context.get_time() - start, total)
            if status.reason() == status.ReturnReason.kReachedTerminationCondition:
                return False
            rate = (target - now) / max(wall, 1e-6)  # simulated s per wall s
            piece = max(grid, min(rate * self.REFRESH, 4.0 * max(piece, grid)))
        return True


def _blowup(err: RuntimeError, spec) -> Optional[str]:
    """The reason if Drake's error means a blown-up state, else None."""
    text = " ".join(str(err).split())
    if "smaller than minimum" in text or "minimum step size" in text:
        return (
            f"the integrator needed a step below min_step {spec.min_step:g} s "
            "(the state is blowing up)"
        )
    if "NaN" in text or "nan" in text.split() or "not finite" in text:
        return f"Drake found a NaN: {text[:160]}"
    return None


def _state_vector(context) -> np.ndarray:
    """Every continuous and discrete state entry of a (root) context, as one vector."""
    parts = [context.get_continuous_state_vector().CopyToVector()]
    if context.num_discrete_state_groups():
        discrete = context.get_discrete_state()
        parts += [discrete.get_vector(i).CopyToVector() for i in range(discrete.num_groups())]
    return np.concatenate(parts) if parts else np.zeros(0)


def _named_state(diagram, context, builts):
    """[(name, value)] of the diagram's state, largest magnitude first (NaN first):
    the plants' states by joint (q[j], v[j], theta[j], theta_dot[j]), every other
    system's as system[i]."""
    named = []
    plants = {id(b.plant.diagram): b for b in builts}
    done = set()
    for system in diagram.GetSystems():
        sub = system.GetMyContextFromRoot(context)
        if id(system) in plants:
            for b in builts:
                if id(b.plant.diagram) != id(system):
                    continue
                x = b.plant.output_port("state").Eval(sub)
                named += list(
                    zip(
                        (b.plant.port_prefix + n for n in b.plant.state_names()),
                        np.asarray(x, float),
                    )
                )
            done.add(id(system))
            continue
        x = _state_vector(sub)
        named += [(f"{system.get_name()}[{i}]", float(v)) for i, v in enumerate(x)]
    key = [(-np.inf if not np.isfinite(v) else -abs(v)) for _, v in named]
    return [named[i] for i in np.argsort(key, kind="stable")]


def _inside(log: RunLog, bound: float) -> RunLog:
    """The samples of ``log`` before the first one whose link or motor state is not
    finite or exceeds ``bound``."""
    for start, b in log.blocks(("q", "v", "theta", "theta_dot")):
        x = np.hstack([b["q"], b["v"], b["theta"], b["theta_dot"]])
        bad = ~np.all(np.abs(x) <= bound, axis=1)
        if np.any(bad):
            return log.head(start + int(np.argmax(bad)))
    return log


def make_simulator(built: BuiltScenario, config=None, guard: Optional[Guard] = None, diagram=None):
    """A Simulator of the built diagram (or ``diagram``, a loop built around it) with
    the scenario's SimulatorConfig (or ``config``) and the divergence guard
    installed; returns (simulator, guard)."""
    diagram = built.diagram if diagram is None else diagram
    simulator = Simulator(diagram)
    config = built.scenario.simulator if config is None else config
    if config.integration_scheme in OWN_SCHEMES and diagram.num_continuous_states():
        raise ValueError(
            f"simulator.integration_scheme '{config.integration_scheme}' steps the compiled "
            "plant only, and this diagram has continuous states"
        )
    apply_simulator_config(config, simulator)
    guard = Guard(built, diagram=diagram) if guard is None else guard
    guard.install(simulator)
    return simulator, guard


def advance(
    built: BuiltScenario,
    duration: Optional[float] = None,
    progress: Optional[Callable[[float, float], None]] = None,
    *,
    until: Optional[float] = None,
    diagram=None,
    guard: Optional[Guard] = None,
    config=None,
    initial_conditions: Optional[Callable] = None,
    stops=None,
    at_stop: Optional[Callable] = None,
    monitor: Optional[Callable] = None,
):
    """The one run loop: every simulation of a scenario goes through here (a run,
    a batch, a paper's probed run, the analysis loop's settling run, the energy
    audit, a sweep's point).

    Makes a Simulator of the scenario's diagram (or ``diagram``, a loop built around
    it) with the scenario's SimulatorConfig (or ``config``) and its divergence guard
    (:class:`Guard`, or ``guard``, e.g. over a batch's copies), sets the start time,
    puts the diagram in its initial conditions (``built.set_initial_conditions``, or
    ``initial_conditions(context)`` instead), and advances ``duration`` s (default:
    the scenario's) or to the absolute time ``until``, in the guard's checked pieces;
    a long run's log moves to disk on the way (:func:`drain_log`).

    ``stops``: simulated times (s, absolute, increasing; or a function
    ``next_stop(context) -> t`` asked after each stop) at which the loop stops and
    calls ``at_stop(context)`` (a probe: V or S for an audit, a contact torque), the
    last at the end; an ``at_stop`` that returns True ends the run there (a sweep's
    point that left its error bound). ``monitor(context) -> EventStatus``: Drake's
    Simulator monitor, called after every integrator step (the energy audit's
    running balance); its termination condition ends the run. ``progress(t, T)`` is
    called about every ``Guard.REFRESH`` s of wall time. Returns (simulator,
    context, wall time in s).

    Raises:
        ScenarioError: ``duration`` is not finite and > 0, or goes past the diagram's
            horizon.
        SimulationDiverged: the run left the scenario's ``divergence`` bounds.
    """
    import time

    from ej_drake.scenario.schema import check_duration

    sc = built.scenario
    where = built.loaded.path or built.loaded.name
    start = float(sc.simulator.start_time)
    if until is None:
        T = sc.duration if duration is None else duration
        check_duration(T, sc.log_period, where)
        T = float(T)
        end = start + T
    else:
        end = float(until)
        T = end - start
        check_duration(T, sc.log_period, where)
    if end > built.horizon * (1 + 1e-12):
        raise ScenarioError(
            f"simulating to t = {end:g} s, but the diagram was built "
            f"for runs up to t = {built.horizon:g} s (sensor noise is drawn in advance)",
            file=where,
            key="duration",
            allowed=f"build_scenario(..., duration={T:g})",
        )
    if built.log_rows > 1:
        _check_blocks(built, start, T, stops, monitor, where)
    simulator, guard = make_simulator(built, config=config, guard=guard, diagram=diagram)
    context = simulator.get_mutable_context()
    context.SetTime(start)
    (built.set_initial_conditions if initial_conditions is None else initial_conditions)(context)
    if monitor is not None:
        simulator.set_monitor(monitor)
    simulator.Initialize()
    t0 = time.perf_counter()
    if stops is None:
        guard.advance_to(simulator, end, progress, start=start, total=T)
    else:
        times = None if callable(stops) else iter(stops)
        while True:
            t = stops(context) if times is None else next(times, None)
            if t is None or t > end:
                break
            if not guard.advance_to(simulator, t, progress, start=start, total=T):
                return simulator, context, time.perf_counter() - t0
            if at_stop is not None and at_stop(context) is True:
                return simulator, context, time.perf_counter() - t0
            if context.get_time() >= end:
                break
        guard.advance_to(simulator, end, progress, start=start, total=T)
    return simulator, context, time.perf_counter() - t0


def _check_blocks(built, start, T, stops, monitor, where) -> None:
    """Refuse (ScenarioError, one line naming the reason) a run of a closed loop built
    with M = ``built.log_rows`` > 1 control periods per update that would not be the
    M = 1 run: stops or a monitor (they would see the state between updates), a
    start other than 0, or a length that is not a whole number of blocks as Drake
    times them (:func:`ej_drake.scenario.fused_wiring.whole_blocks`)."""
    from ej_drake.scenario.fused_wiring import whole_blocks

    m, h = built.log_rows, built.scenario.control_period
    if stops is not None or monitor is not None:
        why = "stops or a monitor would see the state between updates"
    elif start != 0.0:
        why = f"it starts at t = {start:g} s, not 0"
    elif not whole_blocks(T, h, m):
        why = f"{T:g} s is not a whole number of blocks of {m} x {h:g} s"
    else:
        return
    raise ScenarioError(
        f"built with {m} control periods per update (periods_per_update), this run "
        f"cannot take them: {why}",
        file=where,
        key="periods_per_update",
        allowed="build_scenario(..., duration= this run's) or periods_per_update: 1",
    )


def simulate(
    built: BuiltScenario,
    duration: Optional[float] = None,
    progress: Optional[Callable[[float, float], None]] = None,
) -> RunLog:
    """:func:`advance`, then the log of the run (a :class:`RunLog`), with the samples
    of the scenario's ``probes`` (:mod:`ej_drake.scenario.probes`) in ``probes``."""
    probes = built.scenario.probes
    if not probes:
        _, context, wall = advance(built, duration, progress)
        return collect_log(built, context, wall)
    from ej_drake.scenario.probes import probe_function, probe_times

    sc = built.scenario
    fns = [probe_function(p, built) for p in probes]
    start = float(sc.simulator.start_time)
    period = sc.control_period if sc.control_period > 0 else sc.log_period
    T = float(sc.duration if duration is None else duration)
    every = {p.quantity: p.every for p in probes}
    samples = {p.quantity: ([], []) for p in probes}

    def at_stop(context):
        t = context.get_time()
        k = int(round((t - start) / period))
        for p, fn in zip(probes, fns):
            if k % every[p.quantity] == 0:
                samples[p.quantity][0].append(t)
                samples[p.quantity][1].append(fn(context))

    times = probe_times(probes, start, start + T, period)
    _, context, wall = advance(built, T, progress, stops=times, at_stop=at_stop)
    log = collect_log(built, context, wall)
    log.probes = {q: (np.asarray(t), np.asarray(v)) for q, (t, v) in samples.items()}
    return log


def spring_torques(built: BuiltScenario, q, theta, v, theta_dot) -> np.ndarray:
    """Transmitted torque tau_e = psi(theta - q) + d_s (theta_dot - v) per elastic
    joint along a log (N, n_e) (what a joint torque sensor reads), from the plant's
    own springs and spring damping (computed after the run: no logger in the hot
    loop)."""
    lay = built.plant.layout
    cfg = built.plant.side_config
    cols = []
    for k, (s, i) in enumerate(zip(cfg.springs, lay.elastic)):
        phi_dot = theta_dot[:, k] - v[:, i]
        cols.append(transmitted_torque(s.torque(theta[:, k] - q[:, i]), phi_dot, cfg.d_s[k]))
    return np.column_stack(cols) if cols else np.zeros((len(q), 0))


def _series(built: BuiltScenario, t, x, desired, torque, commanded=None) -> dict:
    """The RunLog series of logged rows: times t (N,), plant state x (N, size),
    desired (N, 5 n_m), applied torque (N, n_m) and, if given, the commanded torque
    (N, n_m)."""
    lay = built.plant.layout
    qi, vi, mi = built.plant.state_layout()
    q = x[:, qi]
    v = x[:, vi]
    n_e = lay.n_elastic
    motor = x[:, mi : mi + 2 * n_e]
    return dict(
        t=t,
        q=q,
        v=v,
        theta=motor[:, :n_e],
        theta_dot=motor[:, n_e:],
        desired=desired,
        motor_torque=torque,
        spring_torque=spring_torques(built, q, motor[:, :n_e], v, motor[:, n_e:]),
        **({} if commanded is None else {"commanded_torque": commanded}),
    )


def log_rows(plant, t, x, desired, torque) -> dict:
    """The RunLog series (a dict) of rows of an ElasticPlant's ``state`` output x (N,
    size) at times t (N,), with desired (N, 5 n_m) and applied torque (N, n_m); for
    a plant run outside a built scenario (the robot server of ej_drake.hardware)."""
    import types

    return _series(types.SimpleNamespace(plant=plant), t, x, desired, torque)


def log_stream(built: BuiltScenario, context) -> Optional[LogStore]:
    """The LogStore the run logger of this context moved samples into, or None."""
    entry = built.log_streams.get(id(context))
    return entry[1] if entry is not None and entry[0] is context else None


def drain_log(built: BuiltScenario, context, force: bool = False) -> None:
    """Move the run logger's samples into the run's :class:`LogStore` (made on the
    first call for this context) once they hold :data:`LOG_CHUNK_BYTES` (or at once
    with ``force``) and clear the logger, so that memory stays flat however long
    the run. :func:`collect_log` reads the store and what the logger still holds."""
    blocks = built.log_blocks
    if not all(k in blocks for k in ("state", "desired", "motor_torque")):
        return  # a logger layout this cannot split: the samples stay in memory
    log = built.loggers[RUN_LOG].FindMutableLog(context)
    n = log.num_samples()
    if n == 0 or (not force and n * log.get_input_size() * 8 < LOG_CHUNK_BYTES):
        return
    store = log_stream(built, context)
    t, data = built.run_log_rows(log)  # M rows per sample unfolded (M periods per update)
    rows = _series(
        built,
        np.array(t),
        data[:, blocks["state"]],
        data[:, blocks["desired"]],
        data[:, blocks["motor_torque"]],
        data[:, blocks["commanded_torque"]] if "commanded_torque" in blocks else None,
    )
    rows["state"] = data[:, blocks["state"]]  # the whole plant's, environment bodies too
    if store is None:
        store = LogStore({k: (None if a.ndim == 1 else a.shape[1]) for k, a in rows.items()})
        built.log_streams[id(context)] = (context, store)
    store.append(rows)
    log.Clear()


def collect_log(built: BuiltScenario, context, wall_time: float = 0.0) -> RunLog:
    """Read the run logger of a simulated diagram (and, for a long run, the samples
    it moved to disk) into a RunLog."""
    lay = built.plant.layout
    meta = dict(measured=np.asarray(lay.measured), joint_names=list(lay.names), wall_time=wall_time)
    store = log_stream(built, context)
    if store is not None:
        drain_log(built, context, force=True)
        names = SERIES + (("commanded_torque",) if "commanded_torque" in built.log_blocks else ())
        return RunLog(**{k: store.mapped(k) for k in names}, **meta, store=store)
    t, x = built.log_data("state", context)

    def aligned(name):
        times, d = built.log_data(name, context)
        if len(times) == len(t):
            return d
        if d.shape[0] == 0:
            return np.zeros((len(t), d.shape[1] if d.ndim == 2 else 0))
        return np.array([np.interp(t, times, col) for col in d.T]).T

    commanded = aligned("commanded_torque") if "commanded_torque" in built.log_blocks else None
    rows = _series(built, t, x, aligned("desired"), aligned("motor_torque"), commanded)
    return RunLog(**rows, **meta)
