"""The spring interface: tau_e = psi(phi), phi = theta - q (Keppler (1)-(5)).

Every spring is a scalar map psi: R -> R (one per joint; Keppler's psi is
diagonal for the DLR Hand Arm System, one FSJ per joint). Methods accept a float,
a pydrake ``AutoDiffXd`` or a numpy array (float or object dtype, elementwise).

Keppler's assumptions, in scalar form:

* Assumption 1: the potential U(phi) is C^3, strongly convex and positive
  definite (U(phi) = 0 only at phi = 0).
* Assumption 2 / Keppler (3): psi(phi) = dU/dphi.
* Keppler (4): kappa(phi) = dpsi/dphi >= c > 0 for all phi, so psi is a global
  diffeomorphism and psi^-1 exists.
* Keppler (5): the local stiffness kappa(phi) = d^2U/dphi^2 = dpsi/dphi.

Units: phi in rad, torques in Nm, kappa in Nm/rad, dkappa/dphi in Nm/rad^2,
d^2kappa/dphi^2 in Nm/rad^3, U in J (= Nm rad).
"""

from __future__ import annotations

import abc
import math

import numpy as np
from pydrake.autodiffutils import AutoDiffXd

__all__ = ["Spring", "ScaledSpring"]

# Relative tolerance of the float inverse psi^-1 (a few ulp).
_REL_TOL = 4e-16


def _is_autodiff(x) -> bool:
    return isinstance(x, AutoDiffXd)


