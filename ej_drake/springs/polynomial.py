"""Linear, cubic and FSJ-like springs.

* :class:`LinearSpring`: psi(phi) = K phi (Giusti (1): tau_e = K (theta - q);
  Ott's flexible base).
* :class:`CubicSpring`: psi(phi) = k1 phi + k3 phi^3, a hardening spring.
* :class:`FsjSpring`: the FSJ-like progressive family (docs/models.md),
  psi(phi) = k0(sigma) phi + c3 phi^3 with c3 = 3.1e3 Nm/rad^3 (an estimate of
  Keppler Fig. 1c; the paper does not print the curves).

The sigma -> k0 map (our choice, geometric in sigma; the stiffness halves every
2.5 deg of the stiffness adjuster):

    k0(sigma) = K0_STIFF * (K0_SOFT / K0_STIFF) ** (sigma / SIGMA_MAX)
              = 800 * (1/16) ** (sigma / 10 deg)  Nm/rad,   0 <= sigma <= 10 deg

    sigma (deg)   0     2.5    5     7.5    10
    k0 (Nm/rad)   800   400    200   100    50

Keppler's experiments use sigma = 5 deg: k0 = 200 Nm/rad. The working range is
the same torque range for every setting, abs(tau_e) <= FSJ_MAX_TORQUE =
psi_softest(0.26 rad) = 50 * 0.26 + 3100 * 0.26^3 = 67.4856 Nm; the maximum
deflection is psi^-1(FSJ_MAX_TORQUE): 0.0822 rad at sigma = 0, 0.2047 rad at
5 deg, 0.26 rad at 10 deg.
"""

from __future__ import annotations

import math

import numpy as np

from .base import Spring, _check_factor
from .twins import compiled

__all__ = [
    "cubic_torque",
    "cubic_stiffness",
    "cubic_stiffness_derivative",
    "cubic_deflection",
    "cubic_torque_nb",
    "cubic_stiffness_nb",
    "cubic_stiffness_derivative_nb",
    "cubic_deflection_nb",
    "LinearSpring",
    "CubicSpring",
    "FsjSpring",
    "fsj_k0",
    "FSJ_C3",
    "FSJ_K0_STIFF",
    "FSJ_K0_SOFT",
    "FSJ_SIGMA_MAX",
    "FSJ_MAX_DEFLECTION_SOFTEST",
    "FSJ_MAX_TORQUE",
]

#: Cubic coefficient c3 of the FSJ-like family (Nm/rad^3), an estimate (docs/models.md).
FSJ_C3 = 3.1e3
#: k0 at sigma = 0, the stiffest setting (Nm/rad).
FSJ_K0_STIFF = 800.0
#: k0 at sigma = FSJ_SIGMA_MAX, the softest setting (Nm/rad).
FSJ_K0_SOFT = 50.0
#: Softest stiffness-adjuster setting sigma_max = 10 deg (rad); Keppler Fig. 1c.
FSJ_SIGMA_MAX = math.radians(10.0)
#: Maximum deflection at the softest setting (rad), an estimate (docs/models.md).
FSJ_MAX_DEFLECTION_SOFTEST = 0.26
#: Working torque range of every FSJ setting (Nm) = psi_softest(0.26 rad) = 67.4856 Nm.
FSJ_MAX_TORQUE = FSJ_K0_SOFT * 0.26 + FSJ_C3 * 0.26**3

# Tolerance on the sigma range check (rad), for settings typed in degrees.
_SIGMA_TOL = 1e-12


# --- the cubic spring psi = k1 phi + k3 phi^3, written once -------------------
# Generic functions (any scalar type) and their numba twins (the ``_nb`` names,
# ej_drake.springs.twins), called by CubicSpring and by every compiled kernel.


def cubic_torque(phi, k1, k3):
    """psi(phi) = k1 phi + k3 phi^3 (Nm), Keppler (3); evaluated as phi (k1 + k3 phi^2)."""
    return phi * (k1 + k3 * phi * phi)


def cubic_stiffness(phi, k1, k3):
    """kappa(phi) = dpsi/dphi = k1 + 3 k3 phi^2 (Nm/rad), Keppler (5)."""
    return k1 + 3.0 * k3 * phi * phi


