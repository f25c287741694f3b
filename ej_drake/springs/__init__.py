"""Transmission springs tau_e = psi(phi), phi = theta - q (Keppler (1)-(5)).

One interface, :class:`Spring`: ``torque`` psi (Keppler (3)), ``stiffness``
kappa = dpsi/dphi (Keppler (5)), ``stiffness_derivative``,
``stiffness_second_derivative``, ``potential`` U (Keppler Ass. 1-2), ``deflection``
psi^-1, ``scaled``; attributes ``max_deflection`` (rad), ``max_torque`` (Nm),
``min_stiffness``/``max_stiffness`` (Nm/rad) over the working range. Scalars:
float, pydrake AutoDiffXd, numpy arrays elementwise. numpy + pydrake.autodiffutils only.

FSJ-like family (an estimate of Keppler Fig. 1c; docs/models.md):
psi = k0(sigma) phi + 3.1e3 phi^3 with the geometric map
k0(sigma) = 800 * (1/16)^(sigma / 10 deg) Nm/rad: 800 (0 deg),
400 (2.5), 200 (5, Keppler's setting), 100 (7.5), 50 Nm/rad (10 deg, softest).
Working range abs(tau_e) <= 67.49 Nm (= 0.26 rad at the softest setting).
"""

from .base import ScaledSpring, Spring
from .polynomial import (
    FSJ_C3,
    FSJ_K0_SOFT,
    FSJ_K0_STIFF,
    FSJ_MAX_DEFLECTION_SOFTEST,
    FSJ_MAX_TORQUE,
    FSJ_SIGMA_MAX,
    CubicSpring,
    FsjSpring,
    LinearSpring,
    fsj_k0,
)

__all__ = [
    "Spring",
    "ScaledSpring",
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
