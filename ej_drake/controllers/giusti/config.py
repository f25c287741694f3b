"""Scenario entries of Giusti's controllers and their gain rules.

The dataclasses are the scenario tags ``!IdPb`` (combined ID/PB, Giusti (18)),
``!FwdIdPb`` (fwd-ID/PB, (17) computed as (19)), ``!ClassicalId`` (classical
inverse dynamics, (8)) and ``!Pdfc`` (PD with friction feedforward, Sec. IV-D);
the controller system that runs them is :mod:`ej_drake.controllers.giusti`.
:func:`kg_gains` is the K_G triple-pole rule (Sec. III-D), :func:`check_hurwitz`
the gain condition (14).
"""

import dataclasses
from typing import List

import numpy as np

from ej_drake.errors import ScenarioError

LAWS = ("id", "idpb", "fwd_idpb", "pdfc")
MEASUREMENTS = ("motor", "link")
VIRTUAL_DERIVATIVES = ("block", "model", "estimate")


def kg_gains(k_g):
    """The K_G triple-pole rule (Giusti Sec. III-D): (s + K_G)^3 gives
    (K_CB1, K_CB2, K_CB3) = (K_G^3, 3 K_G^2, 3 K_G) (elementwise, rad/s)."""
    k = np.asarray(k_g, float)
    return k**3, 3.0 * k**2, 3.0 * k


def check_hurwitz(kcb1, kcb2, kcb3, names):
    """Raise ValueError unless every cb_j(x) = x^3 + K_CB3 x^2 + K_CB2 x + K_CB1 is
    Hurwitz (Giusti (14)); the message names the joint and the roots."""
    for j, name in enumerate(names):
        roots = np.roots([1.0, kcb3[j], kcb2[j], kcb1[j]])
        if not np.all(roots.real < 0):
            raise ScenarioError(
                f"with kcb2, kcb3: joint '{name}': x^3 + {kcb3[j]:g} x^2 + {kcb2[j]:g} x + "
                f"{kcb1[j]:g} is not Hurwitz; roots {np.array2string(roots, precision=4)}",
                key="kcb1",
                allowed="every root with Re < 0, Giusti (14)",
            )


@dataclasses.dataclass
class IdPb:
    """Scenario entry of Giusti's combined ID/PB controller (Giusti (18))."""

    # K_CB1 (1/s^3), one per measured joint (or one for all): x^0 coefficient of cb_j.
    kcb1: List[float] = dataclasses.field(default_factory=lambda: [8000.0])
    # K_CB2 (1/s^2): x^1 coefficient.
    kcb2: List[float] = dataclasses.field(default_factory=lambda: [1200.0])
    # K_CB3 (1/s): x^2 coefficient. Default: the K_G rule with K_G = 20 rad/s.
    kcb3: List[float] = dataclasses.field(default_factory=lambda: [60.0])
    # Lambda (diagonal, Nms/rad on r), > 0.
    lam: List[float] = dataclasses.field(default_factory=lambda: [40.0])
    # Virtual elastic joints of the rigid joints: stiffness K_v (Nm/rad), inertia J_v (kg m^2).
    virtual_stiffness: float = 100.0
    virtual_inertia: float = 1e-3
    # Online Lambda reduction (Giusti Fig. 6): from time lam_times[k] (s) on, Lambda is
    # scaled by lam_scales[k] (piecewise constant; empty = no schedule).
    lam_times: List[float] = dataclasses.field(default_factory=list)
    lam_scales: List[float] = dataclasses.field(default_factory=list)
    # "model": qdd, q3 from Giusti (15)-(16); "estimate": the derivative_estimate port.
    derivatives: str = "model"
    # Friction compensation f at "measured" theta_dot, "desired" velocity, or "none".
    friction: str = "desired"
    # With derivatives "estimate": where the rigid (virtual elastic) joints' rows of
    # qdd, q3 come from. "block": their own rows of the model with the virtual spring
    # torques and the estimated elastic rows (De Luca's partition, the default);
    # "model": the full Giusti (15)-(16) with the measured spring torques; "estimate":
    # the port's (see the module docstring).
    virtual_derivatives: str = "block"
    # Velocity fed back on the elastic joints (e_dot, and the velocity arguments of the
    # model terms): "motor" theta_dot (the default, Giusti Sec. IV-C) or "link" qd.
    # The kinematic Kalman filter reads the same side. e = q - q_d always.
    measurement: str = "motor"


@dataclasses.dataclass
class FwdIdPb(IdPb):
    """Scenario entry of the fwd-ID/PB controller (Giusti (17), computed as (19))."""


@dataclasses.dataclass
class ClassicalId(IdPb):
    """Scenario entry of classical inverse dynamics / feedback linearization (Giusti (8))."""

    # Fourth pole p (rad/s) of the error dynamics (s^3 + K_CB3 s^2 + K_CB2 s + K_CB1)(s + p).
    extra_pole: List[float] = dataclasses.field(default_factory=lambda: [100.0])


@dataclasses.dataclass
class Pdfc(IdPb):
    """Scenario entry of the PD with friction feedforward (Giusti Sec. IV-D)."""