class Spring(abc.ABC):
    """A transmission spring tau_e = psi(phi) satisfying Keppler Assumptions 1-2.

    Subclasses implement :meth:`torque`, :meth:`stiffness`,
    :meth:`stiffness_derivative`, :meth:`stiffness_second_derivative` and
    :meth:`potential` in generic arithmetic (so they work on float, AutoDiffXd
    and numpy arrays), and set the working range in ``__init__`` through
    :meth:`_set_working_range`. :meth:`deflection` is provided here (safeguarded
    Newton in float plus one Newton step in the caller's scalar type); subclasses
    with a closed-form inverse override :meth:`_deflection_float`.

    Attributes:
        max_deflection: working range abs(phi) <= max_deflection (rad).
        max_torque: working range abs(tau_e) <= max_torque (Nm); max_torque =
            psi(max_deflection) for the (odd) springs here.
        min_stiffness: min of kappa(phi) over the working range (Nm/rad); the
            constant c of Keppler (4) restricted to that range.
        max_stiffness: max of kappa(phi) over the working range (Nm/rad).
    """

    max_deflection: float = math.inf
    max_torque: float = math.inf
    min_stiffness: float = 0.0
    max_stiffness: float = math.inf

    def cubic_coefficients(self):
        """(k1, k3) if psi(phi) = k1 phi + k3 phi^3 exactly, else None.

        Lets the plant take a compiled float path for polynomial springs.
        """
        return None

    # --- the model (generic scalar arithmetic) -------------------------------
    @abc.abstractmethod
    def torque(self, phi):
        """Spring torque psi(phi) (Nm) for deflection phi = theta - q (rad); Keppler (3)."""

    @abc.abstractmethod
    def stiffness(self, phi):
        """Local stiffness kappa(phi) = dpsi/dphi (Nm/rad); Keppler (5)."""

    @abc.abstractmethod
    def stiffness_derivative(self, phi):
        """dkappa/dphi (Nm/rad^2), needed by Keppler's controller (d/dt of kappa)."""

    @abc.abstractmethod
    def stiffness_second_derivative(self, phi):
        """d^2kappa/dphi^2 (Nm/rad^3); Keppler Assumption 1 asks U in C^3 (this is U'''')."""

    @abc.abstractmethod
    def potential(self, phi):
        """Elastic potential U(phi) (J) with U(0) = 0 and dU/dphi = psi; Keppler Ass. 1-2."""

    # --- inverse -------------------------------------------------------------
    def deflection(self, tau):
        """Deflection phi = psi^-1(tau) (rad) for spring torque tau (Nm).

        Exists globally by Keppler (4) (psi is a strictly increasing global
        diffeomorphism). Accurate to a few ulp relative over the whole torque
        range (also outside the working range). For ``AutoDiffXd`` input the
        value is solved in float and one Newton step is taken in AutoDiffXd
        arithmetic, so d phi / d tau = 1 / kappa(phi) exactly (inverse function
        theorem). Arrays are handled elementwise.
        """
        if _is_autodiff(tau):
            phi0 = float(self._deflection_float(np.array(tau.value(), dtype=float)))
            return phi0 + (tau - float(self.torque(phi0))) / float(self.stiffness(phi0))
        if isinstance(tau, np.ndarray):
            if tau.dtype == object:
                out = np.empty(tau.shape, dtype=object)
                for idx, v in np.ndenumerate(tau):
                    out[idx] = self.deflection(v)
                return out
            return self._deflection_float(np.asarray(tau, dtype=float))
        return float(self._deflection_float(np.array(float(tau))))

    def _deflection_float(self, tau: np.ndarray) -> np.ndarray:
        """Float inverse, elementwise: safeguarded Newton (bisection fallback)."""
        tau = np.asarray(tau, dtype=float)
        out = np.empty(tau.shape)
        for idx, t in np.ndenumerate(tau):
            out[idx] = self._invert_scalar(float(t))
        return out

    def _invert_scalar(self, tau: float) -> float:
        if tau == 0.0:
            return 0.0
        if not math.isfinite(tau):
            raise ValueError(f"{type(self).__name__}.deflection: torque {tau} is not finite")
        # Bracket [lo, hi] with psi(lo) <= tau <= psi(hi) (psi increasing, psi(0) = 0).
        step = self.max_deflection if math.isfinite(self.max_deflection) else 1.0
        if tau > 0:
            lo, hi = 0.0, step
            while float(self.torque(hi)) < tau:
                lo, hi = hi, 2.0 * hi
        else:
            lo, hi = -step, 0.0
            while float(self.torque(lo)) > tau:
                lo, hi = 2.0 * lo, lo
        x = tau / float(self.stiffness(0.0))
        if not lo <= x <= hi:
            x = 0.5 * (lo + hi)
        for _ in range(200):
            r = float(self.torque(x)) - tau
            if r == 0.0:
                return x
            if r > 0:
                hi = x
            else:
                lo = x
            k = float(self.stiffness(x))
            xn = x - r / k
            if not lo < xn < hi:
                xn = 0.5 * (lo + hi)
            if abs(xn - x) <= _REL_TOL * abs(xn) or hi - lo <= _REL_TOL * max(abs(lo), abs(hi)):
                return xn
            x = xn
        return x

    # --- working range and Assumption 1 --------------------------------------
    def _set_working_range(self, max_deflection=None, max_torque=None, num_samples=2001):
        """Set the working range from a deflection or a torque bound and check Ass. 1.

        Exactly one of ``max_deflection`` (rad) / ``max_torque`` (Nm) may be given
        (neither: unbounded). Sets ``min_stiffness``/``max_stiffness`` from a
        dense sample of kappa over the range (subclasses may set them exactly
        afterwards) and raises ValueError if kappa <= 0 anywhere on the samples.
        """
        name = type(self).__name__
        if max_deflection is not None and max_torque is not None:
            raise ValueError(f"{name}: give max_deflection or max_torque, not both")
        if max_deflection is not None:
            if not max_deflection > 0:
                raise ValueError(f"{name}: max_deflection = {max_deflection} rad must be > 0")
            self.max_deflection = float(max_deflection)
            self.max_torque = (
                float(self.torque(self.max_deflection))
                if math.isfinite(max_deflection)
                else math.inf
            )
        elif max_torque is not None:
            if not max_torque > 0:
                raise ValueError(f"{name}: max_torque = {max_torque} Nm must be > 0")
            self.max_torque = float(max_torque)
            self.max_deflection = (
                float(self.deflection(self.max_torque)) if math.isfinite(max_torque) else math.inf
            )
        else:
            self.max_deflection = math.inf
            self.max_torque = math.inf
        if math.isfinite(self.max_deflection):
            grid = np.linspace(-self.max_deflection, self.max_deflection, num_samples)
            k = np.asarray(self.stiffness(grid), dtype=float) * np.ones_like(grid)
            i = int(np.argmin(k))
            if not k[i] > 0:
                raise ValueError(
                    f"{name}: Keppler Assumption 1 fails: kappa({grid[i]:.6g} rad) = "
                    f"{k[i]:.6g} Nm/rad is not > 0 (potential not strongly convex)"
                )
            self.min_stiffness = float(k[i])
            self.max_stiffness = float(np.max(k))

    def check_assumption_1(self, num_samples: int = 2001) -> float:
        """Check kappa >= c > 0 on a dense grid of the working range; return c (Nm/rad).

        Raises ValueError naming the deflection where kappa <= 0 (Keppler Ass. 1, (4)).
        """
        d = self.max_deflection if math.isfinite(self.max_deflection) else 1.0
        grid = np.linspace(-d, d, num_samples)
        k = np.asarray(self.stiffness(grid), dtype=float) * np.ones_like(grid)
        i = int(np.argmin(k))
        if not k[i] > 0:
            raise ValueError(
                f"{type(self).__name__}: Keppler Assumption 1 fails: kappa({grid[i]:.6g} rad)"
                f" = {k[i]:.6g} Nm/rad is not > 0"
            )
        return float(k[i])

    # --- scaling ---------------------------------------------------------------
    def scaled(self, factor: float) -> "Spring":
        """A spring with torque factor * psi(phi) (same deflection range).

        Used for Keppler's rigid limit (stiffness -> infinity, Keppler Sec. IV:
        the controller tends to PD+): factor = 10, 100, 1000. kappa, its
        derivatives, U and max_torque scale by factor; psi^-1(tau) =
        psi_base^-1(tau / factor).
        """
        return ScaledSpring(self, factor)

    def working_range_grid(self, num: int = 201) -> np.ndarray:
        """Deflections (rad) evenly covering [-max_deflection, max_deflection]."""
        if not math.isfinite(self.max_deflection):
            raise ValueError(f"{type(self).__name__}: the working range is unbounded")
        return np.linspace(-self.max_deflection, self.max_deflection, num)


