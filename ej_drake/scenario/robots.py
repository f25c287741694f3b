"""A scenario's robots and its simulated plant (docs/architecture.md).

The robot files of ``robot`` and ``controller_robot`` resolved (a shipped name or
a file next to the scenario) with the scenario's factors applied (``spring_scale``,
``passive_spring_scale``, ``spring_damping_scale``; ``controller_mass_scale`` for
the controller's copy only), the plant that ``plant`` names (continuous, discrete
or compiled) at its step (:func:`plant_step`), and the bodies of the
``environment`` key (a rope pendulum placed from the robot's start posture).
:mod:`ej_drake.scenario.builder` wires them; the robot server of ``ej-drake
robot`` builds the same plant.
"""

from __future__ import annotations

import numpy as np

from ej_drake.controllers.model import ControllerModel
from ej_drake.errors import ScenarioError
from ej_drake.plant import make_elastic_plant
from ej_drake.plant.compiled_plant import make_compiled_elastic_plant
from ej_drake.plant.discrete_plant import make_discrete_elastic_plant
from ej_drake.robot import Elastic, Linear, PassiveElastic, Robot, Scaled, load_robot
from ej_drake.scenario.schema import LoadedScenario
from ej_drake.scenario.wiring import section
from ej_drake.trajectories import make_trajectory_source

__all__ = [
    "DEFAULT_PLANT_STEP",
    "make_scenario_plant",
    "plant_step",
    "scale_passive_springs",
    "scale_spring_damping",
    "scale_springs",
    "scenario_environment",
    "scenario_robots",
]


def plant_step(loaded: LoadedScenario, control_period: float) -> float:
    """The plant's time step: 0 for ``plant: continuous``; for ``plant: discrete`` the
    control period (the plant samples the controller), or ``plant_time_step`` when
    the control is continuous (period 0; default 1 ms); for ``plant: compiled`` the
    control period (continuous control is refused)."""
    sc = loaded.scenario
    if sc.plant == "continuous":
        return 0.0
    if sc.plant == "compiled" and control_period <= 0:
        raise ScenarioError(
            "compiled steps at the control period and needs sampled control, "
            "got control_period 0 (continuous control)",
            file=loaded.path or loaded.name,
            key="plant",
            allowed="a control_period > 0, or plant: continuous",
        )
    if control_period > 0:
        if sc.plant_time_step not in (0.0, control_period):
            raise ScenarioError(
                f"{sc.plant_time_step:g} s differs from control_period {control_period:g} s",
                file=loaded.path or loaded.name,
                key="plant_time_step",
                allowed="0: a discrete plant steps at the control period",
            )
        return float(control_period)
    return float(sc.plant_time_step) if sc.plant_time_step > 0 else DEFAULT_PLANT_STEP


#: Time step of a discrete plant under continuous control (s).
DEFAULT_PLANT_STEP = 1e-3


def _resolve_robot(name: str, loaded: LoadedScenario, key: str = "robot") -> Robot:
    with section(loaded, key):
        if name.endswith((".yaml", ".yml")) and loaded.base_dir is not None:
            robot = load_robot(loaded.base_dir / name)
        else:
            robot = load_robot(name)
    robot = scale_springs(robot, loaded.scenario.spring_scale)
    robot = scale_passive_springs(robot, loaded.scenario.passive_spring_scale)
    return scale_spring_damping(robot, loaded.scenario.spring_damping_scale)


def scale_passive_springs(robot: Robot, factor: float) -> Robot:
    """A copy of robot whose !PassiveElastic springs (a flexible base) have their
    torque times ``factor`` (a Linear spring stays Linear with its stiffness scaled,
    as Ott's controller needs; other springs become ``Scaled``); robot itself for 1."""
    if factor == 1.0:
        return robot
    if not (factor > 0 and np.isfinite(factor)):
        raise ValueError(f"passive_spring_scale must be finite and > 0, got {factor}")

    def scaled(js):
        if isinstance(js.spring, Linear):
            return Linear(stiffness=js.spring.stiffness * float(factor))
        return Scaled(base=js.spring, factor=float(factor))

    return robot.with_joints(PassiveElastic, spring=scaled)


