"""External torques that a scenario names (its ``external_torque:`` key).

The plant's ``external_torque`` input (n, Nm, the robot's joint order: the
generalized force tau_ext of the link dynamics M qdd + C qd + g = tau_J + tau_ext)
gets one of:

* :class:`EndEffectorTorque` (``!EndEffectorTorque {...}``): a torque of
  ``magnitude`` Nm about the world ``axis`` on a frame of the robot, switched on
  at ``start`` through the critically damped filter 1/(s^2/w^2 + 2 zeta s/w + 1)
  (the step response of :func:`ej_drake.trajectories.filters.second_order_step_response`),
  mapped to the joints by J_w^T axis, J_w the frame's angular-velocity Jacobian at
  the controller model's default configuration (constant: exact for a planar arm
  whose joints all turn about ``axis``, as in Ott et al. Sec. IV, Figs. 8-9).
* :class:`RandomSmoothTorque` (``!RandomSmoothTorque {...}``): a seeded smooth
  random torque on every joint: a C^2 cubic spline through knots every
  ``knot_spacing`` s with values uniform in +-``amplitude``, zero at both ends
  (Ott's passivity test).
* :class:`TorqueSteps` (``!TorqueSteps {steps: [{time: ..., torque: [...]}]}``):
  piecewise-constant torques, each step's from its time on, zero before the first.
* :class:`SineTorque` (``!SineTorque {amplitude: [...], frequency: [...], phase:
  [...]}``): sums of sines, a_k sin(w_k t + phi_k) with component k acting on joint
  k mod n (k sines per joint for k n components); its rate is known, so a
  controller with the audit-only input ``external_torque_known`` (Keppler's
  ``known_external_torque``) is given [tau_ext; tau_ext_dot] (Keppler's passivity
  run, the energy audit's excitation).

:func:`add_external_torque` wires the entry's source into a built scenario (the
builder calls it); :func:`external_torque_function` gives the same tau_ext(t) as
a Python function, for analyses of the run. Times in s, torques in Nm.
"""

# No ``from __future__ import annotations``: pydrake's YAML loader reads the
# dataclass field types.

import dataclasses
import math
from typing import Callable, List, Union

import numpy as np

__all__ = [
    "EndEffectorTorque",
    "ExternalTorqueSpec",
    "RandomSmoothTorque",
    "SineTorque",
    "TorqueStep",
    "TorqueSteps",
    "add_external_torque",
    "check_external_torque",
    "check_known_torque",
    "end_effector_map",
    "external_torque_function",
]


@dataclasses.dataclass
class EndEffectorTorque:
    """A filtered step of torque about a world axis on a frame (module docstring)."""

    #: Nm, the final torque.
    magnitude: float = 5.0
    #: s, when the step starts.
    start: float = 0.0
    #: The robot frame it acts on (e.g. ``ee``).
    frame: str = ""
    #: World axis of the torque (normalized when used).
    axis: List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 1.0])
    #: The step filter's natural frequency (rad/s) and damping ratio.
    natural_frequency: float = 1.0
    damping_ratio: float = 1.0


@dataclasses.dataclass
class RandomSmoothTorque:
    """A seeded smooth random torque on every joint (module docstring)."""

    seed: int = 0
    #: s between the spline's knots.
    knot_spacing: float = 0.2
    #: Nm per joint (the robot's joint order); empty: 1 Nm on every joint.
    amplitude: List[float] = dataclasses.field(default_factory=list)
    #: s, the spline's span from t = 0 (zero at both ends and after it);
    #: 0 = the scenario's duration.
    duration: float = 0.0


