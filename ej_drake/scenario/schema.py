"""Scenario files: one dataclass describes one simulation (docs/scenarios.md).

A scenario (``diagrams/NAME.yaml``) names the robot, the trajectory, the
controller with its gains, sampling and saturation, logging, Meshcat recording
and Drake's own ``SimulatorConfig``. Controllers are picked by YAML tag
(``controller: !MotorPd {kp: [...], kd: [...]}``).
"""

import copy
import dataclasses
import math
from pathlib import Path
from typing import List, Optional, Union

from pydrake.systems.analysis import SimulatorConfig

from ej_drake.controllers.registry import ControllerSpec, default_controller
from ej_drake.errors import MissingFileError, ScenarioError, located
from ej_drake.estimation.kalman import KinematicKalman
from ej_drake.estimation.momentum_observer import MomentumObserverSpec
from ej_drake.estimation.noise import SensorNoise
from ej_drake.plant.compiled_kernel import OWN_SCHEMES
from ej_drake.robot import Payload
from ej_drake.scenario.disturbance import ExternalTorqueSpec, check_external_torque
from ej_drake.scenario.driver import Lcm, check_driver
from ej_drake.scenario.environment import EnvironmentSpec, check_environment
from ej_drake.scenario.probes import Probe, check_probes
from ej_drake.trajectories import TrajectorySpec, default_trajectory
from ej_drake.typed_yaml import load_typed


@dataclasses.dataclass
class CheckSpec:
    """What ``ej-drake check`` analyses (ej_drake.analysis.check)."""

    # Passivity port. The input is always the plant's external_torque tau_ext (all
    # robot joints, robot-local); the output y (supply rate y^T tau_ext) is
    # "link_velocity" (v, the default), "tracking_error_velocity" (v - qd_d,
    # Keppler's port for tracking) or "link_position" (q - q*; force to position
    # is never passive, used by a negative control).
    port: str = "link_velocity"
    # Energy audit: the tau_ext excitation is a sum of sines whose amplitude moves
    # each joint by about this much statically (rad).
    excitation_deflection: float = 0.02
    # Energy audit: simulated time (s).
    audit_duration: float = 2.0


@dataclasses.dataclass
class Divergence:
    """Scenario entry ``divergence``: when a run counts as blown up and is stopped
    (:class:`ej_drake.errors.SimulationDiverged`; ``ej-drake run`` exits 2)."""

    # Largest magnitude any state entry of the diagram may reach: link and motor
    # positions (rad, m) and velocities (rad/s, m/s), controller and filter states
    # (held torques in Nm, virtual joints, estimates). Checked about every 0.25 s of
    # wall time and at the end; NaN or inf always stops the run. Finite and > 0.
    max_state: float = 1.0e6
    # Smallest step (s) the error-controlled integrator may ask for; needing a smaller
    # one means the state is blowing up (the run would crawl forever). Finite and > 0;
    # fixed-step integrators and discrete plants do not use it.
    min_step: float = 1.0e-8


#: Most samples one run may log (duration / log_period): a long run's log streams to
#: disk (ej_drake/scenario/logstore.py), and this bounds its files (about 0.5 kB a
#: sample for the 7-DoF arm).
MAX_LOG_SAMPLES = 5_000_000


def _default_simulator() -> SimulatorConfig:
    return SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-4, max_step_size=0.01)


