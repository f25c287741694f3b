"""The one builder: scenario -> Drake Diagram (docs/architecture.md).

Everything that wires systems goes through :func:`build_scenario`: tutorials,
experiments, tests and the CLI. The diagram is

    trajectory source --desired--> controller --motor_torque--> [ZeroOrderHold]
        --> [Saturation] --> plant.motor_torque;  plant.measured_state --> controller

(no ZeroOrderHold after a controller that samples itself, i.e. whose
``samples_itself()`` is true: Giusti's sampled controllers hold their torque in
their own discrete state, which is the same timing in one update instead of two)

plus one VectorLogSink on [the plant's ``state`` (spring torques are computed from it);
the desired trajectory; the applied motor torque], and optionally a MeshcatVisualizer.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Dict, Optional

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Saturation, VectorLogSink, ZeroOrderHold

from ej_drake.controllers.model import ControllerModel
from ej_drake.controllers.registry import build_controller
from ej_drake.errors import ScenarioError
from ej_drake.estimation.kalman import set_initial_state as set_estimator_state
from ej_drake.estimation.momentum_observer import make_momentum_observer
from ej_drake.estimation.noise import add_sensor_noise
from ej_drake.plant import ElasticPlant
from ej_drake.robot import Robot
from ej_drake.scenario.fused_stack import use_fused
from ej_drake.scenario.fused_wiring import CLOSED_LOOP, closed_loop_periods, wire_fused
from ej_drake.scenario.robots import make_scenario_plant, scenario_environment, scenario_robots
from ej_drake.scenario.schema import LoadedScenario, Scenario
from ej_drake.scenario.wiring import (
    RUN_LOG,
    add_plant_diagram,
    estimate_logger,
    run_logger,
    scenario_estimator,
    section,
)
from ej_drake.trajectories import make_trajectory_source


@dataclasses.dataclass
class BuiltScenario:
    """A built scenario Diagram with handles to its parts."""

    loaded: LoadedScenario
    diagram: Diagram
    plant: ElasticPlant
    controller: object
    controller_model: ControllerModel
    source: object
    zoh: Optional[object]
    saturation: Optional[object]
    loggers: Dict[str, VectorLogSink]
    meshcat: Optional[object] = None
    visualizer: Optional[object] = None
    estimator: Optional[object] = None
    # The momentum observer (scenario key observer), or None.
    observer: Optional[object] = None
    # Latest time (s) the diagram can be simulated to: signals drawn in advance
    # (sensor noise) cover [start_time, horizon]; inf without them.
    horizon: float = float("inf")
    # Columns of the run logger (loggers[RUN_LOG]) holding "state", "desired" and
    # "motor_torque" (log_data).
    log_blocks: Dict[str, slice] = dataclasses.field(default_factory=dict)
    # id(root context) -> (context, LogStore): the samples a long run's logger moved
    # to disk (ej_drake.scenario.run.drain_log); read back by collect_log.
    log_streams: dict = dataclasses.field(default_factory=dict, repr=False, compare=False)
    # "fused" (trajectory, noise, filter, law and saturation in one system, the
    # controller; ej_drake/scenario/fused_stack.py), "closed_loop" (that system run
    # inside the compiled plant's update, not in the Diagram:
    # ej_drake/scenario/fused_wiring.py) or "modular".
    stack: str = "modular"
    # Control periods per update of the closed loop (M; scenario key
    # periods_per_update): each run-logger sample holds M rows (run_log_rows).
    log_rows: int = 1
    # The scenario's observer_monitors: (MomentumObserver, its estimate's logger) each.
    monitors: list = dataclasses.field(default_factory=list)
    # The callback that added the plant's environment bodies (build_scenario's
    # add_environment, or the scenario's environment key's), or None: what a drawing
    # plant needs to have the same bodies (ej_drake.viz.replay).
    add_environment: Optional[Callable] = None
    # The output port of the scenario's external_torque source (tau_ext, n, Nm, what
    # the plant's external_torque input gets), or None without one.
    external_torque: Optional[object] = None

    def run_log_rows(self, log):
        """(sample times (N,), rows (N, size)) of the run logger's ``log`` (a
        VectorLog): its samples as recorded, or with M = :attr:`log_rows` > 1 each
        sample at t_k unfolded into its M rows, those of t_{k-M+1} .. t_k (s, as
        Drake's periodic events compute them: j h), the rows before the start time
        dropped (the sample at t0 holds t0's row once, in its last row)."""
        t, data = log.sample_times(), log.data().T
        m = self.log_rows
        if m == 1:
            return t, data
        h = self.scenario.control_period
        k = np.rint(np.asarray(t) / h).astype(np.int64)
        ks = (k[:, None] + np.arange(1 - m, 1)).reshape(-1)
        rows = data.reshape(len(ks), data.shape[1] // m)
        keep = ks >= 0
        return ks[keep] * h, rows[keep]

    def log_data(self, name: str, context):
        """(sample times (N,), data (N, size)) of a logged signal: "state",
        "desired", "motor_torque" (the run logger's blocks; read-only memory maps of
        their files for a long run, whose samples moved to disk) or any logger an
        ``extra`` hook added to ``loggers``."""
        if name in self.log_blocks:
            t, data = self.run_log_rows(self.loggers[RUN_LOG].FindLog(context))
            data = data[:, self.log_blocks[name]]
            entry = self.log_streams.get(id(context))
            if entry is None or entry[0] is not context:
                return t, data
            store = entry[1]  # a long run: the samples moved to disk come first
            if len(t) == 0:
                return store.mapped("t"), store.mapped(name)
            return np.concatenate([store.mapped("t"), t]), np.vstack([store.mapped(name), data])
        log = self.loggers[name].FindLog(context)
        return log.sample_times(), log.data().T

    @property
    def scenario(self) -> Scenario:
        return self.loaded.scenario

    def set_initial_conditions(self, context) -> None:
        """Robot at rest in static equilibrium at q_d(0) + initial_offset; the
        sampled torque starts at the controller's output there."""
        sc = self.scenario
        lay = self.plant.layout
        src_ctx = self.source.GetMyContextFromRoot(context)
        desired = self.source.GetOutputPort("desired").Eval(src_ctx)
        q0 = np.array(desired[: lay.n_measured], float)
        if sc.initial_offset:
            q0 = q0 + np.asarray(sc.initial_offset, float)  # its length: wire_scenario
        self.plant.set_static_equilibrium(context, q0)
        if self.estimator is not None:
            set_estimator_state(
                self.estimator, self.estimator.GetMyMutableContextFromRoot(context), q0
            )
        for obs in [self.observer] + [m for m, _ in self.monitors]:
            if obs is not None:  # r = 0 at rest (before anything reads r)
                obs.initialize_state(obs.GetMyMutableContextFromRoot(context))
        init = getattr(self.controller, "initialize_state", None)
        if self.stack == CLOSED_LOOP:  # the stack inside the plant: its first sample
            core = self.plant.motor_side
            core.initialize_controller(core.GetMyMutableContextFromRoot(context), q0)
        elif self.stack == "fused":  # the stack's filter starts on q0 too
            init(self.controller.GetMyMutableContextFromRoot(context), q0)
        elif init is not None:  # controllers with internal state (virtual joints, held torque)
            init(self.controller.GetMyMutableContextFromRoot(context))
        if self.zoh is not None:
            ctrl_ctx = self.controller.GetMyContextFromRoot(context)
            u0 = self.controller.GetOutputPort("motor_torque").Eval(ctrl_ctx)
            self.zoh.GetMyMutableContextFromRoot(context).SetDiscreteState(u0)


def build_scenario(
    loaded: LoadedScenario,
    *,
    meshcat=None,
    control_period: Optional[float] = None,
    add_environment: Optional[Callable[[MultibodyPlant], None]] = None,
    extra: Optional[Callable[[DiagramBuilder, "BuiltScenario"], None]] = None,
    controller: Optional[Callable[[ControllerModel], object]] = None,
    plant_robot: Optional[Callable[[Robot], Robot]] = None,
    robot_map: Optional[Callable[[Robot], Robot]] = None,
    duration: Optional[float] = None,
    plant_stand_in: Optional[Callable[[Robot, LoadedScenario, float], object]] = None,
) -> BuiltScenario:
    """Build the Diagram of a scenario.

    Args:
        loaded: the scenario (from :func:`ej_drake.scenario.load_scenario`).
        meshcat: a ``pydrake.geometry.Meshcat`` to draw into (None: no drawing).
        control_period: override the scenario's (0 = continuous; analysis uses it).
        add_environment: adds bodies to the plant before Finalize (impacts).
        extra: called with the builder and the handles before Build(), to add or
            export what no scenario key describes (the analyses export ports and add
            a supply integrator; a user's own systems).
        controller: builds the controller System from the ControllerModel instead
            of the scenario's ``controller`` entry (a user's own LeafSystem on the
            port contract; tutorials/05). Sampling and saturation still apply.
        plant_robot: maps the simulated robot (after the scenario's own scalings)
            to the one actually simulated; the controller's model is unchanged (an
            analysis that alters the plant only, e.g. without Coulomb friction).
        robot_map: maps both the simulated robot and the controller's robot
            (before ``plant_robot``): an analysis of a changed system whose
            controller knows the change (``ej-drake check``'s sliding loop).
        duration: the run length (s) to build for (default: the scenario's). Sensor
            noise is drawn in advance for that long (a C++ table, see
            :mod:`ej_drake.estimation.noise`); ``math.inf`` draws on demand. The
            built scenario's ``horizon`` says how far it can be simulated.
        plant_stand_in: ``(robot, loaded, period) -> stand-in`` put where the plant
            is: an object with the plant's ports and handles (``diagram``,
            ``layout``, ``plant``, ``robot``, ``discrete``, ``input_port``,
            ``output_port``, ``set_static_equilibrium``) whose outputs come from
            elsewhere, e.g. a robot's status over LCM
            (:mod:`ej_drake.hardware.stand_in`). A stand-in with ``real_sensors``
            true gets no simulated ``sensor_noise`` (its sensors are real).
    """
    robot, ctrl_robot = scenario_robots(loaded, plant_robot, robot_map)
    builder = DiagramBuilder()
    period = loaded.scenario.control_period if control_period is None else control_period
    if plant_stand_in is not None:
        plant = plant_stand_in(robot, loaded, period)
    else:
        if add_environment is None and loaded.scenario.environment is not None:
            add_environment = scenario_environment(loaded, robot)
        plant = make_scenario_plant(loaded, robot, period, add_environment)
    hooks = (("extra", extra), ("controller", controller), ("plant_stand_in", plant_stand_in))
    hook = next((name for name, h in hooks if h is not None), None)
    built = wire_scenario(
        builder,
        loaded,
        plant,
        ctrl_robot,
        period,
        controller=controller,
        duration=duration,
        hook=hook,
        add_plant=True,
        periods=closed_loop_periods(loaded, duration, hook, meshcat, period),
    )
    built.add_environment = add_environment
    plant = built.plant  # on the closed loop, the plant built again with the stack inside
    if loaded.scenario.external_torque is not None:
        from ej_drake.scenario.disturbance import add_external_torque

        with section(loaded, "external_torque"):
            built.external_torque = add_external_torque(
                builder,
                built,
                loaded.scenario.external_torque,
                built.controller_model,
                loaded.scenario.duration if duration is None else duration,
            )
    elif hook is None:  # no hook may wire a known-torque law's input
        from ej_drake.scenario.disturbance import check_known_torque

        check_known_torque(loaded, built.controller)
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer

        built.meshcat = meshcat
        built.visualizer = MeshcatVisualizer.AddToBuilder(
            builder, plant.diagram.GetOutputPort("query_object"), meshcat
        )
    if extra is not None:
        extra(builder, built)
    diagram = builder.Build()
    diagram.set_name(loaded.name)
    built.diagram = diagram
    return built


def check_inside_limits(loaded: LoadedScenario, plant: ElasticPlant, info) -> None:
    """Refuse a start (q_d(0) + initial_offset) or a held or via-point position of the
    trajectory outside a measured joint's position limits (from the model file)."""
    lay, mbp = plant.layout, plant.plant
    lower, upper = mbp.GetPositionLowerLimits(), mbp.GetPositionUpperLimits()
    cols = [int(lay.q_start[i]) for i in lay.measured]
    lo, hi = lower[cols], upper[cols]
    names = lay.measured_names()
    file = loaded.path or loaded.name
    offset = loaded.scenario.initial_offset
    if offset and len(offset) != len(cols):
        raise ScenarioError(
            f"{len(offset)} entries; robot '{plant.robot.name}' has {len(cols)} measured joint(s)",
            file=file,
            key="initial_offset",
            allowed="one per measured joint: " + ", ".join(names),
        )
    if not (np.any(np.isfinite(lo)) or np.any(np.isfinite(hi))):
        return
    rows = [] if info.via_positions is None else list(info.via_positions)
    rows += [info.q_initial, info.q_final]
    for row in rows:
        for j, x in enumerate(np.asarray(row, float)):
            if not lo[j] - 1e-12 <= x <= hi[j] + 1e-12:
                raise ScenarioError(
                    f"position {x:g} of joint '{names[j]}' is outside its limits",
                    file=file,
                    key="trajectory",
                    allowed=f"[{lo[j]:g}, {hi[j]:g}] rad, from {plant.robot.model_path.name}",
                )
    if offset:
        start = np.asarray(info.q_initial, float) + np.asarray(offset, float)
        for j, x in enumerate(start):
            if not lo[j] - 1e-12 <= x <= hi[j] + 1e-12:
                raise ScenarioError(
                    f"the start {x:g} of joint '{names[j]}' (q_d(0) + offset) is outside its "
                    "limits",
                    file=file,
                    key="initial_offset",
                    allowed=f"[{lo[j]:g}, {hi[j]:g}] rad, from {plant.robot.model_path.name}",
                )


def wire_scenario(
    builder: DiagramBuilder,
    loaded: LoadedScenario,
    plant: ElasticPlant,
    ctrl_robot: Robot,
    period: float,
    *,
    controller=None,
    duration=None,
    prefix: str = "",
    shared_sources: Optional[list] = None,
    hook: Optional[str] = None,
    add_plant=False,
    periods: int = 1,
) -> BuiltScenario:
    """Add one scenario's trajectory, controller, estimator, noise, saturation and run
    logger around ``plant`` (already in ``builder``) and return the handles (without
    the Diagram). ``prefix`` names the systems of one copy of a batch
    (:mod:`ej_drake.scenario.batch`); its copies pass one ``shared_sources`` list, so
    that copies with the same trajectory entry read one trajectory source (a source
    has no input: its output is a function of time alone). ``hook`` names a hook of
    :func:`build_scenario` that was given (the fused stack is then not chosen by
    ``control_stack: auto``). ``add_plant``: true if the plant's Diagram is not yet
    in ``builder`` and is to be added here (the closed loop,
    :mod:`ej_drake.scenario.fused_wiring`, adds the compiled plant built again with
    the stack inside instead), or a callable that adds it (a batch's: once, when a
    copy is wired to it). ``periods``: the closed loop's control periods per update
    (:func:`ej_drake.scenario.fused_wiring.closed_loop_periods`)."""
    sc = loaded.scenario
    with section(loaded, "controller_robot" if sc.controller_robot else "robot"):
        model = ControllerModel.from_robot(ctrl_robot)
        if model.layout.measured_names() != plant.layout.measured_names():
            raise ScenarioError(
                f"controller robot '{ctrl_robot.name}' has joints "
                f"{model.layout.measured_names()}, the plant '{plant.robot.name}' has "
                f"{plant.layout.measured_names()}"
            )
    n_m = plant.layout.n_measured
    key = (repr(sc.trajectory), n_m, str(loaded.base_dir))
    shared = [(src, inf) for k, src, inf in (shared_sources or []) if k == key]
    if shared:
        source, info = shared[0]
    else:
        with section(loaded, "trajectory"):
            source, info = make_trajectory_source(sc.trajectory, n_m, base_dir=loaded.base_dir)
    check_inside_limits(loaded, plant, info)
    if not shared:
        builder.AddNamedSystem(f"{prefix}trajectory", source)
        if shared_sources is not None:
            shared_sources.append((key, source, info))
    make_own = controller
    if make_own is None:
        with section(loaded, "controller"):
            # A discrete plant samples the controller itself (its update reads the
            # torque at t_k): sampled controllers then must not hold it a second time.
            controller = build_controller(
                sc.controller, model, period, holds_torque=not plant.discrete
            )
    else:
        controller = make_own(model)
    limits = plant.layout.torque_limits()
    saturate = sc.saturate and np.any(np.isfinite(limits))
    big = np.where(np.isfinite(limits), limits, 1e12) if saturate else None
    if use_fused(loaded, controller, info, period, hook, prefix, plant):
        plant, stack, loggers, blocks, kind = wire_fused(
            builder, loaded, plant, controller, model, info, period, big, prefix, add_plant, periods
        )
        parts = (loaded, None, plant, stack, model, source, None, None, loggers)
        rows = plant.periods if kind == CLOSED_LOOP and not plant.batch else 1
        return BuiltScenario(*parts, log_blocks=blocks, stack=kind, log_rows=rows)
    add_plant_diagram(builder, plant, add_plant)
    builder.AddNamedSystem(f"{prefix}controller", controller)
    builder.Connect(source.GetOutputPort("desired"), controller.GetInputPort("desired"))
    measured_port = plant.output_port("measured_state")
    run_length = sc.duration if duration is None else float(duration)
    start = float(sc.simulator.start_time)
    horizon = float("inf")
    # A stand-in for a real robot (real_sensors) measures with its own noise.
    if sc.sensor_noise is not None and not getattr(plant, "real_sensors", False):
        measured_port, _, covered = add_sensor_noise(
            builder,
            measured_port,
            n_m,
            plant.layout.n_elastic,
            sc.sensor_noise,
            horizon=start + run_length,
            name=f"{prefix}sensor_noise",
        )
        horizon = covered
    builder.Connect(measured_port, controller.GetInputPort("measured_state"))
    estimator = None
    if controller.HasInputPort("derivative_estimate"):
        estimator = builder.AddNamedSystem(
            f"{prefix}estimator", scenario_estimator(loaded, controller, plant)
        )
        builder.Connect(measured_port, estimator.get_input_port())
        builder.Connect(estimator.get_output_port(), controller.GetInputPort("derivative_estimate"))
    # --- momentum observer (issue 18): an estimate of tau_ext for the log and for
    # controllers with an external_torque_estimate input ---
    observer = None
    if controller.HasInputPort("external_torque_estimate") and sc.observer is None:
        raise ScenarioError(
            "is missing; the controller reads external_torque_estimate",
            file=loaded.path or loaded.name,
            key="observer",
            allowed="a momentum observer entry",
        )
    if sc.observer is not None:
        with section(loaded, "observer"):
            observer = make_momentum_observer(sc.observer, model, period)
        builder.AddNamedSystem(f"{prefix}observer", observer)
        builder.Connect(measured_port, observer.GetInputPort("measured_state"))
        if observer.HasInputPort("spring_torque"):  # a joint torque sensor
            builder.Connect(
                plant.output_port("spring_torque"), observer.GetInputPort("spring_torque")
            )
        for name in ("external_torque_estimate", "external_torque_rate_estimate"):
            if controller.HasInputPort(name):
                builder.Connect(observer.GetOutputPort(name), controller.GetInputPort(name))
    monitors = []
    for i, spec in enumerate(sc.observer_monitors):  # logged only (scenario key)
        with section(loaded, f"observer_monitors[{i}]"):
            obs = make_momentum_observer(spec, model, period)
        builder.AddNamedSystem(f"{prefix}observer_monitor_{i}", obs)
        builder.Connect(measured_port, obs.GetInputPort("measured_state"))
        if obs.HasInputPort("spring_torque"):
            builder.Connect(plant.output_port("spring_torque"), obs.GetInputPort("spring_torque"))
        port = obs.GetOutputPort("external_torque_estimate")
        sink = builder.AddNamedSystem(
            f"{prefix}log_observer_monitor_{i}",
            VectorLogSink(port.size(), publish_period=sc.log_period),
        )
        builder.Connect(port, sink.get_input_port())
        monitors.append((obs, sink))
    # --- end momentum observer ---
    torque_port = controller.GetOutputPort("motor_torque")
    zoh = None
    # A controller that samples itself at the period holds its torque (its own
    # discrete state); a discrete plant samples its input itself; anything else
    # gets a ZeroOrderHold.
    samples_itself = getattr(controller, "samples_itself", lambda: False)()
    if period > 0 and not samples_itself and not plant.discrete:
        zoh = builder.AddNamedSystem(f"{prefix}zero_order_hold", ZeroOrderHold(period, n_m))
        builder.Connect(torque_port, zoh.get_input_port())
        torque_port = zoh.get_output_port()
    saturation = None
    if saturate:
        saturation = builder.AddNamedSystem(f"{prefix}saturation", Saturation(-big, big))
        builder.Connect(torque_port, saturation.get_input_port())
        torque_port = saturation.get_output_port()
    builder.Connect(torque_port, plant.input_port("motor_torque"))

    ports = [
        ("state", plant.output_port("state")),
        ("desired", source.GetOutputPort("desired")),
        ("motor_torque", torque_port),
    ]
    if sc.log_commanded_torque:  # the law's own torque, before the hold and saturation
        ports.append(("commanded_torque", controller.GetOutputPort("motor_torque")))
    sink, blocks = run_logger(builder, prefix, sc.log_period, ports)
    loggers = {RUN_LOG: sink}
    if observer is not None:
        est = observer.GetOutputPort("external_torque_estimate")
        loggers["external_torque_estimate"] = estimate_logger(builder, prefix, sc, est)
    for i, (_, sink) in enumerate(monitors):
        loggers[f"observer_monitor_{i}"] = sink

    return BuiltScenario(
        loaded=loaded,
        diagram=None,
        plant=plant,
        controller=controller,
        controller_model=model,
        source=source,
        zoh=zoh,
        saturation=saturation,
        loggers=loggers,
        estimator=estimator,
        observer=observer,
        horizon=horizon,
        log_blocks=blocks,
        monitors=monitors,
    )
