"""What a controller knows about its robot: the model, never the simulator.

:class:`ControllerModel` is built from a robot description (possibly a different
one than the simulated plant's, to study model mismatch). It holds a float
MultibodyPlant of the robot alone (for kinematics and Jacobians), the joint
layout, the springs, motor inertias and the friction model, and the dynamics
core's kinematic tree, from which every controller takes M, C, g and their time
derivatives.

:class:`MeasuredState` splits the port contract's ``measured_state`` vector
[q_m; theta; v_m; theta_dot] and ``desired`` [q_d; qd_d; qdd_d; q3_d; q4_d].
"""

from __future__ import annotations

import dataclasses
from typing import List, Union

import numpy as np

from ej_drake.dynamics import KinematicTree, build_tree
from ej_drake.robot import JointLayout, Robot, load_robot, make_multibody_plant
from ej_drake.robot.spec import make_spring


@dataclasses.dataclass
class ControllerModel:
    """The controller's model of the robot (see module docstring)."""

    robot: Robot
    plant: object  # finalized float MultibodyPlant (robot only)
    layout: JointLayout
    tree: KinematicTree
    springs: list  # one Spring per elastic joint (layout.elastic order)
    motor_inertia: np.ndarray  # B (n_e,), kg m^2
    motor_viscous: np.ndarray  # (n_m,) Nms/rad, measured order
    motor_coulomb: np.ndarray  # (n_m,) Nm, measured order
    coulomb_velocity_scale: float
    # Damping in parallel with each spring (n_e,), Nms/rad (Elastic.spring_damping).
    # The shipped controllers follow their papers' models, which have none; they
    # leave it out (a known model mismatch when the robot file sets it).
    spring_damping: np.ndarray = None

    @staticmethod
    def from_robot(robot: Union[Robot, str]) -> "ControllerModel":
        if not isinstance(robot, Robot):
            robot = load_robot(robot)
        plant = make_multibody_plant(robot)
        layout = JointLayout.from_plant(plant, robot)
        specs = layout.specs
        return ControllerModel(
            robot=robot,
            plant=plant,
            layout=layout,
            tree=build_tree(plant),
            springs=[make_spring(specs[i].spring) for i in layout.elastic],
            motor_inertia=np.array([specs[i].motor_inertia for i in layout.elastic], float),
            motor_viscous=np.array([specs[i].motor_viscous for i in layout.measured], float),
            motor_coulomb=np.array([specs[i].motor_coulomb for i in layout.measured], float),
            coulomb_velocity_scale=robot.spec.coulomb_velocity_scale,
            spring_damping=np.array([specs[i].spring_damping for i in layout.elastic], float),
        )

    def deflections(self, tau_e):
        """psi^-1(tau_e) per elastic joint (n_e,), any scalar type; vectorized for
        linear springs on floats (the controllers' hot path)."""
        K = self._linear_stiffness()
        if K is not None and tau_e.dtype == float:
            return tau_e / K
        return np.array([s.deflection(t) for s, t in zip(self.springs, tau_e)], dtype=tau_e.dtype)

    def _linear_stiffness(self):
        if not hasattr(self, "_K_cache"):
            ok = all(hasattr(s, "stiffness_constant") for s in self.springs)
            self._K_cache = (
                np.array([s.stiffness_constant for s in self.springs], float) if ok else None
            )
        return self._K_cache

    @property
    def n(self) -> int:
        """Number of robot joints (incl. passive ones)."""
        return self.layout.n

    @property
    def n_measured(self) -> int:
        return self.layout.n_measured

    @property
    def n_elastic(self) -> int:
        return self.layout.n_elastic

    @property
    def measured_state_size(self) -> int:
        return 2 * (self.layout.n_measured + self.layout.n_elastic)

    def full_q(self, q_measured, passive_value=0.0):
        """Robot q (n) from measured q (n_m); unmeasured passive joints at
        ``passive_value`` (nominal 0). Keeps the scalar type of q_measured."""
        lay = self.layout
        if lay.n == lay.n_measured:
            return q_measured
        q = np.full(lay.n, passive_value, dtype=q_measured.dtype) + 0 * q_measured[0]
        q[lay.measured] = q_measured
        return q

    def split_measured(self, x):
        """(q_m, theta, v_m, theta_dot) from measured_state."""
        n_m, n_e = self.layout.n_measured, self.layout.n_elastic
        return (
            x[:n_m],
            x[n_m : n_m + n_e],
            x[n_m + n_e : 2 * n_m + n_e],
            x[2 * n_m + n_e :],
        )

    def split_desired(self, d) -> List[np.ndarray]:
        """[q_d, qd_d, qdd_d, q3_d, q4_d] (each n_m) from desired."""
        n_m = self.layout.n_measured
        return [d[k * n_m : (k + 1) * n_m] for k in range(5)]

    def check_gain(
        self,
        name: str,
        value,
        size: int = None,
        low: float = None,
        strict: bool = False,
        unit: str = "",
    ) -> np.ndarray:
        """A per-joint gain vector: length n_m (or ``size``; one value is repeated),
        finite, and >= ``low`` (> ``low`` with ``strict``) if given. Raises a
        ScenarioError keyed by ``name`` (the loader prefixes ``controller``)."""
        from ej_drake.errors import ScenarioError

        size = self.layout.n_measured if size is None else size
        unit = f", in {unit}" if unit else ""
        try:
            arr = np.atleast_1d(np.asarray(value, float))
        except (TypeError, ValueError):
            raise ScenarioError(f"got {value!r}", key=name, allowed="numbers") from None
        if arr.size == 1 and size > 1:
            arr = np.full(size, float(arr[0]))
        if arr.shape != (size,):
            raise ScenarioError(
                f"gain '{name}' has {arr.size} entries; robot '{self.robot.name}' needs {size}",
                key=name,
                allowed=f"one per joint: {', '.join(self.layout.measured_names())}"
                if size == self.layout.n_measured
                else f"{size} entries",
            )
        bound = "" if low is None else f" and {'>' if strict else '>='} {low:g}"
        if not np.all(np.isfinite(arr)):
            raise ScenarioError(
                f"gain '{name}' has non-finite entries: {arr.tolist()}",
                key=name,
                allowed=f"finite{bound}{unit}",
            )
        if low is not None and not np.all(arr > low if strict else arr >= low):
            raise ScenarioError(
                f"gain '{name}' is {arr.tolist()}", key=name, allowed=f"finite{bound}{unit}"
            )
        return arr
