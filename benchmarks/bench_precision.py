"""Work-precision benchmark (issue 26 item 4): speed against accuracy, per plant mode.

The 7-DoF CENTAURO-like arm of diagrams/centauro_arm_fast_pd.yaml (Giusti Table IV
trajectory, motor PD + gravity compensation sampled at 1 kHz), with the robot's
motor Coulomb friction and without it (``Robot.without_coulomb()`` on the simulated
robot and the controller's model, through ``build_scenario(robot_map=...)``; the
shipped models are not changed). Every mode at several settings:

* ``continuous``: Drake's runge_kutta3, fixed steps 1, 0.5, 0.25 ms, and
  error-controlled at accuracy 1e-3 .. 1e-7 (max_step_size 1 ms: the zero-order
  hold breaks the steps at every control instant anyway);
* ``discrete``: MultibodyPlant with SAP and the rotor LinearSystem at 1 ms (the
  scenario's ``plant: discrete``; with sampled control the builder steps the plant at
  the control period and refuses any other ``plant_time_step``), and at 0.5, 0.25
  and 0.1 ms through ``build_scenario``'s ``plant_stand_in`` and ``controller``
  hooks: the discrete plant at that step, and the scenario's MotorPd followed by a
  hold (:class:`HoldAtControlInstants`, a Python LeafSystem) whose output is the
  controller's at the 1 kHz control instants and the held value in between, so the
  plant sees u(t_k) over [t_k, t_k + 1 ms), the same control timing as the
  scenario's; the row ``sap h=1ms +hold`` is the 1 ms plant through the same hooks
  (the same numbers as ``sap h=1ms``, tests/test_bench_precision.py), its speed
  the hold's cost;
* ``compiled``: the scenario's ``plant: compiled`` (ej_drake/plant/compiled_plant.py:
  one discrete LeafSystem advancing each 1 ms control period by Drake's RK3 stages
  in one numba kernel call), and at 0.5 and 0.25 ms through ``plant_stand_in``: the
  same plant taking 2 or 4 RK3 steps per period in its one call (the control timing
  unchanged: u(t_k) over [t_k, t_k + 1 ms)); the row ``compiled h=1ms`` is the
  continuous plant's ``rk3 h=1ms`` to rounding (tests/test_compiled_plant.py), and
  per case a line prints its speed over that row, measured in the same run;
* ``seuler``: Drake's semi-explicit Euler at 1 ms (one derivative evaluation per
  step instead of RK3's three; first order): the continuous plant under
  ``semi_explicit_euler`` and the compiled plant with
  ``simulator.integration_scheme: semi_explicit_euler`` (the same numbers to
  rounding, tests/test_compiled_plant.py), the compiled one also at 0.5 ms;
* ``vverlet``, ``leapfrog``: the compiled plant under its own schemes at 1 ms
  (``simulator.integration_scheme: velocity_verlet``, kick-drift-kick, two
  evaluations per step, second order; ``leapfrog``, drift-kick-drift, one
  evaluation, the velocity terms at the step's start; ej_drake/plant/
  compiled_kernel.py), Drake has neither, so these rows have no continuous twin;
* ``M=10``: the compiled rows again with ten control periods per Drake update
  (the scenario key ``periods_per_update``: one compiled call advances the plant
  and the fused stack ten periods; the same run bit for bit), and per case a line
  prints each one's speed over its one-period row;
* ``compiled batch``: K = 8 copies of the scenario with ``plant: compiled`` in one
  batch (:func:`ej_drake.scenario.batch.build_batch`: one BatchedCompiledPlantSystem
  whose one Python call per control period steps the 8 plants in one numba kernel
  and samples the 8 fused control stacks), under RK3, semi-explicit Euler, velocity
  Verlet and leapfrog at 1 ms, on one core; its real-time factor is per arm (8 x
  simulated s per CPU s), its deviation the largest of the 8 copies', and per case a
  line prints its speed per arm over one compiled arm alone and over the continuous
  run; then, per tolerance, the fastest batch row and the fastest one-arm compiled
  row against MuJoCo's fastest setting within it, measured in the same run;
* ``mujoco`` (where the ``[bench]`` extra is installed): the same arm built as MJCF
  from the robot's URDF and robot.yaml (:func:`mujoco_xml`), checked against
  Drake's model first (:func:`mujoco_model_check`), integrators implicitfast,
  Euler and RK4 at dt 1 ms, 0.5 ms, 0.1 ms and 20 us, without Coulomb friction only
  (MuJoCo's frictionloss is not a tanh).

Each row: the real-time factor (simulated s per CPU s, time.process_time; wall
beside it), its ratio to the shipped setting (continuous RK3 at 1 ms) measured in
the same run, and the largest link-position deviation (rad, any joint, at the
1 ms log samples) over the first ``--duration`` s from a tight reference: the
continuous plant with error-controlled RK3 at ``--reference-accuracy`` (1e-9;
max_step_size 1 ms), whose own error is printed as its distance to a run at a
tenth of that accuracy. Then, per tolerance 1e-3 .. 1e-6 rad, the fastest setting
within it; the verdicts against MuJoCo measured again in pairs (``--paired``
rounds of MuJoCo's fastest setting followed by each of our three fastest rows
within it per mode, seconds apart, the median of the pairs' ratios: the table's
rounds are minutes apart and the machine's speed drifts); and a figure of the
curves (``--out``, default results/bench_precision/).

Run: python benchmarks/bench_precision.py [--duration 2] [--repeats 5]
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import gc
import math
import os
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Callable, List, Optional

import numpy as np
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from ej_drake.controllers.baseline import MotorPd, MotorPdController
from ej_drake.plant import make_elastic_plant
from ej_drake.plant.compiled_plant import make_compiled_elastic_plant
from ej_drake.plant.discrete_plant import make_discrete_elastic_plant
from ej_drake.robot import Elastic, Rigid
from ej_drake.scenario import build_scenario, load_scenario, scenarios_dir, simulate
from ej_drake.scenario.batch import build_batch, simulate_batch
from ej_drake.scenario.robots import scenario_robots
from ej_drake.scenario.schema import LoadedScenario

SCENARIO = "centauro_arm_fast_pd.yaml"
TOLERANCES = (1e-3, 1e-4, 1e-5, 1e-6)
MODES = ("continuous", "discrete", "compiled", "compiled batch", "mujoco")
#: Copies in the compiled batch rows.
BATCH_K = 8
#: Control periods per Drake update of the ``M=`` rows (periods_per_update).
PERIODS = 10
#: Pairs (MuJoCo's fastest, ours) per verdict of :func:`paired_lines`.
PAIRED_ROUNDS = 7
#: The compiled plant's own schemes (ej_drake/plant/compiled_kernel.py): row name, scheme.
OWN = (("vverlet", "velocity_verlet"), ("leapfrog", "leapfrog"))
#: The shipped setting: every ratio is to it, measured in the same run.
BASELINE = ("continuous", "rk3 h=1ms")


# -- settings -------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Setting:
    """One row: ``mode`` (MODES), a short ``label``, and its parameters: the
    integrator (``scheme``: a Drake integration scheme, or a MuJoCo integrator
    name), the step (s) and, for error control, the accuracy."""

    mode: str
    label: str
    scheme: str = ""
    step: float = 0.0
    accuracy: float = 0.0
    # Discrete only: through the hooks even at the control period (the hold's cost).
    hooks: bool = False
    # Compiled only: control periods per Drake update (scenario key periods_per_update).
    periods: int = 1


def _ms(h: float) -> str:
    return f"{h * 1e3:g}ms" if h >= 1e-4 else f"{h * 1e6:g}us"


def drake_settings() -> List[Setting]:
    """The continuous and discrete rows, in print order."""
    rows = [
        Setting("continuous", f"rk3 h={_ms(h)}", "runge_kutta3", h) for h in (1e-3, 5e-4, 2.5e-4)
    ]
    rows.append(Setting("continuous", "seuler h=1ms", "semi_explicit_euler", 1e-3))
    rows += [
        Setting("continuous", f"rk3 acc={a:g}", "runge_kutta3", 1e-3, a)
        for a in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)
    ]
    rows += [Setting("discrete", f"sap h={_ms(h)}", "sap", h) for h in (1e-3, 5e-4, 2.5e-4, 1e-4)]
    rows.insert(-3, Setting("discrete", "sap h=1ms +hold", "sap", 1e-3, hooks=True))
    rows += [
        Setting("compiled", f"rk3 h={_ms(h)}", "runge_kutta3", h) for h in (1e-3, 5e-4, 2.5e-4)
    ]
    rows += [
        Setting("compiled", f"seuler h={_ms(h)}", "semi_explicit_euler", h) for h in (1e-3, 5e-4)
    ]
    rows += [Setting("compiled", f"{name} h=1ms", scheme, 1e-3) for name, scheme in OWN]
    rows += [
        Setting("compiled", f"{name} h={_ms(h)} M={PERIODS}", scheme, h, periods=PERIODS)
        for name, scheme, h in (
            ("rk3", "runge_kutta3", 1e-3),
            ("seuler", "semi_explicit_euler", 1e-3),
            ("seuler", "semi_explicit_euler", 5e-4),
            *((name, scheme, 1e-3) for name, scheme in OWN),
        )
    ]
    for name, scheme in (("rk3", "runge_kutta3"), ("seuler", "semi_explicit_euler"), *OWN):
        for M in (1, PERIODS):
            tag = f" M={M}" if M > 1 else ""
            label = f"K={BATCH_K} {name} h=1ms{tag}"
            rows.append(Setting("compiled batch", label, scheme, 1e-3, periods=M))
    return rows


def mujoco_settings(integrators=("implicitfast", "euler", "rk4")) -> List[Setting]:
    return [
        Setting("mujoco", f"{i} dt={_ms(h)}", i, h)
        for i in integrators
        for h in (1e-3, 5e-4, 1e-4, 2e-5)
    ]


# -- the Drake runs -------------------------------------------------------------
def load_case(coulomb: bool):
    """(the scenario, its robot_map): the shipped arm, or the arm with every motor
    Coulomb coefficient 0 (simulated robot and controller model)."""
    loaded = load_scenario(scenarios_dir() / SCENARIO)
    return loaded, (None if coulomb else (lambda robot: robot.without_coulomb()))


class HoldAtControlInstants(LeafSystem):
    """y(t) = u(t) at the control instants t_k = k * period, else u(t_k) held.

    Between a controller and a discrete plant stepping faster than the control
    period: the plant's update at t_k reads the controller's output at x(t_k)
    (direct feedthrough, as the scenario's plant stepping at the period does), and
    its updates inside (t_k, t_k + period) read the value held at t_k."""

    def __init__(self, size: int, period: float):
        super().__init__()
        self._period = float(period)
        self._u = self.DeclareVectorInputPort("u", size)
        self.DeclareDiscreteState(size)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
        self.DeclareVectorOutputPort("y", size, self._output)

    def _on_instant(self, t: float) -> bool:
        k = round(t / self._period)
        return abs(t - k * self._period) <= 1e-6 * self._period

    def _update(self, context, discrete_state):
        discrete_state.set_value(self._u.Eval(context))

    def _output(self, context, output):
        if self._on_instant(context.get_time()):
            output.SetFromVector(self._u.Eval(context))
        else:
            output.SetFromVector(context.get_discrete_state_vector().value())


def held_motor_pd(spec, period: float) -> Callable:
    """A ``build_scenario(controller=...)`` builder: the MotorPd of ``spec`` and a
    :class:`HoldAtControlInstants` at ``period`` in one Diagram (the port contract)."""

    def make(model):
        b = DiagramBuilder()
        pd = b.AddNamedSystem(
            "motor_pd", MotorPdController(model, spec.kp, spec.kd, spec.gravity_compensation)
        )
        hold = b.AddNamedSystem("hold", HoldAtControlInstants(model.n_measured, period))
        b.Connect(pd.GetOutputPort("motor_torque"), hold.get_input_port())
        b.ExportInput(pd.GetInputPort("desired"), "desired")
        b.ExportInput(pd.GetInputPort("measured_state"), "measured_state")
        b.ExportOutput(hold.get_output_port(), "motor_torque")
        return b.Build()

    return make


def build_drake(loaded, robot_map, setting: Setting, duration: float, hooks: bool = False):
    """The built scenario of a continuous or discrete setting; ``hooks``: a discrete
    plant through the hooks even at the control period (a check of them)."""
    sc = copy.deepcopy(loaded.scenario)
    period = sc.control_period
    kwargs = dict(duration=duration, robot_map=robot_map)
    if setting.mode == "continuous":
        sc.plant = "continuous"
        sc.simulator = SimulatorConfig(
            integration_scheme=setting.scheme,
            max_step_size=setting.step,
            accuracy=setting.accuracy if setting.accuracy > 0 else 1e-4,
            use_error_control=setting.accuracy > 0,
        )
    elif setting.mode == "discrete":
        sc.plant = "discrete"
        if hooks or not math.isclose(setting.step, period):  # the hooks (module docstring)
            if not isinstance(sc.controller, MotorPd):
                raise ValueError("sub-stepped discrete rows need the MotorPd controller")
            step = setting.step
            kwargs["plant_stand_in"] = lambda robot, ld, p: make_discrete_elastic_plant(
                robot, step, payload=ld.scenario.payload
            )
            kwargs["controller"] = held_motor_pd(sc.controller, period)
    elif setting.mode == "compiled":
        sc.plant = "compiled"
        sc.simulator = SimulatorConfig(integration_scheme=setting.scheme)
        sc.periods_per_update = setting.periods
        scheme = setting.scheme
        substeps = int(round(period / setting.step))
        if not math.isclose(substeps * setting.step, period):
            raise ValueError(f"compiled: step {setting.step} does not divide {period}")
        if substeps > 1:  # the plant's own sub-steps inside its one call per period
            kwargs["plant_stand_in"] = lambda robot, ld, p: make_compiled_elastic_plant(
                robot, p, payload=ld.scenario.payload, substeps=substeps, scheme=scheme
            )
    else:
        raise ValueError(f"not a Drake mode: {setting.mode}")
    return build_scenario(LoadedScenario(sc, loaded.path), **kwargs)


def timed(fn):
    """(result, CPU s, wall s) of fn(), the garbage collector run before and paused
    during it (as timeit does: the previous runs' diagrams are freed first, not
    inside another setting's timing)."""
    gc.collect()
    gc.disable()
    try:
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        return out, time.process_time() - c0, time.perf_counter() - t0
    finally:
        gc.enable()


def run_batch(
    loaded,
    robot_map,
    duration: float,
    K: int = BATCH_K,
    scheme: str = "runge_kutta3",
    periods: int = 1,
):
    """(every copy's link positions at the 1 ms log samples (K, N, 7), CPU s per arm,
    wall s per arm) of K copies of the scenario on the compiled plant under ``scheme``
    in one batch (module docstring); the build is not timed."""
    sc = copy.deepcopy(loaded.scenario)
    sc.plant = "compiled"
    sc.simulator = SimulatorConfig(integration_scheme=scheme)
    sc.periods_per_update = periods
    one = LoadedScenario(sc, loaded.path)
    batch = build_batch([one] * K, duration=duration, robot_map=robot_map)
    logs, cpu, wall = timed(lambda: simulate_batch(batch, duration=duration))
    return np.array([np.asarray(log.q) for log in logs]), cpu / K, wall / K


def deviation(q, q_ref) -> float:
    """Largest |q - q_ref| (rad) over the common samples; q (N, n), or (K, N, n) for
    a batch (the worst copy)."""
    q = np.asarray(q)
    k = min(len(q_ref), q.shape[-2])
    return float(np.abs(q[..., :k, :] - q_ref[:k]).max())


def run_drake(loaded, robot_map, setting: Setting, duration: float, hooks: bool = False):
    """(link positions at the 1 ms log samples (N, 7), CPU s, wall s); the build is
    not timed. A compiled batch: :func:`run_batch` (per-arm times)."""
    if setting.mode == "compiled batch":
        return run_batch(
            loaded, robot_map, duration, scheme=setting.scheme, periods=setting.periods
        )
    built = build_drake(loaded, robot_map, setting, duration, hooks or setting.hooks)
    log, cpu, wall = timed(lambda: simulate(built, duration=duration))
    return np.array(log.q), cpu, wall


def reference(loaded, robot_map, duration: float, accuracy: float):
    """The tight reference's link positions (N, 7) and its own error (max distance
    to the same run at accuracy / 10)."""
    tight = Setting("continuous", "reference", "runge_kutta3", 1e-3, accuracy)
    tighter = dataclasses.replace(tight, accuracy=accuracy / 10)
    q, _, _ = run_drake(loaded, robot_map, tight, duration)
    q2, _, _ = run_drake(loaded, robot_map, tighter, duration)
    return q, float(np.abs(q - q2).max())


# -- MuJoCo ---------------------------------------------------------------------
def _floats(text: Optional[str], default=(0.0, 0.0, 0.0)) -> np.ndarray:
    return np.array([float(x) for x in text.split()]) if text else np.array(default, float)


def _rpy_matrix(rpy) -> np.ndarray:
    """URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _quat(R: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of a rotation matrix."""
    from pydrake.math import RotationMatrix

    q = RotationMatrix(R).ToQuaternion()
    return np.array([q.w(), q.x(), q.y(), q.z()])


def _fmt(v) -> str:
    return " ".join(repr(float(x)) for x in v)


def mujoco_xml(robot, layout) -> str:
    """MJCF of ``robot`` (an ej_drake Robot: its URDF and robot.yaml), built here:

    * the URDF's links as bodies (base_body welded at the world origin, as Drake's
      add_robot does), posed by the joint origins, with the URDF inertials (the
      inertia rotated into the body frame, fullinertia), no geometry;
    * each revolute/continuous joint a hinge on the URDF axis (``fixed`` joints
      weld); link damping = link_damping, plus motor_viscous on !Rigid joints, whose
      armature is the reflected rotor inertia (Drake's JointActuator rotor inertia);
    * each !Elastic joint's rotor a body on its own world-fixed hinge (armature
      B - 1e-6 plus a 1e-6 kg m^2 body inertia, its centre of mass on the axis:
      MuJoCo refuses massless moving bodies), damping motor_viscous, coupled to its
      link joint by a fixed tendon L = theta - q with stiffness K, damping
      spring_damping, springlength 0: tau_e = K (theta - q) + d_s (theta_dot - q_dot)
      on the link, minus that on the rotor (Giusti (1));
    * no Coulomb friction (MuJoCo's frictionloss is a constraint, not our tanh):
      compare only a robot whose motor_coulomb are all 0.
    """
    tree = ET.parse(robot.model_path).getroot()
    links = {link.get("name"): link for link in tree.findall("link")}
    children = {}
    for joint in tree.findall("joint"):
        children.setdefault(joint.find("parent").get("link"), []).append(joint)
    specs = robot.spec.joints
    for name, js in specs.items():
        if not isinstance(js, (Elastic, Rigid)):
            raise NotImplementedError(f"mujoco_xml: joint {name} is {type(js).__name__}")
        if js.motor_coulomb != 0:
            raise ValueError(f"mujoco_xml: joint {name} has Coulomb friction (not modelled)")
        if isinstance(js, Elastic) and not hasattr(js.spring, "stiffness"):
            raise NotImplementedError(f"mujoco_xml: joint {name}'s spring is not Linear")

    def inertial(link) -> str:
        el = link.find("inertial")
        if el is None:
            return ""
        origin = el.find("origin")
        xyz = _floats(origin.get("xyz") if origin is not None else None)
        R = _rpy_matrix(_floats(origin.get("rpy") if origin is not None else None))
        i = el.find("inertia")
        a = {k: float(i.get(k, 0.0)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
        II = np.array(
            [
                [a["ixx"], a["ixy"], a["ixz"]],
                [a["ixy"], a["iyy"], a["iyz"]],
                [a["ixz"], a["iyz"], a["izz"]],
            ]
        )
        Ib = R @ II @ R.T
        full = [Ib[0, 0], Ib[1, 1], Ib[2, 2], Ib[0, 1], Ib[0, 2], Ib[1, 2]]
        mass = float(el.find("mass").get("value"))
        return f'<inertial pos="{_fmt(xyz)}" mass="{mass!r}" fullinertia="{_fmt(full)}"/>'

    def body(joint, indent) -> List[str]:
        child = joint.find("child").get("link")
        origin = joint.find("origin")
        xyz = _floats(origin.get("xyz") if origin is not None else None)
        quat = _quat(_rpy_matrix(_floats(origin.get("rpy") if origin is not None else None)))
        pad = " " * indent
        out = [f'{pad}<body name="{child}" pos="{_fmt(xyz)}" quat="{_fmt(quat)}">']
        text = inertial(links[child])
        if text:
            out.append(f"{pad}  {text}")
        kind = joint.get("type")
        name = joint.get("name")
        if kind in ("revolute", "continuous"):
            axis = _floats(
                joint.find("axis").get("xyz") if joint.find("axis") is not None else None
            )
            js = specs[name]
            damping = js.link_damping + (js.motor_viscous if isinstance(js, Rigid) else 0.0)
            armature = js.motor_inertia if isinstance(js, Rigid) else 0.0
            out.append(
                f'{pad}  <joint name="{name}" type="hinge" axis="{_fmt(axis)}" '
                f'damping="{damping!r}" armature="{armature!r}"/>'
            )
        elif kind != "fixed":
            raise NotImplementedError(f"mujoco_xml: joint {name} of type {kind}")
        for sub in children.get(child, []):
            out += body(sub, indent + 2)
        out.append(f"{pad}</body>")
        return out

    base = robot.spec.base_body
    lines = [
        f'<mujoco model="{robot.name}">',
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option gravity="{_fmt(robot.spec.gravity)}"><flag contact="disable"/></option>',
        "  <worldbody>",
    ]
    for joint in children.get(base, []):
        lines += body(joint, 4)
    rotor_inertia = 1e-6
    elastic = [layout.names[i] for i in layout.elastic]
    for name in elastic:
        js = specs[name]
        lines += [
            f'    <body name="rotor_{name}">',
            f'      <inertial pos="0 0 0" mass="{rotor_inertia!r}" '
            f'diaginertia="{_fmt([rotor_inertia] * 3)}"/>',
            f'      <joint name="rotor_{name}" type="hinge" axis="0 0 1" '
            f'damping="{js.motor_viscous!r}" armature="{js.motor_inertia - rotor_inertia!r}"/>',
            "    </body>",
        ]
    lines += ["  </worldbody>", "  <tendon>"]
    for name in elastic:
        js = specs[name]
        lines += [
            f'    <fixed name="spring_{name}" stiffness="{js.spring.stiffness!r}" '
            f'damping="{js.spring_damping!r}" springlength="0">',
            f'      <joint joint="rotor_{name}" coef="1"/>',
            f'      <joint joint="{name}" coef="-1"/>',
            "    </fixed>",
        ]
    lines += ["  </tendon>", "</mujoco>"]
    return "\n".join(lines)


@dataclasses.dataclass
class MujocoArm:
    """A MuJoCo model of the arm and where ej-drake's coordinates sit in it."""

    model: object
    link_dofs: np.ndarray  # robot-local joint i -> MuJoCo dof (and qpos) index
    rotor_dofs: np.ndarray  # elastic joint k -> the rotor's dof
    xml: str


def mujoco_arm(robot, layout) -> MujocoArm:
    import mujoco

    xml = mujoco_xml(robot, layout)
    model = mujoco.MjModel.from_xml_string(xml)

    def dof(name):
        j = model.joint(name)
        assert int(j.qposadr[0]) == int(j.dofadr[0])  # hinges only
        return int(j.dofadr[0])

    links = np.array([dof(n) for n in layout.names], int)
    rotors = np.array([dof(f"rotor_{layout.names[i]}") for i in layout.elastic], int)
    return MujocoArm(model, links, rotors, xml)


def _drake_terms(plant, ctx, q, v, theta, theta_dot):
    """Drake's M, bias C v - tau_g and passive forces (springs, spring damping,
    viscous friction, joint damping) in [q; theta] order, from the continuous plant
    (MultibodyPlant and MotorSide) with u = 0."""
    lay = plant.layout
    n, n_e = lay.n, lay.n_elastic
    plant.set_state(ctx, q, v, theta, theta_dot)
    mbp = plant.plant
    pc = mbp.GetMyContextFromRoot(ctx)
    vi = np.asarray(lay.v_start)
    M = np.zeros((n + n_e, n + n_e))
    M[:n, :n] = mbp.CalcMassMatrix(pc)[np.ix_(vi, vi)]
    M[n:, n:] = np.diag(plant.side_config.B)
    bias = np.zeros(n + n_e)
    bias[:n] = (mbp.CalcBiasTerm(pc) - mbp.CalcGravityGeneralizedForces(pc))[vi]
    sc = plant.motor_side.GetMyContextFromRoot(ctx)
    out = plant.motor_side.GetOutputPort("rates_and_force").Eval(sc)
    passive = np.zeros(n + n_e)
    damping = np.array([mbp.GetJointByName(name).default_damping() for name in lay.names])
    passive[:n] = np.asarray(out[2 * n_e :])[vi] - damping * v
    passive[n:] = plant.side_config.B * np.asarray(out[n_e : 2 * n_e])
    return M, bias, passive


def mujoco_model_check(robot, samples: int = 5, seed: int = 0) -> dict:
    """Max |difference| of the mass matrix, the bias forces (C v - tau_g) and the
    passive forces between the MuJoCo model and Drake's continuous plant at random
    states (q, v, theta, theta_dot), and of the gravity torque at v = 0."""
    import mujoco

    plant = make_elastic_plant(robot)
    lay = plant.layout
    arm = mujoco_arm(robot, lay)
    m = arm.model
    d = mujoco.MjData(m)
    ctx = plant.diagram.CreateDefaultContext()
    plant.input_port("motor_torque").FixValue(ctx, np.zeros(lay.n_measured))
    rng = np.random.default_rng(seed)
    order = np.concatenate([arm.link_dofs, arm.rotor_dofs])
    worst = dict(mass_matrix=0.0, bias=0.0, passive=0.0, gravity=0.0)
    scale = dict(mass_matrix=0.0, bias=0.0, passive=0.0, gravity=0.0)
    for k in range(samples):
        q = rng.uniform(-np.pi, np.pi, lay.n)
        v = rng.normal(0, 2, lay.n) if k else np.zeros(lay.n)
        theta = q[lay.elastic] + rng.normal(0, 0.02, lay.n_elastic)
        theta_dot = v[lay.elastic] + rng.normal(0, 0.5, lay.n_elastic)
        M, bias, passive = _drake_terms(plant, ctx, q, v, theta, theta_dot)
        d.qpos[arm.link_dofs], d.qvel[arm.link_dofs] = q, v
        d.qpos[arm.rotor_dofs], d.qvel[arm.rotor_dofs] = theta, theta_dot
        mujoco.mj_forward(m, d)
        Mm = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, Mm)
        got = dict(
            mass_matrix=(Mm[np.ix_(order, order)], M),
            bias=(np.array(d.qfrc_bias)[order], bias),
            passive=(np.array(d.qfrc_passive)[order], passive),
        )
        if k == 0:  # v = 0: the bias is the gravity torque the controller compensates
            got["gravity"] = got["bias"]
        for key, (a, b) in got.items():
            worst[key] = max(worst[key], float(np.abs(a - b).max()))
            scale[key] = max(scale[key], float(np.abs(b).max()))
    return dict(worst=worst, scale=scale)


def model_check_passes(check: dict, tol: float = 1e-9) -> bool:
    """Every difference below tol relative to the largest term it compares."""
    return all(check["worst"][k] <= tol * max(1.0, check["scale"][k]) for k in check["worst"])


class MujocoRun:
    """The scenario's closed loop in MuJoCo: the motor PD of ej_drake's MotorPd
    (ej_drake/controllers/baseline/) sampled every control period, held between,
    with the scenario's saturation:

        g = g(q_d(t_k)) (MuJoCo's qfrc_bias of the link model at q_d, v = 0),
        elastic: u = g + K_p (q_d + g / K - theta) + K_d (qd_d - theta_dot),
        rigid:   u = g + K_p (q_d - q) + K_d (qd_d - q_dot),
        u clipped at the torque limits,

    applied as qfrc_applied on the rotor (elastic) or link (rigid) dof, then
    ``mj_step`` period / dt times. q_d, qd_d at the control instants come from the
    scenario's own trajectory source (tabulated before the timed loop), the start
    state from its set_initial_conditions (static equilibrium)."""

    def __init__(self, loaded, robot_map, duration: float):
        built = build_scenario(loaded, duration=duration, robot_map=robot_map)
        self.robot = built.plant.robot
        self.layout = lay = built.plant.layout
        self.arm = mujoco_arm(self.robot, lay)
        sc = loaded.scenario
        self.period = sc.control_period
        self.steps = int(round(duration / self.period))
        n_m = lay.n_measured
        src = built.source
        sctx = src.CreateDefaultContext()
        table = []
        for k in range(self.steps + 1):
            sctx.SetTime(k * self.period)
            table.append(np.array(src.GetOutputPort("desired").Eval(sctx))[: 2 * n_m])
        self.desired = np.array(table)
        ctx = built.diagram.CreateDefaultContext()
        built.set_initial_conditions(ctx)
        state = np.array(
            built.plant.output_port("state").Eval(built.plant.diagram.GetMyContextFromRoot(ctx))
        )
        qi, vi, mi = built.plant.state_layout()
        n_e = lay.n_elastic
        self.x0 = (state[qi], state[vi], state[mi : mi + n_e], state[mi + n_e : mi + 2 * n_e])
        model = built.controller_model
        self.kp = model.check_gain("kp", sc.controller.kp)
        self.kd = model.check_gain("kd", sc.controller.kd)
        self.K = np.array(
            [self.robot.spec.joints[lay.names[i]].spring.stiffness for i in lay.elastic]
        )
        self.limits = lay.torque_limits()

    def run(self, integrator: str, dt: float):
        """(link positions at the control instants (steps + 1, n), CPU s, wall s)."""
        import mujoco

        m = copy.copy(self.arm.model)
        m.opt.timestep = dt
        m.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
        sub = int(round(self.period / dt))
        if not math.isclose(sub * dt, self.period):
            raise ValueError(f"dt {dt} does not divide the control period {self.period}")
        d, dg = mujoco.MjData(m), mujoco.MjData(m)
        lay, arm = self.layout, self.arm
        q0, v0, th0, thd0 = self.x0
        d.qpos[arm.link_dofs], d.qvel[arm.link_dofs] = q0, v0
        d.qpos[arm.rotor_dofs], d.qvel[arm.rotor_dofs] = th0, thd0
        mujoco.mj_forward(m, d)
        n_m = lay.n_measured
        meas = np.asarray(lay.measured)
        ie, ir = np.asarray(lay.elastic_in_measured), np.asarray(lay.rigid_in_measured)
        rg = np.asarray(lay.rigid)
        link_m, rot, link_r = arm.link_dofs[meas], arm.rotor_dofs, arm.link_dofs[rg]
        kp, kd, K, lim = self.kp, self.kd, self.K, self.limits
        g_full = np.zeros(m.nv)
        out = np.zeros((self.steps + 1, lay.n))

        def loop():
            for k in range(self.steps + 1):
                out[k] = d.qpos[arm.link_dofs]
                if k == self.steps:
                    break
                q_d, qd_d = self.desired[k, :n_m], self.desired[k, n_m:]
                dg.qpos[link_m] = q_d
                mujoco.mj_kinematics(m, dg)
                mujoco.mj_comPos(m, dg)
                mujoco.mj_rne(m, dg, 0, g_full)
                g = g_full[link_m]
                pos = d.qpos[link_m].copy()
                vel = d.qvel[link_m].copy()
                pos[ie], vel[ie] = d.qpos[rot], d.qvel[rot]
                target = q_d.copy()
                target[ie] += g[ie] / K
                u = np.clip(g + kp * (target - pos) + kd * (qd_d - vel), -lim, lim)
                d.qfrc_applied[rot] = u[ie]
                d.qfrc_applied[link_r] = u[ir]
                mujoco.mj_step(m, d, nstep=sub)

        _, cpu, wall = timed(loop)
        return out, cpu, wall


# -- measuring ------------------------------------------------------------------
@dataclasses.dataclass
class Row:
    """One printed row: a setting of one friction case and what it measured
    (``status`` "ok", or why there is no figure)."""

    case: str
    setting: Setting
    rtf_cpu: float = float("nan")
    rtf_wall: float = float("nan")
    ratio: float = float("nan")  # rtf_cpu / the baseline's, same run
    deviation: float = float("nan")
    status: str = "ok"


def mujoco_available() -> bool:
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return False
    return True


def measure_case(
    coulomb: bool,
    duration: float,
    settings: List[Setting],
    mj_settings: List[Setting],
    reference_accuracy: float = 1e-9,
    repeats: int = 1,
    mj_check: Optional[dict] = None,
):
    """(rows, reference error) of one friction case: the Drake settings, the
    not-available compiled rows and the MuJoCo settings (run only without Coulomb
    friction and when ``mj_check`` passed). Each figure is the median over
    ``repeats`` rounds, each round running every setting once in turn (Drake's and
    MuJoCo's interleaved: the machine's speed drifts by tens of percent over minutes,
    and a setting run back to back would carry its minute's speed); deviations come
    from the first round."""
    loaded, robot_map = load_case(coulomb)
    case = "coulomb" if coulomb else "no coulomb"
    q_ref, ref_err = reference(loaded, robot_map, duration, reference_accuracy)
    runners = [(s, lambda s=s: run_drake(loaded, robot_map, s, duration)) for s in settings]
    skipped = []
    if mj_settings:
        if not mujoco_available():
            skipped.append(
                Row(case, Setting("mujoco", "-"), status="not available (pip install .[bench])")
            )
        elif coulomb:
            status = "not run: Coulomb tanh not modelled in MuJoCo"
            skipped.append(Row(case, Setting("mujoco", "-"), status=status))
        elif mj_check is None or not model_check_passes(mj_check):
            skipped.append(Row(case, Setting("mujoco", "-"), status="model check failed"))
        else:
            mj = MujocoRun(loaded, robot_map, duration)
            runners += [(s, lambda s=s: mj.run(s.scheme, s.step)) for s in mj_settings]
    got = {id(s): [] for s, _ in runners}
    for _ in range(repeats):
        for s, run in runners:
            got[id(s)].append(run())
    rows = []
    for s, _ in runners:
        runs = got[id(s)]
        rows.append(
            Row(
                case,
                s,
                duration / float(np.median([c for _, c, _ in runs])),
                duration / float(np.median([w for _, _, w in runs])),
                deviation=deviation(runs[0][0], q_ref),
            )
        )
    rows += skipped
    base = [r for r in rows if (r.setting.mode, r.setting.label) == BASELINE]
    for r in rows:
        if base and r.status == "ok":
            r.ratio = r.rtf_cpu / base[0].rtf_cpu
    return rows, ref_err


def fastest_within(rows: List[Row], tol: float, mode: Optional[str] = None) -> Optional[Row]:
    """Among the measured rows (of ``mode``, or all) with deviation <= tol, the one
    with the highest CPU real-time factor (None if none)."""
    ok = [
        r
        for r in rows
        if r.status == "ok" and r.deviation <= tol and (mode is None or r.setting.mode == mode)
    ]
    return max(ok, key=lambda r: r.rtf_cpu) if ok else None


def table_lines(rows: List[Row]) -> List[str]:
    lines = [
        f"{'case':<10} {'mode':<14} {'setting':<22} {'rtf_cpu':>8} {'rtf_wall':>8} "
        f"{'x_base':>7} {'max_dev_rad':>11}"
    ]
    for r in rows:
        head = f"{r.case:<10} {r.setting.mode:<14} {r.setting.label:<22}"
        if r.status != "ok":
            lines.append(f"{head} {r.status}")
        else:
            lines.append(
                f"{head} {r.rtf_cpu:8.2f} {r.rtf_wall:8.2f} {r.ratio:7.2f} {r.deviation:11.2e}"
            )
    return lines


def compiled_lines(rows: List[Row]) -> List[str]:
    """The compiled plant's speed over the continuous plant at the same fixed RK3 step
    (the same ODE and scheme, the same numbers to rounding), measured in this run."""
    by = {(r.setting.mode, r.setting.label): r for r in rows if r.status == "ok"}
    lines = []
    for (mode, label), r in by.items():
        cont = by.get(("continuous", label))
        if mode == "compiled" and cont is not None:
            lines.append(
                f"  compiled {label} over continuous {label}: {r.rtf_cpu / cont.rtf_cpu:.2f}x "
                f"CPU (rtf {r.rtf_cpu:.2f} vs {cont.rtf_cpu:.2f}); deviations "
                f"{r.deviation:.2e} and {cont.deviation:.2e} rad"
            )
    return lines


def periods_lines(rows: List[Row]) -> List[str]:
    """Each ``M=`` row (several control periods per Drake update) over the same setting
    at one period per update, and whether their deviations are equal (the same run,
    bit for bit, tests/test_multi_period.py), measured in this run."""
    by = {(r.setting.mode, r.setting.label): r for r in rows if r.status == "ok"}
    lines = []
    for (mode, label), r in by.items():
        base, _, m = label.rpartition(" M=")
        one = by.get((mode, base)) if base else None
        if one is not None:
            same = "equal" if r.deviation == one.deviation else "DIFFERENT"
            lines.append(
                f"  {mode} {label} over M=1: {r.rtf_cpu / one.rtf_cpu:.2f}x CPU (rtf "
                f"{r.rtf_cpu:.2f} vs {one.rtf_cpu:.2f}); deviations {same} ({r.deviation:.2e})"
            )
    return lines


def batch_lines(rows: List[Row], mujoco_rows: List[Row], tolerances=TOLERANCES) -> List[str]:
    """Each compiled batch row's real-time factor per arm over one compiled arm alone
    under the same scheme and step and over the continuous run (RK3 at 1 ms); then,
    per tolerance, the fastest batch row and the fastest one-arm compiled row within
    it against MuJoCo's fastest setting within it (``mujoco_rows``: the case without
    Coulomb friction, the one MuJoCo models), all measured in this run."""
    by = {(r.setting.mode, r.setting.label): r for r in rows if r.status == "ok"}
    batches = [r for (m, _), r in by.items() if m == "compiled batch"]
    if not batches:
        return []
    cont = by.get(BASELINE)
    lines = []
    for b in batches:
        alone = by.get(("compiled", b.setting.label.split(" ", 1)[1]))
        lines.append(
            f"  compiled batch {b.setting.label}: {b.rtf_cpu:.2f}x real time per arm (CPU; "
            f"wall {b.rtf_wall:.2f}), dev {b.deviation:.2e} rad"
            + (f"; over one compiled arm alone {b.rtf_cpu / alone.rtf_cpu:.2f}x" if alone else "")
            + (f"; over continuous rk3 h=1ms {b.rtf_cpu / cont.rtf_cpu:.2f}x" if cont else "")
        )
    for tol in tolerances:
        mj = fastest_within(mujoco_rows, tol, "mujoco")
        verdicts = []
        for mode, name in (("compiled batch", "batch"), ("compiled", "one arm")):
            ours = fastest_within(rows, tol, mode)
            if ours is None:
                verdicts.append(f"{name}: no setting within it")
            elif mj is None:
                verdicts.append(f"{name} {ours.setting.label} {ours.rtf_cpu:.2f}, MuJoCo: none")
            else:
                ratio = ours.rtf_cpu / mj.rtf_cpu
                verdicts.append(
                    f"{name} {ours.setting.label} (rtf {ours.rtf_cpu:.2f}, dev "
                    f"{ours.deviation:.1e}) over MuJoCo's fastest ({mj.setting.label}, rtf "
                    f"{mj.rtf_cpu:.2f}, dev {mj.deviation:.1e}) {ratio:.2f}x: "
                    f"{'ahead' if ratio > 1 else 'behind'}"
                )
        lines.append(f"    within {tol:.0e} rad: " + "; ".join(verdicts))
    return lines


def paired_lines(
    rows: List[Row], run: Callable[[Setting], float], rounds: int = PAIRED_ROUNDS,
    tolerances=TOLERANCES, candidates: int = 3,
) -> List[str]:  # fmt: skip
    """The verdicts of :func:`batch_lines` measured again in pairs: per tolerance and
    per mode (batch, one arm), each of the ``candidates`` fastest rows within it by
    the table, run right after MuJoCo's fastest setting within it, ``rounds`` times
    (``run(setting)`` -> CPU s of one run); per candidate the median of the pairs'
    speed ratios and their range, and the verdict from the best candidate. The
    table's medians come from rounds of every setting, minutes apart, and this
    machine's speed swings up to 2x within minutes; a pair is seconds apart."""
    lines = []
    for tol in tolerances:
        mj = fastest_within(rows, tol, "mujoco")
        if mj is None:
            continue
        for mode, name in (("compiled batch", "batch"), ("compiled", "one arm")):
            within = [r for r in rows if r.setting.mode == mode and r.status == "ok"]
            within = [r for r in within if r.deviation <= tol]
            within.sort(key=lambda r: -r.rtf_cpu)
            best = None
            for ours in within[:candidates]:
                ratios = []
                for _ in range(rounds):
                    t_mj = run(mj.setting)
                    ratios.append(t_mj / run(ours.setting))
                r = float(np.median(ratios))
                best = r if best is None else max(best, r)
                lines.append(
                    f"    within {tol:.0e} rad, paired x{rounds}: {name} {ours.setting.label}"
                    f" over MuJoCo {mj.setting.label}: {r:.2f}x (range {min(ratios):.2f}-"
                    f"{max(ratios):.2f})"
                )
            if best is not None:
                verdict = "ahead" if best > 1 else "behind"
                lines.append(f"    within {tol:.0e} rad, {name}: {verdict} ({best:.2f}x)")
    return lines


def fastest_lines(rows: List[Row], tolerances=TOLERANCES) -> List[str]:
    lines = []
    modes = [m for m in MODES if any(r.setting.mode == m and r.status == "ok" for r in rows)]
    for tol in tolerances:
        best = fastest_within(rows, tol)
        text = (
            f"{best.setting.mode} {best.setting.label} rtf {best.rtf_cpu:.2f} "
            f"(dev {best.deviation:.1e})"
            if best
            else "none"
        )
        per = []
        for m in modes:
            b = fastest_within(rows, tol, m)
            per.append(f"{m}: {b.setting.label} {b.rtf_cpu:.2f}" if b else f"{m}: none")
        lines.append(f"  within {tol:.0e} rad: {text}  [{'; '.join(per)}]")
    return lines


def plot(cases: dict, path: Path, tolerances=TOLERANCES, floors: Optional[dict] = None) -> None:
    """Deviation (log x) against CPU real-time factor (log y), one panel per
    friction case ({case: rows}), one curve per mode and integrator family; the
    tolerances as dashed lines, the reference's own error ({case: rad}) dotted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(cases), figsize=(6.5 * len(cases), 6), squeeze=False)
    # Curves that coincide (MuJoCo's Euler and implicitfast, SAP) stay visible: open
    # markers of different sizes.
    style = {
        "continuous": dict(marker="o"),
        "discrete": dict(marker="s"),
        "compiled": dict(marker="*", markersize=10),
        "seuler": dict(marker="P", markersize=8),
        "implicitfast": dict(marker="^", markersize=11, fillstyle="none"),
        "euler": dict(marker="v", markersize=5),
        "rk4": dict(marker="D", markersize=5),
    }
    for ax, (case, rows) in zip(axes[0], cases.items()):
        families = {}
        for r in rows:
            if r.status != "ok":
                continue
            s = r.setting
            fam = s.label.split(" ")[0]
            if s.mode in ("continuous", "compiled") and s.scheme == "runge_kutta3":
                fam = "rk3 error-controlled" if s.accuracy > 0 else "rk3 fixed step"
            if s.hooks:
                fam = "sap h=1ms through the hooks (+hold)"
            families.setdefault((s.mode, fam), []).append(r)
        for (mode, fam), rs in families.items():
            x = [max(r.deviation, 1e-14) for r in rs]
            y = [r.rtf_cpu for r in rs]
            kw = style.get(fam.split(" ")[0], style.get(mode, dict(marker="x")))
            ax.plot(x, y, label=f"{mode}: {fam}", **kw)
            for r, xi, yi in zip(rs, x, y):
                tag = r.setting.label.split(" ", 1)[-1]
                ax.annotate(tag, (xi, yi), fontsize=6, xytext=(3, 3), textcoords="offset points")
        for tol in tolerances:
            ax.axvline(tol, color="grey", linestyle="--", linewidth=0.8)
        if floors and case in floors:
            ax.axvline(floors[case], color="black", linestyle=":", linewidth=1.0)
            ax.annotate(
                "reference's own error",
                (floors[case], 0.02),
                xycoords=("data", "axes fraction"),
                rotation=90,
                fontsize=7,
                xytext=(3, 0),
                textcoords="offset points",
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("max link-position deviation from the tight reference (rad)")
        ax.set_ylabel("real-time factor (simulated s / CPU s)")
        ax.set_title(f"centauro_arm_fast_pd, {case}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_csv(rows: List[Row], path: Path) -> None:
    """The rows as CSV (one line per row, the figures and the status)."""
    import csv

    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            ["case", "mode", "setting", "rtf_cpu", "rtf_wall", "x_base", "max_dev_rad", "status"]
        )
        for r in rows:
            figures = [r.rtf_cpu, r.rtf_wall, r.ratio, r.deviation]
            w.writerow([r.case, r.setting.mode, r.setting.label, *figures, r.status])


def check_lines(check: dict) -> List[str]:
    w, s = check["worst"], check["scale"]
    verdict = "passed" if model_check_passes(check) else "FAILED"
    return [
        "mujoco model check against Drake (max |difference| over random states; largest "
        "term beside): " + ", ".join(f"{k} {w[k]:.1e} ({s[k]:.1e})" for k in w) + f": {verdict}"
    ]


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg()) + " (1, 5, 15 min)"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=2.0, help="simulated s per run (T)")
    ap.add_argument("--repeats", type=int, default=5, help="rounds of every setting (medians)")
    ap.add_argument("--reference-accuracy", type=float, default=1e-9)
    ap.add_argument("--out", type=Path, default=Path("results/bench_precision"))
    ap.add_argument("--no-mujoco", action="store_true")
    ap.add_argument(
        "--paired", type=int, default=PAIRED_ROUNDS, help="pairs per MuJoCo verdict (0: none)"
    )
    args = ap.parse_args(argv)
    print(f"load average at start: {_load()}")
    T = args.duration
    loaded, _ = load_case(True)
    for s in (drake_settings()[0], drake_settings()[-1]):  # warm-up (numba caches)
        run_drake(loaded, None, s, 0.05)
    check = None
    mj = [] if args.no_mujoco else mujoco_settings()
    if mj and mujoco_available():
        robot, _ = scenario_robots(loaded, robot_map=lambda r: r.without_coulomb())
        check = mujoco_model_check(robot)
    cases, floors, lines = {}, {}, []
    for coulomb in (False, True):  # without first: its MuJoCo rows are the batch's yardstick
        rows, ref_err = measure_case(
            coulomb, T, drake_settings(), mj, args.reference_accuracy, args.repeats, check
        )
        case = rows[0].case
        cases[case], floors[case] = rows, ref_err
        lines.append(
            f"[{case}] reference: continuous RK3 error-controlled accuracy "
            f"{args.reference_accuracy:g}, its distance to accuracy "
            f"{args.reference_accuracy / 10:g}: {ref_err:.1e} rad"
        )
        lines += table_lines(rows)
        lines += compiled_lines(rows)
        lines += periods_lines(rows)
        mj_rows = [r for r in cases.get("no coulomb", []) if r.setting.mode == "mujoco"]
        lines.append(f"[{case}] compiled batch of {BATCH_K} on one core (MuJoCo: no coulomb):")
        lines += batch_lines(rows, mj_rows)
        if not coulomb and mj_rows and args.paired > 0:
            loaded_nc, map_nc = load_case(False)
            mjr = MujocoRun(loaded_nc, map_nc, T)

            def run_cpu(setting, loaded_nc=loaded_nc, map_nc=map_nc, mjr=mjr):
                if setting.mode == "mujoco":
                    return mjr.run(setting.scheme, setting.step)[1]
                return run_drake(loaded_nc, map_nc, setting, T)[1]

            lines += paired_lines(rows, run_cpu, args.paired)
        lines.append(f"[{case}] fastest setting within each tolerance (CPU real-time factor):")
        lines += fastest_lines(rows)
    png = args.out / "work_precision.png"
    plot(cases, png, floors=floors)
    write_csv([r for rows in cases.values() for r in rows], args.out / "work_precision.csv")
    print(
        f"scenario=centauro_arm_fast_pd duration={T:g}s control=1kHz repeats={args.repeats} "
        "(figures: medians; x_base = rtf_cpu over continuous rk3 h=1ms in the same run)"
    )
    if check is not None:
        for line in check_lines(check):
            print(line)
    for line in lines:
        print(line)
    print(f"figure: {png}; table: {args.out / 'work_precision.csv'}")
    print(f"load average at end: {_load()}")
    return cases


if __name__ == "__main__":
    main()