def cubic_stiffness_derivative(phi, k1, k3):
    """dkappa/dphi = 6 k3 phi (Nm/rad^2)."""
    return 6.0 * k3 * phi


def cubic_deflection(tau, k1, k3):
    """phi = psi^-1(tau) (rad) for psi = k1 phi + k3 phi^3, one float tau (Nm).

    The real root of the depressed cubic in a cancellation-free closed form,
    phi = (2/a) sinh(asinh(x)/3) (k3 > 0) or phi = (2/a) sin(asin(x)/3) (k3 < 0),
    with a = sqrt(3 abs(k3) / k1) and x = 1.5 a tau / k1, polished by two Newton
    steps (the closed form is within a few ulp; two quadratically converging steps
    make the result independent of asinh/sinh rounding). k3 = 0: tau / k1. Returns
    nan where a softening spring (k3 < 0) has no inverse (abs(x) >= 1, abs(tau) at
    or beyond its peak torque (2/3) k1 / a). psi^-1 exists by Keppler (4).
    """
    if k3 == 0.0:
        return tau / k1
    a = np.sqrt(3.0 * abs(k3) / k1)
    x = (1.5 / k1) * a * tau
    if k3 > 0.0:
        phi = (2.0 / a) * np.sinh(np.arcsinh(x) / 3.0)
    else:
        if abs(x) >= 1.0:
            return np.nan
        phi = (2.0 / a) * np.sin(np.arcsin(x) / 3.0)
    for _ in range(2):
        r = phi * (k1 + k3 * phi * phi) - tau
        phi = phi - r / (k1 + 3.0 * k3 * phi * phi)
    return phi


cubic_torque_nb = compiled(cubic_torque)
cubic_stiffness_nb = compiled(cubic_stiffness)
cubic_stiffness_derivative_nb = compiled(cubic_stiffness_derivative)
cubic_deflection_nb = compiled(cubic_deflection)


def _const_like(phi, value: float):
    """value with the type/shape of phi (0 * phi + value keeps AutoDiffXd and arrays)."""
    return 0.0 * phi + value


class LinearSpring(Spring):
    """Linear spring psi(phi) = K phi (Nm), kappa = K (Nm/rad), U = K phi^2 / 2 (J).

    Satisfies Keppler Ass. 1 globally iff K > 0 (c = K in Keppler (4)).

    Args:
        stiffness: K (Nm/rad, N/m for prismatic joints), > 0.
        max_deflection: optional working range abs(phi) <= max_deflection (rad).
        max_torque: optional working range abs(tau_e) <= max_torque (Nm); give at
            most one of the two. Neither: the working range is unbounded (inf).
    """

    def __init__(self, stiffness: float, max_deflection=None, max_torque=None):
        stiffness = float(stiffness)
        if not (stiffness > 0 and math.isfinite(stiffness)):
            raise ValueError(
                f"LinearSpring: stiffness = {stiffness} Nm/rad must be finite and > 0 "
                f"(Keppler Assumption 1, kappa >= c > 0; fails at every deflection, "
                f"e.g. phi = 0 rad)"
            )
        self.k = stiffness
        self._set_working_range(max_deflection, max_torque, num_samples=3)
        self.min_stiffness = self.max_stiffness = stiffness

    @property
    def stiffness_constant(self) -> float:
        """K (Nm/rad): lets callers take a vectorized linear fast path."""
        return self.k

    def cubic_coefficients(self):
        return (self.k, 0.0)

    def torque(self, phi):
        return self.k * phi

    def stiffness(self, phi):
        return _const_like(phi, self.k)

    def stiffness_derivative(self, phi):
        return _const_like(phi, 0.0)

    def stiffness_second_derivative(self, phi):
        return _const_like(phi, 0.0)

    def potential(self, phi):
        return 0.5 * self.k * phi * phi

    def _deflection_float(self, tau):
        return np.asarray(tau, dtype=float) / self.k

    def scaled(self, factor: float) -> "LinearSpring":
        s = LinearSpring(self.k * _check_factor(factor))
        s.max_deflection = self.max_deflection
        s.max_torque = s.k * self.max_deflection if math.isfinite(self.max_deflection) else math.inf
        return s

    def __repr__(self):
        return f"LinearSpring(stiffness={self.k:g})"


