"""Sensor noise on the measured state (a small system the builder inserts).

Zero-mean Gaussian white noise, sampled every ``period`` s (held in between),
is added to ``measured_state`` [q_m; theta; v_m; theta_dot]: ``position_std`` (rad)
on q_m and theta, ``velocity_std`` (rad/s) on v_m and theta_dot.

Sample k, held on [k T, (k+1) T), is a deterministic function of (``seed``, k),
drawn in blocks with numpy's PCG64 (:class:`NoiseSamples`): a run is reproducible
however it is advanced, and two seeds give independent realizations (sweeps over
``sensor_noise.seed``). The noise is a function of time, so it needs no state:
for runs of a known length (:data:`MAX_TABLE_SAMPLES` samples at most) the
samples are drawn once into a piecewise-constant ``BsplineTrajectory`` played by
Drake's C++ ``TrajectorySource``; longer or open-ended runs use
:class:`NoiseSource`, a Python system that draws the same samples on demand. Both
give the same values at every time (tested). Then a C++ MatrixGain (the stds) and
an Adder. (Drake's RandomSource holds its generator in abstract state and draws
in an unrestricted update, after which the Simulator re-collects every system's
witness functions: on the 7-DoF sawing run that costs several percent of the wall
time; benchmarks/bench_giusti.py.)

The sample changes 1e-6 periods before k T, so that a discrete event at k T
(whose time Drake computes in floating point) reads sample k.

.. pydrake_system::

    name: NoiseSource
    output_ports:
    - y0 (size channels, unit variance)
"""

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.primitives import Adder, MatrixGain

from ej_drake.scalars import float_classes, template_system

#: Samples drawn per block of the counter-based generator.
BLOCK = 1024


@dataclasses.dataclass
class SensorNoise:
    """Scenario entry of the measured-state noise."""

    # Std of position noise on q_m and theta (rad), >= 0.
    position_std: float = 1e-4
    # Std of velocity noise on v_m and theta_dot (rad/s), >= 0.
    velocity_std: float = 2e-3
    # Sampling period of the noise (s), > 0.
    period: float = 0.001
    # Seed of the noise realization (an integer >= 0); the same seed gives the same run.
    seed: int = 0


def check_noise(spec: SensorNoise) -> None:
    """Raise a ScenarioError keyed by the field unless every SensorNoise entry is
    valid (the scenario loader prefixes ``sensor_noise``)."""
    from ej_drake.errors import ScenarioError

    for name in ("position_std", "velocity_std"):
        x = getattr(spec, name)
        if not (isinstance(x, (int, float)) and math.isfinite(x) and x >= 0):
            raise ScenarioError(f"got {x!r}", key=name, allowed="finite and >= 0")
    if not (
        isinstance(spec.period, (int, float)) and math.isfinite(spec.period) and spec.period > 0
    ):
        raise ScenarioError(f"got {spec.period!r}", key="period", allowed="finite and > 0, in s")
    if isinstance(spec.seed, bool) or not isinstance(spec.seed, int) or spec.seed < 0:
        raise ScenarioError(f"got {spec.seed!r}", key="seed", allowed="an integer >= 0")


class NoiseSamples:
    """Unit Gaussian samples by index: sample k = block k // BLOCK of PCG64 seeded by
    (seed, block), row k % BLOCK. Keeps the last block (a pure function of its index,
    so sharing it between contexts is safe)."""

    def __init__(self, size: int, seed: int):
        self.size, self.seed = size, int(seed)
        self._block, self._rows = -1, None

    def __call__(self, k: int) -> np.ndarray:
        b, r = divmod(int(k), BLOCK)
        if b != self._block:
            rng = np.random.Generator(np.random.PCG64([self.seed, b]))
            self._rows = rng.standard_normal((BLOCK, self.size))
            self._block = b
        return self._rows[r]


#: The longest run (in samples) whose noise is pre-drawn into a C++ table (about
#: 216 bytes per sample of 22 channels); longer runs draw on demand in Python.
MAX_TABLE_SAMPLES = 2**19
#: Where sample k starts, in periods (see the module docstring).
_EARLY = 1e-6