@dataclasses.dataclass
class Scenario:
    """One simulation of an elastic-joint robot under a controller."""

    # One-line description shown by `ej-drake list`.
    description: str = ""
    # Robot: a shipped name (models/<name>/robot.yaml) or a path to a robot YAML
    # (relative to this scenario file).
    robot: str = ""
    # Payload attached to the simulated robot only (unknown to the controller).
    payload: Optional[Payload] = None
    # Robot description the controller uses as its model ("" = same as robot).
    controller_robot: str = ""
    # Factor on every !Elastic transmission spring torque psi (hence stiffness
    # kappa), of both the simulated robot and the controller's model (Keppler's
    # rigid limit IV-D: 10, 100, 1000). 1 = the robot files' springs. Passive
    # (flexible-base) springs are not scaled.
    spring_scale: float = 1.0
    # Factor on every !Elastic spring_damping (the damper in parallel with the
    # spring) of the simulated robot and the controller's model; 0 gives the
    # papers' lossless-spring model (Giusti (1)). >= 0.
    spring_damping_scale: float = 1.0
    # Factor on every !PassiveElastic spring (a flexible base's stiffness K_b) of
    # both the simulated robot and the controller's model; finite and > 0, 1 = the
    # robot files' springs. Linear springs stay linear (stiffness times the factor).
    passive_spring_scale: float = 1.0
    # Model error: factor on the link masses and rotational inertias of the
    # controller's model only (its MultibodyPlant, hence the M, C, g its dynamics
    # core computes); the simulated plant keeps the robot file's. Finite and > 0;
    # 1 = exact, 1.2 = the controller believes every link is 20 % heavier. Payloads
    # and motor (rotor) inertias are not scaled.
    controller_mass_scale: float = 1.0
    # Desired trajectory of the measured joints.
    trajectory: TrajectorySpec = dataclasses.field(default_factory=default_trajectory)
    # Initial link position offset from q_d(0), one entry per measured joint (rad);
    # empty = start on the trajectory. The robot starts at static equilibrium.
    initial_offset: List[float] = dataclasses.field(default_factory=list)
    # The controller and its gains.
    controller: ControllerSpec = dataclasses.field(default_factory=default_controller)
    # Estimator of [qdd; q3] for controllers with a derivative_estimate input
    # (Giusti's kinematic Kalman filter + low-pass); None = no estimator.
    estimator: Optional[KinematicKalman] = None
    # --- momentum observer (issue 18) ---
    # External-torque observer (De Luca's momentum residual) on measured_state, sampled
    # at control_period (continuous at 0); its estimate is logged, and feeds
    # controllers that read it (Keppler's external_torque: observer). None = none.
    observer: Optional[MomentumObserverSpec] = None
    # More momentum observers on the same measured_state whose estimates are only
    # logged (loggers "observer_monitor_<i>", BuiltScenario.monitors), never fed to
    # the controller: e.g. one per gain of Keppler's observer study. [] = none.
    observer_monitors: List[MomentumObserverSpec] = dataclasses.field(default_factory=list)
    # --- end momentum observer ---
    # Gaussian noise added to measured_state (seen by controller and estimator).
    sensor_noise: Optional[SensorNoise] = None
    # Bodies around the robot (ej_drake/scenario/environment.py): e.g. the rope
    # pendulum of Keppler's impact test, !RopePendulum {mass: 3.0}. None: nothing.
    environment: Optional[EnvironmentSpec] = None
    # An external torque on the plant's external_torque input
    # (ej_drake/scenario/disturbance.py): !EndEffectorTorque, !RandomSmoothTorque,
    # !TorqueSteps or !SineTorque (whose rate also feeds a known_external_torque law).
    # None: none.
    external_torque: Optional[ExternalTorqueSpec] = None
    # Quantities sampled during the run (ej_drake/scenario/probes.py), e.g.
    # [{quantity: storage, every: 10}]: the controller's storage S every 10 periods.
    probes: List[Probe] = dataclasses.field(default_factory=list)
    # Control period (s): 0 = continuous control, > 0 = sampled (held between samples).
    control_period: float = 0.001
    # The simulated plant: "continuous" (Drake's error-controlled integrators; the
    # reference for claims, and what linearization and `ej-drake check` need) or
    # "discrete" (MultibodyPlant stepping at the control period with Drake's SAP; the
    # rotors in a Drake LinearSystem, or plant bodies with nonlinear springs: several
    # times faster, for sweeps; ej_drake/plant/discrete_plant.py) or "compiled" (one
    # discrete system advancing each control period by Drake's runge_kutta3 stages at
    # that fixed step on the dynamics core: the continuous plant's run at that step,
    # without contact, for sampled control only; ej_drake/plant/compiled_plant.py,
    # docs/plant.md).
    plant: str = "continuous"
    # Time step (s) of a discrete plant when control_period is 0 (continuous control);
    # 0 = 1 ms. With sampled control the plant steps at the control period.
    plant_time_step: float = 0.0
    # Which control stack simulates sampled control: "fused" (trajectory, sensor noise,
    # Kalman filter, law and saturation in one system with one compiled update per
    # control period; ej_drake/scenario/fused_stack.py), "modular" (one Drake system
    # each: teaching, AutoDiffXd, `ej-drake check`) or "auto" (fused where the
    # scenario has a fused form, else modular). Both give the same run.
    control_stack: str = "auto"
    # Control periods per Drake update on the closed loop (plant: compiled, a fused
    # motor PD or Giusti stack): at most this many, the largest divisor of the run's
    # period count not above it; the run and its log are the same as with 1, bit for
    # bit. 1 wherever more could not give that run (external torque, probes,
    # log_commanded_torque, observer_monitors, an extra hook,
    # log_period other than control_period, start_time other than 0, meshcat, a
    # Keppler law or an observer); docs/plant.md#several-control-periods-per-update.
    periods_per_update: int = 1
    # Saturate motor torques at the robot's torque limits.
    saturate: bool = True
    # Simulated time (s).
    duration: float = 1.0
    # Drake's integrator settings.
    simulator: SimulatorConfig = dataclasses.field(default_factory=_default_simulator)
    # Logging period of the VectorLogSinks (s).
    log_period: float = 0.001
    # Also log the controller's own motor torque, before the hold and the saturation
    # (RunLog.commanded_torque, (N, n_m) Nm; run.npz's commanded_torque): what the
    # law asks for where motor_torque is what the motors get. The modular control
    # stack logs it (control_stack auto takes it; fused is refused).
    log_commanded_torque: bool = False
    # `ej-drake run` serves a live Meshcat session: it prints the URL, simulates at
    # real-time rate with the robot drawn in the browser, and keeps serving (the run
    # replays from the browser's Animation controls) until Ctrl-C. Other commands
    # (reproduce, check, sweep) ignore it. A replay.html needs --replay either way.
    meshcat: bool = False
    # Settings of `ej-drake check` (stability, passivity, energy audit).
    check: CheckSpec = dataclasses.field(default_factory=CheckSpec)
    # When a run counts as diverged and is stopped (state bound, integrator step).
    divergence: Divergence = dataclasses.field(default_factory=Divergence)
    # How `ej-drake control` reaches the robot: `driver: !Lcm {url: ...}` (LCM, the
    # contract of docs/hardware.md; ej_drake/scenario/driver.py). None = !Lcm's
    # defaults. Every other command ignores it.
    driver: Optional[Lcm] = None


