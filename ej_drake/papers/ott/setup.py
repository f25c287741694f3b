"""What the Ott experiment (:mod:`ej_drake.papers.ott.experiment`) and its figures
(:mod:`ej_drake.papers.ott.figures`) share: the paper's Sec. IV constants and
the run record :class:`OttRun`. Both modules import this one; it imports neither."""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["EE_TORQUE", "K_DR", "PAPER_STIFFNESS_DEFLECTION", "OttRun"]

#: Ott Sec. IV: end-effector torque of the stiffness test (Nm) and K_{d,r} (Nm/rad).
EE_TORQUE = 5.0
#: Ott Sec. IV: the 5 Nm torque turns the end effector by 0.1 rad (the claim's target).
PAPER_STIFFNESS_DEFLECTION = 0.1
K_DR = 50.0


@dataclasses.dataclass
class OttRun:
    """One simulated run with the task-space quantities of Ott's figures.

    t (N,); q, v (N, n) robot coordinates (base first); f0 (N, 3) set point;
    e (N, 3) true task error f(x_b, theta) - f_0 (m, m, rad); x_b (N, m);
    x_bar (N, m) the controller's estimate; tau_ext (N, n) applied external
    torque (zeros if none).
    """

    name: str
    built: object
    log: object
    f0: np.ndarray
    e: np.ndarray
    x_b: np.ndarray
    x_bar: np.ndarray
    tau_ext: np.ndarray

    @property
    def t(self) -> np.ndarray:
        return self.log.t

    @property
    def e_t(self) -> np.ndarray:
        """Translational error sqrt(e_x^2 + e_z^2) (m)."""
        return np.hypot(self.e[:, 0], self.e[:, 1])

    @property
    def e_r(self) -> np.ndarray:
        """Orientation error (rad)."""
        return self.e[:, 2]