def sample_index(t: float, period: float) -> int:
    """Index of the sample held at time t (s)."""
    return int(math.floor(t / period + _EARLY))


@template_system("NoiseSource_", __name__)
def NoiseSource_(T):
    class Impl(LeafSystem_[T]):
        """Unit-variance Gaussian samples, one per ``period``, held; a function of
        time (module docstring)."""

        def _construct(self, size, period, seed=0, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._size, self._period, self._seed = int(size), float(period), int(seed)
            self._samples = NoiseSamples(self._size, self._seed)
            self.DeclareVectorOutputPort(
                "y0",
                BasicVector_[T](self._size),
                self.CalcSample,
                prerequisites_of_calc={self.time_ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._size, other._period, other._seed, converter=converter)

        def CalcSample(self, context, output):
            t = context.get_time()
            t = t if isinstance(t, float) else t.value()
            output.SetFromVector(self._samples(sample_index(t, self._period)))

    return Impl


# The float class, made on first use (ej_drake.scalars).
__getattr__, __dir__ = float_classes(globals(), NoiseSource=NoiseSource_)


def noise_table_source(size: int, period: float, seed: int, horizon: float):
    """Drake's C++ TrajectorySource playing samples 0 .. ceil(horizon / period) of
    :class:`NoiseSource` (the same values at every time up to ``horizon`` s)."""
    from pydrake.math import BsplineBasis
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import BsplineTrajectory

    count = int(math.ceil(horizon / period)) + 2
    samples = NoiseSamples(size, seed)
    points = [samples(k).reshape(-1, 1).copy() for k in range(count)]
    knots = [(k - _EARLY) * period for k in range(count + 1)]
    return TrajectorySource(BsplineTrajectory(BsplineBasis(1, knots), points))


def make_noise_source(size: int, spec: "SensorNoise", horizon: float = math.inf):
    """The unit-noise source of ``spec`` for a run of ``horizon`` s: the C++ table
    when it has at most MAX_TABLE_SAMPLES samples, else :class:`NoiseSource`.
    Returns (system, horizon it covers in s)."""
    check_noise(spec)
    if math.isfinite(horizon) and horizon / spec.period <= MAX_TABLE_SAMPLES:
        return noise_table_source(size, spec.period, spec.seed, horizon), float(horizon)
    return NoiseSource_[None](size, spec.period, spec.seed), math.inf


def noise_stds(n_measured: int, n_elastic: int, spec: SensorNoise) -> np.ndarray:
    """The std of each entry of measured_state [q_m; theta; v_m; theta_dot]
    (2 (n_m + n_e)): ``position_std`` on the positions, ``velocity_std`` on the
    velocities."""
    npos = n_measured + n_elastic
    return np.concatenate([np.full(npos, spec.position_std), np.full(npos, spec.velocity_std)])


def add_sensor_noise(
    builder,
    measured_port,
    n_measured: int,
    n_elastic: int,
    spec: SensorNoise,
    name: str = "sensor_noise",
    horizon: float = math.inf,
):
    """Insert the noise after ``measured_port`` for a run of ``horizon`` s (inf: any
    length); returns (noisy output port, source, the horizon the source covers)."""
    size = 2 * (n_measured + n_elastic)
    stds = noise_stds(n_measured, n_elastic, spec)
    system, covered = make_noise_source(size, spec, horizon)
    source = builder.AddNamedSystem(f"{name}_source", system)
    gain = builder.AddNamedSystem(f"{name}_gain", MatrixGain(np.diag(stds)))
    adder = builder.AddNamedSystem(f"{name}_adder", Adder(2, size))
    builder.Connect(source.get_output_port(0), gain.get_input_port())
    builder.Connect(gain.get_output_port(), adder.get_input_port(0))
    builder.Connect(measured_port, adder.get_input_port(1))
    return adder.get_output_port(), source, covered
