"""Septic (7th-order) point-to-point via-point trajectories (Giusti App. A).

Giusti App. A: "point-to-point motions in joint space using 7th order
polynomials with null initial/final velocity, acceleration and jerk", through the
via points of Giusti Tables II-IV. Between via points (t_k, p_k) and
(t_{k+1}, p_{k+1}), with T = t_{k+1} - t_k and s = (t - t_k) / T,

    p(t) = p_k + (p_{k+1} - p_k) b(s),   b(s) = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7,

so q_d, its velocity, acceleration and jerk are continuous (C^3, zero velocity,
acceleration and jerk at every via point) and the 4th derivative jumps at via
points (b''''(0) = 840, b''''(1) = -840; a trajectory source outputs the
right-hand value). Giusti's Assumption of q_d in C^4 (Keppler Ass. 3 likewise) is
thus met only piecewise, as in the papers' own experiments.

Drake has no septic constructor: the trajectory is a
``PiecewisePolynomial`` built from a list of matrices of
``pydrake.polynomial.Polynomial`` (ascending coefficients in local time t - t_k)
and the breaks.
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.trajectories import PiecewisePolynomial

__all__ = [
    "SEPTIC_COEFFS",
    "septic_blend",
    "septic_segment_coefficients",
    "septic_via_point_trajectory",
    "evaluate_desired",
]

#: Ascending coefficients of the blend b(s) on s in [0, 1].
SEPTIC_COEFFS = np.array([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0])


def septic_blend(s, order: int = 0):
    """The blend b(s) = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7 or its ``order``-th
    derivative d^k b / ds^k (k = 0..7), elementwise on s (dimensionless)."""
    c = np.polynomial.Polynomial(SEPTIC_COEFFS)
    return c.deriv(order)(np.asarray(s, dtype=float)) if order > 0 else c(np.asarray(s, float))


def septic_segment_coefficients(p0, p1, duration: float) -> np.ndarray:
    """Ascending local-time coefficients (n x 8) of the septic from p0 to p1 in
    ``duration`` seconds: a_0 = p0, a_4 = 35 dp/T^4, a_5 = -84 dp/T^5,
    a_6 = 70 dp/T^6, a_7 = -20 dp/T^7 (a_1 = a_2 = a_3 = 0), dp = p1 - p0 (rad)."""
    p0 = np.asarray(p0, dtype=float).reshape(-1)
    p1 = np.asarray(p1, dtype=float).reshape(-1)
    T = float(duration)
    if not T > 0:
        raise ValueError(f"septic segment: duration = {T} s must be > 0")
    dp = p1 - p0
    coeffs = np.zeros((p0.size, 8))
    coeffs[:, 0] = p0
    for k in range(4, 8):
        coeffs[:, k] = SEPTIC_COEFFS[k] * dp / T**k
    return coeffs


def _constant_coefficients(p) -> np.ndarray:
    p = np.asarray(p, dtype=float).reshape(-1)
    c = np.zeros((p.size, 8))
    c[:, 0] = p
    return c


def _as_matrix(coeffs: np.ndarray) -> np.ndarray:
    return np.array([[Polynomial(row)] for row in coeffs], dtype=object)


def _check_via_points(times, positions, num_joints: Optional[int], where: str):
    """(times, positions as an array) of checked via points; a ScenarioError keyed by
    the entry (times, positions[i]) otherwise. ``where`` names the spec in messages."""
    from ej_drake.errors import ScenarioError

    def bad(key, msg, allowed=None):
        return ScenarioError(f"{where}: {msg}", key=key, allowed=allowed)

    times = [float(t) for t in times]
    if len(times) == 0:
        raise bad("times", "at least one via point is needed (times is empty)")
    if len(positions) != len(times):
        raise bad(
            "positions",
            f"{len(times)} times but {len(positions)} positions rows",
            "one row per via point",
        )
    n = num_joints if num_joints is not None else len(positions[0])
    for i, row in enumerate(positions):
        if len(row) != n:
            raise bad(
                f"positions[{i}]",
                f"via point {i} (t = {times[i]:g} s) has {len(row)} entries",
                f"{n}, one per joint",
            )
    for i, t in enumerate(times):
        if not np.isfinite(t):
            raise bad(f"times[{i}]", f"{t} is not finite")
    for i in range(1, len(times)):
        if not times[i] > times[i - 1]:
            raise bad(
                "times",
                f"times[{i}] = {times[i]:g} s <= times[{i - 1}] = {times[i - 1]:g} s",
                "strictly increasing",
            )
    P = np.array(positions, dtype=float).reshape(len(times), n)
    if not np.all(np.isfinite(P)):
        i = int(np.argwhere(~np.isfinite(P))[0, 0])
        raise bad(f"positions[{i}]", "has a non-finite entry")
    return np.array(times), P


def septic_via_point_trajectory(
    times: Sequence[float],
    positions,
    t_start: Optional[float] = None,
    t_end: Optional[float] = None,
    num_joints: Optional[int] = None,
) -> PiecewisePolynomial:
    """PiecewisePolynomial (n x 1) of septic blends through the via points.

    Args:
        times: t_0 < ... < t_m (s).
        positions: (m+1) rows of n joint positions (rad), one row per via point.
        t_start: if given and < t_0, a constant (hold) segment [t_start, t_0] at
            the first via point is prepended.
        t_end: if given and > t_m, a hold segment [t_m, t_end] at the last via
            point is appended. Note: a PiecewisePolynomial clamps time to its
            domain, so past the end a source repeats the last segment's end
            derivatives; the septic's 4th derivative there is -840 dp/T^4, not 0.
            Append a hold (any length) to make all derivatives zero after t_m.
        num_joints: expected n (checked; default len(positions[0])).

    A single via point gives a constant trajectory (on [t_0, t_0 + 1] unless
    t_start/t_end say otherwise). Raises ValueError naming the offending via
    point (wrong row length) or time index (non-increasing times).
    """
    t, P = _check_via_points(times, positions, num_joints, "septic_via_point_trajectory")
    breaks = []
    segments = []
    if t_start is not None and t_start < t[0]:
        breaks.append(float(t_start))
        segments.append(_as_matrix(_constant_coefficients(P[0])))
    for k in range(len(t) - 1):
        breaks.append(t[k])
        segments.append(_as_matrix(septic_segment_coefficients(P[k], P[k + 1], t[k + 1] - t[k])))
    breaks.append(t[-1])
    end = t_end if (t_end is not None and t_end > t[-1]) else None
    if end is None and not segments:
        end = t[-1] + 1.0
    if end is not None:
        segments.append(_as_matrix(_constant_coefficients(P[-1])))
        breaks.append(float(end))
    return PiecewisePolynomial(segments, breaks)


def evaluate_desired(pp: PiecewisePolynomial, t: float, order: int = 4) -> np.ndarray:
    """[q; qd; ...; q^(order)] of ``pp`` at time t, stacked ((order+1) n), as the
    ``desired`` port of a trajectory source outputs it (right-hand values at breaks)."""
    out = [pp.value(t).reshape(-1)]
    for k in range(1, order + 1):
        out.append(pp.EvalDerivative(t, k).reshape(-1))
    return np.concatenate(out)