@dataclasses.dataclass
class TorqueStep:
    """From ``time`` (s) on, ``torque`` (n Nm, robot order)."""

    time: float = 0.0
    torque: List[float] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class TorqueSteps:
    """Piecewise-constant torques (module docstring): ``steps`` in increasing time,
    e.g. ``!TorqueSteps {steps: [{time: 0.5, torque: [0, 2, 0, 0]}]}``; zero
    before the first."""

    steps: List[TorqueStep] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class SineTorque:
    """Sums of sines on the joints (module docstring): component k is
    ``amplitude[k]`` sin(``frequency[k]`` t + ``phase[k]``) on joint k mod n; the
    component count is a multiple of the robot's joint count n."""

    #: Nm per component.
    amplitude: List[float] = dataclasses.field(default_factory=list)
    #: rad/s per component.
    frequency: List[float] = dataclasses.field(default_factory=list)
    #: rad per component; empty: 0 for every one.
    phase: List[float] = dataclasses.field(default_factory=list)

    def arrays(self):
        """(amplitude, frequency, phase) as float arrays of the component count."""
        a = np.asarray(self.amplitude, float)
        w = np.asarray(self.frequency, float)
        p = np.asarray(self.phase, float) if self.phase else np.zeros(len(a))
        return a, w, p

    def joint_sum(self, n: int) -> np.ndarray:
        """The (n, components) 0/1 matrix summing the components onto the n joints;
        ValueError when the component count is not a multiple of n."""
        m = len(self.amplitude)
        if m == 0 or m % n:
            raise ValueError(f"amplitude: {m} components for a robot with {n} joints")
        return np.hstack([np.eye(n)] * (m // n))

    def evaluator(self, n: int) -> Callable[[float, int], np.ndarray]:
        """f(t, order) = tau_ext (order 0), its rate (1) or its second derivative (2) at
        t (n, Nm), for a robot of n joints (the sums and arrays made once)."""
        a, w, p = self.arrays()
        S = self.joint_sum(n)

        def f(t: float, order: int = 0) -> np.ndarray:
            x = w * t + p
            terms = (a * np.sin(x), a * w * np.cos(x), -a * w * w * np.sin(x))[order]
            return S @ terms

        return f

    def torque(self, t: float, n: int, order: int = 0) -> np.ndarray:
        """:meth:`evaluator`'s value at one t (builds it: for one-off reads)."""
        return self.evaluator(n)(t, order)


ExternalTorqueSpec = Union[EndEffectorTorque, RandomSmoothTorque, TorqueSteps, SineTorque]


def check_external_torque(spec, where) -> None:
    """Check an ``external_torque`` entry of the scenario file ``where`` (what can
    be checked without the robot): a ScenarioError names the dotted key."""
    if spec is None:
        return
    from ej_drake.errors import ScenarioError

    def need(ok, key, message):
        if not ok:
            raise ScenarioError(message, file=where, key=f"external_torque.{key}")

    def finite(x):
        return isinstance(x, (int, float)) and math.isfinite(x)

    if isinstance(spec, EndEffectorTorque):
        need(finite(spec.magnitude), "magnitude", f"must be finite, got {spec.magnitude}")
        need(finite(spec.start) and spec.start >= 0, "start", f"must be >= 0 s, got {spec.start}")
        need(bool(spec.frame), "frame", "name the robot frame the torque acts on (e.g. ee)")
        ax = np.asarray(spec.axis, float)
        need(
            ax.shape == (3,) and np.all(np.isfinite(ax)) and np.linalg.norm(ax) > 0,
            "axis",
            f"must be 3 finite numbers, not all 0, got {spec.axis}",
        )
        for key in ("natural_frequency", "damping_ratio"):
            v = getattr(spec, key)
            need(finite(v) and v > 0, key, f"must be finite and > 0, got {v}")
    elif isinstance(spec, RandomSmoothTorque):
        need(
            finite(spec.knot_spacing) and spec.knot_spacing > 0,
            "knot_spacing",
            f"must be finite and > 0 s, got {spec.knot_spacing}",
        )
        need(
            all(finite(a) and a >= 0 for a in spec.amplitude),
            "amplitude",
            f"must be finite and >= 0 Nm, got {spec.amplitude}",
        )
        need(
            finite(spec.duration) and spec.duration >= 0,
            "duration",
            f"must be >= 0 s, got {spec.duration}",
        )
    elif isinstance(spec, SineTorque):
        m = len(spec.amplitude)
        need(m > 0, "amplitude", "give at least one component (Nm)")
        for key in ("amplitude", "frequency", "phase"):
            v = getattr(spec, key)
            need(all(finite(x) for x in v), key, f"must be finite numbers, got {v}")
        need(
            len(spec.frequency) == m,
            "frequency",
            f"one per amplitude ({m}), got {len(spec.frequency)}",
        )
        need(
            len(spec.phase) in (0, m),
            "phase",
            f"one per amplitude ({m}) or none, got {len(spec.phase)}",
        )
    elif isinstance(spec, TorqueSteps):
        t = np.asarray([st.time for st in spec.steps], float)
        need(len(t) > 0, "steps", "give at least one step {time: ..., torque: [...]}")
        need(bool(np.all(np.isfinite(t))), "steps", "every time must be finite")
        need(bool(np.all(np.diff(t) > 0)), "steps", f"times must increase, got {list(t)}")
        widths = {len(st.torque) for st in spec.steps}
        need(len(widths) == 1, "steps", "every step's torque must have the same length")
        need(
            all(finite(v) for st in spec.steps for v in st.torque),
            "steps",
            "torques must be finite numbers",
        )


def check_known_torque(loaded, controller) -> None:
    """Refuse (ScenarioError, one line) a controller with the audit-only input
    ``external_torque_known`` in a scenario without an external torque: nothing
    would give it [tau_ext; tau_ext_dot] (another kind than !SineTorque is refused
    by :func:`add_external_torque`)."""
    if loaded.scenario.external_torque is None and controller.HasInputPort("external_torque_known"):
        from ej_drake.errors import ScenarioError

        raise ScenarioError(
            "is missing; the controller reads external_torque_known ([tau_ext; "
            "tau_ext_dot]): give one whose rate is known, !SineTorque",
            file=loaded.path or loaded.name,
            key="external_torque",
        )


def end_effector_map(spec: EndEffectorTorque, model) -> np.ndarray:
    """J_w^T axis (n, robot order) of the ControllerModel ``model``'s frame
    ``spec.frame`` at the plant's default configuration; ValueError naming the
    frames when there is none of that name."""
    from pydrake.multibody.tree import JacobianWrtVariable

    plant = model.plant
    if not plant.HasFrameNamed(spec.frame):
        from pydrake.multibody.tree import FrameIndex

        names = [plant.get_frame(FrameIndex(i)).name() for i in range(plant.num_frames())]
        raise ValueError(f"the robot has no frame '{spec.frame}' (its frames: {', '.join(names)})")
    ctx = plant.CreateDefaultContext()
    frame = plant.GetFrameByName(spec.frame)
    world = plant.world_frame()
    J = plant.CalcJacobianSpatialVelocity(
        ctx, JacobianWrtVariable.kV, frame, np.zeros(3), world, world
    )
    axis = np.asarray(spec.axis, float)
    axis = axis / np.linalg.norm(axis)
    return (axis @ J[:3])[np.asarray(model.layout.v_start, int)]


def _random_spline(spec: RandomSmoothTorque, n: int, duration: float):
    from pydrake.trajectories import PiecewisePolynomial

    rng = np.random.default_rng(spec.seed)
    span = spec.duration if spec.duration > 0 else duration
    times = np.arange(0.0, span + 1e-12, spec.knot_spacing)
    if spec.amplitude:
        if len(spec.amplitude) != n:
            raise ValueError(f"amplitude: {len(spec.amplitude)} values for a robot with {n} joints")
        amp = np.asarray(spec.amplitude, float)
    else:
        amp = np.ones(n)
    values = amp[:, None] * rng.uniform(-1.0, 1.0, (n, len(times)))
    values[:, 0] = values[:, -1] = 0.0
    return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        times, values, np.zeros(n), np.zeros(n)
    )


def _steps(spec: TorqueSteps, n: int):
    from pydrake.trajectories import PiecewisePolynomial

    rows = np.asarray([st.torque for st in spec.steps], float)
    if rows.shape[1] != n:
        raise ValueError(f"steps: torques of {rows.shape[1]} values for a robot with {n} joints")
    t = np.asarray([st.time for st in spec.steps], float)
    breaks = np.concatenate([[min(0.0, t[0]) - 1.0], t, [t[-1] + 1.0]])
    values = np.concatenate([np.zeros((1, n)), rows, rows[-1:]]).T
    return PiecewisePolynomial.ZeroOrderHold(breaks, values)


def external_torque_function(spec, model, duration: float) -> Callable[[float], np.ndarray]:
    """tau_ext(t) (n, Nm, robot order) of an entry, the same the source of
    :func:`add_external_torque` outputs (``model``: the ControllerModel, for the
    joint count and an end effector's Jacobian; ``duration``: the scenario's)."""
    n = model.layout.n
    if isinstance(spec, EndEffectorTorque):
        from ej_drake.trajectories.filters import second_order_step_response

        tau_map = end_effector_map(spec, model)
        w, z = spec.natural_frequency, spec.damping_ratio

        def ee(t):
            h = float(second_order_step_response(t - spec.start, w, z)[0])
            return spec.magnitude * h * tau_map

        return ee
    if isinstance(spec, SineTorque):
        return spec.evaluator(n)  # f(t) is its value (order 0)
    pp = (
        _random_spline(spec, n, duration)
        if isinstance(spec, RandomSmoothTorque)
        else _steps(spec, n)
    )

    def f(t):  # held at the end values outside the span, as TrajectorySource
        return pp.value(min(max(t, pp.start_time()), pp.end_time())).ravel()

    return f


def add_external_torque(builder, built, spec, model, duration: float, prefix: str = ""):
    """Add the entry's source to ``builder`` and connect it to the plant's
    ``external_torque`` input of the BuiltScenario ``built`` (``prefix``: the names
    of one copy of a batch, :mod:`ej_drake.scenario.batch`); returns the output
    port of tau_ext (n). A controller with an ``external_torque_known`` input gets
    [tau_ext; tau_ext_dot] of a :class:`SineTorque` (ValueError for another kind:
    its rate is not known)."""
    from pydrake.systems.primitives import MatrixGain, TrajectorySource

    from ej_drake.trajectories.filters import FilteredStepSource

    plant_in = built.plant.input_port("external_torque")
    n = model.layout.n
    known = built.controller is not None and built.controller.HasInputPort("external_torque_known")
    if known and not isinstance(spec, SineTorque):
        raise ValueError(
            f"the controller reads external_torque_known ([tau_ext; tau_ext_dot]), which "
            f"!{type(spec).__name__} does not give: use !SineTorque"
        )
    if isinstance(spec, SineTorque):
        from pydrake.systems.primitives import Multiplexer, Sine

        a, w, p = spec.arrays()
        S = spec.joint_sum(n)
        sine = builder.AddNamedSystem(f"{prefix}external_torque_sines", Sine(a, w, p))
        total = builder.AddNamedSystem(f"{prefix}external_torque", MatrixGain(S))
        builder.Connect(sine.get_output_port(0), total.get_input_port())
        builder.Connect(total.get_output_port(), plant_in)
        if known:
            rate = builder.AddNamedSystem(f"{prefix}external_torque_rate", MatrixGain(S))
            builder.Connect(sine.get_output_port(1), rate.get_input_port())
            mux = builder.AddNamedSystem(f"{prefix}external_torque_known", Multiplexer([n, n]))
            builder.Connect(total.get_output_port(), mux.get_input_port(0))
            builder.Connect(rate.get_output_port(), mux.get_input_port(1))
            builder.Connect(
                mux.get_output_port(0), built.controller.GetInputPort("external_torque_known")
            )
        return total.get_output_port()
    if isinstance(spec, EndEffectorTorque):
        src = builder.AddNamedSystem(
            f"{prefix}external_torque_step",
            FilteredStepSource(
                [0.0],
                [float(spec.magnitude)],
                float(spec.start),
                natural_frequency=float(spec.natural_frequency),
                damping_ratio=float(spec.damping_ratio),
            ),
        )
        D = np.zeros((n, src.get_output_port().size()))
        D[:, 0] = end_effector_map(spec, model)
        gain = builder.AddNamedSystem(f"{prefix}external_torque_map", MatrixGain(D))
        builder.Connect(src.get_output_port(), gain.get_input_port())
        builder.Connect(gain.get_output_port(), plant_in)
        return gain.get_output_port()
    if isinstance(spec, RandomSmoothTorque):
        pp = _random_spline(spec, n, duration)
    else:
        pp = _steps(spec, n)
    src = builder.AddNamedSystem(f"{prefix}external_torque", TrajectorySource(pp))
    builder.Connect(src.get_output_port(), plant_in)
    return src.get_output_port()