def resolve_scenario_path(name: Union[str, Path]) -> Path:
    """A scenario file path: an existing path, or a shipped scenario's name
    (``"hand_arm_move"`` or ``"hand_arm_move.yaml"``, also ``"negative/..."``)."""
    from ej_drake.scenario.catalog import scenarios_dir

    path = Path(name)
    if path.is_file():
        return path
    for candidate in (scenarios_dir() / str(name), scenarios_dir() / f"{name}.yaml"):
        if candidate.is_file():
            return candidate
    raise MissingFileError(
        "no such scenario file" if not path.is_dir() else "a folder, not a scenario file",
        file=name,
        allowed="a YAML path or a shipped name, see `ej-drake list`",
    )


def use_controller_types(types) -> None:
    """Make the scenario's ``controller`` field the Union of ``types`` (the registered
    controller configs, :func:`ej_drake.scenario.plugins.register_controller`): the
    field type is what both YAML loaders read (ours through the annotations, Drake's
    through the dataclass field)."""
    import typing

    spec = Union[tuple(types)]
    Scenario.__annotations__["controller"] = spec
    Scenario.__dataclass_fields__["controller"].type = spec
    typing.get_type_hints(Scenario)  # fails here, not at the first load, if unusable


def load_scenario(path: Union[str, Path]) -> "LoadedScenario":
    """Load a scenario file (a path or a shipped name). Raises a ScenarioError
    (ConfigError, MissingFileError) naming the file and the key."""
    from ej_drake.scenario.entry_points import load_entry_points

    load_entry_points()  # controllers registered by installed packages
    path = resolve_scenario_path(path)
    scenario = load_typed(Scenario, path)
    check_scenario(scenario, path)
    return LoadedScenario(scenario=scenario, path=path.resolve())


def _need(ok: bool, where, key: str, value, allowed: str) -> None:
    if not ok:
        raise ScenarioError(f"got {_show(value)}", file=where, key=key, allowed=allowed)