class CubicSpring(Spring):
    """Hardening cubic spring psi(phi) = k1 phi + k3 phi^3.

    kappa = k1 + 3 k3 phi^2, dkappa/dphi = 6 k3 phi, d^2kappa/dphi^2 = 6 k3,
    U = k1 phi^2/2 + k3 phi^4/4 (U(0) = 0, dU/dphi = psi: Keppler (3)).

    Keppler Ass. 1 (kappa >= c > 0, Keppler (4)) is checked over the working
    range. With k1 > 0 and k3 >= 0 it holds on all of R (c = k1), as Keppler
    states it. A softening spring (k3 < 0) has kappa = 0 at
    phi* = sqrt(k1 / (3 abs(k3))): it is accepted only with a finite working range
    max_deflection < phi* (then c = kappa(max_deflection)); otherwise the
    constructor raises ValueError naming k3 and phi*. Its inverse is defined for
    abs(tau) < psi(phi*) = (2/3) k1 phi* only.

    psi, kappa, its derivative and the inverse psi^-1 are the module functions
    :func:`cubic_torque`, :func:`cubic_stiffness`, :func:`cubic_stiffness_derivative`
    and :func:`cubic_deflection` (closed form plus two Newton steps), the same
    source the compiled kernels call.

    Args:
        k1: linear coefficient (Nm/rad), > 0.
        k3: cubic coefficient (Nm/rad^3); < 0 needs max_deflection < phi*.
        max_deflection / max_torque: working range (at most one; default unbounded).
    """

    def __init__(self, k1: float, k3: float, max_deflection=None, max_torque=None):
        name = type(self).__name__
        k1, k3 = float(k1), float(k3)
        if not (k1 > 0 and math.isfinite(k1)):
            raise ValueError(
                f"{name}: k1 = {k1} Nm/rad must be finite and > 0 (Keppler Assumption 1: "
                f"kappa(0) = k1 is not > 0 at phi = 0 rad)"
            )
        if not math.isfinite(k3):
            raise ValueError(f"{name}: k3 = {k3} Nm/rad^3 must be finite")
        self.k1, self.k3 = k1, k3
        if k3 < 0:
            phi_star = math.sqrt(k1 / (3.0 * -k3))
            if max_torque is not None and max_torque >= (2.0 / 3.0) * k1 * phi_star:
                max_deflection, max_torque = phi_star, None  # reported as failing below
            if max_deflection is None or not max_deflection < phi_star:
                rng = (
                    "an unbounded working range"
                    if max_deflection is None
                    else f"the working range |phi| <= {float(max_deflection):.6g} rad"
                )
                raise ValueError(
                    f"{name}: k3 = {k3} Nm/rad^3 < 0 makes the potential non-convex on "
                    f"{rng}: kappa = k1 + 3 k3 phi^2 reaches 0 at phi = +/-{phi_star:.6g} "
                    f"rad (Keppler Assumption 1 needs kappa >= c > 0; keep max_deflection "
                    f"< {phi_star:.6g} rad or use k3 >= 0)"
                )
        self._set_working_range(max_deflection, max_torque, num_samples=3)
        # kappa is even and monotone in |phi|: exact extremes over the range.
        k_edge = (
            float(self.stiffness(self.max_deflection))
            if math.isfinite(self.max_deflection)
            else math.inf
        )
        self.min_stiffness, self.max_stiffness = (k1, k_edge) if k3 >= 0 else (k_edge, k1)

    def cubic_coefficients(self):
        return (self.k1, self.k3)

    def torque(self, phi):
        return cubic_torque(phi, self.k1, self.k3)

    def stiffness(self, phi):
        return cubic_stiffness(phi, self.k1, self.k3)

    def stiffness_derivative(self, phi):
        return cubic_stiffness_derivative(phi, self.k1, self.k3)

    def stiffness_second_derivative(self, phi):
        return _const_like(phi, 6.0 * self.k3)

    def potential(self, phi):
        p2 = phi * phi
        return p2 * (0.5 * self.k1 + 0.25 * self.k3 * p2)

    def _deflection_float(self, tau):
        """:func:`cubic_deflection` elementwise (its compiled twin, so the float
        inverse is the one the kernels use); ValueError beyond a softening
        spring's peak torque."""
        tau = np.asarray(tau, dtype=float)
        k1, k3 = self.k1, self.k3
        phi = np.empty(tau.shape)
        for idx, t in np.ndenumerate(tau):
            phi[idx] = cubic_deflection_nb(float(t), k1, k3)
        if k3 < 0 and np.any(np.isnan(phi) & ~np.isnan(tau)):
            a = math.sqrt(3.0 * abs(k3) / k1)
            raise ValueError(
                f"{type(self).__name__}.deflection: |tau| must be < {(2.0 / 3.0) * k1 / a:.6g} "
                f"Nm (the softening spring's peak torque at phi = {1.0 / a:.6g} rad)"
            )
        return phi

    def scaled(self, factor: float) -> "CubicSpring":
        f = _check_factor(factor)
        md = self.max_deflection if math.isfinite(self.max_deflection) else None
        return CubicSpring(f * self.k1, f * self.k3, max_deflection=md)

    def __repr__(self):
        return f"CubicSpring(k1={self.k1:g}, k3={self.k3:g})"


