"""Robot description: a multibody model file plus an elasticity spec.

A robot is described by one YAML file (``models/<name>/robot.yaml``) loaded into
:class:`RobotSpec` with pydrake's typed YAML loader. It names the URDF/SDF model
(relative to the YAML file, or a ``package://ej_drake_models/...`` URL) and says,
for every non-welded joint of the model, whether it is

* ``!Elastic``: driven by a motor through a spring (series-elastic joint). The
  motor side (rotor inertia B, motor friction) is simulated by ej-drake, the
  spring torque tau_e = psi(theta - q) acts on the link (Giusti (1), Keppler (1)).
* ``!Rigid``: actuated directly; the reflected rotor inertia is added to the
  link-side mass matrix (a Drake ``JointActuator`` with that rotor inertia).
* ``!PassiveElastic``: unactuated and unmeasured, a spring and a damper to its
  parent (the flexible base of Ott (1)).

All quantities are on the link side of the gearbox, SI units, radians.
"""

import dataclasses
from typing import Dict, List, Optional, Union

from ej_drake.springs import CubicSpring, FsjSpring, LinearSpring, Spring


@dataclasses.dataclass
class Linear:
    """Linear spring tau_e = stiffness * phi."""

    # Spring stiffness K (Nm/rad for revolute, N/m for prismatic joints); > 0.
    stiffness: float = 0.0


@dataclasses.dataclass
class Fsj:
    """FSJ-like progressive spring tau_e = k0(sigma) phi + c3 phi^3 (docs/models.md).

    ``sigma`` is the stiffness-adjuster setting (rad): sigma = 0 is the stiffest
    curve, larger sigma is softer (Keppler Fig. 1c ordering). The map
    sigma -> k0 and its range are documented in :mod:`ej_drake.springs`.
    """

    # Stiffness-adjuster setting sigma (rad).
    sigma: float = 0.0872664625997165  # 5 deg, Keppler's experiments


@dataclasses.dataclass
class Cubic:
    """General cubic spring tau_e = linear * phi + cubic * phi^3 on a working range.

    Keppler's Assumption 1 needs kappa = linear + 3 cubic phi^2 >= c > 0 over
    the working range; a softening spring (cubic < 0) fails beyond some phi.
    """

    # Linear coefficient k1 (Nm/rad).
    linear: float = 0.0
    # Cubic coefficient k3 (Nm/rad^3).
    cubic: float = 0.0
    # Working range |phi| <= max_deflection (rad).
    max_deflection: float = 0.3


@dataclasses.dataclass
class Scaled:
    """A base spring with its torque scaled: psi(phi) = factor * psi_base(phi).

    kappa, its derivatives, U and the working torque range scale by ``factor``
    (the deflection range is the base spring's); see ``Spring.scaled``. Used for
    Keppler's rigid limit (IV-D, stiffness x10, x100, x1000), normally through
    the scenario's ``spring_scale`` rather than written in a robot file.
    """

    # The unscaled spring.
    base: Union[Linear, Fsj, Cubic] = dataclasses.field(default_factory=Linear)
    # Torque (and stiffness) factor; finite and > 0.
    factor: float = 1.0


SpringSpec = Union[Linear, Fsj, Cubic, Scaled]


@dataclasses.dataclass
class Elastic:
    """A motor driving the link through a spring."""

    # Transmission spring psi(phi), phi = theta - q.
    spring: SpringSpec = dataclasses.field(default_factory=Linear)
    # Reflected rotor inertia B (kg m^2, link side); > 0.
    motor_inertia: float = 0.0
    # Motor-side viscous friction (Nms/rad).
    motor_viscous: float = 0.0
    # Motor-side Coulomb friction (Nm); the plant smooths sign() with tanh.
    motor_coulomb: float = 0.0
    # Link-side viscous damping D (Nms/rad); set as the MultibodyPlant joint damping.
    link_damping: float = 0.0
    # Damping in parallel with the spring (Nms/rad), on the deflection rate
    # theta_dot - q_dot: the transmitted (torque-sensor) torque is
    # tau_e = psi(phi) + spring_damping * phi_dot. >= 0. Plant only: the papers'
    # controller models (Giusti (1), Keppler (1)) have no such term.
    spring_damping: float = 0.0
    # Motor torque limit |u| (Nm); None = unlimited.
    torque_limit: Optional[float] = None
    # Motor velocity limit |theta_dot| (rad/s); informative (reported, not enforced).
    velocity_limit: Optional[float] = None