def scale_spring_damping(robot: Robot, factor: float) -> Robot:
    """A copy of robot with every !Elastic ``spring_damping`` times ``factor``
    (>= 0); robot itself for factor 1."""
    if factor == 1.0:
        return robot
    if not (factor >= 0 and np.isfinite(factor)):
        raise ValueError(f"spring_damping_scale must be finite and >= 0, got {factor}")
    return robot.with_joints(Elastic, spring_damping=lambda js: js.spring_damping * factor)


def scale_springs(robot: Robot, factor: float) -> Robot:
    """A copy of robot whose !Elastic springs are ``Scaled(spring, factor)``
    (psi -> factor psi, kappa -> factor kappa); robot itself for factor 1."""
    if factor == 1.0:
        return robot
    if not (factor > 0 and np.isfinite(factor)):
        raise ValueError(f"spring_scale must be finite and > 0, got {factor}")
    return robot.with_joints(
        Elastic, spring=lambda js: Scaled(base=js.spring, factor=float(factor))
    )


def scenario_environment(loaded: LoadedScenario, robot: Robot):
    """The ``add_environment`` callback of the scenario's ``environment`` entry
    (:mod:`ej_drake.scenario.environment`): a rope pendulum's pivot is its own
    ``pivot`` or placed from the target point with the robot at q_d(0)."""
    from ej_drake.scenario.environment import (
        RopePendulum,
        environment_hook,
        rope_pivot,
        target_position,
    )

    env = loaded.scenario.environment
    if not isinstance(env, RopePendulum):
        return environment_hook(env, None)
    pivot = np.asarray(env.pivot, float)
    if not len(pivot):
        model = ControllerModel.from_robot(robot)
        sc = loaded.scenario
        with section(loaded, "trajectory"):
            source, _ = make_trajectory_source(
                sc.trajectory, model.layout.n_measured, base_dir=loaded.base_dir
            )
        ctx = source.CreateDefaultContext()
        ctx.SetTime(float(sc.simulator.start_time))
        q_d = np.asarray(source.GetOutputPort("desired").Eval(ctx), float)
        q = np.zeros(model.plant.num_positions())
        q[model.layout.q_start] = model.full_q(q_d[: model.layout.n_measured])
        with section(loaded, "environment.target_body"):
            p = target_position(env, model.plant, q)
        pivot = rope_pivot(env, p)
    return environment_hook(env, pivot)


def make_scenario_plant(loaded: LoadedScenario, robot: Robot, period: float, add_environment=None):
    """The scenario's simulated plant (an ElasticPlant, not yet in a builder): compiled
    (``plant: compiled``), discrete at :func:`plant_step` if that is > 0, else
    continuous. The robot server of
    ``ej-drake robot`` builds the same plant."""
    step = plant_step(loaded, period)
    if loaded.scenario.plant == "compiled":
        with section(loaded):  # its refusals start "plant: compiled: ..."
            return make_compiled_elastic_plant(
                robot,
                step,
                payload=loaded.scenario.payload,
                add_environment=add_environment,
                scheme=loaded.scenario.simulator.integration_scheme,
            )
    if step > 0:
        # A step too long for the springs or friction: the period that set it is at fault.
        with section(loaded, "control_period" if period > 0 else "plant_time_step"):
            try:
                return make_discrete_elastic_plant(
                    robot, step, payload=loaded.scenario.payload, add_environment=add_environment
                )
            except ScenarioError as err:
                raise err.located(loaded.path or loaded.name) from err
    with section(loaded):
        return make_elastic_plant(
            robot, payload=loaded.scenario.payload, add_environment=add_environment
        )


def scenario_robots(loaded: LoadedScenario, plant_robot=None, robot_map=None):
    """(simulated robot, controller's robot) of a scenario, with its scalings and the
    optional maps applied (see :func:`build_scenario`)."""
    sc = loaded.scenario
    robot = _resolve_robot(sc.robot, loaded)
    ctrl_robot = (
        _resolve_robot(sc.controller_robot, loaded, "controller_robot")
        if sc.controller_robot
        else robot
    )
    # Model error the controller has and the plant has not (its links' masses).
    ctrl_robot = ctrl_robot.with_mass_scale(sc.controller_mass_scale)
    if robot_map is not None:
        robot, ctrl_robot = robot_map(robot), robot_map(ctrl_robot)
    if plant_robot is not None:
        robot = plant_robot(robot)
    return robot, ctrl_robot