def fsj_k0(sigma: float) -> float:
    """Linear stiffness k0(sigma) (Nm/rad) of the FSJ-like family; see module docstring.

    k0 = 800 * (50/800) ** (sigma / (10 deg)): 800 Nm/rad at sigma = 0 (stiffest),
    200 Nm/rad at 5 deg (Keppler's experiments), 50 Nm/rad at 10 deg (softest).
    """
    _check_sigma(sigma)
    s = min(max(float(sigma), 0.0), FSJ_SIGMA_MAX)
    return FSJ_K0_STIFF * (FSJ_K0_SOFT / FSJ_K0_STIFF) ** (s / FSJ_SIGMA_MAX)


def _check_sigma(sigma) -> None:
    sigma = float(sigma)
    if not (-_SIGMA_TOL <= sigma <= FSJ_SIGMA_MAX + _SIGMA_TOL):
        raise ValueError(
            f"FsjSpring: sigma = {sigma:.6g} rad ({math.degrees(sigma):.4g} deg) is outside "
            f"the allowed range [0, {FSJ_SIGMA_MAX:.6g}] rad = [0, 10] deg "
            f"(stiffness-adjuster setting, 0 = stiffest)"
        )


class FsjSpring(CubicSpring):
    """FSJ-like progressive spring psi = k0(sigma) phi + c3 phi^3 (docs/models.md).

    Args:
        sigma: stiffness-adjuster setting (rad), 0 <= sigma <= 10 deg; 0 is the
            stiffest curve (Keppler Fig. 1c, outer curve), 10 deg the softest.
            Keppler's experiments: 5 deg (k0 = 200 Nm/rad).

    k0(sigma) is :func:`fsj_k0`, c3 = FSJ_C3 = 3.1e3 Nm/rad^3. Working range:
    abs(tau_e) <= FSJ_MAX_TORQUE = 67.49 Nm for every sigma, hence max_deflection =
    psi^-1(67.49 Nm) (0.26 rad at the softest setting). Keppler Ass. 1 holds
    globally with c = k0(sigma) >= 50 Nm/rad.
    """

    def __init__(self, sigma: float):
        _check_sigma(sigma)
        self.sigma = float(sigma)
        super().__init__(fsj_k0(sigma), FSJ_C3, max_torque=FSJ_MAX_TORQUE)

    @property
    def k0(self) -> float:
        """Linear stiffness k0(sigma) (Nm/rad)."""
        return self.k1

    @property
    def c3(self) -> float:
        """Cubic coefficient (Nm/rad^3)."""
        return self.k3

    def __repr__(self):
        return f"FsjSpring(sigma={self.sigma:g} rad = {math.degrees(self.sigma):g} deg)"