def _show(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:60] + "..."


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def drake_simulator_config(config: SimulatorConfig) -> SimulatorConfig:
    """The SimulatorConfig to give Drake's Simulator: ``config`` itself, or, under a
    scheme of the compiled plant's own (:data:`~ej_drake.plant.compiled_kernel.OWN_SCHEMES`,
    which the plant's update applies; its diagram has no continuous state), a copy
    naming Drake's runge_kutta3, which then never takes a step."""
    if config.integration_scheme not in OWN_SCHEMES:
        return config
    drake = copy.copy(config)
    drake.integration_scheme = "runge_kutta3"
    return drake


def apply_simulator_config(config: SimulatorConfig, simulator) -> None:
    """Drake's ApplySimulatorConfig with :func:`drake_simulator_config` of ``config``:
    the one way ej-drake configures a Simulator from a scenario's ``simulator``."""
    from pydrake.systems.analysis import ApplySimulatorConfig

    ApplySimulatorConfig(drake_simulator_config(config), simulator)


def check_simulator(config: SimulatorConfig, where, key: str = "simulator") -> None:
    """Drake's SimulatorConfig checked before Drake sees it (Drake aborts or ignores
    bad values): a known integration_scheme (Drake's, or one of the compiled plant's
    own, :data:`~ej_drake.plant.compiled_kernel.OWN_SCHEMES`), max_step_size and
    accuracy finite and > 0, start_time finite and >= 0, target_realtime_rate finite
    and >= 0."""
    from pydrake.systems.analysis import GetIntegrationSchemes

    schemes = list(GetIntegrationSchemes()) + list(OWN_SCHEMES)
    if config.integration_scheme not in schemes:
        raise ScenarioError(
            f"unknown integration scheme '{config.integration_scheme}'",
            file=where,
            key=f"{key}.integration_scheme",
            allowed="one of " + ", ".join(schemes),
        )
    c = config
    _need(
        _finite(c.max_step_size) and c.max_step_size > 0,
        where,
        f"{key}.max_step_size",
        c.max_step_size,
        "finite and > 0, in s",
    )
    _need(
        _finite(c.accuracy) and c.accuracy > 0,
        where,
        f"{key}.accuracy",
        c.accuracy,
        "finite and > 0",
    )
    _need(
        _finite(c.start_time) and c.start_time >= 0,
        where,
        f"{key}.start_time",
        c.start_time,
        "finite and >= 0, in s",
    )
    _need(
        _finite(c.target_realtime_rate) and c.target_realtime_rate >= 0,
        where,
        f"{key}.target_realtime_rate",
        c.target_realtime_rate,
        "finite and >= 0",
    )


def check_duration(duration, log_period, where, key: str = "duration") -> None:
    """A run length: finite, > 0 and short enough that its log fits in memory
    (at most MAX_LOG_SAMPLES samples of log_period)."""
    _need(_finite(duration) and duration > 0, where, key, duration, "finite and > 0, in s")
    if _finite(log_period) and log_period > 0 and duration / log_period > MAX_LOG_SAMPLES:
        raise ScenarioError(
            f"{duration:g} s would log {duration / log_period:.3g} samples of "
            f"log_period {log_period:g} s",
            file=where,
            key=key,
            allowed=f"at most {MAX_LOG_SAMPLES:,} samples: shorten it or raise log_period",
        )


