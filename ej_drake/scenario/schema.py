"""Scenario files: one dataclass describes one simulation (STYLE 1).

A scenario (``diagrams/NAME.yaml``) names the robot, the trajectory, the
controller with its gains, sampling and saturation, logging, Meshcat recording
and Drake's own ``SimulatorConfig``. Controllers are picked by YAML tag
(``controller: !MotorPd {kp: [...], kd: [...]}``).
"""


import dataclasses
import math
from pathlib import Path
from typing import List, Optional, Union

from pydrake.systems.analysis import SimulatorConfig

from ej_drake.controllers.registry import ControllerSpec, default_controller
from ej_drake.estimation.kalman import KinematicKalman
from ej_drake.estimation.momentum_observer import MomentumObserverSpec
from ej_drake.estimation.noise import SensorNoise
from ej_drake.robot import Payload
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
    # --- end momentum observer ---
    # Gaussian noise added to measured_state (seen by controller and estimator).
    sensor_noise: Optional[SensorNoise] = None
    # Control period (s): 0 = continuous control, > 0 = sampled (held between samples).
    control_period: float = 0.001
    # The simulated plant: "continuous" (Drake's error-controlled integrators; the
    # reference for claims, and what linearization and `ej-drake check` need) or
    # "discrete" (MultibodyPlant stepping at the control period with Drake's SAP,
    # rotors as bodies: several times faster, for sweeps; ej_drake/plant/discrete_plant.py).
    plant: str = "continuous"
    # Time step (s) of a discrete plant when control_period is 0 (continuous control);
    # 0 = 1 ms. With sampled control the plant steps at the control period.
    plant_time_step: float = 0.0
    # Saturate motor torques at the robot's torque limits.
    saturate: bool = True
    # Simulated time (s).
    duration: float = 1.0
    # Drake's integrator settings.
    simulator: SimulatorConfig = dataclasses.field(default_factory=_default_simulator)
    # Logging period of the VectorLogSinks (s).
    log_period: float = 0.001
    # Record the run in Meshcat for a replay.html.
    meshcat: bool = False
    # Settings of `ej-drake check` (stability, passivity, energy audit).
    check: CheckSpec = dataclasses.field(default_factory=CheckSpec)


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
    raise FileNotFoundError(f"scenario file '{name}' not found (see `ej-drake list`)")


def load_scenario(path: Union[str, Path]) -> "LoadedScenario":
    """Load a scenario file (a path or a shipped name); errors name the file,
    key path and bad value."""
    path = resolve_scenario_path(path)
    scenario = load_typed(Scenario, path)
    check_scenario(scenario, path)
    return LoadedScenario(scenario=scenario, path=path.resolve())


def check_scenario(scenario: Scenario, where) -> None:
    """The value checks of :func:`load_scenario` (types are checked by the loader):
    raises ValueError naming ``where`` (the file, or a sweep point) and the key.
    Sweeps call it again after changing fields of a loaded scenario."""
    path = where
    if not scenario.robot:
        raise ValueError(f"{path}: key 'robot' is empty; name a robot ({_robot_hint()})")
    if not (scenario.duration > 0 and math.isfinite(scenario.duration)):
        raise ValueError(f"{path}: duration must be > 0, got {scenario.duration}")
    if not (scenario.control_period >= 0 and math.isfinite(scenario.control_period)):
        raise ValueError(f"{path}: control_period must be >= 0, got {scenario.control_period}")
    if not (scenario.spring_scale > 0 and math.isfinite(scenario.spring_scale)):
        raise ValueError(f"{path}: spring_scale must be finite and > 0, got "
                         f"{scenario.spring_scale}")
    if not (scenario.spring_damping_scale >= 0 and math.isfinite(scenario.spring_damping_scale)):
        raise ValueError(f"{path}: spring_damping_scale must be finite and >= 0, got "
                         f"{scenario.spring_damping_scale}")
    if scenario.plant not in ("continuous", "discrete"):
        raise ValueError(f"{path}: plant: must be continuous or discrete, got '{scenario.plant}'")
    if not (scenario.plant_time_step >= 0 and math.isfinite(scenario.plant_time_step)):
        raise ValueError(f"{path}: plant_time_step must be finite and >= 0 (s), got "
                         f"{scenario.plant_time_step}")
    if not (scenario.log_period > 0 and math.isfinite(scenario.log_period)):
        raise ValueError(f"{path}: log_period must be > 0, got {scenario.log_period}")
    for key in ("passive_spring_scale", "controller_mass_scale"):
        value = getattr(scenario, key)
        if not (value > 0 and math.isfinite(value)):
            raise ValueError(f"{path}: {key} must be finite and > 0, got {value}")


def _robot_hint() -> str:
    from ej_drake.robot import robot_names

    return "shipped: " + ", ".join(robot_names())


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
