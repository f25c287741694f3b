"""Safety of both sides of the driver contract (docs/hardware.md): the safe law, the
watchdog, torque and torque-rate limits, joint position and velocity limits.

The safe law of an elastic arm (what DLR's and KUKA's torque-controlled drives do
on a fault before the brakes close): motor-side gravity compensation plus motor
damping,

    u = g(q_m) - D theta_dot      (elastic joints; rigid joints: u = g(q) - D q_dot)

with g from the nominal model of the robot (its file; a payload it does not know
sags the arm a little) and D per joint: 2 zeta sqrt(kappa(0) B) with zeta = 0.7 for
an elastic joint (the motor against its spring, the link held), 5 % of the torque
limit per rad/s for a rigid one. At rest in static equilibrium it applies exactly
the holding torque g(q), so the arm neither falls (zero torque would let the links
drop onto the springs and the end stops) nor jumps; any motion is damped out by the
motors. Then the stop: the side that tripped latches the safe law and accepts no
more commands until it is restarted (libfranka's reflex, which needs an explicit
error recovery). Zero torque is never applied to an elastic arm in gravity.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ej_drake.dynamics.api import inverse_dynamics

#: Damping ratio of the safe law's motor damping on an elastic joint.
SAFE_DAMPING_RATIO = 0.7
#: A rigid joint's safe damping: this fraction of its torque limit per rad/s.
RIGID_DAMPING_PER_LIMIT = 0.05


class SafeLaw:
    """u = g(q_m) - D * (motor velocity) on the measured joints (module docstring);
    ``model`` is a :class:`ej_drake.controllers.model.ControllerModel`."""

    def __init__(self, model):
        self.model = model
        lay = model.layout
        self.n_m, self.n_e = lay.n_measured, lay.n_elastic
        self.elastic_in_measured = np.asarray(lay.elastic_in_measured, int)
        limits = lay.torque_limits()
        d = np.array(
            [RIGID_DAMPING_PER_LIMIT * (lim if math.isfinite(lim) else 20.0) for lim in limits]
        )
        for k, (spring, b) in enumerate(zip(model.springs, model.motor_inertia)):
            d[self.elastic_in_measured[k]] = (
                2 * SAFE_DAMPING_RATIO * math.sqrt(float(spring.stiffness(0.0)) * float(b))
            )
        self.damping = d

    def gravity(self, q_m) -> np.ndarray:
        """g(q) on the measured joints (passive joints taken at 0), Nm."""
        q = self.model.full_q(np.asarray(q_m, float))
        zero = np.zeros(self.model.n)
        g = inverse_dynamics(self.model.tree, q, zero, zero, damping=False)
        return np.asarray(g)[np.asarray(self.model.layout.measured, int)]

    def __call__(self, x) -> np.ndarray:
        """The safe torque (n_m) at measured_state x."""
        n_m, n_e = self.n_m, self.n_e
        q_m = x[:n_m]
        velocity = np.array(x[n_m + n_e : 2 * n_m + n_e], float)  # link velocities
        velocity[self.elastic_in_measured] = x[2 * n_m + n_e :]  # motors where elastic
        return self.gravity(q_m) - self.damping * velocity


class Limits:
    """Torque, torque-rate, joint position and velocity limits of a robot (from its
    model file and robot YAML; a rate limit in Nm/s, inf = none)."""

    def __init__(self, mbp, layout, rate_limit: float = math.inf):
        cols = [int(layout.q_start[i]) for i in layout.measured]
        self.lower = mbp.GetPositionLowerLimits()[cols]
        self.upper = mbp.GetPositionUpperLimits()[cols]
        self.velocity = np.array(
            [
                np.inf
                if layout.specs[i].velocity_limit is None
                else float(layout.specs[i].velocity_limit)
                for i in layout.measured
            ]
        )
        self.torque = layout.torque_limits()
        self.rate = float(rate_limit)
        self.names = layout.measured_names()
        self.n_m, self.n_e = layout.n_measured, layout.n_elastic

    def clamp(self, u, previous, period: float):
        """u inside the torque limits and (given the previous command) the rate limit;
        returns (u, True if a limit bound). One compiled call (:func:`_clamp_nb`:
        numpy's minimum/maximum, NaN kept) on the period's path."""
        u = np.asarray(u, float)
        out = np.empty_like(u)
        rated = previous is not None and math.isfinite(self.rate)
        prev = previous if rated else u
        step = self.rate * period if rated else 0.0
        bound = _clamp_nb(u, np.asarray(prev, float), step, rated, self.torque, out)
        return out, bool(bound)

    def violation(self, x):
        """One line naming the first joint outside its position or velocity limit at
        measured_state x, or None."""
        n_m, n_e = self.n_m, self.n_e
        if _inside_nb(x, n_m, n_e, self.lower, self.upper, self.velocity):
            return None  # the usual case, once a period: one compiled test
        q, v = x[:n_m], x[n_m + n_e : 2 * n_m + n_e]
        for j in range(n_m):
            if not self.lower[j] <= q[j] <= self.upper[j]:
                return (
                    f"joint '{self.names[j]}' at {q[j]:.4g} rad is outside its position "
                    f"limits [{self.lower[j]:.4g}, {self.upper[j]:.4g}]"
                )
            if not abs(v[j]) <= self.velocity[j]:
                return (
                    f"joint '{self.names[j]}' at {v[j]:.4g} rad/s is over its velocity "
                    f"limit {self.velocity[j]:.4g}"
                )
        return None


class Watchdog:
    """Counts control periods without the awaited message; ``tripped`` after
    ``periods`` in a row (libfranka: 20)."""

    def __init__(self, periods: int):
        self.periods = int(periods)
        self.missed = 0
        self.trips = 0

    def fed(self) -> None:
        self.missed = 0

    def starve(self) -> bool:
        """One period missed; True when this one trips the watchdog."""
        self.missed += 1
        if self.missed == self.periods:
            self.trips += 1
            return True
        return False

    @property
    def tripped(self) -> bool:
        return self.missed >= self.periods


@njit(cache=True)
def _clamp_nb(u, prev, step, rated, torque, out):
    """out = clip(clip(u, prev - step, prev + step) if rated, -torque, torque) with
    numpy's np.minimum(np.maximum(.)) semantics (a NaN stays NaN); True if out != u
    anywhere (NaN counts as bound, as np.array_equal)."""
    bound = False
    for i in range(u.shape[0]):
        a = u[i]
        if rated:
            lo, hi = prev[i] - step, prev[i] + step
            if a < lo:
                a = lo
            if a > hi:
                a = hi
        if a < -torque[i]:
            a = -torque[i]
        if a > torque[i]:
            a = torque[i]
        out[i] = a
        if not (a == u[i]):
            bound = True
    return bound


@njit(cache=True)
def _inside_nb(x, n_m, n_e, lower, upper, velocity):
    """Every measured joint inside its position limits and under its velocity limit
    (a NaN is outside)."""
    for j in range(n_m):
        q, v = x[j], x[n_m + n_e + j]
        if not (lower[j] <= q and q <= upper[j] and abs(v) <= velocity[j]):
            return False
    return True
