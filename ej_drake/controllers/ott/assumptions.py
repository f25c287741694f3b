"""Ott Assumptions 1 and 2, checked over sampled configurations.

In the K_b-norm of Ott Sec. II-A (||v||_K = (v^T K_b v)^(1/2), and for a
symmetric m x m matrix A the induced ||A||_K = ||R^-T A R^-1||_2 with
K_b = R^T R; the paper prints R^-T A R, which does not give the stated
abs(v^T A v) <= ||A||_K ||v||_K^2; we use the form that does):

* Assumption 1: alpha_g = sup_q ||H_g(q)||_K < 1,  H_g = d^2 V_g / dx_b^2.
* Assumption 2: alpha_c = sup_q ||H_c(q)||_K < 1 - alpha_g,
  H_c = d^2 V_c / dx_b^2 = d(J_b^T K_d e)/dx_b.

Together they make T (8) a contraction in the K-norm (dT/dx_b = K_b^-1 (H_c - H_g),
so its Lipschitz constant is at most alpha_g + alpha_c < 1), hence the unique
fixed point x_b-bar(theta) and the convergence of Ott (9).

The sup over Q^p = R^{m+n} (revolute joints) is estimated by sampling: every
revolute coordinate (base and arm) uniform in [-pi, pi), prismatic ones within
their position limits, and set points f_0 = f(q') of independent random
configurations q' (the reachable workspace). Sampling gives a lower estimate of
the true sup; the report also gives the sampled Lipschitz constant of T itself,
``contraction`` = sup ||R (K_b^-1 (H_c - H_g)) R^-1||_2 <= alpha_g + alpha_c.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient
from pydrake.multibody.tree import PrismaticJoint

__all__ = [
    "AssumptionError",
    "AssumptionReport",
    "check_assumptions",
    "contraction_at",
    "hessians",
]


class AssumptionError(ValueError):
    """Ott Assumptions 1-2 fail: the contraction of T (8) cannot be guaranteed.

    ``report`` is the :class:`AssumptionReport` that failed (None if not given),
    so a caller that catches the refusal can still read alpha_g, alpha_c and the
    contraction constant (robustness sweeps report them)."""

    def __init__(self, message: str, report=None):
        super().__init__(message)
        self.report = report


@dataclasses.dataclass
class AssumptionReport:
    """Sampled Ott Assumption 1-2 numbers (all in the K_b-norm, dimensionless)."""

    alpha_g: float  # sampled sup ||H_g||_K (Assumption 1 needs < 1)
    alpha_c: float  # sampled sup ||H_c||_K (Assumption 2 needs < 1 - alpha_g)
    contraction: float  # sampled sup of the K-norm of dT/dx_b (<= alpha_g + alpha_c)
    samples: int
    worst_q_g: np.ndarray  # configuration (n) where ||H_g||_K was largest
    worst_q_c: np.ndarray  # configuration (n) where ||H_c||_K was largest

    @property
    def holds(self) -> bool:
        return self.alpha_g < 1.0 and self.alpha_c < 1.0 - self.alpha_g

    def message(self, robot_name: str = "") -> str:
        total = self.alpha_g + self.alpha_c
        what = []
        if self.alpha_g >= 1.0:
            what.append(
                f"Assumption 1 fails (alpha_g = {self.alpha_g:.3g} >= 1: the base cannot carry "
                "the arm's gravity load)"
            )
        if self.alpha_c >= 1.0 - self.alpha_g:
            what.append(
                f"Assumption 2 fails (alpha_c = {self.alpha_c:.3g} >= 1 - alpha_g = "
                f"{1.0 - self.alpha_g:.3g})"
            )
        return (
            f"Ott's controller for robot '{robot_name}': the quasi-static base estimate "
            f"T (8) is not guaranteed to be a contraction: alpha_g = {self.alpha_g:.4g}, "
            f"alpha_c = {self.alpha_c:.4g} (K_b-norm, sup over {self.samples} sampled "
            f"configurations; need alpha_g < 1 and alpha_g + alpha_c < 1). "
            + "; ".join(what)
            + f". Make the base stiffer (K_b at least {total:.3g} times larger), or make the "
            f"Cartesian stiffness K_d softer (alpha_c scales with K_d; need alpha_c < "
            f"{max(1.0 - self.alpha_g, 0.0):.3g}), or set override_assumptions: true to build "
            "it anyway."
        )


def _k_norm_sym(A, R_inv) -> float:
    """||A||_K = ||R^-T A R^-1||_2 for a symmetric m x m A."""
    B = R_inv.T @ A @ R_inv
    return float(np.max(np.abs(np.linalg.eigvalsh(0.5 * (B + B.T))))) if B.size else 0.0


def hessians(task, q, f0, K_d):
    """(H_g, H_c) (m x m each) at float robot q (n) and set point f0 (n_task).

    ``task`` must be an :class:`~ej_drake.controllers.ott.law.OttTask` on the
    AutoDiffXd plant; the derivatives w.r.t. x_b are taken by AutoDiffXd.
    """
    ip = task.passive
    m = len(ip)
    q = np.asarray(q, float)
    qa = np.array([AutoDiffXd(float(v), np.zeros(m)) for v in q], dtype=object)
    for k, i in enumerate(ip):
        d = np.zeros(m)
        d[k] = 1.0
        qa[i] = AutoDiffXd(float(q[i]), d)
    e, J, g = task.evaluate(qa, np.asarray(f0, float))
    grad_c = J[:, ip].T @ (np.asarray(K_d, float) * e)
    H_g = ExtractGradient(g[ip]).reshape(m, m)
    H_c = ExtractGradient(grad_c).reshape(m, m)
    return 0.5 * (H_g + H_g.T), 0.5 * (H_c + H_c.T)


def sample_configurations(task, num: int, rng) -> np.ndarray:
    """num x n configurations: revolute coordinates uniform in [-pi, pi),
    prismatic ones uniform within their (finite) position limits."""
    plant = task.model.plant
    lay = task.model.layout
    lo = np.full(lay.n, -math.pi)
    hi = np.full(lay.n, math.pi)
    for i, name in enumerate(lay.names):
        joint = plant.GetJointByName(name)
        if isinstance(joint, PrismaticJoint):
            a, b = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
            if not (np.isfinite(a) and np.isfinite(b)):
                raise ValueError(
                    f"Ott assumption check: prismatic joint '{name}' has no finite position "
                    "limits; Q^p (Ott Sec. II-A) needs them"
                )
            lo[i], hi[i] = a, b
    return lo + (hi - lo) * rng.random((num, lay.n))


def check_assumptions(task, K_d, samples: int = 256, seed: int = 0) -> AssumptionReport:
    """Sampled alpha_g, alpha_c and the contraction constant of T (module docstring)."""
    if samples < 1:
        raise ValueError(f"assumption_samples = {samples} must be >= 1")
    rng = np.random.default_rng(seed)
    Q = sample_configurations(task, samples, rng)
    Qf = sample_configurations(task, samples, rng)
    Qf[:, task.passive] = 0.0
    R_inv = np.linalg.inv(task.R)
    a_g = a_c = lip = 0.0
    worst_g = worst_c = Q[0]
    for q, qf in zip(Q, Qf):
        f0 = task.pose(qf)
        H_g, H_c = hessians(task, q, f0, K_d)
        ng, nc = _k_norm_sym(H_g, R_inv), _k_norm_sym(H_c, R_inv)
        nl = _k_norm_sym(H_c - H_g, R_inv)
        if ng > a_g:
            a_g, worst_g = ng, q
        if nc > a_c:
            a_c, worst_c = nc, q
        lip = max(lip, nl)
    return AssumptionReport(
        alpha_g=a_g,
        alpha_c=a_c,
        contraction=lip,
        samples=samples,
        worst_q_g=np.array(worst_g),
        worst_q_c=np.array(worst_c),
    )


def contraction_at(task, q, f0, K_d) -> float:
    """Local contraction factor of T (8) at q: ||K_b^-1 (H_c - H_g)|| in the K-norm
    (equals ||R^-T (H_c - H_g) R^-1||_2)."""
    H_g, H_c = hessians(task, q, f0, K_d)
    return _k_norm_sym(H_c - H_g, np.linalg.inv(task.R))