@dataclasses.dataclass
class Rigid:
    """A directly actuated joint (motor rigidly geared to the link)."""

    # Reflected rotor inertia (kg m^2, link side); >= 0, added to M(q).
    motor_inertia: float = 0.0
    # Viscous friction (Nms/rad) acting on the joint.
    motor_viscous: float = 0.0
    # Coulomb friction (Nm) acting on the joint, smoothed with tanh.
    motor_coulomb: float = 0.0
    # Link-side viscous damping (Nms/rad); set as the MultibodyPlant joint damping.
    link_damping: float = 0.0
    # Motor torque limit (Nm); None = unlimited.
    torque_limit: Optional[float] = None
    # Velocity limit (rad/s); informative.
    velocity_limit: Optional[float] = None


@dataclasses.dataclass
class PassiveElastic:
    """An unactuated, unmeasured joint held by a spring and damper (flexible base)."""

    # Spring to the parent (rest position 0).
    spring: SpringSpec = dataclasses.field(default_factory=Linear)
    # Viscous damping (Nms/rad) of the joint.
    damping: float = 0.0


JointSpec = Union[Elastic, Rigid, PassiveElastic]


@dataclasses.dataclass
class RobotSpec:
    """A robot: model file + elasticity spec (one entry per non-welded joint)."""

    # One-line description shown by `ej-drake list`.
    description: str = ""
    # URDF/SDF file, relative to the robot YAML, or a package:// URL: package
    # ej_drake_models (the shipped models), a package named in ``packages``, or one
    # on ROS_PACKAGE_PATH (resolved with Drake's PackageMap, as the model's meshes).
    model: str = ""
    # Packages for package:// URLs (name -> folder, relative to the robot YAML).
    packages: Dict[str, str] = dataclasses.field(default_factory=dict)
    # Name of the body welded to the world (None: the model welds itself, or is
    # welded already, e.g. by a <joint type="fixed"> to "world").
    base_body: Optional[str] = None
    # Gravity vector in the world frame (m/s^2).
    gravity: List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, -9.81])
    # Velocity scale (rad/s) of the smooth Coulomb friction tanh(v / scale).
    coulomb_velocity_scale: float = 0.01
    # Per-joint elasticity, keyed by the joint's name in the model.
    joints: Dict[str, JointSpec] = dataclasses.field(default_factory=dict)
    # Default configuration (joint name -> position, rad); others are 0.
    default_positions: Dict[str, float] = dataclasses.field(default_factory=dict)
    # Factor on the mass and rotational inertia of every link of the model file
    # (each link's whole spatial inertia; centres of mass unchanged; rotor inertias
    # not included); finite and > 0, 1 = the file's values. A scenario sets it on
    # the controller's model only through ``controller_mass_scale`` (model error).
    mass_scale: float = 1.0


def make_spring(spec) -> Spring:
    """The spring for a spec dataclass: ``Linear(stiffness)`` -> :class:`LinearSpring`
    (unbounded working range), ``Fsj(sigma)`` -> :class:`FsjSpring`,
    ``Cubic(linear, cubic, max_deflection)`` -> :class:`CubicSpring` (k1 = linear,
    k3 = cubic; Assumption 1 checked over abs(phi) <= max_deflection),
    ``Scaled(base, factor)`` -> ``make_spring(base).scaled(factor)``
    (:class:`ScaledSpring`).

    A ``Spring`` instance is returned unchanged. Raises ValueError (naming the
    parameter) when the spec violates Keppler Assumption 1 or its range, and
    TypeError for any other object.
    """
    if isinstance(spec, Spring):
        return spec
    if isinstance(spec, Linear):
        return LinearSpring(spec.stiffness)
    if isinstance(spec, Fsj):
        return FsjSpring(spec.sigma)
    if isinstance(spec, Cubic):
        return CubicSpring(spec.linear, spec.cubic, max_deflection=spec.max_deflection)
    if isinstance(spec, Scaled):
        return make_spring(spec.base).scaled(spec.factor)
    raise TypeError(
        f"make_spring: expected a Linear, Fsj, Cubic or Scaled spec (this module), got "
        f"{type(spec).__name__}"
    )