def check_scenario(scenario: Scenario, where) -> None:
    """The value checks of :func:`load_scenario` (types are checked by the loader):
    raises a ScenarioError naming ``where`` (the file, or a sweep point) and the key.
    Every number is checked as ``not (x > 0)`` style, so NaN and inf fail too.
    Sweeps call it again after changing fields of a loaded scenario."""
    sc = scenario
    if not sc.robot:
        raise ScenarioError(
            "is empty; name a robot", file=where, key="robot", allowed=_robot_hint()
        )
    _need(
        _finite(sc.log_period) and sc.log_period > 0,
        where,
        "log_period",
        sc.log_period,
        "finite and > 0, in s",
    )
    check_duration(sc.duration, sc.log_period, where)
    _need(
        _finite(sc.control_period) and sc.control_period >= 0,
        where,
        "control_period",
        sc.control_period,
        "finite and >= 0, in s; 0 = continuous",
    )
    for key, low in (
        ("spring_scale", 0),
        ("passive_spring_scale", 0),
        ("controller_mass_scale", 0),
    ):
        value = getattr(sc, key)
        _need(_finite(value) and value > low, where, key, value, "finite and > 0")
    _need(
        _finite(sc.spring_damping_scale) and sc.spring_damping_scale >= 0,
        where,
        "spring_damping_scale",
        sc.spring_damping_scale,
        "finite and >= 0",
    )
    if sc.plant not in ("continuous", "discrete", "compiled"):
        raise ScenarioError(
            f"got '{sc.plant}'",
            file=where,
            key="plant",
            allowed="continuous, discrete or compiled",
        )
    _need(
        sc.control_stack in ("auto", "fused", "modular"),
        where,
        "control_stack",
        sc.control_stack,
        "auto, fused or modular",
    )
    _need(
        isinstance(sc.periods_per_update, int)
        and not isinstance(sc.periods_per_update, bool)
        and sc.periods_per_update >= 1,
        where,
        "periods_per_update",
        sc.periods_per_update,
        "an integer >= 1",
    )
    _need(
        _finite(sc.plant_time_step) and sc.plant_time_step >= 0,
        where,
        "plant_time_step",
        sc.plant_time_step,
        "finite and >= 0, in s",
    )
    _need(
        all(_finite(x) for x in sc.initial_offset),
        where,
        "initial_offset",
        sc.initial_offset,
        "finite numbers, in rad",
    )
    if sc.payload is not None:
        p = sc.payload
        _need(
            _finite(p.mass) and p.mass > 0,
            where,
            "payload.mass",
            p.mass,
            "finite and > 0, in kg; leave out the payload for none",
        )
        if not p.body:
            raise ScenarioError(
                "is empty", file=where, key="payload.body", allowed="a body (link) of the robot"
            )
        _need(
            len(p.offset) == 3 and all(_finite(x) for x in p.offset),
            where,
            "payload.offset",
            p.offset,
            "3 finite numbers, in m",
        )
    check_simulator(sc.simulator, where)
    if sc.plant != "compiled" and sc.simulator.integration_scheme in OWN_SCHEMES:
        raise ScenarioError(
            f"'{sc.simulator.integration_scheme}' is a scheme of the compiled plant only "
            f"(plant: {sc.plant} is stepped by Drake)",
            file=where,
            key="simulator.integration_scheme",
            allowed="plant: compiled, or one of Drake's schemes",
        )
    d = sc.divergence
    _need(
        _finite(d.max_state) and d.max_state > 0,
        where,
        "divergence.max_state",
        d.max_state,
        "finite and > 0",
    )
    _need(
        _finite(d.min_step) and d.min_step > 0,
        where,
        "divergence.min_step",
        d.min_step,
        "finite and > 0, in s",
    )
    ck = sc.check
    _need(
        _finite(ck.excitation_deflection) and ck.excitation_deflection > 0,
        where,
        "check.excitation_deflection",
        ck.excitation_deflection,
        "finite and > 0, in rad",
    )
    _need(
        _finite(ck.audit_duration) and ck.audit_duration > 0,
        where,
        "check.audit_duration",
        ck.audit_duration,
        "finite and > 0, in s",
    )
    if sc.sensor_noise is not None:
        from ej_drake.estimation.noise import check_noise

        _section(check_noise, sc.sensor_noise, where=where, key="sensor_noise")
    if sc.estimator is not None:
        from ej_drake.estimation.kalman import check_kalman

        _section(check_kalman, sc.estimator, where=where, key="estimator")
    check_environment(sc.environment, where)
    check_external_torque(sc.external_torque, where)
    check_probes(sc.probes, where)
    check_driver(sc.driver, where)


def _section(check, value, *, where, key):
    """Run ``check(value)``; a ValueError it raises comes out located at ``key``."""
    try:
        check(value)
    except ValueError as err:
        raise located(err, where, key) from None


def _robot_hint() -> str:
    from ej_drake.robot import robot_names

    return "a robot YAML path, or shipped: " + ", ".join(robot_names())


@dataclasses.dataclass
class LoadedScenario:
    """A scenario with the file it came from (relative paths resolve against it)."""

    scenario: Scenario
    path: Optional[Path] = None

    @property
    def name(self) -> str:
        return self.path.stem if self.path else "scenario"

    @property
    def base_dir(self) -> Optional[Path]:
        return self.path.parent if self.path else None