def _check_factor(factor) -> float:
    factor = float(factor)
    if not (factor > 0 and math.isfinite(factor)):
        raise ValueError(f"scaled: factor = {factor} must be finite and > 0 (Keppler Ass. 1)")
    return factor


class ScaledSpring(Spring):
    """psi(phi) = factor * psi_base(phi); see :meth:`Spring.scaled`."""

    def __init__(self, base: Spring, factor: float):
        self.base = base
        self.factor = _check_factor(factor)
        self.max_deflection = base.max_deflection
        self.max_torque = self.factor * base.max_torque
        self.min_stiffness = self.factor * base.min_stiffness
        self.max_stiffness = self.factor * base.max_stiffness

    def torque(self, phi):
        return self.factor * self.base.torque(phi)

    def stiffness(self, phi):
        return self.factor * self.base.stiffness(phi)

    def stiffness_derivative(self, phi):
        return self.factor * self.base.stiffness_derivative(phi)

    def stiffness_second_derivative(self, phi):
        return self.factor * self.base.stiffness_second_derivative(phi)

    def potential(self, phi):
        return self.factor * self.base.potential(phi)

    def _deflection_float(self, tau):
        return self.base._deflection_float(np.asarray(tau, dtype=float) / self.factor)

    def scaled(self, factor: float) -> Spring:
        return ScaledSpring(self.base, self.factor * _check_factor(factor))

    def cubic_coefficients(self):
        c = self.base.cubic_coefficients()
        return None if c is None else (self.factor * c[0], self.factor * c[1])

    def __repr__(self):
        return f"ScaledSpring({self.base!r}, factor={self.factor:g})"
